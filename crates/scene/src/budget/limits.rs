//! The memory a process really has: its resource limits and its cgroup's,
//! read from `/proc` and `/sys` (no system calls, so no unsafe code).
//!
//! Every reader takes the root folder it reads under (`/` for the running
//! process), so that tests can lay a fixture tree of the same files:
//!
//! ```text
//! proc/meminfo             MemTotal:   N kB                      physical memory
//! proc/self/limits         Max address space   SOFT HARD bytes   RLIMIT_AS (ulimit -v)
//!                          Max data size       SOFT HARD bytes   RLIMIT_DATA (ulimit -d)
//! proc/self/status         VmSize: / VmData: / VmRSS:  N kB      what the process holds now
//! proc/self/cgroup         0::/PATH (v2)  or  K:memory:/PATH (v1)
//! proc/self/mountinfo      where the cgroup file systems are mounted, and their roots
//! MOUNT/PATH/memory.max              v2 limit ("max": none), at PATH and every ancestor
//! MOUNT/PATH/memory.limit_in_bytes   v1 limit (≥ 2⁶² : none), the same
//! ```
//!
//! A limit on a cgroup binds every process below it, so the cgroup limit is
//! the least along the path from the process's cgroup up to the mount's
//! root (a Slurm job's `--mem` sits on the job's step cgroup or its parent,
//! a pod's on the pod's).

use std::path::{Path, PathBuf};

/// What one memory limit counts, so that the process's own current size can
/// be set against it: the kernel compares `RLIMIT_AS` with the whole address
/// space (`VmSize`), `RLIMIT_DATA` with the private writable mappings
/// (`VmData`), a cgroup with the memory in use (here: the process's resident
/// set, `VmRSS`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Counter {
    /// `VmSize`: every mapping, reserved or touched.
    AddressSpace,
    /// `VmData`: private writable mappings (heap, anonymous `mmap`).
    Data,
    /// `VmRSS`: pages in memory.
    Resident,
}

impl Counter {
    /// The `/proc/self/status` field this counter reads.
    pub fn status_field(self) -> &'static str {
        match self {
            Counter::AddressSpace => "VmSize",
            Counter::Data => "VmData",
            Counter::Resident => "VmRSS",
        }
    }
}

/// The process's current sizes (`/proc/self/status`), in bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Usage {
    /// `VmSize`.
    pub address_space: u64,
    /// `VmData`.
    pub data: u64,
    /// `VmRSS`.
    pub resident: u64,
}

impl Usage {
    /// The field `counter` names.
    pub fn get(&self, counter: Counter) -> u64 {
        match counter {
            Counter::AddressSpace => self.address_space,
            Counter::Data => self.data,
            Counter::Resident => self.resident,
        }
    }

    /// Reads `root/proc/self/status`; zeros where a field is missing.
    pub fn read(root: &Path) -> Usage {
        let text = std::fs::read_to_string(root.join("proc/self/status")).unwrap_or_default();
        let field = |name: &str| kib_field(&text, name).unwrap_or(0);
        Usage {
            address_space: field("VmSize"),
            data: field("VmData"),
            resident: field("VmRSS"),
        }
    }
}

/// A cgroup memory limit and the file it was read from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CgroupLimit {
    /// The limit in bytes.
    pub bytes: u64,
    /// The `memory.max` or `memory.limit_in_bytes` file that set it.
    pub file: PathBuf,
}

/// Everything [`probe`] found; `None` where there is no such limit or it
/// cannot be read.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Limits {
    /// `MemTotal` of `/proc/meminfo`.
    pub physical: Option<u64>,
    /// The soft `RLIMIT_AS` (`ulimit -v`).
    pub address_space: Option<u64>,
    /// The soft `RLIMIT_DATA` (`ulimit -d`).
    pub data: Option<u64>,
    /// The least cgroup memory limit on the process's path (v2 or v1).
    pub cgroup: Option<CgroupLimit>,
    /// What the process held when the limits were read.
    pub usage: Usage,
}

/// Reads every limit under `root` (`/` for this process).
pub fn probe(root: &Path) -> Limits {
    let limits = std::fs::read_to_string(root.join("proc/self/limits")).unwrap_or_default();
    Limits {
        physical: std::fs::read_to_string(root.join("proc/meminfo"))
            .ok()
            .and_then(|t| kib_field(&t, "MemTotal")),
        address_space: rlimit(&limits, "Max address space"),
        data: rlimit(&limits, "Max data size"),
        cgroup: cgroup_limit(root),
        usage: Usage::read(root),
    }
}

/// `NAME:   N kB` of a `/proc` file, in bytes.
fn kib_field(text: &str, name: &str) -> Option<u64> {
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(':'))?;
    let kib: u64 = line.split_whitespace().next()?.parse().ok()?;
    kib.checked_mul(1024)
}

/// The soft limit of the `/proc/self/limits` row `name`, in bytes; `None`
/// for `unlimited`.
fn rlimit(text: &str, name: &str) -> Option<u64> {
    let rest = text.lines().find_map(|l| l.strip_prefix(name))?;
    rest.split_whitespace().next()?.parse().ok()
}

/// A cgroup v1 limit at or above this is the kernel's "no limit"
/// (`PAGE_COUNTER_MAX` rounded to pages: 9223372036854771712 on x86-64).
const V1_UNLIMITED: u64 = 1 << 62;

/// The least memory limit on the cgroup path of the process, v2 first.
fn cgroup_limit(root: &Path) -> Option<CgroupLimit> {
    let cgroups = std::fs::read_to_string(root.join("proc/self/cgroup")).ok()?;
    let mounts = std::fs::read_to_string(root.join("proc/self/mountinfo")).unwrap_or_default();
    let mut found: Vec<CgroupLimit> = Vec::new();
    for line in cgroups.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(_id), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        let (v2, file) = if controllers.is_empty() {
            (true, "memory.max")
        } else if controllers.split(',').any(|c| c == "memory") {
            (false, "memory.limit_in_bytes")
        } else {
            continue;
        };
        let Some((mount, mount_root)) = cgroup_mount(&mounts, v2) else {
            continue;
        };
        // Inside a cgroup namespace the path is relative to the mount's root;
        // outside one it starts with it.
        let relative = Path::new(path)
            .strip_prefix(&mount_root)
            .unwrap_or(Path::new(path))
            .to_path_buf();
        let relative = relative
            .strip_prefix("/")
            .unwrap_or(&relative)
            .to_path_buf();
        let base = root.join(mount.strip_prefix("/").unwrap_or(&mount));
        let mut dir = Some(relative.as_path());
        while let Some(d) = dir {
            let f = base.join(d).join(file);
            if let Some(bytes) = std::fs::read_to_string(&f)
                .ok()
                .and_then(|t| parse_cgroup_value(&t, v2))
            {
                found.push(CgroupLimit { bytes, file: f });
            }
            dir = d.parent();
        }
    }
    found.into_iter().min_by_key(|l| l.bytes)
}

/// `Some(bytes)` for a limit, `None` for "max" or a v1 value meaning none.
fn parse_cgroup_value(text: &str, v2: bool) -> Option<u64> {
    let t = text.trim();
    if v2 && t == "max" {
        return None;
    }
    let v: u64 = t.parse().ok()?;
    (v2 || v < V1_UNLIMITED).then_some(v)
}

/// The mount point and mount root of the cgroup2 file system (`v2`) or of
/// the v1 hierarchy that has the memory controller, from `mountinfo`:
/// `ID PARENT MAJ:MIN ROOT MOUNTPOINT OPTIONS [OPTIONAL...] - FSTYPE SOURCE SUPEROPTIONS`.
fn cgroup_mount(mountinfo: &str, v2: bool) -> Option<(PathBuf, PathBuf)> {
    for line in mountinfo.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let Some(dash) = fields.iter().position(|&f| f == "-") else {
            continue;
        };
        let (Some(&root), Some(&point)) = (fields.get(3), fields.get(4)) else {
            continue;
        };
        let fstype = fields.get(dash + 1).copied().unwrap_or("");
        let superopts = fields.get(dash + 3).copied().unwrap_or("");
        let matches = if v2 {
            fstype == "cgroup2"
        } else {
            fstype == "cgroup" && superopts.split(',').any(|o| o == "memory")
        };
        if matches {
            return Some((PathBuf::from(point), PathBuf::from(root)));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn fixture(files: &[(&str, &str)]) -> PathBuf {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let root =
            std::env::temp_dir().join(format!("ivg-limits-fixture-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for (path, text) in files {
            let p = root.join(path);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        root
    }

    const LIMITS: &str = "Limit                     Soft Limit           Hard Limit           Units     \n\
Max cpu time              unlimited            unlimited            seconds   \n\
Max data size             2147483648           unlimited            bytes     \n\
Max stack size            8388608              unlimited            bytes     \n\
Max address space         4096000000           unlimited            bytes     \n";
    const STATUS: &str = "Name:\tivg\nVmPeak:\t  300000 kB\nVmSize:\t  262144 kB\nVmHWM:\t   10000 kB\nVmRSS:\t    8192 kB\nVmData:\t  131072 kB\n";

    #[test]
    fn rlimits_meminfo_and_usage_are_read() {
        let root = fixture(&[
            (
                "proc/meminfo",
                "MemTotal:       24000000 kB\nMemFree: 1 kB\n",
            ),
            ("proc/self/limits", LIMITS),
            ("proc/self/status", STATUS),
        ]);
        let l = probe(&root);
        assert_eq!(l.physical, Some(24_000_000 * 1024));
        assert_eq!(l.address_space, Some(4_096_000_000));
        assert_eq!(l.data, Some(2 << 30));
        assert_eq!(l.cgroup, None);
        assert_eq!(l.usage.address_space, 256 << 20);
        assert_eq!(l.usage.data, 128 << 20);
        assert_eq!(l.usage.resident, 8 << 20);
    }

    #[test]
    fn unlimited_rlimits_are_none() {
        let root = fixture(&[(
            "proc/self/limits",
            "Max data size             unlimited            unlimited            bytes\n\
             Max address space         unlimited            unlimited            bytes\n",
        )]);
        let l = probe(&root);
        assert_eq!((l.address_space, l.data, l.physical), (None, None, None));
    }

    #[test]
    fn cgroup_v2_limit_is_the_least_along_the_path() {
        let root = fixture(&[
            ("proc/self/cgroup", "0::/slurm/uid_0/job_7/step_0\n"),
            (
                "proc/self/mountinfo",
                "22 1 0:20 / /proc rw - proc proc rw\n\
                 30 22 0:26 / /sys/fs/cgroup rw,nosuid shared:4 - cgroup2 cgroup2 rw,nsdelegate\n",
            ),
            ("sys/fs/cgroup/memory.max", "max\n"),
            ("sys/fs/cgroup/slurm/memory.max", "max\n"),
            ("sys/fs/cgroup/slurm/uid_0/job_7/memory.max", "4294967296\n"),
            ("sys/fs/cgroup/slurm/uid_0/job_7/step_0/memory.max", "max\n"),
        ]);
        let c = probe(&root).cgroup.unwrap();
        assert_eq!(c.bytes, 4 << 30);
        assert!(c.file.ends_with("slurm/uid_0/job_7/memory.max"), "{c:?}");
    }

    #[test]
    fn cgroup_v1_memory_hierarchy_is_found_by_its_controller() {
        let root = fixture(&[
            (
                "proc/self/cgroup",
                "5:cpu,cpuacct:/pod\n4:memory:/kubepods/pod42/c1\n0::/\n",
            ),
            (
                "proc/self/mountinfo",
                "36 27 0:32 / /sys/fs/cgroup rw - tmpfs tmpfs rw\n\
                 37 36 0:33 / /sys/fs/cgroup/cpu,cpuacct rw - cgroup cgroup rw,cpu,cpuacct\n\
                 39 36 0:35 / /sys/fs/cgroup/memory rw - cgroup cgroup rw,memory\n",
            ),
            (
                "sys/fs/cgroup/memory/memory.limit_in_bytes",
                "9223372036854771712\n",
            ),
            (
                "sys/fs/cgroup/memory/kubepods/pod42/memory.limit_in_bytes",
                "2147483648\n",
            ),
            (
                "sys/fs/cgroup/memory/kubepods/pod42/c1/memory.limit_in_bytes",
                "9223372036854771712\n",
            ),
        ]);
        let c = probe(&root).cgroup.unwrap();
        assert_eq!(c.bytes, 2 << 30);
        assert!(c.file.ends_with("kubepods/pod42/memory.limit_in_bytes"));
    }

    #[test]
    fn a_cgroup_namespace_path_is_relative_to_the_mount_root() {
        // In a namespace the mount's root is the namespace's cgroup and
        // /proc/self/cgroup says "/"; outside one the path starts with it.
        let root = fixture(&[
            ("proc/self/cgroup", "0::/job_9/step_0\n"),
            (
                "proc/self/mountinfo",
                "30 22 0:26 /job_9 /sys/fs/cgroup rw - cgroup2 cgroup2 rw\n",
            ),
            ("sys/fs/cgroup/memory.max", "1073741824\n"),
            ("sys/fs/cgroup/step_0/memory.max", "max\n"),
        ]);
        assert_eq!(probe(&root).cgroup.unwrap().bytes, 1 << 30);
    }

    #[test]
    fn the_running_process_can_be_probed() {
        let l = probe(Path::new("/"));
        assert!(l.physical.is_some_and(|p| p > 1 << 20));
        assert!(l.usage.address_space >= l.usage.resident);
    }
}
