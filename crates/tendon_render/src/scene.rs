//! A world gathered for drawing: every mesh, particle and overlay as vertex, index and
//! instance runs, and the bounds of what is drawn.

use glam::{Vec2, Vec3, Vec4};
use tendon_core::skin::{blend_morph_targets, skin_tangents};
use tendon_ecs::{Emitter, MorphTargets, MorphWeights, RigidMesh, SkinnedMesh, Surface};

use crate::bevy_ecs_reexport::*;
use crate::gpu_skin::{GpuSkins, SkinKey};
use crate::materials::{MaterialKey, Materials};
use crate::vertex::{Instance, LineVertex, Vertex};
use crate::{Look, Renderer, Style, overlay};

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
pub(crate) struct Scene {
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

impl Scene {
    fn pass(&mut self, over: bool) -> &mut Pass {
        if over {
            &mut self.over
        } else {
            &mut self.scene
        }
    }

    /// Grows the shadow casters' bounds by `p`.
    fn cast(&mut self, p: Vec3) {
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

    /// [`Style::ground`](crate::Style::ground) under a scene of bounds `lo..hi`: a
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

/// The corners of the box `lo..hi`.
fn corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// Bind tangents with morph `targets`' tangent deltas added at `weights`
/// ([`blend_morph_targets`]' rule); the bitangent signs stay.
fn morphed_tangents(tangents: &[Vec4], targets: &MorphTargets, weights: &[f32]) -> Vec<Vec4> {
    let mut xyz: Vec<Vec3> = tangents.iter().map(|t| t.truncate()).collect();
    blend_morph_targets(
        &mut xyz,
        targets.tangents.iter().map(Vec::as_slice),
        weights,
    );
    xyz.iter()
        .zip(tangents)
        .map(|(v, t)| v.extend(t.w))
        .collect()
}

impl Renderer {
    /// What `world` draws in `style`; meshes the shader skins get their buffers in
    /// `skins`, materials theirs in `materials`.
    pub(crate) fn gather(
        &self,
        world: &mut World,
        style: &Style,
        skins: &mut GpuSkins,
        materials: &mut Materials,
    ) -> Scene {
        let mut s = Scene::default();
        let (d, q, layout) = (&self.device, &self.queue, &self.pipelines.material);
        let shader = match &self.pipelines.skinned {
            Some((_, _, layout)) if style.gpu_skinning => Some(layout),
            _ => None,
        };
        let standard = style.look == Look::Standard;
        for key in [MaterialKey::Plain, MaterialKey::Ground, MaterialKey::Flat] {
            materials.builtin(d, layout, key);
        }
        let skin = [style.skin[0], style.skin[1], style.skin[2], 1.0];
        let world_id = world.id();
        let mut query = world.query::<(
            Entity,
            &SkinnedMesh,
            Option<&MorphTargets>,
            Option<&tendon_ecs::MeshColor>,
            Option<&Surface>,
        )>();
        for (e, m, targets, own, surface) in query.iter(world) {
            // A material's colour where the mesh has one, the style's otherwise; in the
            // standard look a file's material shades it all.
            let color = own.map_or(skin, |c| c.0);
            let file = surface.filter(|_| standard);
            let (tint, material, blend) = match file {
                Some(f) => (
                    [1.0; 4],
                    materials.surface(d, q, layout, f),
                    f.material.alpha == tendon_io::gltf::AlphaMode::Blend,
                ),
                None => (color, MaterialKey::Plain, false),
            };
            let on_gpu = shader.is_some_and(|skin_layout| {
                let morph = targets.map(|t| {
                    let w = world.get::<MorphWeights>(t.weights);
                    (t, w.map_or(&[][..], |w| &w.0[..]))
                });
                let key = (world_id, e);
                skins.prepare(d, q, skin_layout, key, m, morph, file)
            });
            if on_gpu {
                s.skinned.push(SkinnedDraw {
                    key: (world_id, e),
                    tint,
                    material,
                    blend,
                });
                // Bounds for the sun: the bind box carried by every joint's transform.
                let bind = m
                    .bind_positions
                    .iter()
                    .fold(None, |b: Option<(Vec3, Vec3)>, &p| {
                        Some(b.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))))
                    });
                if let Some((lo, hi)) = bind {
                    for a in m.palette() {
                        for c in corners(lo, hi) {
                            s.cast(a.transform_point3(c));
                        }
                    }
                }
            } else {
                // A normal-mapped surface's tangents, morphed and skinned as its normals
                // were.
                let mut tangents = Vec::new();
                if let Some(f) = file.filter(|f| f.tangents.len() == m.bind_positions.len()) {
                    let morph = targets.filter(|t| !t.tangents.is_empty()).map(|t| {
                        let w = world.get::<MorphWeights>(t.weights);
                        morphed_tangents(&f.tangents, t, w.map_or(&[][..], |w| &w.0[..]))
                    });
                    let bind = morph.as_deref().unwrap_or(&f.tangents[..]);
                    tangents.resize(bind.len(), Vec4::ZERO);
                    let skinned = skin_tangents(m.palette(), &m.weights, bind, &mut tangents);
                    if skinned.is_err() {
                        tangents.clear();
                    }
                }
                let shading = Shading {
                    tint,
                    material,
                    uvs: file.map_or(&[][..], |f| &f.uvs[..]),
                    colors: file.map_or(&[][..], |f| &f.colors[..]),
                    tangents: &tangents,
                    blend,
                    casts: true,
                };
                s.push_mesh(&m.positions, &m.normals, &m.indices, &shading);
            }
        }
        let mut rigid =
            world.query::<(&RigidMesh, &GlobalTransform, Option<&tendon_ecs::MeshColor>)>();
        for (m, g, own) in rigid.iter(world) {
            let a = g.affine();
            let p: Vec<Vec3> = m.positions.iter().map(|&v| a.transform_point3(v)).collect();
            let n: Vec<Vec3> = if m.normals.len() == m.positions.len() {
                m.normals
                    .iter()
                    .map(|&v| a.transform_vector3(v).normalize_or(Vec3::Y))
                    .collect()
            } else {
                tendon_core::shapes::vertex_normals(&p, &m.indices)
            };
            let color = own.map_or(style.rigid, |c| [c.0[0], c.0[1], c.0[2]]);
            s.push_mesh(&p, &n, &m.indices, &Shading::plain(color));
        }
        let c = style.particles;
        let particles = [c[0], c[1], c[2], 1.0];
        let mut emitters = world.query::<(&Emitter, Option<&tendon_ecs::MeshColor>)>();
        for (e, own) in emitters.iter(world) {
            let color = own.map_or(particles, |c| c.0);
            let r = e.system.params().radius;
            s.push_spheres(
                e.system.particles.iter().map(|p| (p.position, r, color)),
                false,
            );
        }
        if let (Some(color), Some((lo, hi))) = (style.ground, bounds(world)) {
            s.push_ground(lo, hi, color);
        }
        overlay::gather(world, &style.overlays, &mut s);
        s
    }
}

/// The bounds of everything drawn (meshes and particles), or `None` when empty.
pub fn bounds(world: &mut World) -> Option<(Vec3, Vec3)> {
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    let grow = |lo: &mut Vec3, hi: &mut Vec3, p: Vec3| {
        if p.is_finite() {
            *lo = lo.min(p);
            *hi = hi.max(p);
        }
    };
    for m in world.query::<&SkinnedMesh>().iter(world) {
        m.positions.iter().for_each(|&p| grow(&mut lo, &mut hi, p));
    }
    for (m, g) in world.query::<(&RigidMesh, &GlobalTransform)>().iter(world) {
        let a = g.affine();
        m.positions
            .iter()
            .for_each(|&p| grow(&mut lo, &mut hi, a.transform_point3(p)));
    }
    // Particles count where they are near the meshes (within the meshes' size of their
    // box): one that has left the set and falls away neither widens the frame nor
    // sinks the ground. Without meshes, every particle counts.
    let near = (lo.x <= hi.x).then(|| {
        let size = Vec3::splat((hi - lo).max_element());
        (lo - size, hi + size)
    });
    for e in world.query::<&Emitter>().iter(world) {
        for p in &e.system.particles {
            let inside =
                near.is_none_or(|(a, b)| p.position.cmpge(a).all() && p.position.cmple(b).all());
            if inside {
                grow(&mut lo, &mut hi, p.position);
            }
        }
    }
    (lo.x <= hi.x).then_some((lo, hi))
}

/// Occluders tested at most: past this many rigid triangles a scene is not searched for a
/// clear view (building their BVH would cost more than a frame).
const VIEW_OCCLUDER_LIMIT: usize = 2_000_000;

/// Subjects sampled per kind (skinned vertices, particles) when choosing a view.
const VIEW_SAMPLES: usize = 256;

/// What moves, sampled: skinned vertices, emitters, their particles inside `lo..hi`
/// and the paths new particles will fly (under gravity, before any bounce, inside
/// `lo..hi`: at the first frame there are none yet).
fn subjects(world: &mut World, lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    use tendon_ecs::bevy_transform::components::GlobalTransform;
    let mut subjects = Vec::new();
    for m in world.query::<&SkinnedMesh>().iter(world) {
        let step = (m.positions.len() / VIEW_SAMPLES).max(1);
        subjects.extend(m.positions.iter().step_by(step).copied());
    }
    for (e, g) in world.query::<(&Emitter, &GlobalTransform)>().iter(world) {
        subjects.push(g.translation());
        let params = e.system.params();
        let v =
            g.affine().transform_vector3(Vec3::Y).normalize_or(Vec3::Y) * params.initial_velocity;
        let life = params.lifetime.clamp(0.0, 10.0);
        subjects.extend(
            (1..=20)
                .map(|k| {
                    let t = life * k as f32 / 20.0;
                    g.translation() + v * t + params.gravity * (0.5 * t * t)
                })
                .filter(|p| p.cmpge(lo).all() && p.cmple(hi).all()),
        );
        let step = (e.system.particles.len() / VIEW_SAMPLES).max(1);
        subjects.extend(
            e.system
                .particles
                .iter()
                .step_by(step)
                .map(|p| p.position)
                .filter(|p| p.cmpge(lo).all() && p.cmple(hi).all()),
        );
    }
    subjects.retain(|p| p.is_finite());
    subjects
}

/// The bounds worth framing: what moves (characters, particles and where
/// they fly) with a margin of context, half its size on every side, inside the bounds of
/// everything drawn ([`bounds`]). A scene of only moving things frames as `bounds`; a
/// character in a large static set is framed, not the set.
pub fn view_bounds(world: &mut World) -> Option<(Vec3, Vec3)> {
    let (lo, hi) = bounds(world)?;
    let moving = subjects(world, lo, hi);
    let Some(first) = moving.first().copied() else {
        return Some((lo, hi));
    };
    let (slo, shi) = moving
        .iter()
        .fold((first, first), |(a, b), &p| (a.min(p), b.max(p)));
    let margin = Vec3::splat((shi - slo).max_element() * 0.5);
    Some(((slo - margin).max(lo), (shi + margin).min(hi)))
}

/// Where a first view of the world looks from and what it frames: the heading
/// [`clear_view`] finds against the whole set (nearest `preferred` among the best), and
/// [`view_bounds`] to frame. `None` for a world with nothing drawn.
pub fn first_view(world: &mut World, preferred: Vec3) -> Option<(Vec3, Vec3, Vec3)> {
    let (lo, hi) = bounds(world)?;
    let from = clear_view(world, lo, hi, preferred);
    let (lo, hi) = view_bounds(world).unwrap_or((lo, hi));
    Some((lo, hi, from))
}

/// A direction to look at the scene from (unit, from the centre of `lo..hi` towards the
/// eye) that sees what moves: among 16 headings at two elevations, the one from which
/// the most sampled skinned vertices, particles and emitters are not hidden behind the
/// scene's rigid meshes, ties going to the one nearest `preferred`. A scene with
/// nothing moving or nothing rigid gets `preferred` (normalised).
pub fn clear_view(world: &mut World, lo: Vec3, hi: Vec3, preferred: Vec3) -> Vec3 {
    use tendon_core::collide::{RayCast, StaticCollider};
    use tendon_ecs::bevy_transform::components::GlobalTransform;
    let preferred = preferred.normalize_or(Vec3::Z);
    let subjects = subjects(world, lo, hi);
    if subjects.is_empty() {
        return preferred;
    }
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    for (m, g) in world.query::<(&RigidMesh, &GlobalTransform)>().iter(world) {
        if indices.len() / 3 + m.indices.len() / 3 > VIEW_OCCLUDER_LIMIT {
            return preferred;
        }
        let (a, first) = (g.affine(), positions.len() as u32);
        positions.extend(m.positions.iter().map(|&p| a.transform_point3(p)));
        indices.extend(m.indices.iter().map(|&i| first.saturating_add(i)));
    }
    if indices.is_empty() {
        return preferred;
    }
    let Ok(occluders) = StaticCollider::new(&positions, &indices) else {
        return preferred;
    };
    let (center, distance) = crate::camera::frame_distance(lo, hi, 40f32.to_radians());
    let seen = |dir: Vec3| {
        let eye = center + dir * distance;
        subjects
            .iter()
            .filter(|&&p| {
                let to = p - eye;
                let len = to.length();
                // Hits within a centimetre of the subject are its own surface.
                len > 0.0
                    && occluders
                        .closest_hit(eye.into(), (to / len).into(), len - 0.01)
                        .is_none()
            })
            .count()
    };
    let mut best = (seen(preferred), 1.0, preferred);
    for pitch in [20f32, 35.0] {
        for k in 0..16 {
            let yaw = k as f32 * std::f32::consts::TAU / 16.0;
            let (sy, cy) = yaw.sin_cos();
            let (sp, cp) = pitch.to_radians().sin_cos();
            let dir = Vec3::new(sy * cp, sp, cy * cp);
            let (n, near) = (seen(dir), dir.dot(preferred));
            if n > best.0 || (n == best.0 && near > best.1) {
                best = (n, near, dir);
            }
        }
    }
    best.2
}

/// Where the animated bodies are: the mean world position of every character's root
/// joint (Scotty3D skeletons included) (`None` without any). Independent of where skinning runs.
pub fn subject_center(world: &mut World) -> Option<Vec3> {
    use tendon_ecs::CharacterPose;
    let (mut sum, mut n) = (Vec3::ZERO, 0usize);
    let mut add = |root: Option<glam::Affine3A>| {
        if let Some(p) = root
            .map(|a| Vec3::from(a.translation))
            .filter(|p| p.is_finite())
        {
            sum += p;
            n += 1;
        }
    };
    world
        .query::<&CharacterPose>()
        .iter(world)
        .for_each(|p| add(p.joint_world(0)));
    (n > 0).then(|| sum / n as f32)
}

/// A camera on a leash: it slides over the ground (never up or down) after the animated
/// bodies ([`subject_center`]) once they are more than `slack` from where they were when
/// it was set, so a character walking by root motion stays in view and one moving on
/// the spot leaves the camera still.
#[derive(Debug, Clone, Copy)]
pub struct CameraLeash {
    /// The camera as framed at the start.
    pub start: crate::Camera,
    /// Where the bodies were then.
    pub anchor: Vec3,
    /// How far (metres, over the ground) they may move before the camera follows.
    pub slack: f32,
    shift: Vec3,
}

impl CameraLeash {
    /// A leash for `camera` on the bodies of `world` as they are now (`None` without
    /// any bodies), with `slack` metres of play.
    pub fn new(world: &mut World, camera: crate::Camera, slack: f32) -> Option<Self> {
        Some(Self {
            start: camera,
            anchor: subject_center(world)?,
            slack: slack.max(0.0),
            shift: Vec3::ZERO,
        })
    }

    /// How far the camera has slid so far.
    pub fn shift(&self) -> Vec3 {
        self.shift
    }

    /// The camera for the bodies of `world` as they are now.
    pub fn follow(&mut self, world: &mut World) -> crate::Camera {
        if let Some(now) = subject_center(world) {
            let mut d = now - self.anchor - self.shift;
            d.y = 0.0;
            let len = d.length();
            if len > self.slack {
                self.shift += d * (1.0 - self.slack / len);
            }
        }
        crate::Camera {
            eye: self.start.eye + self.shift,
            target: self.start.target + self.shift,
            ..self.start
        }
    }
}
