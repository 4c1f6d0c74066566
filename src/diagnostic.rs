//! Diagnostics are data: a stable code, a severity, a message, a primary span,
//! labelled secondary spans and a `help` line. Rendering (rustc-style text or
//! JSON) is separate, so the CLI is the only place that prints.

use crate::model::text::escape_controls;
use crate::rules::Code;
pub use crate::rules::Severity;
use crate::source::{SourceFile, Span};
use annotate_snippets::{AnnotationKind, Group, Level, Renderer, Snippet};
use serde::Serialize;

#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    pub span: Span,
    pub text: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    pub message: String,
    pub span: Span,
    /// Text under the primary caret (optional).
    pub primary_label: Option<String>,
    pub labels: Vec<Label>,
    pub help: Option<String>,
    /// The text that replaces the primary span to fix it (a did-you-mean's
    /// suggestion, named in `help`): an editor's quick fix.
    pub replacement: Option<String>,
}

impl Diagnostic {
    /// A diagnostic with the rule's default severity.
    pub fn new(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: code.rule().severity,
            message: message.into(),
            span,
            primary_label: None,
            labels: Vec::new(),
            // every diagnostic says what to do; specific help replaces this pointer
            help: Some(format!(
                "`taskframe explain {}` describes the rule with a wrong and a right example",
                code.0
            )),
            replacement: None,
        }
    }
    pub fn primary(mut self, text: impl Into<String>) -> Self {
        self.primary_label = Some(text.into());
        self
    }
    pub fn label(mut self, span: Span, text: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            text: text.into(),
        });
        self
    }
    pub fn help(mut self, text: impl Into<String>) -> Self {
        self.help = Some(text.into());
        self
    }
    /// The text that replaces the primary span (see [`Diagnostic::replacement`]).
    pub fn replace_with(mut self, text: impl Into<String>) -> Self {
        self.replacement = Some(text.into());
        self
    }
    /// Help "did you mean `X`?", X the closest of `candidates` to `word`
    /// (and the replacement of the primary span); `otherwise()` as the help
    /// when none is close.
    pub fn did_you_mean<'a>(
        self,
        word: &str,
        candidates: impl IntoIterator<Item = &'a str>,
        otherwise: impl FnOnce() -> String,
    ) -> Self {
        match crate::model::text::suggest(word, candidates) {
            Some(s) => self.help(format!("did you mean `{s}`?")).replace_with(s),
            None => self.help(otherwise()),
        }
    }
    /// The same finding at another severity (an export's refusal made a
    /// warning by the option that accepts the difference).
    pub fn with_severity(mut self, severity: Severity) -> Self {
        self.severity = severity;
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// An error that makes the task ill-formed, as opposed to one that
    /// predicts a failing run ([`crate::rules::PREDICTIVE`]): only these stop
    /// `run` and `batch` from simulating.
    pub fn is_structural(&self) -> bool {
        self.is_error() && !crate::rules::PREDICTIVE.contains(&self.code)
    }

    /// `path:line:column: error[CODE]: message`, on one line.
    pub fn one_line(&self, file: &SourceFile) -> String {
        let lc = file.line_col(self.span.start);
        format!(
            "{}:{}:{}: {}[{}]: {}",
            escape_controls(&file.path),
            lc.line,
            lc.column,
            if self.is_error() { "error" } else { "warning" },
            self.code.0,
            escape_controls(&self.message)
        )
    }
}

/// Sort diagnostics by position, then code, for stable output.
pub fn sort(diags: &mut [Diagnostic]) {
    diags.sort_by(|a, b| {
        (a.span.start, a.code.0, &a.message).cmp(&(b.span.start, b.code.0, &b.message))
    });
}

/// What the renderer needs of a finding: a task's diagnostic and a
/// manifest's error alike.
pub(crate) struct View<'a> {
    pub(crate) severity: Severity,
    pub(crate) code: Option<&'a str>,
    pub(crate) message: &'a str,
    /// `None`: the finding has no position in the file.
    pub(crate) span: Option<Span>,
    pub(crate) primary: Option<&'a str>,
    pub(crate) labels: &'a [Label],
    pub(crate) help: Option<&'a str>,
}

/// Render a finding rustc-style (annotate-snippets). `color` selects ANSI styling.
pub(crate) fn render_view(file: &SourceFile, v: &View, color: bool) -> String {
    let level = match v.severity {
        Severity::Error => Level::ERROR,
        Severity::Warning => Level::WARNING,
    };
    let clamp = |s: Span| {
        let end = s.end.min(file.text.len());
        let start = s.start.min(end);
        start..end
    };
    // the source snippet's control characters are the renderer's to show
    // (it draws them as symbols); every other text is escaped here
    let path = escape_controls(&file.path);
    let mut title = level.primary_title(escape_controls(v.message));
    if let Some(code) = v.code {
        title = title.id(code);
    }
    let mut group: Group = match v.span {
        Some(span) => {
            let mut primary = AnnotationKind::Primary.span(clamp(span));
            if let Some(text) = v.primary {
                primary = primary.label(escape_controls(text));
            }
            let mut snippet = Snippet::source(file.text.as_str())
                .path(path.as_ref())
                .annotation(primary);
            for l in v.labels {
                snippet = snippet.annotation(
                    AnnotationKind::Context
                        .span(clamp(l.span))
                        .label(escape_controls(&l.text)),
                );
            }
            title.element(snippet)
        }
        None => title.element(Level::NOTE.message(format!("in {path}"))),
    };
    if let Some(help) = v.help {
        group = group.element(Level::HELP.message(escape_controls(help)));
    }
    let renderer = if color {
        Renderer::styled()
    } else {
        Renderer::plain()
    };
    renderer.render(&[group])
}

/// Render one diagnostic rustc-style. `color` selects ANSI styling.
pub fn render(file: &SourceFile, d: &Diagnostic, color: bool) -> String {
    render_view(
        file,
        &View {
            severity: d.severity,
            code: Some(d.code.0),
            message: &d.message,
            span: Some(d.span),
            primary: d.primary_label.as_deref(),
            labels: &d.labels,
            help: d.help.as_deref(),
        },
        color,
    )
}

/// The JSON form of one diagnostic (`lint --format json`), positions 1-based.
#[derive(Debug, Serialize)]
pub struct JsonDiagnostic {
    pub file: String,
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
    pub labels: Vec<JsonLabel>,
    pub help: Option<String>,
}

#[derive(Debug, Serialize)]
pub struct JsonLabel {
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
    pub text: String,
}

pub fn to_json(file: &SourceFile, d: &Diagnostic) -> JsonDiagnostic {
    let (s, e) = (file.line_col(d.span.start), file.line_col(d.span.end));
    let mut labels = Vec::new();
    if let Some(t) = &d.primary_label {
        labels.push(JsonLabel {
            line: s.line,
            column: s.column,
            end_line: e.line,
            end_column: e.column,
            text: t.clone(),
        });
    }
    for l in &d.labels {
        let (ls, le) = (file.line_col(l.span.start), file.line_col(l.span.end));
        labels.push(JsonLabel {
            line: ls.line,
            column: ls.column,
            end_line: le.line,
            end_column: le.column,
            text: l.text.clone(),
        });
    }
    JsonDiagnostic {
        file: file.path.clone(),
        code: d.code.0,
        severity: d.severity,
        message: d.message.clone(),
        line: s.line,
        column: s.column,
        end_line: e.line,
        end_column: e.column,
        labels,
        help: d.help.clone(),
    }
}
