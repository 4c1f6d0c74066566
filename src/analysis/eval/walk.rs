//! The walk over an expression shared by both evaluators: constants carry
//! their dimension, linear forms their variables, and every operation checks
//! what it combines.

use super::{Eval, Lin, Lv, Val, dim_of, scale_val, unit_of};
use crate::diagnostic::Diagnostic;
use crate::model::axis::{VarKind, axis_var};
use crate::model::units::{Dim, Quantity};
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{BinOp, Expr, ExprKind, Ident, UnitText};

/// Whether every number a value holds is finite.
fn finite(v: &Lv) -> bool {
    fn val(v: &Val) -> bool {
        match v {
            Val::Q(q) => q.value.is_finite(),
            Val::List(items, _) => items.iter().all(val),
        }
    }
    match v {
        Lv::C(v) => val(v),
        Lv::L(l) => l.constant.is_finite() && l.coef.iter().all(|c| c.is_finite()),
    }
}

impl Eval<'_> {
    /// An expression's value. A result that is not finite (a division by
    /// zero, an overflow, the root of a negative number) is a located
    /// TF0701 where it first arises, never a value passed on.
    pub(super) fn walk(&mut self, e: &Expr, allow_vars: bool) -> Option<Lv> {
        let v = self.walk_node(e, allow_vars)?;
        if !finite(&v) {
            self.err(
                rules::OUT_OF_RANGE,
                e.span,
                "this value is not a finite number".into(),
                Some("a division by zero, an overflow past 1.8e308 or an undefined function value (the root of a negative number): write the value it stands for".into()),
            );
            return None;
        }
        Some(v)
    }

    fn walk_node(&mut self, e: &Expr, allow_vars: bool) -> Option<Lv> {
        Some(match &e.kind {
            ExprKind::Number { value, unit } => self.number(*value, unit.as_ref(), e.span)?,
            ExprKind::Vector { items, unit } => self.vector_of(items, unit.as_ref(), e.span)?,
            ExprKind::Path(parts) => self.path(parts, allow_vars, e.span)?,
            ExprKind::Neg(inner) => match self.walk(inner, allow_vars)? {
                Lv::C(v) => Lv::C(scale_val(v, -1.0, Dim::NONE)),
                Lv::L(mut l) => {
                    l.coef.iter_mut().for_each(|c| *c = -*c);
                    l.constant = -l.constant;
                    Lv::L(l)
                }
            },
            ExprKind::Abs(inner) => match self.walk(inner, allow_vars)? {
                Lv::C(Val::Q(q)) => Lv::C(Val::Q(Quantity::new(q.value.abs(), q.dim))),
                _ => {
                    self.err(
                        rules::BAD_CONSTRAINT,
                        e.span,
                        "`|...|` of a variable or a list is not linear".into(),
                        Some("magnitudes are allowed in conditions (`|fx| > 15 N`) and in `friction`".into()),
                    );
                    return None;
                }
            },
            ExprKind::Pow { base, exp } => self.pow(base, exp, e.span)?,
            ExprKind::Call { name, args } => self.call(name, args, e.span)?,
            ExprKind::Text(_) => {
                self.err(
                    rules::DIMENSION,
                    e.span,
                    "a string is not a value".into(),
                    Some("strings name files (`file \"robots/ur5e.urdf\"`); write a number with its unit here".into()),
                );
                return None;
            }
            ExprKind::Bin { op, lhs, rhs } => {
                let a = self.walk(lhs, allow_vars);
                let b = self.walk(rhs, allow_vars);
                let (a, b) = (a?, b?);
                self.binary(*op, a, b, e.span, lhs.span, rhs.span)?
            }
        })
    }

    /// A number with its unit, in SI.
    fn number(&mut self, value: f64, unit: Option<&UnitText>, span: Span) -> Option<Lv> {
        let (s, d) = match unit {
            Some(u) => unit_of(u, self.diags)?,
            None => (1.0, Dim::NONE),
        };
        if !value.is_finite() {
            self.err(
                rules::OUT_OF_RANGE,
                span,
                "number out of range".into(),
                None,
            );
            return None;
        }
        Some(Lv::C(Val::Q(Quantity::new(value * s, d))))
    }

    /// `[a, b, c] UNIT`: the unit applies to every item.
    fn vector_of(&mut self, items: &[Expr], unit: Option<&UnitText>, span: Span) -> Option<Lv> {
        let mut vals = Vec::new();
        let mut ok = true;
        for it in items {
            match self.walk(it, false) {
                Some(Lv::C(v)) => vals.push(v),
                _ => ok = false,
            }
        }
        let su = match unit {
            Some(u) => Some(unit_of(u, self.diags)?),
            None => None,
        };
        if !ok {
            return None;
        }
        let list = Val::List(vals, span);
        Some(Lv::C(match su {
            Some((s, d)) => scale_val(list, s, d),
            None => list,
        }))
    }

    /// A name: `pi`, or an axis variable where variables are allowed.
    fn path(&mut self, parts: &[Ident], allow_vars: bool, span: Span) -> Option<Lv> {
        let name = parts
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>()
            .join(".");
        if name == "pi" {
            return Some(Lv::C(Val::Q(Quantity::number(std::f64::consts::PI))));
        }
        if allow_vars && let Some((kind, axis, dim)) = axis_var(&name) {
            let mut coef = [0.0; 6];
            coef[axis] = 1.0;
            return Some(Lv::L(Lin {
                coef,
                kind: Some(kind),
                constant: 0.0,
                dim: Some(dim),
            }));
        }
        let help = if axis_var(&name).is_some() {
            Some("axis variables appear only in constraints and conditions".into())
        } else {
            None
        };
        self.err(
            rules::UNRESOLVED,
            span,
            format!("`{name}` is not a value here"),
            help,
        );
        None
    }

    /// `base ^ exp`: any real power of a number, an integer power (|n| ≤ 8) of
    /// a dimensioned quantity.
    fn pow(&mut self, base: &Expr, exp: &Expr, span: Span) -> Option<Lv> {
        let b = self.walk(base, false)?;
        let x = self.walk(exp, false)?;
        match (b, x) {
            (Lv::C(Val::Q(b)), Lv::C(Val::Q(x))) if x.dim.is_none() => {
                if b.dim.is_none() {
                    Some(Lv::C(Val::Q(Quantity::number(b.value.powf(x.value)))))
                } else if x.value.fract() == 0.0 && x.value.abs() <= 8.0 {
                    Some(Lv::C(Val::Q(Quantity::new(
                        b.value.powi(x.value as i32),
                        b.dim.powi(x.value as i8),
                    ))))
                } else {
                    self.err(
                        rules::DIMENSION,
                        span,
                        "a dimensioned quantity needs an integer power".into(),
                        None,
                    );
                    None
                }
            }
            _ => {
                self.err(
                    rules::DIMENSION,
                    exp.span,
                    "the exponent must be a dimensionless number".into(),
                    None,
                );
                None
            }
        }
    }

    /// `sin cos tan sqrt exp ln` of one constant scalar; trigonometry takes angles.
    fn call(&mut self, name: &Ident, args: &[Expr], span: Span) -> Option<Lv> {
        let f: fn(f64) -> f64 = match name.name.as_str() {
            "sin" => f64::sin,
            "cos" => f64::cos,
            "tan" => f64::tan,
            "sqrt" => f64::sqrt,
            "exp" => f64::exp,
            "ln" => f64::ln,
            _ => {
                let help = if name.name == "ramp" {
                    Some("`ramp(from, to, duration)` is a setpoint: write it alone on the right of `VAR = ...`".into())
                } else {
                    Some("functions: sin, cos, tan, sqrt, exp, ln; setpoints: ramp(from, to, duration)".into())
                };
                self.err(
                    rules::UNRESOLVED,
                    name.span,
                    format!("unknown function `{}`", name.name),
                    help,
                );
                return None;
            }
        };
        if args.len() != 1 {
            self.err(
                rules::BAD_CONSTRAINT,
                span,
                format!("`{}` takes one argument", name.name),
                None,
            );
            return None;
        }
        let Lv::C(Val::Q(a)) = self.walk(&args[0], false)? else {
            self.err(
                rules::BAD_CONSTRAINT,
                args[0].span,
                "expected a scalar argument".into(),
                None,
            );
            return None;
        };
        let trig = matches!(name.name.as_str(), "sin" | "cos" | "tan");
        if name.name == "sqrt" {
            if a.dim.0.iter().any(|x| x % 2 != 0) {
                self.err(
                    rules::DIMENSION,
                    args[0].span,
                    format!("cannot take the square root of {}", a.dim),
                    None,
                );
                return None;
            }
            return Some(Lv::C(Val::Q(Quantity::new(
                a.value.sqrt(),
                Dim(a.dim.0.map(|x| x / 2)),
            ))));
        }
        if !(a.dim.is_none() || trig && a.dim == Dim::ANGLE) {
            self.err(
                rules::DIMENSION,
                args[0].span,
                format!(
                    "`{}` expects a dimensionless{} argument, found {}",
                    name.name,
                    if trig { " or angle" } else { "" },
                    a.dim
                ),
                None,
            );
            return None;
        }
        Some(Lv::C(Val::Q(Quantity::number(f(a.value)))))
    }

    fn binary(&mut self, op: BinOp, a: Lv, b: Lv, span: Span, la: Span, lb: Span) -> Option<Lv> {
        use BinOp::*;
        match (op, a, b) {
            (Add | Sub, Lv::C(Val::Q(x)), Lv::C(Val::Q(y))) => {
                let dim = self.same_dim(dim_of(x), dim_of(y), span, la, lb)?;
                let v = if op == Add {
                    x.value + y.value
                } else {
                    x.value - y.value
                };
                Some(Lv::C(Val::Q(Quantity::new(v, dim.unwrap_or(Dim::NONE)))))
            }
            (Mul | Div, Lv::C(Val::Q(x)), Lv::C(Val::Q(y))) => Some(Lv::C(Val::Q(if op == Mul {
                Quantity::new(x.value * y.value, x.dim.times(y.dim))
            } else {
                Quantity::new(x.value / y.value, x.dim.per(y.dim))
            }))),
            (Mul, Lv::C(Val::Q(k)), Lv::L(l)) | (Mul, Lv::L(l), Lv::C(Val::Q(k))) => {
                Some(Lv::L(scale_lin(l, k.value, k.dim)))
            }
            (Div, Lv::L(l), Lv::C(Val::Q(k))) => {
                Some(Lv::L(scale_lin(l, 1.0 / k.value, Dim::NONE.per(k.dim))))
            }
            (Add | Sub, a, b) => {
                let (a, b) = (self.as_lin(a, la)?, self.as_lin(b, lb)?);
                let sign = if op == Add { 1.0 } else { -1.0 };
                let kind = match (a.kind, b.kind) {
                    (Some(p), Some(q)) if p != q => {
                        self.err(
                            rules::BAD_CONSTRAINT,
                            span,
                            format!("this mixes {} and {} variables", kind_word(p), kind_word(q)),
                            Some("a constraint is over motion variables or over force variables, not both".into()),
                        );
                        return None;
                    }
                    (p, q) => p.or(q),
                };
                let mixed = kind == Some(VarKind::Wrench) && mixes_force_torque(&a, &b);
                let dim = if mixed {
                    // The pairing ω·τ takes τ per radian; torque is written N*m, so
                    // a force-torque coupling is checked with angle ignored.
                    match (a.dim, b.dim) {
                        // the sum keeps the left operand's dimension
                        (Some(p), Some(q)) if p.without_angle() == q.without_angle() => Some(p),
                        (p, q) => self.same_dim(p, q, span, la, lb)?,
                    }
                } else {
                    self.same_dim(a.dim, b.dim, span, la, lb)?
                };
                Some(Lv::L(Lin {
                    coef: std::array::from_fn(|i| a.coef[i] + sign * b.coef[i]),
                    kind,
                    constant: a.constant + sign * b.constant,
                    dim,
                }))
            }
            (_, Lv::L(_), Lv::L(_)) => {
                self.err(
                    rules::BAD_CONSTRAINT,
                    span,
                    "product of two variables is not linear".into(),
                    Some("constraints are linear: `vz = 0.5 mm/rev * wz`".into()),
                );
                None
            }
            (Div, Lv::C(_), Lv::L(_)) => {
                self.err(
                    rules::BAD_CONSTRAINT,
                    span,
                    "division by a variable is not linear".into(),
                    None,
                );
                None
            }
            (Mul | Div, Lv::C(Val::List(items, sp)), Lv::C(Val::Q(k))) => Some(Lv::C(scale_val(
                Val::List(items, sp),
                if op == Mul { k.value } else { 1.0 / k.value },
                if op == Mul {
                    k.dim
                } else {
                    Dim::NONE.per(k.dim)
                },
            ))),
            (Mul, Lv::C(Val::Q(k)), Lv::C(Val::List(items, sp))) => {
                Some(Lv::C(scale_val(Val::List(items, sp), k.value, k.dim)))
            }
            _ => {
                self.err(
                    rules::BAD_CONSTRAINT,
                    span,
                    "this operation is not defined on lists".into(),
                    None,
                );
                None
            }
        }
    }

    fn as_lin(&mut self, v: Lv, span: Span) -> Option<Lin> {
        match v {
            Lv::L(l) => Some(l),
            Lv::C(Val::Q(q)) => Some(Lin {
                coef: [0.0; 6],
                kind: None,
                constant: q.value,
                dim: dim_of(q),
            }),
            Lv::C(Val::List(..)) => {
                self.err(
                    rules::BAD_CONSTRAINT,
                    span,
                    "a list cannot be added to a scalar".into(),
                    None,
                );
                None
            }
        }
    }

    fn same_dim(
        &mut self,
        a: Option<Dim>,
        b: Option<Dim>,
        span: Span,
        la: Span,
        lb: Span,
    ) -> Option<Option<Dim>> {
        match (a, b) {
            (Some(x), Some(y)) if x != y => {
                self.diags.push(
                    Diagnostic::new(rules::DIMENSION, span, format!("cannot add {x} and {y}"))
                        .label(la, format!("this is {x}"))
                        .label(lb, format!("this is {y}"))
                        .help("both sides of `+`, `-` and `=` must have the same dimension"),
                );
                None
            }
            (x, y) => Some(x.or(y)),
        }
    }
}

fn kind_word(k: VarKind) -> &'static str {
    match k {
        VarKind::Position => "position",
        VarKind::Velocity => "velocity",
        VarKind::Wrench => "force",
    }
}

fn mixes_force_torque(a: &Lin, b: &Lin) -> bool {
    let f = |l: &Lin| l.coef[..3].iter().any(|c| *c != 0.0);
    let t = |l: &Lin| l.coef[3..].iter().any(|c| *c != 0.0);
    (f(a) && t(b)) || (t(a) && f(b))
}

fn scale_lin(mut l: Lin, k: f64, d: Dim) -> Lin {
    l.coef.iter_mut().for_each(|c| *c *= k);
    l.constant *= k;
    l.dim = l.dim.map(|x| x.times(d));
    l
}
