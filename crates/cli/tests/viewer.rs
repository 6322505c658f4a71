//! The viewer end to end in a real window: `ivg SCENE --screenshot F.png
//! --frames N` under Xvfb (started here) on whatever Vulkan device the
//! machine has (lavapipe in CI). Proves that the window opens, the scene is
//! loaded and drawn through the paint callback, the missing grids are baked
//! and cached, the saved image is a scene and not a blank window, and a bad
//! file is an error message with a non-zero exit, not a panic.
//!
//! Skipped with a message when `Xvfb` is not installed, unless
//! `IVG_REQUIRE_VIEWER=1` (CI), where that is a failure.

#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

mod common;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Longest a viewer run may take (a debug build baking on two cores).
const RUN_TIMEOUT: Duration = Duration::from_secs(400);

struct Xvfb {
    child: Child,
    display: String,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn find_in_path(name: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// Starts Xvfb on a free display, or says why the test is skipped.
fn start_xvfb() -> Option<Xvfb> {
    let required = std::env::var("IVG_REQUIRE_VIEWER").is_ok_and(|v| v == "1");
    let Some(xvfb) = find_in_path("Xvfb") else {
        assert!(!required, "IVG_REQUIRE_VIEWER=1 but Xvfb is not installed");
        eprintln!("skipping the viewer test: Xvfb is not installed (apt-get install xvfb)");
        return None;
    };
    // A display number of our own: several test runs may share the machine.
    for n in (0..20).map(|i| 90 + (std::process::id() % 500) + i * 7) {
        let socket = PathBuf::from(format!("/tmp/.X11-unix/X{n}"));
        let lock = PathBuf::from(format!("/tmp/.X{n}-lock"));
        if socket.exists() || lock.exists() {
            continue;
        }
        let child = Command::new(&xvfb)
            .args([
                format!(":{n}").as_str(),
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        let mut server = Xvfb {
            child,
            display: format!(":{n}"),
        };
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(15) {
            if socket.exists() {
                return Some(server);
            }
            if let Ok(Some(_)) = server.child.try_wait() {
                break; // lost a race for this display: try the next
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    panic!("could not start Xvfb on any display");
}

/// Runs the viewer with a private config and cache folder, killing it after
/// [`RUN_TIMEOUT`].
fn run_viewer(x: &Xvfb, home: &Path, args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ivg"))
        .args(args)
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env("XDG_CACHE_HOME", home.join("cache"))
        .env_remove("RUST_BACKTRACE")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the ivg binary runs");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > RUN_TIMEOUT {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "the viewer did not finish in {RUN_TIMEOUT:?}\nstdout: {}\nstderr: {}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn text(out: &Output) -> String {
    format!(
        "status {:?}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn viewer_draws_the_scene_bakes_and_caches_grids_and_reports_bad_files() {
    let Some(x) = start_xvfb() else {
        return;
    };
    let (dir, scene) = common::small_scene("viewer");
    let shot = dir.join("shot.png");
    let scene_arg = scene.to_string_lossy().into_owned();
    let shot_arg = shot.to_string_lossy().into_owned();

    // First run: no grids anywhere, so the viewer bakes them before saving.
    let first = run_viewer(
        &x,
        &dir,
        &[&scene_arg, "--screenshot", &shot_arg, "--frames", "5"],
    );
    assert!(first.status.success(), "{}", text(&first));
    let image = image::open(&shot).expect("a PNG was written").to_rgb8();
    assert!(
        image.width() >= 200 && image.height() >= 200,
        "{}×{}",
        image.width(),
        image.height()
    );
    let colours: HashSet<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() >= 50,
        "only {} distinct colours: a blank image",
        colours.len()
    );
    // The background is black; the scene (a statue on a floor, framed by
    // the scene's camera) covers a good part of the view.
    let lit = image
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c > 8))
        .count();
    let fraction = lit as f64 / (image.width() * image.height()) as f64;
    assert!(
        fraction > 0.2,
        "only {:.1}% of the pixels show the scene",
        fraction * 100.0
    );

    // The bake was cached under XDG_CACHE_HOME, one grid file per object.
    let cache = dir.join("cache/ivg/grids");
    let entries: Vec<_> = std::fs::read_dir(&cache).unwrap().flatten().collect();
    assert_eq!(entries.len(), 1, "one cache entry in {}", cache.display());
    let files = std::fs::read_dir(entries[0].path()).unwrap().count();
    assert_eq!(files, 2, "statue and floor grids");

    assert!(
        String::from_utf8_lossy(&first.stdout).contains("grids: baked"),
        "{}",
        text(&first)
    );

    // Second run: the grids come from the cache and draw the same image.
    let second = dir.join("again.png");
    let again = run_viewer(
        &x,
        &dir,
        &[
            &scene_arg,
            "--screenshot",
            &second.to_string_lossy(),
            "--frames",
            "2",
        ],
    );
    assert!(again.status.success(), "{}", text(&again));
    assert!(
        String::from_utf8_lossy(&again.stdout).contains("grids: from the cache"),
        "{}",
        text(&again)
    );
    let a = image::open(&shot).unwrap().to_rgb8();
    let b = image::open(&second).unwrap().to_rgb8();
    assert_eq!(a.dimensions(), b.dimensions());
    let max_diff = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |i| p.0[i].abs_diff(q.0[i])))
        .max()
        .unwrap_or(0);
    assert!(
        max_diff <= 2,
        "cached grids draw the same image (max difference {max_diff})"
    );

    // A file that is not a scene: an error naming it, exit status 1, no panic.
    let bad = dir.join("not-a-scene.obj");
    std::fs::write(&bad, "this is not an obj\nf 1 2 99\n").unwrap();
    let out = run_viewer(
        &x,
        &dir,
        &[
            &bad.to_string_lossy(),
            "--screenshot",
            &dir.join("bad.png").to_string_lossy(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        stderr.contains("not-a-scene.obj") && !stderr.contains("panicked"),
        "{}",
        text(&out)
    );
    assert!(!dir.join("bad.png").exists());

    std::fs::remove_dir_all(&dir).ok();
}

/// Progressive refinement and automatic exposure in the real window: a
/// scene asking for 1024 paths per vertex shows the 256-path preview, then
/// refines in rounds of 512 and 256 paths; `--rounds 2` waits for both to be
/// swapped in, each printed with a lower estimated error. The image is
/// automatically exposed: under 5% of its pixels within 5 codes of white.
/// A second run starts from the cached final round and bakes nothing.
#[test]
fn viewer_refines_in_rounds_with_falling_error_and_resumes_from_the_cache() {
    let Some(x) = start_xvfb() else {
        return;
    };
    let (dir, scene) = common::small_scene("viewer-refine");
    let file = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(
        &scene,
        file.replace("samples_per_vertex = 16", "samples_per_vertex = 1024"),
    )
    .unwrap();
    let shot = dir.join("refined.png");
    let args = [
        scene.to_string_lossy().into_owned(),
        "--screenshot".into(),
        shot.to_string_lossy().into_owned(),
        "--frames".into(),
        "3".into(),
        "--rounds".into(),
        "2".into(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let first = run_viewer(&x, &dir, &args);
    assert!(first.status.success(), "{}", text(&first));
    let stdout = String::from_utf8_lossy(&first.stdout).into_owned();
    let errors: Vec<f64> = stdout
        .lines()
        .filter(|l| l.starts_with("refined round"))
        .map(|l| {
            let e = l.split("estimated error ").nth(1).unwrap();
            e.split('%').next().unwrap().parse().unwrap()
        })
        .collect();
    assert_eq!(errors.len(), 2, "{}", text(&first));
    assert!(errors[1] < errors[0], "{errors:?}\n{}", text(&first));
    assert!(
        stdout.contains("round 3 of 3: 1024 paths/vertex"),
        "{}",
        text(&first)
    );

    let image = image::open(&shot).unwrap().to_rgb8();
    let near_white = image
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c >= 250))
        .count();
    let share = near_white as f64 / f64::from(image.width() * image.height());
    assert!(share < 0.05, "{:.1}% of pixels near white", share * 100.0);

    let again = run_viewer(&x, &dir, &args);
    assert!(again.status.success(), "{}", text(&again));
    let stdout = String::from_utf8_lossy(&again.stdout);
    assert!(
        stdout.contains("from the cache: 3 of 3 rounds (1024 paths/vertex)")
            && !stdout.contains("refined round"),
        "{}",
        text(&again)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Without a subcommand the arguments are the viewer's; subcommands still
/// win over a scene path, and bad viewer arguments fail before any window.
#[test]
fn viewer_arguments_are_parsed_before_any_window_opens() {
    let zero = common::ivg(&["--screenshot", "x.png", "--frames", "0"]);
    assert!(!zero.status.success());
    assert!(
        String::from_utf8_lossy(&zero.stderr).contains("--frames"),
        "{}",
        text(&zero)
    );
    let both = common::ivg(&["scene.toml", "info"]);
    assert!(
        !both.status.success(),
        "a scene and a subcommand together: {}",
        text(&both)
    );
    let info = common::ivg(&["info"]);
    assert!(info.status.success(), "{}", text(&info));
    assert!(
        String::from_utf8_lossy(&info.stdout).contains("default room"),
        "{}",
        text(&info)
    );
    let help = common::ivg(&["view", "--help"]);
    assert!(
        String::from_utf8_lossy(&help.stdout).contains("--screenshot"),
        "{}",
        text(&help)
    );
}
