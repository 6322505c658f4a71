//! Normal detail on the GPU: uploads of an [`Apo`] and an [`Atlas`] (built
//! by `ivg_apo`) and a compute evaluator of their lookups, which the tests
//! use to check the shaders against the CPU twins.
//!
//! The shaders are `shaders/apo.wgsl` ([`ivg_shaders::APO`]) and
//! `shaders/atlas.wgsl` ([`ivg_shaders::ATLAS`]). Each declares its
//! bindings in bind group 3, the *detail group* (groups 0..2 are the direct
//! pass's frame, material and object), and is included by concatenation:
//! a shader using detail is built from `APO + ATLAS + its own source` (or
//! either one) and its pipeline layout has `detail_bind_group_layout` (or
//! a layout holding `detail_layout_entries`) at index 3. Declaring the
//! bindings in the included files keeps each file valid on its own (naga
//! validates it in a unit test) and the binding numbers in one place.
//! wgpu's default `max_bind_groups` is 4, so the direct pass shares group 3
//! between the grid (bindings 0..2) and detail (8..12); see
//! [`crate::detail_pass`].
//!
//! GPU layout (group 3):
//!
//! ```text
//! binding 8   uniform  ApoUniform   = Apo::gpu_uniform(): origin.xyz, size (f32),
//!                                     max_depth, node count, 0, 0       (32 bytes)
//! binding 9   storage  array<u32>   = Apo::nodes as is                  (4 · nodes bytes)
//! binding 10  texture  2D array, Rgba8Snorm, P × P × layers;
//!                      texel (x, y, l) = Atlas::texels[(l · P + y) · P + x]
//! binding 11  sampler  clamp-to-edge, linear min/mag, nearest mip (level 0 only)
//! binding 12  storage  array<AtlasChart>: [uv0, uv1, uv2: vec2<f32>, layer, pad: u32]
//!                      = Atlas::corner_uvs[t], Atlas::triangle_layers[t]  (32 bytes each)
//! ```
//!
//! Why: the APO's node array is already the shader's format (23-bit child
//! pointers, integer traversal), so it uploads without conversion; the atlas
//! texels are already `Rgba8Snorm` bytes in little-endian `u32`s, so a page
//! uploads with one `write_texture`. An object with only one structure
//! binds small dummy buffers and a 1×1 page for the other's bindings (see
//! `DetailBindings`).
//!
//! Limits are checked before anything is allocated (`check_apo_limits`,
//! `check_atlas_limits`, pure functions of [`wgpu::Limits`]): the node
//! array and the chart array against `max_storage_buffer_binding_size`
//! and `max_buffer_size`, the page side against `max_texture_dimension_2d`,
//! the page count against `max_texture_array_layers`. wgpu's defaults
//! (128 MiB bindings, 8192² pages, 256 layers) hold any APO `ivg_apo`
//! builds (≤ 32 MiB) and a 4096² page atlas of up to 256 pages (4 GiB).
//!
//! The evaluator ([`evaluate_apo`], [`evaluate_atlas`]) runs one compute
//! invocation per query over the same included functions a fragment shader
//! calls, and reads the results back.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use ivg_apo::{Apo, Atlas};
use wgpu::util::DeviceExt;

use crate::error::{RenderError, Result};
use crate::gpu::{checked, sampler_entry, texture_entry, uniform_entry};

/// The bind group index of the detail group in every shader that includes
/// `apo.wgsl` or `atlas.wgsl`.
pub(crate) const DETAIL_GROUP: u32 = 3;
/// The first binding of the detail group (`apo.wgsl`'s uniform); the five
/// detail bindings are `FIRST_DETAIL_BINDING..FIRST_DETAIL_BINDING + 5`.
pub(crate) const FIRST_DETAIL_BINDING: u32 = 8;

/// One atlas triangle as `shaders/atlas.wgsl`'s `AtlasChart` (32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuAtlasChart {
    /// Normalised texel coordinates of the three corners.
    pub uv: [[f32; 2]; 3],
    /// Page (array layer).
    pub layer: u32,
    /// Pad to the struct's 8-byte alignment.
    pub pad: u32,
}

/// One APO query: an object-space position and the interpolated unit normal
/// there (`shaders` layout: two `vec4<f32>`, w unused).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ApoQuery {
    /// Position, in the APO's frame (the simplified mesh's).
    pub position: [f32; 3],
    /// Unused.
    pub pad0: f32,
    /// Interpolated unit normal.
    pub normal: [f32; 3],
    /// Unused.
    pub pad1: f32,
}

impl ApoQuery {
    /// A query at `position` with interpolated normal `normal`.
    pub fn new(position: Vec3, normal: Vec3) -> ApoQuery {
        ApoQuery {
            position: position.to_array(),
            normal: normal.to_array(),
            ..ApoQuery::default()
        }
    }
}

/// What the GPU's APO lookup returned for one query.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ApoResult {
    /// `apo_lookup`: the detail normal (or the interpolated one).
    pub normal: [f32; 3],
    /// `apo_lookup_word`: the leaf word, 0 on a miss.
    pub word: u32,
}

/// One atlas query: a triangle of the simplified mesh and barycentric
/// coordinates in it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct AtlasQuery {
    /// Barycentric coordinates (sum 1).
    pub bary: [f32; 3],
    /// Triangle index.
    pub triangle: u32,
}

impl AtlasQuery {
    /// A query at barycentric `bary` of `triangle`.
    pub fn new(triangle: u32, bary: Vec3) -> AtlasQuery {
        AtlasQuery {
            bary: bary.to_array(),
            triangle,
        }
    }
}

fn too_big(what: &str, size: u64, limit_name: &str, limit: u64) -> RenderError {
    RenderError::Unsupported(format!(
        "{what} is {size}, more than this device's {limit_name} of {limit}"
    ))
}

/// Checks that an APO of `nodes` nodes fits `limits` (one storage binding).
pub(crate) fn check_apo_limits(nodes: usize, limits: &wgpu::Limits) -> Result<()> {
    let bytes = nodes as u64 * 4;
    if nodes == 0 {
        return Err(RenderError::Unsupported("the APO has no nodes".into()));
    }
    let limit = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    if bytes > limit {
        return Err(too_big(
            &format!("the APO node array ({nodes} nodes) in bytes"),
            bytes,
            "max_storage_buffer_binding_size (or max_buffer_size)",
            limit,
        ));
    }
    Ok(())
}

/// Checks that an atlas of `layers` pages of `page_size`² texels and
/// `triangles` charts fits `limits`.
pub(crate) fn check_atlas_limits(
    page_size: u32,
    layers: u32,
    triangles: usize,
    limits: &wgpu::Limits,
) -> Result<()> {
    if page_size == 0 || layers == 0 || triangles == 0 {
        return Err(RenderError::Unsupported(format!(
            "the atlas is empty ({page_size}² texels, {layers} pages, {triangles} triangles)"
        )));
    }
    if page_size > limits.max_texture_dimension_2d {
        return Err(too_big(
            "the atlas page side in texels",
            u64::from(page_size),
            "max_texture_dimension_2d",
            u64::from(limits.max_texture_dimension_2d),
        ));
    }
    if layers > limits.max_texture_array_layers {
        return Err(too_big(
            "the atlas page count",
            u64::from(layers),
            "max_texture_array_layers",
            u64::from(limits.max_texture_array_layers),
        ));
    }
    let bytes = triangles as u64 * size_of::<GpuAtlasChart>() as u64;
    let limit = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    if bytes > limit {
        return Err(too_big(
            &format!("the atlas chart array ({triangles} triangles) in bytes"),
            bytes,
            "max_storage_buffer_binding_size (or max_buffer_size)",
            limit,
        ));
    }
    Ok(())
}

/// An [`Apo`] on the GPU: bindings 0 and 1 of the detail group.
#[derive(Debug)]
pub struct GpuApo {
    /// `Apo::gpu_uniform()`, 32 bytes.
    pub uniform: wgpu::Buffer,
    /// `Apo::nodes`.
    pub nodes: wgpu::Buffer,
    /// Node count.
    pub node_count: usize,
}

impl GpuApo {
    /// Checks `apo` (structure and device limits) and uploads it.
    pub fn upload(device: &wgpu::Device, apo: &Apo) -> Result<GpuApo> {
        apo.validate()
            .map_err(|message| RenderError::InvalidScene {
                element: "APO".into(),
                message,
            })?;
        check_apo_limits(apo.nodes.len(), &device.limits())?;
        checked(device, "uploading the APO", || {
            let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ivg apo uniform"),
                contents: bytemuck::cast_slice(&apo.gpu_uniform()),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let nodes = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ivg apo nodes"),
                contents: bytemuck::cast_slice(&apo.nodes),
                usage: wgpu::BufferUsages::STORAGE,
            });
            Ok(GpuApo {
                uniform,
                nodes,
                node_count: apo.nodes.len(),
            })
        })
    }
}

/// An [`Atlas`] on the GPU: bindings 2..4 of the detail group.
#[derive(Debug)]
pub struct GpuAtlas {
    /// The pages, `Rgba8Snorm`, one array layer each.
    pub texture: wgpu::Texture,
    /// A `D2Array` view of all pages.
    pub view: wgpu::TextureView,
    /// Clamp-to-edge, linear (what `Atlas::sample` assumes).
    pub sampler: wgpu::Sampler,
    /// One `GpuAtlasChart` per triangle.
    pub charts: wgpu::Buffer,
    /// Triangle count.
    pub triangles: usize,
}

impl GpuAtlas {
    /// Checks `atlas` (structure and device limits) and uploads it.
    pub fn upload(device: &wgpu::Device, queue: &wgpu::Queue, atlas: &Atlas) -> Result<GpuAtlas> {
        atlas
            .validate()
            .map_err(|message| RenderError::InvalidScene {
                element: "atlas".into(),
                message,
            })?;
        check_atlas_limits(
            atlas.page_size,
            atlas.layers,
            atlas.corner_uvs.len(),
            &device.limits(),
        )?;
        let charts: Vec<GpuAtlasChart> = atlas
            .corner_uvs
            .iter()
            .zip(&atlas.triangle_layers)
            .map(|(&uv, &layer)| GpuAtlasChart { uv, layer, pad: 0 })
            .collect();
        let p = atlas.page_size;
        checked(device, "uploading the atlas", || {
            let size = wgpu::Extent3d {
                width: p,
                height: p,
                depth_or_array_layers: atlas.layers,
            };
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("ivg atlas pages"),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8Snorm,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            // Texels are Rgba8Snorm bytes in little-endian u32s: x in the low byte.
            // queue.write_texture has no 256-byte row pitch requirement.
            queue.write_texture(
                texture.as_image_copy(),
                bytemuck::cast_slice(&atlas.texels),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * p),
                    rows_per_image: Some(p),
                },
                size,
            );
            let view = texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("ivg atlas pages"),
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            });
            let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("ivg atlas sampler"),
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                address_mode_w: wgpu::AddressMode::ClampToEdge,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                mipmap_filter: wgpu::MipmapFilterMode::Nearest,
                ..Default::default()
            });
            let charts = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ivg atlas charts"),
                contents: bytemuck::cast_slice(&charts),
                usage: wgpu::BufferUsages::STORAGE,
            });
            Ok(GpuAtlas {
                texture,
                view,
                sampler,
                charts,
                triangles: atlas.corner_uvs.len(),
            })
        })
    }
}

/// The five detail bindings (8..12 of group [`DETAIL_GROUP`]): APO
/// bindings 8..9 and atlas bindings 10..12, visible to `visibility`.
pub(crate) fn detail_layout_entries(
    visibility: wgpu::ShaderStages,
) -> [wgpu::BindGroupLayoutEntry; 5] {
    let b = FIRST_DETAIL_BINDING;
    let storage = |binding, min: u64| wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(min),
        },
        count: None,
    };
    [
        uniform_entry(b, visibility, 32),
        storage(b + 1, 4),
        texture_entry(b + 2, visibility, wgpu::TextureViewDimension::D2Array),
        sampler_entry(b + 3, visibility),
        storage(b + 4, size_of::<GpuAtlasChart>() as u64),
    ]
}

/// The detail group's layout (group [`DETAIL_GROUP`]) on its own:
/// [`detail_layout_entries`], for shaders without a grid (the evaluator).
pub(crate) fn detail_bind_group_layout(
    device: &wgpu::Device,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg detail"),
        entries: &detail_layout_entries(visibility),
    })
}

/// The resources behind the five detail bindings of one object: its APO
/// and atlas, or small dummies for what it lacks (the shader never reads
/// them unless the including shader calls that lookup).
#[derive(Clone, Debug)]
pub(crate) struct DetailResources {
    uniform: wgpu::Buffer,
    nodes: wgpu::Buffer,
    view: wgpu::TextureView,
    sampler: wgpu::Sampler,
    charts: wgpu::Buffer,
    /// Dummy page kept alive with the views.
    _dummy_texture: Option<wgpu::Texture>,
}

impl DetailResources {
    /// `apo` and/or `atlas`, dummies for what is absent.
    pub fn new(
        device: &wgpu::Device,
        apo: Option<&GpuApo>,
        atlas: Option<&GpuAtlas>,
    ) -> DetailResources {
        let dummy = |label, size| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        };
        let mut dummy_texture = None;
        let (uniform, nodes) = match apo {
            Some(a) => (a.uniform.clone(), a.nodes.clone()),
            None => (
                dummy("ivg apo dummy uniform", 32),
                dummy("ivg apo dummy nodes", 4),
            ),
        };
        let (view, sampler, charts) = match atlas {
            Some(a) => (a.view.clone(), a.sampler.clone(), a.charts.clone()),
            None => {
                let texture = crate::gpu::texture_2d(
                    device,
                    "ivg atlas dummy page",
                    (1, 1),
                    wgpu::TextureFormat::Rgba8Snorm,
                    wgpu::TextureUsages::TEXTURE_BINDING,
                );
                let view = texture.create_view(&wgpu::TextureViewDescriptor {
                    dimension: Some(wgpu::TextureViewDimension::D2Array),
                    ..Default::default()
                });
                dummy_texture = Some(texture);
                let sampler = device.create_sampler(&wgpu::SamplerDescriptor::default());
                let c = dummy("ivg atlas dummy charts", size_of::<GpuAtlasChart>() as u64);
                (view, sampler, c)
            }
        };
        DetailResources {
            uniform,
            nodes,
            view,
            sampler,
            charts,
            _dummy_texture: dummy_texture,
        }
    }

    /// The bind group entries of bindings 8..12.
    pub fn entries(&self) -> [wgpu::BindGroupEntry<'_>; 5] {
        let b = FIRST_DETAIL_BINDING;
        [
            wgpu::BindGroupEntry {
                binding: b,
                resource: self.uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: b + 1,
                resource: self.nodes.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: b + 2,
                resource: wgpu::BindingResource::TextureView(&self.view),
            },
            wgpu::BindGroupEntry {
                binding: b + 3,
                resource: wgpu::BindingResource::Sampler(&self.sampler),
            },
            wgpu::BindGroupEntry {
                binding: b + 4,
                resource: self.charts.as_entire_binding(),
            },
        ]
    }
}

/// A detail bind group for an object with an APO, an atlas, or both; what is
/// absent is bound to small dummies ([`DetailResources`]).
#[derive(Debug)]
pub(crate) struct DetailBindings {
    /// The bind group, for group [`DETAIL_GROUP`].
    pub bind_group: wgpu::BindGroup,
    /// The resources, kept alive with the group.
    _resources: DetailResources,
}

impl DetailBindings {
    /// Binds `apo` and/or `atlas` against `layout` ([`detail_bind_group_layout`]).
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        apo: Option<&GpuApo>,
        atlas: Option<&GpuAtlas>,
    ) -> Result<DetailBindings> {
        checked(device, "binding the detail group", || {
            let resources = DetailResources::new(device, apo, atlas);
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("ivg detail"),
                layout,
                entries: &resources.entries(),
            });
            Ok(DetailBindings {
                bind_group,
                _resources: resources,
            })
        })
    }
}

/// The full evaluator shader (`shaders/detail_eval.wgsl` after the APO and
/// atlas lookups).
pub(crate) fn evaluator_shader() -> String {
    ivg_shaders::DETAIL_EVAL.to_string()
}

const WORKGROUP: u32 = 64;

fn io_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let entry = |binding, read_only| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            // Queries are 16 or 32 bytes; the entry points check arrayLength.
            min_binding_size: None,
        },
        count: None,
    };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg detail evaluator io"),
        entries: &[entry(0, true), entry(1, false)],
    })
}

/// Runs `entry` over `queries`, one `R` each, with the detail group bound,
/// and reads the results back.
fn evaluate<Q: Pod, R: Pod>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    apo: Option<&GpuApo>,
    atlas: Option<&GpuAtlas>,
    entry: &str,
    queries: &[Q],
) -> Result<Vec<R>> {
    if queries.is_empty() {
        return Ok(Vec::new());
    }
    let out_bytes = (queries.len() * size_of::<R>()) as u64;
    let groups = check_dispatch(
        device,
        queries.len(),
        size_of_val(queries) as u64,
        out_bytes,
    )?;
    let readback = checked(device, "evaluating detail lookups", || {
        let evaluator = Evaluator::new(device, entry);
        let detail = DetailBindings::new(device, &evaluator.detail_layout, apo, atlas)?;
        let io = EvaluatorIo::new(device, &evaluator.io, queries, out_bytes);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("ivg detail evaluator"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("ivg detail evaluator"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&evaluator.pipeline);
            // Both io groups get the same buffers; the entry point uses one.
            pass.set_bind_group(0, &io.group, &[]);
            pass.set_bind_group(1, &io.group, &[]);
            pass.set_bind_group(DETAIL_GROUP, &detail.bind_group, &[]);
            pass.dispatch_workgroups(groups as u32, 1, 1);
        }
        encoder.copy_buffer_to_buffer(&io.output, 0, &io.readback, 0, out_bytes);
        queue.submit([encoder.finish()]);
        Ok(io.readback)
    })?;
    let what = format!("{} detail lookups ({entry})", queries.len());
    let bytes = crate::gpu::read_mapped(device, &readback, &what)?;
    Ok(bytemuck::pod_collect_to_vec(&bytes))
}

/// The workgroups of a dispatch over `count` queries of `in_bytes` in all
/// with `out_bytes` of results; an error when the device cannot run it.
fn check_dispatch(
    device: &wgpu::Device,
    count: usize,
    in_bytes: u64,
    out_bytes: u64,
) -> Result<u64> {
    let groups = (count as u64).div_ceil(u64::from(WORKGROUP));
    let limits = device.limits();
    if groups > u64::from(limits.max_compute_workgroups_per_dimension) {
        return Err(too_big(
            "the query count in workgroups of 64",
            groups,
            "max_compute_workgroups_per_dimension",
            u64::from(limits.max_compute_workgroups_per_dimension),
        ));
    }
    let max = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    if in_bytes.max(out_bytes) > max {
        return Err(too_big(
            "the query buffer in bytes",
            in_bytes.max(out_bytes),
            "max_storage_buffer_binding_size (or max_buffer_size)",
            max,
        ));
    }
    Ok(groups)
}

/// The evaluator's compute pipeline for one entry point and its layouts.
struct Evaluator {
    pipeline: wgpu::ComputePipeline,
    /// Group [`DETAIL_GROUP`].
    detail_layout: wgpu::BindGroupLayout,
    /// Groups 0 and 1: queries in, results out.
    io: wgpu::BindGroupLayout,
}

impl Evaluator {
    /// Builds the evaluator shader and the pipeline of `entry`.
    fn new(device: &wgpu::Device, entry: &str) -> Evaluator {
        let source = evaluator_shader();
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("ivg detail evaluator"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let detail_layout = detail_bind_group_layout(device, wgpu::ShaderStages::COMPUTE);
        let io = io_layout(device);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ivg detail evaluator"),
            bind_group_layouts: &[Some(&io), Some(&io), None, Some(&detail_layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("ivg detail evaluator"),
            layout: Some(&layout),
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        Evaluator {
            pipeline,
            detail_layout,
            io,
        }
    }
}

/// The evaluator's buffers: queries in, results out, and the copy of the
/// results the CPU maps.
struct EvaluatorIo {
    /// Kept alive until the dispatch is submitted.
    _input: wgpu::Buffer,
    output: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Binds `input` (0) and `output` (1).
    group: wgpu::BindGroup,
}

impl EvaluatorIo {
    /// Uploads `queries` and allocates `out_bytes` of results.
    fn new<Q: Pod>(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        queries: &[Q],
        out_bytes: u64,
    ) -> EvaluatorIo {
        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("ivg detail queries"),
            contents: bytemuck::cast_slice(queries),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let output = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ivg detail results"),
            size: out_bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ivg detail readback"),
            size: out_bytes,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ivg detail evaluator io"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        EvaluatorIo {
            _input: input,
            output,
            readback,
            group,
        }
    }
}

/// Evaluates `apo_lookup` and `apo_lookup_word` on the GPU, one result per query.
pub fn evaluate_apo(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    apo: &GpuApo,
    queries: &[ApoQuery],
) -> Result<Vec<ApoResult>> {
    evaluate(device, queue, Some(apo), None, "eval_apo", queries)
}

/// Evaluates `atlas_lookup` on the GPU, one normal per query.
pub fn evaluate_atlas(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    atlas: &GpuAtlas,
    queries: &[AtlasQuery],
) -> Result<Vec<Vec3>> {
    let out: Vec<[f32; 4]> = evaluate(device, queue, None, Some(atlas), "eval_atlas", queries)?;
    Ok(out
        .into_iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]))
        .collect())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::panic)]
    use super::*;

    fn validate(source: &str) -> naga::Module {
        ivg_shaders::check_wgsl(source).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn evaluator_validates_and_structs_match_wgsl() {
        let module = validate(&evaluator_shader());
        let layout = |name: &str| {
            let (span, members) = ivg_shaders::struct_layout(&module, name).unwrap();
            let offsets = members.iter().map(|(_, offset)| *offset as usize);
            (span as usize, offsets.collect::<Vec<_>>())
        };
        assert_eq!(layout("ApoUniform"), (32, vec![0, 12, 16, 20, 24, 28]));
        assert_eq!(size_of::<ivg_apo::ApoUniform>(), 32);
        assert_eq!(
            layout("AtlasChart"),
            (size_of::<GpuAtlasChart>(), vec![0, 8, 16, 24, 28])
        );
        assert_eq!(
            layout("EvalApoQuery"),
            (size_of::<ApoQuery>(), vec![0, 12, 16, 28])
        );
        assert_eq!(
            layout("EvalApoResult"),
            (size_of::<ApoResult>(), vec![0, 12])
        );
        assert_eq!(
            layout("EvalAtlasQuery"),
            (size_of::<AtlasQuery>(), vec![0, 12])
        );
    }

    #[test]
    fn oversized_detail_is_a_clear_error() {
        let limits = wgpu::Limits::default();
        // 128 MiB bindings: 33,554,432 nodes fit, one more does not.
        let max_nodes = (limits.max_storage_buffer_binding_size / 4) as usize;
        check_apo_limits(max_nodes, &limits).unwrap();
        let e = check_apo_limits(max_nodes + 1, &limits)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("APO node array") && e.contains("max_storage_buffer_binding_size"),
            "{e}"
        );
        assert!(check_apo_limits(0, &limits).is_err());

        check_atlas_limits(8192, 256, 1000, &limits).unwrap();
        let e = check_atlas_limits(16384, 1, 1000, &limits)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("page side")
                && e.contains("max_texture_dimension_2d")
                && e.contains("16384"),
            "{e}"
        );
        let e = check_atlas_limits(1024, 257, 1000, &limits)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("page count") && e.contains("max_texture_array_layers"),
            "{e}"
        );
        let small = wgpu::Limits {
            max_storage_buffer_binding_size: 32 * 100,
            ..limits
        };
        check_atlas_limits(1024, 1, 100, &small).unwrap();
        let e = check_atlas_limits(1024, 1, 101, &small)
            .unwrap_err()
            .to_string();
        assert!(e.contains("chart array") && e.contains("3232"), "{e}");
        assert!(check_atlas_limits(1024, 1, 0, &limits).is_err());
    }
}
