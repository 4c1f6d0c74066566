//! A phase's natural and artificial constraints → six motion rows and six
//! wrench rows (compliance frame, SI), its paths and its sticking contacts.
//! This is resolution only: whether the rows are well posed (section 7.1,
//! TF0201–TF0204) is decided on them by [`super::facts`] and reported by the
//! lints.

use super::Ctx;
use super::eval::{self, Lv, Val};
use crate::diagnostic::Diagnostic;
use crate::model::axis::{self, VarKind, axis_var, var_name, vector_var};
use crate::model::task::*;
use crate::model::text::fmt_num;
use crate::model::units::Dim;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{self, ConstraintBlock, Expr, ExprKind, PhaseDecl};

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
pub(super) fn phase_rows(ctx: &mut Ctx, ph: &PhaseDecl) -> PhaseRows {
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
                ctx.diags.push(
                    Diagnostic::new(
                        rules::DUPLICATE,
                        b.span,
                        format!("a second `{word}` block in phase `{}`", ph.name.name),
                    )
                    .label(blocks[0].span, "first one here")
                    .help(format!("put all {word} constraints in one block")),
                );
                continue;
            }
            block(ctx, b, origin, &mut out);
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

fn block(ctx: &mut Ctx, b: &ConstraintBlock, origin: Origin, out: &mut PhaseRows) {
    if let Some(free) = b.free {
        for axis in 0..6 {
            let text = format!("natural free ({} = 0)", axis::WRENCH_VARS[axis]);
            push(
                out,
                VarKind::Wrench,
                origin,
                unit_row(axis),
                Setpoint::Constant { value: 0.0 },
                text,
                free,
            );
        }
        return;
    }
    for c in &b.constraints {
        let text = ctx.file.slice(c.span()).to_string();
        match c {
            ast::Constraint::Eq { lhs, rhs, span } => eq(ctx, lhs, rhs, *span, origin, text, out),
            ast::Constraint::Range {
                var,
                range,
                prefer,
                span,
            } => {
                if origin == Origin::Natural {
                    wrong_block(
                        ctx,
                        *span,
                        "a range is a command, not a natural constraint",
                        "move `VAR in [...]` to the `artificial` block",
                    );
                    continue;
                }
                let Some((kind, axis, dim)) = axis_var(&var.name) else {
                    unknown_var(ctx, &var.name, var.span);
                    continue;
                };
                if is_motion(kind) {
                    ctx.diags.push(
                        Diagnostic::new(rules::BAD_CONSTRAINT, *span, "ranges are for force constraints".to_string())
                            .help("command motion exactly (`vz = -5 mm/s`); the bias QP chooses forces within ranges"),
                    );
                    continue;
                }
                let Some(r) = ctx.ev().vector(range, 2, dim, &var.name) else {
                    continue;
                };
                let p = match prefer {
                    Some(e) => match ctx.ev().scalar(e, dim, &var.name) {
                        Some(v) => Some(v),
                        None => continue,
                    },
                    None => None,
                };
                if r[0] >= r[1] || p.is_some_and(|p| p < r[0] || p > r[1]) {
                    ctx.diags.push(
                        Diagnostic::new(rules::OUT_OF_RANGE, *span, format!("the range of `{}` is empty or does not contain its preferred value", var.name))
                            .help("write `VAR in [low, high] prefer value` with low < high and the preferred value inside"),
                    );
                    continue;
                }
                push(
                    out,
                    kind,
                    origin,
                    unit_row(axis),
                    Setpoint::Range {
                        min: r[0],
                        max: r[1],
                        prefer: p,
                    },
                    text,
                    *span,
                );
            }
            ast::Constraint::Path {
                plane,
                shapes,
                speed,
                span,
            } => {
                if origin == Origin::Natural {
                    wrong_block(
                        ctx,
                        *span,
                        "a path is a command, not a natural constraint",
                        "move the path to the `artificial` block",
                    );
                    continue;
                }
                if let Some(p) = path(ctx, plane, shapes, speed) {
                    let idx = out.paths.len();
                    for (component, axis) in p.axes.into_iter().enumerate() {
                        push(
                            out,
                            VarKind::Position,
                            origin,
                            unit_row(axis),
                            Setpoint::Path {
                                path: idx,
                                component,
                            },
                            text.clone(),
                            *span,
                        );
                    }
                    out.paths.push(p);
                }
            }
            ast::Constraint::Friction {
                vars,
                rhs,
                stick,
                span,
            } => friction(ctx, vars, rhs, *stick, *span, origin, text, out),
        }
    }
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
    let help = crate::model::text::did_you_mean(name, all, || {
        "axis variables: x y z rx ry rz (position), vx vy vz wx wy wz (velocity), fx fy fz tx ty tz (wrench); vectors p, v, w, f, tau".into()
    });
    ctx.diags.push(
        Diagnostic::new(
            rules::UNRESOLVED,
            span,
            format!("`{name}` is not an axis variable"),
        )
        .help(help),
    );
}

fn eq(
    ctx: &mut Ctx,
    lhs: &Expr,
    rhs: &Expr,
    span: Span,
    origin: Origin,
    text: String,
    out: &mut PhaseRows,
) {
    // vector shorthand: v = [..] mm/s, w = 0, f = [..] N, tau = 0, p = [..] mm
    if let Some(id) = lhs.as_ident()
        && let Some((kind, first)) = vector_var(&id.name)
    {
        let dim = axis_var(var_name(kind, first))
            .map(|x| x.2)
            .unwrap_or(Dim::NONE);
        let Some(vals) = ctx.ev().vector(rhs, 3, dim, &id.name) else {
            return;
        };
        for (k, v) in vals.into_iter().enumerate() {
            push(
                out,
                kind,
                origin,
                unit_row(first + k),
                Setpoint::Constant { value: v },
                text.clone(),
                span,
            );
        }
        return;
    }
    // single variable = setpoint (constant or ramp): the common case, best messages
    if let Some(id) = lhs.as_ident()
        && let Some((kind, axis, dim)) = axis_var(&id.name)
        && !mentions_var(rhs)
    {
        let setpoint = if let ExprKind::Call { name, args } = &rhs.kind
            && name.name == "ramp"
        {
            if args.len() != 3 {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::BAD_CONSTRAINT,
                        rhs.span,
                        "`ramp` takes three arguments".to_string(),
                    )
                    .help(format!("write `{} = ramp(FROM, TO, DURATION)`", id.name)),
                );
                return;
            }
            let from = ctx.ev().scalar(&args[0], dim, &id.name);
            let to = ctx.ev().scalar(&args[1], dim, &id.name);
            let d = ctx.ev().scalar(&args[2], Dim::TIME, "ramp duration");
            let (Some(from), Some(to), Some(duration)) = (from, to, d) else {
                return;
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
                return;
            }
            Setpoint::Ramp { from, to, duration }
        } else {
            let Some(v) = ctx.ev().scalar(rhs, dim, &id.name) else {
                return;
            };
            Setpoint::Constant { value: v }
        };
        push(out, kind, origin, unit_row(axis), setpoint, text, span);
        return;
    }
    let (l, r) = (ctx.ev().linear(lhs), ctx.ev().linear(rhs));
    let (Some(l), Some(r)) = (l, r) else { return };
    let as_lin = |v: Lv| match v {
        Lv::L(l) => Some(l),
        Lv::C(Val::Q(q)) => Some(eval::Lin {
            coef: [0.0; 6],
            kind: None,
            constant: q.value,
            dim: Some(q.dim),
        }),
        Lv::C(Val::List(..)) => None,
    };
    let (Some(l), Some(r)) = (as_lin(l), as_lin(r)) else {
        ctx.diags.push(
            Diagnostic::new(
                rules::BAD_CONSTRAINT,
                span,
                "a list on one side of `=` needs a vector variable on the other".to_string(),
            )
            .help("write `v = [...] mm/s` or `f = [...] N`, or one axis at a time"),
        );
        return;
    };
    let (Some(lk), Some(rk)) = (l.kind.or(r.kind), r.kind.or(l.kind)) else {
        ctx.diags.push(
            Diagnostic::new(
                rules::BAD_CONSTRAINT,
                span,
                "this constraint names no axis variable".to_string(),
            )
            .help("a constraint fixes an axis variable: `vz = -5 mm/s`, `vz = 0.5 mm/rev * wz`"),
        );
        return;
    };
    if lk != rk {
        ctx.diags.push(
            Diagnostic::new(
                rules::BAD_CONSTRAINT,
                span,
                "this constraint mixes motion and force variables".to_string(),
            )
            .label(lhs.span, "one kind here")
            .label(rhs.span, "another kind here")
            .help("a constraint is over motion variables or over force variables, not both"),
        );
        return;
    }
    let mixed_ft = lk == VarKind::Wrench;
    if let (Some(a), Some(b)) = (l.dim, r.dim) {
        let same = if mixed_ft {
            a.without_angle() == b.without_angle()
        } else {
            a == b
        };
        if !same {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DIMENSION,
                    span,
                    format!("the two sides of `=` differ: {a} and {b}"),
                )
                .label(lhs.span, format!("{a}"))
                .label(rhs.span, format!("{b}"))
                .help("both sides of a constraint must have the same dimension"),
            );
            return;
        }
    }
    let coef: [f64; 6] = std::array::from_fn(|i| l.coef[i] - r.coef[i]);
    push(
        out,
        lk,
        origin,
        coef,
        Setpoint::Constant {
            value: r.constant - l.constant,
        },
        text,
        span,
    );
}

fn mentions_var(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Path(p) => p.len() == 1 && axis_var(&p[0].name).is_some(),
        ExprKind::Number { .. } => false,
        ExprKind::Vector { items, .. } => items.iter().any(mentions_var),
        ExprKind::Call { args, .. } => args.iter().any(mentions_var),
        ExprKind::Abs(x) | ExprKind::Neg(x) => mentions_var(x),
        ExprKind::Bin { lhs, rhs, .. } => mentions_var(lhs) || mentions_var(rhs),
        ExprKind::Pow { base, exp } => mentions_var(base) || mentions_var(exp),
    }
}

/// `friction fx, fy = μ·|fz|`: sliding, natural wrench rows (the drag).
/// `stick fx, fy <= μ·|fz|`: sticking, natural motion rows vx = vy = 0 held by
/// friction, and a cone ‖(fx, fy)‖ ≤ μ·|fz| the bias QP must respect.
#[allow(clippy::too_many_arguments)]
fn friction(
    ctx: &mut Ctx,
    vars: &[ast::Ident],
    rhs: &Expr,
    stick: bool,
    span: Span,
    origin: Origin,
    text: String,
    out: &mut PhaseRows,
) {
    let help = if stick {
        "write a sticking contact as `stick fx, fy <= 0.5 * |fz|`"
    } else {
        "write Coulomb friction as `friction fx, fy = 0.2 * |fz|`"
    };
    let not_friction = |ctx: &mut Ctx| {
        let d = Diagnostic::new(
            rules::BAD_CONSTRAINT,
            rhs.span,
            "expected `MU * |NORMAL|`".to_string(),
        );
        ctx.diags.push(d.help(help));
    };
    if origin == Origin::Artificial {
        let help = "move `friction ...` or `stick ...` to the `natural` block: the contact, not the controller, sets it";
        wrong_block(ctx, span, "friction is a natural constraint", help);
        return;
    }
    let ExprKind::Bin {
        op: ast::BinOp::Mul,
        lhs: a,
        rhs: b,
    } = &rhs.kind
    else {
        not_friction(ctx);
        return;
    };
    let (mu_e, abs_e) = if matches!(b.kind, ExprKind::Abs(_)) {
        (a, b)
    } else {
        (b, a)
    };
    let ExprKind::Abs(inner) = &abs_e.kind else {
        not_friction(ctx);
        return;
    };
    let Some(normal) = inner
        .as_ident()
        .and_then(|i| axis_var(&i.name))
        .filter(|v| v.0 == VarKind::Wrench && v.1 < 3)
    else {
        ctx.diags.push(
            Diagnostic::new(
                rules::BAD_CONSTRAINT,
                inner.span,
                "the normal force must be `fx`, `fy` or `fz`".to_string(),
            )
            .help(help),
        );
        return;
    };
    let Some(mu) = ctx.ev().scalar(mu_e, Dim::NONE, "friction coefficient") else {
        return;
    };
    if mu < 0.0 {
        ctx.diags.push(
            Diagnostic::new(
                rules::OUT_OF_RANGE,
                mu_e.span,
                "a friction coefficient is non-negative".to_string(),
            )
            .help("μ is a magnitude, typically 0.1–0.6; friction always opposes sliding"),
        );
        return;
    }
    let mut stuck = Vec::new();
    for v in vars {
        match axis_var(&v.name) {
            Some((VarKind::Wrench, axis, _)) if axis < 3 && axis != normal.1 && stick => {
                // held by friction: no motion along this axis
                push(
                    out,
                    VarKind::Velocity,
                    origin,
                    unit_row(axis),
                    Setpoint::Constant { value: 0.0 },
                    text.clone(),
                    span,
                );
                stuck.push(axis);
            }
            Some((VarKind::Wrench, axis, _)) if axis < 3 && axis != normal.1 => {
                push(
                    out,
                    VarKind::Wrench,
                    origin,
                    unit_row(axis),
                    Setpoint::Friction {
                        mu,
                        normal_axis: normal.1,
                    },
                    text.clone(),
                    span,
                );
            }
            Some((VarKind::Wrench, axis, _)) if axis == normal.1 => {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::BAD_CONSTRAINT,
                        v.span,
                        "friction acts across the normal, not along it".to_string(),
                    )
                    .help(help),
                );
            }
            _ => ctx.diags.push(
                Diagnostic::new(
                    rules::BAD_CONSTRAINT,
                    v.span,
                    format!("`{}` is not a tangential force", v.name),
                )
                .help(help),
            ),
        }
    }
    if !stuck.is_empty() {
        out.sticks.push(Stick {
            axes: stuck,
            mu,
            normal_axis: normal.1,
            text,
            span,
        });
    }
}

fn path(ctx: &mut Ctx, plane: &ast::Ident, shapes: &[ast::Shape], speed: &Expr) -> Option<Path> {
    let axes = match plane.name.as_str() {
        "xy" => [0, 1],
        "yz" => [1, 2],
        _ => [2, 0],
    };
    let mut segments = Vec::new();
    let mut ok = true;
    for s in shapes {
        match s {
            ast::Shape::Polyline { points, span } => {
                let Some(v) = ctx.ev().constant(points) else {
                    ok = false;
                    continue;
                };
                let pts: Option<Vec<[f64; 2]>> = match &v {
                    Val::List(items, _) => items
                        .iter()
                        .map(|it| {
                            let (n, d) = it.scalars()?;
                            (n.len() == 2 && d.is_none_or(|d| d == Dim::LENGTH))
                                .then(|| [n[0], n[1]])
                        })
                        .collect(),
                    _ => None,
                };
                match pts {
                    Some(p) if p.len() >= 2 => {
                        segments.extend(p.windows(2).map(|w| Segment::Line {
                            from: w[0],
                            to: w[1],
                        }));
                    }
                    _ => {
                        ctx.diags.push(
                            Diagnostic::new(
                                rules::DIMENSION,
                                *span,
                                "a polyline is a list of at least two points [a, b] of length"
                                    .to_string(),
                            )
                            .help("write `polyline [[0, 0], [40, 0], [40, 20]] mm`"),
                        );
                        ok = false;
                    }
                }
            }
            ast::Shape::Arc {
                center,
                radius,
                from,
                to,
                ..
            } => {
                let c = ctx.ev().vector(center, 2, Dim::LENGTH, "arc center");
                let r = ctx.ev().scalar(radius, Dim::LENGTH, "arc radius");
                let a = ctx.ev().scalar(from, Dim::ANGLE, "arc start angle");
                let b = ctx.ev().scalar(to, Dim::ANGLE, "arc end angle");
                match (c, r, a, b) {
                    (Some(c), Some(r), Some(a), Some(b)) if r > 0.0 => {
                        segments.push(Segment::Arc {
                            center: [c[0], c[1]],
                            radius: r,
                            from_angle: a,
                            to_angle: b,
                        })
                    }
                    (_, Some(r), ..) if r <= 0.0 => {
                        ctx.diags.push(Diagnostic::new(rules::OUT_OF_RANGE, radius.span, "an arc's radius must be positive".to_string()).help("give the radius as a positive length; the direction comes from `from` and `to`"));
                        ok = false;
                    }
                    _ => ok = false,
                }
            }
        }
    }
    let speed_v = ctx.ev().scalar(speed, Dim::VELOCITY, "path speed");
    let speed_v = match speed_v {
        Some(v) if v > 0.0 => v,
        Some(_) => {
            ctx.diags.push(Diagnostic::new(rules::OUT_OF_RANGE, speed.span, "a path's speed must be positive".to_string()).help("the path is traversed in the order written; reverse the points to go the other way"));
            return None;
        }
        None => return None,
    };
    if !ok {
        return None;
    }
    let length = segments.iter().map(Segment::length).sum();
    Some(Path {
        axes,
        segments,
        speed: speed_v,
        length,
    })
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
