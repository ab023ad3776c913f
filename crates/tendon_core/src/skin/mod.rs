//! Linear blend skinning (and dual-quaternion skinning) of positions and normals.
//!
//! The reference path ([`skin`]) follows Scotty3D: per vertex, blend the palette
//! matrices `P_j B_j⁻¹` by its sparse weights, transform the position, and transform
//! the normal by the inverse transpose of the blend, normalised. The fast path
//! ([`SkinningJob`]) does the same over packed, fixed-width influences
//! ([`PackedInfluences`]) in parallel chunks.
//!
//! ```
//! use tendon_core::glam::{Affine3A, Vec3};
//! use tendon_core::skin::{BoneWeights, PackedInfluences, Palette, SkinningJob};
//!
//! // Two vertices: one on joint 0, one half on each joint; joint 1 moves up 2 m.
//! let weights = BoneWeights::from_rows(&[vec![(0, 1.0)], vec![(0, 1.0), (1, 1.0)]]).unwrap();
//! let influences = PackedInfluences::from_sparse(&weights, 2).unwrap();
//! let palette = [Affine3A::IDENTITY, Affine3A::from_translation(Vec3::new(0.0, 2.0, 0.0))];
//! let (positions, normals) = ([Vec3::X, Vec3::Z], [Vec3::Y, Vec3::Y]);
//! let (mut out_p, mut out_n) = ([Vec3::ZERO; 2], [Vec3::ZERO; 2]);
//! SkinningJob {
//!     palette: Palette::Linear(&palette),
//!     influences: &influences,
//!     positions: &positions,
//!     normals: &normals,
//!     out_positions: &mut out_p,
//!     out_normals: &mut out_n,
//! }
//! .run()
//! .unwrap();
//! assert_eq!(out_p, [Vec3::X, Vec3::new(0.0, 1.0, 1.0)]);
//! assert_eq!(out_n, [Vec3::Y, Vec3::Y]);
//! ```

use crate::check_len;
use crate::skeleton::BoneRig;
use glam::{Affine3A, Mat3A, Quat, Vec3, Vec3A, Vec4};
use rayon::prelude::*;

/// Problems with skinning inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkinError {
    /// Slices that must match in length do not.
    #[error("{what}: expected {expected} entries, got {got}")]
    LengthMismatch {
        /// Which slice.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A vertex refers to a joint the palette does not have.
    #[error("vertex {vertex}: joint {joint} is out of range (palette has {palette} joints)")]
    JointOutOfRange {
        /// The vertex.
        vertex: usize,
        /// The joint index.
        joint: u32,
        /// Palette length.
        palette: usize,
    },
    /// A weight is negative, NaN or infinite.
    #[error("vertex {vertex}: weight {weight} is not a finite non-negative number")]
    BadWeight {
        /// The vertex.
        vertex: usize,
        /// The weight.
        weight: f32,
    },
    /// Influences per vertex must be 1 to 8.
    #[error("{0} influences per vertex is not supported (1 to 8)")]
    InfluenceCount(usize),
    /// A bind matrix cannot be inverted.
    #[error("joint {0}: bind transform is singular")]
    SingularBind(usize),
}

/// The closest point to `p` on the segment from `a` to `b` (ends included).
/// A zero-length segment gives `a`.
#[inline]
pub fn closest_point_on_line_segment(a: Vec3, b: Vec3, p: Vec3) -> Vec3 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if !(len2 > 0.0) {
        return a;
    }
    let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

/// The sum of vertex `vertex`'s weights, each checked finite and non-negative (what
/// renormalising divides by).
fn weight_sum(vertex: usize, weights: impl Iterator<Item = f32>) -> Result<f32, SkinError> {
    let mut sum = 0.0;
    for weight in weights {
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(SkinError::BadWeight { vertex, weight });
        }
        sum += weight;
    }
    Ok(sum)
}

/// Sparse per-vertex weights (compressed rows): only non-zero weights are stored.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoneWeights {
    offsets: Vec<u32>,
    joints: Vec<u32>,
    weights: Vec<f32>,
}

impl BoneWeights {
    /// Builds from one `(joint, weight)` list per vertex; zero weights are dropped and
    /// each vertex's weights are renormalised to sum to 1 (an all-zero vertex keeps none).
    pub fn from_rows<R: AsRef<[(u32, f32)]>>(rows: &[R]) -> Result<Self, SkinError> {
        let mut out = BoneWeights {
            offsets: Vec::with_capacity(rows.len() + 1),
            joints: Vec::new(),
            weights: Vec::new(),
        };
        out.offsets.push(0);
        for (v, row) in rows.iter().enumerate() {
            let row = row.as_ref();
            let sum = weight_sum(v, row.iter().map(|r| r.1))?;
            if sum > 0.0 {
                for &(j, w) in row.iter().filter(|(_, w)| *w > 0.0) {
                    out.joints.push(j);
                    out.weights.push(w / sum);
                }
            }
            out.offsets.push(out.joints.len() as u32);
        }
        Ok(out)
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The most influences any vertex has (the packing width that loses nothing).
    pub fn max_influences(&self) -> usize {
        self.offsets
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }

    /// Joints and weights of vertex `v` (empty when out of range).
    #[inline]
    pub fn of(&self, v: usize) -> (&[u32], &[f32]) {
        if v + 1 >= self.offsets.len() {
            return (&[], &[]);
        }
        let (a, b) = (self.offsets[v] as usize, self.offsets[v + 1] as usize);
        (&self.joints[a..b], &self.weights[a..b])
    }

    /// The largest joint index referenced, if any.
    pub fn max_joint(&self) -> Option<u32> {
        self.joints.iter().copied().max()
    }
}

/// Scotty3D's automatic weights, in the bind pose: `ŵ_ij = max(0, r_j - d_ij) / r_j`
/// with `d_ij` the distance from vertex i to bone j's segment, normalised per vertex.
/// Bones with zero radius give no weight. Runs in parallel over vertices.
pub fn assign_bone_weights(skeleton: &BoneRig, positions: &[Vec3]) -> BoneWeights {
    let mut bind = vec![Affine3A::IDENTITY; skeleton.bones.len()];
    skeleton.bind_pose_into(&mut bind);
    let segments: Vec<(Vec3, Vec3, f32)> = skeleton
        .bones
        .iter()
        .zip(&bind)
        .map(|(b, m)| {
            let a = Vec3::from(m.translation);
            (a, a + b.extent, b.radius)
        })
        .collect();
    let rows: Vec<Vec<(u32, f32)>> = positions
        .par_iter()
        .map(|&p| {
            segments
                .iter()
                .enumerate()
                .filter_map(|(j, &(a, b, r))| {
                    if !(r > 0.0) {
                        return None;
                    }
                    let d = p.distance(closest_point_on_line_segment(a, b, p));
                    let w = (r - d).max(0.0) / r;
                    (w > 0.0).then_some((j as u32, w))
                })
                .collect()
        })
        .collect();
    // Rows built from finite geometry are always valid; non-finite input yields no weight.
    BoneWeights::from_rows(&rows).unwrap_or_else(|_| BoneWeights {
        offsets: vec![0; positions.len() + 1],
        ..Default::default()
    })
}

/// Morph-target blending (glTF's rule): `values[v] += Σ_t weights[t] · targets[t][v]`,
/// target by target in order, so every caller (the ECS, tendon_io's reference evaluator,
/// the renderer's shader) sums in the same order. A weight that is zero or not finite
/// adds nothing (a NaN weight never poisons the mesh); a target with fewer deltas than
/// `values` moves only the vertices it has, and targets past `weights` are unused.
pub fn blend_morph_targets<'a>(
    values: &mut [Vec3],
    targets: impl IntoIterator<Item = &'a [Vec3]>,
    weights: &[f32],
) {
    for (deltas, &w) in targets.into_iter().zip(weights) {
        if w == 0.0 || !w.is_finite() {
            continue;
        }
        for (a, d) in values.iter_mut().zip(deltas) {
            *a += *d * w;
        }
    }
}

/// The skinning palette `P_j · B_j⁻¹` from bind and current joint transforms.
pub fn skinning_palette(
    bind: &[Affine3A],
    current: &[Affine3A],
    out: &mut [Affine3A],
) -> Result<(), SkinError> {
    check_len("current", bind.len(), current.len())?;
    check_len("palette", bind.len(), out.len())?;
    for (j, ((b, c), o)) in bind.iter().zip(current).zip(out.iter_mut()).enumerate() {
        let det = b.matrix3.determinant();
        if !(det.abs() > 1e-20) || !det.is_finite() {
            return Err(SkinError::SingularBind(j));
        }
        *o = *c * b.inverse();
    }
    Ok(())
}

impl From<crate::LengthMismatch> for SkinError {
    fn from(m: crate::LengthMismatch) -> Self {
        Self::LengthMismatch {
            what: m.what,
            expected: m.expected,
            got: m.got,
        }
    }
}

/// The normal `n` transformed by the cofactor matrix of the linear part `[x y z]`
/// (`det · M⁻ᵀ`, with the determinant's sign so mirrors keep their orientation), not yet
/// normalised. Cofactors are defined for singular blends where the inverse is not.
#[inline(always)]
fn cofactor_normal(x: Vec3A, y: Vec3A, z: Vec3A, n: Vec3A) -> Vec3A {
    let cx = y.cross(z);
    let cy = z.cross(x);
    let cz = x.cross(y);
    let sign = 1f32.copysign(x.dot(cx));
    (cx * n.x + cy * n.y + cz * n.z) * sign
}

/// `r / |r|` given `inv_len = 1 / sqrt(|r|²)`, or the bind normal `n` when `r` has no
/// usable length (zero, infinite or NaN).
#[inline(always)]
fn unit_or(r: Vec3A, inv_len: f32, n: Vec3) -> Vec3 {
    if inv_len.is_finite() && inv_len > 0.0 {
        (r * inv_len).into()
    } else {
        n
    }
}

/// Reference skinning (Scotty3D's rule) with sparse weights. A vertex without weights
/// is copied unchanged. All slices must have the vertex count of `weights`.
pub fn skin(
    positions: &[Vec3],
    normals: &[Vec3],
    weights: &BoneWeights,
    palette: &[Affine3A],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> Result<(), SkinError> {
    let n = weights.vertex_count();
    check_len("positions", n, positions.len())?;
    check_len("normals", n, normals.len())?;
    check_len("out_positions", n, out_positions.len())?;
    check_len("out_normals", n, out_normals.len())?;
    if let Some(j) = weights.max_joint()
        && j as usize >= palette.len()
    {
        let vertex = (0..n).find(|&v| weights.of(v).0.contains(&j)).unwrap_or(0);
        return Err(SkinError::JointOutOfRange {
            vertex,
            joint: j,
            palette: palette.len(),
        });
    }
    for v in 0..n {
        let (js, ws) = weights.of(v);
        if js.is_empty() {
            out_positions[v] = positions[v];
            out_normals[v] = normals[v];
            continue;
        }
        let (p, r) = lbs_vertex(palette, js, ws, positions[v], normals[v]);
        out_positions[v] = p;
        out_normals[v] = unit_or(r, r.length_squared().sqrt().recip(), normals[v]);
    }
    Ok(())
}

/// Fixed-width influences per vertex (`influences` joints and weights each), kept as
/// two flat arrays for streaming. Unused slots have weight 0.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PackedInfluences {
    influences: usize,
    joints: Vec<u16>,
    weights: Vec<f32>,
    max_joint: Option<u16>,
    /// Vertices whose weights are all zero, ascending: they keep their bind pose.
    unweighted: Vec<usize>,
}

impl PackedInfluences {
    /// Packs sparse weights, keeping the `influences` largest per vertex (1 to 8)
    /// and renormalising them.
    pub fn from_sparse(weights: &BoneWeights, influences: usize) -> Result<Self, SkinError> {
        if !(1..=8).contains(&influences) {
            return Err(SkinError::InfluenceCount(influences));
        }
        let n = weights.vertex_count();
        let mut joints = vec![0u16; n * influences];
        let mut ws = vec![0f32; n * influences];
        let mut row: Vec<(u32, f32)> = Vec::new();
        for v in 0..n {
            let (js, w) = weights.of(v);
            row.clear();
            row.extend(js.iter().copied().zip(w.iter().copied()));
            row.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            row.truncate(influences);
            let sum: f32 = row.iter().map(|r| r.1).sum();
            for (k, &(j, w)) in row.iter().enumerate() {
                if j > u16::MAX as u32 {
                    return Err(SkinError::JointOutOfRange {
                        vertex: v,
                        joint: j,
                        palette: u16::MAX as usize + 1,
                    });
                }
                joints[v * influences + k] = j as u16;
                ws[v * influences + k] = if sum > 0.0 { w / sum } else { 0.0 };
            }
        }
        Self::from_raw(influences, joints, ws)
    }

    /// Takes already-packed arrays (`influences` entries per vertex), as glTF stores
    /// them. Weights must be finite and non-negative; each vertex is renormalised.
    pub fn from_raw(
        influences: usize,
        joints: Vec<u16>,
        mut weights: Vec<f32>,
    ) -> Result<Self, SkinError> {
        if !(1..=8).contains(&influences) {
            return Err(SkinError::InfluenceCount(influences));
        }
        check_len("weights", joints.len(), weights.len())?;
        if !joints.len().is_multiple_of(influences) {
            return Err(SkinError::LengthMismatch {
                what: "joints (a multiple of the influence count)",
                expected: joints.len() / influences * influences,
                got: joints.len(),
            });
        }
        for (v, w) in weights.chunks_exact_mut(influences).enumerate() {
            let sum = weight_sum(v, w.iter().copied())?;
            if sum > 0.0 {
                w.iter_mut().for_each(|x| *x /= sum);
            }
        }
        let max_joint = joints
            .iter()
            .zip(&weights)
            .filter(|(_, w)| **w > 0.0)
            .map(|(j, _)| *j)
            .max();
        let unweighted = weights
            .chunks_exact(influences)
            .enumerate()
            .filter(|(_, w)| w.iter().all(|&x| x == 0.0))
            .map(|(v, _)| v)
            .collect();
        // Zero-weight slots may hold any index; point them at joint 0 so loads stay in range.
        let joints = joints
            .iter()
            .zip(&weights)
            .map(|(&j, &w)| if w > 0.0 { j } else { 0 })
            .collect();
        Ok(Self {
            influences,
            joints,
            weights,
            max_joint,
            unweighted,
        })
    }

    /// Influences per vertex.
    pub fn influences(&self) -> usize {
        self.influences
    }
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.joints.len().checked_div(self.influences).unwrap_or(0)
    }
    /// Joint indices, `influences` per vertex.
    pub fn joints(&self) -> &[u16] {
        &self.joints
    }
    /// Weights, `influences` per vertex.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }
    /// The largest joint index with a non-zero weight (`None` when nothing is weighted).
    pub fn max_joint(&self) -> Option<u16> {
        self.max_joint
    }

    /// Checks that a palette of `joints` entries has every weighted joint, naming the
    /// first vertex that names the largest one when it does not.
    pub fn check_palette(&self, joints: usize) -> Result<(), SkinError> {
        match self.max_joint {
            Some(j) if j as usize >= joints => {
                let at = self.joints.iter().position(|&x| x == j).unwrap_or(0);
                Err(SkinError::JointOutOfRange {
                    vertex: at / self.influences.max(1),
                    joint: j as u32,
                    palette: joints,
                })
            }
            _ => Ok(()),
        }
    }
}

/// A unit dual quaternion: rotation `real` and translation encoded in `dual`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualQuat {
    /// Rotation part.
    pub real: Quat,
    /// `½ · t · real`, with `t` the translation as a pure quaternion.
    pub dual: Quat,
}

impl DualQuat {
    /// From an affine transform's rotation and translation (scale and shear are dropped).
    pub fn from_affine(a: &Affine3A) -> Self {
        let (_, r, t) = a.to_scale_rotation_translation();
        let real = r.normalize();
        let dual = Quat::from_xyzw(t.x, t.y, t.z, 0.0) * real * 0.5;
        Self { real, dual }
    }
}

/// Dual-quaternion palette from a matrix palette.
pub fn dual_quat_palette(palette: &[Affine3A], out: &mut [DualQuat]) -> Result<(), SkinError> {
    check_len("dual quaternion palette", palette.len(), out.len())?;
    for (o, p) in out.iter_mut().zip(palette) {
        *o = DualQuat::from_affine(p);
    }
    Ok(())
}

/// The palette a [`SkinningJob`] blends.
#[derive(Debug, Clone, Copy)]
pub enum Palette<'a> {
    /// Linear blend of `P_j B_j⁻¹` matrices.
    Linear(&'a [Affine3A]),
    /// Dual-quaternion blend (keeps volume on twisting joints; rigid transforms only).
    DualQuaternion(&'a [DualQuat]),
}

impl Palette<'_> {
    fn len(&self) -> usize {
        match self {
            Palette::Linear(p) => p.len(),
            Palette::DualQuaternion(p) => p.len(),
        }
    }
}

/// Skins packed vertices: each step's inputs and outputs as slices, no hidden state.
pub struct SkinningJob<'a> {
    /// Joint palette.
    pub palette: Palette<'a>,
    /// Per-vertex influences.
    pub influences: &'a PackedInfluences,
    /// Bind-space positions.
    pub positions: &'a [Vec3],
    /// Bind-space normals.
    pub normals: &'a [Vec3],
    /// Output positions.
    pub out_positions: &'a mut [Vec3],
    /// Output normals (unit length).
    pub out_normals: &'a mut [Vec3],
}

/// Vertices per parallel task: large enough to amortise scheduling, small enough to
/// balance two to sixteen cores.
const SKIN_CHUNK: usize = 16 * 1024;

impl SkinningJob<'_> {
    /// Checks lengths and that every referenced joint is in the palette.
    pub fn validate(&self) -> Result<(), SkinError> {
        let n = self.influences.vertex_count();
        check_len("positions", n, self.positions.len())?;
        check_len("normals", n, self.normals.len())?;
        check_len("out_positions", n, self.out_positions.len())?;
        check_len("out_normals", n, self.out_normals.len())?;
        let pal = self.palette.len();
        self.influences.check_palette(pal)?;
        // The kernels read a joint for every influence, weighted or not.
        if self.influences.vertex_count() > 0 && pal == 0 {
            return Err(SkinError::JointOutOfRange {
                vertex: 0,
                joint: 0,
                palette: 0,
            });
        }
        Ok(())
    }

    /// Runs on the calling thread.
    pub fn run(self) -> Result<(), SkinError> {
        self.validate()?;
        let stream = VertexStream {
            joints: &self.influences.joints,
            weights: &self.influences.weights,
            positions: self.positions,
            normals: self.normals,
            out_positions: self.out_positions,
            out_normals: self.out_normals,
        };
        skin_chunk(self.palette, self.influences, 0, stream);
        Ok(())
    }

    /// Runs in parallel chunks on rayon's pool (results identical to [`run`](Self::run)).
    pub fn run_parallel(self) -> Result<(), SkinError> {
        self.validate()?;
        let k = self.influences.influences;
        let (palette, influences) = (self.palette, self.influences);
        self.out_positions
            .par_chunks_mut(SKIN_CHUNK)
            .zip(self.out_normals.par_chunks_mut(SKIN_CHUNK))
            .zip(self.positions.par_chunks(SKIN_CHUNK))
            .zip(self.normals.par_chunks(SKIN_CHUNK))
            .zip(self.influences.joints.par_chunks(SKIN_CHUNK * k))
            .zip(self.influences.weights.par_chunks(SKIN_CHUNK * k))
            .enumerate()
            .for_each(
                |(i, (((((out_positions, out_normals), positions), normals), joints), weights))| {
                    let stream = VertexStream {
                        joints,
                        weights,
                        positions,
                        normals,
                        out_positions,
                        out_normals,
                    };
                    skin_chunk(palette, influences, i * SKIN_CHUNK, stream);
                },
            );
        Ok(())
    }
}

/// A tangent carried by the linear map `m`: its direction by `m` itself (a tangent lies
/// along the surface, unlike a normal), normalised; its bitangent sign `w` flipped where
/// `m` mirrors. A tangent without a sign (`w = 0`, "none") or one `m` collapses stays
/// as it was.
pub fn carry_tangent(m: &Mat3A, tangent: Vec4) -> Vec4 {
    if tangent.w == 0.0 {
        return tangent;
    }
    let t = *m * Vec3A::from(tangent.truncate());
    let len2 = t.length_squared();
    if !(len2 > 0.0 && len2.is_finite()) {
        return tangent;
    }
    let mirrored = m.determinant() < 0.0;
    Vec3::from(t / len2.sqrt()).extend(if mirrored { -tangent.w } else { tangent.w })
}

/// Skins tangents (one per vertex, the bitangent's sign in `w`, as glTF stores them)
/// by linear blending: each vertex's blended matrix carries its tangent
/// ([`carry_tangent`]). Vertices without weights keep their bind tangent, as their
/// positions do. In parallel chunks; normal-mapped meshes only need it, so it sits
/// beside [`SkinningJob`] rather than in its kernels.
pub fn skin_tangents(
    palette: &[Affine3A],
    influences: &PackedInfluences,
    tangents: &[Vec4],
    out: &mut [Vec4],
) -> Result<(), SkinError> {
    let n = influences.vertex_count();
    check_len("tangents", n, tangents.len())?;
    check_len("out_tangents", n, out.len())?;
    influences.check_palette(palette.len())?;
    let k = influences.influences;
    out.par_chunks_mut(SKIN_CHUNK)
        .zip(tangents.par_chunks(SKIN_CHUNK))
        .zip(influences.joints.par_chunks(SKIN_CHUNK * k))
        .zip(influences.weights.par_chunks(SKIN_CHUNK * k))
        .for_each(|(((out, tangents), joints), weights)| {
            let per_vertex = joints.chunks_exact(k).zip(weights.chunks_exact(k));
            for ((o, &t), (js, ws)) in out.iter_mut().zip(tangents).zip(per_vertex) {
                let mut m = Mat3A::ZERO;
                let mut weighed = false;
                for (&j, &w) in js.iter().zip(ws) {
                    if w != 0.0 {
                        // Checked above: every weighted index is in the palette.
                        m += palette[j as usize].matrix3 * w;
                        weighed = true;
                    }
                }
                *o = if weighed { carry_tangent(&m, t) } else { t };
            }
        });
    Ok(())
}

#[cfg(target_arch = "x86_64")]
mod lbs_x86;

/// One chunk of a skinning job's slices.
struct VertexStream<'a> {
    joints: &'a [u16],
    weights: &'a [f32],
    positions: &'a [Vec3],
    normals: &'a [Vec3],
    out_positions: &'a mut [Vec3],
    out_normals: &'a mut [Vec3],
}

impl<'a> VertexStream<'a> {
    /// The same slices, borrowed again.
    fn reborrow(&mut self) -> VertexStream<'_> {
        VertexStream {
            joints: self.joints,
            weights: self.weights,
            positions: self.positions,
            normals: self.normals,
            out_positions: self.out_positions,
            out_normals: self.out_normals,
        }
    }

    /// The stream without its first `n` vertices (`k` influences each).
    fn skip(self, n: usize, k: usize) -> VertexStream<'a> {
        VertexStream {
            joints: &self.joints[n * k..],
            weights: &self.weights[n * k..],
            positions: &self.positions[n..],
            normals: &self.normals[n..],
            out_positions: &mut self.out_positions[n..],
            out_normals: &mut self.out_normals[n..],
        }
    }
}

/// Runs `f(joints, weights, position, normal)` for every vertex of the stream, `k`
/// influences each. Inlined so a constant `k` unrolls the influence loop.
#[inline(always)]
fn for_each_vertex(
    k: usize,
    s: VertexStream,
    f: impl Fn(&[u16], &[f32], Vec3, Vec3) -> (Vec3, Vec3),
) {
    let it = s
        .joints
        .chunks_exact(k)
        .zip(s.weights.chunks_exact(k))
        .zip(s.positions.iter().zip(s.normals))
        .zip(s.out_positions.iter_mut().zip(s.out_normals.iter_mut()));
    for (((j, w), (&p, &n)), (op, on)) in it {
        (*op, *on) = f(j, w, p, n);
    }
}

/// Skins one chunk whose first vertex is `first`. The kernels leave vertices without
/// weight unspecified; they are restored to their bind pose here.
fn skin_chunk(palette: Palette, influences: &PackedInfluences, first: usize, mut s: VertexStream) {
    skin_range(palette, influences.influences, s.reborrow());
    let list = &influences.unweighted;
    let lo = list.partition_point(|&v| v < first);
    let hi = list.partition_point(|&v| v < first + s.positions.len());
    for &v in &list[lo..hi] {
        let i = v - first;
        s.out_positions[i] = s.positions[i];
        s.out_normals[i] = s.normals[i];
    }
}

fn skin_range(palette: Palette, k: usize, s: VertexStream) {
    match palette {
        // One instance per influence count (`PackedInfluences` holds 1 to 8), so each
        // unrolls its influence loop.
        Palette::Linear(pal) => match k {
            1 => lbs_dispatch::<1>(pal, s),
            2 => lbs_dispatch::<2>(pal, s),
            3 => lbs_dispatch::<3>(pal, s),
            4 => lbs_dispatch::<4>(pal, s),
            5 => lbs_dispatch::<5>(pal, s),
            6 => lbs_dispatch::<6>(pal, s),
            7 => lbs_dispatch::<7>(pal, s),
            _ => lbs_dispatch::<8>(pal, s),
        },
        Palette::DualQuaternion(pal) => {
            for_each_vertex(k, s, |j, w, p, n| dqs_vertex(pal, j, w, p, n))
        }
    }
}

/// Linear blend skinning: four or eight vertices per step where SIMD is available, the
/// portable loop for the rest (bit-identical either way).
#[inline(always)]
#[allow(unused_mut)]
fn lbs_dispatch<const K: usize>(palette: &[Affine3A], mut s: VertexStream) {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `run`/`run_parallel` validated every joint index against the palette,
        // and the kernels check the CPU features they use.
        let done = unsafe { lbs_x86::lbs_prefix::<K>(palette, &mut s) };
        s = s.skip(done, K);
    }
    lbs_stream(palette, K, s);
}

/// Vertices whose normals are normalised together. One square root and division per
/// vertex, each waiting on its own blend, stalled the loop; a block of them runs as one
/// vector loop instead (same IEEE operations, so the same bits as the reference).
const NORMAL_BLOCK: usize = 64;

/// Linear blend skinning of a stream, `k` influences per vertex (inlined so a constant
/// `k` unrolls the influence loop).
#[inline(always)]
fn lbs_stream(palette: &[Affine3A], k: usize, s: VertexStream) {
    let mut raw = [Vec3A::ZERO; NORMAL_BLOCK];
    let mut inv_len = [0f32; NORMAL_BLOCK];
    let blocks = s
        .joints
        .chunks(k * NORMAL_BLOCK)
        .zip(s.weights.chunks(k * NORMAL_BLOCK))
        .zip(
            s.positions
                .chunks(NORMAL_BLOCK)
                .zip(s.normals.chunks(NORMAL_BLOCK)),
        )
        .zip(
            s.out_positions
                .chunks_mut(NORMAL_BLOCK)
                .zip(s.out_normals.chunks_mut(NORMAL_BLOCK)),
        );
    for (((js, ws), (ps, ns)), (ops, ons)) in blocks {
        let verts = js
            .chunks_exact(k)
            .zip(ws.chunks_exact(k))
            .zip(ps.iter().zip(ns))
            .zip(ops.iter_mut().zip(raw.iter_mut().zip(inv_len.iter_mut())));
        for (((j, w), (&p, &n)), (op, (r, len2))) in verts {
            (*op, *r) = lbs_vertex(palette, j, w, p, n);
            *len2 = r.length_squared();
        }
        // Vectorises: sqrt and division on whole registers.
        for l in inv_len.iter_mut() {
            *l = l.sqrt().recip();
        }
        for (((on, &r), &l), &n) in ons.iter_mut().zip(&raw).zip(&inv_len).zip(ns) {
            *on = unit_or(r, l, n);
        }
    }
}

/// One vertex's skinned position and unnormalised normal (`k ≥ 1` influences; a vertex
/// without weight gets a zero blend, which [`skin_chunk`] then restores).
#[inline(always)]
fn lbs_vertex<J: Copy + Into<u32>>(
    palette: &[Affine3A],
    joints: &[J],
    weights: &[f32],
    p: Vec3,
    n: Vec3,
) -> (Vec3, Vec3A) {
    let mut m = Affine3A::ZERO;
    for (i, (&j, &w)) in joints.iter().zip(weights).enumerate() {
        // Validated: every index is below the palette length.
        let b = &palette[j.into() as usize];
        if i == 0 {
            m.matrix3 = b.matrix3 * w;
            m.translation = b.translation * w;
        } else {
            m.matrix3 += b.matrix3 * w;
            m.translation += b.translation * w;
        }
    }
    let Mat3A {
        x_axis,
        y_axis,
        z_axis,
    } = m.matrix3;
    (
        m.transform_point3(p),
        cofactor_normal(x_axis, y_axis, z_axis, n.into()),
    )
}

/// Dual-quaternion blend of one vertex (a zero blend leaves it unchanged).
#[inline(always)]
fn dqs_vertex(
    palette: &[DualQuat],
    joints: &[u16],
    weights: &[f32],
    p: Vec3,
    n: Vec3,
) -> (Vec3, Vec3) {
    let Some(&first) = joints.first() else {
        return (p, n);
    };
    let pivot = palette[first as usize].real;
    let mut real = glam::Vec4::ZERO;
    let mut dual = glam::Vec4::ZERO;
    for (&j, &w) in joints.iter().zip(weights) {
        let dq = &palette[j as usize];
        // Blend on one hemisphere so opposite signs of the same rotation agree.
        let s = if dq.real.dot(pivot) < 0.0 { -w } else { w };
        real += glam::Vec4::from(dq.real) * s;
        dual += glam::Vec4::from(dq.dual) * s;
    }
    let len = real.length();
    if !(len > 0.0) {
        return (p, n);
    }
    let r = Quat::from_vec4(real / len);
    let d = Quat::from_vec4(dual / len);
    let t = d * r.conjugate() * 2.0;
    (r * p + Vec3::new(t.x, t.y, t.z), (r * n).normalize_or(n))
}
