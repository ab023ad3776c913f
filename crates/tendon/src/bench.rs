//! `tendon bench`: the headline benchmarks, each against a baseline measured in the
//! same run, so anyone can reproduce the README's ratios in minutes. Times are medians
//! of repeated runs on rayon's pool (all cores) unless a row says otherwise.

use std::hint::black_box;
use std::time::Instant;

use glam::{Affine3A, Vec3, Vec3A};
use rayon::prelude::*;
use serde::Serialize;
use tendon_core::collide::{DeformableCollider, RayCast, StaticCollider};
use tendon_core::particles::{EmitterParams, Particle, ParticleSystem};
use tendon_core::shapes::uv_sphere;
use tendon_core::skeleton::LocalToModelJob;
use tendon_core::skin::{Palette, SkinningJob};
use tendon_core::spline::{BakedTracks, Cursor, Interpolation, Spline};
use tendon_ecs::{Headless, SkeletonClips, SkinnedMesh, scenes};

/// One benchmark and its same-run baseline.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// What was measured.
    pub work: String,
    /// Tendon's median, milliseconds.
    pub tendon_ms: f64,
    /// What it is compared with.
    pub baseline: String,
    /// The baseline's median, milliseconds.
    pub baseline_ms: f64,
    /// `tendon_ms / baseline_ms` (below 1: Tendon is faster).
    pub ratio: f64,
    /// CPU time over wall time while Tendon's side ran: how many cores it kept busy.
    pub cpu_per_wall: f64,
}

/// The names [`run`]'s `only` picks rows by, in the order they run.
pub const NAMES: [&str; 13] = [
    "splines",
    "fk",
    "skinning",
    "particles",
    "deforming-particles",
    "crowd",
    "retarget",
    "foxes",
    "fading-foxes",
    "inertial-foxes",
    "pinned-foxes",
    "footed-foxes",
    "machine-foxes",
];

/// Every benchmark, or where `only` names some (from [`NAMES`]) just those; `quick`
/// shrinks sizes and repetitions to run in seconds; `reps` (at least 1) sets how many
/// timed pairs each row's medians come from at least (default 15, 5 when quick; a
/// fast row runs more, until half a second is timed).
pub fn run(
    quick: bool,
    reps: Option<usize>,
    only: &[String],
    mut progress: impl FnMut(&str),
) -> Vec<Row> {
    let reps = reps.unwrap_or(if quick { 5 } else { 15 }).max(1);
    let scale = if quick { 10 } else { 1 };
    let wanted = |name: &str| only.is_empty() || only.iter().any(|o| o == name);
    let mut rows = Vec::new();
    let mut push = |row: Row, progress: &mut dyn FnMut(&str)| {
        progress(&row.work);
        rows.push(row);
    };
    if wanted("splines") {
        push(splines(10_000 / scale, reps), &mut progress);
    }
    if wanted("fk") {
        push(fk(1000 / scale, reps), &mut progress);
    }
    if wanted("skinning") {
        push(skinning(1_000_000 / scale, reps), &mut progress);
    }
    if wanted("particles") {
        push(particles(100_000 / scale, quick, reps), &mut progress);
    }
    if wanted("deforming-particles") {
        let r = deforming_particles(100_000 / scale, quick, reps);
        push(r, &mut progress);
    }
    if wanted("crowd") {
        push(crowd(1000 / scale, reps), &mut progress);
    }
    if wanted("retarget") {
        push(retarget(1000 / scale, reps), &mut progress);
    }
    // Every row from `foxes` on needs Fox.glb (NAMES lists them last).
    let fox_rows = &NAMES[NAMES
        .iter()
        .position(|n| *n == "foxes")
        .unwrap_or(NAMES.len())..];
    if !fox_rows.iter().any(|n| wanted(n)) {
        return rows;
    }
    if let Some(fox) = fox() {
        if wanted("foxes") {
            push(foxes(&fox, 1000 / scale, reps, Switch::None), &mut progress);
        }
        if wanted("fading-foxes") {
            push(foxes(&fox, 1000 / scale, reps, Switch::Fade), &mut progress);
        }
        if wanted("inertial-foxes") {
            let r = foxes(&fox, 1000 / scale, reps, Switch::Inertial);
            push(r, &mut progress);
        }
        if wanted("pinned-foxes") {
            push(pinned_foxes(&fox, 1000 / scale, reps), &mut progress);
        }
        if wanted("footed-foxes") {
            push(footed_foxes(&fox, 1000 / scale, reps), &mut progress);
        }
        if wanted("machine-foxes") {
            push(machine_foxes(&fox, 1000 / scale, reps), &mut progress);
        }
    }
    rows
}

/// One Fox as glTF files spawned before characters (and as a Bevy app animates one):
/// every node an entity under its parent, a track per channel of the Run clip, a skin
/// of joint entities (palettes from their propagated transforms), at place `i`.
fn joint_entity_fox(
    world: &mut tendon_ecs::bevy_ecs::world::World,
    asset: &tendon_io::gltf::Asset,
    i: usize,
) {
    use tendon_ecs::bevy_ecs::hierarchy::ChildOf;
    use tendon_ecs::bevy_transform::components::Transform;
    let place = Transform::from_xyz((i % 32) as f32 * 150.0, 0.0, (i / 32) as f32 * 150.0);
    let root = world.spawn(place).id();
    let nodes: Vec<_> = asset
        .nodes
        .iter()
        .map(|n| {
            world
                .spawn(Transform {
                    translation: n.rest.translation,
                    rotation: n.rest.rotation,
                    scale: n.rest.scale,
                })
                .id()
        })
        .collect();
    for (k, n) in asset.nodes.iter().enumerate() {
        let parent = n.parent.map_or(root, |p| nodes[p]);
        world.entity_mut(nodes[k]).insert(ChildOf(parent));
    }
    let Some(clip) = asset.clip("Run").and_then(|c| asset.clips.get(c)) else {
        return;
    };
    for ch in &clip.channels {
        for t in tendon_ecs::load::curve_tracks(&ch.curve) {
            world.spawn(t.on(nodes[ch.node]));
        }
    }
    let Some(skin) = asset.skins.first() else {
        return;
    };
    let js = world
        .spawn(tendon_ecs::JointSkin {
            joints: skin.joints.iter().map(|&j| nodes[j]).collect(),
            names: Vec::new(),
            inverse_bind: skin
                .inverse_bind
                .iter()
                .map(|m| Affine3A::from_mat4(*m))
                .collect(),
        })
        .id();
    let primitives = asset
        .nodes
        .iter()
        .filter(|n| n.skin == Some(0))
        .filter_map(|n| n.mesh.and_then(|m| asset.meshes.get(m)))
        .flat_map(|m| &m.primitives);
    for p in primitives {
        // Import checked the weights: packing cannot fail.
        let weights = tendon_core::skin::PackedInfluences::from_raw(
            p.influences.max(1),
            p.joints.clone(),
            p.weights.clone(),
        )
        .unwrap_or_default();
        world.spawn(SkinnedMesh::new(
            js,
            weights,
            p.positions.clone(),
            p.normals.clone(),
            p.indices.clone(),
        ));
    }
}

/// `count` RiggedFigures playing CesiumMan's walk retargeted every tick (the source
/// clip sampled on CesiumMan's rig, [`Retargeter::run_with`], FK of the target) against
/// the same RiggedFigures playing their own clip (sampled, FK): the run-time cost of
/// retargeting. Characters in parallel; both from `../shared/gltf`.
///
/// [`Retargeter::run_with`]: tendon_core::retarget::Retargeter::run_with
fn retarget(count: usize, reps: usize) -> Row {
    use tendon_core::animation::{SamplingCache, SamplingJob};
    use tendon_core::retarget::{BoneMap, RetargetOptions, RetargetScratch, Retargeter};
    use tendon_core::skeleton::Transform;
    let work = format!("{count} RiggedFigures playing CesiumMan's walk retargeted every tick");
    let shared = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/gltf");
    let load = |f: &str| tendon_io::gltf::load(&shared.join(f)).ok();
    let (Some(cesium), Some(figure)) = (load("CesiumMan.glb"), load("RiggedFigure.glb")) else {
        return row(
            format!("{work}: ../shared/gltf is absent"),
            Timing::NONE,
            "none",
        );
    };
    let (Some(s), Some(t)) = (cesium.skin_rig(0), figure.skin_rig(0)) else {
        return row(format!("{work}: no skins"), Timing::NONE, "none");
    };
    let (Some(walk), Some(own)) = (cesium.rig_clip(&s, 0), figure.rig_clip(&t, 0)) else {
        return row(format!("{work}: no clips"), Timing::NONE, "none");
    };
    let Ok(r) = BoneMap::new(&s.rig, &t.rig, &[])
        .and_then(|m| Retargeter::new(&s.rig, &t.rig, m, RetargetOptions::default()))
    else {
        return row(format!("{work}: the rigs do not map"), Timing::NONE, "none");
    };
    struct Figure {
        time: f32,
        cache: SamplingCache,
        source: Vec<Transform>,
        pose: Vec<Transform>,
        scratch: RetargetScratch,
        locals: Vec<Affine3A>,
        models: Vec<Affine3A>,
    }
    let mut figures: Vec<Figure> = (0..count)
        .map(|i| Figure {
            time: (i as f32 * 0.0137) % walk.duration().max(1e-3),
            cache: SamplingCache::default(),
            source: s.rig.rest.clone(),
            pose: t.rig.rest.clone(),
            scratch: RetargetScratch::default(),
            locals: vec![Affine3A::IDENTITY; t.rig.len()],
            models: vec![Affine3A::IDENTITY; t.rig.len()],
        })
        .collect();
    let fk = |f: &mut Figure| {
        for (l, p) in f.locals.iter_mut().zip(&f.pose) {
            *l = p.to_affine();
        }
        let _ = black_box(
            LocalToModelJob {
                parents: &t.rig.parents,
                locals: &f.locals,
                root: Affine3A::IDENTITY,
                models: &mut f.models,
            }
            .run(),
        );
    };
    let dt = 1.0 / 60.0;
    let tm = paired(reps, |tendon| {
        figures.par_iter_mut().for_each(|f| {
            f.time += dt;
            if tendon {
                let time = f.time % walk.duration().max(1e-3);
                let sampled = SamplingJob {
                    clip: &walk,
                    time,
                    cache: &mut f.cache,
                    rest: &s.rig.rest,
                    out: &mut f.source,
                }
                .run();
                if sampled.is_ok() {
                    let _ = black_box(r.run_with(&f.source, &mut f.pose, &mut f.scratch));
                }
            } else {
                let time = f.time % own.duration().max(1e-3);
                let _ = black_box(
                    SamplingJob {
                        clip: &own,
                        time,
                        cache: &mut f.cache,
                        rest: &t.rig.rest,
                        out: &mut f.pose,
                    }
                    .run(),
                );
            }
            fk(f);
        });
    });
    row(
        work,
        tm,
        "the same RiggedFigures playing their own clip (sampled, FK)",
    )
}

/// Fox.glb: from the repository's assets, else `../shared` beside it.
fn fox() -> Option<tendon_io::gltf::Asset> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    [
        root.join("assets/Fox.glb"),
        root.join("../shared/gltf/Fox.glb"),
    ]
    .iter()
    .find_map(|p| tendon_io::gltf::load(p).ok())
}

/// `count` Foxes at staggered phases, animate + FK + palettes per tick (no CPU
/// skinning): as characters (one entity each, one FK job), against the same Foxes as
/// joint entities (a track per channel, bevy_transform propagation), or with `fade`,
/// characters cross-fading between two clips against the same characters on one clip.
fn foxes(asset: &tendon_io::gltf::Asset, count: usize, reps: usize, fade: Switch) -> Row {
    use tendon_ecs::load::CharacterTemplate;
    let dt = 1.0 / 60.0;
    let Ok(template) = CharacterTemplate::from_gltf(asset, "Fox.glb", 0) else {
        return row(
            "1,000 Foxes: Fox.glb has no skin".into(),
            Timing::NONE,
            "none",
        );
    };
    let characters = |switch: Switch| {
        let mut app = Headless::new();
        spawn_foxes(&mut app, &template, count, switch);
        app
    };
    let (mut tendon_app, mut base_app, work, baseline) = if fade != Switch::None {
        let how = if fade == Switch::Fade {
            "cross-fading"
        } else {
            "in an inertialized transition from"
        };
        (
            characters(fade),
            characters(Switch::None),
            format!("{count} Foxes {how} Run to Walk: animate + FK + palettes, per tick"),
            "the same Foxes playing one clip",
        )
    } else {
        let mut entities = Headless::new();
        entities
            .world_mut()
            .insert_resource(tendon_ecs::SkinTarget::Gpu);
        for i in 0..count {
            joint_entity_fox(entities.world_mut(), asset, i);
        }
        let run = asset.clip("Run").map_or(1.0, |c| asset.clips[c].duration);
        entities
            .world_mut()
            .resource_mut::<tendon_ecs::Clock>()
            .loop_range = Some((0.0, run));
        entities.tick(dt);
        (
            characters(Switch::None),
            entities,
            format!("{count} Foxes (24 joints) running: animate + FK + palettes, per tick"),
            "the same Foxes as joint entities (a track per channel, bevy_transform propagation, a skin of joint entities)",
        )
    };
    let t = paired(reps, |tendon| {
        if tendon {
            tendon_app.tick(dt);
        } else {
            base_app.tick(dt);
        }
    });
    row(work, t, baseline)
}

/// How the Foxes of [`spawn_foxes`] leave Run.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Switch {
    /// They do not.
    None,
    /// Cross-fading to Walk.
    Fade,
    /// Inertialized to Walk.
    Inertial,
}

/// `count` Foxes on a grid playing Run (clip 2) at staggered phases, or switching to
/// Walk (clip 1) over a transition longer than any benchmark; palettes only (no CPU
/// skinning); then one tick.
fn spawn_foxes(
    app: &mut Headless,
    template: &tendon_ecs::load::CharacterTemplate,
    count: usize,
    switch: Switch,
) {
    use tendon_ecs::bevy_transform::components::Transform;
    app.world_mut().insert_resource(tendon_ecs::SkinTarget::Gpu);
    for i in 0..count {
        let at = Transform::from_xyz((i % 32) as f32 * 150.0, 0.0, (i / 32) as f32 * 150.0);
        let e = template.spawn(app.world_mut(), at, 2);
        if let Some(mut a) = app.world_mut().get_mut::<tendon_ecs::Animator>(e) {
            a.0.seek(i as f32 * 0.0137);
            match switch {
                Switch::None => {}
                Switch::Fade => {
                    a.0.cross_fade(1, Default::default(), 1e6, Default::default())
                }
                Switch::Inertial => {
                    let asset = &template.asset;
                    let _ = a.0.inertialize(
                        1,
                        Default::default(),
                        0.0,
                        1e6,
                        &asset.clips,
                        &asset.rig.rest,
                    );
                }
            }
        }
    }
    app.tick(1.0 / 60.0);
}

/// A machine of 6 states and 12 transitions over the Fox's clips (numbers, booleans,
/// triggers, exit times, any-state transitions, a 1D and a 2D blend space), starting in
/// `run` (Run, looping) where `speed` keeps it.
const BENCH_MACHINE: &str = r#"{
  "parameters": [
    { "name": "speed", "type": "number", "default": 3 },
    { "name": "vx", "type": "number" }, { "name": "vz", "type": "number" },
    { "name": "grounded", "type": "bool", "default": true },
    { "name": "jump", "type": "trigger" }, { "name": "look", "type": "trigger" }
  ],
  "initial": "run",
  "states": [
    { "name": "idle", "clip": "Survey" },
    { "name": "walk", "clip": "Walk" },
    { "name": "run", "clip": "Run" },
    { "name": "move", "blend": "speed", "clips": [["Walk", 1], ["Run", 3]] },
    { "name": "strafe", "blend": ["vx", "vz"], "clips": [["Survey", [0, 0]], ["Walk", [0, 1]], ["Run", [0, 3]]] },
    { "name": "look", "clip": "Survey", "loop": false }
  ],
  "transitions": [
    { "from": "idle", "to": "walk", "when": ["speed > 0.5", "speed < 2"] },
    { "from": "idle", "to": "run", "when": "speed >= 2" },
    { "from": "walk", "to": "run", "when": "speed >= 2", "kind": "inertial" },
    { "from": "run", "to": "walk", "when": ["speed < 2", "speed > 0.5"], "kind": "inertial" },
    { "from": "walk", "to": "idle", "when": "speed <= 0.5" },
    { "from": "run", "to": "idle", "when": "speed <= 0.5" },
    { "from": "*", "to": "look", "when": "look", "priority": 5 },
    { "from": "look", "to": "idle", "exit_time": 1.0 },
    { "from": "idle", "to": "move", "when": ["grounded", "speed > 10"] },
    { "from": "move", "to": "idle", "when": "speed <= 0.5" },
    { "from": "*", "to": "strafe", "when": ["jump", "grounded"], "priority": 3 },
    { "from": "strafe", "to": "idle", "exit_time": 2.0 }
  ]
}"#;

/// The Fox tick of [`foxes`] with a 6-state, 12-transition state machine on every Fox
/// (evaluated every tick, holding them in its Run state) against the same Foxes
/// playing Run without one.
fn machine_foxes(asset: &tendon_io::gltf::Asset, count: usize, reps: usize) -> Row {
    use tendon_ecs::load::CharacterTemplate;
    let dt = 1.0 / 60.0;
    let Ok(template) = CharacterTemplate::from_gltf(asset, "Fox.glb", 0) else {
        return row("Fox.glb has no skin".into(), Timing::NONE, "none");
    };
    let names: Vec<&str> = template.asset.clips.iter().map(|c| c.name()).collect();
    let def = match tendon_io::states::parse(BENCH_MACHINE, &names) {
        Ok(d) => std::sync::Arc::new(d),
        Err(e) => return row(format!("state machine: {e}"), Timing::NONE, "none"),
    };
    let (mut a, mut b) = (Headless::new(), Headless::new());
    spawn_foxes(&mut a, &template, count, Switch::None);
    spawn_foxes(&mut b, &template, count, Switch::None);
    let world = a.world_mut();
    let foxes: Vec<_> = world
        .query_filtered::<tendon_ecs::bevy_ecs::entity::Entity, tendon_ecs::bevy_ecs::query::With<tendon_ecs::Animator>>()
        .iter(world)
        .collect();
    for e in foxes {
        world
            .entity_mut(e)
            .insert(tendon_ecs::StateMachine::new(def.clone()));
    }
    // The machine starts its Run from the start: so do the Foxes without one.
    let world = b.world_mut();
    let mut q = world.query::<&mut tendon_ecs::Animator>();
    for mut animator in q.iter_mut(world) {
        animator.0.play(2, Default::default());
    }
    a.tick(dt);
    b.tick(dt);
    let t = paired(reps, |tendon| if tendon { a.tick(dt) } else { b.tick(dt) });
    row(
        format!(
            "{count} Foxes with a state machine (6 states, 12 transitions) evaluated every tick: animate + FK + palettes, per tick"
        ),
        t,
        "the same Foxes playing Run without one",
    )
}

/// Rolling ground under the Fox grid of [`spawn_foxes`]: a 64 × 64 quad heightfield,
/// bumps of ±8 units (a Fox is about 100 long), as a fixed collider.
fn rolling_ground(app: &mut Headless, count: usize) {
    let side = 150.0 * (count.div_ceil(32).max(32)) as f32;
    let (p, idx) = tendon_core::shapes::height_grid(
        glam::Vec2::splat(-150.0),
        glam::Vec2::splat(side - 150.0),
        64,
        |x, z| 8.0 * (x * 0.013).sin() * (z * 0.017).cos(),
    );
    if let Ok(c) = tendon_ecs::Collider::fixed(&p, &idx) {
        app.world_mut().spawn(c);
    }
}

/// The Fox tick of [`foxes`] with every Fox's four paws placed on rolling ground (a ray
/// each, the pelvis lowered, four two-bone solves, paws turned to the slope) against
/// the same Foxes over the same ground without it.
fn footed_foxes(asset: &tendon_io::gltf::Asset, count: usize, reps: usize) -> Row {
    use tendon_ecs::load::CharacterTemplate;
    let dt = 1.0 / 60.0;
    let work = format!("{count} Foxes running with four paws placed on rolling ground, per tick");
    let Ok(template) = CharacterTemplate::from_gltf(asset, "Fox.glb", 0) else {
        return row(work, Timing::NONE, "none");
    };
    let paws = [
        "b_LeftFoot01_017",
        "b_RightFoot01_021",
        "b_LeftHand_011",
        "b_RightHand_08",
    ];
    let foxes = |footed: bool| {
        let mut app = Headless::new();
        rolling_ground(&mut app, count);
        spawn_foxes(&mut app, &template, count, Switch::None);
        if footed {
            let characters: Vec<_> = app
                .world_mut()
                .query_filtered::<tendon_ecs::bevy_ecs::entity::Entity, tendon_ecs::bevy_ecs::query::With<tendon_ecs::Animator>>()
                .iter(app.world())
                .collect();
            for e in characters {
                let feet = paws
                    .iter()
                    .map(|&p| tendon_ecs::JointRef::from(p))
                    .collect();
                app.world_mut()
                    .entity_mut(e)
                    .insert(tendon_ecs::FootPlacement::new(feet, 100.0));
            }
            app.tick(dt);
        }
        app
    };
    let (mut a, mut b) = (foxes(true), foxes(false));
    let t = paired(reps, |tendon| if tendon { a.tick(dt) } else { b.tick(dt) });
    row(
        work,
        t,
        "the same Foxes over the same ground, unplaced (animate + FK + palettes)",
    )
}

/// The Fox tick of [`foxes`] on a pool of pinned workers ([`tendon_ecs::threads`])
/// against the same on as many unpinned workers: where unpinned workers were seen
/// sharing one core.
fn pinned_foxes(asset: &tendon_io::gltf::Asset, count: usize, reps: usize) -> Row {
    use tendon_ecs::load::CharacterTemplate;
    use tendon_ecs::threads::worker_pool_builder_pinned;
    let threads = rayon::current_num_threads();
    let dt = 1.0 / 60.0;
    let work = format!("{count} Foxes running on {threads} workers pinned one per core, per tick");
    let (Ok(template), Ok(pinned), Ok(free)) = (
        CharacterTemplate::from_gltf(asset, "Fox.glb", 0),
        worker_pool_builder_pinned(threads, true).build(),
        worker_pool_builder_pinned(threads, false).build(),
    ) else {
        return row(work, Timing::NONE, "none");
    };
    let foxes = |pool| {
        let mut app = Headless::with_pool(pool);
        spawn_foxes(&mut app, &template, count, Switch::None);
        app
    };
    let (mut a, mut b) = (foxes(pinned), foxes(free));
    let t = paired(reps, |tendon| if tendon { a.tick(dt) } else { b.tick(dt) });
    row(work, t, "the same on unpinned workers")
}

/// What [`paired`] measured.
#[derive(Debug, Clone, Copy)]
struct Timing {
    /// Tendon's median, milliseconds.
    tendon_ms: f64,
    /// The baseline's median, milliseconds.
    base_ms: f64,
    /// Process CPU time over wall time while Tendon's side ran (2 on two busy cores).
    cpu_per_wall: f64,
}

impl Timing {
    /// Nothing was measured.
    const NONE: Self = Self {
        tendon_ms: f64::NAN,
        base_ms: f64::NAN,
        cpu_per_wall: f64::NAN,
    };
}

/// Medians in milliseconds of `work(true)` (Tendon) and `work(false)` (the baseline),
/// timed alternately so that the machine's drift from minute to minute hits both alike,
/// and the CPU/wall ratio of Tendon's runs.
fn paired(reps: usize, mut work: impl FnMut(bool)) -> Timing {
    let (mut cpu, mut wall) = (0.0, 0.0);
    let mut time = |tendon: bool| {
        let c = tendon_ecs::threads::process_cpu_seconds();
        let s = Instant::now();
        work(tendon);
        let ms = s.elapsed().as_secs_f64() * 1e3;
        if tendon {
            cpu += tendon_ecs::threads::process_cpu_seconds() - c;
            wall += ms * 1e-3;
        }
        ms
    };
    time(true);
    time(false);
    // At least `reps` pairs, and more (up to 20 times as many) until half a second has
    // been timed: a row of a millisecond or less needs hundreds of pairs for its median
    // to settle on a shared machine.
    let started = Instant::now();
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    while ta.len() < reps || (started.elapsed().as_secs_f64() < 0.5 && ta.len() < reps * 20) {
        ta.push(time(true));
        tb.push(time(false));
    }
    ta.sort_by(f64::total_cmp);
    tb.sort_by(f64::total_cmp);
    Timing {
        tendon_ms: ta[ta.len() / 2],
        base_ms: tb[tb.len() / 2],
        cpu_per_wall: if wall > 0.0 { cpu / wall } else { f64::NAN },
    }
}

fn row(work: String, t: Timing, baseline: &str) -> Row {
    Row {
        work,
        tendon_ms: t.tendon_ms,
        baseline: baseline.to_owned(),
        baseline_ms: t.base_ms,
        ratio: t.tendon_ms / t.base_ms,
        cpu_per_wall: t.cpu_per_wall,
    }
}

#[path = "../../tendon_core/benches/support/workloads.rs"]
mod workloads;
use workloads::{FK_JOINTS, Lcg, fk_rigs, naive_fk, skin_workload};

fn splines(tracks: usize, reps: usize) -> Row {
    let mut rng = Lcg(1);
    let splines: Vec<Spline<Vec3>> = (0..tracks)
        .map(|_| {
            let knots: Vec<(f32, Vec3)> = (0..20).map(|k| (k as f32 * 0.5, rng.vec())).collect();
            Spline::from_knots(Interpolation::CatmullRom, &knots).unwrap_or_default()
        })
        .collect();
    let baked = BakedTracks::new(&splines);
    let mut cursors = vec![Cursor::default(); tracks];
    let mut out = vec![Vec3::ZERO; tracks];
    let mut t = 0.0;
    let t = paired(reps, |tendon| {
        if tendon {
            t = (t + 0.0137) % 9.5;
            baked.sample_all(t, &mut cursors, &mut out);
            black_box(&out);
        } else {
            t = (t + 0.0137) % 9.5;
            for (o, s) in out.iter_mut().zip(&splines) {
                *o = s.at(t);
            }
            black_box(&out);
        }
    });
    row(
        format!("spline sampling, {tracks} Vec3 Catmull-Rom tracks × 20 keys, 1 core"),
        t,
        "Spline::at (binary search per call)",
    )
}

fn fk(skeletons: usize, reps: usize) -> Row {
    const JOINTS: usize = FK_JOINTS;
    let (parents, locals) = fk_rigs(skeletons, &mut Lcg(2));
    let mut models = vec![vec![Affine3A::IDENTITY; JOINTS]; skeletons];
    let t = paired(reps, |tendon| {
        if tendon {
            locals
                .par_iter()
                .zip(models.par_iter_mut())
                .for_each(|(l, m)| {
                    let job = LocalToModelJob {
                        parents: &parents,
                        locals: l,
                        root: Affine3A::IDENTITY,
                        models: m,
                    };
                    let _ = black_box(job.run());
                });
        } else {
            locals
                .par_iter()
                .zip(models.par_iter_mut())
                .for_each(|(l, m)| {
                    naive_fk(&parents, l, m);
                    black_box(m);
                });
        }
    });
    row(
        format!("FK, {skeletons} skeletons × {JOINTS} joints"),
        t,
        "naive per-joint path product",
    )
}

fn skinning(vertices: usize, reps: usize) -> Row {
    const JOINTS: usize = 64;
    let workloads::SkinWorkload {
        positions,
        normals,
        influences: packed,
        palette,
    } = skin_workload(vertices, JOINTS, &mut Lcg(3));
    let (mut op, mut on) = (vec![Vec3::ZERO; vertices], vec![Vec3::ZERO; vertices]);
    // The skinning job's own chunk size.
    let chunk = 16 * 1024;
    let t = paired(reps, |tendon| {
        if tendon {
            let job = SkinningJob {
                palette: Palette::Linear(&palette),
                influences: &packed,
                positions: &positions,
                normals: &normals,
                out_positions: &mut op,
                out_normals: &mut on,
            };
            let _ = black_box(job.run_parallel());
        } else {
            op.par_chunks_mut(chunk)
                .zip(on.par_chunks_mut(chunk))
                .zip(positions.par_chunks(chunk).zip(normals.par_chunks(chunk)))
                .zip(packed.joints().par_chunks(chunk * 4))
                .zip(packed.weights().par_chunks(chunk * 4))
                .for_each(|((((op, on), (p, n)), j), w)| {
                    op.copy_from_slice(p);
                    on.copy_from_slice(n);
                    let js = j.iter().fold(0u32, |a, &x| a.wrapping_add(x as u32));
                    let ws = w.iter().fold(0u32, |a, &x| a ^ x.to_bits());
                    black_box((js, ws));
                });
        }
    });
    row(
        format!("linear blend skinning, {vertices} vertices × 4 influences, positions + normals"),
        t,
        "streaming the same bytes",
    )
}

fn particles(count: usize, quick: bool, reps: usize) -> Row {
    let rings = if quick { 70 } else { 224 };
    let (p, idx) = uv_sphere(1.0, rings, rings);
    let collider = StaticCollider::new(&p, &idx);
    let Ok(collider) = collider else {
        return row("particles (collider failed)".into(), Timing::NONE, "");
    };
    let mut rng = Lcg(4);
    let params = EmitterParams {
        gravity: Vec3::new(0.0, -9.8, 0.0),
        radius: 0.01,
        initial_velocity: 0.0,
        spread_angle: 0.0,
        lifetime: 1e9,
        rate: 0.0,
        step_size: 1.0 / 60.0,
        seed: 1,
        integrator: Default::default(),
    };
    let start: Vec<Particle> = (0..count)
        .map(|_| Particle {
            position: rng.vec() * 0.5,
            velocity: rng.vec() * 3.0,
            age: 1e9,
        })
        .collect();
    let Ok(mut system) = ParticleSystem::new(params) else {
        return row("particles (bad parameters)".into(), Timing::NONE, "");
    };
    let t = paired(reps, |tendon| {
        if tendon {
            system.particles.clone_from(&start);
            system.step(&collider, &Affine3A::IDENTITY);
            black_box(&system.particles);
        } else {
            let hits: usize = start
                .par_iter()
                .filter(|q| {
                    collider
                        .closest_hit(
                            Vec3A::from(q.position),
                            Vec3A::from(q.velocity.normalize_or(Vec3::Y)),
                            f32::INFINITY,
                        )
                        .is_some()
                })
                .count();
            black_box(hits);
        }
    });
    row(
        format!(
            "particle step, {count} particles in a {}-triangle sphere",
            collider.triangle_count()
        ),
        t,
        "the collider casting the same rays, nothing else",
    )
}

/// Particles in a sphere that breathes (its wall moves 2 cm in or out a step, known only
/// by its vertices, as a skinned collider's): refit, carry what the wall swept, step.
fn deforming_particles(count: usize, quick: bool, reps: usize) -> Row {
    let rings = if quick { 70 } else { 224 };
    let (p, idx) = uv_sphere(1.0, rings, rings);
    let shapes: [Vec<Vec3>; 2] = [p.clone(), p.iter().map(|&v| v * 0.98).collect()];
    let Ok(mut collider) = DeformableCollider::new(&p, &idx) else {
        return row(
            "deforming particles (collider failed)".into(),
            Timing::NONE,
            "",
        );
    };
    let mut rng = Lcg(5);
    let params = EmitterParams {
        gravity: Vec3::new(0.0, -9.8, 0.0),
        radius: 0.01,
        rate: 0.0,
        lifetime: 1e9,
        step_size: 1.0 / 60.0,
        ..Default::default()
    };
    // Half of them within 5 cm of the wall, so a step's motion reaches many.
    let start: Vec<Particle> = (0..count)
        .map(|k| {
            let dir = rng.vec().normalize_or(Vec3::Y);
            let r = if k % 2 == 0 { 0.95 } else { 0.5 } * (0.9 + 0.05 * rng.vec().x.abs());
            Particle {
                position: dir * r,
                velocity: rng.vec() * 3.0,
                age: 1e9,
            }
        })
        .collect();
    let Ok(mut system) = ParticleSystem::new(params) else {
        return row(
            "deforming particles (bad parameters)".into(),
            Timing::NONE,
            "",
        );
    };
    let mut flip = 0;
    let t = paired(reps, |tendon| {
        flip ^= 1;
        let _ = collider.refit(&shapes[flip]);
        system.particles.clone_from(&start);
        if tendon {
            system.carry_deforming(&collider, 1.0 / 60.0);
        }
        system.step(&collider, &Affine3A::IDENTITY);
        black_box(&system.particles);
    });
    row(
        format!(
            "particle step, {count} particles in a breathing {}-triangle sphere (refit, carry, step)",
            idx.len() / 3
        ),
        t,
        "the same refit and step without the carry",
    )
}

fn crowd(characters: usize, reps: usize) -> Row {
    let mut app = Headless::new();
    scenes::crowd(app.world_mut(), characters);
    let dt: f32 = 1.0 / 60.0;
    app.tick(f64::from(dt));
    // The same data, for the same work straight on tendon_core: sample the clip, pose,
    // palette, skin (with scratch allocated once, as the ECS has it).
    /// FK's buffers: parents, locals, models, and each bone's inverse bind.
    #[derive(Clone)]
    struct Fk {
        parents: Vec<u32>,
        locals: Vec<Affine3A>,
        models: Vec<Affine3A>,
        inverse_bind: Vec<Affine3A>,
    }
    type Item = (
        SkeletonClips,
        tendon_ecs::Skeleton,
        Affine3A,
        SkinnedMesh,
        Vec<Cursor>,
        Vec<Vec3>,
        Vec<Affine3A>,
        Fk,
    );
    let world = app.world_mut();
    let mut items: Vec<Item> = world
        .query::<(
            &SkeletonClips,
            &tendon_ecs::Skeleton,
            &tendon_ecs::CharacterPose,
            &SkinnedMesh,
        )>()
        .iter(world)
        .map(|(c, s, p, m)| {
            let n = c.0[0].bones.len();
            let bones = s.rig.bones.len();
            let palette = vec![Affine3A::IDENTITY; bones];
            let mut fk = Fk {
                parents: s.rig.parents(),
                locals: vec![Affine3A::IDENTITY; bones],
                models: vec![Affine3A::IDENTITY; bones],
                inverse_bind: vec![Affine3A::IDENTITY; bones],
            };
            s.rig.inverse_bind_into(&mut fk.inverse_bind);
            (
                c.clone(),
                s.clone(),
                p.world,
                m.clone(),
                vec![Cursor::default(); n],
                vec![Vec3::ZERO; n],
                palette,
                fk,
            )
        })
        .collect();
    let mut time = app.clock().sample_time();
    let t = paired(reps, |tendon| {
        if tendon {
            app.tick(f64::from(dt));
            return;
        }
        time += dt;
        items.par_iter_mut().for_each(
            |(clips, skeleton, world, mesh, cursors, poses, palette, fk)| {
                let clip = &clips.0[0];
                let t = (time - clip.start).rem_euclid(clip.length);
                clip.poses.sample_all(t, cursors, poses);
                for (&b, &p) in clip.bones.iter().zip(poses.iter()) {
                    skeleton.rig.bones[b as usize].pose = p;
                }
                skeleton.rig.current_locals_into(&mut fk.locals);
                let _ = LocalToModelJob {
                    parents: &fk.parents,
                    locals: &fk.locals,
                    root: Affine3A::IDENTITY,
                    models: &mut fk.models,
                }
                .run();
                for ((o, m), ibm) in palette.iter_mut().zip(&fk.models).zip(&fk.inverse_bind) {
                    *o = *world * (*m * *ibm);
                }
                let job = SkinningJob {
                    palette: Palette::Linear(palette),
                    influences: &mesh.weights,
                    positions: &mesh.bind_positions,
                    normals: &mesh.bind_normals,
                    out_positions: &mut mesh.positions,
                    out_normals: &mut mesh.normals,
                };
                let _ = black_box(job.run());
            },
        );
    });
    let joints = items.first().map_or(0, |i| i.1.rig.bones.len());
    let verts = items.first().map_or(0, |i| i.3.bind_positions.len());
    row(
        format!(
            "crowd tick (animate + FK + skin), {characters} characters × {joints} joints × {verts} vertices, ECS"
        ),
        t,
        "the same work called on tendon_core directly",
    )
}
