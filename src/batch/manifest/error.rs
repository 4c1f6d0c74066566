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

/// The byte span of a YAML position (its offset, or its line and column).
fn span_of(pos: Pos, file: &SourceFile) -> Span {
    let start = pos.offset.unwrap_or_else(|| {
        let line_start: usize = file
            .text
            .split_inclusive('\n')
            .take(pos.line.saturating_sub(1))
            .map(str::len)
            .sum();
        line_start + pos.column.saturating_sub(1)
    });
    let start = start.min(file.text.len());
    // a value's span ends at the end of its text on that line
    let len = if pos.len > 0 {
        pos.len
    } else {
        file.text[start..]
            .find('\n')
            .unwrap_or(file.text.len() - start)
    };
    Span::new(start, (start + len.max(1)).min(file.text.len()))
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
