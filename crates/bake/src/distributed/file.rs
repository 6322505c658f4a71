//! A part's file on disk: written atomically, read back with every check the
//! codec makes.

use std::path::Path;

use super::codec::{decode, encode};
use super::part::{PartFile, PartHeader};
use crate::error::{BakeError, Result};
use crate::vertex::sample::VertexSample;

/// Writes `header` and `records` (increasing `t`) to `path` atomically: a
/// temporary file beside it, flushed to disk, then renamed over it.
pub fn write_part<'a>(
    path: &Path,
    header: &PartHeader,
    records: impl ExactSizeIterator<Item = (u64, &'a VertexSample)>,
) -> Result<()> {
    let bytes = encode(header, records);
    let name = path
        .file_name()
        .ok_or_else(|| BakeError::file(path, "not a file name"))?
        .to_string_lossy()
        .into_owned();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let write = || -> std::io::Result<()> {
        use std::io::Write;
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        BakeError::io(path, source)
    })
}

/// Reads and checks a shard file or checkpoint (magic, version, checksum,
/// records in order and owned by the shard, a finished shard complete).
pub fn read_part(path: &Path) -> Result<PartFile> {
    let bytes = std::fs::read(path).map_err(|source| BakeError::io(path, source))?;
    decode(&bytes).map_err(|m| BakeError::file(path, m))
}
