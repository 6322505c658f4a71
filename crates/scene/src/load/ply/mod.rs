//! Stanford PLY: ASCII, binary little- and big-endian, plain or gzip-compressed
//! (`.ply.gz`, detected by the gzip magic bytes, not the extension).
//!
//! # What is read
//!
//! A PLY file is a text header followed by a body:
//!
//! ```text
//! ply
//! format binary_little_endian 1.0     (or ascii / binary_big_endian)
//! comment ...                         (comment and obj_info lines are ignored)
//! element vertex 437645
//! property float x                    (any scalar type, for any property)
//! property list uchar int vertex_indices
//! end_header
//! <element 0 of the first element type> <element 1> ... <then the next type>
//! ```
//!
//! Scalar types are `char uchar short ushort int uint float double` and their
//! sized aliases `int8 uint8 int16 uint16 int32 uint32 float32 float64`. In the
//! binary formats each element is its properties back to back (a list is its
//! count followed by that many items), no padding; in ASCII each element is
//! one line of whitespace-separated values (a missing or extra value on a line
//! is an error naming the element, rather than a silent shift of everything
//! after it).
//!
//! From the `vertex` element: `x y z` (required, read as `f64` and recentred
//! with `mesh::recentre` so survey coordinates keep millimetres),
//! `nx ny nz` (optional), `red green blue` or `diffuse_red diffuse_green
//! diffuse_blue` (optional; integer types are normalised by their maximum —
//! 255 for `uchar`, 65535 for `ushort`, 255 otherwise — float types are taken
//! as 0–1; either way clamped to [0, 1] and decoded from sRGB to linear into
//! [`Mesh::colors`]), and texture coordinates `u v`, `s t`, `texture_u
//! texture_v` or `texture_s texture_t` (v flipped to the glTF convention, v
//! down). From the `face` element: the list `vertex_indices` (or
//! `vertex_index`), any count and index integer types, polygons triangulated
//! as fans around their first vertex. A `tristrips` element (old Stanford
//! range scans) is read as triangle strips with `-1` restarts. Every other
//! element and property, lists included, is skipped. A file without faces (a
//! point cloud) loads as a mesh without triangles, which a scene refuses.
//!
//! # Repairs and errors
//!
//! Faces with fewer than three vertices (list counts 0, 1, 2) are skipped
//! and counted in a warning rather than failing the file: scanners write
//! them and they carry no area. Indices are checked against the declared
//! vertex count as they are read, so a negative or huge index is an error
//! naming its face (the file's face number, not the triangle's). Data after
//! the last element is ignored with a warning. Then [`Mesh::finish`] drops
//! zero-area triangles and computes normals if the file had none; its
//! repairs become the asset's warnings.
//!
//! Errors are [`SceneError::Parse`] whose element is `header line N`,
//! `vertex N`, `face N` (or `<element name> N`), zero-based for elements and
//! one-based for header lines. A body that ends early reads
//! `vertex 1234: file ends early (header declares 437645 vertices)`; for an
//! uncompressed binary file whose size is known, a body too short for the
//! declared vertices is already refused at their `element` header line.
//!
//! # Why it is written this way
//!
//! Scans are large (tens of millions of faces) and often ASCII, so the body is
//! read through one fixed buffer by a hand-rolled byte tokenizer, with no
//! per-line `String`s; gzip is decompressed as a stream into the same buffer.
//! Memory is bounded by what the file really holds: before any allocation,
//! the minimum size of the declared elements is compared with the bytes after
//! the header (for gzip, with the most that the compressed size can expand
//! to, 1032:1 for deflate), and vectors start at a capped capacity and grow
//! only as elements actually arrive. An ASCII line must fit the 256 KiB
//! buffer; a header line, 4 KiB; the whole header, 1 MiB. The declared
//! counts are also checked against the memory budget (`crate::budget`:
//! `vertices · bytes kept per vertex + faces · 16`) before the body is read,
//! and a gzip stream is always read to its end so that its CRC-32 and
//! length trailers are verified.

use std::io::{self, Read, Seek, SeekFrom};
use std::path::Path;

use crate::budget;
use crate::error::{Result, SceneError};
use crate::material::Material;
use crate::mesh::{Mesh, recentre};
use crate::scene::{Asset, file_stem};

mod ascii;
mod binary;
mod body;
mod header;
mod plan;
mod source;

use ascii::Ascii;
use binary::Binary;
use body::{Body, read_body};
use header::{Format, read_header};
use plan::{Plan, check_budget, check_sizes};
use source::Source;

/// Deflate's largest expansion ratio: a bound on what a gzip file can hold.
const MAX_DEFLATE_RATIO: u64 = 1032;

/// Loads a PLY or gzip-compressed PLY file as one mesh with the default material.
pub fn load(path: &Path) -> Result<Asset> {
    let (mut src, gzipped, file_len) = open(path)?;
    let header = read_header(&mut src, path)?;
    let body_limit = if gzipped {
        file_len.saturating_mul(MAX_DEFLATE_RATIO)
    } else {
        file_len
    }
    .saturating_sub(header.bytes);
    check_sizes(&header, path, body_limit, gzipped)?;

    let plan = Plan::new(&header, path)?;
    let max_triangles = check_budget(&header, &plan, path)?;
    let body = match header.format {
        Format::Ascii => read_body(
            &mut Ascii::new(&mut src),
            &header,
            &plan,
            path,
            max_triangles,
        )?,
        Format::BinaryLe => read_body(
            &mut Binary::<false> { src: &mut src },
            &header,
            &plan,
            path,
            max_triangles,
        )?,
        Format::BinaryBe => read_body(
            &mut Binary::<true> { src: &mut src },
            &header,
            &plan,
            path,
            max_triangles,
        )?,
    };
    if gzipped {
        verify_gzip_trailer(&mut src, path)?;
    }
    body_asset(body, path)
}

/// Opens the file, decompressing when it starts with the gzip magic bytes;
/// returns the source, whether it is gzipped, and the file's length.
fn open(path: &Path) -> Result<(Source, bool, u64)> {
    let io_err = |e| SceneError::io(path, e);
    let (mut file, file_len) = budget::open_regular(path)?;
    let mut magic = [0u8; 2];
    let mut got = 0;
    while got < 2 {
        match file.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(io_err(e)),
        }
    }
    file.seek(SeekFrom::Start(0)).map_err(io_err)?;
    let gzipped = got == 2 && magic == [0x1f, 0x8b];
    let inner: Box<dyn Read> = if gzipped {
        Box::new(flate2::read::MultiGzDecoder::new(file))
    } else {
        Box::new(file)
    };
    Ok((Source::new(inner), gzipped, file_len))
}

/// The body read as one finished mesh with the default material, and the
/// warnings about what was skipped or repaired.
fn body_asset(body: Body, path: &Path) -> Result<Asset> {
    let mut warnings = Vec::new();
    if body.trailing_data {
        warnings.push(format!(
            "{}: data after the last element ignored",
            path.display()
        ));
    }
    if body.short_faces > 0 {
        warnings.push(format!(
            "{}: skipped {} face(s) with fewer than 3 vertices",
            path.display(),
            body.short_faces
        ));
    }
    if u32::try_from(body.triangles.len()).is_err() {
        return Err(SceneError::invalid(
            path,
            format!(
                "{} triangles is more than ivg can index",
                body.triangles.len()
            ),
        ));
    }
    let (positions, origin) = recentre(&body.positions);
    drop(body.positions);
    let mesh = Mesh {
        name: file_stem(path),
        origin,
        positions,
        normals: body.normals,
        uvs: body.uvs,
        colors: body.colors,
        triangles: body.triangles,
        ..Mesh::default()
    };
    let (mesh, repairs) = mesh.finish(path)?;
    warnings.extend(repairs.warnings(path));
    Ok(Asset {
        meshes: vec![mesh],
        materials: vec![Material::default()],
        warnings,
        ..Asset::default()
    })
}

/// Reads a gzip stream to its end, so that flate2 checks the CRC-32 and the
/// length in the trailer: a flipped bit or a cut-off file is an error, not
/// silently wrong geometry. Data after the last element is skipped through
/// the one buffer (bounded memory).
fn verify_gzip_trailer(src: &mut Source, path: &Path) -> Result<()> {
    loop {
        src.pos = src.end;
        match src.refill() {
            Ok(true) => {}
            Ok(false) => return Ok(()),
            Err(e) => {
                return Err(SceneError::parse(
                    path,
                    "gzip stream",
                    format!("corrupt or truncated compressed data: {e}"),
                ));
            }
        }
    }
}
