//! Scotty3D's IK: gradient descent on the pose angles.

use glam::Vec3;

use super::{BoneRig, IkReport, IkStop, IkWorkspace};

impl BoneRig {
    /// Scotty3D's IK: up to `steps` iterations of gradient descent on the pose angles
    /// with a backtracking (Armijo) line search, honouring joint limits by projection.
    /// The report says why it stopped: [`IkStop::Reached`] (energy ~0),
    /// [`IkStop::AtMinimum`] (gradient ~0, or no step along it descends: an unreachable
    /// target reached as far as possible), [`IkStop::Iterations`] (the steps ran out),
    /// or [`IkStop::InvalidRig`] (nothing changed).
    pub fn solve_ik(&mut self, steps: u32) -> IkReport {
        self.solve_ik_with(steps, &mut IkWorkspace::default())
    }

    /// [`BoneRig::solve_ik`] with reusable scratch, so solving every tick does not allocate.
    pub fn solve_ik_with(&mut self, steps: u32, ws: &mut IkWorkspace) -> IkReport {
        if self.validate().is_err() {
            return IkReport::default();
        }
        ws.prepare(self);
        let (iterations, stop) = self.descend(steps, ws);
        self.report(iterations, stop, ws)
    }

    /// The descent itself: iterations used and why it stopped.
    fn descend(&mut self, steps: u32, ws: &mut IkWorkspace) -> (u32, IkStop) {
        let n = self.bones.len();
        let deg = 180.0 / std::f32::consts::PI;
        for step in 0..steps {
            self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut ws.frames);
            let f = self.energy_from(&ws.models);
            if f <= CONVERGED_ENERGY {
                return (step, IkStop::Reached);
            }
            self.gradient_from(&ws.models, &ws.frames, &mut ws.grad);
            // Gradient with respect to degrees (the units of `pose`).
            let g2: f32 = ws.grad.iter().map(|g| g.length_squared()).sum::<f32>() / (deg * deg);
            if g2 <= CONVERGED_GRADIENT2 {
                return (step, IkStop::AtMinimum);
            }
            ws.save_poses(self);
            // Start from the step that would zero a linear model of f, then halve.
            let mut tau = 2.0 * f / g2;
            let mut accepted = false;
            for _ in 0..40 {
                let mut decrease = 0.0;
                for i in 0..n {
                    let g = Vec3::from(ws.grad[i]) / deg;
                    self.bones[i].pose = ws.saved[i] - tau * g;
                    self.clamp_pose(i);
                    decrease += g.dot(ws.saved[i] - self.bones[i].pose);
                }
                self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut []);
                let f_new = self.energy_from(&ws.models);
                if f_new <= f - 1e-4 * decrease && f_new < f {
                    accepted = true;
                    break;
                }
                tau *= 0.5;
            }
            if !accepted {
                // No descent possible along the (projected) gradient: a minimum.
                ws.restore_poses(self);
                return (step + 1, IkStop::AtMinimum);
            }
        }
        (steps, IkStop::Iterations)
    }
}

/// Energy below which IK counts as converged (a residual of about 1e-5).
const CONVERGED_ENERGY: f32 = 5e-11;
/// Squared gradient norm (per degree) below which IK counts as at a minimum.
const CONVERGED_GRADIENT2: f32 = 1e-18;
