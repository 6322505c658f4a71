//! Surface bakes on the GPU: an object's indirect light as per-vertex
//! coefficients of its simplified mesh ([`ivg_grid::SurfaceBake`]), drawn
//! instead of a grid.
//!
//! Data layout (v1): one storage buffer per object, `S = slabs(basis)` slabs
//! of four coefficients per vertex (ambient cube 5, SH L1 3, SH L2 and
//! paper-fit 7), each slab two words of two f16 (coefficient `4s + 2j` in
//! the low half of word `2s + j`), so vertex `v`'s slab `s` is words
//! `2(S·v + s)` and `2(S·v + s) + 1`; padding coefficients are zero. It is
//! bound at group 3, binding 17 (vertex stage), in the group-3 layout of
//! surface-baked objects only.
//!
//! Why this design: the vertex stage reads its vertex's slabs through
//! `vertex_index` (as vertex colours are read) and passes them as seven
//! `vec4` varyings, so the rasteriser interpolates them across the triangle
//! — perspective-correct, which is exactly the barycentric mix
//! `u·C_a + v·C_b + w·C_c` of [`ivg_grid::SurfaceBake::irradiance_at`] — and
//! the fragment stage reconstructs once at its shading normal (the APO or
//! atlas normal where it has one) with `basis.wgsl`, as grid lookups do.
//! Seven locations plus the direct pass's eight are 15 of wgpu's 16 default
//! inter-stage locations; the paper's basis (54 coefficients) does not fit
//! and is refused. A scene without surface bakes has no binding 17, no
//! second layout and no surface variant: nothing of this runs or is bound.
//! f16 halves the bytes, as grids do (the bake's noise is far above f16's
//! 2⁻¹¹ rounding).

use glam::Vec3;
use half::f16;
use ivg_grid::{Basis, SurfaceBake};
use ivg_scene::EmissiveDirect;
use wgpu::util::DeviceExt;

use crate::error::{RenderError, Result};
use crate::grid::slabs;

/// The group-3 binding of the surface coefficients.
pub(crate) const SURFACE_BINDING: u32 = 17;

/// An object's surface bake on the GPU.
#[derive(Clone, Debug)]
pub(crate) struct GpuSurface {
    /// The packed coefficients (module doc).
    pub buffer: wgpu::Buffer,
    /// Their basis.
    pub basis: Basis,
    /// Bytes of GPU memory.
    pub bytes: u64,
}

impl GpuSurface {
    /// Checks `bake` against the mesh the renderer draws (`positions` in the
    /// scene frame, vertex order of its vertex buffer) and uploads it.
    pub fn upload(device: &wgpu::Device, bake: &SurfaceBake, positions: &[Vec3]) -> Result<Self> {
        let words = pack(bake, positions)?;
        let bytes = 4 * words.len() as u64;
        let max = device.limits().max_storage_buffer_binding_size;
        if bytes > max {
            return Err(bad(
                bake,
                format!(
                    "{bytes} bytes of coefficients: more than this device's {max}-byte storage binding"
                ),
            ));
        }
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{} surface", bake.object)),
            contents: bytemuck::cast_slice(&words),
            usage: wgpu::BufferUsages::STORAGE,
        });
        Ok(GpuSurface {
            buffer,
            basis: bake.basis,
            bytes,
        })
    }
}

fn bad(bake: &SurfaceBake, message: String) -> RenderError {
    RenderError::Surface {
        object: bake.object.clone(),
        message,
    }
}

/// How far a bake's vertex may lie from the drawn one: 10⁻⁵ of the mesh's
/// bounding diagonal (the file stores positions as f32), at least 10⁻⁶.
pub(crate) fn position_tolerance(positions: &[Vec3]) -> f32 {
    let (lo, hi) = positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
    (1e-5 * lo.distance(hi)).max(1e-6)
}

/// Why `bake` cannot be drawn on the mesh of `positions`, if it cannot.
fn check(bake: &SurfaceBake, positions: &[Vec3]) -> Result<()> {
    bake.check(std::path::Path::new(&bake.object))
        .map_err(|e| bad(bake, e.to_string()))?;
    if bake.basis == Basis::Paper {
        return Err(bad(
            bake,
            "basis paper: its 54 coefficients per vertex do not fit the renderer's \
             inter-stage varyings; bake in paper-fit, sh-l2, sh-l1 or ambient-cube"
                .into(),
        ));
    }
    if bake.vertex_count() != positions.len() {
        return Err(bad(
            bake,
            format!(
                "{} vertices in the surface bake, {} in the mesh drawn \
                 (baked on another mesh or another simplification target?)",
                bake.vertex_count(),
                positions.len()
            ),
        ));
    }
    let tolerance = position_tolerance(positions);
    if !bake.matches_mesh(positions, tolerance) {
        let v = (0..positions.len())
            .find(|&v| positions[v].distance(bake.positions[v]) > tolerance)
            .unwrap_or(0);
        return Err(bad(
            bake,
            format!(
                "vertex {v} lies at {} in the surface bake and at {} in the mesh drawn \
                 (more than {tolerance:.2e} apart): baked on another mesh?",
                bake.positions[v], positions[v]
            ),
        ));
    }
    Ok(())
}

/// `bake`'s coefficients as the buffer holds them (module doc), after
/// [`check`]; a value outside f16 range is an error.
pub(crate) fn pack(bake: &SurfaceBake, positions: &[Vec3]) -> Result<Vec<u32>> {
    check(bake, positions)?;
    let k = bake.stride();
    let per_vertex = 4 * slabs(bake.basis) as usize;
    let max = f16::MAX.to_f32();
    let mut halves = vec![0u16; per_vertex * bake.vertex_count()];
    for v in 0..bake.vertex_count() {
        for (i, &x) in bake.vertex(v).iter().enumerate() {
            if x.abs() > max {
                return Err(bad(
                    bake,
                    format!(
                        "vertex {v} coefficient {i} is {x}: expected a value within f16 range (±{max})"
                    ),
                ));
            }
            halves[v * per_vertex + i] = f16::from_f32(x).to_bits();
        }
        debug_assert!(k <= per_vertex);
    }
    Ok(halves
        .chunks_exact(2)
        .map(|h| u32::from(h[0]) | (u32::from(h[1]) << 16))
        .collect())
}

/// What `surfaces` hold of the emitters' direct light (`None` for none):
/// one answer, and `grids`' (the attached grids') where they have one;
/// else a [`RenderError::Surface`] naming the bake that disagrees.
pub(crate) fn surfaces_emissive_direct(
    grids: Option<EmissiveDirect>,
    surfaces: &[SurfaceBake],
) -> Result<Option<EmissiveDirect>> {
    let Some(first) = surfaces.first() else {
        return Ok(None);
    };
    let (want, whose) = match grids {
        Some(g) => (g, "the attached grids'".to_string()),
        None => (first.emissive_direct, format!("`{}`'s", first.object)),
    };
    match surfaces.iter().find(|s| s.emissive_direct != want) {
        None => Ok(Some(want)),
        Some(other) => Err(bad(
            other,
            format!(
                "its emissive direct light is {} but {whose} is {want}: \
                 surface bakes and grids of one bake agree",
                other.emissive_direct
            ),
        )),
    }
}

/// The group-3 layout entry of binding 17.
pub(crate) fn surface_layout_entry() -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: SURFACE_BINDING,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(8),
        },
        count: None,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use ivg_grid::VertexState;
    use ivg_scene::EmissiveDirect;

    use super::*;

    fn bake(basis: Basis, n: usize) -> SurfaceBake {
        let k = basis.coefficients_per_vertex();
        SurfaceBake {
            object: "statue".into(),
            basis,
            positions: (0..n).map(|v| Vec3::new(v as f32, 0.0, 0.0)).collect(),
            coefficients: (0..n * k).map(|i| i as f32 * 0.25).collect(),
            std_error: vec![0.0; n],
            state: vec![VertexState::Valid; n],
            triangles: 1,
            points: 1,
            paths_per_point: 1,
            emissive_direct: EmissiveDirect::PerFrame,
        }
    }

    #[test]
    fn coefficients_pack_as_f16_pairs_slab_by_slab() {
        let b = bake(Basis::ShL1, 2);
        let words = pack(&b, &b.positions.clone()).unwrap();
        // 12 coefficients: 3 slabs, 6 words per vertex.
        assert_eq!(words.len(), 12);
        let half = |w: u32, hi: bool| f16::from_bits((w >> if hi { 16 } else { 0 }) as u16);
        // Vertex 1, coefficient 5 (slab 1, second word, high half) = (12 + 5)/4.
        assert_eq!(half(words[6 + 2], true).to_f32(), 17.0 * 0.25);
        assert_eq!(half(words[0], false).to_f32(), 0.0);
        let b = bake(Basis::PaperFit, 1);
        let words = pack(&b, &b.positions.clone()).unwrap();
        assert_eq!(words.len(), 14);
        assert_eq!(half(words[13], true).to_f32(), 0.0, "coefficient 27 pads");
        assert_eq!(half(words[13], false).to_f32(), 26.0 * 0.25);
    }

    #[test]
    fn bakes_of_another_mesh_or_basis_are_refused_naming_the_object() {
        let b = bake(Basis::ShL2, 3);
        let mut moved = b.positions.clone();
        let e = pack(&b, &moved[..2]).unwrap_err().to_string();
        assert!(e.contains("statue") && e.contains("3 vertices"), "{e}");
        moved[2].y += 0.01;
        let e = pack(&b, &moved).unwrap_err().to_string();
        assert!(e.contains("statue") && e.contains("vertex 2"), "{e}");
        let paper = bake(Basis::Paper, 3);
        let e = pack(&paper, &paper.positions.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("paper"), "{e}");
        let mut huge = b.clone();
        huge.coefficients[4] = 1e6;
        let e = pack(&huge, &b.positions).unwrap_err().to_string();
        assert!(e.contains("f16 range"), "{e}");
    }
}
