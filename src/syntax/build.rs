//! The parse tree → the AST: one function per grammar rule, every node with
//! its span (trailing white space and comments trimmed). Expressions are
//! [`super::expr`]'s.

use super::Rule;
use super::ast::*;
use super::expr::expr;
use crate::source::Span;
use pest::iterators::Pair;

pub(super) type P<'i> = Pair<'i, Rule>;

/// A pair's span without the trailing whitespace and comments that pest's
/// implicit skip leaves in it before an optional or repetition that matched
/// nothing.
pub(super) fn span(p: &P) -> Span {
    let s = p.as_span();
    Span::new(s.start(), s.start() + trimmed_len(p.as_str()))
}

/// Length of `s` without trailing whitespace and `#` / `//` comments.
pub(super) fn trimmed_len(s: &str) -> usize {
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

pub(super) fn ident(p: P) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span(&p),
    }
}

fn string(p: P) -> StrLit {
    StrLit {
        value: string_value(p.as_str()),
        span: span(&p),
    }
}

/// A string literal's text without its quotes, `\"` unescaped.
pub(super) fn string_value(raw: &str) -> String {
    raw[1..raw.len() - 1].replace("\\\"", "\"")
}

pub(super) fn task(p: P) -> Task {
    let sp = span(&p);
    let mut inner = p.into_inner();
    inner.next(); // kw_task
    let name = ident(inner.next().expect("task name"));
    let mut t = Task {
        name,
        span: sp,
        docs: vec![],
        lets: vec![],
        decls: vec![],
        frames: vec![],
        phases: vec![],
        expects: vec![],
    };
    for item in inner {
        match item.as_rule() {
            Rule::doc_stmt => t.docs.push(doc(item)),
            Rule::let_stmt => t.lets.push(let_stmt(item, 0)),
            Rule::decl_block => t.decls.push(decl(item)),
            Rule::frame_block => t.frames.push(frame(item)),
            Rule::phase_block => t.phases.push(phase(item)),
            Rule::expect_block => t.expects.push(expect(item)),
            _ => {}
        }
    }
    t
}

/// `let NAME = EXPR`, visible from task `before` on (file level).
pub(super) fn let_stmt(p: P, before: usize) -> Let {
    let sp = span(&p);
    let mut inner = p.into_inner();
    inner.next(); // kw_let
    let name = ident(inner.next().expect("let name"));
    let value = expr(inner.next().expect("let value"));
    Let {
        name,
        value,
        span: sp,
        before,
    }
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
        "world" => DeclKind::World,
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
    let entries = p.into_inner().map(prop_item).collect();
    Props { entries, span: sp }
}

/// `key { ... }` or `key values...`.
pub(super) fn prop_item(q: P) -> PropEntry {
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
        touches: vec![],
        limits: vec![],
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
                let block = match body.as_rule() {
                    Rule::kw_free => ConstraintBlock {
                        free: Some(span(&body)),
                        from: None,
                        constraints: vec![],
                        span: s,
                    },
                    Rule::natural_from => {
                        let at = span(&body);
                        let path = body
                            .into_inner()
                            .nth(1)
                            .expect("natural from path")
                            .into_inner()
                            .map(ident)
                            .collect();
                        ConstraintBlock {
                            free: None,
                            from: Some((path, at)),
                            constraints: vec![],
                            span: s,
                        }
                    }
                    _ => ConstraintBlock {
                        free: None,
                        from: None,
                        constraints: body.into_inner().map(constraint).collect(),
                        span: s,
                    },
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
                let (dwell, target) = dwell_and_target(i);
                ph.untils.push(Transition {
                    cond: c,
                    dwell,
                    target: target.expect("until target"),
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
                let (dwell, target) = dwell_and_target(i);
                ph.aborts.push(Abort {
                    cond: c,
                    dwell,
                    target,
                    span: s,
                });
            }
            Rule::use_frame_stmt => ph.frames.push(ident(i.nth(1).expect("frame name"))),
            Rule::touches_stmt => ph.touches.extend(i.skip(1).map(ident)),
            Rule::limits_stmt => ph.limits.push(props(i.nth(1).expect("limits body"))),
            _ => {}
        }
    }
    ph
}

/// What follows a guard's condition: its `for DURATION` and its target
/// (an abort may have neither).
fn dwell_and_target(rest: pest::iterators::Pairs<Rule>) -> (Option<Expr>, Option<Ident>) {
    let (mut dwell, mut target) = (None, None);
    for q in rest {
        match q.as_rule() {
            Rule::dwell => dwell = q.into_inner().nth(1).map(expr),
            Rule::ident => target = Some(ident(q)),
            _ => {}
        }
    }
    (dwell, target)
}

pub(super) fn constraint(p: P) -> Constraint {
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
        Rule::path_done => Cond::PathDone(s),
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
