//! The body, element by element, into positions, attributes and triangles
//! (faces as fans, strips with `-1` restarts). Written once against
//! [`Decode`], which the ASCII and binary readers implement, so that both
//! formats share every check and every error message.

use std::io;
use std::path::Path;

use glam::{DVec3, Vec2, Vec3};

use crate::error::{Result, SceneError};
use crate::material::srgb_to_linear;

use super::header::{Element, Header, Kind, Scalar};
use super::plan::{NX, Plan, RED, SLOTS, U, X, index_list};

/// Why reading a value failed; turned into a [`SceneError`] with the element.
pub(super) enum Fail {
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

pub(super) type Read1<T> = std::result::Result<T, Fail>;

/// Reads the values of one body format.
pub(super) trait Decode {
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

/// What the body held.
#[derive(Default)]
pub(super) struct Body {
    pub(super) positions: Vec<DVec3>,
    pub(super) normals: Vec<Vec3>,
    pub(super) colors: Option<Vec<Vec3>>,
    pub(super) uvs: Option<Vec<Vec2>>,
    pub(super) triangles: Vec<[u32; 3]>,
    pub(super) short_faces: u64,
    pub(super) trailing_data: bool,
}

/// The declared count, reserved exactly: the header passed the budget
/// (`check_budget`), and an exact reservation keeps a vector from doubling
/// past what was checked.
fn capacity(count: u64) -> usize {
    usize::try_from(count).unwrap_or(usize::MAX)
}

/// Reads every element; `max_triangles` is what the memory budget holds
/// beside the vertices (`check_budget`): a face list whose fan would pass
/// it is refused before its indices are read.
pub(super) fn read_body<D: Decode>(
    d: &mut D,
    header: &Header,
    plan: &Plan,
    path: &Path,
    max_triangles: u64,
) -> Result<Body> {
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
                body.positions.reserve_exact(n);
                if plan.has_normals {
                    body.normals.reserve_exact(n);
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
                body.triangles.reserve_exact(capacity(e.count));
                for i in 0..e.count {
                    // Room for this face's indices and its fan: what the
                    // budget holds less the triangles so far and one
                    // triangle for each face still to come.
                    let left = max_triangles
                        .saturating_sub(body.triangles.len() as u64)
                        .saturating_sub(e.count - i - 1);
                    read_face(d, e, indices, plan.vertices, left, &mut polygon)
                        .map_err(|f| f.into_error(path, e, i))?;
                    if strips {
                        triangulate_strip(&polygon, &mut body.triangles);
                    } else if polygon.len() < 3 {
                        body.short_faces += 1;
                    } else {
                        grow(&mut body.triangles, polygon.len() - 2, max_triangles);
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

/// Makes room for `more` triangles, growing by a quarter rather than
/// doubling (never past `max`), so that capacity stays near what the budget
/// was checked for.
fn grow(triangles: &mut Vec<[u32; 3]>, more: usize, max: u64) {
    let need = triangles.len() + more;
    if need > triangles.capacity() {
        let quarter = (triangles.len() / 4).max(1024);
        let target = need.max(triangles.len() + quarter);
        let target = target.min(usize::try_from(max).unwrap_or(usize::MAX).max(need));
        triangles.reserve_exact(target - triangles.len());
    }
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

/// Reads one face (or strip) into `polygon`, indices checked against
/// `vertices`; a list of more than `max_triangles + 2` indices is refused
/// from its count, before it is read (its fan would not fit the budget).
fn read_face<D: Decode>(
    d: &mut D,
    e: &Element,
    indices: usize,
    vertices: u64,
    max_triangles: u64,
    polygon: &mut Vec<u32>,
) -> Read1<()> {
    d.begin()?;
    polygon.clear();
    for (k, p) in e.properties.iter().enumerate() {
        match p.kind {
            Kind::List { count, item } if k == indices => {
                let n = list_count(d, count).map_err(|f| f.at(&p.name))?;
                if n > max_triangles.saturating_add(2) {
                    let need = n.saturating_mul(4 + super::plan::TRIANGLE_BYTES);
                    let room = crate::budget::Room::now();
                    return Err(Fail::Bad(format!(
                        "property `{}`: {}",
                        p.name,
                        crate::budget::refusal(
                            &format!(
                                "a list of {n} vertex indices (a fan of {} triangles)",
                                n - 2
                            ),
                            need,
                            max_triangles.saturating_mul(super::plan::TRIANGLE_BYTES),
                            &room.budget
                        )
                    )));
                }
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
