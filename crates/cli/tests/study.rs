//! `ivg study` end to end on a tiny scene: the trends the instrument must
//! show (noise falls like 1/√N with paths; bias grows when a grid is
//! coarsened; f16 and f32 storage differ by less than f16's rounding), its
//! files, and its errors on bad input.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use common::{Room, ivg, write_scene};

/// A statue on a floor and a wall under a point light, 1024 paths per
/// vertex.
fn scene(tag: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("ivg-study-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let room = Room {
        samples_per_vertex: 1024,
        max_bounces: 3,
        wall: Some([4, 3]),
        ..Room::default()
    };
    write_scene("ivg-study", tag, "small.toml", &room.toml())
}

/// study.csv as one map per row (column name → text).
fn rows(csv: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?}", row[key]))
}

/// `ivg study` of `scene` into `out` turning `knobs`, with `probes` probes
/// (16 reference paths each half), `knob_paths`, one timed frame of
/// `size`, and an image error of `image` at `image_spp`; it must succeed
/// (its output returned).
fn study(
    scene: &Path,
    out: &Path,
    knobs: &str,
    [probes, knob_paths, size, image, image_spp]: [&str; 5],
) -> std::process::Output {
    let o = ivg(&[
        "study",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--knobs",
        knobs,
        "--probes",
        probes,
        "--probe-paths",
        "16",
        "--knob-paths",
        knob_paths,
        "--size",
        size,
        "--frames",
        "1",
        "--image-size",
        image,
        "--image-spp",
        image_spp,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    o
}

#[test]
fn the_representation_knob_measures_grids_and_a_surface_bake() {
    let (dir, scene) = scene("representation");
    let out = dir.join("out");
    study(
        &scene,
        &out,
        "representation",
        ["512", "64", "32x32", "16x16", "2"],
    );
    let rows = rows(&out.join("study.csv"));
    let labels: Vec<&str> = rows.iter().map(|r| r["setting"].as_str()).collect();
    assert_eq!(
        labels,
        ["grid 1×", "grid 2×", "grid 4×", "surface"],
        "{rows:?}"
    );
    let surface = &rows[3];
    assert!(
        num(surface, "error") > 0.0 && num(surface, "gpu_bytes") > 0.0,
        "{surface:?}"
    );
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(
        md.contains("## Knob `representation`") && md.contains("| surface |"),
        "{md}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn noise_falls_with_paths_and_precision_is_below_f16_rounding() {
    let (dir, scene) = scene("trends");
    let out = dir.join("out");
    let o = study(
        &scene,
        &out,
        "paths,precision,basis,grid-2d",
        ["1024", "256", "64x64", "32x32", "4"],
    );
    let rows = rows(&out.join("study.csv"));
    let paths = |n: &str| {
        rows.iter()
            .find(|r| r["knob"] == "paths" && r["paths"] == n)
            .unwrap()
    };
    // 64 → 1024 paths: 16× the paths, noise ÷ 4 (stratification may do better, never worse than ÷ 2).
    let (n64, n1024) = (paths("64"), paths("1024"));
    let ratio = num(n64, "noise") / num(n1024, "noise");
    let widest = num(n64, "noise_hi") / num(n1024, "noise_lo").max(1e-12);
    assert!(
        ratio > 2.0 && widest >= 4.0 * 0.8,
        "noise ratio {ratio} (at most {widest})"
    );
    // The bias does not depend on paths: the two intervals overlap.
    assert!(
        num(n64, "bias_lo") <= num(n1024, "bias_hi")
            && num(n1024, "bias_lo") <= num(n64, "bias_hi")
    );
    // A coarser 2D grid is more biased, beyond both intervals.
    let g = |s: &str| {
        rows.iter()
            .find(|r| r["knob"] == "grid-2d" && r["setting"] == s)
            .unwrap()
    };
    assert!(
        num(g("½×"), "bias_lo") > num(g("2×"), "bias_hi"),
        "bias ½× {} vs 2× {}",
        num(g("½×"), "bias"),
        num(g("2×"), "bias")
    );
    // f16 and f32 storage of the same bakes: f16 rounds to 2⁻¹¹ relative.
    let p = |s: &str| {
        rows.iter()
            .find(|r| r["knob"] == "precision" && r["setting"] == s)
            .unwrap()
    };
    let d = (num(p("f16"), "error") - num(p("f32"), "error")).abs();
    assert!(d < 2f64.powi(-11), "f16 vs f32 error differ by {d}");
    assert_eq!(
        num(p("f32"), "file_bytes"),
        2.0 * num(p("f16"), "file_bytes")
    );
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(
        md.contains("Cheapest measured settings") && md.contains("## Knob `paths`"),
        "{md}"
    );
    // Per object: every setting has a figure on each of the three objects,
    // and the coarser 2D grid shows on the room's objects.
    let by_object = self::rows(&out.join("study-objects.csv"));
    assert_eq!(by_object.len(), 3 * rows.len(), "{by_object:?}");
    let object = |setting: &str, name: &str| {
        by_object
            .iter()
            .find(|r| r["knob"] == "grid-2d" && r["setting"] == setting && r["object"] == name)
            .unwrap()
    };
    assert_eq!(object("2×", "statue")["scan"], "true");
    assert_eq!(object("2×", "floor")["scan"], "false");
    assert!(
        num(object("½×", "floor"), "error") > num(object("2×", "floor"), "error"),
        "floor ½× {:?} vs 2× {:?}",
        object("½×", "floor"),
        object("2×", "floor")
    );
    for section in [
        "### the scans (3D grids, surfaces)",
        "### the room (2D grids)",
        "## Error by object",
    ] {
        assert!(md.contains(section), "{section}: {md}");
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("worst `") && stdout.contains("the scans (3D grids, surfaces):"),
        "{stdout}"
    );
    for png in ["error-vs-time.png", "error-vs-bytes.png", "noise-bias.png"] {
        assert!(out.join(png).is_file(), "{png}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_a_clear_error_and_writes_nothing() {
    let (dir, scene) = scene("bad");
    let out = dir.join("out");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "study",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = ivg(&args);
        assert!(!o.status.success());
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(run(&["--probes", "0"]).contains("--probes 0"));
    assert!(run(&["--knobs", "paths,colour"]).contains("unknown knob `colour`"));
    let gridless = dir.join("gridless.toml");
    std::fs::write(
        &gridless,
        "name = \"bare\"\n[[object]]\nname = \"floor\"\nshape = { kind = \"quad\", size = [1, 1] }\n",
    )
    .unwrap();
    let o = ivg(&[
        "study",
        gridless.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("has no grids"), "{err}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
