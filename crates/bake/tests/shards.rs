//! Sharded and resumed bakes give the grids of one uninterrupted bake, bit
//! for bit, with the invalid-vertex fill run after the merge.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ivg_testdata::fresh_temp_dir;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use glam::Vec3;
use ivg_bake::distributed::{
    CheckpointPolicy, PartHeader, PartKind, ShardSpec, bake_part, load_checkpoint, merge,
    read_part, write_part,
};
use ivg_bake::{BakeError, BakeSettings, Baker, bake, grid_layouts};
use ivg_grid::Precision;
use ivg_scene::{GridSize, GridSpec, PlaneFacing, Scene};
use ivg_testdata::scenes::*;

/// A cube whose 5³ grid has vertices inside it (invalid, filled from their
/// neighbours) standing on a floor with a 2D grid, under a sky and a lamp.
fn room() -> Scene {
    let cube = box_mesh(Vec3::splat(-1.0), Vec3::splat(1.0), 2, false);
    let floor = box_mesh(
        Vec3::new(-3.0, -1.2, -3.0),
        Vec3::new(3.0, -1.1, 3.0),
        1,
        false,
    );
    scene(
        vec![
            object(
                "cube",
                cube,
                0,
                Some(GridSpec::Volume {
                    resolution: GridSize::Vertices([5, 5, 5]),
                    margin: 0.6,
                }),
            ),
            object(
                "floor",
                floor,
                0,
                Some(GridSpec::Planar {
                    resolution: GridSize::Vertices([4, 3]),
                    facing: PlaneFacing::PosY,
                    offset: None,
                }),
            ),
        ],
        vec![diffuse(Vec3::splat(0.5))],
        vec![point_light(Vec3::new(0.5, 2.5, 0.5), 20.0)],
    )
}

fn settings() -> BakeSettings {
    BakeSettings {
        samples_per_vertex: 32,
        max_bounces: 3,
        seed: 5,
        environment: Vec3::splat(0.2),
        ..BakeSettings::preview()
    }
}

fn header(scene: &Scene, s: &BakeSettings, shard: ShardSpec) -> PartHeader {
    let layouts = grid_layouts(scene, s).unwrap();
    PartHeader::new(PartKind::Shard, scene, s, Precision::F32, shard, layouts)
}

/// Bakes shard `shard` of `scene` into `dir` as `ivg bake --shard` does.
fn bake_shard(scene: &Scene, s: &BakeSettings, shard: ShardSpec, dir: &Path) -> PathBuf {
    let baker = Baker::new(scene, *s).unwrap();
    let h = header(scene, s, shard);
    let policy = CheckpointPolicy::new(dir.join(shard.checkpoint_name()));
    let out = bake_part(&baker, &h, &policy, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join(shard.file_name());
    write_part(&path, &h, out.records.iter().map(|(t, s)| (*t, s))).unwrap();
    path
}

fn exr_bytes(grid: &ivg_grid::BakedGrid, dir: &Path, name: &str) -> Vec<u8> {
    let path = dir.join(name);
    ivg_grid::write_grid(&path, grid, Precision::F32).unwrap();
    std::fs::read(path).unwrap()
}

#[test]
fn three_merged_shards_equal_one_bake_byte_for_byte() {
    let (scene, s) = (room(), settings());
    let whole = bake(&scene, &s).unwrap();
    assert!(
        whole.report.grids[0].filled > 0,
        "the fill must matter here"
    );
    let dir = fresh_temp_dir("three");
    for k in 1..=3 {
        bake_shard(&scene, &s, ShardSpec::new(k, 3).unwrap(), &dir);
    }
    let merged = merge(std::slice::from_ref(&dir)).unwrap();
    assert_eq!(merged.assembly.grids, whole.grids);
    assert_eq!(merged.assembly.reports, whole.report.grids);
    assert_eq!(merged.assembly.stats.rays(), whole.report.rays);
    for (i, (a, b)) in whole.grids.iter().zip(&merged.assembly.grids).enumerate() {
        let (x, y) = (
            exr_bytes(a, &dir, &format!("a{i}.exr")),
            exr_bytes(b, &dir, &format!("b{i}.exr")),
        );
        assert!(x == y, "grid {i}: EXR bytes differ");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn merge_refuses_foreign_missing_duplicate_and_damaged_shards() {
    let (scene, s) = (room(), settings());
    let dir = fresh_temp_dir("refuse");
    let shard = |k| ShardSpec::new(k, 3).unwrap();
    let files: Vec<PathBuf> = (1..=3)
        .map(|k| bake_shard(&scene, &s, shard(k), &dir))
        .collect();
    let err = |inputs: &[PathBuf]| merge(inputs).unwrap_err().to_string();

    // Another seed (a setting) for shard 2.
    let other = fresh_temp_dir("refuse-other");
    let seed2 = bake_shard(&scene, &BakeSettings { seed: 6, ..s }, shard(2), &other);
    let e = err(&[files[0].clone(), seed2.clone(), files[2].clone()]);
    assert!(
        e.contains(&seed2.display().to_string()) && e.contains("setting seed: 6 vs 5"),
        "{e}"
    );
    // Another scene.
    let mut moved = scene.clone();
    moved.lights[0].position.x += 0.25;
    let scene2 = bake_shard(&moved, &s, shard(3), &other);
    let e = err(&[files[0].clone(), files[1].clone(), scene2.clone()]);
    assert!(
        e.contains("scene content hash") && e.contains(&scene2.display().to_string()),
        "{e}"
    );
    // Missing, duplicate.
    let e = err(&files[..2]);
    assert!(e.contains("shard(s) 3 of 3 missing"), "{e}");
    let e = err(&[files[0].clone(), files[1].clone(), files[0].clone()]);
    assert!(e.contains("shard 1/3 again"), "{e}");
    // Truncated.
    let bytes = std::fs::read(&files[1]).unwrap();
    std::fs::write(&files[1], &bytes[..bytes.len() / 2]).unwrap();
    let e = err(std::slice::from_ref(&dir));
    assert!(
        e.contains(&files[1].display().to_string()) && e.contains("truncated or corrupt"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&other).ok();
}

#[test]
fn a_cancelled_bake_resumes_to_the_same_samples_and_refuses_foreign_checkpoints() {
    let (scene, s) = (room(), settings());
    let dir = fresh_temp_dir("resume");
    let h = header(&scene, &s, ShardSpec::WHOLE);
    let baker = Baker::new(&scene, s).unwrap();
    let path = dir.join("bake.checkpoint");
    let policy = CheckpointPolicy {
        every_vertices: Some(8),
        interval: None,
        ..CheckpointPolicy::new(path.clone())
    };
    let full = bake_part(&baker, &h, &policy, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    assert_eq!(full.records.len() as u64, h.total_vertices());
    assert!(full.checkpoints >= 3, "{} checkpoints", full.checkpoints);

    // The last checkpoint of that run holds all but the last vertex.
    let last = read_part(&path).unwrap();
    assert_eq!(last.records.len(), full.records.len() - 1);
    assert!(last.records.iter().all(|r| full.records.contains(r)));
    // A checkpoint of the first 40 vertices, as a bake killed there leaves.
    let ckpt_header = PartHeader {
        kind: PartKind::Checkpoint,
        ..h.clone()
    };
    let kept = &full.records[..40];
    write_part(&path, &ckpt_header, kept.iter().map(|(t, s)| (*t, s))).unwrap();
    // Cancelling before any vertex is baked keeps the checkpoint as it was.
    let r = bake_part(&baker, &h, &policy, &|_, _| {}, &AtomicBool::new(true));
    assert!(matches!(r, Err(BakeError::Cancelled)), "{r:?}");
    assert_eq!(read_part(&path).unwrap().records, kept);

    let resume = CheckpointPolicy {
        resume: true,
        ..policy.clone()
    };
    let again = bake_part(&baker, &h, &resume, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    assert_eq!(again.resumed, kept.len());
    assert_eq!(again.records, full.records);
    assert!(again.traced_rays < full.traced_rays);

    // Another seed's bake refuses the checkpoint, naming it and the setting.
    let other = header(&scene, &BakeSettings { seed: 6, ..s }, ShardSpec::WHOLE);
    let ckpt = PartHeader {
        kind: PartKind::Checkpoint,
        ..other
    };
    let e = load_checkpoint(&path, &ckpt).unwrap_err().to_string();
    assert!(
        e.contains(&path.display().to_string()) && e.contains("setting seed: 5 vs 6"),
        "{e}"
    );
    // So does another shard, and a corrupt file.
    let e = load_checkpoint(&path, &header(&scene, &s, ShardSpec::new(1, 2).unwrap()));
    assert!(e.unwrap_err().to_string().contains("number of shards"));
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&path, &bytes).unwrap();
    let e = bake_part(&baker, &h, &resume, &|_, _| {}, &AtomicBool::new(false)).unwrap_err();
    assert!(
        e.to_string().contains("cannot resume") && e.to_string().contains("checksum"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
