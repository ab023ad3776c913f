//! The example scenes, built by code: `human`, `waterfall`, `crowd`, `terrain` (the
//! human walking up a slope and a flight of stairs, feet planted, looking at a moving
//! target) and the built-in default (a human under a waterfall).

use bevy_ecs::hierarchy::ChildOf;
use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use std::sync::Arc;

use glam::{Affine3A, Quat, Vec3};
use tendon_core::particles::{EmitterParams, ParticleSystem};
use tendon_core::shapes::{box_mesh, ring_quads};
use tendon_core::skeleton::{Bone, JointLimits};
use tendon_core::skin::{BoneWeights, PackedInfluences};
use tendon_core::spline::{Interpolation, Spline};

use crate::collider::Collider;
use crate::ik::{IkHandle, IkSolver};
use crate::mesh::RigidMesh;
use crate::particles::Emitter;
use crate::skeleton::{Skeleton, SkeletonClip, SkeletonClips};
use crate::skin::SkinnedMesh;
use crate::tracks::{ActiveClip, Channel, Extrapolation, SplineTrack, TrackTarget};

/// The built-in scenes, by name.
pub const NAMES: [&str; 5] = ["default", "human", "waterfall", "crowd", "terrain"];

/// Why a scene could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// No scene has this name.
    #[error("unknown scene `{0}` (built-in scenes: default, human, waterfall, crowd, terrain)")]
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

/// The state machine of built-in scene `scene`'s characters, as text (the human's is
/// `assets/human-scene.states.json`, built in): what `--states` runs on it.
pub fn states(scene: &str) -> Option<&'static str> {
    match scene {
        "human" | "default" | "terrain" => {
            Some(include_str!("../../../assets/human-scene.states.json"))
        }
        _ => None,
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
        "terrain" => terrain(world),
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

/// The body's parts: each a chain of bones (each starting where the one before ends)
/// that one smooth surface follows, an anchor bone the chain's start blends into (the
/// clavicle for an arm, the hip for a leg), and its half-widths (across, front to
/// back) at fractions of the chain's length.
struct BodyPart {
    bones: &'static [&'static str],
    anchor: Option<&'static str>,
    profile: &'static [(f32, f32, f32)],
}

/// An arm's half-widths: shoulder, elbow, wrist, palm, fingertips.
const ARM: &[(f32, f32, f32)] = &[
    (0.0, 0.05, 0.05),
    (0.45, 0.04, 0.04),
    (0.55, 0.038, 0.038),
    (0.9, 0.03, 0.028),
    (1.0, 0.035, 0.018),
];

/// A leg's half-widths: thigh, knee, calf, ankle, heel, toes.
const LEG: &[(f32, f32, f32)] = &[
    (0.0, 0.08, 0.08),
    (0.42, 0.055, 0.055),
    (0.5, 0.05, 0.052),
    (0.85, 0.04, 0.042),
    (0.9, 0.045, 0.05),
    (1.0, 0.04, 0.03),
];

/// The mannequin: a trunk from the pelvis to the crown, two arms from the shoulders,
/// two legs from the hips. Arms and legs are surfaces of their own that start inside
/// the trunk, so hanging arms are not welded to the chest (which tore the old body when
/// the arm reached).
const BODY: [BodyPart; 5] = [
    BodyPart {
        bones: &["spine", "chest", "neck", "head"],
        anchor: None,
        // Pelvis, waist, chest, shoulders, neck, jaw, skull, crown (the spine is
        // 0-0.27 of the chain, the chest to 0.6, the neck to 0.73, the head on).
        profile: &[
            (0.0, 0.15, 0.105),
            (0.2, 0.13, 0.09),
            (0.4, 0.145, 0.1),
            (0.57, 0.165, 0.1),
            (0.63, 0.055, 0.05),
            (0.71, 0.048, 0.048),
            (0.77, 0.08, 0.09),
            (0.87, 0.1, 0.11),
            (0.95, 0.09, 0.1),
            (1.0, 0.055, 0.06),
        ],
    },
    BodyPart {
        bones: &["upper_arm_l", "forearm_l", "hand_l", "fingers_l"],
        anchor: Some("clavicle_l"),
        profile: ARM,
    },
    BodyPart {
        bones: &["upper_arm_r", "forearm_r", "hand_r", "fingers_r"],
        anchor: Some("clavicle_r"),
        profile: ARM,
    },
    BodyPart {
        bones: &["thigh_l", "shin_l", "foot_l", "toes_l"],
        anchor: Some("hip_l"),
        profile: LEG,
    },
    BodyPart {
        bones: &["thigh_r", "shin_r", "foot_r", "toes_r"],
        anchor: Some("hip_r"),
        profile: LEG,
    },
];

/// Vertices around each ring of the body.
const BODY_SEGMENTS: usize = 14;

/// Rings along each part, per metre of its length (more at the joints, below).
const BODY_RINGS_PER_METRE: f32 = 32.0;

/// A part's half-widths at fraction `t` of its length (linear between the profile's
/// stations).
fn profile_at(profile: &[(f32, f32, f32)], t: f32) -> (f32, f32) {
    let i = profile
        .partition_point(|p| p.0 <= t)
        .clamp(1, profile.len() - 1);
    let (a, b) = (profile[i - 1], profile[i]);
    let f = if b.0 > a.0 {
        ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a.1 + (b.1 - a.1) * f, a.2 + (b.2 - a.2) * f)
}

/// The body in the bind pose: one smooth surface per part (trunk, arms, legs; the bones a
/// skeleton lacks, such as fingers, are left out of their chain), each a sweep of
/// elliptical rings along its chain, closed by rounded caps: positions, normals,
/// triangles (skeleton-local) and bone weights. A ring takes its bone's weight, blended
/// smoothly with the next bone over a few centimetres around each joint (and with the
/// anchor at the chain's start), so joints bend like skin; every ring of a part is
/// weighted only to its chain, so no part drags another.
pub fn character_body(skeleton: &Skeleton) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>, BoneWeights) {
    let bones = &skeleton.rig.bones;
    let mut bind = vec![Affine3A::IDENTITY; bones.len()];
    skeleton.rig.bind_pose_into(&mut bind);
    let index = |name: &str| skeleton.names.iter().position(|n| n == name);
    let (mut p, mut n, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    let mut rows: Vec<Vec<(u32, f32)>> = Vec::new();
    for part in &BODY {
        let chain: Vec<usize> = part.bones.iter().filter_map(|b| index(b)).collect();
        let anchor = part.anchor.and_then(index);
        // The chain's polyline: each bone from its base to its tip.
        let mut points = Vec::new();
        for &b in &chain {
            let base = bind[b].transform_point3(Vec3::ZERO);
            if points.is_empty() {
                points.push(base);
            }
            points.push(base + bind[b].transform_vector3(bones[b].extent));
        }
        let lengths: Vec<f32> = points.windows(2).map(|w| (w[1] - w[0]).length()).collect();
        let total: f32 = lengths.iter().sum();
        if chain.is_empty() || total.is_nan() || total <= 1e-4 {
            continue;
        }
        // Where each joint lies along the chain.
        let joints: Vec<f32> = lengths
            .iter()
            .scan(0.0, |acc, l| {
                *acc += l;
                Some(*acc)
            })
            .collect();
        let at = |s: f32| {
            let mut start = 0.0;
            for (k, &l) in lengths.iter().enumerate() {
                if s <= start + l || k + 1 == lengths.len() {
                    let f = if l > 0.0 {
                        ((s - start) / l).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    return (k, points[k] + (points[k + 1] - points[k]) * f);
                }
                start += l;
            }
            (0, points[0])
        };
        // The tangent at `s`: the segment's, turned smoothly into the next one's near a
        // joint (so a bent chain, such as an ankle, sweeps round the corner).
        let blend = 0.05f32;
        let tangent = |s: f32| {
            let dir = |k: usize| (points[k + 1] - points[k]).normalize_or(Vec3::Y);
            let (k, _) = at(s);
            let mut t = dir(k);
            if k + 1 < lengths.len() && s > joints[k] - blend {
                let f = ((s - (joints[k] - blend)) / (2.0 * blend)).clamp(0.0, 1.0);
                t = t.lerp(dir(k + 1), f * 0.5);
            }
            if k > 0 && s < joints[k - 1] + blend {
                let f = ((joints[k - 1] + blend - s) / (2.0 * blend)).clamp(0.0, 1.0);
                t = t.lerp(dir(k - 1), f * 0.5);
            }
            t.normalize_or(Vec3::Y)
        };
        // The weights at `s`: the bone there, blended with its neighbour (or the
        // anchor) within `blend` of a joint: the share of the bone past the joint rises
        // smoothly from 0 to 1 across the window, half-and-half at the joint.
        let smooth = |x: f32| {
            let x = x.clamp(0.0, 1.0);
            x * x * (3.0 - 2.0 * x)
        };
        let weights = |s: f32| -> Vec<(u32, f32)> {
            let (k, _) = at(s);
            let own = chain[k] as u32;
            if k + 1 < chain.len() && s > joints[k] - blend {
                let g = smooth((s - (joints[k] - blend)) / (2.0 * blend));
                return vec![(own, 1.0 - g), (chain[k + 1] as u32, g)];
            }
            let start = if k == 0 { 0.0 } else { joints[k - 1] };
            let previous = if k == 0 { anchor } else { Some(chain[k - 1]) };
            match previous {
                Some(prev) if s < start + blend => {
                    let g = smooth((s - (start - blend)) / (2.0 * blend));
                    vec![(own, g), (prev as u32, 1.0 - g)]
                }
                _ => vec![(own, 1.0)],
            }
        };
        // Ring stations: evenly along the chain, plus a cap at each end.
        let rings = ((total * BODY_RINGS_PER_METRE).ceil() as usize).max(4);
        let mut stations: Vec<(f32, f32, f32)> = Vec::new(); // (s, radius scale, shift)
        let (r0, rz0) = profile_at(part.profile, 0.0);
        let (r1, rz1) = profile_at(part.profile, 1.0);
        let (cap0, cap1) = (r0.min(rz0), r1.min(rz1));
        for c in (1..4).rev() {
            let a = c as f32 / 4.0 * std::f32::consts::FRAC_PI_2;
            stations.push((0.0, a.cos(), -cap0 * a.sin()));
        }
        for r in 0..=rings {
            stations.push((total * r as f32 / rings as f32, 1.0, 0.0));
        }
        for c in 1..4 {
            let a = c as f32 / 4.0 * std::f32::consts::FRAC_PI_2;
            stations.push((total, a.cos(), cap1 * a.sin()));
        }
        let first = p.len() as u32;
        for &(s, scale, shift) in &stations {
            let (_, centre) = at(s);
            let t = tangent(s);
            let side = (Vec3::X - t * t.dot(Vec3::X)).normalize_or(Vec3::Z);
            let up = t.cross(side);
            let (rx, rz) = profile_at(part.profile, s / total);
            let c = centre + t * shift;
            let w = weights(s);
            for k in 0..BODY_SEGMENTS {
                let a = k as f32 / BODY_SEGMENTS as f32 * std::f32::consts::TAU;
                let (sin, cos) = a.sin_cos();
                p.push(c + side * (rx * scale * cos) + up * (rz * scale * sin));
                // The ellipse's outward normal, leaning along the chain on the caps.
                let around = (side * (cos / rx) + up * (sin / rz)).normalize_or(side);
                let lean = if shift == 0.0 {
                    0.0
                } else {
                    shift.signum() * (1.0 - scale * scale).max(0.0).sqrt()
                };
                n.push((around * scale.max(0.05) + t * lean).normalize_or(around));
                rows.push(w.clone());
            }
        }
        // Quads between consecutive rings, then a fan to a pole at each end.
        let ring = |i: usize, k: usize| first + (i * BODY_SEGMENTS + k % BODY_SEGMENTS) as u32;
        let segments = BODY_SEGMENTS as u32;
        for [a, b, c, d] in ring_quads(first, stations.len() as u32, segments) {
            // Counter-clockwise seen from outside.
            idx.extend_from_slice(&[a, b, c, b, d, c]);
        }
        for (end, station, sign) in [
            (0usize, stations[0], -1.0f32),
            (stations.len() - 1, stations[stations.len() - 1], 1.0),
        ] {
            let (s, _, _) = station;
            let t = tangent(s);
            let (_, centre) = at(s);
            let cap = if end == 0 { cap0 } else { cap1 };
            let pole = p.len() as u32;
            p.push(centre + t * (sign * cap));
            n.push(t * sign);
            rows.push(weights(s));
            for k in 0..BODY_SEGMENTS {
                let (a, b) = (ring(end, k), ring(end, k + 1));
                if end == 0 {
                    idx.extend_from_slice(&[pole, b, a]);
                } else {
                    idx.extend_from_slice(&[pole, a, b]);
                }
            }
        }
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

/// How fast the human's walk carries him, metres a second.
pub const WALK_SPEED: f32 = 1.2;

/// Spawns a character at `at`: skeleton, skinned body (weights from bone radii, a
/// skinned collider), both clips; with `reach`, an IK handle pulling the right hand to
/// a target circling in front of the chest; with `root_motion`, the walk clip also
/// carries it forward at 1.2 m/s. Returns the character's entity.
pub fn human(world: &mut World, at: Vec3, reach: bool, root_motion: bool) -> Entity {
    let skeleton = character_skeleton(false);
    let (p, n, idx, weights) = character_body(&skeleton);
    let packed = PackedInfluences::from_sparse(&weights, 4).unwrap_or_default();
    let walk = character_clip(&skeleton, "walk", 0.0);
    let cycle = walk.length;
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
        // One walk cycle's stride, repeated with offset: he walks on for as long as the
        // clock runs, and the timeline spans the cycle, not a long straight track.
        let stride = WALK_SPEED * cycle;
        world.entity_mut(body).insert(
            SplineTrack::new(
                Channel::Vector(keys(
                    Interpolation::Linear,
                    &[(0.0, at), (cycle, at + Vec3::new(0.0, 0.0, stride))],
                )),
                TrackTarget::Translation,
            )
            .in_clip("walk")
            .extrapolated(Extrapolation::CycleWithOffset),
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
    tilted_slab(world, name, center, half, Quat::IDENTITY);
}

/// A box of half-extents `half` at `center`, turned by `turn`: drawn and collided with.
fn tilted_slab(world: &mut World, name: &'static str, center: Vec3, half: Vec3, turn: Quat) {
    let (p, idx) = box_mesh(half);
    let world_p: Vec<Vec3> = p.iter().map(|&v| turn * v + center).collect();
    let mut e = world.spawn((
        Name::new(name),
        Transform::from_translation(center).with_rotation(turn),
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

/// The terrain walk: flat ground, a slope rising 8° over 4 m, a landing, five steps of
/// 0.14 m up, and a top landing. The human walks up it by root motion (1.2 m/s), his
/// body carried on the ground ([`GroundFollow`](crate::GroundFollow)), each foot planted on the slope or its
/// step ([`FootPlacement`](crate::FootPlacement)), his head turning to a target that moves ahead of him
/// ([`LookAt`](crate::LookAt)).
pub fn terrain(world: &mut World) {
    use crate::limbs::{FootPlacement, GroundFollow, JointRef, LookAt};
    let rise = 8f32.to_radians();
    let slope_len = 4.0;
    let top = slope_len * rise.tan();
    slab(
        world,
        "ground",
        Vec3::new(0.0, -0.1, -1.0),
        Vec3::new(2.0, 0.1, 2.0),
    );
    // The ramp's top face runs from (z = 1, y = 0) to (z = 5, y = top).
    let along = slope_len / rise.cos();
    let mid = Vec3::new(0.0, top / 2.0, 1.0 + slope_len / 2.0);
    let down = Quat::from_rotation_x(-rise) * Vec3::new(0.0, -0.1, 0.0);
    tilted_slab(
        world,
        "slope",
        mid + down,
        Vec3::new(2.0, 0.1, along / 2.0 + 0.02),
        Quat::from_rotation_x(-rise),
    );
    slab(
        world,
        "landing",
        Vec3::new(0.0, top - 0.1, 5.75),
        Vec3::new(2.0, 0.1, 0.75),
    );
    let (step_h, step_d) = (0.14, 0.35);
    for k in 0..5 {
        let y = top + step_h * (k + 1) as f32;
        let z = 6.5 + step_d * (k as f32 + 0.5);
        let names = ["step 1", "step 2", "step 3", "step 4", "step 5"];
        slab(
            world,
            names[k],
            Vec3::new(0.0, y / 2.0, z),
            Vec3::new(2.0, y / 2.0, step_d / 2.0),
        );
    }
    let summit = top + step_h * 5.0;
    slab(
        world,
        "top landing",
        Vec3::new(0.0, summit / 2.0, 10.75),
        Vec3::new(2.0, summit / 2.0, 2.5),
    );

    let body = human(world, Vec3::new(0.0, 0.0, -1.5), false, true);
    world.entity_mut(body).insert((
        GroundFollow::new(0.3, 0.15),
        FootPlacement::new(
            vec![JointRef::from("foot_l"), JointRef::from("foot_r")],
            1.8,
        ),
    ));
    // Ahead of him, sweeping side to side at head height, rising with the ground.
    let path: Vec<(f32, Vec3)> = (0..=24)
        .map(|k| {
            let t = k as f32 * 0.5;
            let z = -1.5 + WALK_SPEED * t + 2.5;
            let ground = ((z - 1.0) / slope_len).clamp(0.0, 1.0) * top
                + ((z - 6.5) / (5.0 * step_d)).clamp(0.0, 1.0) * 5.0 * step_h;
            (
                t,
                Vec3::new(
                    1.2 * (t * 0.9).sin(),
                    ground + 1.5 + 0.3 * (t * 1.7).sin(),
                    z,
                ),
            )
        })
        .collect();
    let target = world
        .spawn((
            Name::new("look-at target"),
            Transform::from_translation(path[0].1),
            SplineTrack::new(
                Channel::Vector(keys(Interpolation::CatmullRom, &path)),
                TrackTarget::Translation,
            ),
        ))
        .id();
    let neck = ["chest", "neck", "head"].map(JointRef::from).to_vec();
    let mut look = LookAt::new(body, neck, target);
    look.weights = vec![0.25, 0.5, 1.0];
    look.offset = Vec3::new(0.0, 0.1, 0.08);
    world.spawn((Name::new("look-at"), look));
}

/// `n` walking characters of 24 joints (2,474 vertices each) on a grid, phases
/// staggered: for performance work (no IK, no particles).
pub fn crowd(world: &mut World, n: usize) {
    let skeleton = character_skeleton(true);
    let (p, nrm, idx, weights) = character_body(&skeleton);
    // One body shared by every walker, as instances of a loaded model share theirs.
    let packed = Arc::new(PackedInfluences::from_sparse(&weights, 4).unwrap_or_default());
    let (p, nrm): (Arc<[Vec3]>, Arc<[Vec3]>) = (p.into(), nrm.into());
    let idx: Arc<[u32]> = idx.into();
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
