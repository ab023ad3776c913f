//! Blend space weights and the player's 2D blend spaces: weights are non-negative, sum
//! to 1, reproduce a clip exactly at its own point and move continuously; a 2D space
//! at a clip's point poses exactly that clip; a cross-fade into a space ends on it.

use std::sync::Arc;

use proptest::prelude::*;
use tendon_core::animation::{
    AnimationPlayer, BlendPoints, Clip, FadeCurve, JointCurve, JointTrack, line_weights,
    plane_weights,
};
use tendon_core::glam::{Vec2, Vec3};
use tendon_core::skeleton::Transform;
use tendon_core::spline::{Interpolation, Spline};

fn points(n: usize) -> impl Strategy<Value = Vec<Vec2>> {
    prop::collection::vec((-5.0f32..5.0, -5.0f32..5.0), n)
        .prop_map(|v| v.into_iter().map(|(x, y)| Vec2::new(x, y)).collect())
}

/// Points at least `gap` apart (gradient band weights need distinct points to be
/// exact at each).
fn distinct(p: &[Vec2], gap: f32) -> bool {
    p.iter()
        .enumerate()
        .all(|(i, a)| p[..i].iter().all(|b| a.distance(*b) >= gap))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn plane_weights_are_a_partition_of_unity(pts in points(6), x in -8.0f32..8.0, y in -8.0f32..8.0) {
        let mut w = [0.0f32; 6];
        plane_weights(&pts, Vec2::new(x, y), &mut w);
        prop_assert!(w.iter().all(|&v| (0.0..=1.0).contains(&v)), "{w:?}");
        prop_assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{w:?}");
    }

    #[test]
    fn plane_weights_are_exact_at_each_clip(pts in points(5)) {
        prop_assume!(distinct(&pts, 1e-2));
        for (i, p) in pts.iter().enumerate() {
            let mut w = [0.0f32; 5];
            plane_weights(&pts, *p, &mut w);
            for (j, &v) in w.iter().enumerate() {
                prop_assert_eq!(v, if i == j { 1.0 } else { 0.0 }, "clip {} at clip {}'s point: {:?}", j, i, w);
            }
        }
    }

    #[test]
    fn plane_weights_move_continuously(pts in points(4), x in -4.0f32..4.0, y in -4.0f32..4.0, dx in -1.0f32..1.0, dy in -1.0f32..1.0) {
        prop_assume!(distinct(&pts, 0.5));
        // A step of 1e-4 moves no weight by more than a bound proportional to it
        // (1/(closest pair's distance) per unit, with room).
        let h = 1e-4;
        let d = Vec2::new(dx, dy).normalize_or_zero() * h;
        let (mut a, mut b) = ([0.0f32; 4], [0.0f32; 4]);
        plane_weights(&pts, Vec2::new(x, y), &mut a);
        plane_weights(&pts, Vec2::new(x, y) + d, &mut b);
        for (p, q) in a.iter().zip(&b) {
            prop_assert!((p - q).abs() < 0.02, "{a:?} -> {b:?}");
        }
    }

    #[test]
    fn line_weights_interpolate_neighbours(x in -3.0f32..6.0) {
        let values = [0.0, 1.0, 2.5, 4.0];
        let mut w = [0.0f32; 4];
        line_weights(&values, x, &mut w);
        prop_assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        // The weighted value is x itself inside the range, the nearest end outside.
        let at: f32 = w.iter().zip(&values).map(|(w, v)| w * v).sum();
        prop_assert!((at - x.clamp(0.0, 4.0)).abs() < 1e-5, "{w:?} gives {at} for {x}");
        prop_assert!(w.iter().filter(|&&v| v > 0.0).count() <= 2);
    }
}

#[test]
fn plane_weights_of_degenerate_input_are_safe() {
    let mut w = [0.0f32; 3];
    // Nothing to weigh.
    plane_weights(&[], Vec2::ZERO, &mut []);
    // One clip takes everything; a value that is not finite gives the first.
    plane_weights(&[Vec2::new(3.0, 1.0)], Vec2::new(-9.0, 9.0), &mut w[..1]);
    assert_eq!(w[0], 1.0);
    let pts = [Vec2::ZERO, Vec2::X, Vec2::Y];
    plane_weights(&pts, Vec2::new(f32::NAN, 0.0), &mut w);
    assert_eq!(w, [1.0, 0.0, 0.0]);
    // Two clips at one point share it.
    plane_weights(&[Vec2::X, Vec2::X, Vec2::Y], Vec2::X, &mut w);
    assert_eq!(w, [0.5, 0.5, 0.0]);
}

/// Three one-joint clips, each moving the joint along its own axis at its own length.
fn clips() -> Vec<Arc<Clip>> {
    let line = |to: Vec3, len: f32| {
        Spline::from_knots(Interpolation::Linear, &[(0.0, Vec3::ZERO), (len, to)]).unwrap()
    };
    [(Vec3::X, 1.0), (Vec3::Y, 2.0), (Vec3::Z, 0.5)]
        .iter()
        .enumerate()
        .map(|(i, &(to, len))| {
            Arc::new(Clip::new(
                format!("c{i}"),
                vec![JointTrack {
                    joint: 0,
                    curve: JointCurve::Translation(line(to, len)),
                }],
            ))
        })
        .collect()
}

#[test]
fn a_2d_space_at_a_clips_point_poses_that_clip_exactly() {
    let clips = clips();
    let rest = [Transform::IDENTITY];
    let pts = [
        (0, Vec2::ZERO),
        (1, Vec2::new(2.0, 0.0)),
        (2, Vec2::new(0.0, 2.0)),
    ];
    let mut p = AnimationPlayer::playing(0);
    p.play_blend_space_2d(&pts, Vec2::new(2.0, 0.0));
    for _ in 0..7 {
        p.advance(0.05, &clips, &[]);
    }
    let mut out = [Transform::IDENTITY];
    p.pose(&clips, &rest, &mut out).unwrap();
    // Clip 1 alone, at the phase: 0.35 s at the space's rate (clip 1's, 1/2 a second).
    let phase = p.blend_phase().unwrap();
    assert!((phase - 0.35 / 2.0).abs() < 1e-6, "{phase}");
    let expected = Vec3::Y * (phase * 2.0 / 2.0);
    assert!(
        out[0].translation.abs_diff_eq(expected, 1e-6),
        "{:?}",
        out[0]
    );
    // Between clips, every clip's share shows in the pose and the phase rate is the
    // weighted one.
    p.set_blend_parameter_2d(Vec2::new(1.0, 1.0));
    let w: Vec<f32> = p.weights().map(|(_, w)| w).collect();
    assert!(
        (w.iter().sum::<f32>() - 1.0).abs() < 1e-6 && w.iter().all(|&x| x > 0.0),
        "{w:?}"
    );
}

#[test]
fn a_cross_fade_into_a_space_starts_from_the_clip_and_ends_on_the_space() {
    let clips = clips();
    let rest = [Transform::IDENTITY];
    let mut p = AnimationPlayer::playing(2);
    p.advance(0.2, &clips, &[]);
    let mut before = [Transform::IDENTITY];
    p.pose(&clips, &rest, &mut before).unwrap();
    let pts = [(0, 0.0), (1, 1.0)];
    p.cross_fade_blend_space(
        BlendPoints::Line(&pts),
        Vec2::new(0.25, 0.0),
        0.5,
        FadeCurve::Linear,
    );
    let mut at_switch = [Transform::IDENTITY];
    p.pose(&clips, &rest, &mut at_switch).unwrap();
    assert_eq!(before, at_switch, "the fade starts from what was shown");
    // Mid-fade: the old clip has half, the space's two clips share the rest 3:1.
    p.advance(0.25, &clips, &[]);
    let w: Vec<(usize, f32)> = p.weights().map(|(c, w)| (c.clip, w)).collect();
    let get = |c: usize| w.iter().find(|x| x.0 == c).map_or(0.0, |x| x.1);
    assert!(
        (get(2) - 0.5).abs() < 1e-6
            && (get(0) - 0.375).abs() < 1e-6
            && (get(1) - 0.125).abs() < 1e-6,
        "{w:?}"
    );
    // Moving the parameter mid-fade moves the space's share only.
    p.set_blend_parameter(0.75);
    let w: Vec<(usize, f32)> = p.weights().map(|(c, w)| (c.clip, w)).collect();
    let get = |c: usize| w.iter().find(|x| x.0 == c).map_or(0.0, |x| x.1);
    assert!(
        (get(2) - 0.5).abs() < 1e-6 && (get(0) - 0.125).abs() < 1e-6,
        "{w:?}"
    );
    // After it, the space alone, its clips kept even at weight 0.
    p.advance(0.3, &clips, &[]);
    p.set_blend_parameter(0.0);
    let w: Vec<(usize, f32)> = p.weights().map(|(c, w)| (c.clip, w)).collect();
    assert_eq!(w, vec![(0, 1.0), (1, 0.0)]);
    p.set_blend_parameter(1.0);
    let w: Vec<(usize, f32)> = p.weights().map(|(c, w)| (c.clip, w)).collect();
    assert_eq!(w, vec![(0, 0.0), (1, 1.0)]);
    let mut out = [Transform::IDENTITY];
    p.pose(&clips, &rest, &mut out).unwrap();
    assert!(out[0].translation.is_finite());
}
