//! The one buffer every stage reads through: the file, or its gzip stream
//! decompressed into the same fixed buffer, so that memory does not grow with
//! the file and no line becomes a `String`. Header lines are cut from it here
//! too, because they share its refill logic.

use std::io::{self, Read};

/// The read buffer, and so the longest ASCII line.
pub(super) const BUFFER_BYTES: usize = 1 << 18;
/// Longest header line accepted.
pub(super) const MAX_HEADER_LINE: usize = 4096;

/// A byte source with one reusable buffer: the file, or its decompressed stream.
pub(super) struct Source {
    inner: Box<dyn Read>,
    pub(super) buf: Box<[u8]>,
    pub(super) pos: usize,
    pub(super) end: usize,
    pub(super) eof: bool,
}

impl Source {
    pub(super) fn new(inner: Box<dyn Read>) -> Source {
        Source {
            inner,
            buf: vec![0; BUFFER_BYTES].into_boxed_slice(),
            pos: 0,
            end: 0,
            eof: false,
        }
    }

    pub(super) fn available(&self) -> usize {
        self.end - self.pos
    }

    /// Moves the unread bytes to the front and reads more after them.
    /// Returns false when no byte was added (end of input).
    pub(super) fn refill(&mut self) -> io::Result<bool> {
        if self.pos > 0 {
            self.buf.copy_within(self.pos..self.end, 0);
            self.end -= self.pos;
            self.pos = 0;
        }
        if self.eof || self.end == self.buf.len() {
            return Ok(false);
        }
        loop {
            match self.inner.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(false);
                }
                Ok(n) => {
                    self.end += n;
                    return Ok(true);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// Makes at least `n` (≤ the buffer size) bytes available; false at end of input.
    pub(super) fn ensure(&mut self, n: usize) -> io::Result<bool> {
        while self.available() < n {
            if !self.refill()? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The next header line.
    pub(super) fn header_line(&mut self) -> io::Result<HeaderLine<'_>> {
        let mut searched = 0;
        loop {
            let unread = &self.buf[self.pos + searched..self.end];
            if let Some(i) = unread.iter().position(|&b| b == b'\n') {
                let start = self.pos;
                let stop = self.pos + searched + i;
                self.pos = stop + 1;
                let taken = (stop + 1 - start) as u64;
                return Ok(HeaderLine::Line(trim_cr(&self.buf[start..stop]), taken));
            }
            searched = self.available();
            if searched > MAX_HEADER_LINE {
                return Ok(HeaderLine::TooLong);
            }
            if !self.refill()? {
                if self.available() == 0 {
                    return Ok(HeaderLine::End);
                }
                let start = self.pos;
                self.pos = self.end;
                let taken = (self.end - start) as u64;
                return Ok(HeaderLine::Line(trim_cr(&self.buf[start..self.end]), taken));
            }
        }
    }
}

/// What [`Source::header_line`] found.
pub(super) enum HeaderLine<'a> {
    /// A line without its `\n` (or `\r\n`), and the bytes it took.
    Line(&'a [u8], u64),
    /// No `\n` within [`MAX_HEADER_LINE`] bytes.
    TooLong,
    /// The end of input.
    End,
}

fn trim_cr(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}
