//! `LHS = RHS`: a vector shorthand (`v = [..] mm/s`), a single axis given a
//! setpoint (`vz = -5 mm/s`, `fz = ramp(0, -10, 0.5) N`), or a linear relation
//! over several axes (`vz = 0.5 mm/rev * wz`, the screw of section 7.1).

use super::{PhaseRows, push, unit_row};
use crate::analysis::Ctx;
use crate::analysis::eval::{self, Lv, Val};
use crate::diagnostic::Diagnostic;
use crate::model::axis::{VarKind, axis_var, var_name, vector_var};
use crate::model::task::*;
use crate::model::units::Dim;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{Expr, ExprKind};

/// One `=` constraint and where it was written.
pub(super) struct Eq<'a> {
    pub(super) lhs: &'a Expr,
    pub(super) rhs: &'a Expr,
    pub(super) span: Span,
    pub(super) origin: Origin,
    pub(super) text: String,
}

pub(super) fn eq(ctx: &mut Ctx, c: Eq<'_>, out: &mut PhaseRows) {
    if let Some(id) = c.lhs.as_ident()
        && let Some((kind, first)) = vector_var(&id.name)
    {
        vector(ctx, &id.name, kind, first, c, out);
        return;
    }
    // single variable = setpoint (constant or ramp): the common case, best messages
    if let Some(id) = c.lhs.as_ident()
        && let Some((kind, axis, dim)) = axis_var(&id.name)
        && !mentions_var(c.rhs)
    {
        if let Some(setpoint) = setpoint(ctx, &id.name, dim, c.rhs) {
            push(
                out,
                kind,
                c.origin,
                unit_row(axis),
                setpoint,
                c.text,
                c.span,
            );
        }
        return;
    }
    linear(ctx, c, out);
}

/// `v = [..] mm/s`, `w = 0`, `f = [..] N`, `tau = 0`, `p = [..] mm`: three
/// rows, one per axis.
fn vector(ctx: &mut Ctx, name: &str, kind: VarKind, first: usize, c: Eq<'_>, out: &mut PhaseRows) {
    let dim = axis_var(var_name(kind, first))
        .map(|x| x.2)
        .unwrap_or(Dim::NONE);
    let Some(vals) = ctx.ev().vector(c.rhs, 3, dim, name) else {
        return;
    };
    for (k, v) in vals.into_iter().enumerate() {
        push(
            out,
            kind,
            c.origin,
            unit_row(first + k),
            Setpoint::Constant { value: v },
            c.text.clone(),
            c.span,
        );
    }
}

/// The right-hand side of `AXIS = ...` when it names no axis variable: a
/// constant, or `ramp(FROM, TO, DURATION)`.
fn setpoint(ctx: &mut Ctx, var: &str, dim: Dim, rhs: &Expr) -> Option<Setpoint> {
    let ExprKind::Call { name, args } = &rhs.kind else {
        let value = ctx.ev().scalar(rhs, dim, var)?;
        return Some(Setpoint::Constant { value });
    };
    if name.name != "ramp" {
        let value = ctx.ev().scalar(rhs, dim, var)?;
        return Some(Setpoint::Constant { value });
    }
    if args.len() != 3 {
        ctx.diags.push(
            Diagnostic::new(
                rules::BAD_CONSTRAINT,
                rhs.span,
                "`ramp` takes three arguments".to_string(),
            )
            .help(format!("write `{var} = ramp(FROM, TO, DURATION)`")),
        );
        return None;
    }
    let from = ctx.ev().scalar(&args[0], dim, var);
    let to = ctx.ev().scalar(&args[1], dim, var);
    let d = ctx.ev().scalar(&args[2], Dim::TIME, "ramp duration");
    let (Some(from), Some(to), Some(duration)) = (from, to, d) else {
        return None;
    };
    if duration <= 0.0 {
        ctx.diags.push(
            Diagnostic::new(
                rules::OUT_OF_RANGE,
                args[2].span,
                "a ramp's duration must be positive".to_string(),
            )
            .help("write `ramp(FROM, TO, DURATION)` with DURATION > 0, e.g. `0.5 s`"),
        );
        return None;
    }
    Some(Setpoint::Ramp { from, to, duration })
}

/// A linear relation: `coef · x = constant` with both sides linear in the
/// axis variables of one kind (motion or wrench) and of one dimension.
fn linear(ctx: &mut Ctx, c: Eq<'_>, out: &mut PhaseRows) {
    let (l, r) = (ctx.ev().linear(c.lhs), ctx.ev().linear(c.rhs));
    let (Some(l), Some(r)) = (l, r) else { return };
    let (Some(l), Some(r)) = (as_lin(l), as_lin(r)) else {
        bad(
            ctx,
            c.span,
            "a list on one side of `=` needs a vector variable on the other",
            "write `v = [...] mm/s` or `f = [...] N`, or one axis at a time",
        );
        return;
    };
    let (Some(lk), Some(rk)) = (l.kind.or(r.kind), r.kind.or(l.kind)) else {
        bad(
            ctx,
            c.span,
            "this constraint names no axis variable",
            "a constraint fixes an axis variable: `vz = -5 mm/s`, `vz = 0.5 mm/rev * wz`",
        );
        return;
    };
    if lk != rk {
        ctx.diags.push(
            Diagnostic::new(
                rules::BAD_CONSTRAINT,
                c.span,
                "this constraint mixes motion and force variables".to_string(),
            )
            .label(c.lhs.span, "one kind here")
            .label(c.rhs.span, "another kind here")
            .help("a constraint is over motion variables or over force variables, not both"),
        );
        return;
    }
    // a bare zero (`vz - 0.5 mm/rev * wz = 0`) has every dimension
    let bare_zero = |x: &super::super::eval::Lin| {
        x.constant == 0.0
            && x.coef.iter().all(|c| *c == 0.0)
            && x.dim.is_none_or(|d| d == Dim::NONE)
    };
    if let (Some(a), Some(b)) = (l.dim, r.dim)
        && !bare_zero(&l)
        && !bare_zero(&r)
    {
        // a wrench relation may mix forces and torques (N vs N·m/rad)
        let same = if lk == VarKind::Wrench {
            a.without_angle() == b.without_angle()
        } else {
            a == b
        };
        if !same {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DIMENSION,
                    c.span,
                    format!("the two sides of `=` differ: {a} and {b}"),
                )
                .label(c.lhs.span, format!("{a}"))
                .label(c.rhs.span, format!("{b}"))
                .help("both sides of a constraint must have the same dimension"),
            );
            return;
        }
    }
    let coef: [f64; 6] = std::array::from_fn(|i| l.coef[i] - r.coef[i]);
    let setpoint = Setpoint::Constant {
        value: r.constant - l.constant,
    };
    push(out, lk, c.origin, coef, setpoint, c.text, c.span);
}

/// A side of `=` as a linear form; a constant quantity is a form with no
/// variables, a list is not a form.
fn as_lin(v: Lv) -> Option<eval::Lin> {
    match v {
        Lv::L(l) => Some(l),
        Lv::C(Val::Q(q)) => Some(eval::Lin {
            coef: [0.0; 6],
            kind: None,
            constant: q.value,
            dim: Some(q.dim),
        }),
        Lv::C(Val::List(..)) => None,
    }
}

fn bad(ctx: &mut Ctx, span: Span, message: &str, help: &str) {
    ctx.diags.push(
        Diagnostic::new(rules::BAD_CONSTRAINT, span, message.to_string()).help(help.to_string()),
    );
}

fn mentions_var(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Path(p) => p.len() == 1 && axis_var(&p[0].name).is_some(),
        ExprKind::Number { .. } | ExprKind::Text(_) => false,
        ExprKind::Vector { items, .. } => items.iter().any(mentions_var),
        ExprKind::Call { args, .. } => args.iter().any(mentions_var),
        ExprKind::Abs(x) | ExprKind::Neg(x) => mentions_var(x),
        ExprKind::Bin { lhs, rhs, .. } => mentions_var(lhs) || mentions_var(rhs),
        ExprKind::Pow { base, exp } => mentions_var(base) || mentions_var(exp),
    }
}
