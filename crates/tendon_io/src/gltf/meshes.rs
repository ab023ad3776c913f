//! Meshes: every triangle primitive with its attributes (positions, normals,
//! tangents, texture coordinates, colours, up to eight influences a vertex) and morph
//! targets; tangents made where a normal map needs them and the file has none.

use glam::{Vec2, Vec3, Vec4};

use gltf::Document;

use super::loader::{Buffer, Loader, source};
use super::model::*;
use super::validate::{MAX_INFLUENCE_SETS, MAX_INFLUENCES};
use crate::IoError;

impl Loader {
    /// Every mesh's triangle primitives (other modes are skipped). A mesh drawn by
    /// skinned nodes must name only joints of their skins: the fewest joints among them
    /// bound its joint indices.
    pub(super) fn meshes(
        &self,
        doc: &Document,
        buffers: &[Buffer],
        warnings: &mut Vec<String>,
    ) -> Result<Vec<Mesh>, IoError> {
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
        let mut meshes = Vec::new();
        for m in doc.meshes() {
            let mut prims = Vec::new();
            for p in m.primitives() {
                let path = format!("meshes[{}].primitives[{}]", m.index(), p.index());
                if p.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let limit = joint_limit[m.index()];
                prims.push(self.primitive(&p, &path, buffers, limit, warnings)?);
            }
            meshes.push(Mesh {
                name: m
                    .name()
                    .map_or_else(|| format!("mesh{}", m.index()), str::to_owned),
                primitives: prims,
            });
        }

        Ok(meshes)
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
