//! Writing OpenEXR files: reproducible bytes, written atomically. The one
//! writer behind grid files and linear images (reading is
//! [`crate::load::openexr`]).
//!
//! [`write_atomically`] encodes into memory, puts the header's custom
//! attributes in a fixed order ([`canonical`], so equal content gives equal
//! bytes), writes the bytes to a temporary name beside the target
//! (`.<name>.<pid>.tmp`) and renames it into place, so a reader never sees
//! half a file and a failed write leaves no partial file behind.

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
    let name = path
        .file_name()
        .ok_or(ExrWriteError::NotAFileName)?
        .to_string_lossy()
        .into_owned();
    let mut buf = Cursor::new(Vec::new());
    write(&mut buf).map_err(|e| match e {
        exr::error::Error::Io(source) => ExrWriteError::Io(source),
        other => ExrWriteError::Encode(other.to_string()),
    })?;
    let mut bytes = buf.into_inner();
    if !canonical::sort_custom_attributes(&mut bytes) {
        return Err(ExrWriteError::Header);
    }
    let tmp: PathBuf = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    if let Err(e) = std::fs::write(&tmp, &bytes).and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e.into());
    }
    Ok(())
}
