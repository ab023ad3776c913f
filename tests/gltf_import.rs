//! glTF import against the sample models in `../shared/gltf`.

#[path = "support/shared.rs"]
mod shared;

use std::path::PathBuf;

use base64::Engine;
use serde_json::Value;
use tendon_core::glam::{DMat4, DQuat, DVec3, DVec4, Vec3};
use tendon_io::gltf::{self, Asset};

fn samples() -> Option<PathBuf> {
    shared::dir("gltf")
}

fn load(name: &str) -> Option<Asset> {
    let dir = samples()?;
    Some(gltf::load(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}")))
}

#[test]
fn every_listed_model_loads_and_plays() {
    for (name, clips) in [
        ("RiggedSimple.glb", 1),
        ("RiggedFigure.glb", 1),
        ("CesiumMan.glb", 1),
        ("Fox.glb", 3),
        ("RecursiveSkeletons.glb", 1),
        ("SimpleSkin.gltf", 1),
        ("InterpolationTest.glb", 9),
        ("BoxAnimated.glb", 1),
        ("SimpleMorph.gltf", 1),
        ("AnimatedMorphCube.glb", 1),
        ("AnimatedTriangle.gltf", 1),
        ("SimpleSparseAccessor.gltf", 0),
    ] {
        let Some(a) = load(name) else { return };
        assert_eq!(a.clips.len(), clips, "{name}");
        let mut verts = 0;
        for c in 0..a.clips.len().max(1) {
            for t in [0.0, 0.37, 1.1] {
                let pose = a.pose(Some(c).filter(|_| !a.clips.is_empty()), t, true);
                let world = a.world(&pose);
                for n in 0..a.nodes.len() {
                    for (p, nrm) in a.deform(n, &pose, &world) {
                        assert!(p.iter().all(|v| v.is_finite()), "{name}");
                        assert!(
                            nrm.iter().all(|v| (v.length() - 1.0).abs() < 1e-3),
                            "{name}"
                        );
                        verts += p.len();
                    }
                }
            }
        }
        println!(
            "{name}: {} nodes, {} meshes, {} skins, clips {:?}, {verts} vertices posed",
            a.nodes.len(),
            a.meshes.len(),
            a.skins.len(),
            a.clips.iter().map(|c| &c.name).collect::<Vec<_>>()
        );
        assert!(verts > 0, "{name}");
    }
}

/// An independent reader for the tests: the JSON with serde_json and the bytes behind
/// accessors read by hand (GLB chunks, data URIs, strides, component types), in f64.
struct Raw {
    json: Value,
    bins: Vec<Vec<u8>>,
}

impl Raw {
    fn open(name: &str) -> Option<Raw> {
        let bytes = std::fs::read(samples()?.join(name)).unwrap();
        let (json, blob) = if bytes.starts_with(b"glTF") {
            let u32_at =
                |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
            let jlen = u32_at(12);
            let json: Value = serde_json::from_slice(&bytes[20..20 + jlen]).unwrap();
            let b = 20 + jlen;
            let blen = u32_at(b);
            (json, Some(bytes[b + 8..b + 8 + blen].to_vec()))
        } else {
            (serde_json::from_slice(&bytes).unwrap(), None)
        };
        let bins = json["buffers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| match b["uri"].as_str() {
                Some(uri) => {
                    let payload = uri.split_once(";base64,").unwrap().1;
                    base64::engine::general_purpose::STANDARD
                        .decode(payload)
                        .unwrap()
                }
                None => blob.clone().unwrap(),
            })
            .collect();
        Some(Raw { json, bins })
    }

    /// Accessor `i` as f64 components per element (normalised integers mapped to [0, 1]).
    fn read(&self, i: usize) -> Vec<Vec<f64>> {
        let a = &self.json["accessors"][i];
        let comps = match a["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            t => panic!("{t}"),
        };
        let ct = a["componentType"].as_u64().unwrap();
        let csize = match ct {
            5126 | 5125 => 4,
            5123 | 5122 => 2,
            _ => 1,
        };
        let norm = a["normalized"].as_bool().unwrap_or(false);
        let v = &self.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let data = &self.bins[v["buffer"].as_u64().unwrap() as usize];
        let base = v["byteOffset"].as_u64().unwrap_or(0) as usize
            + a["byteOffset"].as_u64().unwrap_or(0) as usize;
        let stride = v["byteStride"]
            .as_u64()
            .map_or(comps * csize, |s| s as usize);
        (0..a["count"].as_u64().unwrap() as usize)
            .map(|e| {
                (0..comps)
                    .map(|c| {
                        let o = base + e * stride + c * csize;
                        let b = &data[o..o + csize];
                        match ct {
                            5126 => f32::from_le_bytes(b.try_into().unwrap()) as f64,
                            5123 => {
                                let x = u16::from_le_bytes(b.try_into().unwrap()) as f64;
                                if norm { x / 65535.0 } else { x }
                            }
                            5125 => u32::from_le_bytes(b.try_into().unwrap()) as f64,
                            _ => {
                                let x = b[0] as f64;
                                if norm { x / 255.0 } else { x }
                            }
                        }
                    })
                    .collect()
            })
            .collect()
    }
}

fn dquat(v: &[f64]) -> DQuat {
    DQuat::from_xyzw(v[0], v[1], v[2], v[3])
}

/// Spherical interpolation on the shorter arc, written out (not glam's).
fn slerp(a: DQuat, b: DQuat, s: f64) -> DQuat {
    let mut d = a.dot(b);
    let b = if d < 0.0 {
        d = -d;
        -b
    } else {
        b
    };
    if d > 0.9995 {
        return (a * (1.0 - s) + b * s).normalize();
    }
    let th = d.acos();
    (a * ((1.0 - s) * th).sin() + b * (s * th).sin()) * (1.0 / th.sin())
}

/// The cubic Hermite of the glTF spec on one segment of duration `dt`.
fn hermite(p0: f64, out0: f64, in1: f64, p1: f64, s: f64, dt: f64) -> f64 {
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * p0
        + (s3 - 2.0 * s2 + s) * dt * out0
        + (-2.0 * s3 + 3.0 * s2) * p1
        + (s3 - s2) * dt * in1
}

/// A glTF sampler's value at `t` (the spec: LINEAR, with slerp for rotations; STEP;
/// CUBICSPLINE's Hermite with its tangents scaled by the segment; held past the ends).
fn spec_sample(mode: &str, path: &str, times: &[f64], out: &[Vec<f64>], t: f64) -> Vec<f64> {
    let cubic = mode == "CUBICSPLINE";
    let key = |k: usize| out[if cubic { 3 * k + 1 } else { k }].clone();
    let last = times.len() - 1;
    if t <= times[0] {
        return key(0);
    }
    if t >= times[last] {
        return key(last);
    }
    let k = times.partition_point(|&x| x <= t) - 1;
    let dt = times[k + 1] - times[k];
    let u = (t - times[k]) / dt;
    match mode {
        "STEP" => key(k),
        "LINEAR" if path == "rotation" => slerp(dquat(&key(k)), dquat(&key(k + 1)), u)
            .to_array()
            .to_vec(),
        "LINEAR" => key(k)
            .iter()
            .zip(key(k + 1))
            .map(|(a, b)| a + (b - a) * u)
            .collect(),
        "CUBICSPLINE" => {
            let v: Vec<f64> = (0..key(k).len())
                .map(|i| {
                    hermite(
                        out[3 * k + 1][i],
                        out[3 * k + 2][i],
                        out[3 * k + 3][i],
                        out[3 * k + 4][i],
                        u,
                        dt,
                    )
                })
                .collect();
            if path == "rotation" {
                dquat(&v).normalize().to_array().to_vec()
            } else {
                v
            }
        }
        other => panic!("{other}"),
    }
}

#[test]
fn interpolation_test_matches_the_spec_formulas_inside_every_segment() {
    let (Some(a), Some(raw)) = (
        load("InterpolationTest.glb"),
        Raw::open("InterpolationTest.glb"),
    ) else {
        return;
    };
    let mut checked = 0;
    for (c, anim) in raw.json["animations"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let ch = &anim["channels"][0];
        let sampler = &anim["samplers"][ch["sampler"].as_u64().unwrap() as usize];
        let node = ch["target"]["node"].as_u64().unwrap() as usize;
        let path = ch["target"]["path"].as_str().unwrap();
        let mode = sampler["interpolation"].as_str().unwrap_or("LINEAR");
        let times: Vec<f64> = raw
            .read(sampler["input"].as_u64().unwrap() as usize)
            .iter()
            .map(|v| v[0])
            .collect();
        let out = raw.read(sampler["output"].as_u64().unwrap() as usize);
        for k in 0..times.len() - 1 {
            for s in [0.0, 0.3, 0.75] {
                let dt = times[k + 1] - times[k];
                let t = times[k] + s * dt;
                let expect = spec_sample(mode, path, &times, &out, t);
                let local = a.pose(Some(c), t as f32, false)[node].local;
                let got: Vec<f64> = match path {
                    "translation" => local
                        .translation
                        .to_array()
                        .iter()
                        .map(|&x| x as f64)
                        .collect(),
                    "scale" => local.scale.to_array().iter().map(|&x| x as f64).collect(),
                    _ => {
                        let q = local.rotation.to_array().map(|x| x as f64);
                        // q and -q are one rotation.
                        let sign = if dquat(&q).dot(dquat(&expect)) < 0.0 {
                            -1.0
                        } else {
                            1.0
                        };
                        q.iter().map(|x| x * sign).collect()
                    }
                };
                for (g, e) in got.iter().zip(&expect) {
                    assert!(
                        (g - e).abs() < 1e-4,
                        "{} ({mode} {path}) at t {t}: {got:?} vs {expect:?}",
                        a.clips[c].name
                    );
                }
                checked += 1;
            }
        }
    }
    println!("{checked} samples checked");
    assert!(checked > 50);
}

#[test]
fn simple_skin_positions_match_the_spec_computed_independently() {
    let (Some(a), Some(raw)) = (load("SimpleSkin.gltf"), Raw::open("SimpleSkin.gltf")) else {
        return;
    };
    let j = &raw.json;
    let node_local = |n: usize, rot: Option<DQuat>| {
        let node = &j["nodes"][n];
        let v = |k: &str, d: [f64; 4]| -> Vec<f64> {
            node[k].as_array().map_or(d.to_vec(), |a| {
                a.iter().map(|x| x.as_f64().unwrap()).collect()
            })
        };
        let t = v("translation", [0.0; 4]);
        let r = rot.unwrap_or_else(|| dquat(&v("rotation", [0.0, 0.0, 0.0, 1.0])));
        let s = v("scale", [1.0; 4]);
        DMat4::from_scale_rotation_translation(
            DVec3::new(s[0], s[1], s[2]),
            r,
            DVec3::new(t[0], t[1], t[2]),
        )
    };
    let anim = &j["animations"][0];
    let sampler = &anim["samplers"][0];
    let times: Vec<f64> = raw
        .read(sampler["input"].as_u64().unwrap() as usize)
        .iter()
        .map(|v| v[0])
        .collect();
    let rots = raw.read(sampler["output"].as_u64().unwrap() as usize);
    let mesh = &j["meshes"][0]["primitives"][0];
    let attr = |k: &str| raw.read(mesh["attributes"][k].as_u64().unwrap() as usize);
    let (pos, joints, weights) = (attr("POSITION"), attr("JOINTS_0"), attr("WEIGHTS_0"));
    let ibm: Vec<DMat4> = raw
        .read(j["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize)
        .iter()
        .map(|m| DMat4::from_cols_array(&m.clone().try_into().unwrap()))
        .collect();
    let skin_joints: Vec<usize> = j["skins"][0]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect();
    for t in [0.0, 0.8, 2.25, 3.6, 5.5] {
        // Node 2's rotation at t (linear slerp), then the hierarchy 1 -> 2; node 0 is the mesh.
        let k = times
            .iter()
            .rposition(|&x| x <= t)
            .unwrap()
            .min(times.len() - 2);
        let s = ((t - times[k]) / (times[k + 1] - times[k])).clamp(0.0, 1.0);
        // Keys are stored to 3 decimals; rotations are unit quaternions, so normalise.
        let rot = slerp(
            dquat(&rots[k]).normalize(),
            dquat(&rots[k + 1]).normalize(),
            s,
        );
        let w1 = node_local(1, None);
        let world = [node_local(0, None), w1, w1 * node_local(2, Some(rot))];
        let jm: Vec<DMat4> = skin_joints
            .iter()
            .zip(&ibm)
            .map(|(&n, b)| world[0].inverse() * world[n] * *b)
            .collect();
        let pose = a.pose(Some(0), t as f32, false);
        let wt = a.world(&pose);
        let (got, _) = &a.deform(0, &pose, &wt)[0];
        for v in 0..pos.len() {
            let mut acc = DVec4::ZERO;
            let p = DVec4::new(pos[v][0], pos[v][1], pos[v][2], 1.0);
            let wsum: f64 = weights[v].iter().sum();
            for i in 0..4 {
                acc += jm[joints[v][i] as usize] * p * (weights[v][i] / wsum);
            }
            let e = world[0] * acc;
            let g = got[v];
            assert!(
                (DVec3::new(g.x as f64, g.y as f64, g.z as f64) - e.truncate()).length() < 1e-5,
                "t {t} v {v}: {g} vs {e}"
            );
        }
    }
}

#[test]
fn sparse_accessors_and_morph_targets_apply() {
    let (Some(sparse), Some(raw)) = (
        load("SimpleSparseAccessor.gltf"),
        Raw::open("SimpleSparseAccessor.gltf"),
    ) else {
        return;
    };
    // The independent reader sees the dense base; the sparse part replaces some of it.
    let pa = raw.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    let sp = &raw.json["accessors"][pa]["sparse"];
    let count = sp["count"].as_u64().unwrap() as usize;
    let base = raw.read(pa);
    let loaded = &sparse.meshes[0].primitives[0].positions;
    let changed = base
        .iter()
        .zip(loaded)
        .filter(|(b, l)| (Vec3::new(b[0] as f32, b[1] as f32, b[2] as f32) - **l).length() > 1e-6)
        .count();
    assert_eq!(
        changed, count,
        "the sparse values replace exactly `count` positions"
    );

    let Some(morph) = load("AnimatedMorphCube.glb") else {
        return;
    };
    let prim = &morph.meshes[0].primitives[0];
    assert_eq!(prim.targets.len(), 2);
    let rest = morph.pose(None, 0.0, false);
    let wt = morph.world(&rest);
    let (p0, _) = &morph.deform(0, &rest, &wt)[0];
    let c = morph.clip("Square").unwrap();
    let at = morph.clips[c].duration * 0.25;
    let mid = morph.pose(Some(c), at, false);
    let (p1, _) = &morph.deform(0, &mid, &wt)[0];
    // The base, the targets and the weights at `at` read from the file itself (the
    // `gltf` crate's accessor readers, not Tendon's importer), blended by the spec.
    let file = file_morph(
        &samples().unwrap().join("AnimatedMorphCube.glb"),
        "Square",
        at,
    );
    assert_eq!(file.weights.len(), 2);
    for (i, (&ours, &theirs)) in mid[0].weights.iter().zip(&file.weights).enumerate() {
        assert!(
            (ours - theirs).abs() < 1e-6,
            "weight {i}: {ours} vs the file's {theirs}"
        );
    }
    assert_eq!(p1.len(), file.base.len(), "vertices");
    for (v, (got, &base)) in p1.iter().zip(&file.base).enumerate() {
        let mut e = base;
        for (t, &w) in file.targets.iter().zip(&file.weights) {
            e += t[v] * w;
        }
        let e = morph.world(&mid)[0].transform_point3(e);
        assert!((*got - e).length() < 1e-5, "vertex {v}: {got} vs {e}");
    }
    assert!(
        p0.iter().zip(p1).any(|(a, b)| (*a - *b).length() > 1e-3),
        "the weights move the cube"
    );
}

/// A morph-target mesh and its weights at a time, read from a `.glb` by the `gltf`
/// crate's readers (the first mesh's first primitive; the named animation's weights
/// channel, LINEAR or STEP, as glTF 2.0 samples them).
struct FileMorph {
    base: Vec<Vec3>,
    targets: Vec<Vec<Vec3>>,
    weights: Vec<f32>,
}

fn file_morph(path: &std::path::Path, clip: &str, time: f32) -> FileMorph {
    use ::gltf::animation::{Interpolation, Property, util::ReadOutputs};
    let doc = ::gltf::Gltf::open(path).unwrap();
    let blob = doc.blob.clone();
    let buffers = |b: ::gltf::Buffer<'_>| match b.source() {
        ::gltf::buffer::Source::Bin => blob.as_deref(),
        ::gltf::buffer::Source::Uri(_) => None,
    };
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(buffers);
    let v3 = |p: [f32; 3]| Vec3::from_array(p);
    let base: Vec<Vec3> = reader.read_positions().unwrap().map(v3).collect();
    let targets: Vec<Vec<Vec3>> = reader
        .read_morph_targets()
        .map(|(p, _, _)| p.unwrap().map(v3).collect())
        .collect();
    let anim = doc.animations().find(|a| a.name() == Some(clip)).unwrap();
    let channel = anim
        .channels()
        .find(|c| c.target().property() == Property::MorphTargetWeights)
        .unwrap();
    let r = channel.reader(buffers);
    let times: Vec<f32> = r.read_inputs().unwrap().collect();
    let Some(ReadOutputs::MorphTargetWeights(w)) = r.read_outputs() else {
        panic!("no weights");
    };
    let w: Vec<f32> = w.into_f32().collect();
    let n = targets.len();
    let key = |k: usize| &w[k * n..(k + 1) * n];
    let i = times
        .partition_point(|&t| t <= time)
        .clamp(1, times.len() - 1);
    let (t0, t1) = (times[i - 1], times[i]);
    let weights = match channel.sampler().interpolation() {
        Interpolation::Linear => {
            let s = ((time - t0) / (t1 - t0)).clamp(0.0, 1.0);
            key(i - 1)
                .iter()
                .zip(key(i))
                .map(|(a, b)| a + (b - a) * s)
                .collect()
        }
        Interpolation::Step => key(i - 1).to_vec(),
        Interpolation::CubicSpline => panic!("the test reads LINEAR or STEP weights"),
    };
    FileMorph {
        base,
        targets,
        weights,
    }
}

/// A sparse part of one element for an accessor with no buffer view, taken from the
/// triangle's buffer: its first index and its first value.
fn one_sparse() -> Value {
    serde_json::json!({"count": 1,
        "indices": {"bufferView": 1, "componentType": 5123},
        "values": {"bufferView": 0}})
}

/// A one-triangle glTF with an embedded buffer; `edit` changes its JSON first.
fn triangle(edit: impl FnOnce(&mut Value), positions: [f32; 9], indices: [u16; 3]) -> Vec<u8> {
    let mut bytes: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
    bytes.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    bytes.extend([0, 0]);
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    );
    let mut json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": 44, "uri": uri}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}
        ]
    });
    edit(&mut json);
    serde_json::to_vec(&json).unwrap()
}

/// A skinned triangle of 10 joints with three influence sets (12 influences a vertex):
/// vertex `v`, influence `k` names joint `(k + v) % 10` at weight `12 - k`; `bad`
/// puts joint 10 in influence 5 (JOINTS_1) of vertex 2.
fn twelve_influences(bad: bool) -> Vec<u8> {
    let mut bytes: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    bytes.extend([0u16, 1, 2, 0].iter().flat_map(|i| i.to_le_bytes()));
    let mut views = vec![
        serde_json::json!({"buffer": 0, "byteLength": 36}),
        serde_json::json!({"buffer": 0, "byteOffset": 36, "byteLength": 6}),
    ];
    let mut accessors = vec![];
    let mut view = |bytes: &mut Vec<u8>, data: Vec<u8>| {
        views.push(
            serde_json::json!({"buffer": 0, "byteOffset": bytes.len(), "byteLength": data.len()}),
        );
        bytes.extend(data);
        views.len() - 1
    };
    let mut attributes = serde_json::json!({"POSITION": 0});
    accessors.push(serde_json::json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}));
    accessors.push(
        serde_json::json!({"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}),
    );
    for set in 0..3 {
        let joints: Vec<u8> = (0..3)
            .flat_map(|v| (0..4).map(move |i| ((set * 4 + i + v) % 10) as u8))
            .enumerate()
            .map(|(n, j)| {
                if bad && n == 2 * 4 + 1 && set == 1 {
                    10
                } else {
                    j
                }
            })
            .collect();
        let weights: Vec<u8> = (0..3)
            .flat_map(|_| (0..4).map(move |i| 12.0 - (set * 4 + i) as f32))
            .flat_map(f32::to_le_bytes)
            .collect();
        let jv = view(&mut bytes, joints);
        let wv = view(&mut bytes, weights);
        accessors.push(serde_json::json!({"bufferView": jv, "componentType": 5121, "count": 3, "type": "VEC4"}));
        attributes[format!("JOINTS_{set}")] = (accessors.len() - 1).into();
        accessors.push(serde_json::json!({"bufferView": wv, "componentType": 5126, "count": 3, "type": "VEC4"}));
        attributes[format!("WEIGHTS_{set}")] = (accessors.len() - 1).into();
    }
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    );
    let mut nodes = vec![serde_json::json!({"mesh": 0, "skin": 0})];
    nodes.extend((0..10).map(|j| serde_json::json!({"name": format!("j{j}")})));
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": (0..11).collect::<Vec<_>>()}],
        "nodes": nodes,
        "skins": [{"joints": (1..11).collect::<Vec<_>>()}],
        "meshes": [{"primitives": [{"attributes": attributes, "indices": 1}]}],
        "buffers": [{"byteLength": bytes.len(), "uri": uri}],
        "bufferViews": views,
        "accessors": accessors,
    });
    serde_json::to_vec(&json).unwrap()
}

#[test]
fn extra_influence_sets_keep_the_largest_eight_and_bad_joints_are_refused() {
    let at = std::path::Path::new("t.gltf");
    let asset = gltf::from_slice(&twelve_influences(false), at, None).unwrap();
    let p = &asset.meshes[0].primitives[0];
    assert_eq!(
        p.influences, 8,
        "JOINTS_2 is read, then the eight largest kept"
    );
    let kept: f32 = (5..=12).map(|w| w as f32).sum();
    for v in 0..3 {
        let (j, w) = (&p.joints[v * 8..][..8], &p.weights[v * 8..][..8]);
        for k in 0..8 {
            assert_eq!(usize::from(j[k]), (k + v) % 10, "vertex {v} influence {k}");
            assert!((w[k] - (12 - k) as f32 / kept).abs() < 1e-6, "{w:?}");
        }
    }
    assert_eq!(
        asset.warnings,
        [
            "meshes[0].primitives[0]: 12 influences per vertex; each vertex keeps its 8 largest, renormalised"
        ]
    );
    let err = gltf::from_slice(&twelve_influences(true), at, None)
        .unwrap_err()
        .to_string();
    assert!(
        err.ends_with("meshes[0].primitives[0].attributes.JOINTS_1: vertex 2 names joint 10, but skins[0] has 10 joints"),
        "{err}"
    );
}

#[test]
fn hierarchies_past_the_depth_limit_are_refused_in_linear_time() {
    let chain = |n: usize| {
        let nodes: Vec<Value> = (0..n)
            .map(|i| match i + 1 < n {
                true => serde_json::json!({"children": [i + 1]}),
                false => serde_json::json!({}),
            })
            .collect();
        let json = serde_json::json!({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": nodes});
        gltf::from_slice(
            &serde_json::to_vec(&json).unwrap(),
            std::path::Path::new("t.gltf"),
            None,
        )
    };
    let limit = tendon_io::MAX_HIERARCHY_DEPTH;
    assert_eq!(chain(limit).unwrap().nodes.len(), limit);
    // A million levels (which overflowed the stack when spawned) is refused at once.
    for n in [limit + 1, 1_000_000] {
        let err = chain(n).unwrap_err().to_string();
        assert_eq!(
            err,
            "t.gltf: nodes[1024]: lies 1025 levels deep, past the limit of 1024 levels"
        );
    }
}

#[cfg(unix)]
#[test]
fn a_buffer_linked_out_of_the_asset_folder_is_refused() {
    let tri = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let root = std::env::temp_dir().join(format!("tendon-links-{}", std::process::id()));
    let (inside, outside) = (root.join("asset"), root.join("elsewhere"));
    std::fs::create_dir_all(&inside).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    // The triangle's own 44 bytes, once outside the folder and once inside it.
    let embedded = triangle(|_| {}, tri, [0, 1, 2]);
    let json: serde_json::Value = serde_json::from_slice(&embedded).unwrap();
    let uri = json["buffers"][0]["uri"].as_str().unwrap();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(";base64,").unwrap().1)
        .unwrap();
    std::fs::write(outside.join("secret.bin"), &bytes).unwrap();
    std::fs::write(inside.join("real.bin"), &bytes).unwrap();
    let link = |name: &str, to: &std::path::Path| {
        let _ = std::fs::remove_file(inside.join(name));
        std::os::unix::fs::symlink(to, inside.join(name)).unwrap();
    };
    link("out.bin", &outside.join("secret.bin"));
    link("in.bin", &inside.join("real.bin"));
    let load = |name: &str| {
        let doc = triangle(|j| j["buffers"][0]["uri"] = name.into(), tri, [0, 1, 2]);
        gltf::from_slice(&doc, std::path::Path::new("t.gltf"), Some(&inside))
    };
    let err = load("out.bin").unwrap_err().to_string();
    assert!(
        err.contains("buffers[0]: URI `out.bin` leaves the asset's folder"),
        "{err}"
    );
    // Links that stay inside, and plain files, load.
    assert_eq!(load("in.bin").unwrap().meshes.len(), 1);
    assert_eq!(load("real.bin").unwrap().meshes.len(), 1);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn buffers_naming_one_source_read_it_once_and_count_it_once() {
    // Three buffers of one external file: what the file may declare without data is
    // reckoned from its bytes once (a thousand names of one big file must not raise
    // the budgets a thousandfold, nor read it a thousand times).
    let dir = std::env::temp_dir().join(format!("tendon-one-source-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tri = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let embedded = triangle(|_| {}, tri, [0, 1, 2]);
    let json: Value = serde_json::from_slice(&embedded).unwrap();
    let uri = json["buffers"][0]["uri"].as_str().unwrap();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(";base64,").unwrap().1)
        .unwrap();
    std::fs::write(dir.join("tri.bin"), &bytes).unwrap();
    let doc = |implicit: usize| {
        triangle(
            |j| {
                let b = serde_json::json!({"byteLength": 44, "uri": "tri.bin"});
                j["buffers"] = serde_json::json!([b, b, b]);
                j["bufferViews"][1]["buffer"] = 2.into();
                let a = j["accessors"].as_array_mut().unwrap();
                a.push(serde_json::json!({"componentType": 5126, "count": implicit,
                    "type": "SCALAR", "sparse": one_sparse()}));
            },
            tri,
            [0, 1, 2],
        )
    };
    let load = |doc: &[u8]| gltf::from_slice(doc, std::path::Path::new("t.gltf"), Some(&dir));
    assert_eq!(load(&doc(10)).unwrap().meshes.len(), 1);
    let doc = doc(70_000);
    let err = load(&doc).unwrap_err().to_string();
    let held = doc.len() + bytes.len();
    assert!(
        err.contains(&format!(
            "over the 65536 that {held} bytes of file and buffers"
        )),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn malformed_inputs_get_typed_errors_that_name_the_place() {
    let tri = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let ok = triangle(|_| {}, tri, [0, 1, 2]);
    let from = |b: &[u8]| {
        gltf::from_slice(
            b,
            std::path::Path::new("t.gltf"),
            Some(std::path::Path::new("/nonexistent")),
        )
    };
    assert_eq!(
        from(&ok).unwrap().meshes[0].primitives[0].normals[0],
        Vec3::Z
    );
    let mut glb_head = Vec::new();
    if let Some(dir) = samples() {
        glb_head = std::fs::read(dir.join("Fox.glb")).unwrap()[..200].to_vec();
    }
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "empty file",
            vec![],
            "not a valid glTF file: EOF while parsing a value at line 1 column 0",
        ),
        (
            "garbage",
            b"\x00\x01garbage\xff".to_vec(),
            "not a valid glTF file: expected value at line 1 column 1",
        ),
        (
            "truncated GLB",
            if glb_head.is_empty() {
                b"glTF\x02\x00\x00\x00".to_vec()
            } else {
                glb_head
            },
            // The first 200 bytes of Fox.glb (CI always has them): its JSON chunk cut.
            if samples().is_some() {
                "not a valid glTF file: could not completely read the object"
            } else {
                "not a valid glTF file:"
            },
        ),
        (
            "URI with ..",
            triangle(
                |j| j["buffers"][0]["uri"] = "../secret.bin".into(),
                tri,
                [0, 1, 2],
            ),
            "buffers[0]: URI `../secret.bin` leaves the asset's folder",
        ),
        (
            "absolute URI",
            triangle(
                |j| j["buffers"][0]["uri"] = "/etc/passwd".into(),
                tri,
                [0, 1, 2],
            ),
            "buffers[0]: URI `/etc/passwd` leaves the asset's folder",
        ),
        (
            "bad base64",
            triangle(
                |j| j["buffers"][0]["uri"] = "data:x;base64,@@@".into(),
                tri,
                [0, 1, 2],
            ),
            "buffers[0]: bad base64",
        ),
        (
            "buffer shorter than byteLength",
            triangle(
                |j| j["buffers"][0]["byteLength"] = 4000.into(),
                tri,
                [0, 1, 2],
            ),
            "buffers[0]: has 44 bytes, byteLength says 4000",
        ),
        (
            "count past the view",
            triangle(
                |j| j["accessors"][0]["count"] = 1_000_000_000.into(),
                tri,
                [0, 1, 2],
            ),
            "accessors[0]: 1000000000 elements of 12 bytes do not fit bufferViews[0] (36 bytes)",
        ),
        (
            "zeros far past what the file holds",
            triangle(
                |j| {
                    let a = j["accessors"][0].as_object_mut().unwrap();
                    a.remove("bufferView");
                    a.insert("count".into(), 1_000_000.into());
                    let sparse = serde_json::json!({"count": 1,
                        "indices": {"bufferView": 1, "componentType": 5123},
                        "values": {"bufferView": 0}});
                    a.insert("sparse".into(), sparse);
                },
                tri,
                [0, 1, 2],
            ),
            "accessors[0]: 1000000 elements with no buffer view bring such elements to 1000000, over the 65536 that",
        ),
        (
            "channels sharing one sampler far past what the file holds",
            triangle(
                |j| {
                    // 65,000 zeros with no buffer view (within their own budget), keyed
                    // again by each of 60 channels: 19 MB decoded from 5 KB.
                    let a = j["accessors"].as_array_mut().unwrap();
                    a.push(serde_json::json!({"componentType": 5126, "count": 60000,
                        "type": "SCALAR", "min": [0], "max": [0], "sparse": one_sparse()}));
                    a.push(serde_json::json!({"componentType": 5126, "count": 5000,
                        "type": "VEC4", "sparse": one_sparse()}));
                    let channel = serde_json::json!({"sampler": 0,
                        "target": {"node": 0, "path": "rotation"}});
                    j["animations"] = serde_json::json!([{
                        "samplers": [{"input": 2, "output": 3}],
                        "channels": vec![channel; 60],
                    }]);
                },
                tri,
                [0, 1, 2],
            ),
            "animations[0].channels[52]: its accessors decode to 320000 bytes, bringing what the file's meshes, skins and animations decode to 16960048, over the 16777216 that",
        ),
        (
            "primitives sharing one accessor far past what the file holds",
            triangle(
                |j| {
                    j["accessors"]
                        .as_array_mut()
                        .unwrap()
                        .push(serde_json::json!({
                        "componentType": 5126, "count": 60000, "type": "VEC3",
                        "min": [0, 0, 0], "max": [1, 1, 0], "sparse": one_sparse()}));
                    let shared = serde_json::json!({"attributes": {"POSITION": 2}});
                    j["meshes"][0]["primitives"]
                        .as_array_mut()
                        .unwrap()
                        .extend(vec![shared; 30]);
                },
                tri,
                [0, 1, 2],
            ),
            "meshes[0].primitives[24]: its accessors decode to 720000 bytes, bringing what the file's meshes, skins and animations decode to 17280048, over the 16777216 that",
        ),
        (
            "view past the buffer",
            triangle(
                |j| j["bufferViews"][1]["byteLength"] = 600.into(),
                tri,
                [0, 1, 2],
            ),
            "bufferViews[1]: accessors[1]: bytes 36..636 run past its buffer (44 bytes)",
        ),
        (
            "index out of range",
            triangle(|_| {}, tri, [0, 1, 7]),
            "meshes[0].primitives[0].indices: index 7 at 2 is out of range (3 vertices)",
        ),
        (
            "NaN position",
            triangle(
                |_| {},
                [f32::NAN, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                [0, 1, 2],
            ),
            "meshes[0].primitives[0].attributes.POSITION: element 0 is not finite",
        ),
        (
            "wrong accessor type",
            triangle(
                |j| j["accessors"][0]["type"] = "VEC2".into(),
                tri,
                [0, 1, 2],
            ),
            "POSITION (accessors[0]): is Vec2 of F32",
        ),
        (
            "hierarchy cycle",
            triangle(
                |j| {
                    j["nodes"] =
                        serde_json::json!([{"mesh": 0, "children": [1]}, {"children": [0]}])
                },
                tri,
                [0, 1, 2],
            ),
            "nodes: the hierarchy has a cycle",
        ),
        (
            "joint that is not a node",
            triangle(
                |j| {
                    j["skins"] = serde_json::json!([{"joints": [5]}]);
                    j["nodes"][0]["skin"] = 0.into();
                },
                tri,
                [0, 1, 2],
            ),
            "invalid glTF: skins[0].joints[0]: Index out of bounds",
        ),
        // Found by fuzzing: the gltf crate's own validation indexed these unchecked.
        (
            "POSITION accessor that does not exist",
            triangle(
                |j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9.into(),
                tri,
                [0, 1, 2],
            ),
            "attributes.POSITION: accessor 9 does not exist",
        ),
        (
            "animation of a node that does not exist",
            triangle(
                |j| j["animations"] = serde_json::json!([{"channels": [{"sampler": 0, "target": {"node": 7, "path": "translation"}}], "samplers": [{"input": 1, "output": 0}]}]),
                tri,
                [0, 1, 2],
            ),
            "animations[0].channels[0].target.node: node 7 does not exist",
        ),
        (
            "stride shorter than an element",
            triangle(
                |j| j["bufferViews"][0]["byteStride"] = 4.into(),
                tri,
                [0, 1, 2],
            ),
            "bufferViews[0].byteStride: 4 is shorter than the 12-byte elements of accessors[0]",
        ),
        (
            "accessor offset past its view",
            triangle(
                |j| j["accessors"][1]["byteOffset"] = 100.into(),
                tri,
                [0, 1, 2],
            ),
            "accessors[1]: byteOffset 100 is past bufferViews[1] (6 bytes)",
        ),
        (
            "animation of an unknown property",
            triangle(
                |j| j["animations"] = serde_json::json!([{"channels": [{"sampler": 0, "target": {"node": 0, "path": "colour"}}], "samplers": [{"input": 1, "output": 0}]}]),
                tri,
                [0, 1, 2],
            ),
            "animations[0].channels[0].target.path: is not translation, rotation, scale or weights",
        ),
        (
            "accessor index out of range",
            triangle(
                |j| j["meshes"][0]["primitives"][0]["indices"] = 9.into(),
                tri,
                [0, 1, 2],
            ),
            "invalid glTF: meshes[0].primitives[0].indices: Index out of bounds",
        ),
    ];
    println!("| input | error |\n|---|---|");
    for (what, bytes, expect) in cases {
        let err = match from(&bytes) {
            Ok(_) => panic!("{what}: loaded"),
            Err(e) => e.to_string(),
        };
        println!("| {what} | {} |", err.replace('|', "/"));
        assert!(err.starts_with("t.gltf: "), "{what}: {err}");
        assert!(err.contains(expect), "{what}: {err}");
    }
}

#[test]
fn materials_give_base_colours_and_png_and_jpeg_textures_decode() {
    let (Some(boxes), Some(fox), Some(cesium)) = (
        load("BoxAnimated.glb"),
        load("Fox.glb"),
        load("CesiumMan.glb"),
    ) else {
        return;
    };
    // BoxAnimated: two materials, pink and blue, one per mesh.
    let colours: Vec<[f32; 4]> = boxes
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .map(|p| boxes.materials[p.material.unwrap()].base_color)
        .collect();
    assert_eq!(colours.len(), 2);
    assert!(
        colours.contains(&[0.8, 0.415_942, 0.795_292, 1.0]),
        "{colours:?}"
    );
    assert!(
        colours.contains(&[0.301_604, 0.533_542, 0.8, 1.0]),
        "{colours:?}"
    );
    // Fox: its PNG base colour texture, decoded; a fox is brown (red over green over blue).
    let m = &fox.materials[fox.meshes[0].primitives[0].material.unwrap()];
    // Its factors and sampler as the file gives them (metallic 0, roughness 0.58,
    // linear filtering with mipmaps, repeat), opaque and one-sided by default.
    assert_eq!((m.metallic, m.roughness), (0.0, 0.58));
    assert_eq!(m.alpha, tendon_io::gltf::AlphaMode::Opaque);
    assert!(!m.double_sided && m.normal_texture.is_none());
    let sampler = m.base_color_texture.unwrap().sampler;
    assert!(sampler.mipmaps && !sampler.mag_nearest && !sampler.min_nearest);
    assert_eq!(sampler.wrap_u, tendon_io::gltf::Wrap::Repeat);
    let image = fox.images[m.base_color_texture.unwrap().image]
        .as_ref()
        .unwrap();
    assert_eq!(image.rgba.len(), (image.width * image.height * 4) as usize);
    let [r, g, b, a] = image.mean_linear();
    assert!(r > g && g > b && a > 0.99, "mean {:?}", [r, g, b, a]);
    assert!(fox.warnings.is_empty(), "{:?}", fox.warnings);
    // CesiumMan's texture is a JPEG: decoded too.
    assert_eq!(cesium.images.len(), 1);
    let image = cesium.images[0].as_ref().expect("CesiumMan's JPEG decodes");
    assert!(image.width >= 64 && image.height >= 64);
    assert_eq!(image.rgba.len(), (image.width * image.height * 4) as usize);
    // Opaque, and not one flat colour: its texels vary.
    let texels: Vec<&[u8]> = image.rgba.chunks_exact(4).collect();
    assert!(texels.iter().all(|t| t[3] == 255));
    let (lo, hi) = texels
        .iter()
        .fold((255u8, 0u8), |(lo, hi), t| (lo.min(t[0]), hi.max(t[0])));
    assert!(hi - lo > 100, "red ranges {lo}..{hi}");
    assert!(cesium.warnings.is_empty(), "{:?}", cesium.warnings);
}

/// A triangle whose material's base colour texture is `image` in a data URI.
fn textured_triangle(mime: &str, image: &[u8]) -> Vec<u8> {
    let uri = format!(
        "data:{mime};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(image)
    );
    triangle(
        |j| {
            j["meshes"][0]["primitives"][0]["material"] = 0.into();
            j["materials"] = serde_json::json!([{
                "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 1.0], "baseColorTexture": {"index": 0}}
            }]);
            j["textures"] = serde_json::json!([{"source": 0}]);
            j["images"] = serde_json::json!([{"uri": uri}]);
        },
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        [0, 1, 2],
    )
}

/// A PNG's signature, its header chunk (RGBA, 8 bits, declaring `w × h`) and an empty
/// data chunk: what a reader needs to tell the size, and no pixels.
fn png_header(w: u32, h: u32) -> Vec<u8> {
    let chunk = |kind: &[u8], data: &[u8]| {
        let body: Vec<u8> = kind.iter().chain(data).copied().collect();
        // CRC-32 (IEEE) of the chunk's type and data, bit by bit.
        let mut crc = !0u32;
        for &byte in &body {
            crc ^= u32::from(byte);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend(body);
        c.extend((!crc).to_be_bytes());
        c
    };
    let mut header = w.to_be_bytes().to_vec();
    header.extend(h.to_be_bytes());
    header.extend([8, 6, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &header));
    png.extend(chunk(b"IDAT", &[]));
    png
}

#[test]
fn broken_or_unknown_images_are_warnings_and_the_factor_alone() {
    let dir = std::env::temp_dir().join(format!("tendon-images-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases: [(&str, &str, Vec<u8>, &str); 4] = [
        (
            "a PNG whose header declares more pixels than all images may take",
            "image/png",
            png_header(17_000, 17_000),
            "images[0]: its 17000×17000 pixels would decode to 1156000000 bytes, past the 1073741824 left of the 1073741824 that all of a file's images may take",
        ),
        (
            "a JPEG cut after its header",
            "image/jpeg",
            vec![
                0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10, b'J', b'F', b'I', b'F', 0,
            ],
            "images[0]: JPEG not decoded: ",
        ),
        (
            "a PNG signature and nothing else",
            "image/png",
            b"\x89PNG\r\n\x1a\n".to_vec(),
            "images[0]: PNG not decoded: ",
        ),
        (
            "a GIF",
            "image/gif",
            b"GIF89a\x01\x00\x01\x00".to_vec(),
            "images[0]: neither a PNG nor a JPEG image",
        ),
    ];
    for (what, mime, image, expect) in cases {
        let path = dir.join("t.gltf");
        std::fs::write(&path, textured_triangle(mime, &image)).unwrap();
        let asset = gltf::load(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(asset.images[0].is_none(), "{what}");
        assert_eq!(asset.warnings.len(), 1, "{what}: {:?}", asset.warnings);
        let w = &asset.warnings[0];
        assert!(w.starts_with(expect), "{what}: {w}");
        assert!(
            w.ends_with("; its materials use their base colour factor alone"),
            "{what}: {w}"
        );
        // The material keeps its factor.
        assert_eq!(
            asset.materials[0].base_color,
            [0.5, 0.25, 1.0, 1.0],
            "{what}"
        );
    }
    // An image in a bufferView without its (required) mimeType: the gltf crate's own
    // accessor unwraps that (found by fuzzing); the bytes tell the format, so it
    // decodes. One with neither a uri nor a bufferView is a warning.
    let mut png = Vec::new();
    image::RgbaImage::from_pixel(2, 2, image::Rgba([10, 200, 30, 255]))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let png_uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&png)
    );
    let path = dir.join("t.gltf");
    for (what, image, expect) in [
        (
            "a bufferView without mimeType",
            serde_json::json!({"bufferView": 2}),
            None,
        ),
        (
            "neither a uri nor a bufferView",
            serde_json::json!({}),
            Some(
                "images[0]: has neither a uri nor a bufferView; its materials use their base colour factor alone",
            ),
        ),
    ] {
        let mut doc: Value = serde_json::from_slice(&textured_triangle("image/png", &png)).unwrap();
        doc["images"][0] = image;
        doc["buffers"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"byteLength": png.len(), "uri": png_uri}));
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"buffer": 1, "byteLength": png.len()}));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
        let asset = gltf::load(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
        match expect {
            None => {
                let img = asset.images[0]
                    .as_ref()
                    .unwrap_or_else(|| panic!("{what}: {:?}", asset.warnings));
                assert_eq!((img.width, img.height), (2, 2), "{what}");
                assert_eq!(&img.rgba[..4], &[10, 200, 30, 255], "{what}");
                assert!(asset.warnings.is_empty(), "{what}: {:?}", asset.warnings);
            }
            Some(w) => {
                assert!(asset.images[0].is_none(), "{what}");
                assert_eq!(asset.warnings, [w], "{what}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The one-triangle glTF with TEXCOORD_0 `uvs` and, when given, a TANGENT accessor of
/// `tangent_type` holding `tangents`, in a second embedded buffer; `normal_map` gives
/// its material a normal texture.
fn uv_triangle(uvs: [f32; 6], tangents: Option<(&str, Vec<f32>)>, normal_map: bool) -> Vec<u8> {
    triangle(
        |j| {
            let mut extra: Vec<u8> = uvs.iter().flat_map(|f| f.to_le_bytes()).collect();
            let uv_view = serde_json::json!({"buffer": 1, "byteLength": 24});
            j["bufferViews"].as_array_mut().unwrap().push(uv_view);
            j["accessors"].as_array_mut().unwrap().push(
                serde_json::json!({"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"}),
            );
            let attributes = &mut j["meshes"][0]["primitives"][0]["attributes"];
            attributes["TEXCOORD_0"] = 2.into();
            if let Some((ty, t)) = &tangents {
                let view =
                    serde_json::json!({"buffer": 1, "byteOffset": 24, "byteLength": t.len() * 4});
                extra.extend(t.iter().flat_map(|f| f.to_le_bytes()));
                j["bufferViews"].as_array_mut().unwrap().push(view);
                j["accessors"].as_array_mut().unwrap().push(
                    serde_json::json!({"bufferView": 3, "componentType": 5126, "count": 3, "type": ty}),
                );
                j["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = 3.into();
            }
            let uri = format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&extra)
            );
            j["buffers"]
                .as_array_mut()
                .unwrap()
                .push(serde_json::json!({"byteLength": extra.len(), "uri": uri}));
            j["meshes"][0]["primitives"][0]["material"] = 0.into();
            j["materials"] = if normal_map {
                j["textures"] = serde_json::json!([{"source": 0}]);
                j["images"] = serde_json::json!([{"uri": "missing.png"}]);
                serde_json::json!([{"normalTexture": {"index": 0}}])
            } else {
                serde_json::json!([{}])
            };
        },
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        [0, 1, 2],
    )
}

#[test]
fn tangents_come_from_the_file_or_mikktspace_with_the_bitangent_up_the_image() {
    let load = |bytes: Vec<u8>| {
        tendon_io::gltf::from_slice(&bytes, std::path::Path::new("tangents.gltf"), None)
            .map(|a| a.meshes[0].primitives[0].tangents.clone())
    };
    // Texture v runs down the image (glTF's), u along +x: MikkTSpace's tangent is +x,
    // and its sign makes B = w · N × T point up the image, +y here.
    let standard = load(uv_triangle([0.0, 1.0, 1.0, 1.0, 0.0, 0.0], None, true)).unwrap();
    assert_eq!(standard.len(), 3);
    for t in &standard {
        assert!(
            (t.truncate() - Vec3::X).length() < 1e-5 && t.w == 1.0,
            "{t}"
        );
    }
    // Mirrored in u: the tangent turns round and the sign keeps B up the image.
    let mirrored = load(uv_triangle([1.0, 1.0, 0.0, 1.0, 1.0, 0.0], None, true)).unwrap();
    for t in &mirrored {
        assert!(
            (t.truncate() - Vec3::NEG_X).length() < 1e-5 && t.w == -1.0,
            "{t}"
        );
    }
    // No normal map, no tangents to make.
    assert!(
        load(uv_triangle([0.0, 1.0, 1.0, 1.0, 0.0, 0.0], None, false))
            .unwrap()
            .is_empty()
    );
    // A file's own tangents win, made unit length with a ±1 sign.
    let own = vec![2.0, 0.0, 0.0, 0.5, 0.0, 3.0, 0.0, -2.0, 0.0, 0.0, 1.0, 1.0];
    let file = load(uv_triangle([0.0; 6], Some(("VEC4", own)), true)).unwrap();
    assert_eq!(file[0].to_array(), [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(file[1].to_array(), [0.0, 1.0, 0.0, -1.0]);
    // A TANGENT of the wrong type is refused, naming it.
    let err = load(uv_triangle([0.0; 6], Some(("VEC3", vec![1.0; 9])), true)).unwrap_err();
    assert!(err.to_string().contains("attributes.TANGENT"), "{err}");
}

/// One node's local transform at `t` under animation `anim` (the glTF spec: each
/// channel's sampler, LINEAR (slerp for rotations), STEP or CUBICSPLINE, held past its
/// ends), from the raw file.
fn spec_local(raw: &Raw, node: usize, anim: Option<usize>, t: f64) -> DMat4 {
    let n = &raw.json["nodes"][node];
    let f = |v: &Value| v.as_f64().unwrap();
    if let Some(m) = n["matrix"].as_array() {
        let m: Vec<f64> = m.iter().map(f).collect();
        return DMat4::from_cols_slice(&m);
    }
    let get = |k: &str, d: &[f64]| -> Vec<f64> {
        n[k].as_array()
            .map_or(d.to_vec(), |a| a.iter().map(f).collect())
    };
    let (mut tr, mut rot, mut sc) = (
        get("translation", &[0.0; 3]),
        get("rotation", &[0.0, 0.0, 0.0, 1.0]),
        get("scale", &[1.0; 3]),
    );
    if let Some(a) = anim.map(|a| &raw.json["animations"][a]) {
        for ch in a["channels"].as_array().unwrap() {
            if ch["target"]["node"].as_u64() != Some(node as u64) {
                continue;
            }
            let path = ch["target"]["path"].as_str().unwrap();
            if path == "weights" {
                continue;
            }
            let s = &a["samplers"][ch["sampler"].as_u64().unwrap() as usize];
            let mode = s["interpolation"].as_str().unwrap_or("LINEAR");
            let times: Vec<f64> = raw
                .read(s["input"].as_u64().unwrap() as usize)
                .iter()
                .map(|v| v[0])
                .collect();
            let out = raw.read(s["output"].as_u64().unwrap() as usize);
            let v = spec_sample(mode, path, &times, &out, t);
            match path {
                "translation" => tr = v,
                "rotation" => rot = v,
                _ => sc = v,
            }
        }
    }
    DMat4::from_scale_rotation_translation(
        DVec3::new(sc[0], sc[1], sc[2]),
        dquat(&rot).normalize(),
        DVec3::new(tr[0], tr[1], tr[2]),
    )
}

/// Every node's world transform at `t` (parents from the nodes' `children`).
fn spec_world(raw: &Raw, anim: Option<usize>, t: f64) -> Vec<DMat4> {
    let nodes = raw.json["nodes"].as_array().unwrap();
    let mut parent = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n["children"].as_array().into_iter().flatten() {
            parent[c.as_u64().unwrap() as usize] = Some(i);
        }
    }
    fn world(i: usize, parent: &[Option<usize>], local: &dyn Fn(usize) -> DMat4) -> DMat4 {
        match parent[i] {
            Some(p) => world(p, parent, local) * local(i),
            None => local(i),
        }
    }
    let local = |i: usize| spec_local(raw, i, anim, t);
    (0..nodes.len())
        .map(|i| world(i, &parent, &local))
        .collect()
}

#[test]
fn every_sample_poses_and_skins_as_the_spec_computed_from_the_file() {
    // Every joint and node where the spec puts it, and every skinned vertex (linear blend
    // of world(joint) · inverse bind), at several times of every clip, computed from the
    // raw file in f64 without Tendon's importer.
    let mut nodes_checked = 0;
    let mut vertices_checked = 0;
    for name in [
        "RiggedSimple.glb",
        "RiggedFigure.glb",
        "CesiumMan.glb",
        "Fox.glb",
        "RecursiveSkeletons.glb",
        "SimpleSkin.gltf",
        "InterpolationTest.glb",
        "BoxAnimated.glb",
        "SimpleMorph.gltf",
        "AnimatedMorphCube.glb",
        "AnimatedTriangle.gltf",
        "SimpleSparseAccessor.gltf",
    ] {
        let (Some(a), Some(raw)) = (load(name), Raw::open(name)) else {
            return;
        };
        let anims = raw.json["animations"].as_array().map_or(0, Vec::len);
        assert_eq!(a.clips.len(), anims, "{name}");
        for c in (0..anims).map(Some).chain(anims.eq(&0).then_some(None)) {
            let length = c.map_or(0.0, |c| a.clips[c].duration);
            for frac in [0.0, 0.23, 0.5, 0.81, 1.0] {
                let t = length * frac;
                let pose = a.pose(c, t, false);
                let world = a.world(&pose);
                let spec = spec_world(&raw, c, f64::from(t));
                assert_eq!(world.len(), spec.len(), "{name}: nodes");
                for (i, (w, s)) in world.iter().zip(&spec).enumerate() {
                    let w = tendon_core::glam::Mat4::from(*w).as_dmat4();
                    let scale = 1.0 + s.w_axis.truncate().length();
                    let d = (w - *s)
                        .to_cols_array()
                        .iter()
                        .map(|x| x.abs())
                        .fold(0.0, f64::max);
                    assert!(
                        d < 2e-4 * scale,
                        "{name} clip {c:?} at {t}: node {i} off by {d}"
                    );
                    nodes_checked += 1;
                }
                // Skinned meshes: the spec's blend of the joints' matrices.
                for (ni, n) in raw.json["nodes"].as_array().unwrap().iter().enumerate() {
                    let (Some(skin), Some(mesh)) = (n["skin"].as_u64(), n["mesh"].as_u64()) else {
                        continue;
                    };
                    let skin = &raw.json["skins"][skin as usize];
                    let joints: Vec<usize> = skin["joints"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|j| j.as_u64().unwrap() as usize)
                        .collect();
                    let ibm: Vec<DMat4> = match skin["inverseBindMatrices"].as_u64() {
                        Some(acc) => raw
                            .read(acc as usize)
                            .iter()
                            .map(|m| DMat4::from_cols_slice(m))
                            .collect(),
                        None => vec![DMat4::IDENTITY; joints.len()],
                    };
                    let palette: Vec<DMat4> = joints
                        .iter()
                        .zip(&ibm)
                        .map(|(&j, b)| spec[j] * *b)
                        .collect();
                    let ours = a.deform(ni, &pose, &world);
                    let prims = raw.json["meshes"][mesh as usize]["primitives"]
                        .as_array()
                        .unwrap();
                    assert_eq!(ours.len(), prims.len(), "{name}: primitives");
                    for (p, (got, _)) in prims.iter().zip(&ours) {
                        let at = &p["attributes"];
                        let read = |k: &str| raw.read(at[k].as_u64().unwrap() as usize);
                        let (pos, js, ws) = (read("POSITION"), read("JOINTS_0"), read("WEIGHTS_0"));
                        assert_eq!(got.len(), pos.len(), "{name}: vertices");
                        for (v, g) in got.iter().enumerate() {
                            let mut m = DMat4::ZERO;
                            for k in 0..4 {
                                m += palette[js[v][k] as usize] * ws[v][k];
                            }
                            let e = m.transform_point3(DVec3::new(pos[v][0], pos[v][1], pos[v][2]));
                            let d = (g.as_dvec3() - e).length();
                            assert!(
                                d < 2e-4 * (1.0 + e.length()),
                                "{name} clip {c:?} at {t}: vertex {v} off by {d}"
                            );
                            vertices_checked += 1;
                        }
                    }
                }
            }
        }
    }
    println!("{nodes_checked} node transforms and {vertices_checked} skinned vertices checked");
    assert!(nodes_checked > 1000 && vertices_checked > 10_000);
}
