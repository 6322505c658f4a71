//! The least-squares fit of per-vertex values to surface samples (Kavan,
//! Bargteil & Sloan, *Least Squares Vertex Baking*, EGSR 2011).
//!
//! Sample `s` lies on triangle `(a, b, c)` at barycentrics `β_s` and holds
//! `K` coefficients `y_s`. The vertex values `X` (n × K) minimise
//!
//! ```text
//! Σ_s | Σ_i β_s,i X_i − y_s |²  +  λ̄ Σ_edges (i,j) | X_i − X_j |²
//! ```
//!
//! so that the values *interpolated across each triangle* match the
//! samples, not the values at the vertices' own points. The smoothness term
//! (`λ̄ = max(λ, 10⁻⁶) · mean diagonal of the data term`) keeps the system
//! positive definite and gives a vertex without samples the mean of its
//! neighbours. Normal equations `(BᵀB + λ̄ L) X = Bᵀ Y`, with `L` the mesh's
//! graph Laplacian, are solved by conjugate gradients with a Jacobi
//! preconditioner, all `K` columns at once (the matrix is shared).
//!
//! Data layout: the samples arrive summed per triangle
//! ([`TriangleSums`]: the 3 × 3 block `Σ β βᵀ` and the 3 × K block
//! `Σ β yᵀ`), so memory is per triangle, not per sample. The result is
//! deterministic: every sum runs in index order.

/// One triangle's share of the normal equations.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleSums {
    /// `Σ_s β_s β_sᵀ`, row-major 3 × 3.
    pub gram: [f64; 9],
    /// `Σ_s β_s y_sᵀ`, corner-major 3 × K.
    pub rhs: Vec<f64>,
}

impl TriangleSums {
    /// No samples, for `k` coefficients.
    pub fn new(k: usize) -> TriangleSums {
        TriangleSums {
            gram: [0.0; 9],
            rhs: vec![0.0; 3 * k],
        }
    }

    /// Adds sample `y` at barycentrics `b`.
    pub fn add(&mut self, b: [f64; 3], y: &[f64]) {
        let k = y.len();
        for i in 0..3 {
            for j in 0..3 {
                self.gram[3 * i + j] += b[i] * b[j];
            }
            for (r, x) in self.rhs[i * k..(i + 1) * k].iter_mut().zip(y) {
                *r += b[i] * x;
            }
        }
    }

    /// The sum of two triangles' sums (the whole from its halves).
    pub fn plus(&self, other: &TriangleSums) -> TriangleSums {
        TriangleSums {
            gram: std::array::from_fn(|i| self.gram[i] + other.gram[i]),
            rhs: self
                .rhs
                .iter()
                .zip(&other.rhs)
                .map(|(a, b)| a + b)
                .collect(),
        }
    }
}

/// Per vertex of `n`, its edge neighbours in `triangles`, sorted, without
/// itself.
pub(super) fn neighbours(n: usize, triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in triangles {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if a != b {
                rows[a as usize].push(b);
                rows[b as usize].push(a);
            }
        }
    }
    for r in &mut rows {
        r.sort_unstable();
        r.dedup();
    }
    rows
}

/// A symmetric sparse matrix in compressed rows, the diagonal first.
pub(super) struct Csr {
    start: Vec<usize>,
    col: Vec<u32>,
    pub(super) val: Vec<f64>,
}

impl Csr {
    /// The pattern of a mesh: row `i` holds `i` and its edge neighbours.
    pub(super) fn pattern(n: usize, triangles: &[[u32; 3]]) -> Csr {
        let mut start = Vec::with_capacity(n + 1);
        let mut col = Vec::new();
        start.push(0);
        for (i, r) in neighbours(n, triangles).into_iter().enumerate() {
            col.push(i as u32);
            col.extend(r);
            start.push(col.len());
        }
        let val = vec![0.0; col.len()];
        Csr { start, col, val }
    }

    pub(super) fn slot(&self, i: u32, j: u32) -> usize {
        let (s, e) = (self.start[i as usize], self.start[i as usize + 1]);
        if i == j {
            return s;
        }
        s + 1
            + self.col[s + 1..e]
                .binary_search(&j)
                .unwrap_or_else(|_| unreachable!("edge ({i}, {j}) is in the pattern"))
    }

    fn diagonal(&self) -> Vec<f64> {
        self.start[..self.start.len() - 1]
            .iter()
            .map(|&s| self.val[s])
            .collect()
    }

    /// `y = A x` for `k` columns (vertex-major n × k).
    fn apply(&self, x: &[f64], y: &mut [f64], k: usize) {
        for (i, out) in y.chunks_exact_mut(k).enumerate() {
            out.fill(0.0);
            for p in self.start[i]..self.start[i + 1] {
                let (a, j) = (self.val[p], self.col[p] as usize);
                for (o, v) in out.iter_mut().zip(&x[j * k..(j + 1) * k]) {
                    *o += a * v;
                }
            }
        }
    }
}

/// The fitted values and which vertices the data constrains.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// n × K, vertex-major.
    pub values: Vec<f64>,
    /// Per vertex: whether samples constrain it (its data diagonal is at
    /// least [`SAMPLED`]), rather than only its neighbours.
    pub sampled: Vec<bool>,
}

impl Fit {
    /// The fit of welded classes spread back to the vertices: vertex `v`
    /// takes class `class[v]`'s values (`k` per vertex).
    pub fn per_vertex(&self, class: &[u32], k: usize) -> Fit {
        Fit {
            values: class
                .iter()
                .flat_map(|&c| &self.values[c as usize * k..(c as usize + 1) * k])
                .copied()
                .collect(),
            sampled: class.iter().map(|&c| self.sampled[c as usize]).collect(),
        }
    }
}

/// The data diagonal `Σ β²` from which a vertex counts as sampled: about
/// one sample's worth at the vertex.
pub const SAMPLED: f64 = 0.25;

/// Relative residual at which the solve stops.
const TOLERANCE: f64 = 1e-9;

/// Solves the fit (module doc) on a mesh of `n` vertices with
/// `sums[t]` for `triangles[t]`, `k` coefficients, smoothness `lambda`.
pub fn fit(n: usize, triangles: &[[u32; 3]], sums: &[TriangleSums], k: usize, lambda: f64) -> Fit {
    let mut a = Csr::pattern(n, triangles);
    let mut b = vec![0.0; n * k];
    for (t, s) in triangles.iter().zip(sums) {
        for i in 0..3 {
            for j in 0..3 {
                let slot = a.slot(t[i], t[j]);
                a.val[slot] += s.gram[3 * i + j];
            }
            let row = t[i] as usize * k;
            for (r, x) in b[row..row + k].iter_mut().zip(&s.rhs[i * k..(i + 1) * k]) {
                *r += x;
            }
        }
    }
    let data = a.diagonal();
    let used: Vec<f64> = data.iter().copied().filter(|&d| d > 0.0).collect();
    let mean = used.iter().sum::<f64>() / used.len().max(1) as f64;
    let weight = lambda.max(1e-6) * mean.max(1e-12);
    add_laplacian(&mut a, weight);
    let values = conjugate_gradients(&a, &b, k);
    Fit {
        values,
        sampled: data.iter().map(|&d| d >= SAMPLED).collect(),
    }
}

/// `A += w L` (graph Laplacian: degree on the diagonal, −1 per edge); a row
/// without edges gets 1 on its diagonal so that the system stays regular.
fn add_laplacian(a: &mut Csr, w: f64) {
    for i in 0..a.start.len() - 1 {
        let (s, e) = (a.start[i], a.start[i + 1]);
        let degree = (e - s - 1) as f64;
        a.val[s] += if degree == 0.0 { 1.0 } else { w * degree };
        for p in s + 1..e {
            a.val[p] -= w;
        }
    }
}

/// Jacobi-preconditioned conjugate gradients on every column of `b`.
pub(super) fn conjugate_gradients(a: &Csr, b: &[f64], k: usize) -> Vec<f64> {
    let n = b.len() / k;
    let inv: Vec<f64> = a
        .diagonal()
        .iter()
        .map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 })
        .collect();
    let precondition = |r: &[f64], z: &mut [f64]| {
        for (i, (zr, rr)) in z.chunks_exact_mut(k).zip(r.chunks_exact(k)).enumerate() {
            for (zv, rv) in zr.iter_mut().zip(rr) {
                *zv = inv[i] * rv;
            }
        }
    };
    let dots = |x: &[f64], y: &[f64]| -> Vec<f64> {
        let mut d = vec![0.0; k];
        for (xr, yr) in x.chunks_exact(k).zip(y.chunks_exact(k)) {
            for ((dv, xv), yv) in d.iter_mut().zip(xr).zip(yr) {
                *dv += xv * yv;
            }
        }
        d
    };
    let mut x = vec![0.0; n * k];
    let mut r = b.to_vec();
    let mut z = vec![0.0; n * k];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dots(&r, &z);
    let goal: Vec<f64> = dots(b, b)
        .iter()
        .map(|bb| bb * TOLERANCE * TOLERANCE)
        .collect();
    let mut ap = vec![0.0; n * k];
    for _ in 0..(4 * n).clamp(100, 5000) {
        let rr = dots(&r, &r);
        if rr.iter().zip(&goal).all(|(r, g)| r <= g) {
            break;
        }
        a.apply(&p, &mut ap, k);
        let pap = dots(&p, &ap);
        let alpha: Vec<f64> = rz
            .iter()
            .zip(&pap)
            .map(|(rz, pap)| if *pap > 0.0 { rz / pap } else { 0.0 })
            .collect();
        for i in 0..n * k {
            x[i] += alpha[i % k] * p[i];
            r[i] -= alpha[i % k] * ap[i];
        }
        precondition(&r, &mut z);
        let rz_next = dots(&r, &z);
        for i in 0..n * k {
            let c = i % k;
            let beta = if rz[c] > 0.0 { rz_next[c] / rz[c] } else { 0.0 };
            p[i] = z[i] + beta * p[i];
        }
        rz = rz_next;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles of a unit square, vertices 0..4.
    const SQUARE: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];

    /// Exact samples of a linear function `f(β) = Σ β_i v_i` on each
    /// triangle give back the vertex values `v`.
    #[test]
    fn a_linear_function_is_recovered_exactly() {
        let v = [[1.0, -2.0], [3.0, 0.5], [-1.0, 4.0], [2.0, 2.0]];
        let mut sums = vec![TriangleSums::new(2), TriangleSums::new(2)];
        for (t, tri) in SQUARE.iter().enumerate() {
            for b in [
                [0.6, 0.2, 0.2],
                [0.2, 0.6, 0.2],
                [0.2, 0.2, 0.6],
                [0.1, 0.3, 0.6],
            ] {
                let y: Vec<f64> = (0..2)
                    .map(|c| (0..3).map(|i| b[i] * v[tri[i] as usize][c]).sum())
                    .collect();
                sums[t].add(b, &y);
            }
        }
        let fit = fit(4, &SQUARE, &sums, 2, 0.0);
        for (i, vi) in v.iter().enumerate() {
            for (c, want) in vi.iter().enumerate() {
                let got = fit.values[i * 2 + c];
                assert!((got - want).abs() < 1e-3, "vertex {i}: {got} vs {want}");
            }
        }
        assert!(fit.sampled.iter().all(|&s| s));
    }

    /// A vertex without samples takes its neighbours' mean; one without
    /// neighbours stays zero.
    #[test]
    fn unsampled_vertices_take_their_neighbours_mean() {
        let triangles = [[0, 1, 2]];
        let mut sums = vec![TriangleSums::new(1)];
        // Samples only near the edge 0–1 where f = 2 there.
        for b in [[0.5, 0.5, 0.0], [0.9, 0.1, 0.0], [0.1, 0.9, 0.0]] {
            sums[0].add(b, &[2.0]);
        }
        let fit = fit(4, &triangles, &sums, 1, 0.01);
        assert!((fit.values[2] - 2.0).abs() < 1e-3, "{:?}", fit.values);
        assert_eq!(fit.values[3], 0.0);
        assert_eq!(fit.sampled, [true, true, false, false]);
    }
}
