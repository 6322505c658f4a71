//! Files for the APO (`.apo`) and the atlas (`.atlas`): little-endian,
//! versioned, checked on load, written atomically.
//!
//! APO file, version 1 (48-byte header, then the node array as is):
//!
//! ```text
//! 0   8  magic  b"IVG-APO\0"
//! 8   4  version (1)
//! 12  4  max_depth D
//! 16 12  origin (3 × f32)
//! 28  4  size (f32)
//! 32  4  node count N
//! 36  4  leaf count
//! 40  4  FNV-1a 32 of the payload
//! 44  4  reserved (0)
//! 48 4N  nodes (u32, see `octree`)
//! ```
//!
//! Atlas file, version 1 (40-byte header):
//!
//! ```text
//! 0   8  magic  b"IVG-ATL\0"
//! 8   4  version (1)
//! 12  4  page size P
//! 16  4  layers L
//! 20  4  triangle count T
//! 24  4  texel density (f32)
//! 28  4  gutter
//! 32  4  FNV-1a 32 of the payload
//! 36  4  reserved (0)
//! 40 24T corner UVs (6 × f32 per triangle)
//!    4T  layer per triangle (u32)
//!  4LP²  texels (u32, see `atlas`)
//! ```
//!
//! A load checks the magic, the version, that the byte count equals the one
//! the header's sizes imply (so truncation is caught before anything is
//! allocated from them), the checksum, and the structure (child pointers,
//! layers, UV ranges); every error names the file. A write goes to
//! `<name>.tmp` beside the target and is renamed over it, so readers never
//! see half a file.
//!
//! Naming: `ivg detail` writes an object's files as [`detail_file`]
//! `(dir, object, "apo")` and `(dir, object, "atlas")`; the detail-folder
//! reader ([`crate::read_detail_folder`]) finds them by the same function.

use std::io::Write;
use std::path::Path;

use glam::Vec3;

use crate::atlas::Atlas;
use crate::error::{ApoError, Result};
use crate::octree::{Apo, LEAF_BIT};

/// APO magic.
pub const APO_MAGIC: [u8; 8] = *b"IVG-APO\0";
/// Atlas magic.
pub const ATLAS_MAGIC: [u8; 8] = *b"IVG-ATL\0";
/// Current version of both formats.
pub const VERSION: u32 = 1;

const APO_HEADER: usize = 48;
const ATLAS_HEADER: usize = 40;

/// `<dir>/<object>.<ext>`, the object name made file-name safe
/// ([`ivg_scene::file_safe_name`]).
pub fn detail_file(dir: &Path, object: &str, ext: &str) -> std::path::PathBuf {
    dir.join(format!("{}.{ext}", ivg_scene::file_safe_name(object)))
}

fn fnv1a(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5u32, |h, &b| {
        (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
    })
}

fn put(out: &mut Vec<u8>, w: u32) {
    out.extend_from_slice(&w.to_le_bytes());
}

fn word(b: &[u8], at: usize) -> u32 {
    let mut w = [0u8; 4];
    w.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(w)
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&tmp);
        return Err(ApoError::io(&tmp, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| ApoError::io(path, e))
}

fn check_header(path: &Path, b: &[u8], magic: &[u8; 8], header: usize, what: &str) -> Result<()> {
    if b.len() < header {
        return Err(ApoError::bad_file(
            path,
            format!(
                "{} bytes, shorter than the {header}-byte {what} header",
                b.len()
            ),
        ));
    }
    if &b[..8] != magic {
        return Err(ApoError::bad_file(
            path,
            format!("not an ivg {what} file (bad magic)"),
        ));
    }
    let version = word(b, 8);
    if version != VERSION {
        return Err(ApoError::bad_file(
            path,
            format!("{what} file version {version}, this build reads version {VERSION}"),
        ));
    }
    Ok(())
}

fn check_length(path: &Path, actual: usize, expected: Option<u64>, sizes: String) -> Result<()> {
    match expected {
        Some(e) if e == actual as u64 => Ok(()),
        Some(e) => Err(ApoError::bad_file(
            path,
            format!("{actual} bytes, but the header ({sizes}) implies {e} (truncated or corrupt)"),
        )),
        None => Err(ApoError::bad_file(
            path,
            format!("header sizes overflow ({sizes})"),
        )),
    }
}

/// Writes `apo` to `path` (atomically).
pub fn write_apo(path: &Path, apo: &Apo) -> Result<()> {
    let mut payload = Vec::with_capacity(apo.nodes.len() * 4);
    for &n in &apo.nodes {
        put(&mut payload, n);
    }
    let leaves = apo.nodes.iter().filter(|&&w| w & LEAF_BIT != 0).count() as u32;
    let mut out = Vec::with_capacity(APO_HEADER + payload.len());
    out.extend_from_slice(&APO_MAGIC);
    put(&mut out, VERSION);
    put(&mut out, apo.max_depth);
    for c in apo.origin.to_array() {
        put(&mut out, c.to_bits());
    }
    put(&mut out, apo.size.to_bits());
    put(&mut out, apo.nodes.len() as u32);
    put(&mut out, leaves);
    put(&mut out, fnv1a(&payload));
    put(&mut out, 0);
    out.extend_from_slice(&payload);
    write_atomic(path, &out)
}

/// Reads and validates an APO file.
pub fn read_apo(path: &Path) -> Result<Apo> {
    let b = std::fs::read(path).map_err(|e| ApoError::io(path, e))?;
    check_header(path, &b, &APO_MAGIC, APO_HEADER, "APO")?;
    let n = word(&b, 32);
    let expected = u64::from(n)
        .checked_mul(4)
        .and_then(|x| x.checked_add(APO_HEADER as u64));
    check_length(path, b.len(), expected, format!("{n} nodes"))?;
    let payload = &b[APO_HEADER..];
    if fnv1a(payload) != word(&b, 40) {
        return Err(ApoError::bad_file(
            path,
            "checksum mismatch: the node array is corrupt",
        ));
    }
    let f = |at: usize| f32::from_bits(word(&b, at));
    let apo = Apo {
        max_depth: word(&b, 12),
        origin: Vec3::new(f(16), f(20), f(24)),
        size: f(28),
        nodes: payload.chunks_exact(4).map(|c| word(c, 0)).collect(),
    };
    let leaves = apo.nodes.iter().filter(|&&w| w & LEAF_BIT != 0).count() as u32;
    if leaves != word(&b, 36) {
        return Err(ApoError::bad_file(
            path,
            format!("{leaves} leaves, the header says {}", word(&b, 36)),
        ));
    }
    apo.validate().map_err(|e| ApoError::bad_file(path, e))?;
    Ok(apo)
}

/// Writes `atlas` to `path` (atomically).
pub fn write_atlas(path: &Path, atlas: &Atlas) -> Result<()> {
    let t = atlas.corner_uvs.len();
    let mut payload = Vec::with_capacity(28 * t + 4 * atlas.texels.len());
    for c in atlas.corner_uvs.iter().flatten().flatten() {
        put(&mut payload, c.to_bits());
    }
    for &l in &atlas.triangle_layers {
        put(&mut payload, l);
    }
    for &x in &atlas.texels {
        put(&mut payload, x);
    }
    let mut out = Vec::with_capacity(ATLAS_HEADER + payload.len());
    out.extend_from_slice(&ATLAS_MAGIC);
    put(&mut out, VERSION);
    put(&mut out, atlas.page_size);
    put(&mut out, atlas.layers);
    put(&mut out, t as u32);
    put(&mut out, atlas.texel_density.to_bits());
    put(&mut out, atlas.gutter);
    put(&mut out, fnv1a(&payload));
    put(&mut out, 0);
    out.extend_from_slice(&payload);
    write_atomic(path, &out)
}

/// Reads and validates an atlas file.
pub fn read_atlas(path: &Path) -> Result<Atlas> {
    let b = std::fs::read(path).map_err(|e| ApoError::io(path, e))?;
    check_header(path, &b, &ATLAS_MAGIC, ATLAS_HEADER, "atlas")?;
    let (page, layers, t) = (word(&b, 12), word(&b, 16), word(&b, 20));
    let texels = u64::from(page)
        .checked_mul(u64::from(page))
        .and_then(|x| x.checked_mul(u64::from(layers)));
    let expected = texels
        .and_then(|x| x.checked_mul(4))
        .and_then(|x| x.checked_add(28 * u64::from(t) + ATLAS_HEADER as u64));
    check_length(
        path,
        b.len(),
        expected,
        format!("{t} triangles, {layers} pages of {page}²"),
    )?;
    let payload = &b[ATLAS_HEADER..];
    if fnv1a(payload) != word(&b, 32) {
        return Err(ApoError::bad_file(
            path,
            "checksum mismatch: the atlas data is corrupt",
        ));
    }
    let t = t as usize;
    let words: Vec<u32> = payload.chunks_exact(4).map(|c| word(c, 0)).collect();
    let (uvs, rest) = words.split_at(6 * t);
    let (tri_layers, texels) = rest.split_at(t);
    let atlas = Atlas {
        page_size: page,
        layers,
        texel_density: f32::from_bits(word(&b, 24)),
        gutter: word(&b, 28),
        corner_uvs: uvs
            .chunks_exact(6)
            .map(|c| {
                let f = |i: usize| f32::from_bits(c[i]);
                [[f(0), f(1)], [f(2), f(3)], [f(4), f(5)]]
            })
            .collect(),
        triangle_layers: tri_layers.to_vec(),
        texels: texels.to_vec(),
    };
    atlas.validate().map_err(|e| ApoError::bad_file(path, e))?;
    Ok(atlas)
}
