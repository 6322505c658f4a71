//! Building a site in memory: every file with its part, so that the size
//! report and the budget are known before anything is written.

use std::path::Path;

use glam::Vec3;
use ivg_grid::{BakedGrid, Basis, SurfaceBake};
use ivg_render::RendererSettings;
use ivg_render::interface::{self, ObjectDetailRef, PackedScene, TextureRef};
use ivg_scene::tour::{Redistribution, TourExposure};
use ivg_scene::{Camera, LightKind, Scene, Texture};
use serde_json::{Value, json};

use crate::error::{PublishError, Result};
use crate::glb::{self, EncodedMesh};

/// The version of `manifest.json`'s format (`web/manifest.schema.json`).
pub const MANIFEST_VERSION: u32 = 1;

/// What a file of the site is, for the size report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Part {
    /// `index.html`, the viewer's scripts and style.
    Viewer,
    /// The WGSL modules.
    Shaders,
    /// `manifest.json`, its schema, `layout.json`, `scene-gpu.json`.
    Description,
    /// The GLB meshes.
    Meshes,
    /// The grid texels.
    Grids,
    /// The surface bakes' coefficients.
    Surfaces,
    /// APO and atlas data.
    Detail,
    /// Material textures.
    Textures,
    /// The fallback still image.
    Still,
}

impl Part {
    /// Every part, in report order.
    pub const ALL: [Part; 9] = [
        Part::Viewer,
        Part::Shaders,
        Part::Description,
        Part::Meshes,
        Part::Grids,
        Part::Surfaces,
        Part::Detail,
        Part::Textures,
        Part::Still,
    ];

    /// Its name in the report and the manifest.
    pub fn name(self) -> &'static str {
        match self {
            Part::Viewer => "viewer",
            Part::Shaders => "shaders",
            Part::Description => "description",
            Part::Meshes => "meshes",
            Part::Grids => "grids",
            Part::Surfaces => "surfaces",
            Part::Detail => "detail",
            Part::Textures => "textures",
            Part::Still => "still",
        }
    }
}

/// One file of a site.
#[derive(Clone, Debug)]
pub struct SiteFile {
    /// Its path in the site, `/`-separated.
    pub path: String,
    /// What it is.
    pub part: Part,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

/// The fallback image shown where WebGPU is missing: `ivg render`'s frame
/// of scene camera `camera`.
#[derive(Clone, Debug)]
pub struct Still {
    /// PNG bytes.
    pub png: Vec<u8>,
    /// The camera it shows.
    pub camera: usize,
    /// Its size in pixels.
    pub size: (u32, u32),
}

/// What to publish.
#[derive(Clone, Debug)]
pub struct SiteInput<'a> {
    /// The scene as loaded (its name, tour and credits).
    pub scene: &'a Scene,
    /// The scene the renderer draws: the simplified one.
    pub simplified: &'a Scene,
    /// The baked grids, in the scene's frame.
    pub grids: &'a [BakedGrid],
    /// The surface bakes (`<object>.surface.exr`), in the scene's frame and
    /// per vertex of the objects' meshes in `simplified`.
    pub surfaces: &'a [SurfaceBake],
    /// The detail structures, by object.
    pub details: &'a [ivg_apo::DetailStructures],
    /// The renderer's settings (shadow maps).
    pub settings: RendererSettings,
    /// The grids' basis (`None`: each grid's default).
    pub basis: Option<Basis>,
    /// Whether atlases and APOs are published (the budget may drop them).
    pub with_atlas: bool,
    /// Whether APOs are published.
    pub with_apo: bool,
    /// The fallback image.
    pub still: Option<Still>,
    /// Publish objects whose terms forbid redistribution.
    pub allow_restricted: bool,
}

/// A site in memory.
#[derive(Clone, Debug)]
pub struct Site {
    /// Its files.
    pub files: Vec<SiteFile>,
    /// Warnings (terms not stated, what the renderer skipped).
    pub warnings: Vec<String>,
}

impl Site {
    /// Total bytes.
    pub fn bytes(&self) -> u64 {
        self.files.iter().map(|f| f.bytes.len() as u64).sum()
    }

    /// Bytes of each part.
    pub fn bytes_by_part(&self) -> Vec<(Part, u64)> {
        Part::ALL
            .iter()
            .map(|&p| {
                let n = self
                    .files
                    .iter()
                    .filter(|f| f.part == p)
                    .map(|f| f.bytes.len() as u64)
                    .sum();
                (p, n)
            })
            .collect()
    }

    /// The file at `path`, if the site has it.
    pub fn file(&self, path: &str) -> Option<&SiteFile> {
        self.files.iter().find(|f| f.path == path)
    }

    /// Writes every file under `dir` (created if missing); files already
    /// there that the site does not have are left alone.
    pub fn write(&self, dir: &Path) -> Result<()> {
        for f in &self.files {
            let path = dir.join(&f.path);
            let io = |e: std::io::Error| PublishError::File {
                path: path.clone(),
                message: e.to_string(),
            };
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(io)?;
            }
            std::fs::write(&path, &f.bytes).map_err(io)?;
        }
        Ok(())
    }
}

/// The viewer's files, embedded at build time (publishing needs no Node).
const VIEWER_FILES: [(&str, &str); 10] = [
    ("index.html", include_str!("../web/index.html")),
    ("viewer/style.css", include_str!("../web/style.css")),
    ("viewer/main.js", include_str!("../web/main.js")),
    ("viewer/renderer.js", include_str!("../web/renderer.js")),
    ("viewer/glb.js", include_str!("../web/glb.js")),
    ("viewer/camera.js", include_str!("../web/camera.js")),
    ("viewer/ui.js", include_str!("../web/ui.js")),
    (
        "viewer/meshopt_decoder.mjs",
        include_str!("../web/meshopt_decoder.mjs"),
    ),
    (
        "viewer/meshoptimizer-license.txt",
        include_str!("../web/LICENSE-meshoptimizer.txt"),
    ),
    (
        "manifest.schema.json",
        include_str!("../web/manifest.schema.json"),
    ),
];

/// A file name for `name`: lower-case letters, digits and dashes.
pub fn slug(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    while s.contains("--") {
        s = s.replace("--", "-");
    }
    let s = s.trim_matches('-').to_string();
    if s.is_empty() { "object".into() } else { s }
}

fn words_le(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

fn b64(bytes: &[u8]) -> String {
    const TABLE: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(TABLE[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn png(texture: &Texture) -> Result<Vec<u8>> {
    let image = image::RgbaImage::from_raw(texture.width, texture.height, texture.rgba8.clone())
        .ok_or_else(|| {
            PublishError::Encode(format!(
                "texture `{}`: {}×{} texels but {} bytes",
                texture.name,
                texture.width,
                texture.height,
                texture.rgba8.len()
            ))
        })?;
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| PublishError::Encode(format!("texture `{}`: {e}", texture.name)))?;
    Ok(out.into_inner())
}

/// Refuses objects of `scene` whose terms forbid redistribution (unless
/// `allow_restricted`); warns about file-based objects whose terms are not
/// stated. [`build_site`] calls it; a caller that bakes first calls it
/// before the bake, so that a refused scene costs nothing.
pub fn check_terms(
    scene: &Scene,
    allow_restricted: bool,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let mut unstated = Vec::new();
    for o in &scene.objects {
        let credit = credit_of(scene, o);
        match credit.map(|c| c.redistribution) {
            Some(Redistribution::Forbidden) if !allow_restricted => {
                return Err(PublishError::Restricted {
                    object: o.name.clone(),
                    terms: credit
                        .and_then(|c| c.terms.clone())
                        .unwrap_or_else(|| "redistribution = \"forbidden\"".into()),
                });
            }
            Some(Redistribution::Forbidden) => warnings.push(format!(
                "object `{}`: its terms forbid redistribution; published because --allow-restricted was given",
                o.name
            )),
            Some(Redistribution::Unstated) | None
                if o.source.is_some() && !unstated.contains(&o.source) =>
            {
                unstated.push(o.source.clone());
                warnings.push(format!(
                    "object `{}`: the scene file states no terms for its file (`terms`, \
                     `redistribution`); check that you may publish it",
                    o.name
                ))
            }
            _ => {}
        }
    }
    Ok(())
}

/// The credit of `o`: its own, or that of the object it was split from
/// (the parts of an automatic placement share their model's file).
fn credit_of<'a>(scene: &'a Scene, o: &ivg_scene::Object) -> Option<&'a ivg_scene::tour::Credit> {
    let own = scene.credits.iter().find(|c| c.object == o.name);
    own.or_else(|| {
        let same_file = |c: &&ivg_scene::tour::Credit| {
            scene
                .objects
                .iter()
                .any(|x| x.name == c.object && x.source.is_some() && x.source == o.source)
        };
        scene.credits.iter().find(same_file)
    })
}

/// Builds the site of `input` in memory.
pub fn build_site(input: &SiteInput<'_>) -> Result<Site> {
    let mut warnings = Vec::new();
    check_terms(input.scene, input.allow_restricted, &mut warnings)?;
    let mut files: Vec<SiteFile> = VIEWER_FILES
        .iter()
        .map(|(path, text)| SiteFile {
            path: (*path).into(),
            part: if path.ends_with(".json") {
                Part::Description
            } else {
                Part::Viewer
            },
            bytes: text.as_bytes().to_vec(),
        })
        .collect();
    for m in ivg_shaders::MODULES {
        files.push(SiteFile {
            path: format!("shaders/{}", m.name),
            part: Part::Shaders,
            bytes: m.source.as_bytes().to_vec(),
        });
    }

    // Meshes: encoded, then decoded back; the renderer's data is packed
    // from the decoded meshes, so it matches what the browser draws.
    let mut drawn = input.simplified.clone();
    let mut encoded: Vec<Option<EncodedMesh>> = Vec::new();
    for object in &mut drawn.objects {
        if object.mesh.triangles.is_empty() {
            encoded.push(None);
            continue;
        }
        let normal_mapped = object.mesh.material_ids.iter().any(|&m| {
            input
                .simplified
                .materials
                .get(m as usize)
                .is_some_and(|m| m.normal_map.is_some())
        });
        let tangents = normal_mapped.then(|| match &object.mesh.tangents {
            Some(t) if t.len() == object.mesh.positions.len() => t.clone(),
            _ => ivg_scene::scene::tangents_from_uvs(&object.mesh),
        });
        let e = glb::encode(
            &object.mesh,
            &input.simplified.materials,
            tangents.as_deref(),
        )?;
        object.mesh = e.decoded.clone();
        encoded.push(Some(e));
    }
    let atlases: Vec<Option<ivg_apo::Atlas>> = drawn
        .objects
        .iter()
        .zip(&encoded)
        .map(|(o, e)| {
            let d = input.details.iter().find(|d| d.object == o.name)?;
            let (atlas, e) = (d.atlas.as_ref()?, e.as_ref()?);
            input.with_atlas.then(|| reorder_atlas(atlas, &e.origin))
        })
        .collect();
    let details: Vec<ObjectDetailRef<'_>> = drawn
        .objects
        .iter()
        .zip(&atlases)
        .filter_map(|(o, atlas)| {
            let d = input.details.iter().find(|d| d.object == o.name)?;
            Some(ObjectDetailRef {
                object: &d.object,
                apo: d.apo.as_ref().filter(|_| input.with_apo),
                atlas: atlas.as_ref(),
            })
        })
        .collect();
    // Surface bakes: per vertex of the simplified meshes, put in the
    // decoded meshes' vertex order (the renderer's packing then checks
    // every vertex's position against the decoded one).
    let surfaces = input
        .surfaces
        .iter()
        .map(|bake| {
            let at = input
                .simplified
                .objects
                .iter()
                .position(|o| o.name == bake.object);
            match at.and_then(|i| Some((&input.simplified.objects[i].mesh, encoded[i].as_ref()?))) {
                Some((mesh, e)) => reorder_surface(bake, mesh, &e.vertex_origin),
                // No such object: the packing names the objects there are.
                None => Ok(bake.clone()),
            }
        })
        .collect::<Result<Vec<_>>>()?;
    let packed = interface::pack_scene(
        &drawn,
        input.grids,
        &surfaces,
        &details,
        &input.settings,
        input.basis,
    )?;
    warnings.extend(packed.warnings.iter().cloned());
    if input.simplified.bake.environment_map.is_some() {
        warnings.push(
            "the scene's environment map is not published: the site draws the background colour where no geometry is".into(),
        );
    }

    let mut gpu_objects = Vec::new();
    let mut manifest_objects = Vec::new();
    let mut object_files: Vec<SiteFile> = Vec::new();
    let mut po = packed.objects.iter();
    for (object, e) in drawn.objects.iter().zip(&encoded) {
        let Some(e) = e else { continue };
        let Some(p) = po.next() else { break };
        let slug = slug(&object.name);
        let mesh_path = format!("meshes/{slug}.glb");
        object_files.push(SiteFile {
            path: mesh_path.clone(),
            part: Part::Meshes,
            bytes: e.glb.clone(),
        });
        let mut detail = json!({});
        if let Some((uniform, nodes)) = &p.detail.apo {
            let path = format!("detail/{slug}.apo.bin");
            object_files.push(SiteFile {
                path: path.clone(),
                part: Part::Detail,
                bytes: words_le(nodes),
            });
            detail["apo"] =
                json!({"uniform": b64(uniform), "nodes": path, "nodeCount": nodes.len()});
        }
        if let Some((page, layers, texels, charts)) = &p.detail.atlas {
            let pages = format!("detail/{slug}.atlas.bin");
            let chart_path = format!("detail/{slug}.charts.bin");
            object_files.push(SiteFile {
                path: pages.clone(),
                part: Part::Detail,
                bytes: words_le(texels),
            });
            object_files.push(SiteFile {
                path: chart_path.clone(),
                part: Part::Detail,
                bytes: charts.clone(),
            });
            let order = format!("detail/{slug}.order.bin");
            object_files.push(SiteFile {
                path: order.clone(),
                part: Part::Detail,
                bytes: words_le(&p.triangle_order),
            });
            detail["atlas"] = json!({"pageSize": page, "layers": layers, "pages": pages,
                "charts": chart_path, "triangleOrder": order});
        }
        let surface = p.surface.as_ref().map(|s| {
            let path = format!("surfaces/{slug}.bin");
            object_files.push(SiteFile {
                path: path.clone(),
                part: Part::Surfaces,
                bytes: words_le(&s.words),
            });
            (path, s)
        });
        gpu_objects.push(json!({
            "name": object.name,
            "mesh": mesh_path,
            "uniform": b64(&p.uniform),
            "indexCount": p.indices.len(),
            "tangents": p.tangents,
            "colors": p.colors,
            "grid": p.grid,
            "draws": p.draws.iter().map(|d| json!({
                "material": d.material, "first": d.indices.start, "count": d.indices.end - d.indices.start,
                "variants": {
                    "simplified": variant_modes(d.variants[0]),
                    "apo": variant_modes(d.variants[1]),
                    "atlas": variant_modes(d.variants[2]),
                },
            })).collect::<Vec<_>>(),
            "detail": detail,
            "surface": surface.as_ref().map(|(path, s)| json!({
                "file": path, "basis": s.basis.to_string(), "vertexCount": s.vertex_count,
                "slabs": s.slabs,
            })),
        }));
        let credit = input.scene.credits.iter().find(|c| c.object == object.name);
        manifest_objects.push(json!({
            "name": object.name,
            "mesh": mesh_path,
            "triangles": object.mesh.triangles.len(),
            "vertices": object.mesh.positions.len(),
            "grid": p.grid.map(|g| format!("grids/{}.texels.bin", slug_of_grid(&packed, g))),
            "apo": p.detail.apo.is_some(),
            "atlas": p.detail.atlas.is_some(),
            "surface": surface.as_ref().map(|(path, _)| path),
            "credit": credit.map(|c| json!({
                "source": c.source, "terms": c.terms,
                "redistribution": match c.redistribution {
                    Redistribution::Allowed => "allowed",
                    Redistribution::Forbidden => "forbidden",
                    Redistribution::Unstated => "unstated",
                },
            })),
        }));
    }
    files.extend(object_files);

    let grids: Vec<Value> = packed
        .grids
        .iter()
        .map(|g| {
            let path = format!("grids/{}.texels.bin", slug(&g.object));
            files.push(SiteFile {
                path: path.clone(),
                part: Part::Grids,
                bytes: words_le(&g.texels),
            });
            let constants: serde_json::Map<String, Value> = g
                .constants
                .iter()
                .map(|(k, x)| ((*k).to_string(), json!(x)))
                .collect();
            json!({"object": g.object, "basis": g.basis.to_string(), "uniform": b64(&g.uniform),
                   "extent": g.extent, "texels": path, "format": "rgba32uint", "constants": constants})
        })
        .collect();

    let textures = texture_files(input.simplified, &packed, &mut files)?;
    let materials: Vec<Value> = packed
        .materials
        .iter()
        .map(|m| {
            let tex = |t: Option<TextureRef>| t.map(|t| texture_path(&textures, t));
            json!({"name": m.name, "uniform": b64(&m.uniform), "baseColor": tex(m.base_color),
                   "emission": tex(m.emission), "normal": tex(m.normal),
                   "normalMapped": m.normal_mapped, "doubleSided": m.double_sided})
        })
        .collect();
    let variants: Vec<Value> = packed
        .variants
        .iter()
        .map(|v| {
            let constants: serde_json::Map<String, Value> = v
                .constants
                .iter()
                .map(|(k, x)| ((*k).to_string(), json!(x)))
                .collect();
            json!({"name": v.name, "constants": constants, "pipeline": v.pipeline,
                   "vertexEntry": v.vertex_entry, "fragmentEntry": v.fragment_entry,
                   "vertexBuffers": v.vertex_buffers, "cullBack": v.cull_back})
        })
        .collect();
    let gpu = json!({
        "version": MANIFEST_VERSION,
        "lights": b64(&packed.lights),
        "lightCount": packed.light_count,
        "areaTriangles": b64(&packed.area_triangles),
        "areaLights": packed.area_lights,
        "shadow": {"layers": packed.shadow_layers, "mapSize": packed.shadow_map_size,
                   "matrices": b64(&packed.shadow_matrices), "views": b64(&packed.shadow_views)},
        "materials": materials,
        "objects": gpu_objects,
        "grids": grids,
        "variants": variants,
    });
    push_json(&mut files, "scene-gpu.json", &gpu)?;
    push_json(
        &mut files,
        "layout.json",
        &crate::layout::layout_json(&input.settings),
    )?;
    if let Some(still) = &input.still {
        files.push(SiteFile {
            path: "still.png".into(),
            part: Part::Still,
            bytes: still.png.clone(),
        });
    }
    let manifest = manifest_json(input, &drawn, &packed, manifest_objects, &files);
    push_json(&mut files, "manifest.json", &manifest)?;
    Ok(Site { files, warnings })
}

fn slug_of_grid(packed: &PackedScene, g: usize) -> String {
    slug(&packed.grids[g].object)
}

fn variant_modes(v: [usize; 3]) -> Value {
    // interface::LIGHT_MODES order: both, direct, indirect.
    json!({"both": v[0], "direct": v[1], "indirect": v[2]})
}

fn push_json(files: &mut Vec<SiteFile>, path: &str, value: &Value) -> Result<()> {
    let bytes =
        serde_json::to_vec_pretty(value).map_err(|e| PublishError::Encode(e.to_string()))?;
    files.push(SiteFile {
        path: path.into(),
        part: Part::Description,
        bytes,
    });
    Ok(())
}

/// `(reference, path, colour space)` of every texture a material binds.
struct TextureFiles(Vec<(TextureRef, String)>);

fn texture_path(t: &TextureFiles, r: TextureRef) -> String {
    t.0.iter()
        .find(|(x, _)| *x == r)
        .map(|(_, p)| p.clone())
        .unwrap_or_default()
}

fn texture_files(
    scene: &Scene,
    packed: &PackedScene,
    files: &mut Vec<SiteFile>,
) -> Result<TextureFiles> {
    let mut out = TextureFiles(Vec::new());
    for m in &packed.materials {
        for r in [m.base_color, m.emission, m.normal].into_iter().flatten() {
            if out.0.iter().any(|(x, _)| *x == r) {
                continue;
            }
            let (texture, path) = match r {
                TextureRef::Scene(i) => (
                    &scene.textures[i],
                    format!("textures/{i}-{}.png", slug(&scene.textures[i].name)),
                ),
                TextureRef::Derived(i) => (
                    &packed.derived_textures[i],
                    format!(
                        "textures/normal-{i}-{}.png",
                        slug(&packed.derived_textures[i].name)
                    ),
                ),
            };
            files.push(SiteFile {
                path: path.clone(),
                part: Part::Textures,
                bytes: png(texture)?,
            });
            out.0.push((r, path));
        }
    }
    Ok(out)
}

fn camera_json(c: &Camera, bounds_centre: Vec3) -> Value {
    let forward = c.forward();
    let distance = (bounds_centre - c.position).dot(forward).max(0.1);
    let target = c.position + forward * distance;
    let up = c.rotation * Vec3::Y;
    json!({
        "name": c.name,
        "position": c.position.to_array(),
        "rotation": c.rotation.to_array(),
        "target": target.to_array(),
        "up": up.to_array(),
        "yfov": c.yfov,
        "near": c.znear,
        "far": c.zfar,
    })
}

fn manifest_json(
    input: &SiteInput<'_>,
    drawn: &Scene,
    packed: &PackedScene,
    objects: Vec<Value>,
    files: &[SiteFile],
) -> Value {
    let bounds = drawn.bounds();
    let centre = if bounds.is_empty() {
        Vec3::ZERO
    } else {
        bounds.center()
    };
    let mut cameras: Vec<Camera> = drawn.cameras.clone();
    if cameras.is_empty() {
        cameras.push(Camera::framing(&bounds));
    }
    let lights: Vec<Value> = drawn
        .lights
        .iter()
        .map(|l| {
            let (kind, inner, outer) = match l.kind {
                LightKind::Point => ("point", None, None),
                LightKind::Spot {
                    inner_cone_angle,
                    outer_cone_angle,
                } => (
                    "spot",
                    Some(inner_cone_angle.to_degrees()),
                    Some(outer_cone_angle.to_degrees()),
                ),
                LightKind::Directional => ("directional", None, None),
            };
            json!({"name": l.name, "kind": kind, "position": l.position.to_array(),
                   "direction": l.direction.to_array(), "color": l.color.to_array(),
                   "intensity": l.intensity, "range": l.range,
                   "innerConeDeg": inner, "outerConeDeg": outer})
        })
        .collect();
    let tour = &input.scene.tour;
    let mut detail_modes = vec!["simplified"];
    if packed.objects.iter().any(|o| o.detail.apo.is_some()) {
        detail_modes.push("apo");
    }
    if packed.objects.iter().any(|o| o.detail.atlas.is_some()) {
        detail_modes.push("atlas");
    }
    let default_detail = if detail_modes.contains(&"apo") {
        "apo"
    } else {
        detail_modes.last().copied().unwrap_or("simplified")
    };
    let file_list: Vec<Value> = files
        .iter()
        .map(|f| json!({"path": f.path, "part": f.part.name(), "bytes": f.bytes.len()}))
        .collect();
    let origin = drawn.origin;
    json!({
        "format": "ivg-tour",
        "version": MANIFEST_VERSION,
        "title": input.scene.name,
        "generator": concat!("ivg publish ", env!("CARGO_PKG_VERSION")),
        "origin": [origin.x, origin.y, origin.z],
        "bounds": {"min": bounds.min.to_array(), "max": bounds.max.to_array()},
        "exposure": match tour.exposure {
            TourExposure::Auto => json!({"mode": "auto"}),
            TourExposure::Manual(e) => json!({"mode": "manual", "value": e}),
        },
        "toneMap": "aces",
        "background": [0.0, 0.0, 0.0],
        "detailModes": detail_modes,
        "defaultDetail": default_detail,
        "still": input.still.as_ref().map(|s| json!({"file": "still.png", "camera": s.camera,
            "width": s.size.0, "height": s.size.1})),
        "objects": objects,
        "lights": lights,
        "cameras": cameras.iter().map(|c| camera_json(c, centre)).collect::<Vec<_>>(),
        "steps": tour.steps.iter().map(|s| json!({"title": s.title, "text": s.text, "camera": s.camera,
            "light": s.light.name(), "annotations": s.annotations})).collect::<Vec<_>>(),
        "annotations": tour.annotations.iter().map(|a| json!({"id": a.id, "text": a.text,
            "anchor": a.anchor.to_array(), "normal": a.normal.to_array()})).collect::<Vec<_>>(),
        "layout": "layout.json",
        "gpu": "scene-gpu.json",
        "files": file_list,
    })
}

/// `bake` (of the source mesh `mesh`) with its vertices in the decoded
/// mesh's order: decoded vertex `v` is source vertex `vertex_origin[v]`.
/// A bake of another vertex count is an error naming its file.
fn reorder_surface(
    bake: &SurfaceBake,
    mesh: &ivg_scene::Mesh,
    vertex_origin: &[u32],
) -> Result<SurfaceBake> {
    let file = ivg_grid::surface_file(Path::new(""), &bake.object)
        .display()
        .to_string();
    let bad = |message: String| PublishError::Surface {
        object: bake.object.clone(),
        file: file.clone(),
        message,
    };
    bake.check(Path::new(&file))
        .map_err(|e| bad(e.to_string()))?;
    if bake.vertex_count() != mesh.positions.len() {
        return Err(bad(format!(
            "{} vertices in the surface bake, {} in the simplified mesh published \
             (baked on another mesh or another simplification target?)",
            bake.vertex_count(),
            mesh.positions.len()
        )));
    }
    let k = bake.stride();
    let mut out = bake.clone();
    let pick = |v: &u32| *v as usize;
    out.positions = vertex_origin
        .iter()
        .map(|v| bake.positions[pick(v)])
        .collect();
    out.coefficients = vertex_origin
        .iter()
        .flat_map(|v| {
            bake.coefficients[k * pick(v)..k * (pick(v) + 1)]
                .iter()
                .copied()
        })
        .collect();
    out.std_error = vertex_origin
        .iter()
        .map(|v| bake.std_error[pick(v)])
        .collect();
    out.state = vertex_origin.iter().map(|v| bake.state[pick(v)]).collect();
    Ok(out)
}

/// `atlas` with its triangles in the decoded mesh's order and corners:
/// decoded triangle `t` is source triangle `origin[t].0` rotated by
/// `origin[t].1` corners.
fn reorder_atlas(atlas: &ivg_apo::Atlas, origin: &[(u32, u8)]) -> ivg_apo::Atlas {
    let mut out = atlas.clone();
    out.corner_uvs = origin
        .iter()
        .map(|&(s, r)| {
            let uv = atlas.corner_uvs[s as usize];
            [0, 1, 2].map(|k| uv[(k + r as usize) % 3])
        })
        .collect();
    out.triangle_layers = origin
        .iter()
        .map(|&(s, _)| atlas.triangle_layers[s as usize])
        .collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ivg_scene::tour::Credit;

    /// A model split into parts by the automatic placement: `m wall 1` and
    /// the rest `m`, both from `m.obj`, the credit stated for `m`.
    fn split_model(redistribution: Option<Redistribution>) -> Scene {
        let part = |name: &str| ivg_scene::Object {
            source: Some("m.obj".into()),
            ..ivg_scene::Object::new(ivg_scene::shapes::quad(name, 1.0, 1.0))
        };
        let mut scene = Scene {
            objects: vec![part("m wall 1"), part("m")],
            ..Scene::default()
        };
        if let Some(redistribution) = redistribution {
            scene.credits.push(Credit {
                object: "m".into(),
                source: Some("someone".into()),
                terms: Some("CC BY 4.0".into()),
                redistribution,
            });
        }
        scene
    }

    #[test]
    fn the_parts_of_a_model_share_its_terms_and_one_warning() {
        let mut warnings = Vec::new();
        check_terms(
            &split_model(Some(Redistribution::Allowed)),
            false,
            &mut warnings,
        )
        .unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        check_terms(&split_model(None), false, &mut warnings).unwrap();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        let forbidden = split_model(Some(Redistribution::Forbidden));
        let e = check_terms(&forbidden, false, &mut Vec::new()).unwrap_err();
        assert!(e.to_string().contains("m wall 1"), "{e}");
    }
}
