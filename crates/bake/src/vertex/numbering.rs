//! One number per grid vertex over all of a scene's grids, the order in
//! which bakes are split into shards and checkpointed.

use ivg_grid::grid::GridLayout;

/// One number per vertex of all grids: grid `g`'s vertex `v` is
/// `t = starts[g] + v`, with `starts[g]` the vertex count of grids `0..g`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VertexNumbering {
    starts: Vec<u64>,
}

impl VertexNumbering {
    /// The numbering of `layouts`' vertices.
    pub fn new(layouts: &[GridLayout]) -> VertexNumbering {
        let mut starts = vec![0u64];
        for l in layouts {
            let last = starts.last().copied().unwrap_or(0);
            starts.push(last + l.vertex_count() as u64);
        }
        VertexNumbering { starts }
    }

    /// Vertices of all grids.
    pub fn total(&self) -> u64 {
        self.starts.last().copied().unwrap_or(0)
    }

    /// `(grid, vertex)` of number `t`, or `None` past the last vertex.
    pub fn locate(&self, t: u64) -> Option<(usize, usize)> {
        if t >= self.total() {
            return None;
        }
        let g = self.starts.partition_point(|&s| s <= t) - 1;
        Some((g, (t - self.starts[g]) as usize))
    }
}
