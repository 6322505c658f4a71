//! The report's noise-free error figures ([`ivg_bake::accuracy`]).
//!
//! - Grid accuracy: probes on the full geometry with a two-half reference;
//!   the scene's grids are baked twice on the simplified geometry (seeds `s`
//!   and `s + 1`), so each basis's error splits into noise and bias.
//! - Figure 4: the grids are also baked twice on the full geometry (seeds
//!   `s + 2`, `s + 3`). Treating those two as the "halves" of what a
//!   full-geometry bake converges to, the bias part of the simplified pair
//!   against them, `Σ ½[(a−f1)(b−f2) + (a−f2)(b−f1)] / Σ f1·f2`, is the
//!   relative squared difference that simplification makes, with the Monte
//!   Carlo noise of all four bakes removed; the same at every pixel of the
//!   indirect-light renders.
//! - Interpolation: the same bakes read with the paper's plain trilinear
//!   lookup and with the default geometry-aware one, at the probes.
//! - Renders: each mode's linear image against the reference's two halves,
//!   per pixel.

use anyhow::Result;
use glam::Vec3;
use ivg_bake::accuracy::{
    ErrorDifference, ErrorSplit, ErrorsByObject, NormalClass, ProbeSet, ReferenceHalves,
    RelativeError, errors_by_object, grid_estimates,
};
use ivg_bake::surface::lookup::surface_estimates;
use ivg_bake::{Bake, BakeSettings};
use ivg_grid::basis::Basis;
use ivg_grid::grid::with_interpolation;
use ivg_grid::{Interpolation, Precision};
use ivg_measure::error_by_class;
use ivg_scene::Scene;

/// The four bakes of a report scene.
pub struct Bakes {
    /// On the simplified geometry, seeds `s` and `s + 1` (the first is the
    /// one the renders use).
    pub simplified: [Bake; 2],
    /// On the full geometry, seeds `s + 2` and `s + 3`.
    pub full: [Bake; 2],
}

impl Bakes {
    /// Bakes both geometries twice with a progress bar each.
    pub fn run(simplified: &Scene, full: &Scene, settings: &BakeSettings) -> Result<Bakes> {
        let seeded = |k: u64| BakeSettings {
            seed: settings.seed.wrapping_add(k),
            ..*settings
        };
        let bake = |scene: &Scene, what: &str, k: u64| {
            println!(
                "baking on the {what} geometry, seed {} ({} paths per vertex)",
                seeded(k).seed,
                settings.samples_per_vertex
            );
            crate::bake::bake_with_progress_bar(scene, &seeded(k))
        };
        Ok(Bakes {
            simplified: [
                bake(simplified, "simplified", 0)?,
                bake(simplified, "simplified", 1)?,
            ],
            full: [bake(full, "full", 2)?, bake(full, "full", 3)?],
        })
    }
}

/// One basis's error at the probes.
pub struct BasisRow {
    /// The basis.
    pub basis: Basis,
    /// Total, noise and bias of the simplified bake.
    pub split: ErrorSplit,
    /// Error of the first bake per object, for the scans and the room.
    pub by_object: ErrorsByObject,
    /// Error of the first bake per normal class (None: no probe there).
    pub by_class: Vec<(NormalClass, Option<RelativeError>)>,
}

/// Each basis the bakes hold, measured at the probes (f16 storage, as the
/// renderer uploads it), read with the bakes' own interpolation.
pub fn basis_rows(simplified: &Scene, bakes: &Bakes, probes: &ProbeSet) -> Result<Vec<BasisRow>> {
    let a = &bakes.simplified[0];
    let bases = a.grids.first().map_or(vec![Basis::Paper], |g| g.bases());
    bases
        .into_iter()
        .map(|basis| Ok(measure_lookup(simplified, bakes, probes, basis, None)?.0))
        .collect()
}

/// One grid lookup's error at the probes, in the default basis.
pub struct InterpolationRow {
    /// The lookup.
    pub interpolation: Interpolation,
    /// Its error, split and per normal class.
    pub measured: BasisRow,
    /// Its paired difference from the default lookup on the same probes
    /// (first bake; None for the default itself).
    pub against_default: Option<ErrorDifference>,
}

/// The paper's plain trilinear lookup and ivg's default geometry-aware one,
/// both on the same (default: relocated) bakes in the default basis: what
/// the lookup alone changes.
pub fn interpolation_rows(
    simplified: &Scene,
    bakes: &Bakes,
    probes: &ProbeSet,
) -> Result<Vec<InterpolationRow>> {
    let basis = bakes.simplified[0]
        .grids
        .first()
        .map_or(Basis::Paper, Basis::default_for);
    let (default, default_estimates) = measure_lookup(
        simplified,
        bakes,
        probes,
        basis,
        Some(Interpolation::DEFAULT),
    )?;
    let (plain, plain_estimates) = measure_lookup(
        simplified,
        bakes,
        probes,
        basis,
        Some(Interpolation::TRILINEAR),
    )?;
    let against_default = probes
        .reference
        .difference(&plain_estimates, &default_estimates)?;
    Ok(vec![
        InterpolationRow {
            interpolation: Interpolation::TRILINEAR,
            measured: plain,
            against_default: Some(against_default),
        },
        InterpolationRow {
            interpolation: Interpolation::DEFAULT,
            measured: default,
            against_default: None,
        },
    ])
}

/// The simplified bakes' error at the probes in `basis`, read with
/// `interpolation` (None: each grid's own), and the first bake's estimates.
fn measure_lookup(
    simplified: &Scene,
    bakes: &Bakes,
    probes: &ProbeSet,
    basis: Basis,
    interpolation: Option<Interpolation>,
) -> Result<(BasisRow, Vec<Vec3>)> {
    let est = |bake: &Bake| {
        let grids = match interpolation {
            Some(i) => with_interpolation(&bake.grids, i),
            None => bake.grids.clone(),
        };
        grid_estimates(simplified, &grids, &probes.probes, basis, Precision::F16)
    };
    let [a, b] = &bakes.simplified;
    let (ea, eb) = (est(a)?, est(b)?);
    let r = &probes.reference;
    let row = BasisRow {
        basis,
        split: r.split(&ea, &eb)?,
        by_object: errors_by_object(simplified, probes, &ea)?,
        by_class: error_by_class(r, &ea, |i| probes.probes[i].normal),
    };
    Ok((row, ea))
}

/// Figure 4 at the probes: the noise-free relative difference between the
/// simplified and the full-geometry bakes, in the paper's basis (as the
/// figure's renders).
pub fn figure4_at_probes(
    simplified: &Scene,
    full: &Scene,
    bakes: &Bakes,
    probes: &ProbeSet,
) -> Result<RelativeError> {
    let est = |scene: &Scene, bake: &Bake| -> Result<Vec<Vec3>> {
        let basis = Basis::Paper;
        Ok(grid_estimates(
            scene,
            &bake.grids,
            &probes.probes,
            basis,
            Precision::F16,
        )?)
    };
    let halves = ReferenceHalves::new(est(full, &bakes.full[0])?, est(full, &bakes.full[1])?);
    let (a, b) = (
        est(simplified, &bakes.simplified[0])?,
        est(simplified, &bakes.simplified[1])?,
    );
    Ok(halves.split(&a, &b)?.bias)
}

/// The scans' surface bakes (the report's surface row): two seeds on the
/// simplified geometry with every 3D-grid object given a surface bake
/// instead ([`ivg_scene::Scene::scans_as_surfaces`]), measured at the same
/// probes at f16, every other object read from the grid bakes as before.
pub struct SurfaceRow {
    /// The basis the surface bakes store.
    pub basis: Basis,
    /// Paths per vertex of its bakes.
    pub samples_per_vertex: u32,
    /// Total, noise and bias.
    pub split: ErrorSplit,
    /// Error of the first bake per object.
    pub by_object: ErrorsByObject,
    /// Error of the first bake per normal class.
    pub by_class: Vec<(NormalClass, Option<RelativeError>)>,
    /// Vertices and GPU bytes (f16) of the surface bakes.
    pub vertices: usize,
    /// See [`SurfaceRow::vertices`].
    pub bytes: u64,
    /// Seconds of the first bake's surfaces.
    pub seconds: f64,
}

/// Bakes and measures the surface row; `None` when the scene has no 3D grid.
pub fn surface_row(
    simplified: &Scene,
    bakes: &Bakes,
    probes: &ProbeSet,
    settings: &BakeSettings,
) -> Result<Option<SurfaceRow>> {
    let mut scene = simplified.clone();
    if scene.scans_as_surfaces(ivg_scene::SurfaceSpec::DEFAULT) == 0 {
        return Ok(None);
    }
    let seeded = |k: u64| BakeSettings {
        seed: settings.seed.wrapping_add(k),
        ..*settings
    };
    let mut surfaces = Vec::new();
    for k in 0..2 {
        println!(
            "baking the scans' surface bakes, seed {} ({} paths per vertex)",
            seeded(k).seed,
            settings.samples_per_vertex
        );
        let baker = ivg_bake::Baker::new(&scene, seeded(k))?;
        let start = std::time::Instant::now();
        let baked = crate::bake::with_progress_bar("surface points", |progress| {
            ivg_bake::surface::bake_surfaces(&baker, &scene, progress, &|| false)
        })?;
        surfaces.push((baked, start.elapsed().as_secs_f64()));
    }
    let est = |grid_bake: &Bake, baked: &[(ivg_grid::SurfaceBake, _)]| -> Result<Vec<Vec3>> {
        let basis = grid_bake
            .grids
            .first()
            .map_or(Basis::DEFAULT, Basis::default_for);
        let mut e = grid_estimates(
            simplified,
            &grid_bake.grids,
            &probes.probes,
            basis,
            Precision::F16,
        )?;
        let s: Vec<ivg_grid::SurfaceBake> = baked.iter().map(|(s, _)| s.clone()).collect();
        surface_estimates(&scene, &s, &probes.probes, Precision::F16, &mut e)?;
        Ok(e)
    };
    let ea = est(&bakes.simplified[0], &surfaces[0].0)?;
    let eb = est(&bakes.simplified[1], &surfaces[1].0)?;
    let r = &probes.reference;
    let first = &surfaces[0].0;
    Ok(Some(SurfaceRow {
        basis: first
            .first()
            .map_or(Basis::HemisphereVector, |(s, _)| s.basis),
        samples_per_vertex: settings.samples_per_vertex,
        split: r.split(&ea, &eb)?,
        by_object: errors_by_object(&scene, probes, &ea)?,
        by_class: error_by_class(r, &ea, |i| probes.probes[i].normal),
        vertices: first.iter().map(|(s, _)| s.vertex_count()).sum(),
        bytes: first.iter().map(|(s, _)| s.gpu_bytes()).sum(),
        seconds: surfaces[0].1,
    }))
}
