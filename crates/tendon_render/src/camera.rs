//! Cameras: a plain look-at camera, and an orbit camera that the viewer's mouse drives.

use glam::{Mat4, Vec3};

/// Where the camera is and what it sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Camera {
    /// A camera that frames the box `min..max` from direction `from` (towards the eye).
    pub fn framing(min: Vec3, max: Vec3, from: Vec3) -> Self {
        let fov_y = 40f32.to_radians();
        let (center, distance) = frame_distance(min, max, fov_y);
        Self {
            eye: center + from.normalize_or(Vec3::Z) * distance,
            target: center,
            fov_y,
        }
    }

    /// The camera's up vector (world +y unless it looks straight along y).
    fn up(&self) -> Vec3 {
        if (self.eye - self.target).normalize_or(Vec3::Z).y.abs() > 0.99 {
            Vec3::Z
        } else {
            Vec3::Y
        }
    }

    /// The view-projection matrix for an image of `width` × `height`.
    pub fn view_proj(&self, width: u32, height: u32) -> Mat4 {
        let dist = (self.eye - self.target).length().max(1e-3);
        // wgpu's clip space: depth 0 to 1, y up (the DirectX convention).
        let proj = glam::camera::rh::proj::directx::perspective(
            self.fov_y,
            width as f32 / height.max(1) as f32,
            dist * 0.01,
            dist * 100.0,
        );
        proj * glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up())
    }

    /// Where world point `p` lands in an image of `width` × `height` (pixels from the top
    /// left), or `None` behind the camera.
    pub fn project(&self, p: Vec3, width: u32, height: u32) -> Option<(f32, f32)> {
        let c = self.view_proj(width, height) * p.extend(1.0);
        (c.w > 0.0).then(|| {
            let ndc = c.truncate() / c.w;
            (
                (ndc.x + 1.0) * 0.5 * width as f32,
                (1.0 - ndc.y) * 0.5 * height as f32,
            )
        })
    }

    /// The world-space ray (origin, unit direction) through pixel `(x, y)` of an image of
    /// `width` × `height`: for picking and dragging in the viewport.
    pub fn ray(&self, x: f32, y: f32, width: u32, height: u32) -> (Vec3, Vec3) {
        let inv = self.view_proj(width, height).inverse();
        let ndc_x = x / width.max(1) as f32 * 2.0 - 1.0;
        let ndc_y = 1.0 - y / height.max(1) as f32 * 2.0;
        let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
        let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        (near, (far - near).normalize_or(self.target - self.eye))
    }
}

/// The centre of `min..max` and the distance at which a sphere around it fills `fov_y`.
pub(crate) fn frame_distance(min: Vec3, max: Vec3, fov_y: f32) -> (Vec3, f32) {
    let center = (min + max) * 0.5;
    let radius = ((max - min).length() * 0.5).max(0.1);
    (center, radius / (fov_y * 0.5).sin() * 1.05)
}

/// A camera circling a target: yaw about world +y, pitch above the ground plane.
/// Angles are radians; pitch stays inside ±89° so the view never flips.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// Point orbited and looked at.
    pub target: Vec3,
    /// Eye distance from the target.
    pub distance: f32,
    /// Rotation about +y; 0 puts the eye on +z.
    pub yaw: f32,
    /// Elevation; positive is above the target.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

const PITCH_LIMIT: f32 = 89f32.to_radians();

impl Default for Orbit {
    fn default() -> Self {
        Self {
            target: Vec3::ZERO,
            distance: 5.0,
            yaw: 0.5,
            pitch: 0.3,
            fov_y: 40f32.to_radians(),
        }
    }
}

impl Orbit {
    /// An orbit that frames the box `min..max`, keeping this orbit's angles.
    pub fn framing(self, min: Vec3, max: Vec3) -> Self {
        let (target, distance) = frame_distance(min, max, self.fov_y);
        Self {
            target,
            distance,
            ..self
        }
    }

    /// This orbit turned so that the eye lies along `dir` from the target (yaw and pitch
    /// from the direction; pitch clamped as in [`rotate`](Self::rotate)).
    pub fn looking_from(self, dir: Vec3) -> Self {
        let d = dir.normalize_or(Vec3::Z);
        Self {
            yaw: d.x.atan2(d.z).rem_euclid(std::f32::consts::TAU),
            pitch: d.y.clamp(-1.0, 1.0).asin().clamp(-PITCH_LIMIT, PITCH_LIMIT),
            ..self
        }
    }

    /// Unit vector from the target towards the eye.
    pub fn direction(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(sy * cp, sp, cy * cp)
    }

    /// The camera it gives.
    pub fn camera(&self) -> Camera {
        Camera {
            eye: self.target + self.direction() * self.distance,
            target: self.target,
            fov_y: self.fov_y,
        }
    }

    /// Turns by `yaw` and `pitch` radians (a mouse drag); pitch is clamped.
    pub fn rotate(&mut self, yaw: f32, pitch: f32) {
        if yaw.is_finite() && pitch.is_finite() {
            self.yaw = (self.yaw + yaw).rem_euclid(std::f32::consts::TAU);
            self.pitch = (self.pitch + pitch).clamp(-PITCH_LIMIT, PITCH_LIMIT);
        }
    }

    /// Slides target and eye in the view plane by `dx`, `dy` in units of the view
    /// height at the target (a drag across the whole image height moves by 1.0): right
    /// and up on screen are positive.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        if !(dx.is_finite() && dy.is_finite()) {
            return;
        }
        let forward = -self.direction();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let height = 2.0 * self.distance * (self.fov_y * 0.5).tan();
        self.target += (right * dx + up * dy) * height;
    }

    /// Moves the eye towards the target by `factor` (below 1 closer, above 1 farther).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(1e-3, 1e6);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4 * (1.0 + b.length())
    }

    #[test]
    fn framing_puts_every_corner_in_the_image() {
        let (lo, hi) = (Vec3::new(-1.0, 0.0, -0.5), Vec3::new(2.0, 1.8, 0.5));
        for cam in [
            Camera::framing(lo, hi, Vec3::new(1.0, 0.5, 1.0)),
            Orbit::default().framing(lo, hi).camera(),
        ] {
            for k in 0..8 {
                let c = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                let (x, y) = cam.project(c, 640, 480).unwrap();
                assert!(
                    (0.0..640.0).contains(&x) && (0.0..480.0).contains(&y),
                    "{c} -> {x},{y}"
                );
            }
        }
    }

    #[test]
    fn orbit_rotate_keeps_target_and_distance_and_clamps_pitch() {
        let mut o = Orbit {
            target: Vec3::new(1.0, 2.0, 3.0),
            distance: 4.0,
            ..Orbit::default()
        };
        o.rotate(1.0, 0.2);
        let c = o.camera();
        assert!(((c.eye - c.target).length() - 4.0).abs() < 1e-5);
        assert_eq!(c.target, Vec3::new(1.0, 2.0, 3.0));
        o.rotate(0.0, 10.0);
        assert!((o.pitch - 89f32.to_radians()).abs() < 1e-6);
        o.rotate(f32::NAN, 1.0);
        assert!(o.yaw.is_finite());
        // Yaw 0, pitch 0 looks down -z from +z.
        let o = Orbit {
            yaw: 0.0,
            pitch: 0.0,
            ..Orbit::default()
        };
        assert!(close(o.direction(), Vec3::Z));
    }

    #[test]
    fn pan_slides_the_view_without_turning_it_and_zoom_scales_distance() {
        let mut o = Orbit::default();
        let before = o.camera();
        let (w, h) = (800, 600);
        let centre = before.project(before.target, w, h).unwrap();
        o.pan(0.25, 0.0);
        let after = o.camera();
        // Same direction and distance; the old target moves a quarter of the image height
        // to the left (the view slid right).
        assert!(close(after.eye - after.target, before.eye - before.target));
        let (x, y) = after.project(before.target, w, h).unwrap();
        assert!(
            (centre.0 - x - 0.25 * h as f32).abs() < 0.5,
            "{centre:?} -> {x}"
        );
        assert!((y - centre.1).abs() < 0.5);
        o.pan(0.0, 0.5);
        let (_, y) = o.camera().project(before.target, w, h).unwrap();
        assert!((y - centre.1 - 0.5 * h as f32).abs() < 0.5);
        let d = o.distance;
        o.zoom(0.5);
        assert!((o.distance - d * 0.5).abs() < 1e-6);
        o.zoom(-1.0);
        o.zoom(f32::INFINITY);
        assert!((o.distance - d * 0.5).abs() < 1e-6);
    }

    #[test]
    fn the_ray_through_a_projected_point_passes_through_it() {
        let cam = Orbit::default().camera();
        let p = Vec3::new(0.3, -0.2, 0.4);
        let (x, y) = cam.project(p, 640, 480).unwrap();
        let (o, d) = cam.ray(x, y, 640, 480);
        let along = (p - o).dot(d);
        assert!((o + d * along - p).length() < 1e-3);
    }
}
