//! The render pipelines (lit meshes, skinned meshes, lines) and the formats they draw.

use crate::vertex::{Instance, LineVertex, Vertex};

pub(crate) const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub(crate) const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
pub(crate) const SAMPLES: u32 = 4;

pub(crate) struct Pipelines {
    pub(crate) lit: wgpu::RenderPipeline,
    pub(crate) lines: wgpu::RenderPipeline,
    /// Absent where the vertex stage cannot read storage buffers.
    pub(crate) skinned: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
    pub(crate) frame: wgpu::BindGroupLayout,
}

impl Pipelines {
    pub(crate) fn new(d: &wgpu::Device, format: wgpu::TextureFormat, vertex_storage: bool) -> Self {
        let shader = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("tendon"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let frame = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[entry(0, wgpu::BufferBindingType::Uniform)],
        });
        let vertex_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let instance_attrs = wgpu::vertex_attr_array![2 => Float32x3, 3 => Float32, 4 => Float32x4];
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let mesh_buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &vertex_attrs,
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Instance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &instance_attrs,
            }),
        ];
        let line_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attrs,
        })];
        let pipeline = |label,
                        layouts: &[Option<&wgpu::BindGroupLayout>],
                        vs,
                        fs,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology| {
            let layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            d.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: SAMPLES,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(format.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let tri = wgpu::PrimitiveTopology::TriangleList;
        let lit = pipeline(
            "lit",
            &[Some(&frame)],
            "vs_main",
            "fs_main",
            &mesh_buffers,
            tri,
        );
        let lines = pipeline(
            "lines",
            &[Some(&frame)],
            "vs_line",
            "fs_line",
            &line_buffers,
            wgpu::PrimitiveTopology::LineList,
        );
        let skinned = vertex_storage.then(|| {
            let storage = wgpu::BufferBindingType::Storage { read_only: true };
            let vertex_only = |e: wgpu::BindGroupLayoutEntry| wgpu::BindGroupLayoutEntry {
                visibility: wgpu::ShaderStages::VERTEX,
                ..e
            };
            let skin = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("skin"),
                entries: &[
                    vertex_only(entry(0, wgpu::BufferBindingType::Uniform)),
                    vertex_only(entry(1, storage)),
                    vertex_only(entry(2, storage)),
                    vertex_only(entry(3, storage)),
                ],
            });
            let p = pipeline(
                "skinned",
                &[Some(&frame), Some(&skin)],
                "vs_skinned",
                "fs_main",
                &mesh_buffers,
                tri,
            );
            (p, skin)
        });
        Self {
            lit,
            lines,
            skinned,
            frame,
        }
    }
}
