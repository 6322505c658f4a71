//! Grid folders: the grids of one bake as one folder, one grid file per
//! object, `<dir>/<object>.exr` (the object's name made file-safe by
//! [`ivg_scene::file_safe_name`]; the file layout is [`crate::file`]'s),
//! and one `<dir>/<object>.surface.exr` per surface bake
//! ([`crate::surface`]).
//!
//! The one home of that rule: `ivg bake` and `ivg merge` write folders with
//! [`write_grid_folder`], and `ivg render`, the viewer's cache and the
//! benchmarks read them with [`read_grid_folder`]. The grids of a folder are
//! matched to objects by the name in each file (`ivgObject`), not by the
//! file name, so a folder may be renamed or copied freely.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use crate::error::{GridError, Result};
use crate::file::{
    Precision, SceneStamp, read_grid_stamped, read_surface_stamped, stage_grid, stage_surface,
};
use crate::grid::BakedGrid;
use crate::surface::SurfaceBake;

/// The name ending of surface files.
const SURFACE_SUFFIX: &str = ".surface.exr";

/// The grid file of `object` in `dir`.
pub fn grid_file(dir: &Path, object: &str) -> PathBuf {
    dir.join(format!("{}.exr", ivg_scene::file_safe_name(object)))
}

/// The surface file of `object` in `dir`.
pub fn surface_file(dir: &Path, object: &str) -> PathBuf {
    dir.join(format!(
        "{}{SURFACE_SUFFIX}",
        ivg_scene::file_safe_name(object)
    ))
}

fn is_surface_file(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.to_ascii_lowercase().ends_with(SURFACE_SUFFIX))
}

/// Writes one grid file per grid into `dir` (created if missing), their
/// layouts relative to `scene.origin` (the scene's world origin), each file
/// stamped with the scene it was baked for. Returns each file written with
/// its size in bytes. Two objects whose names map to the same file are an
/// error before anything is written.
pub fn write_grid_folder(
    dir: &Path,
    grids: &[BakedGrid],
    precision: Precision,
    scene: &SceneStamp,
) -> Result<Vec<(PathBuf, u64)>> {
    write_bake_folder(dir, grids, &[], precision, scene)
}

/// [`write_grid_folder`] with surface bakes beside the grids, all staged
/// before any is renamed into place.
pub fn write_bake_folder(
    dir: &Path,
    grids: &[BakedGrid],
    surfaces: &[SurfaceBake],
    precision: Precision,
    scene: &SceneStamp,
) -> Result<Vec<(PathBuf, u64)>> {
    let grid_paths = grids
        .iter()
        .map(|g| (grid_file(dir, &g.layout.object), &g.layout.object));
    let surface_paths = surfaces
        .iter()
        .map(|s| (surface_file(dir, &s.object), &s.object));
    let mut paths = HashSet::new();
    for (path, object) in grid_paths.chain(surface_paths) {
        if !paths.insert(path.clone()) {
            return Err(GridError::file(
                &path,
                format!("two objects map to this file (`{object}` is one): rename one"),
            ));
        }
    }
    std::fs::create_dir_all(dir).map_err(|source| GridError::io(dir, source))?;
    // Every file is written and flushed under its temporary name first, and
    // renamed into place only once all are: a full disk or a refused write
    // leaves the folder as it was, never half of a new bake in it.
    let mut staged = grids
        .iter()
        .map(|grid| {
            let path = grid_file(dir, &grid.layout.object);
            stage_grid(&path, grid, precision, scene)
        })
        .collect::<Result<Vec<_>>>()?;
    for surface in surfaces {
        let path = surface_file(dir, &surface.object);
        staged.push(stage_surface(&path, surface, precision, scene)?);
    }
    staged
        .into_iter()
        .map(|s| {
            let path = s.path().to_path_buf();
            s.commit()
                .map_err(|e| GridError::file(&path, e.to_string()))?;
            let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
            Ok((path, bytes))
        })
        .collect()
}

/// The `.exr` files of `dir` in file-name order: grid files, then surface
/// files; an error when it has neither.
fn bake_files(dir: &Path) -> Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    let io = |source| GridError::io(dir, source);
    let (mut grids, mut surfaces) = (Vec::new(), Vec::new());
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if is_surface_file(&path) {
            surfaces.push(path);
        } else if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
        {
            grids.push(path);
        }
    }
    grids.sort();
    surfaces.sort();
    if grids.is_empty() && surfaces.is_empty() {
        return Err(GridError::file(
            dir,
            "no .exr grid files in this folder (write them with `ivg bake`)",
        ));
    }
    Ok((grids, surfaces))
}

/// Refuses a file of `path` stamped for another scene than `scene`.
fn check_stamp(path: &Path, file: &SceneStamp, scene: &SceneStamp) -> Result<()> {
    if let (Some(file), Some(this)) = (file.content_hash, scene.content_hash)
        && file != this
    {
        return Err(GridError::file(
            path,
            format!(
                "baked for another scene (content hash {file:016x}, this scene's \
                 {this:016x}): bake this scene's grids again"
            ),
        ));
    }
    Ok(())
}

/// Reads every `*.exr` grid file in `dir` (in file-name order; surface
/// files are [`read_surface_folder`]'s) into the frame of `scene`: each
/// layout moves by the file's recorded scene origin minus this one, in f64
/// (zero when the grids were baked for this scene; files without a
/// recorded origin have origin 0). A folder with neither grid nor surface
/// files is an error, and so is a file baked for another scene: where both
/// `scene` and the file record a content hash, they must be equal.
pub fn read_grid_folder(dir: &Path, scene: &SceneStamp) -> Result<Vec<BakedGrid>> {
    let (paths, _) = bake_files(dir)?;
    paths
        .iter()
        .map(|p| {
            let (mut grid, stamp) = read_grid_stamped(p)?;
            check_stamp(p, &stamp, scene)?;
            let l = &mut grid.layout;
            l.origin = (l.origin.as_dvec3() + (stamp.origin - scene.origin)).as_vec3();
            Ok(grid)
        })
        .collect()
}

/// Reads every surface file (`*.surface.exr`) in `dir`, in file-name
/// order, into the frame of `scene` (positions moved as
/// [`read_grid_folder`] moves layouts); none is an empty list.
pub fn read_surface_folder(dir: &Path, scene: &SceneStamp) -> Result<Vec<SurfaceBake>> {
    let (_, paths) = bake_files(dir)?;
    paths
        .iter()
        .map(|p| {
            let (mut surface, stamp) = read_surface_stamped(p)?;
            check_stamp(p, &stamp, scene)?;
            let shift = stamp.origin - scene.origin;
            for q in &mut surface.positions {
                *q = (q.as_dvec3() + shift).as_vec3();
            }
            Ok(surface)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use glam::{DVec3, Vec3};

    use super::*;
    use crate::grid::{GridKind, GridLayout};

    /// One small 3D grid per name, each vertex's values distinct.
    fn grids(names: &[&str]) -> Vec<BakedGrid> {
        let grid = |(g, name): (usize, &&str)| {
            let layout = GridLayout {
                object: (*name).into(),
                kind: GridKind::Volume,
                resolution: [2, 2, 2],
                origin: Vec3::new(-1.5, -0.5, -1.5),
                basis: [Vec3::X, Vec3::Y, Vec3::Z],
                extent: Vec3::new(3.0, 1.0, 3.0),
                offset: 0.0,
            };
            let values = (0..8)
                .map(|v| std::array::from_fn(|i| (g * 1000 + v * 54 + i) as f32 * 0.01))
                .collect();
            BakedGrid::from_values(layout, values, Vec::new()).unwrap()
        };
        names.iter().enumerate().map(grid).collect()
    }

    #[test]
    fn a_folder_round_trips_and_refuses_colliding_names_and_emptiness() {
        let dir = std::env::temp_dir().join(format!("ivg-grid-folder-{}", std::process::id()));
        let baked = grids(&["wall / north", "statue"]);
        let origin = DVec3::new(5e5, 0.0, 4e6);
        let stamp = SceneStamp {
            origin,
            content_hash: Some(7),
        };
        let written = write_grid_folder(&dir, &baked, Precision::F32, &stamp).unwrap();
        let names: Vec<_> = written
            .iter()
            .map(|(p, _)| p.file_name().unwrap())
            .collect();
        assert_eq!(names, ["wall___north.exr", "statue.exr"]);
        // Read in file-name order, in the frame of the same origin: unchanged.
        let back = read_grid_folder(&dir, &stamp).unwrap();
        assert_eq!(back, [baked[1].clone(), baked[0].clone()]);
        // In a frame 1 m further along x, every layout moves by −1 m.
        let moved = read_grid_folder(&dir, &SceneStamp::at(origin + DVec3::X)).unwrap();
        let shift = moved[0].layout.origin - back[0].layout.origin;
        assert!((shift - Vec3::NEG_X).length() < 1e-6, "{shift}");
        // Grids of another scene are refused, naming the file.
        let other = SceneStamp {
            content_hash: Some(8),
            ..stamp
        };
        let e = read_grid_folder(&dir, &other).unwrap_err().to_string();
        assert!(
            e.contains("statue.exr") && e.contains("another scene"),
            "{e}"
        );

        let clash = grids(&["a b", "a/b"]);
        let e = write_grid_folder(&dir, &clash, Precision::F32, &stamp)
            .unwrap_err()
            .to_string();
        assert!(e.contains("a_b.exr") && e.contains("rename one"), "{e}");
        assert!(e.contains("two objects map to this file"), "{e}");
        assert!(!dir.join("a_b.exr").exists(), "nothing written on a clash");

        std::fs::remove_dir_all(&dir).unwrap();
        std::fs::create_dir_all(&dir).unwrap();
        let e = read_grid_folder(&dir, &stamp).unwrap_err().to_string();
        assert!(e.contains("no .exr grid files"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
