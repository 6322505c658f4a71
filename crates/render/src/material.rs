//! Material and texture upload.
//!
//! Each scene material becomes a `GpuMaterial` uniform and a bind group
//! (group 1 of the direct pass) with its base colour, emission and normal
//! textures. Missing textures bind a shared 1×1 white (or flat-normal)
//! texture, so every material uses the same layout. Textures are uploaded
//! once per colour space they are used in (`Rgba8UnormSrgb` for base colour
//! and emission, `Rgba8Unorm` for normal maps), with a box-filtered mip chain
//! computed on the CPU (in linear light for sRGB textures). Bump maps are
//! converted to tangent-space normal maps first ([`crate::bump`]), one per
//! material (the conversion depends on the material's UV scale).

use std::collections::HashMap;

use bytemuck::{Pod, Zeroable};
use ivg_scene::material::srgb_to_linear;
use ivg_scene::{Material, NormalMapKind, Scene, Texture};
use wgpu::util::DeviceExt;

use crate::error::{RenderError, Result};
use crate::gpu::{sampler_entry, texture_2d_descriptor, texture_entry, uniform_entry};

/// Per-material uniform, GPU layout v1 (48 bytes; `Material` in `direct.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuMaterial {
    /// Linear albedo factor (rgb), a unused.
    pub base_color: [f32; 4],
    /// Emitted radiance factor (rgb), a unused.
    pub emission: [f32; 4],
    /// glTF `normalTexture.scale`.
    pub normal_scale: f32,
    /// Padding to 16 bytes.
    pub _pad: [u32; 3],
}

/// Whether `material` has a tangent-space normal map or a bump map (drawn
/// as the normal map [`crate::bump`] derives from it, where the material's
/// triangles have UVs).
pub(crate) fn uses_normal_map(material: &Material) -> bool {
    material.normal_map.is_some()
}

/// The bind group layout of a material (group 1 of the direct pass).
pub(crate) fn material_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg material"),
        entries: &material_layout_entries(),
    })
}

/// The entries of [`material_layout`] (also described by [`crate::interface`]).
pub(crate) fn material_layout_entries() -> [wgpu::BindGroupLayoutEntry; 5] {
    let fragment = wgpu::ShaderStages::FRAGMENT;
    let texture = |binding| texture_entry(binding, fragment, wgpu::TextureViewDimension::D2);
    [
        uniform_entry(0, fragment, std::mem::size_of::<GpuMaterial>() as u64),
        texture(1),
        texture(2),
        texture(3),
        sampler_entry(4, fragment),
    ]
}

/// The uniform of material `m` (the bump map's slopes are in its derived
/// normal map, so its scale is 1).
pub(crate) fn material_uniform(m: &Material) -> GpuMaterial {
    GpuMaterial {
        base_color: m.base_color.extend(1.0).to_array(),
        emission: m.emission.extend(0.0).to_array(),
        normal_scale: m
            .normal_map
            .filter(|n| n.kind == NormalMapKind::TangentSpace)
            .map_or(1.0, |n| n.scale),
        _pad: [0; 3],
    }
}

/// A material on the GPU.
#[derive(Debug)]
pub(crate) struct GpuMaterialBinding {
    /// Drawn with a normal map (the `HAS_NORMAL_MAP` variant).
    pub normal_mapped: bool,
    /// Drawn without back-face culling, back faces lit as fronts.
    pub double_sided: bool,
    /// Group 1 of the direct pass.
    pub bind_group: wgpu::BindGroup,
}

/// Every material of a scene, and the textures they use.
#[derive(Debug)]
pub(crate) struct GpuMaterials {
    /// One per scene material, same order.
    pub materials: Vec<GpuMaterialBinding>,
    /// Bytes of texture memory (all mips).
    pub texture_bytes: u64,
    /// Warnings (unsupported features that were skipped).
    pub warnings: Vec<String>,
}

/// Uploads all materials of `scene` (textures only where a material uses them).
pub(crate) fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    scene: &Scene,
) -> Result<GpuMaterials> {
    let mut uploader = Uploader::new(device, queue, scene);
    let mut materials = Vec::with_capacity(scene.materials.len());
    for (index, m) in scene.materials.iter().enumerate() {
        let base = uploader.colour_view(m.base_color_texture, m)?;
        let emission = uploader.colour_view(m.emission_texture, m)?;
        let (normal, normal_mapped) = uploader.normal_view(index, m)?;
        let bind_group = uploader.bind_group(layout, m, [&base, &emission, &normal]);
        materials.push(GpuMaterialBinding {
            normal_mapped,
            double_sided: m.double_sided,
            bind_group,
        });
    }
    Ok(GpuMaterials {
        materials,
        texture_bytes: uploader.texture_bytes,
        warnings: uploader.warnings,
    })
}

/// Uploads the textures materials use, each (texture, colour space) once.
struct Uploader<'a> {
    device: &'a wgpu::Device,
    queue: &'a wgpu::Queue,
    scene: &'a Scene,
    sampler: wgpu::Sampler,
    white: wgpu::TextureView,
    flat_normal: wgpu::TextureView,
    cache: HashMap<(usize, bool), wgpu::TextureView>,
    /// Bytes of every texture uploaded, bump maps' derived normal maps included.
    texture_bytes: u64,
    warnings: Vec<String>,
}

impl<'a> Uploader<'a> {
    fn new(device: &'a wgpu::Device, queue: &'a wgpu::Queue, scene: &'a Scene) -> Self {
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("ivg material sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            anisotropy_clamp: 8,
            ..Default::default()
        });
        Uploader {
            device,
            queue,
            scene,
            sampler,
            white: solid(device, queue, [255; 4], "ivg white"),
            flat_normal: solid(device, queue, [128, 128, 255, 255], "ivg flat normal"),
            cache: HashMap::new(),
            texture_bytes: 0,
            warnings: Vec::new(),
        }
    }

    /// Texture `id` of the scene, or an error naming `who` and the kind of map.
    fn texture(&self, id: usize, what: &str, who: &Material) -> Result<&'a Texture> {
        self.scene
            .textures
            .get(id)
            .ok_or_else(|| RenderError::InvalidScene {
                element: format!("material `{}`", who.name),
                message: format!(
                    "{what}{id} does not exist (the scene has {})",
                    self.scene.textures.len()
                ),
            })
    }

    fn view(&mut self, id: usize, srgb: bool, who: &Material) -> Result<wgpu::TextureView> {
        if let Some(v) = self.cache.get(&(id, srgb)) {
            return Ok(v.clone());
        }
        let texture = self.texture(id, "texture ", who)?;
        let max_size = self.device.limits().max_texture_dimension_2d;
        let (view, bytes) = upload_texture(self.device, self.queue, texture, srgb, max_size)?;
        self.texture_bytes += bytes;
        self.cache.insert((id, srgb), view.clone());
        Ok(view)
    }

    /// An sRGB colour map, or white without one.
    fn colour_view(&mut self, id: Option<usize>, who: &Material) -> Result<wgpu::TextureView> {
        match id {
            Some(id) => self.view(id, true, who),
            None => Ok(self.white.clone()),
        }
    }

    /// Material `index`'s tangent-space normal map (a bump map converted to
    /// one) and whether it is normal-mapped; flat without one.
    fn normal_view(&mut self, index: usize, m: &Material) -> Result<(wgpu::TextureView, bool)> {
        let normal_mapped = uses_normal_map(m);
        let Some(n) = m.normal_map else {
            return Ok((self.flat_normal.clone(), normal_mapped));
        };
        if n.kind == NormalMapKind::TangentSpace {
            return Ok((self.view(n.texture, false, m)?, normal_mapped));
        }
        let heights = self.texture(n.texture, "bump texture ", m)?;
        let Some(units) = crate::bump::units_per_uv(self.scene, index) else {
            self.warnings.push(format!(
                "material `{}`: bump map `{}` needs texture coordinates on the \
                 triangles that use it; drawn without",
                m.name, heights.name
            ));
            return Ok((self.flat_normal.clone(), false));
        };
        let map = crate::bump::normal_map_from_heights(heights, n.scale, units);
        let max_size = self.device.limits().max_texture_dimension_2d;
        let (view, bytes) = upload_texture(self.device, self.queue, &map, false, max_size)?;
        self.texture_bytes += bytes;
        Ok((view, normal_mapped))
    }

    /// The material's uniform and its `[base, emission, normal]` maps.
    fn bind_group(
        &self,
        layout: &wgpu::BindGroupLayout,
        m: &Material,
        [base, emission, normal]: [&wgpu::TextureView; 3],
    ) -> wgpu::BindGroup {
        let uniform = material_uniform(m);
        let buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("material {}", m.name)),
                contents: bytemuck::bytes_of(&uniform),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let view = wgpu::BindingResource::TextureView;
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("material {}", m.name)),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: view(base),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: view(emission),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: view(normal),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        })
    }
}

fn solid(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    rgba: [u8; 4],
    label: &str,
) -> wgpu::TextureView {
    device
        .create_texture_with_data(
            queue,
            &texture_2d_descriptor(
                label,
                (1, 1),
                wgpu::TextureFormat::Rgba8Unorm,
                wgpu::TextureUsages::TEXTURE_BINDING,
            ),
            wgpu::util::TextureDataOrder::LayerMajor,
            &rgba,
        )
        .create_view(&wgpu::TextureViewDescriptor::default())
}

/// Uploads `texture` with its mip chain; returns its view and byte size.
fn upload_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &Texture,
    srgb: bool,
    max_size: u32,
) -> Result<(wgpu::TextureView, u64)> {
    let (w, h) = (texture.width, texture.height);
    let invalid = |message: String| RenderError::InvalidScene {
        element: format!("texture `{}`", texture.name),
        message,
    };
    if w == 0 || h == 0 || texture.rgba8.len() != 4 * w as usize * h as usize {
        return Err(invalid(format!(
            "{w}×{h} texels but {} bytes of RGBA8",
            texture.rgba8.len()
        )));
    }
    if w > max_size || h > max_size {
        return Err(invalid(format!(
            "{w}×{h} exceeds the device's {max_size}-texel limit"
        )));
    }
    let levels = mip_chain(&texture.rgba8, w, h, srgb);
    let format = if srgb {
        wgpu::TextureFormat::Rgba8UnormSrgb
    } else {
        wgpu::TextureFormat::Rgba8Unorm
    };
    let gpu = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(&texture.name),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let mut bytes = 0;
    for (level, (data, lw, lh)) in levels.iter().enumerate() {
        // queue.write_texture has no 256-byte row pitch requirement.
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &gpu,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * lw),
                rows_per_image: Some(*lh),
            },
            wgpu::Extent3d {
                width: *lw,
                height: *lh,
                depth_or_array_layers: 1,
            },
        );
        bytes += data.len() as u64;
    }
    Ok((
        gpu.create_view(&wgpu::TextureViewDescriptor::default()),
        bytes,
    ))
}

/// Mip levels of an RGBA8 image (level 0 first), each a 2×2 box filter of
/// the previous one (edge texels repeated for odd sizes), sRGB-decoded
/// before averaging when `srgb`.
pub(crate) fn mip_chain(
    rgba8: &[u8],
    width: u32,
    height: u32,
    srgb: bool,
) -> Vec<(Vec<u8>, u32, u32)> {
    let decode = |v: u8, channel: usize| {
        let f = f32::from(v) / 255.0;
        if srgb && channel < 3 {
            srgb_to_linear(f)
        } else {
            f
        }
    };
    let encode = |f: f32, channel: usize| {
        let v = if srgb && channel < 3 {
            linear_to_srgb(f)
        } else {
            f
        };
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    let mut levels = vec![(rgba8.to_vec(), width, height)];
    let (mut w, mut h) = (width, height);
    let mut linear: Vec<f32> = rgba8
        .iter()
        .enumerate()
        .map(|(i, &v)| decode(v, i % 4))
        .collect();
    while w > 1 || h > 1 {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut next = vec![0.0f32; 4 * (nw * nh) as usize];
        for y in 0..nh {
            for x in 0..nw {
                for c in 0..4 {
                    let mut sum = 0.0;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let sx = (2 * x + dx).min(w - 1);
                        let sy = (2 * y + dy).min(h - 1);
                        sum += linear[(4 * (sy * w + sx) + c) as usize];
                    }
                    next[(4 * (y * nw + x) + c) as usize] = 0.25 * sum;
                }
            }
        }
        let bytes = next
            .iter()
            .enumerate()
            .map(|(i, &f)| encode(f, i % 4))
            .collect();
        levels.push((bytes, nw, nh));
        linear = next;
        (w, h) = (nw, nh);
    }
    levels
}

/// The inverse of [`srgb_to_linear`].
pub(crate) fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mip_chain_averages_in_linear_light() {
        // A 2×1 sRGB image, black and white: the mean is linear 0.5, not sRGB 0.5.
        let levels = mip_chain(&[0, 0, 0, 255, 255, 255, 255, 255], 2, 1, true);
        assert_eq!(levels.len(), 2);
        let (top, w, h) = &levels[1];
        assert_eq!((*w, *h), (1, 1));
        let expected = (linear_to_srgb(0.5) * 255.0).round() as u8;
        assert_eq!(top[0], expected);
        assert_eq!(top[3], 255);
        assert!(top[0] > 180, "{}", top[0]);
        // Linear textures average the stored values.
        let levels = mip_chain(&[0, 0, 0, 0, 255, 255, 255, 255], 2, 1, false);
        assert_eq!(levels[1].0[0], 128);
    }

    #[test]
    fn mip_chain_reaches_one_texel_for_odd_sizes() {
        let levels = mip_chain(&[10u8; 4 * 5 * 3], 5, 3, false);
        let sizes: Vec<_> = levels.iter().map(|(_, w, h)| (*w, *h)).collect();
        assert_eq!(sizes, vec![(5, 3), (2, 1), (1, 1)]);
        assert!(levels.iter().all(|(d, _, _)| d.iter().all(|&v| v == 10)));
    }
}
