//! Attaching surface bakes: matched to objects by name, checked against the
//! mesh each object is drawn with, and drawn instead of any grid
//! ([`crate::surface`]).

use ivg_grid::{Basis, SurfaceBake};
use ivg_scene::EmissiveDirect;

use super::Renderer;
use crate::error::{RenderError, Result};
use crate::surface::GpuSurface;

impl Renderer {
    /// Attaches surface bakes, matched to objects by name, replacing any
    /// attached before (`&[]` removes them). An object with one takes its
    /// indirect light from it instead of its own or a lent grid. A bake
    /// naming no object, a second bake for one object, one whose vertex
    /// count or positions are not those of the mesh drawn (the simplified
    /// one), the `paper` basis, values outside f16 range, or bakes that
    /// disagree with each other or with the attached grids on the emitters'
    /// direct light are a [`RenderError::Surface`] naming the object, and
    /// leave the attached bakes unchanged.
    pub fn set_surfaces(&mut self, surfaces: &[SurfaceBake]) -> Result<()> {
        let device = self.device.clone();
        crate::gpu::checked(&device, "uploading surface bakes", || {
            self.attach_surfaces(surfaces)
        })
    }

    /// Names of the objects drawn from a surface bake, with its basis.
    pub fn surface_objects(&self) -> Vec<(&str, Basis)> {
        self.meshes
            .iter()
            .zip(&self.surfaces)
            .filter_map(|(m, s)| s.as_ref().map(|s| (m.name.as_str(), s.basis)))
            .collect()
    }

    fn attach_surfaces(&mut self, surfaces: &[SurfaceBake]) -> Result<()> {
        let emissive = self.surfaces_emissive(surfaces)?;
        let mut attached: Vec<Option<GpuSurface>> = (0..self.meshes.len()).map(|_| None).collect();
        for s in surfaces {
            let m = self.mesh_of(s)?;
            if attached[m].is_some() {
                return Err(surface_error(
                    s,
                    "more than one surface bake for this object",
                ));
            }
            let positions = &self.meshes[m].positions;
            attached[m] = Some(GpuSurface::upload(&self.device, s, positions)?);
        }
        let changed: Vec<usize> = (0..self.meshes.len())
            .filter(|&m| attached[m].is_some() || self.surfaces[m].is_some())
            .collect();
        self.surfaces = attached;
        for m in changed {
            self.rebuild_inputs(m);
        }
        if emissive != self.surfaces_emissive_direct {
            self.surfaces_emissive_direct = emissive;
            self.set_lights(&self.lights.clone());
        }
        Ok(())
    }

    /// The mesh `bake` names.
    fn mesh_of(&self, bake: &SurfaceBake) -> Result<usize> {
        self.meshes
            .iter()
            .position(|m| m.name == bake.object)
            .ok_or_else(|| {
                let names: Vec<&str> = self.meshes.iter().map(|m| m.name.as_str()).collect();
                surface_error(
                    bake,
                    &format!(
                        "no object of that name in the scene (objects: {})",
                        names.join(", ")
                    ),
                )
            })
    }

    /// What `surfaces` hold of the emitters' direct light (`None` for
    /// none): one answer, and the attached grids' where they have one.
    fn surfaces_emissive(&self, surfaces: &[SurfaceBake]) -> Result<Option<EmissiveDirect>> {
        crate::surface::surfaces_emissive_direct(self.grids_emissive_direct, surfaces)
    }
}

fn surface_error(bake: &SurfaceBake, message: &str) -> RenderError {
    RenderError::Surface {
        object: bake.object.clone(),
        message: message.into(),
    }
}
