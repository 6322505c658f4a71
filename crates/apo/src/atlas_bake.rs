//! Baking the atlas: every texel of every chart gets the full scan's normal
//! (or the APO's, as the paper also does) at the point of the simplified
//! triangle it covers.
//!
//! Texel (x, y) of a chart has its centre c = (x + ½, y + ½) in page texel
//! coordinates, and barycentric coordinates b(c) in the flat triangle.
//! Texels inside the triangle sample the triangle at b(c). Gutter texels
//! (b(c) has a negative weight) first sample the triangle's plane extended
//! to c — the point `Σ bᵢ Pᵢ` and the normal `normalize(Σ bᵢ nᵢ)`
//! extrapolated — where the full surface continues across the edge, so a
//! bilinear tap straddling the edge blends two samples of one smooth field;
//! where that finds nothing (a sharp crease), they take the normal at the
//! closest point of the triangle (Ericson's closest point, in the plane):
//! edge clamping. Either way no tap near an edge reads a neighbour's
//! normals. The point and normal go to the [`NormalSource`]; where even the
//! clamped point finds nothing the interpolated normal is stored (counted in
//! [`AtlasStats::misses`]). Charts are baked
//! in parallel (rayon) and copied into their pages.

use std::time::Instant;

use glam::{Vec2, Vec3};
use ivg_scene::Mesh;
use rayon::prelude::*;

use crate::atlas::{Atlas, AtlasParams, Chart, encode_texel, layout, texel_owned};
use crate::error::{ApoError, Result};
use crate::index::closest_point_on_triangle;
use crate::octree::Apo;
use crate::progress::{Counter, Progress};
use crate::surface::Surface;
use crate::transfer::Transfer;

/// Where the baked normals come from.
#[derive(Clone, Copy, Debug)]
pub enum NormalSource<'a> {
    /// The full mesh, by transfer.
    Full(&'a Transfer),
    /// An APO built over the same simplified mesh.
    Apo(&'a Apo),
}

/// What an atlas build produced and cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AtlasStats {
    /// Pages (array layers).
    pub layers: u32,
    /// Page side in texels.
    pub page_size: u32,
    /// Texels per scene unit.
    pub texel_density: f32,
    /// Bytes of the pages.
    pub bytes: usize,
    /// Texels baked (owned texels: triangles and their gutters).
    pub baked_texels: usize,
    /// Fraction of page texels baked (triangles and gutters).
    pub occupancy: f64,
    /// Fraction of page texels inside the triangles themselves: what the
    /// gutters, the gaps between triangles and the last page's free space leave.
    pub triangle_coverage: f64,
    /// Baked texels whose transfer found nothing (interpolated normal stored).
    pub misses: usize,
    /// Wall-clock seconds for layout and packing.
    pub pack_seconds: f64,
    /// Wall-clock seconds for the whole build.
    pub build_seconds: f64,
}

/// Builds the atlas of `simplified` with normals from `source`.
pub fn build_atlas(
    source: NormalSource<'_>,
    simplified: &Mesh,
    params: &AtlasParams,
) -> Result<(Atlas, AtlasStats)> {
    build_atlas_with_progress(source, simplified, params, &crate::progress::silent)
}

/// [`build_atlas`], reporting the bake's progress to `progress`.
pub fn build_atlas_with_progress(
    source: NormalSource<'_>,
    simplified: &Mesh,
    params: &AtlasParams,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Atlas, AtlasStats)> {
    let start = Instant::now();
    if !(0.0..=1.0).contains(&params.min_coverage) {
        return Err(ApoError::param(
            "min_coverage",
            params.min_coverage,
            "a fraction in [0, 1]",
        ));
    }
    let surface = Surface::new(simplified, params.reject_non_manifold)?;
    let (charts, rho, layers) = layout(&surface, params)?;
    let pack_seconds = start.elapsed().as_secs_f64();
    let baker = ChartBaker {
        surface: &surface,
        source,
        shift: match source {
            NormalSource::Full(tr) => tr.offset_from(simplified),
            NormalSource::Apo(_) => Vec3::ZERO,
        },
        gutter: params.gutter,
    };
    let counter = Counter::new("atlas bake", charts.len(), progress);
    let baked: Vec<(Vec<u32>, usize)> = charts
        .par_iter()
        .enumerate()
        .map(|(t, chart)| {
            let block = baker.bake(t, chart);
            counter.tick();
            block
        })
        .collect();

    let mut stats = AtlasStats {
        layers,
        page_size: params.page_size,
        texel_density: rho,
        pack_seconds,
        ..AtlasStats::default()
    };
    let texels = place_blocks(&charts, baked, layers, params.page_size, &mut stats);
    check_coverage(source, params, &stats)?;
    finish_stats(&mut stats, &charts, texels.len());
    let p = params.page_size as f32;
    let atlas = Atlas {
        page_size: params.page_size,
        layers,
        texel_density: rho,
        gutter: params.gutter,
        corner_uvs: charts
            .iter()
            .map(|c| c.corners.map(|v| [v.x / p, v.y / p]))
            .collect(),
        triangle_layers: charts.iter().map(|c| c.layer).collect(),
        texels,
    };
    stats.build_seconds = start.elapsed().as_secs_f64();
    Ok((atlas, stats))
}

/// What baking one chart's texels needs.
struct ChartBaker<'a> {
    surface: &'a Surface,
    source: NormalSource<'a>,
    /// Added to simplified-mesh points to reach the full mesh's frame.
    shift: Vec3,
    gutter: u32,
}

impl ChartBaker<'_> {
    /// The texels of triangle `t`'s chart, row by row (0 where a texel
    /// belongs to a neighbour), and how many found no detail normal.
    fn bake(&self, t: usize, chart: &Chart) -> (Vec<u32>, usize) {
        let flat = chart.corners.map(|c| c.extend(0.0));
        let mut out = Vec::with_capacity((chart.w * chart.h) as usize);
        let mut misses = 0;
        for y in chart.y..chart.y + chart.h {
            for x in chart.x..chart.x + chart.w {
                if !texel_owned(&chart.corners, x, y, self.gutter) {
                    // A neighbour's texel (or nobody's): left alone.
                    out.push(0);
                    continue;
                }
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5).extend(0.0);
                let (_, clamped) = closest_point_on_triangle(c, flat);
                let n = self.texel_normal(t, chart, c.truncate(), clamped);
                let n = n.unwrap_or_else(|| {
                    misses += 1;
                    self.surface.normal(t, clamped)
                });
                out.push(encode_texel(n));
            }
        }
        (out, misses)
    }

    /// The detail normal at texel centre `c` of triangle `t`. Gutter texels
    /// first try the triangle's plane extended (barycentrics below zero),
    /// then the nearest edge point `clamped`.
    fn texel_normal(&self, t: usize, chart: &Chart, c: Vec2, clamped: Vec3) -> Option<Vec3> {
        let mut tries = [Some(planar_bary(&chart.corners, c)), Some(clamped)];
        if tries[0].is_some_and(|b| b.min_element() >= 0.0) {
            tries[0] = None;
        }
        tries.into_iter().flatten().find_map(|bary| {
            let p = self.surface.point(t, bary);
            let ni = self.surface.extrapolated_normal(t, bary);
            match self.source {
                NormalSource::Full(tr) => tr.normal_at(p + self.shift, ni),
                NormalSource::Apo(apo) => apo.lookup_leaf(p).filter(|l| l.dot(ni) >= 0.0),
            }
        })
    }
}

/// Copies each chart's block into its page; counts baked texels and misses.
fn place_blocks(
    charts: &[Chart],
    baked: Vec<(Vec<u32>, usize)>,
    layers: u32,
    page_size: u32,
    stats: &mut AtlasStats,
) -> Vec<u32> {
    let page = page_size as usize;
    let mut texels = vec![0u32; layers as usize * page * page];
    for (chart, (block, misses)) in charts.iter().zip(baked) {
        let base = chart.layer as usize * page * page;
        for (row, line) in block.chunks_exact(chart.w as usize).enumerate() {
            let at = base + (chart.y as usize + row) * page + chart.x as usize;
            for (dst, &src) in texels[at..at + line.len()].iter_mut().zip(line) {
                if src != 0 {
                    *dst = src;
                    stats.baked_texels += 1;
                }
            }
        }
        stats.misses += misses;
    }
    texels
}

/// An error when fewer than `min_coverage` of the baked texels found a
/// detail normal.
fn check_coverage(
    source: NormalSource<'_>,
    params: &AtlasParams,
    stats: &AtlasStats,
) -> Result<()> {
    let found = stats.baked_texels - stats.misses;
    let needed = 100.0 * params.min_coverage;
    if (found as f64) >= f64::from(params.min_coverage) * stats.baked_texels as f64 {
        return Ok(());
    }
    let total = stats.baked_texels;
    Err(match source {
        NormalSource::Full(tr) => ApoError::NoTransfer {
            found,
            total,
            max_distance: tr.params.max_distance,
            needed,
        },
        NormalSource::Apo(_) => ApoError::ApoDoesNotCover {
            found,
            total,
            needed,
        },
    })
}

/// Occupancy, triangle coverage and bytes of `texel_count` texels.
fn finish_stats(stats: &mut AtlasStats, charts: &[Chart], texel_count: usize) {
    stats.occupancy = stats.baked_texels as f64 / texel_count as f64;
    let area: f64 = charts
        .iter()
        .map(|c| {
            0.5 * f64::from(
                (c.corners[1] - c.corners[0])
                    .perp_dot(c.corners[2] - c.corners[0])
                    .abs(),
            )
        })
        .sum();
    stats.triangle_coverage = area / texel_count as f64;
    stats.bytes = texel_count * 4;
}

/// Barycentric coordinates of `q` with respect to the flat triangle `c`
/// (negative outside it).
fn planar_bary(c: &[Vec2; 3], q: Vec2) -> Vec3 {
    let d = (c[1] - c[0]).perp_dot(c[2] - c[0]);
    let w1 = (q - c[0]).perp_dot(c[2] - c[0]) / d;
    let w2 = (c[1] - c[0]).perp_dot(q - c[0]) / d;
    Vec3::new(1.0 - w1 - w2, w1, w2)
}

/// Distance in texels from barycentric point `bary` of triangle `t` to the
/// triangle's nearest edge, at the atlas density (for seam measurements).
pub fn texels_to_edge(atlas: &Atlas, corners: [Vec3; 3], bary: Vec3) -> f32 {
    let area2 = (corners[1] - corners[0])
        .cross(corners[2] - corners[0])
        .length();
    (0..3)
        .map(|i| {
            // Edge opposite corner i; its altitude is 2·area / |edge|.
            let e = (corners[(i + 2) % 3] - corners[(i + 1) % 3]).length();
            bary[i] * area2 / e * atlas.texel_density
        })
        .fold(f32::INFINITY, f32::min)
}
