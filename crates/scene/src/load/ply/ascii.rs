//! The ASCII body format: a byte tokenizer over the shared buffer, one line
//! per element, with its own integer and float parsers (scans are often
//! ASCII and tens of millions of lines long, so no value becomes a `String`).

use std::io;

use super::body::{Decode, Fail, Read1};
use super::header::Scalar;
use super::source::{BUFFER_BYTES, Source};

/// Longest ASCII value accepted.
const MAX_TOKEN_BYTES: usize = 256;

fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

fn is_space(b: u8) -> bool {
    is_blank(b) || b == b'\n'
}

/// The ASCII format, one line at a time: [`Decode::begin`] makes the whole
/// line of an element available in the buffer (so values never straddle a
/// refill), and values are scanned within it.
pub(super) struct Ascii<'a> {
    src: &'a mut Source,
    /// End of the current line in `src.buf` (its `\n`, or the end of input).
    line_end: usize,
}

impl<'a> Ascii<'a> {
    pub(super) fn new(src: &'a mut Source) -> Ascii<'a> {
        Ascii { src, line_end: 0 }
    }

    /// Skips whitespace, newlines included; false at end of input.
    fn skip_space(&mut self) -> io::Result<bool> {
        loop {
            let buf = &self.src.buf[..self.src.end];
            let mut p = self.src.pos;
            while p < buf.len() && is_space(buf[p]) {
                p += 1;
            }
            self.src.pos = p;
            if p < self.src.end {
                return Ok(true);
            }
            if !self.src.refill()? {
                return Ok(false);
            }
        }
    }

    /// Skips blanks on the current line.
    #[inline]
    fn skip_blanks(&mut self) {
        let line = &self.src.buf[..self.line_end];
        let mut p = self.src.pos;
        while p < line.len() && is_blank(line[p]) {
            p += 1;
        }
        self.src.pos = p;
    }

    /// The next value on the current line, as a range of the buffer.
    #[inline]
    fn token(&mut self) -> Read1<(usize, usize)> {
        self.skip_blanks();
        let start = self.src.pos;
        if start >= self.line_end {
            return Err(if self.line_end == self.src.end && self.src.eof {
                Fail::Eof
            } else {
                Fail::EndOfLine
            });
        }
        let line = &self.src.buf[..self.line_end];
        let mut p = start;
        while p < line.len() && !is_blank(line[p]) {
            p += 1;
        }
        if p - start > MAX_TOKEN_BYTES {
            return Err(Fail::Bad(format!(
                "a value longer than {MAX_TOKEN_BYTES} bytes"
            )));
        }
        self.src.pos = p;
        Ok((start, p))
    }
}

fn show(token: &[u8]) -> String {
    token.escape_ascii().to_string()
}

/// Parses a decimal integer with optional sign; `None` on anything else or overflow.
fn parse_int(t: &[u8]) -> Option<i64> {
    let (neg, digits) = match t.first() {
        Some(b'-') => (true, &t[1..]),
        Some(b'+') => (false, &t[1..]),
        _ => (false, t),
    };
    if digits.is_empty() {
        return None;
    }
    let mut v: i64 = 0;
    for &b in digits {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        v = v.checked_mul(10)?.checked_add(i64::from(d))?;
    }
    Some(if neg { -v } else { v })
}

/// Where `\n` is in `bytes`.
#[inline]
fn find_newline(bytes: &[u8]) -> Option<usize> {
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'\n' {
            return Some(i);
        }
        i += 1;
    }
    None
}

/// Parses a decimal number. Plain decimals of up to 19 significant digits
/// whose value is an exact f64 times a power of ten up to 10²² — what scanners
/// write — take Clinger's fast path (one correctly rounded multiply or divide
/// of exact operands); everything else goes to the standard library.
#[inline]
fn parse_float(t: &[u8]) -> Option<f64> {
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let (neg, mut i) = match t.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    let mut mantissa: u64 = 0;
    let mut digits = 0;
    let mut scale = 0usize;
    let mut seen_dot = false;
    while i < t.len() {
        let b = t[i];
        if b.is_ascii_digit() {
            if digits == 19 {
                return parse_float_slow(t);
            }
            mantissa = mantissa * 10 + u64::from(b - b'0');
            if mantissa != 0 {
                digits += 1;
            }
            if seen_dot {
                scale += 1;
            }
        } else if b == b'.' && !seen_dot {
            seen_dot = true;
        } else {
            return parse_float_slow(t);
        }
        i += 1;
    }
    let has_digit = t.len() > usize::from(neg || t.first() == Some(&b'+')) + usize::from(seen_dot);
    if !has_digit || mantissa >= 1 << 53 || scale > 22 {
        return parse_float_slow(t);
    }
    let v = mantissa as f64 / POW10[scale];
    Some(if neg { -v } else { v })
}

fn parse_float_slow(t: &[u8]) -> Option<f64> {
    std::str::from_utf8(t).ok()?.parse::<f64>().ok()
}

impl Decode for Ascii<'_> {
    fn begin(&mut self) -> Read1<()> {
        if !self.skip_space()? {
            return Err(Fail::Eof);
        }
        let mut searched = 0;
        loop {
            let from = self.src.pos + searched;
            if let Some(i) = find_newline(&self.src.buf[from..self.src.end]) {
                self.line_end = from + i;
                return Ok(());
            }
            searched = self.src.available();
            if !self.src.refill()? {
                if !self.src.eof {
                    return Err(Fail::Bad(format!(
                        "a line longer than {BUFFER_BYTES} bytes"
                    )));
                }
                self.line_end = self.src.end;
                return Ok(());
            }
        }
    }

    fn end(&mut self) -> Read1<()> {
        self.skip_blanks();
        if self.src.pos < self.line_end {
            let (s, e) = self.token()?;
            return Err(Fail::Bad(format!(
                "more values on the line than the header declares (`{}` after the last property)",
                show(&self.src.buf[s..e])
            )));
        }
        // Past the `\n` (or at the end of input).
        self.src.pos = (self.line_end + 1).min(self.src.end);
        Ok(())
    }

    fn float(&mut self, _: Scalar) -> Read1<f64> {
        let (s, e) = self.token()?;
        let t = &self.src.buf[s..e];
        parse_float(t).ok_or_else(|| Fail::Bad(format!("`{}` is not a number", show(t))))
    }

    fn int(&mut self, _: Scalar) -> Read1<i64> {
        let (s, e) = self.token()?;
        let t = &self.src.buf[s..e];
        if let Some(v) = parse_int(t) {
            return Ok(v);
        }
        // Some writers print integers as `3.0`.
        match parse_float(t) {
            Some(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(f as i64),
            _ => Err(Fail::Bad(format!("`{}` is not an integer", show(t)))),
        }
    }

    fn skip(&mut self, _: Scalar, n: u64) -> Read1<()> {
        for _ in 0..n {
            self.token()?;
        }
        Ok(())
    }

    fn trailing(&mut self) -> Read1<bool> {
        Ok(self.skip_space()?)
    }
}
