//! Automatic grid placement for a model that places none (a plain glTF,
//! OBJ or PLY file, or a scene-file object with `grid = { kind = "auto" }`).
//!
//! An object is split into parts:
//!
//! - its **quasi-planar parts** ([`planes`]: walls, floors, large flat
//!   faces): each plane holding at least [`AutoGrids::min_plane_share`] of
//!   its area is split into the pieces that lie more than a cell apart (a
//!   grid spanning the atrium between two galleries would draw the
//!   atrium's light onto them), and each piece with at least a quarter of
//!   that share, 3 cells across both ways and a tenth full becomes an
//!   object of its own with a 2D grid by cell size;
//! - **the rest** (columns, statues, props) stays one object with a 3D grid
//!   by cell size over its bounds, which its small props read as well, or,
//!   with [`AutoGrids::rest`] [`RestKind::Surface`], a surface bake on its
//!   own vertices (light per vertex, no cells to leak through the walls it
//!   stands against); a rest of under 1% of the area gets no grid of its
//!   own and reads the enclosing 3D grid, if any.
//!
//! Cells default to the object's diagonal over 64 (2D) and over 32 (3D);
//! a grid that would pass [`MAX_AUTO_VERTICES`] gets coarser cells. Every
//! choice is reported as a note (`ivg info` prints them) with its reason.
//! Deterministic: the same mesh gives the same parts in the same order.
//!
//! The baseline the placement is measured against
//! ([`AutoGrids::planar_grids`] off, `planar_grids = false` in a scene
//! file): the same parts, but the planes get no grid and read one 3D grid
//! over the whole object with as many vertices as the placement's grids
//! together (a surface vertex counts a third: 9 values against a grid
//! vertex's 27), so `ivg accuracy` compares the two per part at equal bytes.

pub mod planes;

use glam::Vec3;

use crate::{GridSize, GridSpec, Mesh, Object, PlaneFacing, Scene, SurfaceSpec};

/// Most vertices one automatic grid may have (cells grow to stay below).
pub const MAX_AUTO_VERTICES: u64 = 65_536;

/// A rest with less of the area than this reads the enclosing grid.
const MIN_REST_SHARE: f64 = 0.01;

/// A planar part must be at least this full (area over its rectangle).
const MIN_PLANE_FILL: f64 = 0.1;

/// Grid vertices worth one surface-bake vertex in bytes: a surface vertex
/// stores 9 values (the hemisphere vector), a grid vertex 27 (SH L2).
const SURFACE_VERTICES_PER_GRID_VERTEX: u64 = 3;

/// [`RestKind::Auto`] gives the rest a surface bake when its triangles'
/// [`typical_edge`] is under this many 3D cells. Measured (`ivg accuracy`,
/// 1,024 paths): the DamagedHelmet, edge 1.07 cells, reads 3.70% from a
/// surface bake against 13.04% from its grid; the Cornell box's boxes,
/// 5.4 cells, 5.70% against 3.76%.
pub const SURFACE_EDGE_PER_CELL: f32 = 2.0;

/// What the rest (what no plane took) gets (`rest = "..."` in a scene file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RestKind {
    /// A surface bake where the rest's triangles are about as fine as the
    /// 3D grid's cells or finer ([`typical_edge`] under
    /// [`SURFACE_EDGE_PER_CELL`] cells) and its bytes stay within the
    /// largest automatic grid's, else a 3D grid: a surface bake
    /// interpolates linearly across each triangle, so it resolves the light
    /// only as finely as the mesh.
    #[default]
    Auto,
    /// One 3D grid by cell size over its bounds.
    Volume,
    /// A surface bake on its own vertices ([`SurfaceSpec::DEFAULT`]).
    Surface,
}

impl RestKind {
    /// The scene file's name of it.
    pub fn name(self) -> &'static str {
        match self {
            RestKind::Auto => "auto",
            RestKind::Volume => "volume",
            RestKind::Surface => "surface",
        }
    }
}

/// The edge of `mesh`'s triangles as the area sees it: the mean over its
/// area of `sqrt(2 A_t)` (the legs of a right isosceles triangle of area
/// `A_t`), so that a few large faces count for what they cover.
pub fn typical_edge(mesh: &Mesh) -> f32 {
    let (mut sum, mut area) = (0.0f64, 0.0f64);
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let at = f64::from(0.5 * (b - a).cross(c - a).length());
        if at.is_finite() {
            sum += at * (2.0 * at).sqrt();
            area += at;
        }
    }
    if area > 0.0 { (sum / area) as f32 } else { 0.0 }
}

/// How to place grids automatically.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoGrids {
    /// 2D grid cell edge in scene units (`None`: the diagonal / 64).
    pub cell_2d: Option<f32>,
    /// 3D grid cell edge in scene units (`None`: the diagonal / 32).
    pub cell_3d: Option<f32>,
    /// How far a plane's corners may lie off it, as a fraction of the
    /// object's diagonal.
    pub plane_tolerance: f32,
    /// Least share of the object's area that gets a 2D grid of its own.
    pub min_plane_share: f32,
    /// Whether the planes get their 2D grids; `false` gives the baseline
    /// (module doc).
    pub planar_grids: bool,
    /// What the rest gets.
    pub rest: RestKind,
}

impl Default for AutoGrids {
    fn default() -> AutoGrids {
        AutoGrids {
            cell_2d: None,
            cell_3d: None,
            plane_tolerance: 0.002,
            min_plane_share: 0.02,
            planar_grids: true,
            rest: RestKind::Auto,
        }
    }
}

impl AutoGrids {
    /// The 2D and 3D cell edges for `mesh` (the defaults from its diagonal).
    pub fn cells(&self, mesh: &Mesh) -> (f32, f32) {
        self.cells_for_diagonal(mesh.bounds().size().length())
    }

    /// The 2D and 3D cell edges for a model of bounding-box diagonal
    /// `diagonal`.
    pub fn cells_for_diagonal(&self, diagonal: f32) -> (f32, f32) {
        let diagonal = diagonal.max(f32::MIN_POSITIVE);
        (
            self.cell_2d.unwrap_or(diagonal / 64.0),
            self.cell_3d.unwrap_or(diagonal / 32.0),
        )
    }
}

/// An object split into parts with grids, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The parts (planes first, largest first; the rest last).
    pub objects: Vec<Object>,
    /// One line per part: what it got and why.
    pub notes: Vec<String>,
}

/// What a planar part is called after the way it faces.
fn plane_label(normal: Vec3) -> &'static str {
    match normal.y {
        y if y > 0.9 => "floor",
        y if y < -0.9 => "ceiling",
        y if y.abs() < 0.3 => "wall",
        _ => "slope",
    }
}

/// `cell`, grown until a grid over `extent` has at most
/// [`MAX_AUTO_VERTICES`] vertices (axes of extent ≈ 0 count 2).
fn budgeted_cell(cell: f32, extent: &[f32]) -> f32 {
    let vertices = |c: f32| {
        extent
            .iter()
            .map(|e| ((e / c).ceil() as u64).saturating_add(1).max(2))
            .fold(1u64, u64::saturating_mul)
    };
    let mut c = cell;
    while vertices(c) > MAX_AUTO_VERTICES {
        c *= 1.25;
    }
    c
}

/// The two largest extents of `b` (a plane's in-plane sides, for planes
/// near an axis; an upper bound otherwise).
fn in_plane_sides(size: Vec3) -> [f32; 2] {
    let mut e = size.to_array();
    e.sort_by(f32::total_cmp);
    [e[2], e[1]]
}

/// Splits `object` into parts with grids (module doc).
pub fn place_object(object: &Object, settings: &AutoGrids) -> Placement {
    let mesh = &object.mesh;
    let diagonal = mesh.bounds().size().length().max(f32::MIN_POSITIVE);
    let total_area = mesh.surface_area().max(f64::MIN_POSITIVE);
    let (cell_2d, cell_3d) = settings.cells(mesh);
    let tolerance = settings.plane_tolerance * diagonal;
    let mut taken = vec![false; mesh.triangles.len()];
    let mut placement = Placement {
        objects: Vec::new(),
        notes: Vec::new(),
    };
    let mut counts = std::collections::HashMap::new();
    for plane in planes::planes(mesh, tolerance) {
        if plane.area / total_area < f64::from(settings.min_plane_share) {
            break;
        }
        for piece in planes::pieces(mesh, &plane, cell_2d) {
            let share = piece.area / total_area;
            if share < f64::from(settings.min_plane_share) / 4.0 {
                break;
            }
            let Some(part) = planar_part(object, &piece, share, cell_2d, &mut counts) else {
                continue;
            };
            for &t in &piece.triangles {
                taken[t as usize] = true;
            }
            placement.notes.push(part.1);
            placement.objects.push(part.0);
        }
    }
    place_rest(
        object,
        &taken,
        total_area,
        (cell_3d, settings.rest),
        &mut placement,
    );
    if !settings.planar_grids {
        one_grid_instead(object, &mut placement);
    }
    placement
}

/// Vertices of the grid `spec` would give `part` (2D: over its two
/// largest sides; 3D: over its bounds grown by the margin), or, for a
/// surface bake, the grid vertices of as many bytes.
fn grid_vertices(part: &Object) -> u64 {
    if part.surface.is_some() {
        return (part.mesh.vertex_count() as u64).div_ceil(SURFACE_VERTICES_PER_GRID_VERTEX);
    }
    let size = part.mesh.bounds().size();
    let product = |r: &[u32]| r.iter().map(|&n| u64::from(n)).product::<u64>();
    match &part.grid {
        Some(GridSpec::Planar { resolution, .. }) => {
            product(&resolution.vertices(in_plane_sides(size)))
        }
        Some(GridSpec::Volume { resolution, margin }) => {
            product(&resolution.vertices((size + Vec3::splat(2.0 * margin)).to_array()))
        }
        None => 0,
    }
}

/// The baseline (module doc): the planes' grids taken away, the rest given
/// one 3D grid over all of `object` with the vertices of the grids taken.
fn one_grid_instead(object: &Object, placement: &mut Placement) {
    let vertices: u64 = placement.objects.iter().map(grid_vertices).sum();
    let Some(rest) = placement.objects.last_mut() else {
        return;
    };
    // A margin that takes the rest's box out to the whole object's.
    let (all, own) = (object.mesh.bounds(), rest.mesh.bounds());
    let reach = (own.min - all.min)
        .max(all.max - own.max)
        .max_element()
        .max(0.0);
    let margin = reach + crate::scene::DEFAULT_MARGIN_FRACTION * all.size().max_element();
    let extent = (own.size() + Vec3::splat(2.0 * margin)).to_array();
    let cell = cell_for_vertices(&extent, vertices.max(8));
    rest.surface = None;
    rest.grid = Some(GridSpec::Volume {
        resolution: GridSize::Cell(cell),
        margin,
    });
    let planes = placement.objects.len() - 1;
    for part in &mut placement.objects[..planes] {
        part.grid = None;
    }
    placement.notes.push(format!(
        "`{}`: baseline (planar_grids = false): the planes read one 3D grid of cell {cell:.3} \
         over the whole object, {vertices} vertices as the placement's grids have together",
        object.name
    ));
}

/// The smallest cell whose grid over `extent` has at most `vertices`
/// vertices (to 1%).
fn cell_for_vertices(extent: &[f32], vertices: u64) -> f32 {
    let volume: f64 = extent
        .iter()
        .map(|&e| f64::from(e.max(f32::MIN_POSITIVE)))
        .product();
    let mut c = (volume / vertices as f64).cbrt() as f32 * 0.5;
    let count = |c: f32| {
        GridSize::Cell(c)
            .vertices([extent[0], extent[1], extent[2]])
            .iter()
            .map(|&n| u64::from(n))
            .product::<u64>()
    };
    while count(c) > vertices {
        c *= 1.01;
    }
    c
}

/// `piece` as an object with a 2D grid and its note, or `None` when it is
/// under 3 cells across or under a tenth full (module doc).
fn planar_part(
    object: &Object,
    piece: &planes::Plane,
    share: f64,
    cell_2d: f32,
    counts: &mut std::collections::HashMap<&'static str, usize>,
) -> Option<(Object, String)> {
    let part = object.mesh.subset("", &piece.triangles);
    let sides = in_plane_sides(part.bounds().size());
    let fill = piece.area / f64::from(sides[0] * sides[1]).max(f64::MIN_POSITIVE);
    if sides[1] < 3.0 * cell_2d || fill < MIN_PLANE_FILL {
        return None;
    }
    let label = plane_label(piece.normal);
    let n = counts.entry(label).or_insert(0);
    *n += 1;
    let name = format!("{} {label} {n}", object.name);
    let cell = budgeted_cell(cell_2d, &sides);
    let note = format!(
        "`{name}`: 2D grid, cell {cell:.3}: a plane facing {:.2} with {:.1}% of `{}`'s \
         area, {} triangles, {:.0}% full",
        piece.normal,
        100.0 * share,
        object.name,
        piece.triangles.len(),
        100.0 * fill
    );
    let object = Object {
        name: name.clone(),
        mesh: Mesh { name, ..part },
        grid: Some(GridSpec::Planar {
            resolution: GridSize::Cell(cell),
            facing: PlaneFacing::Auto,
            offset: None,
        }),
        simplify: None,
        surface: None,
        scan: None,
        detail: Default::default(),
        source: object.source.clone(),
    };
    Some((object, note))
}

/// The triangles no plane took, as one object with a 3D grid or a surface
/// bake (`cell_3d`, `kind`; module doc).
fn place_rest(
    object: &Object,
    taken: &[bool],
    total_area: f64,
    (cell_3d, kind): (f32, RestKind),
    placement: &mut Placement,
) {
    let rest: Vec<u32> = (0..taken.len() as u32)
        .filter(|&t| !taken[t as usize])
        .collect();
    if rest.is_empty() {
        return;
    }
    let mesh = if placement.objects.is_empty() {
        object.mesh.clone()
    } else {
        object.mesh.subset(&object.mesh.name, &rest)
    };
    let share = mesh.surface_area() / total_area;
    let name = &object.name;
    let (grid, surface, note) = if share < MIN_REST_SHARE {
        let note = format!(
            "`{name}`: no grid of its own (reads the enclosing 3D grid): {} triangles, only \
             {:.2}% of the area",
            rest.len(),
            100.0 * share
        );
        (None, None, note)
    } else {
        let (kind, why) = rest_kind(&mesh, cell_3d, kind);
        let what = format!(
            "the {} triangles no plane took ({:.1}% of the area), {why}",
            rest.len(),
            100.0 * share
        );
        rest_representation(&mesh, cell_3d, kind, &format!("`{name}`"), &what)
    };
    placement.notes.push(note);
    placement.objects.push(Object {
        mesh,
        grid,
        surface,
        ..object.clone()
    });
}

/// What `kind` is for a rest `mesh` ([`RestKind::Auto`] resolved), and the
/// measure it went by.
fn rest_kind(mesh: &Mesh, cell_3d: f32, kind: RestKind) -> (RestKind, String) {
    let edge = typical_edge(mesh);
    let affordable = (mesh.vertex_count() as u64).div_ceil(SURFACE_VERTICES_PER_GRID_VERTEX)
        <= MAX_AUTO_VERTICES;
    let kind = match kind {
        RestKind::Auto if edge < SURFACE_EDGE_PER_CELL * cell_3d && affordable => RestKind::Surface,
        RestKind::Auto => RestKind::Volume,
        chosen => chosen,
    };
    let too_many = if affordable {
        ""
    } else {
        ", too many vertices for a surface bake"
    };
    let why = format!("typical edge {:.2} of a 3D cell{too_many}", edge / cell_3d);
    (kind, why)
}

/// The grid or surface bake of `kind` for a rest `mesh`, and its note
/// (`name: what it got: what`).
fn rest_representation(
    mesh: &Mesh,
    cell_3d: f32,
    kind: RestKind,
    name: &str,
    what: &str,
) -> (Option<GridSpec>, Option<SurfaceSpec>, String) {
    if kind == RestKind::Surface {
        let n = mesh.vertex_count();
        let note = format!("{name}: surface bake on its {n} vertices: {what}");
        return (None, Some(SurfaceSpec::DEFAULT), note);
    }
    let size = mesh.bounds().size();
    let margin = crate::scene::DEFAULT_MARGIN_FRACTION * size.max_element();
    let grown = (size + Vec3::splat(2.0 * margin)).to_array();
    let c = budgeted_cell(cell_3d, &grown);
    let grid = GridSpec::Volume {
        resolution: GridSize::Cell(c),
        margin,
    };
    (
        Some(grid),
        None,
        format!("{name}: 3D grid, cell {c:.3}: {what}"),
    )
}

/// Places grids on every object of `scene` when none asks for one (a plain
/// model file), noting each choice in `scene.notes`; returns whether it did.
pub fn place_scene(scene: &mut Scene, settings: &AutoGrids) -> bool {
    if scene.objects.iter().any(|o| o.bakes()) {
        return false;
    }
    let all: Vec<(String, AutoGrids)> = scene
        .objects
        .iter()
        .map(|o| (o.name.clone(), *settings))
        .collect();
    place_named(scene, &all);
    true
}

/// Splits each object named in `objects` with its settings (scene order
/// kept, each replaced by its parts), noting each choice in `scene.notes`.
pub fn place_named(scene: &mut Scene, objects: &[(String, AutoGrids)]) {
    let before = std::mem::take(&mut scene.objects);
    for object in before {
        let Some((_, settings)) = objects.iter().find(|(n, _)| *n == object.name) else {
            scene.objects.push(object);
            continue;
        };
        let placement = place_object(&object, settings);
        scene.objects.extend(placement.objects);
        scene.notes.extend(
            placement
                .notes
                .into_iter()
                .map(|n| format!("automatic grids: {n}")),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in room's six walls and a 20K-triangle statue merged into
    /// one object, as a plain model file would hold them.
    fn one_object_room() -> Object {
        let scene = crate::default_scene();
        let mut meshes: Vec<Mesh> = scene
            .objects
            .iter()
            .filter(|o| o.name != "statue")
            .map(|o| o.mesh.clone())
            .collect();
        let params = crate::shapes::StatueParams {
            triangles: 20_000,
            ..Default::default()
        };
        meshes.push(crate::shapes::statue("statue", params));
        Object::new(Mesh::merge("room", meshes))
    }

    #[test]
    fn a_closed_room_gets_six_2d_grids_and_its_statue_a_3d_grid() {
        let placement = place_object(&one_object_room(), &AutoGrids::default());
        let planar: Vec<&Object> = placement
            .objects
            .iter()
            .filter(|o| matches!(o.grid, Some(GridSpec::Planar { .. })))
            .collect();
        assert_eq!(planar.len(), 6, "{:#?}", placement.notes);
        let names: Vec<&str> = planar.iter().map(|o| o.name.as_str()).collect();
        for expected in [
            "room floor 1",
            "room ceiling 1",
            "room wall 1",
            "room wall 4",
        ] {
            assert!(names.contains(&expected), "{names:?}");
        }
        // The statue is what is left: its triangles are finer than the 3D
        // cells, so it gets a surface bake; asked for, a 3D grid.
        let rest = placement.objects.last().unwrap();
        assert!(
            rest.grid.is_none() && rest.surface == Some(SurfaceSpec::DEFAULT),
            "{:#?}",
            placement.notes
        );
        let volume = AutoGrids {
            rest: RestKind::Volume,
            ..AutoGrids::default()
        };
        let as_grid = place_object(&one_object_room(), &volume);
        let rest_grid = &as_grid.objects.last().unwrap().grid;
        assert!(
            matches!(rest_grid, Some(GridSpec::Volume { .. })),
            "{rest_grid:?}"
        );
        assert!(
            rest.mesh.triangle_count() > 19_000,
            "{}",
            rest.mesh.triangle_count()
        );
        assert_eq!(placement.notes.len(), 7);
        // Every triangle went to exactly one part.
        let total: usize = placement
            .objects
            .iter()
            .map(|o| o.mesh.triangle_count())
            .sum();
        assert_eq!(total, one_object_room().mesh.triangle_count());
    }

    #[test]
    fn the_baseline_keeps_the_parts_and_spends_their_vertices_on_one_3d_grid() {
        let room = one_object_room();
        let placed = place_object(&room, &AutoGrids::default());
        let baseline = AutoGrids {
            planar_grids: false,
            ..AutoGrids::default()
        };
        let base = place_object(&room, &baseline);
        let names = |p: &Placement| p.objects.iter().map(|o| o.name.clone()).collect::<Vec<_>>();
        assert_eq!(names(&placed), names(&base));
        let (rest, planes) = base.objects.split_last().unwrap();
        assert!(planes.iter().all(|o| o.grid.is_none()));
        let Some(GridSpec::Volume { margin, .. }) = rest.grid else {
            panic!("{:?}", rest.grid)
        };
        // The grid covers the whole room, so every plane reads it ...
        let (all, own) = (room.mesh.bounds(), rest.mesh.bounds());
        assert!((own.min - Vec3::splat(margin)).cmple(all.min).all());
        assert!((own.max + Vec3::splat(margin)).cmpge(all.max).all());
        // ... with as many vertices as the placement's grids, to 10%.
        let want: u64 = placed.objects.iter().map(grid_vertices).sum();
        let got = grid_vertices(rest);
        assert!(got <= want && got * 10 >= want * 9, "{got} of {want}");
        assert!(base.notes.last().unwrap().contains("baseline"));
    }

    #[test]
    fn a_surface_rest_weighs_a_third_of_its_vertices_in_the_baseline() {
        let room = one_object_room();
        let surface = AutoGrids {
            rest: RestKind::Surface,
            ..AutoGrids::default()
        };
        let placed = place_object(&room, &surface);
        let rest = placed.objects.last().unwrap();
        assert!(rest.grid.is_none() && rest.surface.is_some());
        assert!(placed.notes.last().unwrap().contains("surface bake"));
        let want: u64 = placed.objects.iter().map(grid_vertices).sum();
        let planes: u64 = placed.objects[..placed.objects.len() - 1]
            .iter()
            .map(grid_vertices)
            .sum();
        let third = (rest.mesh.vertex_count() as u64).div_ceil(3);
        assert_eq!(want, planes + third);
        let base = place_object(
            &room,
            &AutoGrids {
                planar_grids: false,
                ..surface
            },
        );
        let rest = base.objects.last().unwrap();
        assert!(rest.surface.is_none(), "the baseline is one 3D grid");
        let got = grid_vertices(rest);
        assert!(got <= want && got * 10 >= want * 9, "{got} of {want}");
    }

    #[test]
    fn triangles_coarser_than_two_cells_keep_a_3d_grid() {
        let params = crate::shapes::StatueParams {
            triangles: 2_000,
            ..Default::default()
        };
        let statue = Object::new(crate::shapes::statue("statue", params));
        let edge = typical_edge(&statue.mesh);
        let with_cell = |cell: f32| {
            let settings = AutoGrids {
                cell_3d: Some(cell),
                // No plane holds all of the area: the statue is all rest.
                min_plane_share: 1.0,
                ..AutoGrids::default()
            };
            place_object(&statue, &settings)
        };
        let fine = with_cell(edge);
        assert!(fine.objects[0].surface.is_some(), "{:#?}", fine.notes);
        assert!(
            fine.notes[0].contains("typical edge 1.00 of a 3D cell"),
            "{:#?}",
            fine.notes
        );
        let coarse = with_cell(edge / 2.5);
        assert!(coarse.objects[0].surface.is_none(), "{:#?}", coarse.notes);
        assert!(matches!(
            coarse.objects[0].grid,
            Some(GridSpec::Volume { .. })
        ));
    }

    #[test]
    fn absurd_cells_grow_to_the_vertex_budget_without_overflow() {
        for cell in [1e-30, f32::MIN_POSITIVE, 1e-3] {
            let c = budgeted_cell(cell, &[1e6, 1e6, 1e6]);
            let n: f64 = (0..3).map(|_| (1e6 / f64::from(c)).ceil() + 1.0).product();
            assert!(n <= MAX_AUTO_VERTICES as f64, "{cell}: {c} gives {n}");
        }
    }

    #[test]
    fn a_scene_that_places_grids_is_kept_and_small_planes_stay_with_the_rest() {
        let mut scene = crate::default_scene();
        assert!(!place_scene(&mut scene, &AutoGrids::default()));
        // One small quad beside a big one: the small one (under 2% of the
        // area) stays in the rest, which is then under 1%: no grid.
        let mut small = crate::shapes::quad("small", 0.1, 0.1);
        small.transform(glam::Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)));
        let big = crate::shapes::quad("big", 4.0, 4.0);
        let object = Object::new(Mesh::merge("pair", vec![big, small]));
        let placement = place_object(&object, &AutoGrids::default());
        assert_eq!(placement.objects.len(), 2, "{:#?}", placement.notes);
        assert!(placement.objects[1].grid.is_none());
        assert!(placement.notes[1].contains("reads the enclosing 3D grid"));
    }
}
