//! Inverse kinematics on Scotty3D skeletons: an [`IkSolver`] on the skeleton, and
//! [`IkHandle`] entities whose world positions pull bone tips. The IK set solves from
//! the animated pose and redoes the FK the solve invalidated.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use bevy_transform::components::{GlobalTransform, Transform};
use glam::Vec3;
use rayon::prelude::*;
use tendon_core::skeleton::{IkReport, IkWorkspace, LmOptions};

use crate::character::{Character, CharacterPose};
use crate::skeleton::Skeleton;
use crate::tracks::{Applied, PlayingTracks, TrackTarget, TrackValue};
use crate::warnings::Warnings;

/// How a skeleton's IK handles are solved each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkMethod {
    /// Levenberg-Marquardt on all handles at once (the fast default).
    LevenbergMarquardt(LmOptions),
    /// Scotty3D's gradient descent with backtracking, this many steps per tick.
    GradientDescent(u32),
}

/// Puts a skeleton under IK; also reports the last solve.
///
/// Each tick IK starts from the animated pose (the [`Skeleton`]'s bones as the Animate
/// set left them) and writes its result to the entity's
/// [`CharacterPose`] and [`IkSolver::solved`]
/// only, so a pose depends on the time alone, not on the ticks before it.
#[derive(Component, Debug, Clone)]
pub struct IkSolver {
    /// The solver.
    pub method: IkMethod,
    /// What the last solve did: why it stopped, its iterations, and the largest distance
    /// of an enabled handle's tip from its target (`report.max_residual`).
    pub report: IkReport,
    /// The skeleton as solved this tick (bones with IK's pose, and the handles).
    pub solved: tendon_core::skeleton::BoneRig,
    pub(crate) workspace: IkWorkspace,
}

impl Default for IkSolver {
    fn default() -> Self {
        Self {
            method: IkMethod::LevenbergMarquardt(LmOptions::default()),
            report: IkReport::default(),
            solved: Default::default(),
            workspace: IkWorkspace::default(),
        }
    }
}

/// An IK handle: pulls the tip of `bone` of `skeleton` toward this entity's world
/// position while `enabled`.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
#[require(Transform)]
pub struct IkHandle {
    /// The skeleton entity (with [`Skeleton`] and [`IkSolver`]).
    pub skeleton: Entity,
    /// The bone whose tip is pulled.
    pub bone: u32,
    /// Disabled handles pull nothing.
    pub enabled: bool,
}

/// Animate: samples every [`TrackTarget::IkEnabled`] track into its handle.
pub fn animate_ik_tracks(mut tracks: PlayingTracks, mut handles: Query<&mut IkHandle>) {
    let ik_target = |t: &TrackTarget| matches!(t, TrackTarget::IkEnabled);
    tracks.apply(ik_target, |s| {
        let TrackValue::Flag(f) = s.value else {
            return Applied::WrongValue;
        };
        handles.get_mut(s.entity).map(|mut h| h.enabled = f).into()
    });
}

/// IK: gathers each skeleton's [`IkHandle`]s (targets into skeleton space), solves from
/// the animated pose, writes the solved bones into the skeleton's
/// [`CharacterPose`] and redoes the FK the solve invalidated.
/// Skeletons in parallel.
pub fn inverse_kinematics(
    handles: Query<(Entity, &IkHandle, &GlobalTransform)>,
    mut skeletons: Query<(
        Entity,
        &Skeleton,
        &mut IkSolver,
        &GlobalTransform,
        &Character,
        &mut CharacterPose,
    )>,
    mut warnings: ResMut<Warnings>,
) {
    let mut by_skeleton: HashMap<Entity, Vec<(u32, Vec3, bool)>> = HashMap::new();
    for (e, h, g) in &handles {
        if skeletons.get(h.skeleton).is_err() {
            warnings.once(e, "IK handle's skeleton is missing or has no IkSolver");
            continue;
        }
        by_skeleton
            .entry(h.skeleton)
            .or_default()
            .push((h.bone, g.translation(), h.enabled));
    }
    let mut items: Vec<_> = skeletons.iter_mut().collect();
    items
        .par_iter_mut()
        .for_each(|(e, skeleton, solver, g, character, pose)| {
            let Some(list) = by_skeleton.get(e) else {
                return;
            };
            let to_local = g.affine().inverse();
            let solver = &mut **solver;
            let rig = &mut solver.solved;
            rig.clone_from(&skeleton.rig);
            rig.handles.clear();
            for (i, &(bone, target, enabled)) in list.iter().enumerate() {
                rig.handles.push(tendon_core::skeleton::IkGoal {
                    bone,
                    target: to_local.transform_point3(target),
                    enabled,
                    channel_id: i as u32,
                });
            }
            solver.report = match solver.method {
                IkMethod::LevenbergMarquardt(options) => {
                    rig.solve_ik_lm(&options, &mut solver.workspace)
                }
                IkMethod::GradientDescent(steps) => rig.solve_ik_with(steps, &mut solver.workspace),
            };
            // The Animate set sized the local pose to the bones.
            rig.current_local_pose_into(&mut pose.local);
            pose.run_fk(&character.0.rig, g.affine());
        });
}
