//! Scenes by name or file: the built-in scenes, and glTF (`.gltf`, `.glb`) and
//! Scotty3D (`.js3d`) files spawned into the ECS (nodes as entities with transforms,
//! animations as tracks, skins and morph targets as skinned meshes).

use std::path::Path;

use bevy_ecs::prelude::*;

use crate::scenes;

mod character;
mod gltf;
mod js3d;
mod options;
mod retarget;
mod states;

pub use character::CharacterTemplate;
pub use gltf::{curve_tracks, spawn_gltf};
pub use js3d::spawn_js3d;
pub use options::{
    ClipFrom, ClipMix, ClipOptions, IkOptions, LoadOptions, OptionsError, Transition,
};
pub use states::{StatesOptions, beside as states_beside, machine_text};

/// What a loaded file may make the runtime create (the defaults when the world has no
/// such resource): each limit refused at load with the limit's name.
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoadLimits {
    /// Given to every emitter a loader spawns.
    pub particles: tendon_core::particles::ParticleLimits,
    /// Mesh vertices (morph targets' included) after instancing: every node that draws
    /// a mesh gets its own skinned output (positions and normals, 24 bytes a vertex)
    /// and its own morph targets, while the bind data is shared between them. 10
    /// million by default, about 250 MB of output.
    pub max_vertices: usize,
}

impl LoadLimits {
    /// The world's limits, or the defaults when it has none.
    pub fn of(world: &bevy_ecs::world::World) -> Self {
        world.get_resource::<Self>().copied().unwrap_or_default()
    }
}

impl Default for LoadLimits {
    fn default() -> Self {
        Self {
            particles: Default::default(),
            max_vertices: 10_000_000,
        }
    }
}

/// The file types [`spawn`] reads, as the user sees them in messages.
pub const FILE_TYPES: &str = ".gltf, .glb or .js3d";

/// Why a scene by name or file could not be spawned.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A built-in scene problem (unknown name or clip).
    #[error(transparent)]
    BuiltIn(#[from] scenes::SceneError),
    /// The file could not be imported.
    #[error(transparent)]
    Import(#[from] tendon_io::IoError),
    /// Another file's clip cannot play on the scene's characters.
    #[error(transparent)]
    Retarget(#[from] tendon_io::gltf::RetargetFileError),
    /// No character of the scene has a joint an option names.
    #[error("{scene}: no character has a joint `{joint}` (joints: {known})")]
    UnknownJoint {
        /// The scene.
        scene: String,
        /// The joint asked for.
        joint: String,
        /// The joints the scene's first character has.
        known: String,
    },
    /// The file has no such clip.
    #[error("{file}: no clip `{clip}` (clips: {known})")]
    UnknownClip {
        /// The file.
        file: String,
        /// The clip asked for.
        clip: String,
        /// The clips it has.
        known: String,
    },
    /// The file has no such skin.
    #[error("{file}: no skin {skin} (the file has {skins})")]
    NoSkin {
        /// The file.
        file: String,
        /// The skin asked for.
        skin: usize,
        /// How many it has.
        skins: usize,
    },
    /// The path is a folder, not a scene file.
    #[error("{0} is a folder, not a scene: name a {FILE_TYPES} file in it")]
    Folder(String),
    /// A file of a type Tendon does not read.
    #[error(
        "{path}: unsupported file type `{ext}` (Tendon reads {FILE_TYPES} files, or a built-in scene: {builtin})",
        builtin = scenes::NAMES.join(", ")
    )]
    Unsupported {
        /// The file.
        path: String,
        /// Its extension as written (empty when it has none).
        ext: String,
    },
    /// A file would make more vertices than the world's [`LoadLimits`] allow.
    #[error(
        "{file}: {vertices} mesh vertices after instancing (each node drawing a mesh gets its own skinned copy), over the limit of {limit} (raise LoadLimits::max_vertices, or --max-vertices in the program)"
    )]
    TooManyVertices {
        /// The file.
        file: String,
        /// How many its nodes would make.
        vertices: u64,
        /// The limit.
        limit: usize,
    },
    /// An emitter would make more particles than the world's [`LoadLimits`] allow (a
    /// step's spawns at load, or those alive within a run a command checks).
    #[error("emitter `{emitter}`: {source}")]
    Emitter {
        /// The emitter's name.
        emitter: String,
        /// Which limit, by how much.
        source: tendon_core::particles::ParticleError,
    },
    /// Load options that cannot be right for any scene (a negative fade time, say).
    #[error(transparent)]
    Options(#[from] OptionsError),
    /// A state machine file that cannot be used: where in it and what is wrong.
    #[error("{file}: {at}: {message}")]
    States {
        /// The state machine's file.
        file: String,
        /// The place in it (`states[1] 'move'`, `parameter 'speed'`).
        at: String,
        /// What is wrong there.
        message: String,
    },
    /// State machine options for a scene with no machine to take them.
    #[error(
        "{0}: no state machine for its characters (give one with --states FILE, or put NAME.states.json beside the scene)"
    )]
    NoStateMachine(String),
    /// A cross-fade or blend asked of a scene with nothing that plays clips.
    #[error("{0} has no characters or skeletons with clips to cross-fade or blend")]
    NothingToMix(String),
    /// Neither a built-in scene nor a path to a file.
    #[error(
        "unknown scene `{0}` (built-in scenes: {builtin}; or a {FILE_TYPES} file)",
        builtin = scenes::NAMES.join(", ")
    )]
    Unknown(String),
}

/// What [`spawn`] found worth telling the user, besides errors.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Loaded {
    /// One line each: things that loaded but will not show (an empty file, say).
    pub warnings: Vec<String>,
}

/// Spawns `scene` (a built-in name, or a `.gltf`/`.glb`/`.js3d` path) into `world`,
/// playing `clip` (a name, or an index for files; the first when omitted). File clips
/// loop.
///
/// ```
/// use tendon_ecs::{Headless, load, snapshot};
///
/// // A file: the Fox from the repository's assets, running.
/// let mut app = Headless::new();
/// let loaded = load::spawn(app.world_mut(), "../../assets/Fox.glb", Some("Run")).unwrap();
/// assert!(loaded.warnings.is_empty());
/// app.run_to(0.5, 1.0 / 60.0);
/// let snap = snapshot(app.world_mut());
/// assert_eq!(snap.skeletons[0].joints.len(), 24);
///
/// // A built-in scene by name; a clip the file lacks is a typed error.
/// load::spawn(app.world_mut(), "human", None).unwrap();
/// let err = load::spawn(app.world_mut(), "../../assets/Fox.glb", Some("Dance")).unwrap_err();
/// assert!(err.to_string().contains("no clip `Dance`"));
/// ```
pub fn spawn(world: &mut World, scene: &str, clip: Option<&str>) -> Result<Loaded, LoadError> {
    let before = world.entity_count();
    let mut loaded = Loaded::default();
    match source(scene)? {
        SceneSource::BuiltIn => {
            scenes::spawn(world, scene, clip)?;
            return Ok(loaded);
        }
        SceneSource::Gltf(path) => {
            let asset = tendon_io::gltf::load(path)?;
            spawn_gltf(world, &asset, scene, clip)?;
            loaded.warnings.extend(asset.warnings.iter().cloned());
        }
        SceneSource::Js3d(path) => spawn_js3d(world, &tendon_io::js3d::load(path)?)?,
    }
    if world.entity_count() == before {
        loaded
            .warnings
            .push(format!("{scene} holds nothing to animate or draw"));
    }
    Ok(loaded)
}

/// [`spawn`] with options: they are checked first, the limits go into the world, then
/// the scene is spawned with its clip, its characters mixed as the options say, and
/// its clock held at its ends where they clamp it.
pub fn spawn_with(
    world: &mut World,
    scene: &str,
    options: &LoadOptions,
) -> Result<Loaded, LoadError> {
    options.clips.validate()?;
    options.ik.validate()?;
    options.states.validate()?;
    if options.states.wanted() && (options.clips.mix.is_some() || options.clips.clip.is_some()) {
        return Err(OptionsError::StatesAndMix.into());
    }
    world.insert_resource(options.limits);
    // A state machine goes on this scene's characters only, not on those already there.
    let earlier: std::collections::HashSet<Entity> = world
        .query_filtered::<Entity, With<crate::character::Character>>()
        .iter(world)
        .collect();
    let (loaded, clips) = match &options.clips.from {
        None => (
            spawn(world, scene, options.clips.clip.as_deref())?,
            options.clips.clone(),
        ),
        Some(from) => {
            let (loaded, name) = spawn_retargeted(world, scene, from)?;
            let clips = ClipOptions {
                clip: Some(name),
                ..options.clips.clone()
            };
            (loaded, clips)
        }
    };
    options::mix_clips(world, scene, &clips)?;
    if options.clips.mix.is_none() {
        states::add_state_machines(world, scene, &options.states, &earlier)?;
    }
    options::add_ik(world, scene, &options.ik)?;
    if options.clips.clamp
        && let Some(mut clock) = world.get_resource_mut::<crate::clock::Clock>()
    {
        clock.loop_range = None;
    }
    Ok(loaded)
}

/// A glTF scene spawned with another file's clip retargeted onto its first skin and
/// playing; the clip's name in the scene.
fn spawn_retargeted(
    world: &mut World,
    scene: &str,
    from: &ClipFrom,
) -> Result<(Loaded, String), LoadError> {
    let SceneSource::Gltf(path) = source(scene)? else {
        // Scotty3D skeletons: the scene as it is, then the clip on each skeleton.
        let loaded = spawn(world, scene, None)?;
        let name = retarget::play_on_skeletons(world, scene, from)?;
        return Ok((loaded, name));
    };
    let mut asset = tendon_io::gltf::load(path)?;
    let src = tendon_io::gltf::load(&from.file)?;
    let src_file = from.file.display().to_string();
    let r = tendon_io::gltf::FileRetarget::new(
        &src,
        &asset,
        (&src_file, scene),
        &tendon_io::maps::MapFile::default(),
    )?;
    let stem = from
        .file
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let i = r.add_clip(&src, &src_file, &from.clip, &mut asset, &stem)?;
    let name = asset.clips[i].name.clone();
    spawn_gltf(world, &asset, scene, Some(&name))?;
    let mut loaded = Loaded::default();
    loaded.warnings.extend(asset.warnings.iter().cloned());
    loaded.warnings.extend(src.warnings.iter().cloned());
    Ok((loaded, name))
}

/// What a scene argument names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneSource<'a> {
    /// A built-in scene ([`scenes::NAMES`]).
    BuiltIn,
    /// A `.gltf` or `.glb` file.
    Gltf(&'a Path),
    /// A Scotty3D `.js3d` file.
    Js3d(&'a Path),
}

/// Tells what `scene` names, or why it is none of the things Tendon opens (a folder,
/// another file type, an unknown name). Reads nothing but the file system's metadata.
pub fn source(scene: &str) -> Result<SceneSource<'_>, LoadError> {
    if scenes::NAMES.contains(&scene) {
        return Ok(SceneSource::BuiltIn);
    }
    let path = Path::new(scene);
    if path.is_dir() {
        return Err(LoadError::Folder(scene.to_owned()));
    }
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
    match ext.as_deref().map(str::to_ascii_lowercase).as_deref() {
        Some("gltf" | "glb") => Ok(SceneSource::Gltf(path)),
        Some("js3d") => Ok(SceneSource::Js3d(path)),
        _ if path.exists() || ext.is_some() => Err(LoadError::Unsupported {
            path: scene.to_owned(),
            ext: ext.map_or_else(String::new, |e| format!(".{e}")),
        }),
        _ => Err(LoadError::Unknown(scene.to_owned())),
    }
}
