//! Decoding texture images referenced by OBJ/MTL and glTF files.

use std::path::Path;

use crate::error::{Result, SceneError};
use crate::material::{ColorSpace, Texture};

/// Reads and decodes an image file (PNG or JPEG) to RGBA8. `referenced_by`
/// is the file that names it, so a missing texture is reported against the
/// material file the user can fix.
pub fn read_image(path: &Path, color_space: ColorSpace, referenced_by: &Path) -> Result<Texture> {
    let bytes = std::fs::read(path).map_err(|e| SceneError::Parse {
        path: referenced_by.to_path_buf(),
        element: format!("texture `{}`", path.display()),
        message: format!("cannot read: {e}"),
    })?;
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let mut texture =
        decode_image(&bytes, &name, color_space).map_err(|message| SceneError::Parse {
            path: referenced_by.to_path_buf(),
            element: format!("texture `{}`", path.display()),
            message,
        })?;
    texture.source = path.to_path_buf();
    Ok(texture)
}

/// Decodes an in-memory PNG or JPEG (glTF buffer views, data URIs).
pub fn decode_image(
    bytes: &[u8],
    name: &str,
    color_space: ColorSpace,
) -> std::result::Result<Texture, String> {
    let image = image::load_from_memory(bytes).map_err(|e| format!("cannot decode image: {e}"))?;
    let rgba = image.to_rgba8();
    Ok(Texture {
        name: name.to_string(),
        source: Default::default(),
        width: rgba.width(),
        height: rgba.height(),
        rgba8: rgba.into_raw(),
        color_space,
    })
}
