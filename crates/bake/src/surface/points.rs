//! A surface bake's sample points: where they lie, how many each triangle
//! gets, and their tracing into the fit's per-triangle sums.
//!
//! Where they lie ([`SurfacePoints`]): by default on the full scan the
//! object was simplified from ([`ivg_scene::Object::scan`]). Where the
//! simplified surface bridges a fold or a crevice, a point on it sees more
//! of the room than the scan's surface below; the renderer draws that light
//! at the scan's detail normals and the instrument's probes lie on the scan,
//! so the fit should match the light there. Scan points are traced in a
//! copy of the scene with the scan in place of the simplified mesh (their
//! rays leave the scan's surface, not from under the simplified one), and
//! each is summed on the simplified triangle the lookup's own rule finds
//! for it ([`MeshLocator::locate`]), so a probe reads the triangle its
//! neighbourhood's points were summed on. Without a scan (an object that
//! was not simplified), or with `points = "simplified"`, the points lie on
//! the simplified triangles themselves.
//!
//! Layout: the sampled mesh's triangles are traced in fixed chunks of
//! [`CHUNK`] in parallel; each chunk sums its points per simplified
//! triangle and half, and the chunks are added in index order, so the sums
//! are bit-identical for any thread count.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::Vec3;
use ivg_grid::Basis;
use ivg_scene::{Mesh, Object, Scene, SurfacePoints, SurfaceSpec};
use rayon::prelude::*;

use super::along::AlongSums;
use super::fit::TriangleSums;
use super::lookup::MeshLocator;
use super::{hemisphere, stored_basis};
use crate::baker::Baker;
use crate::error::{BakeError, Result};
use crate::path::TraceStats;
use crate::sampling::{Rng, uniform_triangle};
use crate::trace::offset_ray_origin;

/// Triangles of the sampled mesh per parallel work item.
const CHUNK: usize = 256;

/// The scan `object`'s points lie on under `spec`, if not its own mesh.
pub(super) fn sampled_scan(object: &Object, spec: SurfaceSpec) -> Option<&Arc<Mesh>> {
    object
        .scan
        .as_ref()
        .filter(|_| spec.points == SurfacePoints::Scan)
}

/// `scene` with object `o`'s mesh replaced by `scan` (what its points are
/// traced in).
pub(super) fn with_scan(scene: &Scene, o: usize, scan: &Mesh) -> Scene {
    let mut out = scene.clone();
    out.objects[o].mesh = scan.clone();
    out.objects[o].scan = None;
    out
}

/// The mesh the points lie on and how a point maps to the fit's triangles.
pub(super) struct PointSource<'a> {
    mesh: &'a Mesh,
    normals: Vec<Vec3>,
    /// `None`: the points lie on the fit's own triangles.
    locator: Option<MeshLocator<'a>>,
}

impl<'a> PointSource<'a> {
    /// Points on `scan` mapped to `object`'s mesh, or on `object`'s mesh.
    pub(super) fn new(object: &'a Object, o: usize, scan: Option<&'a Mesh>) -> Result<Self> {
        Ok(match scan {
            Some(mesh) => PointSource {
                mesh,
                normals: super::vertex_normals(mesh),
                locator: Some(MeshLocator::new(object, o)?),
            },
            None => PointSource {
                mesh: &object.mesh,
                normals: super::vertex_normals(&object.mesh),
                locator: None,
            },
        })
    }

    /// Triangles of the sampled mesh.
    pub(super) fn triangles(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// The fit's triangle and barycentrics for a point at `beta` on sampled
    /// triangle `t`, at `p` with geometric normal `g`.
    fn target(&self, t: usize, beta: [f32; 3], p: Vec3, g: Vec3) -> (usize, [f64; 3]) {
        match &self.locator {
            None => (t, beta.map(f64::from)),
            Some(locator) => {
                let at = locator.locate(p, g);
                (at.triangle as usize, at.bary.to_array().map(f64::from))
            }
        }
    }
}

/// Points per sampled triangle: `⌊P·A_t/A⌋` plus one with the probability
/// of the remainder.
pub(super) fn points_per_triangle(seed: u64, group: u64, mesh: &Mesh, points: u64) -> Vec<u32> {
    let areas: Vec<f64> = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let area = f64::from(0.5 * (b - a).cross(c - a).length());
            if area.is_finite() { area } else { 0.0 }
        })
        .collect();
    let total: f64 = areas.iter().sum();
    areas
        .iter()
        .enumerate()
        .map(|(t, &a)| {
            if total <= 0.0 {
                return 0;
            }
            let expected = points as f64 * a / total;
            let mut rng = Rng::for_item(seed ^ 0x5EED_5A3F, group, t as u64);
            let extra = f64::from(rng.next_f32()) < expected.fract();
            (expected.floor() as u32).saturating_add(u32::from(extra))
        })
        .collect()
}

/// Every point's estimate, summed per fit triangle and half.
pub(super) struct Traced {
    /// Per triangle of the fit's mesh, the even and the odd points' sums.
    pub halves: Vec<[TriangleSums; 2]>,
    /// Beside them, their readings along their normals (hemisphere vectors
    /// only, else empty; the `along` module).
    pub along: Vec<[AlongSums; 2]>,
    /// Points dropped because they saw mostly back faces.
    pub dropped: u64,
    /// Rays traced.
    pub stats: TraceStats,
}

/// What one traced chunk summed.
struct Chunk {
    sums: BTreeMap<usize, ([TriangleSums; 2], [AlongSums; 2])>,
    dropped: u64,
    stats: TraceStats,
}

/// What every sampled triangle's points are traced with.
pub(super) struct Job<'a> {
    pub baker: &'a Baker<'a>,
    pub source: &'a PointSource<'a>,
    pub spec: SurfaceSpec,
    /// RNG group of the object's points.
    pub group: u64,
    /// Per sampled triangle, its points.
    pub counts: &'a [u32],
    /// Triangles of the fit's mesh.
    pub fit_triangles: usize,
}

/// Traces every point (module doc); `tick(n)` after each chunk of `n`
/// points; [`BakeError::Cancelled`] once `stop()` turns true.
pub(super) fn trace_points(
    job: &Job<'_>,
    tick: &(dyn Fn(u64) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Traced> {
    let mut first = Vec::with_capacity(job.counts.len());
    let mut next = 0u64;
    for &c in job.counts {
        first.push(next);
        next += u64::from(c);
    }
    let n = job.source.triangles();
    let chunks: Vec<Option<Chunk>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            if stop() {
                return None;
            }
            let range = c * CHUNK..((c + 1) * CHUNK).min(n);
            let points = job.counts[range.clone()]
                .iter()
                .map(|&k| u64::from(k))
                .sum();
            let chunk = trace_chunk(job, range, &first);
            tick(points);
            Some(chunk)
        })
        .collect();
    let chunks: Vec<Chunk> = chunks
        .into_iter()
        .collect::<Option<_>>()
        .ok_or(BakeError::Cancelled)?;
    let k = stored_basis(&job.spec).coefficients_per_vertex();
    let empty = [TriangleSums::new(k), TriangleSums::new(k)];
    let vectors = stored_basis(&job.spec) == Basis::HemisphereVector;
    let mut out = Traced {
        halves: vec![empty; job.fit_triangles],
        along: if vectors {
            vec![Default::default(); job.fit_triangles]
        } else {
            Vec::new()
        },
        dropped: 0,
        stats: TraceStats::default(),
    };
    for chunk in chunks {
        for (t, ([even, odd], [along_even, along_odd])) in chunk.sums {
            let sums = &mut out.halves[t];
            *sums = [sums[0].plus(&even), sums[1].plus(&odd)];
            if let Some(along) = out.along.get_mut(t) {
                *along = [along[0].plus(&along_even), along[1].plus(&along_odd)];
            }
        }
        out.dropped += chunk.dropped;
        out.stats = out.stats + chunk.stats;
    }
    Ok(out)
}

/// Traces the points of sampled triangles `range` (numbered from
/// `first[t]`).
fn trace_chunk(job: &Job<'_>, range: std::ops::Range<usize>, first: &[u64]) -> Chunk {
    let k = stored_basis(&job.spec).coefficients_per_vertex();
    let mut out = Chunk {
        sums: BTreeMap::new(),
        dropped: 0,
        stats: TraceStats::default(),
    };
    let mesh = job.source.mesh;
    for t in range {
        let corners = mesh.triangles[t];
        let [a, b, c] = corners.map(|i| mesh.positions[i as usize]);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        if normal == Vec3::ZERO {
            continue;
        }
        for index in first[t]..first[t] + u64::from(job.counts[t]) {
            let mut rng = Rng::for_item(job.baker.settings().seed, job.group, index);
            let uv = uniform_triangle(rng.next_f32(), rng.next_f32());
            let beta = [1.0 - uv.x - uv.y, uv.x, uv.y];
            let on = a * beta[0] + b * beta[1] + c * beta[2];
            let smooth: Vec3 = (0..3)
                .map(|j| job.source.normals[corners[j] as usize] * beta[j])
                .sum();
            let smooth = if smooth.dot(normal) > 0.0 {
                smooth.normalize()
            } else {
                normal
            };
            let point = Point {
                at: offset_ray_origin(on, normal),
                smooth,
                index,
            };
            let (y, backface_ratio, stats) = estimate(job, &point);
            out.stats = out.stats + stats;
            if backface_ratio > job.baker.settings().backface_threshold || y.len() != k {
                out.dropped += 1;
                continue;
            }
            let (target, bary) = job.source.target(t, beta, on, normal);
            let (sums, along) = out.sums.entry(target).or_insert_with(|| {
                (
                    [TriangleSums::new(k), TriangleSums::new(k)],
                    Default::default(),
                )
            });
            let half = (index % 2) as usize;
            sums[half].add(bary, &y);
            if y.len() == 9 {
                along[half].add(bary, point.smooth, &y);
            }
        }
    }
    out
}

/// A sample point: where its rays start, its smooth normal, its index.
struct Point {
    at: Vec3,
    smooth: Vec3,
    index: u64,
}

/// The stored coefficients at `point`, its back-face ratio and its rays.
fn estimate(job: &Job<'_>, point: &Point) -> (Vec<f64>, f32, TraceStats) {
    let (baker, spec) = (job.baker, job.spec);
    let settings = baker.settings();
    let basis = stored_basis(&spec);
    if basis == Basis::HemisphereVector {
        let s = hemisphere::hemisphere_sample(
            baker.path_tracer(),
            &settings.path_params(),
            settings.seed,
            job.group,
            point.index,
            point.at,
            point.smooth,
            spec.paths_per_point,
        );
        return (s.vector.to_vec(), s.backface_ratio, s.stats);
    }
    let s = baker.bake_surface_point(point.at, job.group, point.index, spec);
    let y = basis
        .coefficients(&s.irradiance, Some(&s.sh))
        .unwrap_or_default();
    (
        y.into_iter().map(f64::from).collect(),
        s.backface_ratio,
        s.stats,
    )
}
