//! The tokens of a file for an editor's highlighting (the language server's
//! semantic tokens): from the parse tree when the file parses, else from a
//! lexical scan, so highlighting survives the half-typed line.

use super::{Rule, TaskParser};
use crate::source::Span;
use pest::Parser as _;
use pest::iterators::Pair;

/// What a token is, for highlighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TokenKind {
    Keyword,
    /// A property's key (`stiffness`), a gains or limits key.
    Property,
    /// A name: a task, frame, phase, environment, tool, let, feature or signal.
    Name,
    Number,
    Unit,
    String,
    Comment,
    Operator,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Token {
    pub span: Span,
    pub kind: TokenKind,
}

/// Every token of `text`, in order, not overlapping.
pub fn tokens(text: &str) -> Vec<Token> {
    let mut out = match TaskParser::parse(Rule::file, text) {
        Ok(pairs) => {
            let mut v = Vec::new();
            for p in pairs {
                walk(p, &mut v);
            }
            v
        }
        Err(_) => lexical(text),
    };
    out.extend(comments(text));
    out.sort_by_key(|t| t.span.start);
    out
}

fn push(v: &mut Vec<Token>, p: &Pair<'_, Rule>, kind: TokenKind) {
    let s = p.as_span();
    v.push(Token {
        span: Span::new(s.start(), s.end()),
        kind,
    });
}

fn walk(p: Pair<'_, Rule>, v: &mut Vec<Token>) {
    use TokenKind::*;
    let rule = p.as_rule();
    let name = format!("{rule:?}");
    match rule {
        _ if name.starts_with("kw_") => push(v, &p, Keyword),
        Rule::decl_kind | Rule::stat | Rule::axis_letter | Rule::plane_name | Rule::keyword => {
            push(v, &p, Keyword)
        }
        Rule::number_lit | Rule::factor => push(v, &p, Number),
        Rule::unit | Rule::bad_unit => push(v, &p, Unit),
        Rule::string => push(v, &p, String),
        Rule::cmp_op | Rule::add | Rule::sub | Rule::mul | Rule::div | Rule::pow | Rule::neg => {
            push(v, &p, Operator)
        }
        Rule::prop_item | Rule::prop => {
            let mut inner = p.into_inner();
            if let Some(key) = inner.next() {
                push(v, &key, Property);
            }
            for c in inner {
                walk(c, v);
            }
        }
        Rule::ident => push(v, &p, Name),
        _ => {
            for c in p.into_inner() {
                walk(c, v);
            }
        }
    }
}

/// The keywords that begin a task's statements (the grammar's `task_item`,
/// `let` and `doc` included): what the editor completes at a task's top level.
pub const TASK_ITEMS: &[&str] = &[
    "plant",
    "control",
    "sensor",
    "environment",
    "tool",
    "world",
    "frame",
    "phase",
    "expect",
    "let",
    "doc",
];

/// The words a file that does not parse still shows: keywords, numbers and
/// their units, strings.
fn lexical(text: &str) -> Vec<Token> {
    // the rest of the grammar's keywords (the blocks a task holds are [`TASK_ITEMS`])
    const KEYWORDS: &[&str] = &[
        "task",
        "natural",
        "artificial",
        "free",
        "from",
        "gains",
        "until",
        "timeout",
        "abort",
        "when",
        "controller",
        "touches",
        "limits",
        "along",
        "estimate",
        "within",
        "in",
        "prefer",
        "at",
        "polyline",
        "arc",
        "center",
        "radius",
        "to",
        "friction",
        "stick",
        "and",
        "or",
        "for",
        "reach",
        "no",
        "during",
        "path",
        "done",
        "max",
        "min",
        "mean",
        "final",
        "rms",
        "steady_error",
    ];
    let mut v = Vec::new();
    let b = text.as_bytes();
    let mut i = 0;
    let mut after_number = false;
    while i < b.len() {
        let c = b[i];
        if c == b'#' || (c == b'/' && b.get(i + 1) == Some(&b'/')) {
            // a comment: `comments` adds it
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c == b'"' {
            let start = i;
            i += 1;
            while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                i += 1;
            }
            i = (i + 1).min(b.len());
            v.push(Token {
                span: Span::new(start, i),
                kind: TokenKind::String,
            });
        } else if c.is_ascii_digit() {
            let start = i;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric() && !b[i].is_ascii_alphabetic() || b[i] == b'.')
            {
                i += 1;
            }
            if i < b.len()
                && (b[i] == b'e' || b[i] == b'E')
                && b.get(i + 1)
                    .is_some_and(|d| d.is_ascii_digit() || *d == b'-' || *d == b'+')
            {
                i += 2;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
            v.push(Token {
                span: Span::new(start, i),
                kind: TokenKind::Number,
            });
            after_number = true;
            continue;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            let word = &text[start..i];
            let kind = if after_number {
                TokenKind::Unit
            } else if KEYWORDS.contains(&word) || TASK_ITEMS.contains(&word) {
                TokenKind::Keyword
            } else {
                TokenKind::Name
            };
            v.push(Token {
                span: Span::new(start, i),
                kind,
            });
        } else {
            i += text[i..].chars().next().map_or(1, char::len_utf8);
        }
        after_number = c == b' ' && after_number;
    }
    v
}

/// The comments of a file: `#` or `//` outside a string, to the line's end.
fn comments(text: &str) -> Vec<Token> {
    let mut v = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let b = line.as_bytes();
        let mut in_string = false;
        let mut i = 0;
        while i < b.len() {
            match b[i] {
                b'"' => in_string = !in_string,
                b'#' if !in_string => break,
                b'/' if !in_string && b.get(i + 1) == Some(&b'/') => break,
                _ => {}
            }
            i += 1;
        }
        if i < b.len() {
            let end = line.trim_end_matches(['\n', '\r']).len();
            v.push(Token {
                span: Span::new(offset + i, offset + end),
                kind: TokenKind::Comment,
            });
        }
        offset += line.len();
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<(&str, TokenKind)> {
        tokens(text)
            .into_iter()
            .map(|t| (&text[t.span.start..t.span.end], t.kind))
            .collect()
    }

    #[test]
    fn a_parsed_file_and_a_broken_one_both_highlight() {
        use TokenKind::*;
        let ok = "task t {\n  environment wall { stiffness 1e4 N/m }  # soft\n}\n";
        assert_eq!(
            kinds(ok),
            [
                ("task", Keyword),
                ("t", Name),
                ("environment", Keyword),
                ("wall", Name),
                ("stiffness", Property),
                ("1e4", Number),
                ("N/m", Unit),
                ("# soft", Comment),
            ]
        );
        // half typed: no parse, the words still read
        let broken = "task t {\n  environment wall { stiffness 1e4 N\n";
        let k = kinds(broken);
        assert!(k.contains(&("environment", Keyword)) && k.contains(&("1e4", Number)));
        assert!(k.contains(&("N", Unit)), "{k:?}");
        // a `#` inside a string is not a comment
        assert_eq!(
            kinds("task t { doc \"a # b\" }"),
            [
                ("task", Keyword),
                ("t", Name),
                ("doc", Keyword),
                ("\"a # b\"", String)
            ]
        );
    }
}
