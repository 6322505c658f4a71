//! `[tour]`, `[[tour.step]]` and `[[annotation]]`, checked key by key
//! against the scene's cameras ([`crate::tour`]).

use glam::{DVec3, Vec3};
use toml::Spanned;

use crate::camera::Camera;
use crate::error::Result;
use crate::tour::{Annotation, Tour, TourExposure, TourStep};

use super::Ctx;
use super::schema::{AnnotationToml, ExposureToml, TourToml};

impl Ctx<'_> {
    /// The tour: its steps' views resolved to camera indices (`[[view]]`s
    /// start at `first_view`), annotation anchors made relative to `origin`.
    pub(super) fn tour(
        &self,
        tour: Option<&Spanned<TourToml>>,
        annotations: &[Spanned<AnnotationToml>],
        cameras: &[Camera],
        first_view: usize,
        origin: DVec3,
    ) -> Result<Tour> {
        let mut out = Tour::default();
        for (i, a) in annotations.iter().enumerate() {
            let span = a.span();
            let a = a.get_ref();
            let key = format!("annotation[{i}]");
            if out.annotations.iter().any(|b| b.id == a.id) {
                return self.err(
                    &span,
                    &format!("{key}.id"),
                    format!("another annotation is already `{}`", a.id),
                );
            }
            let anchor = DVec3::from(a.anchor);
            if !anchor.is_finite() {
                return self.err(&span, &format!("{key}.anchor"), "must be finite");
            }
            let normal = match a.normal {
                Some(n) => match Vec3::from(n).try_normalize() {
                    Some(n) => n,
                    None => {
                        return self.err(&span, &format!("{key}.normal"), "must be non-zero");
                    }
                },
                None => Vec3::Y,
            };
            out.annotations.push(Annotation {
                id: a.id.clone(),
                text: a.text.clone(),
                anchor: (anchor - origin).as_vec3(),
                normal,
            });
        }
        let Some(tour) = tour else {
            return Ok(out);
        };
        let span = tour.span();
        let tour = tour.get_ref();
        out.exposure = match &tour.exposure {
            None => TourExposure::Auto,
            Some(ExposureToml::Named(s)) if s == "auto" => TourExposure::Auto,
            Some(ExposureToml::Manual(e)) if e.is_finite() && *e > 0.0 => TourExposure::Manual(*e),
            Some(ExposureToml::Named(s)) => {
                return self.err(
                    &span,
                    "tour.exposure",
                    format!("`{s}`: expected \"auto\" or a number > 0"),
                );
            }
            Some(ExposureToml::Manual(e)) => {
                return self.err(&span, "tour.exposure", format!("{e}: expected > 0"));
            }
        };
        for (i, s) in tour.step.iter().enumerate() {
            let key = format!("tour.step[{i}]");
            let camera = match s.view.as_deref() {
                None | Some("camera") => 0,
                Some(name) => match cameras[first_view.min(cameras.len())..]
                    .iter()
                    .position(|c| c.name == name)
                {
                    Some(v) => first_view + v,
                    None => {
                        let views: Vec<&str> = cameras[first_view.min(cameras.len())..]
                            .iter()
                            .map(|c| c.name.as_str())
                            .collect();
                        return self.err(
                            &span,
                            &format!("{key}.view"),
                            format!(
                                "no [[view]] is named `{name}` (views: {}; \"camera\" is [camera])",
                                if views.is_empty() {
                                    "none".to_string()
                                } else {
                                    views.join(", ")
                                }
                            ),
                        );
                    }
                },
            };
            if let Some(missing) = s
                .annotations
                .iter()
                .find(|id| !out.annotations.iter().any(|a| &a.id == *id))
            {
                return self.err(
                    &span,
                    &format!("{key}.annotations"),
                    format!("no [[annotation]] has id `{missing}`"),
                );
            }
            out.steps.push(TourStep {
                title: s.title.clone(),
                text: s.text.clone().unwrap_or_default(),
                camera,
                light: s.light.unwrap_or_default(),
                annotations: s.annotations.clone(),
            });
        }
        Ok(out)
    }
}
