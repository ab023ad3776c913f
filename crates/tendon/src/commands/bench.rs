//! `tendon bench`: the headline benchmarks against same-run baselines, as a table or
//! JSON.

use clap::Args;
use tendon::bench;

use crate::error::{Result, print_json, say};

/// `tendon bench`'s arguments.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// A tenth of the sizes and a third of the repetitions, for a first look: the
    /// ratios are noisier and small sizes favour neither side.
    #[arg(long)]
    pub quick: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Run only the named rows (repeatable): splines, fk, skinning, particles,
    /// deforming-particles, crowd, retarget, foxes, fading-foxes, inertial-foxes, pinned-foxes, footed-foxes, machine-foxes.
    #[arg(long, value_name = "ROW", value_parser = clap::builder::PossibleValuesParser::new(bench::NAMES))]
    pub only: Vec<String>,
    /// The fewest timed pairs per row (each row reports medians; default 15, and a
    /// fast row runs more until half a second is timed): more for steadier ratios on a
    /// busy machine.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub reps: Option<u32>,
}

/// Runs the benchmarks and prints their rows.
pub fn bench(args: &BenchArgs) -> Result<()> {
    let rows = bench::run(args.quick, args.reps.map(|r| r as usize), &args.only, |w| {
        if !args.json {
            eprintln!("done: {w}");
        }
    });
    if args.json {
        return print_json(&rows);
    }
    say(format_args!(
        "threads: {}; ratio = tendon ms / base ms (below 1: Tendon is faster); cpu/wall = cores Tendon kept busy\n{:<100} {:>12} {:>12} {:>8} {:>9}  baseline",
        rayon::current_num_threads(),
        "work",
        "tendon ms",
        "base ms",
        "ratio",
        "cpu/wall"
    ))?;
    for r in rows {
        say(format_args!(
            "{:<100} {:>12.3} {:>12.3} {:>8.2} {:>9.2}  {}",
            r.work, r.tendon_ms, r.baseline_ms, r.ratio, r.cpu_per_wall, r.baseline
        ))?;
    }
    Ok(())
}
