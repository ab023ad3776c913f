//! Spherical particles under gravity that bounce elastically off the scene
//! (Scotty3D's rules), and emitters that spawn them deterministically from a seed.
//!
//! ```
//! use tendon_core::collide::StaticCollider;
//! use tendon_core::glam::{Affine3A, Vec3};
//! use tendon_core::particles::{EmitterParams, ParticleSystem};
//! use tendon_core::shapes::box_mesh;
//!
//! // A floor whose top is at y = 0, and an emitter 1 m above it pouring straight down.
//! let (p, idx) = box_mesh(Vec3::new(2.0, 0.1, 2.0));
//! let floor: Vec<Vec3> = p.iter().map(|&v| v - Vec3::new(0.0, 0.1, 0.0)).collect();
//! let floor = StaticCollider::new(&floor, &idx).unwrap();
//! let params = EmitterParams { rate: 100.0, radius: 0.05, initial_velocity: 0.0, ..Default::default() };
//! let mut water = ParticleSystem::new(params).unwrap();
//! let above = Affine3A::from_translation(Vec3::new(0.0, 1.0, 0.0));
//! for _ in 0..120 {
//!     water.advance(&floor, &above, 1.0 / 60.0);
//! }
//! assert!(water.particles.len() > 150);
//! // Elastic bounces: nothing has fallen through.
//! assert!(water.particles.iter().all(|q| q.position.y > -1e-3));
//! ```

use crate::collide::{DeformableCollider, RayCast, SweptContact};
use glam::{Affine3A, Vec3, Vec3A};
use rayon::prelude::*;

/// Problems with emitter parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParticleError {
    /// A parameter is NaN or infinite.
    #[error("emitter parameter `{0}` is not finite")]
    NonFinite(&'static str),
    /// A parameter that must not be negative is.
    #[error("emitter parameter `{name}` is {value}; it must be >= 0")]
    Negative {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f32,
    },
    /// The emitter would create more than its [`ParticleLimits`] allow.
    #[error(
        "the emitter makes {} {what}, over the limit of {limit} (raise ParticleLimits::{field}, or {flag} in the program)",
        count_text(*count)
    )]
    OverLimit {
        /// What is counted ("particles a step").
        what: &'static str,
        /// How many the parameters make (`rate × step_size`, rounded up).
        count: f64,
        /// The limit.
        limit: usize,
        /// The [`ParticleLimits`] field that sets it.
        field: &'static str,
        /// The program's flag that sets it.
        flag: &'static str,
    },
    /// A run would have more particles alive than the [`ParticleLimits`] allow.
    #[error(
        "the emitter would have {} particles alive within {seconds} s, over the limit of {limit} (raise ParticleLimits::max_alive, or --max-particles in the program)",
        count_text(*count)
    )]
    AliveOverLimit {
        /// The most alive at once within the run ([`ParticleSystem::alive_within`]).
        count: f64,
        /// The run's length.
        seconds: f64,
        /// The limit.
        limit: usize,
    },
}

/// A count as a whole number, or in scientific notation past 10¹⁵ (a rate of 10³⁰).
fn count_text(count: f64) -> String {
    if count < 1e15 {
        format!("{count:.0}")
    } else {
        format!("{count:e}")
    }
}

/// Caps on what one emitter may create, so a parameter (a file's `rate` of 10³⁰) cannot
/// exhaust memory or stall a tick. Spawns a step are checked against the parameters
/// when a system is made or its parameters change; particles alive are bounded at every
/// spawn (a spawn that would pass the bound is cut short, and
/// [`ParticleSystem::reached_limit`] says so), and a run of known length is checked
/// before it starts ([`ParticleSystem::check_run`]): a long lifetime is no reason to
/// refuse a short run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParticleLimits {
    /// Particles alive at once: 10 million by default, about 300 MB.
    pub max_alive: usize,
    /// Particles spawned in one step (`rate × step_size`): 100,000 by default.
    pub max_spawns_per_step: usize,
}

impl Default for ParticleLimits {
    fn default() -> Self {
        Self {
            max_alive: 10_000_000,
            max_spawns_per_step: 100_000,
        }
    }
}

impl ParticleLimits {
    /// Checks that `params` spawn no more a step than these limits allow.
    pub fn check(&self, params: &EmitterParams) -> Result<(), ParticleError> {
        let per_step = (f64::from(params.rate) * f64::from(params.step_size)).ceil();
        if per_step > self.max_spawns_per_step as f64 {
            return Err(ParticleError::OverLimit {
                what: "particles a step",
                count: per_step,
                limit: self.max_spawns_per_step,
                field: "max_spawns_per_step",
                flag: "--max-spawns",
            });
        }
        Ok(())
    }
}

/// One particle: world-space position and velocity, and the time it has left.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Particle {
    /// Centre of the sphere.
    pub position: Vec3,
    /// Velocity.
    pub velocity: Vec3,
    /// Seconds left to live.
    pub age: f32,
}

/// Bounces allowed within one step; past it the particle rests for the rest of the
/// step, so a sphere wedged in a crevice can never tunnel.
const MAX_BOUNCES: u32 = 32;

/// The smallest radius a particle collides with (metres). A smaller sphere (radius 0
/// included) collides as this one: its centre stops this far from a surface, never on
/// it, where rounding puts it on either side (95% of radius-0 particles left a closed
/// sphere).
pub const MIN_CONTACT_RADIUS: f32 = 2e-4;

impl Particle {
    /// Advances by `dt` (Scotty3D's step): move along the velocity, colliding on the
    /// way (a sphere of `radius` touches a surface when its ray has gone
    /// `d - radius/|cos θ|`; it is moved there, its velocity reflected about the normal
    /// at the same speed, and the rest of the step continues; a negative contact
    /// distance means already touching: reflect without moving). Then
    /// `velocity += gravity·dt` and `age -= dt`. Returns true while `age > 0`.
    ///
    /// `dt <= 0` or NaN changes nothing. A particle with non-finite state is killed.
    /// Radii below [`MIN_CONTACT_RADIUS`] collide as it.
    pub fn update(&mut self, scene: &impl RayCast, gravity: Vec3, radius: f32, dt: f32) -> bool {
        let radius = radius.max(MIN_CONTACT_RADIUS);
        if !(dt > 0.0) {
            return self.age > 0.0;
        }
        if !(self.position.is_finite() && self.velocity.is_finite()) {
            self.age = 0.0;
            return false;
        }
        let mut pos = Vec3A::from(self.position);
        let mut vel = Vec3A::from(self.velocity);
        let mut remaining = dt;
        let mut bounces = 0;
        while remaining > 0.0 {
            let speed = vel.length();
            if !(speed > 0.0) {
                break;
            }
            let dir = vel / speed;
            let travel = speed * remaining;
            if let Some(hit) = scene.closest_hit(pos, dir, f32::INFINITY) {
                let cos = dir.dot(hit.normal).abs();
                if cos > 0.0 {
                    let contact = hit.distance - radius / cos;
                    if contact <= travel {
                        if bounces == MAX_BOUNCES {
                            break;
                        }
                        bounces += 1;
                        if contact > 0.0 {
                            pos += dir * contact;
                            remaining -= contact / speed;
                        }
                        vel -= hit.normal * (2.0 * vel.dot(hit.normal));
                        continue;
                    }
                }
            }
            pos += vel * remaining;
            break;
        }
        self.position = pos.into();
        self.velocity = Vec3::from(vel) + gravity * dt;
        self.age -= dt;
        self.age > 0.0
    }

    /// [`Particle::update`] with gravity integrated exactly ([`Integrator::Ballistic`]):
    /// over what is left of the step the particle moves along the chord of its parabola,
    /// at `v + g·remaining/2`; at a contact its velocity points along `v + g·(time so
    /// far)` at the speed energy gives there, and is reflected; a step without contact
    /// gains exactly `g·dt`. Energy is kept in flight and at bounces. The same contact
    /// rule and [`MIN_CONTACT_RADIUS`] as [`Particle::update`].
    pub fn update_ballistic(
        &mut self,
        scene: &impl RayCast,
        gravity: Vec3,
        radius: f32,
        dt: f32,
    ) -> bool {
        let radius = radius.max(MIN_CONTACT_RADIUS);
        if !(dt > 0.0) {
            return self.age > 0.0;
        }
        if !(self.position.is_finite() && self.velocity.is_finite() && gravity.is_finite()) {
            self.age = 0.0;
            return false;
        }
        let g = Vec3A::from(gravity);
        let mut pos = Vec3A::from(self.position);
        let mut vel = Vec3A::from(self.velocity);
        let mut remaining = dt;
        let mut bounces = 0;
        // The surface (its normal, pointing into it) the particle skims: gravity would
        // bring it back before the step ends, in hops too small for chords. It moves
        // along the surface, its speed away from it kept, feeling only gravity's
        // component along it (so energy is kept there too).
        let mut skimmed: Option<Vec3A> = None;
        while remaining > 0.0 {
            let (felt, chord) = match skimmed {
                Some(n) => {
                    let felt = g - n * g.dot(n);
                    let chord = vel + felt * (0.5 * remaining);
                    (felt, chord - n * chord.dot(n))
                }
                None => (g, vel + g * (0.5 * remaining)),
            };
            let speed = chord.length();
            if !(speed > 0.0) {
                vel += felt * remaining;
                break;
            }
            let dir = chord / speed;
            let travel = speed * remaining;
            if let Some(hit) = scene.closest_hit(pos, dir, f32::INFINITY) {
                let cos = dir.dot(hit.normal).abs();
                let contact = hit.distance - radius / cos;
                if cos > 0.0 && contact <= travel {
                    if bounces == MAX_BOUNCES {
                        break;
                    }
                    bounces += 1;
                    let t = contact.max(0.0) / speed;
                    let moved = dir * contact.max(0.0);
                    pos += moved;
                    // The chord runs below the parabola (by g·t·(remaining - t)/2): the
                    // speed at contact is the one energy gives at this point, so a
                    // bounce neither gains nor loses.
                    let speed2 = vel.length_squared() + 2.0 * felt.dot(moved);
                    vel += felt * t;
                    if speed2 > 0.0 {
                        vel = vel.normalize_or_zero() * speed2.sqrt();
                    }
                    remaining -= t;
                    let n = hit.normal * dir.dot(hit.normal).signum();
                    let into = vel.dot(n);
                    if into > 0.0 {
                        vel -= n * (2.0 * into);
                    }
                    skimmed = ((vel + g * (0.5 * remaining)).dot(n) > 0.0).then_some(n);
                    continue;
                }
            }
            pos += chord * remaining;
            vel += felt * remaining;
            break;
        }
        self.position = pos.into();
        self.velocity = vel.into();
        self.age -= dt;
        self.age > 0.0
    }
}

/// [`ParticleSystem::carry`] for one particle.
#[inline]
fn carry_one(
    p: &mut Particle,
    local: &impl RayCast,
    (from, to): (&Affine3A, &Affine3A),
    (inv_from, inv_to): (&Affine3A, &Affine3A),
    radius: f32,
    dt: f32,
) {
    let world = Vec3A::from(p.position);
    let (q0, q1) = (
        inv_from.transform_point3a(world),
        inv_to.transform_point3a(world),
    );
    let path = q1 - q0;
    let length = path.length();
    if !(length > 0.0) || !length.is_finite() {
        return;
    }
    let dir = path / length;
    let Some(hit) = local.closest_hit(q0, dir, f32::INFINITY) else {
        return;
    };
    let cos = dir.dot(hit.normal).abs();
    if !(cos > 0.0) {
        return;
    }
    let contact = hit.distance - radius / cos;
    if contact > length {
        return;
    }
    // The wall reaches the particle: it ends where the wall leaves it, and bounces
    // off the wall's motion there.
    let q = q0 + dir * contact.max(0.0);
    let now = to.transform_point3a(q);
    let wall = (now - from.transform_point3a(q)) / dt;
    // Normals map by the inverse transpose (non-uniform scale tilts them).
    let normal = inv_to
        .matrix3
        .transpose()
        .mul_vec3a(hit.normal)
        .normalize_or_zero();
    // `dir` runs into the wall, so the particle's side of the wall is against it.
    let outward = normal * -dir.dot(hit.normal).signum();
    p.position = now.into();
    p.velocity = bounce_off_wall(Vec3A::from(p.velocity), wall, outward).into();
}

/// A velocity after meeting a wall moving at `wall` whose unit normal `outward` points
/// to the particle's side: relative to the wall, motion into it is reflected, motion
/// already leaving it is kept (a moving wall hands on its speed).
fn bounce_off_wall(velocity: Vec3A, wall: Vec3A, outward: Vec3A) -> Vec3A {
    let relative = velocity - wall;
    let into = relative.dot(outward);
    if into < 0.0 {
        wall + (relative - outward * (2.0 * into))
    } else {
        wall + relative
    }
}

/// Walls one particle's carry resolves at most (the earliest kept): a crease or a corner
/// that closes in meets a few at once.
const MAX_CARRY_CONTACTS: usize = 8;

/// Passes over the contacts that put a carried particle inside every wall that reached
/// it (each pass moves it onto the walls it is still outside of).
const CARRY_PASSES: usize = 4;

/// [`ParticleSystem::carry_deforming`] for one particle: the first wall that reached it
/// carries it along (to that point of the wall now, `radius` off it), every other one
/// that did (the earliest [`MAX_CARRY_CONTACTS`]), faces the same way and met it from
/// the side it started on then puts it `radius` inside its new place, and its velocity
/// bounces off each in the order they reached it.
fn carry_deformed(p: &mut Particle, collider: &DeformableCollider, radius: f32, dt: f32) {
    let start = Vec3A::from(p.position);
    let mut found = [None::<SweptContact>; MAX_CARRY_CONTACTS];
    collider.swept_contacts(start, radius, |c| {
        // Fill the free slots, then replace the latest contact by an earlier one.
        let slot = found.iter_mut().max_by(|a, b| match (a, b) {
            (None, None) => std::cmp::Ordering::Equal,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (Some(_), None) => std::cmp::Ordering::Less,
            (Some(a), Some(b)) => a.time.total_cmp(&b.time),
        });
        if let Some(slot) = slot
            && slot.is_none_or(|s| c.time < s.time)
        {
            *slot = Some(c);
        }
    });
    let mut contacts: [SweptContact; MAX_CARRY_CONTACTS] = [SweptContact {
        time: 0.0,
        then: Vec3A::ZERO,
        now: Vec3A::ZERO,
        normal: Vec3A::ZERO,
        turned: false,
    }; MAX_CARRY_CONTACTS];
    let mut n = 0;
    for c in found.into_iter().flatten() {
        contacts[n] = c;
        n += 1;
    }
    if n == 0 {
        return;
    }
    contacts[..n].sort_by(|a, b| a.time.total_cmp(&b.time));
    // The walls after the first that it must also end up inside of. Not one that
    // faces the first (a bent face's other half, behind whose plane the particle
    // started, meets where the particle would be had the first wall not carried it
    // off), nor a turned one (the particle passing back through a wall that swung past
    // it).
    let first = contacts[0];
    let keeps = |c: &SweptContact| !c.turned && c.normal.dot(first.normal) >= 0.0;
    let mut kept = 1;
    for k in 1..n {
        if keeps(&contacts[k]) {
            contacts[kept] = contacts[k];
            kept += 1;
        }
    }
    let contacts = &contacts[..kept];
    // Carried by the first wall that reached it, with that point of the wall...
    let mut at = contacts[0].now + contacts[0].normal * radius;
    // ...and inside every other one that did (a corner closing in).
    for _ in 0..CARRY_PASSES {
        for c in contacts.iter() {
            let inside = (at - c.now).dot(c.normal);
            if inside < radius {
                at += c.normal * (radius - inside);
            }
        }
    }
    let mut velocity = Vec3A::from(p.velocity);
    for c in contacts.iter() {
        velocity = bounce_off_wall(velocity, (c.now - c.then) / dt, c.normal);
    }
    if at.is_finite() && velocity.is_finite() {
        p.position = at.into();
        p.velocity = velocity.into();
    }
}

/// Emitter parameters (Scotty3D's `Particles` fields).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmitterParams {
    /// Acceleration on every particle.
    pub gravity: Vec3,
    /// Sphere radius used for collisions.
    pub radius: f32,
    /// Initial speed along the emitter's local +y (within the spread cone).
    pub initial_velocity: f32,
    /// Full cone angle of spawn directions, degrees.
    pub spread_angle: f32,
    /// Seconds a particle lives.
    pub lifetime: f32,
    /// Particles per second.
    pub rate: f32,
    /// Fixed simulation step, seconds (0 disables simulation).
    pub step_size: f32,
    /// Seed of the spawn-direction generator.
    pub seed: u32,
    /// How a step integrates gravity (Scotty3D's rule by default).
    pub integrator: Integrator,
}

/// How [`Particle`]s integrate gravity over a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Integrator {
    /// Scotty3D's rule ([`Particle::update`]): move with the velocity at the start of
    /// the step, then add `gravity·dt`. Explicit Euler: each free-flight step gains
    /// `½|g|²dt²` of energy per unit mass (0.48 J/kg a step at 1/10 s), so bouncing
    /// particles climb higher over time at long steps.
    #[default]
    Scotty3D,
    /// Ballistic ([`Particle::update_ballistic`]): move along the chord of the
    /// parabola, at the velocity averaged over the (remaining) step, gravity added up
    /// to each bounce. Free flight is exact and conserves energy at any step; bounces
    /// keep the speed of the moment of contact.
    Ballistic,
}

impl Default for EmitterParams {
    fn default() -> Self {
        Self {
            gravity: Vec3::new(0.0, -9.8, 0.0),
            radius: 0.1,
            initial_velocity: 5.0,
            spread_angle: 0.0,
            lifetime: 5.0,
            rate: 5.0,
            step_size: 0.01,
            seed: 0,
            integrator: Integrator::Scotty3D,
        }
    }
}

impl EmitterParams {
    /// Checks every parameter is finite and the non-negative ones are.
    pub fn validate(&self) -> Result<(), ParticleError> {
        if !self.gravity.is_finite() {
            return Err(ParticleError::NonFinite("gravity"));
        }
        let scalars = [
            ("radius", self.radius),
            ("initial_velocity", self.initial_velocity),
            ("spread_angle", self.spread_angle),
            ("lifetime", self.lifetime),
            ("rate", self.rate),
            ("step_size", self.step_size),
        ];
        for (name, v) in scalars {
            if !v.is_finite() {
                return Err(ParticleError::NonFinite(name));
            }
        }
        for (name, value) in [
            ("radius", self.radius),
            ("rate", self.rate),
            ("step_size", self.step_size),
        ] {
            if value < 0.0 {
                return Err(ParticleError::Negative { name, value });
            }
        }
        Ok(())
    }
}

/// The 32-bit Mersenne Twister (MT19937), bit-compatible with C++'s `std::mt19937`,
/// so seeded emitters spawn the same directions as Scotty3D.
#[derive(Clone)]
pub struct Mt19937 {
    state: [u32; 624],
    index: usize,
}

impl std::fmt::Debug for Mt19937 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mt19937")
            .field("index", &self.index)
            .finish()
    }
}

impl Mt19937 {
    /// Seeds the generator as `std::mt19937::seed` does.
    pub fn new(seed: u32) -> Self {
        let mut state = [0u32; 624];
        state[0] = seed;
        for i in 1..624 {
            let prev = state[i - 1];
            state[i] = 1_812_433_253u32
                .wrapping_mul(prev ^ (prev >> 30))
                .wrapping_add(i as u32);
        }
        Self { state, index: 624 }
    }

    fn twist(&mut self) {
        for i in 0..624 {
            let y = (self.state[i] & 0x8000_0000) | (self.state[(i + 1) % 624] & 0x7fff_ffff);
            let mut next = self.state[(i + 397) % 624] ^ (y >> 1);
            if y & 1 != 0 {
                next ^= 0x9908_b0df;
            }
            self.state[i] = next;
        }
        self.index = 0;
    }

    /// The next 32-bit output.
    pub fn next_u32(&mut self) -> u32 {
        if self.index >= 624 {
            self.twist();
        }
        let mut y = self.state[self.index];
        self.index += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^= y >> 18;
        y
    }

    /// Scotty3D's `RNG::unit`: the next output as a float times 2⁻³² (in [0, 1]).
    pub fn unit(&mut self) -> f32 {
        self.next_u32() as f32 * (1.0 / 4_294_967_296.0)
    }
}

/// An emitter and its live particles.
#[derive(Debug, Clone)]
pub struct ParticleSystem {
    /// Parameters (validated at construction; edit through [`ParticleSystem::set_params`]).
    params: EmitterParams,
    /// Live particles, in spawn order.
    pub particles: Vec<Particle>,
    limits: ParticleLimits,
    step_accum: f32,
    current_step: u64,
    rng: Mt19937,
    alive: Vec<bool>,
    /// Whether a spawn was cut short by `limits.max_alive` since the last reset.
    reached_limit: bool,
}

/// Particles per parallel task.
const PARTICLE_CHUNK: usize = 1024;

impl ParticleSystem {
    /// A system with no particles yet, within the default [`ParticleLimits`].
    pub fn new(params: EmitterParams) -> Result<Self, ParticleError> {
        Self::with_limits(params, ParticleLimits::default())
    }

    /// A system with no particles yet, within `limits`.
    pub fn with_limits(
        params: EmitterParams,
        limits: ParticleLimits,
    ) -> Result<Self, ParticleError> {
        params.validate()?;
        limits.check(&params)?;
        Ok(Self {
            params,
            limits,
            particles: Vec::new(),
            step_accum: 0.0,
            current_step: 0,
            rng: Mt19937::new(params.seed),
            alive: Vec::new(),
            reached_limit: false,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &EmitterParams {
        &self.params
    }

    /// Replaces the parameters (an animated channel, an editor). A new seed takes
    /// effect at the next [`reset`](Self::reset).
    pub fn set_params(&mut self, params: EmitterParams) -> Result<(), ParticleError> {
        params.validate()?;
        self.limits.check(&params)?;
        self.params = params;
        Ok(())
    }

    /// Steps taken since the last reset.
    pub fn current_step(&self) -> u64 {
        self.current_step
    }

    /// The limits it was made with.
    pub fn limits(&self) -> &ParticleLimits {
        &self.limits
    }

    /// Whether a spawn has been cut short by [`ParticleLimits::max_alive`] since the
    /// last reset: it spawns again as particles die.
    pub fn reached_limit(&self) -> bool {
        self.reached_limit
    }

    /// The most particles it can have alive at once over the next `seconds` of
    /// [`advance`](Self::advance): those alive now, and what it spawns in the last
    /// `lifetime` (or all `seconds`, if shorter) plus one step, at its rate now.
    pub fn alive_within(&self, seconds: f64) -> f64 {
        let p = &self.params;
        let span = f64::from(p.lifetime.max(0.0)).min(seconds.max(0.0)) + f64::from(p.step_size);
        self.particles.len() as f64 + (f64::from(p.rate) * span).ceil()
    }

    /// The steps [`advance`](Self::advance) takes over the next `seconds` (to within one:
    /// its accumulator sums in `f32`).
    pub fn steps_within(&self, seconds: f64) -> f64 {
        if !(self.params.step_size >= 1e-6) || !(seconds > 0.0) {
            return 0.0;
        }
        ((f64::from(self.step_accum) + seconds) / f64::from(self.params.step_size)).floor()
    }

    /// Refuses a run of `seconds` that would have more particles alive at once
    /// ([`alive_within`](Self::alive_within)) than its limits allow, so a run of
    /// known length is never cut short silently.
    pub fn check_run(&self, seconds: f64) -> Result<(), ParticleError> {
        let count = self.alive_within(seconds);
        if count > self.limits.max_alive as f64 {
            return Err(ParticleError::AliveOverLimit {
                count,
                seconds,
                limit: self.limits.max_alive,
            });
        }
        Ok(())
    }

    /// Removes every particle and restarts the clock and generator.
    pub fn reset(&mut self) {
        self.reached_limit = false;
        self.particles.clear();
        self.step_accum = 0.0;
        self.current_step = 0;
        self.rng = Mt19937::new(self.params.seed);
    }

    /// Accumulates `dt` and runs whole steps while the accumulator exceeds
    /// `step_size`. Returns the number of steps. `dt` NaN or `<= 0`, or a zero step
    /// size, runs nothing.
    pub fn advance(&mut self, scene: &impl RayCast, to_world: &Affine3A, dt: f32) -> u32 {
        if !(dt > 0.0) || !(self.params.step_size >= 1e-6) {
            return 0;
        }
        self.step_accum += dt;
        let mut steps = 0;
        while self.step_accum > self.params.step_size {
            self.step(scene, to_world);
            self.step_accum -= self.params.step_size;
            steps += 1;
        }
        steps
    }

    /// Lets a rigid collider that moved from `from` to `to` (its local-to-world
    /// transforms at the last tick and now) push the particles it swept, before they
    /// step against its new place: each particle, seen from the collider, moved from
    /// `from⁻¹·p` to `to⁻¹·p`; `local` (the collider's triangles in its own space)
    /// stops that motion at contact, so a particle the wall reaches is carried to the
    /// wall's new place, and its velocity relative to the wall is reflected (a moving
    /// wall hands on its speed). Seen from the collider nothing moves through it, so
    /// what is contained stays contained however fast the collider moves. `dt` is the
    /// tick the motion took (for the wall's velocity); a non-finite or degenerate
    /// transform, or `dt <= 0`, does nothing.
    pub fn carry(&mut self, local: &impl RayCast, from: &Affine3A, to: &Affine3A, dt: f32) {
        if !(dt > 0.0) || from == to || !(from.is_finite() && to.is_finite()) {
            return;
        }
        let (inv_from, inv_to) = (from.inverse(), to.inverse());
        if !(inv_from.is_finite() && inv_to.is_finite()) {
            return;
        }
        // The radius in the collider's space: its smallest scale shrinks the world the
        // most, so dividing by it keeps the world distance at least `radius`.
        let scale = to
            .matrix3
            .x_axis
            .length()
            .min(to.matrix3.y_axis.length())
            .min(to.matrix3.z_axis.length());
        let radius = self.params.radius.max(MIN_CONTACT_RADIUS) / scale.max(1e-12);
        self.particles
            .par_chunks_mut(PARTICLE_CHUNK)
            .for_each(|ps| {
                for p in ps {
                    carry_one(p, local, (from, to), (&inv_from, &inv_to), radius, dt);
                }
            });
    }

    /// Lets a deforming collider (a skinned mesh's, refitted each tick) push the
    /// particles its triangles swept from their previous refit to the last one, before
    /// they step against its new shape: a particle triangles reach
    /// ([`DeformableCollider::swept_contacts`]) is carried by the first, `radius` inside
    /// its new place on the side it was, and kept as far inside each later one that
    /// faces the same way (a corner closing in); its velocity relative to each point of
    /// the wall that reached it is reflected. Each vertex is taken to move in a straight line over
    /// the tick. `dt` is the tick the motion took; `dt <= 0` does nothing.
    pub fn carry_deforming(&mut self, collider: &DeformableCollider, dt: f32) {
        if !(dt > 0.0) {
            return;
        }
        let radius = self.params.radius.max(MIN_CONTACT_RADIUS);
        self.particles
            .par_chunks_mut(PARTICLE_CHUNK)
            .for_each(|ps| {
                for p in ps {
                    carry_deformed(p, collider, radius, dt);
                }
            });
    }

    /// One step: update every particle (in parallel; each is independent, so the result
    /// is the same on any number of threads), drop the dead in order, then spawn
    /// particle `i` for `ceil(n·step·rate) <= i < ceil((n+1)·step·rate)`.
    pub fn step(&mut self, scene: &impl RayCast, to_world: &Affine3A) {
        let p = self.params;
        self.alive.resize(self.particles.len(), false);
        self.particles
            .par_chunks_mut(PARTICLE_CHUNK)
            .zip(self.alive.par_chunks_mut(PARTICLE_CHUNK))
            .for_each(|(ps, alive)| {
                for (q, a) in ps.iter_mut().zip(alive.iter_mut()) {
                    *a = match p.integrator {
                        Integrator::Scotty3D => q.update(scene, p.gravity, p.radius, p.step_size),
                        Integrator::Ballistic => {
                            q.update_ballistic(scene, p.gravity, p.radius, p.step_size)
                        }
                    };
                }
            });
        let mut keep = self.alive.iter();
        self.particles.retain(|_| *keep.next().unwrap_or(&false));

        if p.rate > 0.0 {
            let cos = (p.spread_angle.to_radians() / 2.0).cos();
            let begin = (self.current_step as f64 * p.step_size as f64 * p.rate as f64).ceil();
            let end = ((self.current_step + 1) as f64 * p.step_size as f64 * p.rate as f64).ceil();
            // Within the limits whatever the particles already alive (a file's saved
            // particles, a rate raised between steps).
            let room = self.limits.max_alive.saturating_sub(self.particles.len()) as u64;
            let wanted = ((end.max(0.0) - begin.max(0.0)) as u64)
                .min(self.limits.max_spawns_per_step as u64);
            self.reached_limit |= wanted > room;
            let count = wanted.min(room);
            let origin = to_world.transform_point3(Vec3::ZERO);
            for _ in 0..count {
                let y = cos + (1.0 - cos) * self.rng.unit();
                let phi = 2.0 * std::f32::consts::PI * self.rng.unit();
                let d = (1.0 - y * y).max(0.0).sqrt();
                let dir = Vec3::new(d * phi.cos(), y, d * phi.sin()) * p.initial_velocity;
                self.particles.push(Particle {
                    position: origin,
                    velocity: to_world.transform_vector3(dir),
                    age: p.lifetime,
                });
            }
        }
        self.current_step += 1;
    }
}
