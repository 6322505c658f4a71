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
//! - [`image`]: the one linear image type, shared by path-traced references,
//!   render captures and the command line's comparisons, and its OpenEXR file.
//!
//! ```
//! use glam::Vec3;
//! use ivg_measure::ReferenceHalves;
//!
//! // Two noisy halves of the truth 1.0 and an estimate 10% high.
//! let first = vec![Vec3::splat(1.2), Vec3::splat(0.8), Vec3::splat(1.1), Vec3::splat(0.9)];
//! let second = vec![Vec3::splat(0.9), Vec3::splat(1.1), Vec3::splat(0.8), Vec3::splat(1.2)];
//! let halves = ReferenceHalves { first, second };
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
pub mod normal_class;

pub use error::{MeasureError, Result};
pub use estimator::{ErrorDifference, ErrorSplit, ReferenceHalves, RelativeError};
pub use image::{LinearImage, read_image, write_image};
pub use normal_class::NormalClass;
