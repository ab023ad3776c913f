//! The seed's table of spline properties, measured for every interpolation kind:
//! interpolation through the knots, C0/C1/C2 continuity at interior knots by finite
//! differences, and locality (moving one knot changes the curve only near it).
//! Each test prints what it measured.

use proptest::prelude::*;
use tendon_core::glam::{Quat, Vec3};
use tendon_core::spline::{
    Cursor, Interpolation, QuatInterpolation, QuatSpline, Spline, SplineError, sample_tracks,
};

const KINDS: [Interpolation; 8] = [
    Interpolation::Step,
    Interpolation::Linear,
    Interpolation::CatmullRom,
    Interpolation::CentripetalCatmullRom,
    Interpolation::Hermite,
    Interpolation::Bezier,
    Interpolation::NaturalCubic,
    Interpolation::BSpline,
];

/// Uniformly spaced knots (B-spline is uniform in knot index) with uneven values.
fn values() -> Vec<f32> {
    vec![0.0, 2.0, -1.0, 3.0, 0.5, 4.0, -2.0, 1.0]
}

fn build(kind: Interpolation, vals: &[f32]) -> Spline<f32> {
    // Hermite gets tangents that agree in and out (C1); Bezier gets collinear,
    // balanced handles (C1) — what an animator's "smooth" key means.
    let knots: Vec<(f32, f32, [f32; 2])> = vals
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let prev = vals[i.saturating_sub(1)];
            let next = vals[(i + 1).min(vals.len() - 1)];
            let slope = (next - prev) / 2.0;
            let h = match kind {
                Interpolation::Bezier => [v - slope / 3.0, v + slope / 3.0],
                _ => [slope, slope],
            };
            (i as f32, v, h)
        })
        .collect();
    Spline::from_knots_with_handles(kind, &knots).unwrap()
}

/// One-sided derivative of `order` (0, 1 or 2) at `t`, sampling only on the side
/// `dir` (+1 right, -1 left), second-order accurate.
fn one_sided(s: &Spline<f32>, t: f32, order: u32, dir: f32) -> f32 {
    let h = 1e-2f32;
    let base = t + dir * 1e-4;
    let f = |k: f32| s.at(base + dir * k * h);
    match order {
        0 => f(0.0),
        1 => dir * (-3.0 * f(0.0) + 4.0 * f(1.0) - f(2.0)) / (2.0 * h),
        _ => (2.0 * f(0.0) - 5.0 * f(1.0) + 4.0 * f(2.0) - f(3.0)) / (h * h),
    }
}

fn derivative(s: &Spline<f32>, t: f32, order: u32, h: f32) -> f32 {
    match order {
        0 => s.at(t),
        _ => (derivative(s, t + h, order - 1, h) - derivative(s, t - h, order - 1, h)) / (2.0 * h),
    }
}

/// Largest jump of the `order`-th derivative across interior knots.
fn jump(s: &Spline<f32>, order: u32) -> f32 {
    let mut worst = 0.0f32;
    for k in 1..(s.keys().len() - 1) {
        let t = s.keys()[k];
        worst = worst.max((one_sided(s, t, order, -1.0) - one_sided(s, t, order, 1.0)).abs());
    }
    worst
}

#[test]
fn property_table() {
    let vals = values();
    println!("kind                   interp   C0      C1      C2      local");
    for kind in KINDS {
        let s = build(kind, &vals);
        let interp = vals
            .iter()
            .enumerate()
            .map(|(i, &v)| (s.at(i as f32) - v).abs())
            .fold(0.0f32, f32::max);
        let (c0, c1, c2) = (jump(&s, 0), jump(&s, 1), jump(&s, 2));
        // Locality: move knot 1 and see how far from it the curve changes.
        let mut moved = vals.clone();
        moved[1] += 1.0;
        let s2 = build(kind, &moved);
        let far = (0..=70)
            .map(|i| i as f32 * 0.1)
            .filter(|&t| t >= 4.0)
            .map(|t| (s.at(t) - s2.at(t)).abs())
            .fold(0.0f32, f32::max);
        let name = format!("{kind:?}");
        println!("{name:<22} {interp:<8.1e} {c0:<7.3} {c1:<7.3} {c2:<7.3} {far:.1e}");

        let interpolates = interp < 1e-5;
        // A real jump is O(1) on these values; a smooth join measures O(h²) plus rounding.
        let (is_c0, is_c1, is_c2) = (c0 < 0.01, c1 < 0.02, c2 < 0.3);
        let local = far == 0.0;
        match kind {
            Interpolation::Step => assert!(interpolates && !is_c0 && local),
            Interpolation::Linear => assert!(interpolates && is_c0 && !is_c1 && local),
            Interpolation::CatmullRom
            | Interpolation::CentripetalCatmullRom
            | Interpolation::Hermite
            | Interpolation::Bezier => {
                assert!(
                    interpolates && is_c0 && is_c1 && !is_c2 && local,
                    "{kind:?}"
                )
            }
            Interpolation::NaturalCubic => assert!(interpolates && is_c2 && !local),
            Interpolation::BSpline => assert!(!interpolates && is_c2 && local),
        }
    }
}

#[test]
fn hermite_and_bezier_with_broken_handles_are_only_c0() {
    let knots = [
        (0.0, 0.0f32, [0.0, 0.0]),
        (1.0, 1.0, [3.0, -3.0]),
        (2.0, 0.0, [0.0, 0.0]),
    ];
    let h = Spline::from_knots_with_handles(Interpolation::Hermite, &knots).unwrap();
    assert!(jump(&h, 0) < 0.1 && jump(&h, 1) > 1.0);
    // glTF CUBICSPLINE: tangents scale with the segment's duration.
    let g = Spline::from_knots_with_handles(
        Interpolation::Hermite,
        &[(0.0, 0.0f32, [0.0, 2.0]), (2.0, 0.0, [0.0, 0.0])],
    )
    .unwrap();
    let expected = tendon_core::spline::cubic_unit_spline(0.25, 0.0f32, 0.0, 2.0 * 2.0, 0.0);
    assert_eq!(g.at(0.5), expected);
    let b = Spline::from_knots_with_handles(
        Interpolation::Bezier,
        &[(0.0, 0.0f32, [0.0, 1.0]), (1.0, 0.0, [1.0, 0.0])],
    )
    .unwrap();
    // Control points 0, 1, 1, 0 at u = 1/2: (0 + 3 + 3 + 0) / 8.
    assert_eq!(b.at(0.5), 0.75);
}

#[test]
fn natural_cubic_has_zero_curvature_at_ends() {
    let s = build(Interpolation::NaturalCubic, &values());
    let h = 1e-2;
    let end = derivative(&s, h * 2.0, 2, h);
    assert!(end.abs() < 0.6, "second derivative near the start: {end}");
}

#[test]
fn editing_api() {
    let mut s: Spline<Vec3> = Spline::default();
    assert!(!s.any());
    s.set(2.0, Vec3::X).unwrap();
    s.set(1.0, Vec3::Y).unwrap();
    s.set(3.0, Vec3::Z).unwrap();
    s.set(2.0, Vec3::ONE).unwrap(); // replaces
    assert_eq!(s.keys(), &[1.0, 2.0, 3.0]);
    assert!(s.has(2.0) && !s.has(2.5));
    assert_eq!(s.at(2.0), Vec3::ONE);
    assert!(s.erase(1.0));
    assert!(!s.erase(1.0));
    s.crop(3.0);
    assert_eq!(s.keys(), &[2.0]);
    s.clear();
    assert!(!s.any());
}

#[test]
fn moving_a_key_keeps_its_value_and_handles() {
    // Hermite tangents and Bezier control points belong to the key and move with it;
    // segments that do not touch the key are unchanged.
    for kind in [Interpolation::Hermite, Interpolation::Bezier] {
        let knots = [
            (0.0, 0.0, [0.0, 0.0]),
            (1.0, 2.0, [-3.0, 5.0]),
            (4.0, 1.0, [0.5, 0.5]),
            (5.0, -1.0, [0.0, 0.0]),
        ];
        let mut s = Spline::from_knots_with_handles(kind, &knots).unwrap();
        let before = s.clone();
        assert_eq!(s.move_key(1.0, 1.5), Ok(true));
        assert_eq!(s.keys(), &[0.0, 1.5, 4.0, 5.0]);
        assert_eq!(s.handles()[1], [-3.0, 5.0], "{kind:?}");
        assert_eq!(s.at(1.5), 2.0);
        // Far from the moved key (the last segment) nothing changed.
        assert_eq!(s.at(4.5), before.at(4.5), "{kind:?}");
        // Moving onto another key replaces it; moving a missing key is a no-op.
        assert_eq!(s.move_key(1.5, 4.0), Ok(true));
        assert_eq!(s.keys(), &[0.0, 4.0, 5.0]);
        assert_eq!((s.at(4.0), s.handles()[1]), (2.0, [-3.0, 5.0]));
        assert_eq!(s.move_key(2.0, 3.0), Ok(false));
        // A non-finite destination is refused and loses nothing.
        let kept = s.clone();
        assert!(matches!(
            s.move_key(4.0, f32::NAN),
            Err(SplineError::NonFiniteTime { .. })
        ));
        assert_eq!(s, kept);
    }
}

#[test]
fn bad_input_gets_typed_errors_and_no_nan_out() {
    let mut s: Spline<f32> = Spline::default();
    assert!(matches!(
        s.set(f32::NAN, 1.0),
        Err(SplineError::NonFiniteTime { index: 0, .. })
    ));
    assert!(matches!(
        s.set(1.0, f32::INFINITY),
        Err(SplineError::NonFiniteValue { .. })
    ));
    assert!(matches!(
        Spline::from_knots(
            Interpolation::Linear,
            &[(1.0, 0.0f32), (0.0, 1.0), (1.0, 2.0)]
        ),
        Err(SplineError::DuplicateTime {
            first: 0,
            second: 2,
            time: 1.0
        })
    ));
    assert!(!s.any(), "failed sets leave no knot");
    s.set(0.0, 1.0).unwrap();
    s.set(1.0, 2.0).unwrap();
    for kind in KINDS {
        s.set_kind(kind);
        for t in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1e30, 1e30] {
            assert!(s.at(t).is_finite(), "{kind:?} at {t}");
        }
    }
    assert!(QuatSpline::default().at(f32::NAN).is_finite());
    assert!(matches!(
        QuatSpline::default().set(0.0, Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)),
        Err(SplineError::NonFiniteValue { .. })
    ));
}

#[test]
fn squad_is_smooth_and_unit() {
    let keys: Vec<(f32, Quat)> = (0..5)
        .map(|i| {
            (
                i as f32,
                Quat::from_euler(
                    tendon_core::glam::EulerRot::YXZ,
                    i as f32 * 0.7,
                    (i * i) as f32 * 0.2,
                    0.1,
                ),
            )
        })
        .collect();
    let slerp = QuatSpline::from_knots(QuatInterpolation::Slerp, &keys).unwrap();
    let squad = QuatSpline::from_knots(QuatInterpolation::Squad, &keys).unwrap();
    // Angular velocity jump across knot 2: squad's is far smaller than slerp's.
    let rate = |s: &QuatSpline, t: f32| {
        let h = 1e-3;
        let (a, b) = (s.at(t - h), s.at(t + h));
        let d = a.conjugate() * b;
        let d = if d.w < 0.0 { -d } else { d };
        Vec3::new(d.x, d.y, d.z) * (1.0 / h)
    };
    let jump = |s: &QuatSpline| (rate(s, 2.0 - 0.01) - rate(s, 2.0 + 0.01)).length();
    println!(
        "angular-rate jump at a key: slerp {:.3}, squad {:.3}",
        jump(&slerp),
        jump(&squad)
    );
    assert!(jump(&squad) < 0.3 * jump(&slerp));
    for i in 0..=40 {
        let q = squad.at(i as f32 * 0.1);
        assert!((q.length() - 1.0).abs() < 1e-5);
        if i % 10 == 0 {
            assert!(
                q.angle_between(keys[i / 10].1) < 1e-3,
                "passes through key {}",
                i / 10
            );
        }
    }
}

/// Slerp in f64 by its definition (shortest path, `sin` weights).
fn slerp_f64(a: Quat, b: Quat, t: f64) -> [f64; 4] {
    let (a, b) = (a.to_array().map(f64::from), b.to_array().map(f64::from));
    let mut cos: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    let sign = if cos < 0.0 { -1.0 } else { 1.0 };
    cos *= sign;
    let theta = cos.min(1.0).acos();
    let (wa, wb) = if theta < 1e-12 {
        (1.0 - t, t)
    } else {
        (
            ((1.0 - t) * theta).sin() / theta.sin(),
            (t * theta).sin() / theta.sin(),
        )
    };
    let q: Vec<f64> = (0..4).map(|i| sign * a[i] * wa + b[i] * wb).collect();
    let len = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    [q[0] / len, q[1] / len, q[2] / len, q[3] / len]
}

proptest! {
    /// Tendon's slerp (a series for segments under 45.6°, the exact formula past them)
    /// against the definition in f64, at every angle up to 180° (both hemispheres) and
    /// down to the tiny steps of densely keyed clips.
    #[test]
    fn slerp_matches_its_definition(
        axis_a in prop::array::uniform3(-1.0f32..1.0),
        axis_b in prop::array::uniform3(-1.0f32..1.0),
        angle_a in -3.2f32..3.2,
        log_step in -7.0f32..0.5,
        t in 0.0f32..=1.0,
    ) {
        let (axis_a, axis_b) = (Vec3::from(axis_a), Vec3::from(axis_b));
        prop_assume!(axis_a.length() > 0.1 && axis_b.length() > 0.1);
        let a = Quat::from_axis_angle(axis_a.normalize(), angle_a);
        // b is a away by 10^log_step radians (up to about 3.2).
        let b = (Quat::from_axis_angle(axis_b.normalize(), 10f32.powf(log_step)) * a).normalize();
        let got = tendon_core::spline::slerp(a, b, t);
        let want = slerp_f64(a, b, f64::from(t));
        let err = (0..4)
            .map(|i| (f64::from(got.to_array()[i]) - want[i]).abs())
            .fold(0.0, f64::max);
        prop_assert!(err < 4e-7, "slerp off by {err:e}: {got:?} vs {want:?}");
        prop_assert!((got.length() - 1.0).abs() < 1e-6);
    }

    /// Four pairs slerped at once give four scalar slerps' bits, whatever mix of
    /// near, far and opposite-hemisphere pairs the lanes hold.
    #[test]
    fn four_lane_slerp_equals_four_slerps(
        axes in prop::array::uniform4(prop::array::uniform3(-1.0f32..1.0)),
        angles in prop::array::uniform4(-3.2f32..3.2),
        log_steps in prop::array::uniform4(-7.0f32..0.5),
        flips in prop::array::uniform4(any::<bool>()),
        t in prop::array::uniform4(0.0f32..=1.0),
    ) {
        let pair = |i: usize| {
            let axis = Vec3::from(axes[i]).try_normalize().unwrap_or(Vec3::Y);
            let a = Quat::from_axis_angle(axis, angles[i]);
            let b = (Quat::from_axis_angle(Vec3::new(axis.y, axis.z, axis.x), 10f32.powf(log_steps[i])) * a).normalize();
            (a, if flips[i] { -b } else { b })
        };
        let pairs: [(Quat, Quat); 4] = std::array::from_fn(pair);
        let got = tendon_core::spline::slerp4(pairs.map(|p| p.0), pairs.map(|p| p.1), t);
        for i in 0..4 {
            let want = tendon_core::spline::slerp(pairs[i].0, pairs[i].1, t[i]);
            prop_assert_eq!(got[i].to_array().map(f32::to_bits), want.to_array().map(f32::to_bits));
        }
    }

    #[test]
    fn cursor_sampling_equals_search(
        vals in prop::collection::vec(-10.0f32..10.0, 2..30),
        gaps in prop::collection::vec(0.01f32..2.0, 30),
        times in prop::collection::vec(-5.0f32..70.0, 1..50),
        kind_index in 0usize..8,
    ) {
        let mut t = 0.0;
        let knots: Vec<(f32, f32)> = vals.iter().zip(&gaps).map(|(&v, &g)| { t += g; (t, v) }).collect();
        let s = Spline::from_knots(KINDS[kind_index], &knots).unwrap();
        let mut cursor = Cursor::default();
        let mut sorted = times.clone();
        sorted.sort_by(f32::total_cmp);
        // Monotonic playback, then arbitrary jumps: a cursor never changes the answer.
        for &t in sorted.iter().chain(times.iter()) {
            prop_assert_eq!(s.at_with(t, &mut cursor).to_bits(), s.at(t).to_bits());
        }
    }

    #[test]
    fn catmull_rom_interpolates_every_knot(
        vals in prop::collection::vec(-100.0f32..100.0, 1..20),
        gaps in prop::collection::vec(0.05f32..3.0, 20),
    ) {
        let mut t = 0.0;
        let knots: Vec<(f32, Vec3)> = vals.iter().zip(&gaps).map(|(&v, &g)| { t += g; (t, Vec3::new(v, -v, 2.0 * v)) }).collect();
        let s = Spline::from_knots(Interpolation::CatmullRom, &knots).unwrap();
        for &(t, v) in &knots {
            prop_assert!((s.at(t) - v).abs().max_element() <= 1e-4 * (1.0 + v.abs().max_element()));
        }
    }
}

#[test]
fn sample_tracks_matches_individual_sampling() {
    let tracks: Vec<Spline<Vec3>> = (0..50)
        .map(|i| {
            let knots: Vec<(f32, Vec3)> = (0..10)
                .map(|k| (k as f32 * 0.5, Vec3::splat((i * k) as f32 % 7.0)))
                .collect();
            Spline::from_knots(Interpolation::CatmullRom, &knots).unwrap()
        })
        .collect();
    let mut cursors = vec![Cursor::default(); tracks.len()];
    let mut out = vec![Vec3::ZERO; tracks.len()];
    for step in 0..100 {
        let t = step as f32 * 0.05;
        sample_tracks(&tracks, t, &mut cursors, &mut out);
        for (s, o) in tracks.iter().zip(&out) {
            assert_eq!(*o, s.at(t));
        }
    }
}

proptest! {
    #[test]
    fn baked_tracks_match_splines(
        vals in prop::collection::vec(-10.0f32..10.0, 0..12),
        gaps in prop::collection::vec(0.05f32..2.0, 12),
        times in prop::collection::vec(-2.0f32..30.0, 1..40),
        kind_index in 0usize..8,
    ) {
        let mut t = 0.0;
        let knots: Vec<(f32, Vec3)> = vals.iter().zip(&gaps).map(|(&v, &g)| { t += g; (t, Vec3::new(v, 1.0 - v, 0.5 * v)) }).collect();
        let kind = KINDS[kind_index];
        let s = Spline::from_knots(kind, &knots).unwrap();
        let other = Spline::from_knots(kind, &[(0.0, Vec3::ONE), (1.0, Vec3::ZERO)]).unwrap();
        let baked = tendon_core::spline::BakedTracks::new(&[other.clone(), s.clone()]);
        let mut cursors = [Cursor::default(); 2];
        let mut sorted = times.clone();
        sorted.sort_by(f32::total_cmp);
        for &t in sorted.iter().chain(&times) {
            let b = baked.sample(1, t, &mut cursors[1]);
            let r = s.at(t);
            prop_assert!((b - r).abs().max_element() <= 2e-4 * (1.0 + r.abs().max_element()), "{:?} at {}: baked {} vs {}", kind, t, b, r);
            prop_assert!((baked.sample(0, t, &mut cursors[0]) - other.at(t)).abs().max_element() <= 1e-5);
        }
        for &(t, v) in &knots {
            if kind != Interpolation::BSpline {
                prop_assert!((baked.sample(1, t, &mut cursors[1]) - v).abs().max_element() <= 1e-5 * (1.0 + v.abs().max_element()));
            }
        }
    }
}
