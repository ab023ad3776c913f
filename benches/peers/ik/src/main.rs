//! The Rust half of the two-bone IK comparison with ozz-animation (see ../README.md).
//!
//! - `tendon_peer_ik write FILE [--count N]`: random two-bone chains (model-space start,
//!   mid and end joints, a target within 1.1 reaches of the start, a pole, the hinge),
//!   the workload both sides solve.
//! - `tendon_peer_ik time FILE [--reps R] [--check OZZ_OUT]`: solves each with Tendon's
//!   `TwoBoneIkJob` on one thread and prints the minimum and median ns per solve; with
//!   `--check` it applies both sides' corrections and reports how far apart the mid and
//!   end joints land, and how far each end lands from a reachable target.

use std::hint::black_box;
use std::time::Instant;

use glam::{Affine3A, Quat, Vec3};
use tendon_core::skeleton::{TwoBoneIk, TwoBoneIkJob};

/// One chain as written: three affine joints (4 columns of 3), target, pole, hinge
/// (Tendon's: upper × lower, the way the chain bends), twist, soften, weight.
struct Chain {
    start: Affine3A,
    mid: Affine3A,
    end: Affine3A,
    target: Vec3,
    pole: Vec3,
    mid_axis: Vec3,
    twist: f32,
    soften: f32,
    weight: f32,
}

/// xorshift64*: the same chains on every machine.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
    fn direction(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.range(-1., 1.), self.range(-1., 1.), self.range(-1., 1.));
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
    fn rotation(&mut self) -> Quat {
        Quat::from_axis_angle(self.direction(), self.range(0.0, std::f32::consts::TAU))
    }
}

fn chains(count: usize) -> Vec<Chain> {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    (0..count)
        .map(|i| {
            let (l1, l2) = (rng.range(0.3, 1.0), rng.range(0.3, 1.0));
            let start = Affine3A::from_rotation_translation(rng.rotation(), rng.direction());
            let bend = rng.range(0.2, 2.5);
            let mid = start
                * Affine3A::from_rotation_translation(
                    Quat::from_rotation_z(bend),
                    Vec3::new(l1, 0.0, 0.0),
                );
            let end = mid * Affine3A::from_translation(Vec3::new(l2, 0.0, 0.0));
            let reach = l1 + l2;
            let target = Vec3::from(start.translation)
                + rng.direction() * reach * rng.range(0.05, 1.1);
            Chain {
                start,
                mid,
                end,
                target,
                pole: rng.direction(),
                mid_axis: Vec3::Z,
                twist: if i % 2 == 0 { 0.0 } else { rng.range(-3.0, 3.0) },
                soften: 1.0,
                weight: 1.0,
            }
        })
        .collect()
}

fn push_affine(out: &mut Vec<f32>, m: &Affine3A) {
    for c in [m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis, m.translation] {
        out.extend_from_slice(&c.to_array());
    }
}

fn affine(f: &[f32]) -> Affine3A {
    Affine3A::from_cols_slice(&f[..12])
}

fn write(path: &str, count: usize) {
    let mut floats = Vec::with_capacity(count * 48);
    for c in chains(count) {
        push_affine(&mut floats, &c.start);
        push_affine(&mut floats, &c.mid);
        push_affine(&mut floats, &c.end);
        floats.extend_from_slice(&c.target.to_array());
        floats.extend_from_slice(&c.pole.to_array());
        floats.extend_from_slice(&c.mid_axis.to_array());
        floats.extend_from_slice(&[c.twist, c.soften, c.weight]);
    }
    let mut bytes = b"TIK2".to_vec();
    bytes.extend_from_slice(&(count as u32).to_le_bytes());
    bytes.extend(floats.iter().flat_map(|f| f.to_le_bytes()));
    std::fs::write(path, bytes).expect("the workload is written");
    println!("wrote {count} chains to {path}");
}

fn read(path: &str) -> Vec<Chain> {
    let bytes = std::fs::read(path).expect("the workload reads");
    assert_eq!(&bytes[..4], b"TIK2", "not a workload");
    let n = u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
    let floats: Vec<f32> = bytes[8..]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(floats.len(), n * 48, "a truncated workload");
    floats
        .chunks_exact(48)
        .map(|v| Chain {
            start: affine(&v[0..]),
            mid: affine(&v[12..]),
            end: affine(&v[24..]),
            target: Vec3::from_slice(&v[36..]),
            pole: Vec3::from_slice(&v[39..]),
            mid_axis: Vec3::from_slice(&v[42..]),
            twist: v[45],
            soften: v[46],
            weight: v[47],
        })
        .collect()
}

fn job(c: &Chain) -> TwoBoneIkJob {
    TwoBoneIkJob {
        parent: Affine3A::IDENTITY,
        start: c.start,
        mid: c.mid,
        end: c.end.translation.into(),
        target: c.target,
        pole: c.pole,
        mid_axis: c.mid_axis,
        twist: c.twist,
        soften: c.soften,
        weight: c.weight,
    }
}

/// Where the mid and end joints land with these local corrections (parent identity).
fn solved(c: &Chain, start_c: Quat, mid_c: Quat) -> (Vec3, Vec3) {
    let (s, r, t) = c.start.to_scale_rotation_translation();
    let start = Affine3A::from_scale_rotation_translation(s, TwoBoneIk::apply(r, start_c), t);
    let mid_local = c.start.inverse() * c.mid;
    let (ms, mr, mt) = mid_local.to_scale_rotation_translation();
    let mid = start * Affine3A::from_scale_rotation_translation(ms, TwoBoneIk::apply(mr, mid_c), mt);
    let end = mid * (c.mid.inverse() * c.end);
    (mid.translation.into(), end.translation.into())
}

fn time(path: &str, reps: usize, check: Option<&str>) {
    let chains = read(path);
    let n = chains.len();
    let mut out = vec![TwoBoneIk::NONE; n];
    let mut times = Vec::with_capacity(reps);
    let mut failed = 0;
    for _ in 0..reps {
        let t0 = Instant::now();
        for (c, o) in chains.iter().zip(out.iter_mut()) {
            match job(black_box(c)).run() {
                Ok(r) => *o = r,
                Err(_) => failed += 1,
            }
        }
        black_box(&out);
        times.push(t0.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "Tendon TwoBoneIkJob: {n} chains, min {:.1} ns, median {:.1} ns per solve{}",
        times[0],
        times[times.len() / 2],
        if failed > 0 { " (some runs failed validation)" } else { "" }
    );
    let Some(ozz) = check else { return };
    let bytes = std::fs::read(ozz).expect("ozz's corrections read");
    let q: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(q.len(), n * 9, "ozz wrote another number of chains");
    let (mut apart, mut tendon_off, mut ozz_off, mut reachable, mut agree) = (0f32, 0f32, 0f32, 0, 0);
    for (i, c) in chains.iter().enumerate() {
        let v = &q[i * 9..];
        let (oz_s, oz_m) = (Quat::from_slice(&v[0..4]), Quat::from_slice(&v[4..8]));
        let (tm, te) = solved(c, out[i].start_correction, out[i].mid_correction);
        let (om, oe) = solved(c, oz_s, oz_m);
        apart = apart.max(tm.distance(om)).max(te.distance(oe));
        if out[i].reached {
            reachable += 1;
            tendon_off = tendon_off.max(te.distance(c.target));
            ozz_off = ozz_off.max(oe.distance(c.target));
        }
        agree += usize::from(out[i].reached == (v[8] != 0.0));
    }
    println!(
        "check: mid and end joints at most {apart:.2e} apart; over the {reachable} reachable targets the end lands at most {tendon_off:.2e} (Tendon) and {ozz_off:.2e} (ozz) from them; both say reached alike on {agree} of {n}"
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    match (args.get(1).map(String::as_str), args.get(2)) {
        (Some("write"), Some(path)) => {
            write(path, flag("--count").and_then(|c| c.parse().ok()).unwrap_or(4096))
        }
        (Some("time"), Some(path)) => time(
            path,
            flag("--reps").and_then(|r| r.parse().ok()).unwrap_or(200),
            flag("--check").as_deref(),
        ),
        _ => eprintln!("usage: tendon_peer_ik write FILE [--count N] | time FILE [--reps R] [--check OZZ_OUT]"),
    }
}
