//! The design documents against the code: every file-format version in
//! `docs/file-formats.md` is the version the code writes, and the crate map
//! in `docs/architecture.md` and the README's layout name exactly the
//! workspace's members.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn read(relative: &str) -> String {
    std::fs::read_to_string(root().join(relative)).unwrap_or_else(|e| panic!("{relative}: {e}"))
}

/// The version the code writes for a documented file, by the first words
/// of its table row.
fn code_version(file: &str) -> Option<u32> {
    let grid = u32::try_from(ivg_grid::file::FORMAT_VERSION).unwrap();
    let surface = u32::try_from(ivg_grid::file::SURFACE_VERSION).unwrap();
    [
        ("grid file", grid),
        ("surface file", surface),
        ("shard", ivg_bake::distributed::FORMAT_VERSION),
        ("checkpoint", ivg_bake::distributed::FORMAT_VERSION),
        ("APO", ivg_apo::file::VERSION),
        ("atlas", ivg_apo::file::VERSION),
    ]
    .into_iter()
    .find(|(name, _)| file.starts_with(name))
    .map(|(_, v)| v)
}

/// Rows of the table whose header starts with `| file | written by | version |`:
/// `(file, version cell)`.
fn format_rows(text: &str) -> Vec<(String, String)> {
    let mut rows = Vec::new();
    let mut in_table = false;
    for line in text.lines() {
        if line.starts_with("| file | written by | version |") {
            in_table = true;
            continue;
        }
        if in_table && !line.starts_with('|') {
            break;
        }
        if in_table && !line.starts_with("|---") {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            rows.push((cells[1].to_string(), cells[3].to_string()));
        }
    }
    rows
}

#[test]
fn documented_format_versions_are_the_codes() {
    let rows = format_rows(&read("docs/file-formats.md"));
    assert!(rows.len() >= 5, "the format table has {} rows", rows.len());
    let mut checked = 0;
    for (file, version) in rows {
        let number: String = version.chars().take_while(char::is_ascii_digit).collect();
        if number.is_empty() {
            assert!(version.starts_with('—'), "{file}: version cell `{version}`");
            continue;
        }
        let Some(code) = code_version(&file) else {
            panic!(
                "{file}: documented as version {number}, but this test knows no constant for it"
            );
        };
        assert_eq!(
            number.parse::<u32>().unwrap(),
            code,
            "{file}: docs/file-formats.md vs the code"
        );
        checked += 1;
    }
    assert_eq!(
        checked, 6,
        "grid file, surface file, shard, checkpoint, APO and atlas"
    );
}

/// `(package name, folder)` of every workspace member.
fn members() -> Vec<(String, String)> {
    let manifest = read("Cargo.toml");
    let line = manifest
        .lines()
        .find(|l| l.starts_with("members = ["))
        .expect("a members line");
    line.split('"')
        .skip(1)
        .step_by(2)
        .map(|folder| {
            let own = read(&format!("{folder}/Cargo.toml"));
            let name = own
                .lines()
                .find_map(|l| l.strip_prefix("name = \""))
                .and_then(|l| l.strip_suffix('"'))
                .expect("a package name");
            (name.to_string(), folder.to_string())
        })
        .collect()
}

#[test]
fn the_crate_map_names_every_member_and_no_other() {
    let architecture = read("docs/architecture.md");
    let readme = read("README.md");
    let members = members();
    assert!(members.len() >= 10, "{members:?}");
    for (name, folder) in &members {
        let shown = if name == "ivg-cli" { "ivg" } else { name };
        let row = format!("| `{shown}` | `{folder}/` |");
        assert!(
            architecture.contains(&row),
            "docs/architecture.md lacks the row {row}"
        );
        assert!(
            readme
                .lines()
                .any(|l| l.starts_with(&format!("    {folder}/"))),
            "README.md's layout lacks {folder}/"
        );
    }
    let rows = architecture
        .lines()
        .filter(|l| l.starts_with("| `ivg") && l.contains("` | `"))
        .count();
    assert_eq!(
        rows,
        members.len(),
        "docs/architecture.md lists crates that are not members"
    );
}
