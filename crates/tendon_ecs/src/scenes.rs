//! The example scenes, built by code: `human`, `waterfall`, `crowd` and the built-in
//! default (a human under a waterfall).

use bevy_ecs::hierarchy::ChildOf;
use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use glam::{Affine3A, Quat, Vec3};
use tendon_core::particles::{EmitterParams, ParticleSystem};
use tendon_core::shapes::{box_mesh, tube};
use tendon_core::skeleton::{Bone, JointLimits};
use tendon_core::skin::{BoneWeights, PackedInfluences};
use tendon_core::spline::{Interpolation, Spline};

use crate::{
    ActiveClip, Channel, Collider, Emitter, IkHandle, IkSolver, RigidMesh, Skeleton, SkeletonClip,
    SkeletonClips, SkinnedMesh, SplineTrack, TrackTarget,
};

/// The built-in scenes, by name.
pub const NAMES: [&str; 4] = ["default", "human", "waterfall", "crowd"];

/// Why a scene could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// No scene has this name.
    #[error("unknown scene `{0}` (built-in scenes: default, human, waterfall, crowd)")]
    UnknownScene(String),
    /// The scene has no clip of this name.
    #[error("scene `{scene}` has no clip `{clip}` (clips: {known})")]
    UnknownClip {
        /// The scene.
        scene: String,
        /// The clip asked for.
        clip: String,
        /// The clips it has.
        known: String,
    },
}

/// The clips of each scene (the first is the default).
pub fn clips(scene: &str) -> &'static [&'static str] {
    match scene {
        "human" | "crowd" => &["walk", "idle"],
        "default" => &["idle", "walk"],
        _ => &[],
    }
}

/// Spawns built-in scene `name` into `world`, playing `clip` (or the scene's default).
pub fn spawn(world: &mut World, name: &str, clip: Option<&str>) -> Result<(), SceneError> {
    if !NAMES.contains(&name) {
        return Err(SceneError::UnknownScene(name.to_owned()));
    }
    let known = clips(name);
    let clip = match clip {
        Some(c) if !known.contains(&c) => {
            return Err(SceneError::UnknownClip {
                scene: name.to_owned(),
                clip: c.to_owned(),
                known: if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                },
            });
        }
        Some(c) => Some(c),
        None => known.first().copied(),
    };
    world.insert_resource(ActiveClip(clip.map(str::to_owned)));
    match name {
        "human" => {
            human(world, Vec3::ZERO, true, true);
        }
        "waterfall" => waterfall(world),
        "crowd" => crowd(world, 100),
        _ => default_scene(world),
    }
    Ok(())
}

/// A bone of the character: name, parent, extent, radius.
type BoneSpec = (&'static str, Option<usize>, Vec3, f32);

/// The humanoid's bones: 20, or 24 with fingers and toes. Pelvis at the base, 1 m up;
/// +z is forward, the character's left is +x.
pub fn character_bones(fingers_and_toes: bool) -> Vec<BoneSpec> {
    let mut b: Vec<BoneSpec> = vec![
        ("spine", None, Vec3::new(0.0, 0.2, 0.0), 0.2),
        ("chest", Some(0), Vec3::new(0.0, 0.25, 0.0), 0.22),
        ("neck", Some(1), Vec3::new(0.0, 0.1, 0.0), 0.08),
        ("head", Some(2), Vec3::new(0.0, 0.2, 0.0), 0.15),
    ];
    for (side, x) in [("l", 1.0), ("r", -1.0)] {
        let at = b.len();
        let names: [&'static str; 8] = if side == "l" {
            [
                "clavicle_l",
                "upper_arm_l",
                "forearm_l",
                "hand_l",
                "hip_l",
                "thigh_l",
                "shin_l",
                "foot_l",
            ]
        } else {
            [
                "clavicle_r",
                "upper_arm_r",
                "forearm_r",
                "hand_r",
                "hip_r",
                "thigh_r",
                "shin_r",
                "foot_r",
            ]
        };
        b.push((names[0], Some(1), Vec3::new(0.17 * x, 0.0, 0.0), 0.08));
        b.push((names[1], Some(at), Vec3::new(0.0, -0.28, 0.0), 0.08));
        b.push((names[2], Some(at + 1), Vec3::new(0.0, -0.26, 0.0), 0.07));
        b.push((names[3], Some(at + 2), Vec3::new(0.0, -0.08, 0.0), 0.06));
        b.push((names[4], None, Vec3::new(0.1 * x, -0.05, 0.0), 0.12));
        b.push((names[5], Some(at + 4), Vec3::new(0.0, -0.43, 0.0), 0.12));
        b.push((names[6], Some(at + 5), Vec3::new(0.0, -0.43, 0.0), 0.09));
        b.push((names[7], Some(at + 6), Vec3::new(0.0, -0.06, 0.12), 0.07));
    }
    if fingers_and_toes {
        for (name, parent, extent, r) in [
            ("fingers_l", "hand_l", Vec3::new(0.0, -0.07, 0.0), 0.04),
            ("fingers_r", "hand_r", Vec3::new(0.0, -0.07, 0.0), 0.04),
            ("toes_l", "foot_l", Vec3::new(0.0, 0.0, 0.07), 0.05),
            ("toes_r", "foot_r", Vec3::new(0.0, 0.0, 0.07), 0.05),
        ] {
            let p = b.iter().position(|x| x.0 == parent);
            b.push((name, p, extent, r));
        }
    }
    b
}

/// The skeleton (base 1 m up) and its joint names. Spine and chest are limited to ±15°
/// so IK reaches with the arm rather than by bending the body.
pub fn character_skeleton(fingers_and_toes: bool) -> Skeleton {
    let mut rig = tendon_core::skeleton::BoneRig {
        base: Vec3::new(0.0, 1.0, 0.0),
        ..Default::default()
    };
    let specs = character_bones(fingers_and_toes);
    for (i, &(name, parent, extent, radius)) in specs.iter().enumerate() {
        let limits = matches!(name, "spine" | "chest" | "neck").then_some(JointLimits {
            min: Vec3::splat(-15.0),
            max: Vec3::splat(15.0),
        });
        rig.bones.push(Bone {
            extent,
            radius,
            parent: parent.map(|p| p as u32),
            limits,
            channel_id: i as u32,
            ..Default::default()
        });
    }
    Skeleton {
        rig,
        names: specs.iter().map(|s| s.0.to_owned()).collect(),
    }
}

/// Rings of each of the body's tubes, base to tip.
const BODY_RINGS: u32 = 7;

/// A body of tubes, one along each bone in the bind pose (7 rings × 12 segments each):
/// positions, normals, triangles (skeleton-local) and bone weights. Each tube is skinned
/// to its own bone, its first two rings blended with the parent bone (½, then ¼) so
/// joints bend smoothly. Weights from bone radii (`assign_bone_weights`) tore this body:
/// the hanging arms lie inside the chest's and hips' radii, so reaching pulled arm
/// vertices out of the torso as a sheet (edges stretched 15×).
pub fn character_body(skeleton: &Skeleton) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>, BoneWeights) {
    let bones = &skeleton.rig.bones;
    let mut bind = vec![Affine3A::IDENTITY; bones.len()];
    skeleton.rig.bind_pose_into(&mut bind);
    let has_tube = |b: &Bone| b.extent.length() >= 1e-4;
    let (mut p, mut n, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    let mut rows: Vec<Vec<(u32, f32)>> = Vec::new();
    for (i, (bone, at)) in bones.iter().zip(&bind).enumerate() {
        if !has_tube(bone) {
            continue;
        }
        let len = bone.extent.length();
        let (tp, tn, ti) = tube(BODY_RINGS, 12, len, bone.radius * 0.7);
        let turn = Quat::from_rotation_arc(Vec3::Y, bone.extent / len);
        let base = at.transform_point3(Vec3::ZERO);
        let first = p.len() as u32;
        p.extend(tp.iter().map(|&v| base + turn * v));
        n.extend(tn.iter().map(|&v| turn * v));
        idx.extend(ti.iter().map(|&i| first + i));
        let parent = bone
            .parent
            .filter(|&j| bones.get(j as usize).is_some_and(has_tube));
        let segments = tp.len() / BODY_RINGS as usize;
        rows.extend((0..tp.len()).map(|v| {
            let own = match (v / segments, parent) {
                (0, Some(_)) => 0.5,
                (1, Some(_)) => 0.75,
                _ => 1.0,
            };
            let mut row = vec![(i as u32, own)];
            if let Some(j) = parent.filter(|_| own < 1.0) {
                row.push((j, 1.0 - own));
            }
            row
        }));
    }
    // Rows of finite weights on existing bones: always valid.
    let weights = BoneWeights::from_rows(&rows).unwrap_or_default();
    (p, n, idx, weights)
}

fn keys(kind: Interpolation, knots: &[(f32, Vec3)]) -> Spline<Vec3> {
    // Built-in keys: finite, distinct times.
    Spline::from_knots(kind, knots).unwrap_or_default()
}

/// The walk (1 s loop: legs, shins and arms swing) or idle (breathing) clip.
pub fn character_clip(skeleton: &Skeleton, clip: &str, phase: f32) -> SkeletonClip {
    let bone = |name: &str| skeleton.names.iter().position(|n| n == name).unwrap_or(0) as u32;
    let swing = |amp: f32, bias: f32, offset: f32| {
        let knots: Vec<(f32, Vec3)> = (0..=8)
            .map(|k| {
                let t = k as f32 / 8.0;
                let a = bias + amp * (std::f32::consts::TAU * (t + offset)).sin();
                (t, Vec3::new(a, 0.0, 0.0))
            })
            .collect();
        keys(Interpolation::CatmullRom, &knots)
    };
    let (bones, tracks, length): (Vec<u32>, Vec<Spline<Vec3>>, f32) = if clip == "walk" {
        (
            [
                "thigh_l",
                "thigh_r",
                "shin_l",
                "shin_r",
                "upper_arm_l",
                "upper_arm_r",
            ]
            .iter()
            .map(|n| bone(n))
            .collect(),
            vec![
                swing(-25.0, 0.0, 0.0),
                swing(-25.0, 0.0, 0.5),
                swing(20.0, 20.0, 0.25),
                swing(20.0, 20.0, 0.75),
                swing(-20.0, 0.0, 0.5),
                swing(-20.0, 0.0, 0.0),
            ],
            1.0,
        )
    } else {
        (
            vec![bone("chest"), bone("head")],
            vec![swing(3.0, 0.0, 0.0), swing(-4.0, 0.0, 0.25)],
            1.0,
        )
    };
    let mut c = SkeletonClip::new(bones, &tracks, length, true);
    c.clip = Some(clip.to_owned());
    c.start = -phase;
    c
}

/// Spawns a character at `at`: skeleton, skinned body (weights from bone radii, a
/// skinned collider), both clips; with `reach`, an IK handle pulling the right hand to
/// a target circling in front of the chest; with `root_motion`, the walk clip also
/// carries it forward at 1.2 m/s. Returns the character's entity.
pub fn human(world: &mut World, at: Vec3, reach: bool, root_motion: bool) -> Entity {
    let skeleton = character_skeleton(false);
    let (p, n, idx, weights) = character_body(&skeleton);
    let packed = PackedInfluences::from_sparse(&weights, 4).unwrap_or_default();
    let walk = character_clip(&skeleton, "walk", 0.0);
    let idle = character_clip(&skeleton, "idle", 0.0);
    let hand = skeleton
        .names
        .iter()
        .position(|n| n == "hand_r")
        .unwrap_or(0) as u32;
    let body = world
        .spawn((
            Name::new("human"),
            Transform::from_translation(at),
            skeleton,
            IkSolver::default(),
            SkeletonClips(vec![walk, idle]),
        ))
        .id();
    world.entity_mut(body).insert((
        SkinnedMesh::new(body, packed, p, n, idx),
        Collider::skinned(),
    ));
    if root_motion {
        world.entity_mut(body).insert(
            SplineTrack::new(
                Channel::Vector(keys(
                    Interpolation::Linear,
                    &[(0.0, at), (100.0, at + Vec3::new(0.0, 0.0, 120.0))],
                )),
                TrackTarget::Translation,
            )
            .in_clip("walk"),
        );
    }
    if reach {
        let circle: Vec<(f32, Vec3)> = (0..=8)
            .map(|k| {
                let t = k as f32 * 0.5;
                let a = std::f32::consts::TAU * k as f32 / 8.0;
                (
                    t,
                    Vec3::new(-0.3 + 0.1 * a.cos(), 1.25 + 0.12 * a.sin(), 0.33),
                )
            })
            .collect();
        let target = world
            .spawn((
                Name::new("hand target"),
                Transform::from_translation(circle[0].1),
                ChildOf(body),
                IkHandle {
                    skeleton: body,
                    bone: hand,
                    enabled: true,
                },
            ))
            .id();
        world.entity_mut(target).insert(SplineTrack::new(
            Channel::Vector(keys(Interpolation::CatmullRom, &circle)),
            TrackTarget::Translation,
        ));
    }
    body
}

fn slab(world: &mut World, name: &'static str, center: Vec3, half: Vec3) {
    let (p, idx) = box_mesh(half);
    let world_p: Vec<Vec3> = p.iter().map(|&v| v + center).collect();
    let mut e = world.spawn((
        Name::new(name),
        Transform::from_translation(center),
        RigidMesh {
            positions: p,
            normals: Vec::new(),
            indices: idx.clone(),
        },
    ));
    // Built-in boxes are never degenerate.
    if let Ok(c) = Collider::fixed(&world_p, &idx) {
        e.insert(c);
    }
}

/// An emitter at `at` pouring sideways (+x) and a little up, 400 particles a second.
fn emitter(world: &mut World, at: Vec3, seed: u32) {
    let params = EmitterParams {
        gravity: Vec3::new(0.0, -9.8, 0.0),
        radius: 0.02,
        initial_velocity: 1.5,
        spread_angle: 15.0,
        lifetime: 5.0,
        rate: 400.0,
        step_size: 1.0 / 120.0,
        seed,
        integrator: Default::default(),
    };
    // The parameters above are valid.
    if let Ok(system) = ParticleSystem::new(params) {
        world.spawn((
            Name::new("emitter"),
            Transform::from_translation(at)
                .with_rotation(Quat::from_rotation_z(-70f32.to_radians())),
            Emitter { system },
        ));
    }
}

/// A floor (top at y = 0) between two walls, and an emitter pouring onto it from 3 m.
pub fn waterfall(world: &mut World) {
    slab(
        world,
        "floor",
        Vec3::new(0.3, -0.1, 0.0),
        Vec3::new(1.5, 0.1, 3.0),
    );
    // Bounces are elastic, so the walls are taller than the drop: nothing escapes.
    slab(
        world,
        "wall west",
        Vec3::new(-1.1, 2.0, 0.0),
        Vec3::new(0.1, 2.0, 3.0),
    );
    slab(
        world,
        "wall east",
        Vec3::new(1.7, 2.0, 0.0),
        Vec3::new(0.1, 2.0, 3.0),
    );
    emitter(world, Vec3::new(-0.6, 3.0, 0.0), 5489);
}

/// The built-in default: the waterfall pours onto a human standing between the walls
/// (reaching for the circling target; no root motion).
pub fn default_scene(world: &mut World) {
    waterfall(world);
    human(world, Vec3::new(0.6, 0.0, 0.0), true, false);
}

/// `n` walking characters of 24 joints (about 2,000 vertices each) on a grid, phases
/// staggered: for performance work (no IK, no particles).
pub fn crowd(world: &mut World, n: usize) {
    let skeleton = character_skeleton(true);
    let (p, nrm, idx, weights) = character_body(&skeleton);
    let packed = PackedInfluences::from_sparse(&weights, 4).unwrap_or_default();
    let side = (n as f32).sqrt().ceil().max(1.0) as usize;
    for i in 0..n {
        let at = Vec3::new((i % side) as f32, 0.0, (i / side) as f32) * 1.5;
        let clip = character_clip(&skeleton, "walk", i as f32 * 0.137 % 1.0);
        let e = world
            .spawn((
                Name::new(format!("walker {i}")),
                Transform::from_translation(at),
                skeleton.clone(),
                SkeletonClips(vec![clip]),
            ))
            .id();
        world.entity_mut(e).insert(SkinnedMesh::new(
            e,
            packed.clone(),
            p.clone(),
            nrm.clone(),
            idx.clone(),
        ));
    }
}
