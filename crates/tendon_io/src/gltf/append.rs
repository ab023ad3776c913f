//! A glTF file written back with animations added, everything else kept: the JSON as
//! the file has it (materials, extensions, extras, names), every buffer's and image's
//! bytes unchanged. The result is one GLB: buffers become one binary chunk and images
//! named by URI are carried inside it.

use std::path::Path;

use serde_json::{Value, json};

use super::loader::Loader;
use crate::IoError;

/// What a new channel animates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelPath {
    /// The node's translation (3 values a key).
    Translation,
    /// Its rotation, `x, y, z, w` (4 a key).
    Rotation,
    /// Its scale (3 a key).
    Scale,
}

impl ChannelPath {
    fn name(self) -> &'static str {
        match self {
            ChannelPath::Translation => "translation",
            ChannelPath::Rotation => "rotation",
            ChannelPath::Scale => "scale",
        }
    }

    fn width(self) -> usize {
        match self {
            ChannelPath::Rotation => 4,
            _ => 3,
        }
    }
}

/// A channel of LINEAR keys on one node.
#[derive(Debug, Clone, PartialEq)]
pub struct NewChannel {
    /// The node (an index into the file's nodes).
    pub node: usize,
    /// What it animates.
    pub path: ChannelPath,
    /// Key times, seconds, ascending.
    pub times: Vec<f32>,
    /// The values, `path`'s width per key.
    pub values: Vec<f32>,
}

/// An animation to add.
#[derive(Debug, Clone, PartialEq)]
pub struct NewAnimation {
    /// Its name.
    pub name: String,
    /// Its channels.
    pub channels: Vec<NewChannel>,
}

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// The glTF or GLB file `bytes` (named `file`, its external files in `dir`) as GLB
/// bytes with `animations` added after its own.
pub fn with_animations(
    bytes: &[u8],
    file: &Path,
    dir: Option<&Path>,
    animations: &[NewAnimation],
) -> Result<Vec<u8>, IoError> {
    let l = Loader {
        file: file.to_owned(),
        bytes: bytes.len(),
    };
    let (mut root, blob) = split(&l, bytes)?;
    let mut bin: Vec<u8> = Vec::new();
    // Every buffer's bytes, one after another (8-aligned), and the views moved along.
    let buffers = root
        .get("buffers")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let mut base = Vec::with_capacity(buffers.len());
    for (i, b) in buffers.iter().enumerate() {
        let data = match b.get("uri").and_then(Value::as_str) {
            None => blob
                .ok_or_else(|| l.invalid(format!("buffers[{i}]"), "names no data"))?
                .to_vec(),
            Some(uri) => l.uri(uri, dir, &format!("buffers[{i}]"))?,
        };
        let len = b
            .get("byteLength")
            .and_then(Value::as_u64)
            .map_or(data.len(), |n| n as usize);
        if data.len() < len {
            return Err(l.invalid(
                format!("buffers[{i}]"),
                format!("has {} bytes, byteLength says {len}", data.len()),
            ));
        }
        pad(&mut bin, 8);
        base.push(bin.len());
        bin.extend_from_slice(&data[..len]);
    }
    if let Some(views) = root.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for (i, v) in views.iter_mut().enumerate() {
            let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
            let Some(&at) = base.get(b) else {
                return Err(l.invalid(format!("bufferViews[{i}].buffer"), "out of range"));
            };
            let off = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
            v["buffer"] = json!(0);
            v["byteOffset"] = json!(at + off);
        }
    }
    // Images named by URI: their bytes in the chunk, through a view of their own.
    let mut images = root
        .get("images")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    for (i, img) in images.iter_mut().enumerate() {
        let Some(uri) = img.get("uri").and_then(Value::as_str).map(str::to_owned) else {
            continue;
        };
        let data = l.uri(&uri, dir, &format!("images[{i}]"))?;
        let mime = mime_of(&uri, &data);
        let view = push_view(&mut root, &mut bin, &data);
        let o = img.as_object_mut().expect("an image is an object");
        o.remove("uri");
        o.insert("bufferView".into(), json!(view));
        o.insert("mimeType".into(), json!(mime));
    }
    if !images.is_empty() {
        root["images"] = Value::Array(images);
    }
    for a in animations {
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        for (k, c) in a.channels.iter().enumerate() {
            let w = c.path.width();
            if c.values.len() != c.times.len() * w || c.times.is_empty() {
                return Err(l.invalid(
                    format!("new animation '{}' channel {k}", a.name),
                    format!("{} keys, {} values", c.times.len(), c.values.len()),
                ));
            }
            let (lo, hi) = c
                .times
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), &t| (a.min(t), b.max(t)));
            let input = push_accessor(&mut root, &mut bin, &c.times, "SCALAR", Some((lo, hi)));
            let ty = if w == 4 { "VEC4" } else { "VEC3" };
            let output = push_accessor(&mut root, &mut bin, &c.values, ty, None);
            samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
            channels.push(json!({
                "sampler": k,
                "target": { "node": c.node, "path": c.path.name() }
            }));
        }
        array(&mut root, "animations").push(json!({
            "name": a.name,
            "samplers": samplers,
            "channels": channels,
        }));
    }
    pad(&mut bin, 4);
    root["buffers"] = if bin.is_empty() {
        json!([])
    } else {
        json!([{ "byteLength": bin.len() }])
    };
    Ok(glb(&root, &bin))
}

/// The JSON of a glTF or GLB file and its binary chunk.
fn split<'a>(l: &Loader, bytes: &'a [u8]) -> Result<(Value, Option<&'a [u8]>), IoError> {
    let parse = |text: &[u8]| {
        serde_json::from_slice::<Value>(text).map_err(|e| IoError::Parse {
            file: l.file.clone(),
            format: "glTF",
            message: e.to_string(),
        })
    };
    if bytes.len() < 12 || &bytes[..4] != GLB_MAGIC {
        return Ok((parse(bytes)?, None));
    }
    let word = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let bad = |why: &str| IoError::Parse {
        file: l.file.clone(),
        format: "GLB",
        message: why.to_owned(),
    };
    let mut at = 12;
    let (mut json_chunk, mut bin) = (None, None);
    while let (Some(len), Some(kind)) = (word(at), word(at + 4)) {
        let chunk = bytes
            .get(at + 8..at + 8 + len)
            .ok_or_else(|| bad("a chunk runs past the end"))?;
        match kind as u32 {
            CHUNK_JSON if json_chunk.is_none() => json_chunk = Some(chunk),
            CHUNK_BIN if bin.is_none() => bin = Some(chunk),
            _ => {}
        }
        at += 8 + len;
    }
    let text = json_chunk.ok_or_else(|| bad("no JSON chunk"))?;
    Ok((parse(text)?, bin))
}

fn pad(bin: &mut Vec<u8>, to: usize) {
    while !bin.len().is_multiple_of(to) {
        bin.push(0);
    }
}

/// `root[key]` as an array, made if missing.
fn array<'a>(root: &'a mut Value, key: &str) -> &'a mut Vec<Value> {
    if !root.get(key).is_some_and(Value::is_array) {
        root[key] = json!([]);
    }
    root[key].as_array_mut().expect("just made an array")
}

/// `data` appended to the chunk as a new view; its index.
fn push_view(root: &mut Value, bin: &mut Vec<u8>, data: &[u8]) -> usize {
    pad(bin, 8);
    let view = json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": data.len() });
    bin.extend_from_slice(data);
    let views = array(root, "bufferViews");
    views.push(view);
    views.len() - 1
}

/// Floats appended as an accessor of `ty` (`min`/`max` for a scalar input); its index.
fn push_accessor(
    root: &mut Value,
    bin: &mut Vec<u8>,
    values: &[f32],
    ty: &str,
    range: Option<(f32, f32)>,
) -> usize {
    let width = match ty {
        "VEC4" => 4,
        "VEC3" => 3,
        _ => 1,
    };
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let view = push_view(root, bin, &bytes);
    let mut a = json!({
        "bufferView": view,
        "componentType": 5126,
        "count": values.len() / width,
        "type": ty,
    });
    if let Some((lo, hi)) = range {
        a["min"] = json!([lo]);
        a["max"] = json!([hi]);
    }
    let accessors = array(root, "accessors");
    accessors.push(a);
    accessors.len() - 1
}

/// An image's MIME type from its bytes (PNG, JPEG), else its name.
fn mime_of(uri: &str, data: &[u8]) -> &'static str {
    if data.starts_with(b"\x89PNG") {
        "image/png"
    } else if data.starts_with(&[0xFF, 0xD8]) {
        "image/jpeg"
    } else if uri.to_ascii_lowercase().ends_with(".png") {
        "image/png"
    } else {
        "image/jpeg"
    }
}

/// The GLB bytes `glb` (as [`with_animations`] writes) as one `.gltf` JSON file, its
/// binary chunk carried as a base64 data URI.
pub fn glb_to_embedded_gltf(glb: &[u8], file: &Path) -> Result<Vec<u8>, IoError> {
    use base64::Engine;
    let l = Loader {
        file: file.to_owned(),
        bytes: glb.len(),
    };
    let (mut root, blob) = split(&l, glb)?;
    if let Some(bin) = blob.filter(|b| !b.is_empty()) {
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(bin)
        );
        root["buffers"] = json!([{ "byteLength": bin.len(), "uri": uri }]);
    }
    Ok(serde_json::to_vec(&root).expect("a JSON value serialises"))
}

/// A GLB of `root` and `bin`.
fn glb(root: &Value, bin: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_vec(root).expect("a JSON value serialises");
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(GLB_MAGIC);
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&text);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(bin);
    }
    out
}
