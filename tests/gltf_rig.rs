//! glTF skins as runtime joint rigs and their animations as clips
//! (`tendon_io::gltf::SkinRig`, `tendon_core::animation`): sampled through a per-instance
//! cache and posed by the rig's FK, every joint is exactly where the importer's reference
//! evaluator puts it (the same local values bit for bit, the same world values), at
//! every time of a forward sweep and after seeks.

#[path = "support/shared.rs"]
mod shared;

use tendon_core::animation::{SamplingCache, SamplingJob};
use tendon_core::glam::Affine3A;
use tendon_core::skeleton::Transform;
use tendon_io::gltf;

#[test]
fn sampled_clips_pose_rigs_exactly_as_the_reference_evaluator() {
    let Some(dir) = shared::dir("gltf") else {
        return;
    };
    let mut checked = 0;
    for file in [
        "Fox.glb",
        "CesiumMan.glb",
        "RiggedFigure.glb",
        "RiggedSimple.glb",
        "RecursiveSkeletons.glb",
        "SimpleSkin.gltf",
    ] {
        let asset = gltf::load(&dir.join(file)).unwrap();
        for skin in 0..asset.skins.len() {
            let rig = asset.skin_rig(skin).unwrap();
            rig.rig.validate().unwrap();
            let n = rig.rig.len();
            assert!(n >= asset.skins[skin].joints.len(), "{file}");
            for (j, &r) in asset.skins[skin].joints.iter().zip(&rig.skin_joints) {
                assert_eq!(
                    rig.nodes[r as usize], *j,
                    "{file}: skin joint maps to its node"
                );
            }
            for c in 0..asset.clips.len() {
                let clip = asset.rig_clip(&rig, c).unwrap();
                assert_eq!(clip.duration(), asset.clips[c].duration);
                let mut cache = SamplingCache::default();
                let (mut local, mut locals, mut models) = (
                    vec![Transform::IDENTITY; n],
                    vec![Affine3A::IDENTITY; n],
                    vec![Affine3A::IDENTITY; n],
                );
                let d = clip.duration();
                let forward = (0..=48).map(|k| d * k as f32 / 48.0);
                let seeks = [0.7, 0.1, 0.9, 0.0, 0.5].map(|f| d * f);
                for t in forward.chain(seeks) {
                    SamplingJob {
                        clip: &clip,
                        time: t,
                        cache: &mut cache,
                        rest: &rig.rig.rest,
                        out: &mut local,
                    }
                    .run()
                    .unwrap();
                    let pose = tendon_core::skeleton::JointPose {
                        locals: local.clone(),
                    };
                    rig.rig
                        .model_transforms_into(&pose, Affine3A::IDENTITY, &mut locals, &mut models)
                        .unwrap();
                    let reference = asset.pose(Some(c), t, false);
                    for (j, &node) in rig.nodes.iter().enumerate() {
                        let (a, b) = (local[j], reference[node].local);
                        assert_eq!(
                            (a.translation, a.rotation, a.scale),
                            (b.translation, b.rotation, b.scale),
                            "{file} clip {c} at {t}: local of joint {}",
                            rig.rig.names[j]
                        );
                    }
                    let world = asset.world(&reference);
                    for (j, &node) in rig.nodes.iter().enumerate() {
                        // Equal values (a root's product with the identity may turn a -0
                        // into a 0, which compares equal).
                        assert_eq!(
                            models[j].to_cols_array(),
                            world[node].to_cols_array(),
                            "{file} clip {c} at {t}: joint {}",
                            rig.rig.names[j]
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    println!("{checked} joint transforms agree exactly");
    assert!(checked > 10_000);
}
