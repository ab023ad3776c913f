//! Tendon's sampling + FK on the Fox's Run clip, for ozz-animation's SamplingJob +
//! LocalToModelJob beside it (../ozz/sampling_driver.cc): COUNT characters at staggered
//! times on one thread, each tick a `SamplingJob` (its own cache) and a
//! `LocalToModelJob` per character. Prints the median milliseconds per tick; with
//! `--check FILE` (ozz's joint positions of character 0 at `--at`), compares Tendon's
//! joint by joint name first.
//!
//!   tendon_peer_sampling FOX.glb [--count 1000] [--reps 200] [--check F --at T]

use std::time::Instant;

use glam::{Affine3A, Vec3};
use tendon_core::animation::{SamplingCache, SamplingJob};
use tendon_core::skeleton::{LocalToModelJob, Transform};
use tendon_ecs::load::CharacterTemplate;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let Some(path) = args.get(1) else {
        eprintln!("usage: tendon_peer_sampling FOX.glb [--count N] [--reps R] [--check F --at T]");
        std::process::exit(2);
    };
    let count: usize = flag("--count").and_then(|c| c.parse().ok()).unwrap_or(1000);
    let reps: usize = flag("--reps").and_then(|c| c.parse().ok()).unwrap_or(200);
    let at: f32 = flag("--at").and_then(|c| c.parse().ok()).unwrap_or(0.5);
    let asset = tendon_io::gltf::load(std::path::Path::new(path)).expect("the Fox loads");
    let t = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).expect("a skin");
    let rig = &t.asset.rig;
    let run = t.asset.clip("Run").expect("a Run clip");
    let clip = &t.asset.clips[run];
    let n = rig.len();
    let duration = clip.duration();
    struct Character {
        cache: SamplingCache,
        locals: Vec<Transform>,
        models: Vec<Affine3A>,
    }
    let mut chars: Vec<Character> = (0..count)
        .map(|_| Character {
            cache: SamplingCache::default(),
            locals: vec![Transform::IDENTITY; n],
            models: vec![Affine3A::IDENTITY; n],
        })
        .collect();
    let tick = |t: f32, chars: &mut [Character]| {
        for (i, c) in chars.iter_mut().enumerate() {
            let time = (t + i as f32 * 0.0137).rem_euclid(duration);
            SamplingJob {
                clip,
                time,
                cache: &mut c.cache,
                rest: &rig.rest,
                out: &mut c.locals,
            }
            .run()
            .expect("the clip fits the rig");
            LocalToModelJob {
                parents: &rig.parents,
                locals: &c.locals,
                root: Affine3A::IDENTITY,
                models: &mut c.models,
            }
            .run()
            .expect("parents come first");
        }
    };
    if let Some(check) = flag("--check") {
        tick(at, &mut chars);
        let text = std::fs::read_to_string(&check).expect("ozz's positions");
        let (mut worst, mut compared) = (0.0f32, 0);
        for line in text.lines() {
            let mut w = line.split_whitespace();
            let (Some(name), Some(x), Some(y), Some(z)) = (w.next(), w.next(), w.next(), w.next())
            else {
                continue;
            };
            let Some(j) = rig.names.iter().position(|n| n == name) else {
                continue;
            };
            let p = |s: &str| s.parse::<f32>().unwrap_or(f32::NAN);
            let ozz = Vec3::new(p(x), p(y), p(z));
            let ours = Vec3::from(chars[0].models[j].translation);
            worst = worst.max(ozz.distance(ours));
            compared += 1;
        }
        println!(
            "check: {compared} joints by name at {at} s, largest difference from ozz {worst:.3e} (Fox units, cm)"
        );
    }
    let dt = 1.0 / 60.0;
    let mut t = 0.0;
    tick(t, &mut chars);
    let mut ms: Vec<f64> = (0..reps)
        .map(|_| {
            t += dt;
            let s = Instant::now();
            tick(t, &mut chars);
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let sum: f32 = chars.iter().map(|c| c.models[n - 1].translation.x).sum();
    println!(
        "Tendon sampling + local-to-model, {count} characters x {n} joints: {:.3} ms a tick (median of {reps}; checksum {sum:.3e})",
        ms[ms.len() / 2]
    );
}
