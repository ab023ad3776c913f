//! Inertialized transitions in the player, on the Fox's clips: no jump in any joint's
//! position or velocity at the switch (finite differences at 1/1000 s, against what the
//! clips do per step), the target clip's pose exactly once the transition is over, and
//! a switch during a transition starting from what is shown.

use std::path::PathBuf;
use std::sync::Arc;

use tendon_core::animation::{AnimationPlayer, Clip, LoopMode};
use tendon_core::glam::{Affine3A, Vec3};
use tendon_core::skeleton::{JointRig, LocalToModelJob, Transform};
use tendon_ecs::load::CharacterTemplate;

const DT: f32 = 1e-3;

fn fox() -> (Vec<Arc<Clip>>, JointRig) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let asset = tendon_io::gltf::load(&path).unwrap();
    let t = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).unwrap();
    (t.asset.clips.clone(), t.asset.rig.clone())
}

/// Every joint's model-space position in the player's pose now.
fn positions(p: &mut AnimationPlayer, clips: &[Arc<Clip>], rig: &JointRig) -> Vec<Vec3> {
    let mut local = vec![Transform::IDENTITY; rig.len()];
    p.pose(clips, &rig.rest, &mut local).unwrap();
    let locals: Vec<Affine3A> = local.iter().map(|t| t.to_affine()).collect();
    let mut models = vec![Affine3A::IDENTITY; rig.len()];
    LocalToModelJob {
        parents: &rig.parents,
        locals: &locals,
        root: Affine3A::IDENTITY,
        models: &mut models,
    }
    .run()
    .unwrap();
    models.iter().map(|m| Vec3::from(m.translation)).collect()
}

/// Positions at `steps` ticks of `DT`, `switch` run before the tick at index `at`.
fn run(
    clips: &[Arc<Clip>],
    rig: &JointRig,
    start: usize,
    steps: usize,
    at: usize,
    mut switch: impl FnMut(&mut AnimationPlayer),
) -> Vec<Vec<Vec3>> {
    let mut p = AnimationPlayer::playing(start);
    p.seek(0.31);
    (0..steps)
        .map(|k| {
            if k == at {
                switch(&mut p);
            }
            p.advance(DT, clips, &[]);
            positions(&mut p, clips, rig)
        })
        .collect()
}

/// The largest joint move from frame `k - 1` to `k`, and the largest change of
/// velocity from the step before it to that step (a switch before frame `k` shows both
/// its jumps there).
fn jumps(frames: &[Vec<Vec3>], k: usize) -> (f32, f32) {
    let step = |k: usize, j: usize| frames[k][j] - frames[k - 1][j];
    let n = frames[k].len();
    let moved = (0..n).map(|j| step(k, j).length()).fold(0.0, f32::max);
    let turned = (0..n)
        .map(|j| (step(k, j) - step(k - 1, j)).length())
        .fold(0.0, f32::max);
    (moved, turned)
}

/// Asserts the switch before frame `at` moves no joint, and changes no velocity, more
/// than 1.5 times the most any step of `around` does; returns that most moved.
fn assert_smooth(
    frames: &[Vec<Vec3>],
    at: usize,
    around: impl Iterator<Item = usize>,
    what: &str,
) -> f32 {
    let (mut moved, mut turned) = (0f32, 0f32);
    for k in around {
        let (m, t) = jumps(frames, k);
        moved = moved.max(m);
        turned = turned.max(t);
    }
    let (m, t) = jumps(frames, at);
    assert!(
        m <= 1.5 * moved,
        "{what} moved a joint {m}; steps at most {moved}"
    );
    assert!(
        t <= 1.5 * turned,
        "{what} changed a velocity by {t}; steps by at most {turned}"
    );
    moved
}

#[test]
fn an_inertial_switch_moves_no_joint_more_than_the_clips_do() {
    let (clips, rig) = fox();
    let (walk, run_clip) = (1, 2);
    let at = 40;
    let frames = run(&clips, &rig, walk, 120, at, |p| {
        p.inertialize(run_clip, LoopMode::Loop, 0.0, 0.3, &clips, &rig.rest)
            .unwrap();
    });
    // What the pose does per step around the switch, the switch excluded.
    let moved = assert_smooth(
        &frames,
        at,
        (2..at).chain(at + 1..frames.len()),
        "the switch",
    );
    // A hard switch at the same moment jumps: what the test would see without inertia.
    let hard = run(&clips, &rig, walk, 60, at, |p| {
        p.play(run_clip, LoopMode::Loop)
    });
    let (hm, _) = jumps(&hard, at);
    assert!(
        hm > 10.0 * moved,
        "the hard switch moved {hm} (steps {moved})"
    );
}

#[test]
fn after_the_transition_the_pose_is_the_target_clips() {
    let (clips, rig) = fox();
    let mut p = AnimationPlayer::playing(1);
    p.seek(0.2);
    p.advance(1.0 / 60.0, &clips, &[]);
    p.inertialize(2, LoopMode::Loop, 0.0, 0.25, &clips, &rig.rest)
        .unwrap();
    assert!(p.inertialization().is_some());
    let mut plain = AnimationPlayer::playing(2);
    for _ in 0..20 {
        p.advance(1.0 / 60.0, &clips, &[]);
        plain.advance(1.0 / 60.0, &clips, &[]);
    }
    assert!(
        p.inertialization().is_none(),
        "still in transition after 1/3 s"
    );
    let (a, b) = (
        positions(&mut p, &clips, &rig),
        positions(&mut plain, &clips, &rig),
    );
    for (x, y) in a.iter().zip(&b) {
        assert!(x.distance(*y) <= 1e-6 * (1.0 + y.length()), "{x} vs {y}");
    }
}

#[test]
fn a_switch_during_a_transition_starts_from_what_is_shown() {
    let (clips, rig) = fox();
    let (first, second) = (40, 140);
    let frames = run(&clips, &rig, 1, 260, first, |p| {
        p.inertialize(2, LoopMode::Loop, 0.0, 0.3, &clips, &rig.rest)
            .unwrap();
    });
    // The same, and 0.1 s into it a second switch, to Survey.
    let mut p = AnimationPlayer::playing(1);
    p.seek(0.31);
    let mut again = Vec::new();
    for k in 0..260 {
        if k == first {
            p.inertialize(2, LoopMode::Loop, 0.0, 0.3, &clips, &rig.rest)
                .unwrap();
        }
        if k == second {
            assert!(p.inertialization().is_some());
            p.inertialize(0, LoopMode::Loop, 0.0, 0.3, &clips, &rig.rest)
                .unwrap();
        }
        p.advance(DT, &clips, &[]);
        again.push(positions(&mut p, &clips, &rig));
    }
    assert_eq!(frames[second - 1], again[second - 1]);
    let around = (second - 60..second).chain(second + 1..second + 60);
    assert_smooth(&again, second, around, "the second switch");
}

/// Every character joint's world position in a loaded world.
fn world_joints(app: &mut tendon_ecs::Headless) -> Vec<Vec3> {
    let w = app.world_mut();
    w.query::<&tendon_ecs::CharacterPose>()
        .iter(w)
        .flat_map(|p| {
            (0..p.model.len())
                .filter_map(|j| p.joint_world(j))
                .map(|m| Vec3::from(m.translation))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Fox.glb loaded to go Walk → Run at 1 s, inertialized over 0.4 s (`--transition
/// inertial`), or playing `clip` alone.
fn fox_file(inertial: bool, clip: &str) -> tendon_ecs::Headless {
    use tendon_ecs::load::{ClipMix, ClipOptions, LoadOptions, Transition};
    let mut app = tendon_ecs::Headless::new();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let options = LoadOptions {
        clips: ClipOptions {
            clip: Some(clip.into()),
            mix: inertial.then(|| ClipMix::Fade {
                to: "Run".into(),
                at: 1.0,
                seconds: 0.4,
                kind: Transition::Inertial,
            }),
            ..Default::default()
        },
        ..Default::default()
    };
    tendon_ecs::load::spawn_with(app.world_mut(), path.to_str().unwrap(), &options).unwrap();
    app
}

#[test]
fn a_files_inertial_transition_depends_on_the_time_alone_and_ends_on_the_next_clip() {
    let mut app = fox_file(true, "Walk");
    let at = |app: &mut tendon_ecs::Headless, t: f64| {
        app.evaluate_at(t);
        world_joints(app)
    };
    // Through the switch in steps of 1 ms: no joint moves more than Walk's own steps.
    let frames: Vec<Vec<Vec3>> = (0..40)
        .map(|k| at(&mut app, 0.98 + k as f64 * 1e-3))
        .collect();
    let step = |k: usize| {
        frames[k]
            .iter()
            .zip(&frames[k - 1])
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f32::max)
    };
    let before = (1..20).map(step).fold(0.0, f32::max);
    let across = (20..23).map(step).fold(0.0, f32::max);
    assert!(
        across <= 2.0 * before,
        "{across} across the switch, {before} a step before it"
    );
    // The same time reached by ticks of 1/60 s gives the same pose.
    let mut ticked = fox_file(true, "Walk");
    ticked.run_to(1.2, 1.0 / 60.0);
    let direct = at(&mut app, 1.2);
    for (a, b) in world_joints(&mut ticked).iter().zip(&direct) {
        assert!(a.distance(*b) <= 1e-4, "{a} ticked, {b} evaluated");
    }
    // Mid-transition it is neither clip; after it, exactly Run.
    let mut run = fox_file(false, "Run");
    run.evaluate_at(1.2);
    let mid = world_joints(&mut run);
    assert!(direct.iter().zip(&mid).any(|(a, b)| a.distance(*b) > 0.1));
    let done = at(&mut app, 1.5);
    run.evaluate_at(1.5);
    for (a, b) in done.iter().zip(&world_joints(&mut run)) {
        assert!(
            a.distance(*b) <= 1e-6 * (1.0 + b.length()),
            "{a} vs Run's {b}"
        );
    }
}
