//! `ivg detail` end to end: APO and atlas files for the objects that ask,
//! readable and matching the simplified mesh; a clear error for an object
//! that asks for detail without simplification.

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{ivg, small_scene};

/// `ivg detail` with small, quick structures: a 1 MiB atlas of 256² pages,
/// an APO 6 levels deep.
fn quick_detail(scene: &str, out: &str) -> std::process::Output {
    ivg(&[
        "detail",
        scene,
        "-o",
        out,
        "--atlas-mib",
        "1",
        "--page",
        "256",
        "--apo-depth",
        "6",
    ])
}

#[test]
fn detail_writes_apo_and_atlas_files() {
    let (dir, scene) = small_scene("detail");
    let out = dir.join("detail");
    let r = quick_detail(&scene.to_string_lossy(), &out.to_string_lossy());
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

/// `ivg render --detail` in each mode and `ivg bench render --detail-dir`
/// over the files `ivg detail` wrote; clear one-line errors for a missing
/// folder and a mode without its files.
#[test]
fn render_and_bench_the_detail_modes() {
    let (dir, scene) = small_scene("detail-render");
    let scene = scene.to_string_lossy().into_owned();
    let out = dir.join("detail").to_string_lossy().into_owned();
    let r = quick_detail(&scene, &out);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let frame = dir.join("frame.png").to_string_lossy().into_owned();
    let render = |extra: &[&str]| {
        let mut args = vec!["render", &scene, "-o", &frame, "--size", "24x24"];
        args.extend_from_slice(extra);
        ivg(&args)
    };
    let r = render(&["--detail", "apo"]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    if stderr.contains("no graphics adapter") {
        eprintln!("SKIPPED: no graphics adapter: {stderr}");
        return;
    }
    assert!(!r.status.success());
    assert!(stderr.contains("--detail-dir"), "{stderr}");
    let missing = dir.join("nowhere").to_string_lossy().into_owned();
    let r = render(&["--detail", "atlas", "--detail-dir", &missing]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(
        stderr.contains("no such folder") && !stderr.contains("panicked"),
        "{stderr}"
    );
    for (mode, needle) in [
        ("apo", "APO detail on"),
        ("atlas", "atlas detail on"),
        ("simplified", "simplified geometry"),
        ("full", "full geometry"),
    ] {
        let r = render(&["--detail", mode, "--detail-dir", &out]);
        let stdout = String::from_utf8_lossy(&r.stdout);
        assert!(
            r.status.success(),
            "{mode}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert!(stdout.contains(needle), "{mode}: {stdout}");
    }
    // Only the APO left: atlas mode is a clear error.
    std::fs::remove_file(dir.join("detail").join("statue.atlas")).unwrap();
    let r = render(&["--detail", "atlas", "--detail-dir", &out]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(stderr.contains(".atlas file"), "{stderr}");
    assert!(quick_detail(&scene, &out).status.success());

    let r = ivg(&[
        "bench",
        "render",
        &scene,
        "--detail-dir",
        &out,
        "--size",
        "16x16",
        "--frames",
        "2",
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for needle in [
        "adapter: ",
        "timed by",
        "full",
        "simplified",
        "apo",
        "atlas",
        "ms/frame",
    ] {
        assert!(stdout.contains(needle), "missing `{needle}` in {stdout}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
