//! Image metrics: how far one image is from another, as a viewer sees it and
//! as light.
//!
//! Displayed images are 8-bit sRGB, `width × height` RGB, top row first
//! (linear images go through [`LinearImage::display`] first, so a render and
//! a path-traced reference are compared as they would be shown). Then:
//!
//! - **ΔE** (CIE 1976, ΔE\*ab): sRGB → linear → XYZ (D65) → CIELAB, the
//!   Euclidean distance per pixel; mean, 95th percentile and maximum
//!   ([`ErrorStats`]). One ΔE ≈ 1 is a just-noticeable difference. The
//!   paper's Figure 4 reports mean and max ΔE in Lab; CIE76 is the plain Lab
//!   distance it names.
//! - **FLIP** (NVIDIA ꟻLIP, through nv-flip; feature `flip`): a perceptual
//!   error in [0, 1] at the default 67 pixels per degree; mean over the
//!   image. `compare` gives both, with heat maps of either error in
//!   FLIP's magma colour map.
//!
//! Linear images are measured as light with the noise-free estimator, pixels
//! in place of probes: [`ReferenceHalves::of_images`] and
//! [`ReferenceHalves::image_error`] (module doc of [`crate::estimator`]).

use crate::error::Result;
use crate::estimator::{ReferenceHalves, RelativeError};
use crate::image::LinearImage;

impl ReferenceHalves {
    /// The two independent halves of a path-traced image, one value per
    /// pixel.
    pub fn of_images(first: &LinearImage, second: &LinearImage) -> ReferenceHalves {
        ReferenceHalves::new(first.vectors(), second.vectors())
    }

    /// Noise-corrected relative error of a linear image against these
    /// halves of one of the same size.
    pub fn image_error(&self, image: &LinearImage) -> Result<RelativeError> {
        self.error(&image.vectors())
    }
}

/// Summary statistics of a per-pixel error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Mean over all pixels.
    pub mean: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

impl ErrorStats {
    /// Mean, 95th percentile (the order statistic at rank `0.95 (n − 1)`,
    /// rounded) and maximum of `values`; all zero for no values.
    pub fn of(values: &[f32]) -> ErrorStats {
        if values.is_empty() {
            return ErrorStats::default();
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f32::total_cmp);
        let p95 = sorted[((sorted.len() - 1) as f64 * 0.95).round() as usize];
        ErrorStats {
            mean: values.iter().map(|&v| f64::from(v)).sum::<f64>() / values.len() as f64,
            p95: f64::from(p95),
            max: f64::from(sorted[sorted.len() - 1]),
        }
    }
}

/// The ΔE at the top of the heat map's colour ramp.
pub const DELTA_E_HEAT_MAX: f32 = 20.0;

/// CIELAB (D65 white) of an 8-bit sRGB colour.
pub fn lab(srgb: [u8; 3]) -> [f32; 3] {
    let [r, g, b] = srgb.map(|c| ivg_scene::material::srgb_to_linear(f32::from(c) / 255.0));
    // IEC 61966-2-1 sRGB → XYZ, normalised by the D65 white point.
    let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
    let f = |t: f32| {
        const E: f32 = 216.0 / 24_389.0;
        const K: f32 = 24_389.0 / 27.0;
        if t > E {
            t.cbrt()
        } else {
            (K * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// ΔE\*ab (CIE 1976) between two Lab colours.
pub fn delta_e76(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(feature = "flip")]
pub use flip::{Comparison, compare, heat_map};

/// ΔE and FLIP of two displayed images, and their heat maps.
#[cfg(feature = "flip")]
mod flip {
    use super::{DELTA_E_HEAT_MAX, ErrorStats, delta_e76, lab};
    use crate::error::{MeasureError, Result};

    /// Two displayed images compared.
    #[derive(Clone, Debug)]
    pub struct Comparison {
        /// ΔE\*ab (CIE76) per pixel, summarised.
        pub delta_e: ErrorStats,
        /// Mean FLIP error.
        pub flip_mean: f64,
        /// ΔE heat map, 0 (black) to [`DELTA_E_HEAT_MAX`] and above (yellow-white).
        pub delta_e_heat: image::RgbImage,
        /// FLIP heat map.
        pub flip_heat: image::RgbImage,
    }

    /// Compares two displayed images of the same size (module doc).
    pub fn compare(reference: &image::RgbImage, test: &image::RgbImage) -> Result<Comparison> {
        if reference.dimensions() != test.dimensions() {
            return Err(MeasureError::SizeMismatch {
                reference: reference.dimensions(),
                test: test.dimensions(),
            });
        }
        let (w, h) = reference.dimensions();
        let delta: Vec<f32> = reference
            .pixels()
            .zip(test.pixels())
            .map(|(a, b)| delta_e76(lab(a.0), lab(b.0)))
            .collect();
        let flip = nv_flip::flip(
            nv_flip::FlipImageRgb8::with_data(w, h, reference.as_raw()),
            nv_flip::FlipImageRgb8::with_data(w, h, test.as_raw()),
            nv_flip::DEFAULT_PIXELS_PER_DEGREE,
        );
        let flip_mean = f64::from(nv_flip::FlipPool::from_image(&flip).mean());
        let flip_heat =
            image::RgbImage::from_raw(w, h, flip.apply_color_lut(&nv_flip::magma_lut()).to_vec())
                .unwrap_or_else(|| image::RgbImage::new(w, h));
        Ok(Comparison {
            delta_e: ErrorStats::of(&delta),
            flip_mean,
            delta_e_heat: heat_map(w, h, &delta, DELTA_E_HEAT_MAX),
            flip_heat,
        })
    }

    /// `values` (one per pixel, row-major) scaled by `max` through FLIP's
    /// magma colour map.
    pub fn heat_map(w: u32, h: u32, values: &[f32], max: f32) -> image::RgbImage {
        let unit: Vec<f32> = values.iter().map(|&v| (v / max).clamp(0.0, 1.0)).collect();
        let image = nv_flip::FlipImageFloat::with_data(w, h, &unit);
        image::RgbImage::from_raw(w, h, image.apply_color_lut(&nv_flip::magma_lut()).to_vec())
            .unwrap_or_else(|| image::RgbImage::new(w, h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Published Lab values of sRGB primaries and white (D65), to 0.05.
    #[test]
    fn lab_of_known_colours() {
        let cases = [
            ([255, 255, 255], [100.0, 0.0, 0.0]),
            ([0, 0, 0], [0.0, 0.0, 0.0]),
            ([255, 0, 0], [53.24, 80.09, 67.20]),
            ([0, 255, 0], [87.73, -86.18, 83.18]),
            ([0, 0, 255], [32.30, 79.19, -107.86]),
            ([128, 128, 128], [53.59, 0.0, 0.0]),
        ];
        for (rgb, want) in cases {
            let got = lab(rgb);
            for c in 0..3 {
                assert!(
                    (got[c] - want[c]).abs() < 0.05,
                    "{rgb:?}: {got:?}, want {want:?}"
                );
            }
        }
    }

    #[cfg(feature = "flip")]
    #[test]
    fn identical_images_have_no_error_and_a_change_is_measured() {
        let a = image::RgbImage::from_fn(32, 32, |x, y| {
            image::Rgb([(x * 8) as u8, (y * 8) as u8, 90])
        });
        let same = compare(&a, &a).unwrap();
        assert_eq!(same.delta_e.max, 0.0);
        assert!(same.flip_mean < 1e-6, "{}", same.flip_mean);
        let mut b = a.clone();
        for x in 0..16 {
            b.put_pixel(x, 5, image::Rgb([255, 255, 255]));
        }
        let diff = compare(&a, &b).unwrap();
        assert!(diff.delta_e.max > 20.0, "{:?}", diff.delta_e);
        assert!(diff.delta_e.mean > 0.0 && diff.delta_e.mean < diff.delta_e.max);
        assert!(diff.flip_mean > 0.0);
        assert!(compare(&a, &image::RgbImage::new(8, 8)).is_err());
    }

    #[test]
    fn percentiles_are_order_statistics() {
        let v: Vec<f32> = (0..=100).map(|i| i as f32).collect();
        let s = ErrorStats::of(&v);
        assert_eq!((s.mean, s.p95, s.max), (50.0, 95.0, 100.0));
    }

    #[test]
    fn images_are_measured_as_their_pixels() {
        let image = |v: f32| LinearImage {
            width: 2,
            height: 1,
            pixels: vec![[v, v, v], [2.0 * v; 3]],
        };
        let halves = ReferenceHalves::of_images(&image(1.0), &image(1.0));
        let e = halves.image_error(&image(1.1)).unwrap();
        assert!((e.rms() - 0.1).abs() < 1e-6, "{e}");
        assert_eq!(halves.first, [glam::Vec3::ONE, glam::Vec3::splat(2.0)]);
    }
}
