//! Tendon's wgpu renderer: frames of a Tendon world as images, on any Vulkan, Metal or
//! DX12 adapter, including Mesa's software Vulkan driver (lavapipe) on a machine with no
//! GPU, or into a window's surface (the viewer and editor, `tendon_editor`, draw with
//! [`Renderer::encode`]). It depends on no windowing or UI library.
//!
//! It draws what the world holds after a tick: skinned meshes (skinned in the vertex
//! shader from the joint palette and morph weights, or as the Skin set left them on the
//! CPU), rigid meshes at their transforms, particles as instanced spheres, and the
//! [`Overlays`] an animator needs; depth-tested, 4× MSAA, sRGB. The standard
//! [`Look`] shades glTF metallic-roughness materials (textures, normal maps, alpha
//! masks and blending) under a sun with a shadow map and a sky, tone-mapped; the flat
//! look is Lambert and ambient, without shadows.
//!
//! Where things are, in the order a frame is made:
//!
//! | file | what |
//! |---|---|
//! | `style.rs` | [`Style`] and [`Look`]: what is drawn and how |
//! | `framing.rs` | the bounds of what is drawn, a first view, the [`CameraLeash`] |
//! | `camera.rs` | [`Camera`] and [`Orbit`] |
//! | `draw_list.rs` | the CPU list of draws a world gathers into |
//! | `gather.rs` | the world into a draw list (skinned, rigid, particles, ground) |
//! | `overlay.rs` | [`Overlays`]: bones, joints, IK handles, motion paths, grid |
//! | `gpu_skin.rs` | buffers of meshes skinned in the vertex shader |
//! | `materials.rs` | textures and materials, uploaded once |
//! | `pipelines.rs`, `vertex.rs`, `shader.wgsl` | the pipelines and their vertex layouts |
//! | `passes.rs` | the frame's geometry on the GPU, the scene and overlay passes |
//! | `shadow.rs` | the sun's shadow map and its pass |
//! | `renderer.rs` | [`Renderer`]: the device, a frame's passes in order, images |

#![warn(missing_docs)]

pub use image;
/// The wgpu this renderer draws with (for [`Renderer::device`] and [`Renderer::checked`]).
pub use wgpu;
mod camera;
mod draw_list;
mod error;
mod framing;
mod gather;
mod gpu_skin;
mod materials;
mod overlay;
mod passes;
mod pipelines;
mod renderer;
mod shadow;
mod style;
mod vertex;

pub use camera::{Camera, Orbit};
pub use error::RenderError;
pub use framing::{CameraLeash, bounds, clear_view, first_view, subject_center, view_bounds};
pub use overlay::Overlays;
pub use renderer::{Renderer, adapter_required, device_limits};
pub use style::{GROUND, Look, SKY, Style};
