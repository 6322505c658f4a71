//! Filling invalid grid vertices from their valid neighbours.
//!
//! A vertex inside an object (or a 2D vertex behind a wall) sees mostly back
//! faces; its own estimate is meaningless, yet trilinear lookups on the
//! surface nearby interpolate it. After the bake such vertices are given the
//! average of their valid neighbours, iteratively: pass `k` assigns every
//! still-unassigned invalid vertex that has at least one valid or already
//! filled neighbour (6-neighbourhood in 3D, 4 in 2D — a 2D grid has `nz = 1`)
//! the mean of those neighbours' values as they were *before* the pass
//! (Jacobi order, so the result does not depend on traversal order). Passes
//! stop when one assigns nothing; vertices never reached stay
//! [`VertexState::Unassigned`] with zero values.

use ivg_grid::grid::VertexState;

/// What a fill did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct FillCounts {
    /// Vertices given their neighbours' average.
    pub filled: usize,
    /// Invalid vertices no valid vertex reaches.
    pub unassigned: usize,
    /// Passes made.
    pub passes: usize,
}

/// Fills the vertices whose `valid` flag is false. `values[v]` holds vertex
/// `v`'s `N` floats in the index order `i + nx·(j + ny·k)`. Returns the new
/// states and counts.
pub(crate) fn fill_invalid<const N: usize>(
    resolution: [u32; 3],
    valid: &[bool],
    values: &mut [[f32; N]],
) -> (Vec<VertexState>, FillCounts) {
    let [nx, ny, nz] = resolution.map(|r| r as usize);
    debug_assert_eq!(valid.len(), nx * ny * nz);
    debug_assert_eq!(values.len(), valid.len());
    let mut state: Vec<VertexState> = valid
        .iter()
        .map(|&v| {
            if v {
                VertexState::Valid
            } else {
                VertexState::Unassigned
            }
        })
        .collect();
    for (v, s) in values.iter_mut().zip(&state) {
        if *s == VertexState::Unassigned {
            *v = [0.0; N];
        }
    }
    let mut counts = FillCounts::default();
    let mut pending: Vec<usize> = (0..state.len())
        .filter(|&v| state[v] == VertexState::Unassigned)
        .collect();
    loop {
        let mut updates = Vec::new();
        for &v in &pending {
            if let Some(out) = neighbour_mean([nx, ny, nz], v, &state, values) {
                updates.push((v, out));
            }
        }
        if updates.is_empty() {
            break;
        }
        counts.passes += 1;
        counts.filled += updates.len();
        for (v, out) in updates {
            values[v] = out;
            state[v] = VertexState::Filled;
        }
        pending.retain(|&v| state[v] == VertexState::Unassigned);
    }
    counts.unassigned = pending.len();
    (state, counts)
}

/// The mean (in f64, neighbours in the order −i, +i, −j, +j, −k, +k) of the
/// values of vertex `v`'s axis neighbours that are not unassigned; `None`
/// when it has none.
fn neighbour_mean<const N: usize>(
    [nx, ny, nz]: [usize; 3],
    v: usize,
    state: &[VertexState],
    values: &[[f32; N]],
) -> Option<[f32; N]> {
    let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
    let mut sum = [0.0f64; N];
    let mut n = 0u32;
    let mut visit = |w: usize| {
        if state[w] != VertexState::Unassigned {
            for (s, x) in sum.iter_mut().zip(&values[w]) {
                *s += f64::from(*x);
            }
            n += 1;
        }
    };
    if i > 0 {
        visit(v - 1);
    }
    if i + 1 < nx {
        visit(v + 1);
    }
    if j > 0 {
        visit(v - nx);
    }
    if j + 1 < ny {
        visit(v + nx);
    }
    if k > 0 {
        visit(v - nx * ny);
    }
    if k + 1 < nz {
        visit(v + nx * ny);
    }
    if n == 0 {
        return None;
    }
    let mut out = [0.0f32; N];
    for (o, s) in out.iter_mut().zip(&sum) {
        *o = (*s / f64::from(n)) as f32;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn fills_from_neighbours_in_passes_and_leaves_unreachable_unassigned() {
        // 4 × 1 × 1 line: valid, invalid, invalid, valid.
        let mut values = [[2.0f32], [9.0], [9.0], [4.0]];
        let valid = [true, false, false, true];
        let (state, c) = fill_invalid([4, 1, 1], &valid, &mut values);
        assert_eq!(values, [[2.0], [2.0], [4.0], [4.0]]);
        assert_eq!((c.filled, c.unassigned, c.passes), (2, 0, 1));
        assert_eq!(state[1], VertexState::Filled);

        // 5 × 1: the middle vertex is reached on the second pass, from both sides.
        let mut values = [[1.0f32], [0.0], [0.0], [0.0], [3.0]];
        let valid = [true, false, false, false, true];
        let (_, c) = fill_invalid([5, 1, 1], &valid, &mut values);
        assert_eq!(values, [[1.0], [1.0], [2.0], [3.0], [3.0]]);
        assert_eq!(c.passes, 2);

        // No valid vertex at all: everything stays unassigned and zero.
        let mut values = [[5.0f32]; 8];
        let (state, c) = fill_invalid([2, 2, 2], &[false; 8], &mut values);
        assert_eq!(c.unassigned, 8);
        assert!(state.iter().all(|s| *s == VertexState::Unassigned));
        assert!(values.iter().all(|v| v[0] == 0.0));
    }

    #[test]
    fn six_neighbourhood_in_3d() {
        // 3³ with only the centre invalid: it gets the mean of its 6 face neighbours.
        let mut values: Vec<[f32; 1]> = (0..27).map(|v| [v as f32]).collect();
        let mut valid = [true; 27];
        valid[13] = false;
        fill_invalid([3, 3, 3], &valid, &mut values);
        let expect = (12.0 + 14.0 + 10.0 + 16.0 + 4.0 + 22.0) / 6.0;
        assert_eq!(values[13][0], expect);
    }
}
