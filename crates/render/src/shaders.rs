//! The WGSL sources, one file per feature in the workspace's `shaders/`.

/// `shaders/direct.wgsl`: direct light, shadows lookups, materials.
pub const DIRECT: &str = include_str!("../../../shaders/direct.wgsl");
/// `shaders/shadow.wgsl`: the depth-only shadow pass.
pub const SHADOW: &str = include_str!("../../../shaders/shadow.wgsl");
/// `shaders/tonemap.wgsl`: exposure, tone map, output encoding.
pub const TONEMAP: &str = include_str!("../../../shaders/tonemap.wgsl");

/// Every shader with its file name.
pub const ALL: [(&str, &str); 3] = [
    ("direct.wgsl", DIRECT),
    ("shadow.wgsl", SHADOW),
    ("tonemap.wgsl", TONEMAP),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn validate(name: &str, source: &str) -> naga::Module {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        module
    }

    #[test]
    fn shaders_validate_with_naga() {
        for (name, source) in ALL {
            validate(name, source);
        }
    }

    #[test]
    fn every_shader_file_is_listed_and_current() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
        let mut found = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                let on_disk = std::fs::read_to_string(&path).unwrap();
                validate(&name, &on_disk);
                let listed = ALL.iter().find(|(n, _)| *n == name);
                assert!(
                    listed.is_some(),
                    "{name} is in shaders/ but not in shaders::ALL"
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
        assert_eq!(names, ["HAS_SHADOWS", "HAS_NORMAL_MAP"]);
        let entries: Vec<_> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(entries, ["vs_main", "vs_normal_mapped", "fs_main"]);
    }

    #[test]
    fn naga_rejects_a_broken_shader() {
        // The validation above must be able to fail: a type error is caught.
        let broken = DIRECT.replace("return t * t;", "return vec2<f32>(t);");
        let module = naga::front::wgsl::parse_str(&broken);
        let rejected = match module {
            Err(_) => true,
            Ok(m) => naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&m)
            .is_err(),
        };
        assert!(rejected);
    }
}
