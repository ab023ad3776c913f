//! Skinned meshes drawn by the vertex shader. What does not change between frames (bind
//! vertices, indices, influences, morph deltas) lives in GPU buffers kept per mesh and is
//! uploaded again only when the mesh's data change; each frame writes only its joint
//! palette and morph weights.

use std::collections::HashMap;

use glam::Vec3;
use tendon_ecs::bevy_ecs::prelude::Entity;
use tendon_ecs::bevy_ecs::world::WorldId;
use tendon_ecs::{MorphTargets, SkinnedMesh, Surface};
use wgpu::util::DeviceExt;

use crate::vertex::Vertex;

/// A mesh of one world.
pub(crate) type SkinKey = (WorldId, Entity);

/// Meshes not drawn for this many frames lose their buffers (a world that is no longer
/// rendered, or a despawned mesh).
const KEEP_FRAMES: u64 = 120;

/// The per-mesh buffers, by mesh.
#[derive(Default)]
pub(crate) struct GpuSkins {
    meshes: HashMap<SkinKey, MeshBuffers>,
    /// What instances of one mesh share: its vertices, triangles and influences,
    /// uploaded once however many draw it.
    statics: HashMap<StaticKey, Statics>,
    frame: u64,
}

/// The allocations a mesh's static buffers are made from (their addresses; the entry
/// holds the `Arc`s, so no address is reused while it lives).
type StaticKey = [usize; 7];

/// A mesh's bind positions, normals, triangles and weights, and its surface's
/// per-vertex data.
type HeldBind = (
    std::sync::Arc<[Vec3]>,
    std::sync::Arc<[Vec3]>,
    std::sync::Arc<[u32]>,
    std::sync::Arc<tendon_ecs::SkinWeights>,
    Option<VertexLook>,
);

/// Buffers every instance of one mesh reads.
struct Statics {
    _held: HeldBind,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    influences: wgpu::Buffer,
}

/// One mesh's buffers and the data they were made from.
pub(crate) struct MeshBuffers {
    source: Source,
    statics: StaticKey,
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) index_count: u32,
    /// The palette (three rows per joint) then the morph weights (four per row).
    pose: wgpu::Buffer,
    pub(crate) bind: wgpu::BindGroup,
    /// Reused each frame for the rows written into `pose`.
    rows: Vec<[f32; 4]>,
    last_drawn: u64,
}

/// The mesh data its buffers hold. The bind data is immutable behind its `Arc`s (held
/// here, so an address is not reused): the same allocations are the same data, and a
/// change (new weights from "Recompute weights", an edited mesh) is a new one, which
/// rebuilds the buffers. Morph targets likewise (`None`: the mesh has none).
struct Source {
    positions: std::sync::Arc<[Vec3]>,
    normals: std::sync::Arc<[Vec3]>,
    indices: std::sync::Arc<[u32]>,
    weights: std::sync::Arc<tendon_ecs::SkinWeights>,
    joint_count: usize,
    morph: Option<MorphDeltas>,
    /// The surface's texture coordinates, colours and tangents (shared and immutable,
    /// so the same allocation is the same data; held, so its address is not reused).
    surface: Option<VertexLook>,
}

/// Morph targets' position, normal and tangent deltas.
type MorphDeltas = (
    std::sync::Arc<[Vec<Vec3>]>,
    std::sync::Arc<[Vec<Vec3>]>,
    std::sync::Arc<[Vec<Vec3>]>,
);

/// A surface's texture coordinates, vertex colours and tangents.
type VertexLook = (
    std::sync::Arc<[glam::Vec2]>,
    std::sync::Arc<[[f32; 4]]>,
    std::sync::Arc<[glam::Vec4]>,
);

/// Whether `held` is the per-vertex data of `s`.
fn same_surface(held: &Option<VertexLook>, s: Option<&Surface>) -> bool {
    match (held, s) {
        (None, None) => true,
        (Some((uvs, colors, tangents)), Some(s)) => {
            std::sync::Arc::ptr_eq(uvs, &s.uvs)
                && std::sync::Arc::ptr_eq(colors, &s.colors)
                && std::sync::Arc::ptr_eq(tangents, &s.tangents)
        }
        _ => false,
    }
}

/// Whether `held` is the morph data of `t`.
fn same_morph(held: &Option<MorphDeltas>, t: Option<&MorphTargets>) -> bool {
    match (held, t) {
        (None, None) => true,
        (Some((p, n, tan)), Some(t)) => {
            std::sync::Arc::ptr_eq(p, &t.positions)
                && std::sync::Arc::ptr_eq(n, &t.normals)
                && std::sync::Arc::ptr_eq(tan, &t.tangents)
        }
        _ => false,
    }
}

impl Source {
    fn new(m: &SkinnedMesh, morph: Option<&MorphTargets>, surface: Option<&Surface>) -> Self {
        Self {
            positions: m.bind_positions.clone(),
            normals: m.bind_normals.clone(),
            indices: m.indices.clone(),
            weights: m.weights.clone(),
            joint_count: m.palette().len(),
            morph: morph.map(|t| (t.positions.clone(), t.normals.clone(), t.tangents.clone())),
            surface: surface.map(|s| (s.uvs.clone(), s.colors.clone(), s.tangents.clone())),
        }
    }

    fn matches(
        &self,
        m: &SkinnedMesh,
        morph: Option<&MorphTargets>,
        surface: Option<&Surface>,
    ) -> bool {
        use std::sync::Arc;
        same_surface(&self.surface, surface)
            && self.joint_count == m.palette().len()
            && Arc::ptr_eq(&self.positions, &m.bind_positions)
            && Arc::ptr_eq(&self.normals, &m.bind_normals)
            && Arc::ptr_eq(&self.indices, &m.indices)
            && Arc::ptr_eq(&self.weights, &m.weights)
            && same_morph(&self.morph, morph)
    }

    fn targets(&self) -> usize {
        self.morph
            .as_ref()
            .map_or(0, |(p, n, t)| p.len().max(n.len()).max(t.len()))
    }

    /// Rows of deltas per target in the morph buffer: positions and normals, then
    /// tangents where a target has them and the surface has tangents to move.
    fn rows_per_target(&self) -> usize {
        let moves_tangents = self
            .morph
            .as_ref()
            .is_some_and(|(_, _, t)| t.iter().any(|d| !d.is_empty()))
            && self.surface.as_ref().is_some_and(|(_, _, t)| !t.is_empty());
        if moves_tangents { 3 } else { 2 }
    }
}

/// The key of `m`'s static buffers with `surface`'s per-vertex data.
fn static_key(m: &SkinnedMesh, surface: Option<&Surface>) -> StaticKey {
    let at = |p: *const u8| p as usize;
    let (uvs, colors, tangents) = surface.map_or((0, 0, 0), |s| {
        (
            at(s.uvs.as_ptr().cast()),
            at(s.colors.as_ptr().cast()),
            at(s.tangents.as_ptr().cast()),
        )
    });
    [
        at(m.bind_positions.as_ptr().cast()),
        at(m.bind_normals.as_ptr().cast()),
        at(m.indices.as_ptr().cast()),
        at(std::sync::Arc::as_ptr(&m.weights).cast()),
        uvs,
        colors,
        tangents,
    ]
}

/// A buffer of `bytes` (wgpu refuses empty buffers: an empty one keeps 32 zero bytes).
fn buffer_of(d: &wgpu::Device, bytes: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("skin"),
        contents: if bytes.is_empty() { &[0u8; 32] } else { bytes },
        usage,
    })
}

/// The buffers every instance of `m` shares: bind vertices (with `surface`'s texture
/// coordinates, colours and tangents), triangles and influences.
fn statics_of(d: &wgpu::Device, m: &SkinnedMesh, surface: Option<&Surface>) -> Statics {
    let n = m.bind_positions.len();
    let w = &m.weights;
    let k = w.influences();
    let mut influences = Vec::with_capacity(n * 2 * k);
    for (j, wt) in w.joints().chunks_exact(k).zip(w.weights().chunks_exact(k)) {
        influences.extend(j.iter().map(|&j| j as u32));
        influences.extend(wt.iter().map(|w| w.to_bits()));
    }
    let (uvs, colors, tangents) = surface.map_or((&[][..], &[][..], &[][..]), |s| {
        (&s.uvs[..], &s.colors[..], &s.tangents[..])
    });
    let vertices: Vec<Vertex> = m
        .bind_positions
        .iter()
        .enumerate()
        .map(|(i, p)| Vertex {
            position: p.to_array(),
            normal: m.bind_normals.get(i).copied().unwrap_or(Vec3::Y).to_array(),
            uv: uvs.get(i).map_or([0.0; 2], |uv| uv.to_array()),
            color: colors.get(i).copied().unwrap_or([1.0; 4]),
            tangent: tangents.get(i).map_or([0.0; 4], |t| t.to_array()),
        })
        .collect();
    let indices: Vec<u32> = m
        .indices
        .iter()
        .copied()
        .filter(|&i| (i as usize) < n)
        .collect();
    Statics {
        _held: (
            m.bind_positions.clone(),
            m.bind_normals.clone(),
            m.indices.clone(),
            m.weights.clone(),
            surface.map(|s| (s.uvs.clone(), s.colors.clone(), s.tangents.clone())),
        ),
        vertices: buffer_of(
            d,
            bytemuck::cast_slice(&vertices),
            wgpu::BufferUsages::VERTEX,
        ),
        index_count: indices.len() as u32,
        indices: buffer_of(d, bytemuck::cast_slice(&indices), wgpu::BufferUsages::INDEX),
        influences: buffer_of(
            d,
            bytemuck::cast_slice(&influences),
            wgpu::BufferUsages::STORAGE,
        ),
    }
}

/// What the shader reads for one mesh, or `None` when its data do not fit together or
/// exceed the device's storage limit (the CPU-skinned result is drawn instead). Its
/// static buffers come from `statics`, made there on first use.
fn build(
    d: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    statics: &mut HashMap<StaticKey, Statics>,
    m: &SkinnedMesh,
    morph: Option<&MorphTargets>,
    surface: Option<&Surface>,
) -> Option<MeshBuffers> {
    let n = m.bind_positions.len();
    let joints = m.palette().len();
    let w = &m.weights;
    let k = w.influences();
    if n == 0 || w.vertex_count() != n || joints == 0 {
        return None;
    }
    if w.check_palette(joints).is_err() {
        return None;
    }
    let source = Source::new(m, morph, surface);
    let (targets, rows) = (source.targets(), source.rows_per_target());
    // Deltas of every target, each padded with zeros (or cut) to the vertex count: the
    // CPU blend applies a short delta list to the first vertices only, and so does this.
    let mut morph_rows: Vec<[f32; 4]> = Vec::with_capacity(targets * rows * n);
    for t in 0..targets {
        let (positions, normals, tangents) = source
            .morph
            .as_ref()
            .map_or((&[][..], &[][..], &[][..]), |(p, n, tan)| {
                (&p[..], &n[..], &tan[..])
            });
        for deltas in [positions, normals, tangents].into_iter().take(rows) {
            let d = deltas.get(t).map_or(&[][..], |v| &v[..]);
            morph_rows.extend(d.iter().take(n).map(|v| v.extend(0.0).to_array()));
            morph_rows.extend(std::iter::repeat_n([0.0; 4], n - d.len().min(n)));
        }
    }
    let pose_rows = joints * 3 + targets.div_ceil(4);
    let limit = d.limits().max_storage_buffer_binding_size as usize;
    if [pose_rows * 16, n * 2 * k * 4, morph_rows.len() * 16]
        .iter()
        .any(|&bytes| bytes > limit)
    {
        return None;
    }
    let key = static_key(m, surface);
    let shared = statics
        .entry(key)
        .or_insert_with(|| statics_of(d, m, surface));
    let storage = wgpu::BufferUsages::STORAGE;
    let info = [
        k as u32,
        targets as u32,
        n as u32,
        joints as u32,
        rows as u32,
        0,
        0,
        0,
    ];
    let pose = d.create_buffer(&wgpu::BufferDescriptor {
        label: Some("skin pose"),
        size: (pose_rows * 16) as u64,
        usage: storage | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let buffers = [
        buffer_of(d, bytemuck::bytes_of(&info), wgpu::BufferUsages::UNIFORM),
        pose.clone(),
        shared.influences.clone(),
        buffer_of(d, bytemuck::cast_slice(&morph_rows), storage),
    ];
    let entries: Vec<_> = buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("skin"),
        layout,
        entries: &entries,
    });
    Some(MeshBuffers {
        source,
        statics: key,
        vertices: shared.vertices.clone(),
        index_count: shared.index_count,
        indices: shared.indices.clone(),
        pose,
        bind,
        rows: Vec::with_capacity(pose_rows),
        last_drawn: 0,
    })
}

impl GpuSkins {
    /// Starts a frame: meshes not drawn for a while give their buffers back.
    pub(crate) fn begin_frame(&mut self) {
        self.frame += 1;
        let frame = self.frame;
        self.meshes
            .retain(|_, b| frame - b.last_drawn <= KEEP_FRAMES);
        let used: std::collections::HashSet<StaticKey> =
            self.meshes.values().map(|b| b.statics).collect();
        self.statics.retain(|k, _| used.contains(k));
    }

    /// Brings mesh `key`'s buffers up to date and queues this frame's palette and morph
    /// `weights`; false when the mesh cannot be skinned by the shader. A `surface`
    /// gives the vertices their texture coordinates and colours.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn prepare(
        &mut self,
        d: &wgpu::Device,
        q: &wgpu::Queue,
        layout: &wgpu::BindGroupLayout,
        key: SkinKey,
        m: &SkinnedMesh,
        morph: Option<(&MorphTargets, &[f32])>,
        surface: Option<&Surface>,
    ) -> bool {
        let targets = morph.map(|(t, _)| t);
        let fresh = self
            .meshes
            .get(&key)
            .is_some_and(|b| b.source.matches(m, targets, surface));
        if !fresh {
            match build(d, layout, &mut self.statics, m, targets, surface) {
                Some(b) => self.meshes.insert(key, b),
                None => {
                    self.meshes.remove(&key);
                    return false;
                }
            };
        }
        let Some(b) = self.meshes.get_mut(&key) else {
            return false;
        };
        b.last_drawn = self.frame;
        b.rows.clear();
        for a in m.palette() {
            let (x, y, z, t) = (
                a.matrix3.x_axis,
                a.matrix3.y_axis,
                a.matrix3.z_axis,
                a.translation,
            );
            b.rows.push([x.x, y.x, z.x, t.x]);
            b.rows.push([x.y, y.y, z.y, t.y]);
            b.rows.push([x.z, y.z, z.z, t.z]);
        }
        let weights = morph.map_or(&[][..], |(_, w)| w);
        for t in (0..b.source.targets()).step_by(4) {
            let mut row = [0.0; 4];
            for (i, r) in row.iter_mut().enumerate() {
                // Missing and non-finite weights count as zero, as in the CPU blend.
                *r = weights
                    .get(t + i)
                    .copied()
                    .filter(|w| w.is_finite())
                    .unwrap_or(0.0);
            }
            b.rows.push(row);
        }
        q.write_buffer(&b.pose, 0, bytemuck::cast_slice(&b.rows));
        true
    }

    /// The buffers of a mesh prepared this frame.
    pub(crate) fn get(&self, key: &SkinKey) -> Option<&MeshBuffers> {
        self.meshes.get(key).filter(|b| b.last_drawn == self.frame)
    }
}

#[cfg(test)]
mod tests {
    use crate::camera::Camera;
    use crate::renderer::Renderer;
    use crate::style::Style;
    use tendon_ecs::bevy_ecs::prelude::*;
    use tendon_ecs::{Headless, SkinTarget, SkinWeights, SkinnedMesh, scenes};

    /// The vertex buffer of every mesh that holds buffers.
    fn held(r: &Renderer) -> Vec<wgpu::Buffer> {
        let skins = r.skins.lock().unwrap();
        skins.meshes.values().map(|b| b.vertices.clone()).collect()
    }

    #[test]
    fn buffers_are_kept_while_the_mesh_is_unchanged_and_dropped_when_it_is_gone() {
        let Some(r) = Renderer::for_test() else {
            return;
        };
        if !r.gpu_skinning() {
            println!("skipped: {} cannot skin in the vertex shader", r.adapter);
            return;
        }
        let mut app = Headless::new();
        app.world_mut().insert_resource(SkinTarget::Gpu);
        scenes::spawn(app.world_mut(), "human", Some("idle")).unwrap();
        app.tick(0.0);
        let camera = Camera {
            eye: glam::Vec3::new(0.0, 1.0, 4.0),
            target: glam::Vec3::new(0.0, 1.0, 0.0),
            fov_y: 0.8,
        };
        let style = Style::default();
        let frame = |app: &mut Headless| {
            app.run_to(app.clock().elapsed + 0.1, 1.0 / 60.0);
            r.render(app.world_mut(), &camera, &style, 16, 16).unwrap();
        };
        frame(&mut app);
        let first = held(&r);
        assert_eq!(first.len(), 1, "one buffer set for the body");
        frame(&mut app);
        assert_eq!(held(&r), first, "a new pose reuses the bind vertices");
        let world = app.world_mut();
        let body = world
            .query_filtered::<Entity, With<SkinnedMesh>>()
            .single(world)
            .unwrap();
        let mut mesh = world.get_mut::<SkinnedMesh>(body).unwrap();
        let n = mesh.bind_positions.len();
        mesh.weights = SkinWeights::from_raw(1, vec![0; n], vec![1.0; n])
            .unwrap()
            .into();
        frame(&mut app);
        let rebuilt = held(&r);
        assert_eq!(rebuilt.len(), 1);
        assert_ne!(rebuilt, first, "new weights rebuild the buffers");
        app.world_mut().despawn(body);
        for _ in 0..=super::KEEP_FRAMES {
            frame(&mut app);
        }
        assert!(held(&r).is_empty(), "a despawned mesh's buffers are freed");
    }

    #[test]
    fn instances_of_one_mesh_draw_from_one_set_of_static_buffers() {
        let Some(r) = Renderer::for_test() else {
            return;
        };
        if !r.gpu_skinning() {
            println!("skipped: {} cannot skin in the vertex shader", r.adapter);
            return;
        }
        let fox = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/Fox.glb");
        let asset = tendon_io::gltf::load(std::path::Path::new(fox)).unwrap();
        let template =
            tendon_ecs::load::CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).unwrap();
        let mut app = Headless::new();
        app.world_mut().insert_resource(SkinTarget::Gpu);
        let foxes: Vec<Entity> = (0..3)
            .map(|i| {
                let at = tendon_ecs::bevy_transform::components::Transform::from_xyz(
                    i as f32 * 80.0,
                    0.0,
                    0.0,
                );
                template.spawn(app.world_mut(), at, 1)
            })
            .collect();
        app.tick(1.0 / 60.0);
        let camera = Camera {
            eye: glam::Vec3::new(80.0, 60.0, 300.0),
            target: glam::Vec3::new(80.0, 30.0, 0.0),
            fov_y: 0.8,
        };
        r.render(app.world_mut(), &camera, &Style::default(), 16, 16)
            .unwrap();
        let vertices = held(&r);
        assert_eq!(vertices.len(), 3, "a pose buffer set per Fox");
        assert!(
            vertices.iter().all(|v| *v == vertices[0]),
            "one vertex buffer for all"
        );
        assert_eq!(r.skins.lock().unwrap().statics.len(), 1);
        // The shared buffers go when the last instance goes.
        for e in foxes {
            app.world_mut().despawn(e);
        }
        for _ in 0..=super::KEEP_FRAMES {
            app.tick(1.0 / 60.0);
            r.render(app.world_mut(), &camera, &Style::default(), 16, 16)
                .unwrap();
        }
        assert!(held(&r).is_empty());
        assert!(r.skins.lock().unwrap().statics.is_empty());
    }
}
