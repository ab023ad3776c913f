//! The data model of an imported glTF file: nodes, meshes and their primitives,
//! materials, images and samplers, skins and clips, as plain data.

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use tendon_core::skeleton::Transform;
use tendon_core::spline::{QuatSpline, Spline};

/// A node of the hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Name (`node<i>` when unnamed).
    pub name: String,
    /// Parent node, `None` for a root.
    pub parent: Option<usize>,
    /// Children, in file order.
    pub children: Vec<usize>,
    /// Local transform at rest.
    pub rest: Transform,
    /// Mesh drawn at this node.
    pub mesh: Option<usize>,
    /// Skin of that mesh.
    pub skin: Option<usize>,
    /// Morph weights at rest (the node's, else its mesh's).
    pub weights: Vec<f32>,
}

/// One morph target: deltas per vertex (empty when the target has none).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MorphTarget {
    /// Position deltas.
    pub positions: Vec<Vec3>,
    /// Normal deltas.
    pub normals: Vec<Vec3>,
    /// Tangent deltas (`xyz` only: a morph keeps the bitangent's sign).
    pub tangents: Vec<Vec3>,
}

/// A triangle primitive.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Primitive {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Unit normals (computed from the triangles when the file has none).
    pub normals: Vec<Vec3>,
    /// First texture coordinates (empty when absent).
    pub uvs: Vec<Vec2>,
    /// Unit tangents with the bitangent's sign in `w` (`B = w · N × T`), for normal
    /// maps: the file's TANGENT, else MikkTSpace's (what glTF prescribes) where the
    /// material has a normal texture and the primitive has texture coordinates; empty
    /// otherwise.
    pub tangents: Vec<Vec4>,
    /// Vertex colours (COLOR_0), linear RGBA (empty when absent; RGB files get alpha 1).
    pub colors: Vec<[f32; 4]>,
    /// Triangles (`0..n` when the file has no indices).
    pub indices: Vec<u32>,
    /// Influences per vertex in `joints`/`weights`: 0, 4 or 8.
    pub influences: usize,
    /// Joint slots (indices into the skin's joints), `influences` per vertex.
    pub joints: Vec<u16>,
    /// Weights, `influences` per vertex, renormalised to sum to 1.
    pub weights: Vec<f32>,
    /// Morph targets.
    pub targets: Vec<MorphTarget>,
    /// Its material (an index into [`Asset::materials`]; `None`: the default material).
    pub material: Option<usize>,
}

/// A glTF metallic-roughness material: factors, the textures that multiply them, alpha
/// and sidedness. Every factor is clamped to its range when read.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name.
    pub name: String,
    /// Base colour factor, linear RGBA.
    pub base_color: [f32; 4],
    /// The base colour texture (sRGB colour, linear alpha).
    pub base_color_texture: Option<TextureRef>,
    /// Metalness, 0 (dielectric) to 1 (metal).
    pub metallic: f32,
    /// Perceptual roughness, 0 (mirror) to 1.
    pub roughness: f32,
    /// Its blue channel multiplies metalness, its green roughness (linear).
    pub metallic_roughness_texture: Option<TextureRef>,
    /// A tangent-space normal map (linear).
    pub normal_texture: Option<TextureRef>,
    /// Scales the normal map's x and y.
    pub normal_scale: f32,
    /// Ambient occlusion in its red channel (linear).
    pub occlusion_texture: Option<TextureRef>,
    /// How much of the occlusion applies, 0 to 1.
    pub occlusion_strength: f32,
    /// Emitted light, linear RGB.
    pub emissive: [f32; 3],
    /// Multiplies `emissive` (sRGB).
    pub emissive_texture: Option<TextureRef>,
    /// How alpha is used.
    pub alpha: AlphaMode,
    /// Whether back faces are drawn (lit as seen); otherwise they are culled.
    pub double_sided: bool,
}

impl Default for Material {
    /// glTF's default material: white, fully metallic, fully rough, opaque, one-sided.
    fn default() -> Self {
        Self {
            name: String::new(),
            base_color: [1.0; 4],
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            occlusion_texture: None,
            occlusion_strength: 1.0,
            emissive: [0.0; 3],
            emissive_texture: None,
            alpha: AlphaMode::Opaque,
            double_sided: false,
        }
    }
}

/// A material's use of alpha (glTF `alphaMode`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlphaMode {
    /// Alpha is ignored.
    Opaque,
    /// Fully opaque at or above the cutoff, invisible below it.
    Mask(f32),
    /// Blended over what is behind.
    Blend,
}

/// A material's use of a texture: the image, how it is sampled, and which texture
/// coordinates it reads (Tendon reads TEXCOORD_0; a texture on another set warns and
/// reads set 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextureRef {
    /// An index into [`Asset::images`].
    pub image: usize,
    /// Wrap and filter modes.
    pub sampler: Sampler,
}

/// How a texture is sampled (glTF samplers; no sampler is repeat and linear).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Sampler {
    /// Along u.
    pub wrap_u: Wrap,
    /// Along v.
    pub wrap_v: Wrap,
    /// Magnification by nearest texel instead of linear.
    pub mag_nearest: bool,
    /// Minification by nearest texel instead of linear.
    pub min_nearest: bool,
    /// Minification reads mipmaps.
    pub mipmaps: bool,
}

impl Default for Sampler {
    fn default() -> Self {
        Self {
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
            mag_nearest: false,
            min_nearest: false,
            mipmaps: true,
        }
    }
}

/// A texture's wrap mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// Tiles.
    Repeat,
    /// Holds the edge texel.
    ClampToEdge,
    /// Tiles, every other tile mirrored.
    MirroredRepeat,
}

/// A decoded image: 8-bit RGBA rows, top first, shared by whatever uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 4` bytes (sRGB-encoded colour, linear alpha).
    pub rgba: std::sync::Arc<Vec<u8>>,
}

impl Image {
    /// The mean colour, linear RGBA (sRGB decoded before averaging).
    pub fn mean_linear(&self) -> [f32; 4] {
        let mut sum = [0f64; 4];
        let n = (self.rgba.len() / 4).max(1) as f64;
        for px in self.rgba.chunks_exact(4) {
            for c in 0..3 {
                sum[c] += f64::from(srgb_to_linear(px[c]));
            }
            sum[3] += f64::from(px[3]) / 255.0;
        }
        sum.map(|s| (s / n) as f32)
    }
}

/// An 8-bit sRGB channel as linear light.
pub fn srgb_to_linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Name.
    pub name: String,
    /// Triangle primitives (points and lines are skipped).
    pub primitives: Vec<Primitive>,
}

/// A skin.
#[derive(Debug, Clone, PartialEq)]
pub struct Skin {
    /// Name.
    pub name: String,
    /// Joint nodes.
    pub joints: Vec<usize>,
    /// One inverse bind matrix per joint (identity when the file has none).
    pub inverse_bind: Vec<Mat4>,
    /// The skeleton root node, if the file names one.
    pub skeleton: Option<usize>,
}

/// A rotation channel's curve.
#[derive(Debug, Clone, PartialEq)]
pub enum RotationCurve {
    /// STEP or LINEAR (normalised shortest-path slerp).
    Quat(QuatSpline),
    /// CUBICSPLINE: Hermite on the four components, normalised after.
    Cubic(Spline<Vec4>),
}

impl RotationCurve {
    /// The rotation at `time`.
    pub fn at(&self, time: f32) -> Quat {
        match self {
            RotationCurve::Quat(q) => q.at(time),
            RotationCurve::Cubic(s) => Quat::from_vec4(s.at(time)).normalize(),
        }
    }
}

/// What a channel animates.
#[derive(Debug, Clone, PartialEq)]
pub enum Curve {
    /// Translation.
    Translation(Spline<Vec3>),
    /// Rotation.
    Rotation(RotationCurve),
    /// Scale.
    Scale(Spline<Vec3>),
    /// Morph weights, one curve per target.
    Weights(Vec<Spline<f32>>),
}

/// One animated property of one node.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipChannel {
    /// The node.
    pub node: usize,
    /// Its curve.
    pub curve: Curve,
}

/// An animation.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Name (`animation<i>` when unnamed).
    pub name: String,
    /// Channels.
    pub channels: Vec<ClipChannel>,
    /// Last key time over every channel.
    pub duration: f32,
    /// Named markers (`animations[i].extras.markers`: `[{"name": .., "time": ..}]`,
    /// seconds), in time order.
    pub markers: Vec<(String, f32)>,
}

/// A node's animated state at some time.
#[derive(Debug, Clone, PartialEq)]
pub struct NodePose {
    /// Local transform.
    pub local: Transform,
    /// Morph weights.
    pub weights: Vec<f32>,
}

/// A loaded glTF file.
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    /// Every node.
    pub nodes: Vec<Node>,
    /// Root nodes of the displayed scene.
    pub roots: Vec<usize>,
    /// Meshes.
    pub meshes: Vec<Mesh>,
    /// Skins.
    pub skins: Vec<Skin>,
    /// Animations.
    pub clips: Vec<Clip>,
    /// Nodes ordered parents first.
    pub order: Vec<usize>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Images, decoded (`None` where one could not be: a warning says why).
    pub images: Vec<Option<Image>>,
    /// What loaded in a reduced form, one line each (influences past the eighth, an
    /// image that could not be decoded).
    pub warnings: Vec<String>,
}
