//! The `waterfall` scene through the public API: an emitter pours onto a floor between
//! two walls. Prints the particle count and the lowest and highest particle each second.
//!
//! `cargo run --release -p tendon --example waterfall`

use tendon::ecs::{Headless, scenes, snapshot};

fn main() {
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "waterfall", None).expect("built-in scene");
    for second in 1..=6 {
        app.run_to(second as f32, 1.0 / 60.0);
        let snap = snapshot(app.world_mut());
        let ys = snap.particles.iter().map(|p| p.position[1]);
        let (low, high) = ys.fold((f32::MAX, f32::MIN), |(a, b), y| (a.min(y), b.max(y)));
        println!(
            "t {second} s: {} particles, lowest y {low:.3}, highest y {high:.3}",
            snap.particles.len()
        );
    }
}
