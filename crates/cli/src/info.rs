//! `ivg info`: load a file (or build the default scene) and describe it.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

/// Loads `file` (the built-in scene when `None`) and prints its description.
pub fn run(file: Option<&Path>) -> Result<()> {
    if let Some(path) =
        file.filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")))
    {
        return grid(path);
    }
    println!("memory budget: {}", ivg_scene::budget::budget());
    let start = Instant::now();
    let scene = crate::load_scene(file)?;
    let elapsed = start.elapsed();
    print!("{}", ivg_scene::summary::describe(&scene));
    let settings = ivg_bake::BakeSettings::from_config(&scene.bake);
    print_grid_layouts(&scene, &settings);
    print!("{}", ivg_bake::effects::EffectPlan::new(&scene, &settings));
    println!("loaded in {:.2} s", elapsed.as_secs_f64());
    Ok(())
}

/// Each grid as it will be laid out (vertices per named axis, cell edges),
/// with a warning for elongated cells; a grid that cannot be laid out says why.
fn print_grid_layouts(scene: &ivg_scene::Scene, settings: &ivg_bake::BakeSettings) {
    for object in scene.objects.iter().filter(|o| o.grid.is_some()) {
        let Some(spec) = &object.grid else { continue };
        let max = settings.max_grid_vertices;
        match ivg_grid::GridLayout::for_object(object, spec, settings.planar_offset_fraction, max) {
            Ok(layout) => {
                println!("grid `{}`: {}", object.name, layout.describe());
                if let Some(w) = layout.elongation_warning() {
                    println!("warning: {w}");
                }
            }
            Err(e) => println!("grid `{}`: {e}", object.name),
        }
    }
    for (o, spec) in ivg_bake::surface::surface_objects(scene) {
        let basis = ivg_bake::surface::stored_basis(&spec);
        let per_vertex = spec
            .paths_per_vertex
            .map_or_else(|| "the bake's".to_string(), |n| n.to_string());
        let object = &scene.objects[o];
        let simplified = object.simplify.is_some() || object.scan.is_some();
        let points = if simplified && spec.points == ivg_scene::SurfacePoints::Scan {
            "points on the full scan"
        } else {
            "points on the mesh it draws"
        };
        println!(
            "surface bake `{}`: per vertex of its simplified mesh, {} ({} coefficients), \
             {per_vertex} paths per vertex, {} per point, {points}, smoothness {}",
            object.name,
            basis,
            basis.coefficients_per_vertex(),
            spec.paths_per_point,
            spec.smoothness
        );
    }
}

/// Describes a grid file: layout, samples and the bases its data holds.
fn grid(path: &Path) -> Result<()> {
    let (g, stamp) = ivg_grid::read_grid_stamped(path)?;
    let origin = stamp.origin;
    let l = &g.layout;
    println!(
        "grid file {}: object `{}`, {:?} grid, {}×{}×{} vertices, {} samples per vertex",
        path.display(),
        l.object,
        l.kind,
        l.resolution[0],
        l.resolution[1],
        l.resolution[2],
        g.samples_per_vertex
    );
    if origin != glam::DVec3::ZERO {
        let o = l.origin.as_dvec3() + origin;
        println!(
            "scene origin ({:.3}, {:.3}, {:.3}); grid vertex 0 at ({:.3}, {:.3}, {:.3})",
            origin.x, origin.y, origin.z, o.x, o.y, o.z
        );
    }
    if let Some(hash) = stamp.content_hash {
        println!("baked for the scene of content hash {hash:016x}");
    }
    println!("layout: {}", l.describe());
    print!("{}", ivg_grid::basis::describe_bases(&g.bases()));
    Ok(())
}
