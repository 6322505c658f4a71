//! Where ivg's tests find the real data that lives beside the repository.
//!
//! The Stanford scans, Cornell boxes, Sponza and Khronos glTF models are not
//! ivg's to redistribute, so they live in `../shared/assets` relative to the
//! workspace root (`scripts/fetch-assets` downloads them there and checks
//! each file's SHA-256). The heritage scene files in `assets/scenes/` point
//! at the same folder.
//!
//! A test that needs one of those files asks [`asset`] (or [`assets_dir`]):
//! - present → the path;
//! - absent → a `skipping: …` line on stdout and `None`, so the test passes
//!   on a machine without the data;
//! - absent while `IVG_REQUIRE_ASSETS=1` (CI sets it) → the test fails,
//!   naming the file and the script, so a missing folder cannot silently
//!   thin the test suite.
//!
//! One home for that rule: no test builds `../shared` paths itself.
//!
//! Helpers more than one crate's tests or examples use live here too:
//! [`child`] (memory cases in a child process), [`rooms`] (the statue-on-a-
//! floor scene file), [`survey`] (survey-coordinate scans and rooms),
//! [`example`] (example arguments), [`fuzz`] (the mutation fuzzer of the
//! readers' fuzz tests), [`temp_dir`] and [`fresh_temp_dir`] (a test's own temporary folder),
//! with feature `detail`, `detail` (statue fixtures of the APO and atlas
//! tests), with feature `scenes`, `scenes` (the bake tests' scenes built in
//! code) and with feature `gpu`, `gpu` (the GPU tests' harness).

#![allow(clippy::panic)]

pub mod rooms;

use std::path::{Path, PathBuf};

pub mod child;
#[cfg(feature = "detail")]
pub mod detail;
pub mod example;
pub mod fuzz;
#[cfg(feature = "gpu")]
pub mod gpu;
#[cfg(feature = "scenes")]
pub mod scenes;
pub mod survey;

/// The environment variable that turns a missing asset into a test failure.
pub const REQUIRE_VAR: &str = "IVG_REQUIRE_ASSETS";

/// `<workspace>/../shared/assets`, whether or not it exists.
pub fn assets_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets")
}

/// The shared asset folder, or `None` (after a "skipping" line) when absent.
///
/// # Panics
/// When the folder is absent and [`REQUIRE_VAR`] is `1`.
pub fn assets_dir() -> Option<PathBuf> {
    found(assets_root())
}

/// `../shared/assets/<relative>`, or `None` (after a "skipping" line) when
/// the file is absent.
///
/// # Panics
/// When the file is absent and [`REQUIRE_VAR`] is `1`.
pub fn asset(relative: &str) -> Option<PathBuf> {
    found(assets_root().join(relative))
}

/// A folder for one test's files, `<temp>/ivg-<tag>-<pid>`, created if
/// missing (a test that writes several files calls it once per file). The
/// tag names the test, so tests running at once never share files.
///
/// # Panics
/// When the folder cannot be created.
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ivg-{tag}-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot create {}: {e}", dir.display());
    }
    dir
}

/// [`temp_dir`], emptied first of whatever an earlier run left there.
pub fn fresh_temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ivg-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    temp_dir(tag)
}

/// Whether a missing asset must fail the test.
pub fn required() -> bool {
    std::env::var(REQUIRE_VAR).is_ok_and(|v| v == "1")
}

fn found(path: PathBuf) -> Option<PathBuf> {
    if path.exists() {
        return Some(path);
    }
    let message = format!(
        "{} not found (run scripts/fetch-assets to download and verify the shared test data)",
        path.display()
    );
    if required() {
        panic!("{REQUIRE_VAR}=1 but {message}");
    }
    println!("skipping: {message}");
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_file_is_none_unless_required() {
        let missing = "no-such-folder/no-such-file.ply";
        if required() {
            let r = std::panic::catch_unwind(|| asset(missing));
            assert!(r.is_err(), "a required missing asset must fail the test");
        } else {
            assert_eq!(asset(missing), None);
        }
    }
}
