//! `layout.json`: the renderer's GPU interface ([`ivg_render::interface`])
//! in WebGPU's own terms, so the browser creates its bind-group layouts,
//! pipelines and uniform writes from the Rust definitions instead of
//! repeating them: group entries as `GPUBindGroupLayoutEntry` objects,
//! vertex formats and texture formats as WebGPU names, struct sizes and
//! member offsets, the light-mode bits and tone-map codes.
//!
//! ```text
//! { "version": 1,
//!   "groups":    { NAME: [GPUBindGroupLayoutEntry, ...] },
//!   "pipelines": { NAME: { module, groups: [NAME...], vertexBuffers: [{arrayStride, attributes}],
//!                          colorFormat?, depth?: {format, compare, write, bias, slopeBias} } },
//!   "structs":   { RUST_NAME: { module, wgsl, size, wgslSize, members: { NAME: OFFSET } } },
//!   "lightModes": { "both": 3, "direct": 1, "indirect": 2 },
//!   "toneMaps":  { "none": 0, "reinhard": 1, "aces": 2 },
//!   "modules":   [ FILE... ] }        every file under shaders/, verbatim ivg_shaders::MODULES
//! ```

use ivg_render::interface::{self, Pipeline};
use ivg_render::{LightMode, RendererSettings, ToneMap};
use serde_json::{Map, Value, json};

/// The version of `layout.json`'s format.
pub const LAYOUT_VERSION: u32 = 1;

/// `layout.json` for a renderer built with `settings`.
pub fn layout_json(settings: &RendererSettings) -> Value {
    let mut groups = Map::new();
    for g in interface::group_layouts() {
        groups.insert(
            g.name.into(),
            Value::Array(g.entries.iter().map(entry_json).collect()),
        );
    }
    let mut pipelines = Map::new();
    for p in interface::pipelines(settings) {
        pipelines.insert(p.name.into(), pipeline_json(&p));
    }
    let mut structs = Map::new();
    for s in interface::struct_layouts() {
        let members: Map<String, Value> = s
            .members
            .iter()
            .map(|(name, offset)| ((*name).to_string(), json!(offset)))
            .collect();
        structs.insert(
            s.rust.into(),
            json!({"module": s.module, "wgsl": s.wgsl, "size": s.size, "wgslSize": s.wgsl_size, "members": members}),
        );
    }
    json!({
        "version": LAYOUT_VERSION,
        "groups": groups,
        "pipelines": pipelines,
        "structs": structs,
        "lightModes": {
            "both": interface::light_mode_bits(LightMode::Both),
            "direct": interface::light_mode_bits(LightMode::Direct),
            "indirect": interface::light_mode_bits(LightMode::Indirect),
        },
        "toneMaps": {
            "none": interface::tone_map_code(ToneMap::None),
            "reinhard": interface::tone_map_code(ToneMap::Reinhard),
            "aces": interface::tone_map_code(ToneMap::AcesFitted),
        },
        "modules": ivg_shaders::MODULES.iter().map(|m| m.name).collect::<Vec<_>>(),
    })
}

fn pipeline_json(p: &Pipeline) -> Value {
    let buffers: Vec<Value> = p
        .vertex_buffers
        .iter()
        .map(|b| {
            json!({
                "arrayStride": b.stride,
                "attributes": b.attributes.iter().map(|(location, format, offset)| json!({
                    "shaderLocation": location, "format": vertex_format(*format), "offset": offset
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let mut out = json!({"module": p.module, "groups": p.groups, "vertexBuffers": buffers});
    if let Some(f) = p.color_format {
        out["colorFormat"] = json!(texture_format(f));
    }
    if let Some((format, compare, write, bias, slope)) = p.depth {
        out["depth"] = json!({
            "format": texture_format(format), "compare": compare_name(compare),
            "write": write, "bias": bias, "slopeBias": slope
        });
    }
    out
}

/// A `GPUBindGroupLayoutEntry` (WebGPU's `GPUShaderStage` bits are wgpu's).
fn entry_json(e: &wgpu::BindGroupLayoutEntry) -> Value {
    let mut out = json!({"binding": e.binding, "visibility": e.visibility.bits()});
    match e.ty {
        wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset,
            min_binding_size,
        } => {
            let kind = match ty {
                wgpu::BufferBindingType::Uniform => "uniform",
                wgpu::BufferBindingType::Storage { read_only: true } => "read-only-storage",
                wgpu::BufferBindingType::Storage { read_only: false } => "storage",
            };
            out["buffer"] = json!({
                "type": kind, "hasDynamicOffset": has_dynamic_offset,
                "minBindingSize": min_binding_size.map_or(0, |s| s.get()),
            });
        }
        wgpu::BindingType::Texture {
            sample_type,
            view_dimension,
            multisampled,
        } => {
            let sample = match sample_type {
                wgpu::TextureSampleType::Float { filterable: true } => "float",
                wgpu::TextureSampleType::Float { filterable: false } => "unfilterable-float",
                wgpu::TextureSampleType::Depth => "depth",
                wgpu::TextureSampleType::Uint => "uint",
                wgpu::TextureSampleType::Sint => "sint",
            };
            out["texture"] = json!({
                "sampleType": sample, "viewDimension": dimension(view_dimension),
                "multisampled": multisampled
            });
        }
        wgpu::BindingType::Sampler(kind) => {
            let kind = match kind {
                wgpu::SamplerBindingType::Filtering => "filtering",
                wgpu::SamplerBindingType::NonFiltering => "non-filtering",
                wgpu::SamplerBindingType::Comparison => "comparison",
            };
            out["sampler"] = json!({"type": kind});
        }
        _ => out["unsupported"] = json!(format!("{:?}", e.ty)),
    }
    out
}

fn dimension(d: wgpu::TextureViewDimension) -> &'static str {
    use wgpu::TextureViewDimension as D;
    match d {
        D::D1 => "1d",
        D::D2 => "2d",
        D::D2Array => "2d-array",
        D::Cube => "cube",
        D::CubeArray => "cube-array",
        D::D3 => "3d",
    }
}

/// The WebGPU name of a vertex format the renderer uses.
fn vertex_format(f: wgpu::VertexFormat) -> String {
    use wgpu::VertexFormat as F;
    match f {
        F::Float32 => "float32".into(),
        F::Float32x2 => "float32x2".into(),
        F::Float32x3 => "float32x3".into(),
        F::Float32x4 => "float32x4".into(),
        other => format!("{other:?}").to_lowercase(),
    }
}

/// The WebGPU name of a texture format the renderer uses.
pub(crate) fn texture_format(f: wgpu::TextureFormat) -> String {
    use wgpu::TextureFormat as F;
    match f {
        F::Rgba16Float => "rgba16float".into(),
        F::Rgba32Float => "rgba32float".into(),
        F::Depth32Float => "depth32float".into(),
        F::Rgba32Uint => "rgba32uint".into(),
        F::Rgba8Snorm => "rgba8snorm".into(),
        F::Rgba8Unorm => "rgba8unorm".into(),
        F::Rgba8UnormSrgb => "rgba8unorm-srgb".into(),
        other => format!("{other:?}").to_lowercase(),
    }
}

fn compare_name(c: wgpu::CompareFunction) -> &'static str {
    use wgpu::CompareFunction as C;
    match c {
        C::Never => "never",
        C::Less => "less",
        C::Equal => "equal",
        C::LessEqual => "less-equal",
        C::Greater => "greater",
        C::NotEqual => "not-equal",
        C::GreaterEqual => "greater-equal",
        C::Always => "always",
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::panic)]
    use super::*;

    /// Every struct of the description has naga's layout of its WGSL twin:
    /// the same size and the same offset for every member it lists.
    #[test]
    fn struct_layouts_match_naga() {
        let layout = layout_json(&RendererSettings::default());
        let structs = layout["structs"].as_object().unwrap();
        assert!(structs.len() >= 10);
        for (rust, s) in structs {
            let module_name = s["module"].as_str().unwrap();
            let module = ivg_shaders::MODULES
                .iter()
                .find(|m| m.name == module_name)
                .unwrap();
            let naga = ivg_shaders::check_wgsl(module.source).unwrap();
            let wgsl = s["wgsl"].as_str().unwrap();
            let (span, members) = ivg_shaders::struct_layout(&naga, wgsl)
                .unwrap_or_else(|| panic!("{rust}: no struct {wgsl} in {module_name}"));
            assert_eq!(
                u64::from(span),
                s["wgslSize"].as_u64().unwrap(),
                "{rust} size"
            );
            for (name, offset) in s["members"].as_object().unwrap() {
                let found = members.iter().find(|(n, _)| n == name);
                let (_, at) = found.unwrap_or_else(|| panic!("{rust}.{name} not in WGSL {wgsl}"));
                assert_eq!(u64::from(*at), offset.as_u64().unwrap(), "{rust}.{name}");
            }
        }
    }

    /// The surface variants' group 3 is the plain inputs and binding 17,
    /// a read-only storage buffer of the vertex stage.
    #[test]
    fn surface_inputs_add_binding_17() {
        let layout = layout_json(&RendererSettings::default());
        let groups = layout["pipelines"]["direct_surface"]["groups"]
            .as_array()
            .unwrap();
        assert_eq!(groups[3], "surface_inputs");
        let plain = layout["groups"]["inputs"].as_array().unwrap();
        let surface = layout["groups"]["surface_inputs"].as_array().unwrap();
        assert_eq!(&surface[..plain.len()], &plain[..]);
        let extra = &surface[plain.len()..];
        assert_eq!(extra.len(), 1);
        assert_eq!(extra[0]["binding"], 17);
        assert_eq!(extra[0]["buffer"]["type"], "read-only-storage");
        assert_eq!(
            extra[0]["visibility"].as_u64().unwrap(),
            u64::from(wgpu::ShaderStages::VERTEX.bits())
        );
    }

    /// Every binding each pipeline's module declares is in the layout of
    /// its group, and of the kind the layout says.
    #[test]
    fn groups_cover_the_modules_bindings() {
        let layout = layout_json(&RendererSettings::default());
        for (name, p) in layout["pipelines"].as_object().unwrap() {
            let module_name = p["module"].as_str().unwrap();
            let module = ivg_shaders::MODULES
                .iter()
                .find(|m| m.name == module_name)
                .unwrap();
            let naga = ivg_shaders::check_wgsl(module.source).unwrap();
            let groups = p["groups"].as_array().unwrap();
            for (_, var) in naga.global_variables.iter() {
                let Some(b) = &var.binding else { continue };
                let Some(group) = groups.get(b.group as usize) else {
                    continue;
                };
                let entries = layout["groups"][group.as_str().unwrap()]
                    .as_array()
                    .unwrap();
                let found = entries
                    .iter()
                    .any(|e| e["binding"].as_u64() == Some(u64::from(b.binding)));
                // The grid_eval and detail_eval bindings are the compute
                // twins'; binding 17 is the surface bakes', read only by the
                // *_surface entry points, which are built with the
                // `direct_surface` pipeline (group 3 `surface_inputs`),
                // checked here like every other.
                let unused_here = module_name == "direct.wgsl"
                    && b.group == 3
                    && ((2..8).contains(&b.binding) || (b.binding == 17 && name == "direct"));
                assert!(
                    found || unused_here,
                    "{name}: @group({}) @binding({}) {:?} is in no layout entry",
                    b.group,
                    b.binding,
                    var.name
                );
            }
        }
    }
}
