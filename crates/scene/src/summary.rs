//! A human-readable account of a loaded scene: what `ivg info` prints.
//!
//! It lists what was actually loaded (not what the file claimed): per object
//! its triangles, vertices, bounds, attributes, materials and what it asks
//! for; then materials, textures, lights, cameras, bake settings and every
//! warning a loader raised. Positions (bounds, lights, cameras) are printed
//! in the file's own coordinates, `scene.origin + relative` summed in f64, so
//! survey coordinates read back as the file gave them.

use std::fmt::Write;

use glam::{DVec3, Vec3};

use crate::light::LightKind;
use crate::scene::GridSize;
use crate::scene::{GridSpec, Object, Scene, SimplifyTarget};

/// The multi-line description of `scene`.
pub fn describe(scene: &Scene) -> String {
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = write_description(&mut s, scene);
    s
}

fn write_description(s: &mut String, scene: &Scene) -> std::fmt::Result {
    let src = scene
        .source
        .as_ref()
        .map_or_else(|| "built in".to_string(), |p| p.display().to_string());
    writeln!(s, "scene `{}` ({src})", scene.name)?;
    if scene.origin != DVec3::ZERO {
        writeln!(
            s,
            "  scene origin {} (f64; the engine works relative to it, positions below are world = origin + relative)",
            fmt_d(scene.origin)
        )?;
    }
    let (lo, hi) = scene.world_bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    writeln!(
        s,
        "  {} object(s), {} triangles, bounds {} .. {} (size {})",
        scene.objects.len(),
        scene.triangle_count(),
        fmt_d(lo),
        fmt_d(hi),
        fmt_d(hi - lo)
    )?;
    writeln!(s, "objects:")?;
    for o in &scene.objects {
        write_object_geometry(s, scene, o)?;
        write_object_plan(s, o)?;
    }
    write_materials(s, scene)?;
    write_textures_and_lights(s, scene)?;
    let world = |p: Vec3| fmt_d(scene.to_world(p));
    writeln!(s, "cameras: {}", scene.cameras.len())?;
    for c in &scene.cameras {
        writeln!(
            s,
            "  {}: at {} looking {}, vertical fov {:.1}°",
            c.name,
            world(c.position),
            fmt_v(c.forward().to_array()),
            c.yfov.to_degrees()
        )?;
    }
    let bake = &scene.bake;
    let opt = |v: Option<String>| v.unwrap_or_else(|| "preset".into());
    writeln!(
        s,
        "bake: preset {:?}, samples/vertex {}, max bounces {}, seed {}",
        bake.preset,
        opt(bake.samples_per_vertex.map(|v| v.to_string())),
        opt(bake.max_bounces.map(|v| v.to_string())),
        opt(bake.seed.map(|v| v.to_string()))
    )?;
    if !scene.notes.is_empty() {
        writeln!(s, "chosen by ivg (the file says nothing):")?;
        for n in &scene.notes {
            writeln!(s, "  {n}")?;
        }
    }
    writeln!(s, "warnings: {}", scene.warnings.len())?;
    for w in &scene.warnings {
        writeln!(s, "  {w}")?;
    }
    Ok(())
}

/// An object's mesh: counts, source, bounds (world), attributes and size.
fn write_object_geometry(s: &mut String, scene: &Scene, o: &Object) -> std::fmt::Result {
    let m = &o.mesh;
    let ob = m.bounds();
    writeln!(
        s,
        "  {}: {} triangles, {} vertices, {} group(s)",
        o.name,
        m.triangle_count(),
        m.vertex_count(),
        m.groups.len()
    )?;
    if let Some(p) = &o.source {
        writeln!(s, "    from {}", p.display())?;
    }
    let local = scene.origin + m.origin;
    writeln!(
        s,
        "    bounds {} .. {} (size {})",
        fmt_d(local + ob.min.as_dvec3()),
        fmt_d(local + ob.max.as_dvec3()),
        fmt_v(ob.size().to_array())
    )?;
    if m.origin != DVec3::ZERO {
        writeln!(
            s,
            "    recentred: local origin at {:.3} {:.3} {:.3} (survey coordinates)",
            local.x, local.y, local.z
        )?;
    }
    let mut attrs = vec!["normals"];
    if m.uvs.is_some() {
        attrs.push("uvs");
    }
    if m.tangents.is_some() {
        attrs.push("tangents");
    }
    if m.colors.is_some() {
        attrs.push("colours");
    }
    let mut used: Vec<u32> = m.material_ids.clone();
    used.sort_unstable();
    used.dedup();
    writeln!(
        s,
        "    attributes: {}; {} material(s); {:.1} MiB",
        attrs.join(", "),
        used.len(),
        m.memory_bytes() as f64 / (1 << 20) as f64
    )?;
    Ok(())
}

/// What is asked of an object: its grid, simplification, detail, groups.
fn write_object_plan(s: &mut String, o: &Object) -> std::fmt::Result {
    let m = &o.mesh;
    match &o.grid {
        Some(GridSpec::Volume { resolution, margin }) => writeln!(
            s,
            "    3D grid {}, margin {margin}",
            match resolution {
                GridSize::Vertices([x, y, z]) => format!("{x}×{y}×{z}"),
                GridSize::Cell(c) => format!("of {c} m cells"),
            }
        )?,
        Some(GridSpec::Planar {
            resolution,
            facing,
            offset,
        }) => writeln!(
            s,
            "    2D grid {}, facing {facing:?}, offset {}",
            match resolution {
                GridSize::Vertices([a, b]) => format!("{a} × {b}"),
                GridSize::Cell(c) => format!("of {c} m cells"),
            },
            offset.map_or_else(|| "auto".to_string(), |o| o.to_string())
        )?,
        None => {}
    }
    match o.simplify {
        Some(SimplifyTarget::Triangles(t)) => writeln!(s, "    simplify to {t} triangles")?,
        Some(SimplifyTarget::Ratio(r)) => {
            writeln!(s, "    simplify to {:.1}% of its triangles", 100.0 * r)?
        }
        None => {}
    }
    let detail: Vec<&str> = [(o.detail.apo, "APO"), (o.detail.atlas, "atlas")]
        .into_iter()
        .filter_map(|(on, n)| on.then_some(n))
        .collect();
    if !detail.is_empty() {
        writeln!(s, "    detail: {}", detail.join(" + "))?;
    }
    if m.groups.len() > 1 {
        let shown = m.groups.len().min(8);
        let names: Vec<&str> = m.groups[..shown].iter().map(|g| g.name.as_str()).collect();
        let more = if m.groups.len() > shown {
            format!(", … {} more", m.groups.len() - shown)
        } else {
            String::new()
        };
        writeln!(s, "    groups: {}{more}", names.join(", "))?;
    }
    Ok(())
}

/// The materials with their textures, emission and normal maps.
fn write_materials(s: &mut String, scene: &Scene) -> std::fmt::Result {
    writeln!(s, "materials: {}", scene.materials.len())?;
    for (i, m) in scene.materials.iter().enumerate() {
        let mut extra = Vec::new();
        if let Some(t) = m.base_color_texture {
            extra.push(format!("base colour texture {}", texture_name(scene, t)));
        }
        if m.is_emissive() {
            extra.push(format!("emission {}", fmt_v(m.emission.to_array())));
        }
        if let Some(t) = m.emission_texture {
            extra.push(format!("emission texture {}", texture_name(scene, t)));
        }
        if let Some(n) = m.normal_map {
            extra.push(format!(
                "{:?} map {} (scale {})",
                n.kind,
                texture_name(scene, n.texture),
                n.scale
            ));
        }
        if m.double_sided {
            extra.push("double-sided".into());
        }
        let extra = if extra.is_empty() {
            String::new()
        } else {
            format!("; {}", extra.join("; "))
        };
        writeln!(
            s,
            "  [{i}] {}: albedo {}{extra}",
            m.name,
            fmt_v(m.base_color.to_array())
        )?;
    }
    Ok(())
}

/// Texture memory and the lights, positions in world coordinates.
fn write_textures_and_lights(s: &mut String, scene: &Scene) -> std::fmt::Result {
    let world = |p: Vec3| fmt_d(scene.to_world(p));
    let texels: usize = scene.textures.iter().map(|t| t.memory_bytes()).sum();
    writeln!(
        s,
        "textures: {} ({:.1} MiB decoded)",
        scene.textures.len(),
        texels as f64 / (1 << 20) as f64
    )?;
    writeln!(s, "lights: {}", scene.lights.len())?;
    for l in &scene.lights {
        let what = match l.kind {
            LightKind::Point => format!("point at {}, {} cd", world(l.position), l.intensity),
            LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => format!(
                "spot at {} towards {}, {} cd, cone {:.1}°..{:.1}°",
                world(l.position),
                fmt_v(l.direction.to_array()),
                l.intensity,
                inner_cone_angle.to_degrees(),
                outer_cone_angle.to_degrees()
            ),
            LightKind::Directional => format!(
                "directional towards {}, {} lx",
                fmt_v(l.direction.to_array()),
                l.intensity
            ),
        };
        let range = l.range.map_or_else(String::new, |r| format!(", range {r}"));
        writeln!(
            s,
            "  {}: {what}, colour {}{range}",
            l.name,
            fmt_v(l.color.to_array())
        )?;
    }
    Ok(())
}

fn texture_name(scene: &Scene, id: usize) -> String {
    scene.textures.get(id).map_or_else(
        || format!("#{id} (missing)"),
        |t| format!("{} ({}×{})", t.name, t.width, t.height),
    )
}

/// An f64 position, millimetres shown (what survey files give).
fn fmt_d(v: DVec3) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

fn fmt_v(v: [f32; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", v[0], v[1], v[2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::default_scene::{DefaultSceneOptions, build};

    #[test]
    fn describes_objects_lights_and_grids() {
        let scene = build(DefaultSceneOptions {
            statue_triangles: 2_000,
            simplified_triangles: 500,
        });
        let text = describe(&scene);
        for needle in [
            "scene `default room`",
            "statue:",
            "3D grid 8×16×8",
            "2D grid 32 × 32",
            "2D grid 32 × 16",
            "corner spot: spot",
            "detail: APO + atlas",
            "cameras: 1",
        ] {
            assert!(text.contains(needle), "missing `{needle}` in:\n{text}");
        }
    }
}
