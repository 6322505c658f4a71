//! Surface bakes at probes: the value the renderer draws where a point of
//! the full scan lies on the simplified mesh.
//!
//! The renderer rasterises the simplified mesh and shades with the full
//! scan's normal (APO/atlas detail); the instrument's probes lie on the
//! full scan. A probe at `p` with geometric normal `g` on object `o` maps to
//! the nearest hit of the rays `p ± t·g` (`t ≤` 5% of the object's bounds
//! diagonal) on `o`'s simplified triangles, and reads the interpolated
//! coefficients there at its shading normal ([`SurfaceBake::irradiance_at`]).
//! A probe whose rays miss (the simplified surface folds away) reads the
//! nearest vertex. At [`Precision::F16`] the coefficients are first
//! rounded as a file of that precision stores them.

use glam::Vec3;
use half::f16;
use ivg_grid::{Precision, Probe, SurfaceBake};
use ivg_scene::{Object, Scene};

use crate::error::{BakeError, Result};
use crate::trace::{PrimRef, Tracer};

/// A simplified object with its surface bake, ready for lookups.
struct Lookup<'a> {
    object: &'a Object,
    surface: SurfaceBake,
    tracer: Tracer,
    reach: f32,
}

impl Lookup<'_> {
    /// The irradiance the renderer draws at `probe` (module doc).
    fn at(&self, probe: &Probe) -> Vec3 {
        let g = probe.geometric_normal;
        let hit = [g, -g]
            .into_iter()
            .filter_map(|d| self.tracer.closest_hit(probe.point, d, self.reach))
            .min_by(|a, b| a.t.total_cmp(&b.t));
        let (corners, bary) = match hit {
            Some(h) => {
                let t = self.tracer.prims()[h.global as usize].triangle;
                let corners = self.object.mesh.triangles[t as usize];
                (
                    corners,
                    Vec3::new(1.0 - h.bary.x - h.bary.y, h.bary.x, h.bary.y),
                )
            }
            None => {
                let v = nearest_vertex(&self.object.mesh.positions, probe.point);
                ([v; 3], Vec3::X)
            }
        };
        self.surface.irradiance_at(corners, bary, probe.normal)
    }
}

fn nearest_vertex(positions: &[Vec3], p: Vec3) -> u32 {
    positions
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.distance_squared(p).total_cmp(&b.1.distance_squared(p)))
        .map_or(0, |(i, _)| i as u32)
}

/// Overwrites `estimates[i]` of every probe on an object that has a surface
/// bake in `surfaces` with that bake's value (module doc). `simplified` is
/// the scene the bakes were made on (its objects in the probes' order); a
/// bake made on another mesh is an error naming the object.
pub fn surface_estimates(
    simplified: &Scene,
    surfaces: &[SurfaceBake],
    probes: &[Probe],
    precision: Precision,
    estimates: &mut [Vec3],
) -> Result<()> {
    let lookups = lookups(simplified, surfaces, precision)?;
    for (probe, e) in probes.iter().zip(estimates.iter_mut()) {
        if let Some(Some(l)) = lookups.get(probe.object) {
            *e = l.at(probe);
        }
    }
    Ok(())
}

/// Per object of `scene`, its lookup where it has a surface bake.
fn lookups<'a>(
    scene: &'a Scene,
    surfaces: &[SurfaceBake],
    precision: Precision,
) -> Result<Vec<Option<Lookup<'a>>>> {
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(o, object)| {
            let Some(surface) = surfaces.iter().find(|s| s.object == object.name) else {
                return Ok(None);
            };
            check_mesh(object, surface)?;
            let corners = object
                .mesh
                .triangles
                .iter()
                .map(|t| t.map(|i| object.mesh.positions[i as usize]))
                .collect();
            let prims = (0..object.mesh.triangles.len() as u32)
                .map(|triangle| PrimRef {
                    object: o as u32,
                    triangle,
                })
                .collect();
            let size = object.mesh.bounds().size().length();
            Ok(Some(Lookup {
                object,
                surface: stored(surface, precision),
                tracer: Tracer::from_triangles(corners, prims)?,
                reach: 0.05 * size.max(1e-6),
            }))
        })
        .collect()
}

/// Refuses a surface bake made on another mesh than `object`'s.
pub fn check_mesh(object: &Object, surface: &SurfaceBake) -> Result<()> {
    let scale = object.mesh.bounds().size().max_element();
    let tolerance = 1e-5 * scale.max(1.0);
    if surface.matches_mesh(&object.mesh.positions, tolerance) {
        return Ok(());
    }
    Err(BakeError::InvalidSetting {
        setting: "surface bake",
        message: format!(
            "the surface bake of `{}` was made on another mesh ({} vertices; this scene's \
             simplified mesh has {}): bake this scene again",
            object.name,
            surface.vertex_count(),
            object.mesh.positions.len()
        ),
    })
}

/// The bake as stored at `precision`.
fn stored(surface: &SurfaceBake, precision: Precision) -> SurfaceBake {
    let mut s = surface.clone();
    if precision == Precision::F16 {
        for c in &mut s.coefficients {
            *c = f16::from_f32(*c).to_f32();
        }
    }
    s
}
