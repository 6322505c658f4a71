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

use glam::{DVec3, Vec2, Vec3};

use crate::budget;
use crate::error::{Result, SceneError};
use crate::material::{Material, srgb_to_linear};
use crate::mesh::{Mesh, recentre};
use crate::scene::{Asset, file_stem};

/// The read buffer, and so the longest ASCII line.
const BUFFER_BYTES: usize = 1 << 18;
/// Longest header line accepted.
const MAX_HEADER_LINE: usize = 4096;
/// Longest header accepted.
const MAX_HEADER_BYTES: u64 = 1 << 20;
/// Longest ASCII value accepted.
const MAX_TOKEN_BYTES: usize = 256;
/// Vectors never start larger than this many elements, whatever a header says.
const MAX_PREALLOCATED: u64 = 1 << 20;
/// Deflate's largest expansion ratio: a bound on what a gzip file can hold.
const MAX_DEFLATE_RATIO: u64 = 1032;

/// A PLY scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// The factor that maps a colour channel of this type to [0, 1].
    fn colour_scale(self) -> f64 {
        match self {
            Scalar::U16 => 1.0 / 65535.0,
            Scalar::F32 | Scalar::F64 => 1.0,
            _ => 1.0 / 255.0,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
    /// The header line that declared it.
    line: usize,
}

impl Element {
    fn label(&self, i: u64) -> String {
        format!("{} {i}", self.name)
    }

    fn declared(&self) -> String {
        match self.name.as_str() {
            "vertex" => format!("{} vertices", self.count),
            "face" => format!("{} faces", self.count),
            name => format!("{} `{name}` elements", self.count),
        }
    }

    /// The fewest bytes one element can take in the body.
    fn min_bytes(&self, format: Format) -> u64 {
        self.properties
            .iter()
            .map(|p| match (format, p.kind) {
                // One digit and one separator per value (a list: its count).
                (Format::Ascii, _) => 2,
                (_, Kind::Scalar(t)) => t.size() as u64,
                (_, Kind::List { count, .. }) => count.size() as u64,
            })
            .sum()
    }

    fn property(&self, name: &str) -> Option<usize> {
        self.properties.iter().position(|p| p.name == name)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLe,
    BinaryBe,
}

#[derive(Debug)]
struct Header {
    format: Format,
    elements: Vec<Element>,
    /// Bytes of the header, `end_header` line included.
    bytes: u64,
}

/// A byte source with one reusable buffer: the file, or its decompressed stream.
struct Source {
    inner: Box<dyn Read>,
    buf: Box<[u8]>,
    pos: usize,
    end: usize,
    eof: bool,
}

impl Source {
    fn new(inner: Box<dyn Read>) -> Source {
        Source {
            inner,
            buf: vec![0; BUFFER_BYTES].into_boxed_slice(),
            pos: 0,
            end: 0,
            eof: false,
        }
    }

    fn available(&self) -> usize {
        self.end - self.pos
    }

    /// Moves the unread bytes to the front and reads more after them.
    /// Returns false when no byte was added (end of input).
    fn refill(&mut self) -> io::Result<bool> {
        if self.pos > 0 {
            self.buf.copy_within(self.pos..self.end, 0);
            self.end -= self.pos;
            self.pos = 0;
        }
        if self.eof || self.end == self.buf.len() {
            return Ok(false);
        }
        loop {
            match self.inner.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(false);
                }
                Ok(n) => {
                    self.end += n;
                    return Ok(true);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// Makes at least `n` (≤ the buffer size) bytes available; false at end of input.
    fn ensure(&mut self, n: usize) -> io::Result<bool> {
        while self.available() < n {
            if !self.refill()? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The next header line.
    fn header_line(&mut self) -> io::Result<HeaderLine<'_>> {
        let mut searched = 0;
        loop {
            let unread = &self.buf[self.pos + searched..self.end];
            if let Some(i) = unread.iter().position(|&b| b == b'\n') {
                let start = self.pos;
                let stop = self.pos + searched + i;
                self.pos = stop + 1;
                let taken = (stop + 1 - start) as u64;
                return Ok(HeaderLine::Line(trim_cr(&self.buf[start..stop]), taken));
            }
            searched = self.available();
            if searched > MAX_HEADER_LINE {
                return Ok(HeaderLine::TooLong);
            }
            if !self.refill()? {
                if self.available() == 0 {
                    return Ok(HeaderLine::End);
                }
                let start = self.pos;
                self.pos = self.end;
                let taken = (self.end - start) as u64;
                return Ok(HeaderLine::Line(trim_cr(&self.buf[start..self.end]), taken));
            }
        }
    }
}

/// What [`Source::header_line`] found.
enum HeaderLine<'a> {
    /// A line without its `\n` (or `\r\n`), and the bytes it took.
    Line(&'a [u8], u64),
    /// No `\n` within [`MAX_HEADER_LINE`] bytes.
    TooLong,
    /// The end of input.
    End,
}

fn trim_cr(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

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
    check_budget(&header, &plan, path)?;
    let body = match header.format {
        Format::Ascii => read_body(&mut Ascii::new(&mut src), &header, &plan, path)?,
        Format::BinaryLe => {
            read_body(&mut Binary::<false> { src: &mut src }, &header, &plan, path)?
        }
        Format::BinaryBe => read_body(&mut Binary::<true> { src: &mut src }, &header, &plan, path)?,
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

fn read_header(src: &mut Source, path: &Path) -> Result<Header> {
    let io_err = |e: io::Error| match e.kind() {
        io::ErrorKind::InvalidData | io::ErrorKind::InvalidInput | io::ErrorKind::UnexpectedEof => {
            SceneError::parse(path, "header", format!("corrupt compressed data: {e}"))
        }
        _ => SceneError::io(path, e),
    };
    check_magic(src, path, io_err)?;
    let mut parser = HeaderParser {
        path,
        line_no: 0,
        bytes: 0,
        format: None,
        elements: Vec::new(),
    };
    loop {
        parser.line_no += 1;
        let line = parser.next_line(src, io_err)?;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        if let Some(header) = parser.line(&words, &line)? {
            return Ok(header);
        }
    }
}

/// The first line must be `ply` (an empty file says so).
fn check_magic(
    src: &mut Source,
    path: &Path,
    io_err: impl Fn(io::Error) -> SceneError,
) -> Result<()> {
    if !src.ensure(4).map_err(io_err)? && src.available() == 0 {
        return Err(SceneError::parse(
            path,
            "header line 1",
            "the file is empty (expected a PLY header starting with `ply`)",
        ));
    }
    let head = &src.buf[src.pos..src.end.min(src.pos + 4)];
    if head.starts_with(b"ply") && matches!(head.get(3), None | Some(b'\n' | b'\r')) {
        return Ok(());
    }
    Err(SceneError::parse(
        path,
        "header line 1",
        format!(
            "not a PLY file (expected `ply`, found `{}`)",
            head.escape_ascii()
        ),
    ))
}

/// The header read so far, one line at a time.
struct HeaderParser<'a> {
    path: &'a Path,
    line_no: usize,
    bytes: u64,
    format: Option<Format>,
    elements: Vec<Element>,
}

impl HeaderParser<'_> {
    fn error<T>(&self, message: impl Into<String>) -> Result<T> {
        Err(SceneError::parse(
            self.path,
            format!("header line {}", self.line_no),
            message,
        ))
    }

    /// The next header line as text, within the header's size limits.
    fn next_line(
        &mut self,
        src: &mut Source,
        io_err: impl Fn(io::Error) -> SceneError,
    ) -> Result<String> {
        let line = match src.header_line().map_err(io_err)? {
            HeaderLine::End => return self.error("the file ends before `end_header`"),
            HeaderLine::TooLong => {
                return self.error(format!(
                    "longer than {MAX_HEADER_LINE} bytes (missing `end_header`?)"
                ));
            }
            HeaderLine::Line(line, taken) => {
                self.bytes += taken;
                line
            }
        };
        let Ok(line) = std::str::from_utf8(line) else {
            return self.error("not text (missing `end_header`?)");
        };
        let line = line.to_owned();
        if self.bytes > MAX_HEADER_BYTES {
            return self.error(format!(
                "the header is longer than {MAX_HEADER_BYTES} bytes (missing `end_header`?)"
            ));
        }
        Ok(line)
    }

    /// Takes one line; the finished header after `end_header`.
    fn line(&mut self, words: &[&str], line: &str) -> Result<Option<Header>> {
        match words {
            [] | ["comment" | "obj_info", ..] => {}
            ["ply"] if self.line_no == 1 => {}
            ["format", kind, version] => self.format_line(kind, version)?,
            ["format", ..] => {
                return self.error(format!(
                    "expected `format <ascii|binary_little_endian|binary_big_endian> 1.0`, found `{line}`"
                ));
            }
            ["element", name, count] => self.element_line(name, count)?,
            ["element", ..] => {
                return self.error(format!("expected `element <name> <count>`, found `{line}`"));
            }
            ["property", rest @ ..] => self.property_line(rest, line)?,
            ["end_header"] => {
                let Some(format) = self.format else {
                    return self.error("`end_header` without a `format` line");
                };
                return Ok(Some(Header {
                    format,
                    elements: std::mem::take(&mut self.elements),
                    bytes: self.bytes,
                }));
            }
            [word, ..] => {
                return self.error(format!(
                    "unknown header keyword `{word}` (expected format, comment, obj_info, element, property or end_header)"
                ));
            }
        }
        Ok(None)
    }

    fn format_line(&mut self, kind: &str, version: &str) -> Result<()> {
        if self.format.is_some() {
            return self.error("a second `format` line");
        }
        self.format = Some(match kind {
            "ascii" => Format::Ascii,
            "binary_little_endian" => Format::BinaryLe,
            "binary_big_endian" => Format::BinaryBe,
            other => {
                return self.error(format!(
                    "unknown format `{other}` (expected ascii, binary_little_endian or binary_big_endian)"
                ));
            }
        });
        if !matches!(version, "1.0" | "1") {
            return self.error(format!(
                "unsupported PLY version `{version}` (expected 1.0)"
            ));
        }
        Ok(())
    }

    fn element_line(&mut self, name: &str, count: &str) -> Result<()> {
        if self.format.is_none() {
            return self.error("`element` before the `format` line");
        }
        let Ok(count) = count.parse::<u64>() else {
            return self.error(format!(
                "element `{name}`: count `{count}` is not a non-negative integer"
            ));
        };
        if self.elements.iter().any(|e| e.name == name) {
            return self.error(format!("element `{name}` declared twice"));
        }
        if name == "vertex" && count > u64::from(u32::MAX) {
            return self.error(format!(
                "{count} vertices is more than 32-bit indices can address"
            ));
        }
        self.elements.push(Element {
            name: name.to_owned(),
            count,
            properties: Vec::new(),
            line: self.line_no,
        });
        Ok(())
    }

    fn scalar(&self, t: &str) -> Result<Scalar> {
        match Scalar::parse(t) {
            Some(s) => Ok(s),
            None => self.error(format!(
                "unknown property type `{t}` (expected char, uchar, short, ushort, int, uint, float, double or int8 … float64)"
            )),
        }
    }

    fn property_line(&mut self, rest: &[&str], line: &str) -> Result<()> {
        if self.elements.is_empty() {
            return self.error("`property` before any `element`");
        }
        let (name, kind) = match rest {
            ["list", count, item, name] => {
                let count = self.scalar(count)?;
                if !count.is_integer() {
                    return self.error(format!(
                        "list `{name}`: the count type must be an integer type"
                    ));
                }
                let item = self.scalar(item)?;
                (*name, Kind::List { count, item })
            }
            [ty, name] if *ty != "list" => (*name, Kind::Scalar(self.scalar(ty)?)),
            _ => {
                return self.error(format!(
                    "expected `property <type> <name>` or `property list <count type> <item type> <name>`, found `{line}`"
                ));
            }
        };
        let element = self.elements.last().map_or("", |e| e.name.as_str());
        if self
            .elements
            .last()
            .is_some_and(|e| e.property(name).is_some())
        {
            return self.error(format!(
                "property `{name}` declared twice in element `{element}`"
            ));
        }
        if let Some(e) = self.elements.last_mut() {
            e.properties.push(Property {
                name: name.to_owned(),
                kind,
            });
        }
        Ok(())
    }
}

/// Rejects headers that declare more than the body can hold, before any allocation.
fn check_sizes(header: &Header, path: &Path, body_limit: u64, gzipped: bool) -> Result<()> {
    // An ASCII file's last value needs no separator after it.
    let slack = u128::from(header.format == Format::Ascii);
    let mut need: u128 = 0;
    for e in &header.elements {
        let per = e.min_bytes(header.format);
        need += u128::from(per) * u128::from(e.count);
        if need > u128::from(body_limit) + slack {
            let room = if gzipped {
                format!("the compressed file can hold at most {body_limit} bytes after the header")
            } else {
                format!("only {body_limit} bytes follow the header")
            };
            return Err(SceneError::parse(
                path,
                format!("header line {}", e.line),
                format!(
                    "element `{}` declares {} of at least {per} bytes each, but {room} (truncated file or corrupt header)",
                    e.name,
                    e.declared()
                ),
            ));
        }
    }
    Ok(())
}

/// Bytes that one declared vertex occupies while loading: the f64 position
/// as read, its f32 copy relative to the origin, and the attributes kept.
fn vertex_bytes(plan: &Plan) -> u64 {
    let mut b = 24 + 12;
    if plan.has_normals {
        b += 12;
    }
    if plan.has_colors {
        b += 12;
    }
    if plan.has_uvs {
        b += 8;
    }
    b
}

/// Refuses a header whose declared elements would need more memory than the
/// budget, before any allocation: vertices by [`vertex_bytes`], each face or
/// strip at least one triangle (12 bytes) plus its material id (4).
fn check_budget(header: &Header, plan: &Plan, path: &Path) -> Result<()> {
    let mut need: u128 = 0;
    for e in &header.elements {
        let per = match e.name.as_str() {
            "vertex" => vertex_bytes(plan),
            "face" | "tristrips" => 16,
            _ => 0,
        };
        need += u128::from(per) * u128::from(e.count);
        let need = u64::try_from(need).unwrap_or(u64::MAX);
        let what = format!("{} as declared", e.declared());
        budget::check(path, &format!("header line {}", e.line), &what, need)?;
    }
    Ok(())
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

/// Where a vertex property's value goes.
const X: usize = 0;
const NX: usize = 3;
const RED: usize = 6;
const U: usize = 9;
const SLOTS: usize = 11;

/// What to do with each element and property, decided from the header.
struct Plan {
    /// Per vertex property, the slot it fills (`None`: skipped).
    vertex_slots: Vec<Option<usize>>,
    has_normals: bool,
    has_colors: bool,
    has_uvs: bool,
    /// Per colour channel, the factor to [0, 1].
    colour_scale: [f64; 3],
    /// Vertex count, for index checks.
    vertices: u64,
}

impl Plan {
    fn new(header: &Header, path: &Path) -> Result<Plan> {
        let Some(vertex) = header.elements.iter().find(|e| e.name == "vertex") else {
            return Err(SceneError::parse(path, "header", "no `vertex` element"));
        };
        let at = format!("header line {}", vertex.line);
        let mut slots = vec![None; vertex.properties.len()];
        let mut assign = |names: &[&str], first_slot: usize| {
            assign_slots(vertex, &mut slots, names, first_slot, path, &at)
        };
        if !assign(&["x", "y", "z"], X)? {
            return Err(SceneError::parse(
                path,
                at,
                "element `vertex` lacks property `x`, `y` or `z`",
            ));
        }
        let has_normals = assign(&["nx", "ny", "nz"], NX)?;
        let has_colors = assign(&["red", "green", "blue"], RED)?
            || assign(&["diffuse_red", "diffuse_green", "diffuse_blue"], RED)?;
        let mut has_uvs = false;
        for pair in [
            ["u", "v"],
            ["s", "t"],
            ["texture_u", "texture_v"],
            ["texture_s", "texture_t"],
        ] {
            if assign(&pair, U)? {
                has_uvs = true;
                break;
            }
        }
        let mut colour_scale = [1.0; 3];
        for (i, slot) in slots.iter().enumerate() {
            if let (Some(s @ RED..=8), Kind::Scalar(t)) = (slot, vertex.properties[i].kind) {
                colour_scale[s - RED] = t.colour_scale();
            }
        }
        check_index_lists(header, path)?;
        Ok(Plan {
            vertex_slots: slots,
            has_normals,
            has_colors,
            has_uvs,
            colour_scale,
            vertices: vertex.count,
        })
    }
}

/// Gives the vertex properties `names` the slots from `first_slot` on, if
/// the element has all of them (`Ok(false)` if not); a list among them is an
/// error at `at`.
fn assign_slots(
    vertex: &Element,
    slots: &mut [Option<usize>],
    names: &[&str],
    first_slot: usize,
    path: &Path,
    at: &str,
) -> Result<bool> {
    let found: Vec<Option<usize>> = names.iter().map(|n| vertex.property(n)).collect();
    if found.iter().any(Option::is_none) {
        return Ok(false);
    }
    for (k, i) in found.into_iter().flatten().enumerate() {
        if let Kind::List { .. } = vertex.properties[i].kind {
            return Err(SceneError::parse(
                path,
                at,
                format!(
                    "vertex property `{}` is a list (expected a scalar)",
                    vertex.properties[i].name
                ),
            ));
        }
        slots[i] = Some(first_slot + k);
    }
    Ok(true)
}

/// Every face and strip element has an integer vertex index list.
fn check_index_lists(header: &Header, path: &Path) -> Result<()> {
    for e in &header.elements {
        if e.name == "face" || e.name == "tristrips" {
            let Some(i) = index_list(e) else {
                return Err(SceneError::parse(
                    path,
                    format!("header line {}", e.line),
                    format!(
                        "element `{}` lacks the list property `vertex_indices` (or `vertex_index`)",
                        e.name
                    ),
                ));
            };
            if let Kind::List { item, .. } = e.properties[i].kind
                && !item.is_integer()
            {
                return Err(SceneError::parse(
                    path,
                    format!("header line {}", e.line),
                    format!(
                        "`{}` of element `{}`: the index type must be an integer type",
                        e.properties[i].name, e.name
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The vertex index list of a face or strip element.
fn index_list(e: &Element) -> Option<usize> {
    e.properties.iter().position(|p| {
        matches!(p.kind, Kind::List { .. })
            && matches!(p.name.as_str(), "vertex_indices" | "vertex_index")
    })
}

/// Why reading a value failed; turned into a [`SceneError`] with the element.
enum Fail {
    /// The input ended.
    Eof,
    /// An ASCII line ended before the element's last value.
    EndOfLine,
    /// A malformed value.
    Bad(String),
    /// The reader failed.
    Io(io::Error),
}

impl From<io::Error> for Fail {
    fn from(e: io::Error) -> Fail {
        Fail::Io(e)
    }
}

impl Fail {
    /// Names the property the failure happened at.
    fn at(self, property: &str) -> Fail {
        match self {
            Fail::EndOfLine => Fail::Bad(format!("the line ends before property `{property}`")),
            Fail::Bad(m) => Fail::Bad(format!("property `{property}`: {m}")),
            other => other,
        }
    }

    fn into_error(self, path: &Path, element: &Element, i: u64) -> SceneError {
        let label = element.label(i);
        match self {
            Fail::Eof => SceneError::parse(
                path,
                label,
                format!("file ends early (header declares {})", element.declared()),
            ),
            Fail::EndOfLine => SceneError::parse(path, label, "the line ends early"),
            Fail::Bad(m) => SceneError::parse(path, label, m),
            Fail::Io(e) if e.kind() == io::ErrorKind::UnexpectedEof => SceneError::parse(
                path,
                label,
                format!(
                    "file ends early (header declares {}; the compressed stream is cut short)",
                    element.declared()
                ),
            ),
            Fail::Io(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::InvalidData | io::ErrorKind::InvalidInput
                ) =>
            {
                SceneError::parse(path, label, format!("corrupt data: {e}"))
            }
            Fail::Io(e) => SceneError::io(path, e),
        }
    }
}

type Read1<T> = std::result::Result<T, Fail>;

/// Reads the values of one body format.
trait Decode {
    /// Before each element.
    fn begin(&mut self) -> Read1<()>;
    /// After each element.
    fn end(&mut self) -> Read1<()>;
    fn float(&mut self, t: Scalar) -> Read1<f64>;
    fn int(&mut self, t: Scalar) -> Read1<i64>;
    fn skip(&mut self, t: Scalar, n: u64) -> Read1<()>;
    /// After the last element: whether anything but whitespace follows.
    fn trailing(&mut self) -> Read1<bool>;
}

/// The count of a list, checked non-negative.
fn list_count<D: Decode>(d: &mut D, t: Scalar) -> Read1<u64> {
    let n = d.int(t)?;
    u64::try_from(n).map_err(|_| Fail::Bad(format!("negative list count {n}")))
}

fn skip_property<D: Decode>(d: &mut D, kind: Kind) -> Read1<()> {
    match kind {
        Kind::Scalar(t) => d.skip(t, 1),
        Kind::List { count, item } => {
            let n = list_count(d, count)?;
            d.skip(item, n)
        }
    }
}

fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

fn is_space(b: u8) -> bool {
    is_blank(b) || b == b'\n'
}

/// The ASCII format, one line at a time: [`Decode::begin`] makes the whole
/// line of an element available in the buffer (so values never straddle a
/// refill), and values are scanned within it.
struct Ascii<'a> {
    src: &'a mut Source,
    /// End of the current line in `src.buf` (its `\n`, or the end of input).
    line_end: usize,
}

impl<'a> Ascii<'a> {
    fn new(src: &'a mut Source) -> Ascii<'a> {
        Ascii { src, line_end: 0 }
    }

    /// Skips whitespace, newlines included; false at end of input.
    fn skip_space(&mut self) -> io::Result<bool> {
        loop {
            let buf = &self.src.buf[..self.src.end];
            let mut p = self.src.pos;
            while p < buf.len() && is_space(buf[p]) {
                p += 1;
            }
            self.src.pos = p;
            if p < self.src.end {
                return Ok(true);
            }
            if !self.src.refill()? {
                return Ok(false);
            }
        }
    }

    /// Skips blanks on the current line.
    #[inline]
    fn skip_blanks(&mut self) {
        let line = &self.src.buf[..self.line_end];
        let mut p = self.src.pos;
        while p < line.len() && is_blank(line[p]) {
            p += 1;
        }
        self.src.pos = p;
    }

    /// The next value on the current line, as a range of the buffer.
    #[inline]
    fn token(&mut self) -> Read1<(usize, usize)> {
        self.skip_blanks();
        let start = self.src.pos;
        if start >= self.line_end {
            return Err(if self.line_end == self.src.end && self.src.eof {
                Fail::Eof
            } else {
                Fail::EndOfLine
            });
        }
        let line = &self.src.buf[..self.line_end];
        let mut p = start;
        while p < line.len() && !is_blank(line[p]) {
            p += 1;
        }
        if p - start > MAX_TOKEN_BYTES {
            return Err(Fail::Bad(format!(
                "a value longer than {MAX_TOKEN_BYTES} bytes"
            )));
        }
        self.src.pos = p;
        Ok((start, p))
    }
}

fn show(token: &[u8]) -> String {
    token.escape_ascii().to_string()
}

/// Parses a decimal integer with optional sign; `None` on anything else or overflow.
fn parse_int(t: &[u8]) -> Option<i64> {
    let (neg, digits) = match t.first() {
        Some(b'-') => (true, &t[1..]),
        Some(b'+') => (false, &t[1..]),
        _ => (false, t),
    };
    if digits.is_empty() {
        return None;
    }
    let mut v: i64 = 0;
    for &b in digits {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        v = v.checked_mul(10)?.checked_add(i64::from(d))?;
    }
    Some(if neg { -v } else { v })
}

/// Where `\n` is in `bytes`.
#[inline]
fn find_newline(bytes: &[u8]) -> Option<usize> {
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'\n' {
            return Some(i);
        }
        i += 1;
    }
    None
}

/// Parses a decimal number. Plain decimals of up to 19 significant digits
/// whose value is an exact f64 times a power of ten up to 10²² — what scanners
/// write — take Clinger's fast path (one correctly rounded multiply or divide
/// of exact operands); everything else goes to the standard library.
#[inline]
fn parse_float(t: &[u8]) -> Option<f64> {
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let (neg, mut i) = match t.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    let mut mantissa: u64 = 0;
    let mut digits = 0;
    let mut scale = 0usize;
    let mut seen_dot = false;
    while i < t.len() {
        let b = t[i];
        if b.is_ascii_digit() {
            if digits == 19 {
                return parse_float_slow(t);
            }
            mantissa = mantissa * 10 + u64::from(b - b'0');
            if mantissa != 0 {
                digits += 1;
            }
            if seen_dot {
                scale += 1;
            }
        } else if b == b'.' && !seen_dot {
            seen_dot = true;
        } else {
            return parse_float_slow(t);
        }
        i += 1;
    }
    let has_digit = t.len() > usize::from(neg || t.first() == Some(&b'+')) + usize::from(seen_dot);
    if !has_digit || mantissa >= 1 << 53 || scale > 22 {
        return parse_float_slow(t);
    }
    let v = mantissa as f64 / POW10[scale];
    Some(if neg { -v } else { v })
}

fn parse_float_slow(t: &[u8]) -> Option<f64> {
    std::str::from_utf8(t).ok()?.parse::<f64>().ok()
}

impl Decode for Ascii<'_> {
    fn begin(&mut self) -> Read1<()> {
        if !self.skip_space()? {
            return Err(Fail::Eof);
        }
        let mut searched = 0;
        loop {
            let from = self.src.pos + searched;
            if let Some(i) = find_newline(&self.src.buf[from..self.src.end]) {
                self.line_end = from + i;
                return Ok(());
            }
            searched = self.src.available();
            if !self.src.refill()? {
                if !self.src.eof {
                    return Err(Fail::Bad(format!(
                        "a line longer than {BUFFER_BYTES} bytes"
                    )));
                }
                self.line_end = self.src.end;
                return Ok(());
            }
        }
    }

    fn end(&mut self) -> Read1<()> {
        self.skip_blanks();
        if self.src.pos < self.line_end {
            let (s, e) = self.token()?;
            return Err(Fail::Bad(format!(
                "more values on the line than the header declares (`{}` after the last property)",
                show(&self.src.buf[s..e])
            )));
        }
        // Past the `\n` (or at the end of input).
        self.src.pos = (self.line_end + 1).min(self.src.end);
        Ok(())
    }

    fn float(&mut self, _: Scalar) -> Read1<f64> {
        let (s, e) = self.token()?;
        let t = &self.src.buf[s..e];
        parse_float(t).ok_or_else(|| Fail::Bad(format!("`{}` is not a number", show(t))))
    }

    fn int(&mut self, _: Scalar) -> Read1<i64> {
        let (s, e) = self.token()?;
        let t = &self.src.buf[s..e];
        if let Some(v) = parse_int(t) {
            return Ok(v);
        }
        // Some writers print integers as `3.0`.
        match parse_float(t) {
            Some(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(f as i64),
            _ => Err(Fail::Bad(format!("`{}` is not an integer", show(t)))),
        }
    }

    fn skip(&mut self, _: Scalar, n: u64) -> Read1<()> {
        for _ in 0..n {
            self.token()?;
        }
        Ok(())
    }

    fn trailing(&mut self) -> Read1<bool> {
        Ok(self.skip_space()?)
    }
}

/// The binary formats; `BIG` selects big-endian.
struct Binary<'a, const BIG: bool> {
    src: &'a mut Source,
}

impl<const BIG: bool> Binary<'_, BIG> {
    fn bytes<const N: usize>(&mut self) -> Read1<[u8; N]> {
        if self.src.available() < N && !self.src.ensure(N)? {
            return Err(Fail::Eof);
        }
        let mut a = [0u8; N];
        a.copy_from_slice(&self.src.buf[self.src.pos..self.src.pos + N]);
        self.src.pos += N;
        Ok(a)
    }

    fn value(&mut self, t: Scalar) -> Read1<Value> {
        macro_rules! num {
            ($ty:ty, $n:literal) => {{
                let b = self.bytes::<$n>()?;
                if BIG {
                    <$ty>::from_be_bytes(b)
                } else {
                    <$ty>::from_le_bytes(b)
                }
            }};
        }
        Ok(match t {
            Scalar::I8 => Value::Int(i64::from(num!(i8, 1))),
            Scalar::U8 => Value::Int(i64::from(num!(u8, 1))),
            Scalar::I16 => Value::Int(i64::from(num!(i16, 2))),
            Scalar::U16 => Value::Int(i64::from(num!(u16, 2))),
            Scalar::I32 => Value::Int(i64::from(num!(i32, 4))),
            Scalar::U32 => Value::Int(i64::from(num!(u32, 4))),
            Scalar::F32 => Value::Float(f64::from(num!(f32, 4))),
            Scalar::F64 => Value::Float(num!(f64, 8)),
        })
    }
}

enum Value {
    Int(i64),
    Float(f64),
}

impl<const BIG: bool> Decode for Binary<'_, BIG> {
    fn begin(&mut self) -> Read1<()> {
        Ok(())
    }

    fn end(&mut self) -> Read1<()> {
        Ok(())
    }

    fn float(&mut self, t: Scalar) -> Read1<f64> {
        Ok(match self.value(t)? {
            Value::Int(i) => i as f64,
            Value::Float(f) => f,
        })
    }

    fn int(&mut self, t: Scalar) -> Read1<i64> {
        match self.value(t)? {
            Value::Int(i) => Ok(i),
            Value::Float(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(f as i64),
            Value::Float(f) => Err(Fail::Bad(format!("{f} is not an integer"))),
        }
    }

    fn skip(&mut self, t: Scalar, n: u64) -> Read1<()> {
        let mut left = (t.size() as u64).saturating_mul(n);
        while left > 0 {
            if self.src.available() == 0 && !self.src.refill()? {
                return Err(Fail::Eof);
            }
            let step = left.min(self.src.available() as u64);
            self.src.pos += step as usize;
            left -= step;
        }
        Ok(())
    }

    fn trailing(&mut self) -> Read1<bool> {
        Ok(self.src.ensure(1)?)
    }
}

/// What the body held.
#[derive(Default)]
struct Body {
    positions: Vec<DVec3>,
    normals: Vec<Vec3>,
    colors: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    triangles: Vec<[u32; 3]>,
    short_faces: u64,
    trailing_data: bool,
}

fn capacity(count: u64) -> usize {
    count.min(MAX_PREALLOCATED) as usize
}

fn read_body<D: Decode>(d: &mut D, header: &Header, plan: &Plan, path: &Path) -> Result<Body> {
    let mut body = Body::default();
    let mut polygon: Vec<u32> = Vec::with_capacity(16);
    for e in &header.elements {
        if e.properties.is_empty() {
            // Nothing to read, however many there are.
            continue;
        }
        match e.name.as_str() {
            "vertex" => {
                let n = capacity(e.count);
                body.positions.reserve(n);
                if plan.has_normals {
                    body.normals.reserve(n);
                }
                if plan.has_colors {
                    body.colors = Some(Vec::with_capacity(n));
                }
                if plan.has_uvs {
                    body.uvs = Some(Vec::with_capacity(n));
                }
                for i in 0..e.count {
                    read_vertex(d, e, plan, &mut body).map_err(|f| f.into_error(path, e, i))?;
                }
            }
            "face" | "tristrips" => {
                let strips = e.name == "tristrips";
                let indices = index_list(e).unwrap_or(usize::MAX);
                body.triangles.reserve(capacity(e.count));
                for i in 0..e.count {
                    read_face(d, e, indices, plan.vertices, &mut polygon)
                        .map_err(|f| f.into_error(path, e, i))?;
                    if strips {
                        triangulate_strip(&polygon, &mut body.triangles);
                    } else if polygon.len() < 3 {
                        body.short_faces += 1;
                    } else {
                        for k in 2..polygon.len() {
                            body.triangles
                                .push([polygon[0], polygon[k - 1], polygon[k]]);
                        }
                    }
                }
            }
            _ => {
                for i in 0..e.count {
                    skip_element(d, e).map_err(|f| f.into_error(path, e, i))?;
                }
            }
        }
    }
    body.trailing_data = match d.trailing() {
        Ok(t) => t,
        Err(Fail::Io(e)) => {
            return Err(SceneError::parse(
                path,
                "after the last element",
                format!("corrupt data: {e}"),
            ));
        }
        Err(_) => true,
    };
    Ok(body)
}

fn skip_element<D: Decode>(d: &mut D, e: &Element) -> Read1<()> {
    d.begin()?;
    for p in &e.properties {
        skip_property(d, p.kind).map_err(|f| f.at(&p.name))?;
    }
    d.end()
}

fn read_vertex<D: Decode>(d: &mut D, e: &Element, plan: &Plan, body: &mut Body) -> Read1<()> {
    d.begin()?;
    let mut v = [0f64; SLOTS];
    for (p, slot) in e.properties.iter().zip(&plan.vertex_slots) {
        match (p.kind, *slot) {
            (Kind::Scalar(t), Some(s)) => v[s] = d.float(t).map_err(|f| f.at(&p.name))?,
            (kind, _) => skip_property(d, kind).map_err(|f| f.at(&p.name))?,
        }
    }
    d.end()?;
    let p = DVec3::new(v[X], v[X + 1], v[X + 2]);
    if !p.is_finite() {
        return Err(Fail::Bad(format!("position ({p}) is not finite")));
    }
    body.positions.push(p);
    if plan.has_normals {
        body.normals
            .push(DVec3::new(v[NX], v[NX + 1], v[NX + 2]).as_vec3());
    }
    if let Some(colors) = &mut body.colors {
        let mut c = [0f32; 3];
        for k in 0..3 {
            let x = v[RED + k] * plan.colour_scale[k];
            if !x.is_finite() {
                return Err(Fail::Bad(format!("colour channel {x} is not finite")));
            }
            c[k] = srgb_to_linear(x.clamp(0.0, 1.0) as f32);
        }
        colors.push(Vec3::from_array(c));
    }
    if let Some(uvs) = &mut body.uvs {
        uvs.push(Vec2::new(v[U] as f32, (1.0 - v[U + 1]) as f32));
    }
    Ok(())
}

/// Reads one face (or strip) into `polygon`, indices checked against `vertices`.
fn read_face<D: Decode>(
    d: &mut D,
    e: &Element,
    indices: usize,
    vertices: u64,
    polygon: &mut Vec<u32>,
) -> Read1<()> {
    d.begin()?;
    polygon.clear();
    for (k, p) in e.properties.iter().enumerate() {
        match p.kind {
            Kind::List { count, item } if k == indices => {
                let n = list_count(d, count).map_err(|f| f.at(&p.name))?;
                for _ in 0..n {
                    let i = d.int(item).map_err(|f| f.at(&p.name))?;
                    if i == -1 && e.name == "tristrips" {
                        polygon.push(u32::MAX);
                    } else if i < 0 || i as u64 >= vertices {
                        return Err(Fail::Bad(format!(
                            "vertex index {i} out of range (the file has {vertices} vertices)"
                        )));
                    } else {
                        polygon.push(i as u32);
                    }
                }
            }
            kind => skip_property(d, kind).map_err(|f| f.at(&p.name))?,
        }
    }
    d.end()
}

/// Triangles of a strip whose runs are separated by `u32::MAX` (a `-1` in the file).
fn triangulate_strip(strip: &[u32], out: &mut Vec<[u32; 3]>) {
    for run in strip.split(|&i| i == u32::MAX) {
        for (k, w) in run.windows(3).enumerate() {
            out.push(if k % 2 == 0 {
                [w[0], w[1], w[2]]
            } else {
                [w[1], w[0], w[2]]
            });
        }
    }
}
