//! State machine files (`*.states.json`): a human-written animation state machine
//! that lives beside a model (`Fox.states.json` beside `Fox.glb`) and names its clips.
//! [`parse`] reads one against a character's clip names into a checked
//! [`MachineDef`]; every error names the state, transition or parameter and what is
//! wrong with it. The schema is in `docs/state-machines.md`.
//!
//! ```
//! let text = r#"{
//!   "parameters": [{ "name": "speed", "type": "number" }, { "name": "jump", "type": "trigger" }],
//!   "states": [
//!     { "name": "idle", "clip": "Survey" },
//!     { "name": "move", "blend": "speed", "clips": [["Walk", 1.0], ["Run", 4.0]] }
//!   ],
//!   "transitions": [
//!     { "from": "idle", "to": "move", "when": "speed > 0.1", "kind": "inertial", "duration": 0.3 },
//!     { "from": "move", "to": "idle", "when": "speed <= 0.1" }
//!   ]
//! }"#;
//! let def = tendon_io::states::parse(text, &["Survey", "Walk", "Run"]).unwrap();
//! assert_eq!(def.states.len(), 2);
//! let bad = text.replace("\"Run\"", "\"Sprint\"");
//! let e = tendon_io::states::parse(&bad, &["Survey", "Walk", "Run"]).unwrap_err();
//! assert_eq!(e.at, "states[1] 'move' clips[1]");
//! assert!(e.message.contains("unknown clip 'Sprint'"));
//! ```

use glam::Vec2;
use serde_json::{Map, Value};
use tendon_core::animation::{
    ClipPlayback, Compare, Condition, FadeCurve, Layer, LayerKind, LoopMode, MachineDef, Motion,
    ParamDef, ParamKind, StateDef, StateMachineError, TransitionDef, TransitionKind,
};

/// Largest state machine file read (bytes).
pub const MAX_STATES_BYTES: usize = 4 << 20;

/// Most states, parameters or transitions one file may declare (each).
pub const MAX_STATES_ITEMS: usize = 4096;

/// What is wrong with a state machine file: where (`states[1] 'move'`,
/// `transitions[3] (idle -> run)`, `parameters[0] 'speed'`) and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{at}: {message}")]
pub struct StatesError {
    /// The place in the file.
    pub at: String,
    /// What is wrong there.
    pub message: String,
}

fn err<T>(at: impl Into<String>, message: impl Into<String>) -> Result<T, StatesError> {
    Err(StatesError {
        at: at.into(),
        message: message.into(),
    })
}

/// Reads a state machine from `text` for a character whose clips are named `clips`
/// (in the player's order) and checks it ([`MachineDef::validate`]).
pub fn parse(text: &str, clips: &[&str]) -> Result<MachineDef, StatesError> {
    if text.len() > MAX_STATES_BYTES {
        return err(
            "file",
            format!(
                "{} bytes, more than the {MAX_STATES_BYTES} a state machine may take",
                text.len()
            ),
        );
    }
    let root: Value =
        serde_json::from_str(text).or_else(|e| err("file", format!("not JSON: {e}")))?;
    let root = object(&root, "file")?;
    known_keys(
        root,
        "file",
        &["parameters", "initial", "states", "transitions", "$schema"],
    )?;
    let params = match root.get("parameters") {
        None => Vec::new(),
        Some(v) => array(v, "parameters")?
            .iter()
            .enumerate()
            .map(|(i, p)| parameter(p, i))
            .collect::<Result<Vec<_>, _>>()?,
    };
    let states_v = array(
        root.get("states").ok_or_else(|| StatesError {
            at: "file".into(),
            message: "no \"states\" (an array of states)".into(),
        })?,
        "states",
    )?;
    // Names first, so transitions can name states declared after them.
    let mut names = Vec::with_capacity(states_v.len());
    for (i, s) in states_v.iter().enumerate() {
        let o = object(s, &format!("states[{i}]"))?;
        let name = string(o.get("name"), &format!("states[{i}]"), "name")?;
        if let Some(j) = names.iter().position(|n| n == name) {
            return err(
                format!("states[{i}] '{name}'"),
                format!("state '{name}' is declared twice (first as states[{j}])"),
            );
        }
        names.push(name.to_owned());
    }
    let find_param = |name: &str, at: &str| {
        params
            .iter()
            .position(|p: &ParamDef| p.name == name)
            .ok_or_else(|| StatesError {
                at: at.to_owned(),
                message: format!(
                    "parameter '{name}' is not declared (declared: {})",
                    list(params.iter().map(|p| p.name.as_str()))
                ),
            })
    };
    let find_clip = |name: &str, at: &str| {
        clips
            .iter()
            .position(|c| *c == name)
            .ok_or_else(|| StatesError {
                at: at.to_owned(),
                message: format!(
                    "unknown clip '{name}' (the model's clips: {})",
                    list(clips.iter().copied())
                ),
            })
    };
    let mut states = Vec::with_capacity(states_v.len());
    for (i, s) in states_v.iter().enumerate() {
        let at = format!("states[{i}] '{}'", names[i]);
        let o = object(s, &at)?;
        known_keys(
            o,
            &at,
            &["name", "clip", "loop", "blend", "clips", "layers"],
        )?;
        let motion = match (o.get("clip"), o.get("blend")) {
            (Some(c), None) => {
                let clip = find_clip(string(Some(c), &at, "clip")?, &at)?;
                let looping = match o.get("loop") {
                    None => true,
                    Some(v) => v.as_bool().ok_or_else(|| StatesError {
                        at: at.clone(),
                        message: "\"loop\" must be true or false".into(),
                    })?,
                };
                let mode = if looping {
                    LoopMode::Loop
                } else {
                    LoopMode::Once
                };
                Motion::Clip { clip, mode }
            }
            (None, Some(axes)) => {
                let points = array(
                    o.get("clips").ok_or_else(|| StatesError {
                        at: at.clone(),
                        message: "a blend space needs \"clips\": [[clip, value], ...]".into(),
                    })?,
                    &at,
                )?;
                match axes {
                    Value::String(axis) => {
                        let param = find_param(axis, &at)?;
                        let mut out = Vec::new();
                        for (k, p) in points.iter().enumerate() {
                            let pat = format!("{at} clips[{k}]");
                            let (name, v) = pair(p, &pat)?;
                            let value = number(v, &pat, "its value")?;
                            out.push((find_clip(name, &pat)?, value));
                        }
                        Motion::Line { param, points: out }
                    }
                    Value::Array(a) if a.len() == 2 => {
                        let x = find_param(string(Some(&a[0]), &at, "blend[0]")?, &at)?;
                        let y = find_param(string(Some(&a[1]), &at, "blend[1]")?, &at)?;
                        let mut out = Vec::new();
                        for (k, p) in points.iter().enumerate() {
                            let pat = format!("{at} clips[{k}]");
                            let (name, v) = pair(p, &pat)?;
                            let xy = match v.as_array() {
                                Some(xy) if xy.len() == 2 => Vec2::new(
                                    number(&xy[0], &pat, "its x")?,
                                    number(&xy[1], &pat, "its y")?,
                                ),
                                _ => return err(pat, "a 2D blend space's clip is [clip, [x, y]]"),
                            };
                            out.push((find_clip(name, &pat)?, xy));
                        }
                        Motion::Plane {
                            params: [x, y],
                            points: out,
                        }
                    }
                    _ => {
                        return err(
                            at,
                            "\"blend\" names one parameter (\"speed\") or two ([\"vx\", \"vz\"])",
                        );
                    }
                }
            }
            (Some(_), Some(_)) => return err(at, "a state has \"clip\" or \"blend\", not both"),
            (None, None) => {
                return err(at, "a state plays a \"clip\" or a \"blend\" space");
            }
        };
        let layers = match o.get("layers") {
            None => Vec::new(),
            Some(v) => array(v, &at)?
                .iter()
                .enumerate()
                .map(|(k, l)| layer(l, &format!("{at} layers[{k}]"), &find_clip))
                .collect::<Result<Vec<_>, _>>()?,
        };
        states.push(StateDef {
            name: names[i].clone(),
            motion,
            layers,
        });
    }
    let find_state = |name: &str, at: &str| {
        names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| StatesError {
                at: at.to_owned(),
                message: format!(
                    "no state '{name}' (the states: {})",
                    list(names.iter().map(String::as_str))
                ),
            })
    };
    let initial = match root.get("initial") {
        None => 0,
        Some(v) => find_state(string(Some(v), "file", "initial")?, "initial")?,
    };
    let mut transitions = Vec::new();
    if let Some(v) = root.get("transitions") {
        let list_v = array(v, "transitions")?;
        if list_v.len() > MAX_STATES_ITEMS {
            return err("transitions", format!("more than {MAX_STATES_ITEMS}"));
        }
        for (i, t) in list_v.iter().enumerate() {
            let at0 = format!("transitions[{i}]");
            let o = object(t, &at0)?;
            let from_name = string(o.get("from"), &at0, "from")?;
            let to_name = string(o.get("to"), &at0, "to")?;
            let at = format!("transitions[{i}] ({from_name} -> {to_name})");
            known_keys(
                o,
                &at,
                &[
                    "from",
                    "to",
                    "when",
                    "exit_time",
                    "event",
                    "kind",
                    "duration",
                    "priority",
                    "reenter",
                ],
            )?;
            let from = if from_name == "*" {
                None
            } else {
                Some(find_state(from_name, &at)?)
            };
            let to = find_state(to_name, &at)?;
            let when: Vec<&str> = match o.get("when") {
                None => Vec::new(),
                Some(Value::String(s)) => vec![s.as_str()],
                Some(Value::Array(a)) => a
                    .iter()
                    .map(|c| string(Some(c), &at, "when[]"))
                    .collect::<Result<_, _>>()?,
                Some(_) => return err(at, "\"when\" is a condition or an array of them"),
            };
            let conditions = when
                .iter()
                .map(|c| condition(c, &at, &params, &find_param))
                .collect::<Result<Vec<_>, _>>()?;
            let opt_number = |key: &str| -> Result<Option<f32>, StatesError> {
                o.get(key).map(|v| number(v, &at, key)).transpose()
            };
            let kind = match o.get("kind").map(|k| k.as_str()) {
                None | Some(Some("fade")) => TransitionKind::Fade(FadeCurve::Smoothstep),
                Some(Some("linear-fade")) => TransitionKind::Fade(FadeCurve::Linear),
                Some(Some("inertial")) => TransitionKind::Inertial,
                _ => return err(at, "\"kind\" is \"fade\", \"linear-fade\" or \"inertial\""),
            };
            let priority = match o.get("priority") {
                None => 0,
                Some(v) => v
                    .as_i64()
                    .and_then(|p| i32::try_from(p).ok())
                    .ok_or_else(|| StatesError {
                        at: at.clone(),
                        message: "\"priority\" is a whole number".into(),
                    })?,
            };
            let reenter = match o.get("reenter") {
                None => false,
                Some(v) => v.as_bool().ok_or_else(|| StatesError {
                    at: at.clone(),
                    message: "\"reenter\" must be true or false".into(),
                })?,
            };
            let event = match o.get("event") {
                None => None,
                Some(v) => Some(string(Some(v), &at, "event")?.to_owned()),
            };
            transitions.push(TransitionDef {
                from,
                to,
                conditions,
                exit_time: opt_number("exit_time")?,
                event,
                kind,
                duration: opt_number("duration")?.unwrap_or(0.25),
                priority,
                reenter,
            });
        }
    }
    let def = MachineDef {
        params,
        states,
        transitions,
        initial,
    };
    def.validate(clips.len()).map_err(|e| placed(&def, e))?;
    Ok(def)
}

/// A core validation error placed in the file's terms.
fn placed(def: &MachineDef, e: StateMachineError) -> StatesError {
    let at = match &e {
        StateMachineError::UnknownClip { state, .. }
        | StateMachineError::Unreachable { state, .. } => def
            .state(state)
            .map_or_else(|| "states".to_owned(), |i| format!("states[{i}] '{state}'")),
        StateMachineError::EmptySpace(state) => def
            .state(state)
            .map_or_else(|| "states".to_owned(), |i| format!("states[{i}] '{state}'")),
        StateMachineError::Duplicate { what, .. } => format!("{what}s"),
        StateMachineError::InstantCycle(_) => "transitions".to_owned(),
        _ => "file".to_owned(),
    };
    StatesError {
        at,
        message: e.to_string(),
    }
}

fn list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<&str> = names.collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

fn object<'a>(v: &'a Value, at: &str) -> Result<&'a Map<String, Value>, StatesError> {
    v.as_object().ok_or_else(|| StatesError {
        at: at.to_owned(),
        message: "expected an object".into(),
    })
}

fn array<'a>(v: &'a Value, at: &str) -> Result<&'a Vec<Value>, StatesError> {
    let a = v.as_array().ok_or_else(|| StatesError {
        at: at.to_owned(),
        message: "expected an array".into(),
    })?;
    if a.len() > MAX_STATES_ITEMS {
        return err(
            at,
            format!("{} items, more than {MAX_STATES_ITEMS}", a.len()),
        );
    }
    Ok(a)
}

fn string<'a>(v: Option<&'a Value>, at: &str, key: &str) -> Result<&'a str, StatesError> {
    v.and_then(Value::as_str).ok_or_else(|| StatesError {
        at: at.to_owned(),
        message: format!("\"{key}\" must be a string"),
    })
}

fn number(v: &Value, at: &str, what: &str) -> Result<f32, StatesError> {
    match v.as_f64() {
        Some(x) if x.is_finite() && (x as f32).is_finite() => Ok(x as f32),
        _ => err(at, format!("{what} must be a finite number, not {v}")),
    }
}

fn pair<'a>(v: &'a Value, at: &str) -> Result<(&'a str, &'a Value), StatesError> {
    match v.as_array() {
        Some(a) if a.len() == 2 && a[0].is_string() => Ok((a[0].as_str().unwrap_or(""), &a[1])),
        _ => err(at, "a blend space's clip is [clip, value]"),
    }
}

fn known_keys(o: &Map<String, Value>, at: &str, keys: &[&str]) -> Result<(), StatesError> {
    match o.keys().find(|k| !keys.contains(&k.as_str())) {
        Some(k) => err(
            at,
            format!("unknown key \"{k}\" (known: {})", keys.join(", ")),
        ),
        None => Ok(()),
    }
}

fn parameter(v: &Value, i: usize) -> Result<ParamDef, StatesError> {
    let at0 = format!("parameters[{i}]");
    let o = object(v, &at0)?;
    let name = string(o.get("name"), &at0, "name")?;
    let at = format!("parameters[{i}] '{name}'");
    known_keys(o, &at, &["name", "type", "default"])?;
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_alphanumeric() || c == '_' || c == '.' || c == '-')
    {
        return err(at, "a parameter's name is letters, digits, '_', '.' or '-'");
    }
    let kind = match o.get("type").and_then(Value::as_str) {
        Some("number") => ParamKind::Number,
        Some("bool") => ParamKind::Bool,
        Some("trigger") => ParamKind::Trigger,
        _ => return err(at, "\"type\" is \"number\", \"bool\" or \"trigger\""),
    };
    let default = match (kind, o.get("default")) {
        (_, None) => 0.0,
        (ParamKind::Number, Some(v)) => number(v, &at, "\"default\"")?,
        (ParamKind::Bool, Some(Value::Bool(b))) => f32::from(u8::from(*b)),
        (ParamKind::Bool, Some(_)) => return err(at, "a bool's default is true or false"),
        (ParamKind::Trigger, Some(_)) => return err(at, "a trigger has no default"),
    };
    Ok(ParamDef {
        name: name.to_owned(),
        kind,
        default,
    })
}

fn condition(
    text: &str,
    at: &str,
    params: &[ParamDef],
    find_param: &dyn Fn(&str, &str) -> Result<usize, StatesError>,
) -> Result<Condition, StatesError> {
    let at = format!("{at} condition \"{text}\"");
    let t = text.trim();
    for (sym, op) in [
        (">=", Compare::GreaterEq),
        ("<=", Compare::LessEq),
        ("==", Compare::Equal),
        ("!=", Compare::NotEqual),
        (">", Compare::Greater),
        ("<", Compare::Less),
    ] {
        if let Some((name, value)) = t.split_once(sym) {
            let param = find_param(name.trim(), &at)?;
            let value: f32 = match value.trim().parse::<f32>() {
                Ok(v) if v.is_finite() => v,
                _ => return err(at, format!("'{}' is not a finite number", value.trim())),
            };
            if params[param].kind != ParamKind::Number {
                return err(
                    at,
                    format!(
                        "'{}' is a {:?} parameter; only numbers compare",
                        name.trim(),
                        params[param].kind
                    ),
                );
            }
            return Ok(Condition::Number { param, op, value });
        }
    }
    let (name, negated) = match t.strip_prefix('!') {
        Some(n) => (n.trim(), true),
        None => (t, false),
    };
    let param = find_param(name, &at)?;
    match params[param].kind {
        ParamKind::Bool => Ok(Condition::Bool {
            param,
            value: !negated,
        }),
        ParamKind::Trigger if !negated => Ok(Condition::Trigger { param }),
        ParamKind::Trigger => err(at, "a trigger cannot be negated"),
        ParamKind::Number => err(
            at,
            format!("'{name}' is a number: compare it (\"{name} > 0.5\")"),
        ),
    }
}

fn layer(
    v: &Value,
    at: &str,
    find_clip: &dyn Fn(&str, &str) -> Result<usize, StatesError>,
) -> Result<Layer, StatesError> {
    let o = object(v, at)?;
    known_keys(o, at, &["clip", "weight", "additive", "reference_time"])?;
    let clip = find_clip(string(o.get("clip"), at, "clip")?, at)?;
    let weight = o
        .get("weight")
        .map(|w| number(w, at, "\"weight\""))
        .transpose()?
        .unwrap_or(1.0);
    let additive = o.get("additive").and_then(Value::as_bool).unwrap_or(false);
    let reference_time = o
        .get("reference_time")
        .map(|w| number(w, at, "\"reference_time\""))
        .transpose()?
        .unwrap_or(0.0);
    Ok(Layer {
        playback: ClipPlayback::new(clip, LoopMode::Loop),
        weight,
        mask: Vec::new(),
        kind: if additive {
            LayerKind::Additive { reference_time }
        } else {
            LayerKind::Override
        },
    })
}
