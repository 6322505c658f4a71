//! Finished background work onto the GPU: grids, refinement rounds and
//! detail structures attached to the renderers of the scene on screen, and
//! the refinement started once the preview grids are in. The app calls
//! these each frame; they only touch [`Current`] and the GPU state.

use std::path::PathBuf;
use std::sync::Arc;

use egui_wgpu::RenderState;
use ivg_grid::BakedGrid;

use crate::background::DetailOutcome;
use crate::error::{Result, ViewerError};
use crate::paint::ViewportGpu;
use crate::state::{Current, DetailBytes};

/// Runs `f` on the GPU state, `None` before a scene is shown.
pub(crate) fn with_gpu<R>(rs: &RenderState, f: impl FnOnce(&mut ViewportGpu) -> R) -> Option<R> {
    rs.renderer
        .write()
        .callback_resources
        .get_mut::<ViewportGpu>()
        .map(f)
}

/// Starts the refinement of `current`'s grids after its `rounds_done`
/// rounds, when rounds are left and grids are attached.
pub(crate) fn start_refine(
    current: &mut Current,
    cache_root: Option<PathBuf>,
    seconds_per_path: Option<f64>,
) -> Result<()> {
    let scene = &current.scene;
    let Some(grids) = current.grids.clone() else {
        return Ok(());
    };
    if current.refine.is_some()
        || current.refined_to_target
        || current.rounds_done == 0
        || current.rounds_done >= scene.rounds.len()
    {
        return Ok(());
    }
    let plan = crate::progressive::Refinement {
        settings: scene.bake_settings,
        rounds: scene.rounds.clone(),
        key: scene.key,
        cache_root,
        target_error: scene.simplified.bake.target_error.map(f64::from),
        surfaces: scene.cached_surfaces.clone(),
    };
    let job = crate::progressive::RefineJob::start(
        scene.simplified.clone(),
        plan,
        &grids,
        current.rounds_done,
        seconds_per_path,
        Arc::new(crate::progressive::FixedCount),
    )?;
    current.refine = Some(job);
    Ok(())
}

/// Swaps in the refinement rounds finished since the last frame and notes
/// how the refinement ended; `print` (automated runs) writes each round to
/// stdout.
pub(crate) fn collect_rounds(rs: &RenderState, current: &mut Current, print: bool) -> Result<()> {
    let Some(refine) = current.refine.as_mut() else {
        return Ok(());
    };
    let updates = refine.take_rounds();
    let ended = refine.job.poll();
    let of = refine.rounds.len();
    for u in updates {
        let kind = if u.error.from_spread {
            "from the spread of rounds"
        } else {
            "i.i.d. estimate"
        };
        let note = format!(
            "round {} of {of}: {} paths/vertex, estimated error {:.2}% ({kind}), round {:.1} s, {} vertices baked",
            u.rounds,
            u.samples_per_vertex,
            u.error.relative * 100.0,
            u.seconds,
            u.vertices
        );
        if print {
            println!("refined {note}");
        }
        if let Err(e) = &u.cached {
            log::warn!("refined grids not cached: {e}");
        }
        attach_grids(rs, current, u.grids)?;
        if !u.surfaces.is_empty() {
            current.scene.cached_surfaces = u.surfaces;
            attach_surfaces(rs, current)?;
        }
        current.rounds_done = u.rounds;
        current.rounds_swapped += 1;
        current.refine_note = note;
    }
    if let Some(result) = ended {
        current.refine = None;
        match result.and_then(|r| r) {
            Ok(end) => {
                current.refined_to_target =
                    !matches!(end, crate::progressive::RefineEnd::AllRounds { .. });
                current.refine_note += &format!(" — {end}");
            }
            Err(e) if e.is_cancelled() => {
                current.refine_note = format!(
                    "refinement stopped after round {} of {of}",
                    current.rounds_done
                );
            }
            Err(e) => return Err(ViewerError::Refinement(Box::new(e))),
        }
    }
    Ok(())
}

/// Attaches `grids` to every renderer and records them for later ones.
pub(crate) fn attach_grids(
    rs: &RenderState,
    current: &mut Current,
    grids: Vec<BakedGrid>,
) -> Result<()> {
    let grids = Arc::new(grids);
    let result = with_gpu(rs, |gpu| {
        gpu.renderers_mut()
            .try_for_each(|r| r.set_grids(&grids))
            .map_err(ViewerError::from)
    })
    .unwrap_or(Err(ViewerError::NoGpuState));
    if result.is_ok() {
        current.overlay = Some(crate::overlay::GridOverlay::new(grids.clone()));
        current.grids = Some(grids);
    }
    result
}

/// Attaches the cached surface bakes to the simplified renderer (they are
/// per vertex of the simplified meshes, so the full geometry draws its
/// grids); a scene without any attaches nothing.
pub(crate) fn attach_surfaces(rs: &RenderState, current: &Current) -> Result<()> {
    let surfaces = &current.scene.cached_surfaces;
    if surfaces.is_empty() {
        return Ok(());
    }
    with_gpu(rs, |gpu| {
        gpu.simplified
            .set_surfaces(surfaces)
            .map_err(ViewerError::from)
    })
    .unwrap_or(Err(ViewerError::NoGpuState))
}

/// Attaches a finished detail job's structures to the simplified renderer
/// (the one the APO and atlas modes draw), noting what happened; objects
/// the renderer rejects are reported and drawn without detail.
pub(crate) fn attach_detail(
    rs: &RenderState,
    current: &mut Current,
    outcome: DetailOutcome,
    errors: &mut Vec<String>,
) {
    let mut bytes = DetailBytes::default();
    let attached = with_gpu(rs, |gpu| {
        for o in &outcome.objects {
            match gpu
                .simplified
                .set_detail(&o.object, o.apo.as_ref(), o.atlas.as_ref())
            {
                Ok(()) => {
                    bytes.apo += o.apo.as_ref().map_or(0, |a| a.bytes() as u64);
                    bytes.atlas += o.atlas.as_ref().map_or(0, |a| a.bytes() as u64);
                }
                Err(e) => errors.push(format!("detail of `{}`: {e}", o.object)),
            }
        }
    });
    if attached.is_none() {
        errors.push("detail structures arrived with no GPU state".into());
        return;
    }
    errors.extend(outcome.skipped.iter().cloned());
    let source = if outcome.from_cache {
        format!("read from the cache in {:.2} s", outcome.seconds)
    } else {
        let cached = match &outcome.cached {
            Ok(dir) => format!("cached in {}", dir.display()),
            Err(e) => format!("not cached: {e}"),
        };
        format!("built in {:.1} s; {cached}", outcome.seconds)
    };
    current.detail_note = format!("{} object(s) {source}", outcome.objects.len());
    current.detail_bytes = Some(bytes);
}
