//! The memory budget under the process's real limits, end to end on the
//! binary: each hostile input of issue 34, generated small here, run by
//! `ivg` under an address-space limit of 4 GB (`ulimit -v 4000000` in a
//! shell that then execs `ivg`, no `--memory-limit`, no IVG_MEMORY_LIMIT)
//! and under a 4 GB cgroup limit (a fixture tree of `/proc` and `/sys`
//! files, [`ivg_scene::budget::LIMITS_ROOT_ENV`]). The invariant: `ivg`
//! exits with status 1 (not a signal: no abort on a failed allocation) and
//! an error naming the file and the limit that binds, and its peak address
//! space (`VmPeak`, printed with IVG_PEAK_MEMORY) stays inside the limit.

#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

mod common;

use std::io::Write;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The address-space limit of the issue, in KiB as `ulimit -v` takes it.
const LIMIT_KIB: u64 = 4_000_000;

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ivg-limits-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn clean(command: &mut Command) -> &mut Command {
    command
        .env_remove("RUST_BACKTRACE")
        .env_remove(ivg_scene::budget::LIMIT_ENV)
        .env_remove(ivg_scene::budget::LIMITS_ROOT_ENV)
        .env("IVG_PEAK_MEMORY", "1")
}

/// `ivg args` under `ulimit -v LIMIT_KIB`.
fn ivg_under_ulimit(args: &[&str]) -> Output {
    clean(
        Command::new("sh")
            .arg("-c")
            .arg(format!("ulimit -v {LIMIT_KIB} && exec \"$0\" \"$@\""))
            .arg(env!("CARGO_BIN_EXE_ivg"))
            .args(args),
    )
    .output()
    .unwrap()
}

/// `ivg args` with its limits read from the fixture tree `root`.
fn ivg_under_fixture(root: &Path, args: &[&str]) -> Output {
    clean(Command::new(env!("CARGO_BIN_EXE_ivg")).args(args))
        .env(ivg_scene::budget::LIMITS_ROOT_ENV, root)
        .output()
        .unwrap()
}

/// The `VmPeak` line of IVG_PEAK_MEMORY, in KiB.
fn peak_kib(stderr: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.starts_with("peak memory:"))
        .unwrap_or_else(|| panic!("no peak line in:\n{stderr}"));
    let at = line.find("address space ").unwrap() + "address space ".len();
    let mut words = line[at..].split_whitespace();
    let value: f64 = words.next().unwrap().parse().unwrap();
    let unit = match words.next().unwrap() {
        "GiB" => 1024.0 * 1024.0,
        "MiB" => 1024.0,
        other => panic!("unit {other} in {line}"),
    };
    (value * unit) as u64
}

/// Exit status 1 with an error naming `file` and `limit` (the binding
/// limit's words), no panic, no signal; the peak inside the limit.
/// Returns the error and the peak in MiB.
fn assert_refused(out: &Output, file: &str, limit: &str) -> (String, f64) {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.signal(), None, "ended by a signal:\n{stderr}");
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let error = stderr
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or_else(|| panic!("no error line:\n{stderr}"))
        .to_string();
    for want in [file, "memory limit", limit] {
        assert!(
            error.contains(want),
            "the error should name {want}:\n{error}"
        );
    }
    let peak = peak_kib(&stderr);
    assert!(peak < LIMIT_KIB, "peak {peak} KiB over the limit");
    (error, peak as f64 / 1024.0)
}

// ------------------------------------------------------------------ inputs

/// A gzip PLY declaring 89 M vertices with normals (4.3 GB once loaded),
/// with enough compressed bytes after the header that the declared counts
/// are plausible (stored blocks: 2.2 MB).
fn ply_gz_89m_vertices(d: &Path) -> PathBuf {
    let header = "ply\nformat binary_little_endian 1.0\nelement vertex 89000000\n\
property float x\nproperty float y\nproperty float z\n\
property float nx\nproperty float ny\nproperty float nz\nend_header\n";
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::none());
    e.write_all(header.as_bytes()).unwrap();
    e.write_all(&vec![0u8; 2_200_000]).unwrap();
    let path = d.join("vertices-89m.ply.gz");
    std::fs::write(&path, e.finish().unwrap()).unwrap();
    path
}

/// A binary PLY of 3 vertices and one face whose index list declares 10⁹
/// indices (a fan of 10⁹ − 2 triangles).
fn ply_face_1e9_indices(d: &Path) -> PathBuf {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n\
property float x\nproperty float y\nproperty float z\nelement face 1\n\
property list uint int vertex_indices\nend_header\n"
        .to_vec();
    for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.extend_from_slice(&1_000_000_000u32.to_le_bytes());
    for i in 0..64i32 {
        b.extend_from_slice(&(i % 3).to_le_bytes());
    }
    let path = d.join("face-1e9.ply");
    std::fs::write(&path, b).unwrap();
    path
}

/// A glTF whose one mesh of 10 000 vertices is placed by 20 000 nodes
/// (200 M vertices instanced, ~19 GB once placed).
fn gltf_20000_instances(d: &Path) -> PathBuf {
    let n = 10_000usize;
    let mut bin = Vec::new();
    for i in 0..n {
        let a = i as f32 * 0.001;
        for x in [a.cos(), a.sin(), a] {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    std::fs::write(d.join("mesh.bin"), &bin).unwrap();
    let nodes: Vec<String> = (0..20_000)
        .map(|i| format!(r#"{{"mesh":0,"translation":[{i},0,0]}}"#))
        .collect();
    let roots: Vec<String> = (0..20_000).map(|i| i.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[{}]}}],
"nodes":[{}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":[-1,-1,0],"max":[1,1,10]}}],
"bufferViews":[{{"buffer":0,"byteLength":{len}}}],
"buffers":[{{"uri":"mesh.bin","byteLength":{len}}}]}}"#,
        roots.join(","),
        nodes.join(","),
        len = bin.len()
    );
    let path = d.join("instances.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

/// A scene file of 40 procedural statues of 20 M triangles each.
fn statues_40x20m(d: &Path) -> PathBuf {
    let mut text = String::new();
    for i in 0..40 {
        text += &format!(
            "[[object]]\nname = \"statue {i}\"\nshape = {{ kind = \"statue\", triangles = 20000000 }}\ntranslate = [{}.0, 0.0, 0.0]\n\n",
            2 * i
        );
    }
    let path = d.join("statues.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// A scene of one floor with a 2048² planar grid (4.2 M vertices).
fn planar_2048(d: &Path) -> PathBuf {
    let path = d.join("planar-2048.toml");
    std::fs::write(
        &path,
        "[[object]]\nname = \"floor\"\nshape = { kind = \"quad\", size = [20.0, 20.0] }\n\
grid = { kind = \"planar\", resolution = [2048, 2048], facing = \"+y\" }\n",
    )
    .unwrap();
    path
}

fn png_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut out = (data.len() as u32).to_be_bytes().to_vec();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let mut crc = flate2::Crc::new();
    crc.update(kind);
    crc.update(data);
    out.extend_from_slice(&crc.sum().to_be_bytes());
    out
}

/// An OBJ whose material's texture is a 200 KB PNG declaring 16000² RGBA
/// pixels (the texture bomb: legal dimensions, a stream far too short).
fn texture_bomb(d: &Path) -> PathBuf {
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&16_000u32.to_be_bytes());
    ihdr.extend_from_slice(&16_000u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(png_chunk(b"IHDR", &ihdr));
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(&vec![0u8; 200_000_000]).unwrap();
    png.extend(png_chunk(b"IDAT", &z.finish().unwrap()));
    png.extend(png_chunk(b"IEND", &[]));
    std::fs::write(d.join("bomb.png"), &png).unwrap();
    std::fs::write(d.join("m.mtl"), "newmtl m\nKd 1 1 1\nmap_Kd bomb.png\n").unwrap();
    let path = d.join("textured.obj");
    std::fs::write(
        &path,
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nusemtl m\nf 1/1 3/3 2/2\n",
    )
    .unwrap();
    path
}

// ------------------------------------------------------------ under ulimit

/// Each hostile input under `ulimit -v 4000000`: a clear error naming the
/// file and the address-space limit; peaks printed for the docs.
#[test]
fn hostile_inputs_end_cleanly_under_an_address_space_limit() {
    let d = dir("ulimit");
    let cases: Vec<(&str, PathBuf, &str)> = vec![
        ("info", ply_gz_89m_vertices(&d), "vertices-89m.ply.gz"),
        ("info", ply_face_1e9_indices(&d), "face-1e9.ply"),
        ("info", gltf_20000_instances(&d), "instances.gltf"),
        ("info", statues_40x20m(&d), "statues.toml"),
        ("bake", planar_2048(&d), "planar-2048.toml"),
    ];
    for (command, path, name) in &cases {
        let out_dir = d.join(format!("out-{name}"));
        let mut args = vec![*command, path.to_str().unwrap()];
        if *command == "bake" {
            args.extend(["-o", out_dir.to_str().unwrap()]);
        }
        let out = ivg_under_ulimit(&args);
        let (error, peak) = assert_refused(&out, name, "RLIMIT_AS");
        println!("{name}: refused, peak address space {peak:.0} MiB: {error}");
    }
    // The texture bomb is refused as a truncated stream, with the budget's
    // help: it never allocates its 1 GiB of pixels.
    let path = texture_bomb(&d);
    let out = ivg_under_ulimit(&["info", &s(&path)]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("m.mtl") && stderr.contains("bomb.png") && stderr.contains("truncated"),
        "{stderr}"
    );
    let peak = peak_kib(&stderr);
    assert!(peak < 1024 * 1024, "the texture bomb peaked at {peak} KiB");
    println!(
        "bomb.png: refused, peak address space {:.0} MiB",
        peak as f64 / 1024.0
    );
    std::fs::remove_dir_all(&d).ok();
}

/// `ivg info` and `ivg bake` print the budget and where it came from.
#[test]
fn info_and_bake_print_the_budget_and_its_source() {
    let out = ivg_under_ulimit(&["info"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find(|l| l.starts_with("memory budget:"))
        .unwrap();
    assert!(
        line.contains("RLIMIT_AS") && line.contains("half of physical memory"),
        "{line}"
    );
    let out =
        clean(Command::new(env!("CARGO_BIN_EXE_ivg")).args(["info", "--memory-limit", "300M"]))
            .output()
            .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("memory budget: 300.0 MiB, from --memory-limit"),
        "{stdout}"
    );
    let d = dir("bake-budget");
    let out = ivg_under_ulimit(&["bake", &s(&planar_2048(&d)), "-o", &s(&d.join("o"))]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("memory budget:") && l.contains("RLIMIT_AS")),
        "{stdout}"
    );
    std::fs::remove_dir_all(&d).ok();
}

// ------------------------------------------------------------- cgroup

/// A fixture tree of `/proc` and `/sys` files: cgroup v2, a 4 GB
/// `memory.max` on the job's cgroup, no rlimits, 24 GB of memory.
fn cgroup_fixture(d: &Path) -> PathBuf {
    let root = d.join("root");
    let files = [
        ("proc/meminfo", "MemTotal:       24000000 kB\n".to_string()),
        (
            "proc/self/limits",
            "Max data size             unlimited            unlimited            bytes\n\
             Max address space         unlimited            unlimited            bytes\n"
                .to_string(),
        ),
        (
            "proc/self/status",
            "VmSize:\t 100000 kB\nVmData:\t 50000 kB\nVmRSS:\t 10000 kB\n".to_string(),
        ),
        ("proc/self/cgroup", "0::/slurm/job_42/step_0\n".to_string()),
        (
            "proc/self/mountinfo",
            "30 22 0:26 / /sys/fs/cgroup rw,nosuid - cgroup2 cgroup2 rw\n".to_string(),
        ),
        ("sys/fs/cgroup/memory.max", "max\n".to_string()),
        (
            "sys/fs/cgroup/slurm/job_42/memory.max",
            "4000000000\n".to_string(),
        ),
        (
            "sys/fs/cgroup/slurm/job_42/step_0/memory.max",
            "max\n".to_string(),
        ),
    ];
    for (p, text) in files {
        let f = root.join(p);
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(f, text).unwrap();
    }
    root
}

/// The same inputs under a 4 GB cgroup limit (the case of a Slurm job's
/// `--mem` or a pod's memory limit): refused naming the cgroup file.
#[test]
fn hostile_inputs_are_refused_under_a_cgroup_limit() {
    let d = dir("cgroup");
    let root = cgroup_fixture(&d);
    let out = ivg_under_fixture(&root, &["info"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("from the cgroup memory limit in") && stdout.contains("job_42/memory.max"),
        "{stdout}"
    );
    for (command, path) in [
        ("info", ply_gz_89m_vertices(&d)),
        ("info", gltf_20000_instances(&d)),
        ("info", statues_40x20m(&d)),
        ("bake", planar_2048(&d)),
    ] {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let o = d.join("o");
        let mut args = vec![command, path.to_str().unwrap()];
        if command == "bake" {
            args.extend(["-o", o.to_str().unwrap()]);
        }
        let out = ivg_under_fixture(&root, &args);
        let (error, _) = assert_refused(&out, &name, "job_42/memory.max");
        assert!(error.contains("Slurm --mem"), "{error}");
    }
    std::fs::remove_dir_all(&d).ok();
}

// ------------------------------------------------------------- a real cgroup

/// A new cgroup below this process's own, with a memory limit of `bytes`:
/// its folder and the limit file's name (`memory.limit_in_bytes` on v1,
/// `memory.max` on v2). `None` where one cannot be made (not root, a
/// read-only cgroup file system, v2 without the memory controller).
fn real_cgroup(tag: &str, bytes: u64) -> Option<(PathBuf, &'static str)> {
    let own = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let (base, file) = if let Some(path) = own
        .lines()
        .find_map(|l| l.split_once(":memory:").map(|(_, p)| p.to_string()))
    {
        (
            Path::new("/sys/fs/cgroup/memory").join(path.trim_start_matches('/')),
            "memory.limit_in_bytes",
        )
    } else {
        let path = own.lines().find_map(|l| l.strip_prefix("0::"))?;
        (
            Path::new("/sys/fs/cgroup").join(path.trim_start_matches('/')),
            "memory.max",
        )
    };
    let dir = base.join(format!("ivg-limits-{tag}-{}", std::process::id()));
    std::fs::create_dir(&dir).ok()?;
    if std::fs::write(dir.join(file), bytes.to_string()).is_err() {
        let _ = std::fs::remove_dir(&dir);
        return None;
    }
    Some((dir, file))
}

/// `ivg args` moved into the cgroup `dir` before it starts.
fn ivg_in_cgroup(dir: &Path, args: &[&str]) -> Output {
    clean(
        Command::new("sh")
            .arg("-c")
            .arg(format!(
                "echo $$ > '{}/cgroup.procs' && exec \"$0\" \"$@\"",
                dir.display()
            ))
            .arg(env!("CARGO_BIN_EXE_ivg"))
            .args(args),
    )
    .output()
    .unwrap()
}

/// The `VmHWM` (peak resident) of IVG_PEAK_MEMORY, in KiB.
fn peak_resident_kib(stderr: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.starts_with("peak memory:"))
        .unwrap();
    let at = line.find("resident ").unwrap() + "resident ".len();
    let mut words = line[at..].split_whitespace();
    let value: f64 = words.next().unwrap().parse().unwrap();
    let unit = match words.next().unwrap() {
        "GiB" => 1024.0 * 1024.0,
        "MiB" => 1024.0,
        "bytes" => 1.0 / 1024.0,
        other => panic!("unit {other} in {line}"),
    };
    (value * unit) as u64
}

/// The inputs under a real 4 GB cgroup memory limit (the kernel's, not a
/// fixture: a process past it would be killed, not refused): each is
/// refused naming the file and the cgroup's limit file, with its peak
/// resident set inside the limit.
#[test]
fn hostile_inputs_are_refused_inside_a_real_cgroup() {
    const LIMIT: u64 = 4_000_000_000;
    let Some((cg, file)) = real_cgroup("real", LIMIT) else {
        println!(
            "skipping: cannot make a cgroup with a memory limit here (needs root and a writable cgroup file system)"
        );
        return;
    };
    let d = dir("real-cgroup");
    let out = ivg_in_cgroup(&cg, &["info"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let cg_name = cg.file_name().unwrap().to_string_lossy().into_owned();
    let budget_line = stdout
        .lines()
        .find(|l| l.starts_with("memory budget:"))
        .map(str::to_string);
    let mut failures = Vec::new();
    for (command, path) in [
        ("info", ply_gz_89m_vertices(&d)),
        ("info", ply_face_1e9_indices(&d)),
        ("info", gltf_20000_instances(&d)),
        ("info", statues_40x20m(&d)),
        ("bake", planar_2048(&d)),
    ] {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let o = d.join("o");
        let mut args = vec![command, path.to_str().unwrap()];
        if command == "bake" {
            args.extend(["-o", o.to_str().unwrap()]);
        }
        let out = ivg_in_cgroup(&cg, &args);
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        let error = stderr
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or("")
            .to_string();
        let named = error.contains(&name) && error.contains(&cg_name) && error.contains(file);
        if out.status.code() != Some(1) || !named {
            failures.push(format!("{name}: status {:?}:\n{stderr}", out.status));
            continue;
        }
        let peak = peak_resident_kib(&stderr);
        assert!(peak * 1024 < LIMIT, "{name}: peak resident {peak} KiB");
        println!(
            "{name} in a real cgroup: refused, peak resident {:.0} MiB",
            peak as f64 / 1024.0
        );
    }
    let _ = std::fs::remove_dir(&cg);
    std::fs::remove_dir_all(&d).ok();
    let line = budget_line.unwrap_or_default();
    assert!(
        line.contains(&cg_name) && line.contains(file),
        "the budget should come from {}: {line}",
        cg.display()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
