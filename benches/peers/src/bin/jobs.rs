//! Where Tendon's cross-fade time goes: its jobs on 1,000 Fox instances at staggered
//! phases, one thread, each job timed over all instances in turn (no ECS), then the
//! player's whole fade. `cargo run --release --ignore-rust-version --bin jobs`.

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use tendon_ecs::tendon_core::animation::{
    AnimationPlayer, BlendLayer, BlendingJob, PoseScratch, SamplingCache, SamplingJob,
};
use tendon_ecs::tendon_core::glam::Affine3A;
use tendon_ecs::tendon_core::skeleton::{LocalToModelJob, Transform};

const COUNT: usize = 1000;
const TICKS: usize = 600;
const WARM_UP: usize = 100;

fn main() {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let asset = tendon_io::gltf::load(&assets).expect("Fox.glb");
    let rig = asset.skin_rig(0).expect("a skin");
    let (walk, run) = (
        Arc::new(asset.rig_clip(&rig, 1).expect("Walk")),
        Arc::new(asset.rig_clip(&rig, 2).expect("Run")),
    );
    let clips = [walk.clone(), run.clone()];
    let (rest, n) = (&rig.rig.rest, rig.rig.len());
    let poses = || vec![vec![Transform::IDENTITY; n]; COUNT];
    let (mut a, mut b, mut out) = (poses(), poses(), poses());
    let (mut ca, mut cb) = (
        vec![SamplingCache::default(); COUNT],
        vec![SamplingCache::default(); COUNT],
    );
    let mut locals = vec![vec![Affine3A::IDENTITY; n]; COUNT];
    let mut models = locals.clone();
    let mut players: Vec<AnimationPlayer> = (0..COUNT)
        .map(|i| {
            let mut p = AnimationPlayer::playing(1);
            p.seek(i as f32 * 0.0137);
            p.cross_fade(0, Default::default(), 1e6, Default::default());
            p
        })
        .collect();
    let mut scratch = PoseScratch::default();
    let names = ["sample Run", "sample Walk", "blend 2", "FK", "player fade"];
    let mut seconds = [0f64; 5];
    for tick in 0..TICKS {
        let at = |i: usize, d: f32| (tick as f32 / 60.0 + i as f32 * 0.0137) % d;
        let mut marks = [Instant::now(); 6];
        for i in 0..COUNT {
            let job = SamplingJob {
                clip: &run,
                time: at(i, run.duration()),
                cache: &mut ca[i],
                rest,
                out: &mut a[i],
            };
            job.run().expect("fits");
        }
        marks[1] = Instant::now();
        for i in 0..COUNT {
            let job = SamplingJob {
                clip: &walk,
                time: at(i, walk.duration()),
                cache: &mut cb[i],
                rest,
                out: &mut b[i],
            };
            job.run().expect("fits");
        }
        marks[2] = Instant::now();
        for i in 0..COUNT {
            let layers = [BlendLayer::new(&a[i], 0.4), BlendLayer::new(&b[i], 0.6)];
            let job = BlendingJob {
                layers: &layers,
                additive: &[],
                rest,
                threshold: 0.1,
                out: &mut out[i],
            };
            job.run().expect("fits");
        }
        marks[3] = Instant::now();
        for i in 0..COUNT {
            for (l, t) in locals[i].iter_mut().zip(&out[i]) {
                *l = t.to_affine();
            }
            let job = LocalToModelJob {
                parents: &rig.rig.parents,
                locals: &locals[i],
                root: Affine3A::IDENTITY,
                models: &mut models[i],
            };
            job.run().expect("parents first");
        }
        marks[4] = Instant::now();
        for (p, o) in players.iter_mut().zip(&mut out) {
            p.advance(1.0 / 60.0, &clips, &[]);
            p.pose_with(&clips, rest, o, &mut scratch).expect("fits");
        }
        marks[5] = Instant::now();
        if tick >= WARM_UP {
            for (s, w) in seconds.iter_mut().zip(marks.windows(2)) {
                *s += (w[1] - w[0]).as_secs_f64();
            }
        }
        black_box(&models);
    }
    print!("{COUNT} Foxes, ms per tick, one thread:");
    for (name, s) in names.iter().zip(seconds) {
        print!("  {name} {:.3}", s / (TICKS - WARM_UP) as f64 * 1e3);
    }
    println!();
    // The same jobs on one instance's buffers, 1,000 times a tick at the instances'
    // times: the compute alone, every buffer in L1.
    let mut hot = [0f64; 3];
    for tick in 0..TICKS {
        let at = |i: usize, d: f32| (tick as f32 / 60.0 + i as f32 * 0.0137) % d;
        let t0 = Instant::now();
        for i in 0..COUNT {
            let (clip, cache, pose) = if i % 2 == 0 {
                (&run, &mut ca[0], &mut a[0])
            } else {
                (&walk, &mut cb[0], &mut b[0])
            };
            let job = SamplingJob {
                clip,
                time: at(i, clip.duration()),
                cache,
                rest,
                out: pose,
            };
            job.run().expect("fits");
        }
        let t1 = Instant::now();
        for _ in 0..COUNT {
            let layers = [BlendLayer::new(&a[0], 0.4), BlendLayer::new(&b[0], 0.6)];
            let job = BlendingJob {
                layers: &layers,
                additive: &[],
                rest,
                threshold: 0.1,
                out: &mut out[0],
            };
            job.run().expect("fits");
            black_box(&out[0]);
        }
        let t2 = Instant::now();
        for i in 0..COUNT {
            let p = &mut players[i % 2];
            p.advance(1.0 / 60.0 / COUNT as f32, &clips, &[]);
            p.pose_with(&clips, rest, &mut out[0], &mut scratch).expect("fits");
        }
        let t3 = Instant::now();
        if tick >= WARM_UP {
            for (s, d) in hot.iter_mut().zip([t1 - t0, t2 - t1, t3 - t2]) {
                *s += d.as_secs_f64();
            }
        }
    }
    print!("in L1, ms per 1,000:");
    for (name, s) in ["sample Run/Walk", "blend 2", "player fade"].iter().zip(hot) {
        print!("  {name} {:.3}", s / (TICKS - WARM_UP) as f64 * 1e3);
    }
    println!();
}
