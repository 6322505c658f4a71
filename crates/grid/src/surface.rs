//! Surface bakes: an object's indirect light stored per vertex of its
//! simplified mesh instead of in a grid around it.
//!
//! Why: a 3D grid's vertices sit in the air between the scan's folds, so
//! where a surface faces another nearer than one cell (8–30% of a scan's
//! surface) the grid reports light the surface does not get, and finer grids
//! buy that bias down slowly. Values on the mesh itself see what the surface
//! sees. They are fitted by least squares to samples on the surface
//! (Kavan, Bargteil & Sloan, *Least Squares Vertex Baking*, EGSR 2011;
//! `ivg_bake::surface`), so that the values interpolated across each
//! triangle match the surface rather than the vertices' own points.
//!
//! Data: per vertex `v` of the object's simplified mesh (the renderer's
//! vertex order), `K = basis.coefficients_per_vertex()` coefficients of
//! [`SurfaceBake::basis`] at `coefficients[v·K .. v·K + K]`, the vertex's
//! position (scene frame, to check the mesh matches), the standard error of
//! the irradiance along the vertex's normal (mean over RGB) and its state:
//! [`VertexState::Valid`] when samples constrain it, `Filled` when only its
//! neighbours do (the fit's smoothness term gives it their mean).
//! A point on triangle `(a, b, c)` with barycentrics `(u, v, w)` gets
//! `u·C_a + v·C_b + w·C_c` reconstructed at its shading normal — what the
//! renderer's vertex attributes interpolate; the CPU twin is
//! [`SurfaceBake::irradiance_at`].

use glam::Vec3;
use ivg_scene::EmissiveDirect;

use crate::basis::Basis;
use crate::error::{GridError, Result};
use crate::grid::VertexState;

/// One object's surface bake (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceBake {
    /// The object's name.
    pub object: String,
    /// The basis whose coefficients are stored.
    pub basis: Basis,
    /// Per vertex: its position in the scene frame.
    pub positions: Vec<Vec3>,
    /// `basis.coefficients_per_vertex()` per vertex, vertex after vertex.
    pub coefficients: Vec<f32>,
    /// Per vertex: standard error of the irradiance along its normal, mean
    /// over RGB.
    pub std_error: Vec<f32>,
    /// Per vertex: valid (sampled) or filled (from its neighbours).
    pub state: Vec<VertexState>,
    /// Triangles of the mesh it was baked on.
    pub triangles: u32,
    /// Sample points traced.
    pub points: u64,
    /// Paths per sample point.
    pub paths_per_point: u32,
    /// Whether the emitters' direct light is left to the renderer.
    pub emissive_direct: EmissiveDirect,
}

impl SurfaceBake {
    /// Vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Coefficients per vertex.
    pub fn stride(&self) -> usize {
        self.basis.coefficients_per_vertex()
    }

    /// Vertex `v`'s coefficients.
    pub fn vertex(&self, v: usize) -> &[f32] {
        let k = self.stride();
        &self.coefficients[v * k..(v + 1) * k]
    }

    /// Checks that every per-vertex array has one entry per vertex and every
    /// value is finite; `path` names the file in the error.
    pub fn check(&self, path: &std::path::Path) -> Result<()> {
        let n = self.vertex_count();
        if n == 0 {
            return Err(GridError::file(path, "a surface bake without vertices"));
        }
        if self.coefficients.len() != n * self.stride()
            || self.std_error.len() != n
            || self.state.len() != n
        {
            return Err(GridError::file(
                path,
                "surface data does not match its vertex count",
            ));
        }
        let finite = |x: &f32| x.is_finite();
        if !(self.coefficients.iter().all(finite)
            && self.std_error.iter().all(finite)
            && self.positions.iter().all(|p| p.is_finite()))
        {
            return Err(GridError::file(path, "a surface value is not finite"));
        }
        Ok(())
    }

    /// Whether this bake was made on `positions` (same count; each position
    /// within `tolerance`): the mesh the renderer and the instrument hold.
    pub fn matches_mesh(&self, positions: &[Vec3], tolerance: f32) -> bool {
        positions.len() == self.positions.len()
            && positions
                .iter()
                .zip(&self.positions)
                .all(|(a, b)| a.distance(*b) <= tolerance)
    }

    /// The irradiance (RGB) at barycentrics `bary` of the triangle of
    /// vertices `corners` and shading normal `normal` (module doc).
    pub fn irradiance_at(&self, corners: [u32; 3], bary: Vec3, normal: Vec3) -> Vec3 {
        let k = self.stride();
        let mut c = vec![0.0f32; k];
        for (v, w) in corners.into_iter().zip(bary.to_array()) {
            for (acc, x) in c.iter_mut().zip(self.vertex(v as usize)) {
                *acc += w * x;
            }
        }
        self.basis.irradiance(&c, normal)
    }

    /// The object's share of GPU memory: its coefficients at f16.
    pub fn gpu_bytes(&self) -> u64 {
        2 * self.coefficients.len() as u64
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Uniform radiance 1: SH `c_0 = 2√π` per colour, every other zero.
    fn uniform(n: usize) -> SurfaceBake {
        let k = Basis::ShL2.coefficients_per_vertex();
        let mut coefficients = vec![0.0; n * k];
        for v in 0..n {
            for c in 0..3 {
                coefficients[v * k + c] = 2.0 * std::f32::consts::PI.sqrt() * (v + 1) as f32;
            }
        }
        SurfaceBake {
            object: "plate".into(),
            basis: Basis::ShL2,
            positions: (0..n).map(|v| Vec3::X * v as f32).collect(),
            coefficients,
            std_error: vec![0.0; n],
            state: vec![VertexState::Valid; n],
            triangles: 1,
            points: 3,
            paths_per_point: 1,
            emissive_direct: EmissiveDirect::Baked,
        }
    }

    #[test]
    fn values_interpolate_linearly_across_a_triangle() {
        let s = uniform(3);
        // Vertex v holds (v + 1)·uniform, so the centre holds 2·uniform: E = 2π.
        let e = s.irradiance_at([0, 1, 2], Vec3::splat(1.0 / 3.0), Vec3::Y);
        assert!(
            (e - Vec3::splat(2.0 * std::f32::consts::PI))
                .abs()
                .max_element()
                < 1e-4
        );
        let e = s.irradiance_at([0, 1, 2], Vec3::Z, Vec3::X);
        assert!((e.x - 3.0 * std::f32::consts::PI).abs() < 1e-4, "{e}");
        assert!(s.matches_mesh(&s.positions.clone(), 0.0));
        assert!(!s.matches_mesh(&s.positions[..2], 1.0));
        s.check(std::path::Path::new("x")).unwrap();
        let mut bad = s.clone();
        bad.std_error.pop();
        assert!(bad.check(std::path::Path::new("x")).is_err());
    }
}
