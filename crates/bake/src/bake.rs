//! Baking: every grid vertex's six hemisphere irradiance vectors, estimated
//! from one set of sphere samples, in parallel and deterministically.
//!
//! Estimator: vertex `p` draws `N` directions `ω_i` uniform on the sphere
//! (pdf `1/4π`, a digitally shifted Sobol set, [`crate::sampling`]) and traces
//! one path each ([`crate::path`]), giving `L_i`. Each sample feeds the three
//! hemispheres it lies in (`δ = sign(ω_x)x, sign(ω_y)y, sign(ω_z)z`):
//!
//! ```text
//! I_δ,c ≈ (4π / N) Σ_i L_c,i ω_i [ω_i · δ > 0]
//! ```
//!
//! The same samples also give the SH L2 projection of the radiance,
//! `c_k,c ≈ (4π / N) Σ_i L_c,i Y_k(ω_i)`, for the other reconstruction
//! bases ([`ivg_grid::basis`]).
//!
//! The standard error stored for `δ` is that of `I_δ · δ`, i.e. of the mean
//! of `X_i = 4π L_c,i (ω_i · δ)⁺`, averaged over the colours. The `N` paths
//! are [`crate::vertex::replica::FIXED_REPLICAS`] independent randomised replicas,
//! each its own shifted Sobol set, and the error comes from the spread of
//! the replica means ([`crate::vertex::replica`]): valid under stratification, where
//! the i.i.d. formula overstated it several times.
//!
//! Punctual lights' direct light at the vertex is not baked (the renderer
//! draws it with shadow maps); emission and environment seen by the vertex
//! are. A sample whose estimate is NaN or infinite is dropped (it counts as
//! zero) and counted in the report.
//!
//! Determinism: vertex `v` of grid `g` uses `Rng::for_item(seed, g, v)` and is
//! computed by one thread start to finish; results are collected and reduced
//! in index order, so the grids are bit-identical for any thread count.
//! Parallelism comes from the caller's rayon pool (the global one by default;
//! use `ThreadPool::install` to choose).
//!
//! Since no vertex depends on another until the fill, [`bake`] is three
//! public steps — [`grid_layouts`], [`bake_vertices`] on any subset of the
//! vertices, [`assemble_grids`] on all of them — so that a bake can be split
//! over machines and resumed ([`crate::distributed`]) with
//! bit-identical grids.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use glam::Vec3;
use ivg_scene::Scene;
use rayon::prelude::*;

use crate::baker::Baker;
use crate::effects::account::EffectAccount;
use crate::effects::plan::EffectPlan;
use crate::effects::table::EffectTable;
use crate::error::{BakeError, Result};
use crate::path::TraceStats;
use crate::report::{BakeReport, GridReport, effects_summary};
use crate::settings::BakeSettings;
use crate::surface::{SurfaceReport, bake_surfaces};
use crate::vertex::fill::fill_invalid;
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::relocation::relocate;
use crate::vertex::sample::VertexSample;
use ivg_grid::SurfaceBake;
use ivg_grid::basis::SH_FLOATS;
use ivg_grid::grid::{BakedGrid, FLOATS_PER_VERTEX, GridLayout};

/// A finished bake.
#[derive(Clone, Debug)]
pub struct Bake {
    /// One grid per object that asks for one, in scene order.
    pub grids: Vec<BakedGrid>,
    /// One surface bake per object that asks for one, in scene order
    /// ([`crate::surface`]).
    pub surfaces: Vec<SurfaceBake>,
    /// Figures.
    pub report: BakeReport,
}

impl Bake {
    /// Adds the surface bakes ([`crate::surface::bake_surfaces`]) and their
    /// figures to the report.
    pub fn add_surfaces(&mut self, baked: Vec<(SurfaceBake, SurfaceReport)>, seconds: f64) {
        for (surface, report) in baked {
            self.report.paths += report.points * u64::from(surface.paths_per_point);
            self.report.rays += report.stats.rays();
            self.report.memory_bytes += surface.coefficients.len() * 4;
            self.surfaces.push(surface);
            self.report.surfaces.push(report);
        }
        self.report.seconds += seconds;
        if !self.surfaces.is_empty() {
            self.report.warnings.retain(|w| w != NOTHING_BAKED);
        }
    }
}

/// The warning of a bake without grids.
const NOTHING_BAKED: &str = "no object asks for a grid: nothing was baked";

/// Bakes every grid the scene's objects ask for: the common case, without
/// progress reports or cancellation ([`bake_with_progress`] has both).
///
/// A scene with no light at all (no punctual light, no emission, no
/// environment) bakes to zero grids and says so in the report's warnings.
pub fn bake(scene: &Scene, settings: &BakeSettings) -> Result<Bake> {
    bake_with_progress(scene, settings, &|_, _| {}, &AtomicBool::new(false))
}

/// [`bake`], calling `progress(done, total)` with vertex counts (from worker
/// threads, in no fixed order of calls, `done` increasing) and then, when
/// the scene asks for surface bakes, with the grid vertices plus the
/// surface points done ([`crate::surface::bake_surfaces`]); setting
/// `cancel` stops the bake soon after with [`BakeError::Cancelled`].
///
/// The three grid steps are public so that a bake can be split (sharded
/// bakes, checkpoints): [`grid_layouts`], [`bake_vertices`] on any subset of
/// the vertices, [`assemble_grids`] once every vertex has its sample;
/// surface bakes are baked whole after them.
pub fn bake_with_progress(
    scene: &Scene,
    settings: &BakeSettings,
    progress: &(dyn Fn(u64, u64) + Sync),
    cancel: &AtomicBool,
) -> Result<Bake> {
    let start = Instant::now();
    settings.validate()?;
    let layouts = grid_layouts(scene, settings)?;
    let baker = Baker::new(scene, *settings)?;
    let total = VertexNumbering::new(&layouts).total();
    let done = AtomicU64::new(0);
    progress(0, total);
    let trace_start = Instant::now();
    let all: Vec<u64> = (0..total).collect();
    let on_vertex = |_: u64, _: &VertexSample| {
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        if d.is_multiple_of(64) || d == total {
            progress(d, total);
        }
    };
    let stop = || cancel.load(Ordering::Relaxed);
    let samples = bake_vertices(&baker, &layouts, &all, &on_vertex, &stop)?;
    let trace_seconds = trace_start.elapsed().as_secs_f64();
    let traced_rays = samples.iter().map(|s| s.stats.rays()).sum();
    let assembly = assemble_grids(layouts, samples, settings)?;
    let seconds = start.elapsed().as_secs_f64();
    let mut bake = finish_bake(scene, &baker, assembly, seconds, trace_seconds, traced_rays);
    let surface_start = Instant::now();
    let on_points = |done: u64, points: u64| progress(total + done, total + points);
    let surfaces = bake_surfaces(&baker, scene, &on_points, &stop)?;
    bake.add_surfaces(surfaces, surface_start.elapsed().as_secs_f64());
    Ok(bake)
}

/// Where vertex `v` of `layout` is baked from, and its lattice position:
/// the lattice position moved off nearby geometry by [`relocate`] (the
/// difference is the vertex's offset in the grid file).
pub(crate) fn baked_position(baker: &Baker<'_>, layout: &GridLayout, v: usize) -> (Vec3, Vec3) {
    let [nx, ny, _] = layout.resolution.map(|r| r as usize);
    let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
    let lattice = layout.position(i as u32, j as u32, k as u32);
    let p = relocate(
        baker.path_tracer(),
        lattice,
        layout.min_cell(),
        &baker.settings().relocation,
        baker.settings().backface_threshold,
    );
    (p, lattice)
}

/// Step 1 of a bake: the layout of every grid the scene's objects ask for,
/// in scene order.
///
/// A grid that cannot be laid out, or that does not fit the memory budget
/// with the grids before it, is an error naming the scene's file, the
/// object and its grid setting ([`BakeError::SceneGrid`]).
pub fn grid_layouts(scene: &Scene, settings: &BakeSettings) -> Result<Vec<GridLayout>> {
    let path = scene
        .source
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from("<built-in scene>"));
    let mut layouts = Vec::new();
    let mut specs = Vec::new();
    for object in &scene.objects {
        if let Some(spec) = &object.grid {
            let layout = GridLayout::for_object(
                object,
                spec,
                settings.planar_offset_fraction,
                settings.max_grid_vertices,
            )
            .map_err(|e| {
                let message = match e {
                    ivg_grid::GridError::InvalidGrid { message, .. } => message,
                    ivg_grid::GridError::EmptyMesh { .. } => {
                        "its mesh is empty, so it has no bounds to place a grid on".into()
                    }
                    other => other.to_string(),
                };
                BakeError::SceneGrid {
                    path: path.clone(),
                    object: object.name.clone(),
                    setting: crate::budget::grid_setting(spec),
                    message,
                }
            })?;
            layouts.push(layout);
            specs.push(spec);
        }
    }
    if let Err((g, message)) = crate::budget::check_grids(&layouts) {
        return Err(BakeError::SceneGrid {
            path,
            object: layouts[g].object.clone(),
            setting: crate::budget::grid_setting(specs[g]),
            message,
        });
    }
    Ok(layouts)
}

/// Step 2 of a bake: the samples of the vertices numbered `indices`
/// ([`VertexNumbering`] of `layouts`), in the order of `indices`. Each
/// vertex is computed exactly as in a whole bake (its own RNG stream), so
/// any split of the vertices gives the same samples. `on_vertex(t, sample)`
/// is called from worker threads as each vertex finishes; when `stop()`
/// turns true the bake ends soon after with [`BakeError::Cancelled`].
pub fn bake_vertices(
    baker: &Baker<'_>,
    layouts: &[GridLayout],
    indices: &[u64],
    on_vertex: &(dyn Fn(u64, &VertexSample) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<VertexSample>> {
    let numbering = VertexNumbering::new(layouts);
    if let Some(&bad) = indices.iter().find(|&&t| t >= numbering.total()) {
        return Err(BakeError::InvalidSetting {
            setting: "vertex index",
            message: format!("{bad} is past the last vertex ({})", numbering.total()),
        });
    }
    let scene = baker.path_tracer().scene();
    let uncovered: Vec<Vec<bool>> = layouts
        .iter()
        .map(|l| crate::vertex::footprint::uncovered(scene, l))
        .collect();
    let samples: Vec<Option<VertexSample>> = indices
        .par_iter()
        .map(|&t| {
            if stop() {
                return None;
            }
            let (g, v) = numbering.locate(t)?;
            if uncovered[g].get(v).copied().unwrap_or(false) {
                let s = VertexSample::uncovered();
                on_vertex(t, &s);
                return Some(s);
            }
            let (p, lattice) = baked_position(baker, &layouts[g], v);
            let mut s = baker.bake_point(p, g as u64, v as u64);
            s.offset = p - lattice;
            on_vertex(t, &s);
            Some(s)
        })
        .collect();
    if stop() {
        return Err(BakeError::Cancelled);
    }
    samples
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or(BakeError::Cancelled)
}

/// Grids assembled from their vertices' samples, before the report.
#[derive(Clone, Debug)]
pub struct Assembly {
    /// One grid per layout, invalid vertices filled.
    pub grids: Vec<BakedGrid>,
    /// Per grid.
    pub reports: Vec<GridReport>,
    /// Rays of all samples.
    pub stats: TraceStats,
    /// NaN or infinite samples dropped, over all vertices.
    pub nan_samples: u64,
}

/// Step 3 of a bake: every vertex's sample (`samples[t]` for vertex number
/// `t` of [`VertexNumbering`]) assembled into grids: invalid vertices
/// tagged by `settings.backface_threshold` and filled from their valid
/// neighbours, per-grid figures summed in index order.
pub fn assemble_grids(
    layouts: Vec<GridLayout>,
    samples: Vec<VertexSample>,
    settings: &BakeSettings,
) -> Result<Assembly> {
    let total = VertexNumbering::new(&layouts).total();
    if samples.len() as u64 != total {
        return Err(BakeError::InvalidSetting {
            setting: "vertex samples",
            message: format!("{} samples for {total} grid vertices", samples.len()),
        });
    }
    let mut rest = samples.into_iter();
    let mut assembly = Assembly {
        grids: Vec::new(),
        reports: Vec::new(),
        stats: TraceStats::default(),
        nan_samples: 0,
    };
    for layout in layouts {
        let samples: Vec<VertexSample> = rest.by_ref().take(layout.vertex_count()).collect();
        let mut irradiance = Vec::with_capacity(samples.len());
        let mut sh = Vec::with_capacity(samples.len());
        let mut std_error = Vec::with_capacity(samples.len());
        let mut backface_ratio = Vec::with_capacity(samples.len());
        let mut valid = Vec::with_capacity(samples.len());
        let mut relocation = Vec::with_capacity(samples.len());
        let (mut se_sum, mut se_n) = (0.0f64, 0usize);
        let (mut energy, mut variance) = (0.0f64, 0.0f64);
        for s in &samples {
            assembly.stats = assembly.stats + s.stats;
            assembly.nan_samples += s.nan_samples;
            let ok = s.backface_ratio <= settings.backface_threshold;
            if ok {
                se_sum += s.std_error.iter().map(|&e| f64::from(e)).sum::<f64>();
                se_n += 6;
                variance += s.variance();
                energy += s.energy();
            }
            irradiance.push(s.irradiance);
            sh.push(s.sh);
            std_error.push(s.std_error);
            backface_ratio.push(s.backface_ratio);
            valid.push(ok);
            relocation.push(s.offset);
        }
        let moved = relocation.iter().filter(|o| **o != Vec3::ZERO).count();
        if moved == 0 {
            relocation.clear();
        }
        let (state, _) = fill_invalid(layout.resolution, &valid, &mut std_error);
        let (state2, counts) = fill_invalid(layout.resolution, &valid, &mut irradiance);
        debug_assert_eq!(state, state2);
        let (state3, _) = fill_invalid(layout.resolution, &valid, &mut sh);
        debug_assert_eq!(state, state3);
        assembly.reports.push(GridReport {
            object: layout.object.clone(),
            vertices: samples.len(),
            mean_std_error: if se_n > 0 { se_sum / se_n as f64 } else { 0.0 },
            invalid: counts.filled + counts.unassigned,
            filled: counts.filled,
            unassigned: counts.unassigned,
            relocated: moved,
            energy,
            variance,
        });
        assembly.grids.push(BakedGrid {
            layout,
            samples_per_vertex: settings.samples_per_vertex,
            irradiance,
            sh,
            std_error,
            backface_ratio,
            state,
            relocation,
            interpolation: settings.interpolation,
            emissive_direct: settings.emissive_direct,
        });
    }
    Ok(assembly)
}

/// The bake of `scene` from its [`Assembly`] and figures: `seconds` of
/// wall clock, `trace_seconds` of tracing, in which `traced_rays` were traced
/// (less than the assembly's rays when part of it was resumed).
pub fn finish_bake(
    scene: &Scene,
    baker: &Baker<'_>,
    assembly: Assembly,
    seconds: f64,
    trace_seconds: f64,
    traced_rays: u64,
) -> Bake {
    let settings = baker.settings();
    let Assembly {
        grids,
        reports,
        stats,
        nan_samples,
    } = assembly;
    let total: u64 = grids.iter().map(|g| g.irradiance.len() as u64).sum();
    let mut warnings = Vec::new();
    let emissive = baker.path_tracer().emissive_triangle_count();
    let environment_map = baker.path_tracer().environment_map();
    if scene.lights.is_empty()
        && emissive == 0
        && settings.environment.max_element() <= 0.0
        && environment_map.is_none()
    {
        warnings.push(
            "the scene has no light (no punctual light, no emissive triangle, no environment): \
             every grid is zero"
                .to_string(),
        );
    }
    if grids.is_empty() {
        warnings.push(NOTHING_BAKED.to_string());
    }
    if nan_samples > 0 {
        warnings.push(format!(
            "{nan_samples} NaN or infinite sample(s) were dropped"
        ));
    }
    warnings.extend(grids.iter().filter_map(|g| g.layout.elongation_warning()));
    let grid_bytes: usize = grids
        .iter()
        .map(|g| g.irradiance.len() * ((FLOATS_PER_VERTEX + SH_FLOATS) * 4 + 6 * 4 + 4 + 1))
        .sum();
    let rays = stats.rays();
    let plan = EffectPlan::new(scene, settings);
    let mut measured = EffectAccount::default();
    for a in baker.accounts() {
        measured.merge(&a);
    }
    let effect_table = (measured.paths > 0).then(|| EffectTable::new(&plan, &measured));
    let layouts = grids.iter().map(|g| &g.layout);
    let gaps = crate::vertex::gaps::narrow_gaps(scene, baker.path_tracer().tracer(), layouts);
    Bake {
        grids,
        surfaces: Vec::new(),
        report: BakeReport {
            seconds,
            setup_seconds: baker.setup_seconds(),
            paths: total * u64::from(settings.samples_per_vertex),
            rays,
            rays_per_second: if trace_seconds > 0.0 {
                traced_rays as f64 / trace_seconds
            } else {
                0.0
            },
            grids: reports,
            nan_samples,
            memory_bytes: baker.path_tracer().memory_bytes() + grid_bytes,
            effects: effects_summary(&scene.lights, emissive, settings.environment)
                + &environment_map.map_or_else(String::new, |e| {
                    format!("; environment map: {}", e.summary())
                }),
            grid_lookup: format!(
                "{}; relocation {}",
                settings.interpolation.describe(),
                settings.relocation.describe()
            ),
            warnings,
            plan,
            effect_table,
            adaptive: None,
            gaps,
            surfaces: Vec::new(),
        },
    }
}
