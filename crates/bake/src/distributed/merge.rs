//! The merge: the shards of one bake, each once, assembled into the grids a
//! single bake gives, bit for bit.

use std::path::{Path, PathBuf};

use super::file::read_part;
use super::part::{PartFile, PartHeader, PartKind};
use super::spec::SHARD_EXTENSION;
use crate::bake::{Assembly, assemble_grids};
use crate::error::{BakeError, Result};
use crate::vertex::sample::VertexSample;

/// The merged bake: what its shards agree on, and its grids.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The first shard's header (all agree but for the index).
    pub header: PartHeader,
    /// The shards read, in shard order.
    pub files: Vec<PathBuf>,
    /// The grids, filled, with their figures.
    pub assembly: Assembly,
}

/// The shard files among `inputs`: each folder gives its `*.ivgshard`
/// files (sorted by name), each file itself.
pub fn shard_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        if !input.is_dir() {
            files.push(input.clone());
            continue;
        }
        let found = files_with_extension(input, SHARD_EXTENSION)?;
        if found.is_empty() {
            return Err(BakeError::file(
                input,
                format!("no shard files (*.{SHARD_EXTENSION}) in this folder"),
            ));
        }
        files.extend(found);
    }
    Ok(files)
}

/// The files of `dir` named `*.ext`, sorted, temporary files left out.
pub(super) fn files_with_extension(dir: &Path, ext: &str) -> Result<Vec<PathBuf>> {
    let io = |source| BakeError::io(dir, source);
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        let hidden = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if !hidden && path.extension().is_some_and(|e| e == ext) && path.is_file() {
            found.push(path);
        }
    }
    found.sort();
    Ok(found)
}

/// Reads the shards among `inputs` ([`shard_files`]), checks that they are
/// the `N` shards of one bake, each once, and assembles the grids exactly as
/// a single bake does ([`assemble_grids`], fill included).
pub fn merge(inputs: &[PathBuf]) -> Result<Merged> {
    let files = shard_files(inputs)?;
    let mut parts = Vec::with_capacity(files.len());
    for path in &files {
        let part = read_part(path)?;
        if part.header.kind != PartKind::Shard {
            return Err(BakeError::file(
                path,
                "a checkpoint of an unfinished shard, not a shard file",
            ));
        }
        parts.push((path.clone(), part));
    }
    let Some((first_path, first)) = parts.first() else {
        return Err(BakeError::Merge("no shard files given".into()));
    };
    for (path, part) in &parts[1..] {
        if let Some(m) = part.header.mismatch(&first.header) {
            return Err(BakeError::file(
                path,
                format!(
                    "not a shard of the same bake as {}: {m}",
                    first_path.display()
                ),
            ));
        }
    }
    let ordered = order_shards(parts)?;
    let header = ordered[0].1.header.clone();
    let files = ordered.iter().map(|(p, _)| p.clone()).collect();
    let samples = interleave(ordered.into_iter().map(|(_, p)| p.records).collect());
    let assembly = assemble_grids(header.layouts.clone(), samples, &header.settings)?;
    Ok(Merged {
        header,
        files,
        assembly,
    })
}

/// The parts in shard order; a duplicate or a missing index is an error.
fn order_shards(parts: Vec<(PathBuf, PartFile)>) -> Result<Vec<(PathBuf, PartFile)>> {
    let n = parts[0].1.header.shard.count as usize;
    let mut slots: Vec<Option<(PathBuf, PartFile)>> = (0..n).map(|_| None).collect();
    for (path, part) in parts {
        let k = part.header.shard.index as usize;
        if let Some((other, _)) = &slots[k - 1] {
            return Err(BakeError::file(
                &path,
                format!(
                    "shard {} again: {} is the same shard",
                    part.header.shard,
                    other.display()
                ),
            ));
        }
        slots[k - 1] = Some((path, part));
    }
    let missing: Vec<String> = (1..=n)
        .filter(|k| slots[k - 1].is_none())
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(BakeError::Merge(format!(
            "shard(s) {} of {n} missing (expected shard-K-of-{n}.{SHARD_EXTENSION} for K = 1..={n})",
            missing.join(", ")
        )));
    }
    Ok(slots.into_iter().flatten().collect())
}

/// All samples in vertex order from the shards' records (shard `K` holds
/// `t = K − 1, K − 1 + N, …`): round-robin over the shards.
fn interleave(records: Vec<Vec<(u64, VertexSample)>>) -> Vec<VertexSample> {
    let total: usize = records.iter().map(Vec::len).sum();
    let mut iters: Vec<_> = records.into_iter().map(Vec::into_iter).collect();
    let mut out = Vec::with_capacity(total);
    for t in 0..total {
        let n = iters.len();
        if let Some((tt, s)) = iters[t % n].next() {
            debug_assert_eq!(tt, t as u64);
            out.push(s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::distributed::fixtures::sample;
    use crate::distributed::spec::ShardSpec;

    #[test]
    fn shards_interleave_back_into_vertex_order() {
        let n = 3;
        let total = 8;
        let records: Vec<Vec<(u64, VertexSample)>> = (1..=n)
            .map(|k| {
                ShardSpec::new(k, n)
                    .unwrap()
                    .vertices(total)
                    .map(|t| (t, sample(t)))
                    .collect()
            })
            .collect();
        let all = interleave(records);
        assert_eq!(all, (0..total).map(sample).collect::<Vec<_>>());
    }
}
