//! Ray casts against triangle meshes through BVHs built with obvhs.
//!
//! [`StaticCollider`] holds a compressed wide BVH (CWBVH) for geometry that never
//! moves; [`DeformableCollider`] holds a binary BVH that is refitted when its vertices
//! move (a skinned character, a moving platform). [`CollisionWorld`] queries both.

use glam::{Vec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    bvh2::{Bvh2, builder::build_bvh2_from_tris},
    cwbvh::{CwBvh, builder::build_cwbvh_from_tris},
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

    /// Möller-Trumbore with a little edge slack; `f32::INFINITY` for a miss.
    #[inline(always)]
    fn intersect(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> f32 {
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
        if t > 0.0 && t < t_max {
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

/// Validates a mesh and returns its non-degenerate triangles and their source indices.
fn triangles(positions: &[Vec3], indices: &[u32]) -> Result<(Vec<RtTri>, Vec<u32>), CollideError> {
    if !indices.len().is_multiple_of(3) {
        return Err(CollideError::IndexCount(indices.len()));
    }
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(CollideError::NonFiniteVertex(i));
    }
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

/// A mesh that never moves, in a compressed wide BVH. Triangles are stored in BVH
/// order so a leaf's primitive index is the triangle itself.
pub struct StaticCollider {
    bvh: CwBvh,
    tris: Vec<RtTri>,
}

impl StaticCollider {
    /// Builds from world-space positions and a triangle index list. Degenerate
    /// triangles are dropped; an empty mesh gives a collider nothing hits.
    pub fn new(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        let (tris, _) = triangles(positions, indices)?;
        if tris.is_empty() {
            return Ok(Self {
                bvh: CwBvh::default(),
                tris,
            });
        }
        let prims: Vec<Triangle> = tris.iter().map(|t| t.to_obvhs()).collect();
        let bvh = build_cwbvh_from_tris(
            &prims,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let ordered = bvh
            .primitive_indices
            .iter()
            .map(|&i| tris[i as usize])
            .collect();
        Ok(Self { bvh, tris: ordered })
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

impl RayCast for StaticCollider {
    #[inline]
    fn closest_hit(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<Hit> {
        nearest_hit(
            &self.bvh,
            &self.tris,
            |id| id,
            Ray::new(origin, dir, 0.0, t_max),
        )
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

/// The nearest of `tris` along `ray`, through `bvh` whose primitive `id` is triangle
/// `slot(id)`.
#[inline]
fn nearest_hit(
    bvh: &impl Traverse,
    tris: &[RtTri],
    slot: impl Fn(usize) -> usize,
    ray: Ray,
) -> Option<Hit> {
    if tris.is_empty() {
        return None;
    }
    let mut hit = RayHit::none();
    bvh.traverse(ray, &mut hit, |r, id| {
        tris[slot(id)].intersect(r.origin, r.direction, r.tmax)
    })
    .then(|| Hit {
        distance: hit.t,
        normal: tris[slot(hit.primitive_id as usize)].normal,
    })
}

/// A mesh whose vertices move: a binary BVH refitted by [`DeformableCollider::refit`].
pub struct DeformableCollider {
    bvh: Bvh2,
    indices: Vec<u32>,
    /// Triangle number in `indices` for each entry of `tris`.
    source: Vec<u32>,
    tris: Vec<RtTri>,
    vertex_count: usize,
}

impl DeformableCollider {
    /// Builds from positions and triangle indices (topology is fixed from now on).
    pub fn new(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        let (tris, source) = triangles(positions, indices)?;
        let prims: Vec<Triangle> = tris.iter().map(|t| t.to_obvhs()).collect();
        let bvh = if prims.is_empty() {
            Bvh2::default()
        } else {
            // No spatial splits: refitting needs one leaf per triangle.
            build_bvh2_from_tris(
                &prims,
                BvhBuildParams::fast_build(),
                &mut Duration::default(),
            )
        };
        Ok(Self {
            bvh,
            indices: indices.to_vec(),
            source,
            tris,
            vertex_count: positions.len(),
        })
    }

    /// Moves the vertices (same count as at build) and refits the BVH's boxes.
    /// A triangle that collapses to zero area keeps its last normal.
    pub fn refit(&mut self, positions: &[Vec3]) -> Result<(), CollideError> {
        if positions.len() != self.vertex_count {
            return Err(CollideError::VertexCount {
                expected: self.vertex_count,
                got: positions.len(),
            });
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(CollideError::NonFiniteVertex(i));
        }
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
        let (tris, prim) = (&self.tris, &self.bvh.primitive_indices);
        for node in self.bvh.nodes.iter_mut().filter(|n| n.is_leaf()) {
            let mut aabb = obvhs::aabb::Aabb::empty();
            for k in node.first_index..node.first_index + node.prim_count {
                aabb = aabb.union(&tris[prim[k as usize] as usize].to_obvhs().aabb());
            }
            node.set_aabb(aabb);
        }
        self.bvh.refit_all();
        Ok(())
    }
}

impl RayCast for DeformableCollider {
    #[inline]
    fn closest_hit(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<Hit> {
        let prim = &self.bvh.primitive_indices;
        nearest_hit(
            &self.bvh,
            &self.tris,
            |id| prim[id] as usize,
            Ray::new(origin, dir, 0.0, t_max),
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
