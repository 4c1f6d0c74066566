//! Conditions, transitions, timeouts and aborts, resolved: signals typed,
//! thresholds in SI, targets as [`PhaseRef`]s. A target that names no phase
//! is TF0401 here. Whether a guard can fire, and whether the phase graph
//! reaches `done`, is for the lints (TF0402–TF0405).

use super::Ctx;
use crate::diagnostic::Diagnostic;
use crate::model::axis::{axis_var, var_name, vector_var};
use crate::model::task::*;
use crate::model::units::Dim;
use crate::rules;
use crate::syntax::ast::{self, CmpOp, Cond, Expr, ExprKind};

/// The terminal phases every task has.
pub(super) const TERMINAL: [&str; 2] = ["done", "fail"];

pub(super) fn cmp(op: CmpOp) -> Cmp {
    match op {
        CmpOp::Lt => Cmp::Lt,
        CmpOp::Le => Cmp::Le,
        CmpOp::Gt => Cmp::Gt,
        CmpOp::Ge => Cmp::Ge,
    }
}

fn flip(c: Cmp) -> Cmp {
    match c {
        Cmp::Lt => Cmp::Gt,
        Cmp::Le => Cmp::Ge,
        Cmp::Gt => Cmp::Lt,
        Cmp::Ge => Cmp::Le,
    }
}

/// A signal expression: `fz`, `|fx|`, `|f|`, `t`, `time`, and its dimension.
pub(super) fn signal(envs: &[Environment], e: &Expr) -> Option<(Signal, Dim)> {
    let (inner, abs) = match &e.kind {
        ExprKind::Abs(x) => (x.as_ref(), true),
        _ => (e, false),
    };
    if let ExprKind::Path(parts) = &inner.kind
        && let [owner, what] = parts.as_slice()
        && !abs
    {
        return joint_signal(envs, &owner.name, &what.name);
    }
    let name = &inner.as_ident()?.name;
    if let Some((var, axis, dim)) = axis_var(name) {
        return Some((Signal::Axis { var, axis, abs }, dim));
    }
    if abs && let Some((var, first_axis)) = vector_var(name) {
        let dim = axis_var(var_name(var, first_axis))?.2;
        return Some((Signal::Norm { var, first_axis }, dim));
    }
    match (name.as_str(), abs) {
        ("t", false) => Some((Signal::PhaseTime, Dim::TIME)),
        ("time", false) => Some((Signal::Time, Dim::TIME)),
        ("distance", false) => Some((Signal::Distance, Dim::LENGTH)),
        _ => None,
    }
}

/// `NAME.angle` / `NAME.travel` of a part that moves: a crank's or a hinge's
/// angle, a slider's travel, a screw's angle or travel (turned and driven in).
fn joint_signal(envs: &[Environment], owner: &str, what: &str) -> Option<(Signal, Dim)> {
    let (i, env) = envs.iter().enumerate().find(|(_, e)| e.name == owner)?;
    let quantity = match (&env.spec, what) {
        (EnvSpec::Crank(_) | EnvSpec::Hinge(_) | EnvSpec::Screw(_), "angle") => {
            JointQuantity::Angle
        }
        (EnvSpec::Slider(_) | EnvSpec::Screw(_), "travel") => JointQuantity::Travel,
        _ => return None,
    };
    let dim = match quantity {
        JointQuantity::Angle => Dim::ANGLE,
        JointQuantity::Travel => Dim::LENGTH,
    };
    Some((
        Signal::Joint {
            environment: EnvId(i),
            quantity,
        },
        dim,
    ))
}

pub(super) fn bad_signal(ctx: &mut Ctx, e: &Expr) {
    ctx.diags.push(
        Diagnostic::new(rules::SIGNAL, e.span, format!("`{}` is not a measured signal", ctx.file.slice(e.span)))
            .help("signals: axis variables (`fz`, `z`, `vz`), magnitudes (`|fx|`, `|f|`, `|tau|`, `|v|`), `t` (time in phase), `time` (time in run), `distance` (the tip's path length in the phase), a part's `NAME.angle` (crank, hinge, screw) or `NAME.travel` (slider, screw)"),
    );
}

/// A condition; `path_end` is when the phase's path reference reaches its
/// end \[s after entry\] (`None`: the phase has no path).
fn condition(ctx: &mut Ctx, c: &Cond, path_end: Option<f64>) -> Option<Condition> {
    Some(match c {
        Cond::Or(parts, _) => Condition::Or {
            any: parts
                .iter()
                .map(|p| condition(ctx, p, path_end))
                .collect::<Option<_>>()?,
        },
        Cond::And(parts, _) => Condition::And {
            all: parts
                .iter()
                .map(|p| condition(ctx, p, path_end))
                .collect::<Option<_>>()?,
        },
        // the reference walks the path at its speed from the phase's entry,
        // so it is at the end from t = L/v on: exactly `t >= L/v`
        Cond::PathDone(span) => match path_end {
            Some(end) => Condition::Compare {
                signal: Signal::PhaseTime,
                cmp: Cmp::Ge,
                value: end,
            },
            None => {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::SIGNAL,
                        *span,
                        "`path done` in a phase without a path".to_string(),
                    )
                    .help("`path done` waits for the phase's `xy = polyline ... at SPEED` to reach its end; without a path, guard on time (`t > 2 s`) or `distance`"),
                );
                return None;
            }
        },
        Cond::Cmp { lhs, op, rhs, .. } => {
            let (sig, c, value_e) = match (signal(&ctx.envs, lhs), signal(&ctx.envs, rhs)) {
                (Some(s), _) => (s, cmp(*op), rhs),
                (None, Some(s)) => (s, flip(cmp(*op)), lhs),
                (None, None) => {
                    bad_signal(ctx, lhs);
                    return None;
                }
            };
            let what = ctx
                .file
                .slice(if std::ptr::eq(value_e, rhs) {
                    lhs.span
                } else {
                    rhs.span
                })
                .to_string();
            let value = ctx.ev().scalar(value_e, sig.1, &what)?;
            Condition::Compare {
                signal: sig.0,
                cmp: c,
                value,
            }
        }
    })
}

/// The phase names of a task, to resolve targets against.
pub(super) struct Names<'a> {
    pub(super) phases: Vec<&'a str>,
    /// Each name's first declaration (a duplicate is TF0703's).
    index: std::collections::HashMap<&'a str, usize>,
}

impl<'a> Names<'a> {
    pub(super) fn new(phases: Vec<&'a str>) -> Names<'a> {
        let mut index = std::collections::HashMap::new();
        for (i, n) in phases.iter().enumerate() {
            index.entry(*n).or_insert(i);
        }
        Names { phases, index }
    }

    /// `done`, `fail` or a declared phase; None (after TF0401) when it is none of them.
    pub(super) fn resolve(&self, ctx: &mut Ctx, id: &ast::Ident) -> Option<PhaseRef> {
        match id.name.as_str() {
            "done" => return Some(PhaseRef::Done),
            "fail" => return Some(PhaseRef::Fail),
            _ => {}
        }
        if let Some(&i) = self.index.get(id.name.as_str()) {
            return Some(PhaseRef::Phase(PhaseId(i)));
        }
        ctx.diags.push(
            Diagnostic::new(
                rules::UNKNOWN_PHASE,
                id.span,
                format!("no phase named `{}`", id.name),
            )
            .did_you_mean(
                &id.name,
                self.phases.iter().copied().chain(TERMINAL),
                || format!("phases: {}, done, fail", self.phases.join(", ")),
            ),
        );
        None
    }
}

/// A phase's resolved guards, and every target its statements name (the
/// phase graph's edges, whether or not the condition resolved).
pub(super) struct PhaseGuards {
    pub(super) transitions: Vec<Transition>,
    pub(super) timeout: Option<Timeout>,
    pub(super) aborts: Vec<Transition>,
    pub(super) edges: Vec<PhaseRef>,
    /// Every target named a phase that exists.
    pub(super) targets_known: bool,
}

/// A guard's `for DURATION` \[s\] (0 without one).
fn dwell(ctx: &mut Ctx, d: Option<&ast::Expr>) -> Option<f64> {
    let Some(d) = d else { return Some(0.0) };
    let v = ctx.ev().scalar(d, Dim::TIME, "a dwell")?;
    if !(v >= 0.0 && v.is_finite()) {
        ctx.diags.push(
            Diagnostic::new(
                rules::OUT_OF_RANGE,
                d.span,
                "a dwell is a non-negative duration".to_string(),
            )
            .help("write `until fz > 2 N for 20 ms -> next`"),
        );
        return None;
    }
    Some(v)
}

pub(super) fn guards(
    ctx: &mut Ctx,
    ph: &ast::PhaseDecl,
    names: &Names,
    path_end: Option<f64>,
) -> PhaseGuards {
    let mut out = PhaseGuards {
        transitions: vec![],
        timeout: None,
        aborts: vec![],
        edges: vec![],
        targets_known: true,
    };
    let target = |ctx: &mut Ctx, out: &mut PhaseGuards, id: &ast::Ident| {
        let r = names.resolve(ctx, id);
        match r {
            Some(r) => out.edges.push(r),
            None => out.targets_known = false,
        }
        r
    };
    let until_targets: Vec<Option<PhaseRef>> = ph
        .untils
        .iter()
        .map(|u| target(ctx, &mut out, &u.target))
        .collect();
    let timeout_targets: Vec<Option<PhaseRef>> = ph
        .timeouts
        .iter()
        .map(|t| target(ctx, &mut out, &t.target))
        .collect();
    let abort_targets: Vec<Option<PhaseRef>> = ph
        .aborts
        .iter()
        .map(|a| match &a.target {
            Some(t) => target(ctx, &mut out, t),
            None => Some(PhaseRef::Fail),
        })
        .collect();
    for (i, (t, target)) in ph.timeouts.iter().zip(timeout_targets).enumerate() {
        if i > 0 {
            ctx.second(
                t.span,
                ph.timeouts[0].span,
                "a second `timeout` in one phase".to_string(),
                "a phase has one timeout",
            );
            continue;
        }
        if let Some(v) = ctx.ev().scalar(&t.after, Dim::TIME, "timeout") {
            if v <= 0.0 {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        t.after.span,
                        "a timeout must be positive".to_string(),
                    )
                    .help("write `timeout 2 s -> fail`"),
                );
            } else if let Some(target) = target {
                out.timeout = Some(Timeout {
                    after: v,
                    target,
                    span: t.span,
                });
            }
        }
    }
    for (a, target) in ph.aborts.iter().zip(abort_targets) {
        let when = condition(ctx, &a.cond, path_end);
        if let (Some(when), Some(dwell), Some(target)) =
            (when, dwell(ctx, a.dwell.as_ref()), target)
        {
            out.aborts.push(Transition {
                when,
                dwell,
                target,
                text: ctx.file.slice(a.span).to_string(),
                span: a.span,
                cond_span: a.cond.span(),
            });
        }
    }
    for (u, target) in ph.untils.iter().zip(until_targets) {
        let when = condition(ctx, &u.cond, path_end);
        if let (Some(when), Some(dwell), Some(target)) =
            (when, dwell(ctx, u.dwell.as_ref()), target)
        {
            out.transitions.push(Transition {
                when,
                dwell,
                target,
                text: ctx.file.slice(u.span).to_string(),
                span: u.span,
                cond_span: u.cond.span(),
            });
        }
    }
    // an abort without a target goes to `fail`
    if !out.aborts.is_empty() && !out.edges.contains(&PhaseRef::Fail) {
        out.edges.push(PhaseRef::Fail);
    }
    out
}
