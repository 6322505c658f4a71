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
//! Charts: at density ρ, the triangle's 2D bounding box `w × h` (scene
//! units) becomes a rectangle of `(⌈wρ⌉ + 2g) × (⌈hρ⌉ + 2g)` texels, the
//! triangle placed `g` texels in from its lower-left corner (g = gutter ≥ 1).
//! A bilinear tap at texel coordinate u reads the texels whose centres lie
//! within one texel of u, so with g ≥ 1 every tap of a point inside the
//! triangle stays inside its own rectangle; the bake fills every texel of
//! the rectangle, those outside the triangle with the normal at the closest
//! point of the triangle (edge clamping), so a neighbour's texels never
//! bleed in and no seam shows (the paper's Figure 1 shows what does).
//!
//! Packing: rectangles sorted by height (then width, then index) are placed
//! in shelves, left to right, bottom to top, page after page. Pages are
//! `page_size²` texels (≤ 8192, default 4096), at most 2048 layers (wgpu's
//! default `max_texture_dimension_2d` and `max_texture_array_layers`).
//!
//! Texels: `texels[(layer · P + y) · P + x]` (P = page size), one `u32` per
//! texel in `Rgba8Snorm` byte order: x, y, z of the unit normal as
//! `round(127 · c)`, alpha 127 for baked texels and 0 for unused ones.
//! Per triangle: `triangle_layers[t]` and `corner_uvs[t][i]`, the corner's
//! texel coordinate divided by P (normalised, the sampler's convention:
//! texel (x, y) has its centre at ((x + ½)/P, (y + ½)/P)).

use glam::{Vec2, Vec3};

use crate::error::{ApoError, Result};
use crate::surface::Surface;

/// Largest page side (wgpu's default `max_texture_dimension_2d`).
pub const MAX_PAGE_SIZE: u32 = 8192;
/// Most layers (wgpu's default `max_texture_array_layers`).
pub const MAX_LAYERS: u32 = 2048;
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
pub struct Chart {
    /// Page.
    pub layer: u32,
    /// Lower-left texel of the rectangle.
    pub x: u32,
    /// Lower-left texel of the rectangle.
    pub y: u32,
    /// Width in texels.
    pub w: u32,
    /// Height in texels.
    pub h: u32,
    /// Corner positions in page texel coordinates.
    pub corners: [Vec2; 3],
}

/// Flat (isometric) 2D corners of each triangle, bounding box at the origin.
pub(crate) fn embed(surface: &Surface) -> Vec<[Vec2; 3]> {
    (0..surface.triangles.len())
        .map(|t| {
            let p = surface.corners(t);
            let len = |k: usize| (p[(k + 1) % 3] - p[k]).length();
            let k = (0..3)
                .max_by(|&a, &b| len(a).total_cmp(&len(b)))
                .unwrap_or(0);
            let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let l = (b - a).length();
            let x = (b - a) / l;
            let cx = (c - a).dot(x);
            let cy = (c - a).cross(x).length();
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

/// Shelf-packs the charts at density `rho`; `None` if a chart exceeds a page
/// or more than [`MAX_LAYERS`] pages are needed.
pub(crate) fn pack(
    flat: &[[Vec2; 3]],
    rho: f32,
    page: u32,
    gutter: u32,
) -> Option<(Vec<Chart>, u32)> {
    let sizes: Vec<(u32, u32)> = flat
        .iter()
        .map(|f| {
            let e = extent(f) * rho;
            (
                e.x.ceil() as u32 + 2 * gutter,
                e.y.ceil() as u32 + 2 * gutter,
            )
        })
        .collect();
    if sizes.iter().any(|&(w, h)| w > page || h > page) {
        return None;
    }
    let mut order: Vec<usize> = (0..flat.len()).collect();
    order.sort_unstable_by_key(|&i| {
        (
            std::cmp::Reverse(sizes[i].1),
            std::cmp::Reverse(sizes[i].0),
            i,
        )
    });
    let mut charts = vec![
        Chart {
            layer: 0,
            x: 0,
            y: 0,
            w: 0,
            h: 0,
            corners: [Vec2::ZERO; 3]
        };
        flat.len()
    ];
    let (mut layer, mut x, mut y, mut row_h) = (0u32, 0u32, 0u32, 0u32);
    for i in order {
        let (w, h) = sizes[i];
        if x + w > page {
            x = 0;
            y += row_h;
            row_h = 0;
        }
        if y + h > page {
            layer += 1;
            if layer >= MAX_LAYERS {
                return None;
            }
            (x, y, row_h) = (0, 0, 0);
        }
        let origin = Vec2::new((x + gutter) as f32, (y + gutter) as f32);
        charts[i] = Chart {
            layer,
            x,
            y,
            w,
            h,
            corners: flat[i].map(|c| origin + c * rho),
        };
        x += w;
        row_h = row_h.max(h);
    }
    Some((charts, layer + 1))
}

/// The largest density whose packing fits `params` (bisection: packing is
/// monotone enough in ρ for 40 halvings to land within 1e-6 of the edge).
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
    let area: f64 = flat
        .iter()
        .map(|f| f64::from(extent(f).x * extent(f).y))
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
        for (i, a) in charts.iter().enumerate() {
            assert!(a.x + a.w <= 64 && a.y + a.h <= 64);
            for b in &charts[i + 1..] {
                let apart = a.layer != b.layer
                    || a.x + a.w <= b.x
                    || b.x + b.w <= a.x
                    || a.y + a.h <= b.y
                    || b.y + b.h <= a.y;
                assert!(apart, "{a:?} overlaps {b:?}");
            }
            for c in a.corners {
                // The triangle keeps the gutter's distance from its rectangle's border.
                assert!(c.x >= (a.x + 1) as f32 - 1e-4 && c.x <= (a.x + a.w - 1) as f32 + 1e-4);
                assert!(c.y >= (a.y + 1) as f32 - 1e-4 && c.y <= (a.y + a.h - 1) as f32 + 1e-4);
            }
        }
        assert!(pack(&flat, 1000.0, 64, 1).is_none());
    }
}
