//! `SourceFile → Ast`. pest types never leave this module: the grammar's
//! parse tree is converted to [`ast`] nodes, and pest's errors to
//! [`Diagnostic`]s whose "expected ..." lists are translated through a
//! rule-to-phrase table.
//!
//! pest stops at the first syntax error, so a file with a syntax error yields
//! one `TF0001` diagnostic and no AST; analysis runs only on files that parse.

pub mod ast;

use crate::diagnostic::Diagnostic;
use crate::rules;
use crate::source::{SourceFile, Span};
use ast::*;
use pest::Parser as _;
use pest::iterators::Pair;
use pest::pratt_parser::{Assoc, Op, PrattParser};

#[derive(pest_derive::Parser)]
#[grammar = "grammar/task.pest"]
struct TaskParser;

type P<'i> = Pair<'i, Rule>;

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
            let tasks = root
                .into_inner()
                .filter(|p| p.as_rule() == Rule::task)
                .map(task)
                .collect();
            (Ast { tasks }, Vec::new())
        }
        Err(e) => (Ast::default(), vec![syntax_error(file, e)]),
    }
}

/// Run pest alone (no AST), for the benchmark's baseline: true when the text parses.
#[doc(hidden)]
pub fn pest_only(text: &str) -> bool {
    TaskParser::parse(Rule::file, text).is_ok()
}

/// Reject input whose nesting or operator chains would recurse without bound in
/// the parser, the AST or evaluation (a stack overflow aborts the process;
/// every input must end in diagnostics instead).
fn check_limits(text: &str) -> Option<Diagnostic> {
    let (mut depth, mut ops, mut in_str, mut in_comment) = (0usize, 0usize, false, false);
    let bytes = text.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            (ops, in_comment) = (0, false);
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

fn syntax_error(file: &SourceFile, e: pest::error::Error<Rule>) -> Diagnostic {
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
        "statements end at `;` or at the end of the line; see the language reference in README.md"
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
        Rule::kw_free => "`free`",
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

/// A pair's span without the trailing whitespace and comments that pest's
/// implicit skip leaves in it before an optional or repetition that matched
/// nothing.
fn span(p: &P) -> Span {
    let s = p.as_span();
    Span::new(s.start(), s.start() + trimmed_len(p.as_str()))
}

/// Length of `s` without trailing whitespace and `#` / `//` comments.
fn trimmed_len(s: &str) -> usize {
    let mut end = s.trim_end().len();
    if !s.contains(['#', '/']) {
        return end; // no comment can hide in it (the common case)
    }
    loop {
        let line_start = s[..end].rfind('\n').map_or(0, |i| i + 1);
        let line = &s[line_start..end];
        let mut in_str = false;
        let mut cut = None;
        let bytes = line.as_bytes();
        for (i, &b) in bytes.iter().enumerate() {
            match b {
                b'"' if i == 0 || bytes[i - 1] != b'\\' => in_str = !in_str,
                b'#' if !in_str => cut = Some(i),
                b'/' if !in_str && bytes.get(i + 1) == Some(&b'/') => cut = Some(i),
                _ => {}
            }
            if cut.is_some() {
                break;
            }
        }
        match cut {
            Some(i) => end = s[..line_start + i].trim_end().len(),
            None => return end,
        }
    }
}

fn ident(p: P) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span(&p),
    }
}

fn string(p: P) -> StrLit {
    let raw = p.as_str();
    let value = raw[1..raw.len() - 1].replace("\\\"", "\"");
    StrLit {
        value,
        span: span(&p),
    }
}

fn task(p: P) -> Task {
    let sp = span(&p);
    let mut inner = p.into_inner();
    inner.next(); // kw_task
    let name = ident(inner.next().expect("task name"));
    let mut t = Task {
        name,
        span: sp,
        docs: vec![],
        decls: vec![],
        frames: vec![],
        phases: vec![],
        expects: vec![],
    };
    for item in inner {
        match item.as_rule() {
            Rule::doc_stmt => t.docs.push(doc(item)),
            Rule::decl_block => t.decls.push(decl(item)),
            Rule::frame_block => t.frames.push(frame(item)),
            Rule::phase_block => t.phases.push(phase(item)),
            Rule::expect_block => t.expects.push(expect(item)),
            _ => {}
        }
    }
    t
}

fn doc(p: P) -> StrLit {
    string(p.into_inner().nth(1).expect("doc string"))
}

fn decl(p: P) -> Decl {
    let sp = span(&p);
    let mut inner = p.into_inner();
    let kw = inner.next().expect("decl kind");
    let kind = match kw.as_str() {
        "plant" => DeclKind::Plant,
        "control" => DeclKind::Control,
        "sensor" => DeclKind::Sensor,
        "environment" => DeclKind::Environment,
        _ => DeclKind::Tool,
    };
    let kind_span = span(&kw);
    let mut names = Vec::new();
    let mut body = None;
    for q in inner {
        match q.as_rule() {
            Rule::ident => names.push(ident(q)),
            Rule::props => body = Some(props(q)),
            _ => {}
        }
    }
    let mut names = names.into_iter();
    Decl {
        kind,
        kind_span,
        name: names.next(),
        type_name: names.next(),
        props: body.expect("decl body"),
        span: sp,
    }
}

fn props(p: P) -> Props {
    let sp = span(&p);
    let entries = p
        .into_inner()
        .map(|q| {
            let s = span(&q);
            let mut i = q.into_inner();
            let key = ident(i.next().expect("prop key"));
            match i.peek().map(|n| n.as_rule()) {
                Some(Rule::props) => PropEntry::Block {
                    name: key,
                    props: props(i.next().expect("block body")),
                },
                _ => PropEntry::Prop(prop_rest(key, s, i)),
            }
        })
        .collect();
    Props { entries, span: sp }
}

fn prop(p: P) -> Prop {
    let sp = span(&p);
    let mut inner = p.into_inner();
    let key = ident(inner.next().expect("prop key"));
    prop_rest(key, sp, inner)
}

fn prop_rest<'i>(key: Ident, sp: Span, rest: impl Iterator<Item = P<'i>>) -> Prop {
    let mut pr = Prop {
        key,
        values: vec![],
        estimate: None,
        within: None,
        span: sp,
    };
    for q in rest {
        match q.as_rule() {
            Rule::value_list => pr.values = q.into_inner().map(expr).collect(),
            Rule::estimate_mod => pr.estimate = q.into_inner().nth(1).map(expr),
            Rule::within_mod => {
                let v = q.into_inner().nth(1).expect("within value");
                pr.within = Some(if v.as_rule() == Rule::factor {
                    let value = v.as_str()[1..].parse().unwrap_or(f64::NAN);
                    Within::Factor {
                        value,
                        span: span(&v),
                    }
                } else {
                    Within::Range(expr(v))
                });
            }
            _ => {}
        }
    }
    pr
}

fn frame(p: P) -> FrameDecl {
    let sp = span(&p);
    let mut inner = p.into_inner();
    inner.next(); // kw_frame
    let name = ident(inner.next().expect("frame name"));
    let mut f = FrameDecl {
        name,
        axes: vec![],
        props: vec![],
        span: sp,
    };
    for q in inner {
        match q.as_rule() {
            Rule::frame_axis => {
                let s = span(&q);
                let mut i = q.into_inner();
                let letter = i.next().expect("axis letter");
                let axis = match letter.as_str() {
                    "x" => 0,
                    "y" => 1,
                    _ => 2,
                };
                i.next(); // along
                f.axes.push(FrameAxis {
                    axis,
                    dir: expr(i.next().expect("axis direction")),
                    span: s,
                });
            }
            Rule::prop => f.props.push(prop(q)),
            _ => {}
        }
    }
    f
}

fn phase(p: P) -> PhaseDecl {
    let sp = span(&p);
    let mut inner = p.into_inner();
    inner.next(); // kw_phase
    let name = ident(inner.next().expect("phase name"));
    let mut ph = PhaseDecl {
        name,
        span: sp,
        docs: vec![],
        natural: vec![],
        artificial: vec![],
        controllers: vec![],
        gains: vec![],
        untils: vec![],
        timeouts: vec![],
        aborts: vec![],
        frames: vec![],
    };
    for q in inner {
        let s = span(&q);
        let rule = q.as_rule();
        let mut i = q.into_inner();
        match rule {
            Rule::doc_stmt => ph.docs.push(string(i.nth(1).expect("doc string"))),
            Rule::natural_stmt | Rule::artificial_stmt => {
                i.next(); // keyword
                let body = i.next().expect("constraint body");
                let block = if body.as_rule() == Rule::kw_free {
                    ConstraintBlock {
                        free: Some(span(&body)),
                        constraints: vec![],
                        span: s,
                    }
                } else {
                    ConstraintBlock {
                        free: None,
                        constraints: body.into_inner().map(constraint).collect(),
                        span: s,
                    }
                };
                if rule == Rule::natural_stmt {
                    ph.natural.push(block)
                } else {
                    ph.artificial.push(block)
                }
            }
            Rule::controller_stmt => ph
                .controllers
                .push(ident(i.nth(1).expect("controller name"))),
            Rule::gains_stmt => ph.gains.push(props(i.nth(1).expect("gains body"))),
            Rule::until_stmt => {
                i.next();
                let c = cond(i.next().expect("condition"));
                ph.untils.push(Transition {
                    cond: c,
                    target: ident(i.next().expect("target")),
                    span: s,
                });
            }
            Rule::timeout_stmt => {
                i.next();
                let after = expr(i.next().expect("duration"));
                ph.timeouts.push(Timeout {
                    after,
                    target: ident(i.next().expect("target")),
                    span: s,
                });
            }
            Rule::abort_stmt => {
                i.next();
                i.next();
                let c = cond(i.next().expect("condition"));
                ph.aborts.push(Abort {
                    cond: c,
                    target: i.next().map(ident),
                    span: s,
                });
            }
            Rule::use_frame_stmt => ph.frames.push(ident(i.nth(1).expect("frame name"))),
            _ => {}
        }
    }
    ph
}

fn constraint(p: P) -> Constraint {
    let s = span(&p);
    let rule = p.as_rule();
    let mut i = p.into_inner();
    match rule {
        Rule::eq_c => {
            let lhs = expr(i.next().expect("lhs"));
            Constraint::Eq {
                lhs,
                rhs: expr(i.next().expect("rhs")),
                span: s,
            }
        }
        Rule::range_c => {
            let var = ident(i.next().expect("var"));
            i.next(); // in
            let range = expr(i.next().expect("range"));
            let prefer = i.nth(1).map(expr);
            Constraint::Range {
                var,
                range,
                prefer,
                span: s,
            }
        }
        Rule::path_c => {
            let plane = ident(i.next().expect("plane"));
            let mut shapes = Vec::new();
            let mut speed = None;
            for q in i {
                match q.as_rule() {
                    Rule::shape => shapes.push(shape(q.into_inner().next().expect("shape"))),
                    Rule::expr => speed = Some(expr(q)),
                    _ => {}
                }
            }
            Constraint::Path {
                plane,
                shapes,
                speed: speed.expect("path speed"),
                span: s,
            }
        }
        _ => {
            let stick = i.next().is_some_and(|k| k.as_rule() == Rule::kw_stick);
            let mut vars = Vec::new();
            let mut rhs = None;
            for q in i {
                match q.as_rule() {
                    Rule::ident => vars.push(ident(q)),
                    _ => rhs = Some(expr(q)),
                }
            }
            Constraint::Friction {
                vars,
                rhs: rhs.expect("friction rhs"),
                stick,
                span: s,
            }
        }
    }
}

fn shape(p: P) -> Shape {
    let s = span(&p);
    let rule = p.as_rule();
    let exprs: Vec<Expr> = p
        .into_inner()
        .filter(|q| q.as_rule() == Rule::expr)
        .map(expr)
        .collect();
    let mut e = exprs.into_iter();
    match rule {
        Rule::polyline_shape => Shape::Polyline {
            points: e.next().expect("points"),
            span: s,
        },
        _ => Shape::Arc {
            center: e.next().expect("center"),
            radius: e.next().expect("radius"),
            from: e.next().expect("from"),
            to: e.next().expect("to"),
            span: s,
        },
    }
}

fn cond(p: P) -> Cond {
    let s = span(&p);
    match p.as_rule() {
        Rule::cond => {
            let mut parts: Vec<Cond> = p
                .into_inner()
                .filter(|q| q.as_rule() != Rule::kw_or)
                .map(cond)
                .collect();
            if parts.len() == 1 {
                parts.pop().expect("one")
            } else {
                Cond::Or(parts, s)
            }
        }
        Rule::cond_and => {
            let mut parts: Vec<Cond> = p
                .into_inner()
                .filter(|q| q.as_rule() != Rule::kw_and)
                .map(cond)
                .collect();
            if parts.len() == 1 {
                parts.pop().expect("one")
            } else {
                Cond::And(parts, s)
            }
        }
        _ => {
            let mut i = p.into_inner();
            let lhs = expr(i.next().expect("lhs"));
            let op = cmp_op(i.next().expect("op"));
            Cond::Cmp {
                lhs,
                op,
                rhs: expr(i.next().expect("rhs")),
                span: s,
            }
        }
    }
}

fn cmp_op(p: P) -> CmpOp {
    match p.as_str() {
        "<" => CmpOp::Lt,
        "<=" => CmpOp::Le,
        ">" => CmpOp::Gt,
        _ => CmpOp::Ge,
    }
}

fn expect(p: P) -> ExpectBlock {
    let s = span(&p);
    let items = p
        .into_inner()
        .filter(|q| q.as_rule() != Rule::kw_expect)
        .map(expectation)
        .collect();
    ExpectBlock { items, span: s }
}

fn scope(p: P) -> Scope {
    let mut i = p.into_inner();
    let kw = i.next().expect("scope keyword");
    let name = ident(i.next().expect("scope name"));
    if kw.as_rule() == Rule::kw_during {
        Scope::During(name)
    } else {
        Scope::In(name)
    }
}

fn expectation(p: P) -> Expectation {
    let s = span(&p);
    let rule = p.as_rule();
    let mut i = p.into_inner();
    match rule {
        Rule::reach_e => {
            i.next();
            let phase = ident(i.next().expect("phase"));
            Expectation::Reach {
                phase,
                within: i.nth(1).map(expr),
                span: s,
            }
        }
        Rule::no_e => {
            i.next();
            let what = ident(i.next().expect("what"));
            Expectation::No {
                what,
                scopes: i.map(scope).collect(),
                span: s,
            }
        }
        _ => {
            let st = i.next().expect("stat");
            let stat = Ident {
                name: st.as_str().to_string(),
                span: span(&st),
            };
            let signal = expr(i.next().expect("signal"));
            let op = cmp_op(i.next().expect("op"));
            let value = expr(i.next().expect("value"));
            Expectation::Stat {
                stat,
                signal,
                op,
                value,
                scopes: i.map(scope).collect(),
                span: s,
            }
        }
    }
}

fn unit_text(p: P) -> UnitText {
    UnitText {
        text: p.as_str().split_whitespace().collect(),
        span: span(&p),
        known: p.as_rule() == Rule::unit,
    }
}

/// Operator precedence, loosest first: `+ -`, `* /`, unary `-`, `^` (right).
static PRATT: std::sync::LazyLock<PrattParser<Rule>> = std::sync::LazyLock::new(|| {
    PrattParser::new()
        .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
        .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
        .op(Op::prefix(Rule::neg))
        .op(Op::infix(Rule::pow, Assoc::Right))
});

fn expr(p: P) -> Expr {
    if p.as_rule() != Rule::expr {
        return primary(p);
    }
    PRATT
        .map_primary(primary)
        .map_prefix(|op, rhs| Expr {
            span: span(&op).to(rhs.span),
            kind: ExprKind::Neg(Box::new(rhs)),
        })
        .map_infix(|lhs, op, rhs| {
            let sp = lhs.span.to(rhs.span);
            let (lhs, rhs) = (Box::new(lhs), Box::new(rhs));
            let kind = match op.as_rule() {
                Rule::add => ExprKind::Bin {
                    op: BinOp::Add,
                    lhs,
                    rhs,
                },
                Rule::sub => ExprKind::Bin {
                    op: BinOp::Sub,
                    lhs,
                    rhs,
                },
                Rule::mul => ExprKind::Bin {
                    op: BinOp::Mul,
                    lhs,
                    rhs,
                },
                Rule::div => ExprKind::Bin {
                    op: BinOp::Div,
                    lhs,
                    rhs,
                },
                _ => ExprKind::Pow {
                    base: lhs,
                    exp: rhs,
                },
            };
            Expr { kind, span: sp }
        })
        .parse(p.into_inner())
}

fn primary(p: P) -> Expr {
    let s = span(&p);
    match p.as_rule() {
        Rule::quantity => {
            let mut i = p.into_inner();
            let num = i.next().expect("number");
            let value = num.as_str().parse().unwrap_or(f64::NAN);
            Expr {
                kind: ExprKind::Number {
                    value,
                    unit: i.next().map(unit_text),
                },
                span: s,
            }
        }
        Rule::vector => {
            let mut items = Vec::new();
            let mut unit = None;
            for q in p.into_inner() {
                match q.as_rule() {
                    Rule::expr => items.push(expr(q)),
                    _ => unit = Some(unit_text(q)),
                }
            }
            Expr {
                kind: ExprKind::Vector { items, unit },
                span: s,
            }
        }
        Rule::abs => Expr {
            kind: ExprKind::Abs(Box::new(expr(p.into_inner().next().expect("abs")))),
            span: s,
        },
        Rule::paren => {
            let mut e = expr(p.into_inner().next().expect("paren"));
            e.span = s;
            e
        }
        Rule::path => {
            let mut i = p.into_inner();
            let names: Vec<Ident> = i.next().expect("name").into_inner().map(ident).collect();
            match i.next() {
                Some(args) => {
                    let name = Ident {
                        name: names
                            .iter()
                            .map(|n| n.name.as_str())
                            .collect::<Vec<_>>()
                            .join("."),
                        span: names[0].span.to(names[names.len() - 1].span),
                    };
                    Expr {
                        kind: ExprKind::Call {
                            name,
                            args: args.into_inner().map(expr).collect(),
                        },
                        span: s,
                    }
                }
                None => Expr {
                    kind: ExprKind::Path(names),
                    span: s,
                },
            }
        }
        r => unreachable!("expression rule {r:?}"),
    }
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
        assert_eq!(trimmed_len("60 mm   # a * b"), 5);
        assert_eq!(trimmed_len("w = 0  // c"), 5);
        assert_eq!(trimmed_len("doc \"a # b\""), 11);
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
    fn syntax_error_is_located_and_phrased() {
        let f = SourceFile::new("t.task", "task t {\n  control { rate 1 kHz\n}\n");
        let (_, d) = parse(&f);
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].code, rules::SYNTAX);
        assert!(d[0].message.starts_with("expected"), "{}", d[0].message);
    }
}
