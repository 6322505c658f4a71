//! The WGSL sources, one file per feature in the crate's `shaders/` folder
//! (inside the crate, so that `cargo package -p ivg-render` carries them).

/// `shaders/basis.wgsl` and `shaders/grid.wgsl`: grid lookup and the
/// reconstruction bases (validated on their own by the unit tests).
#[cfg(test)]
pub(crate) const GRID: &str = concat!(
    include_str!("../shaders/basis.wgsl"),
    include_str!("../shaders/grid.wgsl")
);
/// `shaders/grid_eval.wgsl` after `GRID`: the lookup's compute twin
/// ([`crate::grid::reconstruct_gpu`]).
pub(crate) const GRID_EVAL: &str = concat!(
    include_str!("../shaders/basis.wgsl"),
    include_str!("../shaders/grid.wgsl"),
    include_str!("../shaders/grid_eval.wgsl")
);
/// `shaders/basis.wgsl`: the reconstruction bases, prepended to `grid.wgsl`.
#[cfg(test)]
pub(crate) const BASIS: &str = include_str!("../shaders/basis.wgsl");
/// The direct-pass module: `shaders/basis.wgsl`, `shaders/grid.wgsl`, `shaders/apo.wgsl` and
/// `shaders/atlas.wgsl` followed by `shaders/direct.wgsl` (direct light,
/// shadow lookups, materials, the grid lookup under `HAS_GRIDS` and the
/// detail lookups under `HAS_APO` / `HAS_ATLAS`). WGSL has no includes; see
/// `PRELUDES`.
pub(crate) const DIRECT: &str = concat!(
    include_str!("../shaders/basis.wgsl"),
    include_str!("../shaders/grid.wgsl"),
    include_str!("../shaders/apo.wgsl"),
    include_str!("../shaders/atlas.wgsl"),
    include_str!("../shaders/direct.wgsl")
);
/// `shaders/shadow.wgsl`: the depth-only shadow pass.
pub(crate) const SHADOW: &str = include_str!("../shaders/shadow.wgsl");
/// `shaders/sky.wgsl`: the environment map where no geometry is.
pub(crate) const SKY: &str = include_str!("../shaders/sky.wgsl");
/// `shaders/tonemap.wgsl`: exposure, tone map, output encoding.
pub(crate) const TONEMAP: &str = include_str!("../shaders/tonemap.wgsl");
/// `shaders/exposure.wgsl`: automatic exposure (log-average luminance).
pub(crate) const EXPOSURE: &str = include_str!("../shaders/exposure.wgsl");

/// `shaders/apo.wgsl`: the APO lookup, concatenated before a shader that uses it.
#[cfg(test)]
pub(crate) const APO: &str = include_str!("../shaders/apo.wgsl");
/// `shaders/atlas.wgsl`: the atlas lookup, concatenated before a shader that uses it.
#[cfg(test)]
pub(crate) const ATLAS: &str = include_str!("../shaders/atlas.wgsl");

/// `shaders/detail_eval.wgsl` after the APO and atlas lookups: the GPU side
/// of [`crate::detail::evaluate_apo`] and [`crate::detail::evaluate_atlas`].
pub(crate) const DETAIL_EVAL: &str = concat!(
    include_str!("../shaders/apo.wgsl"),
    include_str!("../shaders/atlas.wgsl"),
    include_str!("../shaders/detail_eval.wgsl")
);

/// Files prepended to a shader file to form its module.
#[cfg(test)]
pub(crate) const PRELUDES: [(&str, &[&str]); 4] = [
    (
        "direct.wgsl",
        &["basis.wgsl", "grid.wgsl", "apo.wgsl", "atlas.wgsl"],
    ),
    ("grid.wgsl", &["basis.wgsl"]),
    ("grid_eval.wgsl", &["basis.wgsl", "grid.wgsl"]),
    ("detail_eval.wgsl", &["apo.wgsl", "atlas.wgsl"]),
];

/// Every shader module with its file name.
#[cfg(test)]
pub(crate) const ALL: [(&str, &str); 11] = [
    ("apo.wgsl", APO),
    ("atlas.wgsl", ATLAS),
    ("basis.wgsl", BASIS),
    ("detail_eval.wgsl", DETAIL_EVAL),
    ("direct.wgsl", DIRECT),
    ("exposure.wgsl", EXPOSURE),
    ("grid.wgsl", GRID),
    ("grid_eval.wgsl", GRID_EVAL),
    ("shadow.wgsl", SHADOW),
    ("sky.wgsl", SKY),
    ("tonemap.wgsl", TONEMAP),
];

/// Parses and validates WGSL with naga (all validation flags, default
/// capabilities plus `unpack2x16float`, which the grid lookup uses and
/// every Vulkan, Metal and DX12 adapter has), or the diagnostic as text.
/// The one validator of ivg's shader tests, and a check for edited shaders.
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

/// Size and member offsets of the WGSL struct `name` as naga lays it out
/// (the unit tests compare them with the `#[repr(C)]` twins).
#[cfg(test)]
#[allow(clippy::panic)]
pub(crate) fn wgsl_layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"))
        .1;
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => (
            *span,
            members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                .collect(),
        ),
        other => panic!("{name} is {other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn validate(name: &str, source: &str) -> naga::Module {
        check_wgsl(source).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    #[test]
    fn shaders_validate_with_naga() {
        for (name, source) in ALL {
            validate(name, source);
        }
    }

    #[test]
    fn every_shader_file_is_listed_and_current() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
        let mut found = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                let mut on_disk = String::new();
                for (file, preludes) in PRELUDES {
                    if file == name {
                        for p in preludes {
                            on_disk += &std::fs::read_to_string(dir.join(p)).unwrap();
                        }
                    }
                }
                on_disk += &std::fs::read_to_string(&path).unwrap();
                validate(&name, &on_disk);
                let listed = ALL.iter().find(|(n, _)| *n == name);
                assert!(
                    listed.is_some_and(|(_, s)| *s == on_disk),
                    "{name} is in shaders/ but not in shaders::ALL, or differs from it"
                );
                found += 1;
            }
        }
        assert_eq!(found, ALL.len());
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
                "HAS_SHADOWS",
                "HAS_AREA_LIGHTS",
                "HAS_NORMAL_MAP",
                "HAS_GRIDS",
                "HAS_APO",
                "HAS_ATLAS",
                "HAS_VERTEX_COLORS"
            ]
        );
        let entries: Vec<_> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(
            entries,
            ["vs_main", "vs_normal_mapped", "vs_atlas", "fs_main"]
        );
    }

    /// Every `#[repr(C)]` GPU struct matches its WGSL twin: same size, same
    /// offset for every member the two share by name.
    #[test]
    fn gpu_structs_match_their_wgsl_layout() {
        use std::mem::{offset_of, size_of};

        use crate::direct::{GpuFrame, GpuLight};
        use crate::grid::GpuGrid;
        use crate::material::GpuMaterial;
        use crate::mesh::GpuObject;
        use crate::shadow::GpuShadowView;
        use crate::tonemap::GpuTonemap;

        let direct = validate("direct.wgsl", DIRECT);
        let shadow = validate("shadow.wgsl", SHADOW);
        let tonemap = validate("tonemap.wgsl", TONEMAP);
        let check = |module: &naga::Module, wgsl: &str, size: usize, offsets: &[(&str, usize)]| {
            let (span, members) = wgsl_layout(module, wgsl);
            assert_eq!(span as usize, size, "{wgsl}: WGSL size {span}, Rust {size}");
            for (name, offset) in offsets {
                let found = members.iter().find(|(n, _)| n == name);
                let (_, wgsl_offset) =
                    found.unwrap_or_else(|| panic!("{wgsl}.{name} missing in WGSL"));
                assert_eq!(*wgsl_offset as usize, *offset, "{wgsl}.{name}");
            }
        };
        check(
            &direct,
            "Frame",
            size_of::<GpuFrame>(),
            &[
                ("view_proj", offset_of!(GpuFrame, view_proj)),
                ("camera_position", offset_of!(GpuFrame, camera_position)),
                ("light_count", offset_of!(GpuFrame, light_count)),
                ("light_mode", offset_of!(GpuFrame, light_mode)),
                ("shadow_map_size", offset_of!(GpuFrame, shadow_map_size)),
            ],
        );
        check(
            &direct,
            "Light",
            size_of::<GpuLight>(),
            &[
                ("position", offset_of!(GpuLight, position)),
                ("kind", offset_of!(GpuLight, kind)),
                ("direction", offset_of!(GpuLight, direction)),
                ("range", offset_of!(GpuLight, range)),
                ("color", offset_of!(GpuLight, color)),
                ("intensity", offset_of!(GpuLight, intensity)),
                ("cos_inner", offset_of!(GpuLight, cos_inner)),
                ("cos_outer", offset_of!(GpuLight, cos_outer)),
                ("shadow_layer", offset_of!(GpuLight, shadow_layer)),
                ("shadow_texel", offset_of!(GpuLight, shadow_texel)),
            ],
        );
        check(
            &direct,
            "Material",
            size_of::<GpuMaterial>(),
            &[
                ("base_color", offset_of!(GpuMaterial, base_color)),
                ("emission", offset_of!(GpuMaterial, emission)),
                ("normal_scale", offset_of!(GpuMaterial, normal_scale)),
            ],
        );
        let grid = validate("grid.wgsl", GRID);
        for module in [&direct, &grid] {
            check(
                module,
                "Grid",
                size_of::<GpuGrid>(),
                &[
                    ("origin", offset_of!(GpuGrid, origin)),
                    ("axis_u", offset_of!(GpuGrid, axis_u)),
                    ("axis_v", offset_of!(GpuGrid, axis_v)),
                    ("axis_n", offset_of!(GpuGrid, axis_n)),
                    ("resolution", offset_of!(GpuGrid, resolution)),
                ],
            );
        }
        for module in [&direct, &shadow] {
            check(module, "Object", size_of::<GpuObject>(), &[("origin", 0)]);
        }
        check(
            &tonemap,
            "Params",
            size_of::<GpuTonemap>(),
            &[
                ("exposure", offset_of!(GpuTonemap, exposure)),
                ("tone_map", offset_of!(GpuTonemap, tone_map)),
                ("auto_exposure", offset_of!(GpuTonemap, auto_exposure)),
            ],
        );
        let exposure = validate("exposure.wgsl", EXPOSURE);
        use crate::tonemap::{ExposureState, GpuAutoExposure};
        check(
            &exposure,
            "Params",
            size_of::<GpuAutoExposure>(),
            &[
                ("key", offset_of!(GpuAutoExposure, key)),
                ("blend", offset_of!(GpuAutoExposure, blend)),
                ("percentile", offset_of!(GpuAutoExposure, percentile)),
                ("headroom", offset_of!(GpuAutoExposure, headroom)),
            ],
        );
        for (module, name) in [(&exposure, "State"), (&tonemap, "ExposureState")] {
            check(
                module,
                name,
                size_of::<ExposureState>(),
                &[
                    ("exposure", offset_of!(ExposureState, exposure)),
                    ("log_average", offset_of!(ExposureState, log_average)),
                    ("samples", offset_of!(ExposureState, samples)),
                    ("highlight", offset_of!(ExposureState, highlight)),
                ],
            );
        }
        // The shadow view is padded to the 256-byte dynamic-offset alignment.
        let (span, _) = wgsl_layout(&shadow, "ShadowView");
        assert_eq!(span, 64);
        assert_eq!(size_of::<GpuShadowView>(), 256);
    }

    #[test]
    fn naga_rejects_a_broken_shader() {
        // The validation above must be able to fail: a type error is caught.
        let broken = DIRECT.replace("return t * t;", "return vec2<f32>(t);");
        assert!(check_wgsl(&broken).is_err());
    }
}
