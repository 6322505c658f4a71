//! The `balanced` preset: the path count at which a bake's noise is at most
//! half its bias, chosen by a pilot bake.
//!
//! Why: the study's error floor is bias, not noise. In the Lucy room at
//! 16,384 paths the noise is 0.96% and the bias 3.58%, and 4,096 paths reach
//! 4.03% against 3.71% (`ivg study` of the Lucy room): past the point where
//! the noise is small against the bias, paths buy almost nothing. The
//! error adds as `e² = b² + σ²`, so at `σ ≤ b/2` it is within
//! `√(1 + 1/4) ≈ 1.12` of the bias alone, and halving the noise again would
//! cost four times the paths for another 8%.
//!
//! # The rule
//!
//! ```text
//! pilot    N₀ = 256 paths at the vertices sample_vertices(T, 1024) picks
//!          (evenly spread over all T grid vertices), the bake's settings
//!          otherwise: its energy-weighted relative noise σ₀, measured as
//!          every bake reports it (BakeReport::relative_noise)
//! model    σ(N) = σ₀ √(N₀ / N)
//! need     N* = N₀ (2 σ₀ / b)²          so that σ(N*) = b/2
//! choice   N  = clamp(next power of two ≥ N*, 256, 16384)
//! ```
//!
//! `b` is the bake's relative bias (energy-weighted, as the accuracy
//! instrument weighs it), a *given* figure: `ivg study` and `ivg accuracy`
//! measure it against a reference with the noise-free estimator of
//! docs/accuracy.md. A bake cannot measure its own bias: that needs the truth. The
//! narrow-gap share a bake reports (its `narrow gaps` lines) says where a
//! grid's resolution limits the light, but it is a share of surface, not an
//! error of irradiance, so it does not stand in for `b`.
//!
//! The model is the Monte Carlo rate. The stratified first directions of
//! a vertex's paths ([`crate::sampling::SphereSequence`]) make the noise
//! fall at least as fast, so the rule errs towards more paths (the Lucy
//! room: 1.66% reached where 1.76% was expected); so does measuring the noise per
//! vertex, where the study's is at surface probes that interpolate several
//! vertices. Powers of two because the sphere points of a vertex are
//! stratified best at powers of two. The pilot costs `1024 × 256` paths
//! (0.6 s in the Lucy room on 2 cores, against 102 s for the 8,192-path
//! bake it chose there from the study's 3.58%), and is bit-identical
//! wherever it runs, so the shards of one bake choose alike.

use ivg_scene::Scene;

use crate::bake::{bake_vertices, grid_layouts};
use crate::baker::Baker;
use crate::error::{BakeError, Result};
use crate::profile::sample_vertices;
use crate::settings::BakeSettings;
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::sample::relative_noise_of;

/// Paths per vertex of the pilot bake.
pub const PILOT_PATHS: u32 = 256;

/// Vertices of the pilot bake (all of them in a smaller scene).
pub const PILOT_VERTICES: usize = 1024;

/// The fewest paths the preset chooses.
pub const MIN_PATHS: u32 = 256;

/// The most paths the preset chooses.
pub const MAX_PATHS: u32 = 16_384;

/// What the rule ([module doc](self)) chose, and from what.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalancedChoice {
    /// The given relative bias `b`.
    pub bias: f64,
    /// Paths per vertex of the pilot.
    pub pilot_paths: u32,
    /// Vertices of the pilot.
    pub pilot_vertices: usize,
    /// The pilot's energy-weighted relative noise `σ₀`.
    pub pilot_noise: f64,
    /// `N*`: the paths at which the noise would be `b/2`.
    pub needed: f64,
    /// The paths chosen.
    pub paths: u32,
}

impl BalancedChoice {
    /// The rule from a pilot's noise `pilot_noise` at `pilot_paths` paths
    /// and the relative bias `bias`; refuses a bias that is not a positive
    /// number and a noise that is not a number ≥ 0.
    pub fn from_pilot(bias: f64, pilot_noise: f64, pilot_paths: u32) -> Result<BalancedChoice> {
        check_bias(bias)?;
        if !(pilot_noise.is_finite() && pilot_noise >= 0.0) || pilot_paths == 0 {
            return Err(BakeError::InvalidSetting {
                setting: "pilot",
                message: format!(
                    "noise {pilot_noise} at {pilot_paths} paths: need a noise ≥ 0 at ≥ 1 path"
                ),
            });
        }
        let needed = f64::from(pilot_paths) * (2.0 * pilot_noise / bias).powi(2);
        let paths = if needed >= f64::from(MAX_PATHS) {
            MAX_PATHS
        } else {
            (needed.ceil() as u32)
                .next_power_of_two()
                .clamp(MIN_PATHS, MAX_PATHS)
        };
        Ok(BalancedChoice {
            bias,
            pilot_paths,
            pilot_vertices: 0,
            pilot_noise,
            needed,
            paths,
        })
    }

    /// The noise the model expects at the chosen count, `σ₀ √(N₀/N)`.
    pub fn expected_noise(&self) -> f64 {
        self.pilot_noise * (f64::from(self.pilot_paths) / f64::from(self.paths)).sqrt()
    }
}

impl std::fmt::Display for BalancedChoice {
    /// What was chosen and why, in one line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let limit = if self.needed > f64::from(MAX_PATHS) {
            format!(", capped at {MAX_PATHS}")
        } else if self.needed < f64::from(MIN_PATHS) {
            format!(", at least {MIN_PATHS}")
        } else {
            String::new()
        };
        write!(
            f,
            "balanced preset: a pilot of {} vertices × {} paths reached {:.2}% noise; \
             noise ≤ bias/2 = {:.2}% needs {:.0} paths (noise ∝ 1/√N) → {} paths \
             (a power of two{limit}), noise expected {:.2}%",
            self.pilot_vertices,
            self.pilot_paths,
            100.0 * self.pilot_noise,
            50.0 * self.bias,
            self.needed,
            self.paths,
            100.0 * self.expected_noise()
        )
    }
}

fn check_bias(bias: f64) -> Result<()> {
    if bias.is_finite() && bias > 0.0 {
        Ok(())
    } else {
        Err(BakeError::InvalidSetting {
            setting: "bias",
            message: format!(
                "{bias} must be a relative bias > 0 (0.0358 for 3.58%), as `ivg study` measures it"
            ),
        })
    }
}

/// The rule ([module doc](self)) on `scene` under `settings` (their path
/// count is ignored): the pilot bake, then the count for the relative bias
/// `bias`.
pub fn choose_balanced(
    scene: &Scene,
    settings: &BakeSettings,
    bias: f64,
) -> Result<BalancedChoice> {
    check_bias(bias)?;
    let pilot = BakeSettings {
        samples_per_vertex: PILOT_PATHS,
        ..*settings
    };
    let layouts = grid_layouts(scene, &pilot)?;
    let baker = Baker::new(scene, pilot)?;
    let numbers = sample_vertices(VertexNumbering::new(&layouts).total(), PILOT_VERTICES);
    let samples = bake_vertices(&baker, &layouts, &numbers, &|_, _| {}, &|| false)?;
    let noise = relative_noise_of(&samples, settings.backface_threshold);
    Ok(BalancedChoice {
        pilot_vertices: numbers.len(),
        ..BalancedChoice::from_pilot(bias, noise, PILOT_PATHS)?
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_rule_scales_paths_by_the_square_of_noise_over_half_the_bias() {
        let at = |bias, noise| BalancedChoice::from_pilot(bias, noise, 256).unwrap();
        // σ₀ = b/2 already: N* = N₀.
        let c = at(0.04, 0.02);
        assert_eq!((c.needed, c.paths), (256.0, 256));
        // Half the bias: four times the paths.
        assert_eq!(at(0.02, 0.02).paths, 1024);
        // N* = 256 · (0.04/0.03)² = 455.1 → the next power of two.
        let c = at(0.03, 0.02);
        assert!((c.needed - 455.11).abs() < 0.01 && c.paths == 512, "{c:?}");
        assert!(c.expected_noise() <= c.bias / 2.0);
        // Clamped at both ends; no noise at all takes the fewest.
        assert_eq!(at(0.001, 0.02).paths, MAX_PATHS);
        assert_eq!(at(0.5, 0.01).paths, MIN_PATHS);
        assert_eq!(at(0.05, 0.0).paths, MIN_PATHS);
        for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(BalancedChoice::from_pilot(bad, 0.01, 256).is_err());
        }
        assert!(BalancedChoice::from_pilot(0.03, f64::NAN, 256).is_err());
        let text = at(0.0358, 0.05).to_string();
        assert!(
            text.contains("1.79%") && text.contains("2048 paths"),
            "{text}"
        );
    }
}
