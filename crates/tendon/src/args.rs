//! What the commands share on the command line: the scene and its load options, the
//! frames of a bake or render, the limits of a run, and the value parsers that check
//! every number as clap reads it (a [`RangeError`] becomes `--flag must be ..., not X`).

use clap::Args;
use tendon::core::glam::Vec3;
use tendon::ecs::LoadLimits;
use tendon::load::{
    ClipFrom, ClipMix, ClipOptions, IkOptions, LoadOptions, StatesOptions, Transition,
};

/// What a scene argument accepts.
pub const SCENE_HELP: &str =
    "A built-in scene (default, human, waterfall, crowd, terrain) or a .gltf, .glb or .js3d file";

/// Ticks one command may run unless `--max-ticks` says otherwise: 4.6 hours of
/// simulated time at 60 ticks a second. It bounds the wait a mistyped number can cause.
pub const DEFAULT_MAX_TICKS: u64 = 1_000_000;

/// Emitter steps one command may run unless `--max-substeps` says otherwise: 83
/// minutes of a Scotty3D emitter stepping every 1/100 s. A step costs about 0.1 ms even
/// with few particles, so a file's step size of 10⁻⁶ s would turn `--seconds 1` into
/// minutes of stepping.
pub const DEFAULT_MAX_SUBSTEPS: u64 = 500_000;

/// Frames one bake or render may make unless `--max-frames` says otherwise: 69 minutes
/// at 24 fps. The default scene bakes to about 13 KB a frame, so the limit bounds such a
/// bake near 1.3 GB (1,000 s at 1,000 fps would have needed 13 GB).
pub const DEFAULT_MAX_FRAMES: u64 = 100_000;

/// Frame sizes the program accepts, a side.
pub const MAX_SIDE: u32 = 8192;

/// A value out of its range: clap reports it as `--flag` and this text (which ends with
/// the value as read).
#[derive(Debug)]
pub struct RangeError(pub String);

impl std::fmt::Display for RangeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RangeError {}

type Parsed<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Seconds as a number or a fraction (`1/60`).
fn number_of_seconds(text: &str) -> Parsed<f64> {
    let parse = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{text}` is not a number of seconds"))
    };
    Ok(match text.split_once('/') {
        Some((a, b)) => parse(a)? / parse(b)?,
        None => parse(text)?,
    })
}

/// A time: finite seconds >= 0, as a number or a fraction.
pub fn time(text: &str) -> Parsed<f64> {
    let t = number_of_seconds(text)?;
    if t.is_finite() && t >= 0.0 {
        Ok(t)
    } else {
        Err(Box::new(RangeError(format!(
            "must be a finite number of seconds >= 0, not {t}"
        ))))
    }
}

/// A tick: positive seconds, as a number or a fraction.
pub fn tick(text: &str) -> Parsed<f64> {
    let t = number_of_seconds(text)?;
    if t.is_finite() && t > 0.0 {
        Ok(t)
    } else {
        Err(Box::new(RangeError(format!(
            "must be a positive number of seconds, not {t}"
        ))))
    }
}

/// Frames per second: in (0, 1000].
pub fn fps(text: &str) -> Parsed<f32> {
    let fps: f32 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number"))?;
    if fps.is_finite() && fps > 0.0 && fps <= 1000.0 {
        Ok(fps)
    } else {
        Err(Box::new(RangeError(format!(
            "must be in (0, 1000], not {fps}"
        ))))
    }
}

/// Worker threads: a count, or `None` for one per core.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Threads(pub Option<usize>);

/// Worker threads: 0 (one per core) to four per core.
pub fn threads(text: &str) -> Parsed<Threads> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let most = 4 * cores;
    let out_of_range = || {
        RangeError(format!(
            "must be 0 (one per core) to {most} (4 per core on {cores} cores), not {text}"
        ))
    };
    let n: i128 = text.trim().parse().map_err(|_| out_of_range())?;
    match usize::try_from(n) {
        Ok(0) => Ok(Threads(None)),
        Ok(n) if n <= most => Ok(Threads(Some(n))),
        _ => Err(Box::new(out_of_range())),
    }
}

/// A frame or window size, `WIDTHxHEIGHT`, each side 1 to [`MAX_SIDE`].
pub fn size(text: &str) -> Parsed<(u32, u32)> {
    let (w, h) = text
        .split_once('x')
        .and_then(|(w, h)| Some((w.trim().parse::<u64>().ok()?, h.trim().parse::<u64>().ok()?)))
        .ok_or_else(|| {
            RangeError(format!(
                "must be WIDTHxHEIGHT (for example 960x540), not `{text}`"
            ))
        })?;
    let side = 1..=u64::from(MAX_SIDE);
    if side.contains(&w) && side.contains(&h) {
        Ok((w as u32, h as u32))
    } else {
        Err(Box::new(RangeError(format!(
            "{text}: each side must be 1 to {MAX_SIDE} pixels"
        ))))
    }
}

/// A point `X,Y,Z` of three finite numbers.
pub fn point(text: &str) -> Parsed<Vec3> {
    let parts: Vec<Option<f32>> = text
        .split(',')
        .map(|p| p.trim().parse::<f32>().ok().filter(|x| x.is_finite()))
        .collect();
    match parts.as_slice() {
        [Some(x), Some(y), Some(z)] => Ok(Vec3::new(*x, *y, *z)),
        _ => Err(Box::new(RangeError(format!(
            "must be X,Y,Z (three finite numbers, for example 1,1.6,2), not `{text}`"
        )))),
    }
}

/// Joint names `NAME,NAME,...`, none empty.
pub fn joint_names(text: &str) -> Parsed<JointNames> {
    let names: Vec<String> = text.split(',').map(|n| n.trim().to_owned()).collect();
    if names.iter().any(String::is_empty) {
        return Err(Box::new(RangeError(format!(
            "must be joint names separated by commas (for example foot_l,foot_r), not `{text}`"
        ))));
    }
    Ok(JointNames(names))
}

/// `FILE:CLIP` (split at the last colon): another file's clip, for `--clip-from`.
pub fn clip_from(text: &str) -> Parsed<ClipFrom> {
    match text.rsplit_once(':') {
        Some((file, clip)) if !file.is_empty() && !clip.is_empty() => Ok(ClipFrom {
            file: file.into(),
            clip: clip.to_owned(),
        }),
        _ => Err(Box::new(RangeError(format!(
            "must be FILE:CLIP (for example ../shared/gltf/CesiumMan.glb:animation0), not `{text}`"
        )))),
    }
}

/// Joint names, in the order given.
#[derive(Debug, Clone, PartialEq)]
pub struct JointNames(pub Vec<String>);

/// Clips and their weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights(pub Vec<(String, f32)>);

/// `CLIP:WEIGHT,CLIP:WEIGHT,...`, each weight finite and >= 0.
pub fn weights(text: &str) -> Parsed<Weights> {
    let weights = text
        .split(',')
        .map(|item| {
            item.split_once(':')
                .and_then(|(n, w)| Some((n.trim().to_owned(), w.trim().parse::<f32>().ok()?)))
                .filter(|(_, w)| w.is_finite() && *w >= 0.0)
                .ok_or_else(|| {
                    RangeError(format!(
                        "must be CLIP:WEIGHT,... with weights >= 0, not `{text}`"
                    ))
                })
        })
        .collect::<Result<_, _>>()?;
    Ok(Weights(weights))
}

/// A state machine parameter over time: `NAME=VALUE` (all the time) or
/// `NAME=VALUE@SECONDS,VALUE@SECONDS,...` (keys, linear between, held past the ends).
pub fn param(text: &str) -> Parsed<tendon::core::animation::ParamKeys> {
    let bad = || {
        Box::new(RangeError(format!(
            "must be NAME=VALUE or NAME=VALUE@SECONDS,... (times ascending, numbers finite), not `{text}`"
        )))
    };
    let (name, values) = text.split_once('=').ok_or_else(bad)?;
    let name = name.trim();
    if name.is_empty() {
        return Err(bad());
    }
    let mut keys = Vec::new();
    for key in values.split(',') {
        let (v, t) = match key.split_once('@') {
            Some((v, t)) => (v, Some(t)),
            None => (key, None),
        };
        let v: f32 = v.trim().parse().map_err(|_| bad())?;
        let t = match t {
            Some(t) => time(t)? as f32,
            None if values.contains(',') => return Err(bad()),
            None => 0.0,
        };
        if !v.is_finite() || keys.last().is_some_and(|&(lt, _): &(f32, f32)| t < lt) {
            return Err(bad());
        }
        keys.push((t, v));
    }
    Ok(tendon::core::animation::ParamKeys {
        name: name.to_owned(),
        keys,
    })
}

/// A trigger at a time: `NAME@SECONDS`.
pub fn trigger(text: &str) -> Parsed<(String, f32)> {
    match text.split_once('@') {
        Some((name, t)) if !name.trim().is_empty() => Ok((name.trim().to_owned(), time(t)? as f32)),
        _ => Err(Box::new(RangeError(format!(
            "must be NAME@SECONDS, not `{text}`"
        )))),
    }
}

/// Where meshes are skinned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Skinning {
    /// The vertex shader on a real GPU, the CPU on a software rasteriser.
    Auto,
    /// The vertex shader.
    Gpu,
    /// The Skin set, on the CPU.
    Cpu,
}

/// `--skinning`: `auto`, `gpu` or `cpu`.
pub fn skinning(text: &str) -> Parsed<Skinning> {
    match text {
        "auto" => Ok(Skinning::Auto),
        "gpu" => Ok(Skinning::Gpu),
        "cpu" => Ok(Skinning::Cpu),
        _ => Err(Box::new(RangeError(format!(
            "must be auto, gpu or cpu, not `{text}`"
        )))),
    }
}

/// How far one command may go: ticks, emitter steps and frames.
#[derive(Args, Debug, Clone, Copy)]
pub struct Limits {
    /// Most ticks one command may run (a longer run is refused before it starts).
    #[arg(long, global = true, default_value_t = DEFAULT_MAX_TICKS)]
    pub max_ticks: u64,
    /// Most emitter steps one command may run, all emitters together (a run that would
    /// take more is refused before it starts).
    #[arg(long, global = true, default_value_t = DEFAULT_MAX_SUBSTEPS)]
    pub max_substeps: u64,
    /// Most frames one bake or render may make (a longer one is refused before it
    /// starts: a bake keeps every frame in memory until it writes the file).
    #[arg(long, global = true, default_value_t = DEFAULT_MAX_FRAMES)]
    pub max_frames: u64,
}

/// What to load and how its clip plays: every command that opens a scene takes these.
#[derive(Args, Debug, Clone)]
pub struct SceneArgs {
    #[arg(help = SCENE_HELP)]
    pub scene: String,
    /// Clip to play (the scene's default when omitted).
    #[arg(long)]
    pub clip: Option<String>,
    /// Another file's clip (FILE:CLIP) retargeted onto a glTF scene's characters and
    /// played (see docs/retargeting.md).
    #[arg(long, value_parser = clip_from, value_name = "FILE:CLIP", conflicts_with_all = ["clip", "states"])]
    pub clip_from: Option<ClipFrom>,
    /// Hold a file's clip at its ends instead of looping it.
    #[arg(long)]
    pub clamp: bool,
    /// Cross-fade a file's characters from the clip to this one (see --fade-at, --fade-time).
    #[arg(long, conflicts_with = "blend")]
    pub fade_to: Option<String>,
    /// Seconds at which the cross-fade starts.
    #[arg(long, default_value = "0", value_parser = time, allow_negative_numbers = true)]
    pub fade_at: f64,
    /// Seconds the cross-fade takes (smoothstep).
    #[arg(long, default_value = "0.5", value_parser = time, allow_negative_numbers = true)]
    pub fade_time: f64,
    /// How --fade-to goes from clip to clip: `fade` (both sampled, blended by a
    /// smoothstep) or `inertial` (only the next sampled, the difference decaying).
    #[arg(long, value_enum, default_value = "fade", requires = "fade_to")]
    pub transition: TransitionArg,
    /// Blend a file's characters' clips at fixed weights: CLIP:WEIGHT,CLIP:WEIGHT,...
    #[arg(long, value_parser = weights)]
    pub blend: Option<Weights>,
    /// Place these ankle (or paw) joints' feet on the scene's meshes: NAME,NAME,...
    /// (each character that has them all; its pelvis lowers so the lowest foot reaches).
    #[arg(long, value_parser = joint_names)]
    pub feet: Option<JointNames>,
    /// Turn every character's head (and the two joints above it) towards X,Y,Z (world).
    #[arg(long, value_parser = point, allow_negative_numbers = true)]
    pub look_at: Option<Vec3>,
    /// The head joint for --look-at (default: the first joint whose name holds `head`).
    #[arg(long, requires = "look_at")]
    pub head: Option<String>,
    /// Run a state machine on the scene's characters: FILE, or with no value the
    /// scene's NAME.states.json (also what --param and --trigger use when this is left
    /// out). It decides what they play.
    #[arg(long, value_name = "FILE", num_args = 0..=1, conflicts_with_all = ["fade_to", "blend", "clip"])]
    pub states: Option<Option<std::path::PathBuf>>,
    /// Set a state machine parameter: NAME=VALUE, or keyed over time
    /// NAME=VALUE@SECONDS,... (linear between keys); a boolean is 0 or 1. Repeatable.
    #[arg(long, value_name = "NAME=V[@T,...]", value_parser = param, allow_negative_numbers = true)]
    pub param: Vec<tendon::core::animation::ParamKeys>,
    /// Fire a state machine trigger at a time: NAME@SECONDS. Repeatable.
    #[arg(long, value_name = "NAME@T", value_parser = trigger)]
    pub trigger: Vec<(String, f32)>,
    /// Most particles one emitter may have alive at once within the run (default
    /// 10,000,000); the viewer stops an emitter's spawning there, with a warning.
    #[arg(long)]
    pub max_particles: Option<usize>,
    /// Most particles one emitter may spawn a step (rate × step; default 100,000).
    #[arg(long)]
    pub max_spawns: Option<usize>,
    /// Most mesh vertices a file may make after instancing (default 10,000,000).
    #[arg(long)]
    pub max_vertices: Option<usize>,
}

/// `--transition`'s values.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransitionArg {
    /// A smoothstep cross-fade.
    Fade,
    /// An inertialization.
    Inertial,
}

impl SceneArgs {
    /// Scene `name` with its default clip, looping, unblended.
    pub fn named(name: &str) -> Self {
        Self {
            scene: name.into(),
            clip: None,
            clip_from: None,
            clamp: false,
            fade_to: None,
            fade_at: 0.0,
            fade_time: 0.5,
            transition: TransitionArg::Fade,
            blend: None,
            feet: None,
            look_at: None,
            head: None,
            states: None,
            param: Vec::new(),
            trigger: Vec::new(),
            max_particles: None,
            max_spawns: None,
            max_vertices: None,
        }
    }

    /// The load options these arguments say (the defaults for what they leave out).
    pub fn options(&self) -> LoadOptions {
        let d = LoadLimits::default();
        let mix = match (&self.fade_to, &self.blend) {
            (Some(to), _) => Some(ClipMix::Fade {
                to: to.clone(),
                at: self.fade_at as f32,
                seconds: self.fade_time as f32,
                kind: match self.transition {
                    TransitionArg::Fade => Transition::Fade,
                    TransitionArg::Inertial => Transition::Inertial,
                },
            }),
            (None, Some(weights)) => Some(ClipMix::Weights(weights.0.clone())),
            (None, None) => None,
        };
        LoadOptions {
            clips: ClipOptions {
                clip: self.clip.clone(),
                clamp: self.clamp,
                mix,
                from: self.clip_from.clone(),
            },
            ik: IkOptions {
                feet: self.feet.as_ref().map_or_else(Vec::new, |f| f.0.clone()),
                look_at: self.look_at,
                head: self.head.clone(),
            },
            states: StatesOptions {
                file: self.states.clone().flatten(),
                beside: self.states.is_some(),
                script: tendon::core::animation::ParamScript {
                    values: self.param.clone(),
                    triggers: self.trigger.clone(),
                },
            },
            limits: LoadLimits {
                particles: tendon::core::particles::ParticleLimits {
                    max_alive: self.max_particles.unwrap_or(d.particles.max_alive),
                    max_spawns_per_step: self.max_spawns.unwrap_or(d.particles.max_spawns_per_step),
                },
                max_vertices: self.max_vertices.unwrap_or(d.max_vertices),
            },
        }
    }
}

/// The frames `bake` and `render` sample.
#[derive(Args, Debug, Clone, Copy)]
pub struct Frames {
    /// Seconds to sample, from 0 (frames at 0, 1/fps, ..., up to this time).
    #[arg(long, value_parser = time, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Frames per second.
    #[arg(long, default_value = "24", value_parser = fps, allow_negative_numbers = true)]
    pub fps: f32,
}

impl Frames {
    /// How many frames: at 0, 1/fps, ..., up to `seconds` (as a float, so a count past
    /// `u64` still reads right in a message).
    pub fn count(&self) -> f64 {
        (self.seconds * f64::from(self.fps)).floor() + 1.0
    }

    /// The tick the scene is run in between frames: 1/60 s, or a frame where frames
    /// are shorter.
    pub fn tick(&self) -> f64 {
        1.0 / 60.0_f64.max(f64::from(self.fps))
    }
}
