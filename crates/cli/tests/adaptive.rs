//! `ivg bake --target-error` and the effect plan end to end on a small
//! scene file: the plan is printed before the bake, the report shows the
//! measured shares and paths per vertex, grids are written, and arguments
//! that cannot go together are clear errors.

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{ivg, small_scene};

/// Runs `ivg args`, asserts it succeeded (showing its stderr), returns stdout.
fn succeeded(args: &[&str]) -> String {
    let r = ivg(args);
    assert!(
        r.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    String::from_utf8_lossy(&r.stdout).into_owned()
}

#[test]
fn bake_to_a_target_error_prints_plan_shares_and_paths() {
    let (dir, scene) = small_scene("target");
    let out = dir.join("grids");
    let s = scene.to_string_lossy();
    let o = out.to_string_lossy();
    let stdout = succeeded(&[
        "bake",
        &s,
        "-o",
        &o,
        "--samples",
        "256",
        "--target-error",
        "0.2",
        "--threads",
        "2",
    ]);
    let plan = stdout.find("effect plan:").expect("plan printed");
    let baking = stdout
        .find("baking `small` to relative error 0.2")
        .expect("{stdout}");
    assert!(plan < baking, "the plan comes before any ray:\n{stdout}");
    // The report puts each figure in its place: the replica size the bake
    // announced, then the noise it reached (a fraction, not a path count).
    let replica = stdout
        .split("in replicas of ")
        .nth(1)
        .and_then(|rest| rest.split(',').next())
        .expect("replica size announced");
    let report = stdout
        .lines()
        .find(|l| l.starts_with("adaptive: target"))
        .expect("adaptive report");
    assert!(
        report.contains(&format!("replicas of {replica} paths")),
        "{report}"
    );
    let reached = report
        .split("reached energy-weighted ")
        .nth(1)
        .and_then(|rest| rest.split(',').next())
        .and_then(|x| x.parse::<f64>().ok())
        .expect("reached noise");
    assert!(reached > 0.0 && reached < 1.0, "{report}");
    for needle in [
        "point `",
        "emissive triangles",
        "measured contribution and cost",
        "bounce 1",
        "to relative error 0.2 (energy-weighted)",
        "adaptive: target relative error 0.2000 (energy-weighted)",
        "reached energy-weighted",
        "paths per vertex: min",
        "round 0:",
    ] {
        assert!(stdout.contains(needle), "{needle}:\n{stdout}");
    }
    for name in ["statue", "floor"] {
        let grid = ivg_grid::read_grid(&out.join(format!("{name}.exr"))).unwrap();
        assert!(grid.irradiance.iter().flatten().all(|v| v.is_finite()));
    }
    // After `ivg bake <scene> -o <out> --target-error`.
    let cases: [(&[&str], &str); 3] = [
        (&["0"], "target_error"),
        (&["0.1", "--shard", "1/2"], "cannot be sharded"),
        (&["0.1", "--samples", "16"], "below the first round"),
    ];
    for (extra, expect) in cases {
        let args = [&["bake", &s, "-o", &o, "--target-error"], extra].concat();
        let r = ivg(&args);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} should fail");
        assert!(
            stderr.contains(expect) && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
    }
    // Per vertex on request; an unknown allocation is a clear error.
    let stdout = succeeded(&[
        "bake",
        &s,
        "-o",
        &o,
        "--samples",
        "256",
        "--target-error",
        "0.2",
        "--target-allocation",
        "per-vertex",
    ]);
    assert!(
        stdout.contains("target relative error 0.2000 (per-vertex)"),
        "{stdout}"
    );
    let r = ivg(&[
        "bake",
        &s,
        "-o",
        &o,
        "--target-error",
        "0.2",
        "--target-allocation",
        "even",
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && stderr.contains("expected energy-weighted or per-vertex"),
        "{stderr}"
    );
    // The lookup and emitter flags: a bad value is a clear error.
    for (flag, value, expect) in [
        (
            "--grid-filter",
            "nearest",
            "expected trilinear or geometry-aware",
        ),
        ("--relocation", "maybe", "maybe"),
        (
            "--emissive-direct",
            "sometimes",
            "expected per-frame or baked",
        ),
    ] {
        let r = ivg(&["bake", &s, "-o", &o, flag, value]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(
            !r.status.success() && stderr.contains(expect),
            "{flag} {value}: {stderr}"
        );
    }
    // Good values reach the plan.
    let quick_bake = |extra: &[&str]| {
        let base: [&str; 6] = ["bake", &s, "-o", &o, "--samples", "16"];
        succeeded(&[&base[..], extra].concat())
    };
    let stdout = quick_bake(&["--grid-filter", "trilinear", "--relocation", "off"]);
    assert!(
        stdout.contains("trilinear lookup, relocation off"),
        "{stdout}"
    );
    let stdout = quick_bake(&["--emissive-direct", "baked"]);
    assert!(
        stdout.contains("area lights") && stdout.contains("no emissive triangles"),
        "{stdout}"
    );
    let stdout = succeeded(&["info", &s]);
    assert!(
        stdout.contains("effect plan:") && stdout.contains("2D grids (1)"),
        "{stdout}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
