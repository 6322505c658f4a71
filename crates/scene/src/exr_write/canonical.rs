//! Byte-for-byte reproducible EXR files: the header's custom attributes in
//! a fixed order.
//!
//! The `exr` crate keeps a layer's custom attributes (ivg's `ivg*` header
//! fields) in a `std::collections::HashMap`, whose iteration order is
//! seeded at random per map, and writes them in that order. The same grid
//! written twice — in one process or in two, on one machine or after a
//! sharded bake's merge on another — would then differ in its header bytes
//! although every value is equal. Everything else the writer emits is in a
//! fixed order (core attributes in code order, channels sorted, chunks in
//! increasing line order, deterministic ZIP).
//!
//! A single-part EXR file is
//!
//! ```text
//! magic (4 bytes) · version and flags (4 bytes)
//! attribute* · 0x00                 attribute = name 0x00 · type 0x00 · size (i32 LE) · value[size]
//! offset table (u64 per chunk, absolute file offsets) · chunks
//! ```
//!
//! [`sort_custom_attributes`] rewrites the attribute run as the non-`ivg`
//! attributes in their written order followed by the `ivg` ones sorted by
//! name. The run keeps its length, so the offset table stays valid and the
//! file reads back to the same image; EXR readers look attributes up by
//! name, not position.

/// The prefix of ivg's own header attributes.
const CUSTOM_PREFIX: &[u8] = b"ivg";

/// One attribute's name and its byte range (name through value) in the file.
struct Span {
    name: Vec<u8>,
    range: std::ops::Range<usize>,
}

/// Puts the `ivg*` attributes of the single-part EXR file in `bytes` in
/// name order (see the module doc). Returns `false`, changing nothing, when
/// the header cannot be parsed as one part.
pub fn sort_custom_attributes(bytes: &mut [u8]) -> bool {
    let Some((spans, end)) = attribute_spans(bytes) else {
        return false;
    };
    let start = spans.first().map_or(end, |s| s.range.start);
    let (mut custom, plain): (Vec<&Span>, Vec<&Span>) = spans
        .iter()
        .partition(|s| s.name.starts_with(CUSTOM_PREFIX));
    custom.sort_by(|a, b| a.name.cmp(&b.name));
    let mut run = Vec::with_capacity(end - start);
    for s in plain.iter().chain(&custom) {
        run.extend_from_slice(&bytes[s.range.clone()]);
    }
    debug_assert_eq!(run.len(), end - start);
    bytes[start..end].copy_from_slice(&run);
    true
}

/// The attributes of a single-part header and the offset of its closing
/// zero byte; `None` for a multi-part file or a malformed header.
fn attribute_spans(bytes: &[u8]) -> Option<(Vec<Span>, usize)> {
    const MULTIPART: u32 = 1 << 12;
    if bytes.get(..4)? != [0x76, 0x2f, 0x31, 0x01] {
        return None;
    }
    let flags = u32::from_le_bytes(bytes.get(4..8)?.try_into().ok()?);
    if flags & MULTIPART != 0 {
        return None;
    }
    let mut at = 8;
    let mut spans = Vec::new();
    while *bytes.get(at)? != 0 {
        let start = at;
        let name_end = at + bytes.get(at..)?.iter().position(|&b| b == 0)?;
        let type_end = name_end + 1 + bytes.get(name_end + 1..)?.iter().position(|&b| b == 0)?;
        let size_at = type_end + 1;
        let size = i32::from_le_bytes(bytes.get(size_at..size_at + 4)?.try_into().ok()?);
        let end = size_at + 4 + usize::try_from(size).ok()?;
        if end > bytes.len() {
            return None;
        }
        spans.push(Span {
            name: bytes[start..name_end].to_vec(),
            range: start..end,
        });
        at = end;
    }
    Some((spans, at))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn attribute(name: &str, value: &[u8]) -> Vec<u8> {
        let mut a = Vec::new();
        a.extend_from_slice(name.as_bytes());
        a.push(0);
        a.extend_from_slice(b"string\0");
        a.extend_from_slice(&(value.len() as i32).to_le_bytes());
        a.extend_from_slice(value);
        a
    }

    fn file(attributes: &[(&str, &[u8])]) -> Vec<u8> {
        let mut f = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
        for (n, v) in attributes {
            f.extend(attribute(n, v));
        }
        f.push(0);
        f.extend_from_slice(&[9, 9, 9, 9]); // stands for the offset table and chunks
        f
    }

    #[test]
    fn custom_attributes_end_sorted_and_the_rest_is_untouched() {
        let mut a = file(&[
            ("channels", b"c"),
            ("ivgZeta", b"zz"),
            ("compression", b"x"),
            ("ivgAlpha", b"a"),
        ]);
        let b = file(&[
            ("channels", b"c"),
            ("compression", b"x"),
            ("ivgAlpha", b"a"),
            ("ivgZeta", b"zz"),
        ]);
        assert_ne!(a, b);
        assert!(sort_custom_attributes(&mut a));
        assert_eq!(a, b);
        // Already canonical: unchanged.
        let mut c = b.clone();
        assert!(sort_custom_attributes(&mut c));
        assert_eq!(c, b);
    }

    #[test]
    fn malformed_or_multipart_headers_are_left_alone() {
        let good = file(&[("ivgB", b"1"), ("ivgA", b"2")]);
        let mut truncated = good[..good.len() - 12].to_vec();
        let before = truncated.clone();
        assert!(!sort_custom_attributes(&mut truncated));
        assert_eq!(truncated, before);
        let mut multipart = good.clone();
        multipart[5] |= 0x10;
        let before = multipart.clone();
        assert!(!sort_custom_attributes(&mut multipart));
        assert_eq!(multipart, before);
        let mut not_exr = b"PNG not an exr".to_vec();
        assert!(!sort_custom_attributes(&mut not_exr));
    }
}
