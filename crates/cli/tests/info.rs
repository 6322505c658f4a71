//! `ivg info` end to end: every model file in ../shared/assets loads and is
//! described; bad input exits non-zero with a message naming the file, never
//! a panic.

#![allow(clippy::expect_used)]

use std::path::{Path, PathBuf};

mod common;

use common::ivg;

fn shared_assets() -> Option<PathBuf> {
    ivg_testdata::assets_dir()
}

fn model_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            model_files(&p, out);
        } else if ivg_scene::FileFormat::of(&p).is_ok() {
            out.push(p);
        }
    }
}

#[test]
fn info_describes_every_shared_asset() {
    let Some(root) = shared_assets() else { return };
    let mut files = Vec::new();
    model_files(&root, &mut files);
    assert!(
        files.len() >= 20,
        "expected the whole test-data set, found {}",
        files.len()
    );
    for f in &files {
        let out = ivg(&["info", &f.to_string_lossy()]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{}: {stderr}", f.display());
        // The memory budget's line, then the scene.
        assert!(
            stdout.starts_with("memory budget: ") && stdout.contains("\nscene `"),
            "{}: {stdout}",
            f.display()
        );
        assert!(stdout.contains("loaded in"), "{}", f.display());
    }
    // Spot-check the numbers the foundation issue names.
    let dragon = ivg(&[
        "info",
        &root.join("scans/dragon_vrip.ply.gz").to_string_lossy(),
    ]);
    let text = String::from_utf8_lossy(&dragon.stdout);
    // 871,414 faces in the file; 108 of them have collinear corners and are dropped, with a warning.
    assert!(
        text.contains("871306 triangles") && text.contains("dropped 108 zero-area"),
        "{text}"
    );
    let spot = ivg(&[
        "info",
        &root.join("gltf/Spot/LightsSpot.gltf").to_string_lossy(),
    ]);
    let text = String::from_utf8_lossy(&spot.stdout);
    assert!(
        text.contains("lights: 3") && text.contains("cone"),
        "{text}"
    );
}

#[test]
fn info_on_the_default_scene() {
    let out = ivg(&["info"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("scene `default room` (built in)"), "{text}");
    assert!(text.contains("statue: 1001300 triangles"), "{text}");
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let dir = std::env::temp_dir().join(format!("ivg-cli-info-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let truncated = dir.join("truncated.ply");
    std::fs::write(
        &truncated,
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\x00\x00",
    )
    .expect("write");
    let unknown_key = dir.join("room.toml");
    std::fs::write(
        &unknown_key,
        "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ncolour = 1\n",
    )
    .expect("write");
    let cases: [(PathBuf, &str); 4] = [
        (truncated, "truncated.ply"),
        (unknown_key, "line 3"),
        (dir.join("missing.obj"), "missing.obj: cannot read"),
        (dir.join("notes.txt"), "unsupported file type"),
    ];
    for (file, expected) in cases {
        let out = ivg(&["info", &file.to_string_lossy()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {stderr}", file.display());
        assert!(
            stderr.starts_with("error: ") && stderr.contains(expected),
            "{}: {stderr}",
            file.display()
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
