//! Linear blend skinning in the world: [`SkinnedMesh`]es bound to a character (a
//! [`CharacterSkin`], a Scotty3D skeleton included), to joint entities ([`JointSkin`])
//! or to any entity with a transform, their [`MorphTargets`] blended by
//! [`MorphWeights`] first. The Skin set writes world-space positions and normals (or,
//! with [`SkinTarget::Gpu`], only the palettes a renderer skins with), and refits the
//! [`Collider::Skinned`] colliders on them.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_transform::components::GlobalTransform;
use glam::{Affine3A, Vec3};
use rayon::prelude::*;
use tendon_core::collide::DeformableCollider;
use tendon_core::skin::{PackedInfluences, Palette, SkinningJob, blend_morph_targets};

use crate::character::{CharacterPose, CharacterSkin};
use crate::collider::Collider;
use crate::tracks::{Applied, PlayingTracks, TrackTarget, TrackValue};
use crate::warnings::Warnings;

/// Per-vertex joint influences of a skinned mesh (1 to 8 per vertex).
pub type SkinWeights = PackedInfluences;
/// A mesh skinned to a skeleton entity; the Skin set writes world-space `positions`
/// and `normals` from the bind data. The bind data is in the skeleton's space and
/// immutable, behind `Arc`s: every instance of one mesh (a file's nodes drawing it, a
/// [`CharacterTemplate`](crate::load::CharacterTemplate)'s characters) shares one copy,
/// and only its skinned outputs are its own. An edit replaces an `Arc` (new weights,
/// say) rather than changing what other instances read.
#[derive(Component, Debug, Clone)]
pub struct SkinnedMesh {
    /// The skeleton entity: one with a [`CharacterSkin`] (a
    /// Scotty3D [`Skeleton`](crate::Skeleton) has one, naming its bones), or with a [`JointSkin`], or any
    /// entity with a transform (the mesh then follows it rigidly through joint 0).
    pub skeleton: Entity,
    /// Influences per vertex (indices are bones of the skeleton).
    pub weights: Arc<SkinWeights>,
    /// Bind positions.
    pub bind_positions: Arc<[Vec3]>,
    /// Bind normals.
    pub bind_normals: Arc<[Vec3]>,
    /// Triangles.
    pub indices: Arc<[u32]>,
    /// Skinned positions, world space.
    pub positions: Vec<Vec3>,
    /// Skinned unit normals, world space.
    pub normals: Vec<Vec3>,
    pub(crate) palette: Vec<Affine3A>,
}

impl SkinnedMesh {
    /// A mesh before its first skin: outputs start at the bind pose. Give it `Arc`s to
    /// share bind data with other instances, or `Vec`s for a mesh of its own.
    pub fn new(
        skeleton: Entity,
        weights: impl Into<Arc<SkinWeights>>,
        bind_positions: impl Into<Arc<[Vec3]>>,
        bind_normals: impl Into<Arc<[Vec3]>>,
        indices: impl Into<Arc<[u32]>>,
    ) -> Self {
        let (bind_positions, bind_normals) = (bind_positions.into(), bind_normals.into());
        Self {
            skeleton,
            weights: weights.into(),
            positions: bind_positions.to_vec(),
            normals: bind_normals.to_vec(),
            bind_positions,
            bind_normals,
            indices: indices.into(),
            palette: Vec::new(),
        }
    }
}

impl SkinnedMesh {
    /// The world-space palette (`world · model_j · inverse_bind_j` per joint) of the last skin, for
    /// skinning on a GPU.
    pub fn palette(&self) -> &[Affine3A] {
        &self.palette
    }
}

/// Where the Skin set deforms meshes (a resource; [`SkinTarget::Cpu`] when absent).
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SkinTarget {
    /// Skinned positions and normals are written to every [`SkinnedMesh`].
    #[default]
    Cpu,
    /// Only palettes are computed; a renderer skins in its vertex shader. Meshes with a
    /// [`Collider::Skinned`] are still skinned on the CPU (particles hit them), the rest
    /// keep stale `positions` and `normals`.
    Gpu,
}

/// The joints of a skin whose joints are entities (glTF): a [`SkinnedMesh`] whose
/// `skeleton` is this entity gets the palette `world(joint) · inverse_bind`.
#[derive(Component, Debug, Clone, Default)]
pub struct JointSkin {
    /// The joint entities.
    pub joints: Vec<Entity>,
    /// Their names (for output).
    pub names: Vec<String>,
    /// One inverse bind matrix per joint.
    pub inverse_bind: Vec<Affine3A>,
}

/// A node's morph weights (animated by [`TrackTarget::MorphWeight`] tracks). A non-finite
/// weight counts as zero.
#[derive(Component, Debug, Clone, Default, PartialEq)]
pub struct MorphWeights(pub Vec<f32>);

/// Morph targets of a [`SkinnedMesh`], blended into its bind data before skinning with
/// the [`MorphWeights`] of entity `weights`. The deltas are immutable behind `Arc`s,
/// shared by every instance of the mesh, like its bind data.
#[derive(Component, Debug, Clone)]
pub struct MorphTargets {
    /// The entity whose weights apply.
    pub weights: Entity,
    /// Position deltas per target (empty for a target without them).
    pub positions: Arc<[Vec<Vec3>]>,
    /// Normal deltas per target (empty for a target without them).
    pub normals: Arc<[Vec<Vec3>]>,
    /// Tangent deltas per target (`xyz`; empty for a target without them, and for all
    /// targets of a mesh without tangents). The renderer adds them to its
    /// [`Surface`](crate::Surface)'s tangents before skinning those.
    pub tangents: Arc<[Vec<Vec3>]>,
    pub(crate) scratch: (Vec<Vec3>, Vec<Vec3>),
}

impl MorphTargets {
    /// Targets blended with the weights of entity `weights` (`Arc`s to share them with
    /// other instances, `Vec`s for targets of its own).
    pub fn new(
        weights: Entity,
        positions: impl Into<Arc<[Vec<Vec3>]>>,
        normals: impl Into<Arc<[Vec<Vec3>]>>,
    ) -> Self {
        Self {
            weights,
            positions: positions.into(),
            normals: normals.into(),
            tangents: Arc::from(Vec::new()),
            scratch: Default::default(),
        }
    }

    /// The same targets with tangent deltas (one list per target).
    pub fn with_tangents(mut self, tangents: impl Into<Arc<[Vec<Vec3>]>>) -> Self {
        self.tangents = tangents.into();
        self
    }
}

/// Animate: samples every [`TrackTarget::MorphWeight`] track into its entity's
/// [`MorphWeights`].
pub fn animate_morph_tracks(mut tracks: PlayingTracks, mut morphs: Query<&mut MorphWeights>) {
    let morph_target = |t: &TrackTarget| matches!(t, TrackTarget::MorphWeight(_));
    tracks.apply(morph_target, |s| {
        let (TrackTarget::MorphWeight(i), TrackValue::Scalar(x)) = (s.target, s.value) else {
            return Applied::WrongValue;
        };
        morphs
            .get_mut(s.entity)
            .ok()
            .and_then(|mut m| m.0.get_mut(i as usize).map(|w| *w = x))
            .into()
    });
}

/// What a skinned mesh's `skeleton` can be: a character's skin (a Scotty3D skeleton
/// included), a skin of joint entities, or any entity with a transform.
#[derive(bevy_ecs::system::SystemParam)]
pub struct PaletteSources<'w, 's> {
    joint_skins: Query<'w, 's, &'static JointSkin>,
    character_skins: Query<'w, 's, &'static CharacterSkin>,
    character_poses: Query<'w, 's, &'static CharacterPose>,
    globals: Query<'w, 's, &'static GlobalTransform>,
}

/// Skin: every skinned mesh's world positions and normals, meshes in parallel. The
/// palette is `world(character) · (model(joint) · IBM_j)` for a
/// [`CharacterSkin`] (for a Scotty3D skeleton `W · P_j · B_j⁻¹`),
/// `world(joint) · IBM_j` for a [`JointSkin`], and the entity's world transform (one
/// joint) for any other entity with a transform; morph targets are blended in first; skinned colliders are refitted to
/// the result.
#[allow(clippy::type_complexity)]
pub fn skin_meshes(
    sources: PaletteSources,
    weights: Query<&MorphWeights>,
    mut meshes: Query<(
        Entity,
        &mut SkinnedMesh,
        Option<&mut MorphTargets>,
        Option<&mut Collider>,
    )>,
    target: Option<Res<SkinTarget>>,
    mut warnings: ResMut<Warnings>,
) {
    let PaletteSources {
        joint_skins,
        character_skins,
        character_poses,
        globals,
    } = sources;
    let on_gpu = matches!(target.as_deref(), Some(SkinTarget::Gpu));
    let mut items: Vec<_> = meshes.iter_mut().collect();
    let failures: Vec<(Entity, &'static str)> = items
        .par_iter_mut()
        .filter_map(|(e, mesh, morph, collider)| {
            let mesh = &mut **mesh;
            mesh.palette.clear();
            if let Ok(skin) = joint_skins.get(mesh.skeleton) {
                for (j, ibm) in skin.joints.iter().zip(&skin.inverse_bind) {
                    let Ok(g) = globals.get(*j) else {
                        return Some((*e, "skin joint entity is gone"));
                    };
                    mesh.palette.push(g.affine() * *ibm);
                }
            } else if let Ok(skin) = character_skins.get(mesh.skeleton) {
                let Some(pose) = skin.character.and_then(|c| character_poses.get(c).ok()) else {
                    return Some((*e, "character skin's character is missing"));
                };
                for (&j, ibm) in skin.joints.iter().zip(&skin.inverse_bind) {
                    let Some(m) = pose.model.get(j as usize) else {
                        return Some((*e, "character skin names a joint its rig lacks"));
                    };
                    mesh.palette.push(pose.world * (*m * *ibm));
                }
            } else if let Ok(g) = globals.get(mesh.skeleton) {
                // Bound to a plain entity: the mesh follows it rigidly (joint 0).
                mesh.palette.push(g.affine());
            } else {
                return Some((*e, "skinned mesh's skeleton is missing"));
            }
            // A renderer skins it from the palette; only colliders need CPU positions.
            if on_gpu && !matches!(collider.as_deref(), Some(Collider::Skinned(_))) {
                return None;
            }
            let n = mesh.bind_positions.len();
            mesh.positions.resize(n, Vec3::ZERO);
            mesh.normals.resize(n, Vec3::ZERO);
            let (bind_p, bind_n) = match morph {
                Some(m) => {
                    let m = &mut **m;
                    let w = weights
                        .get(m.weights)
                        .map(|w| w.0.as_slice())
                        .unwrap_or(&[]);
                    let (sp, sn) = &mut m.scratch;
                    sp.clear();
                    sp.extend_from_slice(&mesh.bind_positions);
                    sn.clear();
                    sn.extend_from_slice(&mesh.bind_normals);
                    blend_morph_targets(sp, m.positions.iter().map(Vec::as_slice), w);
                    blend_morph_targets(sn, m.normals.iter().map(Vec::as_slice), w);
                    (&sp[..], &sn[..])
                }
                None => (&mesh.bind_positions[..], &mesh.bind_normals[..]),
            };
            let job = SkinningJob {
                palette: Palette::Linear(&mesh.palette),
                influences: &mesh.weights,
                positions: bind_p,
                normals: bind_n,
                out_positions: &mut mesh.positions,
                out_normals: &mut mesh.normals,
            };
            if job.run().is_err() {
                return Some((
                    *e,
                    "skinned mesh's weights or sizes do not fit its skeleton",
                ));
            }
            if let Some(collider) = collider
                && let Collider::Skinned(bvh) = &mut **collider
            {
                match bvh {
                    Some(b) => {
                        if b.refit(&mesh.positions).is_err() {
                            return Some((*e, "skinned collider lost its vertices"));
                        }
                    }
                    None => match DeformableCollider::new(&mesh.positions, &mesh.indices) {
                        Ok(b) => *bvh = Some(b),
                        Err(_) => return Some((*e, "skinned collider has no usable triangles")),
                    },
                }
            }
            None
        })
        .collect();
    for (e, what) in failures {
        warnings.once(e, what);
    }
}
