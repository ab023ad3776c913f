//! Real renders on whatever adapter the machine has (lavapipe without a GPU), checked
//! from their pixels.

#[path = "support/shared.rs"]
mod shared;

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

/// Pixels of the lit body's colour (red over blue) and of particles (blue over red).
fn body_and_water(img: &image::RgbaImage) -> (usize, usize) {
    let (mut body, mut water) = (0, 0);
    for p in img.pixels() {
        let c = p.0.map(i32::from);
        if c[0] > c[2] + 30 && c[0] > 60 {
            body += 1;
        } else if c[2] > c[0] + 40 && c[2] > 80 {
            water += 1;
        }
    }
    (body, water)
}

#[test]
fn the_default_views_see_the_character_and_the_water_past_the_walls() {
    let Some(r) = renderer() else { return };
    let style = Style::default();
    for scene in ["default", "waterfall"] {
        let mut app = Headless::new();
        scenes::spawn(app.world_mut(), scene, None).unwrap();
        // Chosen at the first frame, as `tendon render` and the viewer choose it.
        app.tick(0.0);
        let (lo, hi) = bounds(app.world_mut()).unwrap();
        // The direction `tendon render` prefers for any scene: here through a wall.
        let preferred = Vec3::new(1.0, 0.6, 1.6);
        let from = tendon_render::clear_view(app.world_mut(), lo, hi, preferred);
        app.run_to(2.0, 1.0 / 60.0);
        let mut seen = Vec::new();
        for (name, dir) in [("preferred", preferred), ("clear", from)] {
            let camera = Camera::framing(lo, hi, dir);
            let img = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
            img.save(std::env::temp_dir().join(format!("tendon-{scene}-{name}.png")))
                .unwrap();
            let (body, water) = body_and_water(&img);
            println!("{scene}, {name} view from {dir}: {body} body px, {water} water px");
            seen.push((body, water));
        }
        let ((body_before, water_before), (body, water)) = (seen[0], seen[1]);
        // The preferred view sees only what splashes over a wall's top.
        assert!(
            water > 150 && water > 3 * water_before,
            "{scene}: the chosen view shows the water"
        );
        if scene == "default" {
            assert!(body_before < 50, "{scene}: a wall hides the character");
            assert!(body > 250, "{scene}: the chosen view shows the character");
        }
    }
}

#[test]
fn a_leashed_camera_keeps_a_walking_character_in_view() {
    let Some(r) = renderer() else { return };
    let style = Style::default();
    let bg = style.background.map(srgb);
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("walk")).unwrap();
    app.tick(0.0);
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    let fixed = Camera::framing(lo, hi, Vec3::new(1.0, 0.6, 1.6));
    let mut leash =
        tendon_render::CameraLeash::new(app.world_mut(), fixed, (hi - lo).length() / 6.0).unwrap();
    let (n0, _) = silhouette(
        &r.render(app.world_mut(), &fixed, &style, W, H).unwrap(),
        bg,
    );
    // Three seconds of walking by root motion: 3.6 m along +z.
    app.run_to(3.0, 1.0 / 60.0);
    let followed = leash.follow(app.world_mut());
    let (n_fixed, _) = silhouette(
        &r.render(app.world_mut(), &fixed, &style, W, H).unwrap(),
        bg,
    );
    let img = r.render(app.world_mut(), &followed, &style, W, H).unwrap();
    img.save(std::env::temp_dir().join("tendon-human-followed.png"))
        .unwrap();
    let (n, (cx, cy)) = silhouette(&img, bg);
    println!(
        "silhouette at 0 s {n0} px; at 3 s: fixed camera {n_fixed} px, leashed {n} px at ({cx:.0}, {cy:.0}); camera moved {}",
        followed.eye - fixed.eye
    );
    assert!(n_fixed < n0 / 4, "a fixed camera loses the walker");
    assert!(n > n0 / 2, "the leashed camera keeps him");
    assert!((0.15..0.85).contains(&(cx / W as f32)) && (0.1..0.9).contains(&(cy / H as f32)));
    assert_eq!(
        followed.eye.y, fixed.eye.y,
        "the camera slides over the ground"
    );
}

/// Share of pixels whose colours differ by more than `tolerance` in some channel.
fn differing(a: &image::RgbaImage, b: &image::RgbaImage, tolerance: u8) -> f32 {
    let n = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| (0..3).any(|i| p[i].abs_diff(q[i]) > tolerance))
        .count();
    n as f32 / (a.width() * a.height()) as f32
}

/// The human at 0.6 s of its walk (IK on), skinned on the CPU or only given palettes.
fn human_at(target: tendon_ecs::SkinTarget) -> Headless {
    let mut app = Headless::new();
    app.world_mut().insert_resource(target);
    scenes::spawn(app.world_mut(), "human", Some("walk")).unwrap();
    // Without its collider the body needs no CPU positions under the Gpu target.
    let world = app.world_mut();
    let bodies: Vec<_> = world
        .query_filtered::<tendon_ecs::bevy_ecs::entity::Entity, tendon_ecs::bevy_ecs::query::With<tendon_ecs::SkinnedMesh>>()
        .iter(world)
        .collect();
    for b in bodies {
        world.entity_mut(b).remove::<tendon_ecs::Collider>();
    }
    app.run_to(0.6, 1.0 / 60.0);
    app
}

#[test]
fn gpu_skinning_draws_what_cpu_skinning_draws() {
    let Some(r) = renderer() else { return };
    assert!(
        r.gpu_skinning(),
        "the adapter reads storage buffers in the vertex stage"
    );
    let gpu_style = Style::default();
    let cpu_style = Style {
        gpu_skinning: false,
        ..Style::default()
    };
    let mut cpu = human_at(tendon_ecs::SkinTarget::Cpu);
    let mut gpu = human_at(tendon_ecs::SkinTarget::Gpu);
    let (lo, hi) = bounds(cpu.world_mut()).unwrap();
    let camera = Camera::framing(lo, hi, Vec3::new(1.0, 0.4, 0.8));
    let reference = r
        .render(cpu.world_mut(), &camera, &cpu_style, W, H)
        .unwrap();
    let shaded = r
        .render(gpu.world_mut(), &camera, &gpu_style, W, H)
        .unwrap();
    // The Gpu target left the CPU positions at the bind pose: drawn as they are, they
    // differ, so the match below is the vertex shader's doing.
    let stale = r
        .render(gpu.world_mut(), &camera, &cpu_style, W, H)
        .unwrap();
    shaded
        .save(std::env::temp_dir().join("tendon-gpu-skin.png"))
        .unwrap();
    let same = differing(&reference, &shaded, 24);
    let moved = differing(&reference, &stale, 24);
    println!(
        "gpu vs cpu: {:.3}% of pixels differ; stale bind pose: {:.2}%",
        same * 100.0,
        moved * 100.0
    );
    assert!(moved > 0.02, "the bind pose looks different");
    assert!(
        same < 0.003,
        "GPU and CPU skinning agree to a few edge pixels"
    );
}

#[test]
fn the_shaders_kept_buffers_follow_the_pose_and_the_weights_from_frame_to_frame() {
    // The renderer keeps each mesh's bind vertices and influences on the GPU between
    // frames: a new pose and new weights must still show, as the CPU draws them.
    let Some(r) = renderer() else { return };
    let cpu_style = Style {
        gpu_skinning: false,
        ..Style::default()
    };
    let mut cpu = human_at(tendon_ecs::SkinTarget::Cpu);
    let mut gpu = human_at(tendon_ecs::SkinTarget::Gpu);
    let (lo, hi) = bounds(cpu.world_mut()).unwrap();
    let camera = Camera::framing(lo, hi, Vec3::new(1.0, 0.4, 0.8));
    let frames = |cpu: &mut Headless, gpu: &mut Headless| {
        let reference = r
            .render(cpu.world_mut(), &camera, &cpu_style, W, H)
            .unwrap();
        let shaded = r
            .render(gpu.world_mut(), &camera, &Style::default(), W, H)
            .unwrap();
        (reference, shaded)
    };
    // The change from `before` shows in `after`, and `after` is what the CPU draws.
    let changed_as_on_the_cpu = |what: &str, before, after, reference| {
        let changed = differing(before, after, 24);
        let same = differing(reference, after, 24);
        println!(
            "{what}: {:.2}% of pixels changed; gpu vs cpu: {:.3}%",
            changed * 100.0,
            same * 100.0
        );
        assert!(changed > 0.01, "{what} shows");
        assert!(same < 0.003, "{what} is drawn as the CPU skins it");
    };
    let (_, first) = frames(&mut cpu, &mut gpu);
    cpu.run_to(1.0, 1.0 / 60.0);
    gpu.run_to(1.0, 1.0 / 60.0);
    let (reference, posed) = frames(&mut cpu, &mut gpu);
    changed_as_on_the_cpu("the pose at 1.0 s", &first, &posed, &reference);
    // New weights (every vertex on joint 0, as a rigid body) replace the kept ones.
    for app in [&mut cpu, &mut gpu] {
        let world = app.world_mut();
        let mut q = world.query::<&mut tendon_ecs::SkinnedMesh>();
        for mut m in q.iter_mut(world) {
            let n = m.bind_positions.len();
            m.weights = tendon_ecs::SkinWeights::from_raw(1, vec![0; n], vec![1.0; n]).unwrap();
        }
        app.tick(0.0);
    }
    let (reference, rigid) = frames(&mut cpu, &mut gpu);
    changed_as_on_the_cpu("new weights", &posed, &rigid, &reference);
}

#[test]
fn morph_targets_are_blended_on_the_gpu() {
    use tendon_ecs::{MorphTargets, MorphWeights, SkinTarget, SkinWeights, SkinnedMesh};
    let Some(r) = renderer() else { return };
    let (p, i) = tendon_core::shapes::box_mesh(Vec3::splat(0.5));
    let n = tendon_core::shapes::vertex_normals(&p, &i);
    // One target stretches the +x half of the box by 1.5 along x.
    let stretch: Vec<Vec3> = p
        .iter()
        .map(|v| Vec3::new(if v.x > 0.0 { 1.5 } else { 0.0 }, 0.0, 0.0))
        .collect();
    // Frames of one world at each weight in turn (the renderer keeps its buffers).
    let frames = |target: SkinTarget, weights: &[f32], style: &Style| {
        let mut app = Headless::new();
        app.world_mut().insert_resource(target);
        let w = app
            .world_mut()
            .spawn((
                MorphWeights(vec![weights[0]]),
                tendon_ecs::bevy_transform::components::Transform::default(),
            ))
            .id();
        let rigid = SkinWeights::from_raw(1, vec![0; p.len()], vec![1.0; p.len()]).unwrap();
        app.world_mut().spawn((
            SkinnedMesh::new(w, rigid, p.clone(), n.clone(), i.clone()),
            MorphTargets::new(w, vec![stretch.clone()], vec![]),
        ));
        app.tick(0.0);
        let camera = Camera {
            eye: Vec3::new(0.75, 0.6, 5.0),
            target: Vec3::new(0.75, 0.0, 0.0),
            fov_y: 40f32.to_radians(),
        };
        let mut images = Vec::new();
        for &weight in weights {
            app.world_mut().get_mut::<MorphWeights>(w).unwrap().0[0] = weight;
            app.tick(0.0);
            images.push(r.render(app.world_mut(), &camera, style, W, H).unwrap());
        }
        images
    };
    let cpu_style = Style {
        gpu_skinning: false,
        ..Style::default()
    };
    let reference = frames(SkinTarget::Cpu, &[0.8], &cpu_style).remove(0);
    let [shaded, unmorphed, again] = frames(SkinTarget::Gpu, &[0.8, 0.0, 0.8], &Style::default())
        .try_into()
        .unwrap();
    assert!(
        differing(&shaded, &again, 0) == 0.0,
        "the same weight draws the same frame"
    );
    let bg = Style::default().background.map(srgb);
    let (a, _) = silhouette(&reference, bg);
    let (b, _) = silhouette(&shaded, bg);
    let (c, _) = silhouette(&unmorphed, bg);
    println!("silhouettes: cpu {a} px, gpu {b} px, weight 0 {c} px");
    assert!(differing(&reference, &shaded, 24) < 0.003);
    // The stretch (0.8 × 1.5 m on a 1 m box) more than doubles the silhouette.
    assert!(b as f32 > 1.8 * c as f32, "{b} vs {c}");
}

#[test]
fn overlays_show_joints_ik_handles_paths_and_the_grid_where_they_are() {
    use tendon_ecs::{IkHandle, Skeleton, SkeletonPose};
    use tendon_render::Overlays;
    let Some(r) = renderer() else { return };
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("idle")).unwrap();
    app.run_to(0.5, 1.0 / 60.0);
    let style = Style {
        overlays: Overlays::ALL,
        ..Style::default()
    };
    let plain = r
        .render(
            app.world_mut(),
            &Camera::framing(Vec3::ZERO, Vec3::ONE, Vec3::Z),
            &Style::default(),
            8,
            8,
        )
        .unwrap();
    assert_eq!(plain.width(), 8);
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    let camera = Camera::framing(lo, hi, Vec3::new(0.3, 0.5, 1.0));
    let (w, h) = (480, 360);
    let img = r.render(app.world_mut(), &camera, &style, w, h).unwrap();
    img.save(std::env::temp_dir().join("tendon-overlays.png"))
        .unwrap();
    let near = |p: Vec3, want: &dyn Fn([u8; 4]) -> bool| {
        let Some((x, y)) = camera.project(p, w, h) else {
            return false;
        };
        (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                let (px, py) = (x as i32 + dx, y as i32 + dy);
                px >= 0
                    && py >= 0
                    && px < w as i32
                    && py < h as i32
                    && want(img.get_pixel(px as u32, py as u32).0)
            })
        })
    };
    let rgb = |c: [u8; 4]| c.map(i32::from);
    let white = |c: [u8; 4]| {
        let [r, g, b, _] = rgb(c);
        r > 120 && (r - g).abs() < 20 && (g - b).abs() < 20
    };
    let pink = |c: [u8; 4]| {
        let [r, g, b, _] = rgb(c);
        r > g + 60 && b > g + 20
    };
    let green = |c: [u8; 4]| {
        let [r, g, b, _] = rgb(c);
        g > r + 40 && g > b + 30
    };
    let blue = |c: [u8; 4]| {
        let [r, g, b, _] = rgb(c);
        b > r + 40 && b > g + 10
    };
    // Joints are over the body, at the bones' bases.
    let world = app.world_mut();
    let joints: Vec<Vec3> = world
        .query::<&SkeletonPose>()
        .iter(world)
        .flat_map(|p| {
            (0..p.current.len())
                .filter_map(|i| p.joint_world(i))
                .map(|m| Vec3::from(m.translation))
                .collect::<Vec<_>>()
        })
        .collect();
    let seen = joints.iter().filter(|&&p| near(p, &white)).count();
    println!("{seen} of {} joints are drawn as joint dots", joints.len());
    assert!(joints.len() >= 20 && seen as f32 >= 0.8 * joints.len() as f32);
    // The IK handle is a pink sphere at its target.
    let handles: Vec<Vec3> = world
        .query::<(
            &IkHandle,
            &tendon_ecs::bevy_transform::components::GlobalTransform,
        )>()
        .iter(world)
        .map(|(_, g)| g.translation())
        .collect();
    assert!(!handles.is_empty() && handles.iter().all(|&p| near(p, &pink)));
    assert_eq!(world.query::<&Skeleton>().iter(world).count(), 1);
    // The handle's circling target leaves a green path with a dot at each key.
    let mut tracks = world.query::<(
        &tendon_ecs::SplineTrack,
        &tendon_ecs::bevy_ecs::hierarchy::ChildOf,
    )>();
    let mut keys = Vec::new();
    for (t, parent) in tracks.iter(world) {
        if let tendon_ecs::Channel::Vector(s) = &t.channel {
            let g = world
                .get::<tendon_ecs::bevy_transform::components::GlobalTransform>(parent.parent())
                .unwrap()
                .affine();
            keys.extend(s.keys().iter().map(|&k| g.transform_point3(s.at(k))));
        }
    }
    let dots = keys
        .iter()
        .filter(|&&p| near(p, &green) || near(p, &pink))
        .count();
    println!("{dots} of {} path keys are drawn", keys.len());
    assert!(keys.len() == 9 && dots >= 7);
    // The grid's axes: x red, z blue, wherever they are in frame and not behind the body.
    let red = |c: [u8; 4]| {
        let [r, g, b, _] = rgb(c);
        r > g + 40 && r > b + 20
    };
    let inside = |p: Vec3| {
        camera
            .project(p, w, h)
            .is_some_and(|(x, y)| x > 2.0 && y > 2.0 && x < w as f32 - 2.0 && y < h as f32 - 2.0)
    };
    let x_axis: Vec<Vec3> = (0..12)
        .map(|k| Vec3::new(-1.2 + 0.08 * k as f32, 0.0, 0.0))
        .collect();
    let z_axis: Vec<Vec3> = (0..12)
        .map(|k| Vec3::new(0.0, 0.0, hi.z + 0.05 * k as f32))
        .collect();
    let (mut looked, mut tinted) = (0, 0);
    for (points, tint) in [
        (&x_axis, &red as &dyn Fn([u8; 4]) -> bool),
        (&z_axis, &blue),
    ] {
        for &p in points.iter().filter(|&&p| inside(p)) {
            looked += 1;
            let ok = near(p, tint);
            tinted += ok as usize;
            if !ok {
                let (x, y) = camera.project(p, w, h).unwrap();
                println!(
                    "missed {p} at ({x:.0}, {y:.0}): {:?}",
                    img.get_pixel(x as u32, y as u32).0
                );
            }
        }
    }
    println!("{tinted} of {looked} points on the grid's axes have the axis colour");
    assert!(looked >= 8 && tinted as f32 >= 0.9 * looked as f32);
}

#[test]
fn device_errors_are_errors_not_panics() {
    let Some(r) = renderer() else { return };
    // A texture one pixel past the device's limit: wgpu's default is to panic.
    let too_big = |r: &Renderer| {
        r.device()
            .create_texture(&tendon_render::wgpu::TextureDescriptor {
                label: None,
                size: tendon_render::wgpu::Extent3d {
                    width: r.max_size() + 1,
                    height: 1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: tendon_render::wgpu::TextureDimension::D2,
                format: tendon_render::wgpu::TextureFormat::Rgba8UnormSrgb,
                usage: tendon_render::wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
    };
    let err = r.checked(|| too_big(&r)).unwrap_err().to_string();
    assert!(err.starts_with("the graphics device failed: "), "{err}");
    assert!(!err.contains('\n'), "one line: {err}");
    assert!(
        r.take_error().is_none(),
        "a checked error is not left behind"
    );
    // Outside `checked` (a window's frames) the error is kept for the frame loop.
    too_big(&r);
    let kept = r.take_error().expect("kept").to_string();
    assert!(kept.starts_with("the graphics device failed: "), "{kept}");
    assert!(r.take_error().is_none(), "taken once");
    // The device still draws afterwards.
    assert!(r.checked(|| ()).is_ok());
}

#[test]
fn a_files_materials_colour_its_meshes() {
    let Some(r) = renderer() else { return };
    let Some(dir) = shared::dir("gltf") else {
        return;
    };
    let style = Style::default();
    let bg = style.background.map(srgb);
    let mut app = Headless::new();
    let file = dir.join("RiggedSimple.glb");
    tendon_ecs::load::spawn(app.world_mut(), file.to_str().unwrap(), None).unwrap();
    app.tick(0.0);
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    let img = r
        .render(
            app.world_mut(),
            &Camera::framing(lo, hi, Vec3::Z),
            &style,
            W,
            H,
        )
        .unwrap();
    // Its material is green (0.28, 0.64, 0.21): every lit mesh pixel is green over red
    // and blue, where the style's skin colour is not.
    let mesh: Vec<[u8; 3]> = img
        .pixels()
        .map(|p| [p[0], p[1], p[2]])
        .filter(|p| {
            (0..3)
                .map(|i| (p[i] as i32 - bg[i] as i32).abs())
                .sum::<i32>()
                > 30
        })
        .collect();
    assert!(mesh.len() > 2_000, "{} mesh pixels", mesh.len());
    let green = mesh
        .iter()
        .filter(|p| p[1] > p[0] + 20 && p[1] > p[2] + 20)
        .count();
    assert!(
        green * 10 >= mesh.len() * 9,
        "{green} of {} green",
        mesh.len()
    );
    assert!(
        style.skin[1] < style.skin[0],
        "the style's own colour is not green"
    );
}

#[test]
fn the_ground_lies_under_the_character() {
    let Some(r) = renderer() else { return };
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("idle")).unwrap();
    app.tick(0.0);
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    // Looking down at the character from the side: the bottom rows are the floor's.
    let camera = Camera::framing(lo, hi, Vec3::new(0.0, 0.5, 1.0).normalize());
    let mut style = Style::default();
    let bg = style.background.map(srgb);
    let bare = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
    style.ground = Some(tendon_render::GROUND);
    let grounded = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
    let differs = |p: &image::Rgba<u8>| {
        (0..3)
            .map(|i| (p[i] as i32 - bg[i] as i32).abs())
            .sum::<i32>()
            > 6
    };
    let bottom =
        |img: &image::RgbaImage| (0..W).filter(|&x| differs(img.get_pixel(x, H - 3))).count();
    assert_eq!(bottom(&bare), 0, "no ground: the bottom row is background");
    assert_eq!(
        bottom(&grounded),
        W as usize,
        "the ground fills the bottom row"
    );
    // The character is drawn over it (in front), not hidden by it.
    let skin = |img: &image::RgbaImage| img.pixels().filter(|p| p[0] > p[2] + 40).count();
    assert!(skin(&grounded) > 1_000);
    assert!((skin(&grounded) as i64 - skin(&bare) as i64).abs() * 50 < skin(&bare) as i64);
}
