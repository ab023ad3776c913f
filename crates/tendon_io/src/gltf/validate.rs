//! Validation, before anything is built: every index, count, stride and offset of a
//! file is checked against the bytes behind it, and what it may make decoded is
//! bounded. The bounds a reviewer looks for are here, each with its reason; the
//! crate-wide ones (buffer bytes, image bytes, implicit elements, hierarchy depth) are
//! in `tendon_io`'s root, and a buffer's size and a URI's folder are checked where the
//! buffers are read (`buffers.rs`).

use gltf::Document;
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::Property;

use super::loader::{Buffer, Loader};
use crate::{IoError, MAX_IMPLICIT_ELEMENTS};

/// Elements per byte of the file that its accessors without buffer views may declare
/// in all (a sparse morph target's zeros cost 12 bytes an element, not one).
pub(super) const IMPLICIT_ELEMENTS_PER_BYTE: usize = 64;

/// Influence sets (`JOINTS_n`/`WEIGHTS_n`) read from a primitive: 32 influences.
pub(super) const MAX_INFLUENCE_SETS: usize = 8;

/// Influences per vertex a primitive keeps (what skinning packs): a vertex with more
/// keeps its largest, renormalised.
pub(super) const MAX_INFLUENCES: usize = 8;

/// Validation problems listed in a message: the first ones, then how many more (a file
/// with a million bad references gets one short line, not 40 MB of them).
pub(super) const LISTED_PROBLEMS: usize = 10;

pub(super) fn validation_summary(
    problems: &[(gltf::json::Path, gltf::json::validation::Error)],
) -> String {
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
pub(super) const MAX_MARKERS: usize = 4096;

/// Bytes that all meshes, skins and animations together may decode to per byte of the
/// file and its buffers; see `Loader::check_decoded`.
pub(super) const DECODED_BYTES_PER_BYTE: usize = 64;

/// The element size of an accessor in bytes.
fn element_size(a: &gltf::Accessor) -> usize {
    a.size()
}

impl Loader {
    /// Indices that `gltf`'s own validation (or its accessors) would follow unchecked.
    pub(super) fn precheck(&self, root: &gltf::json::Root) -> Result<(), IoError> {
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

    /// Bounds of every accessor's bytes (and its sparse parts) inside its buffer, so
    /// that reading never runs past the data and no count is trusted unchecked.
    pub(super) fn check_accessors(
        &self,
        doc: &Document,
        buffers: &[Buffer],
    ) -> Result<(), IoError> {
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
    pub(super) fn expect(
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
    pub(super) fn check_types(&self, doc: &Document) -> Result<(), IoError> {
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

    pub(super) fn finite<const N: usize>(&self, path: &str, v: &[[f32; N]]) -> Result<(), IoError> {
        match v.iter().position(|x| !x.iter().all(|f| f.is_finite())) {
            Some(i) => Err(self.invalid(path, format!("element {i} is not finite"))),
            None => Ok(()),
        }
    }

    pub(super) fn count(&self, path: &str, got: usize, want: usize) -> Result<(), IoError> {
        if got == want {
            Ok(())
        } else {
            Err(self.invalid(path, format!("{got} elements, POSITION has {want}")))
        }
    }
}
