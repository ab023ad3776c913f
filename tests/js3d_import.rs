//! Scotty3D js3d import against the example scenes in `../shared/scotty3d`.

#[path = "support/shared.rs"]
mod shared;

use std::path::PathBuf;

use tendon_io::js3d::{self, InstanceKind};

fn scene_dir() -> Option<PathBuf> {
    shared::dir("scotty3d")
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

#[test]
fn malformed_scenes_get_typed_errors_that_name_the_place() {
    use base64::Engine;
    use serde_json::{Value, json};
    let Some(dir) = scene_dir() else { return };
    let base: Value =
        serde_json::from_slice(&std::fs::read(dir.join("A4-particles.js3d")).unwrap()).unwrap();
    let b64 = |bytes: &[u8]| base64::engine::general_purpose::STANDARD.encode(bytes);
    let u32s = |v: &[u32]| {
        format!(
            "uint32:{}",
            b64(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>())
        )
    };
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut v = base.clone();
        f(&mut v);
        serde_json::to_vec(&v).unwrap()
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "not JSON",
            b"{\"scene\": [1, 2".to_vec(),
            "not a valid js3d file",
        ),
        ("no scene", b"{\"animator\": {}}".to_vec(), "scene: missing"),
        (
            "wrong array type",
            edit(&|v| v["scene"]["meshes"]["Square"]["halfedge_nexts"] = "float:AAAAAA".into()),
            "scene.meshes.Square.halfedge_nexts: is `float`, expected `uint32`",
        ),
        (
            "halfedge out of range",
            edit(&|v| {
                v["scene"]["meshes"]["Square"]["halfedge_nexts"] =
                    u32s(&[2, 5, 4, 6, 0, 9, 8, 1, 3, 99]).into()
            }),
            "halfedge_nexts: entry 9 is not a halfedge",
        ),
        (
            "NaN position",
            edit(&|v| {
                let mut bytes: Vec<u8> = Vec::new();
                for _ in 0..12 {
                    bytes.extend(f32::NAN.to_le_bytes());
                }
                v["scene"]["meshes"]["Square"]["vertex_positions"] =
                    format!("vec3:{}", b64(&bytes)).into();
            }),
            "vertex_positions: element 0 is not finite",
        ),
        (
            "bool without end marker",
            edit(&|v| v["scene"]["meshes"]["Square"]["face_boundaries"] = "bool:AA".into()),
            "face_boundaries: has no end marker",
        ),
        (
            "weight ends out of order",
            edit(&|v| {
                v["scene"]["meshes"]["Square"]["vertex_bone_weight_ends"] =
                    u32s(&[0, 3, 0, 0]).into()
            }),
            "vertex_bone_weight_ends: entry 1",
        ),
        (
            "transform cycle",
            edit(&|v| {
                v["scene"]["transforms"]["Floor_transform"]["parent"] = "Wall_transform_1".into();
                v["scene"]["transforms"]["Wall_transform_1"]["parent"] = "Floor_transform".into();
            }),
            "parents form a cycle",
        ),
        (
            "unknown parent",
            edit(&|v| v["scene"]["transforms"]["Floor_transform"]["parent"] = "Nowhere".into()),
            "Floor_transform.parent: no transform `Nowhere`",
        ),
        (
            "instance of a missing mesh",
            edit(&|v| v["scene"]["instances"]["meshes"]["Floor_instance"]["mesh"] = "Cube".into()),
            "Floor_instance.mesh: no meshes resource `Cube`",
        ),
        (
            "negative particle rate",
            edit(&|v| v["scene"]["particles"]["Particles"]["rate"] = json!(-5)),
            "scene.particles.Particles:",
        ),
        (
            "odd knots",
            edit(
                &|v| v["animator"]["splines"] = json!({"Floor_transform": {"translation": {"type": "Vec3", "knots": [0, [0, 0, 0], 12]}}}),
            ),
            "translation.knots: not time, value pairs",
        ),
        (
            "two faces on one loop (each would copy it)",
            edit(&|v| v["scene"]["meshes"]["Square"]["face_halfedges"] = u32s(&[0, 2, 5]).into()),
            "scene.meshes.Square.face_halfedges: faces 0 and 1 both use halfedge 2",
        ),
        (
            "two vertices on one ring",
            edit(&|v| {
                v["scene"]["meshes"]["Square"]["vertex_halfedges"] = u32s(&[0, 0, 4, 8]).into()
            }),
            "scene.meshes.Square.vertex_halfedges: vertices 0 and 1 both own halfedge 0",
        ),
        (
            "a transform chain past the depth limit",
            edit(&|v| {
                let chain: serde_json::Map<String, Value> = (0..=tendon_io::MAX_HIERARCHY_DEPTH)
                    .map(|i| {
                        let parent = i.checked_sub(1).map(|p| format!("t{p}"));
                        let t = json!({"parent": parent, "translation": [0, 0.01, 0], "rotation": [0, 0, 0, 1], "scale": [1, 1, 1]});
                        (format!("t{i}"), t)
                    })
                    .collect();
                v["scene"]["transforms"]
                    .as_object_mut()
                    .unwrap()
                    .extend(chain);
            }),
            "scene.transforms.t1024: lies 1025 levels deep, past the limit of 1024 levels",
        ),
        (
            "unknown spline type",
            edit(&|v| {
                v["animator"]["splines"] =
                    json!({"Floor_transform": {"translation": {"type": "Vec9", "knots": []}}})
            }),
            "type: unknown type `Vec9`",
        ),
    ];
    println!("| input | error |\n|---|---|");
    for (what, bytes, expect) in cases {
        let err = match js3d::from_slice(&bytes, std::path::Path::new("s.js3d")) {
            Ok(_) => panic!("{what}: loaded"),
            Err(e) => e.to_string(),
        };
        println!("| {what} | {err} |");
        assert!(
            err.starts_with("s.js3d: ") && err.contains(expect),
            "{what}: {err}"
        );
    }
}

#[test]
fn instances_carry_their_materials_constant_albedo() {
    let Some(dir) = scene_dir() else { return };
    let scene = js3d::load(&dir.join("A4-particles.js3d")).unwrap();
    let albedo = |name: &str| {
        scene
            .instances
            .iter()
            .find(|i| i.name == name)
            .unwrap_or_else(|| panic!("{name}"))
            .albedo
    };
    assert_eq!(albedo("Floor_instance"), Some([1.0, 1.0, 1.0]));
    let [r, g, b] = albedo("Particles_instance").expect("the particles' material is lam_blue");
    assert!(
        (r - 0.380_392).abs() < 1e-5
            && (g - 0.588_235).abs() < 1e-5
            && (b - 0.850_980).abs() < 1e-5
    );
}
