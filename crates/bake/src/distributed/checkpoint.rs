//! Resumable bakes: checkpoints written while a bake or shard runs, and
//! resuming from one ([module doc](super)).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use super::file::{read_part, write_part};
use super::part::{PartHeader, PartKind};
use crate::bake::bake_vertices;
use crate::baker::Baker;
use crate::error::{BakeError, Result};
use crate::vertex::sample::VertexSample;

/// Where and how often a bake checkpoints.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointPolicy {
    /// The checkpoint file.
    pub path: PathBuf,
    /// Rewrite when this long has passed since the last write (`None`: never by time).
    pub interval: Option<Duration>,
    /// Rewrite when this many vertices finished since the last write (`None`: never by count).
    pub every_vertices: Option<u64>,
    /// Continue from the checkpoint at `path` if there is one.
    pub resume: bool,
}

impl CheckpointPolicy {
    /// Every 10 seconds at `path`, not resuming.
    pub fn new(path: PathBuf) -> CheckpointPolicy {
        CheckpointPolicy {
            path,
            interval: Some(Duration::from_secs(10)),
            every_vertices: None,
            resume: false,
        }
    }

    fn due(&self, since: Instant, new: u64) -> bool {
        self.interval.is_some_and(|i| since.elapsed() >= i)
            || self.every_vertices.is_some_and(|m| new >= m)
    }
}

/// A part of a bake, baked.
#[derive(Clone, Debug)]
pub struct PartOutcome {
    /// `(t, sample)` of every vertex of the shard, increasing `t`.
    pub records: Vec<(u64, VertexSample)>,
    /// How many came from the checkpoint.
    pub resumed: usize,
    /// Rays traced by this run (resumed vertices not counted).
    pub traced_rays: u64,
    /// Seconds this run spent tracing.
    pub trace_seconds: f64,
    /// Checkpoints written by this run.
    pub checkpoints: usize,
}

/// The finished vertices of the checkpoint at `path`, `None` when there is
/// none; an error when it cannot be read or belongs to another bake than
/// `expected` (its kind is ignored).
pub fn load_checkpoint(
    path: &Path,
    expected: &PartHeader,
) -> Result<Option<Vec<(u64, VertexSample)>>> {
    if !path.exists() {
        return Ok(None);
    }
    let part = read_part(path).map_err(|e| match e {
        BakeError::File(ivg_scene::FileError::Invalid { path, message }) => BakeError::file(
            &path,
            format!("cannot resume from this checkpoint: {message}; delete it to start over"),
        ),
        other => other,
    })?;
    if part.header.kind != PartKind::Checkpoint {
        return Err(BakeError::file(
            path,
            "a finished shard file, not a checkpoint",
        ));
    }
    if let Some(m) = part.header.mismatch(expected) {
        return Err(BakeError::file(
            path,
            format!(
                "this checkpoint is of another bake ({m}, checkpoint vs this bake); \
                 delete it to start over"
            ),
        ));
    }
    if part.header.shard != expected.shard {
        return Err(BakeError::file(
            path,
            format!(
                "this checkpoint is of shard {}, this bake is shard {}; delete it to start over",
                part.header.shard, expected.shard
            ),
        ));
    }
    Ok(Some(part.records))
}

/// Bakes the vertices of `header.shard` with `baker`, checkpointing by
/// `policy` (and resuming when it says so). `progress(done, total)` counts
/// the shard's vertices, resumed ones included, from the collector thread.
/// Cancelling writes a last checkpoint and returns [`BakeError::Cancelled`].
pub fn bake_part(
    baker: &Baker<'_>,
    header: &PartHeader,
    policy: &CheckpointPolicy,
    progress: &(dyn Fn(u64, u64) + Sync),
    cancel: &AtomicBool,
) -> Result<PartOutcome> {
    let ckpt_header = PartHeader {
        kind: PartKind::Checkpoint,
        ..header.clone()
    };
    let mut done: BTreeMap<u64, VertexSample> = BTreeMap::new();
    if policy.resume
        && let Some(records) = load_checkpoint(&policy.path, &ckpt_header)?
    {
        done.extend(records);
    }
    let resumed = done.len();
    let total = header.total_vertices();
    let todo: Vec<u64> = header
        .shard
        .vertices(total)
        .filter(|t| !done.contains_key(t))
        .collect();
    progress(resumed as u64, header.shard_vertices());
    let start = Instant::now();
    let failed = AtomicBool::new(false);
    let rays = AtomicU64::new(0);
    let (tx, rx) = channel::<(u64, VertexSample)>();
    let (baked, collected) = std::thread::scope(|s| {
        let collector = s.spawn(|| {
            let c = Collector {
                header: &ckpt_header,
                policy,
                progress,
            };
            let r = c.run(rx, &mut done);
            if r.is_err() {
                failed.store(true, Ordering::Relaxed);
            }
            r
        });
        let baked = {
            let tx = tx;
            let send = |t: u64, smp: &VertexSample| {
                rays.fetch_add(smp.stats.rays(), Ordering::Relaxed);
                // A closed channel means the collector failed; `failed` stops the bake.
                let _ = tx.send((t, smp.clone()));
            };
            let stop = || cancel.load(Ordering::Relaxed) || failed.load(Ordering::Relaxed);
            bake_vertices(baker, &header.layouts, &todo, &send, &stop)
        };
        (baked, collector.join())
    });
    let checkpoints = collected.map_err(|_| {
        BakeError::file(&policy.path, "the checkpoint writer stopped unexpectedly")
    })??;
    match baked {
        // The collector holds every sample too: this copy is freed before
        // the records are gathered, so that a bake's peak holds two copies,
        // not three (`crate::budget::GRID_VERTEX_BYTES` counts on it).
        Ok(samples) => drop(samples),
        // Stopped after the last vertex had finished: nothing is missing.
        Err(BakeError::Cancelled) if done.len() as u64 == header.shard_vertices() => {}
        Err(e) => return Err(e),
    }
    Ok(PartOutcome {
        traced_rays: rays.load(Ordering::Relaxed),
        records: done.into_iter().collect(),
        resumed,
        trace_seconds: start.elapsed().as_secs_f64(),
        checkpoints,
    })
}

/// The thread that gathers finished vertices and writes checkpoints.
struct Collector<'a> {
    header: &'a PartHeader,
    policy: &'a CheckpointPolicy,
    progress: &'a (dyn Fn(u64, u64) + Sync),
}

impl Collector<'_> {
    /// Receives until every sender is gone; returns the checkpoints written.
    fn run(
        &self,
        rx: Receiver<(u64, VertexSample)>,
        done: &mut BTreeMap<u64, VertexSample>,
    ) -> Result<usize> {
        let shard_total = self.header.shard_vertices();
        let (mut last, mut new, mut written) = (Instant::now(), 0u64, 0usize);
        for (t, s) in rx {
            done.insert(t, s);
            new += 1;
            (self.progress)(done.len() as u64, shard_total);
            if self.policy.due(last, new) && (done.len() as u64) < shard_total {
                self.write(done)?;
                (last, new, written) = (Instant::now(), 0, written + 1);
            }
        }
        if new > 0 && (done.len() as u64) < shard_total {
            // Cancelled or failed: keep what is finished.
            self.write(done)?;
            written += 1;
        }
        Ok(written)
    }

    fn write(&self, done: &BTreeMap<u64, VertexSample>) -> Result<()> {
        write_part(
            &self.policy.path,
            self.header,
            done.iter().map(|(&t, s)| (t, s)),
        )
    }
}
