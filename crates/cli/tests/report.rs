//! `ivg report` end to end on a reduced pipeline: the Stanford dragon's
//! smallest decimation (11K triangles) simplified to 2K in a two-wall room,
//! tiny grids, few paths, 64×64 images. Every section of the report is
//! written, every image it links exists and is a real picture, and its
//! figures are measured (not zero). Needs ../shared/assets and a graphics
//! adapter (lavapipe in CI); skips with a message without them.

#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

mod common;

use std::path::Path;

use common::ivg;

fn scene(dragon: &Path) -> String {
    format!(
        r#"
name = "reduced room"
[camera]
position = [0.0, 1.0, 2.0]
target = [0.0, 0.4, 0.0]
fov_deg = 55
[bake]
samples_per_vertex = 16
max_bounces = 2
[[object]]
name = "dragon"
path = "{}"
fit_height = 0.8
grid = {{ kind = "volume", resolution = [3, 4, 3], margin = 0.1 }}
simplify = {{ triangles = 2000 }}
detail = ["apo", "atlas"]
[[object]]
name = "floor"
shape = {{ kind = "quad", size = [3.0, 3.0] }}
grid = {{ kind = "planar", resolution = [4, 4] }}
[[object]]
name = "back wall"
shape = {{ kind = "quad", size = [3.0, 2.0] }}
rotate_deg = [90, 0, 0]
translate = [0, 1.0, -1.5]
grid = {{ kind = "planar", resolution = [4, 4] }}
[[light]]
kind = "spot"
position = [1.0, 1.8, 1.2]
target = [-1.0, 0.5, -1.4]
intensity = 80
inner_cone_deg = 20
outer_cone_deg = 30
"#,
        dragon.display()
    )
}

#[test]
fn reduced_pipeline_writes_every_section_and_image() {
    let Some(dragon) = ivg_testdata::asset("scans/dragon_vrip_res4.ply.gz") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("ivg-cli-report-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("reduced-room.toml");
    std::fs::write(&file, scene(&dragon)).unwrap();
    let out = dir.join("report");
    let r = ivg(&[
        "report",
        &file.to_string_lossy(),
        "-o",
        &out.to_string_lossy(),
        "--spp",
        "2",
        "--size",
        "64x64",
        "--frames",
        "2",
        "--apo-depth",
        "6",
        "--atlas-mib",
        "1",
        "--atlas-page",
        "256",
        "--surface-paths",
        "64",
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    if stderr.contains("no graphics adapter") && std::env::var_os("IVG_REQUIRE_GPU").is_none() {
        println!("SKIPPED: no graphics adapter: {stderr}");
        return;
    }
    assert!(r.status.success(), "ivg report failed: {stderr}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for heading in [
        "### Table 1: sizes and lighting precomputation",
        "### Figure 2: detail preprocessing times",
        "### Table 2: milliseconds per frame at 64×64",
        "### Figure 4: indirect light baked on simplified vs full geometry",
        "### Renders against the path-traced reference",
        "### Indirect light at probe points, per reconstruction basis",
        "### Grid lookup: plain trilinear against geometry-aware",
        "Geometry-aware against plain: probe error ",
        "| relative difference at 4096 probes, noise removed |",
        "| paper | 108 |",
        "| sh-l2 | 54 |",
        "| surface bakes on the scans (hemisphere-vector, 64 paths per vertex) | 18 |",
        "| surface bakes (instead of the 3D grids) | ",
        "| surface bakes (hemisphere-vector) | ",
        "| basis | dragon | floor | back wall | the scans (3D grids, surfaces) | the room (2D grids) | overall (area-weighted) |",
        "| lookup | dragon | floor | back wall |",
        "- **Machine**: ",
        "- **Adapter**: ",
    ] {
        assert!(md.contains(heading), "missing `{heading}` in:\n{md}");
    }
    // The dragon's decimation as the loader counts it, simplified.
    assert!(md.contains("| ↳ `dragon` | 11,102 → "), "{md}");
    const MODES: [&str; 6] = [
        "full geometry",
        "simplified",
        "simplified + APO",
        "simplified + atlas",
        "simplified, default basis",
        "simplified, default basis, trilinear",
    ];
    for mode in MODES {
        assert!(
            md.contains(&format!("| {mode} |")),
            "mode row `{mode}` missing"
        );
    }
    // Every linked image exists and is a picture, not a blank.
    let mut images = 0;
    for link in md.split("](").skip(1) {
        let Some(end) = link.find(')') else { continue };
        let path = out.join(&link[..end]);
        let image = image::open(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .to_rgb8();
        let first = image.get_pixel(0, 0);
        let distinct = image.pixels().filter(|p| *p != first).count();
        assert!(distinct > 0, "{} is one flat colour", path.display());
        images += 1;
    }
    // Plots (4), Figure 4 (3), the reference, and per mode a render, FLIP and ΔE.
    assert_eq!(images, 8 + 3 * MODES.len(), "images linked");
    // Measured figures: the ΔE of two independent bakes is not zero, and a
    // render differs from a 2-spp reference.
    let mean_delta_e = md
        .lines()
        .find_map(|l| l.strip_prefix("| mean ΔE | "))
        .and_then(|l| l.split(" |").next())
        .and_then(|v| v.parse::<f64>().ok())
        .expect("Figure 4's mean ΔE row");
    assert!(mean_delta_e > 0.0 && mean_delta_e < 50.0, "{mean_delta_e}");
    // Both lookups have a measured row (a probe error with its interval).
    for lookup in ["| trilinear | ", "| geometry-aware | "] {
        let row = md.lines().find(|l| l.starts_with(lookup));
        assert!(
            row.is_some_and(|l| l.matches('%').count() >= 3),
            "lookup row `{lookup}`: {row:?}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_scene_files_are_clear_errors() {
    let r = ivg(&[
        "report",
        "/nonexistent/room.toml",
        "-o",
        "/tmp/ivg-never-written",
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/nonexistent/room.toml"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let r = ivg(&["report", "-o", "/tmp/ivg-never-written", "--spp", "0"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--spp"));
    let r = ivg(&[
        "report",
        "-o",
        "/tmp/ivg-never-written",
        "--exposure",
        "nan",
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--exposure"));
    assert!(
        !Path::new("/tmp/ivg-never-written").exists(),
        "nothing is written on bad input"
    );
}
