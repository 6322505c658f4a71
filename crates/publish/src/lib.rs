//! Static web sites of ivg scenes (`ivg publish`): a folder that any web
//! server hosts, in which a small ES-module WebGPU viewer draws the scene
//! with its baked indirect light and normal detail through the same WGSL
//! as the desktop renderer, steps through a tour and shows annotations.
//!
//! A site holds (docs/publish.md has the details):
//!
//! ```text
//! index.html, viewer/*.js, viewer/style.css   the viewer (web/ in this crate, embedded)
//! shaders/*.wgsl       ivg_shaders::MODULES, verbatim: the browser composes nothing
//! layout.json          the renderer's GPU interface (crate::layout), from ivg_render::interface
//! scene-gpu.json       the scene's static GPU data packed by Rust: lights, shadow views,
//!                      materials, objects with their draws and variants, grid uniforms
//! manifest.json        the tour: objects and files, lights, cameras, steps, annotations,
//!                      exposure, credits and terms (schema: manifest.schema.json)
//! meshes/*.glb         glTF 2.0 + EXT_meshopt_compression + KHR_mesh_quantization (crate::glb)
//! grids/*.texels.bin   each grid's texels in the renderer's packed layout (Rgba32Uint)
//! surfaces/*.bin       each surface bake's coefficients as the renderer binds them (binding 17)
//! detail/*.bin         APO nodes, atlas pages, charts and triangle order
//! textures/*.png       material textures (bump maps as their derived normal maps)
//! still.png            ivg render's frame, shown where WebGPU is missing
//! ```
//!
//! ```
//! use ivg_publish::{Budget, SiteInput, publish};
//! let scene = ivg_scene::default_scene();
//! let (simplified, _) = ivg_scene::simplify::simplify_scene(&scene);
//! let input = SiteInput {
//!     scene: &scene,
//!     simplified: &simplified,
//!     grids: &[],
//!     surfaces: &[],
//!     details: &[],
//!     settings: Default::default(),
//!     basis: None,
//!     with_apo: true,
//!     with_atlas: true,
//!     still: None,
//!     allow_restricted: false,
//! };
//! let (site, report) = publish(&input, Budget::default())?;
//! assert!(site.file("manifest.json").is_some() && site.file("shaders/direct.wgsl").is_some());
//! assert!(report.contains("meshes"));
//! # Ok::<(), ivg_publish::PublishError>(())
//! ```

pub mod error;
pub mod glb;
pub mod layout;
pub mod serve;
pub mod site;

pub use error::{PublishError, Result};
pub use site::{Part, Site, SiteFile, SiteInput, Still, build_site};

use ivg_grid::Basis;

/// A limit on a site's bytes, and what may be given up to meet it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Budget {
    /// Bytes at most (`None`: no limit).
    pub bytes: Option<u64>,
}

impl Budget {
    /// `mb` megabytes (10⁶ bytes); an error for a value that is not a
    /// positive finite number.
    pub fn megabytes(mb: f64) -> Result<Budget> {
        if !(mb.is_finite() && mb > 0.0) {
            return Err(PublishError::Invalid(format!(
                "--budget-mb {mb}: expected a number of megabytes > 0"
            )));
        }
        Ok(Budget {
            bytes: Some((mb * 1e6) as u64),
        })
    }
}

/// Builds the site of `input` within `budget`: as asked, or, when that is
/// over, without atlases, then without APOs, then with the grids in the
/// ambient-cube basis (18 coefficients a vertex instead of 27 or 54), the
/// first that fits; an error naming the smallest size when none does.
/// Returns the site and its size report (bytes by part, what was given up).
pub fn publish(input: &SiteInput<'_>, budget: Budget) -> Result<(Site, String)> {
    let mut tries: Vec<(&str, SiteInput<'_>)> = vec![("as asked", input.clone())];
    if input.with_atlas && input.details.iter().any(|d| d.atlas.is_some()) {
        tries.push((
            "without atlases",
            SiteInput {
                with_atlas: false,
                ..input.clone()
            },
        ));
    }
    if input.with_apo && input.details.iter().any(|d| d.apo.is_some()) {
        tries.push((
            "without atlases or APOs",
            SiteInput {
                with_atlas: false,
                with_apo: false,
                ..input.clone()
            },
        ));
    }
    if !input.grids.is_empty() && input.basis != Some(Basis::AmbientCube) {
        tries.push((
            "without detail, grids in the ambient-cube basis",
            SiteInput {
                with_atlas: false,
                with_apo: false,
                basis: Some(Basis::AmbientCube),
                ..input.clone()
            },
        ));
    }
    let mut smallest = None;
    for (what, attempt) in &tries {
        let site = build_site(attempt)?;
        let bytes = site.bytes();
        if budget.bytes.is_none_or(|b| bytes <= b) {
            let report = size_report(&site, budget, what);
            return Ok((site, report));
        }
        smallest = Some(smallest.map_or(bytes, |s: u64| s.min(bytes)));
    }
    Err(PublishError::OverBudget {
        bytes: smallest.unwrap_or(0),
        budget: budget.bytes.unwrap_or(0),
        tried: tries.iter().map(|(w, _)| *w).collect::<Vec<_>>().join(", "),
    })
}

/// The size report: bytes per part, the total against the budget, and
/// what was given up to meet it.
pub fn size_report(site: &Site, budget: Budget, what: &str) -> String {
    let mut out = String::from("part          bytes\n");
    for (part, bytes) in site.bytes_by_part() {
        out += &format!("{:<12} {bytes:>10}\n", part.name());
    }
    let total = site.bytes();
    out += &format!("{:<12} {total:>10}", "total");
    match budget.bytes {
        Some(b) => {
            out += &format!(
                "  ({:.1}% of the {:.1} MB budget; {what})\n",
                100.0 * total as f64 / b as f64,
                b as f64 / 1e6
            )
        }
        None => out += &format!("  (no budget; {what})\n"),
    }
    out
}
