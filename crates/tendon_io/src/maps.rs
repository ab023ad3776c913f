//! Bone map files (`*.map.json`): which source joint each target joint takes its motion
//! from, overriding or completing the map made from names, and how the translation is
//! scaled. Schema (every key optional; unknown keys are refused):
//!
//! ```json
//! {
//!   "joints": { "thigh_l": "leg_joint_L_1", "hip_l": null },
//!   "horizontal": 1.0,
//!   "vertical": 1.0,
//!   "feet": true
//! }
//! ```
//!
//! `joints` maps target joint names to source joint names (`null`: leave unmapped);
//! `horizontal` and `vertical` scale the hips' travel (default: the ratio of the hips'
//! heights); `feet` turns the legs' IK fix-up on or off (default on).

use std::collections::BTreeMap;

use serde::Deserialize;

/// A parsed map file.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapFile {
    /// Target joint → source joint (`None`: unmapped), in name order.
    #[serde(default)]
    pub joints: BTreeMap<String, Option<String>>,
    /// Scale of the hips' horizontal travel.
    pub horizontal: Option<f32>,
    /// Scale of their vertical travel.
    pub vertical: Option<f32>,
    /// Whether legs are fixed up by IK.
    pub feet: Option<bool>,
}

impl MapFile {
    /// The joint entries as pairs.
    pub fn pairs(&self) -> Vec<(String, Option<String>)> {
        self.joints
            .iter()
            .map(|(t, s)| (t.clone(), s.clone()))
            .collect()
    }
}

/// Map files over this size are refused before parsing.
pub const MAX_MAP_BYTES: usize = 1 << 20;

/// Parses a map file's text; the error names the line and column, or the bound.
pub fn parse(text: &str) -> Result<MapFile, String> {
    if text.len() > MAX_MAP_BYTES {
        return Err(format!(
            "{} bytes, over the {MAX_MAP_BYTES}-byte limit for a map file",
            text.len()
        ));
    }
    serde_json::from_str(text).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_scales_and_errors() {
        let m = parse(r#"{ "joints": { "b": "x", "a": null }, "vertical": 0.5 }"#).unwrap();
        assert_eq!(
            m.pairs(),
            vec![("a".into(), None), ("b".into(), Some("x".into()))]
        );
        assert_eq!((m.horizontal, m.vertical, m.feet), (None, Some(0.5), None));
        let e = parse(r#"{ "jionts": {} }"#).unwrap_err();
        assert!(
            e.contains("unknown field `jionts`") && e.contains("line 1"),
            "{e}"
        );
        assert!(parse("{").is_err());
    }
}
