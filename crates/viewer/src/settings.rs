//! What the viewer remembers between runs: the camera of the last scene
//! viewed and the panels' choices, as a small TOML file in the user's config
//! folder (`$XDG_CONFIG_HOME/ivg/viewer.toml`, else
//! `~/.config/ivg/viewer.toml`).
//!
//! A file of our own rather than eframe's persistence: the viewer does not
//! use eframe (see Cargo.toml), and a readable TOML file can be edited or
//! deleted by hand. A missing, unreadable or corrupt file gives the
//! defaults (the reason is logged), never an error: remembering is a
//! convenience. The camera is restored only for the scene it was saved with
//! ([`Settings::camera_for`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::camera::OrbitCamera;

/// Which light the viewport draws (the renderer's [`ivg_render::LightMode`]
/// as a persistable value).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Light {
    /// Emission and punctual lights.
    Direct,
    /// The baked grids only.
    Indirect,
    /// Both.
    #[default]
    Both,
}

impl Light {
    /// All choices, in panel order.
    pub const ALL: [Light; 3] = [Light::Direct, Light::Indirect, Light::Both];

    /// The renderer's mode.
    pub fn mode(self) -> ivg_render::LightMode {
        match self {
            Light::Direct => ivg_render::LightMode::Direct,
            Light::Indirect => ivg_render::LightMode::Indirect,
            Light::Both => ivg_render::LightMode::Both,
        }
    }

    /// Label in the lighting panel.
    pub fn label(self) -> &'static str {
        match self {
            Light::Direct => "direct",
            Light::Indirect => "indirect",
            Light::Both => "both",
        }
    }
}

/// Which geometry and normals the viewport draws: the renderer's four modes.
pub use ivg_render::GeometryMode as Detail;

/// The detail modes in the panel's order (fast to slow).
pub const PANEL_ORDER: [Detail; 4] = [Detail::Simplified, Detail::Apo, Detail::Atlas, Detail::Full];

/// A [`Detail`] in the settings file as its name (`simplified`, `apo`,
/// `atlas`, `full`).
mod detail_by_name {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(d: &super::Detail, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(d.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<super::Detail, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

/// A camera and the scene it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedCamera {
    /// Hash of the scene's content ([`crate::cache::scene_key`]).
    pub scene: u64,
    /// The camera.
    pub camera: OrbitCamera,
}

/// Everything persisted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Light drawn.
    pub light: Light,
    /// Linear exposure multiplier (> 0); with `auto_exposure`, the last
    /// measured one (what an override starts from).
    pub exposure: f32,
    /// Measure the exposure from each frame ([`ivg_render::tonemap`]);
    /// moving the exposure slider turns it off.
    pub auto_exposure: bool,
    /// Geometry drawn.
    #[serde(with = "detail_by_name")]
    pub detail: Detail,
    /// Fly mode (WASD + mouse look) instead of orbiting.
    pub fly: bool,
    /// Fly speed in scene radii per second.
    pub fly_speed: f32,
    /// Redraw every frame (for measuring frame time) instead of on demand.
    pub continuous: bool,
    /// Side panel shown.
    pub show_panel: bool,
    /// Grid overlay layers.
    pub overlay: crate::overlay::OverlayOptions,
    /// The last scene's camera.
    pub camera: Option<SavedCamera>,
    /// Reconstruction basis of the indirect light by name
    /// ([`ivg_grid::basis::Basis`]); `None`: each grid's default.
    pub basis: Option<String>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            light: Light::Both,
            exposure: 1.0,
            auto_exposure: true,
            detail: Detail::Simplified,
            fly: false,
            fly_speed: 0.5,
            continuous: false,
            show_panel: true,
            overlay: Default::default(),
            camera: None,
            basis: None,
        }
    }
}

impl Settings {
    /// The chosen basis; `None` for the default or a name no basis has
    /// (a settings file from another version).
    pub fn grid_basis(&self) -> Option<ivg_grid::basis::Basis> {
        self.basis.as_deref().and_then(|b| b.parse().ok())
    }

    /// The default settings file: `$XDG_CONFIG_HOME/ivg/viewer.toml`, else
    /// `$HOME/.config/ivg/viewer.toml`; `None` when neither is set.
    pub fn default_path() -> Option<PathBuf> {
        let base = match std::env::var_os("XDG_CONFIG_HOME") {
            Some(dir) if !dir.is_empty() => PathBuf::from(dir),
            _ => PathBuf::from(std::env::var_os("HOME").filter(|h| !h.is_empty())?).join(".config"),
        };
        Some(base.join("ivg").join("viewer.toml"))
    }

    /// Reads `path`; the defaults when it is missing or unreadable.
    pub fn load(path: &Path) -> Settings {
        match std::fs::read_to_string(path) {
            Ok(text) => Self::from_toml(&text).unwrap_or_else(|e| {
                log::warn!("{}: {e}; using default viewer settings", path.display());
                Settings::default()
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Settings::default(),
            Err(e) => {
                log::warn!("{}: {e}; using default viewer settings", path.display());
                Settings::default()
            }
        }
    }

    /// Parses a settings file, repairing out-of-range values.
    pub fn from_toml(text: &str) -> Result<Settings, toml::de::Error> {
        let mut s: Settings = toml::from_str(text)?;
        let d = Settings::default();
        if !(s.exposure.is_finite() && s.exposure > 0.0) {
            s.exposure = d.exposure;
        }
        if !(s.fly_speed.is_finite() && s.fly_speed > 0.0) {
            s.fly_speed = d.fly_speed;
        }
        if s.camera.is_some_and(|c| !c.camera.is_valid()) {
            s.camera = None;
        }
        Ok(s)
    }

    /// Writes `path` (creating its folder) through a temporary file, so a
    /// crash mid-write leaves the old file.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let text = toml::to_string(self).map_err(std::io::Error::other)?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let tmp = path.with_extension(format!("toml.{}.tmp", std::process::id()));
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, path)
    }

    /// The saved camera if it was saved for the scene with key `scene`.
    pub fn camera_for(&self, scene: u64) -> Option<OrbitCamera> {
        self.camera.filter(|c| c.scene == scene).map(|c| c.camera)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn sample() -> Settings {
        Settings {
            light: Light::Indirect,
            exposure: 2.5,
            auto_exposure: false,
            detail: Detail::Apo,
            fly: true,
            fly_speed: 0.25,
            continuous: true,
            show_panel: false,
            overlay: crate::overlay::OverlayOptions {
                probes: true,
                invalid: false,
                wireframe: true,
            },
            camera: Some(SavedCamera {
                scene: 0xDEAD_BEEF_0123_4567,
                camera: OrbitCamera {
                    target: Vec3::new(0.5, -1.25, 3.0),
                    distance: 4.5,
                    yaw: -0.75,
                    pitch: 0.3,
                    yfov: 0.9,
                },
            }),
            basis: Some("sh-l2".into()),
        }
    }

    #[test]
    fn a_basis_name_parses_and_an_unknown_one_means_the_default() {
        let mut s = sample();
        assert_eq!(s.grid_basis(), Some(ivg_grid::basis::Basis::ShL2));
        s.basis = Some("sh-l9".into());
        assert_eq!(s.grid_basis(), None);
        s.basis = None;
        assert_eq!(s.grid_basis(), None);
    }

    #[test]
    fn round_trip_through_a_file() {
        let dir = std::env::temp_dir().join(format!("ivg-settings-{}", std::process::id()));
        let path = dir.join("nested").join("viewer.toml");
        let s = sample();
        s.save(&path).unwrap();
        assert_eq!(Settings::load(&path), s);
        // Saving again replaces the file and leaves no temporary behind.
        let mut t = s.clone();
        t.exposure = 0.5;
        t.save(&path).unwrap();
        assert_eq!(Settings::load(&path), t);
        let files: Vec<_> = std::fs::read_dir(path.parent().unwrap()).unwrap().collect();
        assert_eq!(files.len(), 1);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn every_detail_mode_round_trips_by_its_file_name() {
        for (d, name) in PANEL_ORDER
            .into_iter()
            .zip(["simplified", "apo", "atlas", "full"])
        {
            let s = Settings {
                detail: d,
                ..Settings::default()
            };
            let text = toml::to_string(&s).unwrap();
            assert!(text.contains(&format!("detail = \"{name}\"")), "{text}");
            assert_eq!(Settings::from_toml(&text).unwrap(), s);
        }
        assert!(Settings::from_toml("detail = \"octree\"").is_err());
    }

    #[test]
    fn camera_is_restored_only_for_its_scene() {
        let s = sample();
        assert!(s.camera_for(0xDEAD_BEEF_0123_4567).is_some());
        assert!(s.camera_for(1).is_none());
    }

    #[test]
    fn missing_partial_and_corrupt_files_give_defaults() {
        let missing = std::env::temp_dir().join("ivg-settings-does-not-exist/viewer.toml");
        assert_eq!(Settings::load(&missing), Settings::default());
        // Fields absent from an older file take their defaults.
        let partial = Settings::from_toml("exposure = 3.0\n").unwrap();
        assert_eq!(partial.exposure, 3.0);
        assert_eq!(partial.light, Light::Both);
        assert!(Settings::from_toml("light = \"sideways\"").is_err());
        // Out-of-range values are repaired, not kept.
        let repaired = Settings::from_toml(
            "exposure = -1.0\nfly_speed = 0.0\n[camera]\nscene = 1\n[camera.camera]\n\
             target = [0.0, 0.0, 0.0]\ndistance = 0.0\nyaw = 0.0\npitch = 0.0\nyfov = 1.0\n",
        )
        .unwrap();
        assert_eq!(repaired.exposure, 1.0);
        assert_eq!(repaired.fly_speed, 0.5);
        assert!(repaired.camera.is_none());
    }
}
