//! An object's placement `M = T · F · R · S` (module doc of
//! [`scene_file`](super)), composed and applied in f64 in the file's own
//! frame, so that survey coordinates keep their precision until the scene's
//! origin is chosen.

use glam::{DMat4, DVec3, EulerRot, Quat, Vec3};

use crate::error::Result;
use crate::scene::Asset;

use super::Ctx;
use super::schema::{ObjectToml, ScaleToml};

impl Ctx<'_> {
    /// Applies the placement transform (in f64, to the file's own frame) to
    /// the asset's meshes and to its lights' and cameras' orientations;
    /// returns the lights' and cameras' world positions (f64), which are made
    /// relative once the scene's origin is chosen.
    pub(super) fn place(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        o: &ObjectToml,
        asset: &mut Asset,
    ) -> Result<(Vec<DVec3>, Vec<DVec3>)> {
        let (m, rotation) = self.placement(span, key, o, asset)?;
        for mesh in &mut asset.meshes {
            mesh.transform_f64(m);
            mesh.check_coordinates(self.path, &format!("after placement by `{key}`"))
                .map_err(|e| self.overflow(span, key, e))?;
        }
        let in_range = |v: DVec3| v.to_array().into_iter().all(crate::mesh::in_range);
        let linear = glam::DMat3::from_mat4(m);
        let mut lights = Vec::new();
        for l in &mut asset.lights {
            let p = m.transform_point3(l.position.as_dvec3());
            if !in_range(p) {
                return self.err(span, key, "a light's position overflows after placement");
            }
            lights.push(p);
            l.direction = (linear * l.direction.as_dvec3())
                .as_vec3()
                .try_normalize()
                .unwrap_or(l.direction);
        }
        let mut cameras = Vec::new();
        for c in &mut asset.cameras {
            let p = m.transform_point3(c.position.as_dvec3());
            if !in_range(p) {
                return self.err(span, key, "a camera's position overflows after placement");
            }
            cameras.push(p);
            c.rotation = (rotation * c.rotation).normalize();
        }
        Ok((lights, cameras))
    }

    /// The placement transform `T · F · R · S` in f64 (identity when the
    /// object has no placement keys) and its rotation `R`.
    fn placement(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        o: &ObjectToml,
        asset: &Asset,
    ) -> Result<(DMat4, Quat)> {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        let scale = match o.scale {
            None => Vec3::ONE,
            Some(ScaleToml::Uniform(s)) => Vec3::splat(s),
            Some(ScaleToml::PerAxis(s)) => Vec3::from(s),
        };
        if !finite(&scale.to_array()) || scale.cmpeq(Vec3::ZERO).any() {
            return self.err(span, &format!("{key}.scale"), "must be finite and non-zero");
        }
        let r = o.rotate_deg.unwrap_or([0.0; 3]);
        let t = DVec3::from(o.translate.unwrap_or([0.0; 3]));
        if !finite(&r) || !t.is_finite() {
            return self.err(span, key, "`translate` and `rotate_deg` must be finite");
        }
        let rotation = Quat::from_euler(
            EulerRot::ZYX,
            r[2].to_radians(),
            r[1].to_radians(),
            r[0].to_radians(),
        );
        let mut m = DMat4::from_quat(rotation.as_dquat()) * DMat4::from_scale(scale.as_dvec3());
        if let Some(h) = o.fit_height {
            if !(h > 0.0 && h.is_finite()) {
                return self.err(span, &format!("{key}.fit_height"), "must be positive");
            }
            let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            for mesh in &asset.meshes {
                for p in &mesh.positions {
                    let q = m.transform_point3(mesh.origin + p.as_dvec3());
                    lo = lo.min(q);
                    hi = hi.max(q);
                }
            }
            let height = hi.y - lo.y;
            let s = f64::from(h) / height;
            if !(height > 0.0 && height.is_finite() && s.is_finite() && s < f64::from(f32::MAX)) {
                return self.err(
                    span,
                    &format!("{key}.fit_height"),
                    "the object is flat in Y (or its height overflows); it has no height to fit",
                );
            }
            let centre = (lo + hi) * 0.5;
            let base = DVec3::new(centre.x, lo.y, centre.z);
            m = DMat4::from_scale(DVec3::splat(s)) * DMat4::from_translation(-base) * m;
        }
        m = DMat4::from_translation(t) * m;
        if !m.is_finite() {
            return self.err(
                span,
                key,
                "the placement transform is not finite (scale or fit_height overflows)",
            );
        }
        Ok((m, rotation))
    }
}
