//! The bytes of shard files and checkpoints (the layout of the
//! [module doc](super)): header, settings, layouts and vertex samples.

use glam::{DVec3, Vec3};
use ivg_scene::EmissiveDirect;

use super::part::{PartFile, PartHeader, PartKind};
use super::spec::ShardSpec;
use crate::path::TraceStats;
use crate::settings::BakeSettings;
use crate::vertex::relocation::Relocation;
use crate::vertex::sample::VertexSample;
use ivg_grid::Precision;
use ivg_grid::basis::SH_FLOATS;
use ivg_grid::grid::{FLOATS_PER_VERTEX, GridKind, GridLayout};
use ivg_grid::interpolation::{GridFilter, Interpolation};

/// The first bytes of every shard file and checkpoint.
pub(crate) const MAGIC: [u8; 8] = *b"IVGSHARD";
/// The layout version this build writes and reads.
pub const FORMAT_VERSION: u32 = 4;

/// The file bytes of `header` and `records` (see the module doc).
pub(super) fn encode<'a>(
    header: &PartHeader,
    records: impl ExactSizeIterator<Item = (u64, &'a VertexSample)>,
) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&MAGIC);
    put_u32(&mut out, FORMAT_VERSION);
    out.push(match header.kind {
        PartKind::Checkpoint => 0,
        PartKind::Shard => 1,
    });
    out.push(match header.precision {
        Precision::F32 => 0,
        Precision::F16 => 1,
    });
    put_u64(&mut out, header.scene_hash);
    for c in header.scene_origin.to_array() {
        put_u64(&mut out, c.to_bits());
    }
    write_settings(&mut out, &header.settings);
    put_u32(&mut out, header.shard.index);
    put_u32(&mut out, header.shard.count);
    put_u32(&mut out, header.layouts.len() as u32);
    for l in &header.layouts {
        write_layout(&mut out, l);
    }
    put_u64(&mut out, records.len() as u64);
    for (t, s) in records {
        put_u64(&mut out, t);
        write_sample(&mut out, s);
    }
    let crc = crc32fast::hash(&out);
    put_u32(&mut out, crc);
    out
}

/// Parses file bytes, checking everything [`read_part`] promises.
pub(super) fn decode(bytes: &[u8]) -> std::result::Result<PartFile, String> {
    if bytes.len() < 16 || bytes[..8] != MAGIC {
        return Err("not an ivg shard file or checkpoint (no IVGSHARD magic)".into());
    }
    let mut r = Reader { bytes, at: 8 };
    let version = r.u32()?;
    if version != FORMAT_VERSION {
        return Err(format!(
            "shard format version {version}; this build reads version {FORMAT_VERSION}"
        ));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
    if crc32fast::hash(body) != stored {
        return Err("checksum mismatch: the file is truncated or corrupt".into());
    }
    let mut r = Reader {
        bytes: body,
        at: r.at,
    };
    let header = read_header(&mut r)?;
    let records = read_records(&mut r, &header)?;
    if r.at != body.len() {
        return Err(format!("{} bytes after the last record", body.len() - r.at));
    }
    Ok(PartFile { header, records })
}

fn read_header(r: &mut Reader<'_>) -> std::result::Result<PartHeader, String> {
    let kind = match r.u8()? {
        0 => PartKind::Checkpoint,
        1 => PartKind::Shard,
        k => return Err(format!("unknown part kind {k}")),
    };
    let precision = match r.u8()? {
        0 => Precision::F32,
        1 => Precision::F16,
        p => return Err(format!("unknown precision {p}")),
    };
    let scene_hash = r.u64()?;
    let origin = [r.u64()?, r.u64()?, r.u64()?].map(f64::from_bits);
    if !origin.iter().all(|c| c.is_finite()) {
        return Err(format!("scene origin {origin:?} is not finite"));
    }
    let scene_origin = DVec3::from_array(origin);
    let settings = read_settings(r)?;
    let (index, count) = (r.u32()?, r.u32()?);
    let shard = ShardSpec::new(index, count)?;
    let grids = r.u32()?;
    let mut layouts = Vec::new();
    for _ in 0..grids {
        layouts.push(read_layout(r)?);
    }
    Ok(PartHeader {
        kind,
        precision,
        scene_hash,
        scene_origin,
        settings,
        shard,
        layouts,
    })
}

fn read_records(
    r: &mut Reader<'_>,
    header: &PartHeader,
) -> std::result::Result<Vec<(u64, VertexSample)>, String> {
    let (total, expected) = (header.total_vertices(), header.shard_vertices());
    let count = r.u64()?;
    if count > expected {
        return Err(format!(
            "{count} records, more than the {expected} vertices of shard {}",
            header.shard
        ));
    }
    if header.kind == PartKind::Shard && count != expected {
        return Err(format!(
            "a finished shard with {count} of its {expected} vertices"
        ));
    }
    let mut records = Vec::with_capacity(count as usize);
    let mut last = None;
    for i in 0..count {
        let t = r.u64()?;
        if t >= total || !header.shard.owns(t) || last.is_some_and(|l| t <= l) {
            return Err(format!(
                "record {i}: vertex {t} is out of order or not in shard {} of {total} vertices",
                header.shard
            ));
        }
        last = Some(t);
        records.push((t, read_sample(r)?));
    }
    Ok(records)
}

/// Appends one vertex sample (the one writer; see the [module doc](super)).
pub fn write_sample(out: &mut Vec<u8>, s: &VertexSample) {
    put_f32s(out, &s.irradiance);
    put_f32s(out, &s.sh);
    put_f32s(out, &s.std_error);
    put_f32s(out, &[s.backface_ratio]);
    put_u64(out, s.nan_samples);
    put_u64(out, s.stats.closest_rays);
    put_u64(out, s.stats.shadow_rays);
    put_f32s(out, &s.offset.to_array());
}

/// Reads one vertex sample written by [`write_sample`].
pub fn read_sample(r: &mut Reader<'_>) -> std::result::Result<VertexSample, String> {
    Ok(VertexSample {
        irradiance: r.f32s::<FLOATS_PER_VERTEX>()?,
        sh: r.f32s::<SH_FLOATS>()?,
        std_error: r.f32s::<6>()?,
        backface_ratio: r.f32()?,
        nan_samples: r.u64()?,
        stats: TraceStats {
            closest_rays: r.u64()?,
            shadow_rays: r.u64()?,
        },
        offset: Vec3::from_array(r.f32s::<3>()?),
    })
}

fn write_settings(out: &mut Vec<u8>, s: &BakeSettings) {
    put_u32(out, s.samples_per_vertex);
    put_u32(out, s.max_bounces);
    put_u32(out, s.rr_start_bounce);
    put_u64(out, s.seed);
    put_f32s(out, &s.environment.to_array());
    put_f32s(out, &[s.backface_threshold, s.planar_offset_fraction]);
    put_u64(out, s.max_grid_vertices);
    let i = &s.interpolation;
    put_u32(out, u32::from(i.filter == GridFilter::GeometryAware));
    put_f32s(out, &[i.normal_offset, i.side_tolerance, i.extrapolation]);
    let m = &s.relocation;
    put_u32(out, u32::from(m.enabled));
    put_f32s(out, &[m.search_radius, m.clearance]);
    put_u32(out, u32::from(s.emissive_direct == EmissiveDirect::Baked));
}

fn read_settings(r: &mut Reader<'_>) -> std::result::Result<BakeSettings, String> {
    Ok(BakeSettings {
        samples_per_vertex: r.u32()?,
        max_bounces: r.u32()?,
        rr_start_bounce: r.u32()?,
        seed: r.u64()?,
        environment: Vec3::from_array(r.f32s::<3>()?),
        backface_threshold: r.f32()?,
        planar_offset_fraction: r.f32()?,
        max_grid_vertices: r.u64()?,
        interpolation: Interpolation {
            filter: if r.u32()? == 1 {
                GridFilter::GeometryAware
            } else {
                GridFilter::Trilinear
            },
            normal_offset: r.f32()?,
            side_tolerance: r.f32()?,
            extrapolation: r.f32()?,
        },
        relocation: Relocation {
            enabled: r.u32()? == 1,
            search_radius: r.f32()?,
            clearance: r.f32()?,
        },
        emissive_direct: match r.u32()? {
            0 => EmissiveDirect::PerFrame,
            1 => EmissiveDirect::Baked,
            other => return Err(format!("emissive direct light {other} is neither 0 nor 1")),
        },
    })
}

fn write_layout(out: &mut Vec<u8>, l: &GridLayout) {
    put_u32(out, l.object.len() as u32);
    out.extend_from_slice(l.object.as_bytes());
    out.push(match l.kind {
        GridKind::Volume => 0,
        GridKind::Planar => 1,
    });
    for r in l.resolution {
        put_u32(out, r);
    }
    put_f32s(out, &l.origin.to_array());
    for b in l.basis {
        put_f32s(out, &b.to_array());
    }
    put_f32s(out, &l.extent.to_array());
    put_f32s(out, &[l.offset]);
}

fn read_layout(r: &mut Reader<'_>) -> std::result::Result<GridLayout, String> {
    let len = r.u32()? as usize;
    let object = String::from_utf8(r.take(len)?.to_vec())
        .map_err(|_| "a grid's object name is not UTF-8".to_string())?;
    let kind = match r.u8()? {
        0 => GridKind::Volume,
        1 => GridKind::Planar,
        k => return Err(format!("grid `{object}`: unknown grid kind {k}")),
    };
    let resolution = [r.u32()?, r.u32()?, r.u32()?];
    if resolution.contains(&0) {
        return Err(format!(
            "grid `{object}`: resolution {resolution:?} has a zero axis"
        ));
    }
    let v3 = |r: &mut Reader<'_>| r.f32s::<3>().map(Vec3::from_array);
    Ok(GridLayout {
        kind,
        resolution,
        origin: v3(r)?,
        basis: [v3(r)?, v3(r)?, v3(r)?],
        extent: v3(r)?,
        offset: r.f32()?,
        object,
    })
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_f32s(out: &mut Vec<u8>, values: &[f32]) {
    for v in values {
        out.extend_from_slice(&v.to_bits().to_le_bytes());
    }
}

/// A little-endian cursor over file bytes whose errors say where the data
/// ran out.
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Reader<'a> {
        Reader { bytes, at: 0 }
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> std::result::Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| {
            format!(
                "truncated: {n} bytes needed at offset {}, the data ends at {}",
                self.at,
                self.bytes.len()
            )
        })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    /// A byte.
    pub fn u8(&mut self) -> std::result::Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    /// A little-endian u32.
    pub fn u32(&mut self) -> std::result::Result<u32, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A little-endian u64.
    pub fn u64(&mut self) -> std::result::Result<u64, String> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
    }

    /// An f32 from its little-endian bits.
    pub fn f32(&mut self) -> std::result::Result<f32, String> {
        Ok(f32::from_bits(self.u32()?))
    }

    /// `N` f32s.
    pub(crate) fn f32s<const N: usize>(&mut self) -> std::result::Result<[f32; N], String> {
        let mut out = [0.0f32; N];
        for o in &mut out {
            *o = self.f32()?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::distributed::fixtures::{header, sample};

    fn encoded(h: &PartHeader) -> (Vec<u8>, Vec<(u64, VertexSample)>) {
        let records: Vec<(u64, VertexSample)> = h
            .shard
            .vertices(h.total_vertices())
            .map(|t| (t, sample(t)))
            .collect();
        (encode(h, records.iter().map(|(t, s)| (*t, s))), records)
    }

    #[test]
    fn part_files_round_trip_and_refuse_damage() {
        let h = header(PartKind::Shard, ShardSpec::new(2, 4).unwrap());
        let (bytes, records) = encoded(&h);
        let back = decode(&bytes).unwrap();
        assert_eq!(back.header, h);
        assert_eq!(back.records, records);

        let truncated = decode(&bytes[..bytes.len() - 9]).unwrap_err();
        assert!(truncated.contains("truncated or corrupt"), "{truncated}");
        let mut flipped = bytes.clone();
        flipped[40] ^= 1;
        assert!(decode(&flipped).unwrap_err().contains("checksum"));
        let mut magic = bytes.clone();
        magic[0] = b'X';
        assert!(decode(&magic).unwrap_err().contains("magic"));
        let mut version = bytes.clone();
        version[8] = 9;
        assert!(decode(&version).unwrap_err().contains("version 9"));
        assert!(decode(b"IVG").unwrap_err().contains("magic"));

        // A finished shard must hold every vertex of its shard.
        let short = encode(&h, records[..1].iter().map(|(t, s)| (*t, s)));
        assert!(decode(&short).unwrap_err().contains("1 of its 2"));
        // A record of another shard is refused, in a checkpoint too.
        let c = header(PartKind::Checkpoint, h.shard);
        let foreign = [(0u64, sample(0))];
        let e = decode(&encode(&c, foreign.iter().map(|(t, s)| (*t, s)))).unwrap_err();
        assert!(e.contains("not in shard 2/4"), "{e}");
        let partial = encode(&c, records[..1].iter().map(|(t, s)| (*t, s)));
        assert_eq!(decode(&partial).unwrap().records.len(), 1);
    }
}
