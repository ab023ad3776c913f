//! The analytic IK jobs (`TwoBoneIkJob`, `AimIkJob`, `AimChainJob`): every case under six
//! parent transforms of the chain (identity, translated, rotated, uniformly scaled,
//! non-uniformly scaled, mirrored), on random limbs; poles, twist over a full turn,
//! soft reach, weights, a straight limb, a zero-length bone, targets out of reach and at
//! the root, bad input; and both joint models (glTF-style locals and Scotty3D bones).

use std::f32::consts::{PI, TAU};

use tendon_core::collide::{Colliders, RayCast};
use tendon_core::glam::{Affine3A, DAffine3, Mat4, Quat, Vec3};
use tendon_core::skeleton::{
    AimChainJob, AimIkJob, BoneRig, SkeletonError, Transform, TwoBoneIk, TwoBoneIkJob,
};

/// A small deterministic generator (the tests must repeat bit for bit).
struct Rng(u64);

impl Rng {
    fn f(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f()
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.f(), self.f(), self.f()) * 2.0 - 1.0;
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
    fn rotation(&mut self) -> Quat {
        Quat::from_axis_angle(self.unit(), self.range(-PI, PI))
    }
}

/// The six parents the issue names.
fn parents() -> [(&'static str, Affine3A); 6] {
    [
        ("identity", Affine3A::IDENTITY),
        (
            "translated",
            Affine3A::from_translation(Vec3::new(3.0, -2.0, 5.0)),
        ),
        (
            "rotated",
            Affine3A::from_quat(Quat::from_axis_angle(
                Vec3::new(1.0, 2.0, -0.5).normalize(),
                2.1,
            )),
        ),
        (
            "uniform scale",
            Affine3A::from_scale_rotation_translation(
                Vec3::splat(2.5),
                Quat::from_rotation_y(0.7),
                Vec3::new(-1.0, 0.5, 0.0),
            ),
        ),
        (
            "non-uniform scale",
            Affine3A::from_scale_rotation_translation(
                Vec3::new(1.0, 2.0, 0.5),
                Quat::from_rotation_z(-0.4),
                Vec3::new(0.2, 1.0, -0.3),
            ),
        ),
        (
            "mirrored",
            Affine3A::from_scale_rotation_translation(
                Vec3::new(-1.0, 1.0, 1.0),
                Quat::from_rotation_x(0.3),
                Vec3::new(0.0, 0.0, 2.0),
            ),
        ),
    ]
}

/// A start–mid–end limb under `parent`: three local transforms.
#[derive(Debug, Clone, Copy)]
struct Limb {
    parent: Affine3A,
    locals: [Transform; 3],
}

impl Limb {
    fn random(rng: &mut Rng, parent: Affine3A, lengths: (f32, f32)) -> Self {
        let local = |translation: Vec3, rotation: Quat| Transform {
            translation,
            rotation,
            scale: Vec3::ONE,
        };
        Self {
            parent,
            locals: [
                local(
                    Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0),
                    rng.rotation(),
                ),
                local(rng.unit() * lengths.0, rng.rotation()),
                local(rng.unit() * lengths.1, rng.rotation()),
            ],
        }
    }

    /// Model transforms of the three joints.
    fn models(&self) -> [Affine3A; 3] {
        let s = self.parent * self.locals[0].to_affine();
        let m = s * self.locals[1].to_affine();
        let e = m * self.locals[2].to_affine();
        [s, m, e]
    }

    /// Bone lengths in the parent's space, by FK in f64 from the f32 locals with their
    /// rotations normalised there (an f32 quaternion's own norm is off by up to 2 ulps,
    /// which scales a 1.5 m bone by 5e-7 whatever IK does): what is measured is the
    /// solve, not the storage or the measurement.
    fn lengths(&self) -> (f32, f32) {
        let [s, m, e] = self.wide_locals();
        let m = s * m;
        let e = m * e;
        (
            s.translation.distance(m.translation) as f32,
            m.translation.distance(e.translation) as f32,
        )
    }

    /// The joints' positions in the parent's space (where lengths are the limb's own).
    fn in_parent(&self) -> [Vec3; 3] {
        let s = self.locals[0].to_affine();
        let m = s * self.locals[1].to_affine();
        let e = m * self.locals[2].to_affine();
        [
            s.translation.into(),
            m.translation.into(),
            e.translation.into(),
        ]
    }

    fn job(&self, target: Vec3, pole: Vec3, mid_axis: Vec3) -> TwoBoneIkJob {
        let [start, mid, end] = self.models();
        TwoBoneIkJob {
            parent: self.parent,
            start,
            mid,
            end: end.translation.into(),
            target,
            pole,
            mid_axis,
            ..TwoBoneIkJob::default()
        }
    }

    fn corrected(&self, ik: &TwoBoneIk) -> Self {
        let mut out = *self;
        out.locals[0].rotation = TwoBoneIk::apply(self.locals[0].rotation, ik.start_correction);
        out.locals[1].rotation = TwoBoneIk::apply(self.locals[1].rotation, ik.mid_correction);
        out
    }

    /// The end in model space, by FK in f64 as [`Limb::lengths`] measures.
    fn end(&self) -> Vec3 {
        let [s, m, e] = self.wide_locals();
        (wide(self.parent) * s * m * e).translation.as_vec3()
    }

    fn wide_locals(&self) -> [DAffine3; 3] {
        self.locals.map(|t| {
            DAffine3::from_scale_rotation_translation(
                t.scale.as_dvec3(),
                t.rotation.as_dquat().normalize(),
                t.translation.as_dvec3(),
            )
        })
    }
}

/// The signed angle from `a` to `b` about unit `axis`, both taken across it.
fn angle_about(axis: Vec3, a: Vec3, b: Vec3) -> f32 {
    let a = a - axis * a.dot(axis);
    let b = b - axis * b.dot(axis);
    axis.dot(a.cross(b)).atan2(a.dot(b))
}

#[test]
fn a_reachable_target_is_reached_under_every_parent_and_lengths_hold() {
    let mut worst = (0.0f32, 0.0f32, 0.0f32);
    let mut worst_end = 0.0f32;
    for (name, parent) in parents() {
        let mut rng = Rng(7);
        for case in 0..2000 {
            let lengths = (rng.range(0.2, 1.5), rng.range(0.2, 1.5));
            let limb = Limb::random(&mut rng, parent, lengths);
            let (l1, l2) = limb.lengths();
            let [s, ..] = limb.in_parent();
            let reach = l1 + l2;
            let fold = (l1 - l2).abs();
            let d = rng.range(fold + 0.02 * reach, 0.98 * reach);
            let target = parent.transform_point3(s + rng.unit() * d);
            let pole = rng.unit();
            let ik = limb.job(target, pole, rng.unit()).run().unwrap();
            assert!(ik.reached, "{name} case {case}");
            let after = limb.corrected(&ik);
            let miss = after.end().distance(target);
            worst_end = worst_end.max(miss / parent.matrix3.x_axis.length());
            let (a1, a2) = after.lengths();
            let stretch = (a1 - l1).abs().max((a2 - l2).abs());
            // The knee lies towards the pole, seen from the start–target axis (model space).
            let [ms, mm, _] = after.models();
            let axis = (target - Vec3::from(ms.translation)).normalize();
            let knee = Vec3::from(mm.translation - ms.translation);
            let off_pole = angle_about(axis, knee, pole).abs();
            let off_pole = if (pole - axis * pole.dot(axis)).length() > 0.05
                && (knee - axis * knee.dot(axis)).length() > 0.05 * reach
            {
                off_pole
            } else {
                0.0
            };
            worst = (
                worst.0.max(miss),
                worst.1.max(stretch),
                worst.2.max(off_pole),
            );
            assert!(
                miss < 1e-5,
                "{name} case {case}: the end is {miss} m off the target"
            );
            assert!(
                stretch < 1e-6,
                "{name} case {case}: a bone changed length by {stretch}"
            );
            // Under a non-uniform scale an angle in model space is not one in the
            // limb's space; the plane still contains the pole's direction there.
            if name != "non-uniform scale" {
                assert!(
                    off_pole < 1e-3,
                    "{name} case {case}: the knee is {off_pole} rad off the pole"
                );
            }
        }
    }
    println!(
        "worst: end {:.2e} m ({worst_end:.2e} in the limb's space), length {:.2e} m, pole {:.2e} rad",
        worst.0, worst.1, worst.2
    );
}

#[test]
fn twist_turns_the_limb_plane_about_the_target_axis_over_a_full_turn() {
    for (name, parent) in parents() {
        if name == "non-uniform scale" {
            continue; // angles in model space are skewed there
        }
        let mut rng = Rng(11);
        let limb = Limb::random(&mut rng, parent, (1.0, 0.8));
        let [s, ..] = limb.in_parent();
        let target = parent.transform_point3(s + rng.unit() * 1.2);
        let pole = rng.unit();
        for k in 0..24 {
            let twist = k as f32 / 24.0 * TAU;
            let mut job = limb.job(target, pole, Vec3::X);
            job.twist = twist;
            let ik = job.run().unwrap();
            let after = limb.corrected(&ik);
            assert!(after.end().distance(target) < 1e-5, "{name} twist {twist}");
            let [ms, mm, _] = after.models();
            let axis = (target - Vec3::from(ms.translation)).normalize();
            let got = angle_about(axis, pole, Vec3::from(mm.translation - ms.translation));
            let diff = (got - twist).rem_euclid(TAU);
            let diff = diff.min(TAU - diff);
            assert!(
                diff < 1e-3,
                "{name}: twist {twist} turned the knee by {got}"
            );
        }
    }
}

#[test]
fn soft_reach_eases_towards_full_extension_and_is_exact_below_its_band() {
    let mut rng = Rng(3);
    let limb = Limb::random(&mut rng, Affine3A::IDENTITY, (1.0, 1.0));
    let [s, ..] = limb.in_parent();
    let dir = rng.unit();
    let mut last = 0.0;
    for k in 0..=60 {
        let d = 1.0 + k as f32 * 0.05; // 1 m to 4 m, the reach being 2 m
        let mut job = limb.job(s + dir * d, Vec3::Z, Vec3::X);
        job.soften = 0.9;
        let ik = job.run().unwrap();
        let got = limb.corrected(&ik).end().distance(s);
        if d <= 1.8 {
            assert!(
                (got - d).abs() < 1e-5 && ik.reached,
                "below the band: {d} gave {got}"
            );
        } else {
            let band = 0.2;
            let expected = 1.8 + band * (1.0 - (-(d - 1.8) / band).exp());
            assert!(
                (got - expected).abs() < 1e-5,
                "{d}: {got}, expected {expected}"
            );
            assert!(got < d && got < 2.0 && !ik.reached);
        }
        assert!(
            got >= last - 1e-6,
            "the soft reach must not turn back: {last} then {got}"
        );
        last = got;
    }
    // Out of reach, hard: straight towards the target.
    let ik = limb.job(s + dir * 3.0, Vec3::Z, Vec3::X).run().unwrap();
    let after = limb.corrected(&ik);
    assert!(!ik.reached);
    assert!((after.end() - (s + dir * 2.0)).length() < 1e-5);
}

#[test]
fn weights_blend_the_correction_and_zero_leaves_the_pose_bit_for_bit() {
    let mut rng = Rng(5);
    let limb = Limb::random(&mut rng, parents()[3].1, (0.9, 0.7));
    let [s, ..] = limb.in_parent();
    let target = limb.parent.transform_point3(s + rng.unit() * 1.1);
    let full = limb.job(target, Vec3::Y, Vec3::X).run().unwrap();
    for (w, expect) in [(0.0, 0.0), (-1.0, 0.0), (1.0, 1.0), (3.0, 1.0), (0.5, 0.5)] {
        let mut job = limb.job(target, Vec3::Y, Vec3::X);
        job.weight = w;
        let ik = job.run().unwrap();
        let want = Quat::IDENTITY.slerp(full.start_correction, expect);
        assert!(ik.start_correction.abs_diff_eq(want, 1e-6), "weight {w}");
        if expect == 0.0 {
            let after = limb.corrected(&ik);
            for k in 0..3 {
                assert_eq!(
                    after.locals[k].rotation.to_array().map(f32::to_bits),
                    limb.locals[k].rotation.to_array().map(f32::to_bits)
                );
            }
            assert!(!ik.reached);
        }
    }
    let mut job = limb.job(target, Vec3::Y, Vec3::X);
    job.weight = f32::NAN;
    assert!(matches!(
        job.run(),
        Err(SkeletonError::InvalidIkInput {
            field: "weight",
            ..
        })
    ));
}

#[test]
fn a_straight_limb_bends_about_its_hinge() {
    // Hip at the origin, knee 1 m down, ankle 2 m down; the knee's hinge is x.
    let limb = Limb {
        parent: Affine3A::IDENTITY,
        locals: [
            Transform::IDENTITY,
            Transform::from_translation(Vec3::new(0.0, -1.0, 0.0)),
            Transform::from_translation(Vec3::new(0.0, -1.0, 0.0)),
        ],
    };
    let target = Vec3::new(0.0, -1.6, 0.0);
    for hinge in [Vec3::X, -Vec3::X] {
        let ik = limb.job(target, Vec3::Z, hinge).run().unwrap();
        let after = limb.corrected(&ik);
        assert!(ik.reached && after.end().distance(target) < 1e-5);
        // The knee goes forward (towards the pole, +z) whichever way the hinge points.
        let knee: Vec3 = after.models()[1].translation.into();
        assert!(
            knee.z > 0.5 && knee.x.abs() < 1e-5,
            "{hinge}: knee at {knee}"
        );
        // The mid joint turned about the hinge only.
        let (axis, angle) = ik.mid_correction.to_axis_angle();
        assert!(
            angle > 0.1 && axis.cross(Vec3::X).length() < 1e-4,
            "{axis} {angle}"
        );
    }
}

#[test]
fn degenerate_limbs_and_targets_give_finite_safe_answers() {
    let straight = |l2: f32| Limb {
        parent: Affine3A::IDENTITY,
        locals: [
            Transform::IDENTITY,
            Transform::from_translation(Vec3::new(0.0, -1.0, 0.0)),
            Transform::from_translation(Vec3::new(0.0, -l2, 0.0)),
        ],
    };
    // A zero-length lower bone: the limb is aimed, nothing more.
    let limb = straight(0.0);
    let target = Vec3::new(0.5, -0.5, 0.0);
    let ik = limb.job(target, Vec3::Z, Vec3::X).run().unwrap();
    let after = limb.corrected(&ik);
    assert!(after.end().is_finite());
    let dir = after.end().normalize();
    assert!(dir.abs_diff_eq(target.normalize(), 1e-5), "{dir}");
    // A target at the start joint: no direction to aim; finite, not reached.
    let limb = straight(0.8);
    let ik = limb.job(Vec3::ZERO, Vec3::Z, Vec3::X).run().unwrap();
    assert!(!ik.reached && ik.start_correction.is_finite() && ik.mid_correction.is_finite());
    // Closer than a folded limb reaches: folded as far as it goes, towards the target.
    let ik = limb
        .job(Vec3::new(0.0, -0.1, 0.0), Vec3::Z, Vec3::X)
        .run()
        .unwrap();
    let after = limb.corrected(&ik);
    assert!(!ik.reached && (after.end().length() - 0.2).abs() < 1e-5);
    // Bad input is refused, naming the field.
    for (job, field) in [
        (
            TwoBoneIkJob {
                target: Vec3::NAN,
                ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
            },
            "target",
        ),
        (
            TwoBoneIkJob {
                mid_axis: Vec3::ZERO,
                ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
            },
            "mid_axis",
        ),
        (
            TwoBoneIkJob {
                soften: 0.0,
                ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
            },
            "soften",
        ),
        (
            TwoBoneIkJob {
                pole: Vec3::INFINITY,
                ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
            },
            "pole",
        ),
        (
            TwoBoneIkJob {
                twist: f32::NEG_INFINITY,
                ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
            },
            "twist",
        ),
        (
            TwoBoneIkJob {
                soften: f32::NAN,
                ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
            },
            "soften",
        ),
        (
            TwoBoneIkJob {
                parent: Affine3A::from_translation(Vec3::new(0.0, f32::NAN, 0.0)),
                ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
            },
            "parent",
        ),
    ] {
        match job.run() {
            Err(SkeletonError::InvalidIkInput { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    // Finite inputs whose sum overflows (the validation's fast path) are not refused.
    let huge = Vec3::splat(3e38);
    let job = TwoBoneIkJob {
        target: huge,
        pole: huge,
        ..limb.job(Vec3::ONE, Vec3::Z, Vec3::X)
    };
    assert!(job.validate().is_ok(), "{:?}", job.validate());
}

/// The distance from `target` to the line through `eye` along `gaze`, and whether the
/// target is ahead.
/// Measured in f64 from the f32 transforms (`wide`), so what is measured is the solve,
/// not the measurement's own rounding.
fn line_miss(joint: DAffine3, offset: Vec3, forward: Vec3, target: Vec3) -> (f32, bool) {
    let eye = joint.transform_point3(offset.as_dvec3());
    let g = joint.transform_vector3(forward.as_dvec3()).normalize();
    let to = target.as_dvec3() - eye;
    ((to - g * to.dot(g)).length() as f32, to.dot(g) > 0.0)
}

/// An f32 transform in f64.
fn wide(a: Affine3A) -> DAffine3 {
    DAffine3::from_mat4(Mat4::from(a).as_dmat4())
}

#[test]
fn an_aimed_line_passes_through_the_target_under_every_parent() {
    let mut worst = 0.0f32;
    for (name, parent) in parents() {
        let mut rng = Rng(13);
        for case in 0..2000 {
            let local = Transform {
                translation: rng.unit(),
                rotation: rng.rotation(),
                scale: Vec3::ONE,
            };
            let joint = parent * local.to_affine();
            let forward = rng.unit();
            let up = rng.unit();
            let offset = rng.unit() * rng.range(0.0, 0.3);
            let target_local = local.translation + rng.unit() * rng.range(0.5, 3.0);
            let target = parent.transform_point3(target_local);
            let pole = rng.unit();
            let aim = AimIkJob {
                parent,
                joint,
                forward,
                up,
                offset,
                target,
                pole,
                ..AimIkJob::default()
            }
            .run()
            .unwrap();
            assert!(aim.reached, "{name} case {case}");
            let turned = parent
                * Transform {
                    rotation: TwoBoneIk::apply(local.rotation, aim.correction),
                    ..local
                }
                .to_affine();
            let after = Transform {
                rotation: TwoBoneIk::apply(local.rotation, aim.correction),
                ..local
            };
            let (miss, ahead) = line_miss(
                wide(parent) * wide(after.to_affine()),
                offset,
                forward,
                target,
            );
            worst = worst.max(miss);
            assert!(
                miss < 1e-5 && ahead,
                "{name} case {case}: {miss} off, ahead {ahead}"
            );
            if name != "non-uniform scale" {
                // Up leans towards the pole about the aim (the joint–target axis).
                let axis = (target - Vec3::from(turned.translation)).normalize();
                let up_now = turned.transform_vector3(up);
                if (pole - axis * pole.dot(axis)).length() > 0.05
                    && (up_now - axis * up_now.dot(axis)).length() > 0.05
                {
                    let off = angle_about(axis, up_now, pole).abs();
                    assert!(
                        off < 1e-3,
                        "{name} case {case}: up is {off} rad off the pole"
                    );
                }
            }
        }
    }
    println!("worst: the line passes {worst:.2e} m from the target");
}

#[test]
fn a_target_inside_the_offset_is_looked_at_from_the_joint_and_not_reached() {
    let job = AimIkJob {
        offset: Vec3::new(0.0, 0.5, 0.0),
        target: Vec3::new(0.2, 0.0, 0.1),
        ..AimIkJob::default()
    };
    let aim = job.run().unwrap();
    assert!(!aim.reached && aim.correction.is_finite());
    let gaze = aim.correction * job.forward;
    assert!(gaze.abs_diff_eq(job.target.normalize(), 1e-5));
    let at_joint = AimIkJob {
        target: Vec3::ZERO,
        ..job
    }
    .run()
    .unwrap();
    assert_eq!(at_joint.correction, Quat::IDENTITY);
    assert!(matches!(
        AimIkJob {
            forward: Vec3::ZERO,
            ..job
        }
        .run(),
        Err(SkeletonError::InvalidIkInput {
            field: "forward",
            ..
        })
    ));
}

/// Spine, neck and head, 0.3 m apart, parents first, each turned a little.
fn neck_chain() -> [Transform; 3] {
    let t = |y: f32, r: f32| Transform {
        translation: Vec3::new(0.0, y, 0.0),
        rotation: Quat::from_rotation_x(r),
        scale: Vec3::ONE,
    };
    [t(1.0, 0.1), t(0.3, -0.05), t(0.3, 0.2)]
}

fn chain_models(parent: Affine3A, locals: &[Transform; 3]) -> [Affine3A; 3] {
    let a = parent * locals[0].to_affine();
    let b = a * locals[1].to_affine();
    let c = b * locals[2].to_affine();
    [a, b, c]
}

#[test]
fn a_look_at_spread_over_a_chain_ends_on_the_target() {
    for (name, parent) in parents() {
        let locals = neck_chain();
        let target = parent.transform_point3(Vec3::new(1.5, 2.0, 1.0));
        let (forward, up, offset) = (Vec3::Z, Vec3::Y, Vec3::new(0.0, 0.1, 0.1));
        let mut turns = Vec::new();
        for weights in [[0.0, 0.0, 1.0], [0.3, 0.5, 1.0]] {
            let mut models = chain_models(parent, &locals);
            let mut corrections = [Quat::IDENTITY; 3];
            let reached = AimChainJob {
                parent,
                models: &mut models,
                weights: &weights,
                forward,
                up,
                offset,
                target,
                pole: Vec3::Y,
                corrections: &mut corrections,
            }
            .run()
            .unwrap();
            // FK with the corrections equals the job's updated models, and the head's
            // line passes through the target.
            let mut after = locals;
            for k in 0..3 {
                after[k].rotation = TwoBoneIk::apply(locals[k].rotation, corrections[k]);
            }
            let fk = chain_models(parent, &after);
            for k in 0..3 {
                assert!(fk[k].abs_diff_eq(models[k], 1e-5), "{name} joint {k}");
            }
            let chain = wide(parent)
                * wide(after[0].to_affine())
                * wide(after[1].to_affine())
                * wide(after[2].to_affine());
            let (miss, ahead) = line_miss(chain, offset, forward, target);
            assert!(
                reached && miss < 1e-5 && ahead,
                "{name} {weights:?}: {miss}"
            );
            for k in 0..3 {
                let turned = corrections[k].angle_between(Quat::IDENTITY);
                assert_eq!(
                    weights[k] == 0.0,
                    turned == 0.0,
                    "{name} {weights:?} joint {k}"
                );
            }
            turns.push(corrections[2].angle_between(Quat::IDENTITY));
        }
        // Spread over the chain, the head turns less than alone.
        assert!(turns[1] < turns[0], "{name}: {turns:?}");
    }
}

#[test]
fn the_jobs_work_on_the_scotty3d_bone_model() {
    // A leg of two bones under a root: the tip of the lower bone is the end.
    let mut rig = BoneRig::default();
    let hip = rig.add_bone(None, Vec3::new(0.0, -0.1, 0.0)).unwrap() as usize;
    let thigh = rig
        .add_bone(Some(hip as u32), Vec3::new(0.0, -1.0, 0.05))
        .unwrap() as usize;
    let shin = rig
        .add_bone(Some(thigh as u32), Vec3::new(0.0, -0.9, -0.05))
        .unwrap() as usize;
    rig.bones[hip].pose = Vec3::new(10.0, -20.0, 5.0);
    rig.bones[thigh].pose = Vec3::new(-15.0, 0.0, 10.0);
    let mut models = vec![Affine3A::IDENTITY; rig.bones.len()];
    for target in [
        Vec3::new(0.4, -1.4, 0.5),
        Vec3::new(-0.3, -1.7, 0.2),
        Vec3::new(0.0, -1.0, -0.6),
    ] {
        rig.current_pose_into(&mut models);
        let ik = TwoBoneIkJob {
            parent: models[hip],
            start: models[thigh],
            mid: models[shin],
            end: rig.tip_in_current_pose(shin).unwrap(),
            target,
            pole: Vec3::Z,
            mid_axis: Vec3::X,
            ..TwoBoneIkJob::default()
        }
        .run()
        .unwrap();
        assert!(ik.reached, "{target}");
        rig.turn_bone(thigh, ik.start_correction);
        rig.turn_bone(shin, ik.mid_correction);
        let tip = rig.tip_in_current_pose(shin).unwrap();
        assert!(tip.distance(target) < 1e-5, "{target}: tip at {tip}");
        // The hip did not move.
        assert_eq!(rig.bones[hip].pose, Vec3::new(10.0, -20.0, 5.0));
    }
    // Aim a bone's extent at a point.
    rig.current_pose_into(&mut models);
    let target = Vec3::new(1.0, 0.5, 0.3);
    let aim = AimIkJob {
        parent: Affine3A::IDENTITY,
        joint: models[hip],
        forward: rig.bones[hip].extent,
        target,
        ..AimIkJob::default()
    }
    .run()
    .unwrap();
    rig.turn_bone(hip, aim.correction);
    let tip = rig.tip_in_current_pose(hip).unwrap();
    let base: Vec3 = {
        rig.current_pose_into(&mut models);
        models[hip].translation.into()
    };
    assert!(
        (tip - base)
            .normalize()
            .abs_diff_eq((target - base).normalize(), 1e-5)
    );
}

/// A biped's lower body: pelvis (root) 0.92 m up, two legs of 0.43 m bones, ankles
/// 0.06 m above the floor; the knees bend about x and point +z.
fn legs_rig() -> (
    tendon_core::skeleton::JointRig,
    Vec<tendon_core::skeleton::Leg>,
) {
    use tendon_core::skeleton::{JointRig, Leg, NO_PARENT};
    let t = |x: f32, y: f32| Transform::from_translation(Vec3::new(x, y, 0.0));
    let rig = JointRig {
        names: [
            "pelvis", "hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r",
        ]
        .map(String::from)
        .to_vec(),
        parents: vec![NO_PARENT, 0, 1, 2, 0, 4, 5],
        rest: vec![
            t(0.0, 0.92),
            t(0.1, 0.0),
            t(0.0, -0.43),
            t(0.0, -0.43),
            t(-0.1, 0.0),
            t(0.0, -0.43),
            t(0.0, -0.43),
        ],
    };
    let leg = |j: [u32; 3]| Leg {
        joints: j,
        ankle_height: 0.06,
        mid_axis: Vec3::X,
        pole: Vec3::Z,
    };
    (rig, vec![leg([1, 2, 3]), leg([4, 5, 6])])
}

/// Ground: a quad of `half` metres about `centre` with normal `normal`.
fn ground(centre: Vec3, normal: Vec3, half: f32) -> tendon_core::collide::StaticCollider {
    let n = normal.normalize();
    let a = n.any_orthonormal_vector();
    let b = n.cross(a);
    let p = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .map(|(u, v)| centre + (a * u + b * v) * half)
        .to_vec();
    tendon_core::collide::StaticCollider::new(&p, &[0, 1, 2, 0, 2, 3]).unwrap()
}

/// Runs foot placement on the rig's pose (the rest pose, or `lift_left` raising the
/// left ankle by bending that knee) over `ground`, with the character at `world`.
fn place(
    ground: &dyn RayCast,
    world: Affine3A,
    lift_left: f32,
    weight: f32,
) -> (
    Vec<Transform>,
    Vec<Affine3A>,
    Vec<tendon_core::skeleton::FootContact>,
    Vec<Affine3A>,
) {
    use tendon_core::skeleton::{FootContact, FootPlacementJob, LocalToModelJob};
    let (rig, legs) = legs_rig();
    let mut locals = rig.rest.clone();
    let mut models = vec![Affine3A::IDENTITY; rig.len()];
    let mut scratch: Vec<Affine3A> = locals.iter().map(|t| t.to_affine()).collect();
    LocalToModelJob {
        parents: &rig.parents,
        locals: &scratch,
        root: Affine3A::IDENTITY,
        models: &mut models,
    }
    .run()
    .unwrap();
    if lift_left > 0.0 {
        // Lift the left ankle straight up by solving the leg to a raised point.
        let ik = TwoBoneIkJob {
            parent: models[0],
            start: models[1],
            mid: models[2],
            end: models[3].translation.into(),
            target: Vec3::from(models[3].translation) + Vec3::Y * lift_left,
            pole: Vec3::Z,
            mid_axis: Vec3::X,
            ..TwoBoneIkJob::default()
        }
        .run()
        .unwrap();
        locals[1].rotation = TwoBoneIk::apply(locals[1].rotation, ik.start_correction);
        locals[2].rotation = TwoBoneIk::apply(locals[2].rotation, ik.mid_correction);
        for (s, t) in scratch.iter_mut().zip(&locals) {
            *s = t.to_affine();
        }
        LocalToModelJob {
            parents: &rig.parents,
            locals: &scratch,
            root: Affine3A::IDENTITY,
            models: &mut models,
        }
        .run()
        .unwrap();
    }
    let mut contacts = vec![FootContact::default(); legs.len()];
    let clip = models.clone();
    FootPlacementJob {
        rig: &rig,
        locals: &mut locals,
        models: &mut models,
        world,
        ground: &Colliders(&[ground]),
        legs: &legs,
        pelvis: Some(0),
        up: Vec3::Y,
        reach_above: 0.5,
        reach_below: 0.5,
        max_pelvis_drop: 0.4,
        max_tilt: 0.5,
        weight,
        contacts: &mut contacts,
    }
    .run()
    .unwrap();
    // What the job leaves in `models` is FK of what it leaves in `locals` (it shifts a
    // lowered body instead of running FK again).
    for (s, t) in scratch.iter_mut().zip(&locals) {
        *s = t.to_affine();
    }
    let mut fk = vec![Affine3A::IDENTITY; rig.len()];
    LocalToModelJob {
        parents: &rig.parents,
        locals: &scratch,
        root: Affine3A::IDENTITY,
        models: &mut fk,
    }
    .run()
    .unwrap();
    for (j, (a, b)) in fk.iter().zip(&models).enumerate() {
        assert!(a.abs_diff_eq(*b, 1e-5), "joint {j}: FK {a:?}, job {b:?}");
    }
    (locals, models, contacts, clip)
}

fn at(models: &[Affine3A], j: usize) -> Vec3 {
    models[j].translation.into()
}

#[test]
fn feet_stand_on_flat_ground_steps_and_holes_as_they_are_put() {
    let flat = ground(Vec3::ZERO, Vec3::Y, 5.0);
    for (name, world) in [
        ("at the origin", Affine3A::IDENTITY),
        (
            "moved and turned",
            Affine3A::from_rotation_translation(
                Quat::from_rotation_y(1.1),
                Vec3::new(3.0, 0.0, -2.0),
            ),
        ),
    ] {
        // Flat ground where the clip's floor is: nothing moves.
        let g = ground(world.transform_point3(Vec3::ZERO), Vec3::Y, 5.0);
        let (_, models, contacts, _) = place(&g, world, 0.0, 1.0);
        assert!(
            contacts.iter().all(|c| c.grounded && c.reached),
            "{name}: {contacts:?}"
        );
        assert!(
            at(&models, 3).abs_diff_eq(Vec3::new(0.1, 0.06, 0.0), 1e-5),
            "{name}"
        );
        assert!(
            at(&models, 0).abs_diff_eq(Vec3::new(0.0, 0.92, 0.0), 1e-6),
            "{name}: the pelvis moved"
        );
    }
    let _ = flat;
    // A 0.1 m step under the left foot: it stands on it, the pelvis stays.
    let step = ground(Vec3::new(0.1, 0.1, 0.0), Vec3::Y, 0.05);
    let both = tendon_core::collide::CollisionWorld {
        statics: vec![step, ground(Vec3::ZERO, Vec3::Y, 5.0)],
        deformables: vec![],
    };
    let (_, models, contacts, _) = place(&both, Affine3A::IDENTITY, 0.0, 1.0);
    assert!(
        at(&models, 3).abs_diff_eq(Vec3::new(0.1, 0.16, 0.0), 1e-5),
        "{}",
        at(&models, 3)
    );
    assert!(at(&models, 6).abs_diff_eq(Vec3::new(-0.1, 0.06, 0.0), 1e-5));
    assert!(at(&models, 0).abs_diff_eq(Vec3::new(0.0, 0.92, 0.0), 1e-6));
    assert!(contacts.iter().all(|c| c.reached));
    // A 0.15 m hole under the right foot: the pelvis is lowered until it reaches.
    let hole = tendon_core::collide::CollisionWorld {
        statics: vec![
            ground(Vec3::new(-0.1, -0.15, 0.0), Vec3::Y, 0.05),
            ground(Vec3::new(1.0, 0.0, 0.0), Vec3::Y, 0.95),
        ],
        deformables: vec![],
    };
    let (_, models, contacts, _) = place(&hole, Affine3A::IDENTITY, 0.0, 1.0);
    assert!(
        contacts.iter().all(|c| c.grounded && c.reached),
        "{contacts:?}"
    );
    assert!(
        at(&models, 6).abs_diff_eq(Vec3::new(-0.1, -0.09, 0.0), 1e-5),
        "{}",
        at(&models, 6)
    );
    let drop = 0.92 - at(&models, 0).y;
    assert!(drop > 0.14 && drop < 0.16, "the pelvis dropped {drop}");
    assert!(at(&models, 3).abs_diff_eq(Vec3::new(0.1, 0.06, 0.0), 1e-5));
}

#[test]
fn a_foot_on_a_slope_is_turned_to_it_and_a_lifted_foot_stays_lifted() {
    let normal = Vec3::new(0.0, 1.0, -0.25).normalize(); // ~14° up towards +z
    let slope = ground(Vec3::ZERO, normal, 5.0);
    let (locals, models, contacts, _) = place(&slope, Affine3A::IDENTITY, 0.0, 1.0);
    let (rig, _) = legs_rig();
    for (leg, contact) in [3, 6].into_iter().zip(&contacts) {
        // The ankle is ankle-height above the slope along its normal.
        let ankle = at(&models, leg);
        let above = ankle.dot(normal);
        assert!(
            (above - 0.06).abs() < 1e-5,
            "ankle {leg} is {above} above the slope"
        );
        // The foot's up (the clip's up, +y at rest) now follows the normal.
        let foot_up = models[leg].transform_vector3(Vec3::Y).normalize();
        assert!(
            foot_up.angle_between(normal) < 1e-4,
            "{foot_up} vs {normal}"
        );
        assert!(contact.reached && contact.normal.abs_diff_eq(normal, 1e-5));
    }
    // Bone lengths hold.
    for (j, p) in [(2usize, 1usize), (3, 2), (5, 4), (6, 5)] {
        let l = at(&models, j).distance(at(&models, p));
        assert!(
            (l - rig.rest[j].translation.length()).abs() < 1e-5,
            "{j}: {l}"
        );
    }
    let _ = locals;
    // A foot the clip lifts 0.2 m stays 0.2 m above where the ground puts it, turned
    // as the clip turns it (a lift past twice the ankle's height takes no tilt).
    let (_, models, contacts, clip) = place(&slope, Affine3A::IDENTITY, 0.2, 1.0);
    assert!(
        (contacts[0].lift - 0.2).abs() < 1e-4,
        "{}",
        contacts[0].lift
    );
    let ankle = at(&models, 3);
    let planted = contacts[0].ground + normal * 0.06;
    assert!(
        (ankle - planted - Vec3::Y * contacts[0].lift).length() < 1e-4,
        "{ankle} vs {planted}"
    );
    let foot_up = models[3].transform_vector3(Vec3::Y).normalize();
    let clip_up = clip[3].transform_vector3(Vec3::Y).normalize();
    assert!(
        foot_up.angle_between(clip_up) < 1e-4,
        "a lifted foot is not turned: {foot_up} vs {clip_up}"
    );
}

#[test]
fn feet_with_no_ground_or_no_weight_are_left_as_the_clip_has_them() {
    let (rig, _) = legs_rig();
    let far = ground(Vec3::new(0.0, -3.0, 0.0), Vec3::Y, 5.0);
    for (g, weight) in [
        (&far, 1.0),
        (&ground(Vec3::new(0.0, 0.1, 0.0), Vec3::Y, 5.0), 0.0),
    ] {
        let (locals, _, contacts, _) = place(g, Affine3A::IDENTITY, 0.0, weight);
        for (a, b) in locals.iter().zip(&rig.rest) {
            assert_eq!(
                a.rotation.to_array().map(f32::to_bits),
                b.rotation.to_array().map(f32::to_bits)
            );
            assert_eq!(a.translation, b.translation);
        }
        assert!(contacts.iter().all(|c| !c.grounded && !c.reached));
    }
}

/// A limb solved with the pole and hinge of its own bend ([`limb_bend`]) turns only as
/// far as its target moves; the opposite hinge folds it the other way and turns it half
/// round to meet the pole (a leg twisted about itself, seen in retargeted walks).
#[test]
fn a_limb_solved_with_its_own_bend_turns_only_as_far_as_its_target_moves() {
    use tendon_core::skeleton::limb_bend;
    let turn = |q: Quat| 2.0 * Vec3::new(q.x, q.y, q.z).length().min(1.0).asin();
    let (h, k, a) = (
        Vec3::ZERO,
        Vec3::new(0.0, -0.5, 0.1),
        Vec3::new(0.0, -1.0, 0.0),
    );
    let (pole, hinge) = limb_bend(h, k, a).unwrap();
    let job = TwoBoneIkJob {
        start: Affine3A::from_translation(h),
        mid: Affine3A::from_translation(k),
        end: a,
        target: a + Vec3::new(0.0, 0.02, 0.03),
        pole,
        mid_axis: hinge,
        ..TwoBoneIkJob::default()
    };
    let ik = job.run().unwrap();
    assert!(ik.reached);
    assert!(turn(ik.start_correction) < 0.2, "{:?}", ik.start_correction);
    assert!(turn(ik.mid_correction) < 0.3, "{:?}", ik.mid_correction);
    let folded = TwoBoneIkJob {
        mid_axis: -hinge,
        ..job
    }
    .run()
    .unwrap();
    let total = turn(folded.start_correction) + turn(folded.mid_correction);
    assert!(total > 1.0, "{folded:?}");
    // Straight: no bend to read.
    assert_eq!(limb_bend(h, Vec3::new(0.0, -0.5, 0.0), a), None);
}
