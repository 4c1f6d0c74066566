//! Byte offsets ↔ LSP positions, in the encoding the client and server
//! agreed on: UTF-16 code units by default (the protocol's), UTF-8 bytes
//! when the client offers them. Lines end at `\n`, `\r\n` or a lone `\r`,
//! the three the protocol names ([`crate::source::line_starts`]).

use crate::source::Span;
use lsp_types::{Position, Range};

pub(crate) struct Lines {
    text: String,
    /// Where each line starts, and where its text ends (before its line end).
    starts: Vec<usize>,
    ends: Vec<usize>,
    /// Positions count UTF-8 bytes (else UTF-16 code units).
    utf8: bool,
}

impl Lines {
    pub(crate) fn new(text: &str, utf8: bool) -> Lines {
        let starts = crate::source::line_starts(text);
        let ends = starts
            .iter()
            .enumerate()
            .map(|(k, &s)| {
                let next = starts.get(k + 1).copied().unwrap_or(text.len());
                s + text[s..next].trim_end_matches(['\n', '\r']).len()
            })
            .collect();
        Lines {
            text: text.to_string(),
            starts,
            ends,
            utf8,
        }
    }

    /// A byte offset moved back to a character's start (never splitting `µ`).
    fn boundary(&self, mut at: usize) -> usize {
        at = at.min(self.text.len());
        while !self.text.is_char_boundary(at) {
            at -= 1;
        }
        at
    }

    pub(crate) fn position(&self, offset: usize) -> Position {
        let offset = self.boundary(offset);
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let col = self.measure(&self.text[self.starts[line]..offset]);
        Position::new(line as u32, col)
    }

    pub(crate) fn range(&self, span: Span) -> Range {
        Range::new(self.position(span.start), self.position(span.end))
    }

    /// The byte offset of a position (clamped to the line's end, as the
    /// protocol asks of a column past it; a line past the last is the end).
    pub(crate) fn offset(&self, p: Position) -> usize {
        let Some(&start) = self.starts.get(p.line as usize) else {
            return self.text.len();
        };
        let end = self.ends[p.line as usize];
        let want = p.character as usize;
        if self.utf8 {
            return self.boundary((start + want).min(end));
        }
        let mut units = 0;
        for (i, c) in self.text[start..end].char_indices() {
            if units >= want {
                return start + i;
            }
            units += c.len_utf16();
            if units > want {
                // inside a surrogate pair: the character's start
                return start + i;
            }
        }
        end
    }

    /// The length of `text` in the agreed encoding's units.
    pub(crate) fn measure(&self, text: &str) -> u32 {
        if self.utf8 {
            text.len() as u32
        } else {
            text.encode_utf16().count() as u32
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

    #[test]
    fn a_lone_cr_ends_a_line() {
        let text = "task a {\r  plant x\r\n}\rend";
        let l = Lines::new(text, false);
        let p = text.find("plant").unwrap();
        assert_eq!(l.position(p), Position::new(1, 2));
        assert_eq!(l.offset(Position::new(1, 2)), p);
        assert_eq!(l.position(text.find("end").unwrap()), Position::new(3, 0));
        // the end of line 1 is before its `\r\n`
        assert_eq!(l.offset(Position::new(1, 99)), text.find("\r\n").unwrap());
        assert_eq!(l.offset(Position::new(9, 0)), text.len());
    }
}
