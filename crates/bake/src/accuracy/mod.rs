//! The accuracy instrument: how far an estimate of the indirect light is from
//! the truth, measured below the reference's own noise.
//!
//! - [`probe`]: probe points sampled by area on the surfaces the grids light,
//!   each with its shading normal, and the reference irradiance there
//!   path-traced on the full geometry as **two independent halves**.
//! - [`estimator`]: the noise-free relative error
//!   `Σ (a − r1)(a − r2) / Σ r1·r2` with its confidence interval, the split of
//!   a bake's error into Monte Carlo noise and bias (two bakes of different
//!   seeds), and the same estimator for linear HDR images (pixels in place of
//!   probes).
//! - [`normal_class`]: classes of shading normals (axis, face and body
//!   diagonals, downward) for errors that depend on direction.
//!
//! A grid set's estimate at the probes, in any reconstruction basis and
//! storage precision, is [`ivg_grid::grid_estimates`].
//!
//! ```
//! use glam::Vec3;
//! use ivg_bake::accuracy::ReferenceHalves;
//!
//! // Two noisy halves of the truth 1.0 and an estimate 10% high.
//! let first = vec![Vec3::splat(1.2), Vec3::splat(0.8), Vec3::splat(1.1), Vec3::splat(0.9)];
//! let second = vec![Vec3::splat(0.9), Vec3::splat(1.1), Vec3::splat(0.8), Vec3::splat(1.2)];
//! let halves = ReferenceHalves { first, second };
//! let error = halves.error(&[Vec3::splat(1.1); 4])?;
//! println!("relative RMS error {error}");
//! # Ok::<(), ivg_bake::BakeError>(())
//! ```
//!
//! Why two halves rather than one better reference: a reference good enough
//! to be "the truth" for a converged bake costs many times the bake; the
//! cross-term cancels the halves' noise instead, so a reference of a few
//! hundred paths per probe ranks estimates whose errors are far below its
//! own noise (the study and report use exactly this).

pub mod estimator;
pub mod normal_class;
pub mod probe;

pub use estimator::{ErrorDifference, ErrorSplit, ReferenceHalves, RelativeError};
pub use ivg_grid::{Probe, grid_estimates};
pub use normal_class::NormalClass;
pub use probe::{Instrument, ProbeSet, ProbeSettings};
