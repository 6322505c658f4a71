//! Fuzz test of the grid-file reader: a small baked grid written in f16 and
//! f32 (generated here, deterministic) mutated for a bounded time
//! (`IVG_FUZZ_SECONDS`, default 2) with a fixed seed. Invariant: no file
//! panics or aborts [`ivg_grid::read_grid`] — each reads or is an error —
//! under a 64 MiB memory budget.
//!
//! Longer run: `IVG_FUZZ_SECONDS=60 cargo test -p ivg-bake --test fuzz`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use ivg_bake::BakeSettings;
use ivg_grid::Precision;
use ivg_testdata::fuzz;
use ivg_testdata::scenes::emissive_ceiling_toml;

/// Grid files of a 3×2 planar grid under an emissive ceiling, f16 and f32.
fn seeds(dir: &Path) -> Vec<Vec<u8>> {
    let text = emissive_ceiling_toml(2.0)
        + r#"[[object]]
name = "floor"
shape = { kind = "quad", size = [2.0, 2.0] }
grid = { kind = "planar", resolution = [3, 2] }
"#;
    let scene = ivg_scene::scene_file::parse(Path::new("seed.toml"), &text).unwrap();
    let settings = BakeSettings {
        samples_per_vertex: 16,
        ..BakeSettings::preview()
    };
    let bake = ivg_bake::bake(&scene, &settings).unwrap();
    [Precision::F16, Precision::F32]
        .into_iter()
        .map(|p| {
            let path = dir.join("seed.exr");
            ivg_grid::write_grid(&path, &bake.grids[0], p).unwrap();
            std::fs::read(&path).unwrap()
        })
        .collect()
}

/// Grid files (OpenEXR): no input panics.
#[test]
fn fuzz_grid_file() {
    ivg_scene::budget::set_memory_limit(Some(64 << 20));
    let dir = std::env::temp_dir().join(format!("ivg-fuzz-grid-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let seeds = seeds(&dir);
    let path = dir.join("case.exr");
    fuzz::fuzz("grid-file", 6, &seeds, |b| {
        std::fs::write(&path, b).unwrap();
        let _ = ivg_grid::read_grid(&path);
    });
}
