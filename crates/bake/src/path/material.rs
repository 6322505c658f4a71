//! What a hit's triangle is made of: each triangle's material and UVs, the
//! textures they read, and the checks that refuse a material or texture the
//! scene does not have.

use glam::{Vec2, Vec3};
use ivg_scene::{Material, Scene};

use super::PathTracer;
use crate::error::{BakeError, Result};
use crate::trace::{Hit, Tracer};

/// Refuses a material whose texture does not exist or whose texels do not
/// match its size.
pub(super) fn check_textures(scene: &Scene) -> Result<()> {
    for m in &scene.materials {
        for (what, t) in [
            ("base colour", m.base_color_texture),
            ("emission", m.emission_texture),
        ] {
            let Some(t) = t else { continue };
            let ok = scene.textures.get(t).is_some_and(|tex| {
                tex.width > 0
                    && tex.height > 0
                    && tex.rgba8.len() as u64 >= 4 * u64::from(tex.width) * u64::from(tex.height)
            });
            if !ok {
                return Err(BakeError::Geometry(format!(
                    "material `{}`: {what} texture {t} does not exist or its texels do not match its size",
                    m.name
                )));
            }
        }
    }
    Ok(())
}

/// The shading data of each of the tracer's triangles, refusing a material
/// index the scene does not have.
pub(super) fn shade_table(scene: &Scene, tracer: &Tracer) -> Result<Vec<TriShade>> {
    let mut shade = Vec::with_capacity(tracer.triangle_count());
    for p in tracer.prims() {
        let object = &scene.objects[p.object as usize];
        let mesh = &object.mesh;
        let material = mesh
            .material_ids
            .get(p.triangle as usize)
            .copied()
            .unwrap_or(0);
        if material as usize >= scene.materials.len() {
            return Err(BakeError::Geometry(format!(
                "object `{}`: triangle {} uses material {material}, but the scene has {}",
                object.name,
                p.triangle,
                scene.materials.len()
            )));
        }
        shade.push(TriShade {
            material,
            object: p.object,
            vertices: mesh.triangles[p.triangle as usize],
        });
    }
    Ok(shade)
}

/// Per-triangle shading data, indexed by global triangle id.
#[derive(Clone, Copy, Debug)]
pub(super) struct TriShade {
    pub(super) material: u32,
    /// Object index and the triangle's vertex indices, for UVs.
    object: u32,
    vertices: [u32; 3],
}

impl PathTracer<'_> {
    /// Whether `hit` is on a lit side: a front face, or either face of a
    /// double-sided material ([`FirstHit`]).
    pub(crate) fn lit_side(&self, hit: &Hit) -> bool {
        hit.front || self.hit_material(hit).double_sided
    }

    pub(super) fn material(&self, g: u32) -> &Material {
        &self.scene.materials[self.shade[g as usize].material as usize]
    }

    /// [`PathTracer::material`] of the hit's triangle, from the hit itself
    /// (the tracer's slots carry it, [`Tracer::set_materials`]): no lookup
    /// by global id, which misses the cache on a large mesh.
    pub(super) fn hit_material(&self, hit: &Hit) -> &Material {
        debug_assert_eq!(hit.material, self.shade[hit.global as usize].material);
        &self.scene.materials[hit.material as usize]
    }

    fn uv(&self, g: u32, bary: Vec2) -> Option<Vec2> {
        let s = &self.shade[g as usize];
        let uvs = self.scene.objects[s.object as usize].mesh.uvs.as_ref()?;
        let [a, b, c] = s
            .vertices
            .map(|i| uvs.get(i as usize).copied().unwrap_or(Vec2::ZERO));
        Some(a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y)
    }

    /// `factor` times `texture` at the hit's UV; the UV is interpolated
    /// only for a texture that exists (most surfaces have none).
    fn textured(&self, factor: Vec3, texture: Option<usize>, g: u32, bary: Vec2) -> Vec3 {
        let Some(tex) = texture.and_then(|t| self.scene.textures.get(t)) else {
            return factor;
        };
        self.uv(g, bary)
            .map_or(factor, |uv| factor * tex.sample(uv).truncate())
    }

    pub(super) fn albedo(&self, hit: &Hit) -> Vec3 {
        let m = self.hit_material(hit);
        self.textured(m.base_color, m.base_color_texture, hit.global, hit.bary)
    }

    pub(super) fn emission(&self, g: u32, bary: Vec2) -> Vec3 {
        let m = self.material(g);
        self.textured(m.emission, m.emission_texture, g, bary)
    }
}
