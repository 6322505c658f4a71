//! Punctual lights with the semantics of glTF's `KHR_lights_punctual`.
//!
//! Units: point and spot intensity in candela (lm/sr), directional in lux
//! (lm/m²), `color` a linear RGB multiplier. Irradiance from a point or spot
//! light at distance d along the unit vector l (from the surface to the light)
//! on a surface with normal n is `color · intensity · falloff · window(d) /
//! d² · max(n·l, 0)`; the spot falloff and range window are the ones the
//! extension's specification recommends, so the path tracer, the renderer and
//! other glTF viewers agree. This module is the one place those formulas live.

use glam::Vec3;

/// The kind of a punctual light and its kind-specific parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Emits equally in all directions from `position`.
    Point,
    /// A cone around `direction` from `position`; angles in radians from the axis.
    Spot {
        /// Angle at which the falloff begins.
        inner_cone_angle: f32,
        /// Angle at which the light reaches zero (≤ π/2).
        outer_cone_angle: f32,
    },
    /// Parallel light travelling along `direction`.
    Directional,
}

/// A punctual light in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// Name from the file.
    pub name: String,
    /// Kind and cone.
    pub kind: LightKind,
    /// Linear RGB colour.
    pub color: Vec3,
    /// Candela (point, spot) or lux (directional).
    pub intensity: f32,
    /// Distance beyond which the light has no effect (point and spot), if any.
    pub range: Option<f32>,
    /// World position (ignored for directional lights).
    pub position: Vec3,
    /// Unit direction the light travels (spot axis; ignored for point lights).
    pub direction: Vec3,
}

impl Light {
    /// A point light at `position` of `intensity` candela and linear `color`,
    /// without a range.
    pub fn point(name: &str, position: Vec3, color: Vec3, intensity: f32) -> Light {
        Light {
            name: name.to_string(),
            kind: LightKind::Point,
            color,
            intensity,
            range: None,
            position,
            direction: Vec3::NEG_Y,
        }
    }

    /// Whether this light casts light from a position (point or spot).
    pub fn is_positional(&self) -> bool {
        !matches!(self.kind, LightKind::Directional)
    }

    /// Angular falloff of a spot light for a unit direction `from_light`
    /// leaving the light (1 for point and directional lights).
    pub fn spot_falloff(&self, from_light: Vec3) -> f32 {
        match self.kind {
            LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let cos_outer = outer_cone_angle.cos();
                let cos_inner = inner_cone_angle.cos();
                let scale = 1.0 / (cos_inner - cos_outer).max(0.001);
                let offset = -cos_outer * scale;
                let t = (self.direction.dot(from_light) * scale + offset).clamp(0.0, 1.0);
                t * t
            }
            _ => 1.0,
        }
    }

    /// The range window `clamp(1 − (d/range)⁴, 0, 1)²` (1 without a range).
    pub fn range_window(&self, distance: f32) -> f32 {
        match self.range {
            Some(r) if r > 0.0 => {
                let x = distance / r;
                (1.0 - x * x * x * x).clamp(0.0, 1.0).powi(2)
            }
            _ => 1.0,
        }
    }

    /// Incident irradiance per unit cosine at `point` (W/m² in the light's
    /// photometric units, before the n·l factor), and the unit vector from
    /// `point` towards the light and the distance to it (infinite for a
    /// directional light). Returns zero irradiance at the light's position
    /// rather than dividing by zero; callers that sample near a light must
    /// handle the 1/d² growth themselves.
    pub fn incident(&self, point: Vec3) -> (Vec3, Vec3, f32) {
        match self.kind {
            LightKind::Directional => (self.color * self.intensity, -self.direction, f32::INFINITY),
            _ => {
                let to_light = self.position - point;
                let d2 = to_light.length_squared();
                if d2 == 0.0 || !d2.is_finite() {
                    return (Vec3::ZERO, Vec3::Y, 0.0);
                }
                let d = d2.sqrt();
                let l = to_light / d;
                let scale = self.intensity * self.spot_falloff(-l) * self.range_window(d) / d2;
                (self.color * scale, l, d)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot() -> Light {
        Light {
            name: "s".into(),
            kind: LightKind::Spot {
                inner_cone_angle: 0.2,
                outer_cone_angle: 0.4,
            },
            color: Vec3::ONE,
            intensity: 100.0,
            range: None,
            position: Vec3::ZERO,
            direction: Vec3::NEG_Y,
        }
    }

    #[test]
    fn inverse_square_and_cone() {
        let s = spot();
        let (e, l, d) = s.incident(Vec3::new(0.0, -2.0, 0.0));
        assert!((e.x - 25.0).abs() < 1e-4 && l == Vec3::Y && d == 2.0);
        // Outside the outer cone: nothing.
        let off_axis = Vec3::new(2.0 * 0.5f32.tan(), -2.0, 0.0);
        assert_eq!(s.incident(off_axis).0, Vec3::ZERO);
        // Between the cones: strictly between 0 and the axis value.
        let mid = Vec3::new(2.0 * 0.3f32.tan(), -2.0, 0.0);
        let f = s.spot_falloff(-(s.position - mid).normalize());
        assert!(f > 0.0 && f < 1.0, "{f}");
    }

    #[test]
    fn range_window_reaches_zero() {
        let mut p = spot();
        p.kind = LightKind::Point;
        p.range = Some(4.0);
        assert_eq!(p.range_window(4.0), 0.0);
        assert!((p.range_window(0.0) - 1.0).abs() < 1e-6);
        assert_eq!(p.incident(Vec3::ZERO).0, Vec3::ZERO);
    }
}
