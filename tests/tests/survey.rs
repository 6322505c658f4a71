//! Survey coordinates on the GPU: the same scene at the origin and at
//! (512345.678, 250, 4123456.789) draws the same image. The scene is a real
//! scan from ../shared (skipped when absent, or without a graphics adapter),
//! written as a double-precision PLY, with a floor, a wall and a spot placed
//! by the scene file in the same frame; the grids go through grid files that
//! record the scene origin.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use ivg_testdata::fresh_temp_dir;
use std::path::Path;

use glam::{DVec3, Vec3};
use ivg_render::{RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Mesh, Scene};
use ivg_testdata::gpu::gpu;
use ivg_testdata::survey::{RoomPlaces, room_toml, write_double_ply};

const SURVEY: DVec3 = DVec3::new(512_345.678, 250.0, 4_123_456.789);

fn shared_dragon() -> Option<Mesh> {
    let p = ivg_testdata::asset("scans/dragon_vrip_res4.ply.gz")?;
    Some(ivg_scene::load_asset(&p).unwrap().meshes.remove(0))
}

/// The scan moved by `shift` as a binary PLY of doubles, and a scene file
/// placing a floor, a wall, a spot and the camera around it in that frame.
fn room(dir: &Path, dragon: &Mesh, shift: DVec3) -> Scene {
    let positions = dragon
        .positions
        .iter()
        .map(|p| (dragon.origin + p.as_dvec3() + shift).to_array());
    write_double_ply(&dir.join("dragon.ply"), positions, &dragon.triangles).unwrap();
    let b = dragon.bounds();
    let c = b.center();
    let at = |x: f32, y: f32, z: f32| (shift + Vec3::new(x, y, z).as_dvec3()).to_array();
    let places = RoomPlaces {
        eye: at(c.x + 0.2, c.y + 0.12, c.z + 0.3),
        centre: at(c.x, c.y, c.z),
        floor: at(c.x, b.min.y, c.z),
        wall: at(c.x, b.min.y + 0.15, b.min.z - 0.1),
        spot: at(c.x + 0.15, b.max.y + 0.25, c.z + 0.2),
    };
    std::fs::write(dir.join("room.toml"), room_toml(&places, None)).unwrap();
    ivg_scene::load(&dir.join("room.toml")).unwrap()
}

/// Bakes `scene`, writes its grids (recording its origin) into `dir/grids`,
/// and draws it from its camera with the grids read back from there.
fn draw(gpu: &ivg_render::GpuContext, scene: &Scene, dir: &Path) -> image::RgbaImage {
    let settings = ivg_bake::BakeSettings {
        samples_per_vertex: 64,
        max_bounces: 2,
        seed: 3,
        ..ivg_bake::BakeSettings::preview()
    };
    let baked = ivg_bake::bake(scene, &settings).unwrap();
    let grids = dir.join("grids");
    std::fs::create_dir_all(&grids).unwrap();
    for g in &baked.grids {
        let path = grids.join(format!("{}.exr", g.layout.object));
        let stamp = ivg_grid::SceneStamp::of(scene);
        ivg_grid::write_grid_stamped(&path, g, ivg_grid::Precision::F32, &stamp).unwrap();
    }
    let mut r = Renderer::new(&gpu.device, &gpu.queue, scene, RendererSettings::default()).unwrap();
    let baked = ivg_grid::read_grid_folder(&grids, &ivg_grid::SceneStamp::of(scene)).unwrap();
    r.set_grids(&baked).unwrap();
    r.capture_srgb(&scene.cameras[0], &RenderOptions::default(), 160, 120)
        .unwrap()
}

/// Translation invariance of the renderer: the scene at survey coordinates
/// draws the image it draws at the origin (direct light, shadows and grids
/// read from files that record the origin), every channel within 1/255
/// except where a pixel centre falls on a silhouette of the f32-rounded
/// geometry (≤ 0.1% of the pixels).
#[test]
fn survey_coordinates_render_the_same_image() {
    let Some(dragon) = shared_dragon() else {
        return;
    };
    let Some(gpu) = gpu() else { return };
    let (da, db) = (fresh_temp_dir("origin"), fresh_temp_dir("far"));
    let (a, b) = (room(&da, &dragon, DVec3::ZERO), room(&db, &dragon, SURVEY));
    assert!(b.origin.length() > 1e6);
    let (ia, ib) = (draw(&gpu, &a, &da), draw(&gpu, &b, &db));
    let lit = ia
        .pixels()
        .filter(|p| p.0[..3].iter().any(|&c| c > 8))
        .count();
    assert!(
        lit * 4 > ia.pixels().len(),
        "the image is mostly dark ({lit} lit pixels)"
    );
    let mut off = 0;
    let mut worst = 0u8;
    for (p, q) in ia.pixels().zip(ib.pixels()) {
        let d = (0..3).map(|c| p.0[c].abs_diff(q.0[c])).max().unwrap_or(0);
        worst = worst.max(d);
        if d > 1 {
            off += 1;
        }
    }
    println!(
        "{off} of {} pixels differ by more than 1/255 (worst {worst}/255)",
        ia.pixels().len()
    );
    assert!(
        off * 1000 <= ia.pixels().len(),
        "{off} pixels differ (worst {worst}/255)"
    );
}
