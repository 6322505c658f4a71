//! `ivg`: the command-line front end of ivg.
//!
//! ```text
//! ivg info [FILE]                 what a scene or model file holds (default: the built-in scene)
//! ivg bench load FILE             load time and peak memory of a file
//! ivg bench simplify FILE -t N    simplification time and error
//! ```

mod bench;
mod info;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Interactive global illumination for large scanned objects.
#[derive(Parser)]
#[command(name = "ivg", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print what a scene or model file holds: objects, triangles, bounds,
    /// materials, lights, cameras, grids and warnings.
    Info {
        /// A .toml scene file or a .gltf/.glb/.obj/.ply/.ply.gz model
        /// (default: the built-in scene).
        file: Option<PathBuf>,
    },
    /// Benchmarks (measurements, not tests).
    Bench {
        #[command(subcommand)]
        what: bench::BenchCommand,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info { file } => info::run(file.as_deref()),
        Command::Bench { what } => bench::run(what),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The error names the file and the element; a backtrace would only bury it.
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
