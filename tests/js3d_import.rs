//! Scotty3D js3d import against the example scenes in `../shared/scotty3d`.

use std::path::PathBuf;

use tendon_io::js3d::{self, InstanceKind};

fn scene_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scotty3d");
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "CI must have {}",
        dir.display()
    );
    println!("skipped: {} is absent", dir.display());
    None
}

#[test]
fn the_particle_scene_loads_its_floor_walls_and_live_particles() {
    let Some(dir) = scene_dir() else { return };
    let s = js3d::load(&dir.join("A4-particles.js3d")).unwrap();
    assert_eq!(s.transforms.len(), 4);
    let square = &s.meshes.iter().find(|(n, _)| n == "Square").unwrap().1;
    // Two triangle faces (the boundary face is skipped): six corners, normals up.
    assert_eq!((square.positions.len(), square.indices.len()), (6, 6));
    assert!(
        square
            .normals
            .iter()
            .all(|n| (*n - tendon_core::glam::Vec3::Y).length() < 1e-6)
    );
    let (_, p) = &s.particles[0];
    assert_eq!(p.params.rate, 1000.0);
    assert_eq!(p.params.seed, 826366246);
    assert_eq!(p.particles.len(), 590);
    let colliders = s
        .instances
        .iter()
        .filter(|i| i.collides && matches!(i.kind, InstanceKind::Mesh(_)))
        .count();
    assert_eq!(colliders, 3);
    println!(
        "{} instances, sphere {} corners",
        s.instances.len(),
        s.meshes[0].1.positions.len()
    );
}

#[test]
fn the_human_loads_its_skeleton_and_stored_weights() {
    let Some(dir) = scene_dir() else { return };
    let s = js3d::load(&dir.join("A4-human.js3d")).unwrap();
    let (_, h) = &s.skinned_meshes[0];
    assert_eq!(h.skeleton.bones.len(), 18);
    let m = &h.mesh;
    assert_eq!(m.positions.len(), m.normals.len());
    assert_eq!(m.indices.len() % 3, 0);
    assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
    let weighted = m.vertex_weights.iter().filter(|w| !w.is_empty()).count();
    println!(
        "{} corners, {} triangles, {weighted} of {} vertices weighted",
        m.positions.len(),
        m.indices.len() / 3,
        m.vertex_weights.len()
    );
    assert!(weighted > m.vertex_weights.len() / 2);
}
