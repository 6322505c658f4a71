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

/// The most a deflate stream inflates by (a run of one byte, coded in
/// 258-byte matches): a PNG cannot hold more raw scanline bytes than its
/// file length times this.
const MAX_DEFLATE_RATIO: u64 = 1032;

/// Decodes with the image crate's limits set from the memory budget, after
/// checking what the file declares: the decoded image, in the decoder's own
/// pixel format, plus its RGBA8 copy unless it is RGBA8 already,
/// `w · h · (bytes per pixel + 4)`, must fit the room left in the budget.
/// A small PNG claiming 20000² pixels is refused here, before any pixel is
/// decoded, and so is one whose compressed data is too short to hold the
/// rows it declares (a bomb that would otherwise allocate the whole image
/// and then fail).
fn decode_within_budget(bytes: &[u8]) -> std::result::Result<image::DynamicImage, String> {
    use image::ImageDecoder;
    let room = crate::budget::Room::now();
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(room.bytes);
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot decode image: {e}"))?;
    let format = reader.format();
    reader.limits(limits);
    let decoder = reader
        .into_decoder()
        .map_err(|e| format!("cannot decode image: {e}"))?;
    let (w, h) = decoder.dimensions();
    let colour = decoder.color_type();
    let pixels = u64::from(w) * u64::from(h);
    let native = u64::from(colour.bytes_per_pixel());
    let copy = if colour == image::ColorType::Rgba8 {
        0
    } else {
        4
    };
    // The budget first: an image too large to hold is refused as that,
    // whatever its stream holds; one that fits but whose stream is too
    // short for its rows (the texture bomb) is refused before its pixels
    // are allocated.
    if let Some(m) = room.refuse(
        &format!("decoding a {w}x{h} image"),
        pixels.saturating_mul(native + copy),
    ) {
        return Err(m);
    }
    if format == Some(image::ImageFormat::Png) {
        // One filter byte per row; interlaced images have more, so this is
        // a lower bound on what the stream must inflate to.
        let bits = u64::from(decoder.original_color_type().bits_per_pixel());
        let raw = u64::from(h) * (1 + (u64::from(w) * bits).div_ceil(8));
        let most = (bytes.len() as u64).saturating_mul(MAX_DEFLATE_RATIO);
        if raw > most {
            return Err(format!(
                "declares {w}x{h} pixels ({} of scanlines), but its {} bytes can inflate to at most {}: truncated or corrupt",
                crate::budget::mib(raw),
                bytes.len(),
                crate::budget::mib(most)
            ));
        }
    }
    image::DynamicImage::from_decoder(decoder).map_err(|e| format!("cannot decode image: {e}"))
}
