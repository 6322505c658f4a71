//! Bake settings: plain parameters with documented units and two presets,
//! [`BakeSettings::preview`] and [`BakeSettings::production`], and the
//! settings a scene file's `[bake]` section asks for.

use glam::Vec3;
use ivg_scene::{BakeConfig, BakePreset, EmissiveDirect, EmitterPlan, Scene};

use crate::error::{BakeError, Result};
use crate::path::PathParams;
use crate::vertex::relocation::Relocation;
use ivg_grid::interpolation::Interpolation;

/// Bake parameters. Units: scene units (metres) and the scene's radiance units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeSettings {
    /// Sphere sample paths per grid vertex (≥ 2; powers of two stratify best).
    pub samples_per_vertex: u32,
    /// Maximum scattering events per path.
    pub max_bounces: u32,
    /// First bounce at which Russian roulette may end a path.
    pub rr_start_bounce: u32,
    /// Random seed.
    pub seed: u64,
    /// Uniform environment radiance (linear RGB).
    pub environment: Vec3,
    /// A vertex is invalid when more than this fraction of its rays first
    /// hit a back face (of a single-sided material). In [0, 1].
    pub backface_threshold: f32,
    /// Default 2D grid offset as a fraction of the smaller cell edge.
    pub planar_offset_fraction: f32,
    /// Largest grid (in vertices) accepted.
    pub max_grid_vertices: u64,
    /// How the renderer interpolates the grids (written in each grid file).
    pub interpolation: Interpolation,
    /// Where vertices inside or too close to geometry are baked from.
    pub relocation: Relocation,
    /// Whether emitters' direct light is left to the renderer (per frame,
    /// where the scene's emitters qualify: [`ivg_scene::area_light`]) or
    /// baked in full. Written in each grid file.
    pub emissive_direct: EmissiveDirect,
}

impl BakeSettings {
    /// Fast and noisy: 256 samples, 4 bounces.
    pub const fn preview() -> BakeSettings {
        BakeSettings {
            samples_per_vertex: 256,
            max_bounces: 4,
            rr_start_bounce: 2,
            seed: 0,
            environment: Vec3::ZERO,
            backface_threshold: 0.25,
            planar_offset_fraction: 0.25,
            max_grid_vertices: 1 << 22,
            interpolation: Interpolation::DEFAULT,
            relocation: Relocation::DEFAULT,
            emissive_direct: EmissiveDirect::PerFrame,
        }
    }

    /// Converged: 4096 samples, 16 bounces (Russian roulette ends most paths
    /// sooner); the rest as [`BakeSettings::preview`].
    pub const fn production() -> BakeSettings {
        BakeSettings {
            samples_per_vertex: 4096,
            max_bounces: 16,
            rr_start_bounce: 3,
            ..BakeSettings::preview()
        }
    }

    /// The settings a scene's bake section asks for: its preset with the
    /// fields it sets overridden.
    pub fn from_config(config: &BakeConfig) -> BakeSettings {
        let mut s = match config.preset {
            BakePreset::Preview => BakeSettings::preview(),
            BakePreset::Production => BakeSettings::production(),
        };
        if let Some(n) = config.samples_per_vertex {
            s.samples_per_vertex = n;
        }
        if let Some(b) = config.max_bounces {
            s.max_bounces = b;
        }
        if let Some(seed) = config.seed {
            s.seed = seed;
        }
        if let Some(e) = config.environment {
            s.environment = e;
        }
        if let Some(filter) = config.grid_filter {
            s.interpolation = Interpolation::of(filter);
        }
        if let Some(alpha) = config.grid_extrapolation {
            s.interpolation.extrapolation = alpha;
        }
        if let Some(on) = config.relocation {
            s.relocation.enabled = on;
        }
        if let Some(e) = config.emissive_direct {
            s.emissive_direct = e;
        }
        s
    }

    /// Checks ranges, naming the setting.
    pub fn validate(&self) -> Result<()> {
        let bad = |setting, message: String| Err(BakeError::InvalidSetting { setting, message });
        if !(2..=1 << 24).contains(&self.samples_per_vertex) {
            return bad(
                "samples_per_vertex",
                format!("{} must be in 2..=16777216", self.samples_per_vertex),
            );
        }
        if !(self.environment.is_finite() && self.environment.min_element() >= 0.0) {
            return bad(
                "environment",
                format!("{} must be finite and ≥ 0", self.environment),
            );
        }
        if !(0.0..=1.0).contains(&self.backface_threshold) {
            return bad(
                "backface_threshold",
                format!("{} must be in [0, 1]", self.backface_threshold),
            );
        }
        if !(self.planar_offset_fraction.is_finite() && self.planar_offset_fraction >= 0.0) {
            return bad(
                "planar_offset_fraction",
                format!("{} must be finite and ≥ 0", self.planar_offset_fraction),
            );
        }
        if let Err(m) = self.interpolation.validate() {
            return bad("interpolation", m);
        }
        if let Err(m) = self.relocation.validate() {
            return bad("relocation", m);
        }
        Ok(())
    }

    /// What happens to `scene`'s emitters under these settings.
    pub fn emitter_plan(&self, scene: &Scene) -> EmitterPlan {
        EmitterPlan::new(scene, self.emissive_direct)
    }

    pub(crate) fn path_params(&self) -> PathParams {
        PathParams {
            max_bounces: self.max_bounces,
            rr_start_bounce: self.rr_start_bounce,
            environment: self.environment,
        }
    }
}
