//! The `tendon` program, run as a user runs it.

#[path = "support/shared.rs"]
mod shared;
#[path = "support/triangle.rs"]
mod triangle;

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

/// True (with a printed reason) when a render failed for want of any graphics adapter,
/// which is a failure instead where `TENDON_REQUIRE_GPU=1` (CI installs lavapipe).
fn no_adapter(o: &Output) -> bool {
    if o.status.success() || !stderr(o).contains("no graphics adapter") {
        return false;
    }
    assert!(!tendon::render::adapter_required(), "{}", stderr(o));
    println!("skipped: {}", stderr(o));
    true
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

/// Samples `file` at `time` through the program and checks every joint and vertex
/// against the importer's own evaluation of the glTF spec.
fn sample_agrees_with_the_importer(dir: &std::path::Path, file: &str, clip: &str, time: f32) {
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
    assert_eq!(snap.time as f32, time);

    let asset = tendon_io::gltf::load(&path).unwrap();
    let c = asset.clip(clip).unwrap();
    let pose = asset.pose(Some(c), time, true);
    let world = asset.world(&pose);
    assert_eq!(snap.skeletons.len(), asset.skins.len(), "{file} at {time}");
    for (s, skin) in snap.skeletons.iter().zip(&asset.skins) {
        assert_eq!(s.joints.len(), skin.joints.len(), "{file} at {time}");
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
        sample_agrees_with_the_importer(&dir, file, clip, time);
    }
}

#[test]
fn time_zero_is_evaluated_like_any_other_time() {
    // Joints, node transforms and default morph weights all hold at t = 0: nothing is
    // printed before it is evaluated.
    let Some(dir) = gltf_samples() else { return };
    for (file, clip) in [
        ("Fox.glb", "Walk"),
        ("CesiumMan.glb", "0"),
        ("RiggedFigure.glb", "0"),
        ("AnimatedMorphCube.glb", "Square"),
        ("BoxAnimated.glb", "0"),
        ("SimpleMorph.gltf", "0"),
    ] {
        sample_agrees_with_the_importer(&dir, file, clip, 0.0);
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
    if no_adapter(&o) {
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

/// Runs the program with `env` removed, returning (success, stdout, stderr).
fn tendon_without(env: &[&str], args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tendon"));
    for v in env {
        c.env_remove(v);
    }
    c.args(args).output().expect("the tendon binary runs")
}

/// Asserts a one-line failure whose line is exactly `line`.
fn fails_with(o: &Output, line: &str) {
    assert!(!o.status.success(), "succeeded: {}", stdout(o));
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(stderr(o), format!("error: {line}\n"));
    assert!(stdout(o).is_empty(), "{}", stdout(o));
}

#[test]
fn numeric_flags_take_negative_numbers_and_get_range_messages() {
    let cases: [(&[&str], &str); 8] = [
        (
            &["run", "human", "--tick", "-0.1"],
            "--tick must be a positive number of seconds, not -0.1",
        ),
        (
            &["run", "human", "--seconds", "-2"],
            "--seconds must be a finite number of seconds >= 0, not -2",
        ),
        (
            &[
                "bake",
                "human",
                "--seconds",
                "1",
                "--fps",
                "-5",
                "--out",
                "x.glb",
            ],
            "--fps must be in (0, 1000], not -5",
        ),
        (
            &["sample", "human", "--time", "-1"],
            "--time must be a finite number of seconds >= 0, not -1",
        ),
        (
            &[
                "render",
                "human",
                "--seconds",
                "1",
                "--fps",
                "-5",
                "--out",
                "x",
            ],
            "--fps must be in (0, 1000], not -5",
        ),
        (
            &["play", "human", "--exit-after", "-3"],
            "--exit-after must be a finite number of seconds >= 0, not -3",
        ),
        (
            &["run", "human", "--tick", "1/0"],
            "--tick must be a positive number of seconds, not inf",
        ),
        (
            &["run", "human", "--tick", "fast"],
            "invalid value 'fast' for '--tick <TICK>': `fast` is not a number of seconds (see --help)",
        ),
    ];
    for (args, line) in cases {
        fails_with(&tendon(args), line);
    }
}

#[test]
fn sizes_say_what_is_wrong_with_them() {
    for (size, line) in [
        ("0x0", "--size 0x0: each side must be 1 to 8192 pixels"),
        (
            "99999x10",
            "--size 99999x10: each side must be 1 to 8192 pixels",
        ),
        (
            "wide",
            "--size must be WIDTHxHEIGHT (for example 960x540), not `wide`",
        ),
    ] {
        fails_with(
            &tendon(&[
                "render",
                "human",
                "--seconds",
                "1",
                "--size",
                size,
                "--out",
                "x",
            ]),
            line,
        );
        fails_with(&tendon(&["play", "human", "--size", size]), line);
    }
}

#[test]
fn threads_are_capped_and_zero_means_all_cores() {
    let cores = std::thread::available_parallelism().unwrap().get();
    for n in ["100000", "-1", &(4 * cores + 1).to_string()] {
        fails_with(
            &tendon(&["run", "human", "--seconds", "0.1", "--threads", n]),
            &format!(
                "--threads must be 0 (one per core) to {} (4 per core on {cores} cores), not {n}",
                4 * cores
            ),
        );
    }
    for n in ["0", "1", &(4 * cores).to_string()] {
        let o = tendon(&["run", "human", "--seconds", "0.1", "--threads", n]);
        assert!(o.status.success(), "{n}: {}", stderr(&o));
        assert!(stdout(&o).starts_with("human: 6 ticks"), "{}", stdout(&o));
    }
}

#[test]
fn runs_past_the_tick_limit_are_refused_at_once() {
    fails_with(
        &tendon(&["run", "human", "--seconds", "1e9"]),
        "1000000000 s in ticks of 1/60 s is 60000000000 ticks, over the limit of 1000000 (raise it with --max-ticks, or use a longer --tick)",
    );
    fails_with(
        &tendon(&[
            "simulate",
            "waterfall",
            "--seconds",
            "100",
            "--max-ticks",
            "600",
        ]),
        "100 s in ticks of 1/60 s is 6000 ticks, over the limit of 600 (raise it with --max-ticks, or use a longer --tick)",
    );
    fails_with(
        &tendon(&["sample", "waterfall", "--time", "1e7"]),
        "10000000 s in ticks of 1/60 s is 600000000 ticks, over the limit of 1000000 (raise it with --max-ticks, or use a longer --tick)",
    );
    // A bake keeps every frame until it writes: a frame count is bounded too.
    fails_with(
        &tendon(&[
            "bake",
            "human",
            "--seconds",
            "1000",
            "--fps",
            "1000",
            "--out",
            "/tmp/x.glb",
        ]),
        "1000 s at 1000 fps is 1000001 frames, over the limit of 100000 (raise it with --max-frames)",
    );
    fails_with(
        &tendon(&[
            "render",
            "human",
            "--seconds",
            "10",
            "--max-frames",
            "24",
            "--out",
            "/tmp/x",
        ]),
        "10 s at 24 fps is 241 frames, over the limit of 24 (raise it with --max-frames)",
    );
    // A fraction is a tick length too.
    let o = tendon(&["run", "human", "--seconds", "1", "--tick", "1/120"]);
    assert!(stdout(&o).starts_with("human: 120 ticks"), "{}", stdout(&o));
    // Each refusal above printed nothing on stdout (`fails_with`): no run started.
}

#[test]
fn n_seconds_of_sixtieths_are_sixty_n_ticks() {
    // One node and nothing else: ticks cost nothing, so 600 s run in a moment.
    let file = std::env::temp_dir().join(format!("tendon-cli-node-{}.gltf", std::process::id()));
    std::fs::write(
        &file,
        r#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"name":"n"}]}"#,
    )
    .unwrap();
    let name = file.to_str().unwrap();
    // The f32 clock ran 602 ticks for 10 s and 36,528 for 600 s.
    for (seconds, ticks) in [("10", "600"), ("600", "36000"), ("1", "1024")] {
        let tick = if ticks == "1024" { "1/1024" } else { "1/60" };
        let o = tendon(&["run", name, "--seconds", seconds, "--tick", tick]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stdout(&o).starts_with(&format!("{name}: {ticks} ticks,")),
            "{seconds} s: {}",
            stdout(&o)
        );
    }
    std::fs::remove_file(&file).ok();
}

#[test]
fn sampling_a_scene_without_particles_evaluates_the_time_directly() {
    // A pose depends on the time alone: 1e12 s is one evaluation, not 6e13 ticks.
    let o = tendon(&["sample", "human", "--time", "1e12", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let snap: Snapshot = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(snap.time, 1e12);
    assert!(
        snap.skeletons[0]
            .joints
            .iter()
            .all(|j| j.world.iter().all(|x| x.is_finite()))
    );
    // And it is what ticking there shows.
    let o = tendon(&["sample", "human", "--time", "2.5", "--json"]);
    let printed: Snapshot = serde_json::from_str(&stdout(&o)).unwrap();
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", None).unwrap();
    app.run_to(2.5, 1.0 / 60.0);
    assert_eq!(printed, snapshot(app.world_mut()));
}

#[test]
fn play_without_a_display_says_so_in_one_line() {
    fails_with(
        &tendon_without(&["DISPLAY", "WAYLAND_DISPLAY"], &["play", "human"]),
        "no display (DISPLAY / WAYLAND_DISPLAY unset): try `tendon render human --seconds 5 --out frames` for images",
    );
}

#[test]
fn tendon_alone_without_a_display_runs_headless_and_says_what_next() {
    let o = tendon_without(&["DISPLAY", "WAYLAND_DISPLAY"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert!(lines[0].starts_with("default: 300 ticks, "), "{out}");
    assert_eq!(
        lines[1],
        "ran headless (no display, or not a terminal): `tendon render default --seconds 5 --out frames --gif default.gif` draws it, `tendon play default` opens the viewer on a display"
    );
}

#[test]
fn a_closed_pipe_ends_the_program_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tendon"))
        .args(["sample", "crowd", "--time", "0.5", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // `| head -c 0`: the reader is gone before the program writes.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
}

#[test]
fn scene_paths_that_are_not_scenes_say_what_they_are() {
    let dir = std::env::temp_dir().join(format!("tendon-cli-paths-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let d = dir.to_str().unwrap();
    fails_with(
        &tendon(&["sample", d, "--time", "1"]),
        &format!("{d} is a folder, not a scene: name a .gltf, .glb or .js3d file in it"),
    );
    let obj = dir.join("teapot.obj");
    std::fs::write(&obj, "v 0 0 0\n").unwrap();
    let o = obj.to_str().unwrap();
    fails_with(
        &tendon(&["run", o]),
        &format!(
            "{o}: unsupported file type `.obj` (Tendon reads .gltf, .glb or .js3d files, or a built-in scene: default, human, waterfall, crowd, terrain)"
        ),
    );
    fails_with(
        &tendon(&["run", "dancer"]),
        "unknown scene `dancer` (built-in scenes: default, human, waterfall, crowd, terrain; or a .gltf, .glb or .js3d file)",
    );
    let empty = dir.join("empty.js3d");
    std::fs::write(&empty, br#"{"scene": {}}"#).unwrap();
    let e = empty.to_str().unwrap();
    let out = tendon(&["run", e, "--seconds", "0.5"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        stderr(&out),
        format!("warning: {e} holds nothing to animate or draw\n")
    );
    assert!(stdout(&out).starts_with(&format!("{e}: 30 ticks")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_refused_render_leaves_no_output_folder() {
    let dir = std::env::temp_dir().join(format!("tendon-cli-refused-{}", std::process::id()));
    for args in [
        &["--skinning", "fast"][..],
        &["--size", "0x1"],
        &["--fps", "0"],
    ] {
        let mut all = vec![
            "render",
            "human",
            "--seconds",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ];
        all.extend_from_slice(args);
        let o = tendon(&all);
        assert!(!o.status.success());
        assert!(!dir.exists(), "{args:?} left {}", dir.display());
    }
}

#[test]
fn help_names_every_accepted_file_type_and_the_tick_default() {
    for cmd in [
        "run", "sample", "simulate", "bake", "render", "play", "info",
    ] {
        let o = tendon(&[cmd, "--help"]);
        let text = stdout(&o);
        assert!(text.contains(".gltf, .glb or .js3d"), "{cmd}: {text}");
    }
    for cmd in ["run", "sample", "simulate"] {
        let text = stdout(&tendon(&[cmd, "--help"]));
        assert!(text.contains("[default: 1/60]"), "{cmd}: {text}");
    }
}

#[test]
fn a_successful_render_prints_nothing_on_stderr() {
    // Mesa complains about a missing XDG_RUNTIME_DIR; the program gives it a private one.
    let dir = std::env::temp_dir().join(format!("tendon-cli-quiet-{}", std::process::id()));
    let o = tendon_without(
        &["XDG_RUNTIME_DIR"],
        &[
            "render",
            "human",
            "--seconds",
            "0",
            "--size",
            "32x24",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    if no_adapter(&o) {
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
    assert!(stdout(&o).starts_with(&format!("{}: 1 frames of 32x24", dir.display())));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn info_lists_what_a_file_holds() {
    let fox = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let f = fox.to_str().unwrap();
    // The state machine beside it (Fox.states.json) is read against its clips.
    let machine = fox.with_file_name("Fox.states.json");
    let machine = machine.display();
    let o = tendon(&["info", f]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o),
        format!(
            "{f} (glTF): 3 clips, 1 skeletons, 1 meshes, 0 emitters, 26 nodes\n\
             clip 0 `Survey`: 3.417 s, 21 channels\n\
             clip 1 `Walk`: 0.708 s, 21 channels\n\
             clip 2 `Run`: 1.158 s, 21 channels\n\
             skeleton 0 `skin0`: 24 joints\n\
             mesh 0 `fox1`: 1728 vertices, 576 triangles, 0 morph targets, skinned\n\
             state machine {machine}: 3 states, 2 parameters, 5 transitions, starts in `idle`\n\
             state `idle`: clip `Survey` (Loop)\n\
             state `move`: 1D blend on `speed`: `Walk` at 1, `Run` at 3\n\
             state `look`: clip `Survey` (Once)\n\
             parameter `speed`: number, default 0\n\
             parameter `survey`: trigger\n"
        )
    );
    // The JSON says the same as the importer.
    let o = tendon(&["info", f, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let asset = tendon_io::gltf::load(&fox).unwrap();
    let clips = v["clips"].as_array().unwrap();
    assert_eq!(clips.len(), asset.clips.len());
    for (c, a) in clips.iter().zip(&asset.clips) {
        assert_eq!(c["name"], a.name.as_str());
        assert_eq!(c["seconds"].as_f64().unwrap() as f32, a.duration);
    }
    // Built-in scenes are counted from a spawned world.
    let o = tendon(&["info", "default"]);
    assert!(
        stdout(&o).starts_with(
            "default (built-in): 2 clips, 1 skeletons, 4 meshes, 1 emitters, 6 nodes\n"
        ),
        "{}",
        stdout(&o)
    );
    assert!(stdout(&o).contains("skeleton 0 `human`: 20 joints, 1 IK handles\n"));
    fails_with(
        &tendon(&["info", "dancer"]),
        "unknown scene `dancer` (built-in scenes: default, human, waterfall, crowd, terrain; or a .gltf, .glb or .js3d file)",
    );
}

#[test]
fn fade_and_blend_flags_mix_a_files_clips() {
    use tendon_core::animation::{BlendLayer, BlendingJob, SamplingCache, SamplingJob};
    use tendon_core::glam::Affine3A;
    use tendon_core::skeleton::{JointPose, Transform};
    let fox = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let f = fox.to_str().unwrap();
    let sample = |extra: &[&str], time: &str| -> Snapshot {
        let mut args = vec!["sample", f, "--time", time, "--json"];
        args.extend_from_slice(extra);
        let o = tendon(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        serde_json::from_str(&stdout(&o)).unwrap()
    };
    let fade = [
        "--clip",
        "Walk",
        "--fade-to",
        "Run",
        "--fade-at",
        "0.5",
        "--fade-time",
        "0.4",
    ];
    // Before the fade the walk alone, after it the run alone, between them neither.
    assert_eq!(sample(&fade, "0.3"), sample(&["--clip", "Walk"], "0.3"));
    assert_eq!(sample(&fade, "1.2"), sample(&["--clip", "Run"], "1.2"));
    let between = sample(&fade, "0.7");
    assert_ne!(between, sample(&["--clip", "Walk"], "0.7"));
    assert_ne!(between, sample(&["--clip", "Run"], "0.7"));
    assert_eq!(
        sample(&["--blend", "Walk:1,Run:0"], "0.4"),
        sample(&["--clip", "Walk"], "0.4")
    );
    // Half and half is the blend job over both clips at that time, then FK.
    let t = 0.4f32;
    let half = sample(&["--blend", "Walk:0.5,Run:0.5"], "0.4");
    let asset = tendon_io::gltf::load(&fox).unwrap();
    let rig = asset.skin_rig(0).unwrap();
    let n = rig.rig.len();
    let pose_of = |name: &str| {
        let clip = asset.rig_clip(&rig, asset.clip(name).unwrap()).unwrap();
        let mut out = vec![Transform::IDENTITY; n];
        SamplingJob {
            clip: &clip,
            time: t.rem_euclid(clip.duration()),
            cache: &mut SamplingCache::default(),
            rest: &rig.rig.rest,
            out: &mut out,
        }
        .run()
        .unwrap();
        out
    };
    let (walk, run) = (pose_of("Walk"), pose_of("Run"));
    let mut mixed = vec![Transform::IDENTITY; n];
    BlendingJob {
        layers: &[BlendLayer::new(&walk, 0.5), BlendLayer::new(&run, 0.5)],
        additive: &[],
        rest: &rig.rig.rest,
        threshold: 0.1,
        out: &mut mixed,
    }
    .run()
    .unwrap();
    let (mut locals, mut models) = (vec![Affine3A::IDENTITY; n], vec![Affine3A::IDENTITY; n]);
    rig.rig
        .model_transforms_into(
            &JointPose { locals: mixed },
            Affine3A::IDENTITY,
            &mut locals,
            &mut models,
        )
        .unwrap();
    for (j, &r) in half.skeletons[0].joints.iter().zip(&rig.skin_joints) {
        let want = tendon_core::glam::Mat4::from(models[r as usize]).to_cols_array();
        assert_eq!(j.world, want, "{}", j.name);
    }
    fails_with(
        &tendon(&["sample", f, "--time", "1", "--blend", "Walk:x"]),
        "--blend must be CLIP:WEIGHT,... with weights >= 0, not `Walk:x`",
    );
    fails_with(
        &tendon(&["sample", f, "--time", "1", "--fade-to", "Dance"]),
        &format!("{f}: no clip `Dance` (clips: Survey, Walk, Run)"),
    );
    fails_with(
        &tendon(&["sample", "human", "--time", "1", "--fade-to", "dance"]),
        "human: no clip `dance` (clips: walk, idle)",
    );
}

#[test]
fn a_file_of_a_hundred_thousand_bad_references_gets_one_short_line() {
    let n = 100_000;
    let nodes: Vec<String> = (0..n).map(|_| r#"{"mesh":5}"#.to_owned()).collect();
    let scene: Vec<String> = (0..n).map(|i| i.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[{}]}}],"nodes":[{}]}}"#,
        scene.join(","),
        nodes.join(",")
    );
    let path = std::env::temp_dir().join(format!("tendon-bad-refs-{}.gltf", std::process::id()));
    std::fs::write(&path, json).unwrap();
    let o = tendon(&["info", path.to_str().unwrap()]);
    std::fs::remove_file(&path).unwrap();
    let err = stderr(&o);
    assert!(!o.status.success());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.len() < 2500, "{} bytes", err.len());
    assert!(
        err.contains("nodes[0].mesh: Index out of bounds") && err.contains("(and 99990 more)"),
        "{err}"
    );
}

#[test]
fn emitters_past_the_particle_limits_are_refused_with_the_flag_that_raises_them() {
    let Some(dir) = shared::dir("scotty3d") else {
        return;
    };
    let scene: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("A4-particles.js3d")).unwrap()).unwrap();
    let with = |field: &str, value: serde_json::Value, more: Option<(&str, serde_json::Value)>| {
        let mut s = scene.clone();
        s["scene"]["particles"]["Particles"][field] = value;
        let changed = if more.is_some() { "2" } else { "1" };
        if let Some((f, v)) = more {
            s["scene"]["particles"]["Particles"][f] = v;
        }
        let file = std::env::temp_dir().join(format!(
            "tendon-{field}-{}-{changed}.js3d",
            std::process::id()
        ));
        std::fs::write(&file, serde_json::to_vec(&s).unwrap()).unwrap();
        file
    };
    // 10⁸ a second spawn 10⁶ a step (of 1/100 s): refused at load, whatever the run.
    let fast = with("rate", 1e8.into(), None);
    let name = fast.to_str().unwrap();
    fails_with(
        &tendon(&["run", name, "--seconds", "0.1"]),
        "emitter `Particles`: the emitter makes 1000000 particles a step, over the limit of 100000 (raise ParticleLimits::max_spawns_per_step, or --max-spawns in the program)",
    );
    // Allowed those spawns, the run would have the file's saved particles and 11 million
    // more alive within 0.1 s (and a step).
    let saved = scene["scene"]["particles"]["Particles"]["particles"]
        .as_array()
        .unwrap()
        .len();
    fails_with(
        &tendon(&["run", name, "--seconds", "0.1", "--max-spawns", "2000000"]),
        &format!(
            "emitter `Particles_instance`: the emitter would have {} particles alive within 0.1 s, over the limit of 10000000 (raise ParticleLimits::max_alive, or --max-particles in the program)",
            11_000_000 + saved
        ),
    );
    // A long lifetime bounds nothing a short run makes: 15,000 a second living 10,000 s
    // are 150 million at steady state, 45,000 after 3 s (150 a step; the file's saved
    // particles had less than that to live).
    let long = with("rate", 15_000.into(), Some(("lifetime", 10_000.into())));
    let name = long.to_str().unwrap();
    let o = tendon(&["run", name, "--seconds", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains(" 45000 particles alive"),
        "{}",
        stdout(&o)
    );
    fails_with(
        &tendon(&["run", name, "--seconds", "1000", "--tick", "1/10"]),
        &format!(
            "emitter `Particles_instance`: the emitter would have {} particles alive within 1000 s, over the limit of 10000000 (raise ParticleLimits::max_alive, or --max-particles in the program)",
            15_000_150 + saved
        ),
    );
    // A step of a microsecond: a million steps in one second, refused at once.
    let tiny = with("step_size", 1e-6.into(), None);
    let name = tiny.to_str().unwrap();
    fails_with(
        &tendon(&["run", name, "--seconds", "1"]),
        &format!(
            "{name}: 1 s is 1000000 emitter steps (emitter `Particles_instance` steps every 0.000001 s), over the limit of 500000 (raise it with --max-substeps)"
        ),
    );
    fails_with(
        &tendon(&[
            "simulate",
            name,
            "--seconds",
            "0.01",
            "--max-substeps",
            "1000",
        ]),
        &format!(
            "{name}: 0.01 s is 10000 emitter steps (emitter `Particles_instance` steps every 0.000001 s), over the limit of 1000 (raise it with --max-substeps)"
        ),
    );
    // Refused before a step ran: `fails_with` found nothing on stdout.
    let o = tendon(&["run", name, "--seconds", "0.001"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for file in [fast, long, tiny] {
        std::fs::remove_file(&file).ok();
    }
}

#[test]
fn a_gltf_named_without_a_folder_finds_its_buffer_beside_it() {
    // `tendon info scene.gltf` from the scene's own folder: the file's folder is the
    // empty path, and its buffer is read from the current directory.
    let dir = std::env::temp_dir().join(format!("tendon-beside-{}", std::process::id()));
    triangle::triangle_beside(
        &dir,
        "beside.gltf",
        serde_json::json!([{"mesh": 0}]),
        serde_json::json!({"primitives": [{"attributes": {"POSITION": 0}}]}),
    );
    let o = Command::new(env!("CARGO_BIN_EXE_tendon"))
        .current_dir(&dir)
        .args(["info", "beside.gltf"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("1 meshes") && stdout(&o).contains("3 vertices"),
        "{}",
        stdout(&o)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn instanced_meshes_count_against_the_vertex_limit() {
    // One triangle drawn by eleven nodes: 33 vertices once each node has its copy.
    let dir = std::env::temp_dir().join(format!("tendon-instances-{}", std::process::id()));
    let nodes: Vec<serde_json::Value> = (0..11)
        .map(|i| serde_json::json!({"mesh": 0, "translation": [i, 0, 0]}))
        .collect();
    let file = triangle::triangle_beside(
        &dir,
        "instances.gltf",
        nodes.into(),
        serde_json::json!({"primitives": [{"attributes": {"POSITION": 0}}]}),
    );
    let name = file.to_str().unwrap();
    fails_with(
        &tendon(&["sample", name, "--time", "0", "--max-vertices", "30"]),
        &format!(
            "{name}: 33 mesh vertices after instancing (each node drawing a mesh gets its own skinned copy), over the limit of 30 (raise LoadLimits::max_vertices, or --max-vertices in the program)"
        ),
    );
    let o = tendon(&["sample", name, "--time", "0", "--max-vertices", "33"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("11 meshes (33 vertices)"),
        "{}",
        stdout(&o)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// True (with a printed reason) when `ffmpeg` and `ffprobe` are not on PATH, which is a
/// failure instead where `CI=true` (CI installs them).
fn no_ffmpeg() -> bool {
    let runs = |p: &str| {
        Command::new(p)
            .arg("-version")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if runs("ffmpeg") && runs("ffprobe") {
        return false;
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "ffmpeg and ffprobe are needed for the video test (CI installs them)"
    );
    println!("skipped: no ffmpeg/ffprobe on PATH (apt-get install ffmpeg)");
    true
}

/// Peak signal-to-noise ratio of `b` against `a` over RGB, in dB, on the pixels `keep`
/// accepts.
fn psnr(
    a: &tendon::render::image::RgbaImage,
    b: &tendon::render::image::RgbaImage,
    keep: impl Fn(u32, u32) -> bool,
) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut sum, mut n) = (0f64, 0f64);
    for ((x, y, p), q) in a.enumerate_pixels().zip(b.pixels()) {
        if !keep(x, y) {
            continue;
        }
        for c in 0..3 {
            let d = f64::from(p[c]) - f64::from(q[c]);
            sum += d * d;
            n += 1.0;
        }
    }
    10.0 * (255.0f64 * 255.0 / (sum / n.max(1.0)).max(1e-12)).log10()
}

#[test]
fn render_video_writes_mp4_and_webm_that_decode_to_the_frames() {
    if no_ffmpeg() {
        return;
    }
    let base = std::env::temp_dir().join(format!("tendon-cli-realvideo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    for (name, codec) in [("out.mp4", "h264"), ("out.webm", "vp9")] {
        let (frames, video) = (base.join(format!("frames-{name}")), base.join(name));
        let o = Command::new(env!("CARGO_BIN_EXE_tendon"))
            .env_remove("TENDON_FFMPEG")
            .args(["render", "default", "--seconds", "1", "--fps", "12"])
            .args(["--size", "320x192", "--out"])
            .arg(&frames)
            .arg("--video")
            .arg(&video)
            .output()
            .unwrap();
        if no_adapter(&o) {
            return;
        }
        assert!(o.status.success(), "{}", stderr(&o));
        // What a player sees: the codec, the size, the rate and every frame.
        let probe = Command::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args([
                "-show_entries",
                "stream=codec_name,width,height,pix_fmt,r_frame_rate,nb_read_frames",
            ])
            .args(["-of", "default=nw=1"])
            .arg(&video)
            .output()
            .unwrap();
        let said = stdout(&probe);
        for line in [
            format!("codec_name={codec}"),
            "width=320".into(),
            "height=192".into(),
            "pix_fmt=yuv420p".into(),
            "r_frame_rate=12/1".into(),
            "nb_read_frames=13".into(),
        ] {
            assert!(
                said.lines().any(|l| l == line),
                "{name}: no {line} in\n{said}"
            );
        }
        // The video's frame 6 is the PNG frame 6, up to the codec's loss.
        let decoded = base.join(format!("{name}-6.png"));
        let o = Command::new("ffmpeg")
            .args(["-v", "error", "-y", "-i"])
            .arg(&video)
            .args(["-vf", "select=eq(n\\,6)", "-frames:v", "1"])
            .arg(&decoded)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let open = |p: &std::path::Path| tendon::render::image::open(p).unwrap().to_rgba8();
        let (png, first) = (
            open(&frames.join("frame_00006.png")),
            open(&frames.join("frame_00000.png")),
        );
        let got = open(&decoded);
        let same = psnr(&png, &got, |_, _| true);
        assert!(same > 30.0, "{name}: frame 6 decodes at {same:.1} dB");
        // Where the scene moved between frames 0 and 6 (the human, the water), the
        // decoded frame is frame 6, not a repeat of an earlier one.
        let moved = |x, y| {
            let (p, q) = (png.get_pixel(x, y), first.get_pixel(x, y));
            (0..3).any(|c| p[c].abs_diff(q[c]) > 40)
        };
        let moved_px = (0..320 * 192).filter(|i| moved(i % 320, i / 320)).count();
        let (now, before) = (psnr(&png, &got, moved), psnr(&first, &got, moved));
        println!(
            "{name}: frame 6 at {same:.1} dB; on the {moved_px} pixels that moved since frame 0, {now:.1} dB against frame 6 and {before:.1} dB against frame 0"
        );
        assert!(moved_px > 20, "{name}: only {moved_px} pixels moved");
        assert!(
            now > before + 6.0,
            "{name}: {now:.1} dB against frame 6, {before:.1} dB against frame 0"
        );
    }
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn render_video_pipes_every_frame_to_the_encoder_or_says_there_is_none() {
    let base = std::env::temp_dir().join(format!("tendon-cli-video-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    let (frames, video) = (base.join("frames"), base.join("out.mp4"));
    let args = |video: &std::path::Path| {
        [
            "render",
            "waterfall",
            "--seconds",
            "0.5",
            "--fps",
            "4",
            "--size",
            "64x48",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([
            frames.display().to_string(),
            "--video".into(),
            video.display().to_string(),
        ])
        .collect::<Vec<_>>()
    };
    let run = |encoder: &std::path::Path, video: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_tendon"))
            .env("TENDON_FFMPEG", encoder)
            .args(args(video))
            .output()
            .unwrap()
    };
    // No encoder: one line naming what to install, before any frame is drawn.
    let missing = base.join("no-such-ffmpeg");
    let o = run(&missing, &video);
    fails_with(
        &o,
        &format!(
            "--video {}: no video encoder found (looked for `{}`); install ffmpeg (Debian: `apt-get install ffmpeg`) or point TENDON_FFMPEG at one; the PNG frames and --gif need nothing",
            video.display(),
            missing.display()
        ),
    );
    assert!(!frames.exists(), "nothing rendered");
    fails_with(
        &run(&missing, &base.join("out.avi")),
        &format!(
            "--video {}: the file must end in .mp4 (H.264) or .webm (VP9)",
            base.join("out.avi").display()
        ),
    );
    // A stand-in encoder that answers -version, keeps its arguments and counts the
    // bytes it is sent: every frame arrives, whole, as raw RGBA.
    let fake = base.join("ffmpeg");
    let log = base.join("args.txt");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\nif [ \"$1\" = -version ]; then echo fake; exit 0; fi\necho \"$@\" > {log}\nwc -c | tr -d ' ' > {log}.bytes\n",
            log = log.display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = run(&fake, &video);
    if no_adapter(&o) {
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let said = std::fs::read_to_string(&log).unwrap();
    assert!(
        said.contains("-f rawvideo -pix_fmt rgba -s 64x48 -framerate 4 -i -")
            && said.contains("-c:v libx264")
            && said.contains("-pix_fmt yuv420p"),
        "{said}"
    );
    // It writes a temporary file beside the video (the extension kept, as ffmpeg goes
    // by it), which lands under the video's name once the encoder is done.
    let written = std::path::PathBuf::from(said.trim_end().rsplit(' ').next().unwrap());
    assert_eq!(written.parent(), video.parent(), "{said}");
    let name = written.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.starts_with(".out.partial-") && name.ends_with(".mp4"),
        "{name}"
    );
    assert!(!written.exists() && video.exists());
    let bytes: usize = std::fs::read_to_string(format!("{}.bytes", log.display()))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert_eq!(bytes, 3 * 64 * 48 * 4, "three frames of 64x48 RGBA");
    // An encoder that fails: its last line is the error.
    std::fs::write(
        &fake,
        "#!/bin/sh\nif [ \"$1\" = -version ]; then exit 0; fi\ncat > /dev/null\necho 'Unknown encoder libx264' >&2\nexit 1\n",
    )
    .unwrap();
    let o = run(&fake, &video);
    fails_with(
        &o,
        &format!(
            "--video {}: {} failed: Unknown encoder libx264",
            video.display(),
            fake.display()
        ),
    );
}

#[test]
fn render_looks_standard_by_default_and_flat_on_request() {
    let dir = std::env::temp_dir().join(format!("tendon-cli-look-{}", std::process::id()));
    let frame = |look: &str| {
        let out = dir.join(look);
        let o = tendon(&[
            "render",
            "human",
            "--seconds",
            "0",
            "--size",
            "96x72",
            "--look",
            look,
            "--out",
            out.to_str().unwrap(),
        ]);
        (o, out.join("frame_00000.png"))
    };
    let (o, standard) = frame("standard");
    if no_adapter(&o) {
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let (o, flat) = frame("flat");
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (
        tendon::render::image::open(standard).unwrap().to_rgba8(),
        tendon::render::image::open(flat).unwrap().to_rgba8(),
    );
    let differing = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(
        differing > 500,
        "the two looks differ in {differing} pixels"
    );
    let o = tendon(&[
        "render",
        "human",
        "--seconds",
        "0",
        "--look",
        "shiny",
        "--out",
        "/tmp/x",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("shiny"),
        "{}",
        stderr(&o)
    );
}

/// A biped standing over two floor levels (left half 0.1 up, right half 0.1 down),
/// written as glTF with its ground as a rigid mesh: the legs' joints and the file.
fn write_biped_over_a_step(dir: &std::path::Path) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let ground: [[f32; 3]; 8] = [
        [-1.0, 0.1, -1.0],
        [0.0, 0.1, -1.0],
        [0.0, 0.1, 1.0],
        [-1.0, 0.1, 1.0],
        [0.0, -0.1, -1.0],
        [1.0, -0.1, -1.0],
        [1.0, -0.1, 1.0],
        [0.0, -0.1, 1.0],
    ];
    let indices: [u16; 12] = [0, 3, 2, 0, 2, 1, 4, 7, 6, 4, 6, 5];
    let mut bytes: Vec<u8> = ground
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    bytes.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(dir.join("biped.bin"), &bytes).unwrap();
    let leg = |name: &str, x: f32, first: usize| {
        [
            serde_json::json!({"name": format!("Hip{name}"), "translation": [x, 0, 0], "children": [first + 1]}),
            serde_json::json!({"name": format!("Knee{name}"), "translation": [0, -0.5, 0.02], "children": [first + 2]}),
            serde_json::json!({"name": format!("Ankle{name}"), "translation": [0, -0.45, -0.02]}),
        ]
    };
    let mut nodes = vec![
        serde_json::json!({"name": "Pelvis", "translation": [0, 1, 0], "children": [1, 4, 7]}),
    ];
    nodes.extend(leg("L", -0.2, 1));
    nodes.extend(leg("R", 0.2, 4));
    nodes.extend([
        serde_json::json!({"name": "Spine", "translation": [0, 0.3, 0], "children": [8]}),
        serde_json::json!({"name": "Neck", "translation": [0, 0.2, 0], "children": [9]}),
        serde_json::json!({"name": "Head", "translation": [0, 0.1, 0]}),
        serde_json::json!({"name": "Ground", "mesh": 0}),
    ]);
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0, 10]}],
        "nodes": nodes,
        "skins": [{"joints": [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": bytes.len(), "uri": "biped.bin"}],
        "bufferViews": [
            {"buffer": 0, "byteLength": 96},
            {"buffer": 0, "byteOffset": 96, "byteLength": 24}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3", "min": [-1, -0.1, -1], "max": [1, 0.1, 1]},
            {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}
        ]
    });
    let path = dir.join("biped.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    path
}

/// Each named joint's world transform in `tendon sample --json`'s output.
fn sampled_joints(o: &Output, names: &[&str]) -> Vec<tendon_core::glam::Mat4> {
    assert!(o.status.success(), "{}", stderr(o));
    let value: serde_json::Value = serde_json::from_str(&stdout(o)).expect("valid JSON");
    let joints = value["skeletons"][0]["joints"].as_array().unwrap();
    names
        .iter()
        .map(|name| {
            let j = joints
                .iter()
                .find(|j| j["name"] == *name)
                .unwrap_or_else(|| panic!("no joint {name}"));
            let m: Vec<f32> = j["world"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() as f32)
                .collect();
            tendon_core::glam::Mat4::from_cols_slice(&m)
        })
        .collect()
}

/// `--feet` puts each ankle its rest height over the ground under it (one foot up a
/// step, one down: the pelvis lowered so the low foot reaches, the high knee bent) and
/// `--look-at` turns the head's gaze (+z) through the point; without them the rest pose.
#[test]
fn feet_and_look_at_flags_place_a_files_characters() {
    use tendon_core::glam::Vec3;
    let dir = std::env::temp_dir().join(format!("tendon-biped-{}", std::process::id()));
    let path = write_biped_over_a_step(&dir);
    let file = path.to_str().unwrap();
    let names = ["AnkleL", "AnkleR", "Pelvis", "Head", "HipL", "KneeL"];
    let plain = sampled_joints(
        &tendon(&["sample", file, "--time", "0.5", "--json"]),
        &names,
    );
    for a in &plain[..2] {
        assert!((a.w_axis.y - 0.05).abs() < 1e-5, "rest ankle {}", a.w_axis);
    }
    let target = Vec3::new(3.0, 1.2, 1.0);
    let placed = sampled_joints(
        &tendon(&[
            "sample",
            file,
            "--time",
            "0.5",
            "--json",
            "--feet",
            "AnkleL,AnkleR",
            "--look-at",
            "3,1.2,1",
        ]),
        &names,
    );
    let [left, right, pelvis, head, hip, knee] = placed[..] else {
        unreachable!()
    };
    // Each ankle over where it stood, its rest height (0.05) over its floor.
    assert!(
        (left.w_axis.y - 0.15).abs() < 1e-4,
        "left ankle {}",
        left.w_axis
    );
    assert!(
        (right.w_axis.y + 0.05).abs() < 1e-4,
        "right ankle {}",
        right.w_axis
    );
    for (p, q) in [(left, plain[0]), (right, plain[1])] {
        assert!((p.w_axis.x - q.w_axis.x).abs() < 1e-4 && (p.w_axis.z - q.w_axis.z).abs() < 1e-4);
    }
    // The right leg (0.9508 long) reaches 1.05 below its hip only with the pelvis down.
    let reach = Vec3::new(0.0, -0.5, 0.02).length() + Vec3::new(0.0, -0.45, -0.02).length();
    let drop = plain[2].w_axis.y - pelvis.w_axis.y;
    assert!(
        (drop - (1.05 - reach)).abs() < 1e-3,
        "pelvis dropped {drop}"
    );
    // Bone lengths hold; the high knee bends forward (+z), as the file bends it.
    let len = |a: Vec3, b: Vec3| a.distance(b);
    assert!((len(hip.w_axis.truncate(), knee.w_axis.truncate()) - 0.5004).abs() < 1e-4);
    assert!(knee.w_axis.z > 0.05, "knee {}", knee.w_axis);
    // The gaze passes through the target.
    let eyes = head.w_axis.truncate();
    let gaze = head.z_axis.truncate().normalize();
    let to = (target - eyes).normalize();
    assert!(gaze.dot(to) > 1.0 - 1e-4, "gaze {gaze}, target along {to}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--transition inertial` switches a file's characters at `--fade-at` without a jump and
/// is the next clip exactly once `--fade-time` is over; it needs `--fade-to`.
#[test]
fn an_inertial_transition_flag_switches_without_a_jump() {
    let fox = "../../assets/Fox.glb";
    let joints = |extra: &[&str], time: &str| -> Vec<f64> {
        let mut args = vec!["sample", fox, "--time", time, "--json"];
        args.extend_from_slice(extra);
        let o = tendon(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        v["skeletons"][0]["joints"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|j| {
                let w = j["world"].as_array().unwrap();
                [12, 13, 14].map(|k| w[k].as_f64().unwrap())
            })
            .collect()
    };
    let far = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let inertial = [
        "--clip",
        "Walk",
        "--fade-to",
        "Run",
        "--fade-at",
        "1",
        "--fade-time",
        "0.4",
        "--transition",
        "inertial",
    ];
    let walk_step = far(
        &joints(&["--clip", "Walk"], "0.999"),
        &joints(&["--clip", "Walk"], "1"),
    );
    let across = far(&joints(&inertial, "0.999"), &joints(&inertial, "1.001"));
    assert!(
        across <= 3.0 * walk_step,
        "{across} across the switch, Walk steps {walk_step}"
    );
    let hard = far(
        &joints(&["--clip", "Walk"], "1"),
        &joints(&["--clip", "Run"], "1"),
    );
    assert!(
        hard > 20.0 * walk_step,
        "Walk and Run differ by {hard} at 1 s"
    );
    let after = far(
        &joints(&inertial, "1.5"),
        &joints(&["--clip", "Run"], "1.5"),
    );
    assert!(after < 1e-4, "{after} from Run after the transition");
    fails_with(
        &tendon(&["sample", fox, "--time", "1", "--transition", "inertial"]),
        "the following required arguments were not provided --fade-to <FADE_TO> (see --help)",
    );
}

/// `--param` and `--trigger` drive the state machine beside a file (`Fox.states.json`
/// beside `Fox.glb`); `tendon run` prints each switch, `tendon info` lists the machine,
/// and a parameter the machine lacks is refused naming the ones it has.
#[test]
fn state_machine_flags_drive_the_machine_beside_a_file() {
    let fox = "../../assets/Fox.glb";
    let o = tendon(&[
        "run",
        fox,
        "--seconds",
        "6",
        "--param",
        "speed=0@0,3@2,0@4",
        "--trigger",
        "survey@2.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let switches: Vec<&str> = out.lines().filter(|l| l.contains(" -> ")).collect();
    assert_eq!(switches.len(), 3, "{out}");
    assert!(switches[0].contains("idle -> move"), "{out}");
    // The trigger at 2.5 s, on the first tick at or past it.
    assert!(
        switches[1].trim_start().starts_with("2.5000 s") && switches[1].contains("move -> look"),
        "{out}"
    );
    assert!(switches[2].contains("look -> idle"), "{out}");
    // The same run on one thread prints the same switches.
    let one = tendon(&[
        "run",
        fox,
        "--seconds",
        "6",
        "--threads",
        "1",
        "--param",
        "speed=0@0,3@2,0@4",
        "--trigger",
        "survey@2.5",
    ]);
    let one_out = stdout(&one);
    let one_switches: Vec<&str> = one_out.lines().filter(|l| l.contains(" -> ")).collect();
    assert_eq!(one_switches, switches);

    let info = tendon(&["info", fox]);
    assert!(info.status.success(), "{}", stderr(&info));
    let text = stdout(&info);
    assert!(
        text.contains("state machine") && text.contains("starts in `idle`"),
        "{text}"
    );
    assert!(
        text.contains("state `move`: 1D blend on `speed`: `Walk` at 1, `Run` at 3"),
        "{text}"
    );
    assert!(text.contains("parameter `survey`: trigger"), "{text}");

    let bad = tendon(&["run", fox, "--seconds", "1", "--param", "sped=1"]);
    assert!(!bad.status.success());
    assert!(
        stderr(&bad).contains("parameter 'sped': not declared (the machine's parameters: speed (number), survey (trigger))"),
        "{}",
        stderr(&bad)
    );
    let backwards = tendon(&["run", fox, "--param", "speed=1@2,0@1"]);
    assert!(!backwards.status.success());
    assert!(
        stderr(&backwards).contains("--param"),
        "{}",
        stderr(&backwards)
    );
    let with_clip = tendon(&["run", fox, "--states", "--clip", "Run"]);
    assert!(!with_clip.status.success());
    // Without any state machine flag the file plays its clip as before.
    let plain = tendon(&["run", fox, "--seconds", "1"]);
    assert!(
        plain.status.success() && !stdout(&plain).contains(" -> "),
        "{}",
        stdout(&plain)
    );
    // The built-in human has one built in (assets/human-scene.states.json): idle and walk by
    // speed, a halt trigger.
    let human = tendon(&[
        "run",
        "human",
        "--seconds",
        "3",
        "--param",
        "speed=0@0,1@1",
        "--trigger",
        "halt@2",
    ]);
    assert!(human.status.success(), "{}", stderr(&human));
    let out = stdout(&human);
    let switches: Vec<&str> = out.lines().filter(|l| l.contains(" -> ")).collect();
    assert_eq!(switches.len(), 3, "{out}");
    assert!(
        switches[0].contains("human: idle -> walk (transition 0)"),
        "{out}"
    );
    assert!(
        switches[1].trim_start().starts_with("2.0000 s")
            && switches[1].contains("walk -> idle (transition 2)"),
        "{out}"
    );
    assert!(switches[2].contains("idle -> walk"), "{out}");
    let info = stdout(&tendon(&["info", "human"]));
    assert!(
        info.contains("human's built-in state machine: 2 states, 2 parameters, 3 transitions"),
        "{info}"
    );
}

/// `tendon retarget` writes the target file with the clip added and everything else it
/// had kept; the added clip poses the target as the retargeter does in process; `info
/// --map` prints the same map; bad clips and map files are named.
#[test]
fn retarget_adds_the_clip_to_a_copy_of_the_target_and_keeps_the_rest() {
    use tendon_core::animation::{SamplingCache, SamplingJob};
    use tendon_core::retarget::{BoneMap, RetargetOptions, Retargeter};
    let Some(dir) = gltf_samples() else { return };
    let (src, dst) = (dir.join("RiggedFigure.glb"), dir.join("CesiumMan.glb"));
    let out = std::env::temp_dir().join("tendon-cli-retarget.glb");
    let _ = std::fs::remove_file(&out);
    let o = tendon(&[
        "retarget",
        src.to_str().unwrap(),
        "--onto",
        dst.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("21 of 21 target joints mapped"),
        "{}",
        stdout(&o)
    );
    let before = tendon_io::gltf::load(&dst).unwrap();
    let after = tendon_io::gltf::load(&out).unwrap();
    // Everything the target had, as it had it (its textured material and image too).
    assert_eq!(after.nodes, before.nodes);
    assert_eq!(after.meshes, before.meshes);
    assert_eq!(after.skins, before.skins);
    assert_eq!(after.materials, before.materials);
    assert_eq!(after.images, before.images);
    assert!(after.images.iter().flatten().count() > 0);
    assert_eq!(after.clips[..before.clips.len()], before.clips[..]);
    assert_eq!(after.clips.len(), before.clips.len() + 1);
    let added = after.clips.len() - 1;
    assert_eq!(after.clips[added].name, "animation0 (RiggedFigure)");
    // The added clip against the retargeter run here.
    let (s_asset, t_asset) = (tendon_io::gltf::load(&src).unwrap(), before);
    let (s, t) = (s_asset.skin_rig(0).unwrap(), t_asset.skin_rig(0).unwrap());
    let map = BoneMap::new(&s.rig, &t.rig, &[]).unwrap();
    let r = Retargeter::new(&s.rig, &t.rig, map, RetargetOptions::default()).unwrap();
    let source_clip = s_asset.rig_clip(&s, 0).unwrap();
    let written = after.rig_clip(&after.skin_rig(0).unwrap(), added).unwrap();
    let sample =
        |clip: &tendon_core::animation::Clip, rest: &[tendon_core::skeleton::Transform], t: f32| {
            let mut out = rest.to_vec();
            SamplingJob {
                clip,
                time: t,
                cache: &mut SamplingCache::default(),
                rest,
                out: &mut out,
            }
            .run()
            .unwrap();
            out
        };
    let keys = written.tracks()[0].curve.key_times().to_vec();
    assert!(keys.len() >= 2, "{keys:?}");
    for &k in &keys {
        let mut want = t.rig.rest.clone();
        r.run(&sample(&source_clip, &s.rig.rest, k), &mut want)
            .unwrap();
        let got = sample(&written, &t.rig.rest, k);
        for (j, (a, b)) in want.iter().zip(&got).enumerate() {
            assert!(
                a.rotation.dot(b.rotation).abs() > 1.0 - 1e-6,
                "{} at {k}",
                t.rig.names[j]
            );
            assert!(
                a.translation.distance(b.translation) < 1e-5,
                "{} at {k}",
                t.rig.names[j]
            );
        }
    }
    // The map it used, printed.
    let o = tendon(&[
        "info",
        "--map",
        src.to_str().unwrap(),
        dst.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("21 of 21 target joints mapped"), "{text}");
    assert!(
        text.contains("  leg_joint_L_1 <- leg_joint_L_1 (name)"),
        "{text}"
    );
    assert!(text.contains("unmapped target joints: none"), "{text}");
    // Bad input, named.
    let o = tendon(&[
        "retarget",
        src.to_str().unwrap(),
        "--clip",
        "Dance",
        "--onto",
        dst.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    fails_with(
        &o,
        &format!("{}: no clip 'Dance' (its clips: animation0)", src.display()),
    );
    let map = std::env::temp_dir().join("tendon-cli-retarget.map.json");
    std::fs::write(&map, r#"{ "joints": { "thigh_l": "leg_joint_L_1" } }"#).unwrap();
    let o = tendon(&[
        "retarget",
        src.to_str().unwrap(),
        "--onto",
        dst.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    fails_with(
        &o,
        "the map names target joint 'thigh_l', which the target rig does not have",
    );
}

/// `--clip-from FILE:CLIP` plays another file's clip on a file's characters: the same
/// pose at any time as the file `tendon retarget` writes, played by its own clip.
#[test]
fn clip_from_plays_another_files_clip_as_retarget_writes_it() {
    let Some(dir) = gltf_samples() else { return };
    let (src, dst) = (dir.join("CesiumMan.glb"), dir.join("RiggedFigure.glb"));
    let out = std::env::temp_dir().join("tendon-cli-clip-from.glb");
    let o = tendon(&[
        "retarget",
        src.to_str().unwrap(),
        "--onto",
        dst.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let from = format!("{}:animation0", src.display());
    for time in ["0", "0.7", "1.3"] {
        let live = tendon(&[
            "sample",
            dst.to_str().unwrap(),
            "--clip-from",
            &from,
            "--time",
            time,
            "--json",
        ]);
        assert!(live.status.success(), "{}", stderr(&live));
        let written = tendon(&[
            "sample",
            out.to_str().unwrap(),
            "--clip",
            "animation0 (CesiumMan)",
            "--time",
            time,
            "--json",
        ]);
        assert!(written.status.success(), "{}", stderr(&written));
        let (a, b): (Snapshot, Snapshot) = (
            serde_json::from_str(&stdout(&live)).unwrap(),
            serde_json::from_str(&stdout(&written)).unwrap(),
        );
        assert_eq!(a.skeletons.len(), 1);
        // The file stores the baked keys as f32 and its reader normalises rotations
        // again: the same pose to rounding.
        let (ja, jb) = (&a.skeletons[0].joints, &b.skeletons[0].joints);
        assert_eq!(ja.len(), jb.len());
        for (x, y) in ja.iter().zip(jb) {
            assert_eq!(x.name, y.name);
            for (p, q) in x.world.iter().zip(&y.world) {
                assert!((p - q).abs() < 1e-6, "{} at {time}: {p} vs {q}", x.name);
            }
        }
    }
    // On the built-in human (a Scotty3D skeleton): its shins swing as CesiumMan's do
    // (within 15 degrees, the legs fixed up by IK and the body by its reach), not as in
    // its own walk (more than 30 degrees off at each time).
    let joint_positions =
        |args: &[&str]| -> std::collections::HashMap<String, tendon_core::glam::Vec3> {
            let o = tendon(args);
            assert!(o.status.success(), "{}", stderr(&o));
            let snap: Snapshot = serde_json::from_str(&stdout(&o)).unwrap();
            snap.skeletons[0]
                .joints
                .iter()
                .map(|j| {
                    let p = tendon_core::glam::Vec3::new(j.world[12], j.world[13], j.world[14]);
                    (j.name.clone(), p)
                })
                .collect()
        };
    let bone = |p: &std::collections::HashMap<String, tendon_core::glam::Vec3>,
                a: &str,
                b: &str| { (p[b] - p[a]).normalize() };
    let cesium = src.to_str().unwrap();
    for time in ["0.3", "0.9", "1.5"] {
        let theirs = joint_positions(&["sample", cesium, "--time", time, "--json"]);
        let want = bone(&theirs, "leg_joint_L_2", "leg_joint_L_3");
        let played = joint_positions(&[
            "sample",
            "human",
            "--clip-from",
            &from,
            "--time",
            time,
            "--json",
        ]);
        let own = joint_positions(&["sample", "human", "--time", time, "--json"]);
        let (a, b) = (
            bone(&played, "shin_l", "foot_l")
                .angle_between(want)
                .to_degrees(),
            bone(&own, "shin_l", "foot_l")
                .angle_between(want)
                .to_degrees(),
        );
        assert!(
            a < 15.0 && b > 30.0,
            "at {time}: {a} retargeted, {b} its own walk"
        );
    }
    fails_with(
        &tendon(&[
            "sample",
            "waterfall",
            "--clip-from",
            &from,
            "--time",
            "0",
            "--json",
        ]),
        "--clip-from plays on a scene's characters or skeletons, and waterfall has none",
    );
    let o = tendon(&[
        "sample",
        dst.to_str().unwrap(),
        "--clip-from",
        "CesiumMan.glb",
        "--time",
        "0",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("must be FILE:CLIP"), "{}", stderr(&o));
}

/// A bake killed half way leaves the file it would have replaced as it was, byte for
/// byte, and no partial file beside it; one left to finish replaces it whole.
#[test]
fn a_killed_bake_leaves_the_old_file_as_it_was() {
    let dir = std::env::temp_dir().join(format!("tendon-cli-killed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("scene.glb");
    let old = b"the scene the user had".to_vec();
    std::fs::write(&out, &old).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tendon"))
        .args(["bake", "human", "--seconds", "600", "--fps", "60", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the bake ended before it was killed"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), old);
    let names = || -> Vec<String> {
        std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(), ["scene.glb"]);
    let o = tendon(&[
        "bake",
        "human",
        "--seconds",
        "0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let new = std::fs::read(&out).unwrap();
    assert_eq!(&new[..4], b"glTF");
    assert_eq!(names(), ["scene.glb"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A command never writes over a file it reads unless asked with --force.
#[test]
fn writing_over_the_file_being_read_needs_force() {
    let dir = std::env::temp_dir().join(format!("tendon-cli-force-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let fox = dir.join("Fox.glb");
    std::fs::copy(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb"),
        &fox,
    )
    .unwrap();
    let before = std::fs::read(&fox).unwrap();
    let f = fox.to_str().unwrap();
    let refused = format!("{f} is the file being read: give --force to write over it");
    fails_with(
        &tendon(&["bake", f, "--seconds", "0.1", "--out", f]),
        &refused,
    );
    fails_with(&tendon(&["retarget", f, "--onto", f, "--out", f]), &refused);
    assert_eq!(std::fs::read(&fox).unwrap(), before);
    let o = tendon(&["bake", f, "--seconds", "0.1", "--out", f, "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(std::fs::read(&fox).unwrap(), before);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `tendon convert` loses nothing: every sample model written as one GLB and as one
/// self-contained .gltf loads back as the same asset (nodes, meshes, skins, clips,
/// materials, images, warnings), and scenes it cannot write say so.
#[test]
fn convert_writes_every_sample_as_glb_and_gltf_and_loads_back_the_same() {
    let Some(dir) = gltf_samples() else { return };
    let out = std::env::temp_dir().join(format!("tendon-cli-convert-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let mut converted = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext, "glb" | "gltf") {
            continue;
        }
        let original = tendon_io::gltf::load(&path).unwrap();
        for to in ["glb", "gltf"] {
            let target = out.join(format!("converted.{to}"));
            let o = tendon(&[
                "convert",
                path.to_str().unwrap(),
                "--out",
                target.to_str().unwrap(),
            ]);
            assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
            let back = tendon_io::gltf::load(&target).unwrap();
            assert!(
                back == original,
                "{} as .{to} loads back otherwise",
                path.display()
            );
            converted += 1;
        }
    }
    assert!(converted >= 20, "{converted}");
    fails_with(
        &tendon(&[
            "convert",
            dir.join("Fox.glb").to_str().unwrap(),
            "--out",
            out.join("fox.js3d").to_str().unwrap(),
        ]),
        &format!(
            "{}: convert writes .glb or .gltf (a .js3d writer does not exist yet)",
            out.join("fox.js3d").display()
        ),
    );
    std::fs::remove_dir_all(&out).unwrap();
}
