//! glTF export of an evaluated animation: skinned meshes with their joints (and morph
//! weights) animated frame by frame (LINEAR keys at every frame, so players reproduce the
//! frames exactly), rigid meshes where they stand, and particles as one point cloud per
//! frame, shown only at its frame.

use glam::{Mat4, Vec3};
use serde_json::{Value, json};

/// A skinned mesh and its joints over the baked frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BakedSkin {
    /// Mesh name.
    pub name: String,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Parent of each joint within this list (an earlier index), `None` for a root.
    pub parents: Vec<Option<usize>>,
    /// One inverse bind matrix per joint.
    pub inverse_bind: Vec<Mat4>,
    /// Per frame, each joint's world transform.
    pub frames: Vec<Vec<Mat4>>,
    /// Bind positions (mesh space).
    pub positions: Vec<Vec3>,
    /// Bind normals.
    pub normals: Vec<Vec3>,
    /// Triangles.
    pub indices: Vec<u32>,
    /// Four joint slots per vertex.
    pub joints: Vec<[u16; 4]>,
    /// Four weights per vertex, summing to 1.
    pub weights: Vec<[f32; 4]>,
    /// Morph targets' position deltas, one list per target (empty for a target without
    /// them; padded with zeros or cut to the vertex count when written).
    pub morph_positions: Vec<Vec<Vec3>>,
    /// Morph targets' normal deltas, one list per target (empty for none).
    pub morph_normals: Vec<Vec<Vec3>>,
    /// Per frame, one morph weight per target (missing weights are written as 0).
    pub morph_weights: Vec<Vec<f32>>,
    /// How it looks, where it has a material: written with it, so a baked textured
    /// character is still textured.
    pub look: Option<Look>,
}

/// A mesh's look: its material, the images its textures name, and the per-vertex
/// attributes they read.
#[derive(Debug, Clone, PartialEq)]
pub struct Look {
    /// The material.
    pub material: std::sync::Arc<crate::gltf::Material>,
    /// The file's images, as the material's texture references index them.
    pub images: std::sync::Arc<[Option<crate::gltf::Image>]>,
    /// TEXCOORD_0 per vertex (written where there is one per vertex).
    pub uvs: std::sync::Arc<[glam::Vec2]>,
    /// COLOR_0 per vertex, linear RGBA (written where there is one per vertex).
    pub colors: std::sync::Arc<[[f32; 4]]>,
}

impl BakedSkin {
    /// How many morph targets the mesh has.
    pub fn morph_targets(&self) -> usize {
        self.morph_positions.len().max(self.morph_normals.len())
    }
}

/// A rigid mesh placed once.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BakedMesh {
    /// Name.
    pub name: String,
    /// World transform.
    pub world: Mat4,
    /// Positions, local.
    pub positions: Vec<Vec3>,
    /// Triangles.
    pub indices: Vec<u32>,
}

/// Everything to write.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Bake {
    /// Frames per second of the samples.
    pub fps: f32,
    /// Number of frames.
    pub frames: usize,
    /// Skinned meshes.
    pub skins: Vec<BakedSkin>,
    /// Rigid meshes.
    pub meshes: Vec<BakedMesh>,
    /// Per frame, every particle's position (empty for scenes without particles).
    pub particles: Vec<Vec<Vec3>>,
}

/// Accumulates the binary buffer and the JSON arrays that index into it.
#[derive(Default)]
struct Writer {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Writer {
    fn push(
        &mut self,
        bytes: &[u8],
        ty: &str,
        component: u32,
        count: usize,
        extra: Value,
    ) -> usize {
        let view = self.view(bytes);
        let mut a = json!({
            "bufferView": view,
            "componentType": component,
            "count": count,
            "type": ty,
        });
        if let (Some(a), Some(e)) = (a.as_object_mut(), extra.as_object()) {
            a.extend(e.clone());
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats(&mut self, data: &[f32], ty: &str, width: usize, bounds: bool) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let extra = if bounds && width > 0 && !data.is_empty() {
            let mut min = vec![f32::MAX; width];
            let mut max = vec![f32::MIN; width];
            for c in data.chunks_exact(width) {
                for i in 0..width {
                    min[i] = min[i].min(c[i]);
                    max[i] = max[i].max(c[i]);
                }
            }
            json!({"min": min, "max": max})
        } else {
            json!({})
        };
        self.push(&bytes, ty, 5126, data.len() / width.max(1), extra)
    }

    fn vec3s(&mut self, v: &[Vec3], bounds: bool) -> usize {
        let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
        self.floats(&flat, "VEC3", 3, bounds)
    }

    /// Raw bytes as a view of their own (an image); its index.
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    fn indices(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.push(&bytes, "SCALAR", 5125, i.len(), json!({}))
    }
}

/// Materials, textures, samplers and images written once each, however many meshes
/// share them.
#[derive(Default)]
struct Looks {
    materials: Vec<Value>,
    textures: Vec<Value>,
    samplers: Vec<Value>,
    images: Vec<Value>,
    /// Written materials by the address of what they were written from.
    material_of: std::collections::HashMap<*const crate::gltf::Material, usize>,
    /// Written textures by image (the address of its pixels) and sampler.
    texture_of: std::collections::HashMap<(*const Vec<u8>, crate::gltf::Sampler), usize>,
    image_of: std::collections::HashMap<*const Vec<u8>, usize>,
    sampler_of: std::collections::HashMap<crate::gltf::Sampler, usize>,
}

impl Looks {
    /// The material's index, written with its textures on first use.
    fn material(&mut self, w: &mut Writer, look: &Look) -> usize {
        use crate::gltf::AlphaMode;
        let key = std::sync::Arc::as_ptr(&look.material);
        if let Some(&m) = self.material_of.get(&key) {
            return m;
        }
        let m = &*look.material;
        let mut tex = |t: &Option<crate::gltf::TextureRef>| {
            t.and_then(|t| Some(self.texture(w, look.images.get(t.image)?.as_ref()?, t.sampler)))
        };
        let mut pbr = json!({
            "baseColorFactor": m.base_color,
            "metallicFactor": m.metallic,
            "roughnessFactor": m.roughness,
        });
        if let Some(i) = tex(&m.base_color_texture) {
            pbr["baseColorTexture"] = json!({ "index": i });
        }
        if let Some(i) = tex(&m.metallic_roughness_texture) {
            pbr["metallicRoughnessTexture"] = json!({ "index": i });
        }
        let mut mat = json!({
            "name": m.name,
            "pbrMetallicRoughness": pbr,
            "emissiveFactor": m.emissive,
            "doubleSided": m.double_sided,
        });
        if let Some(i) = tex(&m.normal_texture) {
            mat["normalTexture"] = json!({ "index": i, "scale": m.normal_scale });
        }
        if let Some(i) = tex(&m.occlusion_texture) {
            mat["occlusionTexture"] = json!({ "index": i, "strength": m.occlusion_strength });
        }
        if let Some(i) = tex(&m.emissive_texture) {
            mat["emissiveTexture"] = json!({ "index": i });
        }
        match m.alpha {
            AlphaMode::Opaque => mat["alphaMode"] = json!("OPAQUE"),
            AlphaMode::Mask(cut) => {
                mat["alphaMode"] = json!("MASK");
                mat["alphaCutoff"] = json!(cut);
            }
            AlphaMode::Blend => mat["alphaMode"] = json!("BLEND"),
        }
        self.materials.push(mat);
        let i = self.materials.len() - 1;
        self.material_of.insert(key, i);
        i
    }

    /// A texture of `image` sampled by `sampler`: the image PNG-encoded once (the same
    /// pixels as decoded), the sampler written once.
    fn texture(
        &mut self,
        w: &mut Writer,
        image: &crate::gltf::Image,
        sampler: crate::gltf::Sampler,
    ) -> usize {
        use crate::gltf::Wrap;
        let pixels = std::sync::Arc::as_ptr(&image.rgba);
        if let Some(&t) = self.texture_of.get(&(pixels, sampler)) {
            return t;
        }
        let source = match self.image_of.get(&pixels) {
            Some(&i) => i,
            None => {
                let mut png = Vec::new();
                let encoded = image::codecs::png::PngEncoder::new(&mut png);
                let ok = image::ImageEncoder::write_image(
                    encoded,
                    &image.rgba,
                    image.width,
                    image.height,
                    image::ExtendedColorType::Rgba8,
                )
                .is_ok();
                if !ok {
                    png.clear();
                }
                let view = w.view(&png);
                self.images
                    .push(json!({ "bufferView": view, "mimeType": "image/png" }));
                let i = self.images.len() - 1;
                self.image_of.insert(pixels, i);
                i
            }
        };
        let sampler_index = *self.sampler_of.entry(sampler).or_insert_with(|| {
            let wrap = |m: Wrap| match m {
                Wrap::Repeat => 10497,
                Wrap::ClampToEdge => 33071,
                Wrap::MirroredRepeat => 33648,
            };
            let min = match (sampler.min_nearest, sampler.mipmaps) {
                (true, false) => 9728,
                (false, false) => 9729,
                (true, true) => 9986,
                (false, true) => 9987,
            };
            self.samplers.push(json!({
                "wrapS": wrap(sampler.wrap_u),
                "wrapT": wrap(sampler.wrap_v),
                "magFilter": if sampler.mag_nearest { 9728 } else { 9729 },
                "minFilter": min,
            }));
            self.samplers.len() - 1
        });
        self.textures
            .push(json!({ "sampler": sampler_index, "source": source }));
        let t = self.textures.len() - 1;
        self.texture_of.insert((pixels, sampler), t);
        t
    }
}

/// The bake as a binary glTF (`.glb`).
pub fn to_glb(bake: &Bake) -> Vec<u8> {
    let mut w = Writer::default();
    let mut looks = Looks::default();
    let mut nodes: Vec<Value> = Vec::new();
    let mut meshes: Vec<Value> = Vec::new();
    let mut skins: Vec<Value> = Vec::new();
    let mut roots: Vec<usize> = Vec::new();
    let mut samplers: Vec<Value> = Vec::new();
    let mut channels: Vec<Value> = Vec::new();
    let times: Vec<f32> = (0..bake.frames).map(|f| f as f32 / bake.fps).collect();
    let time_acc = (!times.is_empty()).then(|| w.floats(&times, "SCALAR", 1, true));

    let animate = |w: &mut Writer,
                   node: usize,
                   locals: &[Mat4],
                   samplers: &mut Vec<Value>,
                   channels: &mut Vec<Value>| {
        let Some(input) = time_acc else { return };
        let (mut t, mut r, mut s) = (Vec::new(), Vec::new(), Vec::new());
        for m in locals {
            let (sc, q, tr) = m.to_scale_rotation_translation();
            t.extend(tr.to_array());
            r.extend(q.normalize().to_array());
            s.extend(sc.to_array());
        }
        for (path, data, ty, width) in [
            ("translation", t, "VEC3", 3),
            ("rotation", r, "VEC4", 4),
            ("scale", s, "VEC3", 3),
        ] {
            let output = w.floats(&data, ty, width, false);
            samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
            channels.push(
                json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": path}}),
            );
        }
    };

    for skin in &bake.skins {
        let first = nodes.len();
        let n = skin.joint_names.len();
        let local_at = |frame: &[Mat4], j: usize| match skin.parents.get(j).copied().flatten() {
            Some(p) => frame[p].inverse() * frame[j],
            None => frame[j],
        };
        for j in 0..n {
            let locals: Vec<Mat4> = skin.frames.iter().map(|f| local_at(f, j)).collect();
            // Animated nodes take TRS, not a matrix; the first frame is the rest pose.
            let (s, r, t) = locals
                .first()
                .copied()
                .unwrap_or_default()
                .to_scale_rotation_translation();
            let mut node = json!({
                "name": skin.joint_names[j],
                "translation": t.to_array(), "rotation": r.normalize().to_array(), "scale": s.to_array(),
            });
            let children: Vec<usize> = (0..n)
                .filter(|&c| skin.parents[c] == Some(j))
                .map(|c| first + c)
                .collect();
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            nodes.push(node);
            if skin.parents[j].is_none() {
                roots.push(first + j);
            }
            animate(&mut w, first + j, &locals, &mut samplers, &mut channels);
        }
        let ibm: Vec<f32> = skin
            .inverse_bind
            .iter()
            .flat_map(|m| m.to_cols_array())
            .collect();
        let ibm = w.floats(&ibm, "MAT4", 16, false);
        skins.push(
            json!({"joints": (first..first + n).collect::<Vec<_>>(), "inverseBindMatrices": ibm}),
        );
        let pos = w.vec3s(&skin.positions, true);
        let nrm = w.vec3s(&skin.normals, false);
        let jb: Vec<u8> = skin
            .joints
            .iter()
            .flat_map(|j| j.iter().flat_map(|x| x.to_le_bytes()))
            .collect();
        let joints = w.push(&jb, "VEC4", 5123, skin.joints.len(), json!({}));
        let wf: Vec<f32> = skin.weights.iter().flat_map(|x| *x).collect();
        let weights = w.floats(&wf, "VEC4", 4, false);
        let idx = w.indices(&skin.indices);
        let mut mesh = json!({"name": skin.name, "primitives": [{
            "attributes": {"POSITION": pos, "NORMAL": nrm, "JOINTS_0": joints, "WEIGHTS_0": weights},
            "indices": idx,
        }]});
        if let Some(look) = &skin.look {
            let n = skin.positions.len();
            let prim = &mut mesh["primitives"][0];
            if look.uvs.len() == n && n > 0 {
                let uv: Vec<f32> = look.uvs.iter().flat_map(|v| v.to_array()).collect();
                prim["attributes"]["TEXCOORD_0"] = json!(w.floats(&uv, "VEC2", 2, false));
            }
            if look.colors.len() == n && n > 0 {
                let c: Vec<f32> = look.colors.iter().flatten().copied().collect();
                prim["attributes"]["COLOR_0"] = json!(w.floats(&c, "VEC4", 4, false));
            }
            prim["material"] = json!(looks.material(&mut w, look));
        }
        let targets = skin.morph_targets();
        // Per frame, one weight per target.
        let weights_at = |frame: usize| -> Vec<f32> {
            let w = skin.morph_weights.get(frame).map_or(&[][..], |w| &w[..]);
            (0..targets)
                .map(|t| w.get(t).copied().filter(|w| w.is_finite()).unwrap_or(0.0))
                .collect()
        };
        if targets > 0 {
            let n = skin.positions.len();
            // Every attribute of a target has one element per vertex.
            let fit = |d: Option<&Vec<Vec3>>| -> Vec<Vec3> {
                let d = d.map_or(&[][..], |d| &d[..]);
                let mut v: Vec<Vec3> = d.iter().take(n).copied().collect();
                v.resize(n, Vec3::ZERO);
                v
            };
            let list: Vec<Value> = (0..targets)
                .map(|t| {
                    let p = w.vec3s(&fit(skin.morph_positions.get(t)), true);
                    let nr = w.vec3s(&fit(skin.morph_normals.get(t)), false);
                    json!({"POSITION": p, "NORMAL": nr})
                })
                .collect();
            mesh["primitives"][0]["targets"] = json!(list);
            mesh["weights"] = json!(weights_at(0));
        }
        meshes.push(mesh);
        nodes.push(json!({"name": skin.name, "mesh": meshes.len() - 1, "skin": skins.len() - 1}));
        let node = nodes.len() - 1;
        roots.push(node);
        if let (true, Some(input)) = (targets > 0, time_acc) {
            let data: Vec<f32> = (0..bake.frames).flat_map(weights_at).collect();
            let output = w.floats(&data, "SCALAR", 1, false);
            samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
            channels.push(
                json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": "weights"}}),
            );
        }
    }
    for m in &bake.meshes {
        let pos = w.vec3s(&m.positions, true);
        let idx = w.indices(&m.indices);
        meshes.push(json!({"name": m.name, "primitives": [{"attributes": {"POSITION": pos}, "indices": idx}]}));
        nodes.push(
            json!({"name": m.name, "mesh": meshes.len() - 1, "matrix": m.world.to_cols_array()}),
        );
        roots.push(nodes.len() - 1);
    }
    for (f, points) in bake.particles.iter().enumerate() {
        if points.is_empty() {
            continue;
        }
        let pos = w.vec3s(points, true);
        meshes.push(json!({"name": format!("particles {f}"), "primitives": [{"attributes": {"POSITION": pos}, "mode": 0}]}));
        nodes.push(json!({"name": format!("particles {f}"), "mesh": meshes.len() - 1, "scale": [0.0, 0.0, 0.0]}));
        let node = nodes.len() - 1;
        roots.push(node);
        // Shown (scale 1) from its frame until the next, hidden (scale 0) otherwise.
        let t = f as f32 / bake.fps;
        let mut keys: Vec<(f32, f32)> = Vec::new();
        if f > 0 {
            keys.push((0.0, 0.0));
        }
        keys.push((t, 1.0));
        if f + 1 < bake.frames {
            keys.push(((f + 1) as f32 / bake.fps, 0.0));
        }
        let input = w.floats(
            &keys.iter().map(|k| k.0).collect::<Vec<_>>(),
            "SCALAR",
            1,
            true,
        );
        let out: Vec<f32> = keys.iter().flat_map(|k| [k.1; 3]).collect();
        let output = w.floats(&out, "VEC3", 3, false);
        samplers.push(json!({"input": input, "output": output, "interpolation": "STEP"}));
        channels.push(
            json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": "scale"}}),
        );
    }
    while !w.bin.len().is_multiple_of(4) {
        w.bin.push(0);
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "tendon bake"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": meshes,
        "buffers": [{"byteLength": w.bin.len()}],
        "bufferViews": w.views,
        "accessors": w.accessors,
    });
    if !skins.is_empty() {
        doc["skins"] = json!(skins);
    }
    for (key, list) in [
        ("materials", looks.materials),
        ("textures", looks.textures),
        ("samplers", looks.samplers),
        ("images", looks.images),
    ] {
        if !list.is_empty() {
            doc[key] = json!(list);
        }
    }
    if !channels.is_empty() {
        doc["animations"] = json!([{"name": "bake", "samplers": samplers, "channels": channels}]);
    }
    let mut text = serde_json::to_vec(&doc).unwrap_or_default();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + w.bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&text);
    out.extend((w.bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&w.bin);
    out
}
