//! The hemisphere vectors refitted along the points' own normals.
//!
//! A point stores the irradiance vector `I_s` of the hemisphere around its
//! own normal `n_s`; what the renderer and the probes read there is
//! `n_s · I(x_s)`, the interpolated vectors along the scan's normal. The
//! plain fit ([`super::fit`]) matches the vectors themselves, and where the
//! normals of the points summed on one simplified triangle spread (a fold
//! facing down above a flank facing up) their average serves neither way.
//! This fit matches the readings instead, per colour:
//!
//! ```text
//! min_x  Σ_s (n_s · Σ_j β_sj x_j − E_s)²  +  w Σ_edges |x_a − x_b|²  +  μ Σ_v D_v |x_v − x̂_v|²
//! ```
//!
//! with `E_s = n_s · I_s`, `x̂` the plain fit (the ridge keeps what the
//! readings leave free, such as the tangential parts where every normal
//! agrees), `D_v = Σ β²` the vertex's data weight, `w` the plain fit's
//! smoothness weight and `μ` = [`RIDGE`]. Its normal equations are a
//! symmetric system on `3n` unknowns (vertex-major, components inner),
//! solved by the plain fit's conjugate gradients.
//!
//! Data per fit triangle and half ([`AlongSums`]): `M_ij = Σ β_i β_j n nᵀ`
//! and `r_i = Σ β_i E_s n_s` per colour.

use glam::Vec3;

use super::fit::{Csr, Fit, TriangleSums, conjugate_gradients, neighbours};

/// The ridge's weight `μ` toward the plain fit, relative to the data.
pub const RIDGE: f64 = 0.1;

/// One triangle's sums of the readings along the points' normals.
#[derive(Clone, Debug, PartialEq)]
pub struct AlongSums {
    /// `M_ij[a][b]` at `((3i + j)·3 + a)·3 + b`.
    pub m: Vec<f64>,
    /// `r_i[a]` of colour `c` at `(3i + a)·3 + c`.
    pub r: [f64; 27],
}

impl Default for AlongSums {
    fn default() -> Self {
        AlongSums {
            m: vec![0.0; 81],
            r: [0.0; 27],
        }
    }
}

impl AlongSums {
    /// Adds a point at barycentrics `beta` with normal `n` and hemisphere
    /// vector `y` (`I_c` at `c·3 + e`).
    pub fn add(&mut self, beta: [f64; 3], n: Vec3, y: &[f64]) {
        let n = [f64::from(n.x), f64::from(n.y), f64::from(n.z)];
        let e: [f64; 3] = std::array::from_fn(|c| (0..3).map(|a| n[a] * y[3 * c + a]).sum());
        for i in 0..3 {
            for a in 0..3 {
                for (c, ec) in e.iter().enumerate() {
                    self.r[(3 * i + a) * 3 + c] += beta[i] * ec * n[a];
                }
                for j in 0..3 {
                    for b in 0..3 {
                        self.m[((3 * i + j) * 3 + a) * 3 + b] += beta[i] * beta[j] * n[a] * n[b];
                    }
                }
            }
        }
    }

    /// The sum of two triangles' sums.
    pub fn plus(&self, other: &AlongSums) -> AlongSums {
        AlongSums {
            m: self.m.iter().zip(&other.m).map(|(a, b)| a + b).collect(),
            r: std::array::from_fn(|i| self.r[i] + other.r[i]),
        }
    }
}

/// Refits `plain` (hemisphere vectors on `n` classes over `triangles`,
/// fitted from `data` with smoothness `lambda`) along the points' normals
/// from `along` (module doc).
pub fn refit(
    plain: &Fit,
    triangles: &[[u32; 3]],
    data: &[TriangleSums],
    along: &[AlongSums],
    lambda: f64,
) -> Fit {
    let n = plain.sampled.len();
    let mut d = vec![0.0; n];
    for (t, s) in triangles.iter().zip(data) {
        for i in 0..3 {
            d[t[i] as usize] += s.gram[4 * i];
        }
    }
    let used: Vec<f64> = d.iter().copied().filter(|&x| x > 0.0).collect();
    let smooth =
        lambda.max(1e-6) * (used.iter().sum::<f64>() / used.len().max(1) as f64).max(1e-12);
    let (mut a, b) = normal_equations(n, triangles, along, &d, plain);
    add_smoothness(&mut a, n, triangles, smooth);
    let x = conjugate_gradients(&a, &b, 3);
    let mut values = vec![0.0; n * 9];
    for v in 0..n {
        for e in 0..3 {
            for c in 0..3 {
                values[v * 9 + c * 3 + e] = x[(3 * v + e) * 3 + c];
            }
        }
    }
    Fit {
        values,
        sampled: plain.sampled.clone(),
    }
}

/// The data and ridge terms: `A = Σ M + μ D ⊗ I₃`, `b = Σ r + μ D x̂`.
fn normal_equations(
    n: usize,
    triangles: &[[u32; 3]],
    along: &[AlongSums],
    d: &[f64],
    plain: &Fit,
) -> (Csr, Vec<f64>) {
    let node = |v: u32, a: usize| 3 * v + a as u32;
    let mut pattern = Vec::new();
    for t in triangles {
        for i in 0..3 {
            for j in 0..3 {
                for a in 0..3 {
                    for b in 0..3 {
                        let (p, q) = (node(t[i], a), node(t[j], b));
                        pattern.push([p, q, q]);
                    }
                }
            }
        }
    }
    let mut m = Csr::pattern(3 * n, &pattern);
    let mut rhs = vec![0.0; 9 * n];
    for (t, s) in triangles.iter().zip(along) {
        for i in 0..3 {
            for a in 0..3 {
                let row = node(t[i], a);
                for (j, &corner) in t.iter().enumerate() {
                    for b in 0..3 {
                        let slot = m.slot(row, node(corner, b));
                        m.val[slot] += s.m[((3 * i + j) * 3 + a) * 3 + b];
                    }
                }
                for c in 0..3 {
                    rhs[row as usize * 3 + c] += s.r[(3 * i + a) * 3 + c];
                }
            }
        }
    }
    for (v, dv) in d.iter().enumerate() {
        let mu = RIDGE * dv;
        for a in 0..3 {
            let row = node(v as u32, a);
            let slot = m.slot(row, row);
            m.val[slot] += mu;
            for c in 0..3 {
                rhs[row as usize * 3 + c] += mu * plain.values[v * 9 + c * 3 + a];
            }
        }
    }
    (m, rhs)
}

/// `A += w L ⊗ I₃` over the mesh's edges; a vertex without edges gets 1 on
/// its diagonal, so that the system stays regular.
fn add_smoothness(m: &mut Csr, n: usize, triangles: &[[u32; 3]], w: f64) {
    for (v, list) in neighbours(n, triangles).iter().enumerate() {
        for a in 0..3 {
            let row = 3 * v as u32 + a;
            let diagonal = m.slot(row, row);
            m.val[diagonal] += if list.is_empty() {
                1.0
            } else {
                w * list.len() as f64
            };
            for &u in list.iter() {
                let slot = m.slot(row, 3 * u + a);
                m.val[slot] -= w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on one triangle whose normals tilt ±40° about z, each getting
    /// irradiance 1 along its own normal: the plain fit's vectors read back
    /// along those normals fall short, the refitted ones give 1.
    #[test]
    fn readings_along_spread_normals_are_matched() {
        let triangles = [[0u32, 1, 2]];
        let (mut data, mut along) = (TriangleSums::new(9), AlongSums::default());
        let mut points = Vec::new();
        for s in 0..64 {
            let (u, v) = ((s % 8) as f64 / 8.0 + 0.06, (s / 8) as f64 / 8.0 + 0.06);
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let beta = [1.0 - u - v, u, v];
            let tilt: f32 = if s % 2 == 0 { 0.7 } else { -0.7 };
            let n = Vec3::new(tilt.sin(), 0.0, tilt.cos());
            let y: Vec<f64> = (0..3)
                .flat_map(|_| [n.x, n.y, n.z].map(f64::from))
                .collect();
            data.add(beta, &y);
            along.add(beta, n, &y);
            points.push((beta, n));
        }
        let read = |f: &Fit| -> f64 {
            let mut total = 0.0;
            for (beta, n) in &points {
                let at = |e: usize| (0..3).map(|j| beta[j] * f.values[j * 9 + e]).sum::<f64>();
                total += f64::from(n.x) * at(0) + f64::from(n.y) * at(1) + f64::from(n.z) * at(2);
            }
            total / points.len() as f64
        };
        let plain = super::super::fit::fit(3, &triangles, std::slice::from_ref(&data), 9, 0.0);
        let before = read(&plain);
        assert!(before < 0.8, "the plain fit reads {before}");
        let refitted = refit(&plain, &triangles, &[data], &[along], 0.0);
        let after = read(&refitted);
        assert!((after - 1.0).abs() < 0.05, "refitted: {after}");
    }
}
