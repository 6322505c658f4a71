//! glTF materials as ivg [`Material`]s, and the images they use decoded once
//! per colour space (in parallel; images no material reads are never
//! decoded).

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::PathBuf;

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{Result, SceneError};
use crate::material::{ColorSpace, Material, NormalMap, NormalMapKind, Texture, TextureId};

use super::Loader;
use super::buffers::{is_lfs_pointer, read_uri, short_uri};

impl Loader<'_> {
    /// Reads every material, then decodes the textures they use.
    pub(super) fn materials(&mut self) -> Result<()> {
        let mut jobs = TextureJobs::default();
        let materials: Vec<_> = self.doc.materials().collect();
        for m in materials {
            let material = self.material(&m, &mut jobs);
            self.asset.materials.push(material);
        }
        self.asset.textures = self.decode_textures(&jobs.jobs)?;
        Ok(())
    }

    /// One glTF material; its textures get ids from `jobs`.
    fn material(&mut self, m: &::gltf::Material<'_>, jobs: &mut TextureJobs) -> Material {
        let name = m.name().map_or_else(
            || format!("material {}", m.index().unwrap_or(0)),
            str::to_string,
        );
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let base_color = sanitize_colour(Vec3::new(r, g, b)).clamp(Vec3::ZERO, Vec3::ONE);
        let base_color_texture = pbr.base_color_texture().map(|info| {
            jobs.id(
                self,
                info.texture(),
                info.tex_coord(),
                ColorSpace::Srgb,
                "baseColorTexture",
                &name,
            )
        });
        let strength = m.emissive_strength().unwrap_or(1.0);
        let emission = sanitize_colour(Vec3::from(m.emissive_factor()) * strength).max(Vec3::ZERO);
        let emission_texture = m.emissive_texture().map(|info| {
            jobs.id(
                self,
                info.texture(),
                info.tex_coord(),
                ColorSpace::Srgb,
                "emissiveTexture",
                &name,
            )
        });
        let normal_map = m.normal_texture().map(|n| NormalMap {
            texture: jobs.id(
                self,
                n.texture(),
                n.tex_coord(),
                ColorSpace::Linear,
                "normalTexture",
                &name,
            ),
            kind: NormalMapKind::TangentSpace,
            scale: if n.scale().is_finite() {
                n.scale()
            } else {
                1.0
            },
        });
        Material {
            name,
            base_color,
            base_color_texture,
            emission,
            emission_texture,
            normal_map,
            double_sided: m.double_sided(),
        }
    }

    /// Reads the encoded bytes of `jobs` in order (file errors are
    /// deterministic), then decodes in parallel: a textured scan has a few
    /// large JPEGs.
    fn decode_textures(&self, jobs: &[(usize, ColorSpace)]) -> Result<Vec<Texture>> {
        let mut encoded = Vec::with_capacity(jobs.len());
        for &(image, cs) in jobs {
            encoded.push((self.image_bytes(image)?, cs));
        }
        let path = self.path;
        encoded
            .into_par_iter()
            .map(|(img, cs)| {
                let mut t = crate::load::texture::decode_image(&img.bytes, &img.name, cs)
                    .map_err(|m| SceneError::parse(path, &img.element, m))?;
                t.source = img.source.unwrap_or_default();
                Ok(t)
            })
            .collect::<Result<_>>()
    }

    /// The encoded bytes of image `index`, read from the raw JSON because
    /// `gltf::Image::source` unwraps a missing `mimeType`/`uri`.
    fn image_bytes(&self, index: usize) -> Result<EncodedImage<'_>> {
        let json = self.doc.as_json();
        let Some(img) = json.images.get(index) else {
            return Err(SceneError::parse(
                self.path,
                format!("image {index}"),
                "does not exist",
            ));
        };
        let element = match &img.uri {
            Some(uri) => format!("image {index} (`{}`)", short_uri(uri)),
            None => format!("image {index}"),
        };
        let err = |m: String| SceneError::parse(self.path, &element, m);
        if let Some(view) = img.buffer_view {
            let view = self
                .doc
                .views()
                .nth(view.value())
                .ok_or_else(|| err("bufferView does not exist".into()))?;
            let bytes = self.view_bytes(&view).map_err(err)?;
            let name = img.name.clone().unwrap_or_else(|| format!("image {index}"));
            return Ok(EncodedImage {
                bytes: Cow::Borrowed(bytes),
                name,
                source: None,
                element,
            });
        }
        let Some(uri) = &img.uri else {
            return Err(err("has neither a uri nor a bufferView".into()));
        };
        let (bytes, source) = read_uri(self.base, uri).map_err(err)?;
        if is_lfs_pointer(&bytes) {
            return Err(err(format!(
                "{} is a Git LFS pointer file, not the image (fetch it with `git lfs pull`)",
                source
                    .as_ref()
                    .map_or_else(|| uri.clone(), |s| s.display().to_string())
            )));
        }
        let name = img.name.clone().unwrap_or_else(|| {
            source.as_ref().and_then(|s| s.file_name()).map_or_else(
                || format!("image {index}"),
                |n| n.to_string_lossy().into_owned(),
            )
        });
        Ok(EncodedImage {
            bytes: Cow::Owned(bytes),
            name,
            source,
            element,
        })
    }
}

/// The textures materials use: (image index, sRGB?) → texture id, and the
/// decode jobs in id order.
#[derive(Default)]
struct TextureJobs {
    ids: HashMap<(usize, bool), TextureId>,
    jobs: Vec<(usize, ColorSpace)>,
}

impl TextureJobs {
    /// The id of `tex` decoded as `cs` (a new job the first time), warning
    /// when `what` of material `mat` uses another texture coordinate set.
    fn id(
        &mut self,
        loader: &mut Loader<'_>,
        tex: ::gltf::texture::Texture<'_>,
        tex_coord: u32,
        cs: ColorSpace,
        what: &str,
        mat: &str,
    ) -> TextureId {
        if tex_coord != 0 {
            loader.warn(format!(
                "material `{mat}`: {what} uses TEXCOORD_{tex_coord}; ivg reads TEXCOORD_0 only and uses it instead"
            ));
        }
        let image = tex.source().index();
        let jobs = &mut self.jobs;
        *self
            .ids
            .entry((image, cs == ColorSpace::Srgb))
            .or_insert_with(|| {
                jobs.push((image, cs));
                jobs.len() - 1
            })
    }
}

/// An image's encoded bytes and how to name it.
struct EncodedImage<'b> {
    bytes: Cow<'b, [u8]>,
    name: String,
    source: Option<PathBuf>,
    element: String,
}

/// Non-finite colour components (from out-of-range JSON numbers) become 0.
pub(super) fn sanitize_colour(c: Vec3) -> Vec3 {
    Vec3::select(c.is_finite_mask(), c, Vec3::ZERO)
}
