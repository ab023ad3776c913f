//! Materials on the GPU: each image uploaded once as a mipmapped texture (sRGB for
//! colour, linear for data), each sampler made once, each material's bind group made
//! once, all shared by every mesh and instance that uses them (a thousand Foxes, one
//! texture), and dropped after [`KEEP_FRAMES`] frames unused.

use std::collections::HashMap;
use std::sync::Arc;

use tendon_ecs::Surface;
use tendon_io::gltf::{AlphaMode, Image, Material, Sampler, TextureRef, Wrap};

use crate::vertex::MaterialUniform;

/// Textures and materials not used for this many frames are dropped.
const KEEP_FRAMES: u64 = 240;

/// Which material a draw uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum MaterialKey {
    /// A dielectric for meshes coloured by their tint alone.
    Plain,
    /// The ground: rough and dark, the tint its colour.
    Ground,
    /// Lit flat whatever the look (overlays).
    Flat,
    /// A file's material: the addresses of the material and the images it indexes,
    /// kept alive by the cache entry so they cannot be reused while cached.
    Surface(usize, usize),
}

struct Cached<T> {
    value: T,
    last_used: u64,
}

/// A material's bind group, and what keeps its key's addresses taken.
struct Group {
    bind: wgpu::BindGroup,
    _material: Option<FileMaterial>,
}

/// A file's material and the images it indexes.
type FileMaterial = (Arc<Material>, Arc<[Option<Image>]>);

/// A texture and the pixels it was made from.
type Uploaded = (wgpu::TextureView, Arc<Vec<u8>>);

/// The materials, textures and samplers of a renderer.
pub(crate) struct Materials {
    /// By the address of the pixels and whether they are sRGB; with the pixels, so the
    /// address stays theirs.
    textures: HashMap<(usize, bool), Cached<Uploaded>>,
    samplers: HashMap<Sampler, wgpu::Sampler>,
    groups: HashMap<MaterialKey, Cached<Group>>,
    white: wgpu::TextureView,
    flat_normal: wgpu::TextureView,
    frame: u64,
}

fn uniform(m: &Material, has_normal_map: bool) -> MaterialUniform {
    let (mode, cutoff) = match m.alpha {
        AlphaMode::Opaque => (0.0, 0.0),
        AlphaMode::Mask(c) => (1.0, c),
        AlphaMode::Blend => (2.0, 0.0),
    };
    MaterialUniform {
        base_color: m.base_color,
        emissive: [
            m.emissive[0],
            m.emissive[1],
            m.emissive[2],
            if has_normal_map { 1.0 } else { 0.0 },
        ],
        pbr: [
            m.metallic,
            m.roughness,
            m.normal_scale,
            m.occlusion_strength,
        ],
        mode: [mode, cutoff, if m.double_sided { 1.0 } else { 0.0 }, 0.0],
    }
}

/// The built-in materials' factors.
fn builtin(key: MaterialKey) -> MaterialUniform {
    let plain = Material {
        metallic: 0.0,
        roughness: 0.55,
        double_sided: true,
        ..Default::default()
    };
    let mut u = uniform(&plain, false);
    match key {
        MaterialKey::Ground => u.pbr[1] = 0.9,
        MaterialKey::Flat => u.mode[3] = 1.0,
        _ => {}
    }
    u
}

fn one_texel(d: &wgpu::Device, q: &wgpu::Queue, rgba: [u8; 4], label: &str) -> wgpu::TextureView {
    upload(
        d,
        q,
        &Image {
            width: 1,
            height: 1,
            rgba: Arc::new(rgba.to_vec()),
        },
        false,
        label,
    )
}

/// `image` as a texture with every mip level (each a box filter of the one above, in
/// linear light for sRGB colour), its largest level the first that fits the device.
fn upload(
    d: &wgpu::Device,
    q: &wgpu::Queue,
    image: &Image,
    srgb: bool,
    label: &str,
) -> wgpu::TextureView {
    let max = d.limits().max_texture_dimension_2d.max(1);
    let mut level = (image.width.max(1), image.height.max(1), image.rgba.to_vec());
    let expected = level.0 as usize * level.1 as usize * 4;
    if level.2.len() != expected {
        // A malformed image: one grey texel rather than a device error.
        level = (1, 1, vec![128, 128, 128, 255]);
    }
    let mut levels = vec![];
    loop {
        let fits = level.0 <= max && level.1 <= max;
        let next = (level.0 > 1 || level.1 > 1).then(|| halve(&level, srgb));
        if fits {
            levels.push(level);
        }
        match next {
            Some(n) => level = n,
            None => break,
        }
    }
    let (w, h) = (levels[0].0, levels[0].1);
    let format = if srgb {
        wgpu::TextureFormat::Rgba8UnormSrgb
    } else {
        wgpu::TextureFormat::Rgba8Unorm
    };
    let texture = d.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (i, (lw, lh, pixels)) in levels.iter().enumerate() {
        q.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: i as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            pixels,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(lw * 4),
                rows_per_image: Some(*lh),
            },
            wgpu::Extent3d {
                width: *lw,
                height: *lh,
                depth_or_array_layers: 1,
            },
        );
    }
    texture.create_view(&Default::default())
}

/// The next mip level: each texel the mean of the (up to) four under it.
fn halve((w, h, px): &(u32, u32, Vec<u8>), srgb: bool) -> (u32, u32, Vec<u8>) {
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let decode = |c: u8| {
        if srgb {
            tendon_io::gltf::srgb_to_linear(c)
        } else {
            f32::from(c) / 255.0
        }
    };
    let encode = |l: f32| {
        let c = if srgb {
            if l <= 0.003_130_8 {
                l * 12.92
            } else {
                1.055 * l.powf(1.0 / 2.4) - 0.055
            }
        } else {
            l
        };
        (c.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    let mut out = Vec::with_capacity(nw as usize * nh as usize * 4);
    for y in 0..nh {
        for x in 0..nw {
            let mut sum = [0f32; 4];
            let mut n = 0.0;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (sx, sy) = ((2 * x + dx).min(w - 1), (2 * y + dy).min(h - 1));
                let i = (sy as usize * *w as usize + sx as usize) * 4;
                for c in 0..3 {
                    sum[c] += decode(px[i + c]);
                }
                sum[3] += f32::from(px[i + 3]) / 255.0;
                n += 1.0;
            }
            out.extend([
                encode(sum[0] / n),
                encode(sum[1] / n),
                encode(sum[2] / n),
                ((sum[3] / n).clamp(0.0, 1.0) * 255.0).round() as u8,
            ]);
        }
    }
    (nw, nh, out)
}

fn address(w: Wrap) -> wgpu::AddressMode {
    match w {
        Wrap::Repeat => wgpu::AddressMode::Repeat,
        Wrap::ClampToEdge => wgpu::AddressMode::ClampToEdge,
        Wrap::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
    }
}

impl Materials {
    pub(crate) fn new(d: &wgpu::Device, q: &wgpu::Queue) -> Self {
        Self {
            textures: HashMap::new(),
            samplers: HashMap::new(),
            groups: HashMap::new(),
            white: one_texel(d, q, [255; 4], "white"),
            flat_normal: one_texel(d, q, [128, 128, 255, 255], "flat normal"),
            frame: 0,
        }
    }

    /// Starts a frame: what the last [`KEEP_FRAMES`] frames did not use is dropped.
    pub(crate) fn begin_frame(&mut self) {
        self.frame += 1;
        let now = self.frame;
        self.textures
            .retain(|_, t| now - t.last_used <= KEEP_FRAMES);
        self.groups.retain(|_, g| now - g.last_used <= KEEP_FRAMES);
    }

    fn sampler(&mut self, d: &wgpu::Device, s: Sampler) -> wgpu::Sampler {
        self.samplers
            .entry(s)
            .or_insert_with(|| {
                let filter = |nearest| {
                    if nearest {
                        wgpu::FilterMode::Nearest
                    } else {
                        wgpu::FilterMode::Linear
                    }
                };
                d.create_sampler(&wgpu::SamplerDescriptor {
                    label: Some("material"),
                    address_mode_u: address(s.wrap_u),
                    address_mode_v: address(s.wrap_v),
                    mag_filter: filter(s.mag_nearest),
                    min_filter: filter(s.min_nearest),
                    mipmap_filter: if s.mipmaps {
                        wgpu::MipmapFilterMode::Linear
                    } else {
                        wgpu::MipmapFilterMode::Nearest
                    },
                    lod_max_clamp: if s.mipmaps { 32.0 } else { 0.0 },
                    ..Default::default()
                })
            })
            .clone()
    }

    /// The texture of `image`, uploaded on first use.
    fn texture(
        &mut self,
        d: &wgpu::Device,
        q: &wgpu::Queue,
        image: &Image,
        srgb: bool,
    ) -> wgpu::TextureView {
        let key = (Arc::as_ptr(&image.rgba) as usize, srgb);
        let now = self.frame;
        let t = self.textures.entry(key).or_insert_with(|| Cached {
            value: (
                upload(d, q, image, srgb, "material texture"),
                image.rgba.clone(),
            ),
            last_used: now,
        });
        t.last_used = now;
        t.value.0.clone()
    }

    /// The key of `key`'s material, its bind group made on first use (built-in keys
    /// only; see [`Materials::surface`] for a file's).
    pub(crate) fn builtin(
        &mut self,
        d: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        key: MaterialKey,
    ) -> MaterialKey {
        let now = self.frame;
        if let Some(g) = self.groups.get_mut(&key) {
            g.last_used = now;
            return key;
        }
        let sampler = self.sampler(d, Sampler::default());
        let white = self.white.clone();
        let normal = self.flat_normal.clone();
        let textures = [
            (white.clone(), sampler.clone()),
            (white.clone(), sampler.clone()),
            (normal, sampler.clone()),
            (white.clone(), sampler.clone()),
            (white, sampler),
        ];
        let bind = bind_group(d, layout, &builtin(key), &textures);
        self.groups.insert(
            key,
            Cached {
                value: Group {
                    bind,
                    _material: None,
                },
                last_used: now,
            },
        );
        key
    }

    /// The key of a file's material, its textures uploaded and bind group made on
    /// first use.
    pub(crate) fn surface(
        &mut self,
        d: &wgpu::Device,
        q: &wgpu::Queue,
        layout: &wgpu::BindGroupLayout,
        s: &Surface,
    ) -> MaterialKey {
        let key = MaterialKey::Surface(
            Arc::as_ptr(&s.material) as usize,
            Arc::as_ptr(&s.images) as *const u8 as usize,
        );
        let now = self.frame;
        if let Some(g) = self.groups.get_mut(&key) {
            g.last_used = now;
            return key;
        }
        let m = &*s.material;
        let (white, flat) = (self.white.clone(), self.flat_normal.clone());
        let mut slot = |t: Option<TextureRef>, srgb: bool, fallback: &wgpu::TextureView| {
            let image = t.and_then(|t| s.images.get(t.image)?.as_ref().map(|i| (i, t.sampler)));
            match image {
                Some((image, sampler)) => {
                    (self.texture(d, q, image, srgb), self.sampler(d, sampler))
                }
                None => (fallback.clone(), self.sampler(d, Sampler::default())),
            }
        };
        let has_normal_map = m
            .normal_texture
            .and_then(|t| s.images.get(t.image)?.as_ref())
            .is_some();
        let textures = [
            slot(m.base_color_texture, true, &white),
            slot(m.metallic_roughness_texture, false, &white),
            slot(m.normal_texture, false, &flat),
            slot(m.occlusion_texture, false, &white),
            slot(m.emissive_texture, true, &white),
        ];
        let bind = bind_group(d, layout, &uniform(m, has_normal_map), &textures);
        self.groups.insert(
            key,
            Cached {
                value: Group {
                    bind,
                    _material: Some((s.material.clone(), s.images.clone())),
                },
                last_used: now,
            },
        );
        key
    }

    /// The bind group of a key this frame made or kept.
    pub(crate) fn bind(&self, key: MaterialKey) -> Option<&wgpu::BindGroup> {
        self.groups.get(&key).map(|g| &g.value.bind)
    }
}

fn bind_group(
    d: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    u: &MaterialUniform,
    textures: &[(wgpu::TextureView, wgpu::Sampler); 5],
) -> wgpu::BindGroup {
    use wgpu::util::DeviceExt;
    let buffer = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("material"),
        contents: bytemuck::bytes_of(u),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let mut entries = vec![wgpu::BindGroupEntry {
        binding: 0,
        resource: buffer.as_entire_binding(),
    }];
    for (i, (view, sampler)) in textures.iter().enumerate() {
        entries.push(wgpu::BindGroupEntry {
            binding: 1 + 2 * i as u32,
            resource: wgpu::BindingResource::TextureView(view),
        });
        entries.push(wgpu::BindGroupEntry {
            binding: 2 + 2 * i as u32,
            resource: wgpu::BindingResource::Sampler(sampler),
        });
    }
    d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("material"),
        layout,
        entries: &entries,
    })
}

#[cfg(test)]
mod tests {
    use super::MaterialKey;
    use crate::camera::Camera;
    use crate::renderer::Renderer;
    use crate::style::Style;
    use tendon_ecs::Headless;
    use tendon_ecs::bevy_transform::components::Transform;

    #[test]
    fn instances_of_one_file_share_one_texture_and_one_material() {
        let Some(r) = Renderer::for_test() else {
            return;
        };
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/Fox.glb");
        let asset = tendon_io::gltf::load(std::path::Path::new(file)).unwrap();
        let template =
            tendon_ecs::load::CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).unwrap();
        let mut app = Headless::new();
        for i in 0..5 {
            template.spawn(
                app.world_mut(),
                Transform::from_xyz(i as f32 * 80.0, 0.0, 0.0),
                0,
            );
        }
        app.tick(0.0);
        let camera = Camera {
            eye: glam::Vec3::new(160.0, 150.0, 500.0),
            target: glam::Vec3::new(160.0, 40.0, 0.0),
            fov_y: 0.8,
        };
        let img = r
            .render(app.world_mut(), &camera, &Style::default(), 64, 32)
            .unwrap();
        assert!(
            img.pixels().any(|p| p[0] > p[2] + 40),
            "the Foxes are drawn"
        );
        let m = r.materials.lock().unwrap();
        assert_eq!(m.textures.len(), 1, "one texture for five Foxes");
        let files = m
            .groups
            .keys()
            .filter(|k| matches!(k, MaterialKey::Surface(..)))
            .count();
        assert_eq!(files, 1, "one material for five Foxes");
    }
}
