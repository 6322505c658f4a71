//! Measures geometry-aware interpolation and vertex relocation against the
//! paper's plain trilinear lookup with the accuracy instrument
//! (noise-corrected relative RMS error at surface probes, 95% interval).
//!
//! ```text
//! cargo run --release -p ivg-bake --example leaks -- SCENE [PATHS] [PROBES] [REF] [RES]
//! ```
//!
//! Bakes `SCENE` twice with `PATHS` paths per vertex — relocation off
//! (the old bake) and on (the default) — places `PROBES` probes on the
//! gridded surfaces with `REF` reference paths per half, and prints the error
//! of each bake read plainly and geometry-aware, then a sweep of the
//! interpolation settings on the relocated bake (how the defaults were
//! chosen). Each row ends with its paired difference from the default on
//! the same probes (`Δe²`, 95%): "larger" or "smaller" only where the
//! interval excludes zero. A scene without any grid gets a `RES³` 3D grid
//! (margin 0.05) per object. Errors are in the basis the renderer draws by
//! default.

mod support;

use ivg_bake::Relocation;
use ivg_bake::accuracy::{Instrument, ProbeSettings, RelativeError, grid_estimates};
use ivg_bake::{BakeSettings, bake};
use ivg_grid::grid::with_interpolation;
use ivg_grid::{BakedGrid, Basis, GridFilter, Interpolation, Precision};
use ivg_testdata::example::ExampleArgs;

fn show(e: &RelativeError) -> String {
    let [lo, hi] = e.rms_ci();
    format!(
        "{:6.2}% [{:6.2}, {:6.2}]",
        100.0 * e.rms(),
        100.0 * lo,
        100.0 * hi
    )
}

/// Geometry-aware weights with the side test switched off (a ramp far
/// wider than any scene): validity alone.
const VALIDITY_ONLY: Interpolation = Interpolation {
    filter: GridFilter::GeometryAware,
    normal_offset: 0.0,
    side_tolerance: 1e6,
    extrapolation: 0.0,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = ExampleArgs::from_env();
    let path = args.scene("usage: leaks SCENE [PATHS] [PROBES] [REF] [RES]")?;
    let paths: u32 = args.number(2, 1024);
    let probes: usize = args.number(3, 2048);
    let reference: u32 = args.number(4, 256);
    let scene = support::scene_with_grids(path, args.number(5, 8))?;
    let new_settings = support::study_settings(&scene, paths);
    let old_settings = BakeSettings {
        relocation: Relocation::OFF,
        ..new_settings
    };
    let start = std::time::Instant::now();
    let old = bake(&scene, &old_settings)?;
    let new = bake(&scene, &new_settings)?;
    let relocated: usize = new.report.grids.iter().map(|g| g.relocated).sum();
    let vertices: usize = new.report.grids.iter().map(|g| g.vertices).sum();
    let invalid = |b: &ivg_bake::Bake| b.report.grids.iter().map(|g| g.invalid).sum::<usize>();
    println!(
        "{}: {} grids, {vertices} vertices, {paths} paths per vertex, two bakes in {:.1} s; \
         relocated {relocated}; invalid {} without relocation, {} with",
        path.display(),
        new.grids.len(),
        start.elapsed().as_secs_f64(),
        invalid(&old),
        invalid(&new)
    );
    let instrument = Instrument::new(&scene, &new_settings)?;
    let set = instrument.probe_set(&ProbeSettings {
        count: probes,
        paths_per_half: reference,
        ..ProbeSettings::standard()
    })?;
    println!(
        "{} probes ({} buried draws redrawn), {reference} reference paths per half, {:.1} s; \
         reference self-noise {}",
        set.probes.len(),
        set.buried,
        set.seconds,
        show(&set.reference.self_noise()?)
    );
    let basis = new.grids.first().map_or(Basis::Paper, Basis::default_for);
    // Probe classes by shading normal: floors (up), ceilings (down), walls
    // (horizontal, axis-aligned) and the rest (slanted faces, curved scans).
    let class = |n: glam::Vec3| -> usize {
        if n.y > 0.95 {
            0
        } else if n.y < -0.95 {
            1
        } else if n.y.abs() < 0.05 && n.abs().max_element() > 0.95 {
            2
        } else {
            3
        }
    };
    let counts: Vec<usize> = (0..4)
        .map(|c| set.probes.iter().filter(|p| class(p.normal) == c).count())
        .collect();
    println!(
        "basis {basis}; relative RMS error, 95% interval, mean estimate / reference; \
         then by class: up ({}), down ({}), walls ({}), other ({}) probes",
        counts[0], counts[1], counts[2], counts[3]
    );
    let configurations = [
        (
            "plain trilinear, no relocation (old)",
            &old,
            Interpolation::TRILINEAR,
        ),
        (
            "geometry-aware, no relocation",
            &old,
            Interpolation::DEFAULT,
        ),
        (
            "plain trilinear, relocation",
            &new,
            Interpolation::TRILINEAR,
        ),
        (
            "geometry-aware + relocation (new default)",
            &new,
            Interpolation::DEFAULT,
        ),
        (
            "geometry-aware + relocation, extrapolated",
            &new,
            Interpolation::EXTRAPOLATED,
        ),
        ("validity only, no relocation", &old, VALIDITY_ONLY),
        ("validity only, relocation", &new, VALIDITY_ONLY),
    ];
    let estimate =
        |grids: &[BakedGrid]| grid_estimates(&scene, grids, &set.probes, basis, Precision::F16);
    let default = estimate(&new.grids)?;
    println!("each row: against the default, the paired difference of relative MSE (Δe², 95%)");
    for (name, bake, i) in configurations {
        let grids = with_interpolation(&bake.grids, i);
        let e = estimate(&grids)?;
        let mean = set.reference.mean();
        let ratio = e.iter().map(|a| a.element_sum()).sum::<f32>()
            / mean.iter().map(|r| r.element_sum()).sum::<f32>();
        let mut line = format!(
            "  {name:44} {} ×{ratio:.3}",
            show(&set.reference.error(&e)?)
        );
        for (c, &count) in counts.iter().enumerate() {
            if count > 1 {
                let part = set
                    .reference
                    .error_where(&e, |k| class(set.probes[k].normal) == c)?;
                line += &format!(" | {:5.1}%", 100.0 * part.rms());
            }
        }
        println!("{line} | {}", set.reference.difference(&e, &default)?);
    }
    println!(
        "sweep on the relocated bake (normal offset h, side tolerance ε in cells, extrapolation α):"
    );
    let sweep = [0.0, 0.1, 0.25, 0.5]
        .into_iter()
        .flat_map(|h| [0.05, 0.1, 0.25, 0.5].map(|e| (h, e, 0.0)))
        .chain(
            [0.25, 0.5, 0.75, 1.0]
                .into_iter()
                .flat_map(|a| [0.1, 0.25, 0.5].map(|e| (0.0, e, a))),
        );
    for (normal_offset, side_tolerance, extrapolation) in sweep {
        let i = Interpolation {
            filter: GridFilter::GeometryAware,
            normal_offset,
            side_tolerance,
            extrapolation,
        };
        let e = estimate(&with_interpolation(&new.grids, i))?;
        println!(
            "  h {normal_offset:4} ε {side_tolerance:4} α {extrapolation:4}  {}  {}",
            show(&set.reference.error(&e)?),
            set.reference.difference(&e, &default)?
        );
    }
    Ok(())
}
