//! Memory cases in a child process, for the hard-case tests of
//! ivg-scene and ivg-bake.
//!
//! A memory case is an `#[ignore]`d test that the parent test runs again in
//! this test binary (selected by name, [`CHILD_ENV`] set) under a memory
//! budget of [`CHILD_LIMIT`] bytes, so that the peak resident memory (`VmHWM`
//! of `/proc/self/status`) the child prints with [`report`] is its own. The
//! invariant: refused with an error naming the file, and the peak stayed
//! under the budget ([`assert_refused_under_budget`]).

/// The budget the memory cases run under.
pub const CHILD_LIMIT: u64 = 128 << 20;
/// Set in a child: the `#[ignore]`d case runs for real.
pub const CHILD_ENV: &str = "IVG_HARD_CASE_CHILD";

/// Runs the `#[ignore]`d test `name` of this test binary in a child process
/// with the environment variable `limit_var` (the loaders' memory limit) set
/// to [`CHILD_LIMIT`]; returns its output. The child prints `peak_kib=N`.
///
/// # Panics
/// When the child fails or did not run the test.
pub fn run_child(name: &str, limit_var: &str) -> String {
    let limit = CHILD_LIMIT.to_string();
    run_ignored_test(name, &[(CHILD_ENV, "1"), (limit_var, &limit)])
}

/// Runs the `#[ignore]`d test `name` of this test binary alone, with the
/// environment variables `env` set, and returns its stdout and stderr.
///
/// # Panics
/// When the child cannot start, fails, or did not run exactly one test.
pub fn run_ignored_test(name: &str, env: &[(&str, &str)]) -> String {
    let exe = std::env::current_exe().unwrap_or_else(|e| panic!("test binary: {e}"));
    let out = std::process::Command::new(exe)
        .args([
            name,
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .envs(env.iter().copied())
        .output()
        .unwrap_or_else(|e| panic!("child {name}: {e}"));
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

/// The child's peak resident memory in bytes, from its `peak_kib=` line.
///
/// # Panics
/// When `text` has no such line.
pub fn peak_bytes(text: &str) -> u64 {
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("peak_kib="))
        .unwrap_or_else(|| panic!("no peak line in:\n{text}"));
    line.trim()
        .parse::<u64>()
        .unwrap_or_else(|e| panic!("peak line `{line}`: {e}"))
        * 1024
}

/// In a child: whether this is the real run (else the test returns at once).
pub fn is_child() -> bool {
    std::env::var_os(CHILD_ENV).is_some()
}

/// In a child: prints the error and the peak resident memory.
///
/// # Panics
/// When `/proc/self/status` has no `VmHWM` line.
pub fn report(error: &str) {
    let status = std::fs::read_to_string("/proc/self/status")
        .unwrap_or_else(|e| panic!("/proc/self/status: {e}"));
    let kib = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next())
        .unwrap_or_else(|| panic!("no VmHWM in /proc/self/status"));
    println!("error={error}");
    println!("peak_kib={kib}");
}

/// Parent side of a memory case: the child `child`'s error names each of
/// `names` and the memory limit, and its peak stayed under the budget.
///
/// # Panics
/// When one of those does not hold.
pub fn assert_refused_under_budget(child: &str, names: &[&str], limit_var: &str) {
    let text = run_child(child, limit_var);
    let peak = peak_bytes(&text);
    for name in names {
        assert!(
            text.contains(name),
            "{child}: error should name {name}:\n{text}"
        );
    }
    assert!(
        text.contains("memory limit"),
        "{child}: expected a memory-limit error:\n{text}"
    );
    assert!(
        peak < CHILD_LIMIT,
        "{child}: peak {peak} bytes over the budget of {CHILD_LIMIT}"
    );
    println!(
        "{child}: refused, peak {:.1} MiB",
        peak as f64 / 1_048_576.0
    );
}
