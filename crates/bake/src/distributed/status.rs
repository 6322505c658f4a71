//! Where the shards of each bake found in some folders stand: `ivg merge
//! --status`.

use std::fmt;
use std::path::PathBuf;

use super::file::read_part;
use super::merge::files_with_extension;
use super::part::{PartHeader, PartKind};
use super::spec::{CHECKPOINT_EXTENSION, SHARD_EXTENSION, ShardSpec};
use crate::error::Result;

/// One file seen by [`status`].
#[derive(Clone, Debug, PartialEq)]
pub struct PartStatus {
    /// The file.
    pub path: PathBuf,
    /// Finished shard or checkpoint.
    pub kind: PartKind,
    /// Which shard.
    pub shard: ShardSpec,
    /// Vertices it holds.
    pub done: u64,
    /// Vertices of its shard.
    pub vertices: u64,
}

/// The parts of one bake (one header up to kind and index) found by [`status`].
#[derive(Clone, Debug, PartialEq)]
pub struct BakeStatus {
    /// The first part's header.
    pub header: PartHeader,
    /// Every part found, finished shards first.
    pub parts: Vec<PartStatus>,
}

/// What `ivg merge --status` prints: each bake found, and unreadable files.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// Bakes, in the order their first file was found.
    pub bakes: Vec<BakeStatus>,
    /// Files that could not be read, with the reason.
    pub unreadable: Vec<(PathBuf, String)>,
}

/// Reads every shard file and checkpoint in `dirs` and groups them by bake.
pub fn status(dirs: &[PathBuf]) -> Result<Status> {
    let mut st = Status {
        bakes: Vec::new(),
        unreadable: Vec::new(),
    };
    for dir in dirs {
        let mut files = files_with_extension(dir, SHARD_EXTENSION)?;
        files.extend(files_with_extension(dir, CHECKPOINT_EXTENSION)?);
        for path in files {
            match read_part(&path) {
                Ok(part) => st.add(path, part.header, part.records.len() as u64),
                Err(e) => st.unreadable.push((path, e.to_string())),
            }
        }
    }
    Ok(st)
}

impl Status {
    fn add(&mut self, path: PathBuf, header: PartHeader, done: u64) {
        let part = PartStatus {
            path,
            kind: header.kind,
            shard: header.shard,
            done,
            vertices: header.shard_vertices(),
        };
        match self
            .bakes
            .iter_mut()
            .find(|b| b.header.mismatch(&header).is_none())
        {
            Some(b) => b.parts.push(part),
            None => self.bakes.push(BakeStatus {
                header,
                parts: vec![part],
            }),
        }
    }
}

/// Where the shards of one bake stand ([`BakeStatus::progress`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Progress<'a> {
    /// Finished shards, by index.
    pub done: Vec<&'a PartStatus>,
    /// Shards with a checkpoint and no shard file.
    pub running: Vec<&'a PartStatus>,
    /// Indices with neither.
    pub missing: Vec<u32>,
    /// Vertices in finished shards and checkpoints.
    pub vertices_done: u64,
    /// Vertices of the whole bake.
    pub vertices: u64,
}

impl BakeStatus {
    /// Which shards are finished, running and missing, and the vertices done.
    pub fn progress(&self) -> Progress<'_> {
        let finished = |k: u32| {
            self.parts
                .iter()
                .find(|p| p.shard.index == k && p.kind == PartKind::Shard)
        };
        let mut p = Progress {
            done: Vec::new(),
            running: Vec::new(),
            missing: Vec::new(),
            vertices_done: 0,
            vertices: self.header.total_vertices(),
        };
        for k in 1..=self.header.shard.count {
            if let Some(part) = finished(k) {
                p.done.push(part);
            } else if let Some(part) = self.parts.iter().find(|x| x.shard.index == k) {
                p.running.push(part);
            } else {
                p.missing.push(k);
            }
        }
        p.vertices_done = p.done.iter().chain(&p.running).map(|x| x.done).sum();
        p
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.bakes.is_empty() && self.unreadable.is_empty() {
            writeln!(f, "no shard files or checkpoints found")?;
        }
        for b in &self.bakes {
            write_bake_status(f, b)?;
        }
        for (path, why) in &self.unreadable {
            writeln!(f, "unreadable: {}: {why}", path.display())?;
        }
        Ok(())
    }
}

fn write_bake_status(f: &mut fmt::Formatter<'_>, b: &BakeStatus) -> fmt::Result {
    let h = &b.header;
    let Progress {
        done,
        running,
        missing,
        vertices_done: vertices,
        vertices: total,
    } = b.progress();
    let list = |ps: &[&PartStatus]| {
        let l: Vec<String> = ps.iter().map(|p| p.shard.index.to_string()).collect();
        if l.is_empty() {
            "none".into()
        } else {
            l.join(", ")
        }
    };
    writeln!(
        f,
        "bake of scene {:016x}: {} shard(s), {} samples/vertex, seed {}, {} grid(s), {total} vertices",
        h.scene_hash,
        h.shard.count,
        h.settings.samples_per_vertex,
        h.settings.seed,
        h.layouts.len()
    )?;
    writeln!(f, "  done ({}): {}", done.len(), list(&done))?;
    write!(f, "  running ({}):", running.len())?;
    if running.is_empty() {
        write!(f, " none")?;
    }
    for p in &running {
        let pct = 100.0 * p.done as f64 / p.vertices.max(1) as f64;
        write!(f, " {} ({pct:.1}%, {})", p.shard.index, p.path.display())?;
    }
    writeln!(f)?;
    let missing: Vec<String> = missing.iter().map(u32::to_string).collect();
    let missing_list = if missing.is_empty() {
        "none".into()
    } else {
        missing.join(", ")
    };
    writeln!(f, "  missing ({}): {missing_list}", missing.len())?;
    let pct = 100.0 * vertices as f64 / total.max(1) as f64;
    writeln!(f, "  progress: {pct:.1}% ({vertices} of {total} vertices)")
}
