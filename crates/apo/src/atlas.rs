//! The triangle-packed normal atlas: every simplified triangle gets its own
//! rigid (isometric, shear-free) image in a layer of a 2D array texture of
//! object-space normals (Pacanowski et al. 2008, §4 and Figure 1).
//!
//! Embedding: triangle (P0, P1, P2) is laid flat with its longest edge
//! P_k → P_{k+1} on the x axis: `A = (0, 0)`, `B = (L, 0)`,
//! `C = ((P_{k+2} − P_k)·x̂, |(P_{k+2} − P_k) × x̂|)`, `x̂ = (P_{k+1} − P_k)/L`.
//! Lengths and angles are kept exactly, so one texel covers the same area
//! everywhere: texel density ρ (texels per scene unit) is uniform over the
//! mesh, chosen as the largest ρ whose packing fits the memory budget.
//!
//! Gutters: a bilinear tap at a point q reads the texels whose centres lie
//! within one texel of q on each axis, so a triangle needs every texel whose
//! centre is within Chebyshev distance g of it (g = gutter ≥ 1): the texels
//! it *owns* ([`texel_owned`]). Triangles are placed at Chebyshev distance
//! ≥ 2g + 0.05 texels from each other, so owned sets never overlap; the
//! bake fills every owned texel, those outside the triangle from the
//! triangle's own normal field extended (see [`crate::atlas_bake`]), so a
//! neighbour's texels never bleed in and no seam shows (the paper's
//! Figure 1 shows what does).
//!
//! Packing: triangles, sorted by height (then width, then index), go into
//! shelves left to right, bottom to top, page after page, alternately
//! upright (longest edge on the shelf's floor, apex mirrored into the left
//! half — a reflection is as rigid as a rotation) and rotated by 180°
//! (longest edge on the shelf's ceiling), each slid left until it is 2g +
//! 0.05 texels from its last three predecessors (the exact shift of two
//! convex polygons) and clear of the bounding boxes of the
//! older ones. Interlocked, two triangles fill about the rectangle one
//! would take alone in box packing. Pages are `page_size²` texels (≤ 8192,
//! default 4096), at most 256 layers (wgpu's default
//! `max_texture_dimension_2d` and `max_texture_array_layers`).
//!
//! Texels: `texels[(layer · P + y) · P + x]` (P = page size), one `u32` per
//! texel in `Rgba8Snorm` byte order: x, y, z of the unit normal as
//! `round(127 · c)`, alpha 127 for owned (baked) texels and 0 for unused ones.
//! Per triangle: `triangle_layers[t]` and `corner_uvs[t][i]`, the corner's
//! texel coordinate divided by P (normalised, the sampler's convention:
//! texel (x, y) has its centre at ((x + ½)/P, (y + ½)/P)).

use glam::{Vec2, Vec3};

use crate::error::{ApoError, Result};
use crate::surface::{FlatFrame, Surface};

/// Largest page side (wgpu's default `max_texture_dimension_2d`).
pub const MAX_PAGE_SIZE: u32 = 8192;
/// Most layers (wgpu 30's default `max_texture_array_layers`, 256: an atlas
/// must upload on any device without asking for higher limits).
pub const MAX_LAYERS: u32 = 256;
/// Bytes per texel (`Rgba8Snorm`).
pub const BYTES_PER_TEXEL: u64 = 4;

/// Atlas parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtlasParams {
    /// Most bytes the pages may take (whole pages: layers · P² · 4).
    pub budget_bytes: u64,
    /// Page side P in texels (16..=8192).
    pub page_size: u32,
    /// Gutter g in texels around each triangle (≥ 1 for bilinear filtering).
    pub gutter: u32,
    /// Reject simplified meshes with edges on more than two triangles.
    /// Off by default: meshoptimizer's output has a few (the 5K statue has
    /// an edge on four triangles), and neither structure needs manifold
    /// input — the atlas charts triangles one by one, the APO samples them.
    pub reject_non_manifold: bool,
    /// The build fails when fewer than this fraction of texels find the
    /// full surface (or an APO leaf).
    pub min_coverage: f32,
}

impl Default for AtlasParams {
    fn default() -> Self {
        AtlasParams {
            budget_bytes: 64 << 20,
            page_size: 4096,
            gutter: 1,
            reject_non_manifold: false,
            min_coverage: 0.5,
        }
    }
}

/// The atlas (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct Atlas {
    /// Page side P in texels.
    pub page_size: u32,
    /// Number of pages (array layers).
    pub layers: u32,
    /// Texels per scene unit.
    pub texel_density: f32,
    /// Gutter in texels.
    pub gutter: u32,
    /// Normalised texel coordinates of each triangle's corners.
    pub corner_uvs: Vec<[[f32; 2]; 3]>,
    /// Page of each triangle.
    pub triangle_layers: Vec<u32>,
    /// `layers · P²` texels (module doc).
    pub texels: Vec<u32>,
}

/// One triangle's place in the atlas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Chart {
    /// Page.
    pub layer: u32,
    /// Lower-left texel of the bounding box of the owned texels.
    pub x: u32,
    /// Lower-left texel of the bounding box of the owned texels.
    pub y: u32,
    /// Width of the box in texels.
    pub w: u32,
    /// Height of the box in texels.
    pub h: u32,
    /// Corner positions in page texel coordinates.
    pub corners: [Vec2; 3],
}

/// Flat (isometric) 2D corners of each triangle, bounding box at the origin.
pub(crate) fn embed(surface: &Surface) -> Vec<[Vec2; 3]> {
    (0..surface.triangles.len())
        .map(|t| {
            let FlatFrame { k, l, cx, cy } = FlatFrame::new(surface.corners(t));
            let flat = [Vec2::ZERO, Vec2::new(l, 0.0), Vec2::new(cx, cy)];
            let min_x = cx.min(0.0);
            let mut out = [Vec2::ZERO; 3];
            for (i, f) in flat.into_iter().enumerate() {
                out[(k + i) % 3] = f - Vec2::new(min_x, 0.0);
            }
            out
        })
        .collect()
}

fn extent(flat: &[Vec2; 3]) -> Vec2 {
    flat[0].max(flat[1]).max(flat[2])
}

/// Chebyshev separation that keeps two triangles' gutter texels apart:
/// texel centres within `g` of one triangle are at least ε farther than `g`
/// from every other.
fn separation(gutter: u32) -> f32 {
    2.0 * gutter as f32 + 0.05
}

/// x range of triangle `t` at height `y` (`None` when the line misses it).
fn span_at(t: &[Vec2; 3], y: f32) -> Option<(f32, f32)> {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for k in 0..3 {
        let (p, q) = (t[k], t[(k + 1) % 3]);
        if (p.y - y) * (q.y - y) > 0.0 {
            continue;
        }
        if p.y == q.y {
            lo = lo.min(p.x.min(q.x));
            hi = hi.max(p.x.max(q.x));
        } else {
            let x = p.x + (y - p.y) / (q.y - p.y) * (q.x - p.x);
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

fn y_range(t: &[Vec2; 3]) -> (f32, f32) {
    (
        t[0].y.min(t[1].y).min(t[2].y),
        t[0].y.max(t[1].y).max(t[2].y),
    )
}

/// The smallest x shift of `b` that puts it at Chebyshev distance ≥ `d`
/// to the right of `a` (−∞ when their heights never come within `d`).
/// The right edge of `a ⊕ square(d)` is concave in y and the left edge of
/// `b` convex, so their difference is concave and piecewise linear: its
/// maximum lies at a vertex height of either (±d for `a`) or at an end of
/// the common range.
fn min_shift(a: &[Vec2; 3], b: &[Vec2; 3], d: f32) -> f32 {
    let (a0, a1) = y_range(a);
    let (b0, b1) = y_range(b);
    let (lo, hi) = ((a0 - d).max(b0), (a1 + d).min(b1));
    if lo > hi {
        return f32::NEG_INFINITY;
    }
    // Right edge of a ⊕ square(d) at y: d + the largest x of `a` within y ± d.
    let right = |y: f32| {
        let (y0, y1) = ((y - d).max(a0), (y + d).min(a1));
        let mut best = f32::NEG_INFINITY;
        let mut probe = |yy: f32| {
            if let Some((_, x)) = span_at(a, yy) {
                best = best.max(x);
            }
        };
        probe(y0);
        probe(y1);
        for v in a {
            if v.y >= y0 && v.y <= y1 {
                probe(v.y);
            }
        }
        best + d
    };
    let ys = [
        lo,
        hi,
        a[0].y - d,
        a[0].y + d,
        a[1].y - d,
        a[1].y + d,
        a[2].y - d,
        a[2].y + d,
        b[0].y,
        b[1].y,
        b[2].y,
    ];
    ys.into_iter()
        .filter(|&y| y >= lo && y <= hi)
        .filter_map(|y| Some(right(y) - span_at(b, y)?.0))
        .fold(f32::NEG_INFINITY, f32::max)
}

/// True when texel (x, y) — centre (x + ½, y + ½) — lies within Chebyshev
/// distance `g` (+ half the separation slack) of triangle `c`: the texels a
/// bilinear tap inside the triangle can read, which its bake fills. A
/// separating-axis test of the square around the centre against the triangle.
pub fn texel_owned(c: &[Vec2; 3], x: u32, y: u32, gutter: u32) -> bool {
    let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let r = gutter as f32 + 0.02;
    let (lo, hi) = (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]));
    if q.x + r <= lo.x || q.x - r >= hi.x || q.y + r <= lo.y || q.y - r >= hi.y {
        return false;
    }
    for k in 0..3 {
        let e = c[(k + 1) % 3] - c[k];
        let n = Vec2::new(-e.y, e.x);
        let tri = [c[0].dot(n), c[1].dot(n), c[2].dot(n)];
        let (t0, t1) = (
            tri[0].min(tri[1]).min(tri[2]),
            tri[0].max(tri[1]).max(tri[2]),
        );
        let (qc, qr) = (q.dot(n), r * (n.x.abs() + n.y.abs()));
        if qc + qr <= t0 || qc - qr >= t1 {
            return false;
        }
    }
    true
}

/// Packs the triangles at density `rho` (module doc); `None` if one exceeds
/// a page or more than [`MAX_LAYERS`] pages are needed.
pub(crate) fn pack(
    flat: &[[Vec2; 3]],
    rho: f32,
    page: u32,
    gutter: u32,
) -> Option<(Vec<Chart>, u32)> {
    let g = gutter as f32;
    let pf = page as f32;
    let shapes = upright_shapes(flat, rho);
    if shapes.iter().any(|s| {
        let e = extent(s);
        e.x + 2.0 * g > pf || e.y + 2.0 * g > pf
    }) {
        return None;
    }
    let empty = Chart {
        layer: 0,
        x: 0,
        y: 0,
        w: 0,
        h: 0,
        corners: [Vec2::ZERO; 3],
    };
    let mut charts = vec![empty; flat.len()];
    let mut shelves = Shelves::new(g, separation(gutter), pf);
    for i in pack_order(&shapes) {
        let corners = shelves.place(shapes[i])?;
        charts[i] = chart_box(shelves.layer, corners, g, page);
    }
    Some((charts, shelves.layer + 1))
}

/// Upright shapes in texels at density `rho`, apex mirrored into the left half.
fn upright_shapes(flat: &[[Vec2; 3]], rho: f32) -> Vec<[Vec2; 3]> {
    flat.iter()
        .map(|f| {
            let s = f.map(|v| v * rho);
            let e = extent(&s);
            let apex = s.iter().map(|v| v.y).fold(0.0, f32::max);
            let apex_x = s.iter().find(|v| v.y == apex).map_or(0.0, |v| v.x);
            if apex_x > 0.5 * e.x {
                s.map(|v| Vec2::new(e.x - v.x, v.y))
            } else {
                s
            }
        })
        .collect()
}

/// Packing order: tallest first, then widest, then by index.
fn pack_order(shapes: &[[Vec2; 3]]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..shapes.len()).collect();
    order.sort_unstable_by(|&a, &b| {
        let (ea, eb) = (extent(&shapes[a]), extent(&shapes[b]));
        eb.y.total_cmp(&ea.y)
            .then(eb.x.total_cmp(&ea.x))
            .then(a.cmp(&b))
    });
    order
}

/// Shelf packer state: the open shelf (`shelf_h < 0` when none is open) on
/// page `layer` and the triangles already on it.
struct Shelves {
    layer: u32,
    y0: f32,
    shelf_h: f32,
    members: Vec<[Vec2; 3]>,
    older_right: f32,
    /// Gutter, separation and page size in texels.
    g: f32,
    d: f32,
    pf: f32,
}

impl Shelves {
    /// No shelf open yet on page 0.
    fn new(g: f32, d: f32, pf: f32) -> Self {
        Shelves {
            layer: 0,
            y0: 0.0,
            shelf_h: -1.0,
            members: Vec::new(),
            older_right: g,
            g,
            d,
            pf,
        }
    }

    /// Places `shape` on the open shelf or on one of the next two; `None`
    /// when it fits on none or more than [`MAX_LAYERS`] pages are needed.
    fn place(&mut self, shape: [Vec2; 3]) -> Option<[Vec2; 3]> {
        let (g, d, pf) = (self.g, self.d, self.pf);
        let e = extent(&shape);
        for _attempt in 0..3 {
            if self.shelf_h < 0.0 {
                self.open_shelf(e.y)?;
            }
            let y0 = self.y0;
            let inverted = self.members.len() % 2 == 1;
            let poly = if inverted {
                shape.map(|v| Vec2::new(e.x - v.x, y0 + g + self.shelf_h - v.y))
            } else {
                shape.map(|v| Vec2::new(v.x, y0 + g + v.y))
            };
            let n = self.members.len();
            let mut s = self.older_right;
            for m in &self.members[n.saturating_sub(3)..] {
                s = s.max(min_shift(m, &poly, d));
            }
            if s + e.x + g <= pf {
                let corners = poly.map(|v| v + Vec2::new(s, 0.0));
                self.push(corners);
                return Some(corners);
            }
            // Next shelf, `d` above this one's tallest triangle.
            self.y0 += self.shelf_h + d;
            self.shelf_h = -1.0;
        }
        None
    }

    /// Opens a shelf of height `h`, on a new page when this one is full;
    /// `None` past [`MAX_LAYERS`] pages.
    fn open_shelf(&mut self, h: f32) -> Option<()> {
        self.shelf_h = h;
        if self.y0 + self.shelf_h + 2.0 * self.g > self.pf {
            self.layer += 1;
            if self.layer >= MAX_LAYERS {
                return None;
            }
            self.y0 = 0.0;
        }
        self.members.clear();
        self.older_right = self.g;
        Some(())
    }

    /// Adds placed `corners` to the shelf; a triangle three back can no
    /// longer touch new ones, so its right edge becomes a floor for shifts.
    fn push(&mut self, corners: [Vec2; 3]) {
        if self.members.len() >= 3 {
            let old = self.members[self.members.len() - 3];
            self.older_right = self.older_right.max(extent(&old).x + self.d);
        }
        self.members.push(corners);
    }
}

/// Chart of `corners` on page `layer`: their texel box grown by the gutter,
/// clamped to the page.
fn chart_box(layer: u32, corners: [Vec2; 3], g: f32, page: u32) -> Chart {
    let (lo, hi) = (corners[0].min(corners[1]).min(corners[2]), extent(&corners));
    let x0 = (lo.x - g).floor().max(0.0) as u32;
    let y0b = (lo.y - g).floor().max(0.0) as u32;
    let x1 = ((hi.x + g).ceil() as u32).min(page);
    let y1 = ((hi.y + g).ceil() as u32).min(page);
    Chart {
        layer,
        x: x0,
        y: y0b,
        w: x1 - x0,
        h: y1 - y0b,
        corners,
    }
}

/// The largest density whose packing fits `params` (bisection: packing is
/// monotone enough in ρ; halving stops within 1e-4 of the largest density,
/// a 0.02% loss of texels, about 14 packings).
pub(crate) fn layout(surface: &Surface, params: &AtlasParams) -> Result<(Vec<Chart>, f32, u32)> {
    if !(16..=MAX_PAGE_SIZE).contains(&params.page_size) {
        return Err(ApoError::param(
            "page_size",
            params.page_size,
            "16..=8192 texels",
        ));
    }
    if params.gutter == 0 || params.gutter * 4 >= params.page_size {
        return Err(ApoError::param(
            "gutter",
            params.gutter,
            "1 or more texels, under a quarter page",
        ));
    }
    let page_bytes = u64::from(params.page_size).pow(2) * BYTES_PER_TEXEL;
    let max_layers = (params.budget_bytes / page_bytes).min(u64::from(MAX_LAYERS)) as u32;
    if max_layers == 0 {
        return Err(ApoError::AtlasDoesNotFit {
            reason: format!(
                "a budget of {} bytes is less than one {}² page ({page_bytes} bytes)",
                params.budget_bytes, params.page_size
            ),
        });
    }
    let flat = embed(surface);
    // Triangle (not bounding-box) area: interlocking can beat box packing.
    let area: f64 = flat
        .iter()
        .map(|f| 0.5 * f64::from(extent(f).x * extent(f).y))
        .sum();
    let longest = flat
        .iter()
        .map(extent)
        .fold(0.0f32, |m, e| m.max(e.x).max(e.y));
    let texels = f64::from(max_layers) * f64::from(params.page_size).powi(2);
    let hi0 = ((texels / area).sqrt() as f32)
        .min((params.page_size - 2 * params.gutter) as f32 / longest);
    let fits = |rho: f32| {
        pack(&flat, rho, params.page_size, params.gutter)
            .filter(|(_, layers)| *layers <= max_layers)
    };
    let (mut lo, mut hi) = (0.0f32, hi0);
    let mut best = None;
    for _ in 0..40 {
        if hi - lo <= 1e-4 * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        match fits(mid) {
            Some(p) => {
                lo = mid;
                best = Some(p);
            }
            None => hi = mid,
        }
    }
    match best {
        Some((charts, layers)) if lo > 0.0 => Ok((charts, lo, layers)),
        _ => Err(ApoError::AtlasDoesNotFit {
            reason: format!(
                "{} triangles do not fit in {max_layers} page(s) of {}² texels at any density (budget {} bytes)",
                flat.len(),
                params.page_size,
                params.budget_bytes
            ),
        }),
    }
}

/// Packs a unit normal as `Rgba8Snorm` with alpha 127.
pub fn encode_texel(n: Vec3) -> u32 {
    let q = |c: f32| ((c.clamp(-1.0, 1.0) * 127.0).round() as i8) as u8 as u32;
    q(n.x) | (q(n.y) << 8) | (q(n.z) << 16) | (127 << 24)
}

/// Unpacks an `Rgba8Snorm` texel to (x, y, z, alpha) in [−1, 1], as a GPU does.
pub fn decode_texel(w: u32) -> [f32; 4] {
    [0, 8, 16, 24].map(|s| (f32::from(((w >> s) & 0xff) as u8 as i8) / 127.0).max(-1.0))
}

impl Atlas {
    /// Bytes of the pages.
    pub fn bytes(&self) -> usize {
        self.texels.len() * BYTES_PER_TEXEL as usize
    }

    /// The texel at `(layer, x, y)` with clamp-to-edge addressing.
    fn fetch(&self, layer: u32, x: i64, y: i64) -> [f32; 4] {
        let p = i64::from(self.page_size);
        let (x, y) = (x.clamp(0, p - 1), y.clamp(0, p - 1));
        let i = (i64::from(layer) * p + y) * p + x;
        self.texels
            .get(i as usize)
            .map_or([0.0; 4], |&w| decode_texel(w))
    }

    /// Bilinear sample of page `layer` at normalised `uv`, as a GPU sampler
    /// with linear filtering and clamp-to-edge does (up to its 8-bit weights).
    pub fn sample(&self, layer: u32, uv: Vec2) -> Vec3 {
        let t = uv * self.page_size as f32 - Vec2::splat(0.5);
        let base = t.floor();
        let f = t - base;
        let (x, y) = (base.x as i64, base.y as i64);
        let mut acc = [0.0f32; 3];
        for (dx, dy, w) in [
            (0, 0, (1.0 - f.x) * (1.0 - f.y)),
            (1, 0, f.x * (1.0 - f.y)),
            (0, 1, (1.0 - f.x) * f.y),
            (1, 1, f.x * f.y),
        ] {
            let v = self.fetch(layer, x + dx, y + dy);
            for k in 0..3 {
                acc[k] += w * v[k];
            }
        }
        Vec3::from_array(acc).normalize_or(Vec3::Z)
    }

    /// The normal at barycentric `bary` of triangle `t`: the corner UVs
    /// interpolated (what the rasteriser does) and sampled bilinearly.
    /// `None` for a triangle index out of range.
    pub fn lookup(&self, t: usize, bary: Vec3) -> Option<Vec3> {
        let uv = self.corner_uvs.get(t)?;
        let layer = *self.triangle_layers.get(t)?;
        let uv =
            Vec2::from(uv[0]) * bary.x + Vec2::from(uv[1]) * bary.y + Vec2::from(uv[2]) * bary.z;
        Some(self.sample(layer, uv))
    }

    /// Checks sizes and ranges (used on load).
    pub fn validate(&self) -> std::result::Result<(), String> {
        if !(16..=MAX_PAGE_SIZE).contains(&self.page_size) {
            return Err(format!(
                "page size {} not in 16..={MAX_PAGE_SIZE}",
                self.page_size
            ));
        }
        if !(1..=MAX_LAYERS).contains(&self.layers) {
            return Err(format!("{} layers, not in 1..={MAX_LAYERS}", self.layers));
        }
        let expect = self.layers as usize * (self.page_size as usize).pow(2);
        if self.texels.len() != expect {
            return Err(format!("{} texels, expected {expect}", self.texels.len()));
        }
        if self.corner_uvs.len() != self.triangle_layers.len() {
            return Err("corner UV and layer counts differ".into());
        }
        if let Some(t) = self.triangle_layers.iter().position(|&l| l >= self.layers) {
            return Err(format!(
                "triangle {t} on layer {} of {}",
                self.triangle_layers[t], self.layers
            ));
        }
        if let Some(t) = self
            .corner_uvs
            .iter()
            .position(|c| c.iter().flatten().any(|v| !(0.0..=1.0).contains(v)))
        {
            return Err(format!("triangle {t}: corner UV outside [0, 1]"));
        }
        if !(self.texel_density > 0.0 && self.texel_density.is_finite()) {
            return Err(format!("texel density {}", self.texel_density));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Atlas {
        let p = 16u32;
        let texels = (0..p * p)
            .map(|i| {
                let (x, y) = (i % p, i / p);
                encode_texel(if (x + y) % 2 == 0 { Vec3::X } else { Vec3::Y })
            })
            .collect();
        Atlas {
            page_size: p,
            layers: 1,
            texel_density: 1.0,
            gutter: 1,
            corner_uvs: vec![[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]],
            triangle_layers: vec![0],
            texels,
        }
    }

    #[test]
    fn sampler_matches_gpu_bilinear() {
        let a = checker();
        a.validate().unwrap();
        let p = a.page_size as f32;
        // At a texel centre the sample is that texel.
        let n = a.sample(0, Vec2::new(3.5 / p, 5.5 / p));
        assert!(n.dot(Vec3::X) > 0.9999, "{n}");
        // Halfway between two texels: the normalised mean.
        let n = a.sample(0, Vec2::new(4.0 / p, 5.5 / p));
        assert!(n.dot(Vec3::new(1.0, 1.0, 0.0).normalize()) > 0.9999, "{n}");
        // Clamp to edge: below texel 0's centre reads texel 0 only.
        let n = a.sample(0, Vec2::new(0.1 / p, 0.1 / p));
        assert!(n.dot(Vec3::X) > 0.9999, "{n}");
        // (triangle, barycentric) interpolates the corner UVs first.
        let n = a
            .lookup(0, Vec3::new(1.0 - 3.5 / p - 5.5 / p, 3.5 / p, 5.5 / p))
            .unwrap();
        assert!(n.dot(Vec3::X) > 0.9999, "{n}");
        assert!(a.lookup(1, Vec3::X).is_none());
    }

    #[test]
    fn texel_round_trip() {
        for n in [
            Vec3::X,
            -Vec3::Y,
            Vec3::new(0.6, -0.8, 0.0),
            Vec3::splat(1.0).normalize(),
        ] {
            let d = decode_texel(encode_texel(n));
            let back = Vec3::new(d[0], d[1], d[2]).normalize();
            assert!(crate::measure::angle_deg(n, back) < 0.5 && d[3] == 1.0);
        }
    }

    #[test]
    fn charts_are_rigid_and_do_not_overlap() {
        let s = Surface {
            name: "fan".into(),
            positions: (0..12)
                .map(|i| {
                    let a = i as f32 * 0.5;
                    Vec3::new(a.cos(), a.sin() * 0.5, 0.3 * a)
                })
                .chain([Vec3::ZERO])
                .collect(),
            normals: vec![Vec3::Z; 13],
            triangles: (0..11).map(|i| [12, i, i + 1]).collect(),
        };
        let flat = embed(&s);
        for (t, f) in flat.iter().enumerate() {
            let c = s.corners(t);
            for k in 0..3 {
                let d3 = (c[(k + 1) % 3] - c[k]).length();
                let d2 = (f[(k + 1) % 3] - f[k]).length();
                assert!(
                    (d3 - d2).abs() < 1e-5,
                    "triangle {t} edge {k}: {d3} vs {d2}"
                );
            }
        }
        let (charts, layers) = pack(&flat, 10.0, 64, 1).unwrap();
        assert!(layers >= 1);
        let mut owner = vec![usize::MAX; layers as usize * 64 * 64];
        for (t, a) in charts.iter().enumerate() {
            // Rigid: the placed corners keep the flat (scaled) edge lengths.
            for k in 0..3 {
                let d = (a.corners[(k + 1) % 3] - a.corners[k]).length();
                let f = (flat[t][(k + 1) % 3] - flat[t][k]).length() * 10.0;
                assert!((d - f).abs() < 1e-3, "triangle {t}: {d} vs {f}");
            }
            for c in a.corners {
                assert!(c.min_element() >= 1.0 - 1e-4 && c.max_element() <= 63.0 + 1e-4);
            }
            let mut owned = 0;
            for y in 0..64 {
                for x in 0..64 {
                    if texel_owned(&a.corners, x, y, 1) {
                        assert!(x >= a.x && x < a.x + a.w && y >= a.y && y < a.y + a.h);
                        let o = &mut owner[(a.layer as usize * 64 + y as usize) * 64 + x as usize];
                        assert_eq!(*o, usize::MAX, "texel ({x}, {y}) owned by {} and {t}", *o);
                        *o = t;
                        owned += 1;
                    }
                }
            }
            assert!(owned > 0);
        }
        assert!(pack(&flat, 1000.0, 64, 1).is_none());
    }
}
