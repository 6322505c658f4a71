//! ivg's WGSL shaders: the one home of their text, one `.wgsl` file per
//! feature beside this crate's manifest (see `README.md` there), and how
//! they compose into the modules the renderer compiles.
//!
//! WGSL has no includes, so a module is its files concatenated, preludes
//! first ([`MODULES`]):
//!
//! ```text
//! direct       = basis + grid + apo + atlas + surface + direct    the direct pass (override constants pick the variant)
//! grid         = basis + grid                           the grid lookup alone
//! surface      = basis + surface                        the surface-bake reconstruction
//! grid_eval    = basis + grid + grid_eval               the lookup's compute twin
//! detail_eval  = apo + atlas + detail_eval              the APO/atlas lookups' compute twin
//! apo, atlas, basis, blit, exposure, shadow, sky,      one file each
//! tonemap
//! ```
//!
//! The renderer (`ivg-render`) builds its pipelines from these constants,
//! and anything else that must draw the same light (a browser viewer, a
//! test) takes the same text from here rather than composing it again.
//! [`check_wgsl`] validates a module with naga, no GPU needed;
//! [`struct_layout`] reads a struct's size and member offsets as naga lays
//! them out, for comparing with `#[repr(C)]` twins.
//!
//! ```
//! for module in ivg_shaders::MODULES {
//!     ivg_shaders::check_wgsl(module.source).map_err(|e| format!("{}: {e}", module.name))?;
//! }
//! let direct = ivg_shaders::check_wgsl(ivg_shaders::DIRECT)?;
//! let (size, members) = ivg_shaders::struct_layout(&direct, "Light").ok_or("no Light")?;
//! assert!(size > 0 && members.iter().any(|(name, _)| name == "position"));
//! # Ok::<(), String>(())
//! ```

/// `basis.wgsl`: the reconstruction bases, prepended to `grid.wgsl`.
pub const BASIS: &str = include_str!("../basis.wgsl");
/// `basis.wgsl` and `grid.wgsl`: the grid lookup and the reconstruction bases.
pub const GRID: &str = concat!(include_str!("../basis.wgsl"), include_str!("../grid.wgsl"));
/// `grid_eval.wgsl` after [`GRID`]: the lookup's compute twin.
pub const GRID_EVAL: &str = concat!(
    include_str!("../basis.wgsl"),
    include_str!("../grid.wgsl"),
    include_str!("../grid_eval.wgsl")
);
/// `basis.wgsl` and `surface.wgsl`: a surface bake's per-vertex coefficients
/// and their reconstruction.
pub const SURFACE: &str = concat!(
    include_str!("../basis.wgsl"),
    include_str!("../surface.wgsl")
);
/// `apo.wgsl`: the APO lookup, concatenated before a shader that uses it.
pub const APO: &str = include_str!("../apo.wgsl");
/// `atlas.wgsl`: the atlas lookup, concatenated before a shader that uses it.
pub const ATLAS: &str = include_str!("../atlas.wgsl");
/// The direct-pass module: `basis.wgsl`, `grid.wgsl`, `apo.wgsl` and
/// `atlas.wgsl` and `surface.wgsl` followed by `direct.wgsl` (direct light,
/// shadow lookups, materials, the grid lookup under `HAS_GRIDS`, the detail
/// lookups under `HAS_APO` / `HAS_ATLAS` and surface bakes under `HAS_SURFACE`).
pub const DIRECT: &str = concat!(
    include_str!("../basis.wgsl"),
    include_str!("../grid.wgsl"),
    include_str!("../apo.wgsl"),
    include_str!("../atlas.wgsl"),
    include_str!("../surface.wgsl"),
    include_str!("../direct.wgsl")
);
/// `detail_eval.wgsl` after the APO and atlas lookups: their compute twin.
pub const DETAIL_EVAL: &str = concat!(
    include_str!("../apo.wgsl"),
    include_str!("../atlas.wgsl"),
    include_str!("../detail_eval.wgsl")
);
/// `shadow.wgsl`: the depth-only shadow pass.
pub const SHADOW: &str = include_str!("../shadow.wgsl");
/// `sky.wgsl`: the environment map where no geometry is.
pub const SKY: &str = include_str!("../sky.wgsl");
/// `tonemap.wgsl`: exposure, tone map, output encoding.
pub const TONEMAP: &str = include_str!("../tonemap.wgsl");
/// `exposure.wgsl`: automatic exposure (log-average luminance).
pub const EXPOSURE: &str = include_str!("../exposure.wgsl");
/// `blit.wgsl`: the viewer's copy of the drawn image into egui's pass.
pub const BLIT: &str = include_str!("../blit.wgsl");

/// A shader module: the file it is named after, the files prepended to it,
/// and the composed text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Module {
    /// The `.wgsl` file the module is named after (its last part).
    pub name: &'static str,
    /// The files before it, in order.
    pub preludes: &'static [&'static str],
    /// The composed WGSL: the preludes, then the file.
    pub source: &'static str,
}

/// Every module, by file name (module doc).
pub const MODULES: [Module; 13] = [
    module("apo.wgsl", &[], APO),
    module("atlas.wgsl", &[], ATLAS),
    module("basis.wgsl", &[], BASIS),
    module("blit.wgsl", &[], BLIT),
    module("detail_eval.wgsl", &["apo.wgsl", "atlas.wgsl"], DETAIL_EVAL),
    module(
        "direct.wgsl",
        &[
            "basis.wgsl",
            "grid.wgsl",
            "apo.wgsl",
            "atlas.wgsl",
            "surface.wgsl",
        ],
        DIRECT,
    ),
    module("exposure.wgsl", &[], EXPOSURE),
    module("grid.wgsl", &["basis.wgsl"], GRID),
    module("grid_eval.wgsl", &["basis.wgsl", "grid.wgsl"], GRID_EVAL),
    module("shadow.wgsl", &[], SHADOW),
    module("sky.wgsl", &[], SKY),
    module("surface.wgsl", &["basis.wgsl"], SURFACE),
    module("tonemap.wgsl", &[], TONEMAP),
];

const fn module(
    name: &'static str,
    preludes: &'static [&'static str],
    source: &'static str,
) -> Module {
    Module {
        name,
        preludes,
        source,
    }
}

/// Parses and validates WGSL with naga (all validation flags, default
/// capabilities plus `unpack2x16float`, which the grid lookup uses and
/// every Vulkan, Metal and DX12 adapter has), or the diagnostic as text
/// with the line it points at.
pub fn check_wgsl(source: &str) -> Result<naga::Module, String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default() | naga::valid::Capabilities::SHADER_FLOAT16_IN_FLOAT32,
    )
    .validate(&module)
    .map_err(|e| e.emit_to_string(source))?;
    Ok(module)
}

/// Size and `(member, offset)` list of the WGSL struct `name` as naga lays
/// it out; `None` when the module has no struct of that name.
pub fn struct_layout(module: &naga::Module, name: &str) -> Option<(u32, Vec<(String, u32)>)> {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))?;
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => Some((
            *span,
            members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                .collect(),
        )),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::panic)]
    use super::*;

    fn validate(name: &str, source: &str) -> naga::Module {
        check_wgsl(source).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    #[test]
    fn shaders_validate_with_naga() {
        for m in MODULES {
            validate(m.name, m.source);
        }
    }

    /// Every `.wgsl` file here is a module, and each module is its preludes
    /// and its file as they are on disk.
    #[test]
    fn every_shader_file_is_listed_and_current() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut found = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                let listed = MODULES.iter().find(|m| m.name == name);
                let Some(module) = listed else {
                    panic!("{name} is in shaders/ but not in MODULES");
                };
                let mut on_disk = String::new();
                for p in module.preludes {
                    on_disk += &std::fs::read_to_string(dir.join(p)).unwrap();
                }
                on_disk += &std::fs::read_to_string(&path).unwrap();
                assert_eq!(module.source, on_disk, "{name} differs from its files");
                found += 1;
            }
        }
        assert_eq!(found, MODULES.len());
    }

    #[test]
    fn direct_shader_declares_its_variants() {
        let module = validate("direct.wgsl", DIRECT);
        let names: Vec<_> = module
            .overrides
            .iter()
            .filter_map(|(_, o)| o.name.clone())
            .collect();
        assert_eq!(
            names,
            [
                "GRID_BASIS",
                "GRID_PLANAR",
                "GRID_EXTRAPOLATE",
                "SURFACE_BASIS",
                "HAS_SHADOWS",
                "HAS_AREA_LIGHTS",
                "HAS_NORMAL_MAP",
                "HAS_GRIDS",
                "HAS_APO",
                "HAS_ATLAS",
                "HAS_VERTEX_COLORS",
                "HAS_SURFACE"
            ]
        );
        let entries: Vec<_> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(
            entries,
            [
                "vs_main",
                "vs_normal_mapped",
                "vs_atlas",
                "vs_main_surface",
                "vs_normal_mapped_surface",
                "vs_atlas_surface",
                "fs_main",
                "fs_surface"
            ]
        );
    }

    #[test]
    fn naga_rejects_a_broken_shader() {
        // The validation above must be able to fail: a type error is caught.
        let broken = DIRECT.replace("return t * t;", "return vec2<f32>(t);");
        assert!(check_wgsl(&broken).is_err());
    }

    #[test]
    fn layouts_are_read_and_unknown_structs_are_none() {
        let module = validate("tonemap.wgsl", TONEMAP);
        let (span, members) = struct_layout(&module, "Params").unwrap();
        assert!(span >= 4 && members[0].1 == 0, "{span} {members:?}");
        assert!(struct_layout(&module, "NoSuchStruct").is_none());
    }
}
