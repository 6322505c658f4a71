//! Where a glTF's bytes come from: the GLB BIN chunk, base64 `data:` URIs
//! and files beside the document (percent-decoded, Git LFS pointer files
//! recognised). Read here rather than by `gltf::import` so that every failure
//! names its buffer or image and its URI.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use crate::error::{Result, SceneError};

/// Buffer bytes, and per buffer why its data is absent (if it is).
type Buffers = (Vec<Vec<u8>>, Vec<Option<String>>);

/// Reads every buffer: the GLB BIN chunk, a `data:` URI, or a file beside
/// the glTF. Errors name the buffer and its URI. A buffer file that is a Git
/// LFS pointer (a repository cloned without its LFS objects) is not an error:
/// it is returned empty with the reason in the second list, and the
/// primitives that need it are skipped with a warning, so that the lights,
/// cameras and materials of the JSON still load.
pub(super) fn read_buffers(
    path: &Path,
    base: &Path,
    doc: &::gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Buffers> {
    let mut out = Vec::new();
    let mut unavailable = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let (data, element) = match buffer.source() {
            ::gltf::buffer::Source::Bin => {
                let element = format!("buffer {i} (GLB BIN chunk)");
                let data = blob.take().ok_or_else(|| {
                    SceneError::parse(path, &element, "the file has no (unused) BIN chunk")
                })?;
                (data, element)
            }
            ::gltf::buffer::Source::Uri(uri) => {
                let element = format!("buffer {i} (`{}`)", short_uri(uri));
                let (data, file) =
                    read_uri(base, uri).map_err(|m| SceneError::parse(path, &element, m))?;
                if is_lfs_pointer(&data) {
                    let file = file.map_or_else(|| uri.to_string(), |f| f.display().to_string());
                    unavailable.push(Some(format!(
                        "{element}: {file} is a Git LFS pointer file, not the data (fetch it with `git lfs pull`)"
                    )));
                    out.push(Vec::new());
                    continue;
                }
                (data, element)
            }
        };
        unavailable.push(None);
        if data.len() < buffer.length() {
            return Err(SceneError::parse(
                path,
                element,
                format!(
                    "holds {} bytes, byteLength says {} (truncated?)",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok((out, unavailable))
}

/// A repository cloned without its LFS objects leaves ~130-byte stubs that
/// would otherwise parse as garbage.
pub(super) fn is_lfs_pointer(bytes: &[u8]) -> bool {
    bytes.starts_with(b"version https://git-lfs.github.com/spec/")
}

/// A URI for messages: `data:` URIs are cut short.
pub(super) fn short_uri(uri: &str) -> Cow<'_, str> {
    if uri.starts_with("data:") {
        let head: String = uri.chars().take(40).collect();
        Cow::Owned(format!("{head}…"))
    } else {
        Cow::Borrowed(uri)
    }
}

/// Reads a buffer or image URI: base64 `data:` URIs, `file:` URIs and
/// relative references (percent-decoded, resolved against `base`). Returns
/// the bytes and, for files, their path.
pub(super) fn read_uri(
    base: &Path,
    uri: &str,
) -> std::result::Result<(Vec<u8>, Option<PathBuf>), String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((_, payload)) = rest.split_once(";base64,") else {
            return Err("only base64 `data:` URIs are supported".into());
        };
        return base64_decode(payload)
            .map(|b| (b, None))
            .map_err(|e| format!("bad base64 in data URI: {e}"));
    }
    let file = if let Some(rest) = uri.strip_prefix("file://") {
        PathBuf::from(percent_decode(rest)?)
    } else if let Some(rest) = uri.strip_prefix("file:") {
        PathBuf::from(percent_decode(rest)?)
    } else {
        // A scheme is letters before the first ':' with no '/' before it.
        // A scheme is two or more characters before the first ':' with no
        // '/' among them (a one-letter "scheme" is a Windows drive).
        if let Some((scheme, _)) = uri.split_once(':')
            && scheme.len() > 1
            && !scheme.contains('/')
        {
            return Err(format!(
                "unsupported URI scheme `{scheme}:` (ivg reads files and data: URIs)"
            ));
        }
        base.join(percent_decode(uri)?)
    };
    let bytes = crate::budget::read_regular(&file).map_err(|e| e.to_string())?;
    Ok((bytes, Some(file)))
}

/// Decodes `%XX` escapes (URIs in glTF are percent-encoded).
fn percent_decode(s: &str) -> std::result::Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent escape in URI `{s}`"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("URI `{s}` does not decode to UTF-8"))
}

/// Standard base64 (RFC 4648, padding optional, whitespace ignored).
fn base64_decode(s: &str) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            c if c.is_ascii_whitespace() => continue,
            _ => return Err(format!("invalid character at offset {i}")),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("AAECAw==").unwrap(), [0, 1, 2, 3]);
        assert!(base64_decode("a*b").is_err());
    }

    #[test]
    fn percent_escapes() {
        assert_eq!(percent_decode("a%20b.bin").unwrap(), "a b.bin");
        assert!(percent_decode("bad%2").is_err());
        assert!(percent_decode("%FF.bin").is_err());
    }
}
