//! What a shard file or checkpoint holds: which bake and which shard it
//! belongs to, and its vertices' samples.

use glam::DVec3;
use ivg_scene::Scene;

use super::spec::ShardSpec;
use crate::settings::BakeSettings;
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::sample::VertexSample;
use ivg_grid::Precision;
use ivg_grid::grid::GridLayout;

/// Whether a file holds part of a shard (a checkpoint) or all of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartKind {
    /// Some of the shard's vertices, written while baking.
    Checkpoint,
    /// Every vertex of the shard.
    Shard,
}

/// What a shard file or checkpoint says about the bake it belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct PartHeader {
    /// Checkpoint or finished shard.
    pub kind: PartKind,
    /// Precision of the grid files the merge writes.
    pub precision: Precision,
    /// [`ivg_scene::content_hash::lit_content_hash`] of the (simplified)
    /// scene baked: what its light is of (the settings are compared apart,
    /// and the grid files the merge writes carry this hash).
    pub scene_hash: u64,
    /// The scene's world origin ([`ivg_scene::Scene::origin`]), which the
    /// grid files record.
    pub scene_origin: DVec3,
    /// The bake settings.
    pub settings: BakeSettings,
    /// Which shard.
    pub shard: ShardSpec,
    /// Every grid of the scene (not only this shard's share).
    pub layouts: Vec<GridLayout>,
}

impl PartHeader {
    /// The header of shard `shard` of `scene` (already simplified) baked with
    /// `settings` into `layouts`.
    pub fn new(
        kind: PartKind,
        scene: &Scene,
        settings: &BakeSettings,
        precision: Precision,
        shard: ShardSpec,
        layouts: Vec<GridLayout>,
    ) -> PartHeader {
        PartHeader {
            kind,
            precision,
            scene_hash: ivg_scene::content_hash::lit_content_hash(scene),
            scene_origin: scene.origin,
            settings: *settings,
            shard,
            layouts,
        }
    }

    /// Vertices of all grids.
    pub fn total_vertices(&self) -> u64 {
        VertexNumbering::new(&self.layouts).total()
    }

    /// Vertices of this header's shard.
    pub fn shard_vertices(&self) -> u64 {
        self.shard.vertex_count(self.total_vertices())
    }

    /// The first difference between the bakes `self` and `other` belong to
    /// (the kind and the shard index may differ), as `what: mine vs theirs`;
    /// `None` when they are parts of one bake.
    pub fn mismatch(&self, other: &PartHeader) -> Option<String> {
        if self.shard.count != other.shard.count {
            return Some(format!(
                "number of shards: {} vs {}",
                self.shard.count, other.shard.count
            ));
        }
        if self.settings != other.settings {
            let (a, b) = (
                setting_fields(&self.settings),
                setting_fields(&other.settings),
            );
            let (name, x, y) = a
                .iter()
                .zip(&b)
                .find(|(x, y)| x.1 != y.1)
                .map_or(("settings", String::new(), String::new()), |(x, y)| {
                    (x.0, x.1.clone(), y.1.clone())
                });
            return Some(format!("setting {name}: {x} vs {y}"));
        }
        if self.scene_hash != other.scene_hash {
            return Some(format!(
                "scene content hash: {:016x} vs {:016x} (another scene, or the scene changed)",
                self.scene_hash, other.scene_hash
            ));
        }
        if self.scene_origin != other.scene_origin {
            return Some(format!(
                "scene origin: {} vs {}",
                self.scene_origin, other.scene_origin
            ));
        }
        if self.precision != other.precision {
            return Some(format!(
                "grid precision: {:?} vs {:?}",
                self.precision, other.precision
            ));
        }
        if self.layouts != other.layouts {
            return Some("grid layouts differ".into());
        }
        None
    }
}

/// Each bake setting's name and value, in file order, for messages.
fn setting_fields(s: &BakeSettings) -> [(&'static str, String); 9] {
    [
        ("samples_per_vertex", s.samples_per_vertex.to_string()),
        ("max_bounces", s.max_bounces.to_string()),
        ("rr_start_bounce", s.rr_start_bounce.to_string()),
        ("seed", s.seed.to_string()),
        ("environment", format!("{}", s.environment)),
        ("backface_threshold", s.backface_threshold.to_string()),
        (
            "planar_offset_fraction",
            s.planar_offset_fraction.to_string(),
        ),
        ("max_grid_vertices", s.max_grid_vertices.to_string()),
        ("emissive_direct", s.emissive_direct.to_string()),
    ]
}

/// A shard file or checkpoint: its header and its vertices' samples.
#[derive(Clone, Debug, PartialEq)]
pub struct PartFile {
    /// What bake, which shard.
    pub header: PartHeader,
    /// `(t, sample)` in increasing `t`, every `t` owned by the shard.
    pub records: Vec<(u64, VertexSample)>,
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::distributed::fixtures::header;

    #[test]
    fn mismatches_name_what_differs() {
        let a = header(PartKind::Shard, ShardSpec::new(1, 4).unwrap());
        let mut b = header(PartKind::Checkpoint, ShardSpec::new(3, 4).unwrap());
        assert_eq!(a.mismatch(&b), None, "kind and index may differ");
        b.settings.samples_per_vertex = 512;
        assert_eq!(
            a.mismatch(&b).unwrap(),
            "setting samples_per_vertex: 256 vs 512"
        );
        let mut c = a.clone();
        c.scene_hash ^= 1;
        assert!(a.mismatch(&c).unwrap().contains("scene content hash"));
        let mut d = a.clone();
        d.shard = ShardSpec::new(1, 5).unwrap();
        assert!(a.mismatch(&d).unwrap().contains("number of shards: 4 vs 5"));
        let mut e = a.clone();
        e.layouts[0].offset = 0.0;
        assert!(a.mismatch(&e).unwrap().contains("layouts"));
    }
}
