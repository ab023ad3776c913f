//! Where the camera looks: the bounds of what is drawn, the subjects in them, a first
//! view that sees them clear of walls, and a leash that follows them.

use glam::Vec3;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::GlobalTransform;
use tendon_ecs::{Emitter, RigidMesh, SkinnedMesh};

use crate::camera::{Camera, frame_distance};

/// The bounds of everything drawn (meshes and particles), or `None` when empty.
pub fn bounds(world: &mut World) -> Option<(Vec3, Vec3)> {
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    let grow = |lo: &mut Vec3, hi: &mut Vec3, p: Vec3| {
        if p.is_finite() {
            *lo = lo.min(p);
            *hi = hi.max(p);
        }
    };
    for m in world.query::<&SkinnedMesh>().iter(world) {
        m.positions.iter().for_each(|&p| grow(&mut lo, &mut hi, p));
    }
    for (m, g) in world.query::<(&RigidMesh, &GlobalTransform)>().iter(world) {
        let a = g.affine();
        m.positions
            .iter()
            .for_each(|&p| grow(&mut lo, &mut hi, a.transform_point3(p)));
    }
    // Particles count where they are near the meshes (within the meshes' size of their
    // box): one that has left the set and falls away neither widens the frame nor
    // sinks the ground. Without meshes, every particle counts.
    let near = (lo.x <= hi.x).then(|| {
        let size = Vec3::splat((hi - lo).max_element());
        (lo - size, hi + size)
    });
    for e in world.query::<&Emitter>().iter(world) {
        for p in &e.system.particles {
            let inside =
                near.is_none_or(|(a, b)| p.position.cmpge(a).all() && p.position.cmple(b).all());
            if inside {
                grow(&mut lo, &mut hi, p.position);
            }
        }
    }
    (lo.x <= hi.x).then_some((lo, hi))
}

/// Occluders tested at most: past this many rigid triangles a scene is not searched for a
/// clear view (building their BVH would cost more than a frame).
const VIEW_OCCLUDER_LIMIT: usize = 2_000_000;

/// Subjects sampled per kind (skinned vertices, particles) when choosing a view.
const VIEW_SAMPLES: usize = 256;

/// What moves, sampled: skinned vertices, emitters, their particles inside `lo..hi`
/// and the paths new particles will fly (under gravity, before any bounce, inside
/// `lo..hi`: at the first frame there are none yet).
fn subjects(world: &mut World, lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    use tendon_ecs::bevy_transform::components::GlobalTransform;
    let mut subjects = Vec::new();
    for m in world.query::<&SkinnedMesh>().iter(world) {
        let step = (m.positions.len() / VIEW_SAMPLES).max(1);
        subjects.extend(m.positions.iter().step_by(step).copied());
    }
    for (e, g) in world.query::<(&Emitter, &GlobalTransform)>().iter(world) {
        subjects.push(g.translation());
        let params = e.system.params();
        let v =
            g.affine().transform_vector3(Vec3::Y).normalize_or(Vec3::Y) * params.initial_velocity;
        let life = params.lifetime.clamp(0.0, 10.0);
        subjects.extend(
            (1..=20)
                .map(|k| {
                    let t = life * k as f32 / 20.0;
                    g.translation() + v * t + params.gravity * (0.5 * t * t)
                })
                .filter(|p| p.cmpge(lo).all() && p.cmple(hi).all()),
        );
        let step = (e.system.particles.len() / VIEW_SAMPLES).max(1);
        subjects.extend(
            e.system
                .particles
                .iter()
                .step_by(step)
                .map(|p| p.position)
                .filter(|p| p.cmpge(lo).all() && p.cmple(hi).all()),
        );
    }
    subjects.retain(|p| p.is_finite());
    subjects
}

/// The bounds worth framing: what moves (characters, particles and where
/// they fly) with a margin of context, half its size on every side, inside the bounds of
/// everything drawn ([`bounds`]). A scene of only moving things frames as `bounds`; a
/// character in a large static set is framed, not the set.
pub fn view_bounds(world: &mut World) -> Option<(Vec3, Vec3)> {
    let (lo, hi) = bounds(world)?;
    let moving = subjects(world, lo, hi);
    let Some(first) = moving.first().copied() else {
        return Some((lo, hi));
    };
    let (slo, shi) = moving
        .iter()
        .fold((first, first), |(a, b), &p| (a.min(p), b.max(p)));
    let margin = Vec3::splat((shi - slo).max_element() * 0.5);
    Some(((slo - margin).max(lo), (shi + margin).min(hi)))
}

/// Where a first view of the world looks from and what it frames: the heading
/// [`clear_view`] finds against the whole set (nearest `preferred` among the best), and
/// [`view_bounds`] to frame. `None` for a world with nothing drawn.
pub fn first_view(world: &mut World, preferred: Vec3) -> Option<(Vec3, Vec3, Vec3)> {
    let (lo, hi) = bounds(world)?;
    let from = clear_view(world, lo, hi, preferred);
    let (lo, hi) = view_bounds(world).unwrap_or((lo, hi));
    Some((lo, hi, from))
}

/// A direction to look at the scene from (unit, from the centre of `lo..hi` towards the
/// eye) that sees what moves: among 16 headings at two elevations, the one from which
/// the most sampled skinned vertices, particles and emitters are not hidden behind the
/// scene's rigid meshes, ties going to the one nearest `preferred`. A scene with
/// nothing moving or nothing rigid gets `preferred` (normalised).
pub fn clear_view(world: &mut World, lo: Vec3, hi: Vec3, preferred: Vec3) -> Vec3 {
    use tendon_core::collide::{RayCast, StaticCollider};
    use tendon_ecs::bevy_transform::components::GlobalTransform;
    let preferred = preferred.normalize_or(Vec3::Z);
    let subjects = subjects(world, lo, hi);
    if subjects.is_empty() {
        return preferred;
    }
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    for (m, g) in world.query::<(&RigidMesh, &GlobalTransform)>().iter(world) {
        if indices.len() / 3 + m.indices.len() / 3 > VIEW_OCCLUDER_LIMIT {
            return preferred;
        }
        let (a, first) = (g.affine(), positions.len() as u32);
        positions.extend(m.positions.iter().map(|&p| a.transform_point3(p)));
        indices.extend(m.indices.iter().map(|&i| first.saturating_add(i)));
    }
    if indices.is_empty() {
        return preferred;
    }
    let Ok(occluders) = StaticCollider::new(&positions, &indices) else {
        return preferred;
    };
    let (center, distance) = frame_distance(lo, hi, 40f32.to_radians());
    let seen = |dir: Vec3| {
        let eye = center + dir * distance;
        subjects
            .iter()
            .filter(|&&p| {
                let to = p - eye;
                let len = to.length();
                // Hits within a centimetre of the subject are its own surface.
                len > 0.0
                    && occluders
                        .closest_hit(eye.into(), (to / len).into(), len - 0.01)
                        .is_none()
            })
            .count()
    };
    let mut best = (seen(preferred), 1.0, preferred);
    for pitch in [20f32, 35.0] {
        for k in 0..16 {
            let yaw = k as f32 * std::f32::consts::TAU / 16.0;
            let (sy, cy) = yaw.sin_cos();
            let (sp, cp) = pitch.to_radians().sin_cos();
            let dir = Vec3::new(sy * cp, sp, cy * cp);
            let (n, near) = (seen(dir), dir.dot(preferred));
            if n > best.0 || (n == best.0 && near > best.1) {
                best = (n, near, dir);
            }
        }
    }
    best.2
}

/// Where the animated bodies are: the mean world position of every character's root
/// joint (Scotty3D skeletons included) (`None` without any). Independent of where skinning runs.
pub fn subject_center(world: &mut World) -> Option<Vec3> {
    use tendon_ecs::CharacterPose;
    let (mut sum, mut n) = (Vec3::ZERO, 0usize);
    let mut add = |root: Option<glam::Affine3A>| {
        if let Some(p) = root
            .map(|a| Vec3::from(a.translation))
            .filter(|p| p.is_finite())
        {
            sum += p;
            n += 1;
        }
    };
    world
        .query::<&CharacterPose>()
        .iter(world)
        .for_each(|p| add(p.joint_world(0)));
    (n > 0).then(|| sum / n as f32)
}

/// A camera on a leash: it slides after the animated bodies ([`subject_center`]) once
/// they are more than `slack` from where they were when it was set, over the ground,
/// and more than a quarter of it up or down (a walk up a flight of stairs), so a character walking by
/// root motion stays in view and one moving on the spot (or jumping within the slack)
/// leaves the camera still.
#[derive(Debug, Clone, Copy)]
pub struct CameraLeash {
    /// The camera as framed at the start.
    pub start: Camera,
    /// Where the bodies were then.
    pub anchor: Vec3,
    /// How far (metres, over the ground) they may move before the camera follows.
    pub slack: f32,
    shift: Vec3,
}

impl CameraLeash {
    /// A leash for `camera` on the bodies of `world` as they are now (`None` without
    /// any bodies), with `slack` metres of play.
    pub fn new(world: &mut World, camera: Camera, slack: f32) -> Option<Self> {
        Some(Self {
            start: camera,
            anchor: subject_center(world)?,
            slack: slack.max(0.0),
            shift: Vec3::ZERO,
        })
    }

    /// How far the camera has slid so far.
    pub fn shift(&self) -> Vec3 {
        self.shift
    }

    /// The camera for the bodies of `world` as they are now.
    pub fn follow(&mut self, world: &mut World) -> Camera {
        if let Some(now) = subject_center(world) {
            let mut d = now - self.anchor - self.shift;
            let rise = d.y;
            d.y = 0.0;
            let len = d.length();
            if len > self.slack {
                self.shift += d * (1.0 - self.slack / len);
            }
            // A frame is shallower than it is wide: up and down gets a quarter of the
            // play.
            let play = self.slack / 4.0;
            if rise.abs() > play {
                self.shift.y += rise - play * rise.signum();
            }
        }
        Camera {
            eye: self.start.eye + self.shift,
            target: self.start.target + self.shift,
            ..self.start
        }
    }
}
