//! `ivg bake --shard`, `ivg merge` and `ivg bake --resume` end to end on the
//! real binary: merged shards and a killed-then-resumed bake write the grid
//! files of one plain bake byte for byte; bad shards and checkpoints are
//! refused naming the file.

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{Room, Statue, ivg, small_scene};

/// Runs `ivg` with extra environment variables.
fn ivg_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ivg"));
    c.args(args)
        .env_remove("RUST_BACKTRACE")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the ivg binary runs")
}

fn ok(r: &Output) -> String {
    assert!(
        r.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    String::from_utf8_lossy(&r.stdout).into_owned()
}

fn fails(r: &Output) -> String {
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    assert!(
        !r.status.success(),
        "succeeded: {}",
        String::from_utf8_lossy(&r.stdout)
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

/// The `.exr` files of `dir` with their bytes, by name.
fn grids(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    out.sort();
    out
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[test]
fn merged_shards_write_the_bytes_of_one_bake() {
    let (dir, scene) = small_scene("shards");
    let (plain, one, three) = (dir.join("plain"), dir.join("one"), dir.join("three"));
    ok(&ivg(&["bake", &s(&scene), "-o", &s(&plain)]));
    let whole = grids(&plain);
    assert_eq!(whole.len(), 2, "statue and floor grids");

    ok(&ivg(&[
        "bake",
        &s(&scene),
        "--shard",
        "1/1",
        "-o",
        &s(&one),
    ]));
    let merged = dir.join("merged-one");
    ok(&ivg(&["merge", &s(&one), "-o", &s(&merged)]));
    assert!(
        grids(&merged) == whole,
        "--shard 1/1 then merge differs from a plain bake"
    );

    ok(&ivg(&[
        "bake",
        &s(&scene),
        "--shard",
        "1/3",
        "-o",
        &s(&three),
    ]));
    // Shard 2 from a Kubernetes index (0-based), shard 3 from a Slurm array 1-3.
    let out = ok(&ivg_env(
        &["bake", &s(&scene), "--shard", "auto/3", "-o", &s(&three)],
        &[("JOB_COMPLETION_INDEX", "1")],
    ));
    assert!(out.contains("shard 2/3"), "{out}");
    ok(&ivg_env(
        &["bake", &s(&scene), "--shard", "auto/3", "-o", &s(&three)],
        &[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "1")],
    ));
    let status = ok(&ivg(&["merge", "--status", &s(&three)]));
    assert!(
        status.contains("done (3): 1, 2, 3") && status.contains("missing (0)"),
        "{status}"
    );
    assert!(
        status.contains("progress: 100.0% (52 of 52 vertices)"),
        "{status}"
    );
    let merged = dir.join("merged-three");
    let out = ok(&ivg(&["merge", &s(&three), "-o", &s(&merged)]));
    assert!(out.contains("merged 3 shard(s)"), "{out}");
    assert!(
        grids(&merged) == whole,
        "3 merged shards differ from a plain bake"
    );
    // A finished shard is skipped on --resume (a requeued array task).
    let again = ok(&ivg(&[
        "bake",
        &s(&scene),
        "--shard",
        "2/3",
        "-o",
        &s(&three),
        "--resume",
    ]));
    assert!(again.contains("already done"), "{again}");
    for d in [&plain, &one, &three] {
        let left: Vec<PathBuf> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "checkpoint"))
            .collect();
        assert!(left.is_empty(), "checkpoints left behind: {left:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn merge_refuses_shards_of_other_bakes_missing_duplicate_and_truncated_ones() {
    let (dir, scene) = small_scene("merge-errors");
    let three = dir.join("three");
    for k in 1..=3 {
        let shard = format!("{k}/3");
        ok(&ivg(&[
            "bake",
            &s(&scene),
            "--shard",
            &shard,
            "-o",
            &s(&three),
        ]));
    }
    let file = |k: u32| three.join(format!("shard-{k}-of-3.ivgshard"));
    let out = dir.join("grids");

    // Another sample count (a changed setting).
    let other = dir.join("other");
    ok(&ivg(&[
        "bake",
        &s(&scene),
        "--shard",
        "2/3",
        "--samples",
        "8",
        "-o",
        &s(&other),
    ]));
    let foreign = other.join("shard-2-of-3.ivgshard");
    let e = fails(&ivg(&[
        "merge",
        &s(&file(1)),
        &s(&foreign),
        &s(&file(3)),
        "-o",
        &s(&out),
    ]));
    assert!(
        e.contains(&s(&foreign)) && e.contains("samples_per_vertex: 8 vs 16"),
        "{e}"
    );

    // Another scene: the light moved.
    let text = std::fs::read_to_string(&scene).unwrap();
    let moved = dir.join("moved.toml");
    std::fs::write(
        &moved,
        text.replace("position = [0, 2, 1]", "position = [0, 2, 1.5]"),
    )
    .unwrap();
    let elsewhere = dir.join("elsewhere");
    ok(&ivg(&[
        "bake",
        &s(&moved),
        "--shard",
        "3/3",
        "-o",
        &s(&elsewhere),
    ]));
    let foreign = elsewhere.join("shard-3-of-3.ivgshard");
    let e = fails(&ivg(&[
        "merge",
        &s(&file(1)),
        &s(&file(2)),
        &s(&foreign),
        "-o",
        &s(&out),
    ]));
    assert!(
        e.contains(&s(&foreign)) && e.contains("scene content hash"),
        "{e}"
    );

    // Missing and duplicate shards.
    let e = fails(&ivg(&["merge", &s(&file(1)), &s(&file(2)), "-o", &s(&out)]));
    assert!(e.contains("shard(s) 3 of 3 missing"), "{e}");
    let e = fails(&ivg(&["merge", &s(&three), &s(&file(2)), "-o", &s(&out)]));
    assert!(e.contains("shard 2/3 again"), "{e}");

    // A truncated shard file.
    let bytes = std::fs::read(file(2)).unwrap();
    std::fs::write(file(2), &bytes[..bytes.len() - 100]).unwrap();
    let e = fails(&ivg(&["merge", &s(&three), "-o", &s(&out)]));
    assert!(
        e.contains(&s(&file(2))) && e.contains("truncated or corrupt"),
        "{e}"
    );
    let status = ok(&ivg(&["merge", "--status", &s(&three)]));
    assert!(
        status.contains("unreadable") && status.contains("missing (1): 2"),
        "{status}"
    );
    assert!(!out.exists(), "nothing is written by a failed merge");

    // Bad --shard arguments.
    let e = fails(&ivg_env(&["bake", &s(&scene), "--shard", "auto/3"], &[]));
    assert!(e.contains("SLURM_ARRAY_TASK_ID"), "{e}");
    let e = fails(&ivg_env(
        &["bake", &s(&scene), "--shard", "auto/3"],
        &[("JOB_COMPLETION_INDEX", "3")],
    ));
    assert!(e.contains("3 tasks"), "{e}");
    let e = fails(&ivg(&["bake", &s(&scene), "--shard", "4/3"]));
    assert!(e.contains("1 ≤ K ≤ N"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A room with 612 grid vertices at 8192 paths each: about 4 s on one
/// thread, long enough to be killed well before the end.
fn bigger_scene(dir: &Path) -> PathBuf {
    let scene = dir.join("bigger.toml");
    let room = Room {
        name: "bigger",
        samples_per_vertex: 8192,
        camera: false,
        statue: Some(Statue {
            grid: [8, 8, 8],
            ..Statue::default()
        }),
        floor: [10, 10],
        ..Room::default()
    };
    std::fs::write(&scene, room.toml()).unwrap();
    scene
}

#[test]
fn a_bake_killed_midway_resumes_to_the_same_bytes() {
    let (dir, _) = small_scene("resume");
    let scene = bigger_scene(&dir);
    let (whole, killed) = (dir.join("whole"), dir.join("killed"));
    ok(&ivg(&[
        "bake",
        &s(&scene),
        "-o",
        &s(&whole),
        "--threads",
        "2",
    ]));

    let mut child = Command::new(env!("CARGO_BIN_EXE_ivg"))
        .args(["bake", &s(&scene), "-o", &s(&killed), "--threads", "1"])
        .args(["--checkpoint-vertices", "16", "--checkpoint-every", "0"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let ckpt = killed.join("bake.checkpoint");
    let start = Instant::now();
    while !ckpt.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no checkpoint appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        grids(&killed).is_empty(),
        "the bake finished before it was killed"
    );
    let part = ivg_bake::distributed::read_part(&ckpt).unwrap();
    assert!(
        !part.records.is_empty() && part.records.len() < 612,
        "{}",
        part.records.len()
    );
    let status = ok(&ivg(&["merge", "--status", &s(&killed)]));
    assert!(status.contains("running (1): 1 ("), "{status}");

    // A checkpoint of other settings, or a corrupt one, is refused by name.
    let e = fails(&ivg(&[
        "bake",
        &s(&scene),
        "-o",
        &s(&killed),
        "--resume",
        "--samples",
        "16",
    ]));
    assert!(
        e.contains(&s(&ckpt)) && e.contains("samples_per_vertex"),
        "{e}"
    );
    let corrupt = dir.join("corrupt");
    std::fs::create_dir_all(&corrupt).unwrap();
    let mut bytes = std::fs::read(&ckpt).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    std::fs::write(corrupt.join("bake.checkpoint"), &bytes).unwrap();
    let e = fails(&ivg(&["bake", &s(&scene), "-o", &s(&corrupt), "--resume"]));
    assert!(
        e.contains("bake.checkpoint") && e.contains("checksum"),
        "{e}"
    );

    let out = ok(&ivg(&[
        "bake",
        &s(&scene),
        "-o",
        &s(&killed),
        "--resume",
        "--threads",
        "2",
    ]));
    let resumed = format!("resumed {} of 612 vertices", part.records.len());
    assert!(out.contains(&resumed), "{out}");
    assert!(grids(&killed) == grids(&whole), "the resumed bake differs");
    assert!(
        !ckpt.exists(),
        "the checkpoint is removed once the grids are written"
    );
    std::fs::remove_dir_all(&dir).ok();
}
