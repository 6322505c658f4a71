//! Fuzz tests of the scene readers (PLY, OBJ/MTL, glTF, scene files): the
//! seed corpus in `tests/fuzz_corpus/` mutated for a bounded time
//! (`IVG_FUZZ_SECONDS` per target, default 2) with a fixed seed. Invariant:
//! no input panics or aborts — every one loads or returns an error — under
//! a 64 MiB memory budget. See [`ivg_testdata::fuzz`] for the mutations.
//!
//! Longer run: `IVG_FUZZ_SECONDS=60 cargo test -p ivg-scene --test fuzz -- --test-threads=1`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use ivg_testdata::fuzz::fuzz;

fn corpus(kind: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_corpus")
        .join(kind);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

/// A fresh working folder holding the corpus files the seeds reference.
fn work_dir(name: &str) -> PathBuf {
    ivg_scene::budget::set_memory_limit(Some(64 << 20));
    let d = std::env::temp_dir().join(format!("ivg-fuzz-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus");
    std::fs::copy(root.join("obj/quad.mtl"), d.join("quad.mtl")).unwrap();
    std::fs::copy(root.join("ply/ascii.ply"), d.join("m.ply")).unwrap();
    d
}

/// Writes `bytes` as `name` in `dir` and loads it; the result is dropped.
fn load_as(dir: &Path, name: &str, bytes: &[u8]) {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let _ = ivg_scene::load(&path);
}

/// PLY (ASCII, binary both endians, gzip): no input panics.
#[test]
fn fuzz_ply() {
    let dir = work_dir("ply");
    fuzz("ply", 1, &corpus("ply"), |b| load_as(&dir, "case.ply", b));
}

/// OBJ with its MTL: no input panics.
#[test]
fn fuzz_obj() {
    let dir = work_dir("obj");
    let seeds: Vec<Vec<u8>> = corpus("obj")
        .into_iter()
        .filter(|s| s.starts_with(b"# fuzz seed"))
        .collect();
    fuzz("obj", 2, &seeds, |b| load_as(&dir, "case.obj", b));
}

/// MTL files, through a fixed OBJ that references them: no input panics.
#[test]
fn fuzz_mtl() {
    let dir = work_dir("mtl");
    let obj = b"mtllib case.mtl\nv 0 0 0\nv 1 0 0\nv 0 0 1\nusemtl red\nf 1 2 3\n";
    std::fs::write(dir.join("case.obj"), obj).unwrap();
    let seeds: Vec<Vec<u8>> = corpus("obj")
        .into_iter()
        .filter(|s| s.starts_with(b"newmtl"))
        .collect();
    fuzz("mtl", 3, &seeds, |b| {
        std::fs::write(dir.join("case.mtl"), b).unwrap();
        let _ = ivg_scene::load(&dir.join("case.obj"));
    });
}

/// glTF (JSON with an embedded buffer): no input panics.
#[test]
fn fuzz_gltf() {
    let dir = work_dir("gltf");
    fuzz("gltf", 4, &corpus("gltf"), |b| {
        load_as(&dir, "case.gltf", b)
    });
}

/// Scene files (TOML): no input panics.
#[test]
fn fuzz_scene_file() {
    let dir = work_dir("toml");
    let path = dir.join("case.toml");
    fuzz("scene-file", 5, &corpus("toml"), |b| {
        let text = String::from_utf8_lossy(b);
        let _ = ivg_scene::scene_file::parse(&path, &text);
    });
}
