//! Reconstruction bases: how a grid vertex's stored numbers become the
//! irradiance `E(n) = ∫ L(ω) max(0, n·ω) dω` at a shading normal `n`.
//!
//! One bake pass estimates two data sets per vertex from the same sphere
//! samples `(ω_i, L_i)`, `i < N`, uniform on the sphere (`ivg_bake`'s bake):
//!
//! ```text
//! paper  I_δ,c  ≈ (4π/N) Σ_i L_c,i ω_i [ω_i·δ > 0]      54 floats, index (d·3 + c)·3 + e
//! SH L2  c_k,c  ≈ (4π/N) Σ_i L_c,i Y_k(ω_i)             27 floats, index k·3 + c
//! ```
//!
//! with the real spherical harmonics `Y_k`, `k = l² + l + m` for `l ≤ 2`:
//!
//! ```text
//! Y_0 = 1/(2√π)
//! Y_1, Y_2, Y_3 = √(3/4π) · (y, z, x)
//! Y_4, Y_5, Y_7 = ½√(15/π) · (xy, yz, xz)
//! Y_6 = ¼√(5/π) · (3z² − 1)          Y_8 = ¼√(15/π) · (x² − y²)
//! ```
//!
//! Each [`Basis`] maps those to its per-vertex *coefficients* (linear maps,
//! so they commute with the grid's trilinear interpolation) and reconstructs:
//!
//! - [`Basis::Paper`] (54 coefficients, the paper's formula (2)):
//!   `E_c = max(0, Σ_a n_a² (I_{s_a·a,c} · n))`, `s_a = sign(n_a)`. For uniform
//!   radiance `L` it gives `πL Σ_a |n_a|³` (exact only on the axes, 42% low at
//!   body diagonals): kept so the paper's tables stay reproducible.
//! - [`Basis::AmbientCube`] (18, Valve's and Bevy's layout): the hemisphere
//!   irradiances `E(±a) = I_{±a} · (±a)`, index `d·3 + c`, blended
//!   `E = Σ_a n_a² E(s_a·a)`; exact for uniform radiance.
//! - [`Basis::ShL1`] (12: `c_0..c_3`) and [`Basis::ShL2`] (27): irradiance
//!   through the clamped-cosine convolution (Ramamoorthi & Hanrahan 2001),
//!   `E_c = max(0, Σ_k Â_l c_k,c Y_k(n))` with `Â_0 = π`, `Â_1 = 2π/3`,
//!   `Â_2 = π/4`; exact for radiance of degree ≤ 1 (uniform, or light from
//!   one hemisphere only).
//! - [`Basis::ShL2Windowed`] (27): the same with bands 1 and 2 scaled by
//!   `w_1 =` [`WINDOW_L1`], `w_2 =` [`WINDOW_L2`] (deringing, Sloan, "Stupid
//!   Spherical Harmonics (SH) Tricks", 2008). Without a window a point source
//!   gives `E(θ)/Φ = ¼ + ½cos θ + (5/32)(3cos²θ − 1)`, negative (−0.04) near
//!   `cos θ = −8/15`; the window is the pair that makes a point source's
//!   response non-negative at every angle while keeping its mean squared
//!   error over the sphere smallest (a numeric search). Irradiance is linear
//!   and rotation-equivariant in the radiance, and every non-negative radiance
//!   is a sum of point sources, so with it no non-negative radiance gives
//!   negative irradiance anywhere — at the price of blur (the clamp of
//!   [`Basis::ShL2`] is the cheaper answer; the measurement decides).
//! - [`Basis::PaperFit`] (27 coefficients from the 54 stored paper values):
//!   the SH L2 radiance whose hemisphere vectors best match the paper's data
//!   in least squares, `c = (MᵀM)⁻¹Mᵀ b` per colour with
//!   `M_(d,e),k = ∫_{ω·δ_d>0} Y_k(ω) ω_e dω` (18 × 9, rank 9, integrated
//!   exactly from monomial moments), then evaluated as [`Basis::ShL2`]. It
//!   needs no SH data, so grid files baked before SH existed gain accuracy
//!   without a re-bake; it is exact for any radiance of degree ≤ 2.

use std::f64::consts::PI as PI64;
use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

use glam::{DVec3, Vec3};

use crate::grid::{BakedGrid, FLOATS_PER_VERTEX, irradiance_index};

pub use crate::grid::{SH_COEFFICIENTS, SH_FLOATS};
/// The most coefficients any basis uses per vertex.
pub const MAX_COEFFICIENTS: usize = FLOATS_PER_VERTEX;

/// Band-1 window of [`Basis::ShL2Windowed`].
pub const WINDOW_L1: f32 = 0.858;
/// Band-2 window of [`Basis::ShL2Windowed`].
pub const WINDOW_L2: f32 = 0.908;

/// Clamped-cosine convolution factors `Â_l`, l = 0, 1, 2.
pub(crate) const A_HAT: [f32; 3] = [
    std::f32::consts::PI,
    2.0 * std::f32::consts::PI / 3.0,
    std::f32::consts::PI / 4.0,
];

const Y0: f64 = 0.282_094_791_773_878_14;
const Y1: f64 = 0.488_602_511_902_919_9;
const Y2: f64 = 1.092_548_430_592_079_2;
const Y20: f64 = 0.315_391_565_252_520_05;
const Y22: f64 = 0.546_274_215_296_039_6;

/// Band `l` of coefficient `k`.
const fn band(k: usize) -> usize {
    match k {
        0 => 0,
        1..=3 => 1,
        _ => 2,
    }
}

/// The nine real SH basis functions at the unit direction `d`.
pub(crate) fn sh9(d: DVec3) -> [f64; SH_COEFFICIENTS] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        Y0,
        Y1 * y,
        Y1 * z,
        Y1 * x,
        Y2 * x * y,
        Y2 * y * z,
        Y20 * (3.0 * z * z - 1.0),
        Y2 * x * z,
        Y22 * (x * x - y * y),
    ]
}

/// Adds one sample to an SH L2 sum: `sum[k·3 + c] += x_c Y_k(ω)`, where
/// `x = 4π L` (the bake divides by `N` at the end).
pub fn accumulate_sh(sum: &mut [f64; SH_FLOATS], x: DVec3, w: DVec3) {
    for (k, y) in sh9(w).iter().enumerate() {
        for c in 0..3 {
            sum[k * 3 + c] += x[c] * y;
        }
    }
}

/// How a grid vertex's data becomes irradiance (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Basis {
    /// The paper's six irradiance vectors and formula (2).
    Paper,
    /// Six hemisphere irradiances blended by `n_a²`.
    AmbientCube,
    /// Spherical harmonics, bands 0 and 1.
    ShL1,
    /// Spherical harmonics, bands 0 to 2.
    ShL2,
    /// SH L2 with a deringing window.
    ShL2Windowed,
    /// SH L2 fitted to the paper's 54 values.
    PaperFit,
    /// Surface bakes only ([`crate::surface`]): the irradiance vector of
    /// the hemisphere around the vertex normal `g`, `I_c = ∫_{ω·g>0} L_c ω dω`
    /// (9 coefficients, index `c·3 + e`), reconstructed `E_c = max(0, n·I_c)`:
    /// exact at `n = g` for any radiance, first-order for tilted normals.
    HemisphereVector,
}

/// A name that is not a basis.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown basis `{0}`: expected one of {names}", names = Basis::names())]
pub struct UnknownBasis(pub String);

impl Basis {
    /// Every grid basis, in the order reports list them ([`Basis::SURFACE`]
    /// adds the one only surface bakes store).
    pub const ALL: [Basis; 6] = [
        Basis::Paper,
        Basis::AmbientCube,
        Basis::ShL1,
        Basis::ShL2,
        Basis::ShL2Windowed,
        Basis::PaperFit,
    ];

    /// The basis the renderer uses unless told otherwise, for grids baked
    /// with format version 2. Chosen by measurement (the crate's `bases`
    /// example, against path-traced irradiance with the reference's noise
    /// removed): at random normals it has a third of the paper formula's
    /// error (Cornell box 7.0% vs 21.6%, Lucy room 5.0% vs 26.0%), on
    /// axis-aligned walls the same, on off-axis surfaces a half or less
    /// (Lucy room statue 16.9% vs 29.4%, Mediterranean room statues 13.7% vs
    /// 26.8%; at the instrument's body-diagonal probes there 12.8% vs 35.6%);
    /// `sh-l2` is as good at random normals but worse on near-axis faces
    /// next to a small bright light (Cornell box: 39% vs the paper's 25% on
    /// the rotated boxes' sides, where `paper-fit` gives 30%). 27
    /// coefficients on the GPU: 54 bytes per vertex at f16, half the paper's.
    pub const DEFAULT: Basis = Basis::PaperFit;

    /// The default basis for `grid`: [`Basis::DEFAULT`] for grids baked with
    /// format version 2 (they hold SH data), `paper` for grids read from
    /// version-1 files, which render as they always did (`paper-fit` works
    /// for them too, on request).
    pub fn default_for(grid: &BakedGrid) -> Basis {
        if grid.has_sh() {
            Basis::DEFAULT
        } else {
            Basis::Paper
        }
    }

    /// The bases a surface bake can store, the default first.
    pub const SURFACE: [Basis; 2] = [Basis::HemisphereVector, Basis::PaperFit];

    /// The name used in files, on the command line and in reports.
    pub const fn name(self) -> &'static str {
        match self {
            Basis::HemisphereVector => "hemisphere-vector",
            Basis::Paper => "paper",
            Basis::AmbientCube => "ambient-cube",
            Basis::ShL1 => "sh-l1",
            Basis::ShL2 => "sh-l2",
            Basis::ShL2Windowed => "sh-l2-windowed",
            Basis::PaperFit => "paper-fit",
        }
    }

    /// All names, comma-separated.
    pub fn names() -> String {
        Basis::ALL.map(Basis::name).join(", ")
    }

    /// Coefficients per vertex that the reconstruction reads (what the GPU
    /// stores: bytes per vertex are twice this at f16, four times at f32).
    pub const fn coefficients_per_vertex(self) -> usize {
        match self {
            Basis::Paper => FLOATS_PER_VERTEX,
            Basis::AmbientCube => 18,
            Basis::ShL1 => 12,
            Basis::HemisphereVector => 9,
            Basis::ShL2 | Basis::ShL2Windowed | Basis::PaperFit => SH_FLOATS,
        }
    }

    /// Whether it needs the baked SH data (grid files of format version 1
    /// have only the paper's 54 values).
    pub const fn needs_sh(self) -> bool {
        matches!(self, Basis::ShL1 | Basis::ShL2 | Basis::ShL2Windowed)
    }

    /// The vertex's coefficients for this basis from its paper values and
    /// (when baked) its SH values; `None` when the basis needs SH and there
    /// is none, and for [`Basis::HemisphereVector`], which no grid data
    /// gives (it needs the surface's normal). Linear in the inputs.
    pub fn coefficients(
        self,
        paper: &[f32; FLOATS_PER_VERTEX],
        sh: Option<&[f32; SH_FLOATS]>,
    ) -> Option<Vec<f32>> {
        Some(match self {
            Basis::Paper => paper.to_vec(),
            Basis::AmbientCube => (0..18)
                .map(|i| {
                    let (d, c) = (i / 3, i % 3);
                    let sign = if d % 2 == 0 { 1.0 } else { -1.0 };
                    sign * paper[irradiance_index(d, c, d / 2)]
                })
                .collect(),
            Basis::ShL1 => sh?[..12].to_vec(),
            Basis::ShL2 | Basis::ShL2Windowed => sh?.to_vec(),
            Basis::PaperFit => paper_fit(paper).to_vec(),
            Basis::HemisphereVector => return None,
        })
    }

    /// Irradiance per colour at the unit normal `n` from this basis's
    /// `coefficients` (as [`Basis::coefficients`] returns them, possibly
    /// interpolated), clamped at zero.
    pub fn irradiance(self, coefficients: &[f32], n: Vec3) -> Vec3 {
        let e = match self {
            Basis::Paper => paper_irradiance(coefficients, n),
            Basis::AmbientCube => ambient_cube_irradiance(coefficients, n),
            Basis::ShL1 => sh_irradiance(coefficients, 4, [1.0, 1.0], n),
            Basis::ShL2 | Basis::PaperFit => sh_irradiance(coefficients, 9, [1.0, 1.0], n),
            Basis::ShL2Windowed => sh_irradiance(coefficients, 9, [WINDOW_L1, WINDOW_L2], n),
            Basis::HemisphereVector => Vec3::from(std::array::from_fn(|c| {
                n.dot(Vec3::from_slice(&coefficients[3 * c..3 * c + 3]))
            })),
        };
        e.max(Vec3::ZERO)
    }
}

/// One line per basis: its name, coefficients and bytes per vertex at f16
/// and f32 (what the renderer uploads is the f16 figure).
pub fn describe_bases(bases: &[Basis]) -> String {
    let mut out = String::new();
    for b in bases {
        let k = b.coefficients_per_vertex();
        out += &format!(
            "basis {:15} {k:2} coefficients per vertex: {:3} B at f16, {:3} B at f32{}\n",
            b.name(),
            2 * k,
            4 * k,
            if *b == Basis::PaperFit {
                " (fitted from the paper's 54 stored values)"
            } else {
                ""
            }
        );
    }
    out
}

impl fmt::Display for Basis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Basis {
    type Err = UnknownBasis;

    fn from_str(s: &str) -> Result<Basis, UnknownBasis> {
        Basis::ALL
            .into_iter()
            .chain([Basis::HemisphereVector])
            .find(|b| b.name() == s)
            .ok_or_else(|| UnknownBasis(s.to_string()))
    }
}

fn paper_irradiance(f: &[f32], n: Vec3) -> Vec3 {
    let mut e = Vec3::ZERO;
    for a in 0..3 {
        let d = 2 * a + usize::from(n[a] < 0.0);
        let dot = |c: usize| {
            let at = irradiance_index(d, c, 0);
            Vec3::new(f[at], f[at + 1], f[at + 2]).dot(n)
        };
        e += Vec3::new(dot(0), dot(1), dot(2)) * (n[a] * n[a]);
    }
    e
}

fn ambient_cube_irradiance(f: &[f32], n: Vec3) -> Vec3 {
    let mut e = Vec3::ZERO;
    for a in 0..3 {
        let d = 2 * a + usize::from(n[a] < 0.0);
        e += Vec3::new(f[d * 3], f[d * 3 + 1], f[d * 3 + 2]) * (n[a] * n[a]);
    }
    e
}

fn sh_irradiance(f: &[f32], count: usize, window: [f32; 2], n: Vec3) -> Vec3 {
    let y = sh9(n.as_dvec3()).map(|v| v as f32);
    let scale = [A_HAT[0], A_HAT[1] * window[0], A_HAT[2] * window[1]];
    let mut e = Vec3::ZERO;
    for k in 0..count {
        let w = scale[band(k)] * y[k];
        e += Vec3::new(f[k * 3], f[k * 3 + 1], f[k * 3 + 2]) * w;
    }
    e
}

/// `Γ(h/2)` for a positive integer `h`.
fn gamma_half(h: u32) -> f64 {
    let (mut g, mut x) = if h.is_multiple_of(2) {
        (1.0, 1.0)
    } else {
        (PI64.sqrt(), 0.5)
    };
    while x + 0.5 < f64::from(h) / 2.0 {
        g *= x;
        x += 1.0;
    }
    g
}

/// `∫ x^a y^b z^c dω` over the hemisphere `s·ω_axis > 0`: zero when an
/// exponent off the axis is odd, else `s^(exponent on the axis) ·
/// Γ((a+1)/2)Γ((b+1)/2)Γ((c+1)/2) / Γ((a+b+c+3)/2)`.
fn hemisphere_moment(e: [u32; 3], axis: usize, sign: f64) -> f64 {
    if (0..3).any(|a| a != axis && e[a] % 2 == 1) {
        return 0.0;
    }
    let g = e.iter().map(|&k| gamma_half(k + 1)).product::<f64>()
        / gamma_half(e.iter().sum::<u32>() + 3);
    if e[axis] % 2 == 1 { sign * g } else { g }
}

/// `Y_k` as monomials `(coefficient, [a, b, c])` of `x^a y^b z^c`.
fn sh_monomials(k: usize) -> Vec<(f64, [u32; 3])> {
    match k {
        0 => vec![(Y0, [0, 0, 0])],
        1 => vec![(Y1, [0, 1, 0])],
        2 => vec![(Y1, [0, 0, 1])],
        3 => vec![(Y1, [1, 0, 0])],
        4 => vec![(Y2, [1, 1, 0])],
        5 => vec![(Y2, [0, 1, 1])],
        6 => vec![(3.0 * Y20, [0, 0, 2]), (-Y20, [0, 0, 0])],
        7 => vec![(Y2, [1, 0, 1])],
        _ => vec![(Y22, [2, 0, 0]), (-Y22, [0, 2, 0])],
    }
}

/// `M_(d·3+e),k = ∫_{ω·δ_d>0} Y_k(ω) ω_e dω`: the paper's functionals of each
/// SH basis function.
pub(crate) fn paper_of_sh() -> [[f64; SH_COEFFICIENTS]; 18] {
    let mut m = [[0.0; SH_COEFFICIENTS]; 18];
    for (row, out) in m.iter_mut().enumerate() {
        let (d, e) = (row / 3, row % 3);
        let (axis, sign) = (d / 2, if d % 2 == 0 { 1.0 } else { -1.0 });
        for (k, o) in out.iter_mut().enumerate() {
            *o = sh_monomials(k)
                .iter()
                .map(|&(c, mut p)| {
                    p[e] += 1;
                    c * hemisphere_moment(p, axis, sign)
                })
                .sum();
        }
    }
    m
}

/// `(MᵀM)⁻¹Mᵀ`, 9 × 18, computed once.
fn fit_matrix() -> &'static [[f64; 18]; SH_COEFFICIENTS] {
    static FIT: OnceLock<[[f64; 18]; SH_COEFFICIENTS]> = OnceLock::new();
    FIT.get_or_init(|| {
        let m = paper_of_sh();
        // Augmented [MᵀM | Mᵀ], reduced by Gauss–Jordan with partial pivoting.
        let mut a = [[0.0f64; SH_COEFFICIENTS + 18]; SH_COEFFICIENTS];
        for i in 0..SH_COEFFICIENTS {
            for j in 0..SH_COEFFICIENTS {
                a[i][j] = (0..18).map(|r| m[r][i] * m[r][j]).sum();
            }
            for r in 0..18 {
                a[i][SH_COEFFICIENTS + r] = m[r][i];
            }
        }
        for col in 0..SH_COEFFICIENTS {
            let pivot = (col..SH_COEFFICIENTS)
                .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
                .unwrap_or(col);
            a.swap(col, pivot);
            let p = a[col][col];
            debug_assert!(p.abs() > 1e-9, "MᵀM is singular");
            for v in a[col].iter_mut() {
                *v /= p;
            }
            for row in 0..SH_COEFFICIENTS {
                if row != col {
                    let f = a[row][col];
                    let pivot_row = a[col];
                    for (v, pv) in a[row].iter_mut().zip(pivot_row) {
                        *v -= f * pv;
                    }
                }
            }
        }
        let mut out = [[0.0; 18]; SH_COEFFICIENTS];
        for (o, row) in out.iter_mut().zip(&a) {
            o.copy_from_slice(&row[SH_COEFFICIENTS..]);
        }
        out
    })
}

/// The SH L2 radiance (index `k·3 + c`) whose paper functionals best match
/// `paper` in least squares ([`Basis::PaperFit`]).
pub(crate) fn paper_fit(paper: &[f32; FLOATS_PER_VERTEX]) -> [f32; SH_FLOATS] {
    let fit = fit_matrix();
    let mut out = [0.0f32; SH_FLOATS];
    for c in 0..3 {
        for (k, row) in fit.iter().enumerate() {
            let mut s = 0.0f64;
            for (r, w) in row.iter().enumerate() {
                let (d, e) = (r / 3, r % 3);
                s += w * f64::from(paper[irradiance_index(d, c, e)]);
            }
            out[k * 3 + c] = s as f32;
        }
    }
    out
}

impl BakedGrid {
    /// Whether the grid holds the SH data ([`Basis::needs_sh`]).
    pub fn has_sh(&self) -> bool {
        !self.sh.is_empty() && self.sh.len() == self.irradiance.len()
    }

    /// The bases this grid's data can reconstruct, in [`Basis::ALL`] order.
    pub fn bases(&self) -> Vec<Basis> {
        Basis::ALL
            .into_iter()
            .filter(|b| !b.needs_sh() || self.has_sh())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_choices() {
        for b in Basis::ALL {
            assert_eq!(b.name().parse::<Basis>().unwrap(), b);
        }
        let e = "sh-l3".parse::<Basis>().unwrap_err().to_string();
        assert!(e.contains("sh-l3") && e.contains("ambient-cube"), "{e}");
    }

    #[test]
    fn hemisphere_moments_match_known_integrals() {
        let pi = PI64;
        let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        close(hemisphere_moment([0, 0, 0], 0, 1.0), 2.0 * pi);
        close(hemisphere_moment([1, 0, 0], 0, 1.0), pi);
        close(hemisphere_moment([1, 0, 0], 0, -1.0), -pi);
        close(hemisphere_moment([3, 0, 0], 0, 1.0), pi / 2.0);
        close(hemisphere_moment([1, 2, 0], 0, 1.0), pi / 4.0);
        close(hemisphere_moment([2, 0, 0], 1, 1.0), 2.0 * pi / 3.0);
        close(hemisphere_moment([0, 1, 0], 0, 1.0), 0.0);
    }

    /// The window keeps a point source's irradiance non-negative at every
    /// angle, which the plain L2 reconstruction does not.
    #[test]
    fn windowed_point_source_response_is_non_negative() {
        let response = |w1: f32, w2: f32, mu: f32| {
            0.25 + w1 * mu / 2.0 + w2 * (5.0 / 32.0) * (3.0 * mu * mu - 1.0)
        };
        let mus = (0..=2000).map(|i| i as f32 / 1000.0 - 1.0);
        let min_w = mus
            .clone()
            .map(|m| response(WINDOW_L1, WINDOW_L2, m))
            .fold(f32::MAX, f32::min);
        let min_plain = mus.map(|m| response(1.0, 1.0, m)).fold(f32::MAX, f32::min);
        assert!(min_w >= -1e-6, "{min_w}");
        assert!(min_plain < -0.03, "{min_plain}");
    }

    /// The fit recovers any SH L2 radiance from its paper functionals.
    #[test]
    fn paper_fit_is_exact_for_l2_radiance() {
        let m = paper_of_sh();
        let coefficients: [f64; SH_FLOATS] =
            std::array::from_fn(|i| ((i * 7 + 3) % 11) as f64 / 5.0 - 1.0);
        let mut paper = [0.0f32; FLOATS_PER_VERTEX];
        for c in 0..3 {
            for (r, row) in m.iter().enumerate() {
                let (d, e) = (r / 3, r % 3);
                let v: f64 = (0..9).map(|k| row[k] * coefficients[k * 3 + c]).sum();
                paper[irradiance_index(d, c, e)] = v as f32;
            }
        }
        let back = paper_fit(&paper);
        for (b, c) in back.iter().zip(&coefficients) {
            assert!((f64::from(*b) - c).abs() < 1e-5, "{b} vs {c}");
        }
    }
}
