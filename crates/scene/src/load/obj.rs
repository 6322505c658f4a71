//! Wavefront OBJ meshes and their MTL materials.
//!
//! Layout of the result: one [`Mesh`] per file, named after the file, with
//! one [`crate::MeshGroup`] per OBJ group or object (`g`/`o`; consecutive
//! pieces of the same group split only by `usemtl` stay one group, since
//! materials are per triangle anyway). Polygons are fan-triangulated, and
//! each distinct `v/vt/vn` corner becomes one vertex so that normals and
//! texture coordinates line up with positions. Positions are read as `f64`
//! and recentred (`mesh::recentre`); texture coordinates are stored
//! as `(u, 1 - v)`, because OBJ's `v` points up and ivg's (glTF's) points
//! down. `v x y z r g b` vertex colours are sRGB-encoded display values in
//! every exporter we know of (MeshLab, scanner software) and are decoded to
//! linear.
//!
//! Materials, one per `newmtl` of the libraries named by `mtllib`, in file
//! order, then [`Material::default`] once if some faces have no (known)
//! material: `Kd` → base colour (linear, as written), `map_Kd` → base-colour
//! texture (sRGB), `Ke` → emission (how the McGuire Cornell boxes define their
//! light), `map_Ke` → emission texture (sRGB), `bump`/`map_bump` → a
//! [`NormalMapKind::Bump`] height map scaled by its `-bm` option (1 without),
//! `norm`/`map_Kn` → a [`NormalMapKind::TangentSpace`] normal map (preferred
//! when a material has both). Texture paths are relative to the MTL file;
//! backslashes are read as separators, and a name that matches no file is
//! looked up ignoring case (OBJ files authored on Windows, such as Sponza,
//! name `SP_LUK.JPG` for `sp_luk.JPG`), then by its file name alone next to
//! the MTL file (exporters write absolute paths of the author's machine).
//! Each image file is decoded once; a file used both as colour (sRGB) and as
//! height (linear) appears twice in [`Asset::textures`] with the same texels.
//!
//! Why not tobj's own MTL parser: it panics on `Kd 0.5` (a legal one-value
//! colour), rejects `d -halo 0.5`, drops `Ke`/`norm`/`map_Ke` options into an
//! unparsed map and reports errors without a line. The MTL format is small,
//! so it is read here; tobj reads the OBJ itself through `ObjLines`, a line
//! filter that checks each line first so that every error names its line and
//! nothing a file holds can make tobj panic or overflow (indices out of range,
//! `v nan 0 0`, binary data).
//!
//! Errors ([`SceneError::Parse`]) name the OBJ or MTL file, the line and the
//! statement. A file without a single triangle (empty, only points or lines)
//! is [`SceneError::Invalid`]: an OBJ is read for its surface, and an empty
//! asset would only fail later, further from the cause. `l` (polyline) and
//! `p` (point) statements are skipped with a warning.

use std::cell::{Cell, RefCell};
use std::collections::{HashMap, HashSet};
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Component, Path, PathBuf};

use glam::{DVec3, Vec2, Vec3};

use crate::error::{Result, SceneError};
use crate::load::texture::read_image;
use crate::material::{ColorSpace, Material, NormalMap, NormalMapKind, Texture, srgb_to_linear};
use crate::mesh::{Mesh, MeshGroup, recentre};
use crate::scene::{Asset, file_stem};

/// Loads an OBJ file, its MTL material libraries and their textures.
pub fn load(path: &Path) -> Result<Asset> {
    let (file, len) = crate::budget::open_regular(path)?;
    // An OBJ declares no counts: its text bounds what it holds. A typical
    // vertex line (~30 bytes) becomes ~60 bytes of parsed and final mesh
    // data, a face line about as much: 4× the file is the estimate checked
    // (an underestimate for the tersest files, so real scans are not refused).
    crate::budget::check(path, "file", "an OBJ of this size", len.saturating_mul(4))?;
    let shared = Shared::new(path);
    let mut lines = ObjLines::new(BufReader::with_capacity(1 << 16, file), &shared);
    // `..Default::default()` covers fields that tobj's optional features add.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let parsed = tobj::load_obj_buf(&mut lines, &options, |_| shared.load_libraries());
    let counts = lines.counts;
    if let Some(e) = shared.error.take() {
        return Err(e);
    }
    let (models, _) = parsed.map_err(|e| {
        SceneError::parse(
            path,
            format!("line {}", shared.line.get()),
            describe_tobj_error(e),
        )
    })?;
    let mut warnings = parse_warnings(path, &shared, &counts);
    let library = shared.materials.take();
    let mut geometry = Geometry::default();
    // By value, so that each model's arrays are freed once copied.
    for model in models {
        geometry.add(path, &model, &mut warnings)?;
    }
    if geometry.triangles.is_empty() {
        return Err(SceneError::invalid(
            path,
            format!(
                "the file holds no triangles ({} vertices, {} faces): ivg reads OBJ surfaces only",
                counts.v, counts.f
            ),
        ));
    }
    let mut asset = Asset::default();
    let material_ids = materials(&library, &geometry, &mut asset, &mut warnings)?;
    let mesh = finished_mesh(path, geometry, material_ids, &mut warnings)?;
    asset.meshes.push(mesh);
    asset.warnings = warnings;
    Ok(asset)
}

/// The warnings of the parse: skipped statements, unknown material names.
fn parse_warnings(path: &Path, shared: &Shared<'_>, counts: &Counts) -> Vec<String> {
    let mut warnings = shared.warnings.take();
    if counts.polylines > 0 || counts.points > 0 {
        warnings.push(format!(
            "{}: skipped {} polyline (`l`) and {} point (`p`) statement(s): ivg reads surfaces only",
            path.display(),
            counts.polylines,
            counts.points
        ));
    }
    let unknown = shared.unknown_materials.take();
    if !unknown.is_empty() {
        let list: Vec<String> = unknown
            .iter()
            .map(|(name, line)| format!("`{name}` (line {line})"))
            .collect();
        warnings.push(format!(
            "{}: usemtl names no material of its libraries: {}; those faces use the default material",
            path.display(),
            list.join(", ")
        ));
    }
    warnings
}

/// Converts the libraries' materials into `asset` (with a default material
/// last when some face has none or names none) and returns each triangle's
/// material index.
fn materials(
    library: &[MtlMaterial],
    geometry: &Geometry,
    asset: &mut Asset,
    warnings: &mut Vec<String>,
) -> Result<Vec<u32>> {
    let needs_default = geometry.material_ids.iter().any(Option::is_none)
        || geometry
            .material_ids
            .iter()
            .any(|id| id.is_some_and(|i| i >= library.len()));
    let default_id = library.len() as u32;
    let material_ids = geometry
        .material_ids
        .iter()
        .map(|id| match id {
            Some(i) if *i < library.len() => *i as u32,
            _ => default_id,
        })
        .collect();

    let mut textures = TextureCache::default();
    for m in library {
        asset.materials.push(m.to_material(&mut textures)?);
    }
    if needs_default {
        asset.materials.push(Material::default());
    }
    warnings.extend(textures.inexact_warnings());
    asset.textures = textures.textures;
    Ok(material_ids)
}

/// The mesh of `geometry`, recentred and repaired; an error when no
/// triangle has area.
fn finished_mesh(
    path: &Path,
    geometry: Geometry,
    material_ids: Vec<u32>,
    warnings: &mut Vec<String>,
) -> Result<Mesh> {
    let (positions, origin) = recentre(&geometry.positions);
    let mesh = Mesh {
        name: file_stem(path),
        origin,
        positions,
        normals: if geometry.any_normals {
            geometry.normals
        } else {
            Vec::new()
        },
        uvs: geometry.any_uvs.then_some(geometry.uvs),
        tangents: None,
        colors: geometry.any_colors.then_some(geometry.colors),
        triangles: geometry.triangles,
        material_ids,
        groups: geometry.groups,
    };
    let (mesh, repairs) = mesh.finish(path)?;
    if mesh.triangles.is_empty() {
        return Err(SceneError::invalid(
            path,
            format!(
                "the file holds no triangles: all {} have zero area",
                repairs.zero_area_triangles
            ),
        ));
    }
    warnings.extend(repairs.warnings(path));
    Ok(mesh)
}

/// What the OBJ reader, the MTL loader it calls back and the caller share.
/// tobj takes the MTL loader as an `Fn` while it holds the line reader, hence
/// the cells.
struct Shared<'a> {
    obj: &'a Path,
    dir: PathBuf,
    /// The line tobj is parsing (1-based; 0 before the first).
    line: Cell<usize>,
    /// The first error found by the line filter or the MTL loader; once set,
    /// the line filter ends the parse.
    error: RefCell<Option<SceneError>>,
    /// The file list of the `mtllib` statement being processed, as written.
    mtllib: RefCell<String>,
    /// Materials of all libraries, in tobj's order (so tobj's ids index it).
    materials: RefCell<Vec<MtlMaterial>>,
    material_names: RefCell<HashSet<String>>,
    /// `usemtl` names that no library defined, with their first line.
    unknown_materials: RefCell<Vec<(String, usize)>>,
    warnings: RefCell<Vec<String>>,
}

impl<'a> Shared<'a> {
    fn new(obj: &'a Path) -> Self {
        Shared {
            obj,
            // `a.obj` has the parent "", which `read_dir` does not accept.
            dir: match obj.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            },
            line: Cell::new(0),
            error: RefCell::new(None),
            mtllib: RefCell::new(String::new()),
            materials: RefCell::new(Vec::new()),
            material_names: RefCell::new(HashSet::new()),
            unknown_materials: RefCell::new(Vec::new()),
            warnings: RefCell::new(Vec::new()),
        }
    }

    fn fail(&self, e: SceneError) {
        let mut slot = self.error.borrow_mut();
        if slot.is_none() {
            *slot = Some(e);
        }
    }

    /// tobj's material-loader callback for one `mtllib` statement.
    fn load_libraries(&self) -> tobj::MTLLoadResult {
        match self.read_libraries() {
            Ok(found) => {
                let names: Vec<String> = found.iter().map(|m| m.name.clone()).collect();
                self.material_names
                    .borrow_mut()
                    .extend(names.iter().cloned());
                self.materials.borrow_mut().extend(found);
                // tobj offsets these ids by the number of materials it already
                // holds, which mirrors `self.materials`; a repeated name maps
                // to its last definition, as in tobj's own loader.
                let list = names
                    .iter()
                    .map(|name| tobj::Material {
                        name: name.clone(),
                        ..Default::default()
                    })
                    .collect();
                let ids = names.into_iter().enumerate().map(|(i, n)| (n, i)).collect();
                Ok((list, ids))
            }
            Err(e) => {
                self.fail(e);
                Err(tobj::LoadError::GenericFailure)
            }
        }
    }

    /// Reads the libraries named by the current `mtllib` statement: the whole
    /// rest of the line as one file name when such a file exists (names may
    /// hold spaces), else each word as a file.
    fn read_libraries(&self) -> Result<Vec<MtlMaterial>> {
        let line = self.line.get();
        let written = self.mtllib.borrow().clone();
        let element = format!("line {line}: mtllib");
        if written.is_empty() {
            return Err(SceneError::parse(
                self.obj,
                element,
                "names no material library",
            ));
        }
        let files: Vec<(PathBuf, bool)> = match resolve(&self.dir, &written) {
            Some(found) => vec![found],
            None => {
                let mut files = Vec::new();
                for name in written.split_whitespace() {
                    let Some(found) = resolve(&self.dir, name) else {
                        return Err(SceneError::parse(
                            self.obj,
                            element,
                            format!(
                                "material library `{name}` not found (looked for {})",
                                self.dir.join(name.replace('\\', "/")).display()
                            ),
                        ));
                    };
                    files.push(found);
                }
                files
            }
        };
        let mut out = Vec::new();
        for (file, inexact) in files {
            if inexact {
                self.warnings.borrow_mut().push(format!(
                    "{}: {element}: `{written}` found as {} (the name differs in case or folder)",
                    self.obj.display(),
                    file.display()
                ));
            }
            let bytes = crate::budget::read_regular(&file).map_err(|e| {
                SceneError::parse(
                    self.obj,
                    element.clone(),
                    format!("cannot read material library: {e}"),
                )
            })?;
            let text = String::from_utf8_lossy(&bytes);
            parse_mtl(&file, &text, &mut out, &mut self.warnings.borrow_mut())?;
        }
        Ok(out)
    }
}

/// Statement counts seen by [`ObjLines`].
#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    v: u64,
    vt: u64,
    vn: u64,
    f: u64,
    polylines: u64,
    points: u64,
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
struct ObjLines<'s, 'a, R> {
    inner: R,
    shared: &'s Shared<'a>,
    raw: Vec<u8>,
    /// The line being served, and how much of it tobj has consumed.
    line: Vec<u8>,
    pos: usize,
    counts: Counts,
}

impl<'s, 'a, R: BufRead> ObjLines<'s, 'a, R> {
    fn new(inner: R, shared: &'s Shared<'a>) -> Self {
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
fn describe_tobj_error(e: tobj::LoadError) -> String {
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

/// The merged geometry of all tobj models, before recentring.
#[derive(Default)]
struct Geometry {
    positions: Vec<DVec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    colors: Vec<Vec3>,
    any_normals: bool,
    any_uvs: bool,
    any_colors: bool,
    triangles: Vec<[u32; 3]>,
    material_ids: Vec<Option<usize>>,
    groups: Vec<MeshGroup>,
}

impl Geometry {
    /// Appends one tobj model (one group, or the part of a group between
    /// two `usemtl`), filling attributes other models have and it lacks:
    /// zero normals (which [`Mesh::finish`] replaces by face normals), zero
    /// texture coordinates, white.
    fn add(&mut self, path: &Path, model: &tobj::Model, warnings: &mut Vec<String>) -> Result<()> {
        let m = &model.mesh;
        if m.indices.is_empty() {
            return Ok(());
        }
        let n = m.positions.len() / 3;
        if !m.indices.len().is_multiple_of(3) || !m.face_arities.is_empty() {
            return Err(SceneError::invalid(
                path,
                format!("group `{}`: the faces did not triangulate", model.name),
            ));
        }
        let base = self.positions.len();
        let too_many = || SceneError::invalid(path, "more than 2³² vertices or triangles");
        let base32 = u32::try_from(base).map_err(|_| too_many())?;
        u32::try_from(base + n).map_err(|_| too_many())?;
        self.add_vertices(path, model, warnings);
        self.add_triangles(path, model, base32)
    }

    /// Appends the model's vertices (module doc of [`Geometry::add`]: the
    /// attributes it lacks are filled).
    fn add_vertices(&mut self, path: &Path, model: &tobj::Model, warnings: &mut Vec<String>) {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        let base = self.positions.len();
        // Vertices read so far lack the attribute this model is the first to have.
        if !m.normals.is_empty() && !self.any_normals {
            self.any_normals = true;
            self.normals = vec![Vec3::ZERO; base];
        }
        if !m.texcoords.is_empty() && !self.any_uvs {
            self.any_uvs = true;
            self.uvs = vec![Vec2::ZERO; base];
        }
        if !m.vertex_color.is_empty() && !self.any_colors {
            self.any_colors = true;
            self.colors = vec![Vec3::ONE; base];
        }

        self.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| DVec3::new(p[0], p[1], p[2])),
        );
        if self.any_normals {
            if m.normals.len() == 3 * n {
                self.normals.extend(
                    m.normals
                        .chunks_exact(3)
                        .map(|v| DVec3::new(v[0], v[1], v[2]).as_vec3()),
                );
            } else {
                if !m.normals.is_empty() {
                    warnings.push(format!(
                        "{}: group `{}`: some faces have normals (`v//vn`) and some not; its normals are computed",
                        path.display(),
                        model.name
                    ));
                }
                self.normals.extend(std::iter::repeat_n(Vec3::ZERO, n));
            }
        }
        if self.any_uvs {
            if m.texcoords.len() == 2 * n {
                self.uvs.extend(
                    m.texcoords
                        .chunks_exact(2)
                        .map(|t| Vec2::new(t[0] as f32, (1.0 - t[1]) as f32)),
                );
            } else {
                if !m.texcoords.is_empty() {
                    warnings.push(format!(
                        "{}: group `{}`: some faces have texture coordinates (`v/vt`) and some not; they are dropped (set to 0)",
                        path.display(),
                        model.name
                    ));
                }
                self.uvs.extend(std::iter::repeat_n(Vec2::ZERO, n));
            }
        }
        if self.any_colors {
            if m.vertex_color.len() == 3 * n {
                self.colors.extend(m.vertex_color.chunks_exact(3).map(|c| {
                    let c = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)
                        .clamp(Vec3::ZERO, Vec3::ONE);
                    Vec3::from_array(c.to_array().map(srgb_to_linear))
                }));
            } else {
                self.colors.extend(std::iter::repeat_n(Vec3::ONE, n));
            }
        }
    }

    /// Appends the model's triangles (its vertices start at `base32`), their
    /// materials and its group.
    fn add_triangles(&mut self, path: &Path, model: &tobj::Model, base32: u32) -> Result<()> {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        let too_many = || SceneError::invalid(path, "more than 2³² vertices or triangles");
        let first = self.triangles.len();
        for t in m.indices.chunks_exact(3) {
            let tri = [t[0], t[1], t[2]];
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(SceneError::invalid(
                    path,
                    format!("group `{}`: vertex index {bad} out of range", model.name),
                ));
            }
            self.triangles.push(tri.map(|i| i + base32));
        }
        let last = self.triangles.len();
        let (first32, last32) = (
            u32::try_from(first).map_err(|_| too_many())?,
            u32::try_from(last).map_err(|_| too_many())?,
        );
        self.material_ids
            .extend(std::iter::repeat_n(m.material_id, last - first));
        match self.groups.last_mut() {
            Some(g) if g.name == model.name && g.triangles.end == first32 => {
                g.triangles.end = last32;
            }
            _ => self.groups.push(MeshGroup {
                name: model.name.clone(),
                triangles: first32..last32,
            }),
        }
        Ok(())
    }
}

/// A texture statement of an MTL material.
#[derive(Clone, Debug)]
struct TextureRef {
    /// The file name as written (options removed).
    file: String,
    /// The statement's keyword as written (`map_Kd`, `bump`, ...).
    keyword: String,
    line: usize,
    /// `-bm`, the bump multiplier.
    bump_multiplier: f32,
}

/// One `newmtl` and the statements ivg uses.
#[derive(Clone, Debug)]
struct MtlMaterial {
    name: String,
    file: PathBuf,
    diffuse: Option<Vec3>,
    emission: Option<Vec3>,
    diffuse_map: Option<TextureRef>,
    emission_map: Option<TextureRef>,
    bump_map: Option<TextureRef>,
    normal_map: Option<TextureRef>,
}

impl MtlMaterial {
    fn to_material(&self, textures: &mut TextureCache) -> Result<Material> {
        let dir = self.file.parent().unwrap_or(Path::new(""));
        let mut texture =
            |r: &TextureRef, space: ColorSpace| textures.get(&self.file, dir, &self.name, r, space);
        let base_color_texture = match &self.diffuse_map {
            Some(r) => Some(texture(r, ColorSpace::Srgb)?),
            None => None,
        };
        let emission_texture = match &self.emission_map {
            Some(r) => Some(texture(r, ColorSpace::Srgb)?),
            None => None,
        };
        let normal_map = match (&self.normal_map, &self.bump_map) {
            (Some(r), _) => Some(NormalMap {
                texture: texture(r, ColorSpace::Linear)?,
                kind: NormalMapKind::TangentSpace,
                scale: 1.0,
            }),
            (None, Some(r)) => Some(NormalMap {
                texture: texture(r, ColorSpace::Linear)?,
                kind: NormalMapKind::Bump,
                scale: r.bump_multiplier,
            }),
            (None, None) => None,
        };
        let defaults = Material::default();
        Ok(Material {
            name: self.name.clone(),
            base_color: self.diffuse.unwrap_or(defaults.base_color),
            base_color_texture,
            emission: self.emission.unwrap_or(Vec3::ZERO),
            emission_texture,
            normal_map,
            double_sided: false,
        })
    }
}

/// Parses an MTL library into `out`. Only the statements ivg uses are
/// checked; the rest (`Ns`, `d`, `illum`, `map_Ka`, ...) are skipped.
fn parse_mtl(
    file: &Path,
    text: &str,
    out: &mut Vec<MtlMaterial>,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let mut current: Option<MtlMaterial> = None;
    for (i, raw) in text.lines().enumerate() {
        let number = i + 1;
        let line = raw.trim();
        let Some(keyword) = line.split_whitespace().next() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        let rest = line[keyword.len()..].trim();
        let key = keyword.to_ascii_lowercase();
        if key == "newmtl" {
            if rest.is_empty() {
                return Err(SceneError::parse(
                    file,
                    format!("line {number}: newmtl"),
                    "names no material",
                ));
            }
            out.extend(current.take());
            current = Some(MtlMaterial {
                name: rest.to_string(),
                file: file.to_path_buf(),
                diffuse: None,
                emission: None,
                diffuse_map: None,
                emission_map: None,
                bump_map: None,
                normal_map: None,
            });
            continue;
        }
        let Some(m) = current.as_mut() else {
            continue;
        };
        mtl_statement(file, m, (keyword, &key, rest), number, warnings)?;
    }
    out.extend(current);
    Ok(())
}

/// Applies one statement (`keyword` as written, `key` lower-cased, `rest`
/// after it) of line `number` to material `m`: colours and texture maps.
fn mtl_statement(
    file: &Path,
    m: &mut MtlMaterial,
    (keyword, key, rest): (&str, &str, &str),
    number: usize,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let element = || format!("line {number}: `{keyword}` of material `{}`", m.name);
    match key {
        "kd" | "ke" => {
            let colour =
                parse_colour(rest).map_err(|msg| SceneError::parse(file, element(), msg))?;
            if key == "kd" {
                if colour.max_element() > 1.0 {
                    warnings.push(format!(
                        "{}: {}: albedo {colour} is above 1 (the surface reflects more light than it receives)",
                        file.display(),
                        element()
                    ));
                }
                m.diffuse = Some(colour);
            } else {
                m.emission = Some(colour);
            }
        }
        "map_kd" | "map_ke" | "bump" | "map_bump" | "norm" | "map_kn" => {
            let r = parse_texture_ref(rest, keyword, number)
                .map_err(|msg| SceneError::parse(file, element(), msg))?;
            for ignored in &r.1 {
                warnings.push(format!(
                    "{}: {}: texture option `{ignored}` is not supported and was ignored",
                    file.display(),
                    element()
                ));
            }
            let slot = match key {
                "map_kd" => &mut m.diffuse_map,
                "map_ke" => &mut m.emission_map,
                "bump" | "map_bump" => &mut m.bump_map,
                _ => &mut m.normal_map,
            };
            *slot = Some(r.0);
        }
        _ => {}
    }
    Ok(())
}

/// `r g b` or `r` (grey), linear, finite and non-negative.
fn parse_colour(rest: &str) -> std::result::Result<Vec3, String> {
    let rest = rest.split('#').next().unwrap_or_default();
    let words: Vec<&str> = rest.split_whitespace().collect();
    if let Some(&w) = words.first()
        && (w.eq_ignore_ascii_case("spectral") || w.eq_ignore_ascii_case("xyz"))
    {
        return Err(format!("`{w}` colours are not supported: give r g b"));
    }
    let values: Vec<f32> = words
        .iter()
        .map(|w| w.parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("`{rest}` is not a colour: expected r g b (or one grey value)"))?;
    let colour = match values[..] {
        [g] => Vec3::splat(g),
        [r, g, b] => Vec3::new(r, g, b),
        _ => {
            return Err(format!(
                "{} value(s): expected r g b (or one grey value)",
                values.len()
            ));
        }
    };
    if !colour.is_finite() || colour.min_element() < 0.0 {
        return Err(format!("{colour}: values must be finite and ≥ 0"));
    }
    Ok(colour)
}

/// Splits `[-option args...] file name` and returns the reference and the
/// options ivg ignores although they change the look (`-o`, `-s`, `-t`,
/// `-clamp on`, `-mm`), for a warning.
fn parse_texture_ref(
    rest: &str,
    keyword: &str,
    line: usize,
) -> std::result::Result<(TextureRef, Vec<String>), String> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    let is_number = |w: &str| w.parse::<f64>().is_ok();
    let mut i = 0;
    let mut bump_multiplier = 1.0f32;
    let mut ignored = Vec::new();
    while i < words.len() && words[i].starts_with('-') && !is_number(words[i]) {
        let option = words[i];
        let lower = option.to_ascii_lowercase();
        i += 1;
        let args: &[&str] = match lower.as_str() {
            "-bm" | "-boost" | "-texres" | "-imfchan" | "-type" | "-blendu" | "-blendv" | "-cc"
            | "-clamp" => {
                let args = words
                    .get(i..i + 1)
                    .ok_or_else(|| format!("option `{option}` needs a value"))?;
                i += 1;
                args
            }
            "-mm" => {
                let args = words
                    .get(i..i + 2)
                    .ok_or_else(|| format!("option `{option}` needs two values"))?;
                i += 2;
                args
            }
            "-o" | "-s" | "-t" => {
                let start = i;
                while i < words.len() && i - start < 3 && is_number(words[i]) {
                    i += 1;
                }
                if i == start {
                    return Err(format!("option `{option}` needs one to three numbers"));
                }
                &words[start..i]
            }
            _ => return Err(format!("unknown texture option `{option}`")),
        };
        let values: Vec<f64> = args.iter().filter_map(|a| a.parse().ok()).collect();
        let statement = format!("{option} {}", args.join(" "));
        match lower.as_str() {
            "-bm" => {
                bump_multiplier = match values[..] {
                    [v] if v.is_finite() => v as f32,
                    _ => return Err(format!("`{statement}`: expected a finite number")),
                }
            }
            "-o" | "-t" if values.iter().any(|&v| v != 0.0) => ignored.push(statement),
            "-s" if values.iter().any(|&v| v != 1.0) => ignored.push(statement),
            "-clamp" if args[0].eq_ignore_ascii_case("on") => ignored.push(statement),
            "-mm" if values != [0.0, 1.0] => ignored.push(statement),
            _ => {}
        }
    }
    let file = words.get(i..).unwrap_or_default().join(" ");
    if file.is_empty() {
        return Err("names no texture file".into());
    }
    Ok((
        TextureRef {
            file,
            keyword: keyword.to_string(),
            line,
            bump_multiplier,
        },
        ignored,
    ))
}

/// Decoded textures of one OBJ's materials, each file decoded once.
#[derive(Default)]
struct TextureCache {
    textures: Vec<Texture>,
    /// (file, sRGB?) → index in `textures`.
    ids: HashMap<(PathBuf, bool), usize>,
    /// Names that matched a file only ignoring case (or only by file name):
    /// (MTL file, name as written, file found), each file once.
    inexact: Vec<(PathBuf, String, PathBuf)>,
}

impl TextureCache {
    /// One warning per MTL file listing the names that matched inexactly.
    fn inexact_warnings(&self) -> Vec<String> {
        let mut out: Vec<(PathBuf, Vec<String>)> = Vec::new();
        for (mtl, written, found) in &self.inexact {
            let found = found.file_name().unwrap_or_default().to_string_lossy();
            let entry = format!("`{written}` → `{found}`");
            match out.iter_mut().find(|(m, _)| m == mtl) {
                Some((_, list)) => list.push(entry),
                None => out.push((mtl.clone(), vec![entry])),
            }
        }
        out.into_iter()
            .map(|(mtl, list)| {
                format!(
                    "{}: {} texture name(s) match their files only ignoring case or folder: {}",
                    mtl.display(),
                    list.len(),
                    list.join(", ")
                )
            })
            .collect()
    }

    fn get(
        &mut self,
        mtl: &Path,
        dir: &Path,
        material: &str,
        r: &TextureRef,
        space: ColorSpace,
    ) -> Result<usize> {
        let Some((file, inexact)) = resolve(dir, &r.file) else {
            return Err(SceneError::parse(
                mtl,
                format!("line {}: `{}` of material `{material}`", r.line, r.keyword),
                format!(
                    "texture `{}` not found (looked for {}, also ignoring case)",
                    r.file,
                    dir.join(r.file.replace('\\', "/")).display()
                ),
            ));
        };
        if inexact && !self.inexact.iter().any(|(_, _, f)| *f == file) {
            self.inexact
                .push((mtl.to_path_buf(), r.file.clone(), file.clone()));
        }
        let srgb = space == ColorSpace::Srgb;
        if let Some(&id) = self.ids.get(&(file.clone(), srgb)) {
            return Ok(id);
        }
        let texture = match self.ids.get(&(file.clone(), !srgb)) {
            Some(&other) => Texture {
                color_space: space,
                ..self.textures[other].clone()
            },
            None => read_image(&file, space, mtl)?,
        };
        let id = self.textures.len();
        self.textures.push(texture);
        self.ids.insert((file, srgb), id);
        Ok(id)
    }
}

/// Finds a file named in an OBJ or MTL file, relative to `dir`: as written
/// (backslashes read as separators), else ignoring case component by
/// component, else by its file name alone in `dir`. Returns the path and
/// whether it matched only inexactly.
fn resolve(dir: &Path, written: &str) -> Option<(PathBuf, bool)> {
    let normalized = written.replace('\\', "/");
    let relative = Path::new(&normalized);
    let exact = dir.join(relative);
    // Anything but a folder named exactly is returned, so that a device or
    // pipe is refused by the reader as "not a regular file", not "not found".
    if exact.exists() && !exact.is_dir() {
        return Some((exact, false));
    }
    if relative.is_relative()
        && let Some(found) = find_ignoring_case(dir, relative)
    {
        return Some((found, true));
    }
    let name = relative.file_name()?;
    find_ignoring_case(dir, Path::new(name)).map(|found| (found, true))
}

fn find_ignoring_case(dir: &Path, relative: &Path) -> Option<PathBuf> {
    let mut at = dir.to_path_buf();
    for component in relative.components() {
        match component {
            Component::Normal(name) => {
                let exact = at.join(name);
                if exact.exists() {
                    at = exact;
                    continue;
                }
                let wanted = name.to_string_lossy().to_lowercase();
                let mut matches: Vec<PathBuf> = std::fs::read_dir(&at)
                    .ok()?
                    .filter_map(|e| e.ok())
                    .filter(|e| e.file_name().to_string_lossy().to_lowercase() == wanted)
                    .map(|e| e.path())
                    .collect();
                matches.sort();
                at = matches.into_iter().next()?;
            }
            Component::CurDir => {}
            Component::ParentDir => at.push(".."),
            Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    at.is_file().then_some(at)
}
