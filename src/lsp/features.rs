//! The answers: each request's result from a [`Doc`].

// lsp-types keys a workspace edit's changes by `Uri`, whose parsed parts
// are cached inside it; the key is never mutated while in the map
#![allow(clippy::mutable_key_type)]

use super::index::{Kind, quantity_at};
use super::{Doc, severity};
use crate::analysis::editor;
use crate::diagnostic::Diagnostic;
use crate::model::artifact::Mode;
use crate::model::task::Origin;
use crate::model::text::fmt_num;
use crate::source::Span;
use crate::syntax::ast::{Ast, DeclKind, PhaseDecl, Task};
use crate::syntax::tokens::{TokenKind, tokens};
use lsp_server::ErrorCode;
use lsp_types as lt;
use std::collections::HashMap;

fn location(doc: &Doc, span: Span) -> lt::Location {
    lt::Location::new(doc.uri.clone(), doc.lines.range(span))
}

// ---------------------------------------------------------------- diagnostics

/// A lint diagnostic for the editor: the message with its primary label
/// and help (the editor shows one text), the labels as related
/// information, the rule code.
pub(super) fn diagnostic(doc: &Doc, d: &Diagnostic) -> lt::Diagnostic {
    let mut message = d.message.clone();
    if let Some(l) = &d.primary_label {
        message.push_str(&format!("\n{l}"));
    }
    if let Some(h) = &d.help {
        message.push_str(&format!("\nhelp: {h}"));
    }
    let related: Vec<lt::DiagnosticRelatedInformation> = d
        .labels
        .iter()
        .map(|l| lt::DiagnosticRelatedInformation {
            location: location(doc, l.span),
            message: l.text.clone(),
        })
        .collect();
    lt::Diagnostic {
        range: doc.lines.range(d.span),
        severity: Some(severity(d.severity)),
        code: Some(lt::NumberOrString::String(d.code.0.to_string())),
        code_description: None,
        source: Some("taskframe".into()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        tags: None,
        data: None,
    }
}

// ---------------------------------------------------------------- quick fixes

/// The edit a diagnostic suggests: its replacement of the primary span (a
/// did-you-mean, [`Diagnostic::replacement`]), or a motion commanded along a
/// direction the contact already fixes (TF0201), removed with its `;`.
pub(super) fn fix(text: &str, d: &Diagnostic) -> Option<(String, Span, String)> {
    if let Some(with) = &d.replacement {
        return Some((format!("replace with `{with}`"), d.span, with.clone()));
    }
    if d.code.0 == "TF0201" && d.primary_label.as_deref() == Some("commanded again here") {
        let here = text.get(d.span.start..d.span.end)?;
        // the constraint and the separator after it (or before it, last in a block)
        let after = &text[d.span.end..];
        let trimmed = after.trim_start_matches([' ', '\t']);
        let span = if let Some(rest) = trimmed.strip_prefix(';') {
            let skip = after.len() - rest.len()
                + (rest.len() - rest.trim_start_matches([' ', '\t']).len());
            Span::new(d.span.start, d.span.end + skip)
        } else {
            let before = &text[..d.span.start];
            let t = before.trim_end_matches([' ', '\t']);
            match t.strip_suffix(';') {
                Some(b) => Span::new(b.len(), d.span.end),
                None => d.span,
            }
        };
        return Some((
            format!("remove `{here}`: the contact fixes this motion, command the force"),
            span,
            String::new(),
        ));
    }
    None
}

pub(super) fn code_actions(doc: &Doc, range: lt::Range) -> Vec<lt::CodeActionOrCommand> {
    let (lo, hi) = (doc.lines.offset(range.start), doc.lines.offset(range.end));
    doc.diagnostics
        .iter()
        .filter(|d| d.span.start <= hi && lo <= d.span.end)
        .filter_map(|d| {
            let (title, span, with) = fix(doc.text(), d)?;
            let edit = lt::TextEdit::new(doc.lines.range(span), with);
            let mut changes = HashMap::new();
            changes.insert(doc.uri.clone(), vec![edit]);
            Some(lt::CodeActionOrCommand::CodeAction(lt::CodeAction {
                title,
                kind: Some(lt::CodeActionKind::QUICKFIX),
                diagnostics: Some(vec![diagnostic(doc, d)]),
                edit: Some(lt::WorkspaceEdit::new(changes)),
                is_preferred: Some(true),
                ..Default::default()
            }))
        })
        .collect()
}

// ---------------------------------------------------------------- navigation

pub(super) fn definition(doc: &Doc, p: lt::Position) -> Option<lt::GotoDefinitionResponse> {
    let d = doc.index.at(doc.lines.offset(p))?;
    Some(lt::GotoDefinitionResponse::Scalar(location(
        doc,
        doc.index.defs[d].name_span,
    )))
}

pub(super) fn references(doc: &Doc, p: lt::Position, with_decl: bool) -> Vec<lt::Location> {
    let Some(d) = doc.index.at(doc.lines.offset(p)) else {
        return Vec::new();
    };
    let spans = doc.index.spans_of(d);
    let skip = usize::from(!with_decl);
    spans[skip..].iter().map(|s| location(doc, *s)).collect()
}

pub(super) fn prepare_rename(doc: &Doc, p: lt::Position) -> Option<lt::PrepareRenameResponse> {
    let offset = doc.lines.offset(p);
    let d = doc.index.at(offset)?;
    let span = *doc
        .index
        .spans_of(d)
        .iter()
        .find(|s| s.start <= offset && offset <= s.end)?;
    Some(lt::PrepareRenameResponse::Range(doc.lines.range(span)))
}

pub(super) fn rename(
    doc: &Doc,
    p: lt::Position,
    new: &str,
) -> Result<Option<lt::WorkspaceEdit>, (ErrorCode, String)> {
    let is_ident = new
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && new.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !is_ident {
        return Err((
            ErrorCode::InvalidParams,
            format!("`{new}` is not a name: letters, digits and `_`, not starting with a digit"),
        ));
    }
    let Some(d) = doc.index.at(doc.lines.offset(p)) else {
        return Ok(None);
    };
    let def = &doc.index.defs[d];
    if let Some(other) = doc
        .index
        .defs
        .iter()
        .find(|o| o.name == new && o.kind == def.kind && o.task == def.task)
    {
        let line = doc.lines.position(other.name_span.start).line + 1;
        return Err((
            ErrorCode::InvalidParams,
            format!(
                "a {} named `{new}` is already declared on line {line}",
                def.kind.word()
            ),
        ));
    }
    // a short-form environment's name is its type too: the declaration
    // keeps the type (`environment hole {` → `environment peg_hole: hole {`)
    let edits = doc
        .index
        .spans_of(d)
        .into_iter()
        .map(|s| {
            let text = if s == def.name_span && def.type_is_name {
                format!("{new}: {}", def.name)
            } else {
                new.to_string()
            };
            lt::TextEdit::new(doc.lines.range(s), text)
        })
        .collect();
    let mut changes = HashMap::new();
    changes.insert(doc.uri.clone(), edits);
    Ok(Some(lt::WorkspaceEdit::new(changes)))
}

/// The outline: each task, with its declarations, frames, phases and expectations.
pub(super) fn symbols(doc: &Doc) -> lt::DocumentSymbolResponse {
    #[allow(deprecated)] // `deprecated` is a required field of the type
    fn sym(
        doc: &Doc,
        name: String,
        detail: Option<String>,
        kind: lt::SymbolKind,
        span: Span,
        name_span: Span,
        children: Vec<lt::DocumentSymbol>,
    ) -> lt::DocumentSymbol {
        lt::DocumentSymbol {
            name,
            detail,
            kind,
            tags: None,
            deprecated: None,
            range: doc.lines.range(span),
            selection_range: doc.lines.range(name_span),
            children: (!children.is_empty()).then_some(children),
        }
    }
    let mut out = Vec::new();
    for t in &doc.ast.tasks {
        let mut kids = Vec::new();
        for d in &t.decls {
            let name = match (&d.name, &d.type_name) {
                (Some(n), Some(ty)) => format!("{} {}: {}", d.kind.keyword(), n.name, ty.name),
                (Some(n), None) => format!("{} {}", d.kind.keyword(), n.name),
                _ => d.kind.keyword().to_string(),
            };
            let kind = match d.kind {
                DeclKind::Environment => lt::SymbolKind::OBJECT,
                DeclKind::Tool => lt::SymbolKind::OBJECT,
                _ => lt::SymbolKind::MODULE,
            };
            let sel = d.name.as_ref().map_or(d.kind_span, |n| n.span);
            kids.push(sym(doc, name, None, kind, d.span, sel, Vec::new()));
        }
        for f in &t.frames {
            kids.push(sym(
                doc,
                f.name.name.clone(),
                Some("frame".into()),
                lt::SymbolKind::NAMESPACE,
                f.span,
                f.name.span,
                Vec::new(),
            ));
        }
        for p in &t.phases {
            kids.push(sym(
                doc,
                p.name.name.clone(),
                Some("phase".into()),
                lt::SymbolKind::FUNCTION,
                p.span,
                p.name.span,
                Vec::new(),
            ));
        }
        for e in &t.expects {
            kids.push(sym(
                doc,
                "expect".into(),
                Some(format!("{} expectations", e.items.len())),
                lt::SymbolKind::EVENT,
                e.span,
                Span::new(e.span.start, e.span.start + "expect".len()),
                Vec::new(),
            ));
        }
        out.push(sym(
            doc,
            t.name.name.clone(),
            Some("task".into()),
            lt::SymbolKind::CLASS,
            t.span,
            t.name.span,
            kids,
        ));
    }
    lt::DocumentSymbolResponse::Nested(out)
}

// ---------------------------------------------------------------- hover

fn task_at(ast: &Ast, offset: usize) -> Option<&Task> {
    ast.tasks
        .iter()
        .find(|t| t.span.start <= offset && offset <= t.span.end)
}

fn phase_at(t: &Task, offset: usize) -> Option<&PhaseDecl> {
    t.phases
        .iter()
        .find(|p| p.span.start <= offset && offset <= p.span.end)
}

/// The word (identifier characters) around `offset`.
fn word_at(text: &str, offset: usize) -> Option<(Span, &str)> {
    let is = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let start = text[..offset]
        .char_indices()
        .rev()
        .take_while(|(_, c)| is(*c))
        .last()
        .map_or(offset, |(i, _)| i);
    let end = offset
        + text[offset..]
            .chars()
            .take_while(|c| is(*c))
            .map(char::len_utf8)
            .sum::<usize>();
    (end > start).then(|| (Span::new(start, end), &text[start..end]))
}

/// The compliance-frame axis (0–5) an axis variable names: `vz`/`fz`/`z` → 2,
/// `wx`/`tx`/`rx` → 3.
fn axis_of(word: &str) -> Option<(usize, &'static str)> {
    let b = word.as_bytes();
    let axis = |c: u8| match c {
        b'x' => Some(0),
        b'y' => Some(1),
        b'z' => Some(2),
        _ => None,
    };
    match b {
        [b'v', c] => axis(*c).map(|a| (a, "velocity")),
        [b'f', c] => axis(*c).map(|a| (a, "force")),
        [b'w', c] => axis(*c).map(|a| (a + 3, "angular velocity")),
        [b't', c] => axis(*c).map(|a| (a + 3, "torque")),
        [b'r', c] => axis(*c).map(|a| (a + 3, "rotation")),
        [c] => axis(*c).map(|a| (a, "position")),
        _ => None,
    }
}

fn markdown(text: String, range: Option<lt::Range>) -> lt::Hover {
    lt::Hover {
        contents: lt::HoverContents::Markup(lt::MarkupContent {
            kind: lt::MarkupKind::Markdown,
            value: text,
        }),
        range,
    }
}

pub(super) fn hover(doc: &mut Doc, p: lt::Position) -> Option<lt::Hover> {
    let offset = doc.lines.offset(p);
    let mut parts: Vec<String> = Vec::new();
    let mut range = None;
    // a quantity: as written and in SI, its dimension
    if let Some((span, values, unit)) = quantity_at(&doc.ast, offset) {
        let written = doc
            .text()
            .get(span.start..span.end)
            .unwrap_or("")
            .to_string();
        let si = |factor: f64| {
            let v: Vec<String> = values.iter().map(|v| fmt_num(v * factor)).collect();
            if values.len() == 1 && !written.trim_start().starts_with('[') {
                v.join("")
            } else {
                format!("[{}]", v.join(", "))
            }
        };
        match unit.as_deref().map(crate::model::units::parse_unit) {
            Some(Ok((factor, dim))) => {
                let what = dim.name().map_or(String::new(), |n| format!(" ({n})"));
                parts.push(format!(
                    "`{written}` = {} {}{what}",
                    si(factor),
                    dim.si_unit()
                ));
            }
            Some(Err(_)) => parts.push(format!("`{written}`: an unknown unit")),
            None => parts.push(format!("`{written}`: a plain number")),
        }
        range = Some(doc.lines.range(span));
    }
    let text = doc.text().to_string();
    let word = word_at(&text, offset);
    // a name: what it is and where it is declared; a phase's controller
    if parts.is_empty()
        && let Some(d) = doc.index.at(offset)
    {
        let def = doc.index.defs[d].clone();
        let line = text
            .get(def.span.start..def.span.end)
            .and_then(|s| s.lines().next())
            .unwrap_or("")
            .trim()
            .to_string();
        parts.push(format!(
            "{} `{}`\n\n```text\n{line}\n```",
            def.kind.word(),
            def.name
        ));
        if def.kind == Kind::Phase
            && let Some(ti) = def.task
            && let Some(task) = doc.ast.tasks.get(ti).map(|t| t.name.name.clone())
            && let Some(c) = doc.compiled(&task)
            && let Some(ph) = c.phases.iter().find(|q| q.name == def.name)
        {
            parts.push(format!(
                "σ = [{}] (1 motion, 0 force)  \nbias wrench (frame) = [{}] N, N·m",
                ph.sigma.map(|s| s.to_string()).join(", "),
                ph.bias.wrench.map(fmt_num).join(", ")
            ));
        }
        range = word.map(|(s, _)| doc.lines.range(s));
    }
    // an axis variable inside a phase: its mode there
    if parts.is_empty()
        && let Some((span, w)) = word
        && let Some((axis, var)) = axis_of(w)
        && let Some(t) = task_at(&doc.ast, offset)
        && let Some(ph) = phase_at(t, offset)
    {
        let (task, phase) = (t.name.name.clone(), ph.name.name.clone());
        if let Some(c) = doc.compiled(&task)
            && let Some(cp) = c.phases.iter().find(|q| q.name == phase)
            && let Some(slot) = cp.slots.get(axis)
        {
            let mode = match slot.mode {
                Mode::Motion => "motion-controlled (σ = 1)",
                Mode::Force => "force-controlled (σ = 0)",
            };
            let origin = match slot.row.origin {
                Origin::Natural => "natural",
                Origin::Artificial => "artificial",
            };
            parts.push(format!(
                "`{w}`: {var} along frame axis `{}`, {mode} in phase `{phase}`  \nmotion constraint: `{}` ({origin})  \nforce constraint: `{}`",
                slot.axis, slot.row.text, slot.dual
            ));
            range = Some(doc.lines.range(span));
        }
    }
    // the rules of the diagnostics here
    for d in doc
        .diagnostics
        .iter()
        .filter(|d| d.span.start <= offset && offset <= d.span.end)
    {
        let r = d.code.rule();
        parts.push(format!(
            "**{}** `{}`: {}  \n`taskframe explain {}` shows a wrong and a right example",
            r.code.0, r.name, r.summary, r.code.0
        ));
    }
    (!parts.is_empty()).then(|| markdown(parts.join("\n\n---\n\n"), range))
}

// ---------------------------------------------------------------- completion

/// The blocks the cursor is inside, outermost first: each the words before
/// its `{` (`["environment", "hole", ":", "hole"]`, `["natural"]`).
fn blocks(text: &str) -> Vec<Vec<String>> {
    let mut stack: Vec<Vec<String>> = Vec::new();
    let mut stmt = String::new();
    let mut in_string = false;
    let mut comment = false;
    for c in text.chars() {
        if comment {
            if c == '\n' {
                comment = false;
                stmt.clear();
            }
            continue;
        }
        match c {
            '"' => in_string = !in_string,
            _ if in_string => {}
            '#' => comment = true,
            '{' => {
                stack.push(
                    stmt.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .filter(|w| !w.is_empty())
                        .map(str::to_string)
                        .collect(),
                );
                stmt.clear();
            }
            '}' => {
                stack.pop();
                stmt.clear();
            }
            ';' | '\n' => stmt.clear(),
            _ => stmt.push(c),
        }
    }
    stack
}

fn item(label: &str, kind: lt::CompletionItemKind, detail: Option<String>) -> lt::CompletionItem {
    lt::CompletionItem {
        label: label.to_string(),
        kind: Some(kind),
        detail,
        ..Default::default()
    }
}

const AXIS_VARIABLES: &[&str] = &[
    "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz", "tx", "ty", "tz",
];
const SIGNALS: &[&str] = &[
    "fx", "fy", "fz", "tx", "ty", "tz", "x", "y", "z", "rx", "ry", "rz", "vx", "vy", "vz", "wx",
    "wy", "wz", "t", "distance",
];

pub(super) fn complete(doc: &Doc, p: lt::Position) -> lt::CompletionResponse {
    use lt::CompletionItemKind as K;
    let offset = doc.lines.offset(p);
    let text = doc.text();
    let before = &text[..offset];
    let line = before.rsplit('\n').next().unwrap_or("");
    let task = doc
        .ast
        .tasks
        .iter()
        .find(|t| t.span.start <= offset && offset <= t.span.end.max(offset))
        .or(doc.ast.tasks.last());
    let mut out = Vec::new();
    let phases = |out: &mut Vec<lt::CompletionItem>| {
        for t in task.iter() {
            for ph in &t.phases {
                out.push(item(&ph.name.name, K::FUNCTION, Some("phase".into())));
            }
        }
    };
    // after `->`: a phase, `done` or `fail`
    let partial = line.trim_end_matches(|c: char| c.is_ascii_alphanumeric() || c == '_');
    if partial.trim_end().ends_with("->") {
        phases(&mut out);
        out.push(item("done", K::KEYWORD, Some("the task succeeded".into())));
        out.push(item("fail", K::KEYWORD, Some("the task failed".into())));
        return lt::CompletionResponse::Array(out);
    }
    // after `NAME.`: the part's or tool's features
    if let Some(owner) = partial.strip_suffix('.') {
        let name: String = owner
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        if let Some(t) = task
            && let Some(d) = t
                .decls
                .iter()
                .find(|d| d.name.as_ref().is_some_and(|n| n.name == name))
        {
            let ty = match d.kind {
                DeclKind::Tool => None,
                _ => Some(d.type_name.as_ref().map_or("", |t| t.name.as_str())),
            };
            for f in editor::features(ty) {
                out.push(item(f, K::FIELD, Some(format!("a feature of `{name}`"))));
            }
            if d.kind == DeclKind::Environment {
                for s in ["angle", "travel"] {
                    out.push(item(
                        s,
                        K::FIELD,
                        Some(format!("`{name}`'s coordinate, a signal")),
                    ));
                }
            }
        }
        return lt::CompletionResponse::Array(out);
    }
    // in a condition: signals, a part's coordinate, `path done`
    let words: Vec<&str> = line.split_whitespace().collect();
    if words
        .first()
        .is_some_and(|w| *w == "until" || *w == "abort")
    {
        for s in SIGNALS {
            out.push(item(s, K::VARIABLE, Some("a signal".into())));
        }
        out.push(item(
            "path done",
            K::KEYWORD,
            Some("the path has reached its end".into()),
        ));
        return lt::CompletionResponse::Array(out);
    }
    let stack = blocks(before);
    let props =
        |out: &mut Vec<lt::CompletionItem>, kind: &str, ty: Option<&str>, sub: Option<&str>| {
            for pi in editor::properties(kind, ty, sub) {
                let unit = if pi.unit.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", pi.unit)
                };
                let req = if pi.required { " (required)" } else { "" };
                let mut it = item(pi.key, K::PROPERTY, Some(format!("{}{unit}{req}", pi.key)));
                it.documentation = Some(lt::Documentation::String(pi.doc.to_string()));
                out.push(it);
            }
        };
    let head = |i: usize| stack.get(i).map(|v| v.as_slice()).unwrap_or(&[]);
    match stack.len() {
        0 => {
            out.push(item("task", K::KEYWORD, Some("task NAME { ... }".into())));
            out.push(item("let", K::KEYWORD, Some("let NAME = VALUE".into())));
        }
        1 => {
            for &k in crate::syntax::tokens::TASK_ITEMS {
                out.push(item(k, K::KEYWORD, None));
            }
            if let Some(w) = words.first() {
                match *w {
                    "plant" => {
                        for t in editor::PLANT_TYPES {
                            out.push(item(t, K::CLASS, Some("a plant".into())));
                        }
                    }
                    "environment" => {
                        for t in editor::environment_types() {
                            out.push(item(t, K::CLASS, Some("an environment type".into())));
                        }
                    }
                    _ => {}
                }
            }
        }
        _ => {
            let inner = head(stack.len() - 1);
            let outer = head(stack.len().saturating_sub(2));
            let first = inner.first().map(String::as_str).unwrap_or("");
            match first {
                "plant" | "control" | "sensor" | "tool" | "world" => {
                    props(&mut out, first, inner.get(1).map(String::as_str), None);
                    for b in editor::sub_blocks(first) {
                        out.push(item(b, K::MODULE, Some(format!("{b} {{ ... }}"))));
                    }
                }
                "environment" => {
                    // `environment NAME: TYPE`
                    props(
                        &mut out,
                        "environment",
                        inner.get(2).map(String::as_str),
                        None,
                    );
                }
                "phase" => {
                    for k in [
                        "natural",
                        "artificial",
                        "gains",
                        "until",
                        "timeout",
                        "abort when",
                        "controller",
                        "touches",
                        "limits",
                        "frame",
                        "doc",
                    ] {
                        out.push(item(k, K::KEYWORD, None));
                    }
                }
                "natural" | "artificial" => {
                    for v in AXIS_VARIABLES {
                        out.push(item(v, K::VARIABLE, Some("an axis variable".into())));
                    }
                    for k in ["friction", "stick", "xy", "yz", "zx", "v", "w", "f", "t"] {
                        out.push(item(k, K::KEYWORD, None));
                    }
                }
                "gains" => props(&mut out, "gains", None, None),
                "limits" if outer.first().is_some_and(|w| w == "phase") => {
                    for k in ["speed", "rot_speed", "deviation", "rot_deviation"] {
                        out.push(item(k, K::PROPERTY, None));
                    }
                }
                "expect" => {
                    for k in [
                        "reach",
                        "no",
                        "max",
                        "min",
                        "mean",
                        "final",
                        "rms",
                        "steady_error",
                        "during",
                    ] {
                        out.push(item(k, K::KEYWORD, None));
                    }
                    phases(&mut out);
                }
                "frame" => {
                    for k in ["origin", "x along", "y along", "z along"] {
                        out.push(item(k, K::KEYWORD, None));
                    }
                }
                // a nested block of a declaration: `model { ... }` in a plant
                sub => {
                    let ofirst = outer.first().map(String::as_str).unwrap_or("");
                    props(
                        &mut out,
                        ofirst,
                        outer.get(1).map(String::as_str),
                        Some(sub),
                    );
                }
            }
        }
    }
    lt::CompletionResponse::Array(out)
}

// ---------------------------------------------------------------- semantic tokens

const TOKEN_TYPES: &[lt::SemanticTokenType] = &[
    lt::SemanticTokenType::KEYWORD,
    lt::SemanticTokenType::PROPERTY,
    lt::SemanticTokenType::VARIABLE,
    lt::SemanticTokenType::NUMBER,
    lt::SemanticTokenType::TYPE,
    lt::SemanticTokenType::STRING,
    lt::SemanticTokenType::COMMENT,
    lt::SemanticTokenType::OPERATOR,
];

pub(super) fn legend() -> lt::SemanticTokensLegend {
    lt::SemanticTokensLegend {
        token_types: TOKEN_TYPES.to_vec(),
        token_modifiers: Vec::new(),
    }
}

fn token_type(k: TokenKind) -> u32 {
    match k {
        TokenKind::Keyword => 0,
        TokenKind::Property => 1,
        TokenKind::Name => 2,
        TokenKind::Number => 3,
        TokenKind::Unit => 4,
        TokenKind::String => 5,
        TokenKind::Comment => 6,
        TokenKind::Operator => 7,
    }
}

/// The tokens, relative-encoded as the protocol asks (line delta, start
/// delta on the same line, length), in the negotiated encoding.
pub(super) fn semantic_tokens(doc: &Doc) -> lt::SemanticTokensResult {
    let text = doc.text();
    let mut data = Vec::new();
    let (mut line, mut col) = (0u32, 0u32);
    for t in tokens(text) {
        let start = doc.lines.position(t.span.start);
        let Some(s) = text.get(t.span.start..t.span.end) else {
            continue;
        };
        // a token is on one line (comments and strings end at a newline)
        let s = s.split('\n').next().unwrap_or("");
        let length = doc.lines.measure(s);
        if length == 0 {
            continue;
        }
        let delta_line = start.line - line;
        let delta_start = if delta_line == 0 {
            start.character - col
        } else {
            start.character
        };
        data.push(lt::SemanticToken {
            delta_line,
            delta_start,
            length,
            token_type: token_type(t.kind),
            token_modifiers_bitset: 0,
        });
        (line, col) = (start.line, start.character);
    }
    lt::SemanticTokensResult::Tokens(lt::SemanticTokens {
        result_id: None,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::fix;
    use crate::source::SourceFile;
    use lsp_types as lt;

    /// The `.task` files of a folder of the crate, sorted.
    fn task_files(dir: &str) -> Vec<std::path::PathBuf> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
        let mut paths: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "task"))
            .collect();
        paths.sort();
        paths
    }

    /// Every quick fix over the lint fixtures does what it says: applied,
    /// the diagnostic it fixes is gone from where it was.
    #[test]
    fn every_quick_fix_removes_its_diagnostic() {
        let mut fixed = 0;
        for p in task_files("tests/fixtures/lint") {
            let text = std::fs::read_to_string(&p).unwrap();
            let ds = crate::driver::lint(&SourceFile::new("f.task", text.clone())).diagnostics;
            for d in &ds {
                // every did-you-mean carries its replacement (TF0801's words
                // for a setpoint it cannot write are not code)
                let suggests = d
                    .help
                    .as_deref()
                    .is_some_and(|h| h.contains("did you mean `"));
                assert!(
                    !suggests || d.replacement.is_some() || d.code == crate::rules::FORCE_SIGN,
                    "{}: {} suggests without a replacement: {:?}",
                    p.display(),
                    d.code.0,
                    d.help
                );
                let Some((title, span, with)) = fix(&text, d) else {
                    continue;
                };
                let mut t = text.clone();
                t.replace_range(span.start..span.end, &with);
                let after = crate::driver::lint(&SourceFile::new("f.task", t.clone())).diagnostics;
                assert!(
                    !after
                        .iter()
                        .any(|a| a.code == d.code && a.span.start == d.span.start),
                    "{}: `{title}` leaves {} at {}:\n{t}",
                    p.display(),
                    d.code.0,
                    d.span.start
                );
                fixed += 1;
            }
        }
        assert!(fixed >= 8, "{fixed} fixes");
    }

    /// Renaming any name of any shipped task to a fresh one gives a file
    /// that lints as the original did (the same codes at the same places,
    /// moved by the edits): a short-form environment keeps its type.
    #[test]
    fn every_rename_of_the_shipped_tasks_lints_as_the_original() {
        let codes = |path: &str, text: &str| -> Vec<&'static str> {
            let mut c: Vec<_> = crate::driver::lint(&SourceFile::new(path, text))
                .diagnostics
                .iter()
                .map(|d| d.code.0)
                .collect();
            c.sort_unstable();
            c
        };
        let (mut renames, mut short) = (0, 0);
        for p in task_files("tasks") {
            let text = std::fs::read_to_string(&p).unwrap();
            let path = p.display().to_string();
            let uri: lt::Uri = format!("file://{path}").parse().unwrap();
            let doc = super::super::Doc::new(uri.clone(), path.clone(), text.clone(), false, None);
            let before = codes(&path, &text);
            for (k, def) in doc.index.defs.iter().enumerate() {
                let new = format!("renamed_{k}");
                let at = doc.lines.position(def.name_span.start);
                let edit = super::rename(&doc, at, &new)
                    .unwrap_or_else(|e| panic!("{path}: {}: {e:?}", def.name))
                    .expect("a rename at a definition");
                let mut edits: Vec<(usize, usize, String)> = edit.changes.unwrap()[&uri]
                    .iter()
                    .map(|e| {
                        (
                            doc.lines.offset(e.range.start),
                            doc.lines.offset(e.range.end),
                            e.new_text.clone(),
                        )
                    })
                    .collect();
                edits.sort_by_key(|e| std::cmp::Reverse(e.0));
                let mut t = text.clone();
                for (a, b, with) in edits {
                    t.replace_range(a..b, &with);
                }
                assert_eq!(
                    codes(&path, &t),
                    before,
                    "{path}: `{}` → `{new}`:\n{t}",
                    def.name
                );
                renames += 1;
                short += usize::from(def.type_is_name);
            }
        }
        assert!(
            renames >= 100 && short >= 10,
            "{renames} renames, {short} short-form environments"
        );
    }
}
