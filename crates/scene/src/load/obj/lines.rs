//! The OBJ text as tobj sees it: a line filter that checks each line before
//! tobj parses it (indices, finite numbers, text rather than binary), so that
//! every error names its line and nothing in a file can make tobj panic; and
//! what tobj's own errors mean at the line they were raised at.

use std::io::{self, BufRead, Read};
use std::path::Path;

use crate::error::{Result, SceneError};

use super::shared::Shared;

/// Statement counts seen by [`ObjLines`].
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Counts {
    pub(super) v: u64,
    vt: u64,
    vn: u64,
    pub(super) f: u64,
    pub(super) polylines: u64,
    pub(super) points: u64,
    /// Whether vertices carry colours, set by the first `v`.
    colored: Option<bool>,
}

/// A [`BufRead`] over the OBJ file that hands tobj one checked line at a
/// time: it counts lines (so tobj's errors can name one), checks what tobj
/// would trust (face indices against the elements defined so far, finite
/// coordinates, text rather than binary), normalises statements tobj splits
/// at a single space (`usemtl`, `mtllib`, `g`, `o` after tabs or
/// indentation) and hides `l` statements, which tobj would make faces of.
/// A failed check is stored in [`Shared::error`] and ends tobj's parse with
/// an I/O error.
pub(super) struct ObjLines<'s, 'a, R> {
    inner: R,
    shared: &'s Shared<'a>,
    raw: Vec<u8>,
    /// The line being served, and how much of it tobj has consumed.
    line: Vec<u8>,
    pos: usize,
    pub(super) counts: Counts,
}

impl<'s, 'a, R: BufRead> ObjLines<'s, 'a, R> {
    pub(super) fn new(inner: R, shared: &'s Shared<'a>) -> Self {
        ObjLines {
            inner,
            shared,
            raw: Vec::new(),
            line: Vec::new(),
            pos: 0,
            counts: Counts::default(),
        }
    }

    fn abort() -> io::Error {
        io::Error::other("obj line check failed")
    }

    fn next_line(&mut self) -> io::Result<()> {
        self.line.clear();
        self.pos = 0;
        if self.shared.error.borrow().is_some() {
            return Err(Self::abort());
        }
        self.raw.clear();
        match self.inner.read_until(b'\n', &mut self.raw) {
            Ok(0) => return Ok(()),
            Ok(_) => {}
            Err(e) => {
                self.shared.fail(SceneError::io(self.shared.obj, e));
                return Err(Self::abort());
            }
        }
        let number = self.shared.line.get() + 1;
        self.shared.line.set(number);
        if self.raw.contains(&0) {
            self.shared.fail(SceneError::parse(
                self.shared.obj,
                format!("line {number}"),
                "binary data (a NUL byte): this is not an OBJ text file",
            ));
            return Err(Self::abort());
        }
        let raw = std::mem::take(&mut self.raw);
        let text = String::from_utf8_lossy(&raw);
        let checked = self.check(&text, number);
        match checked {
            Ok(Some(replacement)) => self.line.extend_from_slice(replacement.as_bytes()),
            Ok(None) => self.line.extend_from_slice(text.as_bytes()),
            Err(e) => {
                self.shared.fail(e);
                self.raw = raw;
                return Err(Self::abort());
            }
        }
        self.raw = raw;
        Ok(())
    }

    /// Checks one line; returns the line to give tobj instead, if any.
    fn check(&mut self, text: &str, number: usize) -> Result<Option<String>> {
        let trimmed = text.trim_start();
        let mut words = trimmed.split_whitespace();
        let Some(keyword) = words.next() else {
            return Ok(None);
        };
        let obj = self.shared.obj;
        let c = &mut self.counts;
        match keyword {
            "v" => check_vertex(obj, c, trimmed, words, number)?,
            "vt" => {
                c.vt += 1;
                return check_texcoord(obj, c.vt, trimmed, words, number);
            }
            "vn" => c.vn += 1,
            "f" => {
                c.f += 1;
                check_face(obj, c, words, number)?;
            }
            "l" => {
                c.polylines += 1;
                return Ok(Some("#\n".into()));
            }
            "p" => c.points += 1,
            "mtllib" | "usemtl" | "g" | "o" => {
                return self.check_name(keyword, trimmed, text, number);
            }
            _ => {}
        }
        Ok(None)
    }

    /// `mtllib`, `usemtl`, `g` or `o`: records the library and unknown
    /// materials; returns the line with one space after the keyword (how
    /// tobj reads it) when it was written otherwise.
    fn check_name(
        &mut self,
        keyword: &str,
        trimmed: &str,
        text: &str,
        number: usize,
    ) -> Result<Option<String>> {
        let obj = self.shared.obj;
        let after = &trimmed[keyword.len()..];
        let rest = after.trim();
        if keyword == "mtllib" {
            self.shared.mtllib.replace(rest.to_string());
        }
        if keyword == "usemtl" && !rest.is_empty() {
            let known = self.shared.material_names.borrow().contains(rest);
            if !known {
                let mut unknown = self.shared.unknown_materials.borrow_mut();
                if !unknown.iter().any(|(n, _)| n == rest) {
                    unknown.push((rest.to_string(), number));
                }
            }
        }
        if keyword == "usemtl" && rest.is_empty() {
            return Err(SceneError::parse(
                obj,
                format!("line {number}: usemtl"),
                "names no material",
            ));
        }
        let canonical = trimmed.len() == text.len() && after.starts_with(' ');
        if !canonical {
            return Ok(Some(format!("{keyword} {rest}\n")));
        }
        Ok(None)
    }
}

/// A `v` line (`words` after the keyword): finite coordinates (divided by a
/// `w`), a colour of three numbers on all vertices or on none.
fn check_vertex<'w>(
    obj: &Path,
    c: &mut Counts,
    trimmed: &str,
    mut words: impl Iterator<Item = &'w str>,
    number: usize,
) -> Result<()> {
    c.v += 1;
    let xyz = parse_floats::<3>(&mut words);
    // Up to four more words (w, or r g b), without allocating:
    // this runs once per vertex of a scan.
    let mut more = [""; 4];
    let mut n_more = 0;
    for w in words {
        if let Some(slot) = more.get_mut(n_more) {
            *slot = w;
        }
        n_more += 1;
    }
    let rest = &more[..n_more.min(4)];
    if let Some(mut p) = xyz {
        if let [w] = *rest
            && let Ok(w) = w.parse::<f64>()
            && w != 0.0
        {
            p = p.map(|x| x / w);
        }
        if !p.iter().all(|x| x.is_finite()) {
            return Err(SceneError::parse(
                obj,
                format!("line {number}: vertex {}", c.v),
                format!(
                    "coordinate is not finite ({})",
                    trimmed[1..].trim_end().trim_start()
                ),
            ));
        }
    }
    let colored = rest.len() >= 3;
    // tobj skips a colour it cannot parse, which would shift the
    // colours of all later vertices.
    if colored
        && !rest[..3]
            .iter()
            .all(|w| w.parse::<f64>().is_ok_and(f64::is_finite))
    {
        return Err(SceneError::parse(
            obj,
            format!("line {number}: vertex {}", c.v),
            format!("colour `{}` is not three numbers", rest[..3].join(" ")),
        ));
    }
    match c.colored {
        None => c.colored = Some(colored),
        Some(first) if first != colored => {
            return Err(SceneError::parse(
                obj,
                format!("line {number}: vertex {}", c.v),
                if first {
                    "the first vertex has a colour and this one has none: all or none must"
                } else {
                    "the first vertex has no colour and this one has one: all or none must"
                },
            ));
        }
        Some(_) => {}
    }
    Ok(())
}

/// Texture coordinate number `vt`: finite; `vt u` becomes `vt u 0`.
fn check_texcoord<'w>(
    obj: &Path,
    vt: u64,
    trimmed: &str,
    mut words: impl Iterator<Item = &'w str>,
    number: usize,
) -> Result<Option<String>> {
    // `vt u` is legal (v defaults to 0) but tobj needs two numbers.
    let mut probe = trimmed.split_whitespace().skip(1);
    if let (Some(u), None) = (probe.next(), probe.next())
        && u.parse::<f64>().is_ok_and(f64::is_finite)
    {
        return Ok(Some(format!("vt {u} 0\n")));
    }
    if let Some(uv) = parse_floats::<2>(&mut words)
        && !uv.iter().all(|x| x.is_finite())
    {
        return Err(SceneError::parse(
            obj,
            format!("line {number}: texture coordinate {vt}"),
            "value is not finite",
        ));
    }
    Ok(None)
}

/// Face number `c.f`: at least three corners, each naming elements read so far.
fn check_face<'w>(
    obj: &Path,
    c: &Counts,
    words: impl Iterator<Item = &'w str>,
    number: usize,
) -> Result<()> {
    let counts = *c;
    let mut corners = 0;
    for corner in words {
        corners += 1;
        check_corner(corner, &counts).map_err(|message| {
            SceneError::parse(obj, format!("line {number}: face {}", counts.f), message)
        })?;
    }
    if corners < 3 {
        return Err(SceneError::parse(
            obj,
            format!("line {number}: face {}", counts.f),
            format!("{corners} corner(s); a face needs at least 3"),
        ));
    }
    Ok(())
}

impl<R: BufRead> Read for ObjLines<'_, '_, R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for ObjLines<'_, '_, R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        if self.pos >= self.line.len() {
            self.next_line()?;
        }
        Ok(&self.line[self.pos..])
    }

    fn consume(&mut self, amt: usize) {
        self.pos = (self.pos + amt).min(self.line.len());
    }
}

/// The first `N` words as numbers, or `None` when one is missing or not a
/// number (tobj reports those).
fn parse_floats<'w, const N: usize>(words: &mut impl Iterator<Item = &'w str>) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    for x in &mut out {
        *x = words.next()?.parse().ok()?;
    }
    Some(out)
}

/// Checks one face corner (`v`, `v/vt`, `v//vn`, `v/vt/vn`) against the
/// elements defined before it. Strict on purpose: the OBJ format refers back
/// to defined elements, and tobj's own bounds checks overflow on large
/// negative indices.
fn check_corner(corner: &str, counts: &Counts) -> std::result::Result<(), String> {
    let mut parts = 0;
    for (k, part) in corner.split('/').enumerate() {
        parts += 1;
        let (count, what) = match k {
            0 => (counts.v, "vertex"),
            1 => (counts.vt, "texture coordinate"),
            2 => (counts.vn, "normal"),
            _ => break,
        };
        if part.is_empty() {
            if k == 0 {
                return Err(format!("corner `{corner}` has no vertex index"));
            }
            continue;
        }
        let Ok(i) = part.parse::<i64>() else {
            return Err(format!(
                "corner `{corner}`: `{part}` is not an integer index"
            ));
        };
        let in_range = if i > 0 {
            i.unsigned_abs() <= count
        } else {
            i < 0 && i.unsigned_abs() <= count
        };
        if !in_range {
            return Err(format!(
                "corner `{corner}`: {what} index {i} is out of range ({count} {what}(s) defined before this line; \
                 indices start at 1, negative ones count back from the last)"
            ));
        }
    }
    if parts > 3 {
        return Err(format!(
            "corner `{corner}` is not v, v/vt, v//vn or v/vt/vn"
        ));
    }
    Ok(())
}

/// What tobj's error kinds mean for the line they were raised at.
pub(super) fn describe_tobj_error(e: tobj::LoadError) -> String {
    use tobj::LoadError as E;
    match e {
        E::PositionParseError => {
            "expected `v x y z` (three numbers, then optionally w or r g b)".into()
        }
        E::ScalingByZeroError => "vertex weight w is zero".into(),
        E::ColorParseError => "vertex colour needs three numbers (`v x y z r g b`)".into(),
        E::NormalParseError => "expected `vn x y z` (three numbers)".into(),
        E::TexcoordParseError => "expected `vt u v` (two numbers)".into(),
        E::FaceParseError => "malformed face: expected corners v, v/vt, v//vn or v/vt/vn".into(),
        E::MaterialParseError => "malformed `usemtl`: expected a material name".into(),
        E::FaceVertexOutOfBounds
        | E::FaceTexCoordOutOfBounds
        | E::FaceNormalOutOfBounds
        | E::FaceColorOutOfBounds => format!("{e} (in the faces before this line)"),
        other => other.to_string(),
    }
}
