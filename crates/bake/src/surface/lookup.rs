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

/// Where a point of the full scan lies on the simplified mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Located {
    /// The simplified triangle.
    pub triangle: u32,
    /// Barycentric weights of its corners (one corner's alone where the
    /// rays missed and the nearest vertex stands in).
    pub bary: Vec3,
    /// Signed distance along the point's geometric normal to the simplified
    /// surface (positive where it lies outside the scan), `None` where the
    /// rays missed.
    pub offset: Option<f32>,
}

/// The simplified triangles of one object, for [`MeshLocator::locate`].
pub struct MeshLocator<'a> {
    mesh: &'a ivg_scene::Mesh,
    tracer: Tracer,
    reach: f32,
    /// Per vertex, a triangle it is a corner of (`u32::MAX`: none).
    triangle_of: Vec<u32>,
}

impl<'a> MeshLocator<'a> {
    /// The locator of `object`'s (simplified) mesh, object index `o`; a
    /// mesh without triangles is an error naming the object.
    pub fn new(object: &'a Object, o: usize) -> Result<MeshLocator<'a>> {
        let mesh = &object.mesh;
        if mesh.triangles.is_empty() {
            return Err(BakeError::InvalidSetting {
                setting: "surface bake",
                message: format!(
                    "`{}` has no triangles to read a surface bake on",
                    object.name
                ),
            });
        }
        let corners = mesh
            .triangles
            .iter()
            .map(|t| t.map(|i| mesh.positions[i as usize]))
            .collect();
        let prims = (0..mesh.triangles.len() as u32)
            .map(|triangle| PrimRef {
                object: o as u32,
                triangle,
            })
            .collect();
        let mut triangle_of = vec![u32::MAX; mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate().rev() {
            for &v in tri {
                triangle_of[v as usize] = t as u32;
            }
        }
        Ok(MeshLocator {
            mesh,
            tracer: Tracer::from_triangles(corners, prims)?,
            reach: 0.05 * mesh.bounds().size().length().max(1e-6),
            triangle_of,
        })
    }

    /// The corners of `located`'s triangle.
    pub fn corners(&self, located: &Located) -> [u32; 3] {
        self.mesh.triangles[located.triangle as usize]
    }

    /// The nearest hit of the rays `p ± t·g` (module doc), else the
    /// nearest vertex that is a corner.
    pub fn locate(&self, p: Vec3, g: Vec3) -> Located {
        let hit = [g, -g]
            .into_iter()
            .filter_map(|d| self.tracer.closest_hit(p, d, self.reach).map(|h| (d, h)))
            .min_by(|a, b| a.1.t.total_cmp(&b.1.t));
        if let Some((d, h)) = hit {
            return Located {
                triangle: self.tracer.prims()[h.global as usize].triangle,
                bary: Vec3::new(1.0 - h.bary.x - h.bary.y, h.bary.x, h.bary.y),
                offset: Some(h.t * d.dot(g).signum()),
            };
        }
        let v = self.nearest_corner(p);
        let triangle = self.triangle_of[v];
        let corner = self.mesh.triangles[triangle as usize]
            .iter()
            .position(|&c| c as usize == v)
            .unwrap_or(0);
        let mut bary = Vec3::ZERO;
        bary[corner] = 1.0;
        Located {
            triangle,
            bary,
            offset: None,
        }
    }

    /// The vertex nearest `p` among those that are corners (there is one:
    /// [`MeshLocator::new`] refuses a mesh without triangles).
    fn nearest_corner(&self, p: Vec3) -> usize {
        self.mesh
            .positions
            .iter()
            .enumerate()
            .filter(|(v, _)| self.triangle_of[*v] != u32::MAX)
            .min_by(|a, b| a.1.distance_squared(p).total_cmp(&b.1.distance_squared(p)))
            .map_or(0, |(v, _)| v)
    }
}

/// A simplified object with its surface bake, ready for lookups.
struct Lookup<'a> {
    surface: SurfaceBake,
    locator: MeshLocator<'a>,
}

impl Lookup<'_> {
    /// The irradiance the renderer draws at `probe` (module doc).
    fn at(&self, probe: &Probe) -> Vec3 {
        let at = self.locator.locate(probe.point, probe.geometric_normal);
        self.surface
            .irradiance_at(self.locator.corners(&at), at.bary, probe.normal)
    }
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

/// Per probe on an object with a surface bake in `surfaces`, its signed
/// distance to the simplified surface ([`Located::offset`]; `None` for
/// other probes and where the rays missed): where a surface bake's error
/// sits against how far the simplified mesh strays from the scan.
pub fn surface_offsets(
    simplified: &Scene,
    surfaces: &[SurfaceBake],
    probes: &[Probe],
) -> Result<Vec<Option<f32>>> {
    let lookups = lookups(simplified, surfaces, Precision::F32)?;
    Ok(probes
        .iter()
        .map(|probe| match lookups.get(probe.object) {
            Some(Some(l)) => l.locator.locate(probe.point, probe.geometric_normal).offset,
            _ => None,
        })
        .collect())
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
            Ok(Some(Lookup {
                surface: stored(surface, precision),
                locator: MeshLocator::new(object, o)?,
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
