//! `ivg render` and `ivg bench render` end to end: bake a tiny scene, render
//! it with and without its grids, and clear errors for a grid folder that
//! does not fit.

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{Room, ivg, write_scene};

#[test]
fn render_with_grids_and_clear_errors() {
    // A floor with a planar grid under a point light.
    let room = Room {
        name: "tiny",
        statue: None,
        ..Room::default()
    };
    let (dir, scene) = write_scene("ivg-cli", "render", "tiny.toml", &room.toml());
    let scene = scene.to_string_lossy().into_owned();
    let grids = dir.join("grids").to_string_lossy().into_owned();
    let r = ivg(&["bake", &scene, "-o", &grids, "--threads", "1"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    // An empty grid folder: a clear error naming it.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let frame = dir.join("frame.png").to_string_lossy().into_owned();
    let r = ivg(&[
        "render",
        &scene,
        "-o",
        &frame,
        "--size",
        "32x32",
        "--grids",
        &empty.to_string_lossy(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    if stderr.contains("no graphics adapter") {
        eprintln!("SKIPPED: no graphics adapter: {stderr}");
        return;
    }
    assert!(!r.status.success());
    assert!(stderr.contains("no .exr grid files"), "{stderr}");

    let r = ivg(&[
        "render", &scene, "-o", &frame, "--size", "32x24", "--grids", &grids,
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(stdout.contains("grid indirect"), "{stdout}");
    let image = image_size(&frame);
    assert_eq!(image, (32, 24));

    // The benchmark command runs every mode on the same adapter and names it.
    let r = ivg(&[
        "bench", "render", &scene, "--grids", &grids, "--size", "16x16", "--frames", "1",
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for needle in ["adapter: ", "direct:", "indirect:", "both:", "ms/frame"] {
        assert!(stdout.contains(needle), "missing `{needle}` in {stdout}");
    }
    let r = ivg(&["bench", "render", &scene, "--frames", "0"]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--frames"));

    let r = ivg(&[
        "render", &scene, "-o", &frame, "--size", "32x32", "--mode", "indirect",
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--grids"));
    std::fs::remove_dir_all(&dir).ok();
}

/// Width and height of a PNG from its IHDR chunk.
fn image_size(path: &str) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (be(16), be(20))
}
