//! The editor's Save: a bone posed through the UI (egui_kittest), saved as glTF by the
//! editor's Save button (the scene baked over its animation), and imported again: the file's joints are the edited pose.

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use tendon::ecs::{Clock, Headless, Skeleton, SkeletonClips, snapshot};
use tendon::editor::Editor;
use tendon_core::glam::Mat4;
use tendon_ecs::bevy_ecs::prelude::*;

struct State {
    editor: Editor,
    app: Headless,
}

fn human() -> Headless {
    let mut app = Headless::new();
    tendon::load::spawn(app.world_mut(), "human", Some("idle")).unwrap();
    app.world_mut().resource_mut::<Clock>().paused = true;
    app.tick(0.0);
    app
}

/// World matrices of every joint, in skeleton order.
fn joints(app: &mut Headless) -> Vec<(String, [f32; 16])> {
    snapshot(app.world_mut()).skeletons[0]
        .joints
        .iter()
        .map(|j| (j.name.clone(), j.world))
        .collect()
}

#[test]
fn a_pose_edited_in_the_ui_is_what_the_saved_gltf_holds() {
    let path = std::env::temp_dir().join(format!("tendon-edited-{}.glb", std::process::id()));
    let editor = Editor {
        save_path: path.to_string_lossy().into_owned(),
        ..Editor::default()
    };
    let mut h = Harness::builder()
        .with_size([1600.0, 1000.0])
        .build_ui_state(
            |ui, s: &mut State| s.editor.ui(ui, &mut s.app),
            State {
                editor,
                app: human(),
            },
        );
    let (skeleton, bone, name) = {
        let world = h.state_mut().app.world_mut();
        let e = world
            .query_filtered::<Entity, With<Skeleton>>()
            .single(world)
            .unwrap();
        let bone = world.get::<SkeletonClips>(e).unwrap().0[0].bones[0] as usize;
        (
            e,
            bone,
            world.get::<Skeleton>(e).unwrap().names[bone].clone(),
        )
    };
    h.get_by_label("human (skeleton, skin)").click();
    h.run();
    h.get_by_label("bone").click();
    h.run();
    h.get_by_label(&name).click_accesskit();
    h.run();
    h.key_press(egui::Key::Escape);
    h.run();
    h.get_by_role_and_label(Role::Slider, "pose x")
        .set_value_accesskit(60.0);
    h.run();
    {
        let s = h.state_mut();
        s.editor.step(&mut s.app, 0.0);
        let pose = s.app.world().get::<Skeleton>(skeleton).unwrap().rig.bones[bone].pose;
        assert_eq!(pose.x, 60.0);
    }
    let edited = joints(&mut h.state_mut().app);
    h.get_by_label("Save").click();
    h.run();
    let status = h.state().editor.status.clone();
    println!("{status}");
    assert!(status.starts_with("saved"), "{status}");
    // The clock is back where it was: the world still shows the edit at time 0.
    assert_eq!(h.state().app.clock().time, 0.0);
    assert_eq!(joints(&mut h.state_mut().app), edited);

    let bytes = std::fs::read(&path).unwrap();
    let asset = tendon_io::gltf::from_slice(&bytes, &path, None).unwrap();
    let pose = asset.pose(Some(0), 0.0, false);
    let world = asset.world(&pose);
    let skin = &asset.skins[0];
    assert_eq!(skin.joints.len(), edited.len());
    let unedited = joints(&mut human());
    let mut moved = 0;
    for (((name, want), &node), (_, before)) in edited.iter().zip(&skin.joints).zip(&unedited) {
        let got = Mat4::from(world[node]).to_cols_array();
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() < 2e-4, "{name}: {a} vs {b}");
        }
        let shift = (before[12] - want[12])
            .hypot(before[13] - want[13])
            .hypot(before[14] - want[14]);
        moved += (shift > 0.01) as usize;
    }
    println!("{moved} joints moved by the edit, and the file has them where the editor does");
    assert!(moved >= 1, "the edit moves the joints below the bone");
    let _ = std::fs::remove_file(&path);
}

/// Save onto the file the scene was opened from asks once more (a second click) before
/// writing over it; onto another path it writes at once. The status line says which.
#[test]
fn save_asks_once_more_before_writing_over_the_opened_file() {
    let dir = std::env::temp_dir().join(format!("tendon-opened-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let opened = dir.join("scene.glb");
    std::fs::write(&opened, b"the scene as opened").unwrap();
    let mut app = human();
    let mut editor = Editor {
        save_path: opened.to_string_lossy().into_owned(),
        opened: Some(opened.clone()),
        ..Editor::default()
    };
    editor.save(&mut app);
    assert!(
        editor.status.ends_with("press Save again to write over it"),
        "{}",
        editor.status
    );
    assert_eq!(std::fs::read(&opened).unwrap(), b"the scene as opened");
    editor.save(&mut app);
    assert!(
        std::fs::read(&opened).unwrap().starts_with(b"glTF"),
        "{}",
        editor.status
    );
    let other = dir.join("copy.glb");
    editor.save_path = other.to_string_lossy().into_owned();
    editor.save(&mut app);
    assert!(other.exists(), "{}", editor.status);
    // An error names the path and keeps the edits: a folder that is not there.
    editor.save_path = dir.join("missing/x.glb").to_string_lossy().into_owned();
    editor.save(&mut app);
    assert!(
        editor.status.starts_with("not saved: "),
        "{}",
        editor.status
    );
    assert!(editor.status.contains("missing/x.glb"), "{}", editor.status);
    std::fs::remove_dir_all(&dir).unwrap();
}
