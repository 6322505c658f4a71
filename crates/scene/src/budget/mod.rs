//! The memory budget and honest file reading.
//!
//! Every reader in ivg checks what a file *declares* (vertex and face counts,
//! instanced triangles, image dimensions, EXR data windows, grid vertices)
//! against one process-wide budget **before** it allocates for it, so a small
//! hostile file (a decompression bomb, a glTF placing one mesh 20 000 times,
//! a PNG that decodes to 20000² pixels) is refused with an error naming the
//! file instead of aborting the process on allocation.
//!
//! - The budget ([`Budget`], [`budget`]) is the least of what the process
//!   really has ([`limits`]): half of physical memory, the address-space
//!   limit (`RLIMIT_AS`, `ulimit -v`), the data-size limit (`RLIMIT_DATA`),
//!   and the cgroup memory limit (v2 `memory.max`, v1
//!   `memory.limit_in_bytes`, along the process's cgroup path: a Slurm
//!   job's `--mem`, a pod's memory limit). Against a limit the process's
//!   own current size counts ([`Counter`]), and a margin is kept:
//!
//!   ```text
//!   address space, data:  (limit − size now − threads · 66 MiB − 64 MiB) · 7/8
//!   cgroup:               (limit − resident now) · 7/8
//!   physical:             MemTotal / 2
//!   ```
//!
//!   (66 MiB a thread: glibc reserves a 64 MiB heap arena of address space
//!   per thread that allocates, and a 2 MiB stack.) `--memory-limit` or the
//!   `IVG_MEMORY_LIMIT` environment variable ([`set_memory_limit`],
//!   [`LIMIT_ENV`]) replaces half of physical memory; a real limit below it
//!   still wins. [`Budget`]'s `Display` says which one binds and why.
//! - A check is `declared bytes ≤ room`, where the declared bytes are the
//!   caller's estimate of what the decoded data will occupy at its peak
//!   (e.g. `vertices · bytes per vertex + faces · 16` for a PLY), and the
//!   room ([`room`]) is the budget less what the process has grown by since
//!   the budget was read, so that what is already loaded counts against
//!   the next file. Readers that place one thing many times (glTF
//!   instancing, grids summed over a scene) sum before they check.
//! - Only regular files are read: `/dev/zero`, a FIFO or a directory given as
//!   a mesh, buffer, texture or scene is refused up front (`open_regular`),
//!   because their size says nothing about how much a read would return.

pub mod limits;

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Result, SceneError};
pub use limits::{CgroupLimit, Counter, Limits, Usage};

/// 0: not set by `--memory-limit` (then [`LIMIT_ENV`], else none).
static SETTING: AtomicU64 = AtomicU64::new(0);

/// Used where nothing can be read (not Linux, no `/proc`).
const FALLBACK_LIMIT: u64 = 8 << 30;
/// Address space a thread may reserve: its glibc heap arena and its stack.
pub const THREAD_RESERVE: u64 = 66 << 20;
/// Address space kept for the main arena's growth, libraries and the GPU
/// driver's mappings, besides the threads.
pub const FIXED_RESERVE: u64 = 64 << 20;

/// Where a budget came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// `--memory-limit` on the command line ([`set_memory_limit`]).
    Flag,
    /// The [`LIMIT_ENV`] environment variable.
    Environment,
    /// Half of `MemTotal`.
    HalfPhysical,
    /// `RLIMIT_AS` (`ulimit -v`).
    AddressSpace,
    /// `RLIMIT_DATA` (`ulimit -d`).
    Data,
    /// A cgroup's `memory.max` or `memory.limit_in_bytes`: that file.
    Cgroup(PathBuf),
    /// Nothing could be read: 8 GiB.
    Fallback,
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::Flag => write!(f, "--memory-limit"),
            Source::Environment => write!(f, "{LIMIT_ENV}"),
            Source::HalfPhysical => write!(f, "half of physical memory"),
            Source::AddressSpace => write!(f, "the address-space limit (RLIMIT_AS, ulimit -v)"),
            Source::Data => write!(f, "the data-size limit (RLIMIT_DATA, ulimit -d)"),
            Source::Cgroup(file) => write!(f, "the cgroup memory limit in {}", file.display()),
            Source::Fallback => write!(f, "a fallback (no memory size could be read)"),
        }
    }
}

/// One limit the budget was chosen from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Candidate {
    /// Where it came from.
    pub source: Source,
    /// The limit itself, in bytes.
    pub limit: u64,
    /// What of it is left for files to declare, margin and current size
    /// taken off (module doc).
    pub bytes: u64,
    /// What the kernel counts against it.
    pub counter: Counter,
    /// That counter when the budget was read.
    pub base: u64,
}

/// The memory budget: every limit found, and the one that binds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Budget {
    /// The limits considered, the binding one first.
    pub candidates: Vec<Candidate>,
}

impl Budget {
    /// The budget from `limits` (read by [`limits::probe`]), with
    /// `setting` (a size and whether it came from the command line) in
    /// place of half of physical memory, for `threads` worker threads.
    pub fn new(limits: &Limits, setting: Option<(u64, Source)>, threads: usize) -> Budget {
        let u = &limits.usage;
        let reserve = FIXED_RESERVE + threads as u64 * THREAD_RESERVE;
        let eighths = |b: u64| b / 8 * 7;
        let mut c = Vec::new();
        match (setting, limits.physical) {
            (Some((bytes, source)), _) => c.push(Candidate {
                source,
                limit: bytes,
                bytes,
                counter: Counter::Resident,
                base: u.resident,
            }),
            (None, Some(p)) => c.push(Candidate {
                source: Source::HalfPhysical,
                limit: p,
                bytes: p / 2,
                counter: Counter::Resident,
                base: u.resident,
            }),
            (None, None) => c.push(Candidate {
                source: Source::Fallback,
                limit: FALLBACK_LIMIT,
                bytes: FALLBACK_LIMIT,
                counter: Counter::Resident,
                base: u.resident,
            }),
        }
        let rlimits = [
            (
                limits.address_space,
                Source::AddressSpace,
                Counter::AddressSpace,
            ),
            (limits.data, Source::Data, Counter::Data),
        ];
        for (limit, source, counter) in rlimits {
            if let Some(l) = limit {
                let base = u.get(counter);
                c.push(Candidate {
                    source,
                    limit: l,
                    bytes: eighths(l.saturating_sub(base).saturating_sub(reserve)),
                    counter,
                    base,
                });
            }
        }
        if let Some(g) = &limits.cgroup {
            c.push(Candidate {
                source: Source::Cgroup(g.file.clone()),
                limit: g.bytes,
                bytes: eighths(g.bytes.saturating_sub(u.resident)),
                counter: Counter::Resident,
                base: u.resident,
            });
        }
        // Stable: a tie keeps the setting (or physical memory) first.
        c.sort_by_key(|c| c.bytes);
        Budget { candidates: c }
    }

    /// The binding limit.
    pub fn binding(&self) -> &Candidate {
        &self.candidates[0]
    }

    /// The budget in bytes.
    pub fn bytes(&self) -> u64 {
        self.binding().bytes
    }

    /// What is left for the next allocation when the process holds `now`:
    /// the least, over every limit, of its budget less what its counter
    /// grew by since the budget was read.
    pub fn room(&self, now: &Usage) -> u64 {
        self.candidates
            .iter()
            .map(|c| {
                c.bytes
                    .saturating_sub(now.get(c.counter).saturating_sub(c.base))
            })
            .min()
            .unwrap_or(0)
    }

    /// What to do when it is too small, for error messages.
    pub fn hint(&self) -> &'static str {
        match self.binding().source {
            Source::Flag | Source::Environment | Source::HalfPhysical | Source::Fallback => {
                "raise it with --memory-limit"
            }
            Source::AddressSpace | Source::Data => {
                "the process's own limit: raise `ulimit`, or give a smaller input"
            }
            Source::Cgroup(_) => {
                "the job's or pod's memory limit (Slurm --mem, a pod's resources.limits.memory): raise it, or give a smaller input"
            }
        }
    }
}

impl std::fmt::Display for Budget {
    /// `3.2 GiB, from the address-space limit (...) of 3.8 GiB (less 120.0
    /// MiB mapped now, thread reserve and margin); also: half of physical
    /// memory 11.7 GiB`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = self.binding();
        write!(f, "{}, from {}", mib(b.bytes), b.source)?;
        match b.source {
            Source::AddressSpace | Source::Data => write!(
                f,
                " of {} (less {} {} now, a thread reserve and a 1/8 margin)",
                mib(b.limit),
                mib(b.base),
                b.counter.status_field()
            )?,
            Source::Cgroup(_) => write!(
                f,
                " of {} (less {} resident now and a 1/8 margin)",
                mib(b.limit),
                mib(b.base)
            )?,
            Source::HalfPhysical => write!(f, " ({} in all)", mib(b.limit))?,
            _ => {}
        }
        let others: Vec<String> = self.candidates[1..]
            .iter()
            .map(|c| format!("{} {}", c.source, mib(c.bytes)))
            .collect();
        if !others.is_empty() {
            write!(f, "; also: {}", others.join(", "))?;
        }
        Ok(())
    }
}

/// The environment variable naming the folder the limits are read under
/// instead of `/` (a fixture tree of `proc/` and `sys/` files, for tests of
/// a cgroup or rlimit the test machine does not have).
pub const LIMITS_ROOT_ENV: &str = "IVG_LIMITS_ROOT";

/// `/`, or [`LIMITS_ROOT_ENV`].
fn limits_root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        std::env::var_os(LIMITS_ROOT_ENV).map_or_else(|| PathBuf::from("/"), PathBuf::from)
    })
}

/// The process's budget: read once (from `/`, or [`LIMITS_ROOT_ENV`]),
/// with `--memory-limit` or [`LIMIT_ENV`] in place of half of physical
/// memory.
pub fn budget() -> Budget {
    static LIMITS: OnceLock<Limits> = OnceLock::new();
    let limits = LIMITS.get_or_init(|| limits::probe(limits_root()));
    let setting = match SETTING.load(Ordering::Relaxed) {
        0 => std::env::var(LIMIT_ENV)
            .ok()
            .and_then(|v| parse_size(&v))
            .map(|b| (b, Source::Environment)),
        n => Some((n, Source::Flag)),
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    Budget::new(limits, setting, threads.max(rayon::current_num_threads()))
}

/// The budget in bytes that declared sizes are checked against.
pub fn memory_limit() -> u64 {
    budget().bytes()
}

/// What is left of the budget now ([`Budget::room`] of the process's
/// current sizes).
pub fn room() -> u64 {
    budget().room(&Usage::read(limits_root()))
}

/// Sets the budget in bytes (`None` restores the default). Process-wide.
pub fn set_memory_limit(bytes: Option<u64>) {
    let stored = match bytes {
        None => 0,
        Some(b) => b.max(1),
    };
    SETTING.store(stored, Ordering::Relaxed);
}

/// The environment variable that sets the default budget (same syntax as
/// [`parse_size`]), for processes that have no `--memory-limit` flag.
pub const LIMIT_ENV: &str = "IVG_MEMORY_LIMIT";

/// The default budget without a setting: the least of half of physical
/// memory and the process's limits ([`Budget`]).
pub fn default_memory_limit() -> u64 {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    Budget::new(&limits::probe(Path::new("/")), None, threads).bytes()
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

/// `bytes` in GiB, MiB (or bytes, below 1 MiB) for messages.
pub fn mib(bytes: u64) -> String {
    if bytes < 1 << 20 {
        format!("{bytes} bytes")
    } else if bytes >= 1 << 30 {
        format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    }
}

/// The message of a refused allocation: what, how much, the room left and
/// the limit it comes from.
pub fn over_budget(what: &str, bytes: u64) -> Option<String> {
    Room::now().refuse(what, bytes)
}

/// The message of [`over_budget`] for a known `room`.
pub fn refusal(what: &str, bytes: u64, room: u64, budget: &Budget) -> String {
    let left = if room < budget.bytes() {
        format!(" ({} of it left)", mib(room))
    } else {
        String::new()
    };
    format!(
        "{what} would need {}, more than the memory limit of {}{left} set by {} ({})",
        mib(bytes),
        mib(budget.bytes()),
        budget.binding().source,
        budget.hint()
    )
}

/// Refuses `bytes` (the declared size of `what` in `path`, `element` saying
/// where) when it exceeds the room left now.
pub fn check(path: &Path, element: &str, what: &str, bytes: u64) -> Result<()> {
    Room::now().check(path, element, what, bytes)
}

/// The room left at one moment, for a reader that sums what one file
/// declares and checks the running sum: what the file has already loaded
/// is then counted once, in the sum, and not again in the process's growth.
#[derive(Clone, Debug)]
pub struct Room {
    /// Bytes left when it was taken.
    pub bytes: u64,
    /// The budget it was taken from.
    pub budget: Budget,
}

impl Room {
    /// The room left now.
    pub fn now() -> Room {
        let budget = budget();
        Room {
            bytes: budget.room(&Usage::read(limits_root())),
            budget,
        }
    }

    /// The message of a refusal of `bytes` for `what`, if it does not fit.
    pub fn refuse(&self, what: &str, bytes: u64) -> Option<String> {
        (bytes > self.bytes).then(|| refusal(what, bytes, self.bytes, &self.budget))
    }

    /// Refuses `bytes` (see [`check`]) against this room.
    pub fn check(&self, path: &Path, element: &str, what: &str, bytes: u64) -> Result<()> {
        match self.refuse(what, bytes) {
            Some(message) => Err(SceneError::parse(path, element, message)),
            None => Ok(()),
        }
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

    const GIB: u64 = 1 << 30;

    fn limits() -> Limits {
        Limits {
            physical: Some(24 * GIB),
            usage: Usage {
                address_space: GIB / 4,
                data: GIB / 8,
                resident: GIB / 16,
            },
            ..Limits::default()
        }
    }

    #[test]
    fn half_of_physical_memory_without_limits() {
        let b = Budget::new(&limits(), None, 2);
        assert_eq!(b.binding().source, Source::HalfPhysical);
        assert_eq!(b.bytes(), 12 * GIB);
        assert!(
            b.to_string()
                .starts_with("12.00 GiB, from half of physical"),
            "{b}"
        );
    }

    #[test]
    fn an_address_space_limit_binds_with_the_current_size_and_threads_off() {
        let l = Limits {
            address_space: Some(4_096_000_000),
            ..limits()
        };
        let b = Budget::new(&l, None, 4);
        assert_eq!(b.binding().source, Source::AddressSpace);
        let want = (4_096_000_000 - GIB / 4 - FIXED_RESERVE - 4 * THREAD_RESERVE) / 8 * 7;
        assert_eq!(b.bytes(), want);
        let text = b.to_string();
        assert!(
            text.contains("RLIMIT_AS") && text.contains("also: half of physical"),
            "{text}"
        );
        // More threads, less room.
        assert!(Budget::new(&l, None, 16).bytes() < want);
        // Growth of the address space since the budget was read counts.
        let now = Usage {
            address_space: GIB / 4 + GIB,
            ..l.usage
        };
        assert_eq!(b.room(&now), want - GIB);
    }

    #[test]
    fn a_cgroup_limit_binds_below_a_setting() {
        let l = Limits {
            cgroup: Some(CgroupLimit {
                bytes: 2 * GIB,
                file: PathBuf::from("/sys/fs/cgroup/job/memory.max"),
            }),
            ..limits()
        };
        let b = Budget::new(&l, Some((64 * GIB, Source::Flag)), 2);
        assert_eq!(b.bytes(), (2 * GIB - GIB / 16) / 8 * 7);
        assert!(matches!(b.binding().source, Source::Cgroup(_)));
        assert!(b.to_string().contains("job/memory.max"), "{b}");
        assert!(b.hint().contains("--mem"));
        // A setting below every limit binds, without a margin.
        let small = Budget::new(&l, Some((128 << 20, Source::Environment)), 2);
        assert_eq!(
            (small.bytes(), &small.binding().source),
            (128 << 20, &Source::Environment)
        );
        let m = refusal("a mesh", 1 << 30, 100 << 20, &small);
        assert!(
            m.contains("memory limit of 128.0 MiB (100.0 MiB of it left) set by IVG_MEMORY_LIMIT"),
            "{m}"
        );
    }
}
