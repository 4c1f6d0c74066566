//! `SourceFile → Ast`. pest types never leave this module: the grammar's
//! parse tree is converted to [`ast`] nodes, and pest's errors to
//! [`Diagnostic`]s whose "expected ..." lists are translated through a
//! rule-to-phrase table.
//!
//! pest stops at the first syntax error, so a file with a syntax error yields
//! one `TF0001` diagnostic and no AST; analysis runs only on files that parse.

pub mod ast;
mod build;
mod errors;
mod expr;
pub(crate) mod splice;
pub mod tokens;

use crate::diagnostic::Diagnostic;
use crate::rules;
use crate::source::{SourceFile, Span};
use ast::*;
use pest::Parser as _;

#[derive(pest_derive::Parser)]
#[grammar = "grammar/task.pest"]
struct TaskParser;

/// Deepest `(`, `[`, `{`, `|` nesting a file may use.
pub const MAX_NESTING: usize = 64;
/// Most operators on one line (a longer chain would recurse too deep in
/// evaluation).
pub const MAX_OPERATORS_PER_LINE: usize = 1024;

/// Parse a whole file. On a syntax error the AST is empty and the diagnostic says why.
pub fn parse(file: &SourceFile) -> (Ast, Vec<Diagnostic>) {
    if let Some(at) = file.not_utf8() {
        let d = Diagnostic::new(
            rules::SYNTAX,
            Span::new(at, at),
            format!("the file is not valid UTF-8 (byte {at})"),
        )
        .help("a .task file is UTF-8 text");
        return (Ast::default(), vec![d]);
    }
    if let Some(d) = check_limits(&file.text) {
        return (Ast::default(), vec![d]);
    }
    match TaskParser::parse(Rule::file, &file.text) {
        Ok(mut pairs) => {
            let root = pairs.next().expect("the file rule always yields one pair");
            let (mut tasks, mut lets) = (Vec::new(), Vec::new());
            for p in root.into_inner() {
                match p.as_rule() {
                    Rule::task => tasks.push(build::task(p)),
                    Rule::let_stmt => lets.push(build::let_stmt(p, tasks.len())),
                    _ => {}
                }
            }
            (Ast { lets, tasks }, Vec::new())
        }
        Err(e) => (Ast::default(), vec![errors::syntax_error(file, e)]),
    }
}

/// The node a text is parsed as by [`fragment`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FragmentKind {
    Expr,
    /// `a, b, c`: a property's values.
    Values,
    /// `key values...` or `key { ... }`: a property.
    Prop,
    /// `lhs = rhs`: an equation.
    Constraint,
}

/// A node parsed alone.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Fragment {
    Expr(Expr),
    Values(Vec<Expr>),
    Prop(PropEntry),
    Constraint(Constraint),
}

/// Parse `text` alone as one node of `kind`, its spans moved by `at` (where
/// the text sits in its file). `None` unless the whole text is that node;
/// no diagnostics: the caller parses the whole file when it gets `None`.
pub(crate) fn fragment(kind: FragmentKind, text: &str, at: usize) -> Option<Fragment> {
    let rule = match kind {
        FragmentKind::Expr => Rule::expr,
        FragmentKind::Values => Rule::value_list,
        FragmentKind::Prop => Rule::prop_item,
        FragmentKind::Constraint => Rule::eq_c,
    };
    if check_limits(text).is_some() {
        return None;
    }
    let p = TaskParser::parse(rule, text).ok()?.next()?;
    if build::span(&p) != Span::new(0, text.len()) {
        return None;
    }
    let mut node = match kind {
        FragmentKind::Expr => Fragment::Expr(expr::expr(p)),
        FragmentKind::Values => Fragment::Values(p.into_inner().map(expr::expr).collect()),
        FragmentKind::Prop => Fragment::Prop(build::prop_item(p)),
        FragmentKind::Constraint => Fragment::Constraint(build::constraint(p)),
    };
    match &mut node {
        Fragment::Expr(x) => splice::offset(x, at),
        Fragment::Values(v) => splice::offset(v, at),
        Fragment::Prop(e) => splice::offset(e, at),
        Fragment::Constraint(c) => splice::offset(c, at),
    }
    Some(node)
}

/// Run pest alone (no AST), for the benchmark's baseline: true when the text parses.
#[doc(hidden)]
pub fn pest_only(text: &str) -> bool {
    TaskParser::parse(Rule::file, text).is_ok()
}

/// True when `text` is within the parser's nesting and operator limits
/// (the check [`parse`] makes first).
pub(crate) fn within_limits(text: &str) -> bool {
    check_limits(text).is_none()
}

/// The characters [`check_limits`] counts: an opening bracket (nesting) or an
/// operator (a line's chain).
const COUNTED: [char; 9] = ['(', '[', '{', '+', '-', '*', '/', '^', '|'];

/// Whether inserting `text` can take a file that is within the limits
/// beyond them: only if it holds a character the limits count.
pub(crate) fn may_reach_limits(text: &str) -> bool {
    text.contains(COUNTED)
}

/// Reject input whose nesting or operator chains would recurse without bound in
/// the parser, the AST or evaluation (a stack overflow aborts the process;
/// every input must end in diagnostics instead).
fn check_limits(text: &str) -> Option<Diagnostic> {
    let (mut depth, mut ops, mut in_str, mut in_comment) = (0usize, 0usize, false, false);
    let bytes = text.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            // a `\` before the newline continues the line (outside a
            // comment), and with it the operator count: one expression
            let prev = bytes[..i].iter().rev().find(|&&c| c != b'\r');
            if in_comment || prev != Some(&b'\\') {
                ops = 0;
            }
            in_comment = false;
            continue;
        }
        if in_comment {
            continue;
        }
        if in_str {
            in_str = b != b'"';
            continue;
        }
        let too = |what: String, help: &str| {
            Some(
                Diagnostic::new(rules::SYNTAX, Span::new(i, i + 1), what)
                    .primary("here")
                    .help(help.to_string()),
            )
        };
        match b {
            b'"' => in_str = true,
            b'#' => in_comment = true,
            b'/' if bytes.get(i + 1) == Some(&b'/') => in_comment = true,
            b'(' | b'[' | b'{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return too(
                        format!("nesting is deeper than {MAX_NESTING} levels"),
                        "flatten the expression",
                    );
                }
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            b'+' | b'-' | b'*' | b'/' | b'^' | b'|' => {
                ops += 1;
                if ops > MAX_OPERATORS_PER_LINE {
                    return too(
                        format!("more than {MAX_OPERATORS_PER_LINE} operators on one line"),
                        "split the expression or the list over several lines",
                    );
                }
            }
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_ok(src: &str) -> Ast {
        let f = SourceFile::new("t.task", src);
        let (ast, diags) = parse(&f);
        assert!(diags.is_empty(), "{diags:?}");
        ast
    }

    #[test]
    fn units_stop_before_axis_variables() {
        let ast = parse_ok("task t {\n phase p {\n  natural { vz = 0.5 mm/rev * wz }\n }\n}\n");
        let c = &ast.tasks[0].phases[0].natural[0].constraints[0];
        let Constraint::Eq { rhs, .. } = c else {
            panic!("{c:?}")
        };
        let ExprKind::Bin {
            op: BinOp::Mul,
            lhs,
            rhs,
        } = &rhs.kind
        else {
            panic!("{rhs:?}")
        };
        assert!(matches!(&lhs.kind, ExprKind::Number { unit: Some(u), .. } if u.text == "mm/rev"));
        assert_eq!(rhs.as_ident().unwrap().name, "wz");
    }

    #[test]
    fn newline_ends_a_unitless_value() {
        let ast = parse_ok("task t {\n plant cartesian {\n  damping 1.0\n  mass 2 kg\n }\n}\n");
        let props = &ast.tasks[0].decls[0].props.entries;
        assert_eq!(props.len(), 2);
    }

    #[test]
    fn spans_end_before_trailing_comments() {
        assert_eq!(build::trimmed_len("60 mm   # a * b"), 5);
        assert_eq!(build::trimmed_len("w = 0  // c"), 5);
        assert_eq!(build::trimmed_len("doc \"a # b\""), 11);
        let ast = parse_ok("task t {\n environment s: screw {\n  cam_out 60 mm   # a * b\n }\n}\n");
        let ast::PropEntry::Prop(p) = &ast.tasks[0].decls[0].props.entries[0] else {
            panic!()
        };
        let ExprKind::Number { unit: Some(u), .. } = &p.values[0].kind else {
            panic!()
        };
        assert_eq!(u.text, "mm");
    }

    #[test]
    fn the_limits_count_exactly_the_characters_edits_are_checked_for() {
        // a long run of any printable ASCII character, spaced (so `//` is not
        // a comment): beyond the limits exactly when it is one
        // `may_reach_limits` names (a closing bracket or a quote only ever
        // lowers a count)
        for c in (b' '..=b'~').map(char::from) {
            let run = format!("{c} ").repeat(2 * MAX_OPERATORS_PER_LINE);
            assert_eq!(!within_limits(&run), may_reach_limits(&run), "`{c}`");
        }
    }

    #[test]
    fn syntax_error_is_located_and_phrased() {
        let f = SourceFile::new("t.task", "task t {\n  control { rate 1 kHz\n}\n");
        let (_, d) = parse(&f);
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].code, rules::SYNTAX);
        assert!(d[0].message.starts_with("expected"), "{}", d[0].message);
    }
}
