//! Measuring ivg's light: the one linear image type with its OpenEXR file
//! ([`image`]), shared by path-traced references, render captures and the
//! command line's comparisons.

pub mod error;
pub mod image;

pub use error::{MeasureError, Result};
pub use image::{LinearImage, read_image, write_image};
