//! `ivg init` end to end: a closed box room with a small prop, as a plain
//! OBJ, becomes a scene file with six 2D grids, one 3D grid and the default
//! light, which `ivg info` reads back; bad input is a clear error.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::ivg;

/// OBJ text of an axis-aligned box `lo..hi`, faces wound to face inward
/// (`inward`) or outward, its vertices numbered from `base + 1`.
fn box_obj(lo: [f32; 3], hi: [f32; 3], inward: bool, base: usize) -> String {
    let mut s = String::new();
    for i in 0..8 {
        let c = |axis: usize| {
            if i >> axis & 1 == 1 {
                hi[axis]
            } else {
                lo[axis]
            }
        };
        s += &format!("v {} {} {}\n", c(0), c(1), c(2));
    }
    // Quads of the unit cube's corner numbering, wound counter-clockwise
    // seen from inside (face [0, 2, 6, 4] at x = lo has normal +x).
    let faces = [
        [0, 2, 6, 4],
        [1, 5, 7, 3],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 6, 7, 5],
    ];
    for mut f in faces {
        if !inward {
            f.reverse();
        }
        let [a, b, c, d] = f.map(|k| k + base + 1);
        s += &format!("f {a} {b} {c} {d}\n");
    }
    s
}

#[test]
fn a_box_room_becomes_a_scene_with_six_2d_grids_a_3d_grid_and_the_sun() {
    let dir = ivg_testdata::fresh_temp_dir("ivg-cli-init");
    let model = dir.join("room.obj");
    let text = box_obj([-2.0, 0.0, -2.5], [2.0, 3.0, 2.5], true, 0)
        + &box_obj([-0.4, 0.0, -0.4], [0.4, 0.8, 0.4], false, 8);
    std::fs::write(&model, text).unwrap();
    let scene = dir.join("room.toml");
    let s = |p: &std::path::Path| p.to_string_lossy().into_owned();
    let r = ivg(&["init", &s(&model), "-o", &s(&scene)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let written = std::fs::read_to_string(&scene).unwrap();
    for expected in [
        "path = \"room.obj\"",
        "kind = \"auto\"",
        "rest = \"auto\"",
        "kind = \"directional\"",
        "environment = [",
        "[camera]",
    ] {
        assert!(written.contains(expected), "{expected}:\n{written}");
    }
    let info = ivg(&["info", &s(&scene)]);
    let out = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    assert_eq!(out.matches("    2D grid of").count(), 6, "{out}");
    assert_eq!(out.matches("    3D grid of").count(), 1, "{out}");
    assert!(out.contains("default sun"), "{out}");
    // The room's inside view, kept by the scene file.
    assert!(out.contains("cameras: 1"), "{out}");
    // An existing file is kept; --force replaces it.
    let again = ivg(&["init", &s(&model), "-o", &s(&scene)]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    let forced = ivg(&["init", &s(&model), "-o", &s(&scene), "--force"]);
    assert!(forced.status.success());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_model_or_a_scene_file_is_a_clear_error_and_writes_nothing() {
    let dir = ivg_testdata::fresh_temp_dir("ivg-cli-init-bad");
    let out = dir.join("scene.toml");
    let s = |p: &std::path::Path| p.to_string_lossy().into_owned();
    let missing = dir.join("missing.obj");
    let r = ivg(&["init", &s(&missing), "-o", &s(&out)]);
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && e.contains("missing.obj"), "{e}");
    let toml = dir.join("a.toml");
    std::fs::write(&toml, "name = \"a\"\n").unwrap();
    let r = ivg(&["init", &s(&toml), "-o", &s(&out)]);
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && e.contains("already a scene file"),
        "{e}"
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).ok();
}
