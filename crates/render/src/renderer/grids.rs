//! Attaching what the bake and the detail build produced: grids matched to
//! objects by name (and lent to props by the object→grid rule), APOs and
//! atlases per object, and the group-3 bind group each object draws with.

use ivg_grid::{BakedGrid, Basis, GridKind, GridSource, grid_sources};
use ivg_scene::EmissiveDirect;

use super::Renderer;
use crate::detail_pass::{self, DetailMode, ObjectDetail};
use crate::error::{RenderError, Result};
use crate::grid::{CpuGrid, GridTexture};

impl Renderer {
    /// Attaches baked grids, matched to objects by name, replacing any
    /// attached before. Every object whose scene entry asks for a grid must
    /// get exactly one of the kind it asks for; a grid naming no object, an
    /// object without a grid spec, a second grid for one object, the wrong
    /// kind, a missing grid or data that does not fit is a
    /// [`RenderError::Grid`] and leaves the attached grids unchanged.
    /// Grids are drawn in the basis [`Renderer::grid_basis`] names. An object
    /// whose scene entry asks for no grid reads the smallest 3D grid that
    /// encloses it ([`ivg_grid::enclosing_grid`]), if any, instead of no indirect
    /// light; give it a grid in the scene file for one of its own.
    pub fn set_grids(&mut self, grids: &[BakedGrid]) -> Result<()> {
        let device = self.device.clone();
        crate::gpu::checked(&device, "uploading grids", || self.attach_grids(grids))
    }

    /// Sets the reconstruction basis of the grids attached from now on
    /// (`None`, the start: [`Basis::default_for`] each grid — `paper-fit` for
    /// grids baked as version 2, `paper` for grids of version-1 files); attach
    /// the grids again ([`Renderer::set_grids`]) to redraw those already
    /// attached. A basis a grid has no data for makes `set_grids` an error.
    pub fn set_grid_basis(&mut self, basis: Option<Basis>) {
        self.basis = basis;
    }

    /// The basis asked for, if any.
    pub fn grid_basis(&self) -> Option<Basis> {
        self.basis
    }

    /// The bases of the attached grids, by object name.
    pub fn grid_bases(&self) -> Vec<(&str, Basis)> {
        self.meshes
            .iter()
            .zip(&self.grids)
            .filter_map(|(m, g)| g.as_ref().map(|g| (m.name.as_str(), g.basis)))
            .collect()
    }

    fn attach_grids(&mut self, grids: &[BakedGrid]) -> Result<()> {
        let emissive = grids_emissive_direct(grids)?;
        let mut attached: Vec<Option<GridTexture>> = (0..self.meshes.len()).map(|_| None).collect();
        for g in grids {
            let name = &g.layout.object;
            let bad = |message: String| RenderError::Grid {
                object: name.clone(),
                message,
            };
            let Some(m) = self.meshes.iter().position(|m| &m.name == name) else {
                let names: Vec<&str> = self.meshes.iter().map(|m| m.name.as_str()).collect();
                return Err(bad(format!(
                    "no object of that name in the scene (objects: {})",
                    names.join(", ")
                )));
            };
            let kind_name = |k: GridKind| match k {
                GridKind::Volume => "3D",
                GridKind::Planar => "2D",
            };
            match self.grid_specs[m] {
                None => {
                    return Err(bad(
                        "the scene gives this object no grid; set one in the scene file".into(),
                    ));
                }
                Some(k) if k != g.layout.kind => {
                    return Err(bad(format!(
                        "the scene asks for a {} grid, the file holds a {} grid",
                        kind_name(k),
                        kind_name(g.layout.kind)
                    )));
                }
                Some(_) => {}
            }
            if attached[m].is_some() {
                return Err(bad("more than one grid for this object".into()));
            }
            attached[m] = Some(GridTexture::upload(
                &self.device,
                &self.queue,
                &CpuGrid::with_basis(g, self.basis.unwrap_or_else(|| Basis::default_for(g)))?,
            )?);
        }
        if let Some(m) =
            (0..self.meshes.len()).find(|&m| self.grid_specs[m].is_some() && attached[m].is_none())
        {
            return Err(RenderError::Grid {
                object: self.meshes[m].name.clone(),
                message: "the scene asks for a grid and none was given (bake it first?)".into(),
            });
        }
        self.lend_grids(grids, &mut attached);
        self.grids = attached;
        for m in 0..self.meshes.len() {
            self.rebuild_inputs(m);
        }
        if emissive != self.grids_emissive_direct {
            self.grids_emissive_direct = emissive;
            self.set_lights(&self.lights.clone());
        }
        Ok(())
    }

    /// Objects without a grid of their own read the grid the object→grid
    /// rule lends them ([`ivg_grid::assign`]), sharing its texture.
    fn lend_grids(&self, grids: &[BakedGrid], attached: &mut [Option<GridTexture>]) {
        let objects: Vec<(&str, (glam::Vec3, glam::Vec3))> = self
            .meshes
            .iter()
            .zip(&self.object_bounds)
            .map(|(m, b)| (m.name.as_str(), *b))
            .collect();
        for (m, source) in grid_sources(&objects, grids).into_iter().enumerate() {
            if let GridSource::Borrowed(g) = source {
                let owner = objects
                    .iter()
                    .position(|(n, _)| *n == grids[g].layout.object);
                attached[m] = owner.and_then(|o| attached[o].clone()).map(|mut t| {
                    t.bytes = 0;
                    t
                });
            }
        }
    }

    pub(super) fn rebuild_inputs(&mut self, m: usize) {
        let grid = self.grids[m].as_ref().unwrap_or(&self.no_grid);
        self.inputs[m] = detail_pass::inputs_bind_group(
            &self.device,
            &self.inputs_layout,
            &self.meshes[m],
            (grid.entries(), None),
            &self.details[m],
            &self.dummies,
        );
        self.surface_inputs[m] = self.surfaces[m].as_ref().map(|s| {
            detail_pass::inputs_bind_group(
                &self.device,
                self.direct.surface_inputs_layout(&self.device),
                &self.meshes[m],
                (grid.entries(), Some(&s.buffer)),
                &self.details[m],
                &self.dummies,
            )
        });
    }

    /// Gives object `object` (by name) an APO and/or an atlas for frames in
    /// [`DetailMode::Apo`] / [`DetailMode::Atlas`], replacing what it had
    /// (`None, None` removes both). Both must have been built over this
    /// renderer's mesh of the object (the simplified one): an atlas must
    /// cover exactly its triangles and an APO's cube must be the one around
    /// its bounds, else [`RenderError::Detail`]; an unknown name is one too.
    /// On error the object's detail is unchanged. Objects without the
    /// structure a frame asks for are drawn without detail (interpolated
    /// normals, or their material's normal map).
    pub fn set_detail(
        &mut self,
        object: &str,
        apo: Option<&ivg_apo::Apo>,
        atlas: Option<&ivg_apo::Atlas>,
    ) -> Result<()> {
        let (m, detail) = self.upload_detail(object, apo, atlas)?;
        self.details[m] = detail;
        self.rebuild_inputs(m);
        Ok(())
    }

    fn upload_detail(
        &self,
        object: &str,
        apo: Option<&ivg_apo::Apo>,
        atlas: Option<&ivg_apo::Atlas>,
    ) -> Result<(usize, ObjectDetail)> {
        let Some(m) = self.meshes.iter().position(|m| m.name == object) else {
            let names: Vec<&str> = self.meshes.iter().map(|m| m.name.as_str()).collect();
            return Err(RenderError::Detail {
                object: object.to_string(),
                message: format!(
                    "no object of that name in the scene (objects: {})",
                    names.join(", ")
                ),
            });
        };
        let detail = crate::gpu::checked(&self.device, "uploading detail structures", || {
            ObjectDetail::upload(&self.device, &self.queue, &self.meshes[m], apo, atlas)
        })?;
        Ok((m, detail))
    }

    /// Names of the objects that have the structure `mode` draws with.
    pub fn detail_objects(&self, mode: DetailMode) -> Vec<&str> {
        self.meshes
            .iter()
            .zip(&self.details)
            .filter(|(_, d)| d.has(mode))
            .map(|(m, _)| m.name.as_str())
            .collect()
    }

    /// Writes GPU timestamps around every following frame (read with
    /// [`Renderer::gpu_frame`]); false, and nothing changes,
    /// when the device lacks `TIMESTAMP_QUERY`.
    pub(crate) fn enable_gpu_timer(&mut self) -> bool {
        if self.timer.is_none() {
            self.timer = crate::gpu_timer::GpuTimer::new(&self.device);
        }
        self.timer.is_some()
    }
}

/// What the attached `grids` hold of the emitters' direct light (`None`
/// for no grids); grids of different bakes that disagree are an error.
pub(crate) fn grids_emissive_direct(grids: &[BakedGrid]) -> Result<Option<EmissiveDirect>> {
    let Some(first) = grids.first() else {
        return Ok(None);
    };
    match grids
        .iter()
        .find(|g| g.emissive_direct != first.emissive_direct)
    {
        None => Ok(Some(first.emissive_direct)),
        Some(other) => Err(RenderError::Grid {
            object: other.layout.object.clone(),
            message: format!(
                "its emissive direct light is {} but `{}`'s is {}: grids of one bake agree",
                other.emissive_direct, first.layout.object, first.emissive_direct
            ),
        }),
    }
}
