//! The render pipelines (lit meshes opaque and blended, skinned meshes, lines, and the
//! sun's depth-only shadow pass) and the formats and layouts they use.

use crate::vertex::{Instance, LineVertex, Vertex};

pub(crate) const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub(crate) const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
pub(crate) const SAMPLES: u32 = 4;
/// The sun's shadow map: this many texels a side.
pub(crate) const SHADOW_SIZE: u32 = 2048;

/// A lit pipeline's opaque and blended variants, and the flat look's.
pub(crate) struct Lit {
    pub(crate) opaque: wgpu::RenderPipeline,
    pub(crate) blend: wgpu::RenderPipeline,
    pub(crate) flat: wgpu::RenderPipeline,
}

pub(crate) struct Pipelines {
    pub(crate) lit: Lit,
    pub(crate) lines: wgpu::RenderPipeline,
    /// The sky backdrop, drawn first, behind everything.
    pub(crate) sky: wgpu::RenderPipeline,
    pub(crate) shadow: wgpu::RenderPipeline,
    /// Absent where the vertex stage cannot read storage buffers: the skinned
    /// pipelines, their shadow pipeline and the skin's layout.
    pub(crate) skinned: Option<(Lit, wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
    /// The frame: its uniform, the shadow map and its comparison sampler.
    pub(crate) frame: wgpu::BindGroupLayout,
    /// The shadow pass's frame: its uniform alone (the map is being drawn).
    pub(crate) shadow_frame: wgpu::BindGroupLayout,
    pub(crate) material: wgpu::BindGroupLayout,
    /// An empty group, where the shadow pass has no material (made once, bound every
    /// frame).
    pub(crate) empty: wgpu::BindGroup,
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
        let fragment = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty,
            count: None,
        };
        let uniform = entry(0, wgpu::BufferBindingType::Uniform);
        let frame = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[
                uniform,
                fragment(
                    1,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                fragment(
                    2,
                    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                ),
            ],
        });
        let shadow_frame = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow frame"),
            entries: &[uniform],
        });
        let empty = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("empty"),
            entries: &[],
        });
        let mut material_entries = vec![entry(0, wgpu::BufferBindingType::Uniform)];
        for t in 0..5 {
            material_entries.push(fragment(
                1 + 2 * t,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
            ));
            material_entries.push(fragment(
                2 + 2 * t,
                wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            ));
        }
        let material = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material"),
            entries: &material_entries,
        });
        let vertex_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 5 => Float32x2, 6 => Float32x4, 7 => Float32x4];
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
        /// How a pipeline draws.
        #[derive(Clone, Copy)]
        enum Kind {
            Opaque,
            Blend,
            Shadow,
            /// Behind everything: no depth test, no depth written.
            Backdrop,
        }
        let pipeline = |label,
                        layouts: &[Option<&wgpu::BindGroupLayout>],
                        vs,
                        fs: Option<&str>,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology,
                        kind: Kind| {
            let layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            let blend = matches!(kind, Kind::Blend);
            let shadow = matches!(kind, Kind::Shadow);
            let backdrop = matches!(kind, Kind::Backdrop);
            let targets = [Some(wgpu::ColorTargetState {
                format,
                blend: blend.then_some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })];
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
                    // Blended surfaces hide nothing behind them.
                    depth_write_enabled: Some(!blend && !backdrop),
                    depth_compare: Some(if backdrop {
                        wgpu::CompareFunction::Always
                    } else {
                        wgpu::CompareFunction::LessEqual
                    }),
                    stencil: Default::default(),
                    // The sun's depths a little further away, more so on slopes: no acne.
                    bias: if shadow {
                        wgpu::DepthBiasState {
                            constant: 2,
                            slope_scale: 2.0,
                            clamp: 0.0,
                        }
                    } else {
                        Default::default()
                    },
                }),
                multisample: wgpu::MultisampleState {
                    count: if shadow { 1 } else { SAMPLES },
                    ..Default::default()
                },
                fragment: fs.map(|fs| wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let tri = wgpu::PrimitiveTopology::TriangleList;
        let lit_layouts = [Some(&frame), Some(&material)];
        let lit = Lit {
            opaque: pipeline(
                "lit",
                &lit_layouts,
                "vs_main",
                Some("fs_main"),
                &mesh_buffers,
                tri,
                Kind::Opaque,
            ),
            blend: pipeline(
                "lit blend",
                &lit_layouts,
                "vs_main",
                Some("fs_main"),
                &mesh_buffers,
                tri,
                Kind::Blend,
            ),
            flat: pipeline(
                "flat",
                &lit_layouts,
                "vs_flat",
                Some("fs_flat"),
                &mesh_buffers,
                tri,
                Kind::Opaque,
            ),
        };
        let shadow = pipeline(
            "shadow",
            &[Some(&shadow_frame)],
            "vs_shadow",
            None,
            &mesh_buffers,
            tri,
            Kind::Shadow,
        );
        let sky = pipeline(
            "sky",
            &[Some(&frame)],
            "vs_sky",
            Some("fs_sky"),
            &[],
            tri,
            Kind::Backdrop,
        );
        let lines = pipeline(
            "lines",
            &[Some(&frame)],
            "vs_line",
            Some("fs_line"),
            &line_buffers,
            wgpu::PrimitiveTopology::LineList,
            Kind::Opaque,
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
            let layouts = [Some(&frame), Some(&material), Some(&skin)];
            let lit = Lit {
                opaque: pipeline(
                    "skinned",
                    &layouts,
                    "vs_skinned",
                    Some("fs_main"),
                    &mesh_buffers,
                    tri,
                    Kind::Opaque,
                ),
                blend: pipeline(
                    "skinned blend",
                    &layouts,
                    "vs_skinned",
                    Some("fs_main"),
                    &mesh_buffers,
                    tri,
                    Kind::Blend,
                ),
                flat: pipeline(
                    "skinned flat",
                    &layouts,
                    "vs_skinned_flat",
                    Some("fs_flat"),
                    &mesh_buffers,
                    tri,
                    Kind::Opaque,
                ),
            };
            let shadow = pipeline(
                "skinned shadow",
                &[Some(&shadow_frame), Some(&empty), Some(&skin)],
                "vs_shadow_skinned",
                None,
                &mesh_buffers,
                tri,
                Kind::Shadow,
            );
            (lit, shadow, skin)
        });
        Self {
            lit,
            lines,
            sky,
            shadow,
            skinned,
            frame,
            shadow_frame,
            material,
            empty: d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("empty"),
                layout: &empty,
                entries: &[],
            }),
        }
    }
}
