//! `tendon_core::animation::AnimationPlayer`: loop modes, markers crossed exactly once
//! per crossing (long ticks, backwards, across loops; seeks cross nothing), cross-fades
//! without pops, layers, and root motion that accumulates over loops.

use std::sync::Arc;

use tendon_core::animation::{
    AnimationPlayer, BlendLayer, BlendingJob, Clip, ClipPlayback, FadeCurve, JointCurve,
    JointTrack, Layer, LayerKind, LoopMode, Marker, RootMotion, SamplingCache, SamplingJob,
};
use tendon_core::glam::{Quat, Vec3};
use tendon_core::skeleton::Transform;
use tendon_core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline};

fn line(keys: &[(f32, Vec3)]) -> Spline<Vec3> {
    Spline::from_knots(Interpolation::Linear, keys).unwrap()
}

/// Clip 0 "walk": joint 0 moves 2 m along +z over 1 s; joint 1 swings about x.
/// Clip 1 "run": joint 0 rises 1 m over 0.5 s; joint 1 holds a turn about y.
fn clips() -> Vec<Arc<Clip>> {
    let swing = QuatSpline::from_knots(
        QuatInterpolation::Slerp,
        &[
            (0.0, Quat::IDENTITY),
            (0.5, Quat::from_rotation_x(0.8)),
            (1.0, Quat::IDENTITY),
        ],
    )
    .unwrap();
    let turn = QuatSpline::from_knots(
        QuatInterpolation::Slerp,
        &[
            (0.0, Quat::from_rotation_y(1.0)),
            (0.5, Quat::from_rotation_y(1.0)),
        ],
    )
    .unwrap();
    vec![
        Arc::new(Clip::new(
            "walk",
            vec![
                JointTrack {
                    joint: 0,
                    curve: JointCurve::Translation(line(&[
                        (0.0, Vec3::ZERO),
                        (1.0, Vec3::new(0.0, 0.0, 2.0)),
                    ])),
                },
                JointTrack {
                    joint: 1,
                    curve: JointCurve::Rotation(swing),
                },
            ],
        )),
        Arc::new(Clip::new(
            "run",
            vec![
                JointTrack {
                    joint: 0,
                    curve: JointCurve::Translation(line(&[
                        (0.0, Vec3::ZERO),
                        (0.5, Vec3::new(0.0, 1.0, 0.0)),
                    ])),
                },
                JointTrack {
                    joint: 1,
                    curve: JointCurve::Rotation(turn),
                },
            ],
        )),
    ]
}

fn steps() -> Vec<Vec<Marker>> {
    let m = |name: &str, time| Marker {
        name: name.into(),
        time,
    };
    vec![vec![m("left", 0.25), m("right", 0.75)], vec![]]
}

const REST: [Transform; 2] = [Transform::IDENTITY; 2];

#[test]
fn loop_modes_map_play_time_into_the_clip() {
    for (mode, t, want) in [
        (LoopMode::Loop, 2.25, 0.25),
        (LoopMode::Loop, -0.25, 0.75),
        (LoopMode::Once, 2.25, 1.0),
        (LoopMode::Once, -3.0, 0.0),
        (LoopMode::PingPong, 1.25, 0.75),
        (LoopMode::PingPong, 2.25, 0.25),
        (LoopMode::PingPong, -0.25, 0.25),
    ] {
        assert_eq!(ClipPlayback::local_time(mode, t, 1.0), want, "{mode:?} {t}");
    }
}

#[test]
fn a_clock_ten_million_seconds_in_still_plays_the_clip_smoothly() {
    let clips = clips();
    let mut p = AnimationPlayer::default();
    p.play(0, LoopMode::Loop);
    // An f32 time of 10⁷ + 0.25 is 10⁷: the clip would stand still for a second.
    for (offset, want) in [(0.25, 0.25), (0.5, 0.5), (1.75, 0.75)] {
        p.set_time(1e7 + offset, LoopMode::Loop, &clips);
        assert_eq!(p.current().unwrap().clip_time(&clips), want);
    }
    p.set_time(1e7 + 1.25, LoopMode::PingPong, &clips);
    assert_eq!(p.current().unwrap().clip_time(&clips), 0.75);
}

fn names(p: &mut AnimationPlayer, dt: f32) -> Vec<String> {
    p.advance(dt, &clips(), &steps())
        .iter()
        .map(|c| c.name.clone())
        .collect()
}

#[test]
fn markers_fire_once_per_crossing_even_in_one_long_tick() {
    // One tick of ten clip lengths: twenty crossings, in order.
    let mut p = AnimationPlayer::playing(0);
    let got = names(&mut p, 10.0);
    let want: Vec<&str> = (0..10).flat_map(|_| ["left", "right"]).collect();
    assert_eq!(got, want);
    // The same ten seconds in small ticks cross the same markers, in the same order.
    let mut p = AnimationPlayer::playing(0);
    let mut got = Vec::new();
    for _ in 0..600 {
        got.extend(names(&mut p, 1.0 / 60.0));
    }
    assert_eq!(got, want);
    // Backwards: the reverse order.
    let mut p = AnimationPlayer::playing(0);
    p.speed = -1.0;
    let got = names(&mut p, 10.0);
    let want: Vec<&str> = (0..10).flat_map(|_| ["right", "left"]).collect();
    assert_eq!(got, want);
    // A seek crosses nothing, and the next tick only what it passes.
    let mut p = AnimationPlayer::playing(0);
    p.seek(0.7);
    assert_eq!(names(&mut p, 0.1), ["right"]);
    // Once: each marker once, then the clip holds its end.
    let mut p = AnimationPlayer::playing(0);
    p.play(0, LoopMode::Once);
    assert_eq!(names(&mut p, 10.0), ["left", "right"]);
    assert!(names(&mut p, 10.0).is_empty());
    // Ping-pong: forwards then backwards, every pass crossing both.
    let mut p = AnimationPlayer::playing(0);
    p.play(0, LoopMode::PingPong);
    assert_eq!(names(&mut p, 2.0), ["left", "right", "right", "left"]);
    // Paused, nothing moves.
    p.paused = true;
    assert!(names(&mut p, 1.0).is_empty());
}

fn pose(p: &mut AnimationPlayer) -> [Transform; 2] {
    let mut out = REST;
    p.pose(&clips(), &REST, &mut out).unwrap();
    out
}

fn distance(a: &[Transform; 2], b: &[Transform; 2]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            (x.translation - y.translation).length() + x.rotation.angle_between(y.rotation)
        })
        .sum()
}

#[test]
fn cross_fades_have_no_pop_even_when_restarted_midway() {
    let dt = 1.0 / 60.0;
    let mut p = AnimationPlayer::playing(0);
    // The clips alone, in step with the fade: their own motion is what bounds it.
    let (mut walk, mut run) = (AnimationPlayer::playing(0), AnimationPlayer::playing(1));
    for _ in 0..20 {
        p.advance(dt, &clips(), &steps());
        walk.advance(dt, &clips(), &steps());
    }
    let mut last = pose(&mut p);
    p.cross_fade(1, LoopMode::Loop, 0.5, FadeCurve::Smoothstep);
    assert_eq!(pose(&mut p), last, "starting a fade changes nothing yet");
    let (mut last_walk, mut last_run) = (pose(&mut walk), pose(&mut run));
    let mut worst = 0.0f32;
    for tick in 0..60 {
        if tick == 15 {
            // Back to the walk, mid-fade: from the blend of this moment.
            let before = pose(&mut p);
            p.cross_fade(0, LoopMode::Loop, 0.3, FadeCurve::Linear);
            assert_eq!(
                pose(&mut p),
                before,
                "a fade restarted mid-fade does not pop"
            );
        }
        p.advance(dt, &clips(), &steps());
        walk.advance(dt, &clips(), &steps());
        run.advance(dt, &clips(), &steps());
        let (now, now_walk, now_run) = (pose(&mut p), pose(&mut walk), pose(&mut run));
        let own = distance(&now_walk, &last_walk).max(distance(&now_run, &last_run));
        // A weight moves at most 3 a second (smoothstep over 0.5 s) or 3.33 (linear
        // over 0.3 s), across the distance between the two clips' poses.
        let fade = 3.4 * dt * distance(&now_walk, &now_run);
        let step = distance(&now, &last);
        assert!(
            step <= own + fade + 1e-4,
            "tick {tick}: step {step}, the clips' own motion {own}, the fade's {fade}"
        );
        worst = worst.max(step - own);
        last = now;
        (last_walk, last_run) = (now_walk, now_run);
    }
    println!("largest step beyond the clips' own motion: {worst}");
    assert!(!p.fading());
    assert_eq!(p.current().unwrap().clip, 0);
}

#[test]
fn a_fade_of_zero_seconds_switches_at_once() {
    let mut p = AnimationPlayer::playing(0);
    p.cross_fade(1, LoopMode::Loop, 0.0, FadeCurve::Linear);
    assert!(!p.fading());
    assert_eq!(p.weights().count(), 1);
    assert_eq!(p.current().unwrap().clip, 1);
}

#[test]
fn layers_override_through_a_mask_and_add_nothing_at_their_reference() {
    let dt = 1.0 / 60.0;
    let mut base = AnimationPlayer::playing(0);
    let mut layered = AnimationPlayer::playing(0);
    // Joint 1 only ("upper body") follows the run clip; joint 0 stays on the walk.
    layered.layers.push(Layer {
        playback: ClipPlayback::new(1, LoopMode::Loop),
        weight: 1.0,
        mask: vec![0.0, 1.0],
        kind: LayerKind::Override,
    });
    // The run clip holds joint 1 still, so its difference from its first frame is none
    // there; on joint 0 it is masked out.
    layered.layers.push(Layer {
        playback: ClipPlayback::new(1, LoopMode::Loop),
        weight: 1.0,
        mask: vec![0.0, 1.0],
        kind: LayerKind::Additive {
            reference_time: 0.0,
        },
    });
    let mut run = AnimationPlayer::playing(1);
    for _ in 0..40 {
        base.advance(dt, &clips(), &steps());
        layered.advance(dt, &clips(), &steps());
        run.advance(dt, &clips(), &steps());
        let (b, l, r) = (pose(&mut base), pose(&mut layered), pose(&mut run));
        assert_eq!(l[0], b[0], "the masked-out joint is exactly the base's");
        // Components, not `angle_between`: its acos turns a one-ulp difference of two
        // unit quaternions into an angle of 1e-3.
        assert!(
            l[1].rotation.abs_diff_eq(r[1].rotation, 1e-6),
            "joint 1 follows the run: {:?} vs {:?}",
            l[1].rotation,
            r[1].rotation
        );
    }
}

#[test]
fn root_motion_accumulates_over_loops_and_the_root_stays_in_place() {
    let mut p = AnimationPlayer::playing(0);
    p.root_motion = Some(RootMotion {
        joint: 0,
        up: Vec3::Y,
    });
    let dt = 1.0 / 60.0;
    let mut moved = Vec3::ZERO;
    for _ in 0..(60 * 3 + 30) {
        p.advance(dt, &clips(), &steps());
        moved += p.root_delta.translation;
        let now = pose(&mut p);
        // The root stays where the clip starts it.
        assert!(now[0].translation.length() < 1e-5, "{}", now[0].translation);
    }
    // Three and a half loops of 2 m each.
    assert!(
        (moved - Vec3::new(0.0, 0.0, 7.0)).length() < 1e-3,
        "{moved}"
    );
    // One long tick moves the same.
    let mut q = AnimationPlayer::playing(0);
    q.root_motion = p.root_motion;
    q.advance(3.5, &clips(), &steps());
    assert!((q.root_delta.translation - Vec3::new(0.0, 0.0, 7.0)).length() < 1e-4);
}

#[test]
fn a_blend_space_weighs_by_its_parameter_and_keeps_the_cycles_in_step() {
    // Walk (1 s) at 1.2 m/s, run (0.5 s) at 3.5 m/s.
    let mut p = AnimationPlayer::playing(0);
    p.play_blend_space(&[(1, 3.5), (0, 1.2)], 1.2);
    let weight = |p: &AnimationPlayer, clip: usize| {
        p.weights()
            .find(|(c, _)| c.clip == clip)
            .map_or(0.0, |(_, w)| w)
    };
    assert_eq!((weight(&p, 0), weight(&p, 1)), (1.0, 0.0));
    p.set_blend_parameter(3.5);
    assert_eq!((weight(&p, 0), weight(&p, 1)), (0.0, 1.0));
    p.set_blend_parameter(10.0);
    assert_eq!(
        (weight(&p, 0), weight(&p, 1)),
        (0.0, 1.0),
        "held at the end"
    );
    // Only the leading clip reports markers: the run leads here, and it has none.
    assert!(names(&mut p, 1.0).is_empty());
    p.set_blend_parameter(1.5);
    // The walk leads: 1.13 cycles cross its two steps two or three times, never twice
    // at once.
    let crossed = names(&mut p, 1.0);
    assert!((2..=3).contains(&crossed.len()), "{crossed:?}");
    assert!(crossed.windows(2).all(|w| w[0] != w[1]), "{crossed:?}");
    p.set_blend_parameter(2.35);
    assert!((weight(&p, 0) - 0.5).abs() < 1e-6 && (weight(&p, 1) - 0.5).abs() < 1e-6);
    // Half walk, half run: the phase runs at the weighted rate, 0.5/1 s + 0.5/0.5 s.
    let dt = 1.0 / 60.0;
    let before = p.blend_phase().unwrap();
    p.advance(dt, &clips(), &steps());
    assert!((p.blend_phase().unwrap() - before - 1.5 * dt).abs() < 1e-5);
    let mut last = p.blend_phase().unwrap();
    for k in 1..=90 {
        p.advance(dt, &clips(), &steps());
        let (walk, run) = (
            p.weights()
                .find(|(c, _)| c.clip == 0)
                .unwrap()
                .0
                .normalized(&clips()),
            p.weights()
                .find(|(c, _)| c.clip == 1)
                .unwrap()
                .0
                .normalized(&clips()),
        );
        assert!(
            (walk - run).abs() < 1e-4,
            "tick {k}: phases {walk} and {run}"
        );
        // Between the walk's rate (1 a second) and the run's (2).
        let phase = p.blend_phase().unwrap();
        assert!(phase - last >= dt * 0.999 && phase - last <= 2.0 * dt * 1.001);
        last = phase;
        // Ramp the speed: the phase stays continuous, the weights follow.
        p.set_blend_parameter(2.35 + 0.01 * k as f32);
    }
    // The pose is the weighted blend of the two clips at the shared phase.
    let mut out = REST;
    p.pose(&clips(), &REST, &mut out).unwrap();
    assert!(out[0].translation.is_finite());
}

/// Two base clips blend in the player as the blending job blends their samples, bit
/// for bit, whatever the weights: the in-place blend of a cross-fade where they weigh
/// enough, the rest pose filling in where they do not (total below 0.1), one clip's
/// pose where the other weighs nothing.
#[test]
fn two_clips_blend_in_the_player_as_the_blending_job_blends_them() {
    let clips = clips();
    let rest = [
        Transform::IDENTITY,
        Transform {
            rotation: Quat::from_rotation_z(0.4),
            ..Transform::IDENTITY
        },
    ];
    let sampled = |clip: usize| {
        let mut out = rest;
        SamplingJob {
            clip: &clips[clip],
            time: 0.3,
            cache: &mut SamplingCache::default(),
            rest: &rest,
            out: &mut out,
        }
        .run()
        .unwrap();
        out
    };
    let (walk, run) = (sampled(0), sampled(1));
    let bits = |p: &[Transform; 2]| {
        p.map(|t| {
            (
                t.translation.to_array().map(f32::to_bits),
                t.rotation.to_array().map(f32::to_bits),
                t.scale.to_array().map(f32::to_bits),
            )
        })
    };
    for (wa, wb) in [
        (0.4, 0.6),
        (0.75, 0.5),
        (0.02, 0.03),
        (0.0, 0.05),
        (0.0, 0.5),
        (1.0, 0.0),
        (0.0, 0.0),
    ] {
        let mut want = rest;
        BlendingJob {
            layers: &[BlendLayer::new(&walk, wa), BlendLayer::new(&run, wb)],
            additive: &[],
            rest: &rest,
            threshold: 0.1,
            out: &mut want,
        }
        .run()
        .unwrap();
        let mut p = AnimationPlayer::playing(0);
        p.set_blend(&[(0, wa), (1, wb)]);
        p.advance(0.3, &clips, &[]);
        let mut got = rest;
        p.pose(&clips, &rest, &mut got).unwrap();
        assert_eq!(bits(&got), bits(&want), "weights {wa}, {wb}");
    }
}
