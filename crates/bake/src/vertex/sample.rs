//! One grid vertex's baked sample, before invalid vertices are filled: what
//! a bake, a shard file and a checkpoint hold per vertex.

use glam::Vec3;
use ivg_grid::basis::SH_FLOATS;
use ivg_grid::grid::FLOATS_PER_VERTEX;

use crate::path::TraceStats;
use ivg_grid::grid::irradiance_index;

/// One vertex's estimate before invalid vertices are filled.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexSample {
    /// The 54 floats (see [`ivg_grid::grid`]).
    pub irradiance: [f32; FLOATS_PER_VERTEX],
    /// The SH L2 projection of the incident radiance, from the same samples
    /// (27 floats, see [`ivg_grid::basis`]).
    pub sh: [f32; SH_FLOATS],
    /// Standard error of `I_δ · δ` per direction, mean over RGB.
    pub std_error: [f32; 6],
    /// Fraction of rays whose first hit was a back face.
    pub backface_ratio: f32,
    /// Samples dropped because they were NaN or infinite.
    pub nan_samples: u64,
    /// Rays traced.
    pub stats: TraceStats,
    /// Where the vertex was baked minus its lattice position
    /// ([`Relocation`](crate::Relocation); zero for points baked where asked).
    pub offset: Vec3,
}

impl VertexSample {
    /// The sample of a vertex baked as invalid without tracing: an
    /// uncovered 2D vertex ([`super::footprint`]), all back faces, zero.
    pub(crate) fn uncovered() -> VertexSample {
        VertexSample {
            irradiance: [0.0; FLOATS_PER_VERTEX],
            sh: [0.0; SH_FLOATS],
            std_error: [0.0; 6],
            backface_ratio: 1.0,
            nan_samples: 0,
            stats: TraceStats::default(),
            offset: Vec3::ZERO,
        }
    }

    /// `Σ_δ se_δ²`: the variance of the vertex's estimate, as the bake
    /// report sums it ([`crate::GridReport::variance`]).
    pub fn variance(&self) -> f64 {
        self.std_error.iter().map(|&e| f64::from(e).powi(2)).sum()
    }

    /// `Σ_δ (I_δ·δ)²` (mean over colours): the vertex's energy, as the
    /// bake report sums it ([`crate::GridReport::energy`]).
    pub fn energy(&self) -> f64 {
        along_of(|i| f64::from(self.irradiance[i]))
            .iter()
            .map(|a| a * a)
            .sum()
    }
}

/// The energy-weighted relative noise `sqrt(Σ se² / Σ |I|²)` of `samples`,
/// over those whose back-face ratio is at most `backface_threshold` (the
/// valid ones), as every bake reports it; 0 without energy.
pub(crate) fn relative_noise_of(samples: &[VertexSample], backface_threshold: f32) -> f64 {
    let (v, e) = samples
        .iter()
        .filter(|s| s.backface_ratio <= backface_threshold)
        .fold((0.0, 0.0), |(v, e), s| (v + s.variance(), e + s.energy()));
    if e > 0.0 { (v / e).sqrt() } else { 0.0 }
}

/// `I_δ · δ` per direction `δ` (±x, ±y, ±z), mean over colours, of the
/// 54 grid values `value(i)` ([`irradiance_index`]'s layout).
pub(crate) fn along_of(value: impl Fn(usize) -> f64) -> [f64; 6] {
    std::array::from_fn(|d| {
        let sign = if d % 2 == 0 { 1.0 } else { -1.0 };
        (0..3)
            .map(|c| sign * value(irradiance_index(d, c, d / 2)))
            .sum::<f64>()
            / 3.0
    })
}
