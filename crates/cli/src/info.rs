//! `ivg info`: load a file (or build the default scene) and describe it.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

/// Loads `file` (the built-in scene when `None`) and prints its description.
pub fn run(file: Option<&Path>) -> Result<()> {
    let start = Instant::now();
    let scene = crate::load_scene(file)?;
    let elapsed = start.elapsed();
    print!("{}", ivg_scene::summary::describe(&scene));
    println!("loaded in {:.2} s", elapsed.as_secs_f64());
    Ok(())
}
