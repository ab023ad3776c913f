//! The `tendon` program, run as a user runs it.

#[path = "support/shared.rs"]
mod shared;

use std::process::{Command, Output};

use tendon_ecs::{Headless, Snapshot, scenes, snapshot};

fn tendon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tendon"))
        .args(args)
        .output()
        .expect("the tendon binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn sample_json_has_the_documented_shape_and_matches_the_library() {
    let o = tendon(&["sample", "human", "--time", "0.75", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let value: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let keys: Vec<&str> = value
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    assert_eq!(keys.len(), 4, "{keys:?}");
    for k in ["time", "skeletons", "meshes", "particles"] {
        assert!(keys.contains(&k), "{k} missing");
    }
    let joint = &value["skeletons"][0]["joints"][0];
    assert!(joint["name"].is_string());
    assert_eq!(joint["world"].as_array().unwrap().len(), 16);
    assert_eq!(
        value["meshes"][0]["positions"][0].as_array().unwrap().len(),
        3
    );

    let printed: Snapshot = serde_json::from_str(&text).unwrap();
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", None).unwrap();
    app.run_to(0.75, 1.0 / 60.0);
    assert_eq!(
        printed,
        snapshot(app.world_mut()),
        "the CLI and the library disagree"
    );
}

#[test]
fn simulate_prints_particles_above_the_floor() {
    let o = tendon(&["simulate", "waterfall", "--seconds", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["time"].as_f64().unwrap(), 2.0);
    let ps = v["particles"].as_array().unwrap();
    assert!(ps.len() > 500, "{} particles", ps.len());
    for p in ps {
        assert!(p["position"][1].as_f64().unwrap() >= 0.0);
        assert!(p["age"].as_f64().unwrap() > 0.0);
        assert_eq!(p["velocity"].as_array().unwrap().len(), 3);
    }
}

#[test]
fn run_prints_a_summary() {
    let o = tendon(&["run", "default", "--seconds", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(
        s.contains("60 ticks") && s.contains("particles alive") && s.contains("IK residual"),
        "{s}"
    );
}

#[test]
fn bad_input_is_one_line_and_a_failure() {
    for args in [
        &["sample", "nowhere", "--time", "1"][..],
        &["sample", "human", "--time=-1"],
        &["sample", "human", "--time", "NaN"],
        &["sample", "human", "--time", "1", "--clip", "dance"],
        &["run", "waterfall", "--seconds", "inf"],
        &["run", "waterfall", "--tick", "0"],
        &[
            "bake",
            "human",
            "--seconds",
            "1",
            "--fps",
            "0",
            "--out",
            "/tmp/tendon-never.glb",
        ],
        &["sample", "/nonexistent/scene.glb", "--time", "1"],
        &["sample", "scene.fbx", "--time", "1"],
        &["play", "nowhere"],
        &["play", "human", "--size", "0x5"],
        &["play", "human", "--exit-after=-1"],
        &[
            "render",
            "human",
            "--seconds",
            "0",
            "--out",
            "/tmp/tendon-never",
            "--skinning",
            "fast",
        ],
    ] {
        let o = tendon(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let e = stderr(&o);
        assert_eq!(e.trim().lines().count(), 1, "{args:?}: {e}");
        assert!(e.starts_with("error: "), "{args:?}: {e}");
        assert!(stdout(&o).is_empty());
    }
}

#[test]
fn every_command_has_help() {
    for cmd in [
        "run", "sample", "simulate", "bake", "render", "play", "bench",
    ] {
        let o = tendon(&[cmd, "--help"]);
        assert!(o.status.success());
        assert!(stdout(&o).contains("Usage"), "{cmd}");
    }
}

fn gltf_samples() -> Option<std::path::PathBuf> {
    shared::dir("gltf")
}

#[test]
fn gltf_files_sample_through_the_ecs_as_the_importer_evaluates_them() {
    let Some(dir) = gltf_samples() else { return };
    for (file, clip, time) in [
        ("Fox.glb", "Walk", 0.5),
        ("Fox.glb", "Run", 2.9),
        ("CesiumMan.glb", "0", 1.3),
        ("RiggedFigure.glb", "0", 0.7),
        ("AnimatedMorphCube.glb", "Square", 0.6),
        ("BoxAnimated.glb", "0", 2.2),
    ] {
        let path = dir.join(file);
        let ts = time.to_string();
        let o = tendon(&[
            "sample",
            path.to_str().unwrap(),
            "--time",
            &ts,
            "--clip",
            clip,
            "--json",
        ]);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        let snap: Snapshot = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(snap.time, time);

        let asset = tendon_io::gltf::load(&path).unwrap();
        let c = asset.clip(clip).unwrap();
        let pose = asset.pose(Some(c), time, true);
        let world = asset.world(&pose);
        for (s, skin) in snap.skeletons.iter().zip(&asset.skins) {
            for (j, &node) in s.joints.iter().zip(&skin.joints) {
                let expect = tendon_core::glam::Mat4::from(world[node]).to_cols_array();
                for (a, b) in j.world.iter().zip(expect) {
                    assert!((a - b).abs() < 1e-4, "{file} {}: {a} vs {b}", j.name);
                }
            }
        }
        let mut meshes = snap.meshes.iter();
        let mut compared = 0;
        for (n, node) in asset.nodes.iter().enumerate() {
            if node.mesh.is_none() {
                continue;
            }
            for (p, nrm) in asset.deform(n, &pose, &world) {
                let m = meshes.next().unwrap();
                assert_eq!(m.positions.len(), p.len());
                for v in 0..p.len() {
                    let got = tendon_core::glam::Vec3::from(m.positions[v]);
                    let scale = 1.0 + p[v].abs().max_element();
                    assert!(
                        (got - p[v]).length() < 1e-4 * scale,
                        "{file} {} v{v}: {got} vs {}",
                        m.name,
                        p[v]
                    );
                    assert!((tendon_core::glam::Vec3::from(m.normals[v]) - nrm[v]).length() < 1e-3);
                    compared += 1;
                }
            }
        }
        println!("{file} {clip} at {time}: {compared} vertices agree");
        assert!(compared > 0 && meshes.next().is_none(), "{file}");
    }
}

#[test]
fn bake_writes_a_glb_that_samples_again() {
    let out = std::env::temp_dir().join("tendon-cli-bake.glb");
    let o = tendon(&[
        "bake",
        "human",
        "--seconds",
        "0.5",
        "--fps",
        "12",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("7 frames at 12 fps"), "{}", stdout(&o));
    let o = tendon(&["sample", out.to_str().unwrap(), "--time", "0.25", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let snap: Snapshot = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(snap.skeletons[0].joints.len(), 20);
}

#[test]
fn clamp_holds_a_file_clip_at_its_end() {
    let Some(dir) = gltf_samples() else { return };
    let path = dir.join("BoxAnimated.glb");
    let asset = tendon_io::gltf::load(&path).unwrap();
    let beyond = asset.clips[0].duration + 1.3;
    for (clamp, looping) in [(true, false), (false, true)] {
        let ts = beyond.to_string();
        let mut args = vec!["sample", path.to_str().unwrap(), "--time", &ts, "--json"];
        if clamp {
            args.push("--clamp");
        }
        let o = tendon(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let snap: Snapshot = serde_json::from_str(&stdout(&o)).unwrap();
        let pose = asset.pose(Some(0), beyond, looping);
        let world = asset.world(&pose);
        let mut meshes = snap.meshes.iter();
        for n in 0..asset.nodes.len() {
            for (p, _) in asset.deform(n, &pose, &world) {
                let m = meshes.next().unwrap();
                for (a, b) in m.positions.iter().zip(&p) {
                    assert!(
                        (tendon_core::glam::Vec3::from(*a) - *b).length() < 1e-4,
                        "clamp {clamp}"
                    );
                }
            }
        }
    }
}

#[test]
fn render_writes_png_frames_and_a_gif() {
    let dir = std::env::temp_dir().join("tendon-cli-render");
    let _ = std::fs::remove_dir_all(&dir);
    let gif = std::env::temp_dir().join("tendon-cli-render.gif");
    let o = tendon(&[
        "render",
        "waterfall",
        "--seconds",
        "0.5",
        "--fps",
        "4",
        "--size",
        "64x48",
        "--out",
        dir.to_str().unwrap(),
        "--gif",
        gif.to_str().unwrap(),
    ]);
    if !o.status.success() && stderr(&o).contains("no graphics adapter") {
        assert!(
            std::env::var("TENDON_REQUIRE_GPU").as_deref() != Ok("1"),
            "{}",
            stderr(&o)
        );
        println!("skipped: {}", stderr(&o));
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let pngs = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(pngs, 3);
    let img = tendon::render::image::open(dir.join("frame_00002.png")).unwrap();
    assert_eq!((img.width(), img.height()), (64, 48));
    let bytes = std::fs::read(&gif).unwrap();
    assert!(bytes.starts_with(b"GIF89a"));
    let o = tendon(&[
        "render",
        "waterfall",
        "--seconds",
        "1",
        "--size",
        "wide",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && stderr(&o).contains("--size must be WIDTHxHEIGHT"));
}
