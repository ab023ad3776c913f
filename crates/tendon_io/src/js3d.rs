//! Scotty3D js3d import: transforms, halfedge meshes (triangulated with their corner
//! normals), skinned meshes with skeleton, handles and stored weights, particle systems
//! with their live particles, and animator splines keyed in frames.

use std::path::{Path, PathBuf};

use base64::Engine;
use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use glam::{Quat, Vec2, Vec3, Vec4};
use serde_json::Value;
use tendon_core::particles::{EmitterParams, Particle};
use tendon_core::skeleton::{Bone, BoneRig, IkGoal, NO_PARENT};

use crate::IoError;

/// A transform of the scene graph.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformNode {
    /// Its name in the file.
    pub name: String,
    /// Parent transform.
    pub parent: Option<usize>,
    /// Translation.
    pub translation: Vec3,
    /// Unit rotation.
    pub rotation: Quat,
    /// Scale.
    pub scale: Vec3,
}

/// A halfedge mesh triangulated: one vertex per face corner.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Corner positions.
    pub positions: Vec<Vec3>,
    /// Corner normals (unit).
    pub normals: Vec<Vec3>,
    /// Corner uvs.
    pub uvs: Vec<Vec2>,
    /// Triangles (fans of each non-boundary face).
    pub indices: Vec<u32>,
    /// The halfedge-mesh vertex of each corner.
    pub vertex_of_corner: Vec<u32>,
    /// Per halfedge-mesh vertex: `(bone, weight)` pairs as stored.
    pub vertex_weights: Vec<Vec<(u32, f32)>>,
}

/// What an instance shows.
#[derive(Debug, Clone, PartialEq)]
pub enum InstanceKind {
    /// A rigid mesh (name into [`Scene::meshes`]).
    Mesh(String),
    /// A skinned mesh (name into [`Scene::skinned_meshes`]).
    Skinned(String),
    /// A particle system (name into [`Scene::particles`]).
    Particles(String),
}

/// An instance: a resource placed at a transform.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// Its name in the file.
    pub name: String,
    /// Its transform, if any.
    pub transform: Option<usize>,
    /// What it shows.
    pub kind: InstanceKind,
    /// Whether particles collide with it.
    pub collides: bool,
    /// Its material's albedo (linear RGB), where the material is Lambertian with a
    /// constant-colour albedo texture (Scotty3D's `Constant`, colour × scale); `None`
    /// for no material or one Tendon does not read (an image texture).
    pub albedo: Option<[f32; 3]>,
}

/// A skinned mesh: mesh and skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinnedTriMesh {
    /// The mesh, skeleton-local.
    pub mesh: TriMesh,
    /// The skeleton, with its handles.
    pub skeleton: BoneRig,
}

/// A particle system as saved: parameters and the live particles.
#[derive(Debug, Clone, PartialEq)]
pub struct Particles {
    /// Emitter parameters.
    pub params: EmitterParams,
    /// Live particles.
    pub particles: Vec<Particle>,
}

/// The value of a spline's knots.
#[derive(Debug, Clone, PartialEq)]
pub enum Knots {
    /// `bool` (holds the last key).
    Bool(Vec<(f32, bool)>),
    /// `float`.
    Float(Vec<(f32, f32)>),
    /// `Vec2`.
    Vec2(Vec<(f32, Vec2)>),
    /// `Vec3` or `Spectrum`.
    Vec3(Vec<(f32, Vec3)>),
    /// `Vec4`.
    Vec4(Vec<(f32, Vec4)>),
    /// `Quat` (slerp).
    Quat(Vec<(f32, Quat)>),
}

impl Knots {
    /// The latest knot time, in frames (`None` without knots).
    pub fn last_time(&self) -> Option<f32> {
        fn last<T>(k: &[(f32, T)]) -> Option<f32> {
            k.iter().map(|k| k.0).reduce(f32::max)
        }
        match self {
            Knots::Bool(k) => last(k),
            Knots::Float(k) => last(k),
            Knots::Vec2(k) => last(k),
            Knots::Vec3(k) => last(k),
            Knots::Vec4(k) => last(k),
            Knots::Quat(k) => last(k),
        }
    }
}

/// One animator spline: a channel of a named resource, times in frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    /// The resource (a transform, skinned mesh or particle system name).
    pub resource: String,
    /// The field path (`translation`, `bone.3.pose`, `rate`, …).
    pub channel: String,
    /// The knots.
    pub knots: Knots,
}

/// A loaded js3d scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scene {
    /// Transforms, parents first is not guaranteed (see `parent`).
    pub transforms: Vec<TransformNode>,
    /// Rigid meshes by name.
    pub meshes: Vec<(String, TriMesh)>,
    /// Skinned meshes by name.
    pub skinned_meshes: Vec<(String, SkinnedTriMesh)>,
    /// Particle systems by name.
    pub particles: Vec<(String, Particles)>,
    /// Instances.
    pub instances: Vec<Instance>,
    /// Animator splines.
    pub splines: Vec<Spline>,
}

/// Loads a `.js3d` file.
pub fn load(path: &Path) -> Result<Scene, IoError> {
    let bytes = std::fs::read(path).map_err(|source| IoError::Read {
        file: path.to_owned(),
        source,
    })?;
    from_slice(&bytes, path)
}

/// Parses js3d bytes; `file` names them in errors.
pub fn from_slice(bytes: &[u8], file: &Path) -> Result<Scene, IoError> {
    let l = Reader {
        file: file.to_owned(),
    };
    let root: Value = serde_json::from_slice(bytes).map_err(|e| IoError::Parse {
        format: "js3d",
        file: file.to_owned(),
        message: e.to_string(),
    })?;
    l.scene(&root)
}

struct Reader {
    file: PathBuf,
}

type R<T> = Result<T, IoError>;

impl Reader {
    fn invalid(&self, path: impl Into<String>, message: impl Into<String>) -> IoError {
        IoError::Invalid {
            file: self.file.clone(),
            path: path.into(),
            message: message.into(),
        }
    }

    fn obj<'v>(&self, v: &'v Value, path: &str) -> R<&'v serde_json::Map<String, Value>> {
        v.as_object()
            .ok_or_else(|| self.invalid(path, "is not an object"))
    }

    fn num(&self, v: &Value, path: &str) -> R<f32> {
        let x = v
            .as_f64()
            .ok_or_else(|| self.invalid(path, "is not a number"))? as f32;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.invalid(path, "is not finite"))
        }
    }

    fn floats<const N: usize>(&self, v: &Value, path: &str) -> R<[f32; N]> {
        let a = v
            .as_array()
            .filter(|a| a.len() == N)
            .ok_or_else(|| self.invalid(path, format!("is not {N} numbers")))?;
        let mut out = [0.0; N];
        for (i, x) in a.iter().enumerate() {
            out[i] = self.num(x, &format!("{path}[{i}]"))?;
        }
        Ok(out)
    }

    fn vec3(&self, v: &Value, path: &str) -> R<Vec3> {
        self.floats::<3>(v, path).map(Vec3::from)
    }

    fn u32(&self, v: &Value, path: &str) -> R<u32> {
        v.as_u64()
            .and_then(|x| u32::try_from(x).ok())
            .ok_or_else(|| self.invalid(path, "is not a 32-bit unsigned integer"))
    }

    fn scene(&self, root: &Value) -> R<Scene> {
        let scene = root
            .get("scene")
            .ok_or_else(|| self.invalid("scene", "missing"))?;
        let section = |name: &str| -> R<Vec<(String, Value)>> {
            match scene.get(name) {
                None => Ok(Vec::new()),
                Some(Value::Array(a)) if a.is_empty() => Ok(Vec::new()),
                Some(v) => Ok(self
                    .obj(v, &format!("scene.{name}"))?
                    .iter()
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect()),
            }
        };
        let transforms_raw = section("transforms")?;
        // Names to indices once: a lookup per reference would be quadratic in the count.
        let by_name: std::collections::HashMap<&str, usize> = transforms_raw
            .iter()
            .enumerate()
            .rev()
            .map(|(i, (n, _))| (n.as_str(), i))
            .collect();
        let index_of = |name: &str| by_name.get(name).copied();
        let mut transforms = Vec::new();
        for (name, t) in &transforms_raw {
            let path = format!("scene.transforms.{name}");
            let parent = match t.get("parent") {
                None | Some(Value::Null) => None,
                Some(Value::String(p)) => Some(index_of(p).ok_or_else(|| {
                    self.invalid(format!("{path}.parent"), format!("no transform `{p}`"))
                })?),
                Some(_) => return Err(self.invalid(format!("{path}.parent"), "is not a name")),
            };
            let r = self.floats::<4>(&t["rotation"], &format!("{path}.rotation"))?;
            let rotation = Quat::from_array(r);
            if rotation.length_squared() < 1e-12 {
                return Err(self.invalid(format!("{path}.rotation"), "is zero"));
            }
            transforms.push(TransformNode {
                name: name.clone(),
                parent,
                translation: self.vec3(&t["translation"], &format!("{path}.translation"))?,
                rotation: rotation.normalize(),
                scale: self.vec3(&t["scale"], &format!("{path}.scale"))?,
            });
        }
        let parents: Vec<Option<usize>> = transforms.iter().map(|t| t.parent).collect();
        match crate::check_hierarchy(&parents) {
            Ok(()) => {}
            Err(crate::HierarchyProblem::Cycle(i)) => {
                return Err(self.invalid(
                    format!("scene.transforms.{}", transforms[i].name),
                    "parents form a cycle",
                ));
            }
            Err(crate::HierarchyProblem::TooDeep(i, depth)) => {
                return Err(self.invalid(
                    format!("scene.transforms.{}", transforms[i].name),
                    crate::too_deep(depth),
                ));
            }
        }
        let mut meshes = Vec::new();
        for (name, m) in section("meshes")? {
            meshes.push((
                name.clone(),
                self.mesh(&m, &format!("scene.meshes.{name}"))?,
            ));
        }
        let mut skinned_meshes = Vec::new();
        for (name, s) in section("skinned_meshes")? {
            let path = format!("scene.skinned_meshes.{name}");
            let mesh = self.mesh(&s["mesh"], &format!("{path}.mesh"))?;
            let skeleton = self.skeleton(&s["skeleton"], &format!("{path}.skeleton"))?;
            let bones = skeleton.bones.len() as u32;
            if let Some(b) = mesh
                .vertex_weights
                .iter()
                .flatten()
                .find(|(b, _)| *b >= bones)
            {
                return Err(self.invalid(
                    format!("{path}.mesh.bone_weight_bones"),
                    format!("bone {} of {bones}", b.0),
                ));
            }
            skinned_meshes.push((name.clone(), SkinnedTriMesh { mesh, skeleton }));
        }
        let mut particles = Vec::new();
        for (name, p) in section("particles")? {
            particles.push((
                name.clone(),
                self.particles(&p, &format!("scene.particles.{name}"))?,
            ));
        }
        let mut instances = Vec::new();
        // Material name to constant albedo, through the albedo's texture.
        let albedo_of = |material: &str| -> Option<[f32; 3]> {
            let m = scene.get("materials")?.get(material)?;
            let texture = scene.get("textures")?.get(m.get("albedo")?.as_str()?)?;
            if texture.get("type")?.as_str()? != "Constant" {
                return None;
            }
            let scale = texture.get("scale").and_then(Value::as_f64).unwrap_or(1.0) as f32;
            let c = texture.get("color")?.as_array()?;
            let channel = |k: usize| Some(c.get(k)?.as_f64()? as f32 * scale);
            let rgb = [channel(0)?, channel(1)?, channel(2)?];
            rgb.iter()
                .all(|v| v.is_finite())
                .then(|| rgb.map(|v| v.clamp(0.0, 1.0)))
        };
        // Resource names by kind, looked up once per instance (a scan each was
        // quadratic: 20,000 instances took 1.7 s).
        let resources: [std::collections::HashSet<&str>; 3] = [
            meshes.iter().map(|(n, _)| n.as_str()).collect(),
            skinned_meshes.iter().map(|(n, _)| n.as_str()).collect(),
            particles.iter().map(|(n, _)| n.as_str()).collect(),
        ];
        if let Some(inst) = scene.get("instances") {
            for (kind, key) in [("meshes", 0), ("skinned_meshes", 1), ("particles", 2)] {
                let Some(list) = inst.get(kind) else { continue };
                if list.as_array().is_some_and(Vec::is_empty) {
                    continue;
                }
                for (name, i) in self.obj(list, &format!("scene.instances.{kind}"))? {
                    let path = format!("scene.instances.{kind}.{name}");
                    let transform = match i.get("transform").and_then(Value::as_str) {
                        None | Some("") => None,
                        Some(t) => Some(index_of(t).ok_or_else(|| {
                            self.invalid(format!("{path}.transform"), format!("no transform `{t}`"))
                        })?),
                    };
                    let field = if key == 2 { "particles" } else { "mesh" };
                    let res = i
                        .get(field)
                        .and_then(Value::as_str)
                        .ok_or_else(|| self.invalid(format!("{path}.{field}"), "missing"))?
                        .to_owned();
                    let exists = resources[key].contains(res.as_str());
                    if !exists {
                        return Err(self.invalid(
                            format!("{path}.{field}"),
                            format!("no {kind} resource `{res}`"),
                        ));
                    }
                    instances.push(Instance {
                        name: name.clone(),
                        transform,
                        kind: match key {
                            0 => InstanceKind::Mesh(res),
                            1 => InstanceKind::Skinned(res),
                            _ => InstanceKind::Particles(res),
                        },
                        collides: i.get("collides").and_then(Value::as_bool).unwrap_or(false),
                        albedo: i
                            .get("material")
                            .and_then(Value::as_str)
                            .and_then(albedo_of),
                    });
                }
            }
        }
        let splines = match root.get("animator").and_then(|a| a.get("splines")) {
            None | Some(Value::Null) => Vec::new(),
            Some(Value::Array(a)) if a.is_empty() => Vec::new(),
            Some(s) => self.splines(s)?,
        };
        Ok(Scene {
            transforms,
            meshes,
            skinned_meshes,
            particles,
            instances,
            splines,
        })
    }

    /// A typed array string: `"type:base64"`, little-endian.
    fn array(&self, m: &Value, key: &str, path: &str, ty: &str) -> R<Vec<u8>> {
        let p = format!("{path}.{key}");
        let s = m
            .get(key)
            .and_then(Value::as_str)
            .ok_or_else(|| self.invalid(&p, "missing or not a string"))?;
        let (t, data) = s
            .split_once(':')
            .ok_or_else(|| self.invalid(&p, "has no type prefix"))?;
        if t != ty {
            return Err(self.invalid(&p, format!("is `{t}`, expected `{ty}`")));
        }
        let engine = GeneralPurpose::new(
            &base64::alphabet::STANDARD,
            GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
        );
        engine
            .decode(data)
            .map_err(|e| self.invalid(&p, format!("bad base64: {e}")))
    }

    fn u32s(&self, m: &Value, key: &str, path: &str) -> R<Vec<u32>> {
        let b = self.array(m, key, path, "uint32")?;
        if !b.len().is_multiple_of(4) {
            return Err(self.invalid(
                format!("{path}.{key}"),
                "length is not a multiple of 4 bytes",
            ));
        }
        Ok(b.chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }

    fn f32s<const N: usize>(&self, m: &Value, key: &str, path: &str, ty: &str) -> R<Vec<[f32; N]>> {
        let b = self.array(m, key, path, ty)?;
        if !b.len().is_multiple_of(4 * N) {
            return Err(self.invalid(
                format!("{path}.{key}"),
                format!("length is not a multiple of {} bytes", 4 * N),
            ));
        }
        let v: Vec<[f32; N]> = b
            .chunks_exact(4 * N)
            .map(|c| {
                std::array::from_fn(|i| {
                    f32::from_le_bytes([c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]])
                })
            })
            .collect();
        if let Some(i) = v.iter().position(|x| !x.iter().all(|f| f.is_finite())) {
            return Err(self.invalid(
                format!("{path}.{key}"),
                format!("element {i} is not finite"),
            ));
        }
        Ok(v)
    }

    /// A `bool:` array: bits most significant first, then a single 1 and zeros.
    fn bools(&self, m: &Value, key: &str, path: &str) -> R<Vec<bool>> {
        let b = self.array(m, key, path, "bool")?;
        let mut bits: Vec<bool> = b
            .iter()
            .flat_map(|&x| (0..8).rev().map(move |i| x >> i & 1 == 1))
            .collect();
        let last = bits
            .iter()
            .rposition(|&x| x)
            .ok_or_else(|| self.invalid(format!("{path}.{key}"), "has no end marker"))?;
        bits.truncate(last);
        Ok(bits)
    }

    fn mesh(&self, m: &Value, path: &str) -> R<TriMesh> {
        if m.get("FORMAT").and_then(Value::as_str) != Some("s3d-hm-1") {
            return Err(self.invalid(format!("{path}.FORMAT"), "is not s3d-hm-1"));
        }
        let next = self.u32s(m, "halfedge_nexts", path)?;
        let h = next.len();
        if !h.is_multiple_of(2) {
            return Err(self.invalid(
                format!("{path}.halfedge_nexts"),
                "odd halfedge count (twins come in pairs)",
            ));
        }
        let uvs = self.f32s::<2>(m, "halfedge_corner_uvs", path, "vec2")?;
        let normals = self.f32s::<3>(m, "halfedge_corner_normals", path, "vec3")?;
        let vh = self.u32s(m, "vertex_halfedges", path)?;
        let pos = self.f32s::<3>(m, "vertex_positions", path, "vec3")?;
        let ends = self.u32s(m, "vertex_bone_weight_ends", path)?;
        let bones = self.u32s(m, "bone_weight_bones", path)?;
        let weights = self.f32s::<1>(m, "bone_weight_weights", path, "float")?;
        let fh = self.u32s(m, "face_halfedges", path)?;
        let boundary = self.bools(m, "face_boundaries", path)?;
        let per_h = |what: &str, n: usize| {
            if n == h {
                Ok(())
            } else {
                Err(self.invalid(
                    format!("{path}.{what}"),
                    format!("{n} entries for {h} halfedges"),
                ))
            }
        };
        per_h("halfedge_corner_uvs", uvs.len())?;
        per_h("halfedge_corner_normals", normals.len())?;
        let nv = pos.len();
        for (what, n) in [
            ("vertex_halfedges", vh.len()),
            ("vertex_bone_weight_ends", ends.len()),
        ] {
            if n != nv {
                return Err(self.invalid(
                    format!("{path}.{what}"),
                    format!("{n} entries for {nv} vertices"),
                ));
            }
        }
        if boundary.len() < fh.len() {
            return Err(self.invalid(
                format!("{path}.face_boundaries"),
                format!("{} flags for {} faces", boundary.len(), fh.len()),
            ));
        }
        if bones.len() != weights.len() {
            return Err(self.invalid(
                format!("{path}.bone_weight_weights"),
                "not as many as bone_weight_bones",
            ));
        }
        let in_range = |what: &str, v: &[u32]| match v.iter().position(|&x| x as usize >= h) {
            Some(i) => Err(self.invalid(
                format!("{path}.{what}"),
                format!("entry {i} is not a halfedge"),
            )),
            None => Ok(()),
        };
        in_range("halfedge_nexts", &next)?;
        in_range("vertex_halfedges", &vh)?;
        in_range("face_halfedges", &fh)?;
        // Each halfedge's origin: walk around every vertex (twin of h is h ^ 1). A
        // halfedge leaves one vertex only, so every walk claims its own halfedges and
        // all of them together take at most `h` steps (vertices sharing a ring would
        // make the walks quadratic).
        let mut origin = vec![u32::MAX; h];
        for (v, &start) in vh.iter().enumerate() {
            let mut e = start as usize;
            for _ in 0..=h {
                if origin[e] == v as u32 {
                    break;
                }
                if origin[e] != u32::MAX {
                    return Err(self.invalid(
                        format!("{path}.vertex_halfedges"),
                        format!("vertices {} and {v} both own halfedge {e}", origin[e]),
                    ));
                }
                origin[e] = v as u32;
                e = next[e ^ 1] as usize;
                if e == start as usize {
                    break;
                }
            }
            if e != start as usize {
                return Err(self.invalid(
                    format!("{path}.vertex_halfedges"),
                    format!("the halfedges around vertex {v} do not close"),
                ));
            }
        }
        // Likewise a halfedge borders one face: faces sharing a loop would copy it once
        // each (a small file asking for billions of corners).
        let mut face_of = vec![u32::MAX; h];
        let mut out = TriMesh::default();
        let mut corners = Vec::new();
        for (f, &start) in fh.iter().enumerate() {
            if boundary[f] {
                continue;
            }
            corners.clear();
            let mut e = start as usize;
            loop {
                if corners.len() > h {
                    return Err(self.invalid(
                        format!("{path}.face_halfedges"),
                        format!("face {f} does not close"),
                    ));
                }
                if face_of[e] == f as u32 {
                    return Err(self.invalid(
                        format!("{path}.face_halfedges"),
                        format!("face {f} does not close"),
                    ));
                }
                if face_of[e] != u32::MAX {
                    return Err(self.invalid(
                        format!("{path}.face_halfedges"),
                        format!("faces {} and {f} both use halfedge {e}", face_of[e]),
                    ));
                }
                face_of[e] = f as u32;
                corners.push(e);
                e = next[e] as usize;
                if e == start as usize {
                    break;
                }
            }
            let first = out.positions.len() as u32;
            for &c in &corners {
                let v = origin[c];
                if v == u32::MAX {
                    return Err(self.invalid(
                        format!("{path}.face_halfedges"),
                        format!("face {f} uses a halfedge no vertex owns"),
                    ));
                }
                out.positions.push(Vec3::from(pos[v as usize]));
                out.normals
                    .push(Vec3::from(normals[c]).normalize_or(Vec3::Y));
                out.uvs.push(Vec2::from(uvs[c]));
                out.vertex_of_corner.push(v);
            }
            for k in 1..corners.len().saturating_sub(1) as u32 {
                out.indices
                    .extend_from_slice(&[first, first + k, first + k + 1]);
            }
        }
        let mut begin = 0usize;
        for (v, &end) in ends.iter().enumerate() {
            let end = end as usize;
            if end < begin || end > bones.len() {
                return Err(self.invalid(
                    format!("{path}.vertex_bone_weight_ends"),
                    format!("entry {v} ({end}) is out of order or range"),
                ));
            }
            out.vertex_weights
                .push((begin..end).map(|i| (bones[i], weights[i][0])).collect());
            begin = end;
        }
        Ok(out)
    }

    fn skeleton(&self, s: &Value, path: &str) -> R<BoneRig> {
        let mut sk = BoneRig {
            base: self.vec3(&s["base"], &format!("{path}.base"))?,
            base_offset: self.vec3(&s["base_offset"], &format!("{path}.base_offset"))?,
            ..Default::default()
        };
        let list = |k: &str| -> R<Vec<Value>> {
            match s.get(k) {
                None => Ok(Vec::new()),
                Some(Value::Array(a)) => Ok(a.clone()),
                Some(_) => Err(self.invalid(format!("{path}.{k}"), "is not a list")),
            }
        };
        for (i, b) in list("bones")?.iter().enumerate() {
            let p = format!("{path}.bones[{i}]");
            let parent = self.u32(&b["parent"], &format!("{p}.parent"))?;
            sk.bones.push(Bone {
                extent: self.vec3(&b["extent"], &format!("{p}.extent"))?,
                roll: self.num(&b["roll"], &format!("{p}.roll"))?,
                radius: self.num(&b["radius"], &format!("{p}.radius"))?,
                parent: (parent != NO_PARENT).then_some(parent),
                pose: self.vec3(&b["pose"], &format!("{p}.pose"))?,
                limits: None,
                channel_id: self.u32(&b["channel_id"], &format!("{p}.channel_id"))?,
            });
        }
        for (i, h) in list("handles")?.iter().enumerate() {
            let p = format!("{path}.handles[{i}]");
            sk.handles.push(IkGoal {
                bone: self.u32(&h["bone"], &format!("{p}.bone"))?,
                target: self.vec3(&h["target"], &format!("{p}.target"))?,
                enabled: h["enabled"].as_bool().unwrap_or(true),
                channel_id: self
                    .u32(&h["channel_id"], &format!("{p}.channel_id"))
                    .unwrap_or(i as u32),
            });
        }
        sk.validate()
            .map_err(|e| self.invalid(path, e.to_string()))?;
        let parents: Vec<Option<usize>> = sk
            .bones
            .iter()
            .map(|b| b.parent.map(|p| p as usize))
            .collect();
        if let Err(crate::HierarchyProblem::TooDeep(i, depth)) = crate::check_hierarchy(&parents) {
            return Err(self.invalid(format!("{path}.bones[{i}]"), crate::too_deep(depth)));
        }
        Ok(sk)
    }

    fn particles(&self, p: &Value, path: &str) -> R<Particles> {
        let f = |k: &str| self.num(&p[k], &format!("{path}.{k}"));
        let params = EmitterParams {
            gravity: self.vec3(&p["gravity"], &format!("{path}.gravity"))?,
            radius: f("radius")?,
            initial_velocity: f("initial_velocity")?,
            spread_angle: f("spread_angle")?,
            lifetime: f("lifetime")?,
            rate: f("rate")?,
            step_size: f("step_size")?,
            seed: self.u32(&p["seed"], &format!("{path}.seed"))?,
            integrator: Default::default(),
        };
        params
            .validate()
            .map_err(|e| self.invalid(path, e.to_string()))?;
        let mut particles = Vec::new();
        if let Some(list) = p.get("particles").and_then(Value::as_array) {
            for (i, q) in list.iter().enumerate() {
                let qp = format!("{path}.particles[{i}]");
                particles.push(Particle {
                    position: self.vec3(&q["position"], &format!("{qp}.position"))?,
                    velocity: self.vec3(&q["velocity"], &format!("{qp}.velocity"))?,
                    age: self.num(&q["age"], &format!("{qp}.age"))?,
                });
            }
        }
        Ok(Particles { params, particles })
    }

    fn splines(&self, s: &Value) -> R<Vec<Spline>> {
        let mut out = Vec::new();
        for (resource, channels) in self.obj(s, "animator.splines")? {
            for (channel, sp) in self.obj(channels, &format!("animator.splines.{resource}"))? {
                let path = format!("animator.splines.{resource}.{channel}");
                let ty = sp
                    .get("type")
                    .and_then(Value::as_str)
                    .ok_or_else(|| self.invalid(format!("{path}.type"), "missing"))?;
                let knots = sp
                    .get("knots")
                    .and_then(Value::as_array)
                    .ok_or_else(|| self.invalid(format!("{path}.knots"), "missing"))?;
                if !knots.len().is_multiple_of(2) {
                    return Err(self.invalid(format!("{path}.knots"), "not time, value pairs"));
                }
                let pairs = knots.chunks_exact(2).enumerate();
                let time = |i: usize, t: &Value| self.num(t, &format!("{path}.knots[{}]", 2 * i));
                let at = |i: usize| format!("{path}.knots[{}]", 2 * i + 1);
                let knots = match ty {
                    "bool" => Knots::Bool(
                        pairs
                            .map(|(i, kv)| {
                                Ok((
                                    time(i, &kv[0])?,
                                    kv[1]
                                        .as_bool()
                                        .ok_or_else(|| self.invalid(at(i), "is not a bool"))?,
                                ))
                            })
                            .collect::<R<_>>()?,
                    ),
                    "float" => Knots::Float(
                        pairs
                            .map(|(i, kv)| Ok((time(i, &kv[0])?, self.num(&kv[1], &at(i))?)))
                            .collect::<R<_>>()?,
                    ),
                    "Vec2" => Knots::Vec2(
                        pairs
                            .map(|(i, kv)| {
                                Ok((
                                    time(i, &kv[0])?,
                                    Vec2::from(self.floats::<2>(&kv[1], &at(i))?),
                                ))
                            })
                            .collect::<R<_>>()?,
                    ),
                    "Vec3" | "Spectrum" => Knots::Vec3(
                        pairs
                            .map(|(i, kv)| Ok((time(i, &kv[0])?, self.vec3(&kv[1], &at(i))?)))
                            .collect::<R<_>>()?,
                    ),
                    "Vec4" => Knots::Vec4(
                        pairs
                            .map(|(i, kv)| {
                                Ok((
                                    time(i, &kv[0])?,
                                    Vec4::from(self.floats::<4>(&kv[1], &at(i))?),
                                ))
                            })
                            .collect::<R<_>>()?,
                    ),
                    "Quat" => Knots::Quat(
                        pairs
                            .map(|(i, kv)| {
                                Ok((
                                    time(i, &kv[0])?,
                                    Quat::from_array(self.floats::<4>(&kv[1], &at(i))?).normalize(),
                                ))
                            })
                            .collect::<R<_>>()?,
                    ),
                    "Mat4" => continue,
                    other => {
                        return Err(
                            self.invalid(format!("{path}.type"), format!("unknown type `{other}`"))
                        );
                    }
                };
                out.push(Spline {
                    resource: resource.clone(),
                    channel: channel.clone(),
                    knots,
                });
            }
        }
        Ok(out)
    }
}
