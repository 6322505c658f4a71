//! Helpers shared by the CLI's end-to-end tests.
#![allow(dead_code, clippy::expect_used, clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `ivg` binary built for these tests.
pub fn ivg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ivg"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the ivg binary runs")
}

/// A tiny room: a statue of 2K triangles with a 3D grid on a floor with a 2D grid, under a point light.
pub fn small_scene(tag: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("ivg-cli-bake-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("small.toml");
    std::fs::write(
        &scene,
        r#"
name = "small"
[bake]
samples_per_vertex = 16
max_bounces = 2
[camera]
position = [0, 1, 3]
target = [0, 0.5, 0]
[[object]]
name = "statue"
shape = { kind = "statue", triangles = 2000, height = 1.0 }
grid = { kind = "volume", resolution = [3, 4, 3], margin = 0.1 }
simplify = { triangles = 500 }
detail = ["apo", "atlas"]
[[object]]
name = "floor"
shape = { kind = "quad", size = [3, 3] }
grid = { kind = "planar", resolution = [4, 4] }
[[light]]
kind = "point"
position = [0, 2, 1]
intensity = 10
"#,
    )
    .unwrap();
    (dir, scene)
}
