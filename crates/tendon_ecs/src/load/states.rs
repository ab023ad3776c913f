//! State machines a load gives a scene's characters: from `--states FILE`, or from the
//! file beside the scene (`Fox.states.json` beside `Fox.glb`), with the parameters a
//! headless run keys by time ([`StatesOptions`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use bevy_ecs::prelude::*;
use tendon_core::animation::{ParamKind, ParamScript};

use super::LoadError;
use super::options::OptionsError;
use crate::character::{Animator, Character, ClockBlend, FollowClock};
use crate::skeleton::{Skeleton, play_skeleton_clips};
use crate::states::StateMachine;

/// Which state machine a load gives its characters, and what drives it. A load runs
/// one only when asked: a file, `beside`, or any keyed parameter or trigger (which take
/// the file beside the scene unless `file` names one); otherwise the scene's clips
/// play as they always do.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StatesOptions {
    /// The machine's file.
    pub file: Option<PathBuf>,
    /// Use the scene's `NAME.states.json` (`Fox.glb` → `Fox.states.json`).
    pub beside: bool,
    /// Parameters keyed by clock time and triggers at times.
    pub script: ParamScript,
}

impl StatesOptions {
    /// Checks what can be checked without the scene: names given, keys finite and in
    /// ascending time, trigger times finite and not negative.
    pub fn validate(&self) -> Result<(), OptionsError> {
        for k in &self.script.values {
            if k.name.is_empty() || k.keys.is_empty() {
                return Err(OptionsError::Param(format!(
                    "`{}` needs NAME=VALUE or NAME=VALUE@SECONDS,...",
                    k.name
                )));
            }
            if k.keys
                .iter()
                .any(|(t, v)| !t.is_finite() || !v.is_finite() || *t < 0.0)
            {
                return Err(OptionsError::Param(format!(
                    "`{}`: every value and time must be finite, times >= 0",
                    k.name
                )));
            }
            if k.keys.windows(2).any(|w| w[1].0 < w[0].0) {
                return Err(OptionsError::Param(format!(
                    "`{}`: key times must not go backwards",
                    k.name
                )));
            }
        }
        for (name, t) in &self.script.triggers {
            if name.is_empty() || !t.is_finite() || *t < 0.0 {
                return Err(OptionsError::Param(format!(
                    "trigger `{name}@{t}` needs a name and a time >= 0"
                )));
            }
        }
        Ok(())
    }

    /// Whether anything was asked of a state machine.
    pub fn wanted(&self) -> bool {
        self.file.is_some()
            || self.beside
            || !self.script.values.is_empty()
            || !self.script.triggers.is_empty()
    }
}

/// The state machine file beside `scene` (`Fox.glb` → `Fox.states.json`), if there is one.
pub fn beside(scene: &str) -> Option<PathBuf> {
    let p = Path::new(scene);
    let stem = p.file_stem()?.to_str()?;
    let f = p.with_file_name(format!("{stem}.states.json"));
    f.is_file().then_some(f)
}

/// The state machine for `scene`: `file`'s text, else a built-in scene's, else the
/// file beside the scene's; with how an error names it. `None` where there is none;
/// an error where the file cannot be read or is over
/// [`tendon_io::states::MAX_STATES_BYTES`] (checked before it is read).
pub fn machine_text(
    scene: &str,
    file: Option<&Path>,
) -> Result<Option<(String, String)>, LoadError> {
    if file.is_none()
        && let Some(text) = crate::scenes::states(scene)
    {
        return Ok(Some((
            format!("{scene}'s built-in state machine"),
            text.to_owned(),
        )));
    }
    let Some(path) = file.map(Path::to_path_buf).or_else(|| beside(scene)) else {
        return Ok(None);
    };
    let shown = path.display().to_string();
    let text = read_bounded(&path).map_err(|message| LoadError::States {
        file: shown.clone(),
        at: "file".into(),
        message,
    })?;
    Ok(Some((shown, text)))
}

/// Reads the machine a load asked for (given, or beside the scene) and puts it on every
/// character of the scene (none of the `earlier` ones) whose clips it fits; those characters play on their own time from then on
/// (no clock following, no clock blend). A file asked for that fits no character, and
/// keyed parameters with no machine or naming a parameter it lacks, are refused.
pub(super) fn add_state_machines(
    world: &mut World,
    scene: &str,
    options: &StatesOptions,
    earlier: &std::collections::HashSet<Entity>,
) -> Result<(), LoadError> {
    if !options.wanted() {
        return Ok(());
    }
    let Some((shown, text)) = machine_text(scene, options.file.as_deref())? else {
        return Err(LoadError::NoStateMachine(scene.to_owned()));
    };
    // A Scotty3D skeleton plays its clips through an animator for the machine to drive.
    let skeletons: Vec<Entity> = world
        .query_filtered::<Entity, (With<Skeleton>, Without<Animator>)>()
        .iter(world)
        .filter(|e| !earlier.contains(e))
        .collect();
    for e in skeletons {
        play_skeleton_clips(world, e);
    }
    let characters: Vec<(Entity, Arc<crate::character::CharacterAsset>)> = world
        .query::<(Entity, &Character)>()
        .iter(world)
        .filter(|(e, c)| !c.0.clips.is_empty() && !earlier.contains(e))
        .map(|(e, c)| (e, c.0.clone()))
        .collect();
    let mut attached = 0;
    let mut first_error = None;
    for (e, asset) in characters {
        let names: Vec<&str> = asset.clips.iter().map(|c| c.name()).collect();
        let def = match tendon_io::states::parse(&text, &names) {
            Ok(d) => Arc::new(d),
            Err(err) => {
                first_error.get_or_insert(err);
                continue;
            }
        };
        let machine = StateMachine::new(def.clone()).with_script(options.script.clone());
        for k in &options.script.values {
            check_param(&def, &k.name, false, &shown)?;
        }
        for (name, _) in &options.script.triggers {
            check_param(&def, name, true, &shown)?;
        }
        let mut entity = world.entity_mut(e);
        entity.remove::<(FollowClock, ClockBlend)>();
        if !entity.contains::<Animator>() {
            entity.insert(Animator::default());
        }
        entity.insert(machine);
        attached += 1;
    }
    match (attached, first_error) {
        (0, Some(err)) => Err(LoadError::States {
            file: shown,
            at: err.at,
            message: err.message,
        }),
        (0, None) => Err(LoadError::NoStateMachine(scene.to_owned())),
        _ => Ok(()),
    }
}

fn check_param(
    def: &tendon_core::animation::MachineDef,
    name: &str,
    trigger: bool,
    file: &str,
) -> Result<(), LoadError> {
    let known = || {
        def.params
            .iter()
            .map(|p| format!("{} ({})", p.name, p.kind.name()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match def.params.iter().find(|p| p.name == name) {
        None => Err(LoadError::States {
            file: file.to_owned(),
            at: format!("parameter '{name}'"),
            message: format!("not declared (the machine's parameters: {})", known()),
        }),
        Some(p) if trigger != (p.kind == ParamKind::Trigger) => Err(LoadError::States {
            file: file.to_owned(),
            at: format!("parameter '{name}'"),
            message: if trigger {
                format!(
                    "is a {} parameter, not a trigger (set it with --param)",
                    p.kind.name()
                )
            } else {
                "is a trigger (fire it with --trigger NAME@SECONDS)".to_owned()
            },
        }),
        Some(_) => Ok(()),
    }
}

/// The file's text, refused past [`tendon_io::states::MAX_STATES_BYTES`] before it is
/// read.
fn read_bounded(path: &Path) -> Result<String, String> {
    let len = std::fs::metadata(path).map_err(|e| e.to_string())?.len();
    if len > tendon_io::states::MAX_STATES_BYTES as u64 {
        return Err(format!(
            "{len} bytes, more than the {} a state machine may take",
            tendon_io::states::MAX_STATES_BYTES
        ));
    }
    std::fs::read_to_string(path).map_err(|e| e.to_string())
}
