//! Forward and inverse kinematics: FK through both joint models, the analytic IK
//! gradient against finite differences on random skeletons, both IK solvers on
//! reachable, unreachable and limited problems, and bad input.

#![allow(clippy::needless_range_loop)] // index loops mirror the maths (bone b, axis a)
use proptest::prelude::*;
use tendon_core::glam::{Affine3A, Quat, Vec3};
use tendon_core::skeleton::{
    BoneRig, IkWorkspace, JointLimits, JointRig, LmOptions, LocalToModelJob, NO_PARENT,
    SkeletonError, Transform,
};

/// A deterministic random skeleton: each bone's parent is an earlier bone.
fn random_skeleton(seed: u64, bones: usize, handles: usize) -> BoneRig {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
    };
    let mut s = BoneRig {
        base: Vec3::new(rnd(), rnd(), rnd()),
        base_offset: Vec3::new(rnd(), rnd(), rnd()) * 0.3,
        ..Default::default()
    };
    for i in 0..bones {
        let parent = if i == 0 {
            None
        } else {
            Some(((rnd() * 0.5 + 0.5) * i as f32).min(i as f32 - 1.0) as u32)
        };
        let b = s
            .add_bone(parent, Vec3::new(rnd(), rnd() + 1.2, rnd()) * 0.5)
            .unwrap();
        s.bones[b as usize].roll = rnd() * 90.0;
        s.bones[b as usize].pose = Vec3::new(rnd(), rnd(), rnd()) * 60.0;
    }
    for _ in 0..handles {
        let bone = ((rnd() * 0.5 + 0.5) * bones as f32).min(bones as f32 - 1.0) as u32;
        s.add_handle(bone, Vec3::new(rnd(), rnd() + 1.0, rnd()) * 1.5)
            .unwrap();
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn gradient_matches_finite_differences(seed in 0u64..1_000_000, bones in 1usize..12, handles in 1usize..4) {
        let s = random_skeleton(seed, bones, handles);
        let g = s.gradient_in_current_pose();
        // Central differences in f64-like precision: perturb by h degrees, convert to radians.
        let h = 1e-2f32;
        for b in 0..bones {
            for a in 0..3 {
                let mut plus = s.clone();
                let mut minus = s.clone();
                plus.bones[b].pose[a] += h;
                minus.bones[b].pose[a] -= h;
                let fd = (plus.ik_energy() - minus.ik_energy()) / (2.0 * h.to_radians());
                let an = g[b][a];
                prop_assert!((fd - an).abs() <= 2e-2 * (1.0 + an.abs()), "bone {} axis {}: analytic {} fd {}", b, a, an, fd);
            }
        }
    }

    #[test]
    fn the_bone_model_maps_onto_a_joint_rig_exactly(seed in 0u64..1_000_000, bones in 1usize..20) {
        // One skeleton model: a Scotty3D rig as a joint rig (rest = its current pose)
        // poses to the same bits through the joint rig's FK.
        let s = random_skeleton(seed, bones, 0);
        let rig = s.joint_rig(&[]);
        prop_assert!(rig.validate().is_ok());
        let mut direct = vec![Affine3A::IDENTITY; bones];
        s.current_pose_into(&mut direct);
        let mut locals = vec![Affine3A::IDENTITY; bones];
        let mut models = vec![Affine3A::IDENTITY; bones];
        rig.model_transforms_into(&rig.rest_pose(), Affine3A::IDENTITY, &mut locals, &mut models).unwrap();
        for (a, b) in direct.iter().zip(&models) {
            prop_assert_eq!(a.to_cols_array().map(f32::to_bits), b.to_cols_array().map(f32::to_bits));
        }
    }

    #[test]
    fn bone_model_fk_is_bit_identical_to_the_job(seed in 0u64..1_000_000, bones in 1usize..20) {
        // The ECS poses skeletons through the job, IK through the one-pass FK: they
        // must agree exactly, or a pose would depend on which one ran.
        let mut s = random_skeleton(seed, bones, 0);
        s.base_offset = Vec3::new(0.25, -0.5, 0.125);
        let mut direct = vec![Affine3A::IDENTITY; bones];
        s.current_pose_into(&mut direct);
        let mut locals = vec![Affine3A::IDENTITY; bones];
        s.current_locals_into(&mut locals);
        let mut parents = vec![0; bones];
        s.parents_into(&mut parents);
        let mut models = vec![Affine3A::IDENTITY; bones];
        LocalToModelJob { parents: &parents, locals: &locals, root: Affine3A::IDENTITY, models: &mut models }.run().unwrap();
        for (a, b) in direct.iter().zip(&models) {
            prop_assert_eq!(a.to_cols_array().map(f32::to_bits), b.to_cols_array().map(f32::to_bits));
        }
    }

    #[test]
    fn fk_of_trs_locals_equals_fk_of_their_matrices_bit_for_bit(seed in 0u64..1_000_000, bones in 1usize..20) {
        // The job composes a TRS pose as it reads it; the result must be what the
        // matrices made first give, to the bit (the ECS's FK relies on it).
        let s = random_skeleton(seed, bones, 0);
        let parents = s.parents();
        let mut trs = vec![Transform::IDENTITY; bones];
        s.current_local_pose_into(&mut trs);
        for (i, t) in trs.iter_mut().enumerate() {
            t.scale = Vec3::new(1.0 + 0.1 * i as f32, 0.7, 1.3);
        }
        let matrices: Vec<Affine3A> = trs.iter().map(Transform::to_affine).collect();
        let root = Affine3A::from_translation(Vec3::new(0.5, -2.0, 3.0));
        let (mut a, mut b) = (vec![Affine3A::IDENTITY; bones], vec![Affine3A::IDENTITY; bones]);
        LocalToModelJob { parents: &parents, locals: &trs, root, models: &mut a }.run().unwrap();
        LocalToModelJob { parents: &parents, locals: &matrices, root, models: &mut b }.run().unwrap();
        for (x, y) in a.iter().zip(&b) {
            prop_assert_eq!(x.to_cols_array().map(f32::to_bits), y.to_cols_array().map(f32::to_bits));
        }
        // Out of order is refused for either kind of local.
        if bones > 1 {
            let mut bad = parents.clone();
            bad[0] = 1;
            let refused = LocalToModelJob { parents: &bad, locals: &trs, root, models: &mut a }.run();
            prop_assert!(refused.is_err());
        }
    }

    #[test]
    fn bone_model_fk_equals_local_to_model_job(seed in 0u64..1_000_000, bones in 1usize..20) {
        let s = random_skeleton(seed, bones, 0);
        let mut direct = vec![Affine3A::IDENTITY; bones];
        s.current_pose_into(&mut direct);
        let mut locals = vec![Affine3A::IDENTITY; bones];
        s.current_locals_into(&mut locals);
        let mut models = vec![Affine3A::IDENTITY; bones];
        LocalToModelJob { parents: &s.parents(), locals: &locals, root: Affine3A::IDENTITY, models: &mut models }.run().unwrap();
        for (a, b) in direct.iter().zip(&models) {
            prop_assert!(a.abs_diff_eq(*b, 1e-4));
        }
    }
}

#[test]
fn joint_rig_fk_composes_trs() {
    let rig = JointRig {
        names: vec!["hip".into(), "knee".into(), "toe".into()],
        parents: vec![NO_PARENT, 0, 1],
        rest: vec![
            Transform {
                translation: Vec3::new(0.0, 1.0, 0.0),
                ..Transform::IDENTITY
            },
            Transform {
                translation: Vec3::new(0.0, -0.5, 0.0),
                rotation: Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
                scale: Vec3::splat(2.0),
            },
            Transform {
                translation: Vec3::new(0.0, 0.0, 0.25),
                ..Transform::IDENTITY
            },
        ],
    };
    rig.validate().unwrap();
    let pose = rig.rest_pose();
    let mut locals = vec![Affine3A::IDENTITY; 3];
    let mut models = vec![Affine3A::IDENTITY; 3];
    rig.model_transforms_into(&pose, Affine3A::IDENTITY, &mut locals, &mut models)
        .unwrap();
    // The toe: hip (0,1,0) + knee offset (0,-0.5,0), then the knee's R_x(90°)·S(2) maps (0,0,0.25) to (0,-0.5,0).
    let toe = models[2].transform_point3(Vec3::ZERO);
    assert!(toe.abs_diff_eq(Vec3::new(0.0, 0.0, 0.0), 1e-6), "{toe}");
    let bad = JointRig {
        parents: vec![1, NO_PARENT],
        names: vec![String::new(); 2],
        rest: vec![Transform::IDENTITY; 2],
    };
    assert_eq!(
        bad.validate(),
        Err(SkeletonError::ParentOutOfOrder { bone: 0, parent: 1 })
    );
}

fn max_residual(s: &BoneRig) -> f32 {
    s.handles
        .iter()
        .map(|h| (s.tip_in_current_pose(h.bone as usize).unwrap() - h.target).length())
        .fold(0.0, f32::max)
}

#[test]
fn lm_solves_three_handles_on_a_30_bone_chain() {
    let mut s = BoneRig::chain(30, 3.0);
    s.add_handle(9, Vec3::new(0.6, 0.7, 0.2)).unwrap();
    s.add_handle(19, Vec3::new(0.9, 1.4, -0.4)).unwrap();
    s.add_handle(29, Vec3::new(0.6, 2.0, 0.1)).unwrap();
    let mut ws = IkWorkspace::default();
    let report = s.solve_ik_lm(&LmOptions::default(), &mut ws);
    println!("{report:?}");
    assert!(report.reached && report.converged, "{report:?}");
    assert!(report.max_residual <= 1e-4 && max_residual(&s) <= 2e-4);
    assert!(report.iterations < 30, "{report:?}");
}

#[test]
fn gradient_descent_solves_the_same_problem_more_slowly() {
    let mut s = BoneRig::chain(8, 2.0);
    s.add_handle(7, Vec3::new(1.0, 1.2, 0.3)).unwrap();
    let before = s.ik_energy();
    let mut done = false;
    for _ in 0..50 {
        if s.solve_ik(100).converged {
            done = true;
            break;
        }
    }
    assert!(done);
    assert!(
        s.ik_energy() < before * 1e-6,
        "{} -> {}",
        before,
        s.ik_energy()
    );
}

#[test]
fn unreachable_target_stretches_toward_it_without_nan_or_oscillation() {
    let mut s = BoneRig::chain(5, 1.0);
    let target = Vec3::new(3.0, 3.0, 0.0);
    s.add_handle(4, target).unwrap();
    let mut ws = IkWorkspace::default();
    let report = s.solve_ik_lm(
        &LmOptions {
            max_iterations: 200,
            ..Default::default()
        },
        &mut ws,
    );
    assert!(!report.reached && report.converged, "{report:?}");
    let tip = s.tip_in_current_pose(4).unwrap();
    assert!(tip.is_finite());
    // Fully stretched toward the target: the tip lies on the line to it at full length.
    assert!((tip.length() - 1.0).abs() < 1e-3, "{tip}");
    assert!(tip.normalize().dot(target.normalize()) > 0.9999, "{tip}");
    // Re-solving from there never raises the energy or moves the tip (no oscillation).
    let energy = s.ik_energy();
    for _ in 0..5 {
        s.solve_ik_lm(&LmOptions::default(), &mut ws);
        assert!(s.ik_energy() <= energy + 1e-6);
        assert!((s.tip_in_current_pose(4).unwrap() - tip).length() < 1e-3);
    }
    // Gradient descent also stays finite and ends at a minimum.
    let mut g = BoneRig::chain(5, 1.0);
    g.add_handle(4, target).unwrap();
    for _ in 0..20 {
        g.solve_ik(100);
    }
    assert!(g.bones.iter().all(|b| b.pose.is_finite()));
    assert!(
        g.tip_in_current_pose(4)
            .unwrap()
            .normalize()
            .dot(target.normalize())
            > 0.999
    );
}

#[test]
fn joint_limits_are_honoured_by_both_solvers() {
    let limits = JointLimits {
        min: Vec3::new(-20.0, -180.0, -180.0),
        max: Vec3::new(20.0, 180.0, 180.0),
    };
    for solver in ["gd", "lm"] {
        let mut s = BoneRig::default();
        let b = s.add_bone(None, Vec3::new(0.0, 1.0, 0.0)).unwrap();
        s.bones[0].limits = Some(JointLimits {
            min: limits.min,
            max: limits.max,
        });
        s.bones[0].limits = Some(JointLimits {
            min: Vec3::new(-20.0, 0.0, 0.0),
            max: Vec3::new(20.0, 0.0, 0.0),
        });
        s.add_handle(b, Vec3::new(0.0, 1.0, 1.0)).unwrap(); // wants x = 45°
        match solver {
            "gd" => {
                for _ in 0..20 {
                    s.solve_ik(100);
                }
            }
            _ => {
                s.solve_ik_lm(&LmOptions::default(), &mut IkWorkspace::default());
            }
        }
        let p = s.bones[0].pose;
        assert!(
            (p.x - 20.0).abs() < 1e-2 && p.y == 0.0 && p.z == 0.0,
            "{solver}: {p}"
        );
    }
}

#[test]
fn base_offset_never_changes_under_ik() {
    let mut s = random_skeleton(42, 6, 2);
    let (base, offset) = (s.base, s.base_offset);
    s.solve_ik(50);
    s.solve_ik_lm(&LmOptions::default(), &mut IkWorkspace::default());
    assert_eq!((s.base, s.base_offset), (base, offset));
}

#[test]
fn bad_skeletons_are_reported_and_never_panic() {
    let mut s = BoneRig::default();
    assert!(matches!(
        s.add_bone(Some(0), Vec3::Y),
        Err(SkeletonError::ParentOutOfOrder { bone: 0, parent: 0 })
    ));
    assert!(matches!(
        s.add_handle(3, Vec3::ZERO),
        Err(SkeletonError::HandleOnMissingBone { bone: 3, .. })
    ));
    let b = s.add_bone(None, Vec3::ZERO).unwrap(); // zero-length bone: axes fall back to +y
    assert_eq!(s.bones[b as usize].rotation_axes()[1], Vec3::Y);
    s.bones[0].pose.x = 30.0;
    assert!(s.current_pose()[0].is_finite());
    // Cyclic / out-of-order parents edited in by hand.
    s.add_bone(Some(0), Vec3::Y).unwrap();
    s.bones[0].parent = Some(1);
    assert_eq!(
        s.validate(),
        Err(SkeletonError::ParentOutOfOrder { bone: 0, parent: 1 })
    );
    assert_eq!(
        s.current_pose().len(),
        2,
        "an invalid parent is treated as a root"
    );
    assert!(
        !s.solve_ik(10).converged,
        "an invalid skeleton is not solved"
    );
    s.bones[0].parent = None;
    s.handles.push(tendon_core::skeleton::IkGoal {
        bone: 9,
        target: Vec3::ONE,
        enabled: true,
        channel_id: 0,
    });
    assert!(matches!(
        s.validate(),
        Err(SkeletonError::HandleOnMissingBone {
            handle: 0,
            bone: 9,
            ..
        })
    ));
    assert!(s.gradient_in_current_pose().iter().all(|g| g.is_finite()));
    s.handles.clear();
    s.bones[1].pose.y = f32::NAN;
    assert!(matches!(
        s.validate(),
        Err(SkeletonError::NonFinite {
            bone: 1,
            field: "pose"
        })
    ));
    let report = s.solve_ik_lm(&LmOptions::default(), &mut IkWorkspace::default());
    assert_eq!(report.iterations, 0);
    let mut models = vec![Affine3A::IDENTITY; 1];
    let job = LocalToModelJob {
        parents: &[NO_PARENT, 0],
        locals: &[Affine3A::IDENTITY; 2],
        root: Affine3A::IDENTITY,
        models: &mut models,
    };
    assert!(matches!(
        job.run(),
        Err(SkeletonError::LengthMismatch { what: "models", .. })
    ));
}

proptest! {
    /// `pose_angles` reads back the angles `pose_rotation` was given (the nearest of the
    /// two equivalent triples to a nearby guess), whatever the bone's axes.
    #[test]
    fn pose_angles_invert_pose_rotation(
        extent in prop::array::uniform3(-1.0f32..1.0),
        roll in -180.0f32..180.0,
        x in -179.0f32..179.0,
        y in -179.0f32..179.0,
        z in -179.0f32..179.0,
        turns in prop::array::uniform3(-2i32..=2),
    ) {
        let bone = tendon_core::skeleton::Bone {
            extent: Vec3::from(extent),
            roll,
            ..Default::default()
        };
        let axes = bone.rotation_axes();
        // Away from gimbal lock (y = ±90°), where x and z only count as a sum.
        prop_assume!((y.abs() - 90.0).abs() > 5.0);
        let angles = Vec3::new(x, y, z)
            + Vec3::new(turns[0] as f32, turns[1] as f32, turns[2] as f32) * 360.0;
        let q = tendon_core::skeleton::pose_rotation(&axes, angles);
        let near = angles + Vec3::new(3.0, -2.0, 1.0);
        let got = tendon_core::skeleton::pose_angles(&axes, q, near);
        prop_assert!((got - angles).abs().max_element() < 0.05, "{got} vs {angles}");
        // With no guess at all it still finds the rotation.
        let any = tendon_core::skeleton::pose_angles(&axes, q, Vec3::ZERO);
        let back = tendon_core::skeleton::pose_rotation(&axes, any);
        prop_assert!(back.dot(q).abs() > 1.0 - 1e-5, "{back} vs {q}");
        prop_assert!(any.abs().max_element() <= 180.0 + 1e-3, "{any}");
    }
}

#[test]
fn a_bone_models_euler_clip_samples_the_bone_models_own_pose() {
    use tendon_core::animation::{SamplingCache, SamplingJob};
    use tendon_core::spline::{Interpolation, Spline};
    let mut rig = random_skeleton(7, 6, 0);
    for (i, b) in rig.bones.iter_mut().enumerate() {
        b.roll = 17.0 * i as f32;
    }
    let key = |t: f32, v: Vec3| (t, v);
    let spline = |a: Vec3, b: Vec3| {
        Spline::from_knots(
            Interpolation::CatmullRom,
            &[
                key(0.0, a),
                key(12.0, b),
                key(24.0, a * 0.5),
                key(36.0, b * -1.0),
            ],
        )
        .unwrap()
    };
    let poses = [
        (
            0u32,
            spline(Vec3::new(10.0, 20.0, -30.0), Vec3::new(-40.0, 5.0, 60.0)),
        ),
        (
            2,
            spline(Vec3::new(0.0, 90.0, 0.0), Vec3::new(120.0, -30.0, 200.0)),
        ),
        (
            5,
            spline(Vec3::new(-5.0, 0.0, 45.0), Vec3::new(5.0, 170.0, -45.0)),
        ),
    ];
    let offset = spline(Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.0, 0.3, -0.2));
    let refs: Vec<(u32, &Spline<Vec3>)> = poses.iter().map(|(b, s)| (*b, s)).collect();
    // Keyed in frames at 24 fps: 36 frames make 1.5 s.
    let clip = rig.euler_clip("wave", &refs, Some(&offset), 24.0);
    assert_eq!(clip.name(), "wave");
    assert_eq!(clip.duration(), 1.5);
    let n = rig.bones.len();
    let mut rest = vec![Transform::IDENTITY; n];
    rig.bind_local_pose_into(&mut rest);
    let mut cache = SamplingCache::default();
    for t in [0.0f32, 0.2, 0.55, 0.9, 1.3, 1.5, 2.0] {
        let mut out = vec![Transform::IDENTITY; n];
        SamplingJob {
            clip: &clip,
            time: t,
            cache: &mut cache,
            rest: &rest,
            out: &mut out,
        }
        .run()
        .unwrap();
        // The bone model posed by the same splines at the same frame.
        let mut posed = rig.clone();
        for b in &mut posed.bones {
            b.pose = Vec3::ZERO;
        }
        for (b, s) in &poses {
            posed.bones[*b as usize].pose = s.at(t * 24.0);
        }
        posed.base_offset = offset.at(t * 24.0);
        let mut want = vec![Transform::IDENTITY; n];
        posed.current_local_pose_into(&mut want);
        for (i, (g, w)) in out.iter().zip(&want).enumerate() {
            assert_eq!(g.rotation, w.rotation, "t {t}, bone {i}: rotation");
            assert!(
                (g.translation - w.translation).length() < 1e-6,
                "t {t}, bone {i}: {} vs {}",
                g.translation,
                w.translation
            );
        }
    }
}
