//! Every number in `shared/docs/scotty3d-semantics.md`, reproduced through the public
//! API of `tendon_core` (and the values of Scotty3D's own A4 tests they come from).

use tendon_core::collide::{NoCollision, StaticCollider};
use tendon_core::glam::{Affine3A, Mat4, Quat, Vec3};
use tendon_core::particles::{EmitterParams, Mt19937, Particle, ParticleSystem};
use tendon_core::skeleton::BoneRig;
use tendon_core::skin::{BoneWeights, assign_bone_weights, closest_point_on_line_segment, skin};
use tendon_core::spline::{
    Interpolation, QuatInterpolation, QuatSpline, Spline, cubic_unit_spline,
};

/// Scotty3D's test tolerance.
fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * (1.0 + b.abs().max(a.abs()))
}
fn close3(a: Vec3, b: Vec3) -> bool {
    close(a.x, b.x) && close(a.y, b.y) && close(a.z, b.z)
}

#[test]
fn unit_hermite_check_values() {
    let f = |t| cubic_unit_spline(t, 0.0f32, 1.0, 1.0, -1.0);
    assert!(close(f(0.1), 0.118), "{}", f(0.1));
    assert!(close(f(0.5), 0.75), "{}", f(0.5));
    assert!(close(f(0.9), 1.062), "{}", f(0.9));
    // Vector form gives the same per component.
    let v = cubic_unit_spline(0.1, Vec3::ZERO, Vec3::X, Vec3::X, -Vec3::X);
    assert!(close3(v, Vec3::new(0.118, 0.0, 0.0)));
}

#[test]
fn catmull_rom_ends_and_empty() {
    let empty: Spline<Vec3> = Spline::default();
    assert_eq!(empty.at(3.0), Vec3::ZERO);
    let mut one = Spline::default();
    one.set(2.0, 7.0f32).unwrap();
    for t in [-5.0, 2.0, 9.0] {
        assert_eq!(one.at(t), 7.0);
    }
    let s = Spline::from_knots(
        Interpolation::CatmullRom,
        &[(1.0, 3.0f32), (2.0, 5.0), (4.0, -1.0)],
    )
    .unwrap();
    assert_eq!(s.at(0.0), 3.0);
    assert_eq!(s.at(1.0), 3.0);
    assert_eq!(s.at(4.0), -1.0);
    assert_eq!(s.at(10.0), -1.0);
}

#[test]
fn catmull_rom_linear_knots_exact() {
    let mut s = Spline::default();
    for k in 1..=5 {
        s.set(k as f32, Vec3::new(k as f32, 0.0, 0.0)).unwrap();
    }
    for k in 1..=5 {
        assert_eq!(s.at(k as f32), Vec3::new(k as f32, 0.0, 0.0));
    }
    assert_eq!(s.at(1.5), Vec3::new(1.5, 0.0, 0.0));
    assert_eq!(s.at(2.5), Vec3::new(2.5, 0.0, 0.0));
}

#[test]
fn catmull_rom_mirrors_missing_neighbours() {
    // Knots 0:0, 1:1, 3:0. At t = 0.5 the left neighbour is mirrored: t0 = -1, p0 = -1.
    let s = Spline::from_knots(
        Interpolation::CatmullRom,
        &[(0.0, 0.0f32), (1.0, 1.0), (3.0, 0.0)],
    )
    .unwrap();
    let m0 = (1.0 - -1.0) / (1.0 - -1.0);
    let m1 = (0.0 - 0.0) / (3.0 - 0.0);
    let expected = cubic_unit_spline(0.5, 0.0, 1.0, m0 * 1.0, m1 * 1.0);
    assert_eq!(s.at(0.5), expected);
    // Right end mirrored: t3 = 5, p3 = -1.
    let m0 = (0.0 - 0.0) / (3.0 - 0.0);
    let m1 = (-1.0 - 1.0) / (5.0 - 1.0);
    let expected = cubic_unit_spline(0.25, 1.0, 0.0, m0 * 2.0, m1 * 2.0);
    assert!(close(s.at(1.5), expected), "{} vs {}", s.at(1.5), expected);
}

#[test]
fn quaternion_channels_slerp_piecewise() {
    let a = Quat::IDENTITY;
    let b = Quat::from_rotation_y(90f32.to_radians());
    let c = Quat::from_rotation_y(30f32.to_radians());
    let s =
        QuatSpline::from_knots(QuatInterpolation::Slerp, &[(0.0, a), (1.0, b), (2.0, c)]).unwrap();
    let mid = s.at(0.5);
    assert!(mid.angle_between(Quat::from_rotation_y(45f32.to_radians())) < 1e-3);
    // Piecewise: between 1 and 2 only b and c matter.
    let q = s.at(1.5);
    assert!(q.angle_between(Quat::from_rotation_y(60f32.to_radians())) < 1e-3);
    assert!(s.at(-1.0).angle_between(a) < 1e-3);
    assert!(s.at(3.0).angle_between(c) < 1e-3);
    // Shortest path: a key stored as -q is the same rotation, so no long way round.
    let flipped = QuatSpline::from_knots(QuatInterpolation::Slerp, &[(0.0, a), (1.0, -b)]).unwrap();
    assert!(
        flipped
            .at(0.5)
            .angle_between(Quat::from_rotation_y(45f32.to_radians()))
            < 1e-3
    );
}

fn example_skeleton(pose: bool) -> (BoneRig, u32, u32) {
    let mut s = BoneRig {
        base: Vec3::new(0.0, 0.0, 1.0),
        ..Default::default()
    };
    let root = s.add_bone(None, Vec3::new(1.0, 0.0, 0.0)).unwrap();
    let child = s.add_bone(Some(root), Vec3::new(0.0, 1.0, 0.0)).unwrap();
    if pose {
        s.bones[root as usize].pose = Vec3::new(90.0, 0.0, 0.0);
        s.bones[child as usize].pose = Vec3::new(0.0, 90.0, 0.0);
    }
    (s, root, child)
}

fn assert_mat(m: Mat4, cols: [Vec3; 3], t: Vec3) {
    assert!(close3(m.x_axis.truncate(), cols[0]), "{m}");
    assert!(close3(m.y_axis.truncate(), cols[1]), "{m}");
    assert!(close3(m.z_axis.truncate(), cols[2]), "{m}");
    assert!(close3(m.w_axis.truncate(), t), "{m}");
}

#[test]
fn bind_and_current_pose_example() {
    let (s, _, _) = example_skeleton(true);
    let bind = s.bind_pose();
    assert_eq!(bind[0], Mat4::from_translation(Vec3::new(0.0, 0.0, 1.0)));
    assert_eq!(bind[1], Mat4::from_translation(Vec3::new(1.0, 0.0, 1.0)));
    let cur = s.current_pose();
    assert_mat(
        cur[0],
        [Vec3::Y, -Vec3::X, Vec3::Z],
        Vec3::new(0.0, 0.0, 1.0),
    );
    assert_mat(
        cur[1],
        [-Vec3::Z, -Vec3::X, Vec3::Y],
        Vec3::new(0.0, 1.0, 1.0),
    );
    // base_offset moves the current pose, never the bind pose.
    let mut moved = s.clone();
    moved.base_offset = Vec3::new(2.0, 0.0, 0.0);
    assert_eq!(moved.bind_pose(), bind);
    assert!(close3(
        moved.current_pose()[1].w_axis.truncate(),
        Vec3::new(2.0, 1.0, 1.0)
    ));
    // Tip is P[i] · extent.
    let tip = s.tip_in_current_pose(1).unwrap();
    assert!(close3(tip, cur[1].transform_point3(Vec3::Y)));
}

#[test]
fn gradient_examples() {
    for (pose, dir) in [
        (false, Vec3::new(0.0, 0.0, -1.0)),
        (true, Vec3::new(1.0, 0.0, -1.0)),
    ] {
        let (mut s, root, child) = example_skeleton(pose);
        s.add_handle(child, Vec3::new(0.0, 0.0, 1.0)).unwrap();
        let g = s.gradient_in_current_pose();
        assert!(
            close3(g[root as usize], Vec3::ZERO),
            "root {:?}",
            g[root as usize]
        );
        assert!(
            close3(g[child as usize].normalize(), dir.normalize()),
            "child {:?}",
            g[child as usize]
        );
        // Disabled handles contribute nothing.
        s.handles[0].enabled = false;
        assert!(
            s.gradient_in_current_pose()
                .iter()
                .all(|&v| v == Vec3::ZERO)
        );
    }
}

#[test]
fn ik_converges_to_45_degrees_and_keeps_base() {
    let mut s = BoneRig::default();
    let b = s.add_bone(None, Vec3::new(0.0, 1.0, 0.0)).unwrap();
    s.add_handle(b, Vec3::new(0.0, 1.0, 1.0)).unwrap();
    let mut last = Vec3::splat(f32::NAN);
    for _ in 0..100 {
        s.solve_ik(100);
        last = s.bones[0].pose;
    }
    let again = {
        s.solve_ik(100);
        s.bones[0].pose
    };
    assert!(close3(last, again), "pose still moving: {last} -> {again}");
    assert!((44.9..=45.1).contains(&last.x), "{last}");
    assert!(last.y.abs() < 1e-3 && last.z.abs() < 1e-3, "{last}");
    assert_eq!(s.base, Vec3::ZERO);
    assert_eq!(s.base_offset, Vec3::ZERO);
}

#[test]
fn closest_point_clamps_to_ends() {
    let (a, b) = (Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0));
    assert_eq!(
        closest_point_on_line_segment(a, b, Vec3::new(1.0, 3.0, 0.0)),
        Vec3::new(1.0, 0.0, 0.0)
    );
    assert_eq!(
        closest_point_on_line_segment(a, b, Vec3::new(-4.0, 1.0, 0.0)),
        a
    );
    assert_eq!(
        closest_point_on_line_segment(a, b, Vec3::new(9.0, -1.0, 2.0)),
        b
    );
    assert_eq!(closest_point_on_line_segment(a, a, Vec3::ONE), a);
}

#[test]
fn automatic_weights_follow_the_radius_rule() {
    let mut s = BoneRig::default();
    let r = s.add_bone(None, Vec3::new(0.0, 1.0, 0.0)).unwrap();
    let c = s.add_bone(Some(r), Vec3::new(0.0, 1.0, 0.0)).unwrap();
    s.bones[r as usize].radius = 0.6;
    s.bones[c as usize].radius = 0.4;
    let verts = [
        Vec3::new(0.3, 0.5, 0.0), // only the root: d = 0.3 → (0.6-0.3)/0.6 = 0.5 → 1
        Vec3::new(0.1, 1.0, 0.0), // both: d = 0.1 each → 5/6 and 3/4
        Vec3::new(5.0, 0.0, 0.0), // none
        Vec3::new(0.0, 2.39, 0.0), // child only, d = 0.39
    ];
    let w = assign_bone_weights(&s, &verts);
    assert_eq!(w.of(0).0, &[0]);
    assert!(close(w.of(0).1[0], 1.0));
    let (j, ws) = w.of(1);
    assert_eq!(j, &[0, 1]);
    let (w0, w1) = ((0.6 - 0.1) / 0.6, (0.4 - 0.1) / 0.4);
    assert!(
        close(ws[0], w0 / (w0 + w1)) && close(ws[1], w1 / (w0 + w1)),
        "{ws:?}"
    );
    assert!(
        w.of(2).0.is_empty(),
        "no weight stored for a vertex out of reach"
    );
    assert_eq!(w.of(3).0, &[1]);
}

#[test]
fn skinning_blends_palettes_and_inverse_transposes_normals() {
    // Two joints: identity and a non-uniform scale with a translation, weights ½/½.
    let a = Affine3A::IDENTITY;
    let b = Affine3A::from_scale_rotation_translation(
        Vec3::new(2.0, 1.0, 1.0),
        Quat::IDENTITY,
        Vec3::new(0.0, 3.0, 0.0),
    );
    let w = BoneWeights::from_rows(&[vec![(0, 0.5), (1, 0.5)], vec![]]).unwrap();
    let pos = [Vec3::new(1.0, 1.0, 0.0), Vec3::new(4.0, 5.0, 6.0)];
    let nrm = [Vec3::new(1.0, 1.0, 0.0).normalize(), Vec3::Z];
    let mut op = [Vec3::ZERO; 2];
    let mut on = [Vec3::ZERO; 2];
    skin(&pos, &nrm, &w, &[a, b], &mut op, &mut on).unwrap();
    // Blend = diag(1.5, 1, 1) + T(0, 1.5, 0).
    assert!(close3(op[0], Vec3::new(1.5, 2.5, 0.0)), "{}", op[0]);
    let expected_n = Vec3::new(1.0 / 1.5, 1.0, 0.0).normalize();
    assert!(close3(on[0], expected_n), "{}", on[0]);
    // A vertex with no weights is not moved.
    assert_eq!((op[1], on[1]), (pos[1], nrm[1]));
}

#[test]
fn free_fall_matches_scotty3d() {
    let mut p = Particle {
        position: Vec3::ZERO,
        velocity: Vec3::ZERO,
        age: 1.0,
    };
    let g = Vec3::new(0.0, -9.8, 0.0);
    let mut steps = 1;
    while p.update(&NoCollision, g, 0.2, 0.01) {
        steps += 1;
    }
    assert_eq!(steps, 101);
    assert!(
        close3(p.position, Vec3::new(0.0, -4.949, 0.0)),
        "{}",
        p.position
    );
    assert!(
        close3(p.velocity, Vec3::new(0.0, -9.897995, 0.0)),
        "{}",
        p.velocity
    );
}

#[test]
fn bouncing_on_the_ground_matches_scotty3d() {
    // Scotty3D's 10 × 10 square at y = 0.
    let h = 5.0;
    let ground = StaticCollider::new(
        &[
            Vec3::new(-h, 0.0, -h),
            Vec3::new(h, 0.0, -h),
            Vec3::new(h, 0.0, h),
            Vec3::new(-h, 0.0, h),
        ],
        &[0, 1, 2, 0, 2, 3],
    )
    .unwrap();
    let mut p = Particle {
        position: Vec3::new(0.0, 1.0, 0.0),
        velocity: Vec3::ZERO,
        age: 1.0,
    };
    while p.update(&ground, Vec3::new(0.0, -9.8, 0.0), 0.2, 0.01) {}
    // The semantics doc says "about y = 0.762"; Scotty3D's reference printed 0.762118 and
    // its test accepts 1e-3 (its `Test::differs`). Tendon gives 0.762200.
    let scotty = |a: Vec3, b: Vec3| (a - b).abs().max_element() <= 1e-3;
    assert!(
        scotty(p.position, Vec3::new(0.0, 0.762118, 0.0)),
        "{}",
        p.position
    );
    assert!(
        close3(p.velocity, Vec3::new(0.0, -2.058001, 0.0)),
        "{}",
        p.velocity
    );
    assert!(p.position.y > 0.2, "the sphere never sinks into the ground");
}

#[test]
fn mersenne_twister_matches_std_mt19937() {
    // The C++ standard requires the 10000th output of a default-seeded mt19937 to be 4123659995.
    let mut mt = Mt19937::new(5489);
    let mut last = 0;
    for _ in 0..10000 {
        last = mt.next_u32();
    }
    assert_eq!(last, 4_123_659_995);
}

#[test]
fn emitter_spawn_rule_and_directions() {
    let params = EmitterParams {
        rate: 150.0,
        step_size: 0.01,
        spread_angle: 40.0,
        initial_velocity: 3.0,
        lifetime: 100.0,
        seed: 7,
        gravity: Vec3::ZERO,
        ..Default::default()
    };
    let mut sys = ParticleSystem::new(params).unwrap();
    let to_world = Affine3A::from_translation(Vec3::new(1.0, 2.0, 3.0));
    let mut rng = Mt19937::new(7);
    let mut expected = Vec::new();
    for n in 0..10u64 {
        sys.step(&NoCollision, &to_world);
        let begin = (n as f64 * 0.01f32 as f64 * 150.0).ceil() as u64;
        let end = ((n + 1) as f64 * 0.01f32 as f64 * 150.0).ceil() as u64;
        for _ in begin..end {
            let cos = (40f32.to_radians() / 2.0).cos();
            let y = cos + (1.0 - cos) * rng.unit();
            let phi = 2.0 * std::f32::consts::PI * rng.unit();
            let d = (1.0 - y * y).sqrt();
            expected.push((n, Vec3::new(d * phi.cos(), y, d * phi.sin()) * 3.0));
        }
    }
    let spawned = expected.len();
    for (i, &(n, v)) in expected.iter().enumerate() {
        let p = sys.particles[i];
        assert_eq!(p.velocity, v, "particle {i}");
        // Spawned at the emitter in step n, then moved by each later step.
        let moved = (9 - n) as f32 * 0.01;
        assert!(
            close3(p.position, Vec3::new(1.0, 2.0, 3.0) + v * moved),
            "{} {}",
            p.position,
            v
        );
        let cos = (20f32).to_radians().cos();
        assert!(
            v.normalize().dot(Vec3::Y) >= cos - 1e-6,
            "inside the spread cone"
        );
    }
    // 1.5 per step on average: ceil boundaries give exactly 15 over 10 steps.
    assert_eq!(spawned, 15);
    assert_eq!(sys.particles.len(), 15);
}

#[test]
fn advance_runs_whole_steps_while_accumulator_exceeds_step() {
    let mut sys = ParticleSystem::new(EmitterParams::default()).unwrap();
    let id = Affine3A::IDENTITY;
    assert_eq!(sys.advance(&NoCollision, &id, 0.025), 2);
    assert_eq!(sys.advance(&NoCollision, &id, 0.005), 1);
    assert_eq!(sys.advance(&NoCollision, &id, -1.0), 0);
    assert_eq!(sys.advance(&NoCollision, &id, f32::NAN), 0);
    assert_eq!(sys.current_step(), 3);
}
