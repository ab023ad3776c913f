//! Retargeting between generated humanoid rigs: a rig onto itself and onto renamed,
//! scaled, re-posed and re-chained copies; feet fixed up by IK; bad maps refused.

use std::f32::consts::{FRAC_1_SQRT_2, PI};

use tendon_core::animation::{Clip, JointCurve, JointTrack, SamplingCache, SamplingJob};
use tendon_core::glam::{Affine3A, Quat, Vec3};
use tendon_core::retarget::{BoneMap, RetargetError, RetargetOptions, Retargeter};
use tendon_core::skeleton::{JointRig, LocalToModelJob, NO_PARENT, Transform};
use tendon_core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline};

/// Naming conventions for the generated humanoid.
#[derive(Clone, Copy)]
enum Names {
    Mixamo,
    Unreal,
}

/// How the humanoid is built.
#[derive(Clone, Copy)]
struct Build {
    names: Names,
    /// Uniform size.
    size: f32,
    /// Arms hang 45° down at rest instead of out (an A-pose).
    arms_down: bool,
    /// Every joint's axes turned about anyhow (the same shape, other local axes).
    rolled: bool,
    /// Spine joints between the hips and the chest (1, 2 or 3).
    spine: usize,
    /// Leg length over the standard's.
    legs: f32,
}

const STANDARD: Build = Build {
    names: Names::Mixamo,
    size: 1.0,
    arms_down: false,
    rolled: false,
    spine: 2,
    legs: 1.0,
};

/// A humanoid: hips 1 m up (times the size), the spine to the chest, neck and head;
/// per side a shoulder, upper arm, forearm and hand, a thigh, shin, foot and toe. +y is
/// up, +z forward, the character's left +x.
fn humanoid(b: Build) -> JointRig {
    let mut names = Vec::new();
    let mut parents = Vec::new();
    let mut positions: Vec<Vec3> = Vec::new();
    let mut add = |name: String, parent: Option<usize>, at: Vec3| {
        names.push(name);
        parents.push(parent.map_or(NO_PARENT, |p| p as u32));
        positions.push(at * b.size);
        positions.len() - 1
    };
    let n = |mixamo: &str, unreal: &str| match b.names {
        Names::Mixamo => format!("mixamorig:{mixamo}"),
        Names::Unreal => unreal.to_owned(),
    };
    let leg_top = 0.95 * b.legs;
    let hips = add(
        n("Hips", "pelvis"),
        None,
        Vec3::new(0.0, leg_top + 0.05, 0.0),
    );
    let mut top = hips;
    let spine_height = 0.45;
    for i in 0..b.spine {
        let y = leg_top + 0.05 + spine_height * (i + 1) as f32 / (b.spine + 1) as f32;
        let (m, u) = match i {
            0 => ("Spine".to_owned(), "spine_01".to_owned()),
            k => (format!("Spine{k}"), format!("spine_0{}", k + 1)),
        };
        top = add(n(&m, &u), Some(top), Vec3::new(0.0, y, 0.0));
    }
    let chest_y = leg_top + 0.05 + spine_height;
    let chest = add(
        n("Chest", "spine_top"),
        Some(top),
        Vec3::new(0.0, chest_y, 0.0),
    );
    let neck = add(
        n("Neck", "neck_01"),
        Some(chest),
        Vec3::new(0.0, chest_y + 0.15, 0.0),
    );
    add(
        n("Head", "head"),
        Some(neck),
        Vec3::new(0.0, chest_y + 0.25, 0.0),
    );
    for (x, m, u) in [(1.0f32, "Left", "l"), (-1.0, "Right", "r")] {
        let arm = |d: f32| {
            if b.arms_down {
                Vec3::new(x * d * FRAC_1_SQRT_2, chest_y - d * FRAC_1_SQRT_2, 0.0)
            } else {
                Vec3::new(x * d, chest_y, 0.0)
            }
        };
        let sh = add(
            n(&format!("{m}Shoulder"), &format!("clavicle_{u}")),
            Some(chest),
            Vec3::new(x * 0.05, chest_y, 0.0),
        );
        let ua = add(
            n(&format!("{m}Arm"), &format!("upperarm_{u}")),
            Some(sh),
            arm(0.18),
        );
        let fa = add(
            n(&format!("{m}ForeArm"), &format!("lowerarm_{u}")),
            Some(ua),
            arm(0.46),
        );
        add(
            n(&format!("{m}Hand"), &format!("hand_{u}")),
            Some(fa),
            arm(0.72),
        );
        let th = add(
            n(&format!("{m}UpLeg"), &format!("thigh_{u}")),
            Some(hips),
            Vec3::new(x * 0.1, leg_top, 0.0),
        );
        let sn = add(
            n(&format!("{m}Leg"), &format!("calf_{u}")),
            Some(th),
            Vec3::new(x * 0.1, leg_top * 0.5, 0.01),
        );
        let ft = add(
            n(&format!("{m}Foot"), &format!("foot_{u}")),
            Some(sn),
            Vec3::new(x * 0.1, 0.08, 0.0),
        );
        add(
            n(&format!("{m}ToeBase"), &format!("ball_{u}")),
            Some(ft),
            Vec3::new(x * 0.1, 0.02, 0.12),
        );
    }
    // Locals from model positions and axes: the standard's axes are the identity, a
    // rolled rig's are turned anyhow.
    let axes: Vec<Quat> = (0..names.len())
        .map(|j| {
            if b.rolled {
                Quat::from_axis_angle(
                    Vec3::new((j as f32).sin(), 1.0, (j as f32 * 0.7).cos()).normalize(),
                    0.4 + j as f32 * 0.9,
                )
            } else {
                Quat::IDENTITY
            }
        })
        .collect();
    let rest = (0..names.len())
        .map(|j| match parents[j] {
            NO_PARENT => Transform {
                translation: positions[j],
                rotation: axes[j],
                scale: Vec3::ONE,
            },
            p => {
                let p = p as usize;
                let inv = axes[p].conjugate();
                Transform {
                    translation: inv * (positions[j] - positions[p]),
                    rotation: (inv * axes[j]).normalize(),
                    scale: Vec3::ONE,
                }
            }
        })
        .collect();
    JointRig {
        names,
        parents,
        rest,
    }
}

/// A second of motion on `rig`: every joint swinging about its own axis, the hips
/// walking forward and bobbing; 21 keys.
fn motion(rig: &JointRig) -> Clip {
    let keys: Vec<f32> = (0..=20).map(|k| k as f32 / 20.0).collect();
    let mut tracks = Vec::new();
    for j in 0..rig.len() {
        let axis = Vec3::new(1.0, (j as f32 * 1.3).sin(), (j as f32 * 0.4).cos()).normalize();
        let knots: Vec<(f32, Quat)> = keys
            .iter()
            .map(|&t| {
                let a = 0.35 * (2.0 * PI * t + j as f32).sin();
                (
                    t,
                    (rig.rest[j].rotation * Quat::from_axis_angle(axis, a)).normalize(),
                )
            })
            .collect();
        tracks.push(JointTrack {
            joint: j as u32,
            curve: JointCurve::Rotation(
                QuatSpline::from_knots(QuatInterpolation::Slerp, &knots).unwrap(),
            ),
        });
    }
    let hips: Vec<(f32, Vec3)> = keys
        .iter()
        .map(|&t| {
            let r = rig.rest[0].translation;
            (t, r + Vec3::new(0.0, 0.03 * (4.0 * PI * t).sin(), 0.8 * t))
        })
        .collect();
    tracks.push(JointTrack {
        joint: 0,
        curve: JointCurve::Translation(Spline::from_knots(Interpolation::Linear, &hips).unwrap()),
    });
    Clip::new("walk", tracks)
}

fn sample(rig: &JointRig, clip: &Clip, t: f32) -> Vec<Transform> {
    let mut out = rig.rest.clone();
    SamplingJob {
        clip,
        time: t,
        cache: &mut SamplingCache::default(),
        rest: &rig.rest,
        out: &mut out,
    }
    .run()
    .unwrap();
    out
}

fn models(rig: &JointRig, pose: &[Transform]) -> Vec<Affine3A> {
    let locals: Vec<Affine3A> = pose.iter().map(Transform::to_affine).collect();
    let mut m = vec![Affine3A::IDENTITY; rig.len()];
    LocalToModelJob {
        parents: &rig.parents,
        locals: &locals,
        root: Affine3A::IDENTITY,
        models: &mut m,
    }
    .run()
    .unwrap();
    m
}

fn retarget(source: &JointRig, target: &JointRig, options: RetargetOptions) -> Retargeter {
    let map = BoneMap::new(source, target, &[]).unwrap();
    Retargeter::new(source, target, map, options).unwrap()
}

/// The angle between two rotations, well conditioned near zero (unlike `acos` of
/// their dot product).
fn angle(a: Quat, b: Quat) -> f32 {
    let d = a.conjugate() * b;
    2.0 * Vec3::new(d.x, d.y, d.z).length().min(1.0).asin()
}

const TIMES: [f32; 6] = [0.0, 0.13, 0.37, 0.5, 0.71, 0.96];

#[test]
fn a_rig_onto_itself_and_onto_a_renamed_copy_gives_its_own_motion_back() {
    let source = humanoid(STANDARD);
    let clip = motion(&source);
    for target in [
        source.clone(),
        humanoid(Build {
            names: Names::Unreal,
            ..STANDARD
        }),
    ] {
        let r = retarget(&source, &target, RetargetOptions::default());
        assert!(
            r.map().unmapped_target().is_empty(),
            "unmapped: {:?}",
            r.map()
                .unmapped_target()
                .iter()
                .map(|&j| &target.names[j as usize])
                .collect::<Vec<_>>()
        );
        for t in TIMES {
            let pose = sample(&source, &clip, t);
            let mut out = target.rest.clone();
            r.run(&pose, &mut out).unwrap();
            let (a, b) = (models(&source, &pose), models(&target, &out));
            assert_eq!(a.len(), b.len());
            for (j, (a, b)) in a.iter().zip(&b).enumerate() {
                let d = Vec3::from(a.translation).distance(b.translation.into());
                assert!(d < 1e-6, "{} at {t}: {d}", target.names[j]);
                assert!(
                    a.matrix3.abs_diff_eq(b.matrix3, 1e-6),
                    "{} at {t}",
                    target.names[j]
                );
            }
        }
        // Baked into a clip, it samples the same at its keys.
        let baked = r.bake(&clip, "walk").unwrap();
        assert_eq!(baked.name(), "walk");
        assert!((baked.duration() - clip.duration()).abs() < 1e-6);
        for t in [0.25, 0.5, 1.0] {
            let a = models(&source, &sample(&source, &clip, t));
            let b = models(&target, &sample(&target, &baked, t));
            for (a, b) in a.iter().zip(&b) {
                assert!(Vec3::from(a.translation).distance(b.translation.into()) < 1e-5);
            }
        }
    }
}

#[test]
fn a_scaled_copy_turns_alike_and_travels_scaled() {
    let source = humanoid(STANDARD);
    let clip = motion(&source);
    let target = humanoid(Build {
        size: 1.5,
        ..STANDARD
    });
    let r = retarget(&source, &target, RetargetOptions::default());
    assert!((r.scale().0 - 1.5).abs() < 1e-5 && (r.scale().1 - 1.5).abs() < 1e-5);
    for t in TIMES {
        let pose = sample(&source, &clip, t);
        let mut out = target.rest.clone();
        r.run(&pose, &mut out).unwrap();
        for (j, (a, b)) in pose.iter().zip(&out).enumerate() {
            assert!(angle(a.rotation, b.rotation) < 1e-5, "{}", target.names[j]);
        }
        let moved = pose[0].translation - source.rest[0].translation;
        let moved_t = out[0].translation - target.rest[0].translation;
        assert!(moved_t.distance(moved * 1.5) < 1e-5, "{moved_t} vs {moved}");
    }
}

/// Each mapped bone's direction (joint to its first child) in the character's space.
fn directions(rig: &JointRig, pose: &[Transform]) -> Vec<Option<Vec3>> {
    let m = models(rig, pose);
    (0..rig.len())
        .map(|j| {
            (j + 1..rig.len())
                .find(|&c| rig.parents[c] == j as u32)
                .map(|c| (Vec3::from(m[c].translation) - Vec3::from(m[j].translation)).normalize())
        })
        .collect()
}

#[test]
fn another_rest_pose_and_other_axes_still_point_each_bone_where_its_source_points() {
    let source = humanoid(STANDARD);
    let clip = motion(&source);
    let target = humanoid(Build {
        names: Names::Unreal,
        arms_down: true,
        rolled: true,
        ..STANDARD
    });
    let r = retarget(&source, &target, RetargetOptions::default());
    let mut worst = 0.0f32;
    for t in TIMES {
        let pose = sample(&source, &clip, t);
        let mut out = target.rest.clone();
        r.run(&pose, &mut out).unwrap();
        let (ds, dt) = (directions(&source, &pose), directions(&target, &out));
        for j in 0..target.len() {
            let (Some(a), Some(b)) = (ds[j], dt[j]) else {
                continue;
            };
            // The legs are fixed up by IK (same proportions: a no-op here too).
            worst = worst.max(a.angle_between(b));
        }
    }
    assert!(
        worst < 0.5f32.to_radians(),
        "worst {} degrees",
        worst.to_degrees()
    );
}

#[test]
fn a_spine_of_another_length_ends_pointing_as_the_source_chain_ends() {
    let source = humanoid(STANDARD);
    let clip = motion(&source);
    for spine in [1, 3] {
        let target = humanoid(Build {
            names: Names::Unreal,
            spine,
            ..STANDARD
        });
        let r = retarget(&source, &target, RetargetOptions::default());
        assert!(r.map().unmapped_target().is_empty(), "spine of {spine}");
        let (cs, ct) = (
            source
                .names
                .iter()
                .position(|n| n == "mixamorig:Chest")
                .unwrap(),
            target.names.iter().position(|n| n == "spine_top").unwrap(),
        );
        for t in TIMES {
            let pose = sample(&source, &clip, t);
            let mut out = target.rest.clone();
            r.run(&pose, &mut out).unwrap();
            // The chain's end: the chest's direction to the neck, and the neck's to
            // the head above it.
            let (ds, dt) = (directions(&source, &pose), directions(&target, &out));
            for (s, t_) in [(cs, ct), (cs + 1, ct + 1)] {
                let a = ds[s].unwrap().angle_between(dt[t_].unwrap());
                assert!(
                    a < 1f32.to_radians(),
                    "spine {spine} at {t}: {} degrees",
                    a.to_degrees()
                );
            }
        }
    }
}

#[test]
fn feet_go_where_the_sources_go_scaled_on_longer_legs() {
    let source = humanoid(STANDARD);
    let clip = motion(&source);
    let target = humanoid(Build {
        legs: 1.3,
        ..STANDARD
    });
    let feet = |rig: &JointRig| {
        ["mixamorig:LeftFoot", "mixamorig:RightFoot"]
            .map(|f| rig.names.iter().position(|n| n == f).unwrap())
    };
    let with = retarget(&source, &target, RetargetOptions::default());
    let without = retarget(
        &source,
        &target,
        RetargetOptions {
            feet: false,
            ..RetargetOptions::default()
        },
    );
    let (h, v) = with.scale();
    let (rs, rt) = (models(&source, &source.rest), models(&target, &target.rest));
    let mut worst = (0.0f32, 0.0f32);
    for t in TIMES {
        let pose = sample(&source, &clip, t);
        let ms = models(&source, &pose);
        for (k, r) in [&with, &without].into_iter().enumerate() {
            let mut out = target.rest.clone();
            r.run(&pose, &mut out).unwrap();
            let mt = models(&target, &out);
            for (fs, ft) in feet(&source).into_iter().zip(feet(&target)) {
                let d = Vec3::from(ms[fs].translation) - Vec3::from(rs[fs].translation);
                let goal = Vec3::from(rt[ft].translation) + Vec3::new(d.x * h, d.y * v, d.z * h);
                let miss = goal.distance(mt[ft].translation.into());
                if k == 0 {
                    worst.0 = worst.0.max(miss);
                } else {
                    worst.1 = worst.1.max(miss);
                }
            }
        }
    }
    // Within 1 cm with the fix-up; the FK pass alone slides by more.
    assert!(worst.0 < 0.01, "with IK: {}", worst.0);
    assert!(worst.1 > 0.02, "without IK: {}", worst.1);
}

#[test]
fn bad_maps_are_refused_by_name_and_unmapped_joints_keep_their_pose() {
    let source = humanoid(STANDARD);
    let strangers = JointRig {
        names: vec!["alpha".into(), "beta".into()],
        parents: vec![NO_PARENT, 0],
        rest: vec![Transform::IDENTITY, Transform::from_translation(Vec3::Y)],
    };
    let e = BoneMap::new(&source, &strangers, &[]).unwrap_err();
    assert!(matches!(e, RetargetError::NothingInCommon { .. }), "{e}");
    assert!(e.to_string().contains("alpha, beta"), "{e}");
    let e = BoneMap::new(
        &source,
        &source,
        &[("Tail".into(), Some("mixamorig:Hips".into()))],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "the map names target joint 'Tail', which the target rig does not have"
    );
    let e = BoneMap::new(
        &source,
        &source,
        &[("mixamorig:Hips".into(), Some("mixamorig:Toe".into()))],
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("source joint 'mixamorig:Toe'"),
        "{e}"
    );
    // Hips from the head and the head from the hips: upside down.
    let e = BoneMap::new(
        &source,
        &source,
        &[
            ("mixamorig:Hips".into(), Some("mixamorig:Head".into())),
            ("mixamorig:Head".into(), Some("mixamorig:Hips".into())),
        ],
    )
    .unwrap_err();
    assert!(matches!(e, RetargetError::Inverted { .. }), "{e}");
    // An arm left out by the map keeps the target's pose (rest) in its own space.
    let arm = "mixamorig:LeftForeArm";
    let map = BoneMap::new(&source, &source, &[(arm.into(), None)]).unwrap();
    let j = source.names.iter().position(|n| n == arm).unwrap();
    assert_eq!(map.unmapped_target(), vec![j as u32]);
    let r = Retargeter::new(&source, &source, map, RetargetOptions::default()).unwrap();
    let pose = sample(&source, &motion(&source), 0.4);
    let mut out = source.rest.clone();
    r.run(&pose, &mut out).unwrap();
    assert_eq!(out[j].rotation, source.rest[j].rotation);
    // Poses of the wrong length are refused.
    assert!(r.run(&pose[1..], &mut out).is_err());
}
