//! Automatic exposure on the GPU (`exposure.wgsl`, the roll-off in
//! `tonemap.wgsl`) against its CPU twins [`auto_exposure_of`] and
//! [`rolloff`], its reproducibility for headless captures, its smoothing,
//! and the first image of the built-in room: at the manual default
//! (exposure 1) the spot blows a fifth of the view to white; with automatic
//! exposure at most 2% of the pixels are burnt out (240 of 255 or more in
//! every channel), and the rest keeps the exposure of its log-average.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use ivg_render::tonemap::{AutoExposure, auto_exposure_of, rolloff};
use ivg_render::{LightMode, RenderOptions, Renderer, RendererSettings, ToneMap};
use ivg_testdata::gpu::*;

const W: u32 = 160;
const H: u32 = 120;

/// Share of pixels whose brightest channel is at least `code` of 255.
fn saturated(image: &image::RgbaImage, code: u8) -> f64 {
    let n = image
        .pixels()
        .filter(|p| p.0[..3].iter().any(|&c| c >= code))
        .count();
    n as f64 / f64::from(image.width() * image.height())
}

/// Share of pixels burnt out: at least `code` of 255 in every channel.
fn burnt_out(image: &image::RgbaImage, code: u8) -> f64 {
    let n = image
        .pixels()
        .filter(|p| p.0[..3].iter().all(|&c| c >= code))
        .count();
    n as f64 / f64::from(image.width() * image.height())
}

/// The built-in room (simplified) with its preview-quality grids at a few
/// samples: enough indirect light that the dark part of the room counts.
fn built_in_room(gpu: &ivg_render::GpuContext) -> (Renderer, ivg_scene::Camera) {
    let (scene, _) = ivg_scene::simplify::simplify_scene(&ivg_scene::default_scene());
    let settings = ivg_bake::BakeSettings {
        samples_per_vertex: 16,
        ..ivg_bake::BakeSettings::preview()
    };
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let baked = ivg_bake::bake_with_progress(&scene, &settings, &|_, _| {}, &cancel).unwrap();
    let mut r =
        Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
    r.set_grids(&baked.grids).unwrap();
    let camera = scene.cameras.first().cloned().unwrap();
    (r, camera)
}

#[test]
fn gpu_exposure_matches_the_cpu_twin_and_tames_the_built_in_spot() {
    let Some(gpu) = gpu() else { return };
    let (mut r, camera) = no_wgpu_errors(&gpu, || built_in_room(&gpu));
    let auto = AutoExposure::snap();
    for light in [LightMode::Direct, LightMode::Both] {
        let base = RenderOptions {
            light,
            ..RenderOptions::linear()
        };
        let linear = r.capture_linear(&camera, &base, W, H).unwrap();
        let rgb: Vec<[f32; 3]> = linear.pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();
        let cpu = auto_exposure_of(&rgb, W, H, &auto).unwrap();
        // The tone-map pass applies the exposure the GPU measured.
        let options = RenderOptions {
            auto_exposure: Some(auto),
            ..base
        };
        let exposed = r.capture_linear(&camera, &options, W, H).unwrap();
        let gpu_state = r.measured_exposure().unwrap();
        assert_eq!(gpu_state.samples, cpu.samples, "{light:?}");
        assert!(
            (gpu_state.log_average - cpu.log_average).abs() < 1e-3,
            "{light:?}: GPU {gpu_state:?}, CPU {cpu:?}"
        );
        // The percentile may fall in the neighbouring ¼-EV bin when a
        // sample sits on a bin edge (GPU and CPU log2 differ in the last bit).
        let ev = (gpu_state.exposure / cpu.exposure).log2().abs();
        assert!(ev < 1e-3, "{light:?}: GPU {gpu_state:?}, CPU {cpu:?}");
        let bins = (gpu_state.highlight / cpu.highlight).log2().abs();
        assert!(
            bins < 1e-3 || (bins - 0.25).abs() < 1e-3,
            "{light:?}: GPU {gpu_state:?}, CPU {cpu:?}"
        );
        // Exposure, then the roll-off of what lies above the knee.
        let e = gpu_state.exposure;
        for (a, b) in linear.pixels.iter().zip(&exposed.pixels) {
            let want = rolloff(a.map(|c| c * e), e * gpu_state.highlight, auto.headroom);
            for c in 0..3 {
                assert!(
                    (b[c] - want[c]).abs() <= 1e-4 * want[c].abs().max(1.0),
                    "{a:?} → {b:?}, want {want:?}"
                );
            }
        }
    }

    // The first image: manual exposure 1 against automatic exposure.
    let both = RenderOptions::default();
    let manual = saturated(&r.capture_srgb(&camera, &both, W, H).unwrap(), 250);
    let auto_options = RenderOptions {
        auto_exposure: Some(auto),
        ..both
    };
    let shot = r.capture_srgb(&camera, &auto_options, W, H).unwrap();
    let automatic = burnt_out(&shot, 240);
    let state = r.measured_exposure().unwrap();
    eprintln!(
        "built-in room: pixels within 5 codes of white at manual exposure 1 {:.1}%; \
         burnt out (≥ 240 in every channel) with automatic exposure {:.2}% (exposure {:.3}, \
         98th-percentile luminance {:.3})",
        manual * 100.0,
        automatic * 100.0,
        state.exposure,
        state.highlight
    );
    assert!(
        manual > 0.10,
        "the manual default is expected to blow out ({manual})"
    );
    assert!(
        automatic <= 0.02,
        "automatic exposure leaves {:.1}% burnt out",
        automatic * 100.0
    );
    // The rest is not darkened to make room: the exposure is the
    // log-average's, middle grey.
    let key = (auto.key.log2() - state.log_average).exp2();
    assert!((state.exposure / key - 1.0).abs() < 1e-4, "{state:?}");
    // Not dark either: the median pixel is well above black.
    let mut luma: Vec<u8> = shot.pixels().map(|p| p.0[1]).collect();
    luma.sort_unstable();
    assert!(
        luma[luma.len() / 2] > 40,
        "median green {}",
        luma[luma.len() / 2]
    );

    // Reproducible: the same frame gives the same bytes after another view.
    let again = {
        let other = ivg_scene::Camera {
            position: camera.position * 0.5,
            ..camera.clone()
        };
        r.capture_srgb(&other, &auto_options, W, H).unwrap();
        r.capture_srgb(&camera, &auto_options, W, H).unwrap()
    };
    assert_eq!(shot, again);
}

/// With `blend < 1` the exposure moves from the previous one towards this
/// frame's in EV: `log2 e = mix(log2 e_prev, log2 e_target, blend)`.
#[test]
fn smoothed_exposure_blends_in_ev() {
    let Some(gpu) = gpu() else { return };
    let scene = scene(
        vec![floor(4.0)],
        vec![grey("floor", 0.5)],
        vec![],
        vec![point(glam::Vec3::new(0.0, 1.5, 0.0), 4.0)],
    );
    let mut r =
        Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
    let camera = ivg_scene::Camera::framing(&scene.bounds());
    let measure = |r: &mut Renderer, exposure_scale: f32, auto: AutoExposure| {
        // Brighter light, same view: the target exposure scales by 1/k.
        let mut lights = scene.lights.clone();
        lights[0].intensity *= exposure_scale;
        r.set_lights(&lights);
        let options = RenderOptions {
            auto_exposure: Some(auto),
            tone_map: ToneMap::None,
            ..RenderOptions::default()
        };
        r.capture_srgb(&camera, &options, 64, 48).unwrap();
        r.measured_exposure().unwrap().exposure
    };
    let first = measure(&mut r, 1.0, AutoExposure::snap());
    let target = measure(&mut r, 16.0, AutoExposure::snap());
    assert!(
        (target / first * 16.0 - 1.0).abs() < 1e-3,
        "{first} {target}"
    );
    measure(&mut r, 1.0, AutoExposure::snap());
    let half = AutoExposure {
        blend: 0.5,
        ..AutoExposure::snap()
    };
    let blended = measure(&mut r, 16.0, half);
    // Halfway in EV between e and e/16: e/4.
    assert!(
        (blended / first * 4.0 - 1.0).abs() < 1e-3,
        "{first} {blended}"
    );
    let s = AutoExposure::smoothed(1.0 / 60.0, 0.5);
    assert!((s.blend - (1.0 - (-1.0f32 / 30.0).exp())).abs() < 1e-6);
    assert_eq!(AutoExposure::smoothed(0.1, 0.0).blend, 1.0);
}
