//! The retargeting job: a source pose onto a target rig, and a source clip baked into a
//! clip of the target.

use glam::{Affine3A, Quat, Vec3, Vec3A};

use super::RetargetError;
use super::map::{BoneMap, SourcePoint, rest_positions};
use super::names::Part;
use crate::animation::{Clip, JointCurve, JointTrack, SamplingCache, SamplingJob};
use crate::skeleton::{
    JointRig, NO_PARENT, Transform, TwoBoneIk, TwoBoneIkJob, arc, check_parents, limb_bend,
};
use crate::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline};

/// How a [`Retargeter`] scales and fixes up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RetargetOptions {
    /// Scale of the hips' horizontal motion (`None`: the target's hips height over the
    /// source's).
    pub horizontal: Option<f32>,
    /// Scale of their vertical motion (`None`: the same ratio).
    pub vertical: Option<f32>,
    /// Solve each mapped leg (thigh, shin, foot) by two-bone IK after the FK pass, so
    /// its foot goes where the source's goes, scaled.
    pub feet: bool,
    /// Up, in both rigs' model space.
    pub up: Vec3,
    /// The characters' forward, in both rigs' model space (where knees point).
    pub forward: Vec3,
}

impl Default for RetargetOptions {
    fn default() -> Self {
        Self {
            horizontal: None,
            vertical: None,
            feet: true,
            up: Vec3::Y,
            forward: Vec3::Z,
        }
    }
}

/// A source rig's motion on a target rig (see the [module](super)): set up once from
/// the two rigs' rest poses (each side's retarget pose) and a [`BoneMap`], then run on
/// any pose of the source. Rigs are taken to have uniform, positive scales.
#[derive(Debug, Clone)]
pub struct Retargeter {
    source: JointRig,
    target: JointRig,
    map: BoneMap,
    source_rest: Vec<(Quat, Vec3)>,
    target_rest: Vec<(Quat, Vec3)>,
    /// Per target joint: the turn of its rest pose that points its bone where its
    /// source's points at rest.
    align: Vec<Quat>,
    /// Target joints that carry the translation, and their source joints.
    carriers: Vec<(usize, usize)>,
    /// Horizontal and vertical scale of the carried translation.
    scale: (f32, f32),
    up: Vec3,
    forward: Vec3,
    /// Thigh, shin and foot of each leg solved after FK, with the source's foot.
    legs: Vec<([usize; 3], usize)>,
    /// Source joints whose positions a run needs (the carriers' and the feet's sources
    /// and what is above them): the rest need no FK.
    source_placed: Vec<bool>,
    /// Target joints whose model transforms a run needs (above the carriers, the legs).
    target_placed: Vec<bool>,
}

/// `wanted` and every joint above them, marked.
fn with_ancestors(parents: &[u32], wanted: impl IntoIterator<Item = usize>) -> Vec<bool> {
    let mut marked = vec![false; parents.len()];
    for j in wanted {
        let mut k = j;
        while k < marked.len() && !marked[k] {
            marked[k] = true;
            match parents[k] {
                NO_PARENT => break,
                p => k = p as usize,
            }
        }
    }
    marked
}

/// A retargeter's working memory, so [`Retargeter::run_with`] allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct RetargetScratch {
    source_rotations: Vec<Quat>,
    source_models: Vec<Affine3A>,
    deltas: Vec<Quat>,
    target_rotations: Vec<Quat>,
    target_models: Vec<Affine3A>,
}

/// Model-space rotation of each joint, from local rotations (uniform scales). Products
/// of unit quaternions are left as they come (their length drifts by rounding only):
/// what the retargeter writes is normalised once, at the end.
fn model_rotations(parents: &[u32], locals: &[Transform], out: &mut [Quat]) {
    for j in 0..parents.len() {
        out[j] = match parents[j] {
            NO_PARENT => locals[j].rotation,
            p => out[p as usize] * locals[j].rotation,
        };
    }
}

fn rest_of(rig: &JointRig) -> Vec<(Quat, Vec3)> {
    let mut r = vec![Quat::IDENTITY; rig.len()];
    model_rotations(&rig.parents, &rig.rest, &mut r);
    r.into_iter().zip(rest_positions(rig)).collect()
}

impl Retargeter {
    /// Sets up `source` → `target` through `map`.
    pub fn new(
        source: &JointRig,
        target: &JointRig,
        map: BoneMap,
        options: RetargetOptions,
    ) -> Result<Self, RetargetError> {
        check_parents(&source.parents)?;
        check_parents(&target.parents)?;
        crate::check_len("bone map", target.len(), map.sources.len())
            .map_err(crate::skeleton::SkeletonError::from)?;
        if let Some(p) = map.sources.iter().flatten().find(|p| {
            p.a as usize >= source.len() || p.b as usize >= source.len() || !p.f.is_finite()
        }) {
            return Err(RetargetError::UnknownJoint {
                side: "source",
                name: format!("#{}", p.a.max(p.b)),
            });
        }
        let up = options.up.normalize_or(Vec3::Y);
        let source_rest = rest_of(source);
        let target_rest = rest_of(target);
        let point = |p: &SourcePoint| {
            source_rest[p.a as usize]
                .1
                .lerp(source_rest[p.b as usize].1, p.f)
        };
        // Each mapped bone's rest turned to point where its source points: the bone
        // runs to its first mapped child, on both sides.
        let mut align = vec![Quat::IDENTITY; target.len()];
        for j in 0..target.len() {
            let inherited = match target.parents[j] {
                NO_PARENT => Quat::IDENTITY,
                p => align[p as usize],
            };
            align[j] = inherited;
            let Some(pj) = map.sources[j] else { continue };
            let child = (j + 1..target.len())
                .find(|&c| target.parents[c] == j as u32 && map.sources[c].is_some());
            let Some(c) = child else { continue };
            let Some(pc) = map.sources[c] else { continue };
            let dt = target_rest[c].1 - target_rest[j].1;
            let ds = point(&pc) - point(&pj);
            if dt.length_squared() > 1e-12 && ds.length_squared() > 1e-12 {
                align[j] = arc(dt.normalize().into(), ds.normalize().into());
            }
        }
        let parts = super::map::parts(target);
        let first_mapped = (0..target.len()).find(|&j| map.sources[j].is_some());
        let mut carriers: Vec<(usize, usize)> = (0..target.len())
            .filter(|&j| Some(j) == first_mapped || matches!(parts[j], Part::Hips | Part::Root))
            .filter_map(|j| map.sources[j].map(|p| (j, p.a as usize)))
            .collect();
        // A rig of several roots (the Scotty3D human's spine and hips all start at its
        // base) carries the travel at every root, from the first carrier's source.
        if let Some(&(_, src)) = carriers.first()
            && target.parents.iter().filter(|&&p| p == NO_PARENT).count() > 1
        {
            for j in (0..target.len()).filter(|&j| target.parents[j] == NO_PARENT) {
                if !carriers.iter().any(|(c, _)| *c == j) {
                    carriers.push((j, src));
                }
            }
        }
        carriers.dedup();
        // The hips' heights: the first carrier that is the hips, else the first.
        let hips = carriers
            .iter()
            .find(|(j, _)| parts[*j] == Part::Hips)
            .or(carriers.first())
            .copied();
        let ratio = hips.map_or(1.0, |(t, s)| {
            let (ht, hs) = (target_rest[t].1.dot(up), source_rest[s].1.dot(up));
            if ht.abs() > 1e-6 && hs.abs() > 1e-6 && (ht / hs) > 0.0 {
                ht / hs
            } else {
                1.0
            }
        });
        let horizontal = options.horizontal.unwrap_or(ratio);
        let vertical = options.vertical.unwrap_or(ratio);
        for s in [horizontal, vertical] {
            if !(s.is_finite() && s > 0.0) {
                return Err(RetargetError::Scale(s));
            }
        }
        let mut legs = Vec::new();
        if options.feet {
            for side in [super::Side::Left, super::Side::Right] {
                let names = super::map::sides(target);
                let find =
                    |part: Part| (0..target.len()).find(|&j| parts[j] == part && names[j] == side);
                let (Some(u), Some(l), Some(f)) =
                    (find(Part::UpperLeg), find(Part::LowerLeg), find(Part::Foot))
                else {
                    continue;
                };
                let direct = |j: usize| map.sources[j].filter(|p| p.a == p.b);
                if target.parents[l] == u as u32
                    && target.parents[f] == l as u32
                    && direct(u).is_some()
                    && direct(l).is_some()
                    && let Some(sf) = direct(f)
                {
                    legs.push(([u, l, f], sf.a as usize));
                }
            }
        }
        let source_placed = with_ancestors(
            &source.parents,
            carriers.iter().map(|c| c.1).chain(legs.iter().map(|l| l.1)),
        );
        let target_placed = with_ancestors(
            &target.parents,
            carriers
                .iter()
                .map(|c| c.0)
                .chain(legs.iter().flat_map(|l| l.0)),
        );
        Ok(Self {
            source: source.clone(),
            target: target.clone(),
            map,
            source_rest,
            target_rest,
            align,
            carriers,
            scale: (horizontal, vertical),
            up,
            forward: options.forward.normalize_or(Vec3::Z),
            legs,
            source_placed,
            target_placed,
        })
    }

    /// The map it uses.
    pub fn map(&self) -> &BoneMap {
        &self.map
    }

    /// The horizontal and vertical scale of the carried translation.
    pub fn scale(&self) -> (f32, f32) {
        self.scale
    }

    /// A source-space offset scaled into the target: horizontally and vertically on
    /// their own.
    fn scaled(&self, d: Vec3) -> Vec3 {
        let v = self.up * d.dot(self.up);
        (d - v) * self.scale.0 + v * self.scale.1
    }

    /// The target's pose for source pose `source` (local transforms of the source rig)
    /// into `out` (one per target joint).
    pub fn run(&self, source: &[Transform], out: &mut [Transform]) -> Result<(), RetargetError> {
        self.run_with(source, out, &mut RetargetScratch::default())
    }

    /// [`run`](Self::run) with working memory kept between calls.
    pub fn run_with(
        &self,
        source: &[Transform],
        out: &mut [Transform],
        scratch: &mut RetargetScratch,
    ) -> Result<(), RetargetError> {
        let (ns, nt) = (self.source.len(), self.target.len());
        crate::check_len("source pose", ns, source.len())
            .map_err(crate::skeleton::SkeletonError::from)?;
        crate::check_len("target pose", nt, out.len())
            .map_err(crate::skeleton::SkeletonError::from)?;
        let s = scratch;
        s.source_rotations.resize(ns, Quat::IDENTITY);
        s.source_models.resize(ns, Affine3A::IDENTITY);
        s.deltas.resize(ns, Quat::IDENTITY);
        s.target_rotations.resize(nt, Quat::IDENTITY);
        s.target_models.resize(nt, Affine3A::IDENTITY);
        model_rotations(&self.source.parents, source, &mut s.source_rotations);
        // Positions only where the travel and the feet are read (parents first).
        for i in (0..ns).filter(|&i| self.source_placed[i]) {
            let local = source[i].to_affine();
            s.source_models[i] = match self.source.parents[i] {
                NO_PARENT => local,
                p => s.source_models[p as usize] * local,
            };
        }
        for i in 0..ns {
            s.deltas[i] = s.source_rotations[i] * self.source_rest[i].0.conjugate();
        }
        let source_position =
            |i: usize, s: &RetargetScratch| Vec3::from(s.source_models[i].translation);
        // Parents first: each joint's parent is done when it is reached.
        #[allow(clippy::needless_range_loop)]
        for j in 0..nt {
            out[j] = self.target.rest[j];
            let parent = self.target.parents[j];
            let (parent_rotation, parent_model) = match parent {
                NO_PARENT => (Quat::IDENTITY, Affine3A::IDENTITY),
                p => (s.target_rotations[p as usize], s.target_models[p as usize]),
            };
            if let Some(p) = self.map.sources[j] {
                let delta = if p.a == p.b {
                    s.deltas[p.a as usize]
                } else {
                    crate::spline::slerp(s.deltas[p.a as usize], s.deltas[p.b as usize], p.f)
                };
                let model = delta * self.align[j] * self.target_rest[j].0;
                out[j].rotation = (parent_rotation.conjugate() * model).normalize();
                s.target_rotations[j] = model;
            } else {
                s.target_rotations[j] = parent_rotation * out[j].rotation;
            }
            if let Some(&(_, src)) = self.carriers.iter().find(|(t, _)| *t == j) {
                let moved = source_position(src, s) - self.source_rest[src].1;
                let want = self.target_rest[j].1 + self.scaled(moved);
                out[j].translation = parent_model.inverse().transform_point3(want);
            }
            if self.target_placed[j] {
                s.target_models[j] = parent_model * out[j].to_affine();
            }
        }
        for &([u, l, f], src) in &self.legs {
            let moved = source_position(src, s) - self.source_rest[src].1;
            let goal = self.target_rest[f].1 + self.scaled(moved);
            let models = &s.target_models;
            let [ph, pk, pa] = [u, l, f].map(|j| Vec3::from(models[j].translation));
            if pa.distance(goal) <= 1e-6 * (1.0 + goal.length()) {
                continue;
            }
            // The knee bends as the pose bends it; a leg too straight to read takes the
            // character's forward (pole) and its right (the hinge, lower × upper for a
            // knee that points forward) turned as its thigh and shin have turned.
            let turned =
                |j: usize, v: Vec3| (s.target_rotations[j] * self.target_rest[j].0.conjugate()) * v;
            let (pole, hinge) = limb_bend(ph, pk, pa).unwrap_or_else(|| {
                let right = self.forward.cross(self.up);
                (turned(u, self.forward), turned(l, right))
            });
            let parent = match self.target.parents[u] {
                NO_PARENT => Affine3A::IDENTITY,
                p => models[p as usize],
            };
            let ik = TwoBoneIkJob {
                parent,
                start: models[u],
                mid: models[l],
                end: pa,
                target: goal,
                pole,
                mid_axis: models[l]
                    .matrix3
                    .inverse()
                    .mul_vec3a(Vec3A::from(hinge))
                    .into(),
                ..TwoBoneIkJob::default()
            }
            .run()?;
            out[u].rotation = TwoBoneIk::apply(out[u].rotation, ik.start_correction);
            out[l].rotation = TwoBoneIk::apply(out[l].rotation, ik.mid_correction);
            // The foot keeps its turn in the character's space.
            let above = match self.target.parents[u] {
                NO_PARENT => Quat::IDENTITY,
                p => s.target_rotations[p as usize],
            };
            let shin = (above * out[u].rotation * out[l].rotation).normalize();
            out[f].rotation = (shin.conjugate() * s.target_rotations[f]).normalize();
        }
        Ok(())
    }

    /// Source clip `clip` as a clip of the target named `name`: sampled at every key
    /// time of the clip (and its end), each target joint that moves keyed by rotation
    /// (slerp between the keys) and the carriers by translation.
    pub fn bake(&self, clip: &Clip, name: &str) -> Result<Clip, RetargetError> {
        // Key times are in the clip's key units.
        let rate = clip.keys_per_second();
        let mut times: Vec<f32> = clip
            .tracks()
            .iter()
            .flat_map(|t| t.curve.key_times().iter().map(move |k| k / rate))
            .filter(|t| t.is_finite())
            .collect();
        times.push(0.0);
        times.push(clip.duration());
        times.sort_by(f32::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() <= 1e-6);
        let mut cache = SamplingCache::default();
        let mut local = self.source.rest.clone();
        let mut pose = self.target.rest.clone();
        let mut scratch = RetargetScratch::default();
        let nt = self.target.len();
        let mut rotations: Vec<Vec<(f32, Quat)>> = vec![Vec::with_capacity(times.len()); nt];
        let mut translations: Vec<Vec<(f32, Vec3)>> = vec![Vec::new(); nt];
        for &t in &times {
            SamplingJob {
                clip,
                time: t,
                cache: &mut cache,
                rest: &self.source.rest,
                out: &mut local,
            }
            .run()?;
            self.run_with(&local, &mut pose, &mut scratch)?;
            for j in 0..nt {
                rotations[j].push((t, pose[j].rotation));
                if self.carriers.iter().any(|(c, _)| *c == j) {
                    translations[j].push((t, pose[j].translation));
                }
            }
        }
        let mut tracks = Vec::new();
        for j in 0..nt {
            let rest = self.target.rest[j].rotation;
            let moves = self.map.sources[j].is_some()
                || rotations[j]
                    .iter()
                    .any(|(_, q)| q.dot(rest).abs() < 1.0 - 1e-7);
            if moves {
                tracks.push(JointTrack {
                    joint: j as u32,
                    curve: JointCurve::Rotation(QuatSpline::from_knots(
                        QuatInterpolation::Slerp,
                        &rotations[j],
                    )?),
                });
            }
            if !translations[j].is_empty() {
                tracks.push(JointTrack {
                    joint: j as u32,
                    curve: JointCurve::Translation(Spline::from_knots(
                        Interpolation::Linear,
                        &translations[j],
                    )?),
                });
            }
        }
        Ok(Clip::new(name, tracks).with_duration(clip.duration()))
    }
}
