//! Animation state machines on the Fox: switches where the parameters, triggers, exit
//! times and events say, in the documented order (priority, then declaration); one-shot
//! triggers; re-entry; continuity across an inertialized switch; file errors that name
//! the place; the same bits on one and two threads.

use std::path::PathBuf;
use std::sync::Arc;

use tendon_core::animation::{AnimationPlayer, Clip, Crossing, Machine, ParamKeys, ParamScript};
use tendon_core::glam::Vec3;
use tendon_core::skeleton::{JointRig, Transform};
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::load::{self, CharacterTemplate, LoadOptions, StatesOptions};
use tendon_ecs::{CharacterPose, Headless, StateHistory, StateMachine};

const TICK: f64 = 1.0 / 60.0;

fn fox_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb")
}

fn fox() -> (Vec<Arc<Clip>>, JointRig) {
    let asset = tendon_io::gltf::load(&fox_path()).unwrap();
    let t = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).unwrap();
    (t.asset.clips.clone(), t.asset.rig.clone())
}

const NAMES: [&str; 3] = ["Survey", "Walk", "Run"];

/// The Fox's machine of this test: idle (Survey) to a walk/run blend space above a
/// speed of 0.16, back below it, a survey trigger from the blend, and out of the
/// one-shot survey at its end.
const MACHINE: &str = r#"{
  "parameters": [
    { "name": "speed", "type": "number" },
    { "name": "survey", "type": "trigger" }
  ],
  "states": [
    { "name": "idle", "clip": "Survey" },
    { "name": "move", "blend": "speed", "clips": [["Walk", 1.0], ["Run", 3.0]] },
    { "name": "look", "clip": "Survey", "loop": false }
  ],
  "transitions": [
    { "from": "idle", "to": "move", "when": "speed > 0.16", "kind": "inertial", "duration": 0.3 },
    { "from": "move", "to": "idle", "when": "speed <= 0.16", "kind": "inertial", "duration": 0.4 },
    { "from": "move", "to": "look", "when": "survey", "duration": 0.3 },
    { "from": "look", "to": "idle", "exit_time": 1.0, "duration": 0.3 }
  ]
}"#;

fn machine_file(text: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tendon-states-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn keys(name: &str, keys: &[(f32, f32)]) -> ParamKeys {
    ParamKeys {
        name: name.into(),
        keys: keys.to_vec(),
    }
}

/// A Fox into `app` running the machine in `file`, its parameters driven by `script`.
fn spawn_fox(app: &mut Headless, file: &std::path::Path, script: ParamScript) {
    let options = LoadOptions {
        states: StatesOptions {
            file: Some(file.to_path_buf()),
            beside: false,
            script,
        },
        ..Default::default()
    };
    load::spawn_with(app.world_mut(), fox_path().to_str().unwrap(), &options).unwrap();
}

/// The Fox loaded with `MACHINE` driven by `script`, run tick by tick to `seconds`;
/// the clock's elapsed time after each tick.
fn run_fox(script: ParamScript, seconds: f64, threads: usize) -> (Headless, Vec<f64>) {
    let mut app = Headless::with_threads(threads).unwrap();
    spawn_fox(&mut app, &machine_file(MACHINE, "fox.states.json"), script);
    app.world_mut().init_resource::<StateHistory>();
    let mut times = Vec::new();
    while app.clock().elapsed < seconds - 1e-9 {
        app.tick(TICK);
        times.push(app.clock().elapsed);
    }
    (app, times)
}

fn history(app: &Headless) -> Vec<(f64, String, String)> {
    app.world()
        .resource::<StateHistory>()
        .0
        .iter()
        .map(|c| (c.time, c.from.clone(), c.to.clone()))
        .collect()
}

#[test]
fn the_fox_switches_where_its_parameters_triggers_and_exit_time_say() {
    let script = ParamScript {
        values: vec![keys("speed", &[(0.0, 0.0), (2.0, 3.0)])],
        triggers: vec![("survey".into(), 2.5)],
    };
    let (app, times) = run_fox(script, 7.0, 2);
    let h = history(&app);
    assert_eq!(h.len(), 4, "{h:?}");
    // speed = 1.5 t passes 0.16 after t = 0.1067: the first tick past it.
    let first = *times.iter().find(|&&t| 1.5 * t > 0.16).unwrap();
    assert_eq!(
        (h[0].0, h[0].1.as_str(), h[0].2.as_str()),
        (first, "idle", "move")
    );
    // The trigger at 2.5 s: the first tick at or past it.
    let pressed = *times.iter().find(|&&t| t >= 2.5).unwrap();
    assert_eq!(
        (h[1].0, h[1].1.as_str(), h[1].2.as_str()),
        (pressed, "move", "look")
    );
    // Out of the one-shot survey once it has played its whole length (3.417 s).
    let (clips, _) = fox();
    let d = f64::from(clips[0].duration());
    assert_eq!((h[2].1.as_str(), h[2].2.as_str()), ("look", "idle"));
    let after = h[2].0 - h[1].0;
    assert!(
        after >= d - 1e-4 && after < d + TICK + 1e-4,
        "{after} for a clip of {d}"
    );
    // Speed is still 3: idle goes straight back to the blend, on the next evaluation
    // (one switch a tick).
    let next = times[times.iter().position(|&t| t == h[2].0).unwrap() + 1];
    assert_eq!(
        (h[3].0, h[3].1.as_str(), h[3].2.as_str()),
        (next, "idle", "move")
    );
}

#[test]
fn a_trigger_no_state_can_use_is_not_kept_for_later() {
    // Survey pressed while idle (no transition from idle takes it), speed up after.
    let script = ParamScript {
        values: vec![keys("speed", &[(0.0, 0.0), (1.0, 0.0), (1.1, 2.0)])],
        triggers: vec![("survey".into(), 0.5)],
    };
    let (app, _) = run_fox(script, 3.0, 2);
    let h = history(&app);
    let to: Vec<&str> = h.iter().map(|c| c.2.as_str()).collect();
    assert_eq!(to, ["move"], "{h:?}");
    let state = app
        .world()
        .iter_entities()
        .find_map(|e| e.get::<StateMachine>().map(|m| m.state().to_owned()));
    assert_eq!(state.as_deref(), Some("move"));
}

/// Joint positions of the one character's model pose.
fn joints(app: &mut Headless) -> Vec<Vec3> {
    let w = app.world_mut();
    let mut q = w.query::<&CharacterPose>();
    let pose = q.iter(w).next().unwrap();
    pose.model
        .iter()
        .map(|m| Vec3::from(m.translation))
        .collect()
}

#[test]
fn an_inertialized_switch_does_not_jump() {
    // Speed jumps from 0 to 3 at 1 s: idle (Survey) to the run, inertialized over 0.3 s.
    let mut app = Headless::new();
    let script = ParamScript {
        values: vec![keys("speed", &[(0.0, 0.0), (1.0, 0.0), (1.0, 3.0)])],
        triggers: Vec::new(),
    };
    spawn_fox(
        &mut app,
        &machine_file(MACHINE, "fox-jump.states.json"),
        script,
    );
    app.world_mut().init_resource::<StateHistory>();
    let (mut poses, mut times) = (Vec::new(), Vec::new());
    for _ in 0..120 {
        app.tick(TICK);
        poses.push(joints(&mut app));
        times.push(app.clock().elapsed);
    }
    let h = history(&app);
    assert_eq!(h.len(), 1, "{h:?}");
    // The tick the switch was made in, and shown in.
    let at = times.iter().position(|&t| t == h[0].0).unwrap();
    assert!((59..=61).contains(&at), "{at}");
    let step = |i: usize| {
        poses[i]
            .iter()
            .zip(&poses[i - 1])
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max)
    };
    // The switch's tick moves no joint more than the largest step of the ticks around
    // it (a pop to the run's pose would move the Fox's paws by tens of units at once).
    let around = (at - 10..at)
        .chain(at + 1..at + 11)
        .map(step)
        .fold(0.0f32, f32::max);
    assert!(
        step(at) <= 1.5 * around,
        "switch step {} against {} around it",
        step(at),
        around
    );
}

/// A core machine from `text` on the Fox's clips, its player, and the rest pose.
fn core(text: &str) -> (Machine, AnimationPlayer, Vec<Arc<Clip>>, Vec<Transform>) {
    let def = tendon_io::states::parse(text, &NAMES).unwrap();
    let (clips, rig) = fox();
    (
        Machine::new(Arc::new(def)),
        AnimationPlayer::playing(0),
        clips,
        rig.rest.clone(),
    )
}

fn step(
    m: &mut Machine,
    p: &mut AnimationPlayer,
    clips: &[Arc<Clip>],
    rest: &[Transform],
    crossed: &[Crossing],
) -> Option<usize> {
    let dt = TICK as f32;
    p.advance(dt, clips, &[]);
    m.update(p, dt, crossed, clips, rest).unwrap().map(|f| f.to)
}

#[test]
fn priority_then_declaration_order_chooses_among_transitions_that_hold() {
    let text = |p_walk: i32, p_run: i32| {
        format!(
            r#"{{ "parameters": [{{ "name": "go", "type": "bool" }}],
              "states": [{{ "name": "idle", "clip": "Survey" }}, {{ "name": "walk", "clip": "Walk" }}, {{ "name": "run", "clip": "Run" }}],
              "transitions": [
                {{ "from": "idle", "to": "walk", "when": "go", "priority": {p_walk} }},
                {{ "from": "idle", "to": "run", "when": "go", "priority": {p_run} }},
                {{ "from": "*", "to": "idle", "when": "!go" }}
              ] }}"#
        )
    };
    for (pw, pr, wanted) in [(0, 0, 1), (0, 5, 2), (3, 1, 1), (-1, 0, 2)] {
        let (mut m, mut p, clips, rest) = core(&text(pw, pr));
        m.set("go", 0.0).unwrap();
        assert_eq!(step(&mut m, &mut p, &clips, &rest, &[]), None);
        m.set("go", 1.0).unwrap();
        assert_eq!(
            step(&mut m, &mut p, &clips, &rest, &[]),
            Some(wanted),
            "priorities {pw}, {pr}"
        );
        assert_eq!(m.current(), wanted);
        // The player plays the entered state's clip (fading up).
        assert_eq!(p.weights().last().map(|(c, _)| c.clip), Some(wanted));
    }
}

#[test]
fn events_exit_times_and_reentry() {
    let text = r#"{ "parameters": [{ "name": "again", "type": "trigger" }],
      "states": [{ "name": "walk", "clip": "Walk" }, { "name": "run", "clip": "Run" }],
      "transitions": [
        { "from": "walk", "to": "run", "event": "step", "exit_time": 0.5, "kind": "inertial", "duration": 0.1 },
        { "from": "*", "to": "run", "when": "again", "reenter": true, "kind": "inertial", "duration": 0.1 },
        { "from": "run", "to": "walk", "exit_time": 3.0 }
      ] }"#;
    let (mut m, mut p, clips, rest) = core(text);
    let crossing = |name: &str| Crossing {
        clip: 1,
        name: name.into(),
        time: 0.0,
        at: 0.5,
    };
    // Before half the walk, its event does not take it out; another marker never does.
    assert_eq!(
        step(&mut m, &mut p, &clips, &rest, &[crossing("step")]),
        None
    );
    let walk = clips[1].duration();
    while m.normalized_time(&p, &clips) < 0.5 {
        assert_eq!(
            step(&mut m, &mut p, &clips, &rest, &[crossing("other")]),
            None
        );
    }
    assert_eq!(
        step(&mut m, &mut p, &clips, &rest, &[]),
        None,
        "no event, no switch"
    );
    assert_eq!(
        step(&mut m, &mut p, &clips, &rest, &[crossing("step")]),
        Some(1)
    );
    assert!(m.state_time() == 0.0 && walk > 0.0);
    // Re-entry: the any-state transition with `reenter` restarts the run.
    for _ in 0..10 {
        step(&mut m, &mut p, &clips, &rest, &[]);
    }
    assert!(m.state_time() > 0.1);
    m.trigger("again").unwrap();
    assert_eq!(step(&mut m, &mut p, &clips, &rest, &[]), Some(1));
    assert_eq!(m.state_time(), 0.0);
    assert!(
        m.transition().is_some(),
        "an inertialization is in progress"
    );
    // Three whole runs later it walks again.
    let run = clips[2].duration();
    let mut ticks = 0;
    while step(&mut m, &mut p, &clips, &rest, &[]).is_none() {
        ticks += 1;
        assert!(ticks < 1000);
    }
    assert_eq!(m.current(), 0);
    let lasted = (ticks + 1) as f32 * TICK as f32;
    assert!(
        lasted >= 3.0 * run - 1e-3 && lasted < 3.0 * run + TICK as f32 + 1e-3,
        "{lasted}"
    );
}

#[test]
fn errors_in_a_state_machine_file_name_the_place() {
    let base: serde_json::Value = serde_json::from_str(MACHINE).unwrap();
    let with = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = base.clone();
        edit(&mut v);
        tendon_io::states::parse(&v.to_string(), &NAMES).unwrap_err()
    };
    let cases: Vec<(tendon_io::states::StatesError, &str, &str)> = vec![
        (
            with(&|v| v["states"][1]["clips"][1][0] = "Sprint".into()),
            "states[1] 'move' clips[1]",
            "unknown clip 'Sprint' (the model's clips: Survey, Walk, Run)",
        ),
        (
            with(&|v| v["transitions"][0]["when"] = "sped > 1".into()),
            "transitions[0] (idle -> move) condition \"sped > 1\"",
            "parameter 'sped' is not declared (declared: speed, survey)",
        ),
        (
            with(&|v| v["transitions"][2]["when"] = "speed".into()),
            "transitions[2] (move -> look) condition \"speed\"",
            "'speed' is a number: compare it",
        ),
        (
            with(&|v| v["transitions"][0]["when"] = "survey > 1".into()),
            "transitions[0] (idle -> move) condition \"survey > 1\"",
            "only numbers compare",
        ),
        (
            with(&|v| v["transitions"][0]["to"] = "fly".into()),
            "transitions[0] (idle -> fly)",
            "no state 'fly' (the states: idle, move, look)",
        ),
        (
            with(&|v| {
                v["transitions"].as_array_mut().unwrap().remove(2);
            }),
            "states[2] 'look'",
            "state 'look' cannot be reached from the initial state 'idle'",
        ),
        (
            with(&|v| {
                for t in v["transitions"].as_array_mut().unwrap().iter_mut().take(2) {
                    t["duration"] = 0.0.into();
                }
            }),
            "transitions",
            "go round in a cycle: idle -> move -> idle",
        ),
        (
            with(&|v| v["transitions"][1]["duration"] = (-1.0).into()),
            "file",
            "transition 1 (move -> idle): its duration is -1",
        ),
        (
            with(&|v| v["states"][0]["clipp"] = "Walk".into()),
            "states[0] 'idle'",
            "unknown key \"clipp\"",
        ),
        (
            with(&|v| v["states"][2]["name"] = "idle".into()),
            "states[2] 'idle'",
            "state 'idle' is declared twice (first as states[0])",
        ),
        (
            with(&|v| v["parameters"][0]["type"] = "float".into()),
            "parameters[0] 'speed'",
            "\"type\" is \"number\", \"bool\" or \"trigger\"",
        ),
    ];
    for (e, at, message) in cases {
        assert_eq!(e.at, at, "{e}");
        assert!(e.message.contains(message), "{e}\nwanted: {message}");
    }
    assert!(
        tendon_io::states::parse("{ not json", &NAMES)
            .unwrap_err()
            .message
            .starts_with("not JSON")
    );
    let huge = " ".repeat(tendon_io::states::MAX_STATES_BYTES + 1);
    assert!(
        tendon_io::states::parse(&huge, &NAMES)
            .unwrap_err()
            .message
            .contains("bytes")
    );
}

#[test]
fn runs_repeat_bit_for_bit_on_one_and_two_threads() {
    let poses = |threads: usize| {
        let mut app = Headless::with_threads(threads).unwrap();
        let file = machine_file(MACHINE, "fox-threads.states.json");
        for i in 0..12 {
            let script = ParamScript {
                values: vec![keys(
                    "speed",
                    &[
                        (0.0, 0.0),
                        (0.2 + 0.1 * i as f32, 0.1 * i as f32),
                        (2.5, 0.0),
                    ],
                )],
                triggers: vec![("survey".into(), 0.5 + 0.2 * i as f32)],
            };
            spawn_fox(&mut app, &file, script);
        }
        for _ in 0..200 {
            app.tick(TICK);
        }
        let w = app.world_mut();
        let mut q = w.query::<(Entity, &CharacterPose)>();
        let mut v: Vec<(Entity, Vec<u32>)> = q
            .iter(w)
            .map(|(e, p)| {
                let bits = p
                    .local
                    .iter()
                    .flat_map(|t| {
                        t.translation
                            .to_array()
                            .into_iter()
                            .chain(t.rotation.to_array())
                            .chain(t.scale.to_array())
                    })
                    .map(f32::to_bits)
                    .collect();
                (e, bits)
            })
            .collect();
        v.sort_by_key(|x| x.0);
        v.into_iter().map(|x| x.1).collect::<Vec<_>>()
    };
    let (one, two) = (poses(1), poses(2));
    assert_eq!(one.len(), 12);
    assert!(one == two, "poses differ between one and two threads");
    // The characters really are in different states (the runs are not trivially equal).
    assert!(one.windows(2).any(|w| w[0] != w[1]));
}

#[test]
fn machines_asked_for_where_there_is_none_or_with_a_clip_are_refused() {
    let mut app = Headless::new();
    let asked = LoadOptions {
        states: StatesOptions {
            beside: true,
            ..Default::default()
        },
        ..Default::default()
    };
    // A copy of the Fox with no machine beside it.
    let dir = std::env::temp_dir().join(format!("tendon-no-states-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let lone = dir.join("Fox.glb");
    std::fs::copy(fox_path(), &lone).unwrap();
    let e = load::spawn_with(app.world_mut(), lone.to_str().unwrap(), &asked).unwrap_err();
    assert!(e.to_string().contains("no state machine"), "{e}");
    // The repository's Fox has one beside it; a clip as well is refused before loading.
    let mut both = asked.clone();
    both.clips.clip = Some("Run".into());
    let e = load::spawn_with(app.world_mut(), fox_path().to_str().unwrap(), &both).unwrap_err();
    assert!(e.to_string().contains("cannot go with --clip"), "{e}");
    let ok = load::spawn_with(app.world_mut(), fox_path().to_str().unwrap(), &asked);
    assert!(ok.is_ok(), "{ok:?}");
    // An unknown parameter names the machine's.
    let mut bad = asked.clone();
    bad.states.script.values.push(keys("sped", &[(0.0, 1.0)]));
    let e = load::spawn_with(app.world_mut(), fox_path().to_str().unwrap(), &bad).unwrap_err();
    assert!(
        e.to_string().contains("parameter 'sped': not declared"),
        "{e}"
    );
}
