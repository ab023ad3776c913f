//! Retargeting: CesiumMan's walk (from `../shared/gltf`) on RiggedFigure, a rig of the
//! same convention with other proportions, and on a copy of RiggedFigure whose shins and
//! feet are half as long again (its hips left where they are, so it stands lower). Prints the bone map, then for each target how far each foot lands
//! from the source's scaled contact over the clip, with the IK fix-up and without it.
//!
//! `cargo run --release -p tendon --example retarget`

use std::path::Path;

use tendon::core::animation::{SamplingCache, SamplingJob};
use tendon::core::glam::{Affine3A, Vec3};
use tendon::core::retarget::{BoneMap, RetargetOptions, Retargeter};
use tendon::core::skeleton::{JointRig, LocalToModelJob, Transform};

fn models(rig: &JointRig, pose: &[Transform]) -> Vec<Affine3A> {
    let locals: Vec<Affine3A> = pose.iter().map(Transform::to_affine).collect();
    let mut out = vec![Affine3A::IDENTITY; rig.len()];
    LocalToModelJob {
        parents: &rig.parents,
        locals: &locals,
        root: Affine3A::IDENTITY,
        models: &mut out,
    }
    .run()
    .expect("a rig from a file is parents first");
    out
}

fn main() {
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/gltf");
    let load = |f: &str| {
        tendon::io::gltf::load(&shared.join(f))
            .unwrap_or_else(|e| panic!("{f} loads from ../shared/gltf: {e}"))
    };
    let (cesium, figure) = (load("CesiumMan.glb"), load("RiggedFigure.glb"));
    let source = cesium.skin_rig(0).expect("CesiumMan has a skin");
    let walk = cesium.rig_clip(&source, 0).expect("CesiumMan walks");
    let target = figure.skin_rig(0).expect("RiggedFigure has a skin").rig;
    // A RiggedFigure with longer legs: each knee, ankle and toe 1.5x as far from its parent.
    let mut long = target.clone();
    for (j, name) in target.names.iter().enumerate() {
        if name.starts_with("leg_joint") && !name.ends_with("_1") {
            long.rest[j].translation *= 1.5;
        }
    }
    for (label, rig) in [
        ("RiggedFigure", &target),
        ("RiggedFigure, legs 1.5x", &long),
    ] {
        let map = BoneMap::new(&source.rig, rig, &[]).expect("the rigs share a convention");
        if std::ptr::eq(rig, &target) {
            for (j, p) in map.sources.iter().enumerate() {
                if let Some(p) = p {
                    println!("  {} <- {}", rig.names[j], source.rig.names[p.a as usize]);
                }
            }
        }
        let feet: Vec<(usize, usize)> = ["leg_joint_L_3", "leg_joint_R_3"]
            .iter()
            .filter_map(|f| {
                let t = rig.names.iter().position(|n| n == f)?;
                Some((map.sources[t]?.a as usize, t))
            })
            .collect();
        for feet_ik in [true, false] {
            let options = RetargetOptions {
                feet: feet_ik,
                ..RetargetOptions::default()
            };
            let r = Retargeter::new(&source.rig, rig, map.clone(), options).expect("a retargeter");
            let (h, v) = r.scale();
            let (rest_s, rest_t) = (
                models(&source.rig, &source.rig.rest),
                models(rig, &rig.rest),
            );
            let mut worst = 0.0f32;
            let mut pose = source.rig.rest.clone();
            let mut out = rig.rest.clone();
            for k in 0..=40 {
                let t = walk.duration() * k as f32 / 40.0;
                SamplingJob {
                    clip: &walk,
                    time: t,
                    cache: &mut SamplingCache::default(),
                    rest: &source.rig.rest,
                    out: &mut pose,
                }
                .run()
                .expect("the clip fits its rig");
                r.run(&pose, &mut out).expect("poses fit their rigs");
                let (ms, mt) = (models(&source.rig, &pose), models(rig, &out));
                for &(fs, ft) in &feet {
                    let d = Vec3::from(ms[fs].translation) - Vec3::from(rest_s[fs].translation);
                    let goal =
                        Vec3::from(rest_t[ft].translation) + Vec3::new(d.x * h, d.y * v, d.z * h);
                    worst = worst.max(goal.distance(mt[ft].translation.into()));
                }
            }
            println!(
                "{label}: travel scaled {h:.3}, feet at most {:.2} cm from the source's scaled contacts {}",
                worst * 100.0,
                if feet_ik {
                    "with the IK fix-up"
                } else {
                    "without it"
                }
            );
        }
    }
}
