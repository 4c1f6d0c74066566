//! TF0405 guard-never-fires: a guard whose condition cannot become true
//! first. A force guard at or above an abort threshold on the same signal, or
//! the plant's limit, is pre-empted; a time guard at or beyond the timeout
//! too, and a guard whose dwell (`for ...`) is as long as the timeout; a
//! force guard beyond the force the phase regulates exactly, and an angle
//! guard at or beyond 180° (rotation vectors wrap); a force guard of a sign the contact cannot produce (the environment
//! on a unilateral contact only pushes, along its normal) never fires at all.
//! Forces are the wrench the environment exerts on the tool, in the
//! compliance frame.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::axis::{VarKind, WRENCH_VARS};
use crate::model::task::*;
use crate::model::text::fmt_num;
use crate::rules;
use crate::source::Span;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    for p in &r.phases {
        let g = &p.guards;
        // an abort's comparisons that fire it on their own, as upper limits
        let mut limits: Vec<(Signal, f64, Span)> = Vec::new();
        for a in &g.aborts {
            for (s, c, v) in sufficient(&a.when) {
                if is_upper(c) && v >= 0.0 {
                    limits.push((s, v, a.span));
                }
            }
        }
        // the forces the phase regulates exactly: a constant setpoint on
        // one force axis under a force-regulating controller (hybrid, sliding)
        let regulated: Vec<(usize, f64, Span)> = if p.controller.is_impedance() {
            Vec::new()
        } else {
            p.rows
                .wrench
                .iter()
                .filter(|w| w.origin == Origin::Artificial)
                .filter_map(|w| {
                    let Setpoint::Constant { value } = w.setpoint else {
                        return None;
                    };
                    let axis = (0..6).find(|&i| w.coef[i] != 0.0)?;
                    let unit = (0..6).all(|i| i == axis || w.coef[i] == 0.0);
                    (unit && value != 0.0).then_some((axis, value / w.coef[axis], w.span))
                })
                .collect()
        };
        let rivals = Rivals {
            aborts: &limits,
            timeout: g.timeout.as_ref(),
            frame: r.frame_of(p),
            regulated: &regulated,
        };
        for u in &g.transitions {
            // a dwell at least as long as the phase's timeout: the condition
            // cannot have held that long before the timeout fires
            if let Some(t) = &g.timeout
                && u.dwell > 0.0
                && u.dwell >= t.after
            {
                out.push(
                    Diagnostic::new(
                        rules::GUARD_NEVER_FIRES,
                        u.span,
                        format!(
                            "this guard can never fire: it must hold for {} s, but the phase times out after {} s",
                            fmt_num(u.dwell),
                            fmt_num(t.after)
                        ),
                    )
                    .label(t.span, "the timeout fires first")
                    .help("shorten the dwell (`for ...`) or lengthen the timeout"),
                );
                continue;
            }
            for (signal, cmp, value) in required(&u.when) {
                let span = u.cond_span;
                let term = Term {
                    span,
                    signal: &signal,
                    cmp,
                    value,
                };
                out.extend(never_fires(cx, &term, &rivals));
            }
        }
    }
}

/// Single comparisons that must all hold for the condition (a conjunction's
/// terms, or the comparison itself); empty for a disjunction.
fn required(c: &Condition) -> Vec<(Signal, Cmp, f64)> {
    match c {
        Condition::Or { .. } => Vec::new(),
        _ => c.comparisons(),
    }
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

/// The SI unit a signal's values are in, for messages.
fn unit_of(s: &Signal) -> &'static str {
    let linear = |axis: usize| axis < 3;
    match s {
        Signal::Axis { var, axis, .. }
        | Signal::Norm {
            var,
            first_axis: axis,
        } => match (var, linear(*axis)) {
            (VarKind::Wrench, true) => "N",
            (VarKind::Wrench, false) => "N·m",
            (VarKind::Velocity, true) => "m/s",
            (VarKind::Velocity, false) => "rad/s",
            (VarKind::Position, true) => "m",
            (VarKind::Position, false) => "rad",
        },
        Signal::PhaseTime | Signal::Time => "s",
        Signal::Distance => "m",
        Signal::Joint { quantity, .. } => match quantity {
            JointQuantity::Angle => "rad",
            JointQuantity::Travel => "m",
        },
    }
}

fn is_upper(c: Cmp) -> bool {
    matches!(c, Cmp::Gt | Cmp::Ge)
}

/// The sign of the reaction force along frame axis `axis` (0..3) if every
/// environment is a unilateral contact whose normal lies along that axis with
/// the same sign; None when the geometry does not tell.
pub(super) fn reaction_sign<'e>(
    envs: impl IntoIterator<Item = &'e Environment>,
    frame: &Frame,
    axis: usize,
) -> Option<f64> {
    if frame.axes_rule != AxesRule::Fixed {
        return None;
    }
    let col = |j: usize| frame.rotation[j];
    let mut sign = None;
    for env in envs {
        let n = match &env.spec {
            EnvSpec::Wall(h) | EnvSpec::Plane(h) => h.normal,
            EnvSpec::Hole(h) => h.axis,
            EnvSpec::Screw(s) => s.axis,
            EnvSpec::Crank(_) | EnvSpec::Surface(_) | EnvSpec::Slider(_) | EnvSpec::Hinge(_) => {
                return None;
            }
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

/// One required comparison of a transition's condition.
struct Term<'a> {
    span: Span,
    signal: &'a Signal,
    cmp: Cmp,
    value: f64,
}

/// What may keep a guard from firing: the phase's aborts (as upper limits),
/// its timeout and its frame.
struct Rivals<'a> {
    aborts: &'a [(Signal, f64, Span)],
    timeout: Option<&'a Timeout>,
    frame: Option<&'a Frame>,
    /// (force axis, setpoint, its row) the phase regulates exactly.
    regulated: &'a [(usize, f64, Span)],
}

fn never_fires(cx: &Cx, g: &Term<'_>, rivals: &Rivals<'_>) -> Option<Diagnostic> {
    // magnitude of the threshold the signal must exceed
    let exceeds = match g.signal {
        Signal::Axis { abs: true, .. } | Signal::Norm { .. } if is_upper(g.cmp) => Some(g.value),
        Signal::Axis { abs: false, .. } if is_upper(g.cmp) && g.value > 0.0 => Some(g.value),
        Signal::Axis { abs: false, .. } if !is_upper(g.cmp) && g.value < 0.0 => Some(-g.value),
        _ => None,
    };
    exceeds
        .and_then(|th| abort_first(g, th, rivals.aborts).or_else(|| beyond_limit(cx, g, th)))
        .or_else(|| timeout_first(g, rivals.timeout))
        .or_else(|| beyond_setpoint(cx, g, rivals.regulated))
        .or_else(|| wrapped_angle(g))
        .or_else(|| wrong_sign(cx, g, rivals.frame?))
}

/// A force guard beyond what the phase regulates: the force loop holds the
/// measured force at the setpoint c, so `fz > v` with v above c (by more
/// than a critically damped loop's transient and the noise allow: 10 % of
/// |c| and four standard deviations) never comes true, nor `fz < v` below
/// it.
fn beyond_setpoint(cx: &Cx, g: &Term<'_>, regulated: &[(usize, f64, Span)]) -> Option<Diagnostic> {
    let Signal::Axis {
        var: VarKind::Wrench,
        axis,
        abs,
    } = g.signal
    else {
        return None;
    };
    let &(_, c, row) = regulated.iter().find(|(a, ..)| a == axis)?;
    let noise = cx
        .task
        .sensor
        .as_ref()
        .map_or(0.0, |s| if *axis < 3 { s.noise[0] } else { s.noise[1] });
    let margin = 0.1 * c.abs() + 4.0 * noise;
    let (held, v) = (if *abs { c.abs() } else { c }, g.value);
    let never = if is_upper(g.cmp) {
        v > held + margin
    } else {
        !*abs && v < held - margin && v.signum() == held.signum()
    };
    if !never {
        return None;
    }
    let name = crate::model::axis::var_name(VarKind::Wrench, *axis);
    let unit = if *axis < 3 { "N" } else { "N·m" };
    Some(
        Diagnostic::new(
            rules::GUARD_NEVER_FIRES,
            g.span,
            format!(
                "this guard can never fire: the phase holds `{name}` at {} {unit}",
                fmt_num(c)
            ),
        )
        .label(row, "the force loop regulates the force here")
        .help(format!(
            "a guard on a regulated force must be reachable from the setpoint: guard on `{name}` nearer {} {unit} (or on time, position or a part's angle), or command the force the guard waits for",
            fmt_num(c)
        )),
    )
}

/// An angle guard beyond 180°: rotations are rotation vectors, whose
/// components never exceed π in magnitude (they wrap), so `rz >= 180 deg`
/// never holds.
fn wrapped_angle(g: &Term<'_>) -> Option<Diagnostic> {
    let Signal::Axis {
        var: VarKind::Position,
        axis,
        ..
    } = g.signal
    else {
        return None;
    };
    if *axis < 3 {
        return None;
    }
    let pi = std::f64::consts::PI;
    let never =
        (is_upper(g.cmp) && g.value >= pi - 1e-9) || (!is_upper(g.cmp) && g.value <= -pi + 1e-9);
    if !never {
        return None;
    }
    Some(
        Diagnostic::new(
            rules::GUARD_NEVER_FIRES,
            g.span,
            "this guard can never fire: a rotation's components stay within ±180°".to_string(),
        )
        .help("rotations are rotation vectors in the compliance frame, which wrap at 180°: guard on the part's own angle (`crank.angle >= 180 deg`, unwrapped) or on time"),
    )
}

/// An abort at or below the threshold that the guard's signal reaching it
/// sets off fires first (aborts are evaluated before guards): the same
/// axis's magnitude; the same axis signed, for a guard of the same sign
/// (`abort when fz > 30 N` before `until fz > 40 N`); or the norm of the
/// vector the axis belongs to (`|f| > 30 N` before `until fz > 40 N`, as
/// |f_z| ≤ |f|).
fn abort_first(g: &Term<'_>, th: f64, aborts: &[(Signal, f64, Span)]) -> Option<Diagnostic> {
    let axis_of = |x: &Signal| match x {
        Signal::Axis { var, axis, .. } => Some((*var, *axis)),
        _ => None,
    };
    let s = g.signal;
    let (_, limit, ab) = aborts.iter().find(|(a_sig, limit, _)| {
        let same = match (a_sig, s) {
            (Signal::Axis { abs: true, .. }, _) => {
                axis_of(a_sig) == axis_of(s) && axis_of(s).is_some()
            }
            (Signal::Axis { abs: false, .. }, Signal::Axis { abs: false, .. }) => {
                axis_of(a_sig) == axis_of(s) && is_upper(g.cmp)
            }
            (Signal::Norm { .. }, Signal::Norm { .. }) => a_sig == s,
            (Signal::Norm { var, first_axis }, Signal::Axis { var: gv, axis, .. }) => {
                var == gv && (*first_axis..first_axis + 3).contains(axis)
            }
            _ => false,
        };
        same && *limit <= th
    })?;
    Some(
        Diagnostic::new(
            rules::GUARD_NEVER_FIRES,
            g.span,
            "this guard can never fire: the abort fires first".to_string(),
        )
        .primary(format!("needs {} {}", fmt_num(th), unit_of(g.signal)))
        .label(
            *ab,
            format!("aborts at {} {}", fmt_num(*limit), unit_of(g.signal)),
        )
        .help("lower the guard's threshold below the abort limit, or raise the abort limit"),
    )
}

/// A wrench threshold at or above the plant's force or torque limit.
fn beyond_limit(cx: &Cx, g: &Term<'_>, th: f64) -> Option<Diagnostic> {
    let p = cx.task.plant.as_ref()?;
    let (Signal::Axis {
        var: VarKind::Wrench,
        axis,
        ..
    }
    | Signal::Norm {
        var: VarKind::Wrench,
        first_axis: axis,
    }) = g.signal
    else {
        return None;
    };
    let (limit, word) = if *axis < 3 {
        (p.limits.force(), "force")
    } else {
        (p.limits.torque(), "torque")
    };
    if !(limit.is_finite() && th >= limit) {
        return None;
    }
    let unit = unit_of(g.signal);
    let message = format!(
        "this guard can never fire: the plant's {word} limit is {} {unit}",
        fmt_num(limit)
    );
    Some(
        Diagnostic::new(rules::GUARD_NEVER_FIRES, g.span, message)
            .primary(format!("needs {} {unit}", fmt_num(th)))
            .label(p.span, "plant limits declared here")
            .help(format!(
                "lower the threshold below the plant's {word} limit"
            )),
    )
}

/// A phase-time guard at or beyond the phase's timeout.
fn timeout_first(g: &Term<'_>, timeout: Option<&Timeout>) -> Option<Diagnostic> {
    let t = timeout?;
    if !(*g.signal == Signal::PhaseTime && is_upper(g.cmp) && g.value >= t.after) {
        return None;
    }
    Some(
        Diagnostic::new(
            rules::GUARD_NEVER_FIRES,
            g.span,
            "this guard can never fire: the timeout comes first".to_string(),
        )
        .label(t.span, format!("times out at {} s", fmt_num(t.after)))
        .help("make the timeout longer than the guard's time"),
    )
}

/// A signed force guard of the sign a unilateral contact cannot produce.
fn wrong_sign(cx: &Cx, g: &Term<'_>, f: &Frame) -> Option<Diagnostic> {
    let Signal::Axis {
        var: VarKind::Wrench,
        axis,
        abs: false,
    } = g.signal
    else {
        return None;
    };
    if *axis >= 3 {
        return None;
    }
    let sign = reaction_sign(&cx.task.envs, f, *axis)?;
    let (c, v) = (g.cmp, g.value);
    // zero is where the contact lets go: `fz <= 0 N` (lift-off) fires, `fz < 0 N` cannot
    let wants_positive = is_upper(c) && (v > 0.0 || (v == 0.0 && c == Cmp::Gt));
    let wants_negative = !is_upper(c) && (v < 0.0 || (v == 0.0 && c == Cmp::Lt));
    if !((wants_positive && sign < 0.0) || (wants_negative && sign > 0.0)) {
        return None;
    }
    let name = WRENCH_VARS[*axis];
    let can = if sign > 0.0 { "positive" } else { "negative" };
    let flipped = format!(
        "{name} {} {} N",
        if sign > 0.0 { ">" } else { "<" },
        fmt_num(-v)
    );
    Some(
        Diagnostic::new(rules::GUARD_NEVER_FIRES, g.span, format!("this guard can never fire: the contact can only push `{name}` {can}"))
            .label(f.span, format!("`{name}` is along the contact normal in frame `{}`", f.name))
            .help(format!(
                "forces are what the environment exerts on the tool, in the compliance frame; did you mean `{flipped}`?"
            ))
            .replace_with(flipped),
    )
}
