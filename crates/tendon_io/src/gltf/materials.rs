//! Materials, their textures' samplers and the images behind them (PNG and JPEG,
//! decoded within a budget told from each header).

use std::path::Path;

use gltf::Document;

use super::loader::{Buffer, Loader};
use super::model::*;

/// A PNG or JPEG file's bytes as an [`Image`] (within the `image` crate's default
/// memory limits, so a header declaring a huge image is refused, not allocated), or why
/// not; `room` is how many decoded RGBA bytes it may take, checked from its header
/// before it is decoded. The format is told by the bytes, not by the file's
/// `mimeType`, which may lie.
fn decode_image(bytes: &[u8], room: usize) -> Result<Image, String> {
    let (format, name) = if bytes.starts_with(b"\x89PNG") {
        (image::ImageFormat::Png, "PNG")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        (image::ImageFormat::Jpeg, "JPEG")
    } else {
        return Err("neither a PNG nor a JPEG image".to_owned());
    };
    let (w, h) = image::ImageReader::with_format(std::io::Cursor::new(bytes), format)
        .into_dimensions()
        .map_err(|e| format!("{name} not decoded: {e}"))?;
    let need = (w as usize).saturating_mul(h as usize).saturating_mul(4);
    if need > room {
        return Err(format!(
            "its {w}×{h} pixels would decode to {need} bytes, past the {room} left of the {} that all of a file's images may take",
            crate::MAX_IMAGE_BYTES
        ));
    }
    let decoded = image::load_from_memory_with_format(bytes, format)
        .map_err(|e| format!("{name} not decoded: {e}"))?
        .to_rgba8();
    Ok(Image {
        width: decoded.width(),
        height: decoded.height(),
        rgba: std::sync::Arc::new(decoded.into_raw()),
    })
}

impl Loader {
    /// Every image decoded; one that cannot be (another format, a broken or missing file) is a
    /// warning and `None`, never a failure to load: its materials keep their factors.
    pub(super) fn images(
        &self,
        doc: &Document,
        buffers: &[Buffer],
        dir: Option<&Path>,
        warnings: &mut Vec<String>,
    ) -> Vec<Option<Image>> {
        let mut used = 0usize;
        doc.images()
            .map(|img| {
                let path = format!("images[{}]", img.index());
                // From the JSON, not `Image::source`, which unwraps a bufferView's
                // `mimeType` and a missing `uri` (found by fuzzing): the format is told
                // by the bytes anyway.
                let json = &doc.as_json().images[img.index()];
                let bytes = match (&json.buffer_view, &json.uri) {
                    (Some(v), _) => doc
                        .views()
                        .nth(v.value())
                        .ok_or_else(|| format!("bufferView {} does not exist", v.value()))
                        .and_then(|view| {
                            buffers
                                .get(view.buffer().index())
                                .and_then(|b| {
                                    b.get(view.offset()..view.offset().checked_add(view.length())?)
                                })
                                .map(<[u8]>::to_vec)
                                .ok_or_else(|| "its buffer view runs past its buffer".to_owned())
                        }),
                    (None, Some(uri)) => self.uri(uri, dir, &path).map_err(|e| e.to_string()),
                    (None, None) => Err("has neither a uri nor a bufferView".to_owned()),
                };
                match bytes.and_then(|b| decode_image(&b, crate::MAX_IMAGE_BYTES - used)) {
                    Ok(image) => {
                        used += image.rgba.len();
                        Some(image)
                    }
                    Err(why) => {
                        warnings.push(format!(
                            "{path}: {why}; its materials use their base colour factor alone"
                        ));
                        None
                    }
                }
            })
            .collect()
    }
}

/// A file's material, its factors clamped to their ranges; a texture on a texture
/// coordinate set other than 0 is read on set 0, with a warning.
pub(super) fn material(m: &gltf::Material, warnings: &mut Vec<String>) -> Material {
    let path = format!("materials[{}]", m.index().unwrap_or(0));
    let mut texture = |what: &str, info: Option<(gltf::Texture, u32)>| {
        let (t, set) = info?;
        if set != 0 {
            warnings.push(format!(
                "{path}.{what}: reads TEXCOORD_{set}; Tendon reads TEXCOORD_0 for it"
            ));
        }
        Some(TextureRef {
            image: t.source().index(),
            sampler: sampler(&t.sampler()),
        })
    };
    let pbr = m.pbr_metallic_roughness();
    let unit = |x: f32| {
        if x.is_finite() {
            x.clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    Material {
        name: m.name().map_or_else(
            || format!("material{}", m.index().unwrap_or(0)),
            str::to_owned,
        ),
        base_color: pbr.base_color_factor().map(unit),
        base_color_texture: texture(
            "baseColorTexture",
            pbr.base_color_texture()
                .map(|t| (t.texture(), t.tex_coord())),
        ),
        metallic: unit(pbr.metallic_factor()),
        roughness: unit(pbr.roughness_factor()),
        metallic_roughness_texture: texture(
            "metallicRoughnessTexture",
            pbr.metallic_roughness_texture()
                .map(|t| (t.texture(), t.tex_coord())),
        ),
        normal_texture: texture(
            "normalTexture",
            m.normal_texture().map(|t| (t.texture(), t.tex_coord())),
        ),
        normal_scale: m
            .normal_texture()
            .map_or(1.0, |t| t.scale())
            .clamp(-16.0, 16.0),
        occlusion_texture: texture(
            "occlusionTexture",
            m.occlusion_texture().map(|t| (t.texture(), t.tex_coord())),
        ),
        occlusion_strength: unit(m.occlusion_texture().map_or(1.0, |t| t.strength())),
        emissive: m.emissive_factor().map(|x| {
            if x.is_finite() {
                x.clamp(0.0, 1e3)
            } else {
                0.0
            }
        }),
        emissive_texture: texture(
            "emissiveTexture",
            m.emissive_texture().map(|t| (t.texture(), t.tex_coord())),
        ),
        alpha: match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => {
                AlphaMode::Mask(unit(m.alpha_cutoff().unwrap_or(0.5)))
            }
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        },
        double_sided: m.double_sided(),
    }
}

/// A glTF sampler's modes.
fn sampler(s: &gltf::texture::Sampler) -> Sampler {
    use gltf::texture::{MagFilter, MinFilter, WrappingMode};
    let wrap = |w: WrappingMode| match w {
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        WrappingMode::Repeat => Wrap::Repeat,
    };
    let min = s.min_filter();
    Sampler {
        wrap_u: wrap(s.wrap_s()),
        wrap_v: wrap(s.wrap_t()),
        mag_nearest: matches!(s.mag_filter(), Some(MagFilter::Nearest)),
        min_nearest: matches!(
            min,
            Some(
                MinFilter::Nearest
                    | MinFilter::NearestMipmapNearest
                    | MinFilter::NearestMipmapLinear
            )
        ),
        mipmaps: !matches!(min, Some(MinFilter::Nearest | MinFilter::Linear)),
    }
}
