//! Real renders on whatever adapter the machine has (lavapipe without a GPU), checked
//! from their pixels.

use tendon_core::glam::Vec3;
use tendon_ecs::{Headless, scenes, snapshot};
use tendon_render::{Camera, Renderer, Style, bounds};

/// A renderer, or `None` (printed) when the machine has no adapter; with
/// `TENDON_REQUIRE_GPU=1` (CI) a missing adapter fails instead.
fn renderer() -> Option<Renderer> {
    match Renderer::new() {
        Ok(r) => {
            println!("adapter: {}", r.adapter);
            Some(r)
        }
        Err(e) => {
            assert!(
                std::env::var("TENDON_REQUIRE_GPU").as_deref() != Ok("1"),
                "{e}"
            );
            println!("skipped: {e}");
            None
        }
    }
}

const W: u32 = 320;
const H: u32 = 240;

fn srgb(linear: f64) -> u8 {
    let c = if linear <= 0.0031308 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round() as u8
}

/// Pixels that are not the background, and their centroid.
fn silhouette(img: &image::RgbaImage, bg: [u8; 3]) -> (usize, (f32, f32)) {
    let (mut n, mut sx, mut sy) = (0usize, 0f32, 0f32);
    for (x, y, p) in img.enumerate_pixels() {
        let d: i32 = (0..3).map(|i| (p[i] as i32 - bg[i] as i32).abs()).sum();
        if d > 6 {
            n += 1;
            sx += x as f32;
            sy += y as f32;
        }
    }
    (n, (sx / n.max(1) as f32, sy / n.max(1) as f32))
}

#[test]
fn the_walking_human_moves_across_the_frame_and_is_lit() {
    let Some(r) = renderer() else { return };
    let style = Style::default();
    let bg = style.background.map(srgb);
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("walk")).unwrap();
    app.tick(0.0);
    // A fixed side camera framing the first second of the walk (+z).
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    let camera = Camera::framing(lo, hi + Vec3::new(0.0, 0.0, 1.2), Vec3::X);
    let a = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
    app.run_to(1.0, 1.0 / 60.0);
    let b = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
    a.save(std::env::temp_dir().join("tendon-human-0.png"))
        .unwrap();
    b.save(std::env::temp_dir().join("tendon-human-1.png"))
        .unwrap();

    // Background where nothing is.
    assert_eq!(&a.get_pixel(2, 2).0[..3], &bg);
    let (na, ca) = silhouette(&a, bg);
    let (nb, cb) = silhouette(&b, bg);
    println!("silhouettes: {na} px at {ca:?}, {nb} px at {cb:?}");
    assert!(na > 500 && nb > 500, "the character is drawn");
    // The body walked 1.2 m towards +z: its silhouette moves the way +z projects.
    let p0 = camera.project(Vec3::new(0.0, 1.0, 0.0), W, H).unwrap();
    let p1 = camera.project(Vec3::new(0.0, 1.0, 1.2), W, H).unwrap();
    let expect = (p1.0 - p0.0).signum();
    assert!(
        (cb.0 - ca.0) * expect > 10.0,
        "centroid {ca:?} -> {cb:?}, +z goes {expect} in x"
    );
    // The lit body has its own colour: red over blue, never the background.
    let c = b.get_pixel(cb.0 as u32, cb.1 as u32).0;
    println!("body pixel {c:?}");
    assert!(c[0] > c[2] + 30 && c[0] > 60, "{c:?}");
}

#[test]
fn the_waterfall_shows_particles_where_the_simulation_has_them() {
    let Some(r) = renderer() else { return };
    let style = Style::default();
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "waterfall", None).unwrap();
    app.run_to(1.5, 1.0 / 60.0);
    let camera = Camera {
        eye: Vec3::new(0.3, 1.6, 6.0),
        target: Vec3::new(0.3, 1.4, 0.0),
        fov_y: 50f32.to_radians(),
    };
    let img = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
    img.save(std::env::temp_dir().join("tendon-waterfall.png"))
        .unwrap();
    let snap = snapshot(app.world_mut());
    let (mut looked, mut blue) = (0, 0);
    for p in snap.particles.iter().step_by(7) {
        let Some((x, y)) = camera.project(Vec3::from(p.position), W, H) else {
            continue;
        };
        if !(2.0..W as f32 - 2.0).contains(&x) || !(2.0..H as f32 - 2.0).contains(&y) {
            continue;
        }
        looked += 1;
        let c = img.get_pixel(x as u32, y as u32).0;
        if c[2] > c[0] + 40 && c[2] > 80 {
            blue += 1;
        }
    }
    println!("{blue} of {looked} projected particles are particle-blue");
    assert!(looked > 50);
    assert!(blue as f32 > 0.8 * looked as f32);
}
