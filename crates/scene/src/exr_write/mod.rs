//! Writing OpenEXR files: reproducible bytes, written atomically. The one
//! writer behind grid files and linear images (reading is
//! [`crate::load::openexr`]).
//!
//! [`write_atomically`] encodes into memory, puts the header's custom
//! attributes in a fixed order ([`canonical`], so equal content gives equal
//! bytes), writes the bytes to a temporary name beside the target
//! (`.<name>.<pid>.tmp`), flushes it to disk and renames it into place, so
//! a reader never sees half a file and a failed write (a full disk, a
//! read-only folder) leaves no partial file behind. [`stage`] stops before
//! the rename, for writers of several files that must all succeed.

pub mod canonical;

use std::io::Cursor;
use std::path::{Path, PathBuf};

/// Why an EXR file could not be written. Its message names no file: the
/// caller's error adds the path.
#[derive(Debug, thiserror::Error)]
pub enum ExrWriteError {
    /// The path has no file name to write to.
    #[error("not a file name")]
    NotAFileName,
    /// The operating system refused the write or the rename.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The encoder failed.
    #[error("cannot write EXR: {0}")]
    Encode(String),
    /// The encoded header could not be put in canonical order.
    #[error("the EXR writer produced an unexpected header")]
    Header,
}

/// Encodes with `write` into memory, canonicalises the header's custom
/// attributes and writes the bytes to `path` atomically (module doc).
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut Cursor<Vec<u8>>) -> Result<(), exr::error::Error>,
) -> Result<(), ExrWriteError> {
    stage(path, write)?.commit()
}

/// [`write_atomically`] up to the rename: the bytes are on disk under the
/// temporary name, flushed, and [`Staged::commit`] renames them into place.
/// A writer of several files (a grid folder) stages them all first, so
/// that a full disk or a refused write leaves none of them replaced.
pub fn stage(
    path: &Path,
    write: impl FnOnce(&mut Cursor<Vec<u8>>) -> Result<(), exr::error::Error>,
) -> Result<Staged, ExrWriteError> {
    let mut buf = Cursor::new(Vec::new());
    write(&mut buf).map_err(|e| match e {
        exr::error::Error::Io(source) => ExrWriteError::Io(source),
        other => ExrWriteError::Encode(other.to_string()),
    })?;
    let mut bytes = buf.into_inner();
    if !canonical::sort_custom_attributes(&mut bytes) {
        return Err(ExrWriteError::Header);
    }
    stage_bytes(path, &bytes)
}

/// Writes `bytes` under the temporary name beside `path` and flushes them
/// to disk (so that a full disk is an error here, not after the rename).
pub fn stage_bytes(path: &Path, bytes: &[u8]) -> Result<Staged, ExrWriteError> {
    let name = path
        .file_name()
        .ok_or(ExrWriteError::NotAFileName)?
        .to_string_lossy()
        .into_owned();
    let tmp: PathBuf = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let staged = Staged {
        tmp,
        path: path.to_path_buf(),
        done: false,
    };
    let write = || -> std::io::Result<()> {
        use std::io::Write;
        let mut f = std::fs::File::create(&staged.tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    };
    write()?;
    Ok(staged)
}

/// Stages a file that `write` writes itself at the temporary path it is
/// given (an encoder that streams to a file), then flushes it to disk:
/// [`stage_bytes`] for writers that do not hold the whole file in memory.
pub fn stage_with(
    path: &Path,
    write: impl FnOnce(&Path) -> std::io::Result<()>,
) -> Result<Staged, ExrWriteError> {
    let name = path
        .file_name()
        .ok_or(ExrWriteError::NotAFileName)?
        .to_string_lossy()
        .into_owned();
    let staged = Staged {
        tmp: path.with_file_name(format!(".{name}.{}.tmp", std::process::id())),
        path: path.to_path_buf(),
        done: false,
    };
    write(&staged.tmp)?;
    std::fs::File::open(&staged.tmp)?.sync_all()?;
    Ok(staged)
}

/// A file written under its temporary name, waiting to be renamed into
/// place; dropped uncommitted, the temporary file is removed.
#[derive(Debug)]
pub struct Staged {
    tmp: PathBuf,
    path: PathBuf,
    done: bool,
}

impl Staged {
    /// The file it will become.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames the temporary file into place.
    pub fn commit(mut self) -> Result<(), ExrWriteError> {
        std::fs::rename(&self.tmp, &self.path)?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
