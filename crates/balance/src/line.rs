//! Splitting a byte stream into lines: LF ends a line (a CR before it is dropped with it), a line
//! longer than any balance sends is cut off and reported, and a partial first line (bytes that
//! were already on the wire when tintlab started listening) is dropped until the first line end.

use std::io::BufRead;

use crate::protocol::{Frame, FrameError, ProtocolKind};

/// Longest line kept; balances send at most a few dozen characters.
pub const MAX_LINE: usize = 256;

/// One complete line, or an overlong run of bytes that was cut off.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Line {
    Complete(Vec<u8>),
    Overlong(Vec<u8>),
}

/// Accumulates received bytes into lines.
#[derive(Debug, Clone)]
pub struct LineReader {
    buf: Vec<u8>,
    /// False until a line end has been seen: bytes before it belong to a line whose start was
    /// missed.
    synced: bool,
    overlong: bool,
}

impl LineReader {
    /// `synced = true` when the stream is known to start at a line boundary (after a flush and a
    /// quiet period); `false` drops everything up to the first line end.
    pub fn new(synced: bool) -> Self {
        LineReader {
            buf: Vec::new(),
            synced,
            overlong: false,
        }
    }

    /// Whether bytes of an unfinished line are waiting.
    pub fn has_partial(&self) -> bool {
        !self.buf.is_empty()
    }

    /// Forget buffered bytes; with `synced = false` also drop the next partial line.
    pub fn reset(&mut self, synced: bool) {
        self.buf.clear();
        self.synced = synced;
        self.overlong = false;
    }

    /// Add received bytes; complete lines are appended to `out` (without CR LF).
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Line>) {
        for &b in bytes {
            if b == b'\n' {
                let mut line = std::mem::take(&mut self.buf);
                if line.last() == Some(&b'\r') {
                    line.pop();
                }
                if !self.synced {
                    self.synced = true;
                } else if self.overlong {
                    out.push(Line::Overlong(line));
                } else {
                    out.push(Line::Complete(line));
                }
                self.overlong = false;
            } else if self.buf.len() < MAX_LINE {
                self.buf.push(b);
            } else {
                self.overlong = true;
            }
        }
    }
}

/// A line as received and what the parser made of it.
pub type ParsedLine = (Vec<u8>, Result<Frame, FrameError>);

/// Parse every line of a stream with `protocol`: the pure path the fixture tests and the fuzz
/// targets use. With `drop_first_partial`, the bytes up to the first line end are skipped.
pub fn parse_stream<R: BufRead>(
    protocol: ProtocolKind,
    mut reader: R,
    drop_first_partial: bool,
) -> std::io::Result<Vec<ParsedLine>> {
    let mut lines = LineReader::new(!drop_first_partial);
    let mut out = Vec::new();
    let mut got = Vec::new();
    loop {
        let chunk = reader.fill_buf()?;
        if chunk.is_empty() {
            break;
        }
        let n = chunk.len();
        lines.push(chunk, &mut got);
        reader.consume(n);
        for line in got.drain(..) {
            match line {
                Line::Complete(l) => {
                    let f = protocol.parse_line(&l);
                    out.push((l, f));
                }
                Line::Overlong(l) => out.push((l, Err(FrameError::new("line too long")))),
            }
        }
    }
    Ok(out)
}
