//! The declaration checker: a props block against its [`schema`](super::schema),
//! every property's dimension, arity and physical range, and `estimate` /
//! `within` where allowed. The result is keyed by property name; the keys
//! never leave analysis (the resolver turns them into typed specs).

use super::eval::Eval;
use super::schema::{Range, Shape, Spec};
use crate::diagnostic::Diagnostic;
use crate::model::formula::Formula;
use crate::model::spec::Uncertain;
use crate::model::text::fmt_num;
use crate::model::units::Dim;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{self, Expr, ExprKind, PropEntry, Props, Within};
use std::collections::BTreeMap;

use Range::*;
use Shape::*;

/// SI values of a block's properties by key, and where each was written.
#[derive(Clone, Debug, Default)]
pub(super) struct Params {
    pub(super) values: BTreeMap<String, Vec<f64>>,
    pub(super) spans: BTreeMap<String, Span>,
}

impl Params {
    pub(super) fn get(&self, key: &str) -> Option<&[f64]> {
        self.values.get(key).map(|v| v.as_slice())
    }
    pub(super) fn scalar(&self, key: &str) -> Option<f64> {
        self.get(key).and_then(|v| v.first().copied())
    }
    pub(super) fn vec3(&self, key: &str) -> Option<[f64; 3]> {
        self.get(key).and_then(|v| v.try_into().ok())
    }
    pub(super) fn vec2(&self, key: &str) -> Option<[f64; 2]> {
        self.get(key).and_then(|v| v.try_into().ok())
    }
    pub(super) fn span(&self, key: &str) -> Option<Span> {
        self.spans.get(key).copied()
    }
}

/// An uncertain parameter's `estimate` and `within` bound (estimate / true), as written.
pub(super) struct Estimate {
    pub(super) estimate: Option<Vec<f64>>,
    pub(super) bounds: Option<[f64; 2]>,
    pub(super) span: Span,
}

/// Checked values of one props block.
#[derive(Default)]
pub(super) struct Checked {
    pub(super) params: Params,
    /// key → (estimate, ratio bounds estimate/true)
    pub(super) estimates: BTreeMap<String, Estimate>,
    pub(super) curves: BTreeMap<String, Formula>,
    /// key → text and where it was written (a file, a link's name).
    pub(super) texts: BTreeMap<String, (String, Span)>,
    pub(super) blocks: BTreeMap<String, Checked>,
}

/// Check a props block against a schema and the allowed sub-blocks.
pub(super) fn check(
    props: &Props,
    schema: &[Spec],
    blocks: &[(&'static str, &[Spec])],
    what: &str,
    owner_span: Span,
    ev: &mut Eval,
) -> Checked {
    let mut out = Checked::default();
    let mut seen: BTreeMap<String, Span> = BTreeMap::new();
    let mut suggested: Vec<&str> = Vec::new();
    for entry in &props.entries {
        match entry {
            PropEntry::Block { name, props } => {
                let Some((_, sub)) = blocks.iter().find(|(n, _)| *n == name.name) else {
                    suggested.extend(unknown(ev, &name.name, name.span, what, schema, blocks));
                    continue;
                };
                if let Some(prev) = seen.insert(name.name.clone(), name.span) {
                    duplicate(ev, &name.name, name.span, prev);
                    continue;
                }
                let c = check(
                    props,
                    sub,
                    &[],
                    &format!("{what} {}", name.name),
                    name.span,
                    ev,
                );
                out.blocks.insert(name.name.clone(), c);
            }
            PropEntry::Prop(pr) => {
                let Some(spec) = schema.iter().find(|s| s.key == pr.key.name) else {
                    suggested.extend(unknown(ev, &pr.key.name, pr.key.span, what, schema, blocks));
                    continue;
                };
                if let Some(prev) = seen.insert(pr.key.name.clone(), pr.key.span) {
                    duplicate(ev, &pr.key.name, pr.key.span, prev);
                    continue;
                }
                prop(pr, spec, &mut out, ev);
            }
        }
    }
    for spec in schema.iter().filter(|s| s.required) {
        // a misspelt key already got a "did you mean" for this one
        if !seen.contains_key(spec.key) && !suggested.contains(&spec.key) {
            ev.diags.push(
                Diagnostic::new(
                    rules::MISSING,
                    owner_span,
                    format!("{what} is missing `{}`", spec.key),
                )
                .primary(format!("needs `{}`", spec.key))
                .help(format!("add `{} ...`: {}", spec.key, spec.doc)),
            );
        }
    }
    out
}

/// Report an unknown key; returns the suggested key, if any.
fn unknown(
    ev: &mut Eval,
    key: &str,
    span: Span,
    what: &str,
    schema: &[Spec],
    blocks: &[(&'static str, &[Spec])],
) -> Option<&'static str> {
    let names: Vec<&'static str> = schema
        .iter()
        .map(|s| s.key)
        .chain(blocks.iter().map(|b| b.0))
        .collect();
    let suggestion = crate::model::text::suggest(key, names.iter().copied());
    let d = Diagnostic::new(
        rules::UNKNOWN_PROPERTY,
        span,
        format!("{what} has no property `{key}`"),
    )
    .primary("unknown");
    ev.diags.push(match suggestion {
        Some(s) => d.help(format!("did you mean `{s}`?")).replace_with(s),
        None => d.help(format!("{what} takes: {}", names.join(", "))),
    });
    suggestion
}

fn duplicate(ev: &mut Eval, key: &str, span: Span, prev: Span) {
    ev.diags.push(
        Diagnostic::new(rules::DUPLICATE, span, format!("`{key}` is declared twice"))
            .primary("declared again here")
            .label(prev, "first declared here")
            .help("remove one of the two"),
    );
}

fn values(pr: &ast::Prop, exprs: &[Expr], spec: &Spec, ev: &mut Eval) -> Option<Vec<f64>> {
    let span = exprs
        .first()
        .map(|e| e.span.to(exprs.last().map(|l| l.span).unwrap_or(e.span)))
        .unwrap_or(pr.key.span);
    match spec.shape {
        Scalar(d) | Vector(d, _) => {
            if exprs.len() != 1 {
                ev.diags.push(
                    Diagnostic::new(
                        rules::DIMENSION,
                        span,
                        format!("`{}` takes one value, found {}", spec.key, exprs.len()),
                    )
                    .help(spec.doc),
                );
                return None;
            }
            match spec.shape {
                Vector(_, n) => ev.vector(&exprs[0], n, d, spec.key),
                _ => ev.scalar(&exprs[0], d, spec.key).map(|v| vec![v]),
            }
        }
        Values(dims) => {
            if exprs.len() != dims.len() {
                let list: Vec<String> = dims.iter().map(|d| d.to_string()).collect();
                ev.diags.push(
                    Diagnostic::new(
                        rules::DIMENSION,
                        span,
                        format!(
                            "`{}` takes {} values: {}",
                            spec.key,
                            dims.len(),
                            list.join(", ")
                        ),
                    )
                    .help(spec.doc),
                );
                return None;
            }
            let mut out = Vec::new();
            for (e, d) in exprs.iter().zip(dims) {
                out.push(ev.scalar(e, *d, spec.key)?);
            }
            Some(out)
        }
        Curve | Text => None,
        List(d) => {
            if exprs.len() != 1 {
                ev.diags.push(
                    Diagnostic::new(
                        rules::DIMENSION,
                        span,
                        format!(
                            "`{}` takes one list, found {} values",
                            spec.key,
                            exprs.len()
                        ),
                    )
                    .help(format!(
                        "write `{} [… , …]` with one unit after the bracket",
                        spec.key
                    )),
                );
                return None;
            }
            ev.list(&exprs[0], d, spec.key)
        }
    }
}

/// A text property: one string, or one bare name.
fn text(pr: &ast::Prop, spec: &Spec, out: &mut Checked, ev: &mut Eval) {
    let value = match pr.values.as_slice() {
        [e] => match &e.kind {
            ExprKind::Text(t) => Some((t.clone(), e.span)),
            ExprKind::Path(names) => Some((
                names
                    .iter()
                    .map(|n| n.name.as_str())
                    .collect::<Vec<_>>()
                    .join("."),
                e.span,
            )),
            _ => None,
        },
        _ => None,
    };
    match value {
        Some(v) => {
            out.params.spans.insert(spec.key.to_string(), pr.span);
            out.texts.insert(spec.key.to_string(), v);
        }
        None => ev.diags.push(
            Diagnostic::new(
                rules::DIMENSION,
                pr.span,
                format!("`{}` takes a name or a string", spec.key),
            )
            .help(format!("write `{} \"…\"`: {}", spec.key, spec.doc)),
        ),
    }
}

fn prop(pr: &ast::Prop, spec: &Spec, out: &mut Checked, ev: &mut Eval) {
    if let Text = spec.shape {
        return text(pr, spec, out, ev);
    }
    if let Curve = spec.shape {
        if let Some(f) = pr.values.first().and_then(|e| formula(e, ev)) {
            out.curves.insert(spec.key.to_string(), f);
            out.params.spans.insert(spec.key.to_string(), pr.span);
        }
        return;
    }
    if !spec.uncertain && (pr.estimate.is_some() || pr.within.is_some()) {
        let span = pr.estimate.as_ref().map(|e| e.span).or(match &pr.within {
            Some(Within::Factor { span, .. }) => Some(*span),
            Some(Within::Range(e)) => Some(e.span),
            None => None,
        });
        ev.diags.push(
            Diagnostic::new(rules::UNKNOWN_PROPERTY, span.unwrap_or(pr.span), format!("`{}` takes no estimate or bound", spec.key))
                .help("estimates and bounds belong to uncertain parameters: mass, inertia, link masses, stiffness"),
        );
    }
    let Some(vals) = values(pr, &pr.values, spec, ev) else {
        return;
    };
    if !in_range(&vals, spec.range, pr.span, spec.key, ev) {
        return;
    }
    let vals = if let Direction = spec.range {
        normalize(vals)
    } else {
        vals
    };
    out.params.spans.insert(spec.key.to_string(), pr.span);
    out.params.values.insert(spec.key.to_string(), vals.clone());
    if spec.uncertain {
        let est = pr
            .estimate
            .as_ref()
            .and_then(|e| values(pr, std::slice::from_ref(e), spec, ev));
        if let Some(e) = &est {
            in_range(e, spec.range, pr.span, spec.key, ev);
        }
        let bounds = pr.within.as_ref().and_then(|w| within(w, ev));
        if est.is_some() || bounds.is_some() {
            out.estimates.insert(
                spec.key.to_string(),
                Estimate {
                    estimate: est,
                    bounds,
                    span: pr.span,
                },
            );
        }
    }
}

fn within(w: &Within, ev: &mut Eval) -> Option<[f64; 2]> {
    let (b, span) = match w {
        Within::Factor { value, span } => {
            if !(value.is_finite() && *value >= 1.0) {
                ev.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        *span,
                        "a factor bound must be at least 1".to_string(),
                    )
                    .help(
                        "`within x2` means the true value is between half and twice the estimate",
                    ),
                );
                return None;
            }
            ([1.0 / value, *value], *span)
        }
        Within::Range(e) => {
            // `within 2`: a number, where a factor `x2` or a range was meant
            if let ExprKind::Number { value, unit: None } = &e.kind {
                ev.diags.push(
                    Diagnostic::new(
                        rules::DIMENSION,
                        e.span,
                        format!("`within {}` is neither a factor nor a range", fmt_num(*value)),
                    )
                    .help(format!(
                        "write `within x{}` (the true value between 1/{} and {} times the estimate) or `within [lo, hi]` (bounds on estimate / true)",
                        fmt_num(*value),
                        fmt_num(*value),
                        fmt_num(*value)
                    )),
                );
                return None;
            }
            (
                <[f64; 2]>::try_from(ev.vector(e, 2, Dim::NONE, "within")?).ok()?,
                e.span,
            )
        }
    };
    if !(b[0] > 0.0 && b[0] <= 1.0 && b[1] >= 1.0) {
        ev.diags.push(
            Diagnostic::new(rules::OUT_OF_RANGE, span, format!("the bound [{}, {}] on estimate/true must contain 1", b[0], b[1]))
                .help("write the bound on the ratio estimate / true, e.g. `within [2/3, 3/2]` or `within x2`"),
        );
        return None;
    }
    Some(b)
}

fn in_range(vals: &[f64], r: Range, span: Span, key: &str, ev: &mut Eval) -> bool {
    let up_to;
    let bad = match r {
        Any => None,
        Positive => vals.iter().find(|v| **v <= 0.0).map(|_| "positive"),
        PositiveUpTo(max, text) => {
            up_to = format!("positive and at most {text}");
            vals.iter()
                .find(|v| **v <= 0.0 || **v > max)
                .map(|_| up_to.as_str())
        }
        NonNegative => vals.iter().find(|v| **v < 0.0).map(|_| "non-negative"),
        Direction => {
            (vals.iter().map(|v| v * v).sum::<f64>() < 1e-24).then_some("a non-zero direction")
        }
    };
    match bad {
        Some(word) => {
            ev.diags.push(
                Diagnostic::new(rules::OUT_OF_RANGE, span, format!("`{key}` must be {word}")).primary("out of range").help(format!("`{key}` is a physical quantity that must be {word}; check the sign and the value")),
            );
            false
        }
        None => true,
    }
}

fn normalize(v: Vec<f64>) -> Vec<f64> {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.into_iter().map(|x| x / n).collect()
}

/// Build a formula in `s` (a length) whose value is a length.
fn formula(e: &Expr, ev: &mut Eval) -> Option<Formula> {
    let (f, d) = formula_dim(e, ev)?;
    if d != Dim::LENGTH && !(d.is_none() && f == Formula::Const(0.0)) {
        ev.diags.push(
            Diagnostic::new(rules::DIMENSION, e.span, format!("a curve coordinate must be a length, found {d}"))
                .help("write the curve in terms of `s` (a length), e.g. `curve_y 5 mm * sin(2 * pi * s / 100 mm)`"),
        );
        return None;
    }
    Some(f)
}

fn formula_dim(e: &Expr, ev: &mut Eval) -> Option<(Formula, Dim)> {
    use Formula as F;
    let b = Box::new;
    Some(match &e.kind {
        ExprKind::Path(p) if p.len() == 1 && p[0].name == "s" => (F::Param, Dim::LENGTH),
        ExprKind::Neg(x) => {
            let (f, d) = formula_dim(x, ev)?;
            (F::Neg(b(f)), d)
        }
        ExprKind::Bin { op, lhs, rhs } => {
            let (l, ld) = formula_dim(lhs, ev)?;
            let (r, rd) = formula_dim(rhs, ev)?;
            use crate::syntax::ast::BinOp::*;
            match op {
                Add | Sub => {
                    if ld != rd {
                        ev.diags.push(Diagnostic::new(
                            rules::DIMENSION,
                            e.span,
                            format!("cannot add {ld} and {rd}"),
                        ));
                        return None;
                    }
                    (
                        if *op == Add {
                            F::Add(b(l), b(r))
                        } else {
                            F::Sub(b(l), b(r))
                        },
                        ld,
                    )
                }
                Mul => (F::Mul(b(l), b(r)), ld.times(rd)),
                Div => (F::Div(b(l), b(r)), ld.per(rd)),
            }
        }
        ExprKind::Pow { base, exp } => {
            let (f, d) = formula_dim(base, ev)?;
            let n = ev.scalar(exp, Dim::NONE, "exponent")?;
            if n.fract() != 0.0 {
                ev.diags.push(Diagnostic::new(
                    rules::DIMENSION,
                    exp.span,
                    "curve exponents must be integers".to_string(),
                ));
                return None;
            }
            (F::Powi(b(f), n as i32), d.powi(n as i8))
        }
        ExprKind::Call { name, args } if args.len() == 1 => {
            let (f, d) = formula_dim(&args[0], ev)?;
            let trig = matches!(name.name.as_str(), "sin" | "cos");
            if name.name == "sqrt" {
                return Some((F::Sqrt(b(f)), Dim(d.0.map(|x| x / 2))));
            }
            if !(d.is_none() || trig && d == Dim::ANGLE) {
                ev.diags.push(Diagnostic::new(
                    rules::DIMENSION,
                    args[0].span,
                    format!(
                        "`{}` expects a dimensionless argument, found {d}",
                        name.name
                    ),
                ));
                return None;
            }
            match name.name.as_str() {
                "sin" => (F::Sin(b(f)), Dim::NONE),
                "cos" => (F::Cos(b(f)), Dim::NONE),
                "exp" => (F::Exp(b(f)), Dim::NONE),
                _ => {
                    ev.diags.push(
                        Diagnostic::new(
                            rules::UNRESOLVED,
                            name.span,
                            format!("unknown curve function `{}`", name.name),
                        )
                        .help("curves use sin, cos, sqrt, exp"),
                    );
                    return None;
                }
            }
        }
        _ => match ev.constant(e)? {
            super::eval::Val::Q(q) => (F::Const(q.value), q.dim),
            _ => {
                ev.diags.push(Diagnostic::new(
                    rules::DIMENSION,
                    e.span,
                    "a curve coordinate is a scalar".to_string(),
                ));
                return None;
            }
        },
    })
}

/// Combine a true value with its estimate and bound from the same prop or a
/// `model` block; the span is where the estimate or bound was written (the
/// value's own when neither was), which TF0506 points at.
pub(super) fn uncertain(
    key: &str,
    main: &Checked,
    model: Option<&Checked>,
) -> Option<(Uncertain, Span)> {
    let value = main.params.scalar(key)?;
    let mut estimate = value;
    let mut bounds = [1.0, 1.0];
    let mut span = main.params.span(key).unwrap_or_default();
    if let Some(model) = model
        && let Some(v) = model.params.scalar(key)
    {
        estimate = v;
        span = model.params.span(key).unwrap_or(span);
    }
    for c in [Some(main), model].into_iter().flatten() {
        if let Some(Estimate {
            estimate: est,
            bounds: b,
            span: s,
        }) = c.estimates.get(key)
        {
            if let Some(e) = est.as_ref().and_then(|e| e.first()) {
                estimate = *e;
            }
            if let Some(b) = b {
                bounds = *b;
            }
            span = *s;
        }
    }
    Some((
        Uncertain {
            value,
            estimate,
            ratio_bounds: bounds,
        },
        span,
    ))
}
