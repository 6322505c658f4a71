//! `ivg [SCENE]` and `ivg view [SCENE]`: the interactive viewer
//! ([`ivg_viewer`]), with `--screenshot F.png --frames N` for automation.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

/// Options of the viewer.
#[derive(Args, Clone, Debug, Default)]
pub struct ViewArgs {
    /// A .toml scene file or a .gltf/.glb/.obj/.ply/.ply.gz model
    /// (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// Save the scene image as PNG after --frames frames and exit (the
    /// scene is loaded and its grids read or baked first).
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
    /// Frames to draw before --screenshot saves.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: u32,
    /// With --screenshot: wait until this many refinement rounds after the
    /// preview bake are swapped in (each is printed with its estimated error).
    #[arg(long, default_value_t = 0)]
    pub rounds: u32,
}

/// Runs the viewer until its window is closed.
pub fn run(args: ViewArgs) -> Result<()> {
    ivg_viewer::run(ivg_viewer::ViewerArgs {
        scene: args.scene,
        screenshot: args.screenshot,
        frames: args.frames,
        rounds: args.rounds,
    })
}
