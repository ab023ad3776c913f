//! `tendon info`: what a scene file holds (clips with durations, skins and joints,
//! meshes and morph targets; for js3d, transforms, skeletons, emitters, splines), read
//! by the importers without spawning anything.

use clap::Args;
use serde::Serialize;
use tendon::ecs::{load, scenes};
use tendon::io as tendon_io;

use crate::args::SCENE_HELP;
use crate::error::{print_json, say};

/// `tendon info`'s arguments.
#[derive(Args, Debug)]
pub struct InfoArgs {
    #[arg(help = SCENE_HELP, required_unless_present = "map")]
    pub scene: Option<String>,
    /// Instead of a scene: the bone map `tendon retarget SRC --onto DST` would use, and
    /// the joints it leaves unmapped on each side.
    #[arg(long, num_args = 2, value_names = ["SRC", "DST"], conflicts_with = "states")]
    pub map: Option<Vec<std::path::PathBuf>>,
    /// With `--map`: a bone map file applied on top (see docs/retargeting.md).
    #[arg(long = "map-file", value_name = "FILE", requires = "map")]
    pub map_file: Option<std::path::PathBuf>,
    /// Print JSON (otherwise one line per item).
    #[arg(long)]
    pub json: bool,
    /// A state machine to check against the scene's clips and list (default:
    /// NAME.states.json beside the scene, where there is one).
    #[arg(long, value_name = "FILE")]
    pub states: Option<std::path::PathBuf>,
}

/// Prints the scene's inventory.
pub fn print(args: &InfoArgs) -> crate::error::Result<()> {
    if let Some([src, dst]) = args.map.as_deref() {
        return print_map(src, dst, args.map_file.as_deref(), args.json);
    }
    let scene = args.scene.as_deref().unwrap_or_default();
    let mut inventory = info(scene)?;
    inventory.state_machine = machine(scene, args.states.as_deref(), &inventory.clips)?;
    if args.json {
        print_json(&inventory)
    } else {
        say(inventory.to_string().trim_end())
    }
}

/// A file's inventory, as printed (`--json` prints this structure).
#[derive(Debug, Serialize)]
pub struct Info {
    /// The scene as given.
    pub scene: String,
    /// `glTF`, `js3d` or `built-in`.
    pub format: &'static str,
    /// Clips, in the order `--clip` indexes them.
    pub clips: Vec<ClipInfo>,
    /// Skins or skeletons.
    pub skeletons: Vec<SkeletonInfo>,
    /// Meshes.
    pub meshes: Vec<MeshInfo>,
    /// Particle emitters (js3d).
    pub emitters: usize,
    /// Nodes or transforms.
    pub nodes: usize,
    /// The state machine beside the scene (or given), checked against its clips.
    pub state_machine: Option<MachineInfo>,
}

/// A state machine's states and parameters.
#[derive(Debug, Serialize)]
pub struct MachineInfo {
    /// Its file.
    pub file: String,
    /// The state it starts in.
    pub initial: String,
    /// Each state: its name and what it plays.
    pub states: Vec<(String, String)>,
    /// Each parameter: its name, kind and default.
    pub parameters: Vec<(String, String, f32)>,
    /// How many transitions.
    pub transitions: usize,
}

/// The state machine for `scene` (`file`, else the one beside it), read against the
/// scene's clips.
fn machine(
    scene: &str,
    file: Option<&std::path::Path>,
    clips: &[ClipInfo],
) -> Result<Option<MachineInfo>, load::LoadError> {
    use tendon::core::animation::Motion;
    let Some((shown, text)) = load::machine_text(scene, file)? else {
        return Ok(None);
    };
    let failed = |at: &str, message: String| load::LoadError::States {
        file: shown.clone(),
        at: at.to_owned(),
        message,
    };
    let names: Vec<&str> = clips.iter().map(|c| c.name.as_str()).collect();
    let def = tendon_io::states::parse(&text, &names).map_err(|e| failed(&e.at, e.message))?;
    let clip = |i: usize| names.get(i).copied().unwrap_or("?").to_owned();
    let param = |i: usize| {
        def.params
            .get(i)
            .map_or("?", |p| p.name.as_str())
            .to_owned()
    };
    Ok(Some(MachineInfo {
        file: shown,
        initial: def.states[def.initial].name.clone(),
        states: def
            .states
            .iter()
            .map(|s| {
                let plays = match &s.motion {
                    Motion::Clip { clip: c, mode } => format!("clip `{}` ({mode:?})", clip(*c)),
                    Motion::Line { param: p, points } => format!(
                        "1D blend on `{}`: {}",
                        param(*p),
                        points
                            .iter()
                            .map(|(c, v)| format!("`{}` at {v}", clip(*c)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    Motion::Plane { params, points } => format!(
                        "2D blend on `{}`, `{}`: {}",
                        param(params[0]),
                        param(params[1]),
                        points
                            .iter()
                            .map(|(c, v)| format!("`{}` at ({}, {})", clip(*c), v.x, v.y))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                };
                (s.name.clone(), plays)
            })
            .collect(),
        parameters: def
            .params
            .iter()
            .map(|p| (p.name.clone(), p.kind.name().to_owned(), p.default))
            .collect(),
        transitions: def.transitions.len(),
    }))
}

/// One clip.
#[derive(Debug, Serialize)]
pub struct ClipInfo {
    /// Its name.
    pub name: String,
    /// Last key, seconds (`None` where only a run tells, as for built-in scenes).
    pub seconds: Option<f32>,
    /// Animated channels.
    pub channels: usize,
}

/// One skin (glTF) or skeleton (js3d).
#[derive(Debug, Serialize)]
pub struct SkeletonInfo {
    /// Its name.
    pub name: String,
    /// Joints or bones.
    pub joints: usize,
    /// IK handles (js3d).
    pub ik_handles: usize,
}

/// One mesh.
#[derive(Debug, Serialize)]
pub struct MeshInfo {
    /// Its name.
    pub name: String,
    /// Vertices over every primitive.
    pub vertices: usize,
    /// Triangles over every primitive.
    pub triangles: usize,
    /// Morph targets (the most of any primitive).
    pub morph_targets: usize,
    /// Skinned (to a skin or skeleton).
    pub skinned: bool,
}

/// The inventory of `scene` (a file, or a built-in name).
pub fn info(scene: &str) -> Result<Info, load::LoadError> {
    match load::source(scene)? {
        load::SceneSource::BuiltIn => built_in(scene),
        load::SceneSource::Gltf(path) => Ok(gltf(scene, &tendon_io::gltf::load(path)?)),
        load::SceneSource::Js3d(path) => Ok(js3d(scene, &tendon_io::js3d::load(path)?)),
    }
}

/// A built-in scene, spawned into a world and counted.
fn built_in(scene: &str) -> Result<Info, load::LoadError> {
    use tendon::ecs::bevy_ecs::name::Name;
    use tendon::ecs::bevy_ecs::prelude::*;
    use tendon::ecs::bevy_transform::components::Transform;
    use tendon::ecs::{Emitter, Headless, IkHandle, RigidMesh, Skeleton, SkinnedMesh};
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), scene, None)?;
    let world = app.world_mut();
    let handles: Vec<Entity> = world
        .query::<&IkHandle>()
        .iter(world)
        .map(|h| h.skeleton)
        .collect();
    let name = |n: Option<&Name>| n.map_or_else(String::new, |n| n.as_str().to_owned());
    let mut skeletons: Vec<(Entity, SkeletonInfo)> = world
        .query::<(Entity, &Skeleton, Option<&Name>)>()
        .iter(world)
        .map(|(e, s, n)| {
            (
                e,
                SkeletonInfo {
                    name: name(n),
                    joints: s.rig.bones.len(),
                    ik_handles: handles.iter().filter(|&&h| h == e).count(),
                },
            )
        })
        .collect();
    skeletons.sort_by_key(|(e, _)| *e);
    let mut meshes: Vec<(Entity, MeshInfo)> = world
        .query::<(Entity, &SkinnedMesh, Option<&Name>)>()
        .iter(world)
        .map(|(e, m, n)| {
            (
                e,
                MeshInfo {
                    name: name(n),
                    vertices: m.bind_positions.len(),
                    triangles: m.indices.len() / 3,
                    morph_targets: 0,
                    skinned: true,
                },
            )
        })
        .collect();
    meshes.extend(
        world
            .query::<(Entity, &RigidMesh, Option<&Name>)>()
            .iter(world)
            .map(|(e, m, n)| {
                (
                    e,
                    MeshInfo {
                        name: name(n),
                        vertices: m.positions.len(),
                        triangles: m.indices.len() / 3,
                        morph_targets: 0,
                        skinned: false,
                    },
                )
            }),
    );
    meshes.sort_by_key(|(e, _)| *e);
    Ok(Info {
        scene: scene.to_owned(),
        format: "built-in",
        // Built-in clips are procedural: a run tells their length.
        clips: scenes::clips(scene)
            .iter()
            .map(|c| ClipInfo {
                name: (*c).to_owned(),
                seconds: None,
                channels: 0,
            })
            .collect(),
        skeletons: skeletons.into_iter().map(|(_, s)| s).collect(),
        meshes: meshes.into_iter().map(|(_, m)| m).collect(),
        emitters: world.query::<&Emitter>().iter(world).count(),
        nodes: world.query::<&Transform>().iter(world).count(),
        state_machine: None,
    })
}

fn gltf(scene: &str, a: &tendon_io::gltf::Asset) -> Info {
    let skinned = |m: usize| {
        a.nodes
            .iter()
            .any(|n| n.mesh == Some(m) && n.skin.is_some())
    };
    Info {
        scene: scene.to_owned(),
        format: "glTF",
        clips: a
            .clips
            .iter()
            .map(|c| ClipInfo {
                name: c.name.clone(),
                seconds: Some(c.duration),
                channels: c.channels.len(),
            })
            .collect(),
        skeletons: a
            .skins
            .iter()
            .map(|s| SkeletonInfo {
                name: s.name.clone(),
                joints: s.joints.len(),
                ik_handles: 0,
            })
            .collect(),
        meshes: a
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| MeshInfo {
                name: m.name.clone(),
                vertices: m.primitives.iter().map(|p| p.positions.len()).sum(),
                triangles: m.primitives.iter().map(|p| p.indices.len() / 3).sum(),
                morph_targets: m
                    .primitives
                    .iter()
                    .map(|p| p.targets.len())
                    .max()
                    .unwrap_or(0),
                skinned: skinned(i),
            })
            .collect(),
        emitters: 0,
        nodes: a.nodes.len(),
        state_machine: None,
    }
}

fn js3d(scene: &str, s: &tendon_io::js3d::Scene) -> Info {
    let channels = s.splines.len();
    let last = s
        .splines
        .iter()
        .filter_map(|sp| sp.knots.last_time())
        .fold(0.0f32, f32::max);
    let mesh = |name: &str, m: &tendon_io::js3d::TriMesh, skinned| MeshInfo {
        name: name.to_owned(),
        vertices: m.positions.len(),
        triangles: m.indices.len() / 3,
        morph_targets: 0,
        skinned,
    };
    Info {
        scene: scene.to_owned(),
        format: "js3d",
        // Scotty3D keys one animation, in frames at the clock's default 24 a second.
        clips: (channels > 0)
            .then(|| ClipInfo {
                name: "animator".into(),
                seconds: Some(last / 24.0),
                channels,
            })
            .into_iter()
            .collect(),
        skeletons: s
            .skinned_meshes
            .iter()
            .map(|(n, m)| SkeletonInfo {
                name: n.clone(),
                joints: m.skeleton.bones.len(),
                ik_handles: m.skeleton.handles.len(),
            })
            .collect(),
        meshes: s
            .meshes
            .iter()
            .map(|(n, m)| mesh(n, m, false))
            .chain(s.skinned_meshes.iter().map(|(n, m)| mesh(n, &m.mesh, true)))
            .collect(),
        emitters: s.particles.len(),
        nodes: s.transforms.len(),
        state_machine: None,
    }
}

impl std::fmt::Display for Info {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} ({}): {} clips, {} skeletons, {} meshes, {} emitters, {} nodes",
            self.scene,
            self.format,
            self.clips.len(),
            self.skeletons.len(),
            self.meshes.len(),
            self.emitters,
            self.nodes
        )?;
        for (i, c) in self.clips.iter().enumerate() {
            match c.seconds {
                Some(s) => writeln!(
                    f,
                    "clip {i} `{}`: {s:.3} s, {} channels",
                    c.name, c.channels
                )?,
                None => writeln!(f, "clip {i} `{}`", c.name)?,
            }
        }
        for (i, s) in self.skeletons.iter().enumerate() {
            write!(f, "skeleton {i} `{}`: {} joints", s.name, s.joints)?;
            if s.ik_handles > 0 {
                write!(f, ", {} IK handles", s.ik_handles)?;
            }
            writeln!(f)?;
        }
        for (i, m) in self.meshes.iter().enumerate() {
            writeln!(
                f,
                "mesh {i} `{}`: {} vertices, {} triangles, {} morph targets{}",
                m.name,
                m.vertices,
                m.triangles,
                m.morph_targets,
                if m.skinned { ", skinned" } else { "" }
            )?;
        }
        if let Some(sm) = &self.state_machine {
            writeln!(
                f,
                "state machine {}: {} states, {} parameters, {} transitions, starts in `{}`",
                sm.file,
                sm.states.len(),
                sm.parameters.len(),
                sm.transitions,
                sm.initial
            )?;
            for (name, plays) in &sm.states {
                writeln!(f, "state `{name}`: {plays}")?;
            }
            for (name, kind, default) in &sm.parameters {
                match kind.as_str() {
                    "trigger" => writeln!(f, "parameter `{name}`: trigger")?,
                    _ => writeln!(f, "parameter `{name}`: {kind}, default {default}")?,
                }
            }
        }
        Ok(())
    }
}

/// A bone map as printed (`--json` prints this structure).
#[derive(Debug, Serialize)]
pub struct MapInfo {
    /// Per target joint: its name, what it takes its motion from and how.
    pub joints: Vec<MapEntry>,
    /// Target joints left unmapped (they keep the target's pose).
    pub unmapped_target: Vec<String>,
    /// Source joints no target joint takes its motion from.
    pub unmapped_source: Vec<String>,
    /// The hips' travel scale, across and up.
    pub scale: (f32, f32),
}

/// One mapped target joint.
#[derive(Debug, Serialize)]
pub struct MapEntry {
    /// The target joint.
    pub target: String,
    /// The source joint (or the first of two on a chain).
    pub source: String,
    /// The second source joint on a chain, and how far towards it.
    pub towards: Option<(String, f32)>,
    /// `explicit`, `name` or `chain`.
    pub by: &'static str,
}

fn print_map(
    src: &std::path::Path,
    dst: &std::path::Path,
    file: Option<&std::path::Path>,
    json: bool,
) -> crate::error::Result<()> {
    use tendon::core::retarget::MappedBy;
    let (sa, ta) = (super::retarget::asset(src)?, super::retarget::asset(dst)?);
    let fr = super::retarget::between((&sa, src), (&ta, dst), file)?;
    let (s, t, r) = (&fr.source, &fr.target, &fr.retargeter);
    let map = r.map();
    let name = |rig: &tendon::core::skeleton::JointRig, j: u32| rig.names[j as usize].clone();
    let joints = map
        .sources
        .iter()
        .zip(&map.how)
        .enumerate()
        .filter_map(|(j, (p, how))| {
            let p = (*p)?;
            Some(MapEntry {
                target: name(&t.rig, j as u32),
                source: name(&s.rig, p.a),
                towards: (p.a != p.b).then(|| (name(&s.rig, p.b), p.f)),
                by: match how {
                    Some(MappedBy::Explicit) => "explicit",
                    Some(MappedBy::Chain) => "chain",
                    _ => "name",
                },
            })
        })
        .collect();
    let info = MapInfo {
        joints,
        unmapped_target: map
            .unmapped_target()
            .into_iter()
            .map(|j| name(&t.rig, j))
            .collect(),
        unmapped_source: map
            .unmapped_source(s.rig.len())
            .into_iter()
            .map(|j| name(&s.rig, j))
            .collect(),
        scale: r.scale(),
    };
    if json {
        return print_json(&info);
    }
    say(format_args!(
        "map {} -> {}: {} of {} target joints mapped, travel scaled {:.3} across and {:.3} up",
        src.display(),
        dst.display(),
        info.joints.len(),
        t.rig.len(),
        info.scale.0,
        info.scale.1
    ))?;
    for e in &info.joints {
        match &e.towards {
            Some((b, f)) => say(format_args!(
                "  {} <- {f:.2} of the way from {} to {b} ({})",
                e.target, e.source, e.by
            ))?,
            None => say(format_args!("  {} <- {} ({})", e.target, e.source, e.by))?,
        }
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_owned()
        } else {
            v.join(", ")
        }
    };
    say(format_args!(
        "unmapped target joints: {}",
        list(&info.unmapped_target)
    ))?;
    say(format_args!(
        "unmapped source joints: {}",
        list(&info.unmapped_source)
    ))
}
