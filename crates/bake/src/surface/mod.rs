//! Surface bakes: the indirect light of an object that asks for
//! `grid = { kind = "surface" }`, per vertex of its simplified mesh
//! ([`ivg_grid::surface`] has the data and why).
//!
//! Estimator: the object's `V` vertices get `N` paths per vertex in all
//! ([`SurfaceSpec::paths_per_vertex`], else the bake's), traced from `P = ⌈V·N / m⌉` sample points of `m` paths each
//! ([`SurfaceSpec::paths_per_point`]), on the full scan where the object
//! was simplified, each summed on the simplified triangle it maps to
//! (the `points` module has where they lie and why). Triangle `t` of area `A_t` gets
//! `⌊P·A_t/A⌋` points plus one with the probability of the remainder,
//! uniform on it, and is estimated from just above the surface (the robust
//! offset along the triangle's normal), punctual lights' direct light left
//! out as at grid vertices. What it estimates is [`SurfaceSpec::store`]:
//! the hemisphere irradiance vector around the smooth normal there
//! (the `hemisphere` module, the default) or, as a grid vertex, the sphere's
//! samples in [`Basis::PaperFit`] ([`crate::bake`]). Those coefficients feed
//! the least-squares fit ([`fit`]), hemisphere vectors then refitted to
//! their readings along the points' own normals ([`along`]). A point that
//! sees mostly back faces (inside other geometry: a statue's base sunk in
//! the floor) is dropped, as an invalid grid vertex is.
//!
//! Vertices split at texture seams are one unknown of the fit ([`weld`]).
//!
//! Noise: the points split into two halves (even and odd), each fitted
//! alone; per vertex the standard error of the whole is
//! `|E_even − E_odd| / 2` (RMS over colours) of the irradiance along the
//! vertex normal, and the report's relative noise is
//! `sqrt(Σ se² / Σ Ē²)` over sampled vertices, as grids report theirs.
//!
//! Determinism: point `i` of object `o` uses the vertex stream of index `i`
//! in RNG group [`SURFACE_GROUP`]` + o`; triangles are traced in parallel
//! but summed in index order, so the result is bit-identical for any
//! thread count.

pub mod along;
pub mod combine;
pub mod fit;
mod hemisphere;
pub mod lookup;
mod points;
pub mod weld;

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use glam::Vec3;
use ivg_grid::{Basis, SurfaceBake, VertexState};
use ivg_scene::{Object, Scene, SurfaceSpec, SurfaceStore};

use crate::baker::Baker;
use crate::error::{BakeError, Result};
use crate::path::TraceStats;
use fit::TriangleSums;

/// RNG group of object `o`'s surface points is `SURFACE_GROUP + o` (grids
/// use their index, probes and pixels the top of the range).
pub const SURFACE_GROUP: u64 = 1 << 48;

/// Bytes of fit data per triangle: two halves' sums of 27 coefficients
/// and, for hemisphere vectors, their [`along::AlongSums`] (81 + 27).
const BYTES_PER_TRIANGLE: u64 = 2 * (9 + 3 * 27) * 8 + 2 * (81 + 27) * 8;

/// What one surface bake did and reached.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceReport {
    /// The object's name.
    pub object: String,
    /// Vertices and triangles of its simplified mesh.
    pub vertices: usize,
    /// See [`SurfaceReport::vertices`].
    pub triangles: usize,
    /// Sample points traced.
    pub points: u64,
    /// Points dropped because they saw mostly back faces.
    pub dropped: u64,
    /// Vertices no kept point constrains (given their neighbours' mean).
    pub filled: usize,
    /// Rays traced.
    pub stats: TraceStats,
    /// Wall-clock seconds of tracing and fitting.
    pub seconds: f64,
    /// `Σ Ē²` over the sampled vertices (module doc).
    pub energy: f64,
    /// `Σ se²` over the sampled vertices.
    pub variance: f64,
}

impl SurfaceReport {
    /// The energy-weighted relative noise `sqrt(Σ se² / Σ Ē²)`.
    pub fn relative_noise(&self) -> f64 {
        if self.energy > 0.0 {
            (self.variance / self.energy).sqrt()
        } else {
            0.0
        }
    }
}

impl std::fmt::Display for SurfaceReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "surface `{}`: {} vertices, {} triangles, {} points ({} dropped inside geometry), \
             relative noise {:.2}%, {} vertices filled from neighbours, {:.2} s",
            self.object,
            self.vertices,
            self.triangles,
            self.points,
            self.dropped,
            100.0 * self.relative_noise(),
            self.filled,
            self.seconds
        )
    }
}

/// The objects of `scene` that ask for a surface bake, with their settings.
pub fn surface_objects(scene: &Scene) -> Vec<(usize, SurfaceSpec)> {
    scene
        .objects
        .iter()
        .enumerate()
        .filter_map(|(o, obj)| obj.surface.map(|s| (o, s)))
        .collect()
}

/// Sample points of each surface object of `scene` at `samples_per_vertex`
/// (the progress total of [`bake_surfaces`]).
pub fn surface_point_total(scene: &Scene, samples_per_vertex: u32) -> u64 {
    surface_objects(scene)
        .iter()
        .map(|&(o, s)| point_count(&scene.objects[o], samples_per_vertex, s))
        .sum()
}

/// `⌈V·N / m⌉` with `N` the spec's paths per vertex, else the bake's.
fn point_count(object: &Object, samples_per_vertex: u32, spec: SurfaceSpec) -> u64 {
    let n = spec.paths_per_vertex.unwrap_or(samples_per_vertex);
    (object.mesh.positions.len() as u64 * u64::from(n))
        .div_ceil(u64::from(spec.paths_per_point.max(1)))
}

/// Bakes every surface the scene's objects ask for (module doc), in scene
/// order. `progress(done, total)` counts sample points; when `stop()` turns
/// true the bake ends soon after with [`BakeError::Cancelled`].
pub fn bake_surfaces(
    baker: &Baker<'_>,
    scene: &Scene,
    progress: &(dyn Fn(u64, u64) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<(SurfaceBake, SurfaceReport)>> {
    let spv = baker.settings().samples_per_vertex;
    let total = surface_point_total(scene, spv);
    let done = AtomicU64::new(0);
    let tick = |n: u64| {
        let d = done.fetch_add(n, Ordering::Relaxed) + n;
        progress(d, total);
    };
    surface_objects(scene)
        .into_iter()
        .map(|(o, spec)| bake_surface(baker, scene, o, spec, &tick, stop))
        .collect()
}

/// One object's surface bake.
fn bake_surface(
    baker: &Baker<'_>,
    scene: &Scene,
    o: usize,
    spec: SurfaceSpec,
    tick: &(dyn Fn(u64) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<(SurfaceBake, SurfaceReport)> {
    let start = Instant::now();
    let object = &scene.objects[o];
    check_budget(object)?;
    let scan = points::sampled_scan(object, spec);
    let scan_scene = scan.map(|mesh| points::with_scan(scene, o, mesh));
    let scan_baker = match &scan_scene {
        Some(s) => Some(Baker::new(s, *baker.settings())?),
        None => None,
    };
    let source = points::PointSource::new(object, o, scan.map(|m| &**m))?;
    let group = SURFACE_GROUP + o as u64;
    let total = point_count(object, baker.settings().samples_per_vertex, spec);
    let sampled = scan.map_or(&object.mesh, |m| &**m);
    let counts = points::points_per_triangle(baker.settings().seed, group, sampled, total);
    let job = points::Job {
        baker: scan_baker.as_ref().unwrap_or(baker),
        source: &source,
        spec,
        group,
        counts: &counts,
        fit_triangles: object.mesh.triangles.len(),
    };
    let traced = points::trace_points(&job, tick, stop)?;
    let emissive = baker.settings().emissive_direct;
    Ok(assemble(object, spec, traced, total, emissive, start))
}

/// Refuses a mesh whose fit data would not fit the memory budget.
fn check_budget(object: &Object) -> Result<()> {
    let bytes = object.mesh.triangles.len() as u64 * BYTES_PER_TRIANGLE
        + object.mesh.positions.len() as u64 * 27 * 8 * 6;
    match ivg_scene::budget::over_budget(&format!("the surface bake of `{}`", object.name), bytes) {
        Some(message) => Err(BakeError::InvalidSetting {
            setting: "grid = { kind = \"surface\" }",
            message,
        }),
        None => Ok(()),
    }
}

/// The basis a surface bake of `spec` stores.
pub fn stored_basis(spec: &SurfaceSpec) -> Basis {
    match spec.store {
        SurfaceStore::HemisphereVector => Basis::HemisphereVector,
        SurfaceStore::PaperFit => Basis::PaperFit,
    }
}

/// The fits of the whole and of both halves, and the report.
fn assemble(
    object: &Object,
    spec: SurfaceSpec,
    traced: points::Traced,
    points: u64,
    emissive_direct: ivg_scene::EmissiveDirect,
    start: Instant,
) -> (SurfaceBake, SurfaceReport) {
    let mesh = &object.mesh;
    let n = mesh.positions.len();
    let basis = stored_basis(&spec);
    let k = basis.coefficients_per_vertex();
    let lambda = f64::from(spec.smoothness);
    let whole: Vec<TriangleSums> = traced.halves.iter().map(|[e, o]| e.plus(o)).collect();
    let [even, odd]: [Vec<TriangleSums>; 2] =
        [0, 1].map(|h| traced.halves.iter().map(|t| t[h].clone()).collect());
    let normals = vertex_normals(mesh);
    let (class, classes) = weld::weld(&mesh.positions, &normals);
    let welded: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .map(|t| t.map(|v| class[v as usize]))
        .collect();
    let solve = |sums: &[TriangleSums], along: Option<Vec<along::AlongSums>>| {
        let f = fit::fit(classes, &welded, sums, k, lambda);
        let f = match along {
            Some(along) => along::refit(&f, &welded, sums, &along, lambda),
            None => f,
        };
        f.per_vertex(&class, k)
    };
    let along = |h: Option<usize>| -> Option<Vec<along::AlongSums>> {
        (!traced.along.is_empty()).then(|| {
            traced
                .along
                .iter()
                .map(|[e, o]| match h {
                    Some(h) => [e, o][h].clone(),
                    None => e.plus(o),
                })
                .collect()
        })
    };
    let (fit_all, fit_even, fit_odd) = (
        solve(&whole, along(None)),
        solve(&even, along(Some(0))),
        solve(&odd, along(Some(1))),
    );
    let (mut energy, mut variance) = (0.0, 0.0);
    let mut std_error = Vec::with_capacity(n);
    for v in 0..n {
        let at = |values: &[f64]| -> Vec3 {
            let c: Vec<f32> = values[v * k..(v + 1) * k]
                .iter()
                .map(|&x| x as f32)
                .collect();
            basis.irradiance(&c, normals[v])
        };
        let (e, d) = (
            at(&fit_all.values),
            at(&fit_even.values) - at(&fit_odd.values),
        );
        let se = (d.length_squared() / 3.0).sqrt() / 2.0;
        std_error.push(se);
        if fit_all.sampled[v] {
            energy += f64::from((e.element_sum() / 3.0).powi(2));
            variance += f64::from(se * se);
        }
    }
    let state: Vec<VertexState> = fit_all
        .sampled
        .iter()
        .map(|&s| {
            if s {
                VertexState::Valid
            } else {
                VertexState::Filled
            }
        })
        .collect();
    let report = SurfaceReport {
        object: object.name.clone(),
        vertices: n,
        triangles: mesh.triangles.len(),
        points,
        dropped: traced.dropped,
        filled: state.iter().filter(|s| **s == VertexState::Filled).count(),
        stats: traced.stats,
        seconds: start.elapsed().as_secs_f64(),
        energy,
        variance,
    };
    let bake = SurfaceBake {
        object: object.name.clone(),
        basis,
        positions: mesh.positions.clone(),
        coefficients: fit_all.values.iter().map(|&x| x as f32).collect(),
        std_error,
        state,
        triangles: mesh.triangles.len() as u32,
        points,
        paths_per_point: spec.paths_per_point,
        emissive_direct,
    };
    (bake, report)
}

/// The mesh's vertex normals, or its area-weighted face normals where it
/// has none.
fn vertex_normals(mesh: &ivg_scene::Mesh) -> Vec<Vec3> {
    if mesh.normals.len() == mesh.positions.len() {
        return mesh.normals.clone();
    }
    let mut normals = vec![Vec3::ZERO; mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let face = (b - a).cross(c - a);
        for i in t {
            normals[*i as usize] += face;
        }
    }
    normals.iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}
