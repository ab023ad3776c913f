//! The vertex, instance and uniform layouts the shaders read.

use glam::Vec3;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Vertex {
    pub(crate) position: [f32; 3],
    pub(crate) normal: [f32; 3],
    /// Texture coordinates (0 without any).
    pub(crate) uv: [f32; 2],
    /// Vertex colour, linear RGBA (white without any).
    pub(crate) color: [f32; 4],
    /// Unit tangent, the bitangent's sign in `w` (all zero without one).
    pub(crate) tangent: [f32; 4],
}

impl Vertex {
    /// A vertex without texture coordinates or colour.
    pub(crate) fn plain(position: Vec3, normal: Vec3) -> Self {
        Self {
            position: position.to_array(),
            normal: normal.to_array(),
            uv: [0.0; 2],
            color: [1.0; 4],
            tangent: [0.0; 4],
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Instance {
    pub(crate) offset: [f32; 3],
    pub(crate) scale: f32,
    pub(crate) color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct LineVertex {
    pub(crate) position: [f32; 3],
    pub(crate) color: [f32; 4],
}

impl LineVertex {
    pub(crate) fn new(p: Vec3, color: [f32; 4]) -> Self {
        Self {
            position: p.to_array(),
            color,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct FrameUniform {
    pub(crate) view_proj: [f32; 16],
    /// World to the sun's shadow map clip space.
    pub(crate) light_view_proj: [f32; 16],
    /// Towards the sun, world space; w: 1 where the shadow map is drawn.
    pub(crate) light_dir: [f32; 4],
    /// The flat look's ambient share (rgb); w: a shadow-map texel, metres.
    pub(crate) ambient: [f32; 4],
    /// The sun's linear colour times its intensity; w: 1 for the flat look.
    pub(crate) sun: [f32; 4],
    /// Ambient light from the sky (above) and the ground (below), linear.
    pub(crate) sky: [f32; 4],
    pub(crate) ground: [f32; 4],
    /// The eye, world space; w: one shadow-map texel in its uv units.
    pub(crate) eye: [f32; 4],
    /// Clip space back to world space, for the sky's view rays.
    pub(crate) inverse_view_proj: [f32; 16],
    /// The sky backdrop's colour at the horizon and straight up (linear).
    pub(crate) horizon: [f32; 4],
    pub(crate) zenith: [f32; 4],
}

/// A material's factors as the fragment shader reads them.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MaterialUniform {
    pub(crate) base_color: [f32; 4],
    /// Emitted light (rgb); w: 1 with a normal map.
    pub(crate) emissive: [f32; 4],
    /// Metallic, roughness, normal scale, occlusion strength.
    pub(crate) pbr: [f32; 4],
    /// Alpha mode (0 opaque, 1 mask, 2 blend), cutoff, double-sided (1), flat (1: lit
    /// as the flat look, unshadowed, whatever the frame's look).
    pub(crate) mode: [f32; 4],
}
