//! Bakes split over machines: shards, their files, and the merge that gives
//! the grids of a single bake, bit for bit.
//!
//! Why it works: every grid vertex is computed start to finish by one
//! thread from its own RNG stream (`Rng::for_item(seed, grid, vertex)`,
//! [`mod@crate::bake`]), so a vertex's sample does not depend on which machine
//! or which other vertices were baked with it. A bake is split in three
//! steps ([`crate::grid_layouts`], [`crate::bake_vertices`],
//! [`crate::assemble_grids`]); a shard runs the first two on its subset of
//! the vertices and writes the samples, the merge runs the third — the
//! invalid-vertex fill included — on all of them.
//!
//! Which vertices: number the vertices of all grids in scene order
//! ([`crate::VertexNumbering`]: grid `g`'s vertex `v` is `t = Σ_{h<g} n_h + v`).
//! Shard `K` of `N` (1-based) bakes every `t` with `t mod N = K − 1`: the
//! shards interleave over every grid and every row, so each gets the same
//! mix of cheap (open space) and expensive (inside clutter) vertices.
//!
//! # File layout (format version [`FORMAT_VERSION`])
//!
//! Shard files (`shard-K-of-N.ivgshard`) and checkpoints
//! (`shard-K-of-N.checkpoint`, `bake.checkpoint`; [`bake_part`])
//! share one layout, all numbers little-endian, floats as IEEE-754 bits:
//!
//! ```text
//! magic        8 bytes   "IVGSHARD"
//! version      u32       FORMAT_VERSION
//! kind         u8        0 checkpoint (some of the shard's vertices), 1 shard (all of them)
//! precision    u8        grid files to write: 0 f32, 1 f16
//! scene hash   u64       ivg_scene::content_hash::scene_content_hash of the simplified scene
//! scene origin f64 × 3   the scene's world origin (survey frame), recorded in the grid files
//! settings               samples u32, max_bounces u32, rr_start_bounce u32, seed u64,
//!                        environment f32×3, backface_threshold f32,
//!                        planar_offset_fraction f32, max_grid_vertices u64,
//!                        interpolation: geometry-aware u32 (0/1), normal_offset f32,
//!                        side_tolerance f32, extrapolation f32; relocation: enabled u32 (0/1),
//!                        search_radius f32, clearance f32; emissive direct
//!                        light u32 (0 per frame, 1 baked)
//! shard        u32 × 2   K (1-based), N
//! grids        u32       G, then G layouts: object (u32 byte length + UTF-8), kind u8
//!                        (0 volume, 1 planar), resolution u32×3, origin f32×3,
//!                        basis f32×9 (u, v, n), extent f32×3, offset f32
//! records      u64       R, then R records in increasing t: t u64 + one VertexSample
//! checksum     u32       CRC-32 (IEEE, as zlib) of every byte before it
//! ```
//!
//! A `VertexSample` is written by [`write_sample`] and read by
//! [`read_sample`] — the one place to extend when the sample grows a field
//! (then bump [`FORMAT_VERSION`]): irradiance f32×54, sh f32×27 (SH L2,
//! [`ivg_grid::basis`]), std_error f32×6, backface_ratio f32, nan_samples u64,
//! closest_rays u64, shadow_rays u64, offset f32×3 (388 bytes). The layouts travel in the file so that the merge needs no
//! scene; the settings so that the merge fills and tags exactly as the bake
//! would; the hash, settings and `N` so that parts of different bakes are
//! never mixed.

use std::fmt;
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};
use ivg_scene::{EmissiveDirect, Scene};

use crate::bake::{Assembly, assemble_grids};
use crate::error::{BakeError, Result};
use crate::path::TraceStats;
use crate::settings::BakeSettings;
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::relocation::Relocation;
use crate::vertex::sample::VertexSample;
use ivg_grid::Precision;
use ivg_grid::basis::SH_FLOATS;
use ivg_grid::grid::{FLOATS_PER_VERTEX, GridKind, GridLayout};
use ivg_grid::interpolation::{GridFilter, Interpolation};

mod checkpoint;

pub use checkpoint::{CheckpointPolicy, PartOutcome, bake_part, load_checkpoint};

/// The first bytes of every shard file and checkpoint.
pub(crate) const MAGIC: [u8; 8] = *b"IVGSHARD";
/// The layout version this build writes and reads.
pub const FORMAT_VERSION: u32 = 4;
/// File name extension of a finished shard.
pub(crate) const SHARD_EXTENSION: &str = "ivgshard";
/// File name extension of a checkpoint.
pub(crate) const CHECKPOINT_EXTENSION: &str = "checkpoint";

/// Which part of the vertices a bake computes: shard `index` of `count`
/// (1-based), the vertices `t` with `t mod count = index − 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ShardSpec {
    /// K, in `1..=count`.
    pub index: u32,
    /// N ≥ 1.
    pub count: u32,
}

impl fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl ShardSpec {
    /// The whole bake as one shard.
    pub const WHOLE: ShardSpec = ShardSpec { index: 1, count: 1 };

    /// Shard `index` of `count`, checked.
    pub fn new(index: u32, count: u32) -> std::result::Result<ShardSpec, String> {
        if count == 0 || index == 0 || index > count {
            return Err(format!(
                "shard {index}/{count}: expected K/N with 1 ≤ K ≤ N"
            ));
        }
        Ok(ShardSpec { index, count })
    }

    /// Parses `K/N`, or `auto/N` with K from the batch system: a Slurm
    /// array's `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`, so
    /// `--array=0-3` and `--array=1-4` both work; K = ID − MIN + 1) or a
    /// Kubernetes Indexed Job's 0-based `JOB_COMPLETION_INDEX` (K = index + 1).
    /// `env` reads a variable (`std::env::var(..).ok()` in the CLI).
    pub fn parse(
        text: &str,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> std::result::Result<ShardSpec, String> {
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| format!("`{text}`: expected K/N (e.g. 2/8) or auto/N"))?;
        let n: u32 = n
            .trim()
            .parse()
            .map_err(|_| format!("`{text}`: N must be a positive whole number"))?;
        if k.trim() != "auto" {
            let k: u32 = k
                .trim()
                .parse()
                .map_err(|_| format!("`{text}`: K must be a whole number or `auto`"))?;
            return ShardSpec::new(k, n);
        }
        let number = |name: &str| -> std::result::Result<Option<i64>, String> {
            match env(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| format!("{name}=`{v}` is not a whole number")),
            }
        };
        let (k, from) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            (
                id - min + 1,
                "SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN + 1",
            )
        } else if let Some(i) = number("JOB_COMPLETION_INDEX")? {
            (i + 1, "JOB_COMPLETION_INDEX + 1")
        } else {
            return Err(format!(
                "`{text}`: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set \
                 (run in a Slurm job array or a Kubernetes Indexed Job, or give K/N)"
            ));
        };
        u32::try_from(k)
            .ok()
            .and_then(|k| ShardSpec::new(k, n).ok())
            .ok_or_else(|| {
                format!("`{text}`: {from} = {k} is not in 1..={n}; the job must have {n} tasks")
            })
    }

    /// Whether vertex number `t` is in this shard.
    pub fn owns(&self, t: u64) -> bool {
        t % u64::from(self.count) == u64::from(self.index - 1)
    }

    /// This shard's vertex numbers of `total`, increasing.
    pub fn vertices(&self, total: u64) -> impl Iterator<Item = u64> + use<> {
        (u64::from(self.index - 1)..total).step_by(self.count as usize)
    }

    /// How many of `total` vertices this shard has.
    pub fn vertex_count(&self, total: u64) -> u64 {
        let first = u64::from(self.index - 1);
        if total <= first {
            0
        } else {
            (total - first).div_ceil(u64::from(self.count))
        }
    }

    /// `shard-K-of-N.ivgshard`, the finished shard's file name.
    pub fn file_name(&self) -> String {
        format!("shard-{}-of-{}.{SHARD_EXTENSION}", self.index, self.count)
    }

    /// `shard-K-of-N.checkpoint`, the running shard's checkpoint name.
    pub fn checkpoint_name(&self) -> String {
        format!(
            "shard-{}-of-{}.{CHECKPOINT_EXTENSION}",
            self.index, self.count
        )
    }
}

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
    /// [`ivg_scene::content_hash::scene_content_hash`] of the (simplified) scene baked.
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
            scene_hash: ivg_scene::content_hash::scene_content_hash(scene),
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
    pub(crate) fn shard_vertices(&self) -> u64 {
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

/// Writes `header` and `records` (increasing `t`) to `path` atomically: a
/// temporary file beside it, flushed to disk, then renamed over it.
pub fn write_part<'a>(
    path: &Path,
    header: &PartHeader,
    records: impl ExactSizeIterator<Item = (u64, &'a VertexSample)>,
) -> Result<()> {
    let bytes = encode(header, records);
    let name = path
        .file_name()
        .ok_or_else(|| file_err(path, "not a file name"))?
        .to_string_lossy()
        .into_owned();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let write = || -> std::io::Result<()> {
        use std::io::Write;
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        BakeError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Reads and checks a shard file or checkpoint (magic, version, checksum,
/// records in order and owned by the shard, a finished shard complete).
pub fn read_part(path: &Path) -> Result<PartFile> {
    let bytes = std::fs::read(path).map_err(|source| BakeError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode(&bytes).map_err(|m| file_err(path, m))
}

fn file_err(path: &Path, message: impl Into<String>) -> BakeError {
    BakeError::File {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The file bytes of `header` and `records` (see the module doc).
fn encode<'a>(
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
fn decode(bytes: &[u8]) -> std::result::Result<PartFile, String> {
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

/// Appends one vertex sample (the one writer; see the module doc).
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

/// The merged bake: what its shards agree on, and its grids.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The first shard's header (all agree but for the index).
    pub header: PartHeader,
    /// The shards read, in shard order.
    pub files: Vec<PathBuf>,
    /// The grids, filled, with their figures.
    pub assembly: Assembly,
}

/// The shard files among `inputs`: each folder gives its `*.ivgshard`
/// files (sorted by name), each file itself.
pub fn shard_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        if !input.is_dir() {
            files.push(input.clone());
            continue;
        }
        let found = files_with_extension(input, SHARD_EXTENSION)?;
        if found.is_empty() {
            return Err(file_err(
                input,
                format!("no shard files (*.{SHARD_EXTENSION}) in this folder"),
            ));
        }
        files.extend(found);
    }
    Ok(files)
}

/// The files of `dir` named `*.ext`, sorted, temporary files left out.
fn files_with_extension(dir: &Path, ext: &str) -> Result<Vec<PathBuf>> {
    let io = |source| BakeError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        let hidden = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if !hidden && path.extension().is_some_and(|e| e == ext) && path.is_file() {
            found.push(path);
        }
    }
    found.sort();
    Ok(found)
}

/// Reads the shards among `inputs` ([`shard_files`]), checks that they are
/// the `N` shards of one bake, each once, and assembles the grids exactly as
/// a single bake does ([`assemble_grids`], fill included).
pub fn merge(inputs: &[PathBuf]) -> Result<Merged> {
    let files = shard_files(inputs)?;
    let mut parts = Vec::with_capacity(files.len());
    for path in &files {
        let part = read_part(path)?;
        if part.header.kind != PartKind::Shard {
            return Err(file_err(
                path,
                "a checkpoint of an unfinished shard, not a shard file",
            ));
        }
        parts.push((path.clone(), part));
    }
    let Some((first_path, first)) = parts.first() else {
        return Err(BakeError::Merge("no shard files given".into()));
    };
    for (path, part) in &parts[1..] {
        if let Some(m) = part.header.mismatch(&first.header) {
            return Err(file_err(
                path,
                format!(
                    "not a shard of the same bake as {}: {m}",
                    first_path.display()
                ),
            ));
        }
    }
    let ordered = order_shards(parts)?;
    let header = ordered[0].1.header.clone();
    let files = ordered.iter().map(|(p, _)| p.clone()).collect();
    let samples = interleave(ordered.into_iter().map(|(_, p)| p.records).collect());
    let assembly = assemble_grids(header.layouts.clone(), samples, &header.settings)?;
    Ok(Merged {
        header,
        files,
        assembly,
    })
}

/// The parts in shard order; a duplicate or a missing index is an error.
fn order_shards(parts: Vec<(PathBuf, PartFile)>) -> Result<Vec<(PathBuf, PartFile)>> {
    let n = parts[0].1.header.shard.count as usize;
    let mut slots: Vec<Option<(PathBuf, PartFile)>> = (0..n).map(|_| None).collect();
    for (path, part) in parts {
        let k = part.header.shard.index as usize;
        if let Some((other, _)) = &slots[k - 1] {
            return Err(file_err(
                &path,
                format!(
                    "shard {} again: {} is the same shard",
                    part.header.shard,
                    other.display()
                ),
            ));
        }
        slots[k - 1] = Some((path, part));
    }
    let missing: Vec<String> = (1..=n)
        .filter(|k| slots[k - 1].is_none())
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(BakeError::Merge(format!(
            "shard(s) {} of {n} missing (expected shard-K-of-{n}.{SHARD_EXTENSION} for K = 1..={n})",
            missing.join(", ")
        )));
    }
    Ok(slots.into_iter().flatten().collect())
}

/// All samples in vertex order from the shards' records (shard `K` holds
/// `t = K − 1, K − 1 + N, …`): round-robin over the shards.
fn interleave(records: Vec<Vec<(u64, VertexSample)>>) -> Vec<VertexSample> {
    let total: usize = records.iter().map(Vec::len).sum();
    let mut iters: Vec<_> = records.into_iter().map(Vec::into_iter).collect();
    let mut out = Vec::with_capacity(total);
    for t in 0..total {
        let n = iters.len();
        if let Some((tt, s)) = iters[t % n].next() {
            debug_assert_eq!(tt, t as u64);
            out.push(s);
        }
    }
    out
}

/// One file seen by [`status`].
#[derive(Clone, Debug, PartialEq)]
pub struct PartStatus {
    /// The file.
    pub path: PathBuf,
    /// Finished shard or checkpoint.
    pub kind: PartKind,
    /// Which shard.
    pub shard: ShardSpec,
    /// Vertices it holds.
    pub done: u64,
    /// Vertices of its shard.
    pub vertices: u64,
}

/// The parts of one bake (one header up to kind and index) found by [`status`].
#[derive(Clone, Debug, PartialEq)]
pub struct BakeStatus {
    /// The first part's header.
    pub header: PartHeader,
    /// Every part found, finished shards first.
    pub parts: Vec<PartStatus>,
}

/// What `ivg merge --status` prints: each bake found, and unreadable files.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// Bakes, in the order their first file was found.
    pub bakes: Vec<BakeStatus>,
    /// Files that could not be read, with the reason.
    pub unreadable: Vec<(PathBuf, String)>,
}

/// Reads every shard file and checkpoint in `dirs` and groups them by bake.
pub fn status(dirs: &[PathBuf]) -> Result<Status> {
    let mut st = Status {
        bakes: Vec::new(),
        unreadable: Vec::new(),
    };
    for dir in dirs {
        let mut files = files_with_extension(dir, SHARD_EXTENSION)?;
        files.extend(files_with_extension(dir, CHECKPOINT_EXTENSION)?);
        for path in files {
            match read_part(&path) {
                Ok(part) => st.add(path, part.header, part.records.len() as u64),
                Err(e) => st.unreadable.push((path, e.to_string())),
            }
        }
    }
    Ok(st)
}

impl Status {
    fn add(&mut self, path: PathBuf, header: PartHeader, done: u64) {
        let part = PartStatus {
            path,
            kind: header.kind,
            shard: header.shard,
            done,
            vertices: header.shard_vertices(),
        };
        match self
            .bakes
            .iter_mut()
            .find(|b| b.header.mismatch(&header).is_none())
        {
            Some(b) => b.parts.push(part),
            None => self.bakes.push(BakeStatus {
                header,
                parts: vec![part],
            }),
        }
    }
}

/// Where the shards of one bake stand ([`BakeStatus::progress`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Progress<'a> {
    /// Finished shards, by index.
    pub done: Vec<&'a PartStatus>,
    /// Shards with a checkpoint and no shard file.
    pub running: Vec<&'a PartStatus>,
    /// Indices with neither.
    pub missing: Vec<u32>,
    /// Vertices in finished shards and checkpoints.
    pub vertices_done: u64,
    /// Vertices of the whole bake.
    pub vertices: u64,
}

impl BakeStatus {
    /// Which shards are finished, running and missing, and the vertices done.
    pub fn progress(&self) -> Progress<'_> {
        let finished = |k: u32| {
            self.parts
                .iter()
                .find(|p| p.shard.index == k && p.kind == PartKind::Shard)
        };
        let mut p = Progress {
            done: Vec::new(),
            running: Vec::new(),
            missing: Vec::new(),
            vertices_done: 0,
            vertices: self.header.total_vertices(),
        };
        for k in 1..=self.header.shard.count {
            if let Some(part) = finished(k) {
                p.done.push(part);
            } else if let Some(part) = self.parts.iter().find(|x| x.shard.index == k) {
                p.running.push(part);
            } else {
                p.missing.push(k);
            }
        }
        p.vertices_done = p.done.iter().chain(&p.running).map(|x| x.done).sum();
        p
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.bakes.is_empty() && self.unreadable.is_empty() {
            writeln!(f, "no shard files or checkpoints found")?;
        }
        for b in &self.bakes {
            write_bake_status(f, b)?;
        }
        for (path, why) in &self.unreadable {
            writeln!(f, "unreadable: {}: {why}", path.display())?;
        }
        Ok(())
    }
}

fn write_bake_status(f: &mut fmt::Formatter<'_>, b: &BakeStatus) -> fmt::Result {
    let h = &b.header;
    let Progress {
        done,
        running,
        missing,
        vertices_done: vertices,
        vertices: total,
    } = b.progress();
    let list = |ps: &[&PartStatus]| {
        let l: Vec<String> = ps.iter().map(|p| p.shard.index.to_string()).collect();
        if l.is_empty() {
            "none".into()
        } else {
            l.join(", ")
        }
    };
    writeln!(
        f,
        "bake of scene {:016x}: {} shard(s), {} samples/vertex, seed {}, {} grid(s), {total} vertices",
        h.scene_hash,
        h.shard.count,
        h.settings.samples_per_vertex,
        h.settings.seed,
        h.layouts.len()
    )?;
    writeln!(f, "  done ({}): {}", done.len(), list(&done))?;
    write!(f, "  running ({}):", running.len())?;
    if running.is_empty() {
        write!(f, " none")?;
    }
    for p in &running {
        let pct = 100.0 * p.done as f64 / p.vertices.max(1) as f64;
        write!(f, " {} ({pct:.1}%, {})", p.shard.index, p.path.display())?;
    }
    writeln!(f)?;
    let missing: Vec<String> = missing.iter().map(u32::to_string).collect();
    let missing_list = if missing.is_empty() {
        "none".into()
    } else {
        missing.join(", ")
    };
    writeln!(f, "  missing ({}): {missing_list}", missing.len())?;
    let pct = 100.0 * vertices as f64 / total.max(1) as f64;
    writeln!(f, "  progress: {pct:.1}% ({vertices} of {total} vertices)")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::settings::BakeSettings;

    fn env_of<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(n, _)| *n == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn shard_specs_parse_from_text_and_batch_variables() {
        let none = env_of(&[]);
        assert_eq!(
            ShardSpec::parse("2/4", &none),
            Ok(ShardSpec { index: 2, count: 4 })
        );
        for bad in ["0/4", "5/4", "a/4", "2/0", "2", "2/x"] {
            assert!(ShardSpec::parse(bad, &none).is_err(), "{bad}");
        }
        let e = ShardSpec::parse("auto/4", &none).unwrap_err();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID") && e.contains("JOB_COMPLETION_INDEX"),
            "{e}"
        );
        // Slurm arrays 1-4 and 0-3 both map to K = 1..=4.
        let slurm = env_of(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "1")]);
        assert_eq!(ShardSpec::parse("auto/4", &slurm).unwrap().index, 3);
        let slurm0 = env_of(&[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "0")]);
        assert_eq!(ShardSpec::parse("auto/4", &slurm0).unwrap().index, 1);
        let k8s = env_of(&[("JOB_COMPLETION_INDEX", "3")]);
        assert_eq!(
            ShardSpec::parse("auto/4", &k8s),
            Ok(ShardSpec { index: 4, count: 4 })
        );
        let e = ShardSpec::parse("auto/3", &k8s).unwrap_err();
        assert!(
            e.contains("JOB_COMPLETION_INDEX + 1 = 4") && e.contains("3 tasks"),
            "{e}"
        );
        let junk = env_of(&[("JOB_COMPLETION_INDEX", "x")]);
        assert!(
            ShardSpec::parse("auto/3", &junk)
                .unwrap_err()
                .contains("`x`")
        );
    }

    #[test]
    fn shards_partition_the_vertices_interleaved() {
        for total in 0..40u64 {
            for n in 1..7 {
                let mut seen = vec![0u32; total as usize];
                for k in 1..=n {
                    let s = ShardSpec::new(k, n).unwrap();
                    let v: Vec<u64> = s.vertices(total).collect();
                    assert_eq!(v.len() as u64, s.vertex_count(total), "{s} of {total}");
                    for t in v {
                        assert!(s.owns(t));
                        seen[t as usize] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "{n} shards of {total}");
            }
        }
    }

    fn sample(t: u64) -> VertexSample {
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

    fn header(kind: PartKind, shard: ShardSpec) -> PartHeader {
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

    #[test]
    fn shards_interleave_back_into_vertex_order() {
        let n = 3;
        let total = 8;
        let records: Vec<Vec<(u64, VertexSample)>> = (1..=n)
            .map(|k| {
                ShardSpec::new(k, n)
                    .unwrap()
                    .vertices(total)
                    .map(|t| (t, sample(t)))
                    .collect()
            })
            .collect();
        let all = interleave(records);
        assert_eq!(all, (0..total).map(sample).collect::<Vec<_>>());
    }
}
