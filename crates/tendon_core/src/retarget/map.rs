//! The bone map: for each target joint, the source joint (or the point between two
//! source joints of a chain) whose motion it takes.

use std::collections::HashMap;

use glam::Vec3;

use super::RetargetError;
use super::names::{JointName, Part, Region, Side, numbered_chain};
use crate::skeleton::{JointRig, NO_PARENT};

/// Where a target joint takes its motion from: source joint `a`, or the point a
/// fraction `f` of the way from `a` to `b` along a source chain (a spine of 3 driving
/// one of 4). A joint mapped one to one has `a == b` and `f == 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourcePoint {
    /// The source joint at or before the point.
    pub a: u32,
    /// The source joint after it (`a` for a joint mapped one to one).
    pub b: u32,
    /// How far from `a` to `b`, in `[0, 1)`.
    pub f: f32,
}

impl SourcePoint {
    /// Source joint `j` itself.
    pub fn joint(j: u32) -> Self {
        Self { a: j, b: j, f: 0.0 }
    }
}

/// How a target joint came by its source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MappedBy {
    /// An explicit map (a map file) named it.
    Explicit,
    /// Its name, read under the usual conventions, names the same joint.
    Name,
    /// It lies on a chain between two mapped joints (or at a chain's end): its point is
    /// at the same share of the chain's length.
    Chain,
}

/// For each target joint, where its motion comes from (`None`: unmapped; it keeps the
/// target's retarget pose).
#[derive(Debug, Clone, PartialEq)]
pub struct BoneMap {
    /// One per target joint.
    pub sources: Vec<Option<SourcePoint>>,
    /// How each mapped target joint was mapped (`None` for unmapped ones).
    pub how: Vec<Option<MappedBy>>,
}

/// A map file's entries: target joint name → source joint name, or `None` to leave the
/// target joint unmapped.
pub type ExplicitMap = [(String, Option<String>)];

impl BoneMap {
    /// The map of `target` onto `source`: `explicit` entries first, then names read
    /// under the usual conventions ([`JointName`]), then each chain's joints between
    /// mapped ones by their share of the chain's length. Errors name what is wrong: an
    /// explicit entry naming no joint, rigs with nothing in common, a map that turns the
    /// hierarchy upside down.
    pub fn new(
        source: &JointRig,
        target: &JointRig,
        explicit: &ExplicitMap,
    ) -> Result<Self, RetargetError> {
        let src = Reading::of(source);
        let tgt = Reading::of(target);
        let n = target.len();
        let mut sources: Vec<Option<SourcePoint>> = vec![None; n];
        let mut how: Vec<Option<MappedBy>> = vec![None; n];
        let mut decided = vec![false; n];
        let find = |rig: &JointRig, name: &str| rig.names.iter().position(|x| x == name);
        for (t, s) in explicit {
            let j = find(target, t).ok_or_else(|| RetargetError::UnknownJoint {
                side: "target",
                name: t.clone(),
            })?;
            decided[j] = true;
            if let Some(s) = s {
                let i = find(source, s).ok_or_else(|| RetargetError::UnknownJoint {
                    side: "source",
                    name: s.clone(),
                })?;
                sources[j] = Some(SourcePoint::joint(i as u32));
                how[j] = Some(MappedBy::Explicit);
            }
        }
        // By name: the same plain name, else the same side, part and (for spines and
        // fingers) number. Each source joint is taken once by name.
        let mut taken = vec![false; source.len()];
        for s in sources.iter().flatten() {
            taken[s.a as usize] = true;
        }
        let mut by_plain: HashMap<&str, Vec<usize>> = HashMap::new();
        let mut by_key: HashMap<Key, Vec<usize>> = HashMap::new();
        for i in 0..source.len() {
            by_plain.entry(&src.names[i].plain).or_default().push(i);
            if let Some(k) = src.key(i) {
                by_key.entry(k).or_default().push(i);
            }
        }
        for j in 0..n {
            if decided[j] {
                continue;
            }
            let free = |list: Option<&Vec<usize>>| {
                list.and_then(|l| l.iter().copied().find(|&i| !taken[i]))
            };
            let plain = &tgt.names[j].plain;
            let hit = (!plain.is_empty())
                .then(|| free(by_plain.get(plain.as_str())))
                .flatten()
                .or_else(|| tgt.key(j).and_then(|k| free(by_key.get(&k))));
            if let Some(i) = hit {
                taken[i] = true;
                sources[j] = Some(SourcePoint::joint(i as u32));
                how[j] = Some(MappedBy::Name);
            }
        }
        // The hips are the start of the spine chain whatever they are called (the
        // Scotty3D human's root bone is `spine`).
        if let (Some(&t), Some(&s)) = (
            tgt.chain(Region::Spine, Side::Center).first(),
            src.chain(Region::Spine, Side::Center).first(),
        ) && sources[t].is_none()
            && !decided[t]
            && !taken[s]
        {
            taken[s] = true;
            sources[t] = Some(SourcePoint::joint(s as u32));
            how[t] = Some(MappedBy::Chain);
        }
        // The top of the spine and the head are the ends of their chains whatever they
        // are called (`Spine2` against `chest`).
        for region in [Region::Spine, Region::Neck] {
            let (Some(t), Some(s)) = (
                tgt.chain(region, Side::Center).last().copied(),
                src.chain(region, Side::Center).last().copied(),
            ) else {
                continue;
            };
            if sources[t].is_none() && !decided[t] && !taken[s] {
                taken[s] = true;
                sources[t] = Some(SourcePoint::joint(s as u32));
                how[t] = Some(MappedBy::Chain);
            }
        }
        if sources.iter().all(Option::is_none) {
            return Err(RetargetError::NothingInCommon {
                source_names: sample_names(source),
                target: sample_names(target),
            });
        }
        check_order(source, target, &sources)?;
        // Joints of a chain between two mapped ones: at the same share of the length.
        let rest = (rest_positions(source), rest_positions(target));
        for j in 0..n {
            if sources[j].is_some() || decided[j] || tgt.parts[j].region() == Region::None {
                continue;
            }
            if let Some(p) = between((source, target), &rest, &tgt, &sources, j) {
                sources[j] = Some(p);
                how[j] = Some(MappedBy::Chain);
            }
        }
        Ok(Self { sources, how })
    }

    /// Target joints without a source.
    pub fn unmapped_target(&self) -> Vec<u32> {
        (0..self.sources.len() as u32)
            .filter(|&j| self.sources[j as usize].is_none())
            .collect()
    }

    /// Source joints no target joint takes its motion from (`source_len` joints).
    pub fn unmapped_source(&self, source_len: usize) -> Vec<u32> {
        let mut used = vec![false; source_len];
        for p in self.sources.iter().flatten() {
            for i in [p.a, p.b] {
                if let Some(u) = used.get_mut(i as usize) {
                    *u = true;
                }
            }
        }
        (0..source_len as u32)
            .filter(|&i| !used[i as usize])
            .collect()
    }
}

/// What a name says that two rigs can agree on.
type Key = (Side, Part, Option<u32>);

/// A rig's names read, with the parts of number-only chains worked out.
struct Reading {
    names: Vec<JointName>,
    parts: Vec<Part>,
    sides: Vec<Side>,
}

impl Reading {
    fn of(rig: &JointRig) -> Self {
        let names: Vec<JointName> = rig.names.iter().map(|n| JointName::parse(n)).collect();
        let mut parts: Vec<Part> = names.iter().map(|n| n.part.clone()).collect();
        let sides: Vec<Side> = names.iter().map(|n| n.side).collect();
        // Chains named by number (`leg_joint_R_1` ...): their parts from their length,
        // where the joints the names do say agree.
        let mut chains: HashMap<(Region, Side), Vec<usize>> = HashMap::new();
        for (j, p) in parts.iter().enumerate() {
            chains.entry((p.region(), sides[j])).or_default().push(j);
        }
        for ((region, _), chain) in &chains {
            if chain.iter().all(|&j| parts[j].is_specific()) {
                continue;
            }
            if let Some(template) = numbered_chain(*region, chain.len())
                && chain
                    .iter()
                    .zip(&template)
                    .all(|(&j, t)| !parts[j].is_specific() || &parts[j] == t)
            {
                for (&j, t) in chain.iter().zip(template) {
                    parts[j] = t;
                }
            }
        }
        // A neck chain without a head (`neck_joint_1`, `neck_joint_2`): its last is it.
        if let Some(chain) = chains.get(&(Region::Neck, Side::Center))
            && !chain.iter().any(|&j| parts[j] == Part::Head)
            && let Some(&last) = chain.last()
            && chain.len() > 1
        {
            parts[last] = Part::Head;
        }
        Self {
            names,
            parts,
            sides,
        }
    }

    /// The joint's key, where its part is specific.
    fn key(&self, j: usize) -> Option<Key> {
        let part = &self.parts[j];
        if !part.is_specific() {
            return None;
        }
        // Spines are numbered differently by each convention (`Spine`, `Spine1` against
        // `spine_01`, `spine_02`): their joints go by the chain, fingers by number.
        let numbered = matches!(part, Part::Finger(_));
        if *part == Part::Spine {
            return None;
        }
        Some((
            self.sides[j],
            part.clone(),
            self.names[j].index.filter(|_| numbered),
        ))
    }

    /// The joints of one chain, parents first.
    fn chain(&self, region: Region, side: Side) -> Vec<usize> {
        (0..self.parts.len())
            .filter(|&j| self.parts[j].region() == region && self.sides[j] == side)
            .collect()
    }
}

/// Each joint's part, number-only chains worked out.
pub(super) fn parts(rig: &JointRig) -> Vec<Part> {
    Reading::of(rig).parts
}

/// Each joint's side.
pub(super) fn sides(rig: &JointRig) -> Vec<Side> {
    Reading::of(rig).sides
}

/// A few of a rig's names, for an error.
fn sample_names(rig: &JointRig) -> String {
    let mut s: Vec<&str> = rig.names.iter().take(6).map(String::as_str).collect();
    if rig.len() > 6 {
        s.push("...");
    }
    s.join(", ")
}

/// Whether `j` is strictly below `above` in `rig`.
fn is_below(rig: &JointRig, j: usize, above: usize) -> bool {
    let mut k = j;
    for _ in 0..rig.len() {
        match rig.parents.get(k) {
            Some(&p) if p != NO_PARENT => {
                if p as usize == above {
                    return true;
                }
                k = p as usize;
            }
            _ => return false,
        }
    }
    false
}

/// The nearest mapped joint strictly above `j`.
fn mapped_above(rig: &JointRig, sources: &[Option<SourcePoint>], j: usize) -> Option<usize> {
    let mut k = j;
    for _ in 0..rig.len() {
        match rig.parents.get(k) {
            Some(&p) if p != NO_PARENT => {
                k = p as usize;
                if sources[k].is_some() {
                    return Some(k);
                }
            }
            _ => return None,
        }
    }
    None
}

/// A map must keep the hierarchy's order: a target joint below another may not take
/// its motion from a source joint above the other's.
fn check_order(
    source: &JointRig,
    target: &JointRig,
    sources: &[Option<SourcePoint>],
) -> Result<(), RetargetError> {
    for (j, s) in sources.iter().enumerate() {
        let (Some(s), Some(up)) = (s, mapped_above(target, sources, j)) else {
            continue;
        };
        let Some(u) = sources[up] else { continue };
        if is_below(source, u.a as usize, s.a as usize) {
            return Err(RetargetError::Inverted {
                below: target.names[j].clone(),
                above: target.names[up].clone(),
                below_source: source.names[s.a as usize].clone(),
                above_source: source.names[u.a as usize].clone(),
            });
        }
    }
    Ok(())
}

/// Rest positions of a rig's joints, model space.
pub(super) fn rest_positions(rig: &JointRig) -> Vec<Vec3> {
    let mut models = vec![glam::Affine3A::IDENTITY; rig.len()];
    let mut locals = vec![glam::Affine3A::IDENTITY; rig.len()];
    if rig
        .model_transforms_into(
            &rig.rest_pose(),
            glam::Affine3A::IDENTITY,
            &mut locals,
            &mut models,
        )
        .is_err()
    {
        return vec![Vec3::ZERO; rig.len()];
    }
    models.iter().map(|m| Vec3::from(m.translation)).collect()
}

/// The path from `top` down to `bottom` (both included), `bottom` below `top`.
fn path(rig: &JointRig, top: usize, bottom: usize) -> Vec<usize> {
    let mut p = vec![bottom];
    let mut k = bottom;
    while k != top {
        match rig.parents.get(k) {
            Some(&q) if q != NO_PARENT => {
                k = q as usize;
                p.push(k);
            }
            _ => return Vec::new(),
        }
    }
    p.reverse();
    p
}

/// Cumulative lengths along a path, as shares of its whole length (`None` for a path
/// of no length).
fn shares(points: &[Vec3]) -> Option<Vec<f32>> {
    let mut acc = vec![0.0f32];
    for w in points.windows(2) {
        let last = acc[acc.len() - 1];
        acc.push(last + w[0].distance(w[1]));
    }
    let total = acc[acc.len() - 1];
    (total > 0.0).then(|| acc.iter().map(|a| a / total).collect())
}

/// The source point of unmapped chain joint `j`: between its nearest mapped joint above
/// and the nearest mapped joint below it on its chain, at the same share of the length.
fn between(
    (source, target): (&JointRig, &JointRig),
    (sp, tp): &(Vec<Vec3>, Vec<Vec3>),
    tgt: &Reading,
    sources: &[Option<SourcePoint>],
    j: usize,
) -> Option<SourcePoint> {
    let up = mapped_above(target, sources, j)?;
    let region = tgt.parts[j].region();
    let down = (j + 1..target.len()).find(|&k| {
        sources[k].is_some_and(|s| s.f == 0.0)
            && tgt.parts[k].region() == region
            && is_below(target, k, j)
    })?;
    let (s_up, s_down) = (sources[up]?.a as usize, sources[down]?.a as usize);
    if !is_below(source, s_down, s_up) {
        return None;
    }
    let t_path = path(target, up, down);
    let s_path = path(source, s_up, s_down);
    let t_shares = shares(&t_path.iter().map(|&k| tp[k]).collect::<Vec<_>>())?;
    let s_shares = shares(&s_path.iter().map(|&k| sp[k]).collect::<Vec<_>>())?;
    let u = t_shares[t_path.iter().position(|&k| k == j)?];
    let seg = s_shares.windows(2).position(|w| u >= w[0] && u <= w[1])?;
    let (a, b) = (s_shares[seg], s_shares[seg + 1]);
    let f = if b > a { (u - a) / (b - a) } else { 0.0 };
    let (a_j, b_j) = (s_path[seg] as u32, s_path[seg + 1] as u32);
    Some(if f >= 1.0 {
        SourcePoint::joint(b_j)
    } else {
        SourcePoint { a: a_j, b: b_j, f }
    })
}
