//! Punctual lights at a shading point: where each can reach, and its
//! irradiance there when unoccluded.

use glam::Vec3;
use ivg_scene::{Light, LightKind};

use super::{PathTracer, TraceStats};
use crate::trace::Hit;

/// Where a punctual light can be non-zero, conservatively: a cheap test
/// that spares [`Light::incident`] (two cosines for a spot) at the shading
/// points it would give exactly zero anyway, which for a narrow spot is most
/// of them. It never excludes a point the light reaches, so results are
/// unchanged: the cone is widened by `MARGIN` in cosine and the range by
/// `MARGIN` relative, far above the f32 rounding of either formula.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct LightReach {
    /// A spot's `cos(outer cone) − MARGIN` when positive (narrower than a
    /// hemisphere), else `None`: no cone test.
    cos_outer: Option<f32>,
    /// `(range · (1 + MARGIN))²` of a positional light with a range.
    range2: Option<f32>,
}

impl LightReach {
    const MARGIN: f32 = 1e-4;

    /// The reach of `light`; no test at all unless its colour and intensity
    /// are finite (`0 · ∞` would not be zero).
    pub(super) fn new(light: &Light) -> LightReach {
        if !(light.is_positional() && light.color.is_finite() && light.intensity.is_finite()) {
            return LightReach::default();
        }
        let cos_outer = match light.kind {
            LightKind::Spot {
                outer_cone_angle, ..
            } => Some(outer_cone_angle.cos() - Self::MARGIN).filter(|&c| c > 0.0),
            _ => None,
        };
        let range2 = light
            .range
            .filter(|&r| r > 0.0)
            .map(|r| (r * (1.0 + Self::MARGIN)).powi(2))
            .filter(|r2| r2.is_finite());
        LightReach { cos_outer, range2 }
    }

    /// Whether `light` certainly gives `point` no light: outside its range
    /// or its cone (`s < c·d` for `s` the distance along the axis, as
    /// `s < 0 ∨ s² < c²·d²`, without a square root).
    #[inline]
    fn excludes(&self, light: &Light, point: Vec3) -> bool {
        let v = point - light.position;
        let d2 = v.length_squared();
        if self.range2.is_some_and(|r2| d2 > r2) {
            return true;
        }
        self.cos_outer.is_some_and(|c| {
            let s = light.direction.dot(v);
            s < 0.0 || s * s < c * c * d2
        })
    }
}

impl PathTracer<'_> {
    /// Irradiance `E` and cosine of punctual `light` at a shading point
    /// (normal `n`, shadow rays from `p`), `None` when it faces away, is
    /// dark (outside its `reach` or not) or is occluded.
    pub(super) fn punctual(
        &self,
        light: &Light,
        reach: &LightReach,
        hit: &Hit,
        n: Vec3,
        p: Vec3,
        stats: &mut TraceStats,
    ) -> Option<(Vec3, f32)> {
        if reach.excludes(light, hit.point) {
            return None;
        }
        let (e, wl, _) = light.incident(hit.point);
        let cos = n.dot(wl);
        if cos <= 0.0 || e.max_element() <= 0.0 {
            return None;
        }
        stats.shadow_rays += 1;
        let tmax = if matches!(light.kind, LightKind::Directional) {
            f32::INFINITY
        } else {
            (light.position - p).length()
        };
        (!self.tracer.occluded_from(p, wl, tmax, Some(hit.global))).then_some((e, cos))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{Rng, uniform_sphere};

    /// A light's reach excludes only points it gives exactly zero, also
    /// right at the edge of its cone and range, and most points outside.
    #[test]
    fn light_reach_excludes_only_unlit_points() {
        let mut spot = Light::point("s", Vec3::new(0.5, 3.0, -1.0), Vec3::ONE, 300.0);
        spot.kind = LightKind::Spot {
            inner_cone_angle: 0.3,
            outer_cone_angle: 0.45,
        };
        spot.direction = Vec3::new(0.6, -1.0, 0.2).normalize();
        spot.range = Some(4.0);
        let reach = LightReach::new(&spot);
        let mut rng = Rng::new(5);
        let (mut excluded, mut lit) = (0, 0);
        for i in 0..200_000 {
            let d = uniform_sphere(rng.next_f32(), rng.next_f32());
            // Every other point on the cone's edge or the range's, give or
            // take a few ulps, where rounding decides.
            let (d, r) = if i % 2 == 0 {
                let t = (d - spot.direction * d.dot(spot.direction)).normalize_or(Vec3::X);
                let a = 0.45 + (rng.next_f32() - 0.5) * 1e-5;
                (spot.direction * a.cos() + t * a.sin(), 4.0 * rng.next_f32())
            } else {
                (d, 4.0 + (rng.next_f32() - 0.5) * 1e-3)
            };
            let point = spot.position + d * r;
            let e = spot.incident(point).0;
            if reach.excludes(&spot, point) {
                excluded += 1;
                assert_eq!(e, Vec3::ZERO, "{point}");
            } else if e.max_element() > 0.0 {
                lit += 1;
            }
        }
        assert!(
            excluded > 50_000 && lit > 10_000,
            "{excluded} excluded, {lit} lit"
        );
        // No cone test for a cone as wide as a hemisphere, none for a point
        // light without a range.
        spot.kind = LightKind::Spot {
            inner_cone_angle: 1.0,
            outer_cone_angle: std::f32::consts::FRAC_PI_2,
        };
        assert_eq!(LightReach::new(&spot).cos_outer, None);
        let point = Light::point("p", Vec3::ZERO, Vec3::ONE, 1.0);
        assert_eq!(LightReach::new(&point), LightReach::default());
    }
}
