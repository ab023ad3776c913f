//! Levenberg-Marquardt IK: damped least squares on the same energy, for many goals.

use glam::{Vec3, Vec3A};

use super::{BoneRig, IkReport, IkStop, IkWorkspace};

/// Options for [`BoneRig::solve_ik_lm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Maximum iterations (accepted or rejected steps).
    pub max_iterations: u32,
    /// Converged when every enabled handle's tip is within this distance of its target.
    pub tolerance: f32,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-4,
        }
    }
}

impl BoneRig {
    /// Fast IK for many handles at once: Levenberg-Marquardt (damped least squares) on
    /// the same energy. Each iteration solves the small `(J Jᵀ + λ I) y = e` system
    /// (three rows per handle) and steps `Δθ = -Jᵀ y`; a step is kept only if the
    /// energy drops, so the solve never oscillates. Joint limits are honoured: angles
    /// pinned at a limit are frozen for the step. Unreachable targets end at the
    /// closest pose found with `converged` set and `reached` clear.
    pub fn solve_ik_lm(&mut self, options: &LmOptions, ws: &mut IkWorkspace) -> IkReport {
        let mut report = IkReport::default();
        if self.validate().is_err() {
            return report;
        }
        let n = self.bones.len();
        let active: usize = self.handles.iter().filter(|h| self.active(h)).count();
        let rows = 3 * active;
        let cols = 3 * n;
        ws.prepare(self);
        ws.jac.resize(rows * cols, 0.0);
        ws.residual.resize(rows, 0.0);
        ws.normal.resize(rows * rows, 0.0);
        ws.rhs.resize(rows, 0.0);
        ws.step.resize(cols, 0.0);
        ws.free.resize(cols, true);
        let tol2 = options.tolerance * options.tolerance;
        let mut lambda = -1.0f64;
        let mut fresh = true;
        let mut f = 0.0f32;
        while report.iterations < options.max_iterations {
            if fresh {
                self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut ws.frames);
                f = self.fill_jacobian(ws, cols);
                let worst = max_residual2(&ws.residual);
                report.energy = f;
                report.max_residual = worst.sqrt();
                if worst <= tol2 {
                    report.stop = IkStop::Reached;
                    report.reached = true;
                    report.converged = true;
                    return report;
                }
                if lambda < 0.0 {
                    let trace: f64 = ws.jac.iter().map(|&j| (j as f64) * (j as f64)).sum();
                    lambda = 1e-3 * trace / rows.max(1) as f64;
                }
                ws.free.fill(true);
            }
            report.iterations += 1;
            self.lm_step(ws, rows, cols, lambda);
            // Freeze angles a step would push past a limit, and solve again without them.
            if self.freeze_limited(ws) {
                self.lm_step(ws, rows, cols, lambda);
            }
            ws.save_poses(self);
            let deg = 180.0 / std::f32::consts::PI;
            for i in 0..n {
                let d = Vec3::new(ws.step[3 * i], ws.step[3 * i + 1], ws.step[3 * i + 2]);
                self.bones[i].pose = ws.saved[i] + d * deg;
                self.clamp_pose(i);
            }
            self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut []);
            let f_new = self.energy_from(&ws.models);
            if f_new < f {
                lambda = (lambda * 0.3).max(1e-12);
                fresh = true;
            } else {
                ws.restore_poses(self);
                lambda *= 4.0;
                fresh = false;
                // Damping this large means no step helps: a minimum.
                if lambda > 1e12 {
                    report.stop = IkStop::AtMinimum;
                    report.converged = true;
                    return report;
                }
            }
            if fresh {
                let grad2: f32 = (0..cols)
                    .map(|c| {
                        let g: f32 = (0..rows)
                            .map(|r| ws.jac[r * cols + c] * ws.residual[r])
                            .sum();
                        g * g
                    })
                    .sum();
                if grad2 < 1e-20 {
                    report.converged = true;
                }
            }
        }
        let stop = if report.converged {
            IkStop::AtMinimum
        } else {
            IkStop::Iterations
        };
        self.report(report.iterations, stop, ws)
    }

    /// Fills residuals and the Jacobian for the current frames; returns the energy.
    fn fill_jacobian(&self, ws: &mut IkWorkspace, cols: usize) -> f32 {
        ws.jac.fill(0.0);
        let mut f = 0.0;
        let mut row = 0;
        for h in self.handles.iter().filter(|h| self.active(h)) {
            let p = self.tip(&ws.models, h.bone as usize);
            let e = p - Vec3A::from(h.target);
            f += 0.5 * e.length_squared();
            ws.residual[row..row + 3].copy_from_slice(&e.to_array());
            let mut b = Some(h.bone as usize);
            while let Some(i) = b {
                let fr = &ws.frames[i];
                let d = p - fr.origin;
                for (a, axis) in fr.axes.iter().enumerate() {
                    let col = axis.cross(d);
                    for k in 0..3 {
                        ws.jac[(row + k) * cols + 3 * i + a] = col[k];
                    }
                }
                b = self.parent_of(i);
            }
            row += 3;
        }
        f
    }

    /// Solves `(J_f J_fᵀ + λ I) y = e` over the free columns and sets `step = -J_fᵀ y`.
    fn lm_step(&self, ws: &mut IkWorkspace, rows: usize, cols: usize, lambda: f64) {
        for r in 0..rows {
            for s in r..rows {
                let mut acc = 0.0f64;
                for c in 0..cols {
                    if ws.free[c] {
                        acc += ws.jac[r * cols + c] as f64 * ws.jac[s * cols + c] as f64;
                    }
                }
                ws.normal[r * rows + s] = acc;
                ws.normal[s * rows + r] = acc;
            }
            ws.normal[r * rows + r] += lambda;
            ws.rhs[r] = ws.residual[r] as f64;
        }
        cholesky_solve(&mut ws.normal, &mut ws.rhs, rows);
        for c in 0..cols {
            let mut acc = 0.0f64;
            if ws.free[c] {
                for r in 0..rows {
                    acc += ws.jac[r * cols + c] as f64 * ws.rhs[r];
                }
            }
            ws.step[c] = -acc as f32;
        }
    }

    /// Marks angles sitting at a limit whose step points further out as not free;
    /// true if any. (Steps that merely reach a limit are clamped afterwards.)
    fn freeze_limited(&self, ws: &mut IkWorkspace) -> bool {
        let mut any = false;
        for (i, b) in self.bones.iter().enumerate() {
            let Some(l) = b.limits else { continue };
            for a in 0..3 {
                let c = 3 * i + a;
                let step = ws.step[c];
                let pinned =
                    (b.pose[a] <= l.min[a] && step < 0.0) || (b.pose[a] >= l.max[a] && step > 0.0);
                if ws.free[c] && pinned {
                    ws.free[c] = false;
                    any = true;
                }
            }
        }
        any
    }
}

fn max_residual2(residual: &[f32]) -> f32 {
    residual
        .chunks_exact(3)
        .map(|e| e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        .fold(0.0, f32::max)
}

/// In-place Cholesky solve of a symmetric positive definite `n × n` system (row-major);
/// the solution replaces `b`. A non-positive pivot is floored so the result stays finite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        let d = d.max(1e-30).sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
}
