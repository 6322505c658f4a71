//! `[[light]]` tables and the `[camera]`, checked key by key, and how they
//! join the lights and cameras of the placed assets once the scene's origin
//! is known (the file's camera first: it is the default view).

use glam::{DVec3, Vec3};
use toml::Spanned;

use crate::camera::Camera;
use crate::error::Result;
use crate::light::{Light, LightKind};
use crate::scene::Scene;

use super::schema::{CameraToml, LightKindToml, LightToml, ViewToml};
use super::{Ctx, Pending};

impl Ctx<'_> {
    /// Every object is placed (in f64): chooses the one origin, then adds the
    /// lights and cameras (f64 so far) relative to it, the file's camera first.
    pub(super) fn lights_and_cameras(
        &self,
        scene: &mut Scene,
        pending: Pending,
        lights: &[Spanned<LightToml>],
        camera: Option<&Spanned<CameraToml>>,
    ) -> Result<()> {
        scene.set_origin(scene.choose_origin());
        let origin = scene.origin;
        let relative = |w: DVec3| (w - origin).as_vec3();
        for (mut l, world) in pending.lights {
            l.position = relative(world);
            scene.lights.push(l);
        }
        for (i, l) in lights.iter().enumerate() {
            scene.lights.push(self.light(i, l, origin)?);
        }
        // The scene file's camera comes first: it is the default view.
        if let Some(c) = camera {
            scene.cameras.push(self.camera(c, origin)?);
        }
        for (mut c, world) in pending.cameras {
            c.position = relative(world);
            scene.cameras.push(c);
        }
        Ok(())
    }

    /// A `[[view]]`: a named camera, checked as `[camera]` is.
    pub(super) fn view(&self, v: &Spanned<ViewToml>, origin: DVec3) -> Result<Camera> {
        let view = v.get_ref();
        let as_camera = CameraToml {
            position: view.position,
            target: view.target,
            up: view.up,
            fov_deg: view.fov_deg,
            near: view.near,
            far: view.far,
        };
        let mut camera = self.camera_of(&v.span(), &as_camera, origin)?;
        camera.name = view.name.clone();
        Ok(camera)
    }

    fn camera(&self, c: &Spanned<CameraToml>, origin: DVec3) -> Result<Camera> {
        self.camera_of(&c.span(), c.get_ref(), origin)
    }

    fn camera_of(
        &self,
        span: &std::ops::Range<usize>,
        c: &CameraToml,
        origin: DVec3,
    ) -> Result<Camera> {
        let span = span.clone();
        let fov = c.fov_deg.unwrap_or(50.0);
        if !(fov > 0.0 && fov < 180.0) {
            return self.err(
                &span,
                "key `camera.fov_deg`",
                format!("{fov} is not in (0, 180)"),
            );
        }
        let (eye, target) = (DVec3::from(c.position), DVec3::from(c.target));
        let in_range = |v: DVec3| v.to_array().into_iter().all(crate::mesh::in_range);
        if !in_range(eye) || !in_range(target) || eye == target {
            return self.err(
                &span,
                "key `camera`",
                "position and target must be finite and distinct",
            );
        }
        let (eye, target) = ((eye - origin).as_vec3(), (target - origin).as_vec3());
        let mut cam = Camera::look_at(
            "scene camera",
            eye,
            target,
            c.up.map_or(Vec3::Y, Vec3::from),
            fov.to_radians(),
        );
        if let Some(n) = c.near {
            if !(n > 0.0 && n.is_finite()) {
                return self.err(&span, "key `camera.near`", format!("{n} must be > 0"));
            }
            cam.znear = n;
        }
        if let Some(f) = c.far {
            if !(f > cam.znear && f.is_finite()) {
                return self.err(
                    &span,
                    "key `camera.far`",
                    format!("{f} must be finite and beyond `near`"),
                );
            }
            cam.zfar = Some(f);
        }
        Ok(cam)
    }

    fn light(&self, index: usize, l: &Spanned<LightToml>, origin: DVec3) -> Result<Light> {
        let span = l.span();
        let l = l.get_ref();
        let key = format!("light[{index}]");
        if !(l.intensity.is_finite() && l.intensity >= 0.0) {
            return self.err(&span, &format!("{key}.intensity"), "must be finite and ≥ 0");
        }
        let color = Vec3::from(l.color.unwrap_or([1.0; 3]));
        if !color.is_finite() || color.min_element() < 0.0 {
            return self.err(
                &span,
                &format!("{key}.color"),
                "must be three finite numbers ≥ 0",
            );
        }
        let position = l.position.map(DVec3::from);
        let positional = !matches!(l.kind, LightKindToml::Directional);
        let in_range = |v: DVec3| v.to_array().into_iter().all(crate::mesh::in_range);
        if l.target.is_some_and(|t| !in_range(DVec3::from(t))) {
            return self.err(&span, &format!("{key}.target"), "must be finite");
        }
        if positional && position.is_none_or(|p| !in_range(p)) {
            return self.err(
                &span,
                &format!("{key}.position"),
                "point and spot lights need a finite position",
            );
        }
        let direction = self.light_direction(&span, &key, l, position)?;
        if l.range.is_some_and(|r| !(r > 0.0 && r.is_finite())) {
            return self.err(&span, &format!("{key}.range"), "must be positive");
        }
        let kind = self.light_kind(&span, &key, l)?;
        Ok(Light {
            name: l.name.clone().unwrap_or_else(|| format!("light {index}")),
            kind,
            color,
            intensity: l.intensity,
            range: l.range,
            position: position.map_or(Vec3::ZERO, |p| (p - origin).as_vec3()),
            direction,
        })
    }

    /// The light's unit direction: `direction`, towards `target`, or straight
    /// down for a point light given neither.
    fn light_direction(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        l: &LightToml,
        position: Option<DVec3>,
    ) -> Result<Vec3> {
        let direction = match (l.direction, l.target) {
            (Some(_), Some(_)) => {
                return self.err(span, key, "give `direction` or `target`, not both");
            }
            (Some(d), None) => Vec3::from(d).try_normalize(),
            (None, Some(t)) => (DVec3::from(t) - position.unwrap_or(DVec3::ZERO))
                .try_normalize()
                .map(|d| d.as_vec3()),
            (None, None) => {
                if matches!(l.kind, LightKindToml::Point) {
                    Some(Vec3::NEG_Y)
                } else {
                    None
                }
            }
        };
        let Some(direction) = direction else {
            return self.err(
                span,
                key,
                "spot and directional lights need a non-zero `direction` or a `target`",
            );
        };
        Ok(direction)
    }

    /// The light's kind, with a spot light's cone angles checked.
    fn light_kind(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        l: &LightToml,
    ) -> Result<LightKind> {
        Ok(match l.kind {
            LightKindToml::Point => LightKind::Point,
            LightKindToml::Directional => LightKind::Directional,
            LightKindToml::Spot => {
                let inner = l.inner_cone_deg.unwrap_or(0.0);
                let outer = l.outer_cone_deg.unwrap_or(45.0);
                if !(0.0 <= inner && inner < outer && outer <= 90.0) {
                    return self.err(
                        span,
                        key,
                        format!("cone angles must satisfy 0 ≤ inner_cone_deg < outer_cone_deg ≤ 90 (got {inner}, {outer})"),
                    );
                }
                LightKind::Spot {
                    inner_cone_angle: inner.to_radians(),
                    outer_cone_angle: outer.to_radians(),
                }
            }
        })
    }
}
