//! Meshes as binary glTF 2.0 with `EXT_meshopt_compression` and
//! `KHR_mesh_quantization`, so that any glTF viewer with a meshopt decoder
//! (three.js, Babylon.js, gltf-transform, Blender's importer) opens them.
//!
//! One file per object: one mesh with one primitive per material, in the
//! order of the scene's material ids (the renderer's draws), all sharing
//! one set of vertex attributes:
//!
//! ```text
//! POSITION    VEC3  u16 (not normalised), stride 8   p = q · scale + translation
//!                                                     (the node's scale and translation)
//! NORMAL      VEC3  i16 normalised,       stride 8   n = max(q / 32767, −1)
//! TEXCOORD_0  VEC2  f32,                  stride 8   (only when the mesh has UVs)
//! TANGENT     VEC4  i16 normalised,       stride 8   (only for normal-mapped objects)
//! COLOR_0     VEC4  u16 normalised,       stride 8   (only for meshes with vertex colours)
//! indices     u32, one TRIANGLES stream for all primitives
//! ```
//!
//! Each attribute and the index stream is one buffer view compressed with
//! meshopt's codecs (vertex codec version 0, which the extension requires;
//! index codec version 1) into the GLB's binary chunk, with the extension's
//! fallback buffer left without data. Triangles are reordered for the
//! vertex cache within each primitive and vertices for fetch, and the index
//! codec may rotate a triangle's corners; [`EncodedMesh::decoded`] is the
//! mesh exactly as a decoder gets it back (decoded here with meshopt's own
//! decoder, dequantised with f32 arithmetic), and [`EncodedMesh::origin`]
//! maps each of its triangles to the source triangle and rotation, so that
//! what is keyed by triangle (the atlas) follows, and
//! [`EncodedMesh::vertex_origin`] each of its vertices to the source vertex,
//! so that what is keyed by vertex (a surface bake) follows. The vertex
//! codec keeps the order it is given; vertices no triangle uses are
//! dropped.
//!
//! Why 16 bits: a 5 m room quantised to 16 bits has a step of 0.08 mm, and
//! a normal to 15 bits an angle step of 0.002°, far below what a frame
//! shows; 8-bit normals (0.45°) were visible as banding in the specular-free
//! but strongly directional grid light.

use std::collections::HashMap;

use glam::{Vec2, Vec3, Vec4};
use ivg_scene::{Material, Mesh};
use serde_json::{Value, json};

use crate::error::{PublishError, Result};

/// A mesh as a GLB file, and what a decoder gets back from it.
#[derive(Clone, Debug)]
pub struct EncodedMesh {
    /// The `.glb` bytes.
    pub glb: Vec<u8>,
    /// The mesh as decoded: the same triangles (reordered, corners rotated),
    /// positions and normals within one quantisation step.
    pub decoded: Mesh,
    /// Per decoded triangle: the source triangle and by how many corners
    /// it is rotated (decoded corner `c` is source corner `(c + r) % 3`).
    pub origin: Vec<(u32, u8)>,
    /// Per decoded vertex: the source vertex it is (the fetch reorder).
    pub vertex_origin: Vec<u32>,
    /// `[translation, scale]` of the position dequantisation (the node's).
    pub dequantize: [Vec3; 2],
}

/// Encodes `mesh` (its `material_ids` index `materials`) with tangents
/// when `tangents` is given (one per vertex).
pub fn encode(
    mesh: &Mesh,
    materials: &[Material],
    tangents: Option<&[Vec4]>,
) -> Result<EncodedMesh> {
    let bad = |message: String| PublishError::Mesh {
        object: mesh.name.clone(),
        message,
    };
    let vertex_count = mesh.positions.len();
    if mesh.triangles.is_empty() || vertex_count == 0 {
        return Err(bad("no triangles".into()));
    }
    if mesh.normals.len() != vertex_count || mesh.material_ids.len() != mesh.triangles.len() {
        return Err(bad(
            "normals or material ids do not match the vertices".into()
        ));
    }
    if let Some(t) = tangents
        && t.len() != vertex_count
    {
        return Err(bad(format!(
            "{} tangents for {vertex_count} vertices",
            t.len()
        )));
    }
    // Triangles by material (a counting sort, as the renderer's draws), then
    // each run ordered for the vertex cache.
    let mut order: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    order.sort_by_key(|&t| mesh.material_ids[t as usize]);
    let mut runs: Vec<(u32, std::ops::Range<usize>)> = Vec::new();
    for (slot, &t) in order.iter().enumerate() {
        let m = mesh.material_ids[t as usize];
        match runs.last_mut() {
            Some((last, range)) if *last == m => range.end = slot + 1,
            _ => runs.push((m, slot..slot + 1)),
        }
    }
    let mut indices: Vec<u32> = Vec::with_capacity(order.len() * 3);
    for (_, range) in &runs {
        let run: Vec<u32> = order[range.clone()]
            .iter()
            .flat_map(|&t| mesh.triangles[t as usize])
            .collect();
        indices.extend(meshopt::optimize_vertex_cache(&run, vertex_count));
    }
    let remap = meshopt::optimize_vertex_fetch_remap(&indices, vertex_count);
    let used = remap.iter().filter(|&&r| r != u32::MAX).count();
    let mut inverse = vec![0u32; used];
    for (old, &new) in remap.iter().enumerate() {
        if new != u32::MAX {
            inverse[new as usize] = old as u32;
        }
    }
    for i in &mut indices {
        *i = remap[*i as usize];
    }
    let source = |new: usize| inverse[new] as usize;

    // Quantisation.
    let (lo, hi) = inverse.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &v| {
            let p = mesh.positions[v as usize];
            (lo.min(p), hi.max(p))
        },
    );
    if !lo.is_finite() || !hi.is_finite() {
        return Err(bad("positions are not finite".into()));
    }
    let scale = ((hi - lo) / 65535.0).max(Vec3::splat(f32::MIN_POSITIVE));
    let quantize_position = |p: Vec3| {
        let q = ((p - lo) / scale)
            .round()
            .clamp(Vec3::ZERO, Vec3::splat(65535.0));
        [q.x as u16, q.y as u16, q.z as u16, 0u16]
    };
    let snorm = |v: f32| meshopt::quantize_snorm(v, 16) as i16;
    let positions: Vec<[u16; 4]> = (0..used)
        .map(|v| quantize_position(mesh.positions[source(v)]))
        .collect();
    let normals: Vec<[i16; 4]> = (0..used)
        .map(|v| {
            let n = mesh.normals[source(v)];
            [snorm(n.x), snorm(n.y), snorm(n.z), 0]
        })
        .collect();
    let uvs: Option<Vec<[f32; 2]>> = mesh
        .uvs
        .as_ref()
        .filter(|u| u.len() == vertex_count)
        .map(|u| (0..used).map(|v| u[source(v)].to_array()).collect());
    let tangent_data: Option<Vec<[i16; 4]>> = tangents.map(|t| {
        (0..used)
            .map(|v| {
                let t = t[source(v)];
                [snorm(t.x), snorm(t.y), snorm(t.z), snorm(t.w.signum())]
            })
            .collect()
    });
    let colors: Option<Vec<[u16; 4]>> = mesh
        .colors
        .as_ref()
        .filter(|c| c.len() == vertex_count)
        .map(|c| {
            (0..used)
                .map(|v| {
                    let c = c[source(v)];
                    let u = |x: f32| meshopt::quantize_unorm(x, 16) as u16;
                    [u(c.x), u(c.y), u(c.z), 65535]
                })
                .collect()
        });

    let mut writer = Writer::default();
    let position_view = writer.vertex_view(&positions)?;
    let normal_view = writer.vertex_view(&normals)?;
    let uv_view = uvs.as_deref().map(|u| writer.vertex_view(u)).transpose()?;
    let tangent_view = tangent_data
        .as_deref()
        .map(|t| writer.vertex_view(t))
        .transpose()?;
    let color_view = colors
        .as_deref()
        .map(|c| writer.vertex_view(c))
        .transpose()?;
    let index_view = writer.index_view(&indices, used)?;

    let mut accessors = vec![
        json!({"bufferView": position_view, "componentType": 5123, "count": used, "type": "VEC3",
               "min": [0, 0, 0], "max": quantize_max(&positions)}),
        json!({"bufferView": normal_view, "componentType": 5122, "normalized": true, "count": used, "type": "VEC3"}),
    ];
    let mut attributes = serde_json::Map::new();
    attributes.insert("POSITION".into(), json!(0));
    attributes.insert("NORMAL".into(), json!(1));
    let mut add = |name: &str, accessor: Value, accessors: &mut Vec<Value>| {
        accessors.push(accessor);
        attributes.insert(name.into(), json!(accessors.len() - 1));
    };
    if let Some(v) = uv_view {
        add(
            "TEXCOORD_0",
            json!({"bufferView": v, "componentType": 5126, "count": used, "type": "VEC2"}),
            &mut accessors,
        );
    }
    if let Some(v) = tangent_view {
        add(
            "TANGENT",
            json!({"bufferView": v, "componentType": 5122, "normalized": true, "count": used, "type": "VEC4"}),
            &mut accessors,
        );
    }
    if let Some(v) = color_view {
        add(
            "COLOR_0",
            json!({"bufferView": v, "componentType": 5123, "normalized": true, "count": used, "type": "VEC4"}),
            &mut accessors,
        );
    }
    let mut primitives = Vec::new();
    let mut used_materials: Vec<u32> = Vec::new();
    for (m, range) in &runs {
        accessors.push(
            json!({"bufferView": index_view, "byteOffset": range.start * 12,
            "componentType": 5125, "count": range.len() * 3, "type": "SCALAR"}),
        );
        used_materials.push(*m);
        primitives.push(
            json!({"attributes": attributes, "indices": accessors.len() - 1,
            "material": used_materials.len() - 1, "mode": 4}),
        );
    }
    let gltf_materials: Vec<Value> = used_materials
        .iter()
        .map(|&m| material_json(materials.get(m as usize)))
        .collect();
    let (bin, fallback_length, views) = writer.finish();
    let document = json!({
        "asset": {"version": "2.0", "generator": "ivg publish"},
        "extensionsUsed": ["EXT_meshopt_compression", "KHR_mesh_quantization"],
        "extensionsRequired": ["EXT_meshopt_compression", "KHR_mesh_quantization"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": mesh.name, "mesh": 0, "translation": lo.to_array(), "scale": scale.to_array()}],
        "meshes": [{"name": mesh.name, "primitives": primitives}],
        "materials": gltf_materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [
            {"byteLength": bin.len()},
            {"byteLength": fallback_length, "extensions": {"EXT_meshopt_compression": {"fallback": true}}}
        ],
    });
    let glb = glb_bytes(&document, &bin)?;

    // Decode what was written, as a browser does.
    let decoded_positions: Vec<[u16; 4]> = writer_decode(&bin, &document, 0, used, &mesh.name)?;
    let decoded_normals: Vec<[i16; 4]> = writer_decode(&bin, &document, 1, used, &mesh.name)?;
    let decoded_indices: Vec<u32> = {
        let view = &document["bufferViews"][index_view]["extensions"]["EXT_meshopt_compression"];
        let (offset, length) = view_range(view);
        meshopt::decode_index_buffer::<u32>(&bin[offset..offset + length], indices.len())
            .map_err(|e| bad(format!("decoding the index stream: {e:?}")))?
    };
    let mut decoded = Mesh {
        name: mesh.name.clone(),
        origin: mesh.origin,
        positions: decoded_positions
            .iter()
            .map(|q| Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32) * scale + lo)
            .collect(),
        normals: decoded_normals
            .iter()
            .map(|q| Vec3::new(unsnorm(q[0]), unsnorm(q[1]), unsnorm(q[2])))
            .collect(),
        uvs: uvs.map(|u| u.iter().map(|&uv| Vec2::from(uv)).collect()),
        tangents: tangent_data.map(|t| {
            t.iter()
                .map(|q| Vec4::new(unsnorm(q[0]), unsnorm(q[1]), unsnorm(q[2]), unsnorm(q[3])))
                .collect()
        }),
        colors: colors.map(|c| {
            c.iter()
                .map(|q| Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32) / 65535.0)
                .collect()
        }),
        triangles: decoded_indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
        material_ids: runs
            .iter()
            .flat_map(|(m, range)| std::iter::repeat_n(*m, range.len()))
            .collect(),
        groups: Vec::new(),
    };
    decoded.groups.clear();
    let origin = match_triangles(mesh, &decoded, &inverse)
        .ok_or_else(|| bad("a decoded triangle matches no source triangle".into()))?;
    Ok(EncodedMesh {
        glb,
        decoded,
        origin,
        vertex_origin: inverse,
        dequantize: [lo, scale],
    })
}

fn unsnorm(q: i16) -> f32 {
    (f32::from(q) / 32767.0).max(-1.0)
}

fn quantize_max(p: &[[u16; 4]]) -> [u16; 3] {
    p.iter().fold([0; 3], |m, q| {
        [m[0].max(q[0]), m[1].max(q[1]), m[2].max(q[2])]
    })
}

/// The glTF material of `m`: its base colour and emission factors (the
/// textures live in the site, not in the GLB).
fn material_json(m: Option<&Material>) -> Value {
    let default = Material::default();
    let m = m.unwrap_or(&default);
    let c = m.base_color;
    let e = m.emission;
    let peak = e.max_element();
    let mut out = json!({
        "name": m.name,
        "pbrMetallicRoughness": {"baseColorFactor": [c.x, c.y, c.z, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
        "doubleSided": m.double_sided,
    });
    if peak > 0.0 {
        out["emissiveFactor"] = json!([
            e.x / peak.max(1.0),
            e.y / peak.max(1.0),
            e.z / peak.max(1.0)
        ]);
    }
    out
}

/// The compressed streams and their buffer views.
#[derive(Default)]
struct Writer {
    bin: Vec<u8>,
    fallback: usize,
    views: Vec<Value>,
}

impl Writer {
    fn push(
        &mut self,
        encoded: &[u8],
        length: usize,
        stride: usize,
        count: usize,
        mode: &str,
        target: u32,
    ) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(encoded);
        let mut view = json!({
            "buffer": 1, "byteOffset": self.fallback, "byteLength": length, "target": target,
            "extensions": {"EXT_meshopt_compression": {
                "buffer": 0, "byteOffset": offset, "byteLength": encoded.len(),
                "byteStride": stride, "count": count, "mode": mode}}
        });
        if mode == "ATTRIBUTES" {
            view["byteStride"] = json!(stride);
        }
        self.views.push(view);
        self.fallback += length.next_multiple_of(4);
        self.views.len() - 1
    }

    fn vertex_view<T: bytemuck::Pod>(&mut self, data: &[T]) -> Result<usize> {
        let encoded = meshopt::encode_vertex_buffer_level(data, 2, Some(0))
            .map_err(|e| PublishError::Encode(format!("meshopt vertex codec: {e:?}")))?;
        let stride = size_of::<T>();
        Ok(self.push(
            &encoded,
            std::mem::size_of_val(data),
            stride,
            data.len(),
            "ATTRIBUTES",
            34962,
        ))
    }

    fn index_view(&mut self, indices: &[u32], vertex_count: usize) -> Result<usize> {
        let encoded = meshopt::encode_index_buffer(indices, vertex_count)
            .map_err(|e| PublishError::Encode(format!("meshopt index codec: {e:?}")))?;
        Ok(self.push(
            &encoded,
            4 * indices.len(),
            4,
            indices.len(),
            "TRIANGLES",
            34963,
        ))
    }

    fn finish(&mut self) -> (Vec<u8>, usize, Vec<Value>) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        (
            std::mem::take(&mut self.bin),
            self.fallback,
            std::mem::take(&mut self.views),
        )
    }
}

fn view_range(ext: &Value) -> (usize, usize) {
    let n = |k: &str| ext[k].as_u64().unwrap_or(0) as usize;
    (n("byteOffset"), n("byteLength"))
}

/// Decodes the vertex stream of accessor `accessor`.
fn writer_decode<T: Clone + Default>(
    bin: &[u8],
    document: &Value,
    accessor: usize,
    count: usize,
    object: &str,
) -> Result<Vec<T>> {
    let view = document["accessors"][accessor]["bufferView"]
        .as_u64()
        .unwrap_or(0) as usize;
    let ext = &document["bufferViews"][view]["extensions"]["EXT_meshopt_compression"];
    let (offset, length) = view_range(ext);
    meshopt::decode_vertex_buffer::<T>(&bin[offset..offset + length], count).map_err(|e| {
        PublishError::Mesh {
            object: object.to_string(),
            message: format!("decoding a vertex stream: {e:?}"),
        }
    })
}

/// Per decoded triangle, the source triangle it is and its rotation;
/// `None` when one matches none.
fn match_triangles(source: &Mesh, decoded: &Mesh, inverse: &[u32]) -> Option<Vec<(u32, u8)>> {
    let key = |t: [u32; 3]| {
        let mut k = t;
        k.sort_unstable();
        k
    };
    let mut by_corners: HashMap<[u32; 3], Vec<u32>> = HashMap::new();
    for (i, &t) in source.triangles.iter().enumerate() {
        by_corners.entry(key(t)).or_default().push(i as u32);
    }
    decoded
        .triangles
        .iter()
        .map(|t| {
            let s = t.map(|v| inverse[v as usize]);
            let candidates = by_corners.get_mut(&key(s))?;
            let position = candidates.iter().position(|&c| {
                let c = source.triangles[c as usize];
                (0..3).any(|r| (0..3).all(|k| s[k] == c[(k + r) % 3]))
            })?;
            let c = candidates.swap_remove(position);
            let tri = source.triangles[c as usize];
            let r = (0..3u8).find(|&r| (0..3).all(|k| s[k] == tri[(k + r as usize) % 3]))?;
            Some((c, r))
        })
        .collect()
}

/// The GLB container: header, JSON chunk (space-padded), BIN chunk.
fn glb_bytes(document: &Value, bin: &[u8]) -> Result<Vec<u8>> {
    let mut json = serde_json::to_vec(document).map_err(|e| PublishError::Encode(e.to_string()))?;
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let total = u32::try_from(total).map_err(|_| PublishError::Encode("GLB over 4 GiB".into()))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn statue() -> (Mesh, Vec<Material>) {
        let mut mesh = ivg_scene::shapes::statue(
            "statue",
            ivg_scene::shapes::StatueParams {
                triangles: 2000,
                ..Default::default()
            },
        );
        // Two materials, so that there are two primitives.
        for (i, m) in mesh.material_ids.iter_mut().enumerate() {
            *m = (i % 3 == 0) as u32;
        }
        (mesh, vec![Material::default(), Material::default()])
    }

    /// The decoded mesh has every source triangle once, with corners
    /// within one quantisation step, and material runs in order.
    #[test]
    fn decoded_mesh_is_the_source_up_to_rotation_and_quantisation() {
        let (mesh, materials) = statue();
        let encoded = encode(&mesh, &materials, None).unwrap();
        let d = &encoded.decoded;
        assert_eq!(d.triangles.len(), mesh.triangles.len());
        let step = encoded.dequantize[1];
        let mut seen = vec![false; mesh.triangles.len()];
        for (t, &(source, r)) in d.triangles.iter().zip(&encoded.origin) {
            assert!(!std::mem::replace(&mut seen[source as usize], true));
            let s = mesh.triangles[source as usize];
            for k in 0..3 {
                let a = d.positions[t[k] as usize];
                let b = mesh.positions[s[(k + r as usize) % 3] as usize];
                assert!(
                    ((a - b).abs() - step * 0.5001).max_element() <= 1e-6,
                    "{a} {b}"
                );
                let na = d.normals[t[k] as usize];
                let nb = mesh.normals[s[(k + r as usize) % 3] as usize];
                assert!((na - nb).length() < 1e-4);
            }
            assert_eq!(
                d.material_ids[d.triangles.iter().position(|x| x == t).unwrap()],
                mesh.material_ids[source as usize]
            );
        }
        assert!(d.material_ids.windows(2).all(|w| w[0] <= w[1]));
        // Vertex by vertex, the decoded vertex is its source vertex.
        assert_eq!(encoded.vertex_origin.len(), d.positions.len());
        for (v, &s) in encoded.vertex_origin.iter().enumerate() {
            let (a, b) = (d.positions[v], mesh.positions[s as usize]);
            assert!(
                ((a - b).abs() - step * 0.5001).max_element() <= 1e-6,
                "vertex {v}: {a} {b}"
            );
        }
        // Against the f32 positions and normals and u32 indices it replaces
        // (quantisation alone halves the vertices; meshopt's codecs the rest).
        let raw = mesh.positions.len() * 24 + mesh.triangles.len() * 12;
        assert!(
            encoded.glb.len() * 2 < raw,
            "{} bytes for {raw} bytes of f32 vertices and u32 indices",
            encoded.glb.len()
        );
    }

    /// The GLB is a valid glTF document that a glTF reader opens, with both
    /// extensions required and one primitive per material.
    #[test]
    fn glb_opens_as_gltf() {
        let (mesh, materials) = statue();
        let encoded = encode(&mesh, &materials, None).unwrap();
        let glb = gltf::Glb::from_slice(&encoded.glb).unwrap();
        let doc: Value = serde_json::from_slice(&glb.json).unwrap();
        assert_eq!(doc["extensionsRequired"][0], "EXT_meshopt_compression");
        assert_eq!(doc["meshes"][0]["primitives"].as_array().unwrap().len(), 2);
        let parsed = gltf::Gltf::from_slice_without_validation(&encoded.glb).unwrap();
        assert_eq!(parsed.meshes().count(), 1);
        assert_eq!(parsed.accessors().count(), 4);
    }
}
