//! `# allow(TF0501)`: a warning acknowledged where it is found.
//!
//! A comment `# allow(CODE, ...)` (or `// allow(...)`) silences the named
//! warnings whose primary span starts on its line; on a line of its own it
//! silences them on the next line. Only warnings can be allowed: an error
//! says the task is wrong or will fail, and stays. `lint` reports an allow
//! that silences nothing, names no rule, or names an error (TF0601), so an
//! acknowledgement does not outlive the finding it was written for.

use crate::diagnostic::{Diagnostic, Severity};
use crate::rules;
use crate::source::{SourceFile, Span};

/// One `allow(...)` comment: the line (0-based) it applies to and each code
/// named with its span.
struct Allow {
    line: usize,
    codes: Vec<(String, Span)>,
}

/// The allow comments of a text.
fn allows(text: &str) -> Vec<Allow> {
    let mut out = Vec::new();
    let mut offset = 0;
    for (i, line) in text.split('\n').enumerate() {
        let start = offset;
        offset += line.len() + 1;
        let Some(c) = comment_start(line) else {
            continue;
        };
        let comment = &line[c..];
        let Some(a) = comment.find("allow(") else {
            continue;
        };
        let inner_at = c + a + "allow(".len();
        let Some(close) = line[inner_at..].find(')') else {
            continue;
        };
        let mut codes = Vec::new();
        let mut at = inner_at;
        for part in line[inner_at..inner_at + close].split(',') {
            let lead = part.len() - part.trim_start().len();
            let code = part.trim();
            if !code.is_empty() {
                let s = start + at + lead;
                codes.push((code.to_string(), Span::new(s, s + code.len())));
            }
            at += part.len() + 1;
        }
        let own_line = line[..c].trim().is_empty();
        out.push(Allow {
            line: if own_line { i + 1 } else { i },
            codes,
        });
    }
    out
}

/// Where a line's comment starts (`#` or `//` outside a string).
fn comment_start(line: &str) -> Option<usize> {
    let b = line.as_bytes();
    let mut in_str = false;
    for (i, &c) in b.iter().enumerate() {
        match c {
            b'"' => in_str = !in_str,
            b'#' if !in_str => return Some(i),
            b'/' if !in_str && b.get(i + 1) == Some(&b'/') => return Some(i),
            _ => {}
        }
    }
    None
}

/// Drop the warnings an allow comment acknowledges; with `report`, add a
/// TF0601 for each allowed code that acknowledged nothing (or cannot be
/// allowed).
pub(crate) fn filter(file: &SourceFile, diags: &mut Vec<Diagnostic>, report: bool) {
    if !file.text.contains("allow(") {
        return;
    }
    let allows = allows(&file.text);
    if allows.is_empty() {
        return;
    }
    let mut used: Vec<Vec<bool>> = allows.iter().map(|a| vec![false; a.codes.len()]).collect();
    diags.retain(|d| {
        if d.severity != Severity::Warning {
            return true;
        }
        let line = file.line_col(d.span.start).line - 1;
        let mut keep = true;
        for (a, u) in allows.iter().zip(used.iter_mut()) {
            if a.line != line {
                continue;
            }
            for ((code, _), hit) in a.codes.iter().zip(u.iter_mut()) {
                if code == d.code.0 {
                    *hit = true;
                    keep = false;
                }
            }
        }
        keep
    });
    if !report {
        return;
    }
    for (a, u) in allows.iter().zip(&used) {
        for ((code, span), hit) in a.codes.iter().zip(u) {
            if *hit {
                continue;
            }
            let (message, help) = match rules::lookup(code) {
                None => (
                    format!("`allow({code})` names no rule"),
                    "rule codes are TF followed by four digits (`taskframe explain` lists them)"
                        .to_string(),
                ),
                Some(r) if r.severity == Severity::Error => (
                    format!("{code} is an error and cannot be allowed"),
                    "an error says the task is wrong or will fail: fix it instead".to_string(),
                ),
                Some(_) => (
                    format!("`allow({code})` acknowledges no warning"),
                    "the warning it was written for is gone (or on another line): remove the allow"
                        .to_string(),
                ),
            };
            diags.push(Diagnostic::new(rules::UNUSED, *span, message).help(help));
        }
    }
    crate::diagnostic::sort(diags);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allows_apply_to_their_line_or_the_next() {
        let text = "a # allow(TF0501, TF0601)\n  # allow(TF0402)\nb\nc \"# allow(TF0001)\"\n";
        let a = allows(text);
        assert_eq!(a.len(), 2);
        assert_eq!(a[0].line, 0);
        assert_eq!(
            a[0].codes.iter().map(|c| c.0.as_str()).collect::<Vec<_>>(),
            ["TF0501", "TF0601"]
        );
        assert_eq!(&text[a[0].codes[1].1.start..a[0].codes[1].1.end], "TF0601");
        assert_eq!(a[1].line, 2);
    }
}
