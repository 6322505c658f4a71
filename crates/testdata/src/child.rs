//! Runs one `#[ignore]`d test of the current test binary in a child
//! process, for cases that must not share the parent's process: a memory
//! limit set through the environment, a peak resident size measured alone.
//! The child is selected by its exact name, its output captured whole.

#![allow(clippy::unwrap_used)]

use std::process::Command;

/// Runs the `#[ignore]`d test `name` of this test binary alone, with the
/// environment variables `env` set, and returns its stdout and stderr.
///
/// # Panics
/// When the child cannot start, fails, or did not run exactly one test.
pub fn run_ignored_test(name: &str, env: &[(&str, &str)]) -> String {
    let exe = std::env::current_exe().unwrap();
    let out = Command::new(exe)
        .args([
            name,
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "child {name} failed:\n{text}");
    assert!(
        text.contains("1 passed"),
        "child {name} did not run:\n{text}"
    );
    text
}
