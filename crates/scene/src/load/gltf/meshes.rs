//! Mesh primitives as placed [`Mesh`]es: the memory budget checked from the
//! declared counts before anything is read, attributes read, strips and fans
//! turned into triangle lists, positions placed in f64 and recentred.

use ::gltf::accessor::Dimensions;
use ::gltf::mesh::{Mode, Semantic};
use glam::{DMat4, DVec3, Vec2, Vec3, Vec4};

use crate::error::{Result, SceneError};
use crate::material::Material;
use crate::mesh::{Mesh, recentre};

use super::Loader;
use super::accessors::Ctx;

/// What one placement of primitive `p` occupies while loading, from its
/// accessors' declared counts.
fn primitive_bytes(p: &::gltf::Primitive<'_>) -> u64 {
    /// f64 world position, f32 copy, normal, UV, colour, tangent.
    const VERTEX_BYTES: u64 = 24 + 12 + 12 + 8 + 12 + 16;
    /// Indices as read, the triangle, its material id.
    const INDEX_BYTES: u64 = 4 + 4 + 4;
    let vertices = p.get(&Semantic::Positions).map_or(0, |a| a.count() as u64);
    let indices = p.indices().map_or(vertices, |a| a.count() as u64);
    vertices
        .saturating_mul(VERTEX_BYTES)
        .saturating_add(indices.saturating_mul(INDEX_BYTES))
}

impl Loader<'_> {
    pub(super) fn mesh(&mut self, mesh: &::gltf::Mesh<'_>, world: DMat4) -> Result<()> {
        let mesh_name = mesh
            .name()
            .map_or_else(|| format!("mesh {}", mesh.index()), str::to_string);
        let several = mesh.primitives().len() > 1;
        for p in mesh.primitives() {
            let prim = format!("mesh `{mesh_name}` primitive {}", p.index());
            let name = if several {
                format!("{mesh_name} primitive {}", p.index())
            } else {
                mesh_name.clone()
            };
            if let Some(reason) = self.missing_buffer(&p) {
                self.warn(format!("{prim}: skipped: {reason}"));
                continue;
            }
            self.reserve(&p, &prim)?;
            if let Some(m) = self.primitive(&p, &prim, name, world)? {
                self.asset.meshes.push(m);
            }
        }
        Ok(())
    }

    /// Adds what one placement of primitive `p` will occupy, from its
    /// accessors' declared counts, to the running total of the file and
    /// refuses it over the memory budget, before any of it is read. Each
    /// node instancing a mesh copies it, so a small mesh placed by 20 000
    /// nodes is counted 20 000 times.
    fn reserve(&mut self, p: &::gltf::Primitive<'_>, prim: &str) -> Result<()> {
        let bytes = primitive_bytes(p);
        self.declared_bytes = self.declared_bytes.saturating_add(bytes);
        let placed = self.asset.meshes.len() + 1;
        self.room.check(
            self.path,
            prim,
            &format!("the {placed} primitive placements so far (instances counted each time)"),
            self.declared_bytes,
        )
    }

    /// Refuses the file before any mesh is read when its placements, every
    /// instanced copy counted ([`Loader::mesh_placements`]), would not fit
    /// the memory budget: a small mesh placed by 20 000 nodes is refused
    /// with nothing allocated for it.
    pub(super) fn check_placements(&self) -> Result<()> {
        let uses = self.mesh_placements();
        let mut total: u64 = 0;
        let mut placed: u64 = 0;
        for (mesh, &n) in self.doc.meshes().zip(&uses) {
            let each: u64 = mesh.primitives().map(|p| primitive_bytes(&p)).sum();
            total = total.saturating_add(each.saturating_mul(n));
            placed += n;
        }
        self.room.check(
            self.path,
            "nodes",
            &format!("{placed} mesh placements (instances counted each time)"),
            total,
        )
    }

    /// Why a buffer that the primitive's accessors read is unavailable, if one is.
    fn missing_buffer(&self, p: &::gltf::Primitive<'_>) -> Option<String> {
        let accessors = p.attributes().map(|(_, a)| a).chain(p.indices());
        accessors
            .filter_map(|a| a.view())
            .find_map(|v| self.unavailable.get(v.buffer().index()).cloned().flatten())
    }

    /// One primitive as a mesh placed by `world` (`None`, with a warning,
    /// when it holds no triangles ivg can use).
    fn primitive(
        &mut self,
        p: &::gltf::Primitive<'_>,
        prim: &str,
        name: String,
        world: DMat4,
    ) -> Result<Option<Mesh>> {
        let mode = p.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.warn(format!("{prim}: mode {mode:?} is not triangles; skipped"));
            return Ok(None);
        }
        let Some(pos_acc) = p.get(&Semantic::Positions) else {
            self.warn(format!("{prim}: no POSITION attribute; skipped"));
            return Ok(None);
        };
        let ctx = |what| Ctx { prim, what };
        let positions = self.floats(&pos_acc, Dimensions::Vec3, &ctx("POSITION"))?;
        let n = positions.len() / 3;
        if u32::try_from(n).is_err() {
            return Err(SceneError::parse(
                self.path,
                prim,
                format!("{n} vertices exceed the 2³² ivg indexes"),
            ));
        }
        let VertexAttributes {
            normals,
            uvs,
            tangents,
            colors,
        } = self.vertex_attributes(p, prim)?;
        let indices = match p.indices() {
            Some(a) => self.indices(&a, &ctx("indices"))?,
            None => (0..n as u32).collect(),
        };
        let triangles = self.assemble(&indices, mode, prim);
        if triangles.is_empty() {
            self.warn(format!("{prim}: no triangles; skipped"));
            return Ok(None);
        }
        let material = match p.material().index() {
            Some(i) => i as u32,
            None => self.default_material(),
        };

        let mut mesh = Mesh {
            name,
            normals,
            uvs,
            tangents,
            colors,
            material_ids: vec![material; triangles.len()],
            triangles,
            ..Mesh::default()
        };
        place(&mut mesh, &positions, world);
        self.finish_primitive(mesh, prim).map(Some)
    }

    /// The primitive's optional attributes: normals, first UV set, tangents
    /// (handedness ±1) and first colour set (clamped to [0, 1]).
    fn vertex_attributes(&self, p: &::gltf::Primitive<'_>, prim: &str) -> Result<VertexAttributes> {
        let ctx = |what| Ctx { prim, what };
        let normals = match p.get(&Semantic::Normals) {
            Some(a) => vec3s(&self.floats(&a, Dimensions::Vec3, &ctx("NORMAL"))?),
            None => Vec::new(),
        };
        let uvs = match p.get(&Semantic::TexCoords(0)) {
            Some(a) => Some(
                self.floats(&a, Dimensions::Vec2, &ctx("TEXCOORD_0"))?
                    .chunks_exact(2)
                    .map(|c| Vec2::new(c[0], c[1]))
                    .collect::<Vec<_>>(),
            ),
            None => None,
        };
        let tangents = match p.get(&Semantic::Tangents) {
            Some(a) => Some(
                self.floats(&a, Dimensions::Vec4, &ctx("TANGENT"))?
                    .chunks_exact(4)
                    .map(|c| {
                        // Handedness must be ±1; anything else (NaN too) → +1.
                        let w = if c[3] < 0.0 { -1.0 } else { 1.0 };
                        Vec4::new(c[0], c[1], c[2], w)
                    })
                    .collect::<Vec<_>>(),
            ),
            None => None,
        };
        let colors = match p.get(&Semantic::Colors(0)) {
            Some(a) => {
                let dims = a.dimensions();
                let flat = if dims == Dimensions::Vec4 {
                    self.floats(&a, Dimensions::Vec4, &ctx("COLOR_0"))?
                } else {
                    self.floats(&a, Dimensions::Vec3, &ctx("COLOR_0"))?
                };
                let k = dims.multiplicity();
                // Linear RGB already (glTF §3.7.2.1); alpha is not used.
                Some(
                    flat.chunks_exact(k)
                        .map(|c| Vec3::new(c[0], c[1], c[2]).clamp(Vec3::ZERO, Vec3::ONE))
                        .collect::<Vec<_>>(),
                )
            }
            None => None,
        };
        Ok(VertexAttributes {
            normals,
            uvs,
            tangents,
            colors,
        })
    }

    /// [`Mesh::finish`], its errors named after the primitive and its repairs
    /// added to the file's.
    fn finish_primitive(&mut self, mesh: Mesh, prim: &str) -> Result<Mesh> {
        let (mesh, repairs) = mesh.finish(self.path).map_err(|e| match e {
            SceneError::Parse {
                path,
                element,
                message,
            } => SceneError::Parse {
                path,
                element: if element.starts_with("mesh `") {
                    prim.to_string()
                } else {
                    format!("{prim}, {element}")
                },
                message,
            },
            other => other,
        })?;
        self.repairs.zero_area_triangles += repairs.zero_area_triangles;
        self.repairs.replaced_normals += repairs.replaced_normals;
        self.repairs.computed_normals |= repairs.computed_normals;
        Ok(mesh)
    }

    /// Triangle lists from a primitive's indices, per the glTF specification
    /// (§3.7.2.1): strips alternate winding, fans pivot on the first vertex.
    fn assemble(&mut self, idx: &[u32], mode: Mode, prim: &str) -> Vec<[u32; 3]> {
        match mode {
            Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
                .map(|i| {
                    let odd = i % 2;
                    [idx[i], idx[i + 1 + odd], idx[i + 2 - odd]]
                })
                .collect(),
            Mode::TriangleFan => (0..idx.len().saturating_sub(2))
                .map(|i| [idx[i + 1], idx[i + 2], idx[0]])
                .collect(),
            _ => {
                if !idx.len().is_multiple_of(3) {
                    self.warn(format!(
                        "{prim}: {} indices is not a multiple of 3; the last {} ignored",
                        idx.len(),
                        idx.len() % 3
                    ));
                }
                idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
            }
        }
    }

    fn default_material(&mut self) -> u32 {
        *self.default_material.get_or_insert_with(|| {
            self.asset.materials.push(Material::default());
            (self.asset.materials.len() - 1) as u32
        })
    }
}

/// A primitive's optional per-vertex attributes (empty or `None` when absent).
struct VertexAttributes {
    normals: Vec<Vec3>,
    uvs: Option<Vec<Vec2>>,
    tangents: Option<Vec<Vec4>>,
    colors: Option<Vec<Vec3>>,
}

/// Places `mesh` (normals, tangents and winding set, positions still empty)
/// by `world`: normals, tangents and winding through the linear part (it
/// touches nothing else yet), the flat `positions` in f64 so far-away node
/// translations keep their precision through recentring.
fn place(mesh: &mut Mesh, positions: &[f32], world: DMat4) {
    if world != DMat4::IDENTITY {
        let mut linear = world;
        linear.w_axis = glam::DVec4::W;
        mesh.transform(linear.as_mat4());
    }
    let world_positions: Vec<DVec3> = positions
        .chunks_exact(3)
        .map(|c| world.transform_point3(DVec3::new(c[0].into(), c[1].into(), c[2].into())))
        .collect();
    let (local, origin) = recentre(&world_positions);
    mesh.positions = local;
    mesh.origin = origin;
}

fn vec3s(flat: &[f32]) -> Vec<Vec3> {
    flat.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use std::collections::HashSet;
    use std::path::Path;

    use super::*;
    use crate::mesh::Repairs;
    use crate::scene::Asset;

    #[test]
    fn strips_and_fans() {
        let mut l = Loader {
            path: Path::new("t.gltf"),
            base: Path::new("."),
            doc: &::gltf::Gltf::from_slice(br#"{"asset":{"version":"2.0"}}"#)
                .unwrap()
                .document,
            buffers: &[],
            unavailable: &[],
            asset: Asset::default(),
            default_material: None,
            repairs: Repairs::default(),
            warned: HashSet::new(),
            declared_bytes: 0,
            room: crate::budget::Room::now(),
        };
        let strip = l.assemble(&[0, 1, 2, 3, 4], Mode::TriangleStrip, "p");
        assert_eq!(strip, vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        let fan = l.assemble(&[0, 1, 2, 3], Mode::TriangleFan, "p");
        assert_eq!(fan, vec![[1, 2, 0], [2, 3, 0]]);
        let list = l.assemble(&[0, 1, 2, 3], Mode::Triangles, "p");
        assert_eq!(list, vec![[0, 1, 2]]);
        assert_eq!(l.asset.warnings.len(), 1);
    }
}
