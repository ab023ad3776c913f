//! Tendon's half of the skinning comparison with ozz-animation's `SkinningJob`
//! (`ozz/compare.sh` runs both in turn; see the README here).
//!
//! - `skin write FILE [--vertices N]` writes the workload (the one `tendon bench` and
//!   the criterion benchmarks skin: 64 rigid joints, 4 influences a vertex, 1M vertices
//!   by default) for ozz's driver to read, so both sides skin the same bytes.
//! - `skin time [--vertices N] [--threads T] [--reps R] [--check OZZ_OUT]` times
//!   Tendon's `SkinningJob` on that workload (one thread: `run`; more: `run_parallel`
//!   on a pool of `T`) and prints the minimum and median of `R` runs, and with
//!   `--check`, how far ozz's output (written by the driver's `--out`) is from Tendon's.

#[path = "../../../../crates/tendon_core/benches/support/workloads.rs"]
#[allow(dead_code)]
mod workloads;

use std::hint::black_box;
use std::io::Write;
use std::time::Instant;

use tendon_core::glam::Vec3;
use tendon_core::skin::{Palette, SkinningJob};
use workloads::{Lcg, SkinWorkload, skin_workload};

const JOINTS: usize = 64;
const MAGIC: &[u8; 4] = b"TSKN";

fn flag(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn number(args: &[String], name: &str, default: usize) -> usize {
    flag(args, name).map_or(default, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{name} takes a count, not `{v}`"))
    })
}

fn workload(vertices: usize) -> SkinWorkload {
    skin_workload(vertices, JOINTS, &mut Lcg(3))
}

/// Little-endian: magic, vertices, joints, then the palette (3×4 column-major per
/// joint), joint indices (u16 × 4), weights (f32 × 4), positions and normals (f32 × 3).
fn write(path: &str, w: &SkinWorkload) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    out.write_all(MAGIC)?;
    out.write_all(&(w.positions.len() as u32).to_le_bytes())?;
    out.write_all(&(w.palette.len() as u32).to_le_bytes())?;
    let floats = |out: &mut std::io::BufWriter<std::fs::File>, fs: &[f32]| {
        fs.iter().try_for_each(|f| out.write_all(&f.to_le_bytes()))
    };
    for m in &w.palette {
        let c = m.to_cols_array();
        floats(&mut out, &c)?;
    }
    for j in w.influences.joints() {
        out.write_all(&j.to_le_bytes())?;
    }
    floats(&mut out, w.influences.weights())?;
    for v in w.positions.iter().chain(&w.normals) {
        floats(&mut out, &v.to_array())?;
    }
    out.flush()
}

fn read_output(path: &str, n: usize) -> (Vec<Vec3>, Vec<Vec3>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert_eq!(bytes.len(), n * 24, "{path}: not {n} positions and normals");
    let v = |i: usize| {
        let f = |k: usize| f32::from_le_bytes(bytes[i * 12 + k * 4..][..4].try_into().unwrap());
        Vec3::new(f(0), f(1), f(2))
    };
    ((0..n).map(v).collect(), (n..2 * n).map(v).collect())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let vertices = number(&args, "--vertices", 1 << 20);
    match args.first().map(String::as_str) {
        Some("write") => {
            let path = args.get(1).expect("skin write FILE");
            write(path, &workload(vertices)).unwrap_or_else(|e| panic!("{path}: {e}"));
        }
        Some("time") => {
            let threads = number(&args, "--threads", 1);
            let reps = number(&args, "--reps", 50).max(1);
            let w = workload(vertices);
            let (mut op, mut on) = (vec![Vec3::ZERO; vertices], vec![Vec3::ZERO; vertices]);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            let skin = |op: &mut [Vec3], on: &mut [Vec3]| {
                let job = SkinningJob {
                    palette: Palette::Linear(&w.palette),
                    influences: &w.influences,
                    positions: &w.positions,
                    normals: &w.normals,
                    out_positions: op,
                    out_normals: on,
                };
                let r = if threads == 1 {
                    job.run()
                } else {
                    pool.install(|| job.run_parallel())
                };
                r.expect("a valid job");
            };
            skin(&mut op, &mut on);
            let mut ms: Vec<f64> = (0..reps)
                .map(|_| {
                    let t = Instant::now();
                    skin(&mut op, &mut on);
                    black_box((&op, &on));
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            ms.sort_by(f64::total_cmp);
            println!(
                "tendon  {threads} thread(s), {vertices} vertices: min {:.3} ms, median {:.3} ms",
                ms[0],
                ms[ms.len() / 2]
            );
            if let Some(path) = flag(&args, "--check") {
                let (p, n) = read_output(&path, vertices);
                let dp = p
                    .iter()
                    .zip(&op)
                    .map(|(a, b)| a.distance(*b))
                    .fold(0.0f32, f32::max);
                let dn = n
                    .iter()
                    .zip(&on)
                    .map(|(a, b)| a.normalize_or_zero().angle_between(*b))
                    .fold(0.0f32, f32::max);
                println!(
                    "ozz's output against Tendon's: positions within {dp:.2e}, normals within {dn:.2e} rad"
                );
            }
        }
        _ => {
            eprintln!("usage: skin write FILE | skin time [--threads T] [--reps R] [--check FILE]")
        }
    }
}
