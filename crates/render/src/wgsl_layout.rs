//! Every `#[repr(C)]` GPU struct of the renderer against its WGSL twin in
//! the shader home ([`ivg_shaders`]): same size, same offset for every member
//! the two share by name.

#![allow(clippy::unwrap_used, clippy::panic)]

use ivg_shaders::{DIRECT, EXPOSURE, GRID, SHADOW, TONEMAP, struct_layout};

/// `module` compiled, or the test fails with naga's message.
pub(crate) fn validate(name: &str, source: &str) -> naga::Module {
    ivg_shaders::check_wgsl(source).unwrap_or_else(|e| panic!("{name}: {e}"))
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
        let (span, members) = struct_layout(module, wgsl).unwrap();
        assert_eq!(span as usize, size, "{wgsl}: WGSL size {span}, Rust {size}");
        for (name, offset) in offsets {
            let found = members.iter().find(|(n, _)| n == name);
            let (_, wgsl_offset) = found.unwrap_or_else(|| panic!("{wgsl}.{name} missing in WGSL"));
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
            ("highlight", offset_of!(GpuTonemap, highlight)),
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
    let (span, _) = struct_layout(&shadow, "ShadowView").unwrap();
    assert_eq!(span, 64);
    assert_eq!(size_of::<GpuShadowView>(), 256);
}
