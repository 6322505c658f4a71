//! What a published tour of a scene shows (`ivg publish`): steps through
//! the scene's cameras with a light mode and annotations each, the
//! annotations themselves (an anchor point on a surface, its normal and a
//! text), the exposure, and each object's credit and terms, which say
//! whether its file may be copied into a site.
//!
//! Scene files set these with `[tour]`, `[[tour.step]]`, `[[annotation]]`,
//! `[[view]]` (cameras beyond the default one) and an object's `source`,
//! `terms` and `redistribution` keys (`assets/scenes/example.toml`).
//! Anchors are relative to the scene origin, like every other position of
//! a [`crate::Scene`].

use glam::Vec3;
use serde::Deserialize;

/// A scene's tour: empty (no steps, no annotations, automatic exposure)
/// unless its file has one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tour {
    /// How the viewer exposes frames.
    pub exposure: TourExposure,
    /// The steps, in order.
    pub steps: Vec<TourStep>,
    /// Every annotation; steps name those they show.
    pub annotations: Vec<Annotation>,
}

/// A tour's exposure.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum TourExposure {
    /// Measured from each frame (log-average luminance to middle grey,
    /// highlights rolled off), as the desktop viewer does.
    #[default]
    Auto,
    /// A fixed linear multiplier, as `ivg render --exposure`.
    Manual(f32),
}

/// Which light a step draws (the renderer's light modes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TourLight {
    /// Direct and indirect light.
    #[default]
    Both,
    /// Emission, punctual and area lights only.
    Direct,
    /// The baked grids only.
    Indirect,
}

impl TourLight {
    /// `both`, `direct` or `indirect`.
    pub fn name(self) -> &'static str {
        match self {
            TourLight::Both => "both",
            TourLight::Direct => "direct",
            TourLight::Indirect => "indirect",
        }
    }
}

/// One step of a tour.
#[derive(Clone, Debug, PartialEq)]
pub struct TourStep {
    /// Its title.
    pub title: String,
    /// What it says.
    pub text: String,
    /// Index into [`crate::Scene::cameras`].
    pub camera: usize,
    /// The light it draws.
    pub light: TourLight,
    /// Ids of the annotations it shows.
    pub annotations: Vec<String>,
}

/// A label on the scene: a point on a surface, its normal and a text.
#[derive(Clone, Debug, PartialEq)]
pub struct Annotation {
    /// Unique id, what steps name it by.
    pub id: String,
    /// Its text.
    pub text: String,
    /// The point it labels, relative to the scene origin.
    pub anchor: Vec3,
    /// The surface normal there (unit): a label faces away from the surface.
    pub normal: Vec3,
}

/// Whether an object's file may be copied into a published site.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Redistribution {
    /// Its terms allow copies (with its credit).
    Allowed,
    /// Its terms forbid copies: `ivg publish` refuses it unless told otherwise.
    Forbidden,
    /// Its terms do not say (the default): published with a warning.
    #[default]
    Unstated,
}

/// An object's credit line and terms, from its scene-file entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Credit {
    /// The object.
    pub object: String,
    /// Where it comes from and whom to credit (the entry's `source`).
    pub source: Option<String>,
    /// The terms it is published under (`terms`).
    pub terms: Option<String>,
    /// What the terms say about copies (`redistribution`).
    pub redistribution: Redistribution,
}
