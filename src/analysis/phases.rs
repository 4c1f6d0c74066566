//! Guards, transitions, the phase graph and expectations.
//!
//! Execution starts in the first declared phase; `done` and `fail` are the
//! terminal phases. Rules: TF0401 unknown target, TF0402 unreachable phase,
//! TF0403 no path to `done`, TF0404 a phase without `timeout`, TF0405 a guard
//! that can never fire (above the phase's abort threshold or the plant's
//! limit, beyond the timeout, or of a sign the contact cannot produce).

use super::Ctx;
use crate::model::axis::{VarKind, axis_var, vector_var};
use crate::model::text::fmt_num;
use crate::checked::*;
use crate::diagnostic::Diagnostic;
use crate::rules;
use crate::syntax::ast::{self, CmpOp, Cond, Expr, ExprKind};
use crate::model::units::Dim;
use std::collections::{BTreeSet, VecDeque};

pub const TERMINAL: [&str; 2] = ["done", "fail"];

fn cmp(op: CmpOp) -> Cmp {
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
pub fn signal(e: &Expr) -> Option<(Signal, Dim)> {
    let (inner, abs) = match &e.kind {
        ExprKind::Abs(x) => (x.as_ref(), true),
        _ => (e, false),
    };
    let name = &inner.as_ident()?.name;
    if let Some((var, axis, dim)) = axis_var(name) {
        return Some((Signal::Axis { var, axis, abs }, dim));
    }
    if abs && let Some((var, first_axis)) = vector_var(name) {
        let dim = axis_var(crate::model::axis::var_name(var, first_axis))?.2;
        return Some((Signal::Norm { var, first_axis }, dim));
    }
    match (name.as_str(), abs) {
        ("t", false) => Some((Signal::PhaseTime, Dim::TIME)),
        ("time", false) => Some((Signal::Time, Dim::TIME)),
        _ => None,
    }
}

fn bad_signal(ctx: &mut Ctx, e: &Expr) {
    ctx.diags.push(
        Diagnostic::new(rules::SIGNAL, e.span, format!("`{}` is not a measured signal", ctx.file.slice(e.span)))
            .help("signals: axis variables (`fz`, `z`, `vz`), magnitudes (`|fx|`, `|f|`, `|tau|`, `|v|`), `t` (time in phase), `time` (time in run)"),
    );
}

pub fn condition(ctx: &mut Ctx, c: &Cond) -> Option<Condition> {
    Some(match c {
        Cond::Or(parts, _) => Condition::Or {
            any: parts
                .iter()
                .map(|p| condition(ctx, p))
                .collect::<Option<_>>()?,
        },
        Cond::And(parts, _) => Condition::And {
            all: parts
                .iter()
                .map(|p| condition(ctx, p))
                .collect::<Option<_>>()?,
        },
        Cond::Cmp { lhs, op, rhs, .. } => {
            let (sig, c, value_e) = match (signal(lhs), signal(rhs)) {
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

fn compares(c: &Condition, out: &mut Vec<(Signal, Cmp, f64)>) {
    match c {
        Condition::Compare { signal, cmp, value } => out.push((signal.clone(), *cmp, *value)),
        Condition::And { all } => all.iter().for_each(|x| compares(x, out)),
        Condition::Or { any } => any.iter().for_each(|x| compares(x, out)),
    }
}

/// Single comparisons that must all hold for the condition (a conjunction's
/// terms, or the comparison itself); empty for a disjunction.
fn required(c: &Condition) -> Vec<(Signal, Cmp, f64)> {
    let mut out = Vec::new();
    match c {
        Condition::Or { .. } => {}
        _ => compares(c, &mut out),
    }
    out
}

/// Comparisons that make the condition true on their own: the comparison
/// itself, or any branch of an `or` (not the terms of an `and`).
fn sufficient(c: &Condition) -> Vec<(Signal, Cmp, f64)> {
    match c {
        Condition::Compare { signal, cmp, value } => vec![(signal.clone(), *cmp, *value)],
        Condition::Or { any } => any.iter().flat_map(sufficient).collect(),
        Condition::And { .. } => vec![],
    }
}

fn is_upper(c: Cmp) -> bool {
    matches!(c, Cmp::Gt | Cmp::Ge)
}

/// The sign of the reaction force along frame axis `axis` (0..3) if every
/// environment is a unilateral contact whose normal lies along that axis with
/// the same sign; None when the geometry does not tell.
fn reaction_sign(ctx: &Ctx, frame: &Frame, axis: usize) -> Option<f64> {
    if frame.axes_rule != AxesRule::Fixed || ctx.envs.is_empty() {
        return None;
    }
    let col = |j: usize| frame.rotation[j];
    let mut sign = None;
    for env in &ctx.envs {
        let n = match env.kind {
            EnvKind::Wall | EnvKind::Plane => env.params.vec3("normal")?,
            EnvKind::Hole | EnvKind::Screw => env.params.vec3("axis")?,
            EnvKind::Crank | EnvKind::Surface => return None,
        };
        let comps: Vec<f64> = (0..3)
            .map(|j| (0..3).map(|i| col(j)[i] * n[i]).sum())
            .collect();
        if comps[axis].abs() < 0.999 {
            return None;
        }
        let s = comps[axis].signum();
        if sign.is_some_and(|x| x != s) {
            return None;
        }
        sign = Some(s);
    }
    sign
}

pub struct PhaseGuards {
    pub transitions: Vec<Transition>,
    pub timeout: Option<(f64, String)>,
    pub aborts: Vec<Transition>,
}

pub fn guards(
    ctx: &mut Ctx,
    ph: &ast::PhaseDecl,
    plant: Option<&Plant>,
    frame: Option<&Frame>,
) -> PhaseGuards {
    let mut out = PhaseGuards {
        transitions: vec![],
        timeout: None,
        aborts: vec![],
    };
    for (i, t) in ph.timeouts.iter().enumerate() {
        if i > 0 {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DUPLICATE,
                    t.span,
                    "a second `timeout` in one phase".to_string(),
                )
                .label(ph.timeouts[0].span, "first one here")
                .help("a phase has one timeout"),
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
            } else {
                out.timeout = Some((v, t.target.name.clone()));
            }
        }
    }
    for a in &ph.aborts {
        if let Some(c) = condition(ctx, &a.cond) {
            let target = a
                .target
                .as_ref()
                .map(|t| t.name.clone())
                .unwrap_or_else(|| "fail".into());
            out.aborts.push(Transition {
                when: c,
                target,
                text: ctx.file.slice(a.span).to_string(),
                span: a.span,
            });
        }
    }
    let mut abort_limits: Vec<(Signal, f64, ast::Abort)> = Vec::new();
    for (a, ab) in out.aborts.iter().zip(&ph.aborts) {
        for (s, c, v) in sufficient(&a.when) {
            if is_upper(c) && v >= 0.0 {
                abort_limits.push((s, v, ab.clone()));
            }
        }
    }
    for u in &ph.untils {
        let Some(c) = condition(ctx, &u.cond) else {
            continue;
        };
        for (s, cm, v) in required(&c) {
            never_fires(
                ctx,
                u,
                &s,
                cm,
                v,
                &abort_limits,
                out.timeout.as_ref(),
                plant,
                frame,
                ph,
            );
        }
        out.transitions.push(Transition {
            when: c,
            target: u.target.name.clone(),
            text: ctx.file.slice(u.span).to_string(),
            span: u.span,
        });
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn never_fires(
    ctx: &mut Ctx,
    u: &ast::Transition,
    s: &Signal,
    c: Cmp,
    v: f64,
    aborts: &[(Signal, f64, ast::Abort)],
    timeout: Option<&(f64, String)>,
    plant: Option<&Plant>,
    frame: Option<&Frame>,
    ph: &ast::PhaseDecl,
) {
    let span = u.cond.span();
    // magnitude of the threshold the signal must exceed
    let exceeds = match s {
        Signal::Axis { abs: true, .. } | Signal::Norm { .. } if is_upper(c) => Some(v),
        Signal::Axis { abs: false, .. } if is_upper(c) && v > 0.0 => Some(v),
        Signal::Axis { abs: false, .. } if !is_upper(c) && v < 0.0 => Some(-v),
        _ => None,
    };
    if let Some(th) = exceeds {
        // an abort on the same signal's magnitude at or below the threshold fires first
        let axis_of = |x: &Signal| match x {
            Signal::Axis { var, axis, .. } => Some((*var, *axis)),
            _ => None,
        };
        for (a_sig, limit, ab) in aborts {
            let same = match (a_sig, s) {
                (Signal::Axis { abs: true, .. }, _) => {
                    axis_of(a_sig) == axis_of(s) && axis_of(s).is_some()
                }
                (Signal::Norm { .. }, Signal::Norm { .. }) => a_sig == s,
                _ => false,
            };
            if same && *limit <= th {
                ctx.diags.push(
                    Diagnostic::new(rules::GUARD_NEVER_FIRES, span, "this guard can never fire: the abort fires first".to_string())
                        .primary(format!("needs {}", fmt_num(th)))
                        .label(ab.span, format!("aborts at {}", fmt_num(*limit)))
                        .help("lower the guard's threshold below the abort limit, or raise the abort limit"),
                );
                return;
            }
        }
        if let (
            Some(p),
            Signal::Axis {
                var: VarKind::Wrench,
                axis,
                ..
            }
            | Signal::Norm {
                var: VarKind::Wrench,
                first_axis: axis,
            },
        ) = (plant, s)
        {
            let (limit, word) = if *axis < 3 {
                (p.force_limit, "force")
            } else {
                (p.torque_limit, "torque")
            };
            if limit.is_finite() && th >= limit {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::GUARD_NEVER_FIRES,
                        span,
                        format!(
                            "this guard can never fire: the plant's {word} limit is {}",
                            fmt_num(limit)
                        ),
                    )
                    .primary(format!("needs {}", fmt_num(th)))
                    .label(p.span, "plant limits declared here")
                    .help(format!(
                        "lower the threshold below the plant's {word} limit"
                    )),
                );
                return;
            }
        }
    }
    if let (Signal::PhaseTime, true, Some((t, _))) = (s, is_upper(c), timeout)
        && v >= *t
    {
        let t_span = ph.timeouts[0].span;
        ctx.diags.push(
            Diagnostic::new(
                rules::GUARD_NEVER_FIRES,
                span,
                "this guard can never fire: the timeout comes first".to_string(),
            )
            .label(t_span, format!("times out at {} s", fmt_num(*t)))
            .help("make the timeout longer than the guard's time"),
        );
        return;
    }
    if let (
        Some(f),
        Signal::Axis {
            var: VarKind::Wrench,
            axis,
            abs: false,
        },
    ) = (frame, s)
        && *axis < 3
        && let Some(sign) = reaction_sign(ctx, f, *axis)
    {
        let wants_positive = is_upper(c) && v >= 0.0;
        let wants_negative = !is_upper(c) && v <= 0.0;
        if (wants_positive && sign < 0.0) || (wants_negative && sign > 0.0) {
            let name = crate::model::axis::WRENCH_VARS[*axis];
            let can = if sign > 0.0 { "positive" } else { "negative" };
            let flipped = format!(
                "{name} {} {} N",
                if sign > 0.0 { ">" } else { "<" },
                fmt_num(-v)
            );
            ctx.diags.push(
                Diagnostic::new(rules::GUARD_NEVER_FIRES, span, format!("this guard can never fire: the contact can only push `{name}` {can}"))
                    .label(f.span, format!("`{name}` is along the contact normal in frame `{}`", f.name))
                    .help(format!(
                        "forces are what the environment exerts on the tool, in the compliance frame; did you mean `{flipped}`?"
                    )),
            );
        }
    }
}

/// TF0401 for a name that is neither a declared phase nor `done` / `fail`.
fn unknown_phase(ctx: &mut Ctx, id: &ast::Ident, names: &[&str]) {
    let help = crate::model::text::did_you_mean(&id.name, names.iter().copied().chain(TERMINAL), || {
        format!("phases: {}, done, fail", names.join(", "))
    });
    ctx.diags.push(
        Diagnostic::new(
            rules::UNKNOWN_PHASE,
            id.span,
            format!("no phase named `{}`", id.name),
        )
        .help(help),
    );
}

/// Phase-graph rules over all phases.
pub fn graph(
    ctx: &mut Ctx,
    phases: &[ast::PhaseDecl],
    guards: &[PhaseGuards],
    task_span: crate::source::Span,
) {
    let names: Vec<&str> = phases.iter().map(|p| p.name.name.as_str()).collect();
    let known = |n: &str| names.contains(&n) || TERMINAL.contains(&n);
    let mut edges: Vec<Vec<String>> = Vec::new();
    let mut unknown_target = false;
    for (ph, g) in phases.iter().zip(guards) {
        let mut targets: Vec<(&ast::Ident, String)> = Vec::new();
        targets.extend(ph.untils.iter().map(|u| (&u.target, u.target.name.clone())));
        targets.extend(
            ph.timeouts
                .iter()
                .map(|t| (&t.target, t.target.name.clone())),
        );
        targets.extend(
            ph.aborts
                .iter()
                .filter_map(|a| a.target.as_ref().map(|t| (t, t.name.clone()))),
        );
        let mut out = Vec::new();
        for (id, name) in targets {
            if !known(&name) {
                unknown_phase(ctx, id, &names);
                unknown_target = true;
            } else {
                out.push(name);
            }
        }
        if !g.aborts.is_empty() && !out.iter().any(|t| t == "fail") {
            out.push("fail".into());
        }
        if ph.timeouts.is_empty() {
            ctx.diags.push(
                Diagnostic::new(
                    rules::STALL,
                    ph.name.span,
                    format!("phase `{}` has no timeout", ph.name.name),
                )
                .primary("can wait forever")
                .help("add `timeout DURATION -> fail` so that a stuck run fails in bounded time"),
            );
        }
        edges.push(out);
    }
    let Some(first) = phases.first() else {
        ctx.diags.push(
            Diagnostic::new(
                rules::MISSING,
                task_span,
                "the task has no phases".to_string(),
            )
            .help("add `phase NAME { natural ...; artificial ...; until ... -> done }`"),
        );
        return;
    };
    if unknown_target {
        return; // the graph is incomplete: reachability would only echo TF0401
    }
    let mut seen = BTreeSet::new();
    let mut queue = VecDeque::from([first.name.name.clone()]);
    while let Some(p) = queue.pop_front() {
        if !seen.insert(p.clone()) {
            continue;
        }
        if let Some(i) = names.iter().position(|n| *n == p) {
            queue.extend(edges[i].iter().cloned());
        }
    }
    for ph in phases.iter().skip(1) {
        if !seen.contains(&ph.name.name) {
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNREACHABLE,
                    ph.name.span,
                    format!("phase `{}` is unreachable", ph.name.name),
                )
                .primary("no transition leads here")
                .help(format!(
                    "add a transition `-> {}` from an earlier phase, or remove it",
                    ph.name.name
                )),
            );
        }
    }
    if !seen.contains("done") {
        ctx.diags.push(
            Diagnostic::new(
                rules::NO_PATH_TO_DONE,
                first.name.span,
                "no sequence of transitions reaches `done`".to_string(),
            )
            .primary("execution starts here")
            .help("add `until CONDITION -> done` to the last phase"),
        );
    }
}

pub fn expectations(
    ctx: &mut Ctx,
    blocks: &[ast::ExpectBlock],
    phases: &[ast::PhaseDecl],
) -> Vec<Expectation> {
    let names: Vec<&str> = phases.iter().map(|p| p.name.name.as_str()).collect();
    let mut out = Vec::new();
    let check_phase = |ctx: &mut Ctx, id: &ast::Ident| -> bool {
        if names.contains(&id.name.as_str()) || TERMINAL.contains(&id.name.as_str()) {
            return true;
        }
        unknown_phase(ctx, id, &names);
        false
    };
    for b in blocks {
        for e in &b.items {
            let text = ctx.file.slice(e.span()).to_string();
            let span = e.span();
            let kind = match e {
                ast::Expectation::Reach { phase, within, .. } => {
                    if !check_phase(ctx, phase) {
                        continue;
                    }
                    let w = match within {
                        Some(x) => match ctx.ev().scalar(x, Dim::TIME, "within") {
                            Some(v) => Some(v),
                            None => continue,
                        },
                        None => None,
                    };
                    ExpectKind::Reach {
                        phase: phase.name.clone(),
                        within: w,
                    }
                }
                ast::Expectation::No { what, scopes, .. } => {
                    let mut during = None;
                    for s in scopes {
                        match s {
                            ast::Scope::During(p) => {
                                if check_phase(ctx, p) {
                                    during = Some(p.name.clone());
                                }
                            }
                            ast::Scope::In(i) => ctx.diags.push(
                                Diagnostic::new(
                                    rules::UNRESOLVED,
                                    i.span,
                                    "`in ...` does not apply here".to_string(),
                                )
                                .help("write `no contact_loss during PHASE`"),
                            ),
                        }
                    }
                    match what.name.as_str() {
                        "contact_loss" => ExpectKind::NoContactLoss { during },
                        "divergence" => ExpectKind::NoDivergence,
                        other => {
                            ctx.diags.push(
                                Diagnostic::new(
                                    rules::UNRESOLVED,
                                    what.span,
                                    format!("unknown event `{other}`"),
                                )
                                .help("write `no contact_loss [during PHASE]` or `no divergence`"),
                            );
                            continue;
                        }
                    }
                }
                ast::Expectation::Stat {
                    stat,
                    signal: sig,
                    op,
                    value,
                    scopes,
                    ..
                } => {
                    let st = match stat.name.as_str() {
                        "max" => Stat::Max,
                        "min" => Stat::Min,
                        "mean" => Stat::Mean,
                        "final" => Stat::Final,
                        "rms" => Stat::Rms,
                        _ => Stat::SteadyError,
                    };
                    let Some((s, dim)) = signal(sig) else {
                        bad_signal(ctx, sig);
                        continue;
                    };
                    let what = ctx.file.slice(sig.span).to_string();
                    let Some(v) = ctx.ev().scalar(value, dim, &what) else {
                        continue;
                    };
                    let mut during = None;
                    let mut world = false;
                    for sc in scopes {
                        match sc {
                            ast::Scope::During(p) => {
                                if check_phase(ctx, p) {
                                    during = Some(p.name.clone());
                                }
                            }
                            ast::Scope::In(i) => match i.name.as_str() {
                                "world" => world = true,
                                "frame" => world = false,
                                other => ctx.diags.push(
                                    Diagnostic::new(
                                        rules::UNRESOLVED,
                                        i.span,
                                        format!("unknown coordinates `{other}`"),
                                    )
                                    .help("write `in world` or `in frame` (the default)"),
                                ),
                            },
                        }
                    }
                    if st == Stat::SteadyError && !matches!(s, Signal::Axis { .. }) {
                        ctx.diags.push(
                            Diagnostic::new(
                                rules::SIGNAL,
                                sig.span,
                                "`steady_error` needs an axis signal with a setpoint".to_string(),
                            )
                            .help("write e.g. `steady_error fz < 0.5 N during write`"),
                        );
                        continue;
                    }
                    ExpectKind::Stat {
                        stat: st,
                        signal: s,
                        cmp: cmp(*op),
                        value: v,
                        during,
                        world,
                    }
                }
            };
            out.push(Expectation { text, kind, span });
        }
    }
    out
}
