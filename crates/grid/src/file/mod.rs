//! Grid files: one OpenEXR file per baked grid, and EXR images for the
//! reference renderer.
//!
//! Layout of a grid file (format version [`FORMAT_VERSION`]): one scan-line
//! layer, ZIP-compressed (lossless), `width = nx`, `height = ny·nz`; the pixel
//! at column `x`, row `y` is grid vertex
//!
//! ```text
//! (i, j, k) = (x, y mod ny, y div ny),   linear index  x + nx·y = i + nx·(j + ny·k)
//! ```
//!
//! (2D grids: `nz = 1`, one row per `v` step). Channels, by name:
//!
//! - `I.<d>.<c>.<e>`: the irradiance vector component `e ∈ {x, y, z}` of colour
//!   `c ∈ {R, G, B}` for hemisphere `d ∈ {px, nx, py, ny, pz, nz}` (+x, −x, …):
//!   54 channels, f16 or f32 ([`Precision`]). It is float `(d·3 + c)·3 + e` of
//!   [`crate::grid`]'s per-vertex layout.
//! - `stderr.<d>`: standard error of `I_d · d` (mean over RGB), f32.
//! - `backface`: fraction of the vertex's rays whose first hit was a back face, f32.
//! - `state`: u32, 1 valid, 2 invalid and filled from neighbours, 0 unassigned.
//! - `SH.<k>.<c>` (version 2, when the grid has SH data): coefficient
//!   `k ∈ 0..9` of colour `c` of the SH L2 projection of the incident
//!   radiance ([`crate::basis`], float `k·3 + c`), same precision as `I.*`.
//!
//! Header attributes (layer attributes, all required by the loader):
//! `ivgFormatVersion` (i32), `ivgKind` (`volume` | `planar`), `ivgObject`
//! (UTF-8 bytes), `ivgResolution` (i32 × 3: nx, ny, nz), `ivgOrigin`,
//! `ivgBasisU`, `ivgBasisV`, `ivgBasisN`, `ivgExtent` (f32 × 3, see
//! [`crate::grid`] for the vertex-position formula), `ivgOffset` (f32),
//! `ivgBoundsMin`, `ivgBoundsMax` (f32 × 3: world AABB of the vertices),
//! `ivgSamples` (i32, sphere samples per vertex), `ivgPrecision` (`f16` |
//! `f32`), `ivgUnits` (text) and, from version 2, `ivgBases` (text: the
//! comma-separated [`Basis`] names the file's data can reconstruct; the SH
//! channels are present exactly when it lists a basis that needs them).
//!
//! Optional: `ivgSceneOriginX`, `ivgSceneOriginY`, `ivgSceneOriginZ` (f64
//! each), the world position of the scene origin that the f32 layout is
//! relative to ([`ivg_scene::Scene::origin`]: survey coordinates); a file
//! without them (older, or a scene near zero) has origin 0. `ivgSceneHash`
//! (text, 16 hex digits): the content hash, bake settings left out
//! ([`ivg_scene::content_hash::lit_content_hash`]), of the scene the grid
//! was baked for, so grids of another scene are refused rather than drawn;
//! absent in files written without it. Both are the file's [`SceneStamp`].
//!
//! Optional, geometry-aware lookups ([`crate::interpolation`],
//! the bake's relocation): attributes `ivgFilter` (text: `trilinear` |
//! `geometry-aware`), `ivgNormalOffset` and `ivgSideTolerance` (f32, in
//! cells) and `ivgExtrapolation` (f32, `α`), always written; a file without
//! them (older files) gets [`Interpolation::DEFAULT`]'s values. Informational, written by bakes that
//! relocate: `ivgRelocation` (text, the settings). Channels `offset.x`,
//! `offset.y`, `offset.z` (f32): the vertex's virtual offset (where it was
//! baked minus its lattice position, world units), written only when some
//! vertex moved, so a bake without relocation writes a file that readers
//! of format 2 without this feature still read.
//!
//! Optional, `ivgEmissiveDirect` (text: `per-frame` | `baked`, always
//! written): whether the grid leaves the emitters' direct light to the
//! renderer ([`ivg_scene::area_light`]); a file without it was baked with
//! emission in full (`baked`).
//!
//! Version 1 files (no SH channels, no `ivgBases`) still read: their grids
//! hold the paper's 54 values only (bases `paper`, `ambient-cube` and
//! `paper-fit`, which derive from them).
//!
//! Why EXR: named float channels, lossless compression, f16 support that the
//! GPU upload can use directly, and every image tool can inspect the files.
//! Files are written to a temporary name in the target directory and renamed,
//! so a reader never sees half a file. No NaN or infinity is ever written:
//! such a value, or one beyond f16's range when writing f16, is an error.

use exr::prelude::{AttributeValue, Text};
use glam::{DVec3, Vec3};

use crate::basis::{Basis, SH_COEFFICIENTS, SH_FLOATS};
use crate::error::{GridError, Result};
use crate::grid::{
    BakedGrid, DIRECTION_NAMES, FLOATS_PER_VERTEX, GridKind, GridLayout, VertexState,
    irradiance_index,
};
use crate::interpolation::{GridFilter, Interpolation};

/// The grid file format version this crate writes and reads.
pub const FORMAT_VERSION: i32 = 2;

/// The oldest grid format version this crate reads.
pub const OLDEST_VERSION: i32 = 1;

/// The units written in `ivgUnits`.
pub const UNITS: &str = "irradiance vectors in scene radiance units x sr (W/m2 for W/(m2 sr) radiance); positions in scene units (m)";

/// Sample type of the irradiance channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// Half floats: 108 bytes per vertex, what the renderer uploads.
    F16,
    /// Full floats: exact.
    F32,
}

const COLOURS: [&str; 3] = ["R", "G", "B"];
const COMPONENTS: [&str; 3] = ["x", "y", "z"];

/// The name of irradiance channel `(d, c, e)`.
pub fn channel_name(d: usize, c: usize, e: usize) -> String {
    format!("I.{}.{}.{}", DIRECTION_NAMES[d], COLOURS[c], COMPONENTS[e])
}

fn text(s: &str) -> Text {
    // Store UTF-8 bytes one per EXR text byte (EXR text is bytes).
    let latin: String = s.bytes().map(char::from).collect();
    Text::new_or_none(latin).unwrap_or_default()
}

fn untext(t: &Text) -> String {
    String::from_utf8_lossy(t.bytes()).into_owned()
}

fn v3(v: Vec3) -> AttributeValue {
    AttributeValue::FloatVec3((v.x, v.y, v.z))
}

/// The name of SH channel `(k, c)`.
pub fn sh_channel_name(k: usize, c: usize) -> String {
    format!("SH.{k}.{}", COLOURS[c])
}

/// Names of the optional virtual-offset channels (see the module doc).
const OFFSET_CHANNELS: [&str; 3] = ["offset.x", "offset.y", "offset.z"];

/// Names of the optional f64 scene-origin attributes (see the module doc).
const SCENE_ORIGIN: [&str; 3] = ["ivgSceneOriginX", "ivgSceneOriginY", "ivgSceneOriginZ"];
/// Attribute of [`SceneStamp::content_hash`].
const SCENE_HASH: &str = "ivgSceneHash";

/// The scene a grid file was baked for: its world origin (f64; the layout
/// is relative to it) and, where known, its content hash.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneStamp {
    /// World position of the scene origin.
    pub origin: DVec3,
    /// [`ivg_scene::content_hash::lit_content_hash`] of the (simplified)
    /// scene baked; `None` when not recorded.
    pub content_hash: Option<u64>,
}

impl SceneStamp {
    /// A stamp of origin `origin` and no content hash.
    pub const fn at(origin: DVec3) -> SceneStamp {
        SceneStamp {
            origin,
            content_hash: None,
        }
    }

    /// The stamp of `scene` as baked: its origin and content hash.
    pub fn of(scene: &ivg_scene::Scene) -> SceneStamp {
        SceneStamp {
            origin: scene.origin,
            content_hash: Some(ivg_scene::content_hash::lit_content_hash(scene)),
        }
    }
}

/// World AABB of a layout's vertices (its eight corner vertices suffice).
fn bounds(l: &GridLayout) -> (Vec3, Vec3) {
    let [nx, ny, nz] = l.resolution.map(|r| r.saturating_sub(1));
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for k in [0, nz] {
        for j in [0, ny] {
            for i in [0, nx] {
                let p = l.position(i, j, k);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
    }
    (lo, hi)
}

mod read;
mod surface;
mod write;

#[cfg(test)]
use read::read_layer;

pub use read::{read_grid, read_grid_stamped};
pub use surface::{
    MAX_SURFACE_VERTICES, ROW, SURFACE_VERSION, coefficient_channel, read_surface_stamped,
    stage_surface, write_surface,
};
pub use write::{stage_grid, write_grid, write_grid_stamped};

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use exr::prelude::{FlatSamples, Image, WritableImage, f16};
    use glam::DVec3;
    use ivg_scene::EmissiveDirect;
    use ivg_scene::load::openexr::FlatLayer;

    use super::*;

    /// A fixed sequence of floats in `[0, 1)` (a 64-bit LCG).
    fn sequence(seed: u64) -> impl FnMut() -> f32 {
        let mut state = seed;
        move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("ivg-grid-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn grid() -> BakedGrid {
        let layout = GridLayout {
            object: "statue · Λ".into(),
            kind: GridKind::Volume,
            resolution: [3, 2, 4],
            origin: Vec3::new(-1.0, 0.5, 2.0),
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent: Vec3::new(2.0, 1.0, 3.0),
            offset: 0.0,
        };
        let n = layout.vertex_count();
        let mut next = sequence(1);
        let mut r = || (next() - 0.3) * 100.0;
        BakedGrid {
            layout,
            samples_per_vertex: 256,
            irradiance: (0..n).map(|_| std::array::from_fn(|_| r())).collect(),
            sh: (0..n).map(|_| std::array::from_fn(|_| r())).collect(),
            std_error: (0..n).map(|_| std::array::from_fn(|_| r().abs())).collect(),
            backface_ratio: (0..n).map(|v| v as f32 / n as f32).collect(),
            state: (0..n)
                .map(|v| VertexState::from_code(v as u32 % 3).unwrap())
                .collect(),
            relocation: (0..n)
                .map(|v| Vec3::new(v as f32 * 0.01, -0.02, 0.0))
                .collect(),
            interpolation: Interpolation {
                normal_offset: 0.3,
                extrapolation: 0.25,
                ..Interpolation::DEFAULT
            },
            emissive_direct: EmissiveDirect::PerFrame,
        }
    }

    #[test]
    fn round_trip_is_exact_in_f32_and_f16() {
        let g = grid();
        let p = temp("exact.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        assert_eq!(read_grid(&p).unwrap(), g);
        // f16: exactly the f16-rounded values; everything else unchanged.
        write_grid(&p, &g, Precision::F16).unwrap();
        let back = read_grid(&p).unwrap();
        let mut expect = g.clone();
        let round = |x: &mut f32| *x = f16::from_f32(*x).to_f32();
        expect.irradiance.iter_mut().flatten().for_each(round);
        expect.sh.iter_mut().flatten().for_each(round);
        assert_eq!(back, expect);
        // A grid without SH data (read from an old file) writes and reads as such.
        let mut old = g.clone();
        old.sh.clear();
        write_grid(&p, &old, Precision::F32).unwrap();
        let back = read_grid(&p).unwrap();
        assert_eq!(back, old);
        assert_eq!(
            back.bases(),
            [Basis::Paper, Basis::AmbientCube, Basis::PaperFit]
        );
        // No temporary file is left behind (other tests write beside it).
        let leftovers = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(".exact.exr.")
            })
            .count();
        assert_eq!(leftovers, 0);
    }

    #[test]
    fn bad_values_are_refused_before_writing() {
        let mut g = grid();
        g.irradiance[3][7] = f32::NAN;
        let p = temp("nan.exr");
        let e = write_grid(&p, &g, Precision::F32).unwrap_err().to_string();
        assert!(e.contains("vertex 3") && e.contains("not finite"), "{e}");
        assert!(!p.exists());
        let mut g = grid();
        g.irradiance[1][0] = 1e6;
        let e = write_grid(&p, &g, Precision::F16).unwrap_err().to_string();
        assert!(e.contains("f16"), "{e}");
        write_grid(&p, &g, Precision::F32).unwrap();
    }

    #[test]
    fn corrupted_or_mismatched_files_give_clear_errors() {
        let g = grid();
        let p = temp("corrupt.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_grid(&p).unwrap_err().to_string();
        assert!(e.contains("corrupt.exr"), "{e}");
        std::fs::write(&p, b"not an exr at all").unwrap();
        let e = read_grid(&p).unwrap_err().to_string();
        assert!(e.contains("corrupt.exr") && e.contains("EXR"), "{e}");

        // An EXR that is not a grid.
        let img = temp("image.exr");
        exr::prelude::write_rgb_file(&img, 2, 1, |x, _| (x as f32, 2.0, 3.0)).unwrap();
        let e = read_grid(&img).unwrap_err().to_string();
        assert!(e.contains("missing attribute `ivgFormatVersion`"), "{e}");

        // A grid whose header disagrees with its data or version.
        let edit = |f: &dyn Fn(&mut FlatLayer)| {
            let p = temp("edited.exr");
            write_grid(&p, &g, Precision::F32).unwrap();
            let mut layer = read_layer(&p).unwrap();
            f(&mut layer);
            Image::from_layer(layer).write().to_file(&p).unwrap();
            read_grid(&p).unwrap_err().to_string()
        };
        let e = edit(&|l| {
            l.attributes
                .other
                .insert(Text::from("ivgFormatVersion"), AttributeValue::I32(99));
        });
        assert!(e.contains("version 99"), "{e}");
        let e = edit(&|l| {
            l.attributes.other.insert(
                Text::from("ivgResolution"),
                AttributeValue::IntVec3((3, 2, 3)),
            );
        });
        assert!(e.contains("needs 3×6"), "{e}");
        let e = edit(&|l| {
            l.attributes.other.insert(
                Text::from("ivgOrigin"),
                AttributeValue::FloatVec3((0.0, 0.0, 0.0)),
            );
        });
        assert!(e.contains("ivgBoundsMin"), "{e}");
        let e = edit(&|l| {
            l.channel_data
                .list
                .retain(|c| c.name.to_string() != "I.pz.G.y");
        });
        assert!(e.contains("missing channel `I.pz.G.y`"), "{e}");
        let e = edit(&|l| {
            for c in &mut l.channel_data.list {
                if c.name.to_string() == "state" {
                    c.sample_data = FlatSamples::U32(vec![7; 24]);
                }
            }
        });
        assert!(e.contains("code 7"), "{e}");
        let e = edit(&|l| {
            l.attributes.other.insert(
                Text::from("ivgBases"),
                AttributeValue::Text(text("paper,sh-l9")),
            );
        });
        assert!(
            e.contains("edited.exr") && e.contains("ivgBases") && e.contains("`sh-l9`"),
            "{e}"
        );
        let e = edit(&|l| {
            l.channel_data
                .list
                .retain(|c| c.name.to_string() != "SH.4.B");
        });
        assert!(e.contains("missing channel `SH.4.B`"), "{e}");
    }

    /// The scene origin survives in f64 (survey coordinates keep their
    /// millimetres) and the scene's content hash exactly; a file without
    /// them (older) reads with origin 0 and no hash; a malformed hash is a
    /// clear error.
    #[test]
    fn scene_stamp_round_trips_and_defaults_to_zero() {
        let g = grid();
        let p = temp("origin.exr");
        let stamp = SceneStamp {
            origin: DVec3::new(512_345.678, 250.0, 4_123_456.789),
            content_hash: Some(0xfedc_ba98_7654_3210),
        };
        write_grid_stamped(&p, &g, Precision::F32, &stamp).unwrap();
        assert_eq!(read_grid_stamped(&p).unwrap(), (g.clone(), stamp));
        let mut layer = read_layer(&p).unwrap();
        for k in SCENE_ORIGIN.into_iter().chain([SCENE_HASH]) {
            layer.attributes.other.remove(&Text::from(k));
        }
        Image::from_layer(layer.clone())
            .write()
            .to_file(&p)
            .unwrap();
        assert_eq!(read_grid_stamped(&p).unwrap(), (g, SceneStamp::default()));
        layer
            .attributes
            .other
            .insert(Text::from(SCENE_HASH), AttributeValue::Text(text("hello")));
        Image::from_layer(layer).write().to_file(&p).unwrap();
        let e = read_grid_stamped(&p).unwrap_err().to_string();
        assert!(
            e.contains("origin.exr") && e.contains("ivgSceneHash") && e.contains("hello"),
            "{e}"
        );
    }

    /// A version-1 file (the paper's 54 values, no SH channels, no
    /// `ivgBases`) still reads, as a grid of the paper-derived bases.
    #[test]
    fn version_1_files_read_as_paper() {
        let g = grid();
        let p = temp("v1.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        let mut layer = read_layer(&p).unwrap();
        layer
            .channel_data
            .list
            .retain(|c| !c.name.to_string().starts_with("SH."));
        layer.attributes.other.remove(&Text::from("ivgBases"));
        layer
            .attributes
            .other
            .insert(Text::from("ivgFormatVersion"), AttributeValue::I32(1));
        Image::from_layer(layer).write().to_file(&p).unwrap();
        let back = read_grid(&p).unwrap();
        let mut expect = g.clone();
        expect.sh.clear();
        assert_eq!(back, expect);
        assert!(!back.bases().contains(&Basis::ShL2));
        let e = back
            .irradiance_at(Vec3::ZERO, Vec3::Y, Basis::ShL2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("statue") && e.contains("sh-l2"), "{e}");
        back.irradiance_at(Vec3::ZERO, Vec3::Y, Basis::Paper)
            .unwrap();
    }

    /// Files written before geometry-aware lookups (no filter attributes, no
    /// offset channels) read with the default lookup and no offsets; a bake
    /// that moved no vertex writes no offset channel.
    #[test]
    fn files_without_lookup_data_read_with_the_defaults() {
        let mut g = grid();
        g.relocation.clear();
        let p = temp("plain.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        let mut layer = read_layer(&p).unwrap();
        let names: Vec<String> = layer
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        assert!(!names.iter().any(|n| n.starts_with("offset.")), "{names:?}");
        for k in [
            "ivgFilter",
            "ivgNormalOffset",
            "ivgSideTolerance",
            "ivgExtrapolation",
            "ivgEmissiveDirect",
        ] {
            assert!(
                layer.attributes.other.remove(&Text::from(k)).is_some(),
                "{k}"
            );
        }
        Image::from_layer(layer).write().to_file(&p).unwrap();
        let back = read_grid(&p).unwrap();
        assert_eq!(back.interpolation, Interpolation::DEFAULT);
        assert_eq!(back.emissive_direct, EmissiveDirect::Baked);
        assert!(back.relocation.is_empty());
        assert_eq!(back.irradiance, g.irradiance);

        // A bad filter name, emissive direct light or extrapolation is a clear error.
        let error_with = |key: &str, value: AttributeValue| {
            write_grid(&p, &g, Precision::F32).unwrap();
            let mut layer = read_layer(&p).unwrap();
            layer.attributes.other.insert(Text::from(key), value);
            Image::from_layer(layer).write().to_file(&p).unwrap();
            read_grid(&p).unwrap_err().to_string()
        };
        let text = |v: &str| AttributeValue::Text(Text::from(v));
        let e = error_with("ivgFilter", text("nearest"));
        assert!(e.contains("ivgFilter") && e.contains("nearest"), "{e}");
        let e = error_with("ivgEmissiveDirect", text("sometimes"));
        assert!(
            e.contains("ivgEmissiveDirect") && e.contains("per-frame or baked"),
            "{e}"
        );
        let e = error_with("ivgExtrapolation", AttributeValue::F32(2.0));
        assert!(e.contains("extrapolation 2") && e.contains("[0, 1]"), "{e}");
        let e = error_with("ivgExtrapolation", text("half"));
        assert!(e.contains("ivgExtrapolation") && e.contains("f32"), "{e}");
    }
}
