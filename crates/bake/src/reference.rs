//! Path-traced reference images: full global illumination (punctual lights'
//! direct light included, unlike the grids), for measuring what the
//! real-time renderer's grids and shadow maps cost in accuracy. The camera
//! model and the sampling are [`render_reference`]'s doc.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec3;
use ivg_scene::{Camera, Scene};
use rayon::prelude::*;

use crate::error::{BakeError, Result};
use crate::path::{PathTracer, TraceStats};
use crate::sampling::Rng;
use crate::settings::BakeSettings;
use ivg_measure::LinearImage;

/// The RNG group of reference-image pixels (grids use their index).
const PIXEL_GROUP: u64 = u64::MAX;

/// Largest image edge accepted.
pub const MAX_IMAGE_SIZE: u32 = 16384;

/// A reference image and what it cost.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// The image.
    pub image: LinearImage,
    /// Samples dropped because they were NaN or infinite.
    pub nan_samples: u64,
    /// Rays traced.
    pub rays: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Renders `scene` from `camera` at `width × height` with `spp` paths per
/// pixel: full global illumination, punctual lights' direct light included
/// (unlike the grids).
///
/// Camera model: glTF perspective, looking down the camera's local −Z with +Y
/// up, `yfov` the full vertical field of view, aspect ratio `width / height`.
/// Pixel `(x, y)` (row 0 at the top) is sampled `spp` times, uniformly jittered
/// inside the pixel, each sample one path ([`PathTracer::incoming`]); the pixel is
/// the mean radiance (linear RGB, the scene's radiance units). Bounces and the
/// environment come from the scene's bake settings
/// ([`BakeSettings::from_config`]). Pixel `p = x + width·y` uses its own RNG
/// stream, so images are identical for any thread count. Samples that come
/// out NaN or infinite are dropped (counted as zero) and reported; the
/// [`Reference`] carries the image with its cost and that count.
pub fn render_reference(
    scene: &Scene,
    camera: &Camera,
    width: u32,
    height: u32,
    spp: u32,
    seed: u64,
) -> Result<Reference> {
    let start = std::time::Instant::now();
    let bad = |setting, message: String| Err(BakeError::InvalidSetting { setting, message });
    if !(1..=MAX_IMAGE_SIZE).contains(&width) || !(1..=MAX_IMAGE_SIZE).contains(&height) {
        return bad(
            "size",
            format!("{width}×{height}: each side must be 1..={MAX_IMAGE_SIZE}"),
        );
    }
    if spp == 0 {
        return bad("spp", "must be at least 1".into());
    }
    if !(camera.yfov > 0.0 && camera.yfov < std::f32::consts::PI) {
        return bad("camera.yfov", format!("{} must be in (0, π)", camera.yfov));
    }
    if !camera.position.is_finite() || !camera.rotation.is_finite() {
        return bad("camera", "position and rotation must be finite".into());
    }
    let settings = BakeSettings::from_config(&scene.bake);
    settings.validate()?;
    let params = crate::path::PathParams {
        max_bounces: settings.max_bounces,
        rr_start_bounce: settings.rr_start_bounce,
        environment: settings.environment,
    };
    let tracer = PathTracer::new(scene)?;
    let tan = (camera.yfov * 0.5).tan();
    let aspect = width as f32 / height as f32;
    let rotation = camera.rotation.normalize();
    let nan = AtomicU64::new(0);
    let rays = AtomicU64::new(0);
    let pixels: Vec<[f32; 3]> = (0..width as u64 * height as u64)
        .into_par_iter()
        .map(|p| {
            let (x, y) = ((p % u64::from(width)) as f32, (p / u64::from(width)) as f32);
            let mut rng = Rng::for_item(seed, PIXEL_GROUP, p);
            let mut stats = TraceStats::default();
            let mut sum = Vec3::ZERO.as_dvec3();
            let mut dropped = 0;
            for _ in 0..spp {
                let sx = (2.0 * (x + rng.next_f32()) / width as f32 - 1.0) * tan * aspect;
                let sy = (1.0 - 2.0 * (y + rng.next_f32()) / height as f32) * tan;
                let dir = (rotation * Vec3::new(sx, sy, -1.0)).normalize();
                let (l, _) = tracer.incoming(camera.position, dir, &params, &mut rng, &mut stats);
                if l.is_finite() {
                    sum += l.as_dvec3();
                } else {
                    dropped += 1;
                }
            }
            nan.fetch_add(dropped, Ordering::Relaxed);
            rays.fetch_add(stats.rays(), Ordering::Relaxed);
            let m = (sum / f64::from(spp)).as_vec3();
            [m.x, m.y, m.z]
        })
        .collect();
    let nan_samples = nan.into_inner();
    if nan_samples > 0 {
        log::warn!("reference image: {nan_samples} NaN or infinite sample(s) dropped");
    }
    Ok(Reference {
        image: LinearImage {
            width,
            height,
            pixels,
        },
        nan_samples,
        rays: rays.into_inner(),
        seconds: start.elapsed().as_secs_f64(),
    })
}
