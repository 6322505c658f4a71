//! Bake → render → compare: the Cornell box scan, every object with a 12³
//! 3D grid, baked by the path tracer and drawn by the renderer (direct +
//! indirect: the light's emission is drawn, the grids hold everything else)
//! against the path-traced reference image of the same view. Skips without
//! the shared Cornell box or a graphics adapter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use glam::Vec3;
use ivg_bake::BakeSettings;
use ivg_grid::Interpolation;
use ivg_render::{RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Camera, GridSize, GridSpec};
use ivg_testdata::gpu::{gpu, no_wgpu_errors};

/// The Cornell box, every object with a 12³ 3D grid, baked and rendered
/// (direct + indirect: the light's emission is drawn, the grids hold
/// everything else) against the path-traced reference of the same view.
/// Run with `cargo test -p ivg-tests --test cornell -- --nocapture`
/// to see the figures.
#[test]
fn cornell_box_matches_the_reference() {
    let Some(path) = ivg_testdata::asset("cornell/CornellBox-Original.obj") else {
        return;
    };
    let Some(gpu) = gpu() else { return };
    let mut scene = ivg_scene::load(&path).unwrap();
    for o in &mut scene.objects {
        o.grid = Some(GridSpec::Volume {
            resolution: GridSize::Vertices([12, 12, 12]),
            margin: 0.05,
        });
    }
    let settings = BakeSettings {
        samples_per_vertex: 256,
        ..BakeSettings::preview()
    };
    // The paper's lookup for comparison: no relocation, plain trilinear.
    let old_settings = BakeSettings {
        relocation: ivg_bake::Relocation::OFF,
        interpolation: Interpolation::TRILINEAR,
        emissive_direct: ivg_scene::EmissiveDirect::Baked,
        ..settings
    };
    let camera = Camera::look_at(
        "front",
        Vec3::new(0.0, 1.0, 3.4),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::Y,
        0.8,
    );
    let (w, h) = (64, 64);
    let reference = ivg_bake::render_reference(&scene, &camera, w, h, 256, 3)
        .unwrap()
        .image;
    let measure = |settings: &BakeSettings| {
        let baked = ivg_bake::bake(&scene, settings).unwrap();
        let (image, report) = no_wgpu_errors(&gpu, || {
            let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())
                .unwrap();
            r.set_grids(&baked.grids).unwrap();
            let image = r
                .capture_linear(&camera, &RenderOptions::linear(), w, h)
                .unwrap();
            (image, r.report())
        });
        assert!(report.variants.iter().any(|v| v.contains("grid")));
        let luminance = |c: [f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        let (mut sum_abs, mut sum_ref, mut sum_got, mut sum_rel, mut n) = (0.0, 0.0, 0.0, 0.0, 0);
        for y in 0..h {
            for x in 0..w {
                let r = luminance(reference.pixels[(y * w + x) as usize]);
                let g = image.get(x, y).unwrap();
                let g = luminance([g[0], g[1], g[2]]);
                // Skip the background and the light itself (emission, drawn
                // exactly by both): what remains is the grids' indirect light.
                if !(0.01..5.0).contains(&r) {
                    continue;
                }
                sum_abs += (g - r).abs();
                sum_ref += r;
                sum_got += g;
                sum_rel += (g - r).abs() / r;
                n += 1;
            }
        }
        (
            sum_rel / n as f32,
            sum_abs / sum_ref,
            sum_got / sum_ref - 1.0,
            n,
        )
    };
    let (old_rel, old_normalised, old_bias, _) = measure(&old_settings);
    let (mean_rel, normalised, bias, n) = measure(&settings);
    eprintln!(
        "Cornell {w}×{h}, {n} lit pixels: mean relative error {mean_rel:.3}, \
         Σ|render − reference| / Σ reference {normalised:.3}, bias {bias:+.3}; \
         the paper's lookup (no relocation, trilinear): {old_rel:.3}, {old_normalised:.3}, \
         {old_bias:+.3}"
    );
    assert!(n > (w * h / 2) as usize, "only {n} lit pixels");
    // Measured on lavapipe with the paper's lookup (12³ grids, 256 samples
    // per vertex, reference 256 spp): mean relative error 0.337, normalised
    // 0.331, bias −0.046
    // (at 4³ grids: 0.60 and −0.45; at 8³: 0.46 and −0.17). The error is
    // the grids' resolution, not the formula: 12 vertices over the 2 m box
    // cannot hold the boxes' contact shadows or the light's falloff near the
    // ceiling, and each wall's vertices behind it are filled from their
    // neighbours and blend into the wall's lookups; the Cornell surfaces are
    // axis-aligned (where the paper's formula is exact) except the boxes'
    // ±17° rotations, where its n³ weights lose under 10%. What remains is
    // noise (the reference contributes ~0.02). Bounds: the measurement plus
    // ~35%, so another seed or adapter passes while a lost, misplaced or
    // mis-packed grid (bias −1 for black, errors ≫ 0.5) fails. With
    // relocation and the geometry-aware lookup (the defaults, asserted
    // below): 0.290, 0.291, bias +0.076 (the paper's lookup 0.331, 0.326,
    // −0.035 in the same run; no interval, so no ranking is claimed).
    assert!(mean_rel < 0.45, "mean relative error {mean_rel}");
    assert!(normalised < 0.45, "normalised error {normalised}");
    assert!(bias.abs() < 0.15, "bias {bias}");
}
