//! One file's clips on another file's character: the two first skins' rigs, a
//! [`Retargeter`] between them (a map file applied), and retargeted clips added to the
//! target asset as clips of its own (what `tendon retarget` writes and `--clip-from`
//! plays).

use tendon_core::animation::JointCurve;
use tendon_core::retarget::{BoneMap, RetargetError, RetargetOptions, Retargeter};

use super::append::{ChannelPath, NewAnimation, NewChannel};
use super::model::{Asset, Clip, ClipChannel, Curve, RotationCurve};
use super::rig::SkinRig;
use crate::maps::MapFile;

/// What stops one file's clip from playing on another's character.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetFileError {
    /// A file has no skin.
    #[error("{file}: has no skin to retarget")]
    NoSkin {
        /// The file.
        file: String,
    },
    /// The source has no such clip.
    #[error("{file}: no clip '{clip}' (its clips: {known})")]
    NoClip {
        /// The file.
        file: String,
        /// The clip asked for.
        clip: String,
        /// The clips it has.
        known: String,
    },
    /// The rigs or the map.
    #[error("{0}")]
    Retarget(#[from] RetargetError),
}

/// The first skin of `source` onto the first skin of `target` (named `files` in
/// errors), through the map made from names with `map`'s entries and scales applied.
pub struct FileRetarget {
    /// The source's rig.
    pub source: SkinRig,
    /// The target's rig.
    pub target: SkinRig,
    /// The retargeter between them.
    pub retargeter: Retargeter,
}

/// `source`'s first skin as a rig and its clip `clip` (a name or an index) as a clip of
/// it, with the clip's index; errors name `file`.
pub fn source_clip(
    source: &Asset,
    file: &str,
    clip: &str,
) -> Result<(SkinRig, tendon_core::animation::Clip, usize), RetargetFileError> {
    let no_skin = || RetargetFileError::NoSkin {
        file: file.to_owned(),
    };
    let rig = source.skin_rig(0).ok_or_else(no_skin)?;
    let index = source.clip(clip).ok_or_else(|| RetargetFileError::NoClip {
        file: file.to_owned(),
        clip: clip.to_owned(),
        known: source.clip_names(),
    })?;
    let played = source.rig_clip(&rig, index).ok_or_else(no_skin)?;
    Ok((rig, played, index))
}

impl FileRetarget {
    /// Sets it up.
    pub fn new(
        source: &Asset,
        target: &Asset,
        files: (&str, &str),
        map: &MapFile,
    ) -> Result<Self, RetargetFileError> {
        let rig = |a: &Asset, file: &str| {
            a.skin_rig(0).ok_or_else(|| RetargetFileError::NoSkin {
                file: file.to_owned(),
            })
        };
        let (s, t) = (rig(source, files.0)?, rig(target, files.1)?);
        let bone_map = BoneMap::new(&s.rig, &t.rig, &map.pairs())?;
        let options = RetargetOptions {
            horizontal: map.horizontal,
            vertical: map.vertical,
            feet: map.feet.unwrap_or(true),
            ..RetargetOptions::default()
        };
        let retargeter = Retargeter::new(&s.rig, &t.rig, bone_map, options)?;
        Ok(Self {
            source: s,
            target: t,
            retargeter,
        })
    }

    /// `source`'s clip `clip` (a name or an index) baked for the target and added to
    /// `target` as its last clip, named as in the source or, where the target already
    /// has that name, `NAME (suffix)`. Returns its index in `target.clips`.
    pub fn add_clip(
        &self,
        source: &Asset,
        source_file: &str,
        clip: &str,
        target: &mut Asset,
        suffix: &str,
    ) -> Result<usize, RetargetFileError> {
        let (_, played, index) = source_clip(source, source_file, clip)?;
        let mut name = played.name().to_owned();
        if target.clip(&name).is_some() {
            name = format!("{name} ({suffix})");
        }
        let baked = self.retargeter.bake(&played, &name)?;
        let channels = baked
            .tracks()
            .iter()
            .filter_map(|t| {
                let node = *self.target.nodes.get(t.joint as usize)?;
                let curve = match &t.curve {
                    JointCurve::Rotation(q) => Curve::Rotation(RotationCurve::Quat(q.clone())),
                    JointCurve::Translation(s) => Curve::Translation(s.clone()),
                    _ => return None,
                };
                Some(ClipChannel { node, curve })
            })
            .collect();
        target.clips.push(Clip {
            name,
            channels,
            duration: baked.duration(),
            markers: source.clips[index].markers.clone(),
        });
        Ok(target.clips.len() - 1)
    }
}

impl Clip {
    /// The clip as an animation to write ([`with_animations`](super::with_animations)):
    /// its LINEAR translation, scale and (slerped) rotation channels, keyed as they are
    /// (other curves are left out: what a retargeted clip has is written whole).
    pub fn as_new_animation(&self) -> NewAnimation {
        let vec3 = |s: &tendon_core::spline::Spline<glam::Vec3>| {
            (
                s.knots().times().to_vec(),
                s.knots()
                    .values()
                    .iter()
                    .flat_map(|v| v.to_array())
                    .collect::<Vec<f32>>(),
            )
        };
        NewAnimation {
            name: self.name.clone(),
            channels: self
                .channels
                .iter()
                .filter_map(|c| {
                    let linear = |s: &tendon_core::spline::Spline<glam::Vec3>| {
                        s.kind() == tendon_core::spline::Interpolation::Linear
                    };
                    let (path, (times, values)) = match &c.curve {
                        Curve::Translation(s) if linear(s) => (ChannelPath::Translation, vec3(s)),
                        Curve::Scale(s) if linear(s) => (ChannelPath::Scale, vec3(s)),
                        Curve::Rotation(RotationCurve::Quat(q))
                            if q.kind() == tendon_core::spline::QuatInterpolation::Slerp =>
                        {
                            (
                                ChannelPath::Rotation,
                                (
                                    q.knots().times().to_vec(),
                                    q.knots()
                                        .values()
                                        .iter()
                                        .flat_map(|v| v.to_array())
                                        .collect(),
                                ),
                            )
                        }
                        _ => return None,
                    };
                    Some(NewChannel {
                        node: c.node,
                        path,
                        times,
                        values,
                    })
                })
                .collect(),
        }
    }
}
