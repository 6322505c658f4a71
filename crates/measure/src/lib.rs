//! Measuring ivg's light: how far an estimate of the light is from the
//! truth, below the reference's own noise, at probe points and in images.
//!
//! Modules:
//! - [`estimator`]: the noise-free relative error `Σ (a − r1)(a − r2) / Σ r1·r2`
//!   against a reference in two independent halves, with its confidence
//!   interval; the split of a bake's error into noise and bias; paired
//!   differences of two estimates.
//! - [`normal_class`]: classes of shading normals (axis, face and body
//!   diagonals, downward) for errors that depend on direction.
//! - [`image`]: the one linear image type (RGB `[f32; 3]`,
//!   top row first), shared by path-traced references, render captures and
//!   the command line's comparisons, its OpenEXR file and its display as
//!   8-bit sRGB.
//! - [`metrics`]: image metrics — CIELAB and ΔE76 with percentiles, ꟻLIP
//!   and heat maps (feature `flip`), and the noise-corrected relative error
//!   of linear images against a two-half reference.
//! - `plot` (feature `plot`): PNG bar charts, scatter plots, curves with
//!   error bars and stacked bars for reports.
//!
//! Features, both off by default so that the baker and the renderer build
//! neither: `flip` (nv-flip) and `plot` (plotters with a bundled font).
//!
//! ```
//! use glam::Vec3;
//! use ivg_measure::ReferenceHalves;
//!
//! // Two noisy halves of the truth 1.0 and an estimate 10% high.
//! let first = vec![Vec3::splat(1.2), Vec3::splat(0.8), Vec3::splat(1.1), Vec3::splat(0.9)];
//! let second = vec![Vec3::splat(0.9), Vec3::splat(1.1), Vec3::splat(0.8), Vec3::splat(1.2)];
//! let halves = ReferenceHalves::new(first, second);
//! let error = halves.error(&[Vec3::splat(1.1); 4])?;
//! println!("relative RMS error {error}");
//! # Ok::<(), ivg_measure::MeasureError>(())
//! ```
//!
//! Why two halves rather than one better reference: a reference good enough
//! to be "the truth" for a converged bake costs many times the bake; the
//! cross-term cancels the halves' noise instead, so a reference of a few
//! hundred paths per probe ranks estimates whose errors are far below its
//! own noise (the study and report use exactly this).

pub mod error;
pub mod estimator;
pub mod image;
pub mod metrics;
pub mod normal_class;
#[cfg(feature = "plot")]
pub mod plot;

pub use self::image::{LinearImage, read_image, write_image};
pub use error::{MeasureError, Result};
pub use estimator::{ErrorDifference, ErrorSplit, ReferenceHalves, RelativeError, Strata};
pub use normal_class::{NormalClass, error_by_class};
