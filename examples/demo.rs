//! Tendon's built-in demo, headless: an arm keyframed by splines reaches for a moving
//! target with IK, a skinned tube follows it, and an emitter pours particles onto a
//! floor between two walls. Prints what it did each simulated second.
//!
//! Run with `cargo run --release -p tendon_core --example demo`.

use std::time::Instant;
use tendon_core::collide::{CollisionWorld, DeformableCollider, StaticCollider};
use tendon_core::glam::{Affine3A, Vec3};
use tendon_core::particles::{EmitterParams, ParticleSystem};
use tendon_core::shapes::tube;
use tendon_core::skeleton::{BoneRig, IkWorkspace, LmOptions};
use tendon_core::skin::{
    PackedInfluences, Palette, SkinningJob, assign_bone_weights, skinning_palette,
};
use tendon_core::spline::{Interpolation, Spline};

fn quad(corners: [Vec3; 4]) -> (Vec<Vec3>, Vec<u32>) {
    (corners.to_vec(), vec![0, 1, 2, 0, 2, 3])
}

fn main() {
    // Arm: four bones up +y, weights from bone radii.
    let mut arm = BoneRig {
        base: Vec3::new(0.0, 0.0, -1.5),
        ..Default::default()
    };
    let mut parent = None;
    for _ in 0..4 {
        let b = arm
            .add_bone(parent, Vec3::new(0.0, 0.5, 0.0))
            .expect("valid bone");
        arm.bones[b as usize].radius = 0.35;
        parent = Some(b);
    }
    let hand = arm
        .add_handle(3, Vec3::new(0.8, 1.2, -1.5))
        .expect("valid handle");
    let (bind_positions, normals, indices) = tube(40, 24, 2.0, 0.15);
    let bind_positions: Vec<Vec3> = bind_positions.iter().map(|p| *p + arm.base).collect();
    let weights = assign_bone_weights(&arm, &bind_positions);
    let packed = PackedInfluences::from_sparse(&weights, 4).expect("4 influences");

    // The hand's target moves on a Catmull-Rom loop keyed once a second.
    let keys = [
        (0.0, Vec3::new(0.8, 1.2, -1.5)),
        (1.0, Vec3::new(0.2, 1.7, -0.9)),
        (2.0, Vec3::new(-0.7, 1.3, -1.4)),
        (3.0, Vec3::new(0.8, 1.2, -1.5)),
    ];
    let target = Spline::from_knots(Interpolation::CatmullRom, &keys).expect("finite keys");

    // Waterfall: an emitter above a floor between two walls; the arm's skin collides too.
    let floor = quad([
        Vec3::new(-3.0, 0.0, -3.0),
        Vec3::new(3.0, 0.0, -3.0),
        Vec3::new(3.0, 0.0, 3.0),
        Vec3::new(-3.0, 0.0, 3.0),
    ]);
    let wall_a = quad([
        Vec3::new(-1.0, 0.0, -3.0),
        Vec3::new(-1.0, 3.0, -3.0),
        Vec3::new(-1.0, 3.0, 3.0),
        Vec3::new(-1.0, 0.0, 3.0),
    ]);
    let wall_b = quad([
        Vec3::new(1.0, 0.0, -3.0),
        Vec3::new(1.0, 0.0, 3.0),
        Vec3::new(1.0, 3.0, 3.0),
        Vec3::new(1.0, 3.0, -3.0),
    ]);
    let (mut sp, mut si) = (Vec::new(), Vec::new());
    for (p, i) in [floor, wall_a, wall_b] {
        let base = sp.len() as u32;
        sp.extend(p);
        si.extend(i.iter().map(|x| x + base));
    }
    let mut world = CollisionWorld {
        statics: vec![StaticCollider::new(&sp, &si).expect("valid walls")],
        deformables: vec![DeformableCollider::new(&bind_positions, &indices).expect("valid skin")],
    };
    let emitter = Affine3A::from_translation(Vec3::new(0.0, 2.8, 0.5));
    let mut water = ParticleSystem::new(EmitterParams {
        rate: 400.0,
        spread_angle: 50.0,
        initial_velocity: 1.5,
        lifetime: 4.0,
        radius: 0.03,
        seed: 1,
        ..Default::default()
    })
    .expect("valid emitter");

    let n = arm.bones.len();
    let (mut bind, mut pose, mut palette) = (
        vec![Affine3A::IDENTITY; n],
        vec![Affine3A::IDENTITY; n],
        vec![Affine3A::IDENTITY; n],
    );
    arm.bind_pose_into(&mut bind);
    let mut skinned = bind_positions.clone();
    let mut skinned_normals = normals.clone();
    let mut ik = IkWorkspace::default();
    let fps = 60;
    let seconds = 6;
    let start = Instant::now();
    let mut worst_residual = 0.0f32;
    let mut lowest = f32::INFINITY;
    println!("Tendon demo: IK arm with skin + waterfall, {seconds} s at {fps} fps");
    for frame in 1..=seconds * fps {
        let t = frame as f32 / fps as f32;
        // animate → FK → IK → skin → simulate
        arm.handles[hand as usize].target = target.at(t % 3.0);
        let report = arm.solve_ik_lm(&LmOptions::default(), &mut ik);
        worst_residual = worst_residual.max(report.max_residual);
        arm.current_pose_into(&mut pose);
        skinning_palette(&bind, &pose, &mut palette).expect("invertible bind");
        SkinningJob {
            palette: Palette::Linear(&palette),
            influences: &packed,
            positions: &bind_positions,
            normals: &normals,
            out_positions: &mut skinned,
            out_normals: &mut skinned_normals,
        }
        .run_parallel()
        .expect("valid job");
        world.deformables[0].refit(&skinned).expect("same topology");
        water.advance(&world, &emitter, 1.0 / fps as f32);
        lowest = water
            .particles
            .iter()
            .map(|p| p.position.y)
            .fold(lowest, f32::min);
        if frame % fps == 0 {
            let tip = arm.tip_in_current_pose(3).unwrap_or_default();
            println!(
                "t={t:4.1}s  hand tip ({:5.2},{:5.2},{:5.2})  IK residual {:.1e} in {:2} iterations  particles {:5}",
                tip.x,
                tip.y,
                tip.z,
                report.max_residual,
                report.iterations,
                water.particles.len()
            );
        }
    }
    let elapsed = start.elapsed();
    println!(
        "done: {} frames in {:.2} s ({:.2} ms/frame); worst IK residual {:.1e}; lowest particle centre y = {:.3} (floor at 0, radius 0.03)",
        seconds * fps,
        elapsed.as_secs_f64(),
        elapsed.as_secs_f64() * 1e3 / (seconds * fps) as f64,
        worst_residual,
        lowest
    );
}
