//! `ivg detail` end to end: APO and atlas files for the objects that ask,
//! readable and matching the simplified mesh; a clear error for an object
//! that asks for detail without simplification.

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{ivg, small_scene};

#[test]
fn detail_writes_apo_and_atlas_files() {
    let (dir, scene) = small_scene("detail");
    let out = dir.join("detail");
    let r = ivg(&[
        "detail",
        &scene.to_string_lossy(),
        "-o",
        &out.to_string_lossy(),
        "--atlas-mib",
        "1",
        "--page",
        "256",
        "--apo-depth",
        "6",
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(
        stdout.contains("APO:") && stdout.contains("atlas:"),
        "{stdout}"
    );
    let apo = ivg_apo::read_apo(&out.join("statue.apo")).unwrap();
    assert_eq!(apo.max_depth, 6);
    assert!(apo.nodes.len() > 8);
    let atlas = ivg_apo::read_atlas(&out.join("statue.atlas")).unwrap();
    assert_eq!(atlas.page_size, 256);
    // One entry per simplified triangle (the scene asks for 500).
    let n = atlas.triangle_layers.len();
    assert!((400..=550).contains(&n), "{n} triangles in the atlas");
    // The floor asked for nothing and gets nothing.
    assert!(!out.join("floor.apo").exists() && !out.join("floor.atlas").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn detail_without_simplification_is_a_clear_error() {
    let (dir, scene) = small_scene("detail-nosimplify");
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replace("simplify = { triangles = 500 }\n", "");
    std::fs::write(&scene, text).unwrap();
    let r = ivg(&[
        "detail",
        &scene.to_string_lossy(),
        "-o",
        &dir.join("d").to_string_lossy(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(
        stderr.contains("`statue`") && stderr.contains("simplify"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
