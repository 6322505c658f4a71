//! One writer per output: a lock file in the output folder, held (an OS
//! file lock, `flock`) for as long as the command runs, so that two bakes
//! started into one folder at once cannot interleave their files. The lock
//! goes with the process however it ends (`kill -9` included), so a
//! requeued job never finds a stale one; the file itself stays (hidden),
//! because removing it would let a third process lock a new file while a
//! second still waits on the old one.
//!
//! Names: `.grids.lock` for what writes grid files (`ivg bake` without
//! `--shard`, `ivg merge`), `.shard-K-of-N.lock` for a shard, so the N
//! shards of one bake still share their folder.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

/// A held lock; released when dropped or when the process ends.
pub struct OutputLock {
    _file: File,
}

impl OutputLock {
    /// Takes the lock of `what` (`"merge"`, `"bake"` or a shard's name) in
    /// `dir`, or fails naming the folder and who holds it.
    pub fn take(dir: &Path, what: &str) -> Result<OutputLock> {
        let path = lock_path(dir, what);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| anyhow::anyhow!("{}: cannot create the lock file: {e}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                bail!(
                    "{}: another ivg is writing this output ({}; lock file {}): \
                     wait for it to finish, or give another -o",
                    dir.display(),
                    holder.trim(),
                    path.display()
                );
            }
            Err(TryLockError::Error(e)) => {
                bail!("{}: cannot lock: {e}", path.display())
            }
        }
        let note = format!(
            "pid {} on host {}, ivg {what}",
            std::process::id(),
            hostname()
        );
        let _ = file
            .set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(note.as_bytes()));
        Ok(OutputLock { _file: file })
    }
}

/// The lock file of `what` in `dir`.
fn lock_path(dir: &Path, what: &str) -> PathBuf {
    let name = match what {
        "bake" | "merge" => "grids".to_string(),
        shard => shard.to_string(),
    };
    dir.join(format!(".{name}.lock"))
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "?".into())
}
