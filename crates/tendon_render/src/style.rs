//! What a frame draws and how: [`Style`] (colours, light, skinning, overlays, ground
//! and sky) and its [`Look`].

use glam::Vec3;

use crate::overlay::Overlays;

/// What is drawn and how: colours (linear RGB), light, skinning and overlays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Background (where `sky` is `None`).
    pub background: [f64; 3],
    /// A sky backdrop instead of the plain background: its colours at the horizon and
    /// straight up (linear RGB), darker below the horizon. `tendon render` and the
    /// viewer use [`SKY`].
    pub sky_backdrop: Option<([f32; 3], [f32; 3])>,
    /// Skinned meshes.
    pub skin: [f32; 3],
    /// Rigid meshes.
    pub rigid: [f32; 3],
    /// Particles.
    pub particles: [f32; 3],
    /// How surfaces are shaded.
    pub look: Look,
    /// Direction towards the light (the sun).
    pub light: Vec3,
    /// The flat look's ambient share of the colour (0 to 1).
    pub ambient: f32,
    /// The sun's light, linear RGB (the standard look).
    pub sun: [f32; 3],
    /// The sky's light from above, linear RGB (the standard look; from below, the
    /// ground's colour lit by the sun and sky).
    pub sky: [f32; 3],
    /// Whether the sun casts shadows (the standard look).
    pub shadows: bool,
    /// Skin meshes in the vertex shader from their palettes (where the adapter has
    /// storage buffers in the vertex stage); otherwise the CPU-skinned positions are drawn.
    pub gpu_skinning: bool,
    /// Bones, joints, IK handles, motion paths, grid.
    pub overlays: Overlays,
    /// A ground plane of this colour under the scene (`None`: none): at y = 0, or just
    /// under the lowest point when the scene reaches below it, three times the scene's
    /// size across. `tendon render` and the viewer draw it unless told not to.
    pub ground: Option<[f32; 3]>,
}

/// The ground's colour in `tendon render` and the viewer.
pub const GROUND: [f32; 3] = [0.09, 0.09, 0.1];

/// The sky backdrop of `tendon render` and the viewer: a pale horizon under a deeper
/// blue-grey zenith.
pub const SKY: ([f32; 3], [f32; 3]) = ([0.1, 0.11, 0.13], [0.018, 0.024, 0.04]);

/// How a frame shades surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Look {
    /// glTF metallic-roughness materials (base colour, metallic-roughness, normal,
    /// occlusion and emissive textures; alpha mask and blend; double-sidedness) lit by
    /// the glTF specification's BRDF under a sun with a filtered shadow map and a
    /// sky, then Khronos PBR Neutral tone mapping.
    #[default]
    Standard,
    /// Each mesh in one colour (its material's base colour times its texture's mean),
    /// Lambert plus ambient, no shadows: fast, and simple colours for tests.
    Flat,
}

impl Default for Style {
    fn default() -> Self {
        Self {
            background: [0.02, 0.02, 0.03],
            sky_backdrop: None,
            skin: [0.8, 0.45, 0.3],
            rigid: [0.55, 0.55, 0.55],
            particles: [0.1, 0.35, 1.0],
            look: Look::Standard,
            light: Vec3::new(0.4, 1.0, 0.6),
            ambient: 0.25,
            sun: [2.6, 2.5, 2.3],
            sky: [0.32, 0.36, 0.44],
            shadows: true,
            gpu_skinning: true,
            overlays: Overlays::NONE,
            ground: None,
        }
    }
}
