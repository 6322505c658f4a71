//! Decoding texture images referenced by OBJ/MTL and glTF files.

use std::path::Path;

use crate::error::{Result, SceneError};
use crate::material::{ColorSpace, Texture};

/// Reads and decodes an image file (PNG or JPEG) to RGBA8. `referenced_by`
/// is the file that names it, so a missing texture is reported against the
/// material file the user can fix.
pub fn read_image(path: &Path, color_space: ColorSpace, referenced_by: &Path) -> Result<Texture> {
    let bytes = crate::budget::read_regular(path).map_err(|e| SceneError::Parse {
        path: referenced_by.to_path_buf(),
        element: format!("texture `{}`", path.display()),
        message: e.to_string(),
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
pub(crate) fn decode_image(
    bytes: &[u8],
    name: &str,
    color_space: ColorSpace,
) -> std::result::Result<Texture, String> {
    let image = decode_within_budget(bytes)?;
    let rgba = image.into_rgba8();
    Ok(Texture {
        name: name.to_string(),
        source: Default::default(),
        width: rgba.width(),
        height: rgba.height(),
        rgba8: rgba.into_raw(),
        color_space,
    })
}

/// Decodes with the image crate's limits set from the memory budget, after
/// checking the dimensions the file declares: the decoded image plus its
/// RGBA8 copy, `w · h · (bytes per pixel + 4)`, must fit the budget. A small
/// PNG claiming 20000² pixels is refused here, before any pixel is decoded.
fn decode_within_budget(bytes: &[u8]) -> std::result::Result<image::DynamicImage, String> {
    let reader = || {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("cannot decode image: {e}"))
    };
    let budget = crate::budget::memory_limit();
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(budget);
    let mut probe = reader()?;
    probe.limits(limits.clone());
    let (w, h) = probe
        .into_dimensions()
        .map_err(|e| format!("cannot decode image: {e}"))?;
    // 16-bit RGBA (8 bytes) is the widest format the enabled decoders produce.
    let need = u64::from(w) * u64::from(h) * (8 + 4);
    if let Some(m) = crate::budget::over_budget(&format!("decoding a {w}x{h} image"), need) {
        return Err(m);
    }
    let mut r = reader()?;
    r.limits(limits);
    r.decode().map_err(|e| format!("cannot decode image: {e}"))
}
