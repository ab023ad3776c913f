//! Tendon against Bevy 0.20's `bevy_animation` on the same 1,000 Foxes, in one process,
//! timed alternately tick by tick so that the machine's drift hits both alike.
//!
//! Bevy: `DefaultPlugins` with only assets, glTF and animation (no renderer, no window),
//! Fox.glb loaded by `bevy_gltf`, 1,000 scene instances each with its own
//! `AnimationPlayer` playing "Run" at a staggered phase; a tick is one `App::update`
//! (animation, then transform propagation) with time advanced by exactly 1/60 s.
//! Tendon: the same Foxes as characters (`CharacterTemplate`), a tick is one
//! `Headless::tick(1/60)`: animate, FK and skinning palettes (Bevy computes no palettes
//! without its renderer, so Tendon does more work per tick than Bevy here).
//! Both sides get the same number of worker threads.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy::animation::{AnimationClip, AnimationPlayer, graph::*, transition::*};
use bevy::app::{App, TaskPoolOptions, TaskPoolPlugin};
use bevy::asset::{AssetPlugin, AssetServer, Assets, Handle};
use bevy::ecs::prelude::*;
use bevy::gltf::GltfAssetLabel;
use bevy::prelude::{DefaultPlugins, PluginGroup};
use bevy::time::TimeUpdateStrategy;
use bevy::transform::components::{GlobalTransform, Transform};
use bevy::world_serialization::WorldAssetRoot;

const TICK: f32 = 1.0 / 60.0;
/// Fox.glb's clips: Survey, Walk, Run.
const WALK: usize = 1;
const RUN: usize = 2;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut count = 1000usize;
    let mut threads = 2usize;
    let mut ticks = 200usize;
    while let Some(a) = args.next() {
        let mut value = || args.next().and_then(|v| v.parse().ok()).expect("a number");
        match a.as_str() {
            "--count" => count = value(),
            "--threads" => threads = value(),
            "--ticks" => ticks = value(),
            // For a profiler: only Tendon's side, cross-fading or not, for `ticks` ticks.
            "--profile-tendon-fade" | "--profile-tendon-one" => {
                let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets");
                let fade = a == "--profile-tendon-fade";
                let mut tendon = tendon_foxes(&assets, count, threads, fade);
                (0..ticks).for_each(|_| tendon.tick());
                return;
            }
            // Tendon's one clip against its cross-fade, each ticked twice in a row so
            // the second tick finds its world in cache: compute alone, no eviction.
            "--tendon-warm" => {
                let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets");
                let mut one = Warm(tendon_foxes(&assets, count, threads, false));
                let mut fade = Warm(tendon_foxes(&assets, count, threads, true));
                let t = round_robin(ticks, &mut [&mut one, &mut fade]);
                println!(
                    "Tendon in cache, {threads} threads: one clip {:.3} ms, cross-fade {:.3} ms: {:.3}x",
                    t[0].ms,
                    t[1].ms,
                    t[1].ms / t[0].ms
                );
                return;
            }
            _ => panic!(
                "usage: tendon_peers [--count N] [--threads N] [--ticks N] [--profile-tendon-fade | --profile-tendon-one] [--tendon-warm]"
            ),
        }
    }
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    println!(
        "{count} Foxes, {threads} threads, median of {ticks} ticks each, alternating; {} cores here",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!(
        "{:<28} {:>10} {:>9} {:>10} {:>9} {:>8}",
        "per tick", "Tendon ms", "cpu/wall", "Bevy ms", "cpu/wall", "ratio"
    );
    let mut bevy_one = bevy_foxes(&assets, count, threads, false);
    let mut bevy_fade = bevy_foxes(&assets, count, threads, true);
    let mut tendon_one = tendon_foxes(&assets, count, threads, false);
    let mut tendon_fade = tendon_foxes(&assets, count, threads, true);
    let t = round_robin(
        ticks,
        &mut [
            &mut tendon_one,
            &mut bevy_one,
            &mut tendon_fade,
            &mut bevy_fade,
        ],
    );
    for (name, tendon, bevy) in [
        ("Run", &t[0], &t[1]),
        ("cross-fade Run to Walk", &t[2], &t[3]),
    ] {
        println!(
            "{:<28} {:>10.3} {:>9.2} {:>10.3} {:>9.2} {:>8.3}",
            name,
            tendon.ms,
            tendon.cpu_per_wall,
            bevy.ms,
            bevy.cpu_per_wall,
            tendon.ms / bevy.ms
        );
    }
    println!(
        "cross-fade / one clip: Tendon {:.3}, Bevy {:.3}",
        t[2].ms / t[0].ms,
        t[3].ms / t[1].ms
    );
    println!("ratio = Tendon ms / Bevy ms (below 1: Tendon is faster)");
    // The whole tick with the skinning on the CPU (1,728 vertices a Fox: 1.73M for
    // 1,000), against the same tick leaving the skinning to a renderer's shader.
    let mut cpu = tendon_foxes(&assets, count, threads, false);
    cpu.0
        .world_mut()
        .insert_resource(tendon_ecs::SkinTarget::Cpu);
    let mut gpu = tendon_foxes(&assets, count, threads, false);
    let t = round_robin(ticks / 4, &mut [&mut cpu, &mut gpu]);
    println!(
        "Tendon full tick, CPU skinning of every vertex: {:.3} ms ({:.2} cores busy); palettes only: {:.3} ms",
        t[0].ms, t[0].cpu_per_wall, t[1].ms
    );
}

/// One side of the comparison.
trait Side {
    fn tick(&mut self);
    /// Runs before each timed tick, untimed (nothing, unless the side wants warm caches).
    fn untimed(&mut self) {}
}

struct Timing {
    ms: f64,
    cpu_per_wall: f64,
}

/// Medians of `ticks` ticks of each side, one tick of each in turn, and each side's
/// CPU time over its wall time.
fn round_robin(ticks: usize, sides: &mut [&mut dyn Side]) -> Vec<Timing> {
    for _ in 0..10 {
        sides.iter_mut().for_each(|s| s.tick());
    }
    let mut ms = vec![Vec::with_capacity(ticks); sides.len()];
    let mut cpu = vec![0.0; sides.len()];
    for _ in 0..ticks {
        for (i, side) in sides.iter_mut().enumerate() {
            side.untimed();
            let (c, s) = (tendon_ecs::threads::process_cpu_seconds(), Instant::now());
            side.tick();
            ms[i].push(s.elapsed().as_secs_f64() * 1e3);
            cpu[i] += tendon_ecs::threads::process_cpu_seconds() - c;
        }
    }
    ms.into_iter()
        .zip(cpu)
        .map(|(mut ms, cpu)| {
            let wall: f64 = ms.iter().sum::<f64>() * 1e-3;
            ms.sort_by(f64::total_cmp);
            Timing {
                ms: ms[ms.len() / 2],
                cpu_per_wall: cpu / wall,
            }
        })
        .collect()
}

/// A side whose timed tick follows an untimed one, so its world is in cache.
struct Warm(TendonFoxes);

impl Side for Warm {
    fn tick(&mut self) {
        self.0.tick();
    }
    fn untimed(&mut self) {
        self.0.tick();
    }
}

struct BevyFoxes(App);

impl Side for BevyFoxes {
    fn tick(&mut self) {
        self.0.update();
    }
}

struct TendonFoxes(tendon_ecs::Headless);

impl Side for TendonFoxes {
    fn tick(&mut self) {
        self.0.tick(TICK);
    }
}

fn bevy_foxes(assets: &std::path::Path, count: usize, threads: usize, fade: bool) -> BevyFoxes {
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(TaskPoolPlugin {
                task_pool_options: compute_threads(threads),
            })
            .set(AssetPlugin {
                file_path: assets.display().to_string(),
                ..Default::default()
            }),
    );
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f32(
        TICK,
    )));
    app.finish();
    app.cleanup();
    let (scene, clips) = {
        let server = app.world().resource::<AssetServer>();
        let scene = server.load(GltfAssetLabel::Scene(0).from_asset("Fox.glb"));
        let clips: Vec<Handle<AnimationClip>> = [RUN, WALK]
            .map(|i| server.load(GltfAssetLabel::Animation(i).from_asset("Fox.glb")))
            .into();
        (scene, clips)
    };
    let (graph, nodes) = AnimationGraph::from_clips(clips.clone());
    let graph = app
        .world_mut()
        .resource_mut::<Assets<AnimationGraph>>()
        .add(graph);
    for i in 0..count {
        app.world_mut().spawn((
            WorldAssetRoot(scene.clone()),
            Transform::from_xyz((i % 32) as f32 * 150.0, 0.0, (i / 32) as f32 * 150.0),
        ));
    }
    // Load and spawn: update until every Fox has its player.
    let mut players = Vec::new();
    for _ in 0..10_000 {
        app.update();
        players = app
            .world_mut()
            .query_filtered::<Entity, With<AnimationPlayer>>()
            .iter(app.world())
            .collect();
        if players.len() == count {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(
        players.len(),
        count,
        "Bevy did not spawn every Fox (scene {:?})",
        app.world().resource::<AssetServer>().load_state(&scene)
    );
    for (i, &e) in players.iter().enumerate() {
        let mut transitions = AnimationTransitions::new();
        let mut player = app.world_mut().get_mut::<AnimationPlayer>(e).unwrap();
        transitions
            .play(&mut player, nodes[0], Duration::ZERO)
            .repeat()
            .seek_to(i as f32 * 0.0137);
        if fade {
            // A fade as long as the run: it never ends inside the benchmark.
            transitions
                .play(&mut player, nodes[1], Duration::from_secs(1_000_000))
                .repeat();
        }
        app.world_mut()
            .entity_mut(e)
            .insert((AnimationGraphHandle(graph.clone()), transitions));
    }
    app.update();
    let mut joints = app.world_mut().query::<(&Transform, &GlobalTransform)>();
    let mut pose = |app: &mut App| -> Vec<[f32; 4]> {
        joints
            .iter(app.world())
            .map(|(t, _)| t.rotation.to_array())
            .collect()
    };
    let before = pose(&mut app);
    app.update();
    let after = pose(&mut app);
    let moving = before.iter().zip(&after).filter(|(a, b)| a != b).count();
    // Every Fox's 24 joints are animated: the check that Bevy really is playing.
    assert!(moving >= count * 20, "Bevy moved only {moving} joints");
    BevyFoxes(app)
}

/// Bevy's task pools with exactly `threads` compute threads (what its animation and
/// propagation systems run on); the IO and async pools, idle here, get one each.
fn compute_threads(threads: usize) -> TaskPoolOptions {
    let mut options = TaskPoolOptions::with_num_threads(threads + 2);
    options.compute.min_threads = threads;
    options.compute.max_threads = threads;
    options.io.max_threads = 1;
    options.async_compute.max_threads = 1;
    options
}

fn tendon_foxes(assets: &std::path::Path, count: usize, threads: usize, fade: bool) -> TendonFoxes {
    use tendon_ecs::bevy_transform::components::Transform;
    let asset = tendon_io::gltf::load(&assets.join("Fox.glb")).expect("Fox.glb");
    let template = tendon_ecs::load::CharacterTemplate::from_gltf(&asset, "Fox.glb", 0)
        .expect("Fox.glb has a skin");
    let mut app = tendon_ecs::Headless::with_threads(threads).expect("threads");
    app.world_mut().insert_resource(tendon_ecs::SkinTarget::Gpu);
    for i in 0..count {
        let at = Transform::from_xyz((i % 32) as f32 * 150.0, 0.0, (i / 32) as f32 * 150.0);
        let e = template.spawn(app.world_mut(), at, RUN);
        if let Some(mut a) = app.world_mut().get_mut::<tendon_ecs::Animator>(e) {
            a.0.seek(i as f32 * 0.0137);
            if fade {
                a.0.cross_fade(WALK, Default::default(), 1e6, Default::default());
            }
        }
    }
    app.tick(TICK);
    TendonFoxes(app)
}
