//! Text edits applied to a parse: the AST that parsing the edited text would
//! give, built from the unedited file's AST and a parse of each edit's text
//! alone. A batch case's `--set` overrides are a handful of values in a file
//! of kilobytes, so its file is parsed once per batch entry and each case
//! pays for parsing its values only.
//!
//! An edit says what it replaces ([`Site`]). Its text is parsed alone as
//! that node (a grammar rule), its spans moved to where it sits in the
//! edited text, every later span moved by the edit's change in length, and
//! the node put in place. When the text is not exactly one such node, or the
//! node is not where the edit says, [`splice`] gives `None` and the caller
//! parses the edited text whole: a splice is never a guess.
//!
//! Invariant (tested in `src/overrides.rs` over every example task and
//! every override of every manifest): `splice(parse(f), edits) ==
//! parse(apply(f, edits))`, spans included.

use super::ast::*;
use super::{Fragment, FragmentKind, fragment};
use crate::source::Span;

/// What an edit's text replaces or adds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Site {
    /// The expression whose span is the edit's (a value, a vector's
    /// component, an estimate, a setpoint, a speed, a timeout, a `let`).
    Expr,
    /// The values of the property whose key has this span (`stiffness 1e4
    /// N/m` → `stiffness 4e4 N/m`; none → some).
    Values { key: Span },
    /// An `estimate` added after the last value of the property whose key
    /// has this span (the edit is an insertion, ` estimate VALUE`).
    Estimate { key: Span },
    /// A property added at the start of the block whose `{` is at the
    /// edit's position minus one (the edit is an insertion, ` KEY VALUE;`).
    Prop,
    /// The constraint whose span is the edit's (`fz in [a, b]` → `fz = v`).
    Constraint,
}

/// One edit: replace `span` of the unedited text with `text`.
#[derive(Clone, Debug)]
pub(crate) struct Edit {
    pub span: Span,
    pub text: String,
    pub site: Site,
}

/// The AST of the text `base` was parsed from with `edits` applied (in any
/// order; they must not overlap), or `None` when an edit is not one node of
/// its site's kind.
pub(crate) fn splice(base: &Ast, edits: &[Edit]) -> Option<Ast> {
    let mut ast = base.clone();
    let mut order: Vec<&Edit> = edits.iter().collect();
    // last first, so an edit's position in the unedited text is still its
    // position when it is applied
    order.sort_by_key(|e| std::cmp::Reverse(e.span.start));
    for e in order {
        apply(&mut ast, e)?;
    }
    Some(ast)
}

fn apply(ast: &mut Ast, e: &Edit) -> Option<()> {
    let (a, b) = (e.span.start, e.span.end);
    // the node's text, without the spaces and `;` an insertion writes around it
    let lead = e.text.len() - e.text.trim_start().len();
    let body = e.text.trim_start().trim_end_matches(';');
    let delta = e.text.len() as isize - (b - a) as isize;
    let (kind, at, body) = match e.site {
        Site::Expr => (FragmentKind::Expr, a + lead, body),
        Site::Values { .. } => (FragmentKind::Values, a + lead, body),
        Site::Estimate { .. } => {
            let v = body.strip_prefix("estimate")?;
            let vlead = v.len() - v.trim_start().len();
            (
                FragmentKind::Expr,
                a + lead + "estimate".len() + vlead,
                v.trim_start(),
            )
        }
        Site::Prop => (FragmentKind::Prop, a + lead, body),
        Site::Constraint => (FragmentKind::Constraint, a + lead, body),
    };
    let node = fragment(kind, body, at)?;
    let insertion = a == b;
    shift(ast, b, delta, insertion);
    // the replaced node, after the shift: it starts where it did and ends
    // where the new text ends
    let replaced = Span::new(a, (b as isize + delta) as usize);
    let done = match (e.site, node) {
        (Site::Expr, Fragment::Expr(x)) => put_expr(ast, replaced, x),
        (Site::Constraint, Fragment::Constraint(c)) => put_constraint(ast, replaced, c),
        (Site::Values { key }, Fragment::Values(vs)) => {
            let end = vs.last().map(|v| v.span.end)?;
            let mut vs = Some(vs);
            with_prop(ast, key, &mut |p| {
                let Some(vs) = vs.take() else { return false };
                p.values = vs;
                if insertion && p.span.end == a {
                    p.span.end = end;
                }
                true
            })
        }
        (Site::Estimate { key }, Fragment::Expr(x)) => {
            let mut x = Some(x);
            with_prop(ast, key, &mut |p| {
                if p.estimate.is_some() {
                    return false;
                }
                let Some(x) = x.take() else { return false };
                if p.span.end == a {
                    p.span.end = x.span.end;
                }
                p.estimate = Some(x);
                true
            })
        }
        (Site::Prop, Fragment::Prop(entry)) => {
            let mut entry = Some(entry);
            each_props(ast, &mut |p| {
                if p.span.start + 1 != a {
                    return false;
                }
                let Some(e) = entry.take() else { return false };
                p.entries.insert(0, e);
                true
            })
        }
        _ => false,
    };
    done.then_some(())
}

/// Move every span for the replacement of `a..b` (an insertion when `a == b`) by a text `delta` bytes
/// longer: what starts at or after `b` moves; what ends after `b` (or at
/// `b`, for a replacement: it contains the replaced text) grows.
fn shift(ast: &mut Ast, b: usize, delta: isize, insertion: bool) {
    let mv = |x: &mut usize| *x = (*x as isize + delta) as usize;
    ast.each_span(&mut |s: &mut Span| {
        if s.start >= b {
            mv(&mut s.start);
        }
        if s.end > b || (s.end == b && !insertion) {
            mv(&mut s.end);
        }
    });
}

/// Put `new` in place of the outermost expression with this span, in the
/// task statements, the `let`s and vector components; false when there is none.
fn put_expr(ast: &mut Ast, span: Span, new: Expr) -> bool {
    fn put(x: &mut Expr, span: Span, new: &mut Option<Expr>) -> bool {
        if x.span == span
            && let Some(n) = new.take()
        {
            *x = n;
            return true;
        }
        if x.span.start > span.start || x.span.end < span.end {
            return false;
        }
        match &mut x.kind {
            ExprKind::Vector { items, .. } => items.iter_mut().any(|i| put(i, span, new)),
            _ => false,
        }
    }
    let mut new = Some(new);
    let mut lets = ast.lets.iter_mut();
    if lets.any(|l| put(&mut l.value, span, &mut new)) {
        return true;
    }
    for t in &mut ast.tasks {
        if t.span.start > span.start || t.span.end < span.end {
            continue;
        }
        if t.lets.iter_mut().any(|l| put(&mut l.value, span, &mut new)) {
            return true;
        }
        t.exprs_mut(&mut |x| {
            if new.is_some() {
                put(x, span, &mut new);
            }
        });
    }
    new.is_none()
}

fn put_constraint(ast: &mut Ast, span: Span, new: Constraint) -> bool {
    let c = ast
        .tasks
        .iter_mut()
        .flat_map(|t| &mut t.phases)
        .flat_map(|ph| ph.natural.iter_mut().chain(&mut ph.artificial))
        .flat_map(|b| &mut b.constraints)
        .find(|c| c.span() == span);
    c.map(|c| *c = new).is_some()
}

/// Call `f` on the props blocks of the declarations and phases, outermost
/// first, until it returns true (then true).
fn each_props(ast: &mut Ast, f: &mut dyn FnMut(&mut Props) -> bool) -> bool {
    fn walk(p: &mut Props, f: &mut dyn FnMut(&mut Props) -> bool) -> bool {
        if f(p) {
            return true;
        }
        p.entries.iter_mut().any(|e| match e {
            PropEntry::Block { props, .. } => walk(props, f),
            PropEntry::Prop(_) => false,
        })
    }
    ast.tasks.iter_mut().any(|t| {
        t.decls.iter_mut().any(|d| walk(&mut d.props, f))
            || t.phases.iter_mut().any(|ph| {
                ph.gains
                    .iter_mut()
                    .chain(&mut ph.limits)
                    .any(|g| walk(g, f))
            })
    })
}

/// Call `f` on the property whose key has this span; false when there is none.
fn with_prop(ast: &mut Ast, key: Span, f: &mut dyn FnMut(&mut Prop) -> bool) -> bool {
    each_props(ast, &mut |ps| {
        ps.entries.iter_mut().any(|e| match e {
            PropEntry::Prop(p) if p.key.span == key => f(p),
            _ => false,
        })
    })
}

/// Every span of a node, for [`shift`] and [`offset`]. The struct impls
/// destructure every field, so a field added to the AST without a line here
/// does not compile.
pub(super) trait Spans {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span));
}

/// Move every span of a node parsed alone by `by` bytes, to where it sits in
/// the file.
pub(super) fn offset(node: &mut impl Spans, by: usize) {
    node.each_span(&mut |s| {
        s.start += by;
        s.end += by;
    });
}

impl Spans for Span {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        f(self)
    }
}

impl<T: Spans> Spans for Vec<T> {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        for x in self {
            x.each_span(f);
        }
    }
}

impl<T: Spans> Spans for Option<T> {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        if let Some(x) = self {
            x.each_span(f);
        }
    }
}

impl<T: Spans> Spans for Box<T> {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        (**self).each_span(f);
    }
}

impl<A: Spans, B: Spans> Spans for (A, B) {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        self.0.each_span(f);
        self.1.each_span(f);
    }
}

/// Leaves without a span.
macro_rules! no_spans {
    ($($t:ty),*) => {$(
        impl Spans for $t {
            fn each_span(&mut self, _: &mut dyn FnMut(&mut Span)) {}
        }
    )*};
}
no_spans!(String, f64, bool, usize, DeclKind, CmpOp, BinOp);

/// Structs: every field named (none left to `..`).
macro_rules! struct_spans {
    ($($t:ident { $($f:ident),* })*) => {$(
        impl Spans for $t {
            fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
                let $t { $($f),* } = self;
                $($f.each_span(f);)*
            }
        }
    )*};
}
struct_spans! {
    Ident { name, span }
    Ast { lets, tasks }
    Let { name, value, span, before }
    Task { name, span, docs, lets, decls, frames, phases, expects }
    StrLit { value, span }
    Decl { kind, kind_span, name, type_name, props, span }
    Props { entries, span }
    Prop { key, values, estimate, within, span }
    FrameDecl { name, axes, props, span }
    FrameAxis { axis, dir, span }
    PhaseDecl { name, span, docs, natural, artificial, controllers, gains, untils, timeouts,
        aborts, frames, touches, limits }
    ConstraintBlock { free, from, constraints, span }
    Transition { cond, dwell, target, span }
    Timeout { after, target, span }
    Abort { cond, dwell, target, span }
    ExpectBlock { items, span }
    Expr { kind, span }
    UnitText { text, span, known }
}

impl Spans for PropEntry {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            PropEntry::Prop(p) => p.each_span(f),
            PropEntry::Block { name, props } => {
                name.each_span(f);
                props.each_span(f);
            }
        }
    }
}

impl Spans for Within {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            Within::Factor { value: _, span } => span.each_span(f),
            Within::Range(e) => e.each_span(f),
        }
    }
}

impl Spans for Constraint {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            Constraint::Eq { lhs, rhs, span } => {
                lhs.each_span(f);
                rhs.each_span(f);
                span.each_span(f);
            }
            Constraint::Range {
                var,
                range,
                prefer,
                span,
            } => {
                var.each_span(f);
                range.each_span(f);
                prefer.each_span(f);
                span.each_span(f);
            }
            Constraint::Path {
                plane,
                shapes,
                speed,
                span,
            } => {
                plane.each_span(f);
                shapes.each_span(f);
                speed.each_span(f);
                span.each_span(f);
            }
            Constraint::Friction {
                vars,
                rhs,
                stick: _,
                span,
            } => {
                vars.each_span(f);
                rhs.each_span(f);
                span.each_span(f);
            }
        }
    }
}

impl Spans for Shape {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            Shape::Polyline { points, span } => {
                points.each_span(f);
                span.each_span(f);
            }
            Shape::Arc {
                center,
                radius,
                from,
                to,
                span,
            } => {
                for e in [center, radius, from, to] {
                    e.each_span(f);
                }
                span.each_span(f);
            }
        }
    }
}

impl Spans for Cond {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            Cond::Or(cs, span) | Cond::And(cs, span) => {
                cs.each_span(f);
                span.each_span(f);
            }
            Cond::Cmp {
                lhs,
                op: _,
                rhs,
                span,
            } => {
                lhs.each_span(f);
                rhs.each_span(f);
                span.each_span(f);
            }
            Cond::PathDone(span) => span.each_span(f),
        }
    }
}

impl Spans for Scope {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            Scope::During(i) | Scope::In(i) => i.each_span(f),
        }
    }
}

impl Spans for Expectation {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            Expectation::Reach {
                phase,
                within,
                span,
            } => {
                phase.each_span(f);
                within.each_span(f);
                span.each_span(f);
            }
            Expectation::No { what, scopes, span } => {
                what.each_span(f);
                scopes.each_span(f);
                span.each_span(f);
            }
            Expectation::Stat {
                stat,
                signal,
                op: _,
                value,
                scopes,
                span,
            } => {
                stat.each_span(f);
                signal.each_span(f);
                value.each_span(f);
                scopes.each_span(f);
                span.each_span(f);
            }
        }
    }
}

impl Spans for ExprKind {
    fn each_span(&mut self, f: &mut dyn FnMut(&mut Span)) {
        match self {
            ExprKind::Number { value: _, unit } => unit.each_span(f),
            ExprKind::Vector { items, unit } => {
                items.each_span(f);
                unit.each_span(f);
            }
            ExprKind::Path(p) => p.each_span(f),
            ExprKind::Call { name, args } => {
                name.each_span(f);
                args.each_span(f);
            }
            ExprKind::Abs(x) | ExprKind::Neg(x) => x.each_span(f),
            ExprKind::Bin { op: _, lhs, rhs } => {
                lhs.each_span(f);
                rhs.each_span(f);
            }
            ExprKind::Pow { base, exp } => {
                base.each_span(f);
                exp.each_span(f);
            }
            ExprKind::Text(_) => {}
        }
    }
}
