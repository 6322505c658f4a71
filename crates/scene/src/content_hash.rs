//! A stable content hash of a scene: every input a bake reads, hashed so
//! that equal hashes mean equal bakes on every run and every machine.
//!
//! The hash is 64-bit FNV-1a ([`Fnv64`]) over, in this order: the bake
//! section (its `Debug` text), then per object its name, grid spec (`Debug`
//! text) and mesh ([`hash_mesh`]: origin, positions, normals, UVs,
//! triangles, material ids, floats by their bits), then every material
//! (`Debug` text), every texture (size and RGBA8 bytes) and every light
//! (`Debug` text). Runs are length-prefixed so that `"ab","c"` and
//! `"a","bc"` differ. Scene and file names are not hashed: the same scene
//! file at two paths (two cluster nodes) hashes the same.
//!
//! The viewer's grid cache keys on it (a version tag and the bake settings in
//! front). [`lit_content_hash`] is the same without the bake section: what
//! the light is *of*. Grid files record it, since a grid baked with more
//! paths is still of the same scene and `ivg accuracy` must accept it; shard
//! files and checkpoints record it beside the bake settings they compare
//! apart, so that parts of different scenes are never merged. FNV is not
//! cryptographic: it guards against mistakes, not attacks.

use crate::{Mesh, Scene};

/// 64-bit FNV-1a.
#[derive(Clone, Copy, Debug)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    /// Adds bytes.
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }

    /// Adds a length-prefixed string (so "ab","c" and "a","bc" differ).
    pub fn text(&mut self, s: &str) -> &mut Self {
        self.bytes(&(s.len() as u64).to_le_bytes())
            .bytes(s.as_bytes())
    }

    /// Adds a length-prefixed run of floats by their bits.
    pub fn floats(&mut self, values: &[f32]) -> &mut Self {
        self.bytes(&(values.len() as u64).to_le_bytes());
        for v in values {
            self.bytes(&v.to_bits().to_le_bytes());
        }
        self
    }

    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// The content hash of `scene` alone (see the module doc).
pub fn scene_content_hash(scene: &Scene) -> u64 {
    let mut h = Fnv64::default();
    hash_scene(&mut h, scene);
    h.finish()
}

/// The hash of what `scene`'s light is of: everything [`scene_content_hash`]
/// covers but the bake section (the module doc says why).
pub fn lit_content_hash(scene: &Scene) -> u64 {
    let mut h = Fnv64::default();
    hash_lit_content(&mut h, scene);
    h.finish()
}

/// Adds every input of a bake that `scene` holds (see the module doc).
pub fn hash_scene(h: &mut Fnv64, scene: &Scene) {
    h.text(&format!("{:?}", scene.bake));
    hash_lit_content(h, scene);
}

/// Adds the objects, materials, textures and lights of `scene`.
fn hash_lit_content(h: &mut Fnv64, scene: &Scene) {
    for object in &scene.objects {
        h.text(&object.name).text(&format!("{:?}", object.grid));
        hash_mesh(h, &object.mesh);
    }
    for material in &scene.materials {
        h.text(&format!("{material:?}"));
    }
    for texture in &scene.textures {
        h.bytes(&texture.width.to_le_bytes())
            .bytes(&texture.height.to_le_bytes())
            .bytes(&texture.rgba8);
    }
    for light in &scene.lights {
        h.text(&format!("{light:?}"));
    }
}

/// Adds everything of `m` that a bake or a detail build reads.
pub fn hash_mesh(h: &mut Fnv64, m: &Mesh) {
    h.text(&format!("{:?}", m.origin));
    let flat3 = |v: &[glam::Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
    h.floats(&flat3(&m.positions)).floats(&flat3(&m.normals));
    match &m.uvs {
        Some(uvs) => h.floats(&uvs.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>()),
        None => h.text("no uvs"),
    };
    h.bytes(&(m.triangles.len() as u64).to_le_bytes());
    for t in &m.triangles {
        for i in t {
            h.bytes(&i.to_le_bytes());
        }
    }
    for id in &m.material_ids {
        h.bytes(&id.to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_matches_the_published_test_vectors() {
        assert_eq!(Fnv64::default().finish(), 0xcbf2_9ce4_8422_2325);
        assert_eq!(Fnv64::default().bytes(b"a").finish(), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(
            Fnv64::default().bytes(b"foobar").finish(),
            0x8594_4171_f739_67e8
        );
    }

    #[test]
    fn hash_ignores_names_and_paths_but_not_content() {
        let a = crate::default_scene();
        let mut b = a.clone();
        b.name = "renamed".into();
        b.source = Some("/elsewhere/room.toml".into());
        assert_eq!(scene_content_hash(&a), scene_content_hash(&b));
        let mut c = a.clone();
        if let Some(p) = c
            .objects
            .first_mut()
            .and_then(|o| o.mesh.positions.first_mut())
        {
            p.x += 1e-3;
        }
        assert_ne!(scene_content_hash(&a), scene_content_hash(&c));
        let mut d = a.clone();
        d.bake.seed = Some(7);
        assert_ne!(scene_content_hash(&a), scene_content_hash(&d));
    }
}
