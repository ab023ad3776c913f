//! `--clip-from` on Scotty3D skeletons (the built-in human, a `.js3d` scene's): another
//! file's clip retargeted onto each skeleton's joint rig when the scene loads, added to
//! the clips it plays as a character, and played.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use tendon_core::retarget::{BoneMap, RetargetOptions, Retargeter};

use super::{ClipFrom, LoadError, OptionsError};
use crate::character::{Animator, Character, CharacterAsset, FollowClock};
use crate::skeleton::{AddedClips, Skeleton, play_skeleton_clips};

/// Every skeleton of the world playing `from`'s clip; its name. An error where there is
/// no skeleton, or the clip cannot be mapped onto one.
pub(super) fn play_on_skeletons(
    world: &mut World,
    scene: &str,
    from: &ClipFrom,
) -> Result<String, LoadError> {
    let src = tendon_io::gltf::load(&from.file)?;
    let file = from.file.display().to_string();
    let (rig, clip, _) = tendon_io::gltf::source_clip(&src, &file, &from.clip)?;
    let skeletons: Vec<Entity> = world
        .query_filtered::<Entity, With<Skeleton>>()
        .iter(world)
        .collect();
    if skeletons.is_empty() {
        return Err(OptionsError::ClipFromNeedsGltf(scene.to_owned()).into());
    }
    let mut name = clip.name().to_owned();
    for e in skeletons {
        // The skeleton as a character playing its own clips (if any) first.
        let asset = match play_skeleton_clips(world, e) {
            Some(a) => a,
            None => {
                let Some(s) = world.get::<Skeleton>(e) else {
                    continue;
                };
                let mut joints = s.rig.joint_rig(&s.names);
                s.rig.bind_local_pose_into(&mut joints.rest);
                Arc::new(CharacterAsset {
                    rig: joints,
                    clips: Vec::new(),
                    markers: Vec::new(),
                    walks_by_tracks: false,
                })
            }
        };
        let map = BoneMap::new(&rig.rig, &asset.rig, &[])
            .map_err(tendon_io::gltf::RetargetFileError::from)?;
        let r = Retargeter::new(&rig.rig, &asset.rig, map, RetargetOptions::default())
            .map_err(tendon_io::gltf::RetargetFileError::from)?;
        if asset.clips.iter().any(|c| c.name() == name) {
            name = format!("{name} (retargeted)");
        }
        let baked = r
            .bake(&clip, &name)
            .map_err(tendon_io::gltf::RetargetFileError::from)?;
        let baked = Arc::new(baked);
        let mut grown = (*asset).clone();
        grown.clips.push(baked.clone());
        grown.markers.push(Vec::new());
        let played = grown.clips.len() - 1;
        // Added clips survive the skeleton's character being rebuilt from its bones.
        let mut added = world.get::<AddedClips>(e).cloned().unwrap_or_default();
        added.0.push(baked);
        world.entity_mut(e).insert((
            Character(Arc::new(grown)),
            Animator(tendon_core::animation::AnimationPlayer::playing(played)),
            FollowClock,
            added,
        ));
    }
    Ok(name)
}
