//! One object's detail structures from start to finish, and the folder
//! they are kept in.
//!
//! [`build_object_detail`] is the one build sequence — the full mesh's BVH
//! for the normal transfer, then the APO and/or the atlas the object asks
//! for (`detail = ["apo", "atlas"]`), over its simplified mesh — used by
//! `ivg detail`, `ivg report` and the viewer, so all three measure and draw
//! the same structures.
//!
//! A detail folder holds `<dir>/<object>.apo` and `<dir>/<object>.atlas`
//! ([`crate::detail_file`]; formats in [`crate::file`]), any subset per
//! object: [`write_detail_folder`] and [`read_detail_folder`] are its only
//! writer and reader.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use ivg_scene::{Mesh, Object};

use crate::atlas::{Atlas, AtlasParams};
use crate::atlas_bake::{AtlasStats, NormalSource, build_atlas_with_progress};
use crate::error::{ApoError, Result};
use crate::file::{detail_file, read_apo, read_atlas, write_apo, write_atlas};
use crate::octree::{Apo, ApoParams, ApoStats, build_apo_with_progress};
use crate::progress::Progress;
use crate::transfer::{Transfer, TransferParams};

/// What one object's detail build produced and what it cost.
pub struct ObjectDetail {
    /// Seconds to build the full mesh's BVH for the normal transfer.
    pub transfer_setup_seconds: f64,
    /// The APO and its statistics, if the object asks for one.
    pub apo: Option<(Apo, ApoStats)>,
    /// The atlas, its statistics and its wall-clock seconds, if asked for.
    pub atlas: Option<(Atlas, AtlasStats, f64)>,
}

/// One object's structures as a detail folder holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct DetailStructures {
    /// The object's name.
    pub object: String,
    /// Its APO, if it has one.
    pub apo: Option<Apo>,
    /// Its atlas, if it has one.
    pub atlas: Option<Atlas>,
}

impl ObjectDetail {
    /// The structures without their statistics, named `object`.
    pub fn into_structures(self, object: &str) -> DetailStructures {
        DetailStructures {
            object: object.to_string(),
            apo: self.apo.map(|(a, _)| a),
            atlas: self.atlas.map(|(a, ..)| a),
        }
    }
}

/// Builds what `object.detail` asks for over `simplified` (the object's
/// simplified mesh; `error` its simplification error in scene units, which
/// sets the transfer's search distance). `progress` hears each stage as
/// `("APO" | "atlas", report)`; `cancel` is checked between stages.
pub fn build_object_detail(
    object: &Object,
    simplified: &Mesh,
    error: f32,
    params: (&ApoParams, &AtlasParams),
    progress: &(dyn Fn(&str, Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<ObjectDetail> {
    let step = |step: &'static str| {
        move |e: ApoError| ApoError::Object {
            object: object.name.clone(),
            step,
            source: Box::new(e),
        }
    };
    let check = || match cancel.load(Ordering::Relaxed) {
        true => Err(ApoError::Cancelled),
        false => Ok(()),
    };
    check()?;
    let extent = object.mesh.bounds().size().max_element();
    let start = Instant::now();
    let transfer = Transfer::new(&object.mesh, TransferParams::from_error(error, extent))
        .map_err(step("full-mesh BVH"))?;
    let transfer_setup_seconds = start.elapsed().as_secs_f64();
    let apo = if object.detail.apo {
        check()?;
        let report = |p: Progress| progress("APO", p);
        Some(
            build_apo_with_progress(&transfer, simplified, params.0, &report)
                .map_err(step("APO"))?,
        )
    } else {
        None
    };
    let atlas = if object.detail.atlas {
        check()?;
        let start = Instant::now();
        let report = |p: Progress| progress("atlas", p);
        let (atlas, stats) =
            build_atlas_with_progress(NormalSource::Full(&transfer), simplified, params.1, &report)
                .map_err(step("atlas"))?;
        Some((atlas, stats, start.elapsed().as_secs_f64()))
    } else {
        None
    };
    check()?;
    Ok(ObjectDetail {
        transfer_setup_seconds,
        apo,
        atlas,
    })
}

/// Writes each object's structures into `dir` (created if missing).
/// Returns each file written with its size in bytes.
pub fn write_detail_folder(
    dir: &Path,
    objects: &[DetailStructures],
) -> Result<Vec<(PathBuf, u64)>> {
    std::fs::create_dir_all(dir).map_err(|e| ApoError::io(dir, e))?;
    let mut written = Vec::new();
    let mut note = |path: PathBuf| {
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        written.push((path, bytes));
    };
    for o in objects {
        if let Some(apo) = &o.apo {
            let path = detail_file(dir, &o.object, "apo");
            write_apo(&path, apo)?;
            note(path);
        }
        if let Some(atlas) = &o.atlas {
            let path = detail_file(dir, &o.object, "atlas");
            write_atlas(&path, atlas)?;
            note(path);
        }
    }
    Ok(written)
}

/// Reads the structures of each of `objects` from `dir`; an object with no
/// file there gets `None` for it. A missing folder, or a file that exists
/// but does not read, is an error naming it.
pub fn read_detail_folder<'a>(
    dir: &Path,
    objects: impl IntoIterator<Item = &'a str>,
) -> Result<Vec<DetailStructures>> {
    if !dir.is_dir() {
        return Err(ApoError::bad_file(
            dir,
            "no such folder (write one with `ivg detail SCENE -o DIR`)",
        ));
    }
    let existing = |object: &str, ext: &str| {
        let path = detail_file(dir, object, ext);
        path.is_file().then_some(path)
    };
    objects
        .into_iter()
        .map(|object| {
            Ok(DetailStructures {
                object: object.to_string(),
                apo: existing(object, "apo").map(|p| read_apo(&p)).transpose()?,
                atlas: existing(object, "atlas")
                    .map(|p| read_atlas(&p))
                    .transpose()?,
            })
        })
        .collect()
}
