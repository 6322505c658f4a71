//! `KHR_lights_punctual` lights and perspective cameras at their node's
//! world pose, with out-of-range values replaced (and warned about) or
//! refused.

use glam::{DMat4, DQuat, Quat, Vec3};

use crate::camera::Camera;
use crate::error::{Result, SceneError};
use crate::light::{Light, LightKind};

use super::Loader;
use super::materials::sanitize_colour;

impl Loader<'_> {
    /// World translation and rotation (scale and shear removed) of a node.
    fn pose(&mut self, world: DMat4, label: &str) -> (Vec3, Quat) {
        let (_, rotation, translation) = world.to_scale_rotation_translation();
        let rotation = if rotation.is_finite() && rotation.length_squared() > 1e-12 {
            rotation.normalize()
        } else {
            self.warn(format!(
                "{label}: world transform has no rotation (zero scale?); identity used"
            ));
            DQuat::IDENTITY
        };
        (translation.as_vec3(), rotation.as_quat())
    }

    pub(super) fn light(
        &mut self,
        light: &::gltf::khr_lights_punctual::Light<'_>,
        node: &::gltf::Node<'_>,
        world: DMat4,
        label: &str,
    ) {
        use ::gltf::khr_lights_punctual::Kind;
        let kind = match light.kind() {
            Kind::Point => LightKind::Point,
            Kind::Directional => LightKind::Directional,
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let outer = if outer_cone_angle.is_finite() {
                    outer_cone_angle.clamp(0.0, std::f32::consts::FRAC_PI_2)
                } else {
                    std::f32::consts::FRAC_PI_4
                };
                let inner = if inner_cone_angle.is_finite() {
                    inner_cone_angle.clamp(0.0, outer)
                } else {
                    0.0
                };
                if inner != inner_cone_angle || outer != outer_cone_angle {
                    self.warn(format!(
                        "{label}: spot cone angles {inner_cone_angle}, {outer_cone_angle} must satisfy 0 ≤ inner ≤ outer ≤ π/2; clamped"
                    ));
                }
                LightKind::Spot {
                    inner_cone_angle: inner,
                    outer_cone_angle: outer,
                }
            }
        };
        let (position, rotation) = self.pose(world, label);
        let intensity = light.intensity();
        let intensity = if intensity.is_finite() && intensity >= 0.0 {
            intensity
        } else {
            self.warn(format!(
                "{label}: light intensity {intensity} replaced by 0"
            ));
            0.0
        };
        let name = light
            .name()
            .or(node.name())
            .map_or_else(|| format!("light {}", light.index()), str::to_string);
        self.asset.lights.push(Light {
            name,
            kind,
            color: sanitize_colour(Vec3::from(light.color())).max(Vec3::ZERO),
            intensity,
            range: light.range().filter(|r| r.is_finite() && *r > 0.0),
            position,
            direction: (rotation * Vec3::NEG_Z).normalize_or(Vec3::NEG_Z),
        });
    }

    /// Cameras are read from the raw JSON: `gltf::Camera::projection`
    /// unwraps a missing `perspective` object.
    pub(super) fn camera(
        &mut self,
        index: usize,
        node: &::gltf::Node<'_>,
        world: DMat4,
        label: &str,
    ) -> Result<()> {
        use ::gltf::json::camera::Type;
        use ::gltf::json::validation::Checked;
        let json = self.doc.as_json();
        let Some(cam) = json.cameras.get(index) else {
            return Ok(());
        };
        let element = format!("camera {index}");
        let err = |m: &str| SceneError::parse(self.path, &element, m);
        match (&cam.type_, &cam.perspective) {
            (Checked::Valid(Type::Perspective), Some(p)) => {
                if !(p.yfov.is_finite() && p.yfov > 0.0 && p.yfov < std::f32::consts::PI) {
                    return Err(err("yfov must be in (0, π) radians"));
                }
                if !(p.znear.is_finite() && p.znear > 0.0) {
                    return Err(err("znear must be positive"));
                }
                if p.zfar.is_some_and(|f| !(f.is_finite() && f > p.znear)) {
                    return Err(err("zfar must be finite and greater than znear"));
                }
                if p.aspect_ratio.is_some_and(|a| !(a.is_finite() && a > 0.0)) {
                    return Err(err("aspectRatio must be positive"));
                }
                let (position, rotation) = self.pose(world, label);
                let name = cam
                    .name
                    .clone()
                    .or_else(|| node.name().map(str::to_string))
                    .unwrap_or_else(|| element.clone());
                self.asset.cameras.push(Camera {
                    name,
                    position,
                    rotation,
                    yfov: p.yfov,
                    aspect_ratio: p.aspect_ratio,
                    znear: p.znear,
                    zfar: p.zfar,
                });
            }
            (Checked::Valid(Type::Perspective), None) => {
                return Err(err(
                    "type is perspective but there is no `perspective` object",
                ));
            }
            _ => self.warn(format!(
                "{element} ({label}) is orthographic; ivg has perspective cameras only, skipped"
            )),
        }
        Ok(())
    }
}
