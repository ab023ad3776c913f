//! Ray casts against triangle meshes through BVHs built with obvhs.
//!
//! [`StaticCollider`] holds a compressed wide BVH (CWBVH) for geometry that never
//! moves; [`DeformableCollider`] holds a binary BVH that is refitted when its vertices
//! move (a skinned character, a moving platform). [`CollisionWorld`] queries both.

use glam::{Vec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    aabb::Aabb,
    bvh2::{Bvh2, builder::build_bvh2, node::Bvh2Node},
    cwbvh::{CwBvh, builder::build_cwbvh, bvh2_to_cwbvh::bvh2_to_cwbvh},
    ray::{Ray, RayHit},
    triangle::Triangle,
};
use std::time::Duration;

/// Problems with collision geometry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CollideError {
    /// The index list is not a whole number of triangles.
    #[error("{0} indices is not a multiple of 3")]
    IndexCount(usize),
    /// An index points past the vertex list.
    #[error("index {position}: vertex {index} is out of range ({vertices} vertices)")]
    IndexOutOfRange {
        /// Position in the index list.
        position: usize,
        /// The index.
        index: u32,
        /// Vertex count.
        vertices: usize,
    },
    /// A vertex has a NaN or infinite coordinate.
    #[error("vertex {0} is not finite")]
    NonFiniteVertex(usize),
    /// A vertex lies farther out than colliders take ([`MAX_COORDINATE`]): box areas
    /// past it overflow and the BVH builder fails on them.
    #[error(
        "vertex {index} has a coordinate of {value:e} m, past the ±{MAX_COORDINATE:e} m colliders take"
    )]
    FarVertex {
        /// The vertex.
        index: usize,
        /// Its largest coordinate, in magnitude.
        value: f32,
    },
    /// A refit was given a different vertex count than the collider was built with.
    #[error("refit with {got} vertices, collider has {expected}")]
    VertexCount {
        /// Vertices at build time.
        expected: usize,
        /// Vertices given.
        got: usize,
    },
}

/// The closest surface a ray met.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray direction.
    pub distance: f32,
    /// Unit geometric normal of the triangle hit (either side).
    pub normal: Vec3A,
}

/// Anything particles can collide with.
pub trait RayCast: Sync {
    /// Closest hit of the ray `origin + t·dir` (dir unit length) for `0 < t < t_max`.
    fn closest_hit(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<Hit>;
}

/// An empty scene: nothing is ever hit.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoCollision;

impl RayCast for NoCollision {
    fn closest_hit(&self, _: Vec3A, _: Vec3A, _: f32) -> Option<Hit> {
        None
    }
}

/// A triangle laid out for ray tests: a corner, two edges and the unit normal.
#[derive(Debug, Clone, Copy)]
struct RtTri {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    normal: Vec3A,
}

/// Barycentric slack so rays through a shared edge hit one of its triangles.
const EDGE_SLACK: f32 = 1e-5;

impl RtTri {
    fn new(a: Vec3A, b: Vec3A, c: Vec3A) -> Option<Self> {
        let e1 = b - a;
        let e2 = c - a;
        let n = e1.cross(e2);
        let len = n.length();
        // Degenerate (zero-area) triangles have no normal to bounce from.
        if !(len > 1e-20) {
            return None;
        }
        Some(Self {
            v0: a,
            e1,
            e2,
            normal: n / len,
        })
    }

    /// Möller-Trumbore with a little edge slack: the hit `t` with `t_min < t < t_max`,
    /// `f32::INFINITY` for a miss.
    #[inline(always)]
    fn intersect(&self, origin: Vec3A, dir: Vec3A, t_min: f32, t_max: f32) -> f32 {
        let p = dir.cross(self.e2);
        let det = self.e1.dot(p);
        if det.abs() < 1e-20 {
            return f32::INFINITY;
        }
        let inv = 1.0 / det;
        let s = origin - self.v0;
        let u = s.dot(p) * inv;
        if !(-EDGE_SLACK..=1.0 + EDGE_SLACK).contains(&u) {
            return f32::INFINITY;
        }
        let q = s.cross(self.e1);
        let v = dir.dot(q) * inv;
        if v < -EDGE_SLACK || u + v > 1.0 + EDGE_SLACK {
            return f32::INFINITY;
        }
        let t = self.e2.dot(q) * inv;
        if t > t_min && t < t_max {
            t
        } else {
            f32::INFINITY
        }
    }

    fn to_obvhs(self) -> Triangle {
        Triangle {
            v0: self.v0,
            v1: self.v0 + self.e1,
            v2: self.v0 + self.e2,
        }
    }
}

/// The largest coordinate magnitude a collider's vertices may have, metres: areas of
/// boxes within it stay finite.
pub const MAX_COORDINATE: f32 = 1e15;

/// The first vertex that is not finite, or lies past [`MAX_COORDINATE`].
fn check_vertices(positions: &[Vec3]) -> Result<(), CollideError> {
    for (i, p) in positions.iter().enumerate() {
        if !p.is_finite() {
            return Err(CollideError::NonFiniteVertex(i));
        }
        let value = p.abs().max_element();
        if value > MAX_COORDINATE {
            return Err(CollideError::FarVertex { index: i, value });
        }
    }
    Ok(())
}

/// Validates a mesh and returns its non-degenerate triangles and their source indices.
fn triangles(positions: &[Vec3], indices: &[u32]) -> Result<(Vec<RtTri>, Vec<u32>), CollideError> {
    if !indices.len().is_multiple_of(3) {
        return Err(CollideError::IndexCount(indices.len()));
    }
    check_vertices(positions)?;
    let mut tris = Vec::with_capacity(indices.len() / 3);
    let mut source = Vec::with_capacity(indices.len() / 3);
    for (t, c) in indices.chunks_exact(3).enumerate() {
        for (k, &i) in c.iter().enumerate() {
            if i as usize >= positions.len() {
                return Err(CollideError::IndexOutOfRange {
                    position: 3 * t + k,
                    index: i,
                    vertices: positions.len(),
                });
            }
        }
        let v = |i: u32| Vec3A::from(positions[i as usize]);
        if let Some(tri) = RtTri::new(v(c[0]), v(c[1]), v(c[2])) {
            tris.push(tri);
            source.push(t as u32);
        }
    }
    Ok((tris, source))
}

/// Triangles grouped by bit-identical bounds, each group's members contiguous: the
/// BVHs are built over one box per group. obvhs's PLOC builder takes time quadratic in
/// the number of equal boxes (coincident triangles: 20,000 took 13 s, and 100,000
/// overflowed the stack), which a small hostile file can ask for; a group is one box
/// whatever its size, and a ray that reaches it tests its members one by one.
struct Groups {
    tris: Vec<RtTri>,
    /// The mesh triangle of each entry of `tris`.
    source: Vec<u32>,
    /// Group `g` is `tris[starts[g]..starts[g + 1]]`.
    starts: Vec<u32>,
    /// Each group's box.
    boxes: Vec<Aabb>,
}

impl Groups {
    /// `tris` (with their mesh triangles `source`) grouped, groups in order of first
    /// appearance, members in mesh order: a mesh without equal boxes keeps its order.
    fn new(tris: Vec<RtTri>, source: Vec<u32>) -> Self {
        let (group_of, boxes) = Self::boxes_of(&tris);
        Self::ordered(&tris, &source, &group_of, boxes, None)
    }

    /// Each triangle's group and each group's box, groups in order of first appearance.
    fn boxes_of(tris: &[RtTri]) -> (Vec<u32>, Vec<Aabb>) {
        let key = |b: &Aabb| {
            let (lo, hi) = (b.min.to_array(), b.max.to_array());
            [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]].map(f32::to_bits)
        };
        let mut index: std::collections::HashMap<[u32; 6], u32> =
            std::collections::HashMap::with_capacity(tris.len());
        let mut boxes = Vec::new();
        let group_of: Vec<u32> = tris
            .iter()
            .map(|t| {
                let b = t.to_obvhs().aabb();
                *index.entry(key(&b)).or_insert_with(|| {
                    boxes.push(b);
                    boxes.len() as u32 - 1
                })
            })
            .collect();
        (group_of, boxes)
    }

    /// The triangles laid out group by group, groups in `order` (all, each once) or
    /// their own order.
    fn ordered(
        tris: &[RtTri],
        source: &[u32],
        group_of: &[u32],
        boxes: Vec<Aabb>,
        order: Option<&[u32]>,
    ) -> Self {
        let groups = boxes.len();
        let mut counts = vec![0u32; groups + 1];
        for &g in group_of {
            counts[g as usize + 1] += 1;
        }
        let own: Vec<u32> = (0..groups as u32).collect();
        let order = order.unwrap_or(&own);
        // Where each group starts in the new layout.
        let mut at = vec![0u32; groups];
        let mut starts = Vec::with_capacity(groups + 1);
        let mut next = 0u32;
        for &g in order {
            at[g as usize] = next;
            starts.push(next);
            next += counts[g as usize + 1];
        }
        starts.push(next);
        let mut slots: Vec<Option<(RtTri, u32)>> = vec![None; tris.len()];
        for ((t, &s), &g) in tris.iter().zip(source).zip(group_of) {
            slots[at[g as usize] as usize] = Some((*t, s));
            at[g as usize] += 1;
        }
        let (tris, source) = slots.into_iter().flatten().unzip();
        let boxes = order.iter().map(|&g| boxes[g as usize]).collect();
        Self {
            tris,
            source,
            starts,
            boxes,
        }
    }

    /// Group `g`'s triangles.
    #[inline(always)]
    fn members(starts: &[u32], g: usize) -> std::ops::Range<usize> {
        starts[g] as usize..starts[g + 1] as usize
    }
}

/// Boxes below this many always go to obvhs's PLOC builder (fast whatever they are).
const CROWDED_MIN_BOXES: usize = 4096;

/// True when `boxes` overlap so much that PLOC would take time quadratic in their
/// number: their mean half-area is over 1% of their union's (a mesh's triangles cover a
/// small share of its bounds each; a fan of 20,000 nested slivers took PLOC 10 s and
/// 100,000 overflowed the stack), or their union's area is not finite.
fn crowded(boxes: &[Aabb]) -> bool {
    if boxes.len() < CROWDED_MIN_BOXES {
        return false;
    }
    let all = boxes.iter().fold(Aabb::empty(), |a, b| a.union(b));
    let total = f64::from(all.half_area());
    if !total.is_finite() || total <= 0.0 {
        return true;
    }
    let mean = boxes.iter().map(|b| f64::from(b.half_area())).sum::<f64>() / boxes.len() as f64;
    !mean.is_finite() || mean > 0.01 * total
}

/// Boxes per leaf of [`median_split`] (obvhs's conversion to a wide BVH takes one).
const MEDIAN_SPLIT_LEAF: usize = 1;

/// A binary BVH over `boxes` by median splits of their centres along the widest axis
/// (at the middle index where the centres coincide): depth about log₂(n), time
/// O(n log n) whatever the boxes, built with a stack of ranges (no recursion). The
/// fallback for [`crowded`] boxes; PLOC's trees are better for ordinary meshes.
fn median_split(boxes: &[Aabb]) -> Bvh2 {
    let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
    let centre = |i: u32| boxes[i as usize].center();
    let mut nodes = vec![Bvh2Node::default()];
    let mut pending = vec![(0usize, 0usize, boxes.len(), 1usize)];
    let mut depth = 1;
    while let Some((node, lo, hi, d)) = pending.pop() {
        depth = depth.max(d);
        let range = &mut order[lo..hi];
        let aabb = range
            .iter()
            .fold(Aabb::empty(), |a, &i| a.union(&boxes[i as usize]));
        if range.len() <= MEDIAN_SPLIT_LEAF {
            nodes[node] = Bvh2Node::new(aabb, range.len() as u32, lo as u32);
            continue;
        }
        let mut centres = Aabb::empty();
        for &i in range.iter() {
            centres.extend(centre(i));
        }
        let axis = (centres.max - centres.min).max_position();
        let mid = range.len() / 2;
        range.select_nth_unstable_by(mid, |&a, &b| {
            centre(a)[axis].total_cmp(&centre(b)[axis]).then(a.cmp(&b))
        });
        let left = nodes.len();
        nodes.extend([Bvh2Node::default(); 2]);
        nodes[node] = Bvh2Node::new(aabb, 0, left as u32);
        pending.push((left, lo, lo + mid, d + 1));
        pending.push((left + 1, lo + mid, hi, d + 1));
    }
    Bvh2 {
        nodes,
        primitive_indices: order,
        children_are_ordered_after_parents: true,
        max_depth: depth + 1,
        ..Default::default()
    }
}

/// A mesh that never moves, in a compressed wide BVH. Triangles are stored in BVH
/// order, triangles with bit-identical bounds together behind one box (the builder is
/// quadratic in equal boxes), so a leaf's primitive index is a run of consecutive
/// triangles. Boxes that overlap heavily (a fan of nested slivers) are split at the
/// median instead of by obvhs's PLOC, for the same reason.
pub struct StaticCollider {
    bvh: CwBvh,
    tris: Vec<RtTri>,
    starts: Vec<u32>,
}

impl StaticCollider {
    /// Builds from world-space positions and a triangle index list. Degenerate
    /// triangles are dropped; an empty mesh gives a collider nothing hits.
    pub fn new(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        let (tris, source) = triangles(positions, indices)?;
        if tris.is_empty() {
            return Ok(Self {
                bvh: CwBvh::default(),
                tris,
                starts: vec![0],
            });
        }
        let (group_of, boxes) = Groups::boxes_of(&tris);
        let params = BvhBuildParams::medium_build();
        let bvh = if crowded(&boxes) {
            let leaf = params.max_prims_per_leaf.clamp(1, 3);
            bvh2_to_cwbvh(&median_split(&boxes), leaf, true, false)
        } else {
            build_cwbvh(&boxes, params, &mut Duration::default())
        };
        // Laid out once, in the BVH's order: primitive `i` is group `i`.
        let laid = Groups::ordered(
            &tris,
            &source,
            &group_of,
            boxes,
            Some(&bvh.primitive_indices),
        );
        Ok(Self {
            bvh,
            tris: laid.tris,
            starts: laid.starts,
        })
    }

    /// Number of triangles kept (after dropping degenerate ones and any BVH splits).
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// The underlying obvhs BVH (for benchmarks against bare traversal).
    pub fn bvh(&self) -> &CwBvh {
        &self.bvh
    }
}

/// How far behind its origin a ray through the wide BVH starts (metres, plus rounding
/// at the origin's magnitude): obvhs's wide traversal skips every box the ray leaves
/// within 10⁻⁴ of its start, so a wall nearer than that was missed (7 of 20,000 rays
/// cast outward from 5·10⁻⁵ inside a sphere met nothing at all). Started this far back,
/// every wall ahead of the true origin is beyond that reach.
const WIDE_BVH_BACKOFF: f32 = 2e-4;

impl RayCast for StaticCollider {
    #[inline]
    fn closest_hit(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<Hit> {
        let back = WIDE_BVH_BACKOFF + origin.abs().max_element() * (8.0 * f32::EPSILON);
        // -0.0 becomes +0.0: obvhs's wide traversal takes a component's octant from its
        // sign bit and its inverse from `signum`, which disagree on -0.0, so a ray
        // straight down as `-Vec3::Y` (-0, -1, -0) missed a floor under it.
        let dir = dir + Vec3A::ZERO;
        let start = origin - dir * back;
        // Walls between the backed-off start and the true origin are behind the ray.
        nearest_hit(
            &self.bvh,
            &self.tris,
            &self.starts,
            |id| id,
            (Ray::new(start, dir, 0.0, t_max + back), back),
        )
        .map(|h| Hit {
            distance: h.distance - back,
            ..h
        })
    }
}

/// The two obvhs trees the colliders use, traversed alike.
trait Traverse {
    fn traverse<F: FnMut(&Ray, usize) -> f32>(&self, ray: Ray, hit: &mut RayHit, f: F) -> bool;
}

impl Traverse for CwBvh {
    #[inline]
    fn traverse<F: FnMut(&Ray, usize) -> f32>(&self, ray: Ray, hit: &mut RayHit, f: F) -> bool {
        self.ray_traverse(ray, hit, f)
    }
}

impl Traverse for Bvh2 {
    #[inline]
    fn traverse<F: FnMut(&Ray, usize) -> f32>(&self, ray: Ray, hit: &mut RayHit, f: F) -> bool {
        self.ray_traverse(ray, hit, f)
    }
}

/// The nearest of `tris` along `ray` beyond `t_min`, through `bvh` whose primitive `id`
/// is group `slot(id)` of `starts` (see [`Groups`]).
#[inline]
fn nearest_hit(
    bvh: &impl Traverse,
    tris: &[RtTri],
    starts: &[u32],
    slot: impl Fn(usize) -> usize,
    (ray, t_min): (Ray, f32),
) -> Option<Hit> {
    if tris.is_empty() {
        return None;
    }
    let mut hit = RayHit::none();
    let mut nearest = 0;
    bvh.traverse(ray, &mut hit, |r, id| {
        let members = Groups::members(starts, slot(id));
        let (mut t, mut at) = (f32::INFINITY, members.start);
        if members.len() == 1 {
            t = tris[at].intersect(r.origin, r.direction, t_min, r.tmax);
        } else {
            for i in members {
                let ti = tris[i].intersect(r.origin, r.direction, t_min, r.tmax.min(t));
                if ti < t {
                    (t, at) = (ti, i);
                }
            }
        }
        // Both obvhs traversals keep a hit, and shorten the ray to it, exactly when it
        // is nearer than the ray's end: the last one kept is the nearest.
        if t < r.tmax {
            nearest = at;
        }
        t
    })
    .then(|| Hit {
        distance: hit.t,
        normal: tris[nearest].normal,
    })
}

/// A mesh whose vertices move: a binary BVH refitted by [`DeformableCollider::refit`].
pub struct DeformableCollider {
    bvh: Bvh2,
    indices: Vec<u32>,
    /// Triangle number in `indices` for each entry of `tris`.
    source: Vec<u32>,
    /// Grouped by equal bounds at build; a group's box is refitted to the union of its
    /// members, as they were at the previous refit and as they are now.
    tris: Vec<RtTri>,
    /// `tris` as they were before the last refit (the start of their motion).
    before: Vec<RtTri>,
    /// Whether the last refit moved any triangle.
    moved: bool,
    starts: Vec<u32>,
    vertex_count: usize,
}

impl DeformableCollider {
    /// Builds from positions and triangle indices (topology is fixed from now on).
    pub fn new(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        let (tris, source) = triangles(positions, indices)?;
        let groups = Groups::new(tris, source);
        let bvh = if groups.boxes.is_empty() {
            Bvh2::default()
        } else if crowded(&groups.boxes) {
            median_split(&groups.boxes)
        } else {
            // No spatial splits: refitting needs each group in one leaf.
            build_bvh2(
                &groups.boxes,
                BvhBuildParams::fast_build(),
                &mut Duration::default(),
            )
        };
        Ok(Self {
            bvh,
            indices: indices.to_vec(),
            source: groups.source,
            before: groups.tris.clone(),
            moved: false,
            tris: groups.tris,
            starts: groups.starts,
            vertex_count: positions.len(),
        })
    }

    /// Moves the vertices (same count as at build) and refits the BVH's boxes to where
    /// the triangles were and are (so [`swept_contacts`](Self::swept_contacts) finds what
    /// swept past a point). A triangle that collapses to zero area keeps its last
    /// normal.
    pub fn refit(&mut self, positions: &[Vec3]) -> Result<(), CollideError> {
        if positions.len() != self.vertex_count {
            return Err(CollideError::VertexCount {
                expected: self.vertex_count,
                got: positions.len(),
            });
        }
        check_vertices(positions)?;
        self.before.clone_from(&self.tris);
        for (tri, &t) in self.tris.iter_mut().zip(&self.source) {
            let c = &self.indices[3 * t as usize..3 * t as usize + 3];
            let v = |i: u32| Vec3A::from(positions[i as usize]);
            let (a, b, cc) = (v(c[0]), v(c[1]), v(c[2]));
            match RtTri::new(a, b, cc) {
                Some(new) => *tri = new,
                None => {
                    tri.v0 = a;
                    tri.e1 = b - a;
                    tri.e2 = cc - a;
                }
            }
        }
        self.moved = self
            .tris
            .iter()
            .zip(&self.before)
            .any(|(a, b)| (a.v0, a.e1, a.e2) != (b.v0, b.e1, b.e2));
        let (tris, before) = (&self.tris, &self.before);
        let (prim, starts) = (&self.bvh.primitive_indices, &self.starts);
        for node in self.bvh.nodes.iter_mut().filter(|n| n.is_leaf()) {
            let mut aabb = Aabb::empty();
            for k in node.first_index..node.first_index + node.prim_count {
                for i in Groups::members(starts, prim[k as usize] as usize) {
                    aabb = aabb.union(&tris[i].to_obvhs().aabb());
                    aabb = aabb.union(&before[i].to_obvhs().aabb());
                }
            }
            node.set_aabb(aabb);
        }
        self.bvh.refit_all();
        Ok(())
    }

    /// Every triangle that reached a still sphere (centre `centre`, radius `radius`) as
    /// the triangles moved, each vertex in a straight line, from the previous refit to
    /// the last one, handed to `each` (in no set order; nothing when nothing moved). A
    /// triangle reaches the sphere where its plane comes within `radius` of the centre
    /// (the plane's distance is a cubic in the motion's time, solved exactly up to
    /// bisection) with the centre over the triangle then; one already that near counts
    /// when it is closing in. What a particle system needs to be carried by a deforming
    /// wall instead of left behind it.
    pub fn swept_contacts(&self, centre: Vec3A, radius: f32, mut each: impl FnMut(SweptContact)) {
        if !self.moved || !centre.is_finite() {
            return;
        }
        let r = if radius.is_finite() {
            radius.max(0.0)
        } else {
            0.0
        };
        let query = Aabb::new(centre - Vec3A::splat(r), centre + Vec3A::splat(r));
        let (prim, starts) = (&self.bvh.primitive_indices, &self.starts);
        self.bvh.aabb_traverse(query, |bvh, node| {
            let node = &bvh.nodes[node as usize];
            for k in node.first_index..node.first_index + node.prim_count {
                for i in Groups::members(starts, prim[k as usize] as usize) {
                    if let Some(c) = swept_triangle(centre, r, &self.before[i], &self.tris[i]) {
                        each(c);
                    }
                }
            }
            true
        });
    }
}

/// Where a still sphere met one of a [`DeformableCollider`]'s moving triangles
/// ([`DeformableCollider::swept_contacts`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweptContact {
    /// The fraction of the motion at contact (0: already touching and closing in).
    pub time: f32,
    /// The contact point: the point of the triangle under the centre at contact, where
    /// that point of the triangle was at the previous refit.
    pub then: Vec3A,
    /// The same point of the triangle (same barycentric coordinates) now.
    pub now: Vec3A,
    /// The triangle's unit normal now, on the side the centre was just before contact.
    pub normal: Vec3A,
    /// Whether that side is not the one the centre started on: a turning face swung past
    /// the centre beyond its edge, then came back over it. Such a contact is where the
    /// particle is first met only if nothing met it before; after an earlier contact it
    /// is the particle passing back (see [`crate::particles::ParticleSystem::carry_deforming`]).
    pub turned: bool,
}

/// Roots of `c0 + c1·t + c2·t² + c3·t³` are found by bisection to this width of `t`.
const SWEEP_TOLERANCE: f32 = 1e-7;

/// [`SweptContact`] of a sphere with one triangle moving from `a` to `b`: the first time
/// its plane comes within `r` of the centre, on either side, with the centre over the
/// triangle, or, where no such time is found (near a crease, the planes of two
/// triangles come within `r` just past each one's edge), the first time the centre
/// itself crosses the triangle. The normal is on the side the centre was just before.
fn swept_triangle(p: Vec3A, r: f32, a: &RtTri, b: &RtTri) -> Option<SweptContact> {
    let (d0, d1, d2) = (b.v0 - a.v0, b.e1 - a.e1, b.e2 - a.e2);
    // The plane's normal n(t) = e1(t) × e2(t) and the centre's offset w(t) = p - v0(t):
    // N(t) = n(t)·w(t), |n(t)| times the signed distance, is a cubic.
    let n0 = a.e1.cross(a.e2);
    let n1 = a.e1.cross(d2) + d1.cross(a.e2);
    let n2 = d1.cross(d2);
    let w0 = p - a.v0;
    let c = [
        n0.dot(w0),
        n1.dot(w0) - n0.dot(d0),
        n2.dot(w0) - n1.dot(d0),
        -n2.dot(d0),
    ];
    let side = if c[0] != 0.0 {
        c[0].signum()
    } else {
        -c[1].signum()
    };
    if side == 0.0 || !c.iter().all(|x| x.is_finite()) {
        return None;
    }
    // The centre over the triangle at time `t`: its barycentric coordinates there.
    let over = |t: f32| {
        let (v0, e1, e2) = (a.v0 + d0 * t, a.e1 + d1 * t, a.e2 + d2 * t);
        let w = p - v0;
        let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d20, d21) = (w.dot(e1), w.dot(e2));
        let denom = d00 * d11 - d01 * d01;
        if !(denom > 0.0) {
            return None;
        }
        let u = (d11 * d20 - d01 * d21) / denom;
        let v = (d00 * d21 - d01 * d20) / denom;
        (u >= -EDGE_SLACK && v >= -EDGE_SLACK && u + v <= 1.0 + EDGE_SLACK).then_some((u, v))
    };
    let contact = |time: f32, s: f32, (u, v): (f32, f32)| SweptContact {
        time,
        then: a.v0 + a.e1 * u + a.e2 * v,
        now: b.v0 + b.e1 * u + b.e2 * v,
        normal: b.normal * s,
        turned: s != side,
    };
    // Within reach: the signed distance on side `s` less `r`, times |n(t)| (taken linear
    // between its ends, exact at both).
    let (l0, l1) = (n0.length(), (n0 + n1 + n2).length());
    let cubic = |t: f32| c[0] + t * (c[1] + t * (c[2] + t * c[3]));
    let mut first: Option<SweptContact> = None;
    // The side it started on, then the other: a bent face's plane turns, so it can swing
    // past the centre beyond the triangle's edge and then sweep over it from there.
    for s in [side, -side] {
        let reach = |t: f32| s * cubic(t) - r * (l0 + t * (l1 - l0));
        let reach_slope = [s * c[1] - r * (l1 - l0), s * c[2], s * c[3]];
        let start = reach(0.0);
        if s == side && start <= 0.0 {
            // Already within reach: a wall that comes any nearer during the motion (its
            // distance need not shrink steadily: a turning wall can pass and come back)
            // carries it; one that only moves away does not.
            let nearer = critical_points(reach_slope)
                .into_iter()
                .filter(|&t| t > 0.0 && t <= 1.0)
                .any(|t| reach(t) < start);
            if nearer && let Some(uv) = over(0.0) {
                return Some(contact(0.0, side, uv));
            }
        } else if let Some(found) = crossings(&reach, reach_slope)
            .filter(|&(_, before)| before > 0.0)
            .find_map(|(t, _)| Some(contact(t, s, over(t)?)))
            && first.is_none_or(|f| found.time < f.time)
        {
            first = Some(found);
        }
    }
    if first.is_some() {
        return first;
    }
    // The centre through the triangle, from the side it was on just before.
    crossings(&cubic, [c[1], c[2], c[3]]).find_map(|(t, before)| Some(contact(t, before, over(t)?)))
}

/// Where a cubic whose derivative has the coefficients `b` (`f'(t) = b[0] + 2·b[1]·t +
/// 3·b[2]·t²`) may turn (the roots of that derivative), then 1, ascending: between them
/// the cubic is monotonic. Missing roots are 1 too.
fn critical_points([b1, b2, b3]: [f32; 3]) -> [f32; 3] {
    let (qa, qb, qc) = (3.0 * b3, 2.0 * b2, b1);
    let mut cuts = [1.0f32; 3];
    if qa != 0.0 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let s = disc.sqrt();
            cuts[0] = (-qb - s) / (2.0 * qa);
            cuts[1] = (-qb + s) / (2.0 * qa);
        }
    } else if qb != 0.0 {
        cuts[0] = -qc / qb;
    }
    cuts.sort_by(f32::total_cmp);
    cuts
}

/// The times in `(0, 1]`, in order, where the cubic `f` (with the derivative `slope` as
/// for [`critical_points`]) changes sign, each with the sign before it: on each
/// monotonic piece that changes sign, its root, found by bisection.
fn crossings<'f>(
    f: &'f impl Fn(f32) -> f32,
    slope: [f32; 3],
) -> impl Iterator<Item = (f32, f32)> + 'f {
    let mut lo = 0.0f32;
    critical_points(slope)
        .into_iter()
        .chain([1.0])
        .filter_map(move |cut| {
            if !(cut > lo && cut <= 1.0) {
                return None;
            }
            let (from, to) = (lo, cut);
            lo = cut;
            let (a, b) = (f(from), f(to));
            if a > 0.0 && b <= 0.0 {
                Some((bisect(f, from, to), 1.0))
            } else if a < 0.0 && b >= 0.0 {
                Some((bisect(&|t| -f(t), from, to), -1.0))
            } else {
                None
            }
        })
}

/// The root of `f` in `[lo, hi]` with `f(lo) > 0 >= f(hi)`, to [`SWEEP_TOLERANCE`]:
/// the end at or past it.
fn bisect(f: &impl Fn(f32) -> f32, mut lo: f32, mut hi: f32) -> f32 {
    while hi - lo > SWEEP_TOLERANCE {
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            break;
        }
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

impl RayCast for DeformableCollider {
    #[inline]
    fn closest_hit(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<Hit> {
        let prim = &self.bvh.primitive_indices;
        // No -0.0 components (see StaticCollider's): the binary traversal takes them
        // well today, but one rule for both trees.
        let dir = dir + Vec3A::ZERO;
        nearest_hit(
            &self.bvh,
            &self.tris,
            &self.starts,
            |id| prim[id] as usize,
            (Ray::new(origin, dir, 0.0, t_max), 0.0),
        )
    }
}

/// Every collider of a scene.
#[derive(Default)]
pub struct CollisionWorld {
    /// Geometry that never moves.
    pub statics: Vec<StaticCollider>,
    /// Geometry refitted each tick.
    pub deformables: Vec<DeformableCollider>,
}

impl RayCast for CollisionWorld {
    fn closest_hit(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<Hit> {
        let all = self
            .statics
            .iter()
            .map(|c| c as &dyn RayCast)
            .chain(self.deformables.iter().map(|c| c as &dyn RayCast));
        closest_of(all, origin, dir, t_max)
    }
}

/// Colliders owned elsewhere (an ECS world's components), borrowed for one step.
#[derive(Clone, Copy)]
pub struct Colliders<'a>(pub &'a [&'a dyn RayCast]);

impl RayCast for Colliders<'_> {
    fn closest_hit(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<Hit> {
        closest_of(self.0.iter().copied(), origin, dir, t_max)
    }
}

/// The nearest hit among several colliders: each is asked only for hits nearer than
/// the best so far.
fn closest_of<'a>(
    colliders: impl Iterator<Item = &'a dyn RayCast>,
    origin: Vec3A,
    dir: Vec3A,
    t_max: f32,
) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut limit = t_max;
    for c in colliders {
        if let Some(h) = c.closest_hit(origin, dir, limit) {
            limit = h.distance;
            best = Some(h);
        }
    }
    best
}
