//! pest's errors as diagnostics: the position, what was found there, and the
//! "expected ..." list translated through a rule-to-phrase table.

use super::Rule;
use crate::diagnostic::Diagnostic;
use crate::rules;
use crate::source::{SourceFile, Span};

pub(super) fn syntax_error(file: &SourceFile, e: pest::error::Error<Rule>) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let found = found_at(&file.text, pos);
    let end = pos + found.1;
    let expected = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            let mut phrases: Vec<&str> = positives.iter().filter_map(|r| phrase(*r)).collect();
            phrases.sort();
            phrases.dedup();
            phrases
        }
        ErrorVariant::CustomError { .. } => Vec::new(),
    };
    let message = if expected.is_empty() {
        format!("unexpected {}", found.0)
    } else {
        format!("expected {}, found {}", join_or(&expected), found.0)
    };
    Diagnostic::new(rules::SYNTAX, Span::new(pos, end.max(pos)), message)
        .primary("unexpected here")
        .help(syntax_help(&file.text, pos))
}

fn syntax_help(text: &str, pos: usize) -> String {
    let rest = &text[pos..];
    if rest.starts_with('{') {
        "a `}` may be missing before this point, so the block above swallowed this line".to_string()
    } else if rest.starts_with('}') || rest.is_empty() {
        "check for an unclosed `{`, `[` or `(` before this point".to_string()
    } else if rest.starts_with('=') {
        "constraints (`vz = -5 mm/s`) go inside `natural { ... }` or `artificial { ... }`"
            .to_string()
    } else {
        "statements end at `;` or at the end of the line; see the language reference in docs/language.md"
            .to_string()
    }
}

/// A short description of the text at `pos` and its byte length.
fn found_at(text: &str, pos: usize) -> (String, usize) {
    let rest = text.get(pos..).unwrap_or("");
    let Some(c) = rest.chars().next() else {
        return ("end of file".to_string(), 0);
    };
    if c == '\n' || c == '\r' {
        return ("end of line".to_string(), 0);
    }
    if c.is_alphanumeric() || c == '_' || c == '.' {
        let len = rest
            .find(|ch: char| !(ch.is_alphanumeric() || ch == '_' || ch == '.'))
            .unwrap_or(rest.len());
        return (format!("`{}`", &rest[..len]), len);
    }
    (format!("`{c}`"), c.len_utf8())
}

fn join_or(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// What a grammar rule means to a person, for "expected ..." messages.
fn phrase(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::task | Rule::kw_task => "`task NAME { ... }`",
        Rule::decl_block | Rule::decl_kind => {
            "a block (`plant`, `control`, `sensor`, `environment`, `tool`)"
        }
        Rule::doc_stmt | Rule::kw_doc => "`doc \"...\"`",
        Rule::let_stmt | Rule::kw_let => "`let NAME = VALUE`",
        Rule::dwell | Rule::kw_for => "`for DURATION`",
        Rule::path_done | Rule::kw_path | Rule::kw_done => "`path done`",
        Rule::frame_block | Rule::kw_frame => "`frame`",
        Rule::phase_block | Rule::kw_phase => "`phase`",
        Rule::expect_block | Rule::kw_expect => "`expect`",
        Rule::prop | Rule::prop_item => "a property",
        Rule::frame_axis | Rule::axis_letter => "an axis (`z along ...`)",
        Rule::natural_stmt | Rule::kw_natural => "`natural`",
        Rule::artificial_stmt | Rule::kw_artificial => "`artificial`",
        Rule::constraints => "`{`",
        Rule::eq_c | Rule::range_c | Rule::path_c | Rule::friction_c => "a constraint",
        Rule::until_stmt | Rule::kw_until => "`until`",
        Rule::timeout_stmt | Rule::kw_timeout => "`timeout`",
        Rule::abort_stmt | Rule::kw_abort => "`abort when`",
        Rule::controller_stmt | Rule::kw_controller => "`controller`",
        Rule::gains_stmt | Rule::kw_gains => "`gains`",
        Rule::use_frame_stmt => "`frame NAME`",
        Rule::touches_stmt | Rule::kw_touches => "`touches ENVIRONMENT`",
        Rule::limits_stmt | Rule::kw_limits => "`limits { ... }`",
        Rule::kw_free => "`free`",
        Rule::natural_from => "`from ENVIRONMENT`",
        Rule::cond | Rule::cond_and | Rule::comparison => "a condition",
        Rule::cmp_op => "a comparison (`<`, `<=`, `>`, `>=`)",
        Rule::expectation | Rule::reach_e | Rule::no_e | Rule::stat_e | Rule::stat => {
            "an expectation"
        }
        Rule::kw_reach => "`reach`",
        Rule::scope | Rule::kw_during => "`during PHASE`",
        Rule::expr
        | Rule::quantity
        | Rule::vector
        | Rule::abs
        | Rule::paren
        | Rule::path
        | Rule::name_path
        | Rule::number_lit
        | Rule::neg => "a value",
        Rule::add | Rule::sub | Rule::mul | Rule::div | Rule::pow => "an operator",
        Rule::unit | Rule::unit_term | Rule::unit_atom | Rule::bad_unit => "a unit",
        Rule::value_list => "a value",
        Rule::estimate_mod | Rule::kw_estimate => "`estimate`",
        Rule::within_mod | Rule::kw_within => "`within`",
        Rule::factor => "a factor (`x2`)",
        Rule::ident => "a name",
        Rule::string => "a string",
        Rule::kw_along => "`along`",
        Rule::kw_in => "`in`",
        Rule::kw_prefer => "`prefer`",
        Rule::kw_at => "`at SPEED`",
        Rule::shape | Rule::polyline_shape | Rule::arc_shape | Rule::kw_polyline | Rule::kw_arc => {
            "a path shape (`polyline`, `arc`)"
        }
        Rule::kw_when => "`when`",
        Rule::kw_or | Rule::kw_and => "`and` / `or`",
        Rule::EOI => "end of file",
        _ => return None,
    })
}
