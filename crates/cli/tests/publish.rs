//! `ivg publish` end to end, the refusals: each exits non-zero before any
//! bake, with a message naming the object, the option or the folder. (The
//! sites themselves are checked in a browser by tests/tests/browser.rs.)

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{ivg, small_scene, write_scene};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_scan_whose_terms_forbid_copies_is_refused_before_the_bake() {
    let (dir, scene) = write_scene(
        "ivg-cli-publish",
        "restricted",
        "restricted.toml",
        "[[object]]\nname = \"scan\"\npath = \"quad.obj\"\nterms = \"no copies\"\n\
         redistribution = \"forbidden\"\ngrid = { kind = \"volume\", resolution = [4, 4, 4] }\n",
    );
    std::fs::write(
        dir.join("quad.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 3 2\nf 1 4 3\n",
    )
    .unwrap();
    let site = dir.join("site");
    let out = ivg(&[
        "publish",
        scene.to_str().unwrap(),
        "-o",
        site.to_str().unwrap(),
    ]);
    let err = stderr(&out);
    assert!(!out.status.success());
    assert!(
        err.contains("object `scan`")
            && err.contains("no copies")
            && err.contains("--allow-restricted"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !dir.join("site.work").exists() && !site.exists(),
        "nothing baked or written"
    );
}

#[test]
fn bad_options_name_themselves() {
    let (dir, scene) = small_scene("publish-options");
    let site = dir.join("site");
    let out = ivg(&[
        "publish",
        scene.to_str().unwrap(),
        "-o",
        site.to_str().unwrap(),
        "--budget-mb=0",
    ]);
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains("--budget-mb 0"),
        "{err}"
    );

    let empty = dir.join("no-grids-here");
    std::fs::create_dir_all(&empty).unwrap();
    let out = ivg(&[
        "publish",
        scene.to_str().unwrap(),
        "-o",
        site.to_str().unwrap(),
        "--grids",
        empty.to_str().unwrap(),
    ]);
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains("no-grids-here") && err.contains("ivg bake"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!site.exists(), "nothing written");
}
