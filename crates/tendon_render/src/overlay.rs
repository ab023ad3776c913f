//! What an animator sees on top of the scene: bones (octahedra), joints, IK handles with
//! their links to the bone tips, what analytic IK does (targets, poles, ground contacts,
//! the lowered pelvis), spline motion paths with key dots, and a ground grid.
//! Each is switched on or off in [`Overlays`].

use glam::Vec3;
use tendon_ecs::bevy_ecs::hierarchy::ChildOf;
use tendon_ecs::{
    ActiveClip, Channel, Character, CharacterPose, FootPlacement, IkHandle, JointSkin, LimbIk,
    LookAt, Skeleton, SplineTrack, TrackTarget,
};

use crate::draw_list::DrawList;
use crate::vertex::LineVertex;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::GlobalTransform;

/// Which overlays are drawn, and their colours (linear RGB).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overlays {
    /// Bones as octahedra from joint to tip, drawn over the meshes.
    pub bones: bool,
    /// Joints as small spheres, over the meshes.
    pub joints: bool,
    /// IK handles as spheres (dim when disabled), each with a line to its bone's tip;
    /// analytic IK's targets with lines from the joints reaching for them, limb poles,
    /// foot contacts with their ground normals and the pelvis offset.
    pub ik: bool,
    /// The paths of animated translations over their key range, with a dot per key.
    pub paths: bool,
    /// A grid on the ground plane (y = 0), with the x axis red and the z axis blue.
    pub grid: bool,
    /// Bone colour.
    pub bone_color: [f32; 3],
    /// Joint colour.
    pub joint_color: [f32; 3],
    /// IK handle colour.
    pub ik_color: [f32; 3],
    /// Motion path colour.
    pub path_color: [f32; 3],
    /// Grid colour.
    pub grid_color: [f32; 3],
}

impl Overlays {
    /// Nothing over the scene (headless frames of the motion alone).
    pub const NONE: Self = Self {
        bones: false,
        joints: false,
        ik: false,
        paths: false,
        grid: false,
        bone_color: [0.9, 0.9, 0.3],
        joint_color: [1.0, 1.0, 1.0],
        ik_color: [1.0, 0.15, 0.6],
        path_color: [0.2, 0.9, 0.4],
        grid_color: [0.25, 0.25, 0.28],
    };
    /// Everything (the viewer's default).
    pub const ALL: Self = Self {
        bones: true,
        joints: true,
        ik: true,
        paths: true,
        grid: true,
        ..Self::NONE
    };

    /// True when anything is switched on.
    pub fn any(&self) -> bool {
        self.bones || self.joints || self.ik || self.paths || self.grid
    }
}

impl Default for Overlays {
    fn default() -> Self {
        Self::NONE
    }
}

fn rgba(c: [f32; 3]) -> [f32; 4] {
    [c[0], c[1], c[2], 1.0]
}

/// Gathers the switched-on overlays into `s`, sized from `drawn` (the bounds of what the
/// scene draws; `None` when it draws nothing).
pub(crate) fn gather(
    world: &mut World,
    o: &Overlays,
    drawn: Option<(Vec3, Vec3)>,
    s: &mut DrawList,
) {
    if !o.any() {
        return;
    }
    let (lo, hi) = drawn.unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
    // Dots and handles are sized from the scene (joint dots and handles no bigger than
    // their skeleton's bones make sensible).
    let r = ((hi - lo).length() * 0.006).clamp(1e-3, 1.0);
    // Bones and joints: Scotty3D skeletons, then entity skins (glTF).
    let mut bones: Vec<(Vec3, Vec3)> = Vec::new();
    // Joint dots scale with their own skeleton (a crowd's dots stay small).
    let mut joints: Vec<(Vec3, f32)> = Vec::new();
    let dot = |bones: &[(Vec3, Vec3)]| {
        let n = bones.len().max(1) as f32;
        let mean = bones.iter().map(|(a, b)| (*b - *a).length()).sum::<f32>() / n;
        if mean > 0.0 { r.min(0.12 * mean) } else { r }
    };
    for (sk, pose) in world.query::<(&Skeleton, &CharacterPose)>().iter(world) {
        let first = bones.len();
        let mut points = Vec::new();
        for (i, b) in sk.rig.bones.iter().enumerate() {
            let Some(m) = pose.joint_world(i) else {
                continue;
            };
            let base = m.translation.into();
            let tip = m.transform_point3(b.extent);
            bones.push((base, tip));
            points.push(base);
            if !sk.rig.bones.iter().any(|c| c.parent == Some(i as u32)) {
                points.push(tip);
            }
        }
        let size = dot(&bones[first..]);
        joints.extend(points.into_iter().map(|p| (p, size)));
    }
    // Other characters: their skin's joints, each to its parent where that is a skin
    // joint too (as for joint-entity skins); every rig joint without a skin.
    let mut characters = world.query_filtered::<(
        &tendon_ecs::Character,
        &CharacterPose,
        Option<&tendon_ecs::CharacterSkin>,
    ), Without<Skeleton>>();
    for (c, pose, skin) in characters.iter(world) {
        let first = bones.len();
        let mut points = Vec::new();
        let shown = |j: u32| skin.is_none_or(|s| s.joints.contains(&j));
        for (j, &p) in c.0.rig.parents.iter().enumerate() {
            let Some(at) = pose.joint_world(j).filter(|_| shown(j as u32)) else {
                continue;
            };
            let at: Vec3 = at.translation.into();
            points.push(at);
            if let Some(parent) = pose.joint_world(p as usize).filter(|_| shown(p)) {
                bones.push((parent.translation.into(), at));
            }
        }
        let size = dot(&bones[first..]);
        joints.extend(points.into_iter().map(|p| (p, size)));
    }
    let mut skins = world.query::<&JointSkin>();
    let mut nodes = world.query::<(&GlobalTransform, Option<&ChildOf>)>();
    for skin in skins.iter(world) {
        let first = bones.len();
        let mut points = Vec::new();
        for &j in &skin.joints {
            let Ok((g, parent)) = nodes.get(world, j) else {
                continue;
            };
            let p = g.translation();
            points.push(p);
            if let Some(parent) = parent
                && skin.joints.contains(&parent.parent())
                && let Ok((pg, _)) = nodes.get(world, parent.parent())
            {
                bones.push((pg.translation(), p));
            }
        }
        let size = dot(&bones[first..]);
        joints.extend(points.into_iter().map(|p| (p, size)));
    }
    if o.bones {
        let first = s.indices.len() as u32;
        for &(a, b) in &bones {
            octahedron(s, a, b);
        }
        s.push_draw(first, rgba(o.bone_color), true);
    }
    if o.joints {
        s.push_spheres(
            joints
                .iter()
                .map(|&(p, size)| (p, size, rgba(o.joint_color))),
            true,
        );
    }
    if o.ik {
        let mut handles = Vec::new();
        let mut q = world.query::<(&IkHandle, &GlobalTransform)>();
        let mut poses = world.query::<(&Skeleton, &CharacterPose)>();
        for (h, g) in q.iter(world) {
            let target = g.translation();
            let c = if h.enabled {
                o.ik_color
            } else {
                o.ik_color.map(|x| x * 0.35)
            };
            let Ok((sk, pose)) = poses.get(world, h.skeleton) else {
                handles.push((target, r * 1.8, rgba(c)));
                continue;
            };
            // No bigger than a third of its skeleton's mean bone, so that in a large set
            // the handle does not hide the hand it pulls.
            let n = sk.rig.bones.len().max(1) as f32;
            let mean = sk.rig.bones.iter().map(|b| b.extent.length()).sum::<f32>() / n;
            let size = if mean > 0.0 {
                (r * 1.8).min(0.3 * mean)
            } else {
                r * 1.8
            };
            handles.push((target, size, rgba(c)));
            if let (Some(b), Some(m)) = (
                sk.rig.bones.get(h.bone as usize),
                pose.joint_world(h.bone as usize),
            ) {
                let tip = m.transform_point3(b.extent);
                s.over_lines.push(LineVertex::new(tip, rgba(c)));
                s.over_lines.push(LineVertex::new(target, rgba(c)));
            }
        }
        s.push_spheres(handles.into_iter(), true);
        limb_overlays(world, o, r, s);
    }
    if o.paths {
        motion_paths(world, o, r, s);
    }
    if o.grid {
        grid(lo, hi, o, s);
    }
}

/// Analytic IK: each `LimbIk` or `LookAt` target a sphere with a line from the joint
/// reaching for it (dim where it did not reach), a limb's pole a line from its mid joint,
/// each foot's ground contact a dot with a line along the ground's normal (dim where the
/// ankle fell short), and a lowered pelvis a line up to where the clip held it.
fn limb_overlays(world: &mut World, o: &Overlays, r: f32, s: &mut DrawList) {
    let lit = rgba(o.ik_color);
    let dim = rgba(o.ik_color.map(|x| x * 0.35));
    let mut dots: Vec<(Vec3, f32, [f32; 4])> = Vec::new();
    let line = |s: &mut DrawList, a: Vec3, b: Vec3, c: [f32; 4]| {
        if a.is_finite() && b.is_finite() {
            s.over_lines.push(LineVertex::new(a, c));
            s.over_lines.push(LineVertex::new(b, c));
        }
    };
    let mut targets = world.query::<&GlobalTransform>();
    let mut characters = world.query::<(&Character, &CharacterPose)>();
    let mut limbs = world.query::<&LimbIk>();
    for limb in limbs.iter(world) {
        let Some((c, pose, target)) = reaching(
            world,
            &mut characters,
            &mut targets,
            limb.character,
            limb.target,
        ) else {
            continue;
        };
        let Ok([_, k, a]) = limb.resolve(&c.0.rig) else {
            continue;
        };
        let (Some(knee), Some(end)) = (pose.joint_world(k as usize), pose.joint_world(a as usize))
        else {
            continue;
        };
        let c = if limb.reached { lit } else { dim };
        let (knee, end) = (Vec3::from(knee.translation), Vec3::from(end.translation));
        line(s, end, target, c);
        dots.push((target, r * 1.2, c));
        let pole = limb.pole.normalize_or_zero() * knee.distance(end) * 0.5;
        line(s, knee, knee + pole, dim);
    }
    let mut looks = world.query::<&LookAt>();
    for look in looks.iter(world) {
        let Some((c, pose, target)) = reaching(
            world,
            &mut characters,
            &mut targets,
            look.character,
            look.target,
        ) else {
            continue;
        };
        let Some(head) = look
            .resolve(&c.0.rig)
            .ok()
            .and_then(|j| j.last().copied())
            .and_then(|j| pose.joint_world(j as usize))
        else {
            continue;
        };
        let c = if look.reached { lit } else { dim };
        line(s, head.transform_point3(look.offset), target, c);
        dots.push((target, r * 1.2, c));
    }
    let mut feet = world.query::<(&CharacterPose, &FootPlacement)>();
    for (pose, placement) in feet.iter(world) {
        for contact in placement.contacts.iter().filter(|c| c.grounded) {
            let c = if contact.reached { lit } else { dim };
            dots.push((contact.ground, r * 0.6, c));
            line(
                s,
                contact.ground,
                contact.ground + contact.normal * r * 6.0,
                c,
            );
        }
        if placement.pelvis_drop > 0.0
            && let Some(p) = placement
                .pelvis_joint()
                .and_then(|p| pose.joint_world(p as usize))
        {
            let at = Vec3::from(p.translation);
            let up = pose
                .world
                .transform_vector3(Vec3::Y * placement.pelvis_drop);
            line(s, at, at + up, lit);
            dots.push((at + up, r * 0.6, dim));
        }
    }
    s.push_spheres(dots.into_iter(), true);
}

/// An IK component's character (rig and pose) and its target entity's position, when
/// both are there.
fn reaching<'w>(
    world: &'w World,
    characters: &mut QueryState<(&Character, &CharacterPose)>,
    targets: &mut QueryState<&GlobalTransform>,
    character: Entity,
    target: Entity,
) -> Option<(&'w Character, &'w CharacterPose, Vec3)> {
    let (c, pose) = characters.get(world, character).ok()?;
    let t = targets.get(world, target).ok()?;
    Some((c, pose, t.translation()))
}

/// An octahedral bone from `a` (joint) to `b` (tip), its widest at a fifth of its length.
fn octahedron(s: &mut DrawList, a: Vec3, b: Vec3) {
    let d = b - a;
    let len = d.length();
    if !(len.is_finite() && len > 1e-6) {
        return;
    }
    let axis = d / len;
    let u = axis.any_orthonormal_vector() * len * 0.1;
    let v = axis.cross(u);
    let mid = a + d * 0.2;
    let ring = [mid + u, mid + v, mid - u, mid - v];
    for k in 0..4 {
        let (p, q) = (ring[k], ring[(k + 1) % 4]);
        for (x, y, z) in [(a, q, p), (b, p, q)] {
            let n = (y - x).cross(z - x).normalize_or(axis);
            s.push_triangle([x, y, z], n);
        }
    }
}

/// Paths of the active translation tracks, sampled over each track's key range.
fn motion_paths(world: &mut World, o: &Overlays, r: f32, s: &mut DrawList) {
    let active = world
        .get_resource::<ActiveClip>()
        .cloned()
        .unwrap_or_default();
    let mut tracks = world.query::<(Entity, &SplineTrack)>();
    let mut parents = world.query::<&ChildOf>();
    let mut globals = world.query::<&GlobalTransform>();
    let c = rgba(o.path_color);
    let mut dots = Vec::new();
    for (e, t) in tracks.iter(world) {
        let (TrackTarget::Translation, Channel::Vector(spline)) = (&t.target, &t.channel) else {
            continue;
        };
        if let (Some(want), Some(clip)) = (&active.0, &t.clip)
            && want != clip
        {
            continue;
        }
        let keys = spline.keys();
        let (Some(&t0), Some(&t1)) = (keys.first(), keys.last()) else {
            continue;
        };
        let target = t.entity.unwrap_or(e);
        let parent = parents
            .get(world, target)
            .ok()
            .and_then(|p| globals.get(world, p.parent()).ok())
            .map(|g| g.affine())
            .unwrap_or_default();
        let samples = ((keys.len() - 1) * 16).clamp(1, 1024);
        let at = |k: usize| {
            let time = t0 + (t1 - t0) * k as f32 / samples as f32;
            parent.transform_point3(spline.at(time))
        };
        for k in 0..samples {
            s.lines.push(LineVertex::new(at(k), c));
            s.lines.push(LineVertex::new(at(k + 1), c));
        }
        key_dots(
            keys.iter().map(|&k| parent.transform_point3(spline.at(k))),
            r,
            c,
            &mut dots,
        );
    }
    s.push_spheres(dots.into_iter(), false);
}

/// Dots for a path's keys at `points`: `r·1.2` across where keys lie apart, smaller on a
/// path whose keys crowd (a quarter of its mean key spacing, down to `r·0.4`), and a key
/// nearer than two dots to the last one drawn is left out, so dense keys read as a
/// dotted path rather than one blob.
fn key_dots(
    points: impl Iterator<Item = Vec3>,
    r: f32,
    c: [f32; 4],
    dots: &mut Vec<(Vec3, f32, [f32; 4])>,
) {
    let points: Vec<Vec3> = points.filter(|p| p.is_finite()).collect();
    let spacing = if points.len() > 1 {
        points.windows(2).map(|w| w[0].distance(w[1])).sum::<f32>() / (points.len() - 1) as f32
    } else {
        f32::INFINITY
    };
    let size = (r * 1.2).min((0.25 * spacing).max(r * 0.4));
    let mut last: Option<Vec3> = None;
    for p in points {
        if last.is_none_or(|q| q.distance(p) >= 2.0 * size) {
            dots.push((p, size, c));
            last = Some(p);
        }
    }
}

/// Lines on y = 0 covering the scene's bounds `lo..hi`, spaced at a power of ten (10 to 100 cells across).
fn grid(lo: Vec3, hi: Vec3, o: &Overlays, s: &mut DrawList) {
    let extent = (hi - lo).max_element().max(1.0) * 1.5;
    let step = 10f32.powf((extent / 10.0).log10().floor());
    let center = ((lo + hi) * 0.5 / step).round() * step;
    let n = (extent / step / 2.0).ceil() as i32;
    let half = n as f32 * step;
    let grey = rgba(o.grid_color);
    const X_AXIS: [f32; 4] = [0.8, 0.15, 0.15, 1.0];
    const Z_AXIS: [f32; 4] = [0.15, 0.3, 0.9, 1.0];
    for i in -n..=n {
        let x = center.x + i as f32 * step;
        let z = center.z + i as f32 * step;
        // A line of constant x runs along z: it is the z axis where x = 0.
        let along_z = if x.abs() < step * 0.5 { Z_AXIS } else { grey };
        let along_x = if z.abs() < step * 0.5 { X_AXIS } else { grey };
        s.lines
            .push(LineVertex::new(Vec3::new(x, 0.0, center.z - half), along_z));
        s.lines
            .push(LineVertex::new(Vec3::new(x, 0.0, center.z + half), along_z));
        s.lines
            .push(LineVertex::new(Vec3::new(center.x - half, 0.0, z), along_x));
        s.lines
            .push(LineVertex::new(Vec3::new(center.x + half, 0.0, z), along_x));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The terrain walker: a line up each foot's ground normal from its contact, a dot
    /// on each contact and on the gaze's target, and a line from the eyes to it.
    #[test]
    fn ik_overlays_mark_contacts_normals_and_the_gaze_target() {
        let mut app = tendon_ecs::Headless::new();
        tendon_ecs::scenes::spawn(app.world_mut(), "terrain", None).unwrap();
        for _ in 0..45 {
            app.tick(1.0 / 30.0);
        }
        let world = app.world_mut();
        let mut s = DrawList::default();
        let r = 0.05;
        limb_overlays(world, &Overlays::ALL, r, &mut s);
        let (contacts, drop) = {
            let mut q = world.query::<&FootPlacement>();
            let f = q.single(world).unwrap();
            (f.contacts.clone(), f.pelvis_drop)
        };
        let target = {
            let mut q = world.query::<&LookAt>();
            let look = q.single(world).unwrap();
            world
                .get::<GlobalTransform>(look.target)
                .unwrap()
                .translation()
        };
        let grounded: Vec<_> = contacts.iter().filter(|c| c.grounded).collect();
        assert_eq!(grounded.len(), 2, "{contacts:?}");
        let segments: Vec<(Vec3, Vec3)> = s
            .over_lines
            .chunks_exact(2)
            .map(|l| (Vec3::from(l[0].position), Vec3::from(l[1].position)))
            .collect();
        for c in &grounded {
            let tip = c.ground + c.normal * r * 6.0;
            assert!(
                segments
                    .iter()
                    .any(|(a, b)| a.distance(c.ground) < 1e-6 && b.distance(tip) < 1e-6),
                "no normal line at {}",
                c.ground
            );
        }
        assert!(segments.iter().any(|(_, b)| b.distance(target) < 1e-6));
        let dots: Vec<Vec3> = s
            .over
            .spheres
            .iter()
            .map(|i| Vec3::from(i.offset))
            .collect();
        let pelvis = usize::from(drop > 0.0);
        assert_eq!(dots.len(), grounded.len() + 1 + pelvis);
        assert!(dots.iter().any(|d| d.distance(target) < 1e-6));
        for c in &grounded {
            assert!(dots.iter().any(|d| d.distance(c.ground) < 1e-6));
        }
        // Nothing on: nothing gathered.
        let mut none = DrawList::default();
        gather(world, &Overlays::NONE, None, &mut none);
        assert!(none.over_lines.is_empty() && none.over.spheres.is_empty());
    }

    #[test]
    fn key_dots_keep_apart_on_crowded_paths_and_mark_every_key_on_sparse_ones() {
        let c = [0.0, 1.0, 0.0, 1.0];
        let r = 0.01;
        // Keys a metre apart: every key, full size.
        let mut dots = Vec::new();
        key_dots((0..5).map(|k| Vec3::X * k as f32), r, c, &mut dots);
        assert_eq!(dots.len(), 5);
        assert!(dots.iter().all(|d| d.1 == r * 1.2));
        // 200 keys 1 mm apart round a 3 cm circle: smaller dots, none overlapping.
        let mut dots = Vec::new();
        let ring = (0..200).map(|k| {
            let a = k as f32 * 0.001 / 0.03;
            Vec3::new(a.cos(), a.sin(), 0.0) * 0.03
        });
        key_dots(ring, r, c, &mut dots);
        let size = dots[0].1;
        assert!(size == r * 0.4, "{size}");
        assert!(dots.len() > 10 && dots.len() < 200, "{}", dots.len());
        for w in dots.windows(2) {
            assert!(w[0].0.distance(w[1].0) >= 2.0 * size * 0.999);
        }
        // Non-finite keys draw nothing.
        let mut dots = Vec::new();
        key_dots([Vec3::NAN, Vec3::ZERO].into_iter(), r, c, &mut dots);
        assert_eq!(dots.len(), 1);
    }
}
