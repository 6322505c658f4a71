//! The header: scalar types, elements and their properties, and the parser
//! that reads them line by line up to `end_header`. Every later stage works
//! from the [`Header`] alone, so this is where a malformed header is refused,
//! naming its line.

use std::io;
use std::path::Path;

use crate::error::{Result, SceneError};

use super::source::{HeaderLine, MAX_HEADER_LINE, Source};

/// Longest header accepted.
const MAX_HEADER_BYTES: u64 = 1 << 20;

/// A PLY scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Scalar {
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

    pub(super) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    pub(super) fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// The factor that maps a colour channel of this type to [0, 1].
    pub(super) fn colour_scale(self) -> f64 {
        match self {
            Scalar::U16 => 1.0 / 65535.0,
            Scalar::F32 | Scalar::F64 => 1.0,
            _ => 1.0 / 255.0,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
pub(super) struct Property {
    pub(super) name: String,
    pub(super) kind: Kind,
}

#[derive(Debug)]
pub(super) struct Element {
    pub(super) name: String,
    pub(super) count: u64,
    pub(super) properties: Vec<Property>,
    /// The header line that declared it.
    pub(super) line: usize,
}

impl Element {
    pub(super) fn label(&self, i: u64) -> String {
        format!("{} {i}", self.name)
    }

    pub(super) fn declared(&self) -> String {
        match self.name.as_str() {
            "vertex" => format!("{} vertices", self.count),
            "face" => format!("{} faces", self.count),
            name => format!("{} `{name}` elements", self.count),
        }
    }

    /// The fewest bytes one element can take in the body.
    pub(super) fn min_bytes(&self, format: Format) -> u64 {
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

    pub(super) fn property(&self, name: &str) -> Option<usize> {
        self.properties.iter().position(|p| p.name == name)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Format {
    Ascii,
    BinaryLe,
    BinaryBe,
}

#[derive(Debug)]
pub(super) struct Header {
    pub(super) format: Format,
    pub(super) elements: Vec<Element>,
    /// Bytes of the header, `end_header` line included.
    pub(super) bytes: u64,
}

pub(super) fn read_header(src: &mut Source, path: &Path) -> Result<Header> {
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
