//! `ivg bake` and `ivg reference` end to end on a small scene file: grid
//! files are written and read back, bad arguments are clear errors.

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{ivg, small_scene};

#[test]
fn bake_writes_grids_that_read_back() {
    let (dir, scene) = small_scene("grids");
    let out = dir.join("grids");
    let r = ivg(&[
        "bake",
        &scene.to_string_lossy(),
        "-o",
        &out.to_string_lossy(),
        "--threads",
        "1",
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(
        stdout.contains("simplified `statue`") && stdout.contains("16 samples/vertex"),
        "{stdout}"
    );
    assert!(stdout.contains("punctual NEE: 1 point"), "{stdout}");
    for (name, vertices) in [("statue", 36), ("floor", 16)] {
        let grid = ivg_grid::read_grid(&out.join(format!("{name}.exr"))).unwrap();
        assert_eq!(grid.layout.object, name);
        assert_eq!(grid.irradiance.len(), vertices);
        assert!(grid.irradiance.iter().flatten().all(|v| v.is_finite()));
        assert_eq!(grid.samples_per_vertex, 16);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn reference_writes_an_exr() {
    let (dir, scene) = small_scene("reference");
    let out = dir.join("ref.exr");
    let r = ivg(&[
        "reference",
        &scene.to_string_lossy(),
        "-o",
        &out.to_string_lossy(),
        "--size",
        "24x16",
        "--spp",
        "2",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let image = ivg_measure::read_image(&out).unwrap();
    assert_eq!((image.width, image.height), (24, 16));
    assert!(
        image.pixels.iter().flatten().any(|&v| v > 0.0),
        "the lit floor must show"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_bake_and_reference_arguments_are_clear_errors() {
    let (dir, scene) = small_scene("bad");
    let s = scene.to_string_lossy();
    let png = dir.join("ref.png");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["bake", &s, "--samples", "1"], "samples_per_vertex"),
        (vec!["bake", &s, "--threads", "0"], "--threads"),
        (vec!["bake", &s, "--preset", "ultra"], "ultra"),
        (vec!["reference", &s, "--size", "0x10"], "positive"),
        (vec!["reference", &s, "-o", png.to_str().unwrap()], ".exr"),
        (
            vec!["reference", &s, "--camera", "3"],
            "camera 3 does not exist",
        ),
        (
            vec!["bake", "/nonexistent/room.toml"],
            "/nonexistent/room.toml",
        ),
    ];
    for (args, expected) in cases {
        let r = ivg(&args);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} succeeded");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
