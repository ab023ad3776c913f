//! Skinning (packed and parallel against the reference, dual quaternions, bad input)
//! and particles (closed box and sphere never leaked, speed kept by bounces,
//! determinism across thread counts, refitted colliders, bad input).

use tendon_core::collide::{
    CollideError, Colliders, CollisionWorld, DeformableCollider, RayCast, StaticCollider,
};
use tendon_core::glam::{Affine3A, Quat, Vec3, Vec3A};
use tendon_core::particles::{EmitterParams, Particle, ParticleError, ParticleSystem};
use tendon_core::shapes::{box_mesh, tube, uv_sphere};
use tendon_core::skeleton::BoneRig;
use tendon_core::skin::{
    BoneWeights, DualQuat, PackedInfluences, Palette, SkinError, SkinningJob, assign_bone_weights,
    dual_quat_palette, skin, skinning_palette,
};

fn arm() -> BoneRig {
    let mut s = BoneRig::default();
    let a = s.add_bone(None, Vec3::new(0.0, 1.0, 0.0)).unwrap();
    let b = s.add_bone(Some(a), Vec3::new(0.0, 1.0, 0.0)).unwrap();
    let c = s.add_bone(Some(b), Vec3::new(0.0, 1.0, 0.0)).unwrap();
    for i in [a, b, c] {
        s.bones[i as usize].radius = 0.9;
    }
    s.bones[1].pose = Vec3::new(0.0, 35.0, 50.0);
    s.bones[2].pose = Vec3::new(-20.0, 80.0, 10.0);
    s
}

fn palette_of(s: &BoneRig) -> Vec<Affine3A> {
    let n = s.bones.len();
    let (mut bind, mut cur, mut pal) = (
        vec![Affine3A::IDENTITY; n],
        vec![Affine3A::IDENTITY; n],
        vec![Affine3A::IDENTITY; n],
    );
    s.bind_pose_into(&mut bind);
    s.current_pose_into(&mut cur);
    skinning_palette(&bind, &cur, &mut pal).unwrap();
    pal
}

#[test]
fn packed_parallel_skinning_matches_the_reference() {
    let s = arm();
    let (pos, nrm, _) = tube(300, 64, 3.0, 0.3);
    let weights = assign_bone_weights(&s, &pos);
    let palette = palette_of(&s);
    let n = pos.len();
    let (mut rp, mut rn) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    skin(&pos, &nrm, &weights, &palette, &mut rp, &mut rn).unwrap();
    // Every vertex here has at most 3 influences, so packing to 4 or 8 loses nothing.
    for k in [4, 8, 3] {
        let packed = PackedInfluences::from_sparse(&weights, k).unwrap();
        let (mut sp, mut sn) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
        let (mut pp, mut pn) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
        SkinningJob {
            palette: Palette::Linear(&palette),
            influences: &packed,
            positions: &pos,
            normals: &nrm,
            out_positions: &mut sp,
            out_normals: &mut sn,
        }
        .run()
        .unwrap();
        SkinningJob {
            palette: Palette::Linear(&palette),
            influences: &packed,
            positions: &pos,
            normals: &nrm,
            out_positions: &mut pp,
            out_normals: &mut pn,
        }
        .run_parallel()
        .unwrap();
        // Bit for bit: compared as bits, so -0 and +0 (and NaN payloads) count.
        let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
            v.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
        };
        assert_eq!(bits(&sp), bits(&pp), "parallel is bit-identical");
        assert_eq!(bits(&sn), bits(&pn));
        for v in 0..n {
            assert!(
                (sp[v] - rp[v]).length() < 1e-5,
                "k={k} vertex {v}: {} vs {}",
                sp[v],
                rp[v]
            );
            assert!((sn[v] - rn[v]).length() < 1e-5, "k={k} vertex {v}");
            assert!((sn[v].length() - 1.0).abs() < 1e-5);
        }
    }
    // The bend moved the far end and not the base ring.
    assert!((rp[0] - pos[0]).length() < 1e-6);
    assert!((rp[n - 1] - pos[n - 1]).length() > 0.5);
}

#[test]
fn morph_targets_blend_by_weight_and_ignore_bad_weights() {
    use tendon_core::skin::blend_morph_targets;
    let base = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let up = [Vec3::Y; 3];
    // A target with fewer deltas than vertices moves only its own.
    let short = [Vec3::Z];
    let mut v = base;
    blend_morph_targets(&mut v, [&up[..], &short[..]], &[0.5, 2.0]);
    assert_eq!(
        v,
        [
            Vec3::new(0.0, 0.5, 2.0),
            Vec3::new(1.0, 0.5, 0.0),
            Vec3::new(0.0, 1.5, 0.0)
        ]
    );
    // NaN and infinite weights add nothing; a target past the weights is unused.
    let mut w = base;
    blend_morph_targets(
        &mut w,
        [&up[..], &up[..], &up[..]],
        &[f32::NAN, f32::INFINITY],
    );
    assert_eq!(w, base);
    // Zero weights give the base bit for bit, whatever the deltas hold.
    let nan = [Vec3::NAN; 3];
    let mut z = base;
    blend_morph_targets(&mut z, [&nan[..]], &[0.0]);
    assert_eq!(z, base);
}

#[test]
fn dual_quaternions_keep_volume_on_a_twist() {
    // Two joints along y; the second twists 120° about y. A vertex weighted ½/½ at
    // radius 0.3: linear blending collapses it toward the axis, dual quaternions do not.
    let twist = Affine3A::from_quat(Quat::from_rotation_y(120f32.to_radians()));
    let palette = [Affine3A::IDENTITY, twist];
    let weights = BoneWeights::from_rows(&[vec![(0, 0.5), (1, 0.5)]]).unwrap();
    let packed = PackedInfluences::from_sparse(&weights, 4).unwrap();
    let pos = [Vec3::new(0.3, 1.0, 0.0)];
    let nrm = [Vec3::X];
    let mut dq = [DualQuat {
        real: Quat::IDENTITY,
        dual: Quat::IDENTITY,
    }; 2];
    dual_quat_palette(&palette, &mut dq).unwrap();
    let (mut lp, mut ln, mut dp, mut dn) = ([Vec3::ZERO], [Vec3::ZERO], [Vec3::ZERO], [Vec3::ZERO]);
    SkinningJob {
        palette: Palette::Linear(&palette),
        influences: &packed,
        positions: &pos,
        normals: &nrm,
        out_positions: &mut lp,
        out_normals: &mut ln,
    }
    .run()
    .unwrap();
    SkinningJob {
        palette: Palette::DualQuaternion(&dq),
        influences: &packed,
        positions: &pos,
        normals: &nrm,
        out_positions: &mut dp,
        out_normals: &mut dn,
    }
    .run()
    .unwrap();
    let radius = |p: Vec3| Vec3::new(p.x, 0.0, p.z).length();
    println!(
        "radius after a 120° twist: linear {:.4}, dual quaternion {:.4}",
        radius(lp[0]),
        radius(dp[0])
    );
    assert!(radius(lp[0]) < 0.2);
    assert!((radius(dp[0]) - 0.3).abs() < 1e-5);
    assert!((dp[0].y - 1.0).abs() < 1e-5);
    // Halfway: rotated by 60°.
    let expected = Quat::from_rotation_y(60f32.to_radians()) * pos[0];
    assert!((dp[0] - expected).length() < 1e-5);
    assert!((dn[0] - Quat::from_rotation_y(60f32.to_radians()) * Vec3::X).length() < 1e-5);
}

#[test]
fn skinning_bad_input_is_typed() {
    let w = BoneWeights::from_rows(&[vec![(5, 1.0)]]).unwrap();
    let (mut op, mut on) = ([Vec3::ZERO], [Vec3::ZERO]);
    assert_eq!(
        skin(
            &[Vec3::ZERO],
            &[Vec3::Y],
            &w,
            &[Affine3A::IDENTITY],
            &mut op,
            &mut on
        ),
        Err(SkinError::JointOutOfRange {
            vertex: 0,
            joint: 5,
            palette: 1
        })
    );
    assert!(matches!(
        BoneWeights::from_rows(&[vec![(0, f32::NAN)]]),
        Err(SkinError::BadWeight { vertex: 0, .. })
    ));
    assert!(matches!(
        BoneWeights::from_rows(&[vec![(0, -1.0)]]),
        Err(SkinError::BadWeight { .. })
    ));
    assert_eq!(
        PackedInfluences::from_sparse(&w, 9),
        Err(SkinError::InfluenceCount(9))
    );
    let packed = PackedInfluences::from_sparse(&w, 4).unwrap();
    let job = SkinningJob {
        palette: Palette::Linear(&[Affine3A::IDENTITY]),
        influences: &packed,
        positions: &[Vec3::ZERO],
        normals: &[Vec3::Y],
        out_positions: &mut op,
        out_normals: &mut on,
    };
    assert!(matches!(
        job.run(),
        Err(SkinError::JointOutOfRange { joint: 5, .. })
    ));
    let mut short = [Vec3::ZERO; 0];
    let job = SkinningJob {
        palette: Palette::Linear(&[Affine3A::IDENTITY; 8]),
        influences: &packed,
        positions: &[Vec3::ZERO],
        normals: &[Vec3::Y],
        out_positions: &mut short,
        out_normals: &mut on,
    };
    assert!(matches!(
        job.run(),
        Err(SkinError::LengthMismatch {
            what: "out_positions",
            ..
        })
    ));
    let zero = Affine3A::from_scale(Vec3::ZERO);
    assert_eq!(
        skinning_palette(&[zero], &[Affine3A::IDENTITY], &mut [Affine3A::IDENTITY]),
        Err(SkinError::SingularBind(0))
    );
    // A degenerate (all-zero) blend keeps the input normal instead of producing NaN.
    let w = BoneWeights::from_rows(&[vec![(0, 1.0)]]).unwrap();
    skin(&[Vec3::ONE], &[Vec3::Y], &w, &[zero], &mut op, &mut on).unwrap();
    assert_eq!(on[0], Vec3::Y);
    assert!(op[0].is_finite());
}

/// Many particles inside a closed mesh, fast and in all directions, for `steps`.
fn contained(
    scene: &impl RayCast,
    inside: impl Fn(Vec3) -> bool,
    start_radius: f32,
) -> (usize, f32) {
    let params = EmitterParams {
        rate: 4000.0,
        spread_angle: 360.0,
        initial_velocity: 6.0,
        lifetime: 100.0,
        radius: 0.05,
        seed: 3,
        ..Default::default()
    };
    let mut sys = ParticleSystem::new(params).unwrap();
    let mut worst_speed_change = 0.0f32;
    let mut escaped = 0;
    for step in 0..250 {
        let at = Affine3A::from_translation(
            Vec3::new(0.1, -0.05, 0.07) * (step % 7) as f32 * start_radius,
        );
        let before: Vec<Vec3> = sys.particles.iter().map(|p| p.velocity).collect();
        sys.step(scene, &at);
        for (p, v0) in sys.particles.iter().zip(&before) {
            if !inside(p.position) {
                escaped += 1;
            }
            // Gravity adds g·dt per step; bounces must not change speed beyond that.
            let expected = (v0.length() - p.velocity.length()).abs();
            worst_speed_change = worst_speed_change.max(expected);
        }
    }
    assert!(sys.particles.len() > 9_000);
    (escaped, worst_speed_change)
}

#[test]
fn particles_never_leave_a_closed_box() {
    let (p, i) = box_mesh(Vec3::new(1.0, 0.5, 0.75));
    let scene = StaticCollider::new(&p, &i).unwrap();
    let (escaped, dv) = contained(
        &scene,
        |x| x.abs().cmple(Vec3::new(1.0, 0.5, 0.75)).all(),
        0.1,
    );
    assert_eq!(escaped, 0);
    assert!(dv <= 9.8 * 0.01 + 1e-3, "speed changed by {dv}");
}

#[test]
fn particles_never_leave_a_closed_sphere() {
    let (p, i) = uv_sphere(1.0, 24, 48);
    let scene = StaticCollider::new(&p, &i).unwrap();
    let (escaped, dv) = contained(&scene, |x| x.length() <= 1.0, 0.2);
    assert_eq!(escaped, 0);
    assert!(dv <= 9.8 * 0.01 + 1e-3, "speed changed by {dv}");
}

#[test]
fn a_bounce_keeps_speed_and_reflects() {
    let (p, i) = box_mesh(Vec3::splat(1.0));
    let scene = StaticCollider::new(&p, &i).unwrap();
    let mut q = Particle {
        position: Vec3::new(0.0, 0.0, 0.0),
        velocity: Vec3::new(3.0, 4.0, 0.0),
        age: 1.0,
    };
    q.update(&scene, Vec3::ZERO, 0.1, 0.25);
    // Touches y = 1 first (centre at y = 0.9 after 0.225 s), reflects y, then moves 0.025 s.
    assert!(
        (q.velocity - Vec3::new(3.0, -4.0, 0.0)).length() < 1e-5,
        "{}",
        q.velocity
    );
    assert!(
        (q.position - Vec3::new(0.75, 0.8, 0.0)).length() < 1e-5,
        "{}",
        q.position
    );
    // Then x = 1 (centre at x = 0.9 after 0.05 s more): velocity (-3, -4), same speed.
    q.update(&scene, Vec3::ZERO, 0.1, 0.1);
    assert!(
        (q.velocity - Vec3::new(-3.0, -4.0, 0.0)).length() < 1e-5,
        "{}",
        q.velocity
    );
    assert!(
        (q.position - Vec3::new(0.75, 0.4, 0.0)).length() < 1e-5,
        "{}",
        q.position
    );
    assert!((q.velocity.length() - 5.0).abs() < 1e-5);
}

#[test]
fn stepping_is_bit_identical_on_one_and_many_threads() {
    let (p, i) = uv_sphere(1.5, 16, 32);
    let scene = StaticCollider::new(&p, &i).unwrap();
    let params = EmitterParams {
        rate: 50000.0,
        spread_angle: 120.0,
        seed: 11,
        lifetime: 2.0,
        ..Default::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sys = ParticleSystem::new(params).unwrap();
            sys.advance(&scene, &Affine3A::IDENTITY, 0.8);
            sys.particles
                .iter()
                .map(|p| (p.position.to_array(), p.velocity.to_array(), p.age))
                .map(|(a, b, c)| {
                    a.iter()
                        .chain(b.iter())
                        .chain([c].iter())
                        .map(|f| f.to_bits())
                        .collect::<Vec<u32>>()
                })
                .collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert!(one.len() > 10_000);
    assert_eq!(one, run(4));
    assert_eq!(one, run(3));
}

#[test]
fn deformable_collider_follows_its_vertices() {
    let h = 2.0;
    let mut plane = vec![
        Vec3::new(-h, 0.0, -h),
        Vec3::new(h, 0.0, -h),
        Vec3::new(h, 0.0, h),
        Vec3::new(-h, 0.0, h),
    ];
    let idx = [0, 1, 2, 0, 2, 3];
    let mut floor = DeformableCollider::new(&plane, &idx).unwrap();
    let down = Vec3A::new(0.0, -1.0, 0.0);
    let o = Vec3A::new(0.3, 5.0, 0.2);
    assert!((floor.closest_hit(o, down, f32::INFINITY).unwrap().distance - 5.0).abs() < 1e-5);
    for v in &mut plane {
        v.y += 2.0;
    }
    floor.refit(&plane).unwrap();
    assert!((floor.closest_hit(o, down, f32::INFINITY).unwrap().distance - 3.0).abs() < 1e-5);
    assert_eq!(
        floor.refit(&plane[..3]),
        Err(CollideError::VertexCount {
            expected: 4,
            got: 3
        })
    );
    let world = CollisionWorld {
        statics: vec![
            StaticCollider::new(
                &[
                    Vec3::new(-h, 1.0, -h),
                    Vec3::new(h, 1.0, -h),
                    Vec3::new(0.0, 1.0, h),
                ],
                &[0, 1, 2],
            )
            .unwrap(),
        ],
        deformables: vec![floor],
    };
    // Closest of both: the raised floor at y = 2.
    assert!((world.closest_hit(o, down, f32::INFINITY).unwrap().distance - 3.0).abs() < 1e-5);
}

#[test]
fn bad_collision_and_emitter_input_is_typed() {
    assert_eq!(
        StaticCollider::new(&[Vec3::ZERO], &[0, 0]).err(),
        Some(CollideError::IndexCount(2))
    );
    assert_eq!(
        StaticCollider::new(&[Vec3::ZERO], &[0, 0, 7]).err(),
        Some(CollideError::IndexOutOfRange {
            position: 2,
            index: 7,
            vertices: 1
        })
    );
    assert_eq!(
        StaticCollider::new(&[Vec3::NAN], &[0, 0, 0]).err(),
        Some(CollideError::NonFiniteVertex(0))
    );
    // Empty and degenerate meshes: a collider nothing hits.
    let empty = StaticCollider::new(&[], &[]).unwrap();
    assert!(
        empty
            .closest_hit(Vec3A::ZERO, Vec3A::Y, f32::INFINITY)
            .is_none()
    );
    let flat = StaticCollider::new(&[Vec3::ZERO, Vec3::X, Vec3::X * 2.0], &[0, 1, 2]).unwrap();
    assert_eq!(flat.triangle_count(), 0);
    assert_eq!(
        ParticleSystem::new(EmitterParams {
            gravity: Vec3::NAN,
            ..Default::default()
        })
        .err(),
        Some(ParticleError::NonFinite("gravity"))
    );
    assert!(matches!(
        ParticleSystem::new(EmitterParams {
            rate: -1.0,
            ..Default::default()
        }),
        Err(ParticleError::Negative { name: "rate", .. })
    ));
    let mut p = Particle {
        position: Vec3::ZERO,
        velocity: Vec3::X,
        age: 1.0,
    };
    assert!(p.update(&empty, Vec3::ZERO, 0.1, 0.0));
    assert!(p.update(&empty, Vec3::ZERO, 0.1, f32::NAN));
    assert_eq!(p.position, Vec3::ZERO, "dt <= 0 changes nothing");
    let mut bad = Particle {
        position: Vec3::NAN,
        velocity: Vec3::X,
        age: 1.0,
    };
    assert!(
        !bad.update(&empty, Vec3::ZERO, 0.1, 0.01),
        "a non-finite particle is removed"
    );
    let mut sys = ParticleSystem::new(EmitterParams {
        step_size: 0.0,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(sys.advance(&empty, &Affine3A::IDENTITY, 1.0), 0);
}

#[test]
fn emitters_stay_within_their_particle_limits() {
    use tendon_core::particles::ParticleLimits;
    // A file's rate of 10³⁰ (which exhausted memory) and 10⁸ (which never finished):
    // past the spawns a step at once.
    for rate in [1e30, 1e8] {
        let params = EmitterParams {
            rate,
            ..Default::default()
        };
        let err = ParticleSystem::new(params).unwrap_err().to_string();
        assert!(
            err.contains(
                "particles a step, over the limit of 100000 (raise ParticleLimits::max_spawns_per_step"
            ),
            "{err}"
        );
    }
    // A long lifetime is no reason to refuse a short run: 15,000 a second living
    // 10,000 s reach 150 million only after 10,000 s; 3 s make 45,000 (and a step).
    let long_lived = EmitterParams {
        rate: 15_000.0,
        lifetime: 10_000.0,
        step_size: 0.01,
        ..Default::default()
    };
    let s = ParticleSystem::new(long_lived).unwrap();
    assert_eq!(s.alive_within(3.0), 45_150.0);
    assert!(s.check_run(3.0).is_ok());
    assert_eq!(
        s.check_run(1000.0).unwrap_err().to_string(),
        "the emitter would have 15000150 particles alive within 1000 s, over the limit of 10000000 (raise ParticleLimits::max_alive, or --max-particles in the program)"
    );
    assert_eq!(s.steps_within(3.0), 300.0);
    let fast = EmitterParams {
        rate: 2e7,
        lifetime: 0.1,
        step_size: 0.01,
        ..Default::default()
    };
    let err = ParticleSystem::new(fast).unwrap_err().to_string();
    assert_eq!(
        err,
        "the emitter makes 200000 particles a step, over the limit of 100000 (raise ParticleLimits::max_spawns_per_step, or --max-spawns in the program)"
    );
    let raised = ParticleLimits {
        max_alive: 10_000_000,
        max_spawns_per_step: 200_000,
    };
    assert!(ParticleSystem::with_limits(fast, raised).is_ok());
    // Parameters changed later are held to the same limits.
    let mut s = ParticleSystem::new(EmitterParams::default()).unwrap();
    assert!(s.set_params(fast).is_err());
    // Particles already alive (a file's saved ones) leave no room: nothing spawns.
    let small = ParticleLimits {
        max_alive: 10,
        max_spawns_per_step: 5,
    };
    let params = EmitterParams {
        rate: 100.0,
        lifetime: 0.05,
        step_size: 0.01,
        ..Default::default()
    };
    let mut s = ParticleSystem::with_limits(params, small).unwrap();
    let empty = StaticCollider::new(&[], &[]).unwrap();
    for _ in 0..20 {
        s.step(&empty, &Affine3A::IDENTITY);
    }
    assert_eq!(s.particles.len(), 5, "rate × lifetime");
    assert!(!s.reached_limit());
    let saved = Particle {
        position: Vec3::ZERO,
        velocity: Vec3::ZERO,
        age: 100.0,
    };
    s.particles = vec![saved; 12];
    s.step(&empty, &Affine3A::IDENTITY);
    assert_eq!(s.particles.len(), 12, "no room, no spawn");
    assert!(s.reached_limit());
    // Past the limit at steady state, it spawns up to it and says so.
    let crowded = EmitterParams {
        rate: 400.0,
        lifetime: 100.0,
        step_size: 0.01,
        ..Default::default()
    };
    let mut s = ParticleSystem::with_limits(crowded, small).unwrap();
    for _ in 0..5 {
        s.step(&empty, &Affine3A::IDENTITY);
    }
    // Four a step: 4, 8, then 10 of the 12 the third step wanted.
    assert_eq!(s.particles.len(), 10);
    assert!(s.reached_limit());
    s.reset();
    assert!(!s.reached_limit());
}

/// A closed mesh, and whether a point of its own space is inside it.
type ClosedShape = (
    &'static str,
    (Vec<Vec3>, Vec<u32>),
    Box<dyn Fn(Vec3) -> bool>,
);

/// 10,000 particles from `seed`: inside a cube of side `side` around the origin (then
/// placed by `place`), at up to 20 m/s in every direction.
fn fast_particles(seed: u32, side: f32, place: impl Fn(Vec3) -> Vec3) -> Vec<Particle> {
    let mut seed = seed;
    let mut unit = move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed as f32 / u32::MAX as f32
    };
    (0..10_000)
        .map(|_| {
            let dir = Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5).normalize_or(Vec3::Y);
            let at = Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5) * side;
            Particle {
                position: place(at),
                velocity: dir * 20.0 * unit(),
                age: 1e9,
            }
        })
        .collect()
}

/// A closed box and a closed sphere, each with its inside test (sides scaled by
/// `slack`).
fn closed_shapes(slack: f32) -> [ClosedShape; 2] {
    let half = Vec3::new(1.0, 0.5, 0.75);
    [
        (
            "box",
            box_mesh(half),
            Box::new(move |x: Vec3| x.abs().cmple(half * slack).all()),
        ),
        (
            "sphere",
            uv_sphere(1.0, 24, 48),
            Box::new(move |x: Vec3| x.length() <= slack),
        ),
    ]
}

/// Containment at every radius the docs allow and at long steps: 10,000 particles at up
/// to 20 m/s in all directions, 100 steps (1M particle-steps) per case, under gravity,
/// half of them stepping by each [`Integrator`](tendon_core::particles::Integrator).
/// Returns the particle-steps found outside.
fn escapes(scene: &impl RayCast, inside: &dyn Fn(Vec3) -> bool, radius: f32, dt: f32) -> usize {
    let mut particles = fast_particles(0x9E37_79B9, 0.5, |p| p);
    let gravity = Vec3::new(0.0, -9.8, 0.0);
    let mut outside = 0;
    // Half the particles step by Scotty3D's rule, half by the ballistic one.
    for _ in 0..100 {
        for (k, p) in particles.iter_mut().enumerate() {
            if k % 2 == 0 {
                p.update(scene, gravity, radius, dt);
            } else {
                p.update_ballistic(scene, gravity, radius, dt);
            }
            if !inside(p.position) {
                outside += 1;
            }
        }
    }
    outside
}

#[test]
fn no_particle_escapes_a_closed_mesh_at_any_radius_or_step() {
    let mut table =
        String::from("| mesh | collider | radius | dt | escapes |\n|---|---|---|---|---|\n");
    let mut total = 0;
    for (name, (p, i), inside) in closed_shapes(1.0) {
        let inside = &*inside;
        let fixed = StaticCollider::new(&p, &i).unwrap();
        let mut moving = tendon_core::collide::DeformableCollider::new(&p, &i).unwrap();
        moving.refit(&p).unwrap();
        for radius in [0.0, 1e-5, 0.02] {
            for dt in [1.0 / 60.0, 0.1] {
                let a = escapes(&fixed, inside, radius, dt);
                let b = escapes(&moving, inside, radius, dt);
                table += &format!("| {name} | static | {radius} | {dt:.4} | {a} |\n");
                table += &format!("| {name} | deformable | {radius} | {dt:.4} | {b} |\n");
                total += a + b;
            }
        }
    }
    println!("{table}");
    assert_eq!(total, 0, "{table}");
}

/// A closed mesh's pose at time `t`: moving ±0.25 m, turning and scaling unevenly (up to
/// ±20%) twice a second.
fn swinging_pose(t: f32) -> Affine3A {
    let w = std::f32::consts::TAU * 2.0 * t;
    Affine3A::from_scale_rotation_translation(
        Vec3::new(
            1.0 + 0.2 * (w * 0.7).sin(),
            1.0 + 0.15 * (w * 0.9).cos(),
            1.0 - 0.1 * (w * 1.1).sin(),
        ),
        Quat::from_rotation_y(0.3 * w.sin()),
        Vec3::new(0.25 * w.sin(), 0.25 * (w * 1.3).cos() - 0.25, 0.0),
    )
}

/// [`escapes`] inside a closed mesh that moves ±0.25 m, turns and scales unevenly (up
/// to ±20%) twice a second
/// (its wall moves 0.05 m a step at 1/60, 0.3 m at 1/10): each tick its world BVH is
/// refitted, and, when `carried`, it first pushes the particles it swept
/// ([`ParticleSystem::carry`]).
fn moving_escapes(
    mesh: (&[Vec3], &[u32]),
    inside: &dyn Fn(Vec3) -> bool,
    radius: f32,
    dt: f32,
    carried: bool,
) -> usize {
    let (local, indices) = mesh;
    let still = StaticCollider::new(local, indices).unwrap();
    let mut world_bvh = tendon_core::collide::DeformableCollider::new(local, indices).unwrap();
    let params = EmitterParams {
        radius,
        rate: 0.0,
        step_size: dt,
        gravity: Vec3::new(0.0, -9.8, 0.0),
        ..Default::default()
    };
    let mut sys = ParticleSystem::new(params).unwrap();
    let start = swinging_pose(0.0);
    sys.particles = fast_particles(0x2545_F491, 0.4, |p| start.transform_point3(p));
    let mut outside = 0;
    let mut before = start;
    for k in 1..=100 {
        let now = swinging_pose(k as f32 * dt);
        let world: Vec<Vec3> = local.iter().map(|&p| now.transform_point3(p)).collect();
        world_bvh.refit(&world).unwrap();
        if carried {
            sys.carry(&still, &before, &now, dt);
        }
        sys.step(&world_bvh, &Affine3A::IDENTITY);
        let back = now.inverse();
        outside += sys
            .particles
            .iter()
            .filter(|p| !inside(back.transform_point3(p.position)))
            .count();
        before = now;
    }
    outside
}

#[test]
fn no_particle_escapes_a_moving_scaling_closed_mesh() {
    let mut table = String::from(
        "| mesh | radius | dt | escapes, refitted only | escapes, carried |\n|---|---|---|---|---|\n",
    );
    let mut total = 0;
    let mut uncarried = 0;
    for (name, (p, i), inside) in closed_shapes(1.0001) {
        for radius in [0.0, 1e-5, 0.02] {
            for dt in [1.0 / 60.0, 0.1] {
                let before = moving_escapes((&p, &i), &*inside, radius, dt, false);
                let after = moving_escapes((&p, &i), &*inside, radius, dt, true);
                table += &format!("| {name} | {radius} | {dt:.4} | {before} | {after} |\n");
                total += after;
                uncarried += before;
            }
        }
    }
    println!("{table}");
    assert!(
        uncarried > 0,
        "the case must be hard enough to lose particles unaided"
    );
    assert_eq!(total, 0, "{table}");
}

/// Twice the signed solid angle of the triangle `a b c` seen from the origin.
fn solid_angle(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let div = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * det.atan2(div)
}

/// Whether `x` is inside the closed mesh `(positions, indices)`: its winding number (the
/// triangles' solid angles summed, over 4π) is about 1 inside and 0 outside, with no
/// trouble at edges and vertices.
fn inside_mesh(x: Vec3, positions: &[Vec3], indices: &[u32]) -> bool {
    let total: f32 = indices
        .chunks_exact(3)
        .map(|t| {
            let v = |i: u32| positions[i as usize] - x;
            solid_angle(v(t[0]), v(t[1]), v(t[2]))
        })
        .sum();
    (total / (4.0 * std::f32::consts::PI)).abs() > 0.5
}

/// [`escapes`] inside a closed mesh whose vertices move on their own, as a skinned mesh's
/// do: `shape(t)` gives the vertices at time `t` and `inside(t, x)` whether `x` is
/// inside then. Each tick the world BVH is refitted and, when `carried`, the particles
/// its triangles swept are pushed first ([`ParticleSystem::carry_deforming`]).
fn deforming_escapes(
    indices: &[u32],
    shape: &dyn Fn(f32) -> Vec<Vec3>,
    inside: &dyn Fn(f32, Vec3, &[Vec3]) -> bool,
    radius: f32,
    dt: f32,
    carried: bool,
) -> usize {
    let start = shape(0.0);
    let mut bvh = DeformableCollider::new(&start, indices).unwrap();
    let params = EmitterParams {
        radius,
        rate: 0.0,
        step_size: dt,
        gravity: Vec3::new(0.0, -9.8, 0.0),
        ..Default::default()
    };
    let mut sys = ParticleSystem::new(params).unwrap();
    // Start inside: 10,000 particles in a small cube at the centre.
    sys.particles = fast_particles(0x6C07_8965, 0.4, |p| p);
    assert!(
        sys.particles
            .iter()
            .all(|p| inside(0.0, p.position, &start))
    );
    let mut outside = 0;
    for k in 1..=100 {
        let t = k as f32 * dt;
        let now = shape(t);
        bvh.refit(&now).unwrap();
        if carried {
            sys.carry_deforming(&bvh, dt);
        }
        sys.step(&bvh, &Affine3A::IDENTITY);
        outside += sys
            .particles
            .iter()
            .filter(|p| !inside(t, p.position, &now))
            .count();
    }
    outside
}

#[test]
fn a_moving_triangle_meets_a_still_sphere_where_its_plane_comes_within_the_radius() {
    let tri = |z: f32| {
        vec![
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(0.0, 1.0, z),
        ]
    };
    let contacts = |c: &DeformableCollider, at: Vec3| {
        let mut v = Vec::new();
        c.swept_contacts(Vec3A::from(at), 0.25, |x| v.push(x));
        v
    };
    let mut c = DeformableCollider::new(&tri(1.0), &[0, 1, 2]).unwrap();
    // Nothing moved yet: nothing swept.
    assert!(contacts(&c, Vec3::ZERO).is_empty());
    // z = 1 - 2t passes the origin: within 0.25 of it at t = 0.375, over the point (0, 0).
    c.refit(&tri(-1.0)).unwrap();
    let hit = contacts(&c, Vec3::ZERO);
    assert_eq!(hit.len(), 1, "{hit:?}");
    let h = hit[0];
    assert!((h.time - 0.375).abs() < 1e-5, "{h:?}");
    assert!(
        (h.then - Vec3A::new(0.0, 0.0, 1.0)).length() < 1e-5,
        "{h:?}"
    );
    assert!(
        (h.now - Vec3A::new(0.0, 0.0, -1.0)).length() < 1e-5,
        "{h:?}"
    );
    // The normal is on the side the centre was: below the plane that came down on it.
    assert!(
        (h.normal - Vec3A::new(0.0, 0.0, -1.0)).length() < 1e-6,
        "{h:?}"
    );
    // A point it passes beside, and one it never reaches, are not met.
    assert!(contacts(&c, Vec3::new(3.0, 0.0, 0.0)).is_empty());
    assert!(contacts(&c, Vec3::new(0.0, 0.0, -2.0)).is_empty());
    // Moving away from a point already within reach carries nothing; closing in does.
    let mut c = DeformableCollider::new(&tri(0.1), &[0, 1, 2]).unwrap();
    c.refit(&tri(0.2)).unwrap();
    assert!(contacts(&c, Vec3::ZERO).is_empty());
    c.refit(&tri(0.1)).unwrap();
    let near = contacts(&c, Vec3::ZERO);
    assert_eq!(near.len(), 1, "{near:?}");
    assert!(near[0].time == 0.0 && near[0].normal.z < 0.0, "{near:?}");
}

#[test]
fn a_turning_triangle_that_swings_past_a_point_and_back_over_it_meets_it_from_the_far_side() {
    // The triangle's plane passes the origin at t ≈ 0.09 beyond its edges, then sweeps
    // back over it at t ≈ 0.56 from the side it had moved to.
    let start = [
        Vec3::new(1.0, -1.0, -1.0),
        Vec3::new(2.0, -3.0, 1.0),
        Vec3::new(2.0, 0.0, -3.0),
    ];
    let end = [
        Vec3::new(1.0, 1.0, 3.0),
        Vec3::new(-1.0, -3.0, -2.0),
        Vec3::new(-3.0, 1.0, 1.0),
    ];
    let at = |t: f64| {
        start
            .map(|a| a.as_dvec3())
            .iter()
            .zip(end.iter())
            .map(|(a, b)| *a + (b.as_dvec3() - *a) * t)
            .collect::<Vec<_>>()
    };
    // Signed distance of the origin to the plane, and whether it is over the triangle.
    let plane = |t: f64| {
        let v = at(t);
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let n = e1.cross(e2).normalize();
        let w = -v[0];
        let (d00, d01, d11, d20, d21) = (e1.dot(e1), e1.dot(e2), e2.dot(e2), w.dot(e1), w.dot(e2));
        let den = d00 * d11 - d01 * d01;
        let (u, v) = ((d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den);
        (w.dot(n), u >= 0.0 && v >= 0.0 && u + v <= 1.0)
    };
    let root = |mut lo: f64, mut hi: f64| {
        let s = plane(lo).0.signum();
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if plane(mid).0.signum() == s {
                lo = mid
            } else {
                hi = mid
            }
        }
        0.5 * (lo + hi)
    };
    let (first, second) = (root(0.0, 0.3), root(0.3, 1.0));
    assert!(
        plane(0.0).0 > 0.3 && !plane(first).1 && plane(second).1,
        "{first} {second}"
    );
    let mut c = DeformableCollider::new(&start, &[0, 1, 2]).unwrap();
    c.refit(&end).unwrap();
    let mut met = Vec::new();
    c.swept_contacts(Vec3A::ZERO, 0.0, |x| met.push(x));
    assert_eq!(met.len(), 1, "{met:?}");
    let m = met[0];
    assert!(
        (f64::from(m.time) - second).abs() < 1e-5,
        "{m:?} against {second}"
    );
    assert!(m.turned, "{m:?}");
    // Its normal is on the side the origin was just before: against the plane's
    // normal, where it started on the normal's side.
    let n = (end[1] - end[0]).cross(end[2] - end[0]).normalize();
    assert!((Vec3::from(m.normal) + n).length() < 1e-5, "{m:?}");
    // The point met lies on the triangle, then and now.
    for (p, v) in [(m.then, start), (m.now, end)] {
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        assert!((Vec3::from(p) - v[0]).dot(n).abs() < 1e-5, "{m:?}");
    }
}

/// A deforming case: mesh and motion names, triangles, the vertices at a time, and
/// whether a point is inside at a time (given the vertices then).
type DeformingCase = (
    &'static str,
    &'static str,
    Vec<u32>,
    Box<dyn Fn(f32) -> Vec<Vec3>>,
    Box<dyn Fn(f32, Vec3, &[Vec3]) -> bool>,
);

#[test]
fn no_particle_escapes_a_deforming_closed_mesh() {
    let mut table = String::from(
        "| mesh | motion | radius | dt | escapes, refitted only | escapes, carried |\n|---|---|---|---|---|---|\n",
    );
    let (mut total, mut uncarried) = (0, 0);
    // A box whose eight corners each move on their own (±20% out and in, ±0.1 m
    // apart, ±0.25 m together): its faces bend, so no one transform describes it.
    let (corners, box_indices) = box_mesh(Vec3::new(1.0, 0.5, 0.75));
    let bent = move |t: f32| -> Vec<Vec3> {
        let w = std::f32::consts::TAU * 2.0 * t;
        corners
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let f = i as f32;
                c * (1.0 + 0.2 * (w + 1.7 * f).sin())
                    + 0.1
                        * Vec3::new(
                            (w * 1.3 + f).sin(),
                            (w * 0.7 - f).cos(),
                            (w + 2.0 * f).sin(),
                        )
                    + Vec3::new(0.25 * w.sin(), 0.25 * (w * 1.3).cos() - 0.25, 0.0)
            })
            .collect()
    };
    let mut cases: Vec<DeformingCase> = Vec::new();
    // Each shape moved by [`swinging_pose`], every vertex placed by it (one bone): the
    // collider only sees its vertices move.
    for (name, (p, i), inside) in closed_shapes(1.0001) {
        let rest = p.clone();
        cases.push((
            name,
            "posed vertices",
            i,
            Box::new(move |t| {
                rest.iter()
                    .map(|&v| swinging_pose(t).transform_point3(v))
                    .collect()
            }),
            Box::new(move |t, x, _| inside(swinging_pose(t).inverse().transform_point3(x))),
        ));
    }
    let idx = box_indices.clone();
    cases.push((
        "box",
        "corners on their own",
        box_indices,
        Box::new(bent),
        Box::new(move |_, x, now| inside_mesh(x, now, &idx)),
    ));
    for (name, motion, indices, shape, inside) in &cases {
        for radius in [0.0, 1e-5, 0.02] {
            for dt in [1.0 / 60.0, 0.1] {
                let before = deforming_escapes(indices, &**shape, &**inside, radius, dt, false);
                let after = deforming_escapes(indices, &**shape, &**inside, radius, dt, true);
                table +=
                    &format!("| {name} | {motion} | {radius} | {dt:.4} | {before} | {after} |\n");
                uncarried += before;
                total += after;
            }
        }
    }
    println!("{table}");
    assert!(
        uncarried > 0,
        "the case must be hard enough to lose particles unaided"
    );
    assert_eq!(total, 0, "{table}");
}

/// Mean energy per unit mass (kinetic + potential under `g`) of `ps`.
fn energy(ps: &[Particle], g: Vec3) -> f32 {
    ps.iter()
        .map(|p| 0.5 * p.velocity.length_squared() - g.dot(p.position))
        .sum::<f32>()
        / ps.len() as f32
}

#[test]
fn the_ballistic_step_keeps_energy_where_scotty3ds_gains_it() {
    use tendon_core::particles::Integrator;
    let (p, i) = box_mesh(Vec3::new(1.0, 0.5, 0.75));
    let scene = StaticCollider::new(&p, &i).unwrap();
    let g = Vec3::new(0.0, -9.8, 0.0);
    let start: Vec<Particle> = (0..500)
        .map(|k| {
            let a = k as f32 * 0.61;
            Particle {
                position: Vec3::new(0.3 * a.cos(), 0.1 * (a * 1.7).sin(), 0.3 * a.sin()),
                velocity: Vec3::new(2.0 * (a * 2.3).cos(), 1.5 * a.sin(), 2.0 * (a * 0.7).sin()),
                age: 1e9,
            }
        })
        .collect();
    let e0 = energy(&start, g);
    let gain = |integrator: Integrator, dt: f32| {
        let params = EmitterParams {
            rate: 0.0,
            radius: 0.02,
            step_size: dt,
            gravity: g,
            integrator,
            ..Default::default()
        };
        let mut s = ParticleSystem::new(params).unwrap();
        s.particles = start.clone();
        for _ in 0..(60.0 / dt) as usize {
            s.step(&scene, &Affine3A::IDENTITY);
        }
        assert!(
            s.particles
                .iter()
                .all(|q| q.position.abs().cmple(Vec3::new(1.0, 0.5, 0.75)).all())
        );
        energy(&s.particles, g) / e0 - 1.0
    };
    // A minute of bouncing. Scotty3D's rule gains ½|g|²dt² a free-flight step.
    let (scotty, ballistic) = (
        gain(Integrator::Scotty3D, 0.1),
        gain(Integrator::Ballistic, 0.1),
    );
    println!("energy gained in 60 s at dt 1/10: Scotty3D {scotty:+.3}, ballistic {ballistic:+.2e}");
    // docs/core.md: Scotty3D's ends with 3.6x its energy, the ballistic step within 1e-4.
    assert!(
        ((1.0 + scotty) - 3.6).abs() < 0.05,
        "Scotty3D's step ends with {}x its energy",
        1.0 + scotty
    );
    assert!(ballistic.abs() < 1e-4, "ballistic keeps it: {ballistic}");
    let fine = gain(Integrator::Ballistic, 1.0 / 60.0);
    println!("ballistic at dt 1/60: {fine:+.2e}");
    assert!(fine.abs() < 1e-4, "{fine}");
}

/// The nearest hit of a ray against every triangle, one by one (no BVH).
fn brute_force_hit(p: &[Vec3], idx: &[u32], origin: Vec3, dir: Vec3, t_max: f32) -> Option<f32> {
    let mut best: Option<f32> = None;
    for t in idx.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| p[t[k] as usize]);
        let (e1, e2) = (b - a, c - a);
        let q = dir.cross(e2);
        let det = e1.dot(q);
        if det.abs() < 1e-12 {
            continue;
        }
        let s = origin - a;
        let u = s.dot(q) / det;
        let v = dir.dot(s.cross(e1)) / det;
        let d = e2.dot(s.cross(e1)) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && d > 0.0 && d < t_max {
            best = Some(best.map_or(d, |b: f32| b.min(d)));
        }
    }
    best
}

/// Levels of inner nodes under `node` (a node whose children are all leaves is 1).
fn cwbvh_depth(bvh: &obvhs::cwbvh::CwBvh, node: usize) -> u32 {
    let Some(n) = bvh.nodes.get(node) else {
        return 0;
    };
    1 + (0..8)
        .filter(|&c| !n.is_child_empty(c) && !n.is_leaf(c))
        .map(|c| cwbvh_depth(bvh, n.child_node_index(c) as usize))
        .max()
        .unwrap_or(0)
}

#[test]
fn coincident_and_nested_triangles_build_at_once_and_still_collide() {
    // 100,000 copies of one triangle, 100,000 distinct triangles with one box, and a fan
    // of 100,000 nested slivers: the BVH builder took minutes (quadratic) and
    // overflowed the stack on such files.
    for kind in ["copies", "one box", "nested fan"] {
        let n = 100_000;
        let (mut p, mut idx) = (Vec::new(), Vec::new());
        for i in 0..n {
            let f = (i % 1000) as f32 / 1000.0;
            let base = p.len() as u32;
            p.extend(match kind {
                "copies" => [
                    Vec3::ZERO,
                    Vec3::new(1.0, 0.5, 0.0),
                    Vec3::new(0.0, 1.0, 1.0),
                ],
                "one box" => [Vec3::ZERO, Vec3::new(1.0, f, 0.0), Vec3::new(0.0, 1.0, 1.0)],
                _ => [
                    Vec3::new(i as f32 / n as f32, 0.0, 0.0),
                    Vec3::new(-1.0, 1.0, 0.0),
                    Vec3::new(0.0, 0.0, 1.0),
                ],
            });
            idx.extend([base, base + 1, base + 2]);
        }
        let distinct = kind;
        let start = std::time::Instant::now();
        let fixed = StaticCollider::new(&p, &idx).unwrap();
        let moving = DeformableCollider::new(&p, &idx).unwrap();
        println!("{distinct}: built both in {:?}", start.elapsed());
        // What the old quadratic builder made was a degenerate tree: bound the tree,
        // not the clock. An 8-wide BVH of n leaves is about log8(n) deep; a chain of
        // one node per triangle would be n deep and have n nodes.
        let bvh = fixed.bvh();
        let depth = cwbvh_depth(bvh, 0);
        println!("{distinct}: {} nodes, {depth} deep", bvh.nodes.len());
        assert!(depth <= 24, "{distinct}: the tree is {depth} deep");
        assert!(
            bvh.nodes.len() <= n / 2,
            "{distinct}: {} nodes for {n} triangles",
            bvh.nodes.len()
        );
        for (x, y) in [
            (0.2f32, 0.2f32),
            (0.5, 0.4),
            (0.1, 0.7),
            (0.9, 0.9),
            (-0.2, 0.3),
        ] {
            let (o, d) = (Vec3::new(x, y, 5.0), Vec3::NEG_Z);
            let want = brute_force_hit(&p, &idx, o, d, 100.0);
            for got in [
                fixed.closest_hit(o.into(), d.into(), 100.0),
                moving.closest_hit(o.into(), d.into(), 100.0),
            ] {
                match (got, want) {
                    (Some(h), Some(w)) => {
                        assert!((h.distance - w).abs() < 1e-4, "{} vs {w}", h.distance)
                    }
                    (None, None) => {}
                    other => panic!("({x}, {y}): {other:?}"),
                }
            }
        }
    }
}

#[test]
fn collider_vertices_past_the_coordinate_limit_are_refused() {
    let far = [Vec3::ZERO, Vec3::new(2e15, 0.0, 0.0), Vec3::Y];
    let e = StaticCollider::new(&far, &[0, 1, 2]).err().unwrap();
    assert_eq!(
        e.to_string(),
        "vertex 1 has a coordinate of 2e15 m, past the ±1e15 m colliders take"
    );
    assert!(DeformableCollider::new(&far, &[0, 1, 2]).is_err());
    let near = [Vec3::ZERO, Vec3::new(1e15, 0.0, 0.0), Vec3::Y];
    let mut moving = DeformableCollider::new(&near, &[0, 1, 2]).unwrap();
    assert!(matches!(
        moving.refit(&far),
        Err(CollideError::FarVertex { index: 1, .. })
    ));
}

proptest::proptest! {
    #[test]
    fn colliders_with_repeated_triangles_hit_what_brute_force_hits(
        tris in proptest::collection::vec(proptest::array::uniform9(-1.0f32..1.0), 1..40),
        repeats in proptest::collection::vec(0usize..4, 40),
        rays in proptest::collection::vec((proptest::array::uniform3(-1.5f32..1.5), proptest::array::uniform3(-1.0f32..1.0)), 16),
    ) {
        // Each triangle 1 to 4 times, some copies with their corners turned round (the
        // same box, the same geometry), shuffled in among the others.
        let (mut p, mut idx) = (Vec::new(), Vec::new());
        for (k, t) in tris.iter().enumerate() {
            for r in 0..=repeats[k] {
                let base = p.len() as u32;
                let v = [Vec3::new(t[0], t[1], t[2]), Vec3::new(t[3], t[4], t[5]), Vec3::new(t[6], t[7], t[8])];
                p.extend([v[r % 3], v[(r + 1) % 3], v[(r + 2) % 3]]);
                idx.extend([base, base + 1, base + 2]);
            }
        }
        let fixed = StaticCollider::new(&p, &idx).unwrap();
        let mut moving = DeformableCollider::new(&p, &idx).unwrap();
        moving.refit(&p).unwrap();
        for (o, d) in &rays {
            let (o, d) = (Vec3::from(*o) * 3.0, Vec3::from(*d));
            let Some(d) = d.try_normalize() else { continue };
            let want = brute_force_hit(&p, &idx, o, d, 10.0);
            for got in [fixed.closest_hit(o.into(), d.into(), 10.0), moving.closest_hit(o.into(), d.into(), 10.0)] {
                match (got, want) {
                    (Some(h), Some(w)) => proptest::prop_assert!((h.distance - w).abs() < 1e-3, "{} vs {}", h.distance, w),
                    (None, None) => {}
                    // Grazing hits within the colliders' edge slack may differ.
                    (Some(h), None) => proptest::prop_assert!(h.distance > 0.0),
                    (None, Some(w)) => proptest::prop_assert!(false, "missed a hit at {}", w),
                }
            }
        }
    }
}

#[test]
fn tangents_turn_with_the_skin_and_flip_their_sign_in_a_mirror() {
    use tendon_core::glam::{Mat3A, Vec4};
    use tendon_core::skin::{carry_tangent, skin_tangents};
    let turn = Affine3A::from_rotation_translation(Quat::from_rotation_y(0.7), Vec3::X);
    let mirror = Affine3A::from_scale(Vec3::new(-1.0, 1.0, 1.0));
    let palette = [turn, mirror, Affine3A::from_scale(Vec3::new(3.0, 1.0, 1.0))];
    // Vertex 0 on the turn alone, 1 on the mirror, 2 half turn half stretch, 3 unweighted.
    let rows = vec![
        vec![(0, 1.0)],
        vec![(1, 1.0)],
        vec![(0, 0.5), (2, 0.5)],
        vec![],
    ];
    let influences =
        PackedInfluences::from_sparse(&BoneWeights::from_rows(&rows).unwrap(), 2).unwrap();
    let bind = [
        Vec4::new(1.0, 0.0, 0.0, 1.0),
        Vec4::new(1.0, 0.0, 0.0, -1.0),
        Vec4::new(0.0, 0.0, 1.0, 1.0),
        Vec4::new(0.0, 1.0, 0.0, 1.0),
    ];
    let mut out = [Vec4::ZERO; 4];
    skin_tangents(&palette, &influences, &bind, &mut out).unwrap();
    // A rotation turns the tangent and keeps its sign; translation does nothing.
    let want = Quat::from_rotation_y(0.7) * Vec3::X;
    assert!((out[0].truncate() - want).length() < 1e-6, "{}", out[0]);
    assert_eq!(out[0].w, 1.0);
    // A mirror across x turns this tangent round and flips the bitangent's sign.
    assert!((out[1].truncate() - Vec3::NEG_X).length() < 1e-6);
    assert_eq!(out[1].w, 1.0, "the bind sign -1, mirrored");
    // A blend: the blended matrix carries it, normalised.
    let m = turn.matrix3 * 0.5 + palette[2].matrix3 * 0.5;
    let blended = (m * Vec3A::Z).normalize();
    assert!((out[2].truncate() - Vec3::from(blended)).length() < 1e-6);
    assert!((out[2].truncate().length() - 1.0).abs() < 1e-6);
    // No weights: the bind tangent, as for positions.
    assert_eq!(out[3], bind[3]);
    // "No tangent" (w = 0) and a collapsing matrix leave a tangent as it was.
    let none = Vec4::new(1.0, 0.0, 0.0, 0.0);
    assert_eq!(carry_tangent(&turn.matrix3, none), none);
    assert_eq!(carry_tangent(&Mat3A::ZERO, bind[0]), bind[0]);
    // Bad input is typed.
    let mut short = [Vec4::ZERO; 3];
    assert!(skin_tangents(&palette, &influences, &bind, &mut short).is_err());
    assert!(matches!(
        skin_tangents(&palette[..1], &influences, &bind, &mut out),
        Err(SkinError::JointOutOfRange {
            vertex: 2,
            joint: 2,
            ..
        })
    ));
}

/// 20,000 directions spread evenly over the sphere (a Fibonacci lattice).
fn fibonacci_directions(n: usize) -> impl Iterator<Item = Vec3> {
    (0..n).map(move |k| {
        let a = k as f32 * 2.399_963;
        let z = 1.0 - 2.0 * (k as f32 + 0.5) / n as f32;
        let r = (1.0 - z * z).sqrt();
        Vec3::new(r * a.cos(), z, r * a.sin())
    })
}

#[test]
fn a_wall_just_ahead_of_a_ray_is_met_by_every_collider() {
    // obvhs's wide BVH skips boxes a ray leaves within 1e-4 of its start: cast outward
    // from 5e-5 inside a sphere, 7 of 20,000 rays met nothing at all, and a particle there
    // left the sphere. Every collider must meet the wall where the triangles put it.
    let (local, idx) = uv_sphere(1.0, 24, 48);
    for offset in [Vec3::ZERO, Vec3::new(100.0, 50.0, -80.0)] {
        let p: Vec<Vec3> = local.iter().map(|&v| v + offset).collect();
        let fixed = StaticCollider::new(&p, &idx).unwrap();
        let mut moving = DeformableCollider::new(&p, &idx).unwrap();
        moving.refit(&p).unwrap();
        let tolerance = 2e-6 + 2e-7 * offset.length();
        let mut wrong = Vec::new();
        // Nearer than 1e-5 is below f32's reach here (the reference itself is 1e-6 off
        // at the pole's slivers), and particles stop MIN_CONTACT_RADIUS from walls.
        for gap in [1e-4, 5e-5, 2e-5, 1e-5] {
            for dir in fibonacci_directions(20_000) {
                let wall = brute_force_hit(&p, &idx, offset, dir, 10.0).unwrap();
                let origin = offset + dir * (wall - gap);
                let ahead = brute_force_hit(&p, &idx, origin, dir, 10.0).unwrap_or(gap);
                for (name, scene) in [
                    ("static", &fixed as &dyn RayCast),
                    ("deformable", &moving as &dyn RayCast),
                ] {
                    let got = scene.closest_hit(origin.into(), dir.into(), 10.0);
                    if got.is_none_or(|h| (h.distance - ahead).abs() > tolerance) {
                        wrong.push(format!("{name} at {offset}, gap {gap}, dir {dir}: {got:?}"));
                    }
                    // A particle there moving into the wall bounces back inside.
                    let mut q = Particle {
                        position: origin,
                        velocity: dir,
                        age: 1.0,
                    };
                    q.update(&Colliders(&[scene]), Vec3::ZERO, 1e-5, 0.1);
                    let out = q.position - offset;
                    let reach = brute_force_hit(&p, &idx, offset, out.normalize(), 10.0).unwrap();
                    if out.length() >= reach {
                        wrong.push(format!("{name} at {offset}, gap {gap}, dir {dir}: left"));
                    }
                }
            }
        }
        assert!(
            wrong.is_empty(),
            "{} wrong, first {:?}",
            wrong.len(),
            &wrong[..wrong.len().min(4)]
        );
    }
}

#[test]
fn a_moving_wall_carries_particles_resting_just_inside_it() {
    // Particles resting 5e-5 inside a sphere (nearer than the wide BVH's reach) as the
    // sphere shrinks, moves and turns: seen from the sphere each moves straight at its
    // wall, which must carry it; none is left outside.
    let (p, idx) = uv_sphere(1.0, 24, 48);
    let still = StaticCollider::new(&p, &idx).unwrap();
    let mut sys = ParticleSystem::new(EmitterParams {
        radius: 1e-5,
        rate: 0.0,
        ..Default::default()
    })
    .unwrap();
    sys.particles = fibonacci_directions(20_000)
        .map(|dir| Particle {
            position: dir * (brute_force_hit(&p, &idx, Vec3::ZERO, dir, 10.0).unwrap() - 5e-5),
            velocity: Vec3::ZERO,
            age: 1.0,
        })
        .collect();
    let to = Affine3A::from_scale_rotation_translation(
        Vec3::splat(0.97),
        Quat::from_axis_angle(Vec3::new(0.2, 1.0, 0.4).normalize(), 0.01),
        Vec3::new(0.002, -0.001, 0.001),
    );
    sys.carry(&still, &Affine3A::IDENTITY, &to, 0.1);
    let back = to.inverse();
    let outside = sys
        .particles
        .iter()
        .filter(|q| {
            let local = back.transform_point3(q.position);
            let reach = brute_force_hit(&p, &idx, Vec3::ZERO, local.normalize(), 10.0).unwrap();
            local.length() >= reach
        })
        .count();
    assert_eq!(outside, 0, "of {}", sys.particles.len());
}

#[test]
fn a_ray_straight_down_as_minus_y_meets_a_flat_floor() {
    // (-0, -1, -0): obvhs's wide BVH read -0.0 as both signs at once and missed the
    // floor (and a slightly tilted one) right under the ray.
    for normal in [
        Vec3::Y,
        Vec3::new(0.01, 1.0, 0.0).normalize(),
        Vec3::new(-0.3, 1.0, 0.2).normalize(),
    ] {
        let a = normal.any_orthonormal_vector();
        let b = normal.cross(a);
        let p: Vec<Vec3> = [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(u, v)| (a * u + b * v) * 5.0)
            .to_vec();
        let idx = [0, 1, 2, 0, 2, 3];
        let fixed = StaticCollider::new(&p, &idx).unwrap();
        let mut moving = DeformableCollider::new(&p, &idx).unwrap();
        moving.refit(&p).unwrap();
        for dir in [
            -Vec3::Y,
            Vec3::new(-0.0, -1.0, 0.0),
            Vec3::new(0.0, -1.0, -0.0),
        ] {
            let origin = Vec3::new(0.1, 0.5, -0.2);
            let want = brute_force_hit(&p, &idx, origin, dir, 2.0).unwrap();
            for (name, scene) in [("static", &fixed as &dyn RayCast), ("deformable", &moving)] {
                let hit = scene.closest_hit(origin.into(), dir.into(), 2.0);
                assert!(
                    hit.is_some_and(|h| (h.distance - want).abs() < 1e-5),
                    "{name}, floor normal {normal}, ray {dir:?}: {hit:?}"
                );
            }
        }
    }
}
