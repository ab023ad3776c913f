//! A world gathered for drawing, on the CPU: every mesh, particle and overlay as vertex,
//! index and instance runs in two passes (the scene, and the overlays over it), with
//! the bounds of what casts shadows.

use glam::{Vec2, Vec3, Vec4};

use crate::gpu_skin::SkinKey;
use crate::materials::MaterialKey;
use crate::vertex::{Instance, LineVertex, Vertex};

/// One indexed draw: its indices, its instance (placement and tint), its material,
/// whether it is blended (drawn after the opaque ones, far to near) and whether it
/// casts a shadow; `center` (of a blended draw only; zero otherwise) orders blended
/// draws.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Draw {
    pub(crate) first: u32,
    pub(crate) count: u32,
    pub(crate) instance: u32,
    pub(crate) material: MaterialKey,
    pub(crate) blend: bool,
    pub(crate) casts: bool,
    pub(crate) center: Vec3,
}

/// Draws of one pass, and a run of sphere instances.
#[derive(Default)]
pub(crate) struct Pass {
    pub(crate) draws: Vec<Draw>,
    pub(crate) spheres: Vec<Instance>,
}

/// A mesh shaded by the shader's skinning: its buffers (in [`GpuSkins`]), tint and
/// material, and whether it is blended.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SkinnedDraw {
    pub(crate) key: SkinKey,
    pub(crate) tint: [f32; 4],
    pub(crate) material: MaterialKey,
    pub(crate) blend: bool,
}

/// How a mesh is shaded: a tint, a material, per-vertex texture coordinates and colours
/// (empty: none), blending, shadow casting.
pub(crate) struct Shading<'a> {
    pub(crate) tint: [f32; 4],
    pub(crate) material: MaterialKey,
    pub(crate) uvs: &'a [Vec2],
    pub(crate) colors: &'a [[f32; 4]],
    /// World-space tangents (empty: none).
    pub(crate) tangents: &'a [Vec4],
    pub(crate) blend: bool,
    pub(crate) casts: bool,
}

impl Shading<'_> {
    /// A plain mesh in one colour, casting shadows.
    pub(crate) fn plain(color: [f32; 3]) -> Self {
        Shading {
            tint: [color[0], color[1], color[2], 1.0],
            material: MaterialKey::Plain,
            uvs: &[],
            colors: &[],
            tangents: &[],
            blend: false,
            casts: true,
        }
    }
}

/// Everything of a world that is drawn, gathered on the CPU. The first pass is the scene
/// (and grid and paths); the second, over it with a fresh depth buffer, the overlays.
#[derive(Default)]
pub(crate) struct DrawList {
    pub(crate) vertices: Vec<Vertex>,
    pub(crate) indices: Vec<u32>,
    pub(crate) instances: Vec<Instance>,
    pub(crate) scene: Pass,
    pub(crate) over: Pass,
    /// Meshes skinned by the shader.
    pub(crate) skinned: Vec<SkinnedDraw>,
    pub(crate) lines: Vec<LineVertex>,
    pub(crate) over_lines: Vec<LineVertex>,
    /// The bounds of what casts shadows (`None`: nothing does).
    pub(crate) casters: Option<(Vec3, Vec3)>,
}

impl DrawList {
    fn pass(&mut self, over: bool) -> &mut Pass {
        if over {
            &mut self.over
        } else {
            &mut self.scene
        }
    }

    /// Grows the shadow casters' bounds by `p`.
    pub(crate) fn cast(&mut self, p: Vec3) {
        if p.is_finite() {
            let (lo, hi) = self.casters.get_or_insert((p, p));
            *lo = lo.min(p);
            *hi = hi.max(p);
        }
    }

    /// A draw of the indices from `first` to the end, in one colour: flat in the
    /// overlay pass, plain in the scene.
    pub(crate) fn push_draw(&mut self, first: u32, color: [f32; 4], over: bool) {
        let material = if over {
            MaterialKey::Flat
        } else {
            MaterialKey::Plain
        };
        let shading = Shading {
            tint: color,
            material,
            uvs: &[],
            colors: &[],
            tangents: &[],
            blend: false,
            casts: !over,
        };
        self.push_shaded_draw(first, &shading, over);
    }

    fn push_shaded_draw(&mut self, first: u32, shading: &Shading, over: bool) {
        let count = self.indices.len() as u32 - first;
        self.instances.push(Instance {
            offset: [0.0; 3],
            scale: 1.0,
            color: shading.tint,
        });
        let instance = self.instances.len() as u32 - 1;
        if count == 0 {
            return;
        }
        // Only blended draws are ordered by their centre: opaque ones skip the sum.
        let center = if shading.blend {
            let used = &self.indices[first as usize..];
            used.iter()
                .map(|&i| Vec3::from(self.vertices[i as usize].position))
                .sum::<Vec3>()
                / count as f32
        } else {
            Vec3::ZERO
        };
        if shading.casts {
            for k in first..first + count {
                let p = Vec3::from(self.vertices[self.indices[k as usize] as usize].position);
                self.cast(p);
            }
        }
        self.pass(over).draws.push(Draw {
            first,
            count,
            instance,
            material: shading.material,
            blend: shading.blend,
            casts: shading.casts,
            center,
        });
    }

    /// A flat triangle (its own three vertices).
    pub(crate) fn push_triangle(&mut self, p: [Vec3; 3], n: Vec3) {
        let base = self.vertices.len() as u32;
        self.vertices.extend(p.iter().map(|&p| Vertex::plain(p, n)));
        self.indices.extend([base, base + 1, base + 2]);
    }

    /// Spheres `(centre, radius, colour)`; those of the scene cast shadows.
    pub(crate) fn push_spheres(
        &mut self,
        spheres: impl Iterator<Item = (Vec3, f32, [f32; 4])>,
        over: bool,
    ) {
        let start = self.pass(over).spheres.len();
        self.pass(over)
            .spheres
            .extend(spheres.map(|(p, r, color)| Instance {
                offset: p.to_array(),
                scale: r,
                color,
            }));
        if !over {
            for k in start..self.scene.spheres.len() {
                let i = self.scene.spheres[k];
                let (c, r) = (Vec3::from(i.offset), i.scale.abs());
                if r.is_finite() {
                    self.cast(c - Vec3::splat(r));
                    self.cast(c + Vec3::splat(r));
                }
            }
        }
    }

    /// `Style::ground` under a scene of bounds `lo..hi`: a
    /// square three times the scene's size, at y = 0 or a hair under the lowest point,
    /// below floors that lie at the same height (so they win the depth test). It
    /// receives shadows and casts none.
    pub(crate) fn push_ground(&mut self, lo: Vec3, hi: Vec3, color: [f32; 3]) {
        let extent = (hi - lo).max_element().max(1.0);
        let y = lo.y.min(0.0) - 2e-3 * extent;
        let (c, r) = ((lo + hi) * 0.5, 1.5 * extent);
        let corners =
            [(-r, -r), (r, -r), (r, r), (-r, r)].map(|(dx, dz)| Vec3::new(c.x + dx, y, c.z + dz));
        let shading = Shading {
            material: MaterialKey::Ground,
            casts: false,
            ..Shading::plain(color)
        };
        self.push_mesh(&corners, &[Vec3::Y; 4], &[0, 2, 1, 0, 3, 2], &shading);
    }

    /// A mesh with its own vertices (missing normals point up; missing texture
    /// coordinates are 0, missing colours white).
    pub(crate) fn push_mesh(&mut self, p: &[Vec3], n: &[Vec3], idx: &[u32], shading: &Shading) {
        let base = self.vertices.len() as u32;
        let first = self.indices.len() as u32;
        self.vertices
            .extend(p.iter().enumerate().map(|(i, &p)| Vertex {
                position: p.to_array(),
                normal: n.get(i).copied().unwrap_or(Vec3::Y).to_array(),
                uv: shading.uvs.get(i).copied().unwrap_or(Vec2::ZERO).to_array(),
                color: shading.colors.get(i).copied().unwrap_or([1.0; 4]),
                tangent: shading.tangents.get(i).map_or([0.0; 4], |t| t.to_array()),
            }));
        self.indices.extend(
            idx.iter()
                .filter(|&&i| (i as usize) < p.len())
                .map(|&i| base + i),
        );
        self.push_shaded_draw(first, shading, false);
    }
}
