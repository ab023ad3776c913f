//! `tendon_core::animation`: sampling and blending local poses, by properties on random
//! poses: single layers come through bit for bit, a 50/50 blend is the normalised
//! hemisphere-corrected sum, masks leave other joints on the base layer, additive deltas
//! of the reference change nothing, and bad input is an error.

use proptest::prelude::*;
use tendon_core::animation::{
    AnimationError, BlendLayer, BlendingJob, Clip, JointCurve, JointTrack, SamplingCache,
    SamplingJob, additive_delta, blend_pair_in_place,
};
use tendon_core::glam::{Quat, Vec3, Vec4};
use tendon_core::skeleton::Transform;
use tendon_core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline};

fn bits(t: &Transform) -> [u32; 10] {
    let v = [
        t.translation.x,
        t.translation.y,
        t.translation.z,
        t.rotation.x,
        t.rotation.y,
        t.rotation.z,
        t.rotation.w,
        t.scale.x,
        t.scale.y,
        t.scale.z,
    ];
    v.map(f32::to_bits)
}

fn transform() -> impl Strategy<Value = Transform> {
    (
        prop::array::uniform3(-2.0f32..2.0),
        prop::array::uniform4(-1.0f32..1.0),
        prop::array::uniform3(0.5f32..2.0),
    )
        .prop_filter("a rotation", |(_, q, _)| Vec4::from(*q).length() > 0.1)
        .prop_map(|(t, q, s)| Transform {
            translation: Vec3::from(t),
            rotation: Quat::from_vec4(Vec4::from(q)).normalize(),
            scale: Vec3::from(s),
        })
}

fn pose(n: usize) -> impl Strategy<Value = Vec<Transform>> {
    prop::collection::vec(transform(), n)
}

fn blend(layers: &[BlendLayer], additive: &[BlendLayer], rest: &[Transform]) -> Vec<Transform> {
    let mut out = vec![Transform::IDENTITY; rest.len()];
    BlendingJob {
        layers,
        additive,
        rest,
        threshold: 0.1,
        out: &mut out,
    }
    .run()
    .unwrap();
    out
}

proptest! {
    #[test]
    fn weight_one_and_zero_give_the_single_pose_bit_for_bit(
        (a, b, rest) in (1usize..12).prop_flat_map(|n| (pose(n), pose(n), pose(n))),
        w in 0.1f32..3.0,
    ) {
        let out = blend(&[BlendLayer::new(&a, w), BlendLayer::new(&b, 0.0)], &[], &rest);
        for (o, x) in out.iter().zip(&a) {
            prop_assert_eq!(bits(o), bits(x));
        }
        let out = blend(&[BlendLayer::new(&a, 0.0), BlendLayer::new(&b, 1.0)], &[], &rest);
        for (o, x) in out.iter().zip(&b) {
            prop_assert_eq!(bits(o), bits(x));
        }
    }

    #[test]
    fn unmasked_layers_blend_as_per_joint_masks_of_ones_do_bit_for_bit(
        (poses, rest) in (1usize..10).prop_flat_map(|n| (prop::collection::vec(pose(n), 1..5), pose(n))),
        weights in prop::collection::vec(prop_oneof![Just(0.0f32), 0.0f32..0.2, 0.2f32..3.0], 4),
    ) {
        // Unmasked layers take the job's whole-pose path (two layers: a cross-fade's
        // own loop); all-ones masks take the joint-by-joint one. Same sums, same bits,
        // whether the rest pose fills in below the threshold or not.
        let ones = vec![1.0f32; rest.len()];
        let plain: Vec<BlendLayer> = poses.iter().zip(&weights).map(|(p, &w)| BlendLayer::new(p, w)).collect();
        let masked: Vec<BlendLayer> = plain.iter().map(|l| l.masked(&ones)).collect();
        let (fast, slow) = (blend(&plain, &[], &rest), blend(&masked, &[], &rest));
        for (j, (f, s)) in fast.iter().zip(&slow).enumerate() {
            prop_assert_eq!(bits(f), bits(s), "joint {}", j);
        }
    }

    #[test]
    fn half_and_half_is_the_normalised_hemisphere_corrected_sum(
        (a, b, rest) in (1usize..12).prop_flat_map(|n| (pose(n), pose(n), pose(n))),
        flip in any::<bool>(),
    ) {
        // The same rotation with either sign is the same rotation: the blend must not care.
        let b: Vec<Transform> = b
            .iter()
            .map(|t| Transform { rotation: if flip { -t.rotation } else { t.rotation }, ..*t })
            .collect();
        let out = blend(&[BlendLayer::new(&a, 0.5), BlendLayer::new(&b, 0.5)], &[], &rest);
        for ((o, x), y) in out.iter().zip(&a).zip(&b) {
            let (qa, mut qb) = (Vec4::from(x.rotation), Vec4::from(y.rotation));
            if qa.dot(qb) < 0.0 {
                qb = -qb;
            }
            let q = Quat::from_vec4((qa * 0.5 + qb * 0.5).normalize());
            prop_assert!((o.translation - (x.translation + y.translation) * 0.5).length() < 1e-5);
            prop_assert!((o.scale - (x.scale + y.scale) * 0.5).length() < 1e-5);
            prop_assert!(o.rotation.dot(q).abs() > 1.0 - 1e-5, "{:?} vs {:?}", o.rotation, q);
            prop_assert!((o.rotation.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn a_mask_leaves_unmasked_joints_exactly_on_the_base_layer(
        (base, upper, rest, mask) in (2usize..12).prop_flat_map(|n| (
            pose(n),
            pose(n),
            pose(n),
            prop::collection::vec(prop::bool::ANY, n),
        )),
    ) {
        let weights: Vec<f32> = mask.iter().map(|&m| if m { 1.0 } else { 0.0 }).collect();
        // An override layer at full weight over its joints: the base fades out there.
        let base_weights: Vec<f32> = weights.iter().map(|w| 1.0 - w).collect();
        let out = blend(
            &[
                BlendLayer::new(&base, 1.0).masked(&base_weights),
                BlendLayer::new(&upper, 1.0).masked(&weights),
            ],
            &[],
            &rest,
        );
        for (j, o) in out.iter().enumerate() {
            let want = if mask[j] { &upper[j] } else { &base[j] };
            prop_assert_eq!(bits(o), bits(want), "joint {}", j);
        }
    }

    #[test]
    fn the_additive_delta_of_the_reference_changes_nothing(
        (base, reference, rest) in (1usize..12).prop_flat_map(|n| (pose(n), pose(n), pose(n))),
        w in 0.0f32..2.0,
    ) {
        let mut delta = vec![Transform::IDENTITY; reference.len()];
        additive_delta(&reference, &reference, &mut delta).unwrap();
        let out = blend(&[BlendLayer::new(&base, 1.0)], &[BlendLayer::new(&delta, w)], &rest);
        for (o, x) in out.iter().zip(&base) {
            prop_assert_eq!(bits(o), bits(x));
        }
    }

    #[test]
    fn the_delta_of_a_pose_at_full_weight_gives_the_pose_back(
        (p, reference, rest) in (1usize..12).prop_flat_map(|n| (pose(n), pose(n), pose(n))),
    ) {
        let mut delta = vec![Transform::IDENTITY; p.len()];
        additive_delta(&p, &reference, &mut delta).unwrap();
        let out = blend(&[BlendLayer::new(&reference, 1.0)], &[BlendLayer::new(&delta, 1.0)], &rest);
        for (o, x) in out.iter().zip(&p) {
            prop_assert!((o.translation - x.translation).length() < 1e-5);
            prop_assert!((o.scale - x.scale).length() < 1e-4);
            prop_assert!(o.rotation.dot(x.rotation).abs() > 1.0 - 1e-5);
        }
    }

    #[test]
    fn sampling_with_a_cache_equals_sampling_without_one(
        keys in prop::collection::vec((0.0f32..4.0, prop::array::uniform3(-1.0f32..1.0)), 2..12),
        times in prop::collection::vec(-1.0f32..5.0, 1..40),
    ) {
        let knots: Vec<(f32, Vec3)> = keys.iter().map(|(t, v)| (*t, Vec3::from(*v))).collect();
        let Ok(s) = Spline::from_knots(Interpolation::CatmullRom, &knots) else {
            return Ok(()); // duplicate times
        };
        let quats: Vec<(f32, Quat)> = knots
            .iter()
            .map(|(t, v)| (*t, Quat::from_scaled_axis(*v)))
            .collect();
        let q = QuatSpline::from_knots(QuatInterpolation::Slerp, &quats).unwrap();
        let clip = Clip::new("c", vec![
            JointTrack { joint: 1, curve: JointCurve::Translation(s.clone()) },
            JointTrack { joint: 0, curve: JointCurve::Rotation(q.clone()) },
        ]);
        let rest = [Transform::IDENTITY; 3];
        let mut cache = SamplingCache::default();
        // Forward playback, then the same times in any order (seeks).
        let mut sorted = times.clone();
        sorted.sort_by(f32::total_cmp);
        for &t in sorted.iter().chain(&times) {
            let mut out = [Transform::IDENTITY; 3];
            SamplingJob { clip: &clip, time: t, cache: &mut cache, rest: &rest, out: &mut out }
                .run()
                .unwrap();
            prop_assert_eq!(out[1].translation, s.at(t));
            prop_assert_eq!(out[0].rotation, q.at(t));
            prop_assert_eq!(bits(&out[2]), bits(&Transform::IDENTITY), "unanimated joints rest");
        }
    }
}

#[test]
fn below_the_threshold_the_rest_pose_fills_in() {
    let a = [Transform {
        translation: Vec3::X,
        ..Transform::IDENTITY
    }];
    let rest = [Transform::IDENTITY];
    // 0.05 of `a` and 0.05 of the rest (threshold 0.1): halfway.
    let out = blend(&[BlendLayer::new(&a, 0.05)], &[], &rest);
    assert!((out[0].translation - Vec3::X * 0.5).length() < 1e-6);
    // Nothing weighed at all: the rest pose.
    let out = blend(&[BlendLayer::new(&a, 0.0)], &[], &rest);
    assert_eq!(out[0], rest[0]);
    // NaN and negative weights count as zero.
    let out = blend(
        &[BlendLayer::new(&a, f32::NAN), BlendLayer::new(&a, -1.0)],
        &[],
        &rest,
    );
    assert_eq!(out[0], rest[0]);
}

#[test]
fn bad_poses_and_clips_are_errors() {
    let rest = [Transform::IDENTITY; 2];
    let short = [Transform::IDENTITY; 1];
    let mut out = [Transform::IDENTITY; 2];
    let err = BlendingJob {
        layers: &[BlendLayer::new(&short, 1.0)],
        additive: &[],
        rest: &rest,
        threshold: 0.1,
        out: &mut out,
    }
    .run()
    .unwrap_err();
    assert!(matches!(
        err,
        AnimationError::LengthMismatch {
            what: "layer pose",
            ..
        }
    ));
    let err = BlendingJob {
        layers: &[BlendLayer::new(&rest, 1.0).masked(&[1.0])],
        additive: &[],
        rest: &rest,
        threshold: 0.1,
        out: &mut out,
    }
    .run()
    .unwrap_err();
    assert_eq!(
        err,
        AnimationError::MaskLength {
            layer: 0,
            got: 1,
            joints: 2
        }
    );
    let s = Spline::from_knots(Interpolation::Linear, &[(0.0, Vec3::ZERO)]).unwrap();
    let clip = Clip::new(
        "far",
        vec![JointTrack {
            joint: 5,
            curve: JointCurve::Scale(s),
        }],
    );
    let err = SamplingJob {
        clip: &clip,
        time: 0.0,
        cache: &mut SamplingCache::default(),
        rest: &rest,
        out: &mut out,
    }
    .run()
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "clip `far` animates joint 5, but the pose has 2 joints"
    );
}

/// A clip whose tracks share their key times (as in a baked glTF animation), with a
/// translation, rotation and scale track or none on each joint; the rotations turn by
/// up to 180° per key, either sign, so some slerps leave the series for the exact
/// formula.
fn shared_times_clip() -> impl Strategy<Value = (Clip, Vec<f32>, Vec<[bool; 3]>)> {
    (
        prop::collection::vec(0.05f32..1.0, 2..9),
        prop::collection::vec(prop::array::uniform3(any::<bool>()), 1..12),
    )
        .prop_flat_map(|(gaps, parts)| {
            let keys = gaps.len();
            let joints = parts.len();
            (
                Just(gaps),
                Just(parts),
                prop::collection::vec(
                    (
                        prop::array::uniform3(-2.0f32..2.0),
                        prop::array::uniform3(-1.0f32..1.0),
                        0.0f32..std::f32::consts::PI,
                        any::<bool>(),
                        prop::array::uniform3(0.5f32..2.0),
                    ),
                    keys * joints,
                ),
            )
        })
        .prop_map(|(gaps, parts, keys)| {
            let times: Vec<f32> = gaps
                .iter()
                .scan(0.0f32, |t, g| {
                    *t += g;
                    Some(*t)
                })
                .collect();
            let n = times.len();
            let mut tracks = Vec::new();
            for (j, p) in parts.iter().enumerate() {
                let at = |k: usize| &keys[j * n + k];
                let mut q = Quat::IDENTITY;
                let rotations: Vec<(f32, Quat)> = (0..n)
                    .map(|k| {
                        let (_, axis, angle, flip, _) = at(k);
                        let axis = Vec3::from(*axis).try_normalize().unwrap_or(Vec3::Y);
                        q = (Quat::from_axis_angle(axis, *angle) * q).normalize();
                        (times[k], if *flip { -q } else { q })
                    })
                    .collect();
                let line = |f: &dyn Fn(usize) -> Vec3| {
                    let knots: Vec<(f32, Vec3)> = (0..n).map(|k| (times[k], f(k))).collect();
                    Spline::from_knots(Interpolation::Linear, &knots).unwrap()
                };
                let joint = j as u32;
                if p[0] {
                    let curve = JointCurve::Translation(line(&|k| Vec3::from(at(k).0)));
                    tracks.push(JointTrack { joint, curve });
                }
                if p[1] {
                    let q = QuatSpline::from_knots(QuatInterpolation::Slerp, &rotations).unwrap();
                    let curve = JointCurve::Rotation(q);
                    tracks.push(JointTrack { joint, curve });
                }
                if p[2] {
                    let curve = JointCurve::Scale(line(&|k| Vec3::from(at(k).4)));
                    tracks.push(JointTrack { joint, curve });
                }
            }
            (Clip::new("baked", tracks), times, parts)
        })
        .prop_filter("a track", |(clip, _, _)| !clip.tracks().is_empty())
}

proptest! {
    /// A clip keyed at shared times samples all its tracks together, and each joint
    /// gets what its own tracks' splines give, bit for bit: between keys, at keys,
    /// before the first and after the last, forwards and after seeks.
    #[test]
    fn a_clip_keyed_at_shared_times_samples_as_its_tracks_do_bit_for_bit(
        (clip, times, _parts) in shared_times_clip(),
        fractions in prop::collection::vec(-0.2f32..1.2, 1..30),
        rest in pose(12),
    ) {
        prop_assert!(clip.shares_key_times());
        let rest = &rest[..clip.max_joint().unwrap() as usize + 1];
        let end = *times.last().unwrap();
        let mut at: Vec<f32> = fractions.iter().map(|f| f * end).collect();
        at.extend(&times);
        let mut cache = SamplingCache::default();
        let mut out = vec![Transform::IDENTITY; rest.len()];
        for &t in &at {
            SamplingJob { clip: &clip, time: t, cache: &mut cache, rest, out: &mut out }
                .run()
                .unwrap();
            let mut want = rest.to_vec();
            for track in clip.tracks() {
                let w = &mut want[track.joint as usize];
                match &track.curve {
                    JointCurve::Translation(s) => w.translation = s.at(t),
                    JointCurve::Rotation(s) => w.rotation = s.at(t),
                    JointCurve::Scale(s) => w.scale = s.at(t),
                    _ => unreachable!(),
                }
            }
            for (j, (o, w)) in out.iter().zip(&want).enumerate() {
                prop_assert_eq!(bits(o), bits(w), "joint {} at {}", j, t);
            }
        }
    }

    /// A two-layer blend done in place over the first pose gives the blending job's
    /// bits, at any weights (zero, negative, NaN, tiny and large included); where the
    /// job would fill in the rest pose it declines and leaves the pose alone.
    #[test]
    fn a_blend_in_place_gives_the_blending_jobs_bits(
        (a, b, rest) in (1usize..12).prop_flat_map(|n| (pose(n), pose(n), pose(n))),
        weights in prop::array::uniform2(prop_oneof![
            Just(0.0f32), Just(-1.0), Just(f32::NAN), Just(1.0), Just(0.04), 0.0f32..3.0,
        ]),
    ) {
        let [wa, wb] = weights;
        let want = blend(&[BlendLayer::new(&a, wa), BlendLayer::new(&b, wb)], &[], &rest);
        let mut got = a.clone();
        let done = blend_pair_in_place(&mut got, wa, &b, wb, &rest, 0.1).unwrap();
        let sane = |w: f32| if w > 0.0 && w.is_finite() { w } else { 0.0 };
        prop_assert_eq!(done, sane(wa) + sane(wb) >= 0.1);
        let expected = if done { &want } else { &a };
        for (j, (g, w)) in got.iter().zip(expected).enumerate() {
            prop_assert_eq!(bits(g), bits(w), "joint {}", j);
        }
    }
}

#[test]
fn clips_that_do_not_share_key_times_or_interpolate_otherwise_sample_track_by_track() {
    let line = |kind, keys: &[(f32, Vec3)]| Spline::from_knots(kind, keys).unwrap();
    let (a, b) = (Vec3::ZERO, Vec3::ONE);
    let track = |curve| JointTrack { joint: 0, curve };
    let other_times = Clip::new(
        "other times",
        vec![
            track(JointCurve::Translation(line(
                Interpolation::Linear,
                &[(0.0, a), (1.0, b)],
            ))),
            track(JointCurve::Scale(line(
                Interpolation::Linear,
                &[(0.0, a), (2.0, b)],
            ))),
        ],
    );
    let stepped = Clip::new(
        "stepped",
        vec![track(JointCurve::Translation(line(
            Interpolation::Step,
            &[(0.0, a), (1.0, b)],
        )))],
    );
    let shared = Clip::new(
        "shared",
        vec![track(JointCurve::Translation(line(
            Interpolation::Linear,
            &[(0.0, a), (1.0, b)],
        )))],
    );
    assert!(!other_times.shares_key_times());
    assert!(!stepped.shares_key_times());
    assert!(shared.shares_key_times());
    let rest = [Transform::IDENTITY];
    for (clip, want) in [(&other_times, [0.5, 0.25]), (&stepped, [0.0, 1.0])] {
        let mut out = [Transform::IDENTITY];
        SamplingJob {
            clip,
            time: 0.5,
            cache: &mut SamplingCache::default(),
            rest: &rest,
            out: &mut out,
        }
        .run()
        .unwrap();
        assert_eq!(out[0].translation, Vec3::splat(want[0]), "{}", clip.name());
        assert_eq!(out[0].scale, Vec3::splat(want[1]), "{}", clip.name());
    }
}
