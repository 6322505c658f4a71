//! Decisions taken from the header before the body is read: the slot plan
//! (which vertex property fills which value, which are skipped) and the checks
//! that the declared counts fit the bytes present and the memory budget. Kept
//! apart from the readers so that nothing is allocated before a header passed
//! these checks.

use std::path::Path;

use crate::budget;
use crate::error::{Result, SceneError};

use super::header::{Element, Format, Header, Kind};

/// Rejects headers that declare more than the body can hold, before any allocation.
pub(super) fn check_sizes(
    header: &Header,
    path: &Path,
    body_limit: u64,
    gzipped: bool,
) -> Result<()> {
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

/// Bytes one triangle occupies while loading: its indices (12) and its
/// material id (4).
pub(super) const TRIANGLE_BYTES: u64 = 16;

/// Refuses a header whose declared elements would need more memory than the
/// room left in the budget, before any allocation: vertices by
/// [`vertex_bytes`], each face or strip at least one triangle
/// ([`TRIANGLE_BYTES`]). Returns how many triangles the room holds beside
/// the declared vertices, so that the body can refuse a face whose index
/// list (a fan of `n − 2` triangles) would pass it, as it reads.
pub(super) fn check_budget(header: &Header, plan: &Plan, path: &Path) -> Result<u64> {
    let room = budget::Room::now();
    let mut need: u128 = 0;
    let mut vertex_need: u64 = 0;
    for e in &header.elements {
        let per = match e.name.as_str() {
            "vertex" => vertex_bytes(plan),
            "face" | "tristrips" => TRIANGLE_BYTES,
            _ => 0,
        };
        need += u128::from(per) * u128::from(e.count);
        let need = u64::try_from(need).unwrap_or(u64::MAX);
        if e.name == "vertex" {
            vertex_need = need;
        }
        let what = format!("{} as declared", e.declared());
        room.check(path, &format!("header line {}", e.line), &what, need)?;
    }
    Ok(room.bytes.saturating_sub(vertex_need) / TRIANGLE_BYTES)
}

/// Where a vertex property's value goes.
pub(super) const X: usize = 0;
pub(super) const NX: usize = 3;
pub(super) const RED: usize = 6;
pub(super) const U: usize = 9;
pub(super) const SLOTS: usize = 11;

/// What to do with each element and property, decided from the header.
pub(super) struct Plan {
    /// Per vertex property, the slot it fills (`None`: skipped).
    pub(super) vertex_slots: Vec<Option<usize>>,
    pub(super) has_normals: bool,
    pub(super) has_colors: bool,
    pub(super) has_uvs: bool,
    /// Per colour channel, the factor to [0, 1].
    pub(super) colour_scale: [f64; 3],
    /// Vertex count, for index checks.
    pub(super) vertices: u64,
}

impl Plan {
    pub(super) fn new(header: &Header, path: &Path) -> Result<Plan> {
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
pub(super) fn index_list(e: &Element) -> Option<usize> {
    e.properties.iter().position(|p| {
        matches!(p.kind, Kind::List { .. })
            && matches!(p.name.as_str(), "vertex_indices" | "vertex_index")
    })
}
