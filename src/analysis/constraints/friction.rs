//! Coulomb contact in the natural block.
//!
//! `friction fx, fy = μ·|fz|`: sliding, natural wrench rows (the drag).
//! `stick fx, fy <= μ·|fz|`: sticking, natural motion rows vx = vy = 0 held by
//! friction, and a cone ‖(fx, fy)‖ ≤ μ·|fz| the bias QP must respect.
//! `friction tz = r·|fz|`: a friction torque about an axis, r a length (the
//! effective radius of a contact patch or a thread's friction, μ·r_m): a
//! natural torque row the plant's torque budget must also cover.

use super::{PhaseRows, push, unit_row, wrong_block};
use crate::analysis::Ctx;
use crate::diagnostic::Diagnostic;
use crate::model::axis::{VarKind, axis_var};
use crate::model::task::*;
use crate::model::units::Dim;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{self, Expr, ExprKind};

/// One `friction`/`stick` constraint and where it was written.
pub(super) struct Friction<'a> {
    pub(super) vars: &'a [ast::Ident],
    pub(super) rhs: &'a Expr,
    pub(super) stick: bool,
    pub(super) span: Span,
    pub(super) origin: Origin,
    pub(super) text: String,
}

impl Friction<'_> {
    fn help(&self) -> &'static str {
        if self.stick {
            "write a sticking contact as `stick fx, fy <= 0.5 * |fz|`"
        } else {
            "write Coulomb friction as `friction fx, fy = 0.2 * |fz|`"
        }
    }
}

pub(super) fn friction(ctx: &mut Ctx, c: Friction<'_>, out: &mut PhaseRows) {
    if c.origin == Origin::Artificial {
        let help = "move `friction ...` or `stick ...` to the `natural` block: the contact, not the controller, sets it";
        wrong_block(ctx, c.span, "friction is a natural constraint", help);
        return;
    }
    let torques = c
        .vars
        .iter()
        .filter(|v| matches!(axis_var(&v.name), Some((VarKind::Wrench, a, _)) if a >= 3))
        .count();
    if torques > 0 {
        torque_friction(ctx, &c, torques, out);
        return;
    }
    let Some((mu, normal)) = law(ctx, &c, Dim::NONE) else {
        return;
    };
    let mut stuck = Vec::new();
    for v in c.vars {
        match axis_var(&v.name) {
            Some((VarKind::Wrench, axis, _)) if axis < 3 && axis != normal => {
                let (kind, setpoint) = if c.stick {
                    // held by friction: no motion along this axis
                    stuck.push(axis);
                    (VarKind::Velocity, Setpoint::Constant { value: 0.0 })
                } else {
                    let normal_axis = normal;
                    (VarKind::Wrench, Setpoint::Friction { mu, normal_axis })
                };
                let row = unit_row(axis);
                push(out, kind, c.origin, row, setpoint, c.text.clone(), c.span);
            }
            Some((VarKind::Wrench, axis, _)) if axis == normal => {
                let d = Diagnostic::new(
                    rules::BAD_CONSTRAINT,
                    v.span,
                    "friction acts across the normal, not along it".to_string(),
                );
                ctx.diags.push(d.help(c.help()));
            }
            _ => {
                let d = Diagnostic::new(
                    rules::BAD_CONSTRAINT,
                    v.span,
                    format!("`{}` is not a tangential force", v.name),
                );
                ctx.diags.push(d.help(c.help()));
            }
        }
    }
    if !stuck.is_empty() {
        out.sticks.push(Stick {
            axes: stuck,
            mu,
            normal_axis: normal,
            text: c.text,
            span: c.span,
        });
    }
}

/// `friction tz = r * |fz|`: torque rows with a friction radius.
fn torque_friction(ctx: &mut Ctx, c: &Friction<'_>, torques: usize, out: &mut PhaseRows) {
    if torques != c.vars.len() || c.stick {
        let (at, message) = if c.stick {
            (
                c.span,
                "a sticking contact holds forces, not torques".to_string(),
            )
        } else {
            (
                c.span,
                "one `friction` is on forces or on torques, not both".to_string(),
            )
        };
        ctx.diags.push(
            Diagnostic::new(rules::BAD_CONSTRAINT, at, message).help(
                "write torque friction on its own, with a radius: `friction tz = 2 mm * |fz|`",
            ),
        );
        return;
    }
    let Some((radius, normal)) = law(ctx, c, Dim::LENGTH) else {
        return;
    };
    for v in c.vars {
        if let Some((VarKind::Wrench, axis, _)) = axis_var(&v.name) {
            let setpoint = Setpoint::Friction {
                mu: radius,
                normal_axis: normal,
            };
            push(
                out,
                VarKind::Wrench,
                c.origin,
                unit_row(axis),
                setpoint,
                c.text.clone(),
                c.span,
            );
        }
    }
}

/// `MU * |NORMAL|` (either order) → (μ, the normal's axis 0–2); μ of
/// dimension `dim` (a number for forces, a length for torques).
fn law(ctx: &mut Ctx, c: &Friction<'_>, dim: Dim) -> Option<(f64, usize)> {
    let not_friction = |ctx: &mut Ctx| {
        let d = Diagnostic::new(
            rules::BAD_CONSTRAINT,
            c.rhs.span,
            "expected `MU * |NORMAL|`".to_string(),
        );
        ctx.diags.push(d.help(c.help()));
    };
    let ExprKind::Bin {
        op: ast::BinOp::Mul,
        lhs: a,
        rhs: b,
    } = &c.rhs.kind
    else {
        not_friction(ctx);
        return None;
    };
    let (mu_e, abs_e) = if matches!(b.kind, ExprKind::Abs(_)) {
        (a, b)
    } else {
        (b, a)
    };
    let ExprKind::Abs(inner) = &abs_e.kind else {
        not_friction(ctx);
        return None;
    };
    let Some(normal) = inner
        .as_ident()
        .and_then(|i| axis_var(&i.name))
        .filter(|v| v.0 == VarKind::Wrench && v.1 < 3)
    else {
        let d = Diagnostic::new(
            rules::BAD_CONSTRAINT,
            inner.span,
            "the normal force must be `fx`, `fy` or `fz`".to_string(),
        );
        ctx.diags.push(d.help(c.help()));
        return None;
    };
    let what = if dim == Dim::NONE {
        "friction coefficient"
    } else {
        "friction radius"
    };
    let mu = ctx.ev().scalar(mu_e, dim, what)?;
    if mu < 0.0 {
        ctx.diags.push(
            Diagnostic::new(
                rules::OUT_OF_RANGE,
                mu_e.span,
                "a friction coefficient is non-negative".to_string(),
            )
            .help("μ is a magnitude, typically 0.1–0.6; friction always opposes sliding"),
        );
        return None;
    }
    Some((mu, normal.1))
}
