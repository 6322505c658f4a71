//! The memory budget and honest file reading.
//!
//! Every reader in ivg checks what a file *declares* (vertex and face counts,
//! instanced triangles, image dimensions, EXR data windows, grid vertices)
//! against one process-wide budget **before** it allocates for it, so a small
//! hostile file (a decompression bomb, a glTF placing one mesh 20 000 times,
//! a PNG that decodes to 20000² pixels) is refused with an error naming the
//! file instead of aborting the process on allocation.
//!
//! - The budget is `limit = physical memory / 2` by default
//!   ([`default_memory_limit`], from `/proc/meminfo`; 8 GiB where that cannot
//!   be read), or the size in the `IVG_MEMORY_LIMIT` environment variable.
//!   [`set_memory_limit`] changes it (the CLI's `--memory-limit`).
//! - A check is `declared bytes ≤ limit`, where the declared bytes are the
//!   caller's estimate of what the decoded data will occupy in memory (e.g.
//!   `vertices · bytes per vertex + faces · 12` for a PLY). Checks are per
//!   allocation site, not a running total of the process, except where a
//!   reader sums a scene-wide quantity itself (glTF instancing, grid vertices).
//! - Only regular files are read: `/dev/zero`, a FIFO or a directory given as
//!   a mesh, buffer, texture or scene is refused up front (`open_regular`),
//!   because their size says nothing about how much a read would return.

use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Result, SceneError};

/// 0: not set, use [`default_memory_limit`].
static LIMIT: AtomicU64 = AtomicU64::new(0);

/// Used where physical memory cannot be read.
const FALLBACK_LIMIT: u64 = 8 << 30;

/// The budget in bytes that declared sizes are checked against.
pub fn memory_limit() -> u64 {
    static DEFAULT: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    match LIMIT.load(Ordering::Relaxed) {
        0 => *DEFAULT.get_or_init(default_memory_limit),
        n => n,
    }
}

/// Sets the budget in bytes (`None` restores the default). Process-wide.
pub fn set_memory_limit(bytes: Option<u64>) {
    let stored = match bytes {
        None => 0,
        Some(b) => b.max(1),
    };
    LIMIT.store(stored, Ordering::Relaxed);
}

/// The environment variable that sets the default budget (same syntax as
/// [`parse_size`]), for processes that have no `--memory-limit` flag.
pub const LIMIT_ENV: &str = "IVG_MEMORY_LIMIT";

/// [`LIMIT_ENV`] if set and valid, else half of physical memory (`MemTotal`
/// in `/proc/meminfo`), else 8 GiB.
pub fn default_memory_limit() -> u64 {
    if let Some(b) = std::env::var(LIMIT_ENV).ok().and_then(|v| parse_size(&v)) {
        return b;
    }
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            let line = t.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib * 1024 / 2)
        })
        .unwrap_or(FALLBACK_LIMIT)
}

/// Parses a size such as `512M`, `8G`, `1.5GiB` or `1000000` (bytes).
/// Suffixes K, M, G, T are binary (powers of 1024), with or without `iB`/`B`.
pub fn parse_size(text: &str) -> Option<u64> {
    let t = text.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let value: f64 = number.parse().ok()?;
    let shift = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 0,
        "K" | "KB" | "KIB" => 10,
        "M" | "MB" | "MIB" => 20,
        "G" | "GB" | "GIB" => 30,
        "T" | "TB" | "TIB" => 40,
        _ => return None,
    };
    let bytes = value * (1u64 << shift) as f64;
    (bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64).then_some(bytes as u64)
}

/// `bytes` in MiB (or bytes, below 1 MiB) for messages.
pub fn mib(bytes: u64) -> String {
    if bytes < 1 << 20 {
        format!("{bytes} bytes")
    } else {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    }
}

/// The message of a refused allocation: what, how much, the limit.
pub fn over_budget(what: &str, bytes: u64) -> Option<String> {
    let limit = memory_limit();
    (bytes > limit).then(|| {
        format!(
            "{what} would need {}, more than the memory limit of {} (raise it with --memory-limit)",
            mib(bytes),
            mib(limit)
        )
    })
}

/// Refuses `bytes` (the declared size of `what` in `path`, `element` saying
/// where) when it exceeds the budget.
pub fn check(path: &Path, element: &str, what: &str, bytes: u64) -> Result<()> {
    match over_budget(what, bytes) {
        Some(message) => Err(SceneError::parse(path, element, message)),
        None => Ok(()),
    }
}

/// Why `path` may not be read: not a regular file (a device, FIFO, socket or
/// directory). `None` for a regular file.
pub fn not_regular(meta: &std::fs::Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() {
        None
    } else if t.is_dir() {
        Some("is a directory, not a file")
    } else {
        Some("is not a regular file (a device, pipe or socket); ivg reads only regular files")
    }
}

/// Opens `path` for reading, refusing anything but a regular file.
/// Returns the file and its length.
pub(crate) fn open_regular(path: &Path) -> Result<(File, u64)> {
    let file = File::open(path).map_err(|e| SceneError::io(path, e))?;
    let meta = file.metadata().map_err(|e| SceneError::io(path, e))?;
    if let Some(why) = not_regular(&meta) {
        return Err(SceneError::invalid(path, why));
    }
    Ok((file, meta.len()))
}

/// Reads a whole regular file whose length fits the budget. Reads at most
/// the length the file had when opened (plus one byte to notice growth).
pub(crate) fn read_regular(path: &Path) -> Result<Vec<u8>> {
    let (file, len) = open_regular(path)?;
    check(path, "file", "reading the file", len)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(len.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| SceneError::io(path, e))?;
    if bytes.len() as u64 > len {
        return Err(SceneError::invalid(path, "the file grew while it was read"));
    }
    Ok(bytes)
}

/// [`read_regular`] as UTF-8 text.
pub(crate) fn read_regular_text(path: &Path) -> Result<String> {
    let bytes = read_regular(path)?;
    String::from_utf8(bytes).map_err(|e| {
        SceneError::parse(
            path,
            format!("byte {}", e.utf8_error().valid_up_to()),
            "not UTF-8 text",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_suffixes() {
        assert_eq!(parse_size("512M"), Some(512 << 20));
        assert_eq!(parse_size("8GiB"), Some(8 << 30));
        assert_eq!(parse_size("1.5G"), Some(3 << 29));
        assert_eq!(parse_size("1000"), Some(1000));
        assert_eq!(parse_size("12 parsecs"), None);
        assert_eq!(parse_size("0"), None);
    }

    #[test]
    fn special_files_are_refused() {
        let e = open_regular(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/dev/zero") && e.contains("not a regular file"),
            "{e}"
        );
        let e = read_regular(Path::new("/")).unwrap_err().to_string();
        assert!(e.contains("directory"), "{e}");
    }

    #[test]
    fn default_limit_is_positive() {
        assert!(default_memory_limit() >= 1 << 20);
    }
}
