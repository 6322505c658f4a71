//! Faults end to end on the binary: SIGTERM and SIGINT during a bake
//! (sharded or not), two bakes into one folder, a full disk, a read-only
//! output folder, a shard truncated before a merge, a checkpoint of an
//! older format, an output path under a regular file, and grids a scene
//! cannot have. Each is a clear error (or, for a signal, a kept
//! checkpoint and the shell's status), and no partial file is left looking
//! finished.

#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{Room, Statue, ivg};

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ivg-faults-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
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
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

/// A room of 612 grid vertices at 8192 paths each: seconds on one thread,
/// long enough to be stopped well before the end.
fn slow_scene(d: &Path) -> PathBuf {
    let scene = d.join("slow.toml");
    let room = Room {
        name: "slow",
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

/// A room that bakes in a fraction of a second.
fn quick_scene(d: &Path) -> PathBuf {
    let scene = d.join("quick.toml");
    let room = Room {
        name: "quick",
        samples_per_vertex: 16,
        camera: false,
        ..Room::default()
    };
    std::fs::write(&scene, room.toml()).unwrap();
    scene
}

/// The files of `dir` that look finished (grid files, shard files) or are
/// temporary, by name.
fn outputs(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".exr") || n.ends_with(".ivgshard") || n.ends_with(".tmp"))
        .collect();
    names.sort();
    names
}

fn grid_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    outputs(dir)
        .into_iter()
        .filter(|n| n.ends_with(".exr"))
        .map(|n| {
            let b = std::fs::read(dir.join(&n)).unwrap();
            (n, b)
        })
        .collect()
}

/// Starts `ivg bake` in the background.
fn spawn_bake(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_ivg"))
        .arg("bake")
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `ivg bake SCENE -o OUT` on one thread, checkpointing every 16 vertices
/// (so that a signal or a second bake meets it mid-way).
fn spawn_checkpointing_bake(scene: &Path, out: &Path) -> Child {
    spawn_bake(&[
        &s(scene),
        "-o",
        &s(out),
        "--threads",
        "1",
        "--checkpoint-every",
        "0",
        "--checkpoint-vertices",
        "16",
    ])
}

/// Waits until `file` exists (the bake is under way).
fn wait_for(file: &Path, child: &mut Child) {
    let start = Instant::now();
    while !file.exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "the bake ended ({status}) before {} appeared",
                file.display()
            );
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "{} never appeared",
            file.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Sends `signal` (`TERM`, `INT`) to `child` with kill(1).
fn signal(child: &Child, signal: &str) {
    let pid = child.id().to_string();
    let st = Command::new("kill")
        .args([&format!("-{signal}"), &pid])
        .status()
        .unwrap();
    assert!(st.success());
}

/// Stops a bake with `sig` once its checkpoint exists; returns its exit
/// code and stderr.
fn stop_with(mut child: Child, ckpt: &Path, sig: &str) -> (Option<i32>, String) {
    wait_for(ckpt, &mut child);
    signal(&child, sig);
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `stopped by SIG: checkpoint F holds N of M vertices` → N.
fn kept(stderr: &str, sig: &str, ckpt: &Path) -> usize {
    let line = stderr
        .lines()
        .find(|l| l.starts_with(&format!("stopped by {sig}: checkpoint {}", ckpt.display())))
        .unwrap_or_else(|| panic!("no `stopped by {sig}` line:\n{stderr}"));
    assert!(line.contains("--resume"), "{line}");
    let at = line.find(" holds ").unwrap() + 7;
    line[at..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

// ------------------------------------------------------------- signals

/// SIGTERM during a bake: the checkpoint is written with every finished
/// vertex, the bake says so and exits 143, and `--resume` gives the bytes
/// of an uninterrupted bake.
#[test]
fn sigterm_keeps_the_checkpoint_and_resume_gives_the_same_bytes() {
    let d = dir("sigterm");
    let scene = slow_scene(&d);
    let (whole, stopped) = (d.join("whole"), d.join("stopped"));
    ok(&ivg(&[
        "bake",
        &s(&scene),
        "-o",
        &s(&whole),
        "--threads",
        "2",
    ]));
    let ckpt = stopped.join("bake.checkpoint");
    let child = spawn_checkpointing_bake(&scene, &stopped);
    let (code, stderr) = stop_with(child, &ckpt, "TERM");
    assert_eq!(code, Some(143), "{stderr}");
    let n = kept(&stderr, "SIGTERM", &ckpt);
    let part = ivg_bake::distributed::read_part(&ckpt).unwrap();
    assert_eq!(
        part.records.len(),
        n,
        "the checkpoint holds what the bake said"
    );
    assert!(n > 0 && n < 612, "{n}");
    assert!(outputs(&stopped).is_empty(), "{:?}", outputs(&stopped));
    let out = ok(&ivg(&[
        "bake",
        &s(&scene),
        "-o",
        &s(&stopped),
        "--resume",
        "--threads",
        "2",
    ]));
    assert!(
        out.contains(&format!("resumed {n} of 612 vertices")),
        "{out}"
    );
    assert!(
        grid_bytes(&stopped) == grid_bytes(&whole),
        "the resumed bake differs"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// SIGINT (Ctrl-C) during a shard: exit 130, the shard's checkpoint kept,
/// and the resumed shard file is the uninterrupted one byte for byte.
#[test]
fn sigint_during_a_shard_resumes_to_the_same_shard_file() {
    let d = dir("sigint");
    let scene = slow_scene(&d);
    let (direct, stopped) = (d.join("direct"), d.join("stopped"));
    let shard = ["--shard", "2/3"];
    let mut args = vec![
        s(&scene),
        "-o".into(),
        s(&direct),
        "--threads".into(),
        "2".into(),
    ];
    args.extend(shard.iter().map(|a| a.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&ivg(&[&["bake"], &args[..]].concat()));
    let ckpt = stopped.join("shard-2-of-3.checkpoint");
    let child = spawn_bake(&[
        &s(&scene),
        "-o",
        &s(&stopped),
        "--shard",
        "2/3",
        "--threads",
        "1",
        "--checkpoint-every",
        "0",
        "--checkpoint-vertices",
        "8",
    ]);
    let (code, stderr) = stop_with(child, &ckpt, "INT");
    assert_eq!(code, Some(130), "{stderr}");
    let n = kept(&stderr, "SIGINT", &ckpt);
    assert!(n > 0 && n < 204, "{n}");
    assert!(outputs(&stopped).is_empty());
    let out = ok(&ivg(&[
        "bake",
        &s(&scene),
        "-o",
        &s(&stopped),
        "--shard",
        "2/3",
        "--resume",
    ]));
    assert!(
        out.contains(&format!("resumed {n} of 204 vertices")),
        "{out}"
    );
    let a = std::fs::read(direct.join("shard-2-of-3.ivgshard")).unwrap();
    let b = std::fs::read(stopped.join("shard-2-of-3.ivgshard")).unwrap();
    assert!(a == b, "the resumed shard differs");
    std::fs::remove_dir_all(&d).ok();
}

// ------------------------------------------------------------- one writer

/// A second bake into a folder a bake is writing is refused, naming the
/// folder and the first bake's process; shards of one bake share a folder.
#[test]
fn two_bakes_into_one_folder_are_refused() {
    let d = dir("lock");
    let scene = slow_scene(&d);
    let out = d.join("out");
    let first = spawn_checkpointing_bake(&scene, &out);
    let mut first = first;
    wait_for(&out.join("bake.checkpoint"), &mut first);
    let e = fails(&ivg(&["bake", &s(&scene), "-o", &s(&out)]));
    assert!(
        e.contains(&s(&out)) && e.contains("another ivg is writing this output"),
        "{e}"
    );
    assert!(e.contains(&format!("pid {}", first.id())), "{e}");
    let e = fails(&ivg(&["merge", &s(&out), "-o", &s(&out)]));
    assert!(e.contains("another ivg is writing this output"), "{e}");
    // A shard of the same folder is another output: it may run beside it.
    let quick = quick_scene(&d);
    ok(&ivg(&[
        "bake",
        &s(&quick),
        "-o",
        &s(&out),
        "--shard",
        "1/2",
    ]));
    signal(&first, "TERM");
    let status = first.wait_with_output().unwrap().status;
    assert_eq!(status.code(), Some(143));
    // The lock went with the process.
    ok(&ivg(&["bake", &s(&quick), "-o", &s(&out)]));
    std::fs::remove_dir_all(&d).ok();
}

// ------------------------------------------------------------- disks

/// Runs `mount` with `args`; false when it cannot (not root, no tmpfs).
fn mount(args: &[&str]) -> bool {
    Command::new("mount")
        .args(args)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn umount(p: &Path) {
    let _ = Command::new("umount").arg(p).status();
}

/// Whether a failing bake into `out` left nothing that looks finished.
fn assert_nothing_finished(out: &Path) {
    let left = outputs(out);
    assert!(
        left.is_empty(),
        "left behind in {}: {left:?}",
        out.display()
    );
}

/// A disk that fills up: a 128 KiB tmpfs holds the grids of a small bake
/// (a few KiB) but not those of the same room with a 64² floor grid
/// (~400 KiB). The second bake fails naming the file and the system's
/// reason, and the folder keeps the first bake's files byte for byte, with
/// no temporary file left: the statue's new grid, written before the disk
/// filled, was never renamed over the old one.
#[test]
fn a_full_disk_is_an_error_and_leaves_no_partial_file() {
    let d = dir("full");
    let out = d.join("small-disk");
    std::fs::create_dir_all(&out).unwrap();
    if !mount(&["-t", "tmpfs", "-o", "size=128k", "tmpfs", &s(&out)]) {
        println!("skipping: cannot mount a small tmpfs here (needs root)");
        return;
    }
    let small = quick_scene(&d);
    let first = ivg(&["bake", &s(&small), "-o", &s(&out)]);
    let before = grid_bytes(&out);
    let large = d.join("large.toml");
    let room = Room {
        name: "large",
        samples_per_vertex: 4,
        camera: false,
        floor: [64, 64],
        ..Room::default()
    };
    std::fs::write(&large, room.toml()).unwrap();
    let r = ivg(&["bake", &s(&large), "-o", &s(&out)]);
    let e = String::from_utf8_lossy(&r.stderr).into_owned();
    let after = grid_bytes(&out);
    let left = outputs(&out);
    umount(&out);
    ok(&first);
    assert_eq!(before.len(), 2, "the small bake wrote {before:?}");
    assert_eq!(r.status.code(), Some(1), "{e}");
    assert!(
        e.contains(&s(&out)) && e.contains("No space left on device"),
        "{e}"
    );
    assert!(
        after == before,
        "the failed bake changed the folder's grid files"
    );
    assert!(
        !left.iter().any(|n| n.ends_with(".tmp")),
        "left behind: {left:?}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A read-only output folder: a clear error naming it, nothing written.
#[test]
fn a_read_only_output_folder_is_an_error() {
    let d = dir("ro");
    let out = d.join("read-only");
    std::fs::create_dir_all(&out).unwrap();
    let root = Command::new("id").arg("-u").output().unwrap().stdout == b"0\n";
    let mounted = root && mount(&["-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", &s(&out)]);
    if !mounted {
        if root {
            println!("skipping: root ignores permissions and cannot mount here");
            return;
        }
        let mut p = std::fs::metadata(&out).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut p, 0o555);
        std::fs::set_permissions(&out, p).unwrap();
    }
    let scene = quick_scene(&d);
    let r = ivg(&["bake", &s(&scene), "-o", &s(&out)]);
    let e = String::from_utf8_lossy(&r.stderr).into_owned();
    let left = outputs(&out);
    if mounted {
        umount(&out);
    }
    assert_eq!(r.status.code(), Some(1), "{e}");
    assert!(e.contains(&s(&out)), "{e}");
    assert!(
        e.contains("Read-only file system") || e.contains("Permission denied"),
        "{e}"
    );
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(&d).ok();
}

// ------------------------------------------------------------- merge, checkpoints

/// A shard truncated before the merge reads it: an error naming it, and
/// the grid folder keeps the grids it had (nothing half-replaced).
#[test]
fn a_truncated_shard_fails_the_merge_and_keeps_the_old_grids() {
    let d = dir("truncated");
    let scene = quick_scene(&d);
    let shards = d.join("shards");
    for k in ["1/2", "2/2"] {
        ok(&ivg(&["bake", &s(&scene), "-o", &s(&shards), "--shard", k]));
    }
    let grids = d.join("grids");
    ok(&ivg(&["merge", &s(&shards), "-o", &s(&grids)]));
    let before = grid_bytes(&grids);
    assert!(!before.is_empty());
    let victim = shards.join("shard-2-of-2.ivgshard");
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = fails(&ivg(&["merge", &s(&shards), "-o", &s(&grids)]));
    assert!(
        e.contains(&s(&victim)) && e.contains("truncated or corrupt"),
        "{e}"
    );
    assert!(grid_bytes(&grids) == before, "the merge touched the grids");
    assert!(!outputs(&grids).iter().any(|n| n.ends_with(".tmp")));
    std::fs::remove_dir_all(&d).ok();
}

/// A checkpoint written by an older format version is refused on
/// `--resume` with an error naming it, its version and what to do.
#[test]
fn a_checkpoint_of_an_older_format_is_refused_by_name() {
    let d = dir("old-ckpt");
    let scene = slow_scene(&d);
    let out = d.join("out");
    let ckpt = out.join("bake.checkpoint");
    let child = spawn_checkpointing_bake(&scene, &out);
    let (code, _) = stop_with(child, &ckpt, "TERM");
    assert_eq!(code, Some(143));
    let mut bytes = std::fs::read(&ckpt).unwrap();
    let old = ivg_bake::distributed::FORMAT_VERSION - 1;
    bytes[8..12].copy_from_slice(&old.to_le_bytes());
    std::fs::write(&ckpt, &bytes).unwrap();
    let e = fails(&ivg(&["bake", &s(&scene), "-o", &s(&out), "--resume"]));
    assert!(
        e.contains(&s(&ckpt))
            && e.contains(&format!("version {old}"))
            && e.contains("delete it to start over"),
        "{e}"
    );
    assert_nothing_finished(&out);
    std::fs::remove_dir_all(&d).ok();
}

// ------------------------------------------------------------- settings

/// An output path under a regular file names the flag, the path and the
/// file in the way.
#[test]
fn an_output_under_a_regular_file_names_it() {
    let d = dir("under-file");
    let file = d.join("notes.txt");
    std::fs::write(&file, "not a folder").unwrap();
    let scene = quick_scene(&d);
    let target = file.join("grids");
    let e = fails(&ivg(&["bake", &s(&scene), "-o", &s(&target)]));
    assert!(
        e.contains("-o")
            && e.contains(&s(&target))
            && e.contains(&format!("{} is a regular file", s(&file))),
        "{e}"
    );
    let e = fails(&ivg(&["merge", &s(&d), "-o", &s(&target)]));
    assert!(e.contains("is a regular file"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

/// A 2048³ grid and eight 2048² planar grids: errors naming the scene
/// file, the object and its grid setting.
#[test]
fn grids_too_large_name_the_scene_file_and_the_setting() {
    let d = dir("grids");
    let cube = d.join("cube.toml");
    std::fs::write(
        &cube,
        "[[object]]\nname = \"statue\"\nshape = { kind = \"statue\", triangles = 200 }\n\
grid = { kind = \"volume\", resolution = [2048, 2048, 2048] }\n",
    )
    .unwrap();
    let e = fails(&ivg(&["bake", &s(&cube), "-o", &s(&d.join("o1"))]));
    assert!(
        e.contains(&s(&cube))
            && e.contains("object `statue`")
            && e.contains("grid.resolution = [2048, 2048, 2048]"),
        "{e}"
    );
    let mut walls = String::new();
    for i in 0..8 {
        walls += &format!(
            "[[object]]\nname = \"wall {i}\"\nshape = {{ kind = \"quad\", size = [4.0, 4.0] }}\n\
translate = [{}.0, 0.0, 0.0]\ngrid = {{ kind = \"planar\", resolution = [2048, 2048], facing = \"+y\" }}\n\n",
            5 * i
        );
    }
    let eight = d.join("eight-walls.toml");
    std::fs::write(&eight, walls).unwrap();
    let e = fails(&ivg(&[
        "bake",
        &s(&eight),
        "-o",
        &s(&d.join("o2")),
        "--memory-limit",
        "8G",
    ]));
    assert!(
        e.contains(&s(&eight))
            && e.contains("object `wall ")
            && e.contains("grid.resolution = [2048, 2048]")
            && e.contains("memory limit"),
        "{e}"
    );
    assert_nothing_finished(&d.join("o2"));
    std::fs::remove_dir_all(&d).ok();
}
