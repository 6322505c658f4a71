//! Gaps narrower than a grid cell: where a 3D grid's resolution, not its
//! lookup, limits the indirect light, measured by every bake.
//!
//! A surface point reads the grid vertices on its front side within a cell.
//! Where another surface faces it across a gap narrower than the cell, no
//! vertex lies between the two: the vertices it reads stand beyond the
//! other surface (rejected) or beside the gap, where they see more of the
//! facing surface than the point does. No interpolation can fix that; a
//! finer grid can. (The Cornell box at 8³: the tall box stands 0.28 m from
//! the red wall, cells are 0.30 m, and its face keeps a red cast of 1.08×
//! an independent path tracer's red/green ratio; 1.03× at 12³, 0.97× at
//! 16³.)
//!
//! Per 3D grid, over the triangles of the object that owns it:
//!
//! ```text
//! points   N = 4096 area-weighted points x (fixed seed), front normal n
//! gap      g = the distance along n to the first front face hit (∞: none
//!          within Σ c_a, or a back face: the point is inside something)
//! cell     h(n) = Σ_a |n · axis_a| · c_a   (c_a = extent_a / (res_a − 1)),
//!          the cell's depth along n
//! share    p̂ = #{g < h} / N, with the binomial 95% interval p̂ ± 1.96 √(p̂(1−p̂)/N)
//! halved   the share with cells half as large: #{g < h/2} / N
//! finer    k = h/g at the 1% quantile of g/h: resolution (res − 1)·k + 1
//!          brings the share under 1% (reported up to k = 4)
//! ```
//!
//! Rooms and boxes have a few such gaps that a finer grid closes; scans
//! have many (a dragon's scales and a statue's folds: 8–30% of the surface
//! at 16³), which no grid resolves: `halved` tells the two apart.
//!
//! Cost: N rays per 3D grid, milliseconds. Surfaces that read a grid
//! without owning it (props without a grid of their own) are not sampled.

use glam::Vec3;
use ivg_scene::{GridSpec, Scene};

use crate::sampling::Rng;
use crate::trace::{Tracer, offset_ray_origin};
use ivg_grid::grid::{GridKind, GridLayout};

/// Surface points sampled per grid.
pub const GAP_SAMPLES: usize = 4096;

/// The share of surface a finer grid is asked to bring narrow gaps under.
pub const GAP_SHARE_GOAL: f64 = 0.01;

/// The largest refinement factor a suggestion may name.
pub const MAX_REFINEMENT: f32 = 4.0;

/// What a bake found for one 3D grid: the share of its object's surface
/// that faces another surface across a gap narrower than a cell
/// ([`BakeReport::gaps`](crate::BakeReport::gaps)).
#[derive(Clone, Debug, PartialEq)]
pub struct GapReport {
    /// The object that owns the grid.
    pub object: String,
    /// The grid's vertices per axis.
    pub resolution: [u32; 3],
    /// Points sampled on the object's surface.
    pub samples: usize,
    /// Share of the surface facing another surface nearer than a cell.
    pub share: f64,
    /// Its binomial 95% interval.
    pub interval: [f64; 2],
    /// The share with cells half as large.
    pub halved: f64,
    /// The narrowest gap found relative to the cell's depth along the
    /// normal (`g / h`), if any gap was narrower than a cell.
    pub narrowest: Option<f32>,
    /// What brings the share under [`GAP_SHARE_GOAL`].
    pub finer: Refinement,
}

/// What it takes to bring a grid's narrow gaps under [`GAP_SHARE_GOAL`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refinement {
    /// Nothing: the share is already under it.
    None,
    /// This resolution (cells at most [`MAX_REFINEMENT`]× finer).
    Resolution([u32; 3]),
    /// Cells this many times finer, more than [`MAX_REFINEMENT`]: detail
    /// (a scan's folds) that no grid resolves.
    Beyond(f32),
}

impl std::fmt::Display for GapReport {
    /// One line, e.g. "grid `box` (8×8×8): 2.7% [2.2, 3.2] of the surface
    /// faces another surface nearer than one cell (0.1% with cells half as
    /// large); 10×10×10 would bring that under 1%".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y, z] = self.resolution;
        write!(
            f,
            "grid `{}` ({x}×{y}×{z}): {:.1}% [{:.1}, {:.1}] of the surface faces another \
             surface nearer than one cell",
            self.object,
            100.0 * self.share,
            100.0 * self.interval[0],
            100.0 * self.interval[1]
        )?;
        if self.share > 0.0 {
            write!(f, " ({:.1}% with cells half as large)", 100.0 * self.halved)?;
        }
        match self.finer {
            Refinement::None => Ok(()),
            Refinement::Resolution([x, y, z]) => write!(
                f,
                "; {x}×{y}×{z} would bring that under {:.0}%",
                100.0 * GAP_SHARE_GOAL
            ),
            Refinement::Beyond(k) => write!(
                f,
                "; under {:.0}% needs cells {k:.0}× finer: detail no grid resolves",
                100.0 * GAP_SHARE_GOAL
            ),
        }
    }
}

/// The narrow gaps of every 3D grid of `scene` (`layouts` in the order of
/// [`crate::grid_layouts`], one per object with a grid).
pub(crate) fn narrow_gaps<'a>(
    scene: &Scene,
    tracer: &Tracer,
    layouts: impl IntoIterator<Item = &'a GridLayout>,
) -> Vec<GapReport> {
    let mut by_object = vec![Vec::new(); scene.objects.len()];
    for (g, prim) in tracer.prims().iter().enumerate() {
        if let Some(list) = by_object.get_mut(prim.object as usize) {
            list.push(g as u32);
        }
    }
    let owners = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.grid.is_some())
        .map(|(i, o)| (i, matches!(o.grid, Some(GridSpec::Volume { .. }))));
    owners
        .zip(layouts)
        .filter(|((_, volume), l)| *volume && l.kind == GridKind::Volume)
        .filter_map(|((object, _), layout)| {
            let triangles = AreaTable::new(tracer, &by_object[object])?;
            Some(grid_gaps(tracer, &triangles, layout, object as u64))
        })
        .collect()
}

/// [`narrow_gaps`] for the grid `layout` read by `triangles`.
fn grid_gaps(tracer: &Tracer, triangles: &AreaTable, layout: &GridLayout, seed: u64) -> GapReport {
    let cell = cell_edges(layout);
    let reach = cell.iter().sum::<f32>();
    let mut rng = Rng::new(0x6a95 ^ seed);
    let mut ratios: Vec<f32> = (0..GAP_SAMPLES)
        .map(|_| {
            let (g, p, n) = triangles.sample(tracer, &mut rng);
            let depth: f32 = (0..3).map(|a| n.dot(layout.basis[a]).abs() * cell[a]).sum();
            gap(tracer, g, p, n, reach) / depth.max(f32::MIN_POSITIVE)
        })
        .collect();
    ratios.sort_by(f32::total_cmp);
    let below = |x: f32| ratios.partition_point(|&r| r < x) as f64 / GAP_SAMPLES as f64;
    let share = below(1.0);
    let half = 1.96 * (share * (1.0 - share) / GAP_SAMPLES as f64).sqrt();
    GapReport {
        object: layout.object.clone(),
        resolution: layout.resolution,
        samples: GAP_SAMPLES,
        share,
        interval: [(share - half).max(0.0), (share + half).min(1.0)],
        halved: below(0.5),
        narrowest: (share > 0.0).then(|| ratios[0]),
        finer: finer_resolution(&ratios, layout.resolution),
    }
}

/// The cell's edge along each of the grid's axes (0 along an axis with a
/// single vertex).
fn cell_edges(layout: &GridLayout) -> [f32; 3] {
    std::array::from_fn(|a| {
        let n = layout.resolution[a];
        if n > 1 {
            layout.extent[a] / (n - 1) as f32
        } else {
            0.0
        }
    })
}

/// The distance along the front normal `n` from point `p` of global
/// triangle `g` to the first surface facing back at it, within `reach`
/// (infinite: none, or the first hit is a back face).
fn gap(tracer: &Tracer, g: u32, p: Vec3, n: Vec3, reach: f32) -> f32 {
    match tracer.closest_hit_from(offset_ray_origin(p, n), n, reach, Some(g)) {
        Some(hit) if hit.front => hit.t,
        _ => f32::INFINITY,
    }
}

/// What brings the share of ratios `g/h < 1` under [`GAP_SHARE_GOAL`] when
/// every cell shrinks by the same factor (sorted `ratios`).
fn finer_resolution(ratios: &[f32], resolution: [u32; 3]) -> Refinement {
    let quantile = ratios[((GAP_SHARE_GOAL * ratios.len() as f64) as usize).min(ratios.len() - 1)];
    if quantile >= 1.0 {
        return Refinement::None;
    }
    let k = 1.0 / quantile.max(1e-6);
    if k > MAX_REFINEMENT {
        return Refinement::Beyond(k);
    }
    Refinement::Resolution(resolution.map(|n| {
        if n > 1 {
            ((n - 1) as f32 * k).ceil() as u32 + 1
        } else {
            n
        }
    }))
}

/// An object's triangles with a cumulative area table, for area-weighted
/// points.
struct AreaTable {
    globals: Vec<u32>,
    cumulative: Vec<f64>,
}

impl AreaTable {
    /// The triangles `globals` (global ids) with non-zero area (`None`:
    /// none).
    fn new(tracer: &Tracer, globals: &[u32]) -> Option<AreaTable> {
        let mut kept = Vec::new();
        let mut cumulative = Vec::new();
        let mut total = 0.0f64;
        for &g in globals {
            let [a, b, c] = tracer.corners(g);
            let area = 0.5 * f64::from((b - a).cross(c - a).length());
            if area > 0.0 && area.is_finite() {
                total += area;
                kept.push(g);
                cumulative.push(total);
            }
        }
        (total > 0.0).then_some(AreaTable {
            globals: kept,
            cumulative,
        })
    }

    /// A uniform point on the triangles: its global id, position and unit
    /// front normal.
    fn sample(&self, tracer: &Tracer, rng: &mut Rng) -> (u32, Vec3, Vec3) {
        let total = self.cumulative.last().copied().unwrap_or(0.0);
        let x = f64::from(rng.next_f32()) * total;
        let i = self
            .cumulative
            .partition_point(|&c| c <= x)
            .min(self.globals.len() - 1);
        let g = self.globals[i];
        let [a, b, c] = tracer.corners(g);
        let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        let p = a + (b - a) * u + (c - a) * v;
        let n = (b - a).cross(c - a).normalize_or(Vec3::Y);
        (g, p, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::PrimRef;

    /// Two unit squares facing each other across `gap` along y (object 0),
    /// the lower facing up and the upper facing down.
    fn facing_squares(gap: f32) -> Tracer {
        let quad = |y: f32, up: bool| {
            let [a, b, c, d] = [
                Vec3::new(0.0, y, 0.0),
                Vec3::new(1.0, y, 0.0),
                Vec3::new(1.0, y, 1.0),
                Vec3::new(0.0, y, 1.0),
            ];
            if up {
                [[a, d, c], [a, c, b]]
            } else {
                [[a, b, c], [a, c, d]]
            }
        };
        let corners: Vec<[Vec3; 3]> = quad(0.0, true)
            .into_iter()
            .chain(quad(gap, false))
            .collect();
        let prims = (0..4)
            .map(|t| PrimRef {
                object: 0,
                triangle: t,
            })
            .collect();
        Tracer::from_triangles(corners, prims).unwrap()
    }

    fn gaps_of(tracer: &Tracer, layout: &GridLayout) -> GapReport {
        let all: Vec<u32> = (0..tracer.triangle_count() as u32).collect();
        grid_gaps(tracer, &AreaTable::new(tracer, &all).unwrap(), layout, 1)
    }

    fn layout(resolution: u32, extent: f32) -> GridLayout {
        GridLayout {
            object: "squares".into(),
            kind: GridKind::Volume,
            resolution: [resolution; 3],
            origin: Vec3::ZERO,
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent: Vec3::splat(extent),
            offset: 0.0,
        }
    }

    #[test]
    fn a_gap_narrower_than_a_cell_is_found_and_a_finer_grid_named() {
        let tracer = facing_squares(0.25);
        // Cells of 0.3 (5 vertices over 1.2): every point faces the other
        // square 0.25 away.
        let coarse = gaps_of(&tracer, &layout(5, 1.2));
        assert_eq!((coarse.share, coarse.halved), (1.0, 0.0), "{coarse}");
        let ratio = coarse.narrowest.unwrap();
        assert!((ratio - 0.25 / 0.3).abs() < 1e-3, "{ratio}");
        // (5 − 1)·1.2 rounded up, plus one.
        assert_eq!(coarse.finer, Refinement::Resolution([6, 6, 6]), "{coarse}");
        assert!(
            coarse
                .to_string()
                .contains("6×6×6 would bring that under 1%")
        );
        // Cells of 0.2: the gap holds a vertex layer.
        let fine = gaps_of(&tracer, &layout(7, 1.2));
        assert_eq!(
            (fine.share, fine.finer, fine.narrowest),
            (0.0, Refinement::None, None)
        );
    }

    #[test]
    fn facing_away_is_no_gap_and_a_hairline_gap_asks_for_more_than_the_cap() {
        // Both squares face down: the upper one sees the lower one's back
        // (a point inside something), the lower one sees nothing.
        let quad_down = |y: f32| {
            let [a, b, c, d] = [
                Vec3::new(0.0, y, 0.0),
                Vec3::new(1.0, y, 0.0),
                Vec3::new(1.0, y, 1.0),
                Vec3::new(0.0, y, 1.0),
            ];
            [[a, b, c], [a, c, d]]
        };
        let corners: Vec<[Vec3; 3]> = quad_down(0.0).into_iter().chain(quad_down(0.25)).collect();
        let prims = (0..4)
            .map(|t| PrimRef {
                object: 0,
                triangle: t,
            })
            .collect();
        let away = Tracer::from_triangles(corners, prims).unwrap();
        let r = gaps_of(&away, &layout(5, 1.2));
        assert_eq!(r.share, 0.0, "{r}");
        // Surfaces 20× closer than a cell need more refinement than named.
        let tight = gaps_of(&facing_squares(0.015), &layout(5, 1.2));
        assert!(
            matches!(tight.finer, Refinement::Beyond(k) if (k - 20.0).abs() < 0.1),
            "{tight}"
        );
    }
}
