//! Renders a scene's grids the paper's way (plain trilinear, no vertex
//! relocation) and the default way (geometry-aware lookup, relocation)
//! as linear OpenEXR images, for comparison with an independent path
//! tracer's image of the same camera (scripts/leak-check compares them with
//! Mitsuba 3 face by face).
//!
//! ```text
//! cargo run --release -p ivg-render --example leak_images -- SCENE OUT_DIR [PATHS] [SIZE]
//! ```
//!
//! Writes `OUT_DIR/plain.exr` and `OUT_DIR/default.exr` (direct + indirect
//! light, exposure 1, `SIZE`² pixels, the scene's first camera), both from
//! bakes with `PATHS` paths per vertex and seed 1, and the two halves of the
//! default: `aware-only.exr` (geometry-aware lookup without relocation)
//! and `relocation-only.exr` (plain lookup of the relocated bake), and
//! `emission-baked.exr`: the default with the emitters' direct light baked
//! into the grids instead of drawn per frame, and `direct.exr`: the
//! default's direct light alone (emission and the emitters drawn per frame).

use ivg_bake::Relocation;
use ivg_bake::{BakeSettings, bake};
use ivg_grid::Interpolation;
use ivg_grid::grid::with_interpolation;
use ivg_render::{GpuContext, LightMode, RenderOptions, Renderer, RendererSettings};
use ivg_testdata::example::ExampleArgs;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    const USAGE: &str = "usage: leak_images SCENE OUT_DIR [PATHS] [SIZE]";
    let args = ExampleArgs::from_env();
    let path = args.scene(USAGE)?;
    let out = std::env::args().nth(2).ok_or(USAGE)?;
    let paths: u32 = args.number(3, 4096);
    let size: u32 = args.number(4, 400);
    let scene = ivg_scene::load(path)?;
    let camera = scene
        .cameras
        .first()
        .ok_or("the scene has no camera")?
        .clone();
    let settings = BakeSettings {
        samples_per_vertex: paths,
        seed: 1,
        ..BakeSettings::from_config(&scene.bake)
    };
    let paper = BakeSettings {
        relocation: Relocation::OFF,
        ..settings
    };
    let emission_baked = BakeSettings {
        emissive_direct: ivg_scene::EmissiveDirect::Baked,
        ..settings
    };
    let gpu = GpuContext::headless()?;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())?;
    let options = RenderOptions {
        light: LightMode::Both,
        ..RenderOptions::linear()
    };
    std::fs::create_dir_all(&out)?;
    for (name, bake_settings, lookup) in [
        ("plain", &paper, Interpolation::TRILINEAR),
        ("default", &settings, Interpolation::DEFAULT),
        ("aware-only", &paper, Interpolation::DEFAULT),
        ("extrapolated", &settings, Interpolation::EXTRAPOLATED),
        ("relocation-only", &settings, Interpolation::TRILINEAR),
        ("emission-baked", &emission_baked, Interpolation::DEFAULT),
    ] {
        let start = std::time::Instant::now();
        let grids = with_interpolation(&bake(&scene, bake_settings)?.grids, lookup);
        renderer.set_grids(&grids)?;
        let file = std::path::Path::new(&out).join(format!("{name}.exr"));
        renderer.capture_to_file(&file, &camera, &options, size, size)?;
        println!(
            "{}: {} grids baked and drawn in {:.1} s",
            file.display(),
            grids.len(),
            start.elapsed().as_secs_f64()
        );
        if name == "default" {
            let direct = RenderOptions {
                light: LightMode::Direct,
                ..options
            };
            let file = std::path::Path::new(&out).join("direct.exr");
            renderer.capture_to_file(&file, &camera, &direct, size, size)?;
            println!("{}: its direct light alone", file.display());
        }
    }
    Ok(())
}
