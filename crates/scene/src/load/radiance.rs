//! Radiance RGBE (`.hdr`) images, for environment maps.
//!
//! Format (Ward, "Real Pixels", Graphics Gems II; the Radiance `color.c`
//! reader): a text header starting `#?RADIANCE` or `#?RGBE`, lines
//! `KEY=value` (`FORMAT=32-bit_rle_rgbe` is the only format accepted;
//! `EXPOSURE=e` lines multiply into the factor the stored values were
//! scaled by, undone here), an empty line, the resolution line `-Y H +X W`
//! (top row first, left to right; other orientations are refused), then H
//! scanlines of W pixels `(r, g, b, e)` meaning
//! `(c + ½) · 2^(e − 136)` per channel (0 when `e = 0`). A scanline is
//! either flat pixels or, when `8 ≤ W < 32768`, "new" run-length encoded:
//! the bytes `2 2 W_hi W_lo`, then per channel runs of `n > 128` (one byte
//! repeated `n − 128` times) or `0 < n ≤ 128` (n literal bytes).
//!
//! The declared size is checked against the memory budget
//! ([`crate::budget`]) before any pixel is allocated; truncated data, runs
//! that overflow their scanline and zero-length runs are errors naming the
//! file and the scanline.

use std::path::Path;

use crate::error::{Result, SceneError};

/// Longest header accepted (bytes), so a file of no newlines is refused early.
const MAX_HEADER: usize = 64 * 1024;

/// Reads `path`: `(width, height, linear RGB texels, top row first)`.
pub(crate) fn read_rgbe(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let bytes = crate::budget::read_regular(path)?;
    decode(path, &bytes)
}

/// Decodes the bytes of a Radiance file (`path` names it in errors).
pub fn decode(path: &Path, bytes: &[u8]) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let mut reader = Bytes { bytes, at: 0 };
    let (exposure, width, height) = header(path, &mut reader)?;
    let count = u64::from(width) * u64::from(height);
    crate::budget::check(
        path,
        "resolution line",
        &format!("a {width}×{height} environment map"),
        count.saturating_mul(12 + 4),
    )?;
    let mut texels = Vec::with_capacity(count as usize);
    let mut row = vec![[0u8; 4]; width as usize];
    for y in 0..height {
        scanline(&mut reader, &mut row)
            .map_err(|m| SceneError::parse(path, format!("scanline {y} of {height}"), m))?;
        texels.extend(row.iter().map(|p| rgbe_to_rgb(*p, exposure)));
    }
    Ok((width, height, texels))
}

struct Bytes<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Bytes<'_> {
    fn byte(&mut self) -> std::result::Result<u8, String> {
        let b = *self
            .bytes
            .get(self.at)
            .ok_or_else(|| format!("truncated: the file ends at byte {}", self.at))?;
        self.at += 1;
        Ok(b)
    }

    fn take4(&mut self) -> std::result::Result<[u8; 4], String> {
        Ok([self.byte()?, self.byte()?, self.byte()?, self.byte()?])
    }

    fn line(&mut self) -> Option<&str> {
        let rest = self.bytes.get(self.at..)?;
        let end = rest.iter().position(|&b| b == b'\n')?;
        self.at += end + 1;
        std::str::from_utf8(&rest[..end]).ok().map(str::trim_end)
    }
}

/// The header and resolution line: `(exposure factor, width, height)`.
fn header(path: &Path, r: &mut Bytes<'_>) -> Result<(f32, u32, u32)> {
    let bad = |element: &str, message: String| Err(SceneError::parse(path, element, message));
    let Some(magic) = r.line() else {
        return bad("header", "no header line: not a Radiance file".into());
    };
    if !(magic.starts_with("#?RADIANCE") || magic.starts_with("#?RGBE")) {
        return bad("header", format!("starts `{magic}`, expected `#?RADIANCE`"));
    }
    let mut exposure = 1.0f32;
    loop {
        if r.at > MAX_HEADER {
            return bad("header", format!("longer than {MAX_HEADER} bytes"));
        }
        let Some(line) = r.line() else {
            return bad("header", "truncated: no empty line ends the header".into());
        };
        if line.is_empty() {
            break;
        }
        if let Some(format) = line.strip_prefix("FORMAT=") {
            if format != "32-bit_rle_rgbe" {
                return bad(
                    "FORMAT",
                    format!("`{format}`: only 32-bit_rle_rgbe is read"),
                );
            }
        } else if let Some(e) = line.strip_prefix("EXPOSURE=") {
            match e.trim().parse::<f32>() {
                Ok(v) if v.is_finite() && v > 0.0 => exposure *= v,
                _ => return bad("EXPOSURE", format!("`{e}`: expected a number > 0")),
            }
        }
    }
    let Some(res) = r.line() else {
        return bad("resolution line", "truncated: missing".into());
    };
    let parts: Vec<&str> = res.split_whitespace().collect();
    match parts.as_slice() {
        ["-Y", h, "+X", w] => match (h.parse::<u32>(), w.parse::<u32>()) {
            (Ok(h), Ok(w)) if h > 0 && w > 0 => Ok((exposure, w, h)),
            _ => bad("resolution line", format!("`{res}`: expected sizes ≥ 1")),
        },
        _ => bad(
            "resolution line",
            format!("`{res}`: only the standard orientation `-Y H +X W` is read"),
        ),
    }
}

/// One scanline into `row` (flat or new run-length encoding).
fn scanline(r: &mut Bytes<'_>, row: &mut [[u8; 4]]) -> std::result::Result<(), String> {
    let width = row.len();
    let first = r.take4()?;
    let rle =
        (8..0x8000).contains(&width) && first[0] == 2 && first[1] == 2 && first[2] & 0x80 == 0;
    if !rle {
        row[0] = first;
        for p in row.iter_mut().skip(1) {
            *p = r.take4()?;
        }
        return Ok(());
    }
    let declared = usize::from(first[2]) << 8 | usize::from(first[3]);
    if declared != width {
        return Err(format!(
            "run-length scanline declares {declared} pixels, the image has {width}"
        ));
    }
    for channel in 0..4 {
        let mut x = 0;
        while x < width {
            let n = usize::from(r.byte()?);
            let (count, run) = if n > 128 { (n - 128, true) } else { (n, false) };
            if count == 0 {
                return Err(format!("zero-length run at pixel {x}, channel {channel}"));
            }
            if x + count > width {
                return Err(format!(
                    "a run of {count} at pixel {x} overflows the scanline of {width} (channel {channel})"
                ));
            }
            if run {
                let v = r.byte()?;
                row[x..x + count].iter_mut().for_each(|p| p[channel] = v);
            } else {
                for p in &mut row[x..x + count] {
                    p[channel] = r.byte()?;
                }
            }
            x += count;
        }
    }
    Ok(())
}

fn rgbe_to_rgb([r, g, b, e]: [u8; 4], exposure: f32) -> [f32; 3] {
    if e == 0 {
        return [0.0; 3];
    }
    let f = (f32::from(e) - 136.0).exp2() / exposure;
    [r, g, b].map(|c| (f32::from(c) + 0.5) * f)
}

/// Encodes `texels` (`width × height`, top row first) as a run-length
/// encoded Radiance file — the writer the tests and examples use.
pub fn encode(width: u32, height: u32, texels: &[[f32; 3]]) -> Vec<u8> {
    let mut out =
        format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n").into_bytes();
    for row in texels.chunks(width.max(1) as usize) {
        let pixels: Vec<[u8; 4]> = row.iter().map(|&c| rgb_to_rgbe(c)).collect();
        if (8..0x8000).contains(&width) {
            out.extend_from_slice(&[2, 2, (width >> 8) as u8, width as u8]);
            for channel in 0..4 {
                // Literal runs of up to 128 bytes (simple, always valid).
                for chunk in pixels.chunks(128) {
                    out.push(chunk.len() as u8);
                    out.extend(chunk.iter().map(|p| p[channel]));
                }
            }
        } else {
            out.extend(pixels.iter().flatten());
        }
    }
    out
}

fn rgb_to_rgbe(c: [f32; 3]) -> [u8; 4] {
    let m = c[0].max(c[1]).max(c[2]);
    if m.is_nan() || m < 1e-32 {
        return [0; 4];
    }
    // m = f · 2^e with f ∈ [0.5, 1).
    let e = m.log2().floor() as i32 + 1;
    let scale = 256.0 / (e as f32).exp2();
    let q = |x: f32| (x * scale).clamp(0.0, 255.0) as u8;
    [q(c[0]), q(c[1]), q(c[2]), (e + 128).clamp(0, 255) as u8]
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn image(w: u32, h: u32) -> Vec<[f32; 3]> {
        (0..w * h)
            .map(|i| [i as f32 * 0.5 + 0.1, 1000.0 / (1.0 + i as f32), 0.0])
            .collect()
    }

    #[test]
    fn encoded_images_read_back_within_rgbe_precision() {
        for (w, h) in [(16, 3), (5, 2), (300, 2)] {
            let texels = image(w, h);
            let bytes = encode(w, h, &texels);
            let (rw, rh, back) = decode(Path::new("t.hdr"), &bytes).unwrap();
            assert_eq!((rw, rh), (w, h));
            for (a, b) in texels.iter().zip(&back) {
                let m = a[0].max(a[1]).max(a[2]);
                for c in 0..3 {
                    // 8-bit mantissa of the brightest channel: ≤ 1/256 of it.
                    assert!((a[c] - b[c]).abs() <= m / 128.0, "{a:?} {b:?}");
                }
            }
        }
    }

    #[test]
    fn hostile_files_are_errors_naming_file_and_place() {
        let p = Path::new("sky.hdr");
        let good = encode(16, 4, &image(16, 4));
        let err = |bytes: &[u8]| decode(p, bytes).unwrap_err().to_string();
        let truncated = err(&good[..good.len() - 7]);
        assert!(
            truncated.contains("sky.hdr")
                && truncated.contains("scanline 3")
                && truncated.contains("truncated"),
            "{truncated}"
        );
        let huge = err(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2000000 +X 2000000\n");
        assert!(
            huge.contains("sky.hdr") && huge.contains("2000000×2000000"),
            "{huge}"
        );
        let header_end = good.iter().position(|&b| b == b'+').unwrap() + 6;
        let mut overflow = good.clone();
        overflow[header_end + 4] = 128 + 100; // a run of 100 in a scanline of 16
        let e = err(&overflow);
        assert!(e.contains("scanline 0") && e.contains("overflows"), "{e}");
        let mut zero = good.clone();
        zero[header_end + 4] = 0;
        assert!(err(&zero).contains("zero-length"));
        assert!(err(b"P6\n1 1\n255\n").contains("#?RADIANCE"));
        assert!(err(b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n").contains("xyze"));
        assert!(err(b"#?RADIANCE\n\n+Y 1 +X 1\n").contains("orientation"));
        assert!(err(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n").contains("empty line"));
    }
}
