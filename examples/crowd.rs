//! The `crowd` scene through the public API: N walkers (24 joints, 2,474 vertices
//! each) animated, posed and skinned every tick. Prints the time per tick.
//!
//! `cargo run --release -p tendon --example crowd -- 1000`

use std::time::Instant;

use tendon::ecs::{Headless, scenes};

fn main() {
    let n = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let mut app = Headless::new();
    scenes::crowd(app.world_mut(), n);
    app.tick(1.0 / 60.0);
    let ticks = 120;
    let start = Instant::now();
    for _ in 0..ticks {
        app.tick(1.0 / 60.0);
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / ticks as f64;
    println!(
        "{n} walkers: {ms:.2} ms per tick on {} threads",
        rayon::current_num_threads()
    );
}
