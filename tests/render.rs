//! Real renders on whatever adapter the machine has (lavapipe without a GPU), checked
//! from their pixels.

#[path = "support/hat.rs"]
mod hat;
#[path = "support/shared.rs"]
mod shared;

use tendon_core::glam::Vec3;
use tendon_ecs::{Headless, scenes, snapshot};
use tendon_render::{Camera, Renderer, Style, bounds};

/// A renderer, or `None` (printed) when the machine has no adapter (a failure where
/// one is required: CI).
fn renderer() -> Option<Renderer> {
    Renderer::for_test()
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
            m.weights = tendon_ecs::SkinWeights::from_raw(1, vec![0; n], vec![1.0; n])
                .unwrap()
                .into();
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
    use tendon_ecs::{CharacterPose, IkHandle, Skeleton};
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
        .query_filtered::<&CharacterPose, tendon_ecs::bevy_ecs::query::With<Skeleton>>()
        .iter(world)
        .flat_map(|p| {
            (0..p.model.len())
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

/// An sRGB texel's hue class: white-ish (all channels high and close) or orange (red
/// well over green over blue); `None` for anything between.
fn texel_class(p: [u8; 4]) -> Option<&'static str> {
    let [r, g, b] = [p[0], p[1], p[2]].map(i32::from);
    if r.min(g).min(b) > 190 && r.max(g).max(b) - r.min(g).min(b) < 30 {
        Some("white")
    } else if r > g + 70 && g > b + 20 && r > 150 {
        Some("orange")
    } else {
        None
    }
}

#[test]
fn a_textured_models_triangles_carry_their_texels_hue() {
    use tendon_core::collide::{RayCast, StaticCollider};
    let Some(r) = renderer() else { return };
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/Fox.glb");
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), file, Some("Survey")).unwrap();
    app.tick(0.0);
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    // From the front and low (the Fox faces +x), where its white chest and belly and
    // its orange head show.
    let camera = Camera::framing(lo, hi, Vec3::new(1.0, 0.02, 0.45).normalize());
    let style = Style::default();
    let (w, h) = (480, 360);
    let img = r.render(app.world_mut(), &camera, &style, w, h).unwrap();
    img.save(std::env::temp_dir().join("tendon-fox-textured.png"))
        .unwrap();
    let flat_style = Style {
        look: tendon_render::Look::Flat,
        ..style
    };
    let flat = r
        .render(app.world_mut(), &camera, &flat_style, w, h)
        .unwrap();
    let world = app.world_mut();
    let mut q = world.query::<(&tendon_ecs::SkinnedMesh, &tendon_ecs::Surface)>();
    let (mesh, surface) = q.single(world).unwrap();
    let texture = surface.material.base_color_texture.unwrap();
    let image = surface.images[texture.image].as_ref().unwrap();
    let texel = |uv: tendon_core::glam::Vec2| {
        let x = (uv.x.rem_euclid(1.0) * image.width as f32) as usize;
        let y = (uv.y.rem_euclid(1.0) * image.height as f32) as usize;
        let i = (y.min(image.height as usize - 1) * image.width as usize
            + x.min(image.width as usize - 1))
            * 4;
        [0, 1, 2, 3].map(|c| image.rgba[i + c])
    };
    let occluders = StaticCollider::new(&mesh.positions, &mesh.indices).unwrap();
    let light = style.light.normalize();
    let (mut checked, mut right, mut flat_right) = (
        std::collections::BTreeMap::new(),
        std::collections::BTreeMap::new(),
        0,
    );
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| t[k] as usize);
        let p = [a, b, c].map(|i| mesh.positions[i]);
        let uv = [a, b, c].map(|i| surface.uvs[i]);
        let centroid = (p[0] + p[1] + p[2]) / 3.0;
        let classes = [
            texel((uv[0] + uv[1] + uv[2]) / 3.0),
            texel(uv[0]),
            texel(uv[1]),
            texel(uv[2]),
        ]
        .map(texel_class);
        let Some(class) = classes[0].filter(|c| classes.iter().all(|x| *x == Some(c))) else {
            continue;
        };

        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let to_eye = (camera.eye - centroid).normalize();
        // Facing the eye; lit by the sun, or for white (which the sky alone shows) not.
        if n.dot(to_eye) < 0.3 || (class == "orange" && n.dot(light) < 0.15) {
            continue;
        }
        // Big enough on screen: every corner at least 3 px from the centroid's pixel.
        let Some(px) = camera.project(centroid, w, h) else {
            continue;
        };
        let corners: Vec<_> = p.iter().filter_map(|&q| camera.project(q, w, h)).collect();
        if corners.len() < 3
            || corners
                .iter()
                .any(|q| ((q.0 - px.0).powi(2) + (q.1 - px.1).powi(2)).sqrt() < 3.0)
        {
            continue;
        }
        // Seen: the first thing the eye's ray meets is this triangle.
        let d = centroid - camera.eye;
        let hit = occluders.closest_hit(camera.eye.into(), d.normalize().into(), d.length() + 1.0);
        if hit.is_none_or(|hit| (hit.distance - d.length()).abs() > 1e-3 * d.length()) {
            continue;
        }
        let pixel = img.get_pixel(px.0 as u32, px.1 as u32).0;
        let got = texel_class_lit(pixel);
        *checked.entry(class).or_insert(0) += 1;
        if got == Some(class) {
            *right.entry(class).or_insert(0) += 1;
        }
        if texel_class_lit(flat.get_pixel(px.0 as u32, px.1 as u32).0) == Some(class) {
            flat_right += 1;
        }
    }
    println!("checked {checked:?}, right {right:?}, flat look right {flat_right}");
    for class in ["white", "orange"] {
        let (n, ok) = (
            checked.get(class).copied().unwrap_or(0),
            right.get(class).copied().unwrap_or(0),
        );
        assert!(n >= 5, "{n} visible {class} triangles");
        assert!(
            ok * 10 >= n * 9,
            "{ok} of {n} {class} triangles show their texel's hue"
        );
    }
    // The flat look paints the texture's mean (a brown): not white, and not its orange.
    let total: usize = checked.values().sum();
    assert!(
        flat_right * 2 < total,
        "{flat_right} of {total} in the flat look"
    );
}

/// A lit pixel's hue class: white-ish (bright, unsaturated) or orange (red over green
/// over blue, saturated).
fn texel_class_lit(p: [u8; 4]) -> Option<&'static str> {
    let [r, g, b] = [p[0], p[1], p[2]].map(i32::from);
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    if max > 100 && (max - min) * 4 < max {
        Some("white")
    } else if r > g + 40 && g > b && (max - min) * 2 > max {
        Some("orange")
    } else {
        None
    }
}

#[test]
fn the_sun_shadows_the_ground_under_a_walking_character_and_the_shadow_follows() {
    let Some(r) = renderer() else { return };
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("walk")).unwrap();
    app.tick(0.0);
    let style = Style {
        ground: Some(tendon_render::GROUND),
        ..Style::default()
    };
    let light = style.light.normalize();
    // Where the sun throws the shadow of a point: along -light down to the ground.
    let shadow_of = |p: Vec3| p - light * (p.y / light.y);
    let head = |app: &mut Headless| {
        let world = app.world_mut();
        let mut q = world.query::<&tendon_ecs::SkinnedMesh>();
        let m = q.iter(world).next().unwrap();
        // The body's highest vertex: the top of the head.
        m.positions
            .iter()
            .copied()
            .max_by(|a, b| a.y.total_cmp(&b.y))
            .unwrap()
    };
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    let camera = Camera::framing(
        lo - Vec3::new(1.5, 0.0, 1.5),
        hi + Vec3::new(0.5, 0.0, 1.6),
        Vec3::new(0.2, 0.7, 1.0).normalize(),
    );
    let (w, h) = (480, 360);
    let ground_at = |img: &image::RgbaImage, p: Vec3| {
        let (x, y) = camera.project(p, w, h).unwrap();
        // A 5x5 mean, away from edges of the shadow's soft rim.
        let mut sum = 0u32;
        for dy in -2..=2 {
            for dx in -2..=2 {
                let q = img.get_pixel((x as i32 + dx) as u32, (y as i32 + dy) as u32);
                sum += u32::from(q[0]) + u32::from(q[1]) + u32::from(q[2]);
            }
        }
        sum as f32 / 75.0
    };
    let before = r.render(app.world_mut(), &camera, &style, w, h).unwrap();
    let s0 = shadow_of(head(&mut app) - Vec3::Y * 0.1);
    app.run_to(1.0, 1.0 / 60.0);
    let after = r.render(app.world_mut(), &camera, &style, w, h).unwrap();
    let s1 = shadow_of(head(&mut app) - Vec3::Y * 0.1);
    before
        .save(std::env::temp_dir().join("tendon-shadow-0.png"))
        .unwrap();
    after
        .save(std::env::temp_dir().join("tendon-shadow-1.png"))
        .unwrap();
    let s0 = Vec3::new(s0.x, 0.0, s0.z);
    let s1 = Vec3::new(s1.x, 0.0, s1.z);
    assert!(
        (s1 - s0).length() > 0.8,
        "the head moved {:?} -> {:?}",
        s0,
        s1
    );
    // Open ground: beside the walk, where no shadow falls.
    let open = Vec3::new(s0.x + 1.6, 0.0, (s0.z + s1.z) * 0.5);
    let (shade0, lit0, open0) = (
        ground_at(&before, s0),
        ground_at(&before, s1),
        ground_at(&before, open),
    );
    let (lit1, shade1, open1) = (
        ground_at(&after, s0),
        ground_at(&after, s1),
        ground_at(&after, open),
    );
    println!(
        "before: shadow {shade0} / ahead {lit0} / open {open0}; after: behind {lit1} / shadow {shade1} / open {open1}"
    );
    assert!(
        shade0 < 0.75 * open0,
        "the head's shadow darkens the ground"
    );
    assert!(shade1 < 0.75 * open1, "and again where the head is now");
    assert!(
        lit0 > 0.9 * open0 && lit1 > 0.9 * open1,
        "the shadow moved: where it was, and will be, is lit"
    );
    // The flat look has no shadows at all.
    let flat = Style {
        look: tendon_render::Look::Flat,
        ..style
    };
    let img = r.render(app.world_mut(), &camera, &flat, w, h).unwrap();
    assert!(ground_at(&img, s1) > 0.9 * ground_at(&img, open));
}

/// One primitive of a test glTF: positions, normals, texture coordinates, triangles and
/// its material (glTF JSON).
struct TestPrimitive {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<[f32; 2]>,
    indices: Vec<u32>,
    material: String,
    /// A TANGENT of +x (bitangent sign +1) and one morph target moving every tangent
    /// by this delta, at this default weight.
    morph_tangent: Option<(Vec3, f32)>,
}

/// Writes `name.gltf` (one node per primitive), its `name.bin` and `images` (PNG files
/// named `name-<i>.png`) into a fresh folder; returns the .gltf's path.
fn write_gltf(
    name: &str,
    prims: &[TestPrimitive],
    images: &[image::RgbaImage],
) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tendon-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut nodes, mut materials) =
        (vec![], vec![], vec![], vec![], vec![]);
    let mut push = |bin: &mut Vec<u8>,
                    bytes: &[u8],
                    count: usize,
                    ty: &str,
                    component: u32,
                    bounds: String| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            bytes.len()
        ));
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":{component},"count":{count},"type":"{ty}"{bounds}}}"#,
            views.len() - 1
        ));
        accessors.len() - 1
    };
    for (i, p) in prims.iter().enumerate() {
        let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let lo = p
            .positions
            .iter()
            .fold(Vec3::splat(f32::MAX), |a, &b| a.min(b));
        let hi = p
            .positions
            .iter()
            .fold(Vec3::splat(f32::MIN), |a, &b| a.max(b));
        let pos: Vec<f32> = p.positions.iter().flat_map(|v| v.to_array()).collect();
        let nor: Vec<f32> = p.normals.iter().flat_map(|v| v.to_array()).collect();
        let uv: Vec<f32> = p.uvs.iter().flatten().copied().collect();
        let n = p.positions.len();
        let bounds = format!(
            r#","min":[{},{},{}],"max":[{},{},{}]"#,
            lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
        );
        let a_pos = push(&mut bin, &f(&pos), n, "VEC3", 5126, bounds);
        let a_nor = push(&mut bin, &f(&nor), n, "VEC3", 5126, String::new());
        let a_uv = push(&mut bin, &f(&uv), n, "VEC2", 5126, String::new());
        let idx: Vec<u8> = p.indices.iter().flat_map(|x| x.to_le_bytes()).collect();
        let a_idx = push(
            &mut bin,
            &idx,
            p.indices.len(),
            "SCALAR",
            5125,
            String::new(),
        );
        materials.push(p.material.clone());
        let (tangent, targets, weights) = match p.morph_tangent {
            Some((delta, weight)) => {
                let base: Vec<f32> = (0..n).flat_map(|_| [1.0, 0.0, 0.0, 1.0]).collect();
                let moved: Vec<f32> = (0..n).flat_map(|_| delta.to_array()).collect();
                let a_tan = push(&mut bin, &f(&base), n, "VEC4", 5126, String::new());
                let a_moved = push(&mut bin, &f(&moved), n, "VEC3", 5126, String::new());
                (
                    format!(r#","TANGENT":{a_tan}"#),
                    format!(r#","targets":[{{"TANGENT":{a_moved}}}]"#),
                    format!(r#","weights":[{weight}]"#),
                )
            }
            None => Default::default(),
        };
        meshes.push(format!(
            r#"{{"primitives":[{{"attributes":{{"POSITION":{a_pos},"NORMAL":{a_nor},"TEXCOORD_0":{a_uv}{tangent}}},"indices":{a_idx},"material":{i}{targets}}}]{weights}}}"#
        ));
        nodes.push(format!(r#"{{"mesh":{i}}}"#));
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let mut image_json = vec![];
    for (i, img) in images.iter().enumerate() {
        let file = format!("{name}-{i}.png");
        img.save(dir.join(&file)).unwrap();
        image_json.push(format!(r#"{{"uri":"{file}"}}"#));
    }
    let textures: Vec<String> = (0..images.len())
        .map(|i| format!(r#"{{"source":{i},"sampler":0}}"#))
        .collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],"meshes":[{}],"materials":[{}],"accessors":[{}],"bufferViews":[{}],"buffers":[{{"uri":"{name}.bin","byteLength":{}}}],"images":[{}],"textures":[{}],"samplers":[{{"magFilter":9728,"minFilter":9728,"wrapS":33071,"wrapT":33071}}]}}"#,
        (0..nodes.len())
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(","),
        nodes.join(","),
        meshes.join(","),
        materials.join(","),
        accessors.join(","),
        views.join(","),
        bin.len(),
        image_json.join(","),
        textures.join(","),
    );
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, json).unwrap();
    path
}

/// A square facing +z at depth `z`, spanning `lo..hi` in x and y, texture v down.
fn quad(lo: (f32, f32), hi: (f32, f32), z: f32, material: &str) -> TestPrimitive {
    TestPrimitive {
        positions: vec![
            Vec3::new(lo.0, hi.1, z),
            Vec3::new(hi.0, hi.1, z),
            Vec3::new(hi.0, lo.1, z),
            Vec3::new(lo.0, lo.1, z),
        ],
        normals: vec![Vec3::Z; 4],
        uvs: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        indices: vec![0, 3, 2, 0, 2, 1],
        material: material.to_owned(),
        morph_tangent: None,
    }
}

#[test]
fn an_alpha_mask_hole_shows_the_background_and_blending_shows_what_is_behind() {
    let Some(r) = renderer() else { return };
    // A red texture whose right half is transparent, masked at 0.5; in front of its
    // lower half, a half-transparent blue square, blended.
    let mut texture = image::RgbaImage::new(2, 2);
    for (x, _, p) in texture.enumerate_pixels_mut() {
        *p = image::Rgba(if x == 0 {
            [230, 40, 30, 255]
        } else {
            [230, 40, 30, 0]
        });
    }
    let masked = r#"{"pbrMetallicRoughness":{"baseColorTexture":{"index":0},"metallicFactor":0,"roughnessFactor":0.8},"alphaMode":"MASK","alphaCutoff":0.5,"doubleSided":true}"#;
    let blended = r#"{"pbrMetallicRoughness":{"baseColorFactor":[0.1,0.2,1.0,0.5],"metallicFactor":0,"roughnessFactor":0.8},"alphaMode":"BLEND","doubleSided":true}"#;
    let file = write_gltf(
        "alpha",
        &[
            quad((-1.0, -1.0), (1.0, 1.0), 0.0, masked),
            quad((-1.0, -1.0), (1.0, -0.2), 0.4, blended),
        ],
        &[texture],
    );
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), file.to_str().unwrap(), None).unwrap();
    app.tick(0.0);
    let camera = Camera {
        eye: Vec3::new(0.0, 0.0, 4.0),
        target: Vec3::ZERO,
        fov_y: 40f32.to_radians(),
    };
    let style = Style::default();
    let bg = style.background.map(srgb);
    let (w, h) = (200, 200);
    let img = r.render(app.world_mut(), &camera, &style, w, h).unwrap();
    img.save(std::env::temp_dir().join("tendon-alpha.png"))
        .unwrap();
    let at = |p: Vec3| {
        let (x, y) = camera.project(p, w, h).unwrap();
        img.get_pixel(x as u32, y as u32).0
    };
    let (red, hole) = (at(Vec3::new(-0.5, 0.5, 0.0)), at(Vec3::new(0.5, 0.5, 0.0)));
    let (over_red, over_hole) = (
        at(Vec3::new(-0.5, -0.6, 0.4)),
        at(Vec3::new(0.5, -0.6, 0.4)),
    );
    println!(
        "red {red:?}, hole {hole:?}, blue over red {over_red:?}, blue over the hole {over_hole:?}"
    );
    assert!(
        red[0] > 100 && red[0] > 3 * red[2],
        "the opaque half is red"
    );
    assert_eq!(
        &hole[..3],
        &bg,
        "the masked half is a hole to the background"
    );
    // Blended blue over red: both show; over the hole: blue over the background.
    assert!(
        over_red[0] > bg[0] + 30 && over_red[2] > bg[2] + 30,
        "{over_red:?}"
    );
    assert!(
        over_hole[2] > over_hole[0] + 30 && over_hole[0] < red[0] / 2,
        "{over_hole:?}"
    );
}

#[test]
fn a_smooth_metal_sphere_has_a_small_bright_highlight_and_a_rough_one_a_broad_dim_one() {
    let Some(r) = renderer() else { return };
    let (sp, si) = tendon_core::shapes::uv_sphere(1.0, 48, 64);
    let sphere = |x: f32, material: &str| TestPrimitive {
        positions: sp.iter().map(|&p| p + Vec3::X * x).collect(),
        normals: sp.iter().map(|p| p.normalize()).collect(),
        uvs: vec![[0.0; 2]; sp.len()],
        indices: si.clone(),
        material: material.to_owned(),
        morph_tangent: None,
    };
    let smooth = r#"{"pbrMetallicRoughness":{"baseColorFactor":[0.5,0.5,0.5,1],"metallicFactor":1,"roughnessFactor":0.15}}"#;
    let rough = r#"{"pbrMetallicRoughness":{"baseColorFactor":[0.5,0.5,0.5,1],"metallicFactor":0,"roughnessFactor":0.9}}"#;
    let file = write_gltf("brdf", &[sphere(-1.25, smooth), sphere(1.25, rough)], &[]);
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), file.to_str().unwrap(), None).unwrap();
    app.tick(0.0);
    let camera = Camera {
        eye: Vec3::new(0.0, 0.0, 8.0),
        target: Vec3::ZERO,
        fov_y: 40f32.to_radians(),
    };
    let style = Style::default();
    let (w, h) = (320, 200);
    let img = r.render(app.world_mut(), &camera, &style, w, h).unwrap();
    img.save(std::env::temp_dir().join("tendon-brdf.png"))
        .unwrap();
    // Each sphere's pixels (inside its projected disc, a margin from the rim): the
    // brightest, and the share within 10% of it.
    let disc = |x: f32| {
        let c = camera.project(Vec3::X * x, w, h).unwrap();
        let e = camera.project(Vec3::new(x, 1.0, 0.0), w, h).unwrap();
        let radius = (c.1 - e.1).abs() * 0.9;
        let luma: Vec<f32> = img
            .enumerate_pixels()
            .filter(|(px, py, _)| {
                ((*px as f32 - c.0).powi(2) + (*py as f32 - c.1).powi(2)).sqrt() < radius
            })
            .map(|(_, _, p)| {
                0.2126 * f32::from(p[0]) + 0.7152 * f32::from(p[1]) + 0.0722 * f32::from(p[2])
            })
            .collect();
        let peak = luma.iter().copied().fold(0.0, f32::max);
        let near = luma.iter().filter(|&&l| l >= 0.9 * peak).count() as f32 / luma.len() as f32;
        (peak, near)
    };
    let (smooth_peak, smooth_share) = disc(-1.25);
    let (rough_peak, rough_share) = disc(1.25);
    println!(
        "smooth metal: peak {smooth_peak}, {smooth_share} near it; rough dielectric: peak {rough_peak}, {rough_share}"
    );
    assert!(
        smooth_peak > rough_peak + 20.0,
        "the smooth metal's highlight is brighter"
    );
    assert!(
        smooth_share * 4.0 < rough_share,
        "and a smaller share of the sphere"
    );
}

#[test]
fn the_sky_backdrop_is_palest_at_the_horizon_and_lies_behind_everything() {
    let Some(r) = renderer() else { return };
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("idle")).unwrap();
    app.tick(0.0);
    // Looking level at the body from 4 m: the horizon runs through the middle row.
    let camera = Camera {
        eye: Vec3::new(0.0, 1.0, 4.0),
        target: Vec3::new(0.0, 1.0, 0.0),
        fov_y: 60f32.to_radians(),
    };
    let plain = Style::default();
    let sky = Style {
        sky_backdrop: Some(tendon_render::SKY),
        ..plain
    };
    let (w, h) = (160, 120);
    let a = r.render(app.world_mut(), &camera, &plain, w, h).unwrap();
    let b = r.render(app.world_mut(), &camera, &sky, w, h).unwrap();
    let luma = |img: &image::RgbaImage, x: u32, y: u32| {
        let p = img.get_pixel(x, y);
        u32::from(p[0]) + u32::from(p[1]) + u32::from(p[2])
    };
    let (top, horizon, bottom) = (luma(&b, 5, 2), luma(&b, 5, h / 2), luma(&b, 5, h - 3));
    println!("sky: top {top}, horizon {horizon}, bottom {bottom}");
    assert!(
        top + 30 < horizon && bottom + 20 < horizon,
        "palest at the horizon"
    );
    // The body is drawn over it, the same pixels either way.
    let (cx, cy) = camera.project(Vec3::new(0.0, 1.2, 0.0), w, h).unwrap();
    assert_eq!(
        a.get_pixel(cx as u32, cy as u32),
        b.get_pixel(cx as u32, cy as u32)
    );
}

#[test]
fn a_jpeg_textured_model_shows_its_textures_colours() {
    let Some(r) = renderer() else { return };
    let Some(dir) = shared::dir("gltf") else {
        return;
    };
    // CesiumMan's skin is a JPEG: white with blue and green stripes and a blue and green
    // logo on the head. The flat look draws each mesh in one colour (the texture's mean).
    let mut app = Headless::new();
    let file = dir.join("CesiumMan.glb");
    tendon_ecs::load::spawn(app.world_mut(), file.to_str().unwrap(), None).unwrap();
    app.tick(0.0);
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    let camera = Camera::framing(lo, hi, Vec3::new(1.0, 0.6, 1.6));
    let mut shares = |look: tendon_render::Look| {
        let style = Style {
            look,
            ..Style::default()
        };
        let bg = style.background.map(srgb);
        let img = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
        let mesh: Vec<[i32; 3]> = img
            .pixels()
            .map(|p| [p[0], p[1], p[2]].map(i32::from))
            .filter(|p| (0..3).map(|i| (p[i] - bg[i] as i32).abs()).sum::<i32>() > 30)
            .collect();
        let blue = mesh
            .iter()
            .filter(|p| p[2] > p[0] + 40 && p[2] > p[1] + 10)
            .count();
        let green = mesh
            .iter()
            .filter(|p| p[1] > p[0] + 30 && p[1] > p[2] + 10)
            .count();
        let n = mesh.len().max(1) as f32;
        (mesh.len(), blue as f32 / n, green as f32 / n)
    };
    let (pixels, blue, green) = shares(tendon_render::Look::Standard);
    let (_, flat_blue, flat_green) = shares(tendon_render::Look::Flat);
    println!(
        "{pixels} model pixels: standard {:.1}% blue, {:.1}% green; flat {:.1}% / {:.1}%",
        100.0 * blue,
        100.0 * green,
        100.0 * flat_blue,
        100.0 * flat_green
    );
    assert!(pixels > 1_000, "{pixels} model pixels");
    assert!(blue > 0.03 && green > 0.03, "{blue} blue, {green} green");
    assert!(
        flat_blue < 0.005 && flat_green < 0.005,
        "{flat_blue} / {flat_green}"
    );
}

/// A 2x2 normal map of one texel value, leaning its normals up the image (green high)
/// or down (green low).
fn normal_map(green: u8) -> image::RgbaImage {
    let mut img = image::RgbaImage::new(2, 2);
    img.pixels_mut()
        .for_each(|p| *p = image::Rgba([128, green, 150, 255]));
    img
}

/// A rough grey material with texture `texture` as its normal map.
fn normal_mapped(texture: usize) -> String {
    format!(
        r#"{{"pbrMetallicRoughness":{{"baseColorFactor":[0.8,0.8,0.8,1],"metallicFactor":0,"roughnessFactor":0.9}},"normalTexture":{{"index":{texture}}}}}"#
    )
}

/// The normal-map tests' view (squares at x -1.1..-0.1 and 0.1..1.1 facing the camera),
/// their light (overhead and a little in front) and the mean brightness at the centre
/// of the left and the right square, the frame saved as `tendon-<name>.png`.
fn shade_squares(r: &Renderer, app: &mut Headless, name: &str, gpu: bool) -> (u32, u32) {
    let camera = Camera {
        eye: Vec3::new(0.0, 0.0, 4.0),
        target: Vec3::ZERO,
        fov_y: 40f32.to_radians(),
    };
    let style = Style {
        light: Vec3::new(0.0, 1.0, 0.35),
        shadows: false,
        ground: None,
        gpu_skinning: gpu,
        ..Style::default()
    };
    let (w, h) = (240, 160);
    let img = r.render(app.world_mut(), &camera, &style, w, h).unwrap();
    img.save(std::env::temp_dir().join(format!("tendon-{name}.png")))
        .unwrap();
    let at = |p: Vec3| {
        let (x, y) = camera.project(p, w, h).unwrap();
        let px = img.get_pixel(x as u32, y as u32).0;
        (px[0] as u32 + px[1] as u32 + px[2] as u32) / 3
    };
    (at(Vec3::new(-0.6, 0.0, 0.0)), at(Vec3::new(0.6, 0.0, 0.0)))
}

#[test]
fn a_normal_map_tilts_the_light_the_way_its_green_says_with_tangents_or_without() {
    let Some(r) = renderer() else { return };
    // Two squares facing the camera, texture v down (up the image is up the world). The
    // left one's normal map leans its normals up the image (green high), the right
    // one's down (green low); the sun is overhead and a little in front.
    let file = write_gltf(
        "normal-map",
        &[
            quad((-1.1, -0.5), (-0.1, 0.5), 0.0, &normal_mapped(0)),
            quad((0.1, -0.5), (1.1, 0.5), 0.0, &normal_mapped(1)),
        ],
        &[normal_map(240), normal_map(16)],
    );
    let asset = tendon_io::gltf::load(&file).unwrap();
    // No TANGENT in the file: MikkTSpace's, with the bitangent up the image (glTF's
    // +Y), which on these squares is world +y: w · N × T = w · (z × x).
    for p in asset.meshes.iter().flat_map(|m| &m.primitives) {
        assert_eq!(p.tangents.len(), 4);
        for t in &p.tangents {
            assert!((t.truncate() - Vec3::X).length() < 1e-5, "{t}");
            assert_eq!(t.w, 1.0, "the bitangent points up the image");
        }
    }
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), file.to_str().unwrap(), None).unwrap();
    app.tick(0.0);
    let (up, down) = shade_squares(&r, &mut app, "normal-map-tangents", true);
    // Skinned on the CPU, the tangents are carried there: the same shading.
    let (up_c, down_c) = shade_squares(&r, &mut app, "normal-map-tangents-cpu", false);
    assert!(
        up.abs_diff(up_c) <= 3 && down.abs_diff(down_c) <= 3,
        "cpu: {up_c} {down_c}"
    );
    // The same squares without tangents: the frame from screen-space derivatives.
    let world = app.world_mut();
    let mut q = world.query::<&mut tendon_ecs::Surface>();
    for mut s in q.iter_mut(world) {
        s.tangents = std::sync::Arc::from(Vec::new());
    }
    let (up_d, down_d) = shade_squares(&r, &mut app, "normal-map-derivatives", true);
    println!("tangents: up {up}, down {down}; derivatives: up {up_d}, down {down_d}");
    // Normals leaning towards the overhead sun catch more of it.
    assert!(up > down + 40, "with tangents: up {up}, down {down}");
    assert!(up_d > down_d + 40, "without: up {up_d}, down {down_d}");
    // Both frames are exact on a flat square: the same shading.
    assert!(up.abs_diff(up_d) <= 3 && down.abs_diff(down_d) <= 3);
}

#[test]
fn a_morph_target_turns_the_tangent_frame_on_the_gpu_and_the_cpu() {
    let Some(r) = renderer() else { return };
    // The squares of the test above, with a TANGENT of +x and one morph target whose
    // tangent delta (-2, 0, 0) turns it to -x: at weight 1 the bitangent points down
    // the image, so the map that leaned its normals up now leans them down.
    let turned = |p: TestPrimitive| TestPrimitive {
        morph_tangent: Some((Vec3::new(-2.0, 0.0, 0.0), 1.0)),
        ..p
    };
    let file = write_gltf(
        "morph-tangent",
        &[
            turned(quad((-1.1, -0.5), (-0.1, 0.5), 0.0, &normal_mapped(0))),
            turned(quad((0.1, -0.5), (1.1, 0.5), 0.0, &normal_mapped(1))),
        ],
        &[normal_map(240), normal_map(16)],
    );
    let asset = tendon_io::gltf::load(&file).unwrap();
    for p in asset.meshes.iter().flat_map(|m| &m.primitives) {
        assert_eq!(p.targets.len(), 1);
        assert_eq!(p.targets[0].tangents, vec![Vec3::new(-2.0, 0.0, 0.0); 4]);
        assert!(p.targets[0].positions.is_empty() && p.targets[0].normals.is_empty());
    }
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), file.to_str().unwrap(), None).unwrap();
    app.tick(0.0);
    let (left, right) = shade_squares(&r, &mut app, "morph-tangent-gpu", true);
    let (left_c, right_c) = shade_squares(&r, &mut app, "morph-tangent-cpu", false);
    // At weight 0 the file's own frame: the left map leans up, towards the sun.
    let world = app.world_mut();
    let mut q = world.query::<&mut tendon_ecs::MorphWeights>();
    for mut m in q.iter_mut(world) {
        m.0 = vec![0.0];
    }
    let (left_0, right_0) = shade_squares(&r, &mut app, "morph-tangent-unmorphed", true);
    println!(
        "turned: gpu left {left} right {right}, cpu left {left_c} right {right_c}; weight 0: left {left_0} right {right_0}"
    );
    assert!(left_0 > right_0 + 40, "weight 0: {left_0} {right_0}");
    assert!(right > left + 40, "turned on the gpu: {left} {right}");
    assert!(
        right_c > left_c + 40,
        "turned on the cpu: {left_c} {right_c}"
    );
    // The two paths shade alike, and the turn mirrors the file's frame.
    assert!(left.abs_diff(left_c) <= 3 && right.abs_diff(right_c) <= 3);
    assert!(left.abs_diff(right_0) <= 3 && right.abs_diff(left_0) <= 3);
}

#[test]
fn views_frame_what_moves_and_ignore_particles_that_left_the_set() {
    // No GPU needed: the bounds that frame a scene.
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "default", None).unwrap();
    app.run_to(1.0, 1.0 / 60.0);
    let (lo, hi) = bounds(app.world_mut()).unwrap();
    let (vlo, vhi) = tendon_render::view_bounds(app.world_mut()).unwrap();
    println!("scene {lo}..{hi}, view {vlo}..{vhi}");
    // The view lies in the scene, holds every skinned vertex, and is tighter than the
    // walls and floor around it.
    assert!(vlo.cmpge(lo).all() && vhi.cmple(hi).all());
    let world = app.world_mut();
    for m in world.query::<&tendon_ecs::SkinnedMesh>().iter(world) {
        assert!(
            m.positions
                .iter()
                .all(|p| p.cmpge(vlo).all() && p.cmple(vhi).all())
        );
    }
    assert!((vhi - vlo).length() < 0.9 * (hi - lo).length());
    // A particle that fell far out of the set moves neither.
    let mut q = world.query::<&mut tendon_ecs::Emitter>();
    let mut e = q.iter_mut(world).next().unwrap();
    let mut stray = e.system.particles[0];
    stray.position = Vec3::new(0.0, -500.0, 0.0);
    e.system.particles.push(stray);
    assert_eq!(bounds(app.world_mut()).unwrap(), (lo, hi));
    assert_eq!(
        tendon_render::view_bounds(app.world_mut()).unwrap(),
        (vlo, vhi)
    );
}

/// A hat on a node under a nodding joint is drawn where glTF puts it (on the joint),
/// not where it would be without the joint: on the GPU skinning path and the CPU one.
#[test]
fn a_rigid_mesh_under_a_joint_is_drawn_on_the_joint() {
    let Some(r) = renderer() else { return };
    let dir = std::env::temp_dir().join(format!("tendon-hat-render-{}", std::process::id()));
    let path = hat::write(&dir);
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), path.to_str().unwrap(), None).unwrap();
    let time = 0.6;
    app.run_to(time, 1.0 / 60.0);
    let centroid = |m: tendon_core::glam::Affine3A| {
        let t = hat::TRIANGLE;
        (0..3)
            .map(|k| m.transform_point3(Vec3::from_slice(&t[3 * k..3 * k + 3])))
            .sum::<Vec3>()
            / 3.0
    };
    let on_joint = centroid(hat::world_at(time));
    // Where the hat would be if its node ignored the joints above it.
    let off_joint = centroid(
        tendon_core::glam::Affine3A::from_translation(Vec3::new(2.0, 0.0, 0.0))
            * tendon_core::glam::Affine3A::from_translation(Vec3::new(0.0, 0.2, 0.0)),
    );
    let lo = on_joint.min(off_joint) - Vec3::splat(0.4);
    let hi = on_joint.max(off_joint) + Vec3::splat(0.4);
    let camera = Camera::framing(lo, hi, Vec3::Z);
    for gpu_skinning in [true, false] {
        let style = Style {
            gpu_skinning,
            ..Style::default()
        };
        let img = r.render(app.world_mut(), &camera, &style, W, H).unwrap();
        let red = |p: Vec3| {
            let (x, y) = camera.project(p, W, H).unwrap();
            let c = img.get_pixel(x as u32, y as u32).0;
            c[0] > 100 && c[0] > 3 * c[1].max(c[2])
        };
        img.save(std::env::temp_dir().join(format!("tendon-hat-{gpu_skinning}.png")))
            .unwrap();
        let how = if gpu_skinning { "GPU" } else { "CPU" };
        assert!(
            red(on_joint),
            "{how} skinning: no hat on the joint at {on_joint}"
        );
        assert!(
            !red(off_joint),
            "{how} skinning: a hat where the joint is ignored"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
