//! What both IK solvers share: the energy and its gradient, the report, the scratch.

use glam::{Affine3A, Vec3, Vec3A};

use super::{Bone, BoneFrame, BoneRig};

/// Why an IK solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IkStop {
    /// Every enabled goal's tip is on its target (within the solver's tolerance).
    Reached,
    /// No step lowers the energy any more: the closest pose to an unreachable target.
    AtMinimum,
    /// The iteration budget ran out first.
    Iterations,
    /// The rig failed [`BoneRig::validate`]; nothing was changed.
    #[default]
    InvalidRig,
}

/// What an IK solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IkReport {
    /// Why it stopped.
    pub stop: IkStop,
    /// Iterations used.
    pub iterations: u32,
    /// Final energy `Σ ½ |tip - target|²`.
    pub energy: f32,
    /// Largest distance of an enabled handle's tip from its target.
    pub max_residual: f32,
    /// Every handle within tolerance.
    pub reached: bool,
    /// Reached, or stopped at a minimum (an unreachable target reached as far as possible).
    pub converged: bool,
}

/// Reusable scratch for [`BoneRig::solve_ik_lm`], so repeated solves do not allocate.
#[derive(Debug, Clone, Default)]
pub struct IkWorkspace {
    pub(super) models: Vec<Affine3A>,
    pub(super) frames: Vec<BoneFrame>,
    pub(super) saved: Vec<Vec3>,
    /// Jacobian, row-major: 3 rows per active handle, 3 columns per bone (per radian).
    pub(super) jac: Vec<f32>,
    pub(super) residual: Vec<f32>,
    pub(super) normal: Vec<f64>,
    pub(super) rhs: Vec<f64>,
    pub(super) step: Vec<f32>,
    pub(super) free: Vec<bool>,
    pub(super) axes: Vec<[Vec3; 3]>,
    pub(super) grad: Vec<Vec3A>,
}

impl IkWorkspace {
    /// Sizes the per-bone scratch for `s` and caches its rotation axes (IK never
    /// changes extents or rolls).
    pub(super) fn prepare(&mut self, s: &BoneRig) {
        let n = s.bones.len();
        self.models.resize(n, Affine3A::IDENTITY);
        self.frames.resize(n, BoneFrame::default());
        self.saved.resize(n, Vec3::ZERO);
        self.grad.resize(n, Vec3A::ZERO);
        self.axes.clear();
        self.axes.extend(s.bones.iter().map(Bone::rotation_axes));
    }

    pub(super) fn save_poses(&mut self, s: &BoneRig) {
        for (saved, b) in self.saved.iter_mut().zip(&s.bones) {
            *saved = b.pose;
        }
    }

    pub(super) fn restore_poses(&self, s: &mut BoneRig) {
        for (b, saved) in s.bones.iter_mut().zip(&self.saved) {
            b.pose = *saved;
        }
    }
}

impl BoneRig {
    /// IK energy `Σ ½ |tip - target|²` over enabled handles, in the current pose.
    pub fn ik_energy(&self) -> f32 {
        let mut models = vec![Affine3A::IDENTITY; self.bones.len()];
        self.current_pose_into(&mut models);
        self.energy_from(&models)
    }

    pub(super) fn energy_from(&self, models: &[Affine3A]) -> f32 {
        self.handles
            .iter()
            .filter(|h| self.active(h))
            .map(|h| {
                0.5 * (self.tip(models, h.bone as usize) - Vec3A::from(h.target)).length_squared()
            })
            .sum()
    }

    /// Gradient of the IK energy with respect to each bone's pose angles, per radian:
    /// `∂f/∂θ = (tip - target) · (a × (tip - r))` summed over enabled handles.
    pub fn gradient_in_current_pose(&self) -> Vec<Vec3> {
        let n = self.bones.len();
        let mut models = vec![Affine3A::IDENTITY; n];
        let mut frames = vec![BoneFrame::default(); n];
        let mut grad = vec![Vec3A::ZERO; n];
        self.pose_frames_into(&mut models, &mut frames);
        self.gradient_from(&models, &frames, &mut grad);
        grad.into_iter().map(Vec3::from).collect()
    }

    pub(super) fn gradient_from(
        &self,
        models: &[Affine3A],
        frames: &[BoneFrame],
        grad: &mut [Vec3A],
    ) {
        grad.fill(Vec3A::ZERO);
        for h in self.handles.iter().filter(|h| self.active(h)) {
            let p = self.tip(models, h.bone as usize);
            let e = p - Vec3A::from(h.target);
            let mut b = Some(h.bone as usize);
            while let Some(i) = b {
                let f = &frames[i];
                let d = p - f.origin;
                grad[i] += Vec3A::new(
                    e.dot(f.axes[0].cross(d)),
                    e.dot(f.axes[1].cross(d)),
                    e.dot(f.axes[2].cross(d)),
                );
                b = self.parent_of(i);
            }
        }
    }

    pub(super) fn clamp_pose(&mut self, i: usize) {
        if let Some(l) = self.bones[i].limits {
            self.bones[i].pose = l.clamp(self.bones[i].pose);
        }
    }

    /// The report after a solve that used `iterations` and stopped for `stop`: energy
    /// and largest goal distance of the pose the rig now has.
    pub(super) fn report(&self, iterations: u32, stop: IkStop, ws: &mut IkWorkspace) -> IkReport {
        self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut []);
        let worst = self
            .handles
            .iter()
            .filter(|h| self.active(h))
            .map(|h| (self.tip(&ws.models, h.bone as usize) - Vec3A::from(h.target)).length())
            .fold(0.0, f32::max);
        IkReport {
            stop,
            iterations,
            energy: self.energy_from(&ws.models),
            max_residual: worst,
            reached: stop == IkStop::Reached,
            converged: matches!(stop, IkStop::Reached | IkStop::AtMinimum),
        }
    }
}
