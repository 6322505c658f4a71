//! The `[bake]` table as a [`BakeConfig`], checked key by key, and the
//! environment map it names read relative to the scene file.

use glam::Vec3;
use toml::Spanned;

use crate::error::{Result, SceneError};
use crate::scene::BakeConfig;

use super::schema::{BakeToml, EnvironmentMapToml};
use super::{Ctx, line_col};

impl Ctx<'_> {
    /// The `[bake]` table, checked key by key (its environment map read).
    pub(super) fn bake(&self, b: BakeToml) -> Result<BakeConfig> {
        let path = self.path;
        let mut bake = BakeConfig {
            preset: b.preset.unwrap_or_default(),
            samples_per_vertex: b.samples_per_vertex,
            max_bounces: b.max_bounces,
            seed: b.seed,
            environment: b.environment.map(Vec3::from),
            target_error: b.target_error,
            target_allocation: b.target_allocation,
            environment_map: None,
            grid_filter: b.grid_filter,
            grid_extrapolation: b.grid_extrapolation,
            relocation: b.relocation,
            emissive_direct: b.emissive_direct,
        };
        if b.target_error
            .is_some_and(|e| !(e.is_finite() && e > 0.0 && e <= 1.0))
        {
            return Err(SceneError::parse(
                path,
                "key `bake.target_error`",
                "must be a relative error in (0, 1]",
            ));
        }
        if b.grid_extrapolation
            .is_some_and(|a| !(0.0..=1.0).contains(&a))
        {
            return Err(SceneError::parse(
                path,
                "key `bake.grid_extrapolation`",
                "must be in [0, 1] (0: none, 1: linear)",
            ));
        }
        if let Some(m) = &b.environment_map {
            bake.environment_map = Some(std::sync::Arc::new(self.environment_map(m)?));
        }
        if b.samples_per_vertex == Some(0) {
            return Err(SceneError::parse(
                path,
                "key `bake.samples_per_vertex`",
                "must be at least 1",
            ));
        }
        if bake
            .environment
            .is_some_and(|e| !e.is_finite() || e.min_element() < 0.0)
        {
            return Err(SceneError::parse(
                path,
                "key `bake.environment`",
                "must be finite and ≥ 0",
            ));
        }
        Ok(bake)
    }

    /// Reads the file `bake.environment_map` names, relative to the scene file.
    fn environment_map(&self, m: &Spanned<EnvironmentMapToml>) -> Result<crate::EnvironmentMap> {
        let (file, rotation, intensity) = match m.get_ref() {
            EnvironmentMapToml::File(f) => (f.clone(), 0.0, 1.0),
            EnvironmentMapToml::Table(t) => (
                t.file.clone(),
                t.rotation.unwrap_or(0.0),
                t.intensity.unwrap_or(1.0),
            ),
        };
        let file = self.dir.join(file);
        crate::EnvironmentMap::read(&file, rotation, intensity).map_err(|e| {
            SceneError::parse(
                self.path,
                format!(
                    "{}, key `bake.environment_map`",
                    line_col(self.text, m.span().start)
                ),
                e.to_string(),
            )
        })
    }
}
