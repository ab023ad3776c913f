//! Closed triangle meshes for colliders, examples and tests.

use glam::Vec3;

/// A UV sphere of `radius` about the origin with `rings` latitude bands (>= 2) and
/// `segments` longitude steps (>= 3): positions and counter-clockwise triangle indices.
pub fn uv_sphere(radius: f32, rings: u32, segments: u32) -> (Vec<Vec3>, Vec<u32>) {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut p = vec![Vec3::new(0.0, radius, 0.0)];
    for r in 1..rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let ph = std::f32::consts::TAU * s as f32 / segments as f32;
            p.push(Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * radius);
        }
    }
    p.push(Vec3::new(0.0, -radius, 0.0));
    let bottom = p.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut idx = Vec::new();
    for s in 0..segments {
        idx.extend_from_slice(&[0, ring(1, s + 1), ring(1, s)]);
        idx.extend_from_slice(&[bottom, ring(rings - 1, s), ring(rings - 1, s + 1)]);
    }
    for [a, b, c, d] in ring_quads(1, rings - 1, segments) {
        idx.extend_from_slice(&[a, b, d, a, d, c]);
    }
    (p, idx)
}

/// The quads between consecutive rings of a swept surface: `rings` rings of `segments`
/// vertices each, ring `r` starting at vertex `first + r · segments`. Each quad is
/// `[a, b, c, d]`: segments `s` and `s + 1` (wrapping at the seam) of ring `r`, then
/// the same of ring `r + 1`, ring by ring and segment by segment; the caller splits it
/// into the two triangles its winding wants.
pub fn ring_quads(first: u32, rings: u32, segments: u32) -> impl Iterator<Item = [u32; 4]> {
    let at = move |r: u32, s: u32| first + r * segments + s % segments;
    (0..rings.saturating_sub(1)).flat_map(move |r| {
        (0..segments).map(move |s| [at(r, s), at(r, s + 1), at(r + 1, s), at(r + 1, s + 1)])
    })
}

/// An axis-aligned box with half extents `half` about the origin: 8 corners, 12 triangles.
pub fn box_mesh(half: Vec3) -> (Vec<Vec3>, Vec<u32>) {
    let p = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { -half.x } else { half.x },
                if i & 2 == 0 { -half.y } else { half.y },
                if i & 4 == 0 { -half.z } else { half.z },
            )
        })
        .collect();
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let idx = quads
        .iter()
        .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
        .collect();
    (p, idx)
}

/// Ground over the rectangle from `min` to `max` (x, z) as a grid of `cells` × `cells`
/// quads (at least 1), each vertex at the height `height(x, z)`: positions and triangle
/// indices wound counter-clockwise seen from above (+y). Non-finite heights are 0.
pub fn height_grid(
    min: glam::Vec2,
    max: glam::Vec2,
    cells: u32,
    height: impl Fn(f32, f32) -> f32,
) -> (Vec<Vec3>, Vec<u32>) {
    let n = cells.max(1);
    let row = n + 1;
    let mut p = Vec::with_capacity((row * row) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let f = glam::Vec2::new(i as f32, j as f32) / n as f32;
            let at = min + (max - min) * f;
            let y = height(at.x, at.y);
            p.push(Vec3::new(at.x, if y.is_finite() { y } else { 0.0 }, at.y));
        }
    }
    let mut idx = Vec::with_capacity((n * n * 6) as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * row + i;
            let b = a + row;
            idx.extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    (p, idx)
}

/// An open tube of `radius` along +y from 0 to `height`: `rings` (>= 2) rings of
/// `segments` (>= 3) vertices, with outward normals and triangle indices.
pub fn tube(
    rings: u32,
    segments: u32,
    height: f32,
    radius: f32,
) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let (mut p, mut n, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..rings {
        for s in 0..segments {
            let a = s as f32 / segments as f32 * std::f32::consts::TAU;
            n.push(Vec3::new(a.cos(), 0.0, a.sin()));
            p.push(Vec3::new(
                radius * a.cos(),
                height * r as f32 / (rings - 1) as f32,
                radius * a.sin(),
            ));
        }
    }
    for [a, b, c, d] in ring_quads(0, rings, segments) {
        idx.extend_from_slice(&[a, d, b, a, c, d]);
    }
    (p, n, idx)
}

/// Area-weighted vertex normals of a triangle mesh (+y where a vertex has none;
/// triangles with an index out of range are skipped).
pub fn vertex_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
        if a < n.len() && b < n.len() && c < n.len() {
            let f = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
            n[a] += f;
            n[b] += f;
            n[c] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or(Vec3::Y)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_quads_join_each_ring_to_the_next_and_wrap_at_the_seam() {
        let quads: Vec<[u32; 4]> = ring_quads(10, 3, 4).collect();
        assert_eq!(quads.len(), 2 * 4);
        assert_eq!(quads[0], [10, 11, 14, 15]);
        // The last segment of a ring joins its first vertex.
        assert_eq!(quads[3], [13, 10, 17, 14]);
        assert_eq!(quads[7], [17, 14, 21, 18]);
        assert_eq!(ring_quads(0, 1, 4).count(), 0);
    }

    #[test]
    fn a_uv_sphere_is_closed_and_wound_outward() {
        let (p, idx) = uv_sphere(2.0, 6, 8);
        assert_eq!(p.len(), 2 + 5 * 8);
        assert_eq!(idx.len(), 3 * (2 * 8 + 2 * 4 * 8));
        // Every edge is shared by exactly two triangles, in opposite directions.
        let mut edges = std::collections::HashMap::new();
        for t in idx.chunks_exact(3) {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
            let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0, "outward");
        }
        assert!(
            edges
                .iter()
                .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
        );
    }
}
