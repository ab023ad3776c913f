//! Particle emitters ([`Emitter`]): spherical particles under gravity, stepped by the
//! Simulate set against every [`Collider`] as it is this tick, their parameters
//! animated by emitter tracks.

use bevy_ecs::prelude::*;
use bevy_transform::components::{GlobalTransform, Transform};
use tendon_core::collide::{Colliders, RayCast};
use tendon_core::particles::ParticleSystem;

use crate::clock::Clock;
use crate::collider::Collider;
use crate::tracks::{Applied, PlayingTracks, TrackTarget, TrackValue};
use crate::warnings::Warnings;

/// One particle (position, velocity, seconds left). Particles live in their [`Emitter`]
/// as one contiguous array rather than as entities, so a step touches no entity storage.
pub use tendon_core::particles::Particle;

/// A particle emitter at its entity's transform (particles start at its origin and fly
/// around its +y axis) with its live particles.
#[derive(Component, Debug, Clone)]
#[require(Transform)]
pub struct Emitter {
    /// The emitter and its particles, world space.
    pub system: ParticleSystem,
}

/// Animate: samples every emitter track ([`TrackTarget::EmitterRate`],
/// [`EmitterSpeed`](TrackTarget::EmitterSpeed), [`EmitterSpread`](TrackTarget::EmitterSpread),
/// [`EmitterLifetime`](TrackTarget::EmitterLifetime)) into its emitter's parameters. An
/// invalid value (a negative rate, NaN) keeps the last good one.
pub fn animate_emitter_tracks(mut tracks: PlayingTracks, mut emitters: Query<&mut Emitter>) {
    let emitter_target = |t: &TrackTarget| {
        matches!(
            t,
            TrackTarget::EmitterRate
                | TrackTarget::EmitterSpeed
                | TrackTarget::EmitterSpread
                | TrackTarget::EmitterLifetime
        )
    };
    tracks.apply(emitter_target, |s| {
        let TrackValue::Scalar(x) = s.value else {
            return Applied::WrongValue;
        };
        let Ok(mut e) = emitters.get_mut(s.entity) else {
            return Applied::MissingTarget;
        };
        let mut p = *e.system.params();
        match s.target {
            TrackTarget::EmitterRate => p.rate = x,
            TrackTarget::EmitterSpeed => p.initial_velocity = x,
            TrackTarget::EmitterSpread => p.spread_angle = x,
            _ => p.lifetime = x,
        }
        // Refused (a negative rate, NaN): the last good value stays, and it is warned
        // about as a target that cannot take it.
        e.system.set_params(p).into()
    });
}

/// Simulate: moving colliders first push the particles they swept since the last
/// simulated tick (rigid ones by their transform's motion, skinned ones by their
/// triangles' motion since the last refit), then every emitter advances by the clock's delta (fixed steps inside
/// each emitter's accumulator) against every collider as it is this tick.
pub fn simulate_particles(
    clock: Res<Clock>,
    mut colliders: Query<&mut Collider>,
    mut emitters: Query<(Entity, &GlobalTransform, &mut Emitter)>,
    mut warnings: ResMut<Warnings>,
) {
    if clock.delta <= 0.0 || clock.delta.is_nan() {
        return;
    }
    // Colliders that moved since the last step push what they swept first: rigid ones
    // from their transform, skinned ones from their triangles' motion since the last
    // refit.
    for c in colliders.iter() {
        match c {
            Collider::Moving {
                still,
                simulated_at: Some(from),
                at,
                ..
            } => {
                for (_, _, mut e) in &mut emitters {
                    e.system.carry(&**still, from, at, clock.delta);
                }
            }
            Collider::Skinned(Some(b)) => {
                for (_, _, mut e) in &mut emitters {
                    e.system.carry_deforming(b, clock.delta);
                }
            }
            _ => {}
        }
    }
    for mut c in &mut colliders {
        if let Collider::Moving {
            simulated_at, at, ..
        } = &mut *c
        {
            *simulated_at = Some(*at);
        }
    }
    let colliders = colliders.as_readonly();
    let refs: Vec<&dyn RayCast> = colliders
        .iter()
        .filter_map(|c| match c {
            Collider::Fixed(s) => Some(s as &dyn RayCast),
            Collider::Moving { bvh, .. } => Some(bvh as &dyn RayCast),
            Collider::Skinned(b) => b.as_ref().map(|b| b as &dyn RayCast),
        })
        .collect();
    let scene = Colliders(&refs);
    for (entity, g, mut e) in &mut emitters {
        e.system.advance(&scene, &g.affine(), clock.delta);
        if e.system.reached_limit() {
            warnings.notice(
                entity,
                "emitter reached its limit of particles alive: it spawns again as they die (raise ParticleLimits::max_alive, or --max-particles in the program)",
            );
        }
    }
}
