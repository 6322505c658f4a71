//! Runs one `#[ignore]`d test of the current test binary in a child
//! process, for cases that must not share the parent's process: a memory
//! limit set through the environment, a peak resident size measured alone.
//! The child is selected by its exact name, its output captured whole.

#![allow(clippy::unwrap_used, clippy::panic)]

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

/// In a child: prints `error=<error>` and `peak_kib=<peak resident memory>`
/// (`VmHWM`) for the parent to read with [`peak_bytes`].
///
/// # Panics
/// Where `/proc/self/status` has no `VmHWM` line.
pub fn report_error_and_peak(error: &str) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kib = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next())
        .unwrap();
    println!("error={error}");
    println!("peak_kib={kib}");
}

/// In the parent: the child's peak resident memory in bytes, from the
/// `peak_kib=` line of its output `text`.
///
/// # Panics
/// When `text` has no such line or it is not a number.
pub fn peak_bytes(text: &str) -> u64 {
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("peak_kib="))
        .unwrap_or_else(|| panic!("no peak line in:\n{text}"));
    line.trim().parse::<u64>().unwrap() * 1024
}
