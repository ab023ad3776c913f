//! Geometry that particles bounce off: fixed triangles, rigid meshes following their
//! entity, and skinned meshes deforming with their skeleton (refitted by the Skin set).

use bevy_ecs::prelude::*;
use bevy_transform::components::GlobalTransform;
use glam::{Affine3A, Vec3};
use tendon_core::collide::{CollideError, DeformableCollider, StaticCollider};

/// Geometry that particles bounce off.
#[derive(Component)]
pub enum Collider {
    /// World-space triangles that never move (a compressed wide BVH).
    Fixed(StaticCollider),
    /// Triangles local to the entity, following its transform every tick (refitted);
    /// particles it sweeps are pushed along ([`ParticleSystem::carry`](tendon_core::particles::ParticleSystem::carry)).
    Moving {
        /// Local positions.
        local: Vec<Vec3>,
        /// The refitted BVH over the world positions.
        bvh: DeformableCollider,
        /// World positions this tick.
        world: Vec<Vec3>,
        /// The triangles in the entity's own space, where its motion is a particle's.
        still: Box<StaticCollider>,
        /// Its transform when particles last stepped (`None` before the first step).
        simulated_at: Option<Affine3A>,
        /// Its transform now.
        at: Affine3A,
    },
    /// The entity's own [`SkinnedMesh`](crate::SkinnedMesh), refitted to its skinned positions every tick
    /// (built at the first skin).
    Skinned(Option<DeformableCollider>),
}

impl Collider {
    /// A collider that never moves, from world-space triangles.
    pub fn fixed(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        StaticCollider::new(positions, indices).map(Collider::Fixed)
    }

    /// A rigid collider following its entity, from entity-local triangles.
    pub fn moving(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        Ok(Collider::Moving {
            bvh: DeformableCollider::new(positions, indices)?,
            still: Box::new(StaticCollider::new(positions, indices)?),
            local: positions.to_vec(),
            world: positions.to_vec(),
            simulated_at: None,
            at: Affine3A::IDENTITY,
        })
    }

    /// The entity's skinned mesh, deforming with it.
    pub fn skinned() -> Self {
        Collider::Skinned(None)
    }
}

/// Skin: moving rigid colliders follow their entity's transform (refitted).
pub fn move_colliders(mut q: Query<(&GlobalTransform, &mut Collider)>) {
    for (g, mut c) in &mut q {
        if let Collider::Moving {
            local,
            bvh,
            world,
            at,
            ..
        } = &mut *c
        {
            let a = g.affine();
            *at = a;
            world.clear();
            world.extend(local.iter().map(|&p| a.transform_point3(p)));
            // Same vertex count as at construction, so refit cannot fail.
            let _ = bvh.refit(world);
        }
    }
}
