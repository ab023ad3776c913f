//! Animations: every channel of every clip as a curve (translation, rotation, scale,
//! morph weights) in its interpolation (STEP, LINEAR, CUBICSPLINE), its key times
//! checked, and the clip's markers from its extras.

use glam::{Quat, Vec3, Vec4};
use gltf::animation::util::{MorphTargetWeights, ReadOutputs};
use gltf::animation::{Interpolation as GltfInterpolation, Property};
use tendon_core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline};

use gltf::Document;

use super::loader::{Buffer, Loader, source};
use super::model::*;
use super::validate::MAX_MARKERS;
use crate::IoError;

impl Loader {
    /// Every animation as a clip.
    pub(super) fn clips(&self, doc: &Document, buffers: &[Buffer]) -> Result<Vec<Clip>, IoError> {
        let data = source(buffers);
        let mut clips = Vec::new();
        for a in doc.animations() {
            let mut channels = Vec::new();
            let mut duration: f32 = 0.0;
            for c in a.channels() {
                let path = format!("animations[{}].channels[{}]", a.index(), c.index());
                let sampler = c.sampler();
                let reader = c.reader(data);
                let times: Vec<f32> = reader
                    .read_inputs()
                    .ok_or_else(|| self.invalid(&path, "sampler input is unreadable"))?
                    .collect();
                if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
                    return Err(self.invalid(
                        format!("{path}.sampler.input"),
                        "times are not finite and strictly increasing",
                    ));
                }
                duration = duration.max(times.last().copied().unwrap_or(0.0));
                let interp = sampler.interpolation();
                let outputs = reader
                    .read_outputs()
                    .ok_or_else(|| self.invalid(&path, "sampler output is unreadable"))?;
                let node = c.target().node().index();
                let curve = match (c.target().property(), outputs) {
                    (Property::Translation, ReadOutputs::Translations(v)) => {
                        Curve::Translation(self.vec3_curve(&path, &times, v.collect(), interp)?)
                    }
                    (Property::Scale, ReadOutputs::Scales(v)) => {
                        Curve::Scale(self.vec3_curve(&path, &times, v.collect(), interp)?)
                    }
                    (Property::Rotation, ReadOutputs::Rotations(v)) => {
                        let v: Vec<[f32; 4]> = v.into_f32().collect();
                        Curve::Rotation(self.rotation_curve(&path, &times, v, interp)?)
                    }
                    (Property::MorphTargetWeights, ReadOutputs::MorphTargetWeights(w)) => {
                        let w: Vec<f32> = match w {
                            MorphTargetWeights::F32(i) => i.collect(),
                            other => other.into_f32().collect(),
                        };
                        Curve::Weights(self.weight_curves(&path, &times, w, interp)?)
                    }
                    _ => {
                        return Err(self.invalid(&path, "output type does not fit the target path"));
                    }
                };
                channels.push(ClipChannel { node, curve });
            }
            let markers = self.markers(&a)?;
            clips.push(Clip {
                name: a
                    .name()
                    .map_or_else(|| format!("animation{}", a.index()), str::to_owned),
                channels,
                duration,
                markers,
            });
        }
        Ok(clips)
    }

    /// Other extras are ignored; a malformed markers list is an error naming its place.
    fn markers(&self, a: &gltf::Animation) -> Result<Vec<(String, f32)>, IoError> {
        let Some(raw) = a.extras() else {
            return Ok(Vec::new());
        };
        let base = format!("animations[{}].extras", a.index());
        let value: serde_json::Value = serde_json::from_str(raw.get())
            .map_err(|e| self.invalid(&base, format!("is not JSON: {e}")))?;
        let Some(list) = value.get("markers") else {
            return Ok(Vec::new());
        };
        let list = list
            .as_array()
            .ok_or_else(|| self.invalid(format!("{base}.markers"), "is not an array"))?;
        if list.len() > MAX_MARKERS {
            return Err(self.invalid(
                format!("{base}.markers"),
                format!("{} markers, more than {MAX_MARKERS}", list.len()),
            ));
        }
        let mut out = Vec::with_capacity(list.len());
        for (i, m) in list.iter().enumerate() {
            let at = format!("{base}.markers[{i}]");
            let name = m
                .get("name")
                .and_then(|n| n.as_str())
                .ok_or_else(|| self.invalid(format!("{at}.name"), "is not a string"))?;
            let time = m
                .get("time")
                .and_then(|t| t.as_f64())
                .map(|t| t as f32)
                .filter(|t| t.is_finite() && *t >= 0.0)
                .ok_or_else(|| {
                    self.invalid(
                        format!("{at}.time"),
                        "is not a finite number of seconds >= 0",
                    )
                })?;
            out.push((name.to_owned(), time));
        }
        out.sort_by(|a, b| a.1.total_cmp(&b.1));
        Ok(out)
    }

    /// `(times, values)` into spline knots: CUBICSPLINE outputs are
    /// `[in-tangent, value, out-tangent]` per key, `width` values each.
    fn keyed<T: Copy>(
        &self,
        path: &str,
        times: &[f32],
        values: &[T],
        interp: GltfInterpolation,
    ) -> Result<Vec<(f32, T, [T; 2])>, IoError> {
        let cubic = interp == GltfInterpolation::CubicSpline;
        let per = if cubic { 3 } else { 1 };
        if values.len() != times.len() * per {
            return Err(self.invalid(
                format!("{path}.sampler.output"),
                format!("{} values for {} keys", values.len(), times.len()),
            ));
        }
        Ok(times
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                if cubic {
                    (t, values[3 * k + 1], [values[3 * k], values[3 * k + 2]])
                } else {
                    (t, values[k], [values[k], values[k]])
                }
            })
            .collect())
    }

    fn spline<T: tendon_core::spline::Interpolant>(
        &self,
        path: &str,
        knots: &[(f32, T, [T; 2])],
        interp: GltfInterpolation,
    ) -> Result<Spline<T>, IoError> {
        let kind = match interp {
            GltfInterpolation::Step => Interpolation::Step,
            GltfInterpolation::Linear => Interpolation::Linear,
            GltfInterpolation::CubicSpline => Interpolation::Hermite,
        };
        Spline::from_knots_with_handles(kind, knots)
            .map_err(|e| self.invalid(format!("{path}.sampler"), e.to_string()))
    }

    fn vec3_curve(
        &self,
        path: &str,
        times: &[f32],
        values: Vec<[f32; 3]>,
        interp: GltfInterpolation,
    ) -> Result<Spline<Vec3>, IoError> {
        self.finite(&format!("{path}.sampler.output"), &values)?;
        let v: Vec<Vec3> = values.into_iter().map(Vec3::from).collect();
        let knots = self.keyed(path, times, &v, interp)?;
        self.spline(path, &knots, interp)
    }

    fn rotation_curve(
        &self,
        path: &str,
        times: &[f32],
        values: Vec<[f32; 4]>,
        interp: GltfInterpolation,
    ) -> Result<RotationCurve, IoError> {
        self.finite(&format!("{path}.sampler.output"), &values)?;
        let v: Vec<Vec4> = values.into_iter().map(Vec4::from).collect();
        let knots = self.keyed(path, times, &v, interp)?;
        if interp == GltfInterpolation::CubicSpline {
            return self.spline(path, &knots, interp).map(RotationCurve::Cubic);
        }
        let kind = if interp == GltfInterpolation::Step {
            QuatInterpolation::Step
        } else {
            QuatInterpolation::Slerp
        };
        let q: Vec<(f32, Quat)> = knots
            .iter()
            .map(|&(t, v, _)| (t, Quat::from_vec4(v).normalize()))
            .collect();
        QuatSpline::from_knots(kind, &q)
            .map(RotationCurve::Quat)
            .map_err(|e| self.invalid(format!("{path}.sampler.output"), e.to_string()))
    }

    fn weight_curves(
        &self,
        path: &str,
        times: &[f32],
        values: Vec<f32>,
        interp: GltfInterpolation,
    ) -> Result<Vec<Spline<f32>>, IoError> {
        let per = if interp == GltfInterpolation::CubicSpline {
            3
        } else {
            1
        };
        let keys = times.len() * per;
        if keys == 0 || !values.len().is_multiple_of(keys) {
            return Err(self.invalid(
                format!("{path}.sampler.output"),
                format!("{} weights is not a multiple of {keys}", values.len()),
            ));
        }
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(self.invalid(
                format!("{path}.sampler.output"),
                format!("element {i} is not finite"),
            ));
        }
        let targets = values.len() / keys;
        (0..targets)
            .map(|t| {
                let v: Vec<f32> = (0..keys).map(|k| values[k * targets + t]).collect();
                let knots = self.keyed(path, times, &v, interp)?;
                self.spline(path, &knots, interp)
            })
            .collect()
    }
}
