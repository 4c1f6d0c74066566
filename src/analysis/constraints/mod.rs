//! A phase's natural and artificial constraints → six motion rows and six
//! wrench rows (compliance frame, SI), its paths and its sticking contacts.
//! This is resolution only: whether the rows are well posed (section 7.1,
//! TF0201–TF0204) is decided on them by [`super::facts`] and reported by the
//! lints.

use super::Ctx;
use crate::diagnostic::Diagnostic;
use crate::model::axis::{self, VarKind, axis_var};
use crate::model::task::*;
use crate::model::text::fmt_num;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{self, ConstraintBlock, Expr, PhaseDecl};

mod eq;
mod friction;
pub(crate) mod from;
mod path;

fn unit_row(axis: usize) -> [f64; 6] {
    let mut r = [0.0; 6];
    r[axis] = 1.0;
    r
}

fn is_motion(k: VarKind) -> bool {
    k != VarKind::Wrench
}

/// A direction as text: `vz`, or `vz - 7.958e-5 * wz` (SI coefficients).
pub(super) fn describe(coef: &[f64; 6], motion: bool) -> String {
    let names = if motion {
        axis::VELOCITY_VARS
    } else {
        axis::WRENCH_VARS
    };
    let max = coef.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    let nz: Vec<usize> = (0..6).filter(|i| coef[*i].abs() > 1e-9 * max).collect();
    if nz.len() == 1 {
        return names[nz[0]].to_string();
    }
    // normalize so the largest coefficient is 1
    let lead = nz
        .iter()
        .copied()
        .max_by(|a, b| coef[*a].abs().total_cmp(&coef[*b].abs()))
        .unwrap_or(0);
    let k = coef[lead];
    let mut s = String::new();
    for i in nz {
        let c = coef[i] / k;
        let term = if (c.abs() - 1.0).abs() < 1e-12 {
            names[i].to_string()
        } else {
            format!("{} * {}", fmt_num(c.abs()), names[i])
        };
        if s.is_empty() {
            s = if c < 0.0 { format!("-{term}") } else { term };
        } else {
            s += &format!(" {} {term}", if c < 0.0 { "-" } else { "+" });
        }
    }
    s
}

pub(super) struct PhaseRows {
    pub(super) motion: Vec<ConstraintRow>,
    pub(super) wrench: Vec<ConstraintRow>,
    pub(super) paths: Vec<Path>,
    pub(super) sticks: Vec<Stick>,
    /// Both blocks are present and every constraint resolved: the rows are
    /// what the user wrote, and the algebra can judge them.
    pub(super) resolved: bool,
}

/// Resolve a phase's rows. A missing block is TF0202's to report (the lint
/// reads the phase); it leaves the rows unresolved.
pub(super) fn phase_rows(ctx: &mut Ctx, ph: &PhaseDecl, frame: Option<&Frame>) -> PhaseRows {
    let mut out = PhaseRows {
        motion: vec![],
        wrench: vec![],
        paths: vec![],
        sticks: vec![],
        resolved: !ph.natural.is_empty() && !ph.artificial.is_empty(),
    };
    let before = ctx.diags.len();
    for (blocks, origin) in [
        (&ph.natural, Origin::Natural),
        (&ph.artificial, Origin::Artificial),
    ] {
        let word = if origin == Origin::Natural {
            "natural"
        } else {
            "artificial"
        };
        for (i, b) in blocks.iter().enumerate() {
            if i > 0 {
                ctx.second(
                    b.span,
                    blocks[0].span,
                    format!("a second `{word}` block in phase `{}`", ph.name.name),
                    format!("put all {word} constraints in one block"),
                );
                continue;
            }
            block(ctx, b, origin, frame, &mut out);
        }
    }
    out.resolved &= ctx.diags.len() == before;
    out
}

fn push(
    out: &mut PhaseRows,
    kind: VarKind,
    origin: Origin,
    coef: [f64; 6],
    setpoint: Setpoint,
    text: String,
    span: Span,
) {
    let row = ConstraintRow {
        kind,
        origin,
        coef,
        setpoint,
        text,
        span,
    };
    if is_motion(kind) {
        out.motion.push(row)
    } else {
        out.wrench.push(row)
    }
}

/// `natural from ENV[.CONTACT]`: the contact's rows in the phase's frame.
fn natural_from(
    ctx: &mut Ctx,
    path: &[ast::Ident],
    at: Span,
    frame: Option<&Frame>,
    out: &mut PhaseRows,
) {
    let owner = &path[0];
    if ctx.failed.contains(&owner.name) {
        out.resolved = false;
        return;
    }
    let Some(env) = ctx.envs.iter().find(|e| e.name == owner.name) else {
        ctx.unknown_environment(owner);
        return;
    };
    let offered = from::contacts(env);
    let contact = match path {
        [_] => offered[0],
        [_, c] if c.name == "face" && offered.contains(&from::Contact::Face) => from::Contact::Face,
        [_, c, ..] => {
            let list: Vec<String> = offered
                .iter()
                .enumerate()
                .map(|(i, k)| {
                    if i == 0 {
                        format!("`{}` ({}, the default)", env.name, k.name())
                    } else {
                        format!("`{}.{}`", env.name, k.name())
                    }
                })
                .collect();
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNRESOLVED,
                    c.span,
                    format!("`{}` has no contact `{}`", env.name, c.name),
                )
                .help(format!("its contacts: {}", list.join(", "))),
            );
            return;
        }
        [] => return,
    };
    let Some(frame) = frame else {
        // the phase's frame did not resolve: that is reported where it is
        out.resolved = false;
        return;
    };
    match from::rows(env, contact, frame) {
        Ok(rows) => from::push_rows(rows, at, out),
        Err(m) => ctx.diags.push(
            Diagnostic::new(
                rules::NATURAL_AGAINST_GEOMETRY,
                at,
                format!(
                    "frame `{}` has no axis along `{}`, so the {} of `{}` has no rows in it",
                    frame.name,
                    m.feature,
                    contact.name(),
                    env.name
                ),
            )
            .label(frame.span, "this frame")
            .help(format!(
                "natural constraints are written per frame axis: give the frame an axis along it (`z along {}`)",
                m.feature
            )),
        ),
    }
}

fn block(
    ctx: &mut Ctx,
    b: &ConstraintBlock,
    origin: Origin,
    frame: Option<&Frame>,
    out: &mut PhaseRows,
) {
    if let Some((path, at)) = &b.from {
        natural_from(ctx, path, *at, frame, out);
        return;
    }
    if let Some(free) = b.free {
        for axis in 0..6 {
            let text = format!("natural free ({} = 0)", axis::WRENCH_VARS[axis]);
            let zero = Setpoint::Constant { value: 0.0 };
            push(
                out,
                VarKind::Wrench,
                origin,
                unit_row(axis),
                zero,
                text,
                free,
            );
        }
        return;
    }
    for c in &b.constraints {
        let text = ctx.file.slice(c.span()).to_string();
        match c {
            ast::Constraint::Eq { lhs, rhs, span } => {
                let span = *span;
                eq::eq(
                    ctx,
                    eq::Eq {
                        lhs,
                        rhs,
                        span,
                        origin,
                        text,
                    },
                    out,
                )
            }
            ast::Constraint::Range {
                var,
                range,
                prefer,
                span,
            } => {
                if origin == Origin::Natural {
                    let help = "move `VAR in [...]` to the `artificial` block";
                    let message = "a range is a command, not a natural constraint";
                    wrong_block(ctx, *span, message, help);
                    continue;
                }
                if let Some((kind, axis, setpoint)) =
                    range_row(ctx, var, range, prefer.as_ref(), *span)
                {
                    push(out, kind, origin, unit_row(axis), setpoint, text, *span);
                }
            }
            ast::Constraint::Path {
                plane,
                shapes,
                speed,
                span,
            } => {
                if origin == Origin::Natural {
                    let help = "move the path to the `artificial` block";
                    let message = "a path is a command, not a natural constraint";
                    wrong_block(ctx, *span, message, help);
                    continue;
                }
                if let Some(p) = path::path(ctx, plane, shapes, speed) {
                    let idx = out.paths.len();
                    for (component, axis) in p.axes.into_iter().enumerate() {
                        let setpoint = Setpoint::Path {
                            path: idx,
                            component,
                        };
                        let (row, text) = (unit_row(axis), text.clone());
                        push(out, VarKind::Position, origin, row, setpoint, text, *span);
                    }
                    out.paths.push(p);
                }
            }
            ast::Constraint::Friction {
                vars,
                rhs,
                stick,
                span,
            } => {
                let (stick, span) = (*stick, *span);
                let c = friction::Friction {
                    vars,
                    rhs,
                    stick,
                    span,
                    origin,
                    text,
                };
                friction::friction(ctx, c, out)
            }
        }
    }
}

/// `fz in [low, high] prefer value`: a wrench axis whose bias the QP chooses
/// within the range (section 7.5).
fn range_row(
    ctx: &mut Ctx,
    var: &ast::Ident,
    range: &Expr,
    prefer: Option<&Expr>,
    span: Span,
) -> Option<(VarKind, usize, Setpoint)> {
    let Some((kind, axis, dim)) = axis_var(&var.name) else {
        unknown_var(ctx, &var.name, var.span);
        return None;
    };
    if is_motion(kind) {
        ctx.diags.push(
            Diagnostic::new(
                rules::BAD_CONSTRAINT,
                span,
                "ranges are for force constraints".to_string(),
            )
            .help(
                "command motion exactly (`vz = -5 mm/s`); the bias QP chooses forces within ranges",
            ),
        );
        return None;
    }
    let r = ctx.ev().vector(range, 2, dim, &var.name)?;
    let p = match prefer {
        Some(e) => Some(ctx.ev().scalar(e, dim, &var.name)?),
        None => None,
    };
    if r[0] >= r[1] || p.is_some_and(|p| p < r[0] || p > r[1]) {
        ctx.diags.push(
            Diagnostic::new(rules::OUT_OF_RANGE, span, format!("the range of `{}` is empty or does not contain its preferred value", var.name))
                .help("write `VAR in [low, high] prefer value` with low < high and the preferred value inside"),
        );
        return None;
    }
    let setpoint = Setpoint::Range {
        min: r[0],
        max: r[1],
        prefer: p,
    };
    Some((kind, axis, setpoint))
}

/// A constraint form written in the block it cannot belong to.
fn wrong_block(ctx: &mut Ctx, span: Span, message: &str, help: &str) {
    ctx.diags.push(
        Diagnostic::new(rules::BAD_CONSTRAINT, span, message.to_string()).help(help.to_string()),
    );
}

fn unknown_var(ctx: &mut Ctx, name: &str, span: Span) {
    let all = axis::POSITION_VARS
        .iter()
        .chain(&axis::VELOCITY_VARS)
        .chain(&axis::WRENCH_VARS)
        .copied();
    ctx.diags.push(
        Diagnostic::new(
            rules::UNRESOLVED,
            span,
            format!("`{name}` is not an axis variable"),
        )
        .did_you_mean(name, all, || {
            "axis variables: x y z rx ry rz (position), vx vy vz wx wy wz (velocity), fx fy fz tx ty tz (wrench); vectors p, v, w, f, tau".into()
        }),
    );
}

#[cfg(test)]
mod tests {
    use super::describe;

    #[test]
    fn directions_read_as_axes_or_combinations() {
        assert_eq!(describe(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], true), "vz");
        assert_eq!(describe(&[0.0, 0.0, 0.0, 0.0, 0.0, -2.0], false), "tz");
        let c = 0.5e-3 / (2.0 * std::f64::consts::PI);
        assert_eq!(
            describe(&[0.0, 0.0, 1.0, 0.0, 0.0, -c], true),
            "vz - 7.958e-5 * wz"
        );
    }
}
