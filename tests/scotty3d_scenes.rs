//! Scotty3D's example scenes, imported and run through the ECS.

#[path = "support/shared.rs"]
mod shared;

use std::path::PathBuf;

use tendon::ecs::{CharacterPose, Headless, Skeleton, snapshot};
use tendon_core::glam::{Affine3A, Mat4, Vec3};
use tendon_core::spline::{Interpolation, Spline};

fn scene_dir() -> Option<PathBuf> {
    shared::dir("scotty3d")
}

fn open(path: &std::path::Path) -> Headless {
    let mut app = Headless::new();
    tendon::load::spawn(app.world_mut(), path.to_str().unwrap(), None).unwrap();
    app
}

/// The first skeleton's joints are `rig`'s current pose.
fn joints_are_the_rigs_pose(snap: &tendon::ecs::Snapshot, rig: &tendon_core::skeleton::BoneRig) {
    let mut current = vec![Affine3A::IDENTITY; rig.bones.len()];
    rig.current_pose_into(&mut current);
    assert_eq!(snap.skeletons[0].joints.len(), current.len(), "joints");
    for (j, c) in snap.skeletons[0].joints.iter().zip(&current) {
        for (a, b) in j.world.iter().zip(Mat4::from(*c).to_cols_array()) {
            assert!((a - b).abs() < 1e-5, "{}: {a} vs {b}", j.name);
        }
    }
}

/// How many of the first mesh's corners are more than 1 mm from `bind`.
fn corners_moved(snap: &tendon::ecs::Snapshot, bind: &[Vec3]) -> usize {
    snap.meshes[0]
        .positions
        .iter()
        .zip(bind)
        .filter(|(g, w)| (Vec3::from(**g) - **w).length() > 1e-3)
        .count()
}

#[test]
fn the_particle_scene_pours_onto_its_floor_and_stays_above_it() {
    let Some(dir) = scene_dir() else { return };
    let mut app = open(&dir.join("A4-particles.js3d"));
    let start = snapshot(app.world_mut()).particles.len();
    assert_eq!(start, 590, "the saved particles come along");
    let mut bounced = 0;
    for t in 1..=6 {
        app.run_to(t as f32 * 0.5, 1.0 / 60.0);
        let snap = snapshot(app.world_mut());
        for p in &snap.particles {
            let [x, y, z] = p.position;
            // Over the 2 × 2 floor, nothing is below it (radius 0.04).
            if x.abs() < 0.99 && z.abs() < 0.99 {
                assert!(y > 0.0, "t {}: {:?}", t as f32 * 0.5, p.position);
            }
            if y < 0.3 && p.velocity[1] > 0.5 {
                bounced += 1;
            }
        }
    }
    let n = snapshot(app.world_mut()).particles.len();
    println!("{n} particles alive, {bounced} seen rising near the floor");
    assert!((1800..=2200).contains(&n), "rate 1000/s × lifetime 2 s");
    assert!(bounced > 100);
}

#[test]
fn the_human_rests_in_its_bind_pose_and_poses_under_its_skeleton() {
    let Some(dir) = scene_dir() else { return };
    let path = dir.join("A4-human.js3d");
    let mut app = open(&path);
    app.run_to(1.0 / 60.0, 1.0 / 60.0);
    let scene = tendon_io::js3d::load(&path).unwrap();
    let bind = &scene.skinned_meshes[0].1.mesh;
    let snap = snapshot(app.world_mut());
    for (got, want) in snap.meshes[0].positions.iter().zip(&bind.positions) {
        assert!((Vec3::from(*got) - *want).length() < 1e-5);
    }

    // Add a channel the way Scotty3D's animator stores one, keyed in frames.
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    json["animator"]["splines"] = serde_json::json!({
        "Human_skinned_mesh": {"bone.2.pose": {"type": "Vec3", "knots": [0, [0, 0, 0], 24, [30, 0, 90], 48, [0, 0, 0]]}}
    });
    let edited = std::env::temp_dir().join("tendon-human-posed.js3d");
    std::fs::write(&edited, serde_json::to_vec(&json).unwrap()).unwrap();
    let mut app = open(&edited);
    app.run_to(0.75, 1.0 / 60.0);
    let world = app.world_mut();
    let (skeleton, _) = world
        .query::<(&Skeleton, &CharacterPose)>()
        .single(world)
        .unwrap();
    let mut rig = skeleton.rig.clone();
    let bone = rig.bones.iter().position(|b| b.channel_id == 2).unwrap();
    let keys = [
        (0.0, Vec3::ZERO),
        (24.0, Vec3::new(30.0, 0.0, 90.0)),
        (48.0, Vec3::ZERO),
    ];
    let at = Spline::from_knots(Interpolation::CatmullRom, &keys)
        .unwrap()
        .at(18.0);
    assert!(
        (rig.bones[bone].pose - at).length() < 1e-4,
        "{} vs {at}",
        rig.bones[bone].pose
    );
    rig.bones[bone].pose = at;
    let snap = snapshot(world);
    joints_are_the_rigs_pose(&snap, &rig);
    // The posed bone moved part of the mesh and left the rest.
    let moved = corners_moved(&snap, &bind.positions);
    println!("{moved} of {} corners moved", bind.positions.len());
    assert!(moved > 50 && moved < bind.positions.len());
}

#[test]
fn time_zero_shows_the_pose_keyed_at_frame_zero() {
    // `tendon sample --time 0` evaluates the scene there: joints exist, the keyed pose
    // holds and the skin follows it (nothing is printed before it is evaluated).
    let Some(dir) = scene_dir() else { return };
    let path = dir.join("A4-human.js3d");
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    json["animator"]["splines"] = serde_json::json!({
        "Human_skinned_mesh": {"bone.2.pose": {"type": "Vec3", "knots": [0, [30, 0, 90], 24, [0, 0, 0]]}}
    });
    let edited = std::env::temp_dir().join(format!("tendon-human-t0-{}.js3d", std::process::id()));
    std::fs::write(&edited, serde_json::to_vec(&json).unwrap()).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tendon"))
        .args(["sample", edited.to_str().unwrap(), "--time", "0", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let snap: tendon::ecs::Snapshot = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(snap.time, 0.0);

    let scene = tendon_io::js3d::load(&edited).unwrap();
    let mut rig = scene.skinned_meshes[0].1.skeleton.clone();
    let bone = rig.bones.iter().position(|b| b.channel_id == 2).unwrap();
    rig.bones[bone].pose = Vec3::new(30.0, 0.0, 90.0);
    assert_eq!(snap.skeletons[0].joints.len(), rig.bones.len());
    joints_are_the_rigs_pose(&snap, &rig);
    let moved = corners_moved(&snap, &scene.skinned_meshes[0].1.mesh.positions);
    assert!(
        moved > 50,
        "the skin follows the pose at t = 0 ({moved} corners moved)"
    );
    let _ = std::fs::remove_file(&edited);
}

#[test]
fn the_scenes_materials_colour_its_meshes_and_particles() {
    let Some(dir) = scene_dir() else { return };
    let mut app = open(&dir.join("A4-particles.js3d"));
    let world = app.world_mut();
    // lam_white on the floor and walls, lam_blue on the particles.
    let mut rigid = world.query::<(&tendon::ecs::RigidMesh, &tendon::ecs::MeshColor)>();
    let walls: Vec<[f32; 4]> = rigid.iter(world).map(|(_, c)| c.0).collect();
    assert_eq!(walls, [[1.0; 4]; 3]);
    let mut emitters = world.query::<(&tendon::ecs::Emitter, &tendon::ecs::MeshColor)>();
    let [c] = emitters.iter(world).map(|(_, c)| c.0).collect::<Vec<_>>()[..] else {
        panic!("one coloured emitter");
    };
    assert!(c[2] > c[1] && c[1] > c[0], "blue: {c:?}");
}
