//! An estimate's error split by object, and by the two kinds of surface a
//! room holds: the **scans** (everything lit by a 3D grid: statues, props)
//! and the **room** (objects lit by their own 2D grid: walls, floors,
//! ceilings).
//!
//! Why: probes are drawn by area, so an area-weighted figure is the walls'
//! figure; a statue covering 2% of the surface hides in it. Within one
//! object probes count alike (they were drawn by area within it); the two
//! groups and the whole weigh each object by its area share (the probe
//! set's strata), so every figure here is an unbiased estimate of the error
//! its surface has.

use glam::Vec3;
use ivg_measure::{RelativeError, Result};
use ivg_scene::{GridSpec, Scene};

use super::ProbeSet;

/// One object's error.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectError {
    /// Index in `scene.objects`.
    pub object: usize,
    /// Its name.
    pub name: String,
    /// Whether it is lit by a 3D grid (module doc).
    pub scan: bool,
    /// Its error (relative RMS, interval, probe count).
    pub error: RelativeError,
}

/// An estimate's error overall, per group and per object (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorsByObject {
    /// Over every probe, area-weighted.
    pub overall: RelativeError,
    /// Over the scans' probes, area-weighted; `None` without a scan (or
    /// with a zero reference on them).
    pub scans: Option<RelativeError>,
    /// Over the room's probes, area-weighted; `None` without a 2D grid (or
    /// with a zero reference on them).
    pub room: Option<RelativeError>,
    /// Every object with a probe, in scene order.
    pub objects: Vec<ObjectError>,
}

/// The groups' names in tables.
pub const SCANS: &str = "the scans (3D grids, surfaces)";
/// See [`SCANS`].
pub const ROOM: &str = "the room (2D grids)";
/// See [`SCANS`].
pub const OVERALL: &str = "overall (area-weighted)";

impl ErrorsByObject {
    /// The scans, the room and overall, each with its name in tables
    /// ([`SCANS`], [`ROOM`], [`OVERALL`]).
    pub fn groups(&self) -> [(&'static str, Option<&RelativeError>); 3] {
        [
            (SCANS, self.scans.as_ref()),
            (ROOM, self.room.as_ref()),
            (OVERALL, Some(&self.overall)),
        ]
    }

    /// The object with the largest error.
    pub fn worst(&self) -> Option<&ObjectError> {
        self.objects
            .iter()
            .max_by(|a, b| a.error.rms().total_cmp(&b.error.rms()))
    }
}

/// Whether object `o` of `scene` is lit by a 3D grid (its own or one that
/// encloses it) rather than its own 2D grid.
pub fn is_scan(scene: &Scene, o: usize) -> bool {
    !matches!(scene.objects[o].grid, Some(GridSpec::Planar { .. }))
}

/// The error of `estimate` (one value per probe of `set`) on `scene`'s
/// objects (module doc).
pub fn errors_by_object(
    scene: &Scene,
    set: &ProbeSet,
    estimate: &[Vec3],
) -> Result<ErrorsByObject> {
    let reference = &set.reference;
    let object: Vec<usize> = set.probes.iter().map(|p| p.object).collect();
    let scan = |i: usize| is_scan(scene, object[i]);
    let per_object = reference.error_by(estimate, &object, scene.objects.len())?;
    let objects = per_object
        .into_iter()
        .enumerate()
        .filter_map(|(o, e)| {
            Some(ObjectError {
                object: o,
                name: scene.objects[o].name.clone(),
                scan: is_scan(scene, o),
                error: e?,
            })
        })
        .collect();
    // None without a probe in the group, or with a zero reference there.
    let group = |want: bool| reference.error_where(estimate, |i| scan(i) == want).ok();
    Ok(ErrorsByObject {
        overall: reference.error(estimate)?,
        scans: group(true),
        room: group(false),
        objects,
    })
}
