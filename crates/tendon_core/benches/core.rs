//! Headline benchmarks of tendon_core, each with a baseline measured in the same run:
//! spline sampling (vs a per-call search, and the `splines` crate), FK (vs a naive
//! path product), IK (gradient descent, Levenberg-Marquardt, and the `k` crate),
//! skinning (vs streaming the same bytes), particles (vs obvhs casting the same rays).

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;
use tendon_core::collide::StaticCollider;
use tendon_core::glam::{Affine3A, Vec3, Vec3A};
use tendon_core::particles::{EmitterParams, Particle, ParticleSystem};
use tendon_core::shapes::uv_sphere;
use tendon_core::skeleton::{BoneRig, IkWorkspace, LmOptions, LocalToModelJob};
use tendon_core::skin::{Palette, SkinningJob};
use tendon_core::spline::{
    BakedTracks, Cursor, Interpolation, Spline, cubic_unit_spline, sample_tracks,
};

#[path = "support/workloads.rs"]
mod workloads;
use workloads::{FK_JOINTS, Lcg, fk_rigs, naive_fk, skin_workload};

fn one_thread() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
}

// ----------------------------------------------------------------------------- splines

/// `splines` 5 needs its own trait on the value type; a newtype over glam's Vec3.
#[derive(Clone, Copy, Debug, Default)]
struct V3(Vec3);
impl splines::Interpolate<f32> for V3 {
    fn step(t: f32, threshold: f32, a: Self, b: Self) -> Self {
        if t < threshold { a } else { b }
    }
    fn lerp(t: f32, a: Self, b: Self) -> Self {
        V3(a.0.lerp(b.0, t))
    }
    fn cosine(t: f32, a: Self, b: Self) -> Self {
        let c = (1.0 - (t * std::f32::consts::PI).cos()) * 0.5;
        V3(a.0.lerp(b.0, c))
    }
    fn cubic_hermite(
        t: f32,
        x: (f32, Self),
        a: (f32, Self),
        b: (f32, Self),
        y: (f32, Self),
    ) -> Self {
        // Same Catmull-Rom form as `splines`' own impls for vector types.
        let two_t = t * 2.0;
        let three_t = t * 3.0;
        let t2 = t * t;
        let t3 = t2 * t;
        let two_t3 = t2 * two_t;
        let two_t2 = t * two_t;
        let three_t2 = t * three_t;
        let m0 = (b.1.0 - x.1.0) / (b.0 - x.0) * (b.0 - a.0);
        let m1 = (y.1.0 - a.1.0) / (y.0 - a.0) * (b.0 - a.0);
        V3(a.1.0 * (two_t3 - three_t2 + 1.0)
            + m0 * (t3 - two_t2 + t)
            + b.1.0 * (three_t2 - two_t3)
            + m1 * (t3 - t2))
    }
    fn quadratic_bezier(t: f32, a: Self, u: Self, b: Self) -> Self {
        let s = 1.0 - t;
        V3(a.0 * (s * s) + u.0 * (2.0 * s * t) + b.0 * (t * t))
    }
    fn cubic_bezier(t: f32, a: Self, u: Self, v: Self, b: Self) -> Self {
        let s = 1.0 - t;
        V3(a.0 * (s * s * s)
            + u.0 * (3.0 * s * s * t)
            + v.0 * (3.0 * s * t * t)
            + b.0 * (t * t * t))
    }
    fn cubic_bezier_mirrored(t: f32, a: Self, u: Self, v: Self, b: Self) -> Self {
        Self::cubic_bezier(t, a, u, V3(b.0 * 2.0 - v.0), b)
    }
}

/// The baseline: a plain per-call linear search, then the same Catmull-Rom segment.
fn naive_catmull_rom(times: &[f32], values: &[Vec3], t: f32) -> Vec3 {
    let n = times.len();
    if t <= times[0] {
        return values[0];
    }
    if t >= times[n - 1] {
        return values[n - 1];
    }
    let mut k = 0;
    while times[k + 1] <= t {
        k += 1;
    }
    let (t1, t2, p1, p2) = (times[k], times[k + 1], values[k], values[k + 1]);
    let (t0, p0) = if k > 0 {
        (times[k - 1], values[k - 1])
    } else {
        (2.0 * t1 - t2, 2.0 * p1 - p2)
    };
    let (t3, p3) = if k + 2 < n {
        (times[k + 2], values[k + 2])
    } else {
        (2.0 * t2 - t1, 2.0 * p2 - p1)
    };
    let dt = t2 - t1;
    cubic_unit_spline(
        (t - t1) / dt,
        p1,
        p2,
        (p2 - p0) * (dt / (t2 - t0)),
        (p3 - p1) * (dt / (t3 - t1)),
    )
}

fn bench_splines(c: &mut Criterion) {
    const TRACKS: usize = 10_000;
    const KEYS: usize = 20;
    let mut rng = Lcg(1);
    let mut data: Vec<(Vec<f32>, Vec<Vec3>)> = Vec::with_capacity(TRACKS);
    for _ in 0..TRACKS {
        let mut t = 0.0;
        let times: Vec<f32> = (0..KEYS)
            .map(|_| {
                t += 0.05 + rng.unit() * 0.2;
                t
            })
            .collect();
        let values = (0..KEYS)
            .map(|_| Vec3::new(rng.signed(), rng.signed(), rng.signed()))
            .collect();
        data.push((times, values));
    }
    let tracks: Vec<Spline<Vec3>> = data
        .iter()
        .map(|(t, v)| {
            let knots: Vec<(f32, Vec3)> = t.iter().copied().zip(v.iter().copied()).collect();
            Spline::from_knots(Interpolation::CatmullRom, &knots).unwrap()
        })
        .collect();
    let peers: Vec<splines::Spline<f32, V3>> = data
        .iter()
        .map(|(t, v)| {
            splines::Spline::from_vec(
                t.iter()
                    .zip(v)
                    .map(|(&t, &v)| splines::Key::new(t, V3(v), splines::Interpolation::CatmullRom))
                    .collect(),
            )
        })
        .collect();
    let mut out = vec![Vec3::ZERO; TRACKS];
    let mut cursors = vec![Cursor::default(); TRACKS];
    // Playback clock: advances 1/60 s per sample set and wraps over 2.5 s.
    let clock = |i: &mut u32| {
        *i = i.wrapping_add(1);
        0.3 + (*i % 150) as f32 / 60.0
    };
    let mut g = c.benchmark_group("spline_sampling_10k_vec3_tracks");
    g.throughput(Throughput::Elements(TRACKS as u64));
    let mut frame = 0u32;
    g.bench_function("tendon_cursor", |b| {
        b.iter(|| {
            let t = clock(&mut frame);
            sample_tracks(&tracks, t, &mut cursors, &mut out);
            black_box(&out);
        })
    });
    let baked = BakedTracks::new(&tracks);
    let mut baked_cursors = vec![Cursor::default(); TRACKS];
    g.bench_function("tendon_baked_tracks", |b| {
        b.iter(|| {
            let t = clock(&mut frame);
            baked.sample_all(t, &mut baked_cursors, &mut out);
            black_box(&out);
        })
    });
    g.bench_function("tendon_binary_search", |b| {
        b.iter(|| {
            let t = clock(&mut frame);
            for (o, s) in out.iter_mut().zip(&tracks) {
                *o = s.at(t);
            }
            black_box(&out);
        })
    });
    g.bench_function("baseline_per_call_linear_search", |b| {
        b.iter(|| {
            let t = clock(&mut frame);
            for (o, (ts, vs)) in out.iter_mut().zip(&data) {
                *o = naive_catmull_rom(ts, vs, t);
            }
            black_box(&out);
        })
    });
    g.bench_function("peer_splines_crate", |b| {
        b.iter(|| {
            let t = clock(&mut frame);
            for (o, s) in out.iter_mut().zip(&peers) {
                *o = s.clamped_sample(t).map_or(Vec3::ZERO, |v| v.0);
            }
            black_box(&out);
        })
    });
    g.finish();
}

// ----------------------------------------------------------------------------- FK

fn bench_fk(c: &mut Criterion) {
    const SKELETONS: usize = 1000;
    const JOINTS: usize = FK_JOINTS;
    let (parents, locals) = fk_rigs(SKELETONS, &mut Lcg(2));
    let mut models = vec![vec![Affine3A::IDENTITY; JOINTS]; SKELETONS];
    let mut g = c.benchmark_group("fk_1000_skeletons_64_joints");
    g.throughput(Throughput::Elements((SKELETONS * JOINTS) as u64));
    let pool = one_thread();
    g.bench_function("tendon_local_to_model_1_thread", |b| {
        b.iter(|| {
            for (l, m) in locals.iter().zip(models.iter_mut()) {
                LocalToModelJob {
                    parents: &parents,
                    locals: l,
                    root: Affine3A::IDENTITY,
                    models: m,
                }
                .run()
                .unwrap();
            }
            black_box(&models);
        })
    });
    g.bench_function("tendon_local_to_model_parallel", |b| {
        b.iter(|| {
            locals
                .par_iter()
                .zip(models.par_iter_mut())
                .for_each(|(l, m)| {
                    LocalToModelJob {
                        parents: &parents,
                        locals: l,
                        root: Affine3A::IDENTITY,
                        models: m,
                    }
                    .run()
                    .unwrap();
                });
            black_box(&models);
        })
    });
    g.bench_function("baseline_naive_path_product", |b| {
        b.iter(|| {
            pool.install(|| {
                for (l, m) in locals.iter().zip(models.iter_mut()) {
                    naive_fk(&parents, l, m);
                }
            });
            black_box(&models);
        })
    });
    g.finish();
}

// ----------------------------------------------------------------------------- IK

fn k_chain(n: usize, length: f32) -> (k::SerialChain<f32>, Vec<k::Node<f32>>) {
    use k::nalgebra::{Translation3, Vector3};
    let nodes: Vec<k::Node<f32>> = (0..n)
        .map(|i| {
            let axis = if i % 2 == 0 {
                Vector3::x_axis()
            } else {
                Vector3::z_axis()
            };
            k::NodeBuilder::new()
                .name(&format!("j{i}"))
                .joint_type(k::JointType::Rotational { axis })
                .translation(Translation3::new(
                    0.0,
                    if i == 0 { 0.0 } else { length / n as f32 },
                    0.0,
                ))
                .finalize()
                .into()
        })
        .collect();
    let tip: k::Node<f32> = k::NodeBuilder::new()
        .name("tip")
        .translation(Translation3::new(0.0, length / n as f32, 0.0))
        .finalize()
        .into();
    for w in nodes.windows(2) {
        w[1].set_parent(&w[0]);
    }
    tip.set_parent(nodes.last().unwrap());
    let arm = k::SerialChain::from_end(&tip);
    let mut all = nodes;
    all.push(tip);
    (arm, all)
}

fn bench_ik(c: &mut Criterion) {
    let mut three = BoneRig::chain(30, 3.0);
    three.add_handle(9, Vec3::new(0.6, 0.7, 0.2)).unwrap();
    three.add_handle(19, Vec3::new(0.9, 1.4, -0.4)).unwrap();
    three.add_handle(29, Vec3::new(0.6, 2.0, 0.1)).unwrap();
    // Start slightly bent so every solver leaves the singular straight pose the same way.
    for (i, b) in three.bones.iter_mut().enumerate() {
        b.pose = Vec3::new(2.0, 0.0, if i % 2 == 0 { 3.0 } else { -1.0 });
    }
    let options = LmOptions {
        max_iterations: 200,
        tolerance: 1e-4,
    };
    let mut ws = IkWorkspace::default();
    {
        let mut s = three.clone();
        let r = s.solve_ik_lm(&options, &mut ws);
        println!(
            "IK 30 bones, 3 handles, Levenberg-Marquardt: {} iterations, max residual {:.2e}, reached {}",
            r.iterations, r.max_residual, r.reached
        );
        let mut s = three.clone();
        let mut iterations = 0;
        while iterations < 20000
            && s.handles.iter().any(|h| {
                (s.tip_in_current_pose(h.bone as usize).unwrap() - h.target).length() > 1e-4
            })
        {
            s.solve_ik(10);
            iterations += 10;
        }
        let worst = s
            .handles
            .iter()
            .map(|h| (s.tip_in_current_pose(h.bone as usize).unwrap() - h.target).length())
            .fold(0.0, f32::max);
        println!(
            "IK 30 bones, 3 handles, gradient descent: {iterations} iterations to max residual {worst:.2e}"
        );
    }
    let mut g = c.benchmark_group("ik_30_bones");
    g.measurement_time(Duration::from_secs(3));
    g.bench_function("tendon_lm_3_handles_to_1e-4", |b| {
        b.iter_batched_ref(
            || three.clone(),
            |s| black_box(s.solve_ik_lm(&options, &mut ws)),
            BatchSize::SmallInput,
        )
    });
    g.sample_size(10);
    g.bench_function("tendon_gradient_descent_3_handles_1000_steps", |b| {
        b.iter_batched_ref(
            || three.clone(),
            |s| black_box(s.solve_ik(1000)),
            BatchSize::SmallInput,
        )
    });
    g.sample_size(100);

    // Single target: tendon LM vs k's Jacobian solver, both to 1e-4 in position.
    let target = Vec3::new(0.8, 2.3, 0.5);
    let mut single = BoneRig::chain(30, 3.0);
    for (i, b) in single.bones.iter_mut().enumerate() {
        b.pose = Vec3::new(2.0, 0.0, if i % 2 == 0 { 3.0 } else { -1.0 });
    }
    single.add_handle(29, target).unwrap();
    let (arm, _nodes) = k_chain(30, 3.0);
    let start: Vec<f32> = (0..30)
        .map(|i| {
            if i % 2 == 0 {
                2f32.to_radians()
            } else {
                3f32.to_radians()
            }
        })
        .collect();
    let solver = k::JacobianIkSolver::new(1e-4, 1e-2, 0.5, 100);
    let constraints = k::Constraints {
        rotation_x: false,
        rotation_y: false,
        rotation_z: false,
        ..Default::default()
    };
    let goal = {
        use k::nalgebra::{Isometry3, Translation3, UnitQuaternion};
        Isometry3::from_parts(
            Translation3::new(target.x, target.y, target.z),
            UnitQuaternion::identity(),
        )
    };
    {
        use k::InverseKinematicsSolver;
        arm.set_joint_positions(&start).unwrap();
        let ok = solver
            .solve_with_constraints(&arm, &goal, &constraints)
            .is_ok();
        let end = arm.end_transform().translation.vector;
        let mut s = single.clone();
        let r = s.solve_ik_lm(&options, &mut ws);
        println!(
            "IK 30 joints, 1 target: k solved {ok} (error {:.2e}); tendon LM {} iterations, residual {:.2e}",
            (Vec3::new(end.x, end.y, end.z) - target).length(),
            r.iterations,
            r.max_residual
        );
    }
    g.bench_function("tendon_lm_1_target_to_1e-4", |b| {
        b.iter_batched_ref(
            || single.clone(),
            |s| black_box(s.solve_ik_lm(&options, &mut ws)),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("peer_k_jacobian_1_target_to_1e-4", |b| {
        use k::InverseKinematicsSolver;
        b.iter(|| {
            arm.set_joint_positions(&start).unwrap();
            black_box(
                solver
                    .solve_with_constraints(&arm, &goal, &constraints)
                    .is_ok(),
            )
        })
    });
    g.finish();
}

// ----------------------------------------------------------------------------- skinning

fn bench_skinning(c: &mut Criterion) {
    const VERTICES: usize = 1_000_000;
    const JOINTS: usize = 64;
    let workloads::SkinWorkload {
        positions,
        normals,
        influences: packed,
        palette,
    } = skin_workload(VERTICES, JOINTS, &mut Lcg(3));
    let mut out_p = vec![Vec3::ZERO; VERTICES];
    let mut out_n = vec![Vec3::ZERO; VERTICES];
    let mut g = c.benchmark_group("skinning_1m_vertices_4_influences");
    g.throughput(Throughput::Elements(VERTICES as u64));
    g.sample_size(20);
    let pool = one_thread();
    // The bytes skinning reads (pos, normal, 4 × u16, 4 × f32) and writes (pos, normal).
    let stream =
        |op: &mut [Vec3], on: &mut [Vec3], p: &[Vec3], n: &[Vec3], j: &[u16], w: &[f32]| {
            op.copy_from_slice(p);
            on.copy_from_slice(n);
            // Integer folds vectorise, so reading these costs memory bandwidth only (a
            // float sum would be one long dependency chain and flatter the ratio).
            let js = j.iter().fold(0u32, |a, &x| a.wrapping_add(x as u32));
            let ws = w.iter().fold(0u32, |a, &x| a ^ x.to_bits());
            black_box((js, ws));
        };
    g.bench_function("baseline_stream_same_bytes_1_thread", |b| {
        b.iter(|| {
            stream(
                &mut out_p,
                &mut out_n,
                &positions,
                &normals,
                packed.joints(),
                packed.weights(),
            )
        })
    });
    g.bench_function("tendon_lbs_1_thread", |b| {
        b.iter(|| {
            pool.install(|| {
                SkinningJob {
                    palette: Palette::Linear(&palette),
                    influences: &packed,
                    positions: &positions,
                    normals: &normals,
                    out_positions: &mut out_p,
                    out_normals: &mut out_n,
                }
                .run()
                .unwrap()
            })
        })
    });
    const CHUNK: usize = 16 * 1024;
    g.bench_function("baseline_stream_same_bytes_parallel", |b| {
        b.iter(|| {
            out_p
                .par_chunks_mut(CHUNK)
                .zip(out_n.par_chunks_mut(CHUNK))
                .zip(positions.par_chunks(CHUNK))
                .zip(normals.par_chunks(CHUNK))
                .zip(packed.joints().par_chunks(CHUNK * 4))
                .zip(packed.weights().par_chunks(CHUNK * 4))
                .for_each(|(((((op, on), p), n), j), w)| stream(op, on, p, n, j, w))
        })
    });
    g.bench_function("tendon_lbs_parallel", |b| {
        b.iter(|| {
            SkinningJob {
                palette: Palette::Linear(&palette),
                influences: &packed,
                positions: &positions,
                normals: &normals,
                out_positions: &mut out_p,
                out_normals: &mut out_n,
            }
            .run_parallel()
            .unwrap()
        })
    });
    g.finish();
}

// ----------------------------------------------------------------------------- particles

fn bench_particles(c: &mut Criterion) {
    const PARTICLES: usize = 100_000;
    // 158 rings × 316 segments ≈ 100,000 triangles.
    let (p, i) = uv_sphere(2.0, 159, 316);
    let collider = StaticCollider::new(&p, &i).unwrap();
    println!("particle collider: {} triangles", collider.triangle_count());
    let mut rng = Lcg(4);
    let start: Vec<Particle> = (0..PARTICLES)
        .map(|_| {
            let pos = Vec3::new(rng.signed(), rng.signed(), rng.signed()) * 1.1;
            let vel = Vec3::new(rng.signed(), rng.signed(), rng.signed()) * 3.0;
            Particle {
                position: pos,
                velocity: vel,
                age: 1e9,
            }
        })
        .collect();
    let params = EmitterParams {
        rate: 0.0,
        radius: 0.02,
        ..Default::default()
    };
    let mut sys = ParticleSystem::new(params).unwrap();
    sys.particles = start.clone();
    // The rays the first cast of each particle's step makes: origin, unit direction, unbounded.
    let rays: Vec<(Vec3A, Vec3A)> = start
        .iter()
        .map(|p| (Vec3A::from(p.position), Vec3A::from(p.velocity.normalize())))
        .collect();
    let bvh = collider.bvh();
    let tris: Vec<obvhs::triangle::Triangle> = {
        // obvhs' own triangle test over its own primitive order.
        let (pp, ii) = (&p, &i);
        let all: Vec<obvhs::triangle::Triangle> = ii
            .chunks_exact(3)
            .map(|c| obvhs::triangle::Triangle {
                v0: pp[c[0] as usize].into(),
                v1: pp[c[1] as usize].into(),
                v2: pp[c[2] as usize].into(),
            })
            .collect();
        let nondegenerate: Vec<_> = all
            .into_iter()
            .filter(|t| (t.v1 - t.v0).cross(t.v2 - t.v0).length() > 1e-20)
            .collect();
        bvh.primitive_indices
            .iter()
            .map(|&k| nondegenerate[k as usize])
            .collect()
    };
    let cast = |(o, d): &(Vec3A, Vec3A)| {
        let mut hit = obvhs::ray::RayHit::none();
        bvh.ray_traverse(obvhs::ray::Ray::new_inf(*o, *d), &mut hit, |r, id| {
            tris[id].intersect(r)
        });
        hit.t
    };
    let id = Affine3A::IDENTITY;
    let mut g = c.benchmark_group("particles_100k_vs_100k_triangles");
    g.throughput(Throughput::Elements(PARTICLES as u64));
    g.sample_size(10);
    let pool = one_thread();
    g.bench_function("baseline_obvhs_same_rays_1_thread", |b| {
        b.iter(|| black_box(rays.iter().map(cast).sum::<f32>()))
    });
    g.bench_function("tendon_step_1_thread", |b| {
        b.iter(|| pool.install(|| sys.step(&collider, &id)))
    });
    g.bench_function("baseline_obvhs_same_rays_parallel", |b| {
        b.iter(|| black_box(rays.par_iter().with_min_len(1024).map(cast).sum::<f32>()))
    });
    g.bench_function("tendon_step_parallel", |b| {
        b.iter(|| sys.step(&collider, &id))
    });
    g.finish();
}

criterion_group!(
    benches,
    bench_splines,
    bench_fk,
    bench_ik,
    bench_skinning,
    bench_particles
);
criterion_main!(benches);
