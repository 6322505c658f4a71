//! Perspective cameras, glTF convention: the camera looks down its local −Z
//! with +Y up; `yfov` is the full vertical field of view in radians.

use glam::{Mat4, Quat, Vec3};

/// A perspective camera in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Name from the file.
    pub name: String,
    /// Eye position.
    pub position: Vec3,
    /// Orientation: maps camera space (looking down −Z) to world space.
    pub rotation: Quat,
    /// Vertical field of view, radians.
    pub yfov: f32,
    /// Aspect ratio (width / height) if the file fixes one.
    pub aspect_ratio: Option<f32>,
    /// Near plane distance.
    pub znear: f32,
    /// Far plane distance (infinite projection when absent).
    pub zfar: Option<f32>,
}

impl Camera {
    /// A camera at `eye` looking at `target` with `up` as the up hint.
    /// Falls back to another up axis when `up` is parallel to the view.
    pub fn look_at(name: &str, eye: Vec3, target: Vec3, up: Vec3, yfov: f32) -> Camera {
        let forward = (target - eye).try_normalize().unwrap_or(Vec3::NEG_Z);
        let up = if forward.cross(up).length_squared() < 1e-12 {
            if forward.y.abs() < 0.9 {
                Vec3::Y
            } else {
                Vec3::Z
            }
        } else {
            up
        };
        // Camera-to-world: columns are right, up and back (the camera looks down −Z).
        let right = forward.cross(up).normalize();
        let true_up = right.cross(forward);
        let rotation = Quat::from_mat3(&glam::Mat3::from_cols(right, true_up, -forward));
        Camera {
            name: name.to_string(),
            position: eye,
            rotation,
            yfov,
            aspect_ratio: None,
            znear: 0.01,
            zfar: None,
        }
    }

    /// A camera that sees all of `bounds` from the front (+Z side), slightly
    /// above, with a 50° vertical field of view: the view used when a file
    /// brings no camera.
    pub fn framing(bounds: &crate::mesh::Aabb) -> Camera {
        let (centre, radius) = if bounds.is_empty() {
            (Vec3::ZERO, 1.0)
        } else {
            (bounds.center(), (0.5 * bounds.size().length()).max(1e-3))
        };
        let yfov = 50f32.to_radians();
        let distance = radius / (0.5 * yfov).sin();
        let dir = Vec3::new(0.0, 0.35, 1.0).normalize();
        let mut c = Camera::look_at("framing", centre + dir * distance, centre, Vec3::Y, yfov);
        c.znear = (distance - radius).max(distance * 1e-3);
        c.zfar = Some(distance + 2.0 * radius);
        c
    }

    /// Unit viewing direction in world space.
    pub fn forward(&self) -> Vec3 {
        self.rotation * Vec3::NEG_Z
    }

    /// World-to-camera matrix.
    pub fn view_matrix(&self) -> Mat4 {
        Mat4::from_rotation_translation(self.rotation, self.position).inverse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_points_forward() {
        let c = Camera::look_at(
            "c",
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            1.0,
        );
        assert!((c.forward() - Vec3::NEG_Z).length() < 1e-6);
        let p = c.view_matrix().transform_point3(Vec3::new(0.0, 1.0, 0.0));
        assert!((p - Vec3::new(0.0, 0.0, -5.0)).length() < 1e-5);
        let b = crate::mesh::Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        let f = Camera::framing(&b);
        // The bounding sphere fits the vertical field of view.
        let to_centre = -f.position;
        assert!((to_centre.normalize() - f.forward()).length() < 1e-5);
        assert!((3f32.sqrt() / to_centre.length() - (0.5 * f.yfov).sin()).abs() < 1e-5);
        let straight_down = Camera::look_at("d", Vec3::Y, Vec3::ZERO, Vec3::Y, 1.0);
        assert!((straight_down.forward() - Vec3::NEG_Y).length() < 1e-6);
    }
}
