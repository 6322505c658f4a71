//! `ivg merge`: the shard files of a sharded bake (`ivg bake --shard K/N`)
//! assembled into the grid files one `ivg bake` writes, byte for byte;
//! `--status` says which shards are done, running and missing.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct MergeArgs {
    /// Folders holding shard files (shard-K-of-N.ivgshard), or the files.
    #[arg(required = true, value_name = "DIR")]
    pub inputs: Vec<PathBuf>,
    /// Folder for the grid files (created if missing).
    #[arg(short, long, default_value = "out/grids")]
    pub output: PathBuf,
    /// Only report which shards are done, running (from their checkpoints)
    /// and missing, with the total progress; write nothing.
    #[arg(long)]
    pub status: bool,
}

pub fn run(args: MergeArgs) -> Result<()> {
    if args.status {
        print!("{}", ivg_bake::distributed::status(&args.inputs)?);
        return Ok(());
    }
    let start = Instant::now();
    // An existing output folder is locked before the shards are read
    // (another ivg may be writing it); a new one is made only once they are
    // read and checked, so that a failed merge creates nothing.
    crate::check_output_dir(&args.output, "-o")?;
    let take = || crate::lock::OutputLock::take(&args.output, "merge");
    let early = args.output.is_dir().then(take).transpose()?;
    let merged = ivg_bake::distributed::merge(&args.inputs)?;
    crate::create_output_dir(&args.output, "-o")?;
    let _lock = match early {
        Some(lock) => lock,
        None => take()?,
    };
    let read_seconds = start.elapsed().as_secs_f64();
    let h = &merged.header;
    println!(
        "merged {} shard(s) of scene {:016x}: {} vertices, {} samples/vertex, seed {}",
        merged.files.len(),
        h.scene_hash,
        h.total_vertices(),
        h.settings.samples_per_vertex,
        h.settings.seed
    );
    for g in &merged.assembly.reports {
        println!(
            "grid `{}`: {} vertices, mean standard error {:.4}, invalid {} (filled {}, unassigned {})",
            g.object, g.vertices, g.mean_std_error, g.invalid, g.filled, g.unassigned
        );
    }
    let stamp = ivg_grid::SceneStamp {
        origin: h.scene_origin,
        content_hash: Some(h.scene_hash),
    };
    crate::bake::write_grids(
        &args.output,
        &merged.assembly.grids,
        &[],
        h.precision,
        &stamp,
    )?;
    println!(
        "merge took {:.3} s ({:.3} s reading and filling)",
        start.elapsed().as_secs_f64(),
        read_seconds
    );
    Ok(())
}
