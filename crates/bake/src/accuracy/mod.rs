//! The accuracy instrument: how far an estimate of the indirect light is from
//! the truth, measured below the reference's own noise.
//!
//! - [`probe`]: probe points sampled by area on the surfaces the grids light,
//!   each with its shading normal, and the reference irradiance there
//!   path-traced on the full geometry as **two independent halves**.
//! - the estimator ([`ReferenceHalves`], [`RelativeError`], [`ErrorSplit`],
//!   [`ErrorDifference`]) and [`NormalClass`], re-exported from
//!   [`ivg_measure`]: the noise-free relative error
//!   `Σ (a − r1)(a − r2) / Σ r1·r2` with its confidence interval, its split
//!   into noise and bias, and classes of shading normals (its crate doc
//!   has an example, and why two halves).
//!
//! - [`errors_by_object`]: an estimate's error per object, for the scans
//!   (lit by 3D grids) and the room (lit by 2D grids), and overall.
//!
//! A grid set's estimate at the probes, in any reconstruction basis and
//! storage precision, is [`ivg_grid::grid_estimates`].

mod by_object;
pub mod probe;

pub use by_object::{ErrorsByObject, ObjectError, errors_by_object, is_scan};
pub use ivg_grid::{Probe, grid_estimates};
pub use ivg_measure::{ErrorDifference, ErrorSplit, NormalClass, ReferenceHalves, RelativeError};
/// Names of the groups of [`ErrorsByObject`] in tables.
pub mod group {
    pub use super::by_object::{OVERALL, ROOM, SCANS};
}
pub use probe::{Instrument, ProbeSet, ProbeSettings};
