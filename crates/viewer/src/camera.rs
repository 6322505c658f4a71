//! The viewer's camera: orbit, pan and zoom around a target point the way
//! MeshLab and Blender do, and a fly mode (WASD + mouse look) for walking
//! through rooms.
//!
//! One state serves both modes: a target point, a distance and two angles.
//! The eye is
//!
//! ```text
//! eye = target + distance · (cos pitch · sin yaw, sin pitch, cos pitch · cos yaw)
//! ```
//!
//! so yaw = pitch = 0 looks down −Z from the +Z side, like
//! [`Camera::framing`]. Orbiting changes the angles with the target fixed;
//! mouse look in fly mode changes them with the eye fixed (the target is
//! moved); flying moves eye and target together. Keeping one representation
//! means switching modes never jumps, and the state persists as five numbers
//! ([`crate::settings`]). Pitch is clamped short of ±90° so the view never
//! flips over the pole.

use glam::Vec3;
use ivg_scene::{Aabb, Camera};
use serde::{Deserialize, Serialize};

/// Largest |pitch|: just short of straight up or down.
pub const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;
/// Radians of orbit or look per pixel of mouse motion.
pub const RADIANS_PER_PIXEL: f32 = 0.008;
/// Factor on the distance per wheel step (one step is 50 points of scroll).
pub const ZOOM_PER_STEP: f32 = 0.85;
/// Smallest distance to the target, as a fraction of the scene radius.
const MIN_DISTANCE_FRACTION: f32 = 1e-3;

/// Orbit/fly camera state. Angles in radians, lengths in scene units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrbitCamera {
    /// The point orbited around and zoomed towards.
    pub target: Vec3,
    /// Eye to target distance (> 0).
    pub distance: f32,
    /// Rotation about +Y; 0 puts the eye on the +Z side of the target.
    pub yaw: f32,
    /// Elevation of the eye above the target's horizontal plane.
    pub pitch: f32,
    /// Full vertical field of view.
    pub yfov: f32,
}

impl OrbitCamera {
    /// The view [`Camera::framing`] gives: the whole of `bounds` seen from
    /// the front, slightly above, 50° field of view.
    pub fn framing(bounds: &Aabb) -> OrbitCamera {
        let mut c = OrbitCamera {
            target: Vec3::ZERO,
            distance: 1.0,
            yaw: 0.0,
            pitch: 0.35f32.atan(),
            yfov: 50f32.to_radians(),
        };
        c.frame(bounds);
        c
    }

    /// The orbit state closest to a scene's `camera`: same eye, direction
    /// and field of view, with the target where the view ray passes the
    /// centre of `bounds` (so orbiting turns about the scene).
    pub fn from_camera(camera: &Camera, bounds: &Aabb) -> OrbitCamera {
        let forward = camera.forward().try_normalize().unwrap_or(Vec3::NEG_Z);
        let (centre, radius) = sphere(bounds);
        let along = (centre - camera.position).dot(forward);
        let distance = if along > radius * MIN_DISTANCE_FRACTION {
            along
        } else {
            radius.max(1e-3)
        };
        let back = -forward;
        OrbitCamera {
            target: camera.position + forward * distance,
            distance,
            yaw: back.x.atan2(back.z),
            pitch: back.y.clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH),
            yfov: if camera.yfov.is_finite() && camera.yfov > 0.01 && camera.yfov < 3.1 {
                camera.yfov
            } else {
                50f32.to_radians()
            },
        }
    }

    /// Unit vector from the target to the eye.
    pub fn back(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Eye position.
    pub fn eye(&self) -> Vec3 {
        self.target + self.back() * self.distance
    }

    /// The camera's right and up axes (unit, world space).
    pub fn right_up(&self) -> (Vec3, Vec3) {
        let forward = -self.back();
        let right = forward.cross(Vec3::Y).try_normalize().unwrap_or(Vec3::X);
        (right, right.cross(forward))
    }

    /// Turns about the target by a mouse drag of `dx, dy` pixels (drag right
    /// turns the scene right, drag down tilts it towards the viewer).
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * RADIANS_PER_PIXEL;
        self.pitch = (self.pitch + dy * RADIANS_PER_PIXEL).clamp(-MAX_PITCH, MAX_PITCH);
        self.yaw = wrap_angle(self.yaw);
    }

    /// Moves target and eye in the view plane so that the point at the
    /// target's depth follows a drag of `dx, dy` pixels in a viewport
    /// `viewport_height` pixels tall.
    pub fn pan(&mut self, dx: f32, dy: f32, viewport_height: f32) {
        let units_per_pixel =
            2.0 * self.distance * (0.5 * self.yfov).tan() / viewport_height.max(1.0);
        let (right, up) = self.right_up();
        self.target += (-right * dx + up * dy) * units_per_pixel;
    }

    /// Moves the eye towards (`steps` > 0) or away from the target, by
    /// [`ZOOM_PER_STEP`] per step, never closer than a thousandth of
    /// `scene_radius`.
    pub fn zoom(&mut self, steps: f32, scene_radius: f32) {
        let min = (scene_radius * MIN_DISTANCE_FRACTION).max(1e-6);
        self.distance = (self.distance * ZOOM_PER_STEP.powf(steps)).max(min);
    }

    /// Fly-mode mouse look: turns the view by `dx, dy` pixels with the eye
    /// fixed.
    pub fn look(&mut self, dx: f32, dy: f32) {
        let eye = self.eye();
        self.yaw = wrap_angle(self.yaw - dx * RADIANS_PER_PIXEL);
        self.pitch = (self.pitch + dy * RADIANS_PER_PIXEL).clamp(-MAX_PITCH, MAX_PITCH);
        self.target = eye - self.back() * self.distance;
    }

    /// Fly-mode motion: moves eye and target by `local` (x right, y up,
    /// z forward, each in −1..1) × `speed` units per second × `seconds`.
    pub fn fly(&mut self, local: Vec3, speed: f32, seconds: f32) {
        let (right, up) = self.right_up();
        let forward = -self.back();
        self.target += (right * local.x + up * local.y + forward * local.z) * speed * seconds;
    }

    /// Keeps the direction and fits `bounds`' bounding sphere in the view.
    pub fn frame(&mut self, bounds: &Aabb) {
        let (centre, radius) = sphere(bounds);
        self.target = centre;
        // The narrower field is vertical for wide viewports; a square one is assumed.
        self.distance = radius / (0.5 * self.yfov).sin();
    }

    /// The renderer's camera, with near and far planes that enclose
    /// `bounds` from wherever the eye is.
    pub fn to_camera(self, bounds: &Aabb) -> Camera {
        let (centre, radius) = sphere(bounds);
        let eye = self.eye();
        let mut c = Camera::look_at("viewer", eye, self.target, Vec3::Y, self.yfov);
        let to_centre = (centre - eye).length();
        c.znear = (to_centre - radius).max(radius * 1e-4).max(1e-5);
        c.zfar = Some(to_centre + 2.0 * radius);
        c
    }

    /// False for states no interaction produces (NaN, zero distance): a
    /// corrupt settings file is replaced by the framing view.
    pub fn is_valid(&self) -> bool {
        self.target.is_finite()
            && self.distance.is_finite()
            && self.distance > 0.0
            && self.yaw.is_finite()
            && self.pitch.abs() <= MAX_PITCH + 1e-4
            && self.yfov > 0.01
            && self.yfov < 3.1
    }
}

/// Centre and radius of the bounding sphere of `bounds` (unit sphere at the
/// origin when empty).
pub fn sphere(bounds: &Aabb) -> (Vec3, f32) {
    if bounds.is_empty() {
        (Vec3::ZERO, 1.0)
    } else {
        (bounds.center(), (0.5 * bounds.size().length()).max(1e-3))
    }
}

fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Aabb {
        Aabb::from_points(&[Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 2.0, 2.0)])
    }

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).length() <= tol
    }

    #[test]
    fn framing_matches_the_scene_crates_framing_view() {
        let b = unit_box();
        let ours = OrbitCamera::framing(&b).to_camera(&b);
        let theirs = Camera::framing(&b);
        assert!(
            close(ours.position, theirs.position, 1e-4),
            "{ours:?} {theirs:?}"
        );
        assert!(close(ours.forward(), theirs.forward(), 1e-5));
    }

    #[test]
    fn framed_bounds_fit_the_field_of_view() {
        let b = unit_box();
        let c = OrbitCamera::framing(&b);
        let (centre, radius) = sphere(&b);
        // The sphere's angular radius seen from the eye is half the field.
        let angular = (radius / (c.eye() - centre).length()).asin();
        assert!((angular - 0.5 * c.yfov).abs() < 1e-5);
        let cam = c.to_camera(&b);
        let d = (centre - cam.position).length();
        assert!(cam.znear <= d - radius + 1e-4 && cam.zfar.is_some_and(|f| f >= d + radius));
    }

    #[test]
    fn from_camera_keeps_eye_and_direction() {
        let b = unit_box();
        let eye = Vec3::new(4.0, 3.0, 5.0);
        let cam = Camera::look_at("c", eye, Vec3::new(0.5, 0.8, -0.3), Vec3::Y, 0.7);
        let o = OrbitCamera::from_camera(&cam, &b);
        assert!(close(o.eye(), eye, 1e-4), "{:?} vs {eye:?}", o.eye());
        assert!(close(-o.back(), cam.forward(), 1e-5));
        assert_eq!(o.yfov, 0.7);
        // The target lies on the view ray, level with the scene centre.
        let (centre, _) = sphere(&b);
        assert!(
            ((o.target - eye).dot(cam.forward()) - (centre - eye).dot(cam.forward())).abs() < 1e-4
        );
    }

    #[test]
    fn orbit_keeps_target_and_distance_and_clamps_pitch() {
        let mut c = OrbitCamera::framing(&unit_box());
        let (target, distance) = (c.target, c.distance);
        c.orbit(120.0, -40.0);
        assert_eq!(c.target, target);
        assert!(((c.eye() - target).length() - distance).abs() < 1e-4);
        c.orbit(0.0, 1e6);
        assert_eq!(c.pitch, MAX_PITCH);
        let cam = c.to_camera(&unit_box());
        assert!(cam.position.is_finite() && cam.rotation.is_finite());
        // Dragging right turns the eye towards −X (the scene turns right).
        let mut d = OrbitCamera::framing(&unit_box());
        d.orbit(10.0, 0.0);
        assert!(d.eye().x < d.target.x);
    }

    #[test]
    fn pan_moves_in_the_view_plane_by_the_pixel_footprint() {
        let mut c = OrbitCamera::framing(&unit_box());
        let before = c;
        let height = 600.0;
        c.pan(30.0, -20.0, height);
        let moved = c.target - before.target;
        assert!(moved.dot(before.back()).abs() < 1e-5, "pan must not dolly");
        let per_pixel = 2.0 * c.distance * (0.5 * c.yfov).tan() / height;
        let expected = (30f32.hypot(20.0)) * per_pixel;
        assert!((moved.length() - expected).abs() < 1e-4);
        let (right, _) = before.right_up();
        assert!(
            moved.dot(right) < 0.0,
            "dragging right moves the scene right"
        );
        assert_eq!(c.back(), before.back());
    }

    #[test]
    fn zoom_is_multiplicative_and_bounded() {
        let mut c = OrbitCamera::framing(&unit_box());
        let d0 = c.distance;
        c.zoom(1.0, 2.0);
        assert!((c.distance - d0 * ZOOM_PER_STEP).abs() < 1e-5);
        c.zoom(-1.0, 2.0);
        assert!((c.distance - d0).abs() < 1e-4);
        c.zoom(1e4, 2.0);
        assert!(
            (c.distance - 2.0 * MIN_DISTANCE_FRACTION).abs() < 1e-7,
            "clamped at the minimum"
        );
        assert!(c.is_valid());
    }

    #[test]
    fn fly_look_keeps_the_eye_and_fly_moves_it() {
        let mut c = OrbitCamera::framing(&unit_box());
        let eye = c.eye();
        c.look(50.0, 25.0);
        assert!(close(c.eye(), eye, 1e-4));
        let forward = -c.back();
        c.fly(Vec3::Z, 2.0, 0.5);
        assert!(close(c.eye(), eye + forward, 1e-4));
        let (right, _) = c.right_up();
        let e1 = c.eye();
        c.fly(Vec3::X, 1.0, 1.0);
        assert!(close(c.eye(), e1 + right, 1e-4));
    }

    #[test]
    fn invalid_states_are_recognised() {
        let good = OrbitCamera::framing(&unit_box());
        assert!(good.is_valid());
        for bad in [
            OrbitCamera {
                distance: 0.0,
                ..good
            },
            OrbitCamera {
                target: Vec3::NAN,
                ..good
            },
            OrbitCamera { pitch: 2.0, ..good },
            OrbitCamera { yfov: 0.0, ..good },
        ] {
            assert!(!bad.is_valid(), "{bad:?}");
        }
    }
}
