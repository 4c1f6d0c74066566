//! Manifest errors: what, where (a span of the manifest text, from a YAML
//! position), a label and a help line; rendered by the diagnostics renderer.

use crate::diagnostic::{self, Severity};
use crate::source::{SourceFile, Span};
use crate::yaml::Pos;

/// A manifest error: what, where (a span of the manifest text), and a help line.
#[derive(Clone, Debug, PartialEq)]
pub struct ManifestError {
    pub message: String,
    pub span: Option<Span>,
    pub label: Option<String>,
    pub help: Option<String>,
}

impl ManifestError {
    pub(super) fn at(pos: Pos, file: &SourceFile, message: impl Into<String>) -> ManifestError {
        ManifestError {
            message: message.into(),
            span: Some(span_of(pos, file)),
            label: None,
            help: None,
        }
    }
    pub(super) fn label(mut self, l: impl Into<String>) -> Self {
        self.label = Some(l.into());
        self
    }
    pub(super) fn help(mut self, h: impl Into<String>) -> Self {
        self.help = Some(h.into());
        self
    }
}

/// The byte span of a YAML position (its byte offset, or its line and
/// column). The parser's column counts characters, not bytes, so the
/// fallback walks the line's characters; every end is moved back onto a
/// character boundary, so no position the parser reports can split a
/// multi-byte character or fall outside the file.
fn span_of(pos: Pos, file: &SourceFile) -> Span {
    let text = file.text.as_str();
    let start = pos.offset.unwrap_or_else(|| {
        let line_start: usize = text
            .split_inclusive('\n')
            .take(pos.line.saturating_sub(1))
            .map(str::len)
            .sum();
        let line = text[line_start.min(text.len())..]
            .split('\n')
            .next()
            .unwrap_or("");
        let in_line: usize = line
            .chars()
            .take(pos.column.saturating_sub(1))
            .map(char::len_utf8)
            .sum();
        line_start + in_line
    });
    let start = char_floor(text, start);
    // a value's span ends at the end of its text on that line
    let len = if pos.len > 0 {
        pos.len
    } else {
        text[start..].find('\n').unwrap_or(text.len() - start)
    };
    let end = char_floor(text, start.saturating_add(len.max(1)));
    let end = if end <= start {
        // one whole character (or the end of the file)
        text[start..]
            .chars()
            .next()
            .map_or(start, |c| start + c.len_utf8())
    } else {
        end
    };
    Span::new(start, end)
}

/// The largest character boundary of `text` at or before `i` (clamped to
/// its length).
fn char_floor(text: &str, i: usize) -> usize {
    let mut i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Render a manifest error rustc-style.
pub fn render(file: &SourceFile, e: &ManifestError, color: bool) -> String {
    diagnostic::render_view(
        file,
        &diagnostic::View {
            severity: Severity::Error,
            code: None,
            message: &e.message,
            span: e.span,
            primary: e.label.as_deref(),
            labels: &[],
            help: e.help.as_deref(),
        },
        color,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pos(line: usize, column: usize, offset: Option<usize>, len: usize) -> Pos {
        Pos {
            line,
            column,
            offset,
            len,
        }
    }

    /// The parser's column counts characters: after five two-byte `é` the
    /// value `bogus` starts at character column 20 but byte 26 of the line
    /// (a byte count pointed 5 columns early and could split a character).
    #[test]
    fn a_column_after_non_ascii_text_counts_characters() {
        let text = "cases:\n  - {l: \"ééééé\", expect: bogus}\n";
        let file = SourceFile::new("m.yaml", text);
        let line = "  - {l: \"ééééé\", expect: bogus}";
        let column = line.chars().position(|c| c == 'b').unwrap() + 1;
        let s = span_of(pos(2, column, None, 5), &file);
        assert_eq!(&text[s.start..s.end], "bogus");
    }

    /// No reported position, however wrong, panics or leaves the file: an
    /// offset inside a multi-byte character, a length past the end, a line
    /// or column past the end.
    #[test]
    fn impossible_positions_are_clamped_onto_character_boundaries() {
        let text = "a: é€\n";
        let file = SourceFile::new("m.yaml", text);
        for p in [
            pos(1, 1, Some(4), 0),
            pos(1, 1, Some(4), 1),
            pos(1, 1, Some(3), 100),
            pos(1, 1, Some(1000), 3),
            pos(9, 9, None, 0),
            pos(1, 5, None, 2),
            pos(0, 0, None, 0),
        ] {
            let s = span_of(p, &file);
            assert!(s.start <= s.end && s.end <= text.len(), "{p:?} -> {s:?}");
            assert!(text.is_char_boundary(s.start) && text.is_char_boundary(s.end));
        }
    }
}
