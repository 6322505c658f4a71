//! Diffuse materials and the textures they reference.
//!
//! ivg's light model is Lambertian (docs/architecture.md): a material is an albedo
//! (factor × optional texture), an emitted radiance (factor × optional
//! texture) and an optional normal map. Colours are linear RGB; textures keep
//! their 8-bit texels and say whether they are sRGB-encoded, so the CPU path
//! tracer and the GPU decode them the same way.

use std::path::PathBuf;

use glam::{Vec2, Vec3, Vec4};

/// Index into [`crate::Scene::textures`].
pub type TextureId = usize;

/// How a texture's texels encode their values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorSpace {
    /// sRGB transfer function (base colour, emission).
    Srgb,
    /// Linear values (normal and bump maps).
    Linear,
}

/// A decoded RGBA8 image.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Name or file name.
    pub name: String,
    /// The file it came from (empty for embedded images).
    pub source: PathBuf,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Row-major RGBA8 texels, top row first.
    pub rgba8: Vec<u8>,
    /// How the RGB channels are encoded.
    pub color_space: ColorSpace,
}

impl Texture {
    /// Bilinearly filtered, wrapped lookup at `uv` (glTF convention, v down),
    /// decoded to linear values in [0, 1].
    pub fn sample(&self, uv: Vec2) -> Vec4 {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = uv.x * w - 0.5;
        let y = uv.y * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |ix: f32, iy: f32| {
            let ix = (ix as i64).rem_euclid(i64::from(self.width)) as usize;
            let iy = (iy as i64).rem_euclid(i64::from(self.height)) as usize;
            let o = 4 * (iy * self.width as usize + ix);
            let px = &self.rgba8[o..o + 4];
            let decode = |v: u8| {
                let v = f32::from(v) / 255.0;
                match self.color_space {
                    ColorSpace::Srgb => srgb_to_linear(v),
                    ColorSpace::Linear => v,
                }
            };
            Vec4::new(
                decode(px[0]),
                decode(px[1]),
                decode(px[2]),
                f32::from(px[3]) / 255.0,
            )
        };
        let top = texel(x0, y0).lerp(texel(x0 + 1.0, y0), fx);
        let bottom = texel(x0, y0 + 1.0).lerp(texel(x0 + 1.0, y0 + 1.0), fx);
        top.lerp(bottom, fy)
    }

    /// Bytes of texel storage.
    pub fn memory_bytes(&self) -> usize {
        self.rgba8.len()
    }
}

/// The sRGB electro-optical transfer function, per IEC 61966-2-1.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// What a normal-detail texture holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalMapKind {
    /// Tangent-space normals in RGB (glTF `normalTexture`, OBJ `norm`).
    TangentSpace,
    /// A height field whose gradient perturbs the normal (OBJ `bump`);
    /// `scale` is the height in scene units of a texel value of 1.
    Bump,
}

/// A normal map or bump map reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalMap {
    /// The texture.
    pub texture: TextureId,
    /// What the texture holds.
    pub kind: NormalMapKind,
    /// glTF `normalTexture.scale` (tangent-space XY multiplier) or bump height.
    pub scale: f32,
}

/// A Lambertian material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name from the file.
    pub name: String,
    /// Linear albedo factor in [0, 1].
    pub base_color: Vec3,
    /// Albedo texture, multiplied by `base_color`.
    pub base_color_texture: Option<TextureId>,
    /// Emitted radiance (linear, W·sr⁻¹·m⁻² in scene units); zero for most.
    pub emission: Vec3,
    /// Emission texture, multiplied by `emission`.
    pub emission_texture: Option<TextureId>,
    /// Tangent-space normal map or bump map.
    pub normal_map: Option<NormalMap>,
    /// Whether back faces are lit as front faces (glTF `doubleSided`).
    pub double_sided: bool,
}

impl Default for Material {
    /// A neutral grey (albedo 0.8), the glTF default material's diffuse part.
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: Vec3::splat(0.8),
            base_color_texture: None,
            emission: Vec3::ZERO,
            emission_texture: None,
            normal_map: None,
            double_sided: false,
        }
    }
}

impl Material {
    /// True when the material emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}
