//! Byte offsets ↔ LSP positions, in the encoding the client and server
//! agreed on: UTF-16 code units by default (the protocol's), UTF-8 bytes
//! when the client offers them (`line-index` does the mapping).

use crate::source::Span;
use line_index::{LineCol, LineIndex, TextSize, WideEncoding, WideLineCol};
use lsp_types::{Position, Range};

pub(crate) struct Lines {
    index: LineIndex,
    /// Where each line's text ends (before its `\r\n` or `\n`).
    ends: Vec<usize>,
    /// Where characters start: an offset is moved back to one, so that a
    /// position inside a character (a client's UTF-8 column in the middle
    /// of `µ`) never splits it.
    boundaries: Vec<bool>,
    /// None: positions count UTF-8 bytes.
    wide: Option<WideEncoding>,
    len: usize,
}

impl Lines {
    pub(crate) fn new(text: &str, utf8: bool) -> Lines {
        let mut ends = Vec::new();
        let mut at = 0;
        for l in text.split_inclusive('\n') {
            ends.push(at + l.trim_end_matches(['\n', '\r']).len());
            at += l.len();
        }
        if text.is_empty() || text.ends_with('\n') {
            ends.push(text.len());
        }
        let mut boundaries = vec![false; text.len() + 1];
        for (i, _) in text.char_indices() {
            boundaries[i] = true;
        }
        boundaries[text.len()] = true;
        Lines {
            index: LineIndex::new(text),
            ends,
            boundaries,
            wide: if utf8 {
                None
            } else {
                Some(WideEncoding::Utf16)
            },
            len: text.len(),
        }
    }

    pub(crate) fn position(&self, offset: usize) -> Position {
        let offset = offset.min(self.len);
        let lc = self.index.line_col(TextSize::from(offset as u32));
        match self.wide {
            None => Position::new(lc.line, lc.col),
            Some(w) => {
                let wl = self.index.to_wide(w, lc).unwrap_or(WideLineCol {
                    line: lc.line,
                    col: lc.col,
                });
                Position::new(wl.line, wl.col)
            }
        }
    }

    pub(crate) fn range(&self, span: Span) -> Range {
        Range::new(self.position(span.start), self.position(span.end))
    }

    /// The byte offset of a position (clamped to the line's end, as the
    /// protocol asks of a column past it).
    pub(crate) fn offset(&self, p: Position) -> usize {
        let lc = match self.wide {
            None => Some(LineCol {
                line: p.line,
                col: p.character,
            }),
            Some(w) => self.index.to_utf8(
                w,
                WideLineCol {
                    line: p.line,
                    col: p.character,
                },
            ),
        };
        let line_end = |line: u32| self.ends.get(line as usize).copied().unwrap_or(self.len);
        let mut at = match lc.and_then(|lc| self.index.offset(lc)) {
            Some(o) => usize::from(o).min(line_end(p.line)),
            None => line_end(p.line),
        }
        .min(self.len);
        while !self.boundaries[at] {
            at -= 1;
        }
        at
    }

    /// The length of `text` in the agreed encoding's units.
    pub(crate) fn measure(&self, text: &str) -> u32 {
        match self.wide {
            None => text.len() as u32,
            Some(w) => w.measure(text) as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_counts_code_units_and_utf8_bytes() {
        // `µ` is 2 bytes and 1 UTF-16 unit; `𝑥` (U+1D465) 4 bytes and 2 units:
        // `b` is at UTF-16 column 8 and byte 11
        let text = "a µm 𝑥 b\nnext";
        let b = text.find(" b").unwrap() + 1;
        let u16 = Lines::new(text, false);
        assert_eq!(u16.position(b), Position::new(0, 8));
        assert_eq!(u16.offset(Position::new(0, 8)), b);
        let u8 = Lines::new(text, true);
        assert_eq!(b, 11);
        assert_eq!(u8.position(b), Position::new(0, 11));
        assert_eq!(u8.offset(Position::new(1, 2)), text.find("xt").unwrap());
        // a UTF-8 column inside `µ` is moved to its start
        let mu = text.find('µ').unwrap();
        assert_eq!(u8.offset(Position::new(0, mu as u32 + 1)), mu);
        // a column past the line's end is the line's end
        assert_eq!(u16.offset(Position::new(1, 99)), text.len());
        assert_eq!(u16.offset(Position::new(0, 99)), text.find('\n').unwrap());
    }
}
