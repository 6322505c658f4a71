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

/// A surface bake beside the grids (`<object>.surface.exr`) draws that
/// object from it, and `ivg render` says so; one baked on another mesh is
/// refused naming the object.
#[test]
fn render_draws_surface_bakes_from_the_grid_folder() {
    let room = Room {
        name: "tiny",
        statue: None,
        ..Room::default()
    };
    let (dir, scene_path) = write_scene("ivg-cli", "render-surface", "tiny.toml", &room.toml());
    let scene = scene_path.to_string_lossy().into_owned();
    let grids_dir = dir.join("grids");
    let grids = grids_dir.to_string_lossy().into_owned();
    let r = ivg(&["bake", &scene, "-o", &grids, "--threads", "1"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    // The floor's simplified mesh, as `ivg render` draws it.
    let loaded = ivg_scene::load(&scene_path).unwrap();
    let (simplified, _) = ivg_scene::simplify::simplify_scene(&loaded);
    let floor = simplified
        .objects
        .iter()
        .find(|o| o.name == "floor")
        .unwrap();
    let basis = ivg_grid::Basis::PaperFit;
    let k = basis.coefficients_per_vertex();
    let n = floor.mesh.positions.len();
    let origin = floor.mesh.origin.as_vec3();
    let mut coefficients = vec![0.0; n * k];
    for v in 0..n {
        coefficients[v * k..v * k + 3].fill(3.0 + v as f32);
    }
    let mut bake = ivg_grid::SurfaceBake {
        object: "floor".into(),
        basis,
        positions: floor.mesh.positions.iter().map(|&p| p + origin).collect(),
        coefficients,
        std_error: vec![0.0; n],
        state: vec![ivg_grid::VertexState::Valid; n],
        triangles: floor.mesh.triangles.len() as u32,
        points: n as u64,
        paths_per_point: 1,
        emissive_direct: ivg_grid::read_grid_folder(&grids_dir, &Default::default()).unwrap()[0]
            .emissive_direct,
    };
    let stamp = ivg_grid::SceneStamp::at(simplified.origin);
    let path = ivg_grid::surface_file(&grids_dir, "floor");
    ivg_grid::file::write_surface(&path, &bake, ivg_grid::Precision::F16, &stamp).unwrap();
    let frame = dir.join("surface.png").to_string_lossy().into_owned();
    let r = ivg(&[
        "render", &scene, "-o", &frame, "--size", "24x24", "--grids", &grids,
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    if stderr.contains("no graphics adapter") {
        eprintln!("SKIPPED: no graphics adapter: {stderr}");
        return;
    }
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stdout.contains("drawn from surface bakes: floor (paper-fit)")
            && stdout.contains("surface indirect on 1 draws (floor)"),
        "{stdout}"
    );

    bake.positions[0].x += 0.5;
    ivg_grid::file::write_surface(&path, &bake, ivg_grid::Precision::F16, &stamp).unwrap();
    let r = ivg(&[
        "render", &scene, "-o", &frame, "--size", "24x24", "--grids", &grids,
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(
        stderr.contains("surface bake of object `floor`") && stderr.contains("vertex 0"),
        "{stderr}"
    );
}
