//! Helpers shared by the CLI's end-to-end tests.
#![allow(dead_code, clippy::expect_used, clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

pub use ivg_testdata::rooms::{Room, Statue};

/// Runs the `ivg` binary built for these tests.
pub fn ivg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ivg"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the ivg binary runs")
}

/// Writes `text` as `<temp>/<prefix>-<tag>-<pid>/<file>` (the folder
/// created if missing); returns the folder and the file.
pub fn write_scene(prefix: &str, tag: &str, file: &str, text: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("{prefix}-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join(file);
    std::fs::write(&scene, text).unwrap();
    (dir, scene)
}

/// A tiny room: a statue of 2K triangles with a 3D grid (simplified to 500,
/// asking for an APO and an atlas) on a floor with a 2D grid, under a point light.
pub fn small_scene(tag: &str) -> (PathBuf, PathBuf) {
    let room = Room {
        statue: Some(Statue {
            detail: Some(500),
            ..Statue::default()
        }),
        ..Room::default()
    };
    write_scene("ivg-cli-bake", tag, "small.toml", &room.toml())
}
