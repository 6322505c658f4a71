//! What a bake did and cost: per-grid figures and the report printed after
//! every bake ([`BakeReport`]'s `Display`).

use glam::Vec3;
use ivg_scene::{Light, LightKind};

use crate::adaptive::report::AdaptiveReport;
use crate::effects::plan::{EffectPlan, Status};
use crate::effects::table::EffectTable;
use crate::surface::SurfaceReport;
use crate::vertex::gaps::GapReport;

/// Per-grid figures of a bake.
#[derive(Clone, Debug, PartialEq)]
pub struct GridReport {
    /// The object's name.
    pub object: String,
    /// Vertices.
    pub vertices: usize,
    /// Mean over valid vertices and directions of the standard error.
    pub mean_std_error: f64,
    /// Vertices tagged invalid (filled + unassigned).
    pub invalid: usize,
    /// Invalid vertices filled from neighbours.
    pub filled: usize,
    /// Invalid vertices no valid neighbour reaches.
    pub unassigned: usize,
    /// Vertices baked from a relocated position ([`crate::Relocation`]).
    pub relocated: usize,
    /// `Σ |I_v|²` over the valid vertices (`|I_v|` the magnitude of the six
    /// `I_δ·δ`, mean over colours).
    pub energy: f64,
    /// `Σ se_v²` over the valid vertices (`se_v²` summed over directions).
    pub variance: f64,
}

impl GridReport {
    /// The energy-weighted relative noise `sqrt(Σ se² / Σ |I|²)` of the grid.
    pub fn relative_noise(&self) -> f64 {
        relative_noise(self.variance, self.energy)
    }
}

/// `sqrt(variance / energy)`, 0 without energy.
fn relative_noise(variance: f64, energy: f64) -> f64 {
    if energy > 0.0 {
        (variance / energy).sqrt()
    } else {
        0.0
    }
}

/// What a bake did and cost.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeReport {
    /// Wall-clock seconds, BVH build included.
    pub seconds: f64,
    /// Seconds spent building the BVH and light tables.
    pub setup_seconds: f64,
    /// Paths traced (one per vertex sample).
    pub paths: u64,
    /// Rays traced (closest-hit + shadow).
    pub rays: u64,
    /// Rays per second of the tracing phase.
    pub rays_per_second: f64,
    /// Per grid.
    pub grids: Vec<GridReport>,
    /// Samples dropped because they were NaN or infinite.
    pub nan_samples: u64,
    /// Bytes of the BVH, light tables and baked grids.
    pub memory_bytes: usize,
    /// Which light transport was simulated, e.g.
    /// `"punctual NEE: 1 spot; emissive triangles: none; environment: off"`.
    pub effects: String,
    /// The grid lookup and relocation settings, e.g. `"geometry-aware
    /// (normal offset 0 cell, side tolerance 0.25 cell, extrapolation 0); relocation on
    /// (search radius 0.5 cell, clearance 0.1 cell)"` (also in each grid file).
    pub grid_lookup: String,
    /// Things worth telling the user (no light in the scene, ...).
    pub warnings: Vec<String>,
    /// What the scene calls for and what was simulated ([`crate::effects`]).
    pub plan: EffectPlan,
    /// Measured share of energy and time per effect (none when no vertex
    /// was traced here, e.g. a bake resumed in full).
    pub effect_table: Option<EffectTable>,
    /// Paths per vertex of an adaptive bake ([`crate::adaptive`]).
    pub adaptive: Option<AdaptiveReport>,
    /// Per 3D grid, the share of its surface that faces another surface
    /// across a gap narrower than a cell ([`GapReport`]).
    pub gaps: Vec<GapReport>,
    /// Per surface bake ([`crate::surface`]).
    pub surfaces: Vec<SurfaceReport>,
}

impl BakeReport {
    /// The energy-weighted relative noise of all grids together, the
    /// measure adaptive sampling targets ([`GridReport::relative_noise`]).
    pub fn relative_noise(&self) -> f64 {
        let grids = self.grids.iter().map(|g| (g.variance, g.energy));
        let surfaces = self.surfaces.iter().map(|s| (s.variance, s.energy));
        let (v, e) = grids
            .chain(surfaces)
            .fold((0.0, 0.0), |(v, e), (gv, ge)| (v + gv, e + ge));
        relative_noise(v, e)
    }
}

impl std::fmt::Display for BakeReport {
    /// A few lines for a terminal or a log.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "baked in {:.2} s (setup {:.3} s): {} paths, {} rays, {:.2} Mrays/s, {} NaN sample(s), {:.1} MiB",
            self.seconds,
            self.setup_seconds,
            self.paths,
            self.rays,
            self.rays_per_second / 1e6,
            self.nan_samples,
            self.memory_bytes as f64 / (1024.0 * 1024.0)
        )?;
        if !(self.grids.is_empty() && self.surfaces.is_empty()) {
            writeln!(
                f,
                "noise reached: {:.2}% energy-weighted relative standard error over all grids and surfaces",
                100.0 * self.relative_noise()
            )?;
        }
        writeln!(f, "effects: {}", self.effects)?;
        for e in &self.plan.entries {
            if e.status == Status::Negligible {
                writeln!(f, "left out: {} ({})", e.label, e.why)?;
            }
        }
        if let Some(t) = &self.effect_table {
            write!(f, "{t}")?;
        }
        if let Some(a) = &self.adaptive {
            write!(f, "{a}")?;
        }
        writeln!(f, "grid lookup: {}", self.grid_lookup)?;
        for g in &self.grids {
            writeln!(
                f,
                "grid `{}`: {} vertices, mean standard error {:.4}, relative noise {:.2}%, invalid {} (filled {}, unassigned {}), relocated {}",
                g.object,
                g.vertices,
                g.mean_std_error,
                100.0 * g.relative_noise(),
                g.invalid,
                g.filled,
                g.unassigned,
                g.relocated
            )?;
        }
        for s in &self.surfaces {
            writeln!(f, "{s}")?;
        }
        if !self.grids.is_empty() {
            write!(
                f,
                "{}",
                ivg_grid::basis::describe_bases(&ivg_grid::Basis::ALL)
            )?;
        }
        for g in &self.gaps {
            writeln!(f, "narrow gaps: {g}")?;
        }
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}

/// A short summary of the lights a scene's bake simulates, e.g.
/// `"punctual NEE: 1 spot; emissive triangles: none; environment: off"`.
pub(crate) fn effects_summary(
    lights: &[Light],
    emissive_triangles: usize,
    environment: Vec3,
) -> String {
    let (mut point, mut spot, mut dir) = (0, 0, 0);
    for l in lights {
        match l.kind {
            LightKind::Point => point += 1,
            LightKind::Spot { .. } => spot += 1,
            LightKind::Directional => dir += 1,
        }
    }
    let mut parts = Vec::new();
    for (n, what) in [(point, "point"), (spot, "spot"), (dir, "directional")] {
        if n > 0 {
            parts.push(format!("{n} {what}"));
        }
    }
    let punctual = if parts.is_empty() {
        "none".to_string()
    } else {
        parts.join(", ")
    };
    let emissive = if emissive_triangles == 0 {
        "none".to_string()
    } else {
        format!("{emissive_triangles} (power-sampled, MIS)")
    };
    let env = if environment.max_element() > 0.0 {
        format!(
            "uniform {:.4} {:.4} {:.4}",
            environment.x, environment.y, environment.z
        )
    } else {
        "off".to_string()
    };
    format!("punctual NEE: {punctual}; emissive triangles: {emissive}; environment: {env}")
}
