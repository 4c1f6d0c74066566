//! Source files and byte spans. Every AST node and every diagnostic carries a
//! [`Span`] into the [`SourceFile`] it came from.

use serde::{Deserialize, Serialize};

/// A half-open byte range `start..end` into a source file's text.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Span {
        Span { start, end }
    }
    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

/// A 1-based line and column (columns count characters, not bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct LineCol {
    pub line: usize,
    pub column: usize,
}

/// Where each line of `text` starts: after `\n`, `\r\n` or a lone `\r`
/// (the grammar's NEWLINE, and the three line ends the LSP counts), so a
/// file saved with classic Mac line ends has as many lines to the
/// diagnostics and the editor as to the parser.
pub fn line_starts(text: &str) -> Vec<usize> {
    let b = text.as_bytes();
    let mut starts = vec![0];
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' || (c == b'\r' && b.get(i + 1) != Some(&b'\n')) {
            starts.push(i + 1);
        }
    }
    starts
}

/// One `.task` file: its path as given by the user and its full text.
#[derive(Clone, Debug)]
pub struct SourceFile {
    pub path: String,
    pub text: String,
    line_starts: Vec<usize>,
    /// The offset of the first byte that was not UTF-8, when the file was read
    /// from bytes that are not (the text is then a lossy copy, for display).
    not_utf8: Option<usize>,
}

impl SourceFile {
    pub fn new(path: impl Into<String>, text: impl Into<String>) -> SourceFile {
        let text = text.into();
        let line_starts = line_starts(&text);
        SourceFile {
            path: path.into(),
            text,
            line_starts,
            not_utf8: None,
        }
    }

    /// A file from bytes: bytes that are not UTF-8 are kept lossily for display,
    /// and the parser reports where they start (TF0001).
    pub fn from_bytes(path: impl Into<String>, bytes: &[u8]) -> SourceFile {
        match std::str::from_utf8(bytes) {
            Ok(text) => SourceFile::new(path, text),
            Err(e) => SourceFile {
                not_utf8: Some(e.valid_up_to()),
                ..SourceFile::new(path, String::from_utf8_lossy(bytes).into_owned())
            },
        }
    }

    /// Where the bytes stopped being UTF-8, for a file read from bytes.
    pub fn not_utf8(&self) -> Option<usize> {
        self.not_utf8
    }

    /// Line and column of a byte offset (clamped to the text, snapped to a char boundary).
    pub fn line_col(&self, offset: usize) -> LineCol {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.line_starts.partition_point(|&s| s <= offset) - 1;
        let column = self.text[self.line_starts[line]..offset].chars().count() + 1;
        LineCol {
            line: line + 1,
            column,
        }
    }

    /// The text a span covers (empty if the span is out of range).
    pub fn slice(&self, span: Span) -> &str {
        self.text.get(span.start..span.end).unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_chars_from_one() {
        let f = SourceFile::new("a.task", "ab\nµc\n");
        assert_eq!(f.line_col(0), LineCol { line: 1, column: 1 });
        assert_eq!(f.line_col(3), LineCol { line: 2, column: 1 });
        // `c` follows the two-byte `µ`: byte 5, column 2
        assert_eq!(f.line_col(5), LineCol { line: 2, column: 2 });
        // inside the multi-byte char snaps back
        assert_eq!(f.line_col(4), LineCol { line: 2, column: 1 });
        assert_eq!(f.line_col(999).line, 3);
    }

    #[test]
    fn a_lone_cr_ends_a_line_as_lf_and_crlf_do() {
        assert_eq!(line_starts("a\rb\r\nc\nd"), vec![0, 2, 5, 7]);
        let f = SourceFile::new("a.task", "ab\rcd\re");
        assert_eq!(f.line_col(4), LineCol { line: 2, column: 2 });
        assert_eq!(f.line_col(6), LineCol { line: 3, column: 1 });
    }
}
