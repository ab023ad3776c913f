//! Validation of a glTF file and construction of the [`Asset`]: every index, count,
//! stride and offset is checked against the bytes behind it before anything is read.

use std::path::{Component, Path, PathBuf};

use base64::Engine;
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::Document;
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::util::{MorphTargetWeights, ReadOutputs};
use gltf::animation::{Interpolation as GltfInterpolation, Property};
use tendon_core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline};

use super::*;
use crate::{IoError, MAX_BUFFER_BYTES, MAX_IMPLICIT_ELEMENTS};

/// Loads glTF or GLB bytes. `file` names them in errors; `dir` is where external
/// buffers live (`None` refuses them).
pub fn from_slice(bytes: &[u8], file: &Path, dir: Option<&Path>) -> Result<Asset, IoError> {
    let l = Loader {
        file: file.to_owned(),
        bytes: bytes.len(),
    };
    let parse = |e: gltf::Error| IoError::Parse {
        format: "glTF",
        file: l.file.clone(),
        message: match &e {
            gltf::Error::Validation(problems) => validation_summary(problems),
            _ => e.to_string(),
        },
    };
    let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(parse)?;
    let root = raw.document.into_json();
    // References the `gltf` crate's validation follows without checking (found by
    // fuzzing): they must be in range before it runs.
    l.precheck(&root)?;
    let document = Document::from_json(root).map_err(parse)?;
    let buffers = l.buffers(&document, raw.blob.as_deref(), dir)?;
    l.check_accessors(&document, &buffers)?;
    l.check_types(&document)?;
    l.asset(&document, &buffers, dir)
}

struct Loader {
    file: PathBuf,
    /// The file's size: with its buffers', what bounds the elements it may declare
    /// without data.
    bytes: usize,
}

/// Elements per byte of the file that its accessors without buffer views may declare
/// in all (a sparse morph target's zeros cost 12 bytes an element, not one).
const IMPLICIT_ELEMENTS_PER_BYTE: usize = 64;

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

/// Influence sets (`JOINTS_n`/`WEIGHTS_n`) read from a primitive: 32 influences.
const MAX_INFLUENCE_SETS: usize = 8;

/// Influences per vertex a primitive keeps (what skinning packs): a vertex with more
/// keeps its largest, renormalised.
const MAX_INFLUENCES: usize = 8;

/// Validation problems listed in a message: the first ones, then how many more (a file
/// with a million bad references gets one short line, not 40 MB of them).
const LISTED_PROBLEMS: usize = 10;

fn validation_summary(problems: &[(gltf::json::Path, gltf::json::validation::Error)]) -> String {
    let mut text = String::from("invalid glTF: ");
    for (i, (path, problem)) in problems.iter().take(LISTED_PROBLEMS).enumerate() {
        if i > 0 {
            text.push_str("; ");
        }
        text.push_str(&format!("{path}: {problem}"));
    }
    if problems.len() > LISTED_PROBLEMS {
        text.push_str(&format!(" (and {} more)", problems.len() - LISTED_PROBLEMS));
    }
    text
}

/// Most markers one animation may name (a bound on what a file can make the player
/// scan per tick).
const MAX_MARKERS: usize = 4096;

/// Bytes that all meshes, skins and animations together may decode to per byte of the
/// file and its buffers; see `Loader::check_decoded`.
const DECODED_BYTES_PER_BYTE: usize = 64;

impl Loader {
    /// An animation's markers from its extras: `{"markers": [{"name": .., "time": ..}]}`.
    /// Other extras are ignored; a malformed markers list is an error naming its place.
    fn markers(&self, a: &gltf::Animation) -> Result<Vec<(String, f32)>, IoError> {
        let Some(raw) = a.extras() else {
            return Ok(Vec::new());
        };
        let base = format!("animations[{}].extras", a.index());
        let value: serde_json::Value = serde_json::from_str(raw.get())
            .map_err(|e| self.invalid(&base, format!("is not JSON: {e}")))?;
        let Some(list) = value.get("markers") else {
            return Ok(Vec::new());
        };
        let list = list
            .as_array()
            .ok_or_else(|| self.invalid(format!("{base}.markers"), "is not an array"))?;
        if list.len() > MAX_MARKERS {
            return Err(self.invalid(
                format!("{base}.markers"),
                format!("{} markers, more than {MAX_MARKERS}", list.len()),
            ));
        }
        let mut out = Vec::with_capacity(list.len());
        for (i, m) in list.iter().enumerate() {
            let at = format!("{base}.markers[{i}]");
            let name = m
                .get("name")
                .and_then(|n| n.as_str())
                .ok_or_else(|| self.invalid(format!("{at}.name"), "is not a string"))?;
            let time = m
                .get("time")
                .and_then(|t| t.as_f64())
                .map(|t| t as f32)
                .filter(|t| t.is_finite() && *t >= 0.0)
                .ok_or_else(|| {
                    self.invalid(
                        format!("{at}.time"),
                        "is not a finite number of seconds >= 0",
                    )
                })?;
            out.push((name.to_owned(), time));
        }
        out.sort_by(|a, b| a.1.total_cmp(&b.1));
        Ok(out)
    }
}

/// The element size of an accessor in bytes.
fn element_size(a: &gltf::Accessor) -> usize {
    a.size()
}

impl Loader {
    fn invalid(&self, path: impl Into<String>, message: impl Into<String>) -> IoError {
        IoError::Invalid {
            file: self.file.clone(),
            path: path.into(),
            message: message.into(),
        }
    }

    /// Indices that `gltf`'s own validation (or its accessors) would follow unchecked.
    fn precheck(&self, root: &gltf::json::Root) -> Result<(), IoError> {
        for (m, mesh) in root.meshes.iter().enumerate() {
            for (p, prim) in mesh.primitives.iter().enumerate() {
                for (sem, index) in &prim.attributes {
                    if matches!(sem, gltf::json::validation::Checked::Invalid) {
                        return Err(self.invalid(
                            format!("meshes[{m}].primitives[{p}].attributes"),
                            "has an attribute name glTF does not define",
                        ));
                    }
                    if index.value() >= root.accessors.len() {
                        let name = match sem {
                            gltf::json::validation::Checked::Valid(s) => s.to_string(),
                            gltf::json::validation::Checked::Invalid => "(unknown)".to_owned(),
                        };
                        return Err(self.invalid(
                            format!("meshes[{m}].primitives[{p}].attributes.{name}"),
                            format!("accessor {} does not exist", index.value()),
                        ));
                    }
                }
            }
        }
        for (a, anim) in root.animations.iter().enumerate() {
            for (c, ch) in anim.channels.iter().enumerate() {
                if matches!(ch.target.path, gltf::json::validation::Checked::Invalid) {
                    return Err(self.invalid(
                        format!("animations[{a}].channels[{c}].target.path"),
                        "is not translation, rotation, scale or weights",
                    ));
                }
                if ch.target.node.value() >= root.nodes.len() {
                    return Err(self.invalid(
                        format!("animations[{a}].channels[{c}].target.node"),
                        format!("node {} does not exist", ch.target.node.value()),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every buffer's bytes, checked against its declared length. Buffers with the
    /// same source (the GLB chunk, a URI) share one read of it: a file naming one
    /// 1 GiB file from a thousand buffers reads it once, not into a terabyte.
    fn buffers(
        &self,
        doc: &Document,
        blob: Option<&[u8]>,
        dir: Option<&Path>,
    ) -> Result<Vec<Buffer>, IoError> {
        let mut out: Vec<Buffer> = Vec::new();
        let mut read: std::collections::HashMap<Option<&str>, Buffer> = Default::default();
        for b in doc.buffers() {
            let path = format!("buffers[{}]", b.index());
            if b.length() > MAX_BUFFER_BYTES {
                return Err(self.invalid(
                    &path,
                    format!("byteLength {} is over the limit", b.length()),
                ));
            }
            let key = match b.source() {
                gltf::buffer::Source::Bin => None,
                gltf::buffer::Source::Uri(uri) => Some(uri),
            };
            let data = match read.get(&key) {
                Some(data) => data.clone(),
                None => {
                    let data = Buffer::new(match key {
                        None => blob
                            .ok_or_else(|| {
                                self.invalid(&path, "refers to a GLB binary chunk there is none of")
                            })?
                            .to_vec(),
                        Some(uri) => self.uri(uri, dir, &path)?,
                    });
                    read.insert(key, data.clone());
                    data
                }
            };
            if data.len() < b.length() {
                return Err(self.invalid(
                    &path,
                    format!("has {} bytes, byteLength says {}", data.len(), b.length()),
                ));
            }
            out.push(data);
        }
        Ok(out)
    }

    fn uri(&self, uri: &str, dir: Option<&Path>, path: &str) -> Result<Vec<u8>, IoError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let Some((_, payload)) = rest.split_once(";base64,") else {
                return Err(self.invalid(path, "data URI is not base64"));
            };
            if payload.len() / 4 * 3 > MAX_BUFFER_BYTES {
                return Err(self.invalid(path, "data URI is over the size limit"));
            }
            return base64::engine::general_purpose::STANDARD
                .decode(payload.trim_end())
                .map_err(|e| self.invalid(path, format!("bad base64: {e}")));
        }
        let decoded = percent_decode(uri);
        let rel = Path::new(&decoded);
        let escapes = rel.is_absolute()
            || decoded.contains(':')
            || rel
                .components()
                .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir));
        if escapes {
            return Err(self.invalid(path, format!("URI `{uri}` leaves the asset's folder")));
        }
        let Some(dir) = dir else {
            return Err(self.invalid(path, "external buffers are not allowed here"));
        };
        // A file named without a folder (`scene.gltf`) has the empty path as its
        // folder, which names no directory to canonicalise: it is the current one.
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        let full = dir.join(rel);
        // A name that stays inside the folder can still be a link that leaves it: follow
        // links, then check where the file really is.
        let real = |p: &Path| {
            p.canonicalize().map_err(|source| IoError::Read {
                file: p.to_owned(),
                source,
            })
        };
        if !real(&full)?.starts_with(real(dir)?) {
            return Err(self.invalid(
                path,
                format!("URI `{uri}` leaves the asset's folder (through a link)"),
            ));
        }
        let len = std::fs::metadata(&full)
            .map_err(|source| IoError::Read {
                file: full.clone(),
                source,
            })?
            .len();
        if len > MAX_BUFFER_BYTES as u64 {
            return Err(self.invalid(path, format!("`{uri}` is over the size limit")));
        }
        std::fs::read(&full).map_err(|source| IoError::Read { file: full, source })
    }

    /// Bounds of every accessor's bytes (and its sparse parts) inside its buffer, so
    /// that reading never runs past the data and no count is trusted unchecked.
    fn check_accessors(&self, doc: &Document, buffers: &[Buffer]) -> Result<(), IoError> {
        let view_ok = |v: &gltf::buffer::View, what: &str| -> Result<usize, IoError> {
            let len = buffers.get(v.buffer().index()).map_or(0, |b| b.len());
            let end = v.offset().checked_add(v.length());
            if end.is_none_or(|e| e > len) {
                return Err(self.invalid(
                    format!("bufferViews[{}]", v.index()),
                    format!(
                        "{what}: bytes {}..{} run past its buffer ({len} bytes)",
                        v.offset(),
                        v.offset().saturating_add(v.length())
                    ),
                ));
            }
            Ok(v.length())
        };
        // Accessors with no buffer view (zeros, perhaps with sparse values) cost memory
        // the file does not hold: all of them together may declare
        // `IMPLICIT_ELEMENTS_PER_BYTE` elements per byte of the file and its buffers (at least 65,536,
        // at most MAX_IMPLICIT_ELEMENTS), so a 600-byte file cannot ask for 16M
        // positions.
        // Each source once, however many buffers share it.
        let mut seen = std::collections::HashSet::new();
        let held = buffers
            .iter()
            .filter(|b| seen.insert(Buffer::as_ptr(b)))
            .fold(self.bytes, |n, b| n.saturating_add(b.len()));
        let budget = held
            .saturating_mul(IMPLICIT_ELEMENTS_PER_BYTE)
            .clamp(1 << 16, MAX_IMPLICIT_ELEMENTS);
        let mut implicit = 0usize;
        for a in doc.accessors() {
            let path = format!("accessors[{}]", a.index());
            let size = element_size(&a);
            match a.view() {
                Some(v) => {
                    let len = view_ok(&v, &path)?;
                    // The readers step by the view's stride: one shorter than an
                    // element would read past it.
                    if v.stride().is_some_and(|s| s < size) {
                        return Err(self.invalid(
                            format!("bufferViews[{}].byteStride", v.index()),
                            format!(
                                "{} is shorter than the {size}-byte elements of {path}",
                                v.stride().unwrap_or(0)
                            ),
                        ));
                    }
                    if a.offset() > len {
                        return Err(self.invalid(
                            &path,
                            format!(
                                "byteOffset {} is past bufferViews[{}] ({len} bytes)",
                                a.offset(),
                                v.index()
                            ),
                        ));
                    }
                    let stride = v.stride().unwrap_or(size);
                    let need = match a.count() {
                        0 => Some(0),
                        n => (n - 1)
                            .checked_mul(stride)
                            .and_then(|x| x.checked_add(size))
                            .and_then(|x| x.checked_add(a.offset())),
                    };
                    if need.is_none_or(|n| n > len) {
                        return Err(self.invalid(
                            &path,
                            format!("{} elements of {size} bytes do not fit bufferViews[{}] ({len} bytes)", a.count(), v.index()),
                        ));
                    }
                }
                None => {
                    implicit = implicit.saturating_add(a.count());
                    if implicit > budget {
                        return Err(self.invalid(
                            &path,
                            format!(
                                "{} elements with no buffer view bring such elements to {implicit}, over the {budget} that {held} bytes of file and buffers may declare",
                                a.count()
                            ),
                        ));
                    }
                }
            }
            if let Some(s) = a.sparse() {
                let n = s.count();
                if n > a.count() {
                    return Err(self.invalid(
                        format!("{path}.sparse"),
                        "more sparse elements than the accessor has",
                    ));
                }
                let idx = s.indices();
                let isize = match idx.index_type() {
                    gltf::accessor::sparse::IndexType::U8 => 1,
                    gltf::accessor::sparse::IndexType::U16 => 2,
                    gltf::accessor::sparse::IndexType::U32 => 4,
                };
                let ilen = view_ok(&idx.view(), &format!("{path}.sparse.indices"))?;
                if n.checked_mul(isize)
                    .and_then(|x| x.checked_add(idx.offset()))
                    .is_none_or(|x| x > ilen)
                {
                    return Err(self.invalid(
                        format!("{path}.sparse.indices"),
                        "do not fit their buffer view",
                    ));
                }
                let vals = s.values();
                let vlen = view_ok(&vals.view(), &format!("{path}.sparse.values"))?;
                if n.checked_mul(size)
                    .and_then(|x| x.checked_add(vals.offset()))
                    .is_none_or(|x| x > vlen)
                {
                    return Err(self.invalid(
                        format!("{path}.sparse.values"),
                        "do not fit their buffer view",
                    ));
                }
            }
        }
        self.check_decoded(doc, held)
    }

    /// Refuses a file whose meshes, skins and animations would decode to more than
    /// `DECODED_BYTES_PER_BYTE` bytes per byte of the file and its buffers (at least
    /// 16 MiB). Each primitive, skin and animation channel decodes the accessors it
    /// names for itself, and many may name the same ones (the Fox's 21 channels share
    /// one input): without this, 20,000 channels of one 100,000-key sampler, or 20,000
    /// primitives of one 200,000-vertex accessor, in 3 MB of file, ran out of memory.
    /// A file that decodes each accessor once stays under a sixteenth of the bound
    /// (u8 data decodes to four times its bytes), which leaves room for meshes whose
    /// primitives share one vertex buffer (a material each).
    fn check_decoded(&self, doc: &Document, held: usize) -> Result<(), IoError> {
        let budget = held.saturating_mul(DECODED_BYTES_PER_BYTE).max(1 << 24);
        // Decoded, every component is four bytes (f32 or u32).
        let bytes =
            |a: &gltf::Accessor| a.count().saturating_mul(a.dimensions().multiplicity() * 4);
        let mut total = 0usize;
        let mut take = |path: String, n: usize| {
            total = total.saturating_add(n);
            if total > budget {
                return Err(self.invalid(
                    path,
                    format!(
                        "its accessors decode to {n} bytes, bringing what the file's meshes, skins and animations decode to {total}, over the {budget} that {held} bytes of file and buffers may declare"
                    ),
                ));
            }
            Ok(())
        };
        for m in doc.meshes() {
            for p in m.primitives() {
                let mut n = p.indices().map_or(0, |a| bytes(&a));
                for (_, a) in p.attributes() {
                    n = n.saturating_add(bytes(&a));
                }
                for t in p.morph_targets() {
                    for a in [t.positions(), t.normals(), t.tangents()]
                        .into_iter()
                        .flatten()
                    {
                        n = n.saturating_add(bytes(&a));
                    }
                }
                take(
                    format!("meshes[{}].primitives[{}]", m.index(), p.index()),
                    n,
                )?;
            }
        }
        for s in doc.skins() {
            if let Some(a) = s.inverse_bind_matrices() {
                take(format!("skins[{}]", s.index()), bytes(&a))?;
            }
        }
        for a in doc.animations() {
            for c in a.channels() {
                let s = c.sampler();
                let n = bytes(&s.input()).saturating_add(bytes(&s.output()));
                take(
                    format!("animations[{}].channels[{}]", a.index(), c.index()),
                    n,
                )?;
            }
        }
        Ok(())
    }

    /// Refuses an accessor whose type or component type does not fit its use (the
    /// `gltf` readers assume they do).
    fn expect(
        &self,
        path: &str,
        a: Option<gltf::Accessor>,
        dims: Dimensions,
        types: &[DataType],
    ) -> Result<(), IoError> {
        let Some(a) = a else { return Ok(()) };
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return Err(self.invalid(
                format!("{path} (accessors[{}])", a.index()),
                format!(
                    "is {:?} of {:?}; this use needs {dims:?} of one of {types:?}",
                    a.dimensions(),
                    a.data_type()
                ),
            ));
        }
        Ok(())
    }

    /// Checks every accessor a primitive, skin or animation will be read through.
    fn check_types(&self, doc: &Document) -> Result<(), IoError> {
        use DataType::*;
        use Dimensions::*;
        for m in doc.meshes() {
            for p in m.primitives() {
                let path = format!("meshes[{}].primitives[{}]", m.index(), p.index());
                self.expect(
                    &format!("{path}.indices"),
                    p.indices(),
                    Scalar,
                    &[U8, U16, U32],
                )?;
                for (sem, a) in p.attributes() {
                    let at = format!("{path}.attributes.{}", sem.to_string());
                    let a = Some(a);
                    match sem {
                        gltf::Semantic::Positions | gltf::Semantic::Normals => {
                            self.expect(&at, a, Vec3, &[F32])?
                        }
                        gltf::Semantic::TexCoords(_) => {
                            self.expect(&at, a, Vec2, &[F32, U8, U16])?
                        }
                        gltf::Semantic::Tangents => self.expect(&at, a, Vec4, &[F32])?,
                        gltf::Semantic::Joints(_) => self.expect(&at, a, Vec4, &[U8, U16])?,
                        gltf::Semantic::Weights(_) => self.expect(&at, a, Vec4, &[F32, U8, U16])?,
                        _ => {}
                    }
                }
                for (t, target) in p.morph_targets().enumerate() {
                    let tp = format!("{path}.targets[{t}]");
                    self.expect(&format!("{tp}.POSITION"), target.positions(), Vec3, &[F32])?;
                    self.expect(&format!("{tp}.NORMAL"), target.normals(), Vec3, &[F32])?;
                    self.expect(&format!("{tp}.TANGENT"), target.tangents(), Vec3, &[F32])?;
                }
            }
        }
        for s in doc.skins() {
            let path = format!("skins[{}].inverseBindMatrices", s.index());
            self.expect(&path, s.inverse_bind_matrices(), Mat4, &[F32])?;
        }
        for a in doc.animations() {
            for c in a.channels() {
                let path = format!("animations[{}].channels[{}].sampler", a.index(), c.index());
                let sm = c.sampler();
                self.expect(&format!("{path}.input"), Some(sm.input()), Scalar, &[F32])?;
                let (dims, types): (Dimensions, &[DataType]) = match c.target().property() {
                    Property::Translation | Property::Scale => (Vec3, &[F32]),
                    Property::Rotation => (Vec4, &[F32, I8, U8, I16, U16]),
                    Property::MorphTargetWeights => (Scalar, &[F32, I8, U8, I16, U16]),
                };
                self.expect(&format!("{path}.output"), Some(sm.output()), dims, types)?;
            }
        }
        Ok(())
    }

    fn finite<const N: usize>(&self, path: &str, v: &[[f32; N]]) -> Result<(), IoError> {
        match v.iter().position(|x| !x.iter().all(|f| f.is_finite())) {
            Some(i) => Err(self.invalid(path, format!("element {i} is not finite"))),
            None => Ok(()),
        }
    }

    fn asset(
        &self,
        doc: &Document,
        buffers: &[Buffer],
        dir: Option<&Path>,
    ) -> Result<Asset, IoError> {
        let data = source(buffers);
        // Nodes and the hierarchy.
        let mut nodes: Vec<Node> = Vec::new();
        for n in doc.nodes() {
            let (t, r, s) = n.transform().decomposed();
            let rest = Transform {
                translation: Vec3::from(t),
                rotation: Quat::from_array(r).normalize(),
                scale: Vec3::from(s),
            };
            if !(rest.translation.is_finite()
                && rest.rotation.is_finite()
                && rest.scale.is_finite())
            {
                return Err(
                    self.invalid(format!("nodes[{}]", n.index()), "transform is not finite")
                );
            }
            let weights = n
                .weights()
                .or_else(|| n.mesh().and_then(|m| m.weights()))
                .map(<[f32]>::to_vec)
                .unwrap_or_default();
            nodes.push(Node {
                name: n
                    .name()
                    .map_or_else(|| format!("node{}", n.index()), str::to_owned),
                parent: None,
                children: n.children().map(|c| c.index()).collect(),
                rest,
                mesh: n.mesh().map(|m| m.index()),
                skin: n.skin().map(|s| s.index()),
                weights,
            });
        }
        for i in 0..nodes.len() {
            for c in nodes[i].children.clone() {
                if c == i || nodes[c].parent.is_some() {
                    return Err(self.invalid(
                        format!("nodes[{i}].children"),
                        format!("node {c} has more than one parent or is its own child"),
                    ));
                }
                nodes[c].parent = Some(i);
            }
        }
        let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().map(|n| n.index()).collect(),
            None => (0..nodes.len())
                .filter(|&i| nodes[i].parent.is_none())
                .collect(),
        };
        // Parents first; a cycle leaves nodes unreached from any parentless node.
        let mut order: Vec<usize> = (0..nodes.len())
            .filter(|&i| nodes[i].parent.is_none())
            .collect();
        let mut k = 0;
        while k < order.len() {
            let children = nodes[order[k]].children.clone();
            order.extend(children);
            k += 1;
        }
        if order.len() != nodes.len() {
            return Err(self.invalid("nodes", "the hierarchy has a cycle"));
        }
        let parents: Vec<Option<usize>> = nodes.iter().map(|n| n.parent).collect();
        if let Err(crate::HierarchyProblem::TooDeep(i, depth)) = crate::check_hierarchy(&parents) {
            return Err(self.invalid(format!("nodes[{i}]"), crate::too_deep(depth)));
        }

        // Meshes. A mesh drawn by skinned nodes must name only joints of their skins:
        // the fewest joints among them bound its joint indices.
        let mut joint_limit: Vec<Option<(usize, usize)>> = vec![None; doc.meshes().len()];
        for n in doc.nodes() {
            if let (Some(m), Some(skin)) = (n.mesh(), n.skin()) {
                let joints = skin.joints().len();
                let limit = &mut joint_limit[m.index()];
                if limit.is_none_or(|(_, j)| joints < j) {
                    *limit = Some((skin.index(), joints));
                }
            }
        }
        let mut warnings = Vec::new();
        let mut meshes = Vec::new();
        for m in doc.meshes() {
            let mut prims = Vec::new();
            for p in m.primitives() {
                let path = format!("meshes[{}].primitives[{}]", m.index(), p.index());
                if p.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let limit = joint_limit[m.index()];
                prims.push(self.primitive(&p, &path, buffers, limit, &mut warnings)?);
            }
            meshes.push(Mesh {
                name: m
                    .name()
                    .map_or_else(|| format!("mesh{}", m.index()), str::to_owned),
                primitives: prims,
            });
        }

        // Skins.
        let mut skins = Vec::new();
        for s in doc.skins() {
            let path = format!("skins[{}]", s.index());
            let joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
            let inverse_bind: Vec<Mat4> = match s.reader(data).read_inverse_bind_matrices() {
                Some(it) => it.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                None => vec![Mat4::IDENTITY; joints.len()],
            };
            if inverse_bind.len() < joints.len() {
                return Err(self.invalid(
                    format!("{path}.inverseBindMatrices"),
                    format!(
                        "{} matrices for {} joints",
                        inverse_bind.len(),
                        joints.len()
                    ),
                ));
            }
            if inverse_bind.iter().any(|m| !m.is_finite()) {
                return Err(self.invalid(format!("{path}.inverseBindMatrices"), "not finite"));
            }
            skins.push(Skin {
                name: s
                    .name()
                    .map_or_else(|| format!("skin{}", s.index()), str::to_owned),
                inverse_bind: inverse_bind[..joints.len()].to_vec(),
                joints,
                skeleton: s.skeleton().map(|n| n.index()),
            });
        }

        // Animations.
        let mut clips = Vec::new();
        for a in doc.animations() {
            let mut channels = Vec::new();
            let mut duration: f32 = 0.0;
            for c in a.channels() {
                let path = format!("animations[{}].channels[{}]", a.index(), c.index());
                let sampler = c.sampler();
                let reader = c.reader(data);
                let times: Vec<f32> = reader
                    .read_inputs()
                    .ok_or_else(|| self.invalid(&path, "sampler input is unreadable"))?
                    .collect();
                if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
                    return Err(self.invalid(
                        format!("{path}.sampler.input"),
                        "times are not finite and strictly increasing",
                    ));
                }
                duration = duration.max(times.last().copied().unwrap_or(0.0));
                let interp = sampler.interpolation();
                let outputs = reader
                    .read_outputs()
                    .ok_or_else(|| self.invalid(&path, "sampler output is unreadable"))?;
                let node = c.target().node().index();
                let curve = match (c.target().property(), outputs) {
                    (Property::Translation, ReadOutputs::Translations(v)) => {
                        Curve::Translation(self.vec3_curve(&path, &times, v.collect(), interp)?)
                    }
                    (Property::Scale, ReadOutputs::Scales(v)) => {
                        Curve::Scale(self.vec3_curve(&path, &times, v.collect(), interp)?)
                    }
                    (Property::Rotation, ReadOutputs::Rotations(v)) => {
                        let v: Vec<[f32; 4]> = v.into_f32().collect();
                        Curve::Rotation(self.rotation_curve(&path, &times, v, interp)?)
                    }
                    (Property::MorphTargetWeights, ReadOutputs::MorphTargetWeights(w)) => {
                        let w: Vec<f32> = match w {
                            MorphTargetWeights::F32(i) => i.collect(),
                            other => other.into_f32().collect(),
                        };
                        Curve::Weights(self.weight_curves(&path, &times, w, interp)?)
                    }
                    _ => {
                        return Err(self.invalid(&path, "output type does not fit the target path"));
                    }
                };
                channels.push(ClipChannel { node, curve });
            }
            let markers = self.markers(&a)?;
            clips.push(Clip {
                name: a
                    .name()
                    .map_or_else(|| format!("animation{}", a.index()), str::to_owned),
                channels,
                duration,
                markers,
            });
        }
        let images = self.images(doc, buffers, dir, &mut warnings);
        let materials = doc
            .materials()
            .map(|m| material(&m, &mut warnings))
            .collect();
        Ok(Asset {
            nodes,
            roots,
            meshes,
            skins,
            clips,
            order,
            materials,
            images,
            warnings,
        })
    }

    /// Every image decoded; one that cannot be (another format, a broken or missing file) is a
    /// warning and `None`, never a failure to load: its materials keep their factors.
    fn images(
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

    /// One triangle primitive. `joint_limit` is `(skin, joints)` of the smallest skin
    /// that draws it, which its joint indices must stay under.
    fn primitive(
        &self,
        p: &gltf::Primitive,
        path: &str,
        buffers: &[Buffer],
        joint_limit: Option<(usize, usize)>,
        warnings: &mut Vec<String>,
    ) -> Result<Primitive, IoError> {
        let r = p.reader(source(buffers));
        let positions: Vec<[f32; 3]> = r
            .read_positions()
            .ok_or_else(|| self.invalid(format!("{path}.attributes"), "no POSITION"))?
            .collect();
        self.finite(&format!("{path}.attributes.POSITION"), &positions)?;
        let n = positions.len();
        let positions: Vec<Vec3> = positions.into_iter().map(Vec3::from).collect();
        let indices: Vec<u32> = match r.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if let Some(bad) = indices.iter().position(|&i| i as usize >= n) {
            return Err(self.invalid(
                format!("{path}.indices"),
                format!(
                    "index {} at {bad} is out of range ({n} vertices)",
                    indices[bad]
                ),
            ));
        }
        let indices: Vec<u32> = indices[..indices.len() / 3 * 3].to_vec();
        let normals = match r.read_normals() {
            Some(it) => {
                let v: Vec<[f32; 3]> = it.collect();
                self.finite(&format!("{path}.attributes.NORMAL"), &v)?;
                self.count(&format!("{path}.attributes.NORMAL"), v.len(), n)?;
                v.into_iter()
                    .map(|x| Vec3::from(x).normalize_or(Vec3::Y))
                    .collect()
            }
            None => tendon_core::shapes::vertex_normals(&positions, &indices),
        };
        let uvs = match r.read_tex_coords(0) {
            Some(it) => {
                let v: Vec<[f32; 2]> = it.into_f32().collect();
                self.finite(&format!("{path}.attributes.TEXCOORD_0"), &v)?;
                self.count(&format!("{path}.attributes.TEXCOORD_0"), v.len(), n)?;
                v.into_iter().map(Vec2::from).collect()
            }
            None => Vec::new(),
        };
        let tangents = match r.read_tangents() {
            Some(it) => {
                let v: Vec<[f32; 4]> = it.collect();
                self.finite(&format!("{path}.attributes.TANGENT"), &v)?;
                self.count(&format!("{path}.attributes.TANGENT"), v.len(), n)?;
                v.into_iter().map(unit_tangent).collect()
            }
            None if !uvs.is_empty() && p.material().normal_texture().is_some() => {
                mikktspace_tangents(&positions, &normals, &uvs, &indices)
            }
            None => Vec::new(),
        };
        let colors = match r.read_colors(0) {
            Some(it) => {
                let v: Vec<[f32; 4]> = it.into_rgba_f32().collect();
                self.finite(&format!("{path}.attributes.COLOR_0"), &v)?;
                self.count(&format!("{path}.attributes.COLOR_0"), v.len(), n)?;
                v.into_iter()
                    .map(|c| c.map(|x| x.clamp(0.0, 1.0)))
                    .collect()
            }
            None => Vec::new(),
        };
        let mut joints = Vec::new();
        let mut weights = Vec::new();
        let mut sets = 0;
        for set in 0..MAX_INFLUENCE_SETS {
            let (Some(j), Some(w)) = (r.read_joints(set as u32), r.read_weights(set as u32)) else {
                break;
            };
            let attribute = format!("{path}.attributes.JOINTS_{set}");
            let j: Vec<[u16; 4]> = j.into_u16().collect();
            let w: Vec<[f32; 4]> = w.into_f32().collect();
            self.count(&attribute, j.len(), n)?;
            self.count(&format!("{path}.attributes.WEIGHTS_{set}"), w.len(), n)?;
            self.finite(&format!("{path}.attributes.WEIGHTS_{set}"), &w)?;
            if let Some((skin, limit)) = joint_limit
                && let Some((v, &bad)) = j.iter().enumerate().find_map(|(v, js)| {
                    js.iter()
                        .find(|&&x| usize::from(x) >= limit)
                        .map(|x| (v, x))
                })
            {
                return Err(self.invalid(
                    attribute,
                    format!("vertex {v} names joint {bad}, but skins[{skin}] has {limit} joints"),
                ));
            }
            joints.push(j);
            weights.push(w);
            sets += 1;
        }
        if sets == MAX_INFLUENCE_SETS && r.read_joints(sets as u32).is_some() {
            warnings.push(format!(
                "{path}: influence sets past JOINTS_{} ignored",
                sets - 1
            ));
        }
        let read = sets * 4;
        let influences = read.min(MAX_INFLUENCES);
        if read > influences {
            warnings.push(format!(
                "{path}: {read} influences per vertex; each vertex keeps its {influences} largest, renormalised"
            ));
        }
        let mut flat_j = Vec::with_capacity(n * influences);
        let mut flat_w = Vec::with_capacity(n * influences);
        let mut all: Vec<(u16, f32)> = Vec::with_capacity(read);
        for v in 0..n {
            all.clear();
            for s in 0..sets {
                let pairs = joints[s][v].iter().zip(&weights[s][v]);
                all.extend(pairs.map(|(&j, &w)| (j, w.max(0.0))));
            }
            if read > influences {
                // Largest first; equal weights keep file order.
                all.sort_by(|a, b| b.1.total_cmp(&a.1));
                all.truncate(influences);
            }
            let start = flat_w.len();
            flat_j.extend(all.iter().map(|p| p.0));
            flat_w.extend(all.iter().map(|p| p.1));
            let sum: f32 = flat_w[start..].iter().sum();
            if sum > 0.0 {
                flat_w[start..].iter_mut().for_each(|x| *x /= sum);
            }
        }
        let mut targets = Vec::new();
        for (t, (tp, tn, tt)) in r.read_morph_targets().enumerate() {
            let tpath = format!("{path}.targets[{t}]");
            let positions: Vec<[f32; 3]> = tp.map(Iterator::collect).unwrap_or_default();
            let normals: Vec<[f32; 3]> = tn.map(Iterator::collect).unwrap_or_default();
            let tangents: Vec<[f32; 3]> = tt.map(Iterator::collect).unwrap_or_default();
            for (what, v) in [
                ("POSITION", &positions),
                ("NORMAL", &normals),
                ("TANGENT", &tangents),
            ] {
                if !v.is_empty() {
                    self.count(&format!("{tpath}.{what}"), v.len(), n)?;
                    self.finite(&format!("{tpath}.{what}"), v)?;
                }
            }
            targets.push(MorphTarget {
                positions: positions.into_iter().map(Vec3::from).collect(),
                normals: normals.into_iter().map(Vec3::from).collect(),
                tangents: tangents.into_iter().map(Vec3::from).collect(),
            });
        }
        Ok(Primitive {
            material: p.material().index(),
            positions,
            normals,
            uvs,
            tangents,
            colors,
            indices,
            influences,
            joints: flat_j,
            weights: flat_w,
            targets,
        })
    }

    fn count(&self, path: &str, got: usize, want: usize) -> Result<(), IoError> {
        if got == want {
            Ok(())
        } else {
            Err(self.invalid(path, format!("{got} elements, POSITION has {want}")))
        }
    }

    /// `(times, values)` into spline knots: CUBICSPLINE outputs are
    /// `[in-tangent, value, out-tangent]` per key, `width` values each.
    fn keyed<T: Copy>(
        &self,
        path: &str,
        times: &[f32],
        values: &[T],
        interp: GltfInterpolation,
    ) -> Result<Vec<(f32, T, [T; 2])>, IoError> {
        let cubic = interp == GltfInterpolation::CubicSpline;
        let per = if cubic { 3 } else { 1 };
        if values.len() != times.len() * per {
            return Err(self.invalid(
                format!("{path}.sampler.output"),
                format!("{} values for {} keys", values.len(), times.len()),
            ));
        }
        Ok(times
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                if cubic {
                    (t, values[3 * k + 1], [values[3 * k], values[3 * k + 2]])
                } else {
                    (t, values[k], [values[k], values[k]])
                }
            })
            .collect())
    }

    fn spline<T: tendon_core::spline::Interpolant>(
        &self,
        path: &str,
        knots: &[(f32, T, [T; 2])],
        interp: GltfInterpolation,
    ) -> Result<Spline<T>, IoError> {
        let kind = match interp {
            GltfInterpolation::Step => Interpolation::Step,
            GltfInterpolation::Linear => Interpolation::Linear,
            GltfInterpolation::CubicSpline => Interpolation::Hermite,
        };
        Spline::from_knots_with_handles(kind, knots)
            .map_err(|e| self.invalid(format!("{path}.sampler"), e.to_string()))
    }

    fn vec3_curve(
        &self,
        path: &str,
        times: &[f32],
        values: Vec<[f32; 3]>,
        interp: GltfInterpolation,
    ) -> Result<Spline<Vec3>, IoError> {
        self.finite(&format!("{path}.sampler.output"), &values)?;
        let v: Vec<Vec3> = values.into_iter().map(Vec3::from).collect();
        let knots = self.keyed(path, times, &v, interp)?;
        self.spline(path, &knots, interp)
    }

    fn rotation_curve(
        &self,
        path: &str,
        times: &[f32],
        values: Vec<[f32; 4]>,
        interp: GltfInterpolation,
    ) -> Result<RotationCurve, IoError> {
        self.finite(&format!("{path}.sampler.output"), &values)?;
        let v: Vec<Vec4> = values.into_iter().map(Vec4::from).collect();
        let knots = self.keyed(path, times, &v, interp)?;
        if interp == GltfInterpolation::CubicSpline {
            return self.spline(path, &knots, interp).map(RotationCurve::Cubic);
        }
        let kind = if interp == GltfInterpolation::Step {
            QuatInterpolation::Step
        } else {
            QuatInterpolation::Slerp
        };
        let q: Vec<(f32, Quat)> = knots
            .iter()
            .map(|&(t, v, _)| (t, Quat::from_vec4(v).normalize()))
            .collect();
        QuatSpline::from_knots(kind, &q)
            .map(RotationCurve::Quat)
            .map_err(|e| self.invalid(format!("{path}.sampler.output"), e.to_string()))
    }

    fn weight_curves(
        &self,
        path: &str,
        times: &[f32],
        values: Vec<f32>,
        interp: GltfInterpolation,
    ) -> Result<Vec<Spline<f32>>, IoError> {
        let per = if interp == GltfInterpolation::CubicSpline {
            3
        } else {
            1
        };
        let keys = times.len() * per;
        if keys == 0 || !values.len().is_multiple_of(keys) {
            return Err(self.invalid(
                format!("{path}.sampler.output"),
                format!("{} weights is not a multiple of {keys}", values.len()),
            ));
        }
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(self.invalid(
                format!("{path}.sampler.output"),
                format!("element {i} is not finite"),
            ));
        }
        let targets = values.len() / keys;
        (0..targets)
            .map(|t| {
                let v: Vec<f32> = (0..keys).map(|k| values[k * targets + t]).collect();
                let knots = self.keyed(path, times, &v, interp)?;
                self.spline(path, &knots, interp)
            })
            .collect()
    }
}

/// One buffer's bytes, shared by the buffers that name the same source.
type Buffer = std::sync::Arc<Vec<u8>>;

/// How the `gltf` readers reach the checked buffers.
fn source<'s>(buffers: &'s [Buffer]) -> impl Fn(gltf::Buffer) -> Option<&'s [u8]> + Copy {
    move |b| buffers.get(b.index()).map(|b| b.as_slice())
}

/// `%xx` escapes in a URI decoded (invalid escapes are kept as written).
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let Ok(x) =
                u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("zz"), 16)
        {
            out.push(x);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A file's material, its factors clamped to their ranges; a texture on a texture
/// coordinate set other than 0 is read on set 0, with a warning.
fn material(m: &gltf::Material, warnings: &mut Vec<String>) -> Material {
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

/// A file's tangent made unit length, its `w` a sign (`+1` unless negative); a zero
/// tangent stays zero, which the renderer reads as "no tangent here".
fn unit_tangent(t: [f32; 4]) -> Vec4 {
    let xyz = Vec3::new(t[0], t[1], t[2]).normalize_or_zero();
    xyz.extend(if t[3] < 0.0 { -1.0 } else { 1.0 })
}

/// MikkTSpace tangents of an indexed triangle list (texture v flipped, so that
/// `B = w · N × T` points up the image, glTF's +Y), one per vertex. MikkTSpace gives
/// one per triangle corner; a vertex whose corners disagree (a seam the file shares
/// anyway) keeps the last corner's. A corner MikkTSpace leaves without one (a
/// degenerate triangle with no neighbours) leaves a zero tangent.
fn mikktspace_tangents(
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[Vec2],
    indices: &[u32],
) -> Vec<Vec4> {
    struct Corners<'a> {
        positions: &'a [Vec3],
        normals: &'a [Vec3],
        uvs: &'a [Vec2],
        indices: &'a [u32],
        out: Vec<Vec4>,
    }
    impl Corners<'_> {
        fn vertex(&self, face: usize, corner: usize) -> usize {
            self.indices[face * 3 + corner] as usize
        }
    }
    impl bevy_mikktspace::Geometry for Corners<'_> {
        fn num_faces(&self) -> usize {
            self.indices.len() / 3
        }
        fn num_vertices_of_face(&self, _face: usize) -> usize {
            3
        }
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            self.positions[self.vertex(face, vert)].to_array()
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            self.normals[self.vertex(face, vert)].to_array()
        }
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            // MikkTSpace's bitangent follows increasing v; glTF's normal maps point +Y
            // up the image, which is decreasing v (v runs down). With v flipped, as the
            // exporters that write TANGENT (Blender's among them) compute it, the signs
            // agree with theirs.
            let uv = self.uvs[self.vertex(face, vert)];
            [uv.x, 1.0 - uv.y]
        }
        fn set_tangent(
            &mut self,
            t: Option<bevy_mikktspace::TangentSpace>,
            face: usize,
            vert: usize,
        ) {
            if let Some(t) = t {
                let v = self.vertex(face, vert);
                self.out[v] = unit_tangent(t.tangent_encoded());
            }
        }
    }
    let mut corners = Corners {
        positions,
        normals,
        uvs,
        indices,
        out: vec![Vec4::ZERO; positions.len()],
    };
    // The generator reports no errors (its error type has no variants).
    let _ = bevy_mikktspace::generate_tangents(&mut corners);
    corners.out
}
