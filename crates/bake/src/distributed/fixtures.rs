//! A vertex sample and a part header for the unit tests of the codec, the
//! parts and the merge.

use glam::{DVec3, Vec3};

use super::part::{PartHeader, PartKind};
use super::spec::ShardSpec;
use crate::path::TraceStats;
use crate::settings::BakeSettings;
use crate::vertex::sample::VertexSample;
use ivg_grid::Precision;
use ivg_grid::grid::{GridKind, GridLayout};

pub(super) fn sample(t: u64) -> VertexSample {
    let x = t as f32;
    VertexSample {
        irradiance: std::array::from_fn(|i| x + i as f32 * 0.5),
        sh: std::array::from_fn(|i| x - i as f32 * 0.25),
        std_error: std::array::from_fn(|i| x * 0.01 + i as f32),
        backface_ratio: 0.125,
        nan_samples: t,
        stats: TraceStats {
            closest_rays: 100 + t,
            shadow_rays: 7,
        },
        offset: Vec3::new(x * 0.001, 0.0, -0.5),
    }
}

pub(super) fn header(kind: PartKind, shard: ShardSpec) -> PartHeader {
    PartHeader {
        kind,
        precision: Precision::F16,
        scene_hash: 0x0123_4567_89ab_cdef,
        scene_origin: DVec3::new(512_345.678, 250.0, 4_123_456.789),
        settings: BakeSettings::preview(),
        shard,
        layouts: vec![GridLayout {
            object: "sökkel".into(),
            kind: GridKind::Planar,
            resolution: [3, 2, 1],
            origin: Vec3::new(1.0, -2.0, 0.5),
            basis: [Vec3::Y, Vec3::Z, Vec3::X],
            extent: Vec3::new(2.0, 1.0, 0.0),
            offset: 0.05,
        }],
    }
}
