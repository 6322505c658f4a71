//! `ivg accuracy` end to end on a small baked room: a figure per object and
//! overall, the JSON equal to the printed table, and clear errors (nothing
//! written) for grids of another scene, an empty or missing folder and
//! `--probes 0`.

#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{Room, Statue, ivg, write_scene};

/// A baked small room (`ivg bake` with `extra` arguments): `(folder,
/// scene file, grid folder)`.
fn baked(
    tag: &str,
    room: &Room,
    extra: &[&str],
) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
    let (dir, scene) = write_scene("ivg-cli-accuracy", tag, "room.toml", &room.toml());
    let grids = dir.join("grids");
    let (scene_arg, grids_arg) = (scene.to_string_lossy(), grids.to_string_lossy());
    let mut args = vec!["bake", &scene_arg, "-o", &grids_arg];
    args.extend(extra);
    let r = ivg(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    (dir, scene, grids)
}

fn accuracy(
    scene: &std::path::Path,
    grids: &std::path::Path,
    extra: &[&str],
) -> std::process::Output {
    let probes = if extra.contains(&"--probes") {
        None
    } else {
        Some("64")
    };
    let mut args = vec![
        "accuracy".to_string(),
        scene.to_string_lossy().into_owned(),
        "--grids".into(),
        grids.to_string_lossy().into_owned(),
    ];
    args.extend(
        probes
            .iter()
            .flat_map(|p| ["--probes".to_string(), p.to_string()]),
    );
    args.extend([
        "--min-probes".into(),
        "32".into(),
        "--probe-paths".into(),
        "8".into(),
    ]);
    args.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    ivg(&refs)
}

#[test]
fn figures_per_object_and_overall_in_the_table_and_the_json() {
    // Baked with another path count than the scene's: still its grids.
    let (dir, scene, grids) = baked("figures", &Room::default(), &["--samples", "24"]);
    let json = dir.join("accuracy.json");
    let r = accuracy(&scene, &grids, &["--json", &json.to_string_lossy()]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&r.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let objects = v["objects"].as_array().unwrap();
    let names: Vec<&str> = objects
        .iter()
        .map(|o| o["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["statue", "floor"], "{v}");
    for o in objects {
        let (e, lo, hi) = (
            o["error"].as_f64().unwrap(),
            o["low"].as_f64().unwrap(),
            o["high"].as_f64().unwrap(),
        );
        assert!(lo <= e && e <= hi && e.is_finite(), "{o}");
        assert!(o["probes"].as_u64().unwrap() >= 32, "{o}");
        // The printed row says the same (its upper bound shows in both forms:
        // `e% [lo, hi]` and `≤ hi% (within noise)`).
        let row = format!("{:.2}", 100.0 * hi);
        let line = stdout
            .lines()
            .find(|l| l.trim_start().starts_with(o["name"].as_str().unwrap()))
            .unwrap();
        assert!(line.contains(&row), "{line} vs {row}");
    }
    let overall = &v["overall"];
    let total: u64 = objects.iter().map(|o| o["probes"].as_u64().unwrap()).sum();
    assert_eq!(overall["probes"].as_u64().unwrap(), total);
    // The statue reads its 3D grid (a scan), the floor its own 2D grid (the room).
    assert_eq!(objects[0]["scan"], true);
    assert_eq!(objects[1]["scan"], false);
    assert_eq!(v["scans"]["probes"], objects[0]["probes"], "{v}");
    assert_eq!(v["room"]["probes"], objects[1]["probes"], "{v}");
    assert!(
        stdout.contains("the scans (3D grids, surfaces)") && stdout.contains("the room (2D grids)")
    );
    assert!(
        stdout.contains("overall") && stdout.contains("worst object: `"),
        "{stdout}"
    );
    assert_eq!(v["scene"], "small");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_surface_bake_is_measured_at_its_probes_and_every_probe_can_be_listed() {
    // Simplified, so the bake's points lie on the full statue.
    let room = Room {
        statue: Some(Statue {
            detail: Some(500),
            ..Statue::default()
        }),
        ..Room::default()
    }
    .toml();
    let start = room.find("grid = { kind = \"volume\"").unwrap();
    let end = start + room[start..].find('\n').unwrap();
    let text = format!(
        "{}grid = {{ kind = \"surface\", paths_per_vertex = 32 }}{}",
        &room[..start],
        &room[end..]
    );
    let (dir, scene) = write_scene("ivg-cli-accuracy", "surface", "room.toml", &text);
    let grids = dir.join("grids");
    let r = ivg(&[
        "bake",
        &scene.to_string_lossy(),
        "-o",
        &grids.to_string_lossy(),
        "--samples",
        "24",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(grids.join("statue.surface.exr").is_file());
    let info = ivg(&["info", &scene.to_string_lossy()]);
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.contains("surface bake `statue`") && info.contains("points on the full scan"),
        "{info}"
    );
    let (json, csv) = (dir.join("a.json"), dir.join("probes.csv"));
    let r = accuracy(
        &scene,
        &grids,
        &[
            "--json",
            &json.to_string_lossy(),
            "--probes-csv",
            &csv.to_string_lossy(),
        ],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let statue = &v["objects"][0];
    assert_eq!(statue["name"], "statue");
    assert_eq!(statue["scan"], true);
    let error = statue["error"].as_f64().unwrap();
    assert!(
        error.is_finite() && error < 1.0,
        "the surface bake is read: {statue}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    let total: u64 = v["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["probes"].as_u64().unwrap())
        .sum();
    assert_eq!(rows.len() as u64, total);
    let on_statue = rows.iter().filter(|r| r.starts_with("statue,")).count() as u64;
    assert_eq!(on_statue, statue["probes"].as_u64().unwrap());
    for row in &rows {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), 11, "{row}");
        assert!(
            cells[1..10]
                .iter()
                .all(|c| c.parse::<f32>().is_ok_and(f32::is_finite)),
            "{row}"
        );
        // A statue probe's distance to the simplified mesh it reads is at
        // most the lookup's reach; others have none.
        let offset = cells[10].parse::<f32>();
        if cells[0] == "statue" {
            assert!(offset.is_ok_and(|d| d.abs() < 1.0), "{row}");
        } else {
            assert!(cells[10].is_empty(), "{row}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_reference_follows_the_bounces_the_grids_were_baked_with() {
    // Baked with 6 bounces where the scene says 2: the reference is traced
    // with the scene's unless told (a production bake of the built-in room
    // against a preview reference read 11.6% instead of 3.1%).
    let (dir, scene, grids) = baked("bounces", &Room::default(), &["--bounces", "6"]);
    let bounces = |extra: &[&str]| {
        let r = accuracy(&scene, &grids, extra);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let out = String::from_utf8_lossy(&r.stdout).into_owned();
        let line = out
            .lines()
            .find(|l| l.starts_with("reference: up to "))
            .unwrap();
        line["reference: up to ".len()..]
            .split(' ')
            .next()
            .unwrap()
            .to_string()
    };
    assert_eq!(bounces(&[]), "2");
    assert_eq!(bounces(&["--bounces", "6"]), "6");
    // The scene's own `max_bounces` wins over a preset, as in `ivg bake`.
    assert_eq!(bounces(&["--preset", "production"]), "2");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_folders_and_settings_are_clear_errors_and_write_nothing() {
    let (dir, scene, grids) = baked("bad", &Room::default(), &[]);
    let json = dir.join("accuracy.json");
    let json_arg = json.to_string_lossy().into_owned();
    // Grids of another scene: the same room with a wall.
    let other = Room {
        wall: Some([4, 3]),
        ..Room::default()
    };
    let (other_dir, other_scene) =
        write_scene("ivg-cli-accuracy", "other", "room.toml", &other.toml());
    let cases: Vec<(std::path::PathBuf, std::path::PathBuf, Vec<&str>, &str)> = vec![
        (
            other_scene.clone(),
            grids.clone(),
            vec![],
            "baked for another scene",
        ),
        (scene.clone(), dir.join("missing"), vec![], "missing"),
        (
            scene.clone(),
            other_dir.clone(),
            vec![],
            "no .exr grid files",
        ),
        (
            scene.clone(),
            grids.clone(),
            vec!["--probes", "0"],
            "--probes 0",
        ),
    ];
    for (scene, grids, extra, expected) in cases {
        let mut args = extra.clone();
        args.extend(["--json", json_arg.as_str()]);
        let r = accuracy(&scene, &grids, &args);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(
            !r.status.success() && stderr.contains(expected),
            "{expected}: {stderr}"
        );
        assert!(!json.exists(), "{expected}: nothing is written");
    }
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&other_dir).ok();
}
