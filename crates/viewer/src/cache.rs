//! Baked grids cached on disk, keyed by what the bake depends on, so that a
//! scene opened a second time shows its indirect light at once.
//!
//! Layout: `$XDG_CACHE_HOME/ivg/grids/<key>/` (else `~/.cache/ivg/...`),
//! where `<key>` is 16 hex digits of [`scene_key`], holding the grid folder
//! of the bake as `ivg bake` writes one ([`ivg_grid::write_grid_folder`],
//! f32, `<object>.exr`). A folder is written under a temporary name and
//! renamed when complete, so a killed viewer never leaves a half cache that
//! a later start would trust.
//!
//! The key is FNV-1a (64 bit) over a version tag, the bake settings and
//! every scene input of the bake: mesh positions, normals, UVs, triangles
//! and material ids, materials, textures, lights, grid specs and the bake
//! section. Floats are hashed by their bits or their exact `Debug` text, so
//! the key is the same on every run and machine; a change to any input (or
//! to [`CACHE_VERSION`]) gives a new key and a fresh bake. FNV is not a
//! cryptographic hash: the cache is a convenience on the user's own disk.
//!
//! Detail structures (APO, atlas) sit beside the grids in
//! `.../ivg/grids/detail-<key>/`, keyed by [`detail_key`] (the full and the
//! simplified mesh of every object that asks for detail, and the APO and
//! atlas parameters), the detail folder `ivg detail` writes
//! ([`ivg_apo::write_detail_folder`]), so a folder from the cache can also be
//! given to `ivg render --detail`. They are
//! written and renamed the same way as grid entries.

use std::path::{Path, PathBuf};

use ivg_apo::{ApoParams, AtlasParams, DetailStructures};
use ivg_bake::BakeSettings;
use ivg_grid::{BakedGrid, Precision, SceneStamp, SurfaceBake};
use ivg_scene::Scene;

use crate::error::{Result, ViewerError};

/// Bumped when the bake's output for the same inputs changes meaning.
pub const CACHE_VERSION: &str = "ivg-grid-cache-1";
/// Bumped when the detail builders' output for the same inputs changes meaning.
pub const DETAIL_CACHE_VERSION: &str = "ivg-detail-cache-1";

// 64-bit FNV-1a, the hash of the keys (shared with sharded bakes).
use ivg_scene::content_hash::{Fnv64, hash_mesh, hash_scene};

/// The key of `scene` baked with `settings`: equal keys mean equal bakes.
pub fn scene_key(scene: &Scene, settings: &BakeSettings) -> u64 {
    let mut h = Fnv64::default();
    h.text(CACHE_VERSION).text(&format!("{settings:?}"));
    hash_scene(&mut h, scene);
    h.finish()
}

/// The key of the detail structures of `full` over `simplified` (the same
/// scene before and after [`ivg_scene::simplify::simplify_scene`]) built
/// with `apo` and `atlas`: only objects that ask for detail count.
pub fn detail_key(full: &Scene, simplified: &Scene, apo: &ApoParams, atlas: &AtlasParams) -> u64 {
    let mut h = Fnv64::default();
    h.text(DETAIL_CACHE_VERSION)
        .text(&format!("{apo:?}"))
        .text(&format!("{atlas:?}"));
    for (f, s) in full.objects.iter().zip(&simplified.objects) {
        if !(f.detail.apo || f.detail.atlas) {
            continue;
        }
        h.text(&f.name)
            .text(&format!("{:?} {:?}", f.detail, f.simplify));
        hash_mesh(&mut h, &f.mesh);
        hash_mesh(&mut h, &s.mesh);
    }
    h.finish()
}

/// The cache root: `$XDG_CACHE_HOME/ivg/grids`, else `$HOME/.cache/ivg/grids`;
/// `None` when neither variable is set (then nothing is cached).
pub fn cache_root() -> Option<PathBuf> {
    let base = match std::env::var_os("XDG_CACHE_HOME") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => PathBuf::from(std::env::var_os("HOME").filter(|h| !h.is_empty())?).join(".cache"),
    };
    Some(base.join("ivg").join("grids"))
}

/// The folder of `key` under `root`.
pub fn entry_dir(root: &Path, key: u64) -> PathBuf {
    root.join(format!("{key:016x}"))
}

/// The cached grids of `key`, or `None` when there is no complete entry.
/// An entry that exists but cannot be read is an error (naming the file).
pub fn read(root: &Path, key: u64) -> Result<Option<Vec<BakedGrid>>> {
    let dir = entry_dir(root, key);
    if !dir.is_dir() {
        return Ok(None);
    }
    Ok(Some(ivg_grid::read_grid_folder(
        &dir,
        &SceneStamp::default(),
    )?))
}

/// The surface bakes (`*.surface.exr`) of the entry of `key`, none when
/// there is no entry or it holds none; an unreadable one is an error
/// (naming the file).
pub fn read_surfaces(root: &Path, key: u64) -> Result<Vec<SurfaceBake>> {
    let dir = entry_dir(root, key);
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    Ok(ivg_grid::read_surface_folder(&dir, &SceneStamp::default())?)
}

/// Writes `grids` and `surfaces` as the entry of `key`, replacing nothing:
/// if another viewer finished the same entry first, its copy is kept.
pub fn write(
    root: &Path,
    key: u64,
    grids: &[BakedGrid],
    surfaces: &[SurfaceBake],
) -> Result<PathBuf> {
    write_entry(root, &entry_dir(root, key), |tmp| {
        ivg_grid::write_bake_folder(tmp, grids, surfaces, Precision::F32, &SceneStamp::default())?;
        Ok(())
    })
}

/// Fills a temporary folder with `fill` and renames it to `dir`; an entry
/// that another viewer completed first is kept.
fn write_entry(root: &Path, dir: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<PathBuf> {
    let name = dir
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let tmp = root.join(format!("{name}.tmp.{}", std::process::id()));
    let result = (|| {
        std::fs::create_dir_all(&tmp).map_err(|source| ViewerError::Io {
            path: tmp.clone(),
            source,
        })?;
        fill(&tmp)?;
        match std::fs::rename(&tmp, dir) {
            Ok(()) => Ok(dir.to_path_buf()),
            Err(_) if dir.is_dir() => Ok(dir.to_path_buf()),
            Err(source) => Err(ViewerError::Io {
                path: dir.to_path_buf(),
                source,
            }),
        }
    })();
    if tmp.exists() {
        // Best effort: a leftover temporary folder is never read.
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// The folder of the detail entry `key` under `root`.
pub fn detail_dir(root: &Path, key: u64) -> PathBuf {
    root.join(format!("detail-{key:016x}"))
}

/// Writes the detail entry of `key` (see the module doc).
pub fn write_detail(root: &Path, key: u64, objects: &[DetailStructures]) -> Result<PathBuf> {
    write_entry(root, &detail_dir(root, key), |tmp| {
        ivg_apo::write_detail_folder(tmp, objects)?;
        Ok(())
    })
}

/// The cached detail structures of `objects` under `key`: `None` when there
/// is no complete entry; objects with no file in it get `None` structures.
/// A file that exists but cannot be read is an error naming it.
pub fn read_detail(
    root: &Path,
    key: u64,
    objects: &[&str],
) -> Result<Option<Vec<DetailStructures>>> {
    let dir = detail_dir(root, key);
    if !dir.is_dir() {
        return Ok(None);
    }
    Ok(Some(ivg_apo::read_detail_folder(
        &dir,
        objects.iter().copied(),
    )?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_is_stable_and_changes_with_every_input() {
        let scene = ivg_scene::default_scene();
        let settings = BakeSettings::preview();
        let key = scene_key(&scene, &settings);
        assert_eq!(key, scene_key(&scene.clone(), &settings));

        let mut moved = scene.clone();
        moved.objects[0].mesh.positions[0].x += 1e-3;
        assert_ne!(scene_key(&moved, &settings), key);

        let mut lit = scene.clone();
        lit.lights[0].intensity *= 2.0;
        assert_ne!(scene_key(&lit, &settings), key);

        let mut more = settings;
        more.samples_per_vertex *= 2;
        assert_ne!(scene_key(&scene, &more), key);
    }

    #[test]
    fn detail_key_changes_with_the_params_and_the_scans_only() {
        let full = ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
            statue_triangles: 5_000,
            simplified_triangles: 1_000,
        });
        let (simplified, _) = ivg_scene::simplify::simplify_scene(&full);
        let (apo, atlas) = (ApoParams::standard(), AtlasParams::default());
        let key = detail_key(&full, &simplified, &apo, &atlas);
        assert_eq!(key, detail_key(&full.clone(), &simplified, &apo, &atlas));
        let deeper = ApoParams {
            max_depth: apo.max_depth + 1,
            ..apo
        };
        assert_ne!(detail_key(&full, &simplified, &deeper, &atlas), key);
        let smaller = AtlasParams {
            budget_bytes: atlas.budget_bytes / 2,
            ..atlas
        };
        assert_ne!(detail_key(&full, &simplified, &apo, &smaller), key);
        let statue = full.objects.iter().position(|o| o.detail.apo).unwrap();
        let mut moved = full.clone();
        moved.objects[statue].mesh.positions[0].x += 1e-3;
        assert_ne!(detail_key(&moved, &simplified, &apo, &atlas), key);
        // A wall has no detail: editing it keeps the key (and the cache).
        let wall = full.objects.iter().position(|o| !o.detail.apo).unwrap();
        let mut wall_moved = full.clone();
        wall_moved.objects[wall].mesh.positions[0].x += 1e-3;
        assert_eq!(detail_key(&wall_moved, &simplified, &apo, &atlas), key);
        // Detail keys never collide with grid entries of the same number.
        assert_ne!(detail_dir(Path::new("r"), 7), entry_dir(Path::new("r"), 7));
    }

    #[test]
    fn detail_entries_round_trip_through_apo_and_atlas_files() {
        let full = ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
            statue_triangles: 5_000,
            simplified_triangles: 1_000,
        });
        let (simplified, info) = ivg_scene::simplify::simplify_scene(&full);
        let i = full.objects.iter().position(|o| o.detail.apo).unwrap();
        let error = info
            .iter()
            .find(|s| s.object == full.objects[i].name)
            .unwrap()
            .error;
        let extent = full.objects[i].mesh.bounds().size().max_element();
        let transfer = ivg_apo::Transfer::new(
            &full.objects[i].mesh,
            ivg_apo::TransferParams::from_error(error, extent),
        )
        .unwrap();
        let mesh = &simplified.objects[i].mesh;
        let apo_params = ApoParams {
            max_depth: 5,
            ..ApoParams::preview()
        };
        let (apo, _) = ivg_apo::build_apo(&transfer, mesh, &apo_params).unwrap();
        let atlas_params = AtlasParams {
            budget_bytes: 1 << 18,
            page_size: 128,
            ..AtlasParams::default()
        };
        let (atlas, _) =
            ivg_apo::build_atlas(ivg_apo::NormalSource::Full(&transfer), mesh, &atlas_params)
                .unwrap();
        let objects = vec![
            DetailStructures {
                object: "statue / 1".into(),
                apo: Some(apo),
                atlas: Some(atlas),
            },
            DetailStructures {
                object: "no structures".into(),
                apo: None,
                atlas: None,
            },
        ];
        let root = std::env::temp_dir().join(format!("ivg-detail-cache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let names = ["statue / 1", "no structures"];
        assert!(matches!(read_detail(&root, 9, &names), Ok(None)));
        let dir = write_detail(&root, 9, &objects).unwrap();
        assert_eq!(dir, detail_dir(&root, 9));
        assert_eq!(
            read_detail(&root, 9, &names).ok(),
            Some(Some(objects.clone()))
        );
        // A corrupt file is an error naming it, not a silent fallback.
        let apo_file = ivg_apo::detail_file(&dir, "statue / 1", "apo");
        std::fs::write(&apo_file, b"not an apo").unwrap();
        let e = read_detail(&root, 9, &names).unwrap_err().to_string();
        let file_name = apo_file.file_name().unwrap().to_string_lossy().into_owned();
        assert!(e.contains(&file_name), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn write_then_read_round_trips_and_missing_entries_are_none() {
        let root = std::env::temp_dir().join(format!("ivg-cache-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        assert_eq!(read(&root, 7).unwrap().map(|g| g.len()), None);

        let mut scene = ivg_scene::default_scene();
        // A small bake keeps the test fast: few samples, the scene's own grids.
        let mut settings = BakeSettings::preview();
        settings.samples_per_vertex = 8;
        settings.max_bounces = 1;
        scene.bake.samples_per_vertex = Some(8);
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let baked = ivg_bake::bake_with_progress(&scene, &settings, &|_, _| {}, &cancel).unwrap();
        assert!(!baked.grids.is_empty(), "the default scene asks for grids");

        let dir = write(&root, 7, &baked.grids, &baked.surfaces).unwrap();
        assert_eq!(dir, entry_dir(&root, 7));
        let back = read(&root, 7).unwrap().unwrap();
        assert_eq!(back.len(), baked.grids.len());
        // A grid folder is read in file-name order; grids are matched to
        // objects by name.
        for b in &baked.grids {
            let a = back.iter().find(|a| a.layout.object == b.layout.object);
            assert_eq!(
                a.map(|a| &a.irradiance),
                Some(&b.irradiance),
                "{}",
                b.layout.object
            );
        }
        // No temporary folder is left beside the entry.
        let names: Vec<_> = std::fs::read_dir(&root)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        std::fs::remove_dir_all(&root).unwrap();
    }
}
