//! Expression evaluation with dimension checking.
//!
//! Two evaluators share one walk over [`Expr`]:
//! - constants ([`Val`]): numbers and nested lists in SI with their dimension;
//! - linear forms ([`Lin`]) over the axis variables, for constraints
//!   `Σ cᵢ·varᵢ = b`.
//!
//! Zero needs no unit (`w = 0`, `position [0, 0, 0]`): zero is zero in every unit.

use crate::diagnostic::Diagnostic;
use crate::model::axis::{VarKind, axis_var, vector_var};
use crate::model::text::fmt_num;
use crate::model::units::{self, Dim, Quantity};
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{BinOp, Expr, ExprKind, UnitText};

/// A constant value: a quantity or a list of values (vectors, point lists).
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Val {
    Q(Quantity),
    List(Vec<Val>, Span),
}

impl Val {
    /// The flat numbers and their common dimension if this is a list of scalars
    /// (or a scalar) of one dimension, else None. Zeros fit any dimension.
    pub(super) fn scalars(&self) -> Option<(Vec<f64>, Option<Dim>)> {
        match self {
            Val::Q(q) => Some((vec![q.value], dim_of(*q))),
            Val::List(items, _) => {
                let mut out = Vec::new();
                let mut dim = None;
                for it in items {
                    let Val::Q(q) = it else { return None };
                    out.push(q.value);
                    match (dim, dim_of(*q)) {
                        (Some(a), Some(b)) if a != b => return None,
                        (None, d) => dim = d,
                        _ => {}
                    }
                }
                Some((out, dim))
            }
        }
    }
}

/// The dimension of a quantity, or None for an exact zero (compatible with anything).
fn dim_of(q: Quantity) -> Option<Dim> {
    if q.value == 0.0 && q.dim.is_none() {
        None
    } else {
        Some(q.dim)
    }
}

/// A linear form Σ coef[i]·var[i] + constant over one kind of variable.
/// `dim` is the dimension of every term (the equation's dimension).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Lin {
    pub coef: [f64; 6],
    pub kind: Option<VarKind>,
    pub constant: f64,
    pub dim: Option<Dim>,
}

/// An evaluated expression in a constraint: a constant or a linear form.
#[derive(Clone, Debug)]
pub(super) enum Lv {
    C(Val),
    L(Lin),
}

pub(super) struct Eval<'d> {
    pub diags: &'d mut Vec<Diagnostic>,
}

fn unit_of(u: &UnitText, diags: &mut Vec<Diagnostic>) -> Option<(f64, Dim)> {
    if !u.known {
        let word = u.text.split(['*', '/', '^']).next().unwrap_or("");
        let mut d = Diagnostic::new(
            rules::UNKNOWN_UNIT,
            u.span,
            format!("unknown unit `{}`", u.text),
        )
        .primary("not a unit");
        d = if axis_var(word).is_some() || vector_var(word).is_some() {
            d.help(format!(
                "to multiply by the axis variable `{word}`, write `* {word}`"
            ))
        } else if let Some(s) = crate::model::text::suggest(word, units::ATOMS.iter().copied()) {
            d.help(format!(
                "did you mean `{s}`? units are built from {}",
                units::ATOMS.join(", ")
            ))
        } else if word == "Nm" {
            d.help("write the product with `*`: `N*m`")
        } else {
            d.help(format!(
                "units are built from {} with `*`, `/` and `^`",
                units::ATOMS.join(", ")
            ))
        };
        diags.push(d);
        return None;
    }
    match units::parse_unit(&u.text) {
        Ok(v) => Some(v),
        Err(msg) => {
            diags.push(Diagnostic::new(rules::UNKNOWN_UNIT, u.span, msg.0).primary("in this unit"));
            None
        }
    }
}

fn scale_val(v: Val, s: f64, d: Dim) -> Val {
    match v {
        Val::Q(q) => Val::Q(Quantity::new(q.value * s, q.dim.times(d))),
        Val::List(items, sp) => {
            Val::List(items.into_iter().map(|i| scale_val(i, s, d)).collect(), sp)
        }
    }
}

impl Eval<'_> {
    fn err(&mut self, code: rules::Code, span: Span, msg: String, help: Option<String>) {
        let mut d = Diagnostic::new(code, span, msg);
        if let Some(h) = help {
            d = d.help(h);
        }
        self.diags.push(d);
    }

    /// Evaluate a constant expression. Reports and returns None on error.
    pub(super) fn constant(&mut self, e: &Expr) -> Option<Val> {
        match self.walk(e, false)? {
            Lv::C(v) => Some(v),
            Lv::L(_) => {
                self.err(
                    rules::BAD_CONSTRAINT,
                    e.span,
                    "expected a constant value, found an axis variable".into(),
                    Some("axis variables (`vz`, `fx`, ...) appear only in constraints and conditions".into()),
                );
                None
            }
        }
    }

    /// Evaluate a constant scalar of the expected dimension.
    /// Bare numbers are accepted only for dimensionless quantities or zero.
    pub(super) fn scalar(&mut self, e: &Expr, want: Dim, what: &str) -> Option<f64> {
        match self.constant(e)? {
            Val::Q(q) => self.check_dim(q, want, e.span, what),
            Val::List(..) => {
                self.err(
                    rules::DIMENSION,
                    e.span,
                    format!("expected a single {what}, found a list"),
                    None,
                );
                None
            }
        }
    }

    /// Check a quantity's dimension, reporting TF0102/TF0103.
    pub(super) fn check_dim(
        &mut self,
        q: Quantity,
        want: Dim,
        span: Span,
        what: &str,
    ) -> Option<f64> {
        if q.dim == want || (q.value == 0.0 && q.dim.is_none()) {
            return Some(q.value);
        }
        // a frequency may be written in rad/s: 2π rad/s is 1 Hz
        if want == Dim::FREQUENCY
            && let Some(hz) = units::frequency_hz(q)
        {
            return Some(hz);
        }
        if q.dim.is_none() {
            self.err(
                rules::MISSING_UNIT,
                span,
                format!("`{what}` needs a unit: expected {want}, found a bare number"),
                Some(format!(
                    "write the unit, e.g. `{} {}`",
                    fmt_num(q.value),
                    want.si_unit()
                )),
            );
        } else {
            self.err(
                rules::DIMENSION,
                span,
                format!("`{what}` expects {want}, found {}", q.dim),
                Some(format!(
                    "write a quantity in {} or a unit of the same dimension",
                    want.si_unit()
                )),
            );
        }
        None
    }

    /// Evaluate a list of `n` scalars (or a scalar 0, broadcast) of one dimension.
    pub(super) fn vector(&mut self, e: &Expr, n: usize, want: Dim, what: &str) -> Option<Vec<f64>> {
        let v = self.constant(e)?;
        if let Val::Q(q) = v
            && q.value == 0.0
        {
            self.check_dim(q, want, e.span, what)?;
            return Some(vec![0.0; n]);
        }
        let Some((nums, dim)) = v.scalars() else {
            self.err(
                rules::DIMENSION,
                e.span,
                format!("`{what}` expects a list of {n} numbers of one dimension"),
                Some(format!(
                    "write `[{}]` with one unit after the bracket",
                    vec!["…"; n].join(", ")
                )),
            );
            return None;
        };
        if nums.len() != n {
            self.err(
                rules::DIMENSION,
                e.span,
                format!("`{what}` expects {n} components, found {}", nums.len()),
                Some(format!("write `[{}]` with a unit", vec!["…"; n].join(", "))),
            );
            return None;
        }
        let found = dim.unwrap_or(Dim::NONE);
        if nums.iter().all(|x| *x == 0.0) && dim.is_none() {
            return Some(nums);
        }
        self.check_dim(Quantity::new(1.0, found), want, e.span, what)?;
        Some(nums)
    }

    /// Evaluate an expression that may contain axis variables.
    pub(super) fn linear(&mut self, e: &Expr) -> Option<Lv> {
        self.walk(e, true)
    }

    fn walk(&mut self, e: &Expr, allow_vars: bool) -> Option<Lv> {
        Some(match &e.kind {
            ExprKind::Number { value, unit } => {
                let (s, d) = match unit {
                    Some(u) => unit_of(u, self.diags)?,
                    None => (1.0, Dim::NONE),
                };
                if !value.is_finite() {
                    self.err(
                        rules::OUT_OF_RANGE,
                        e.span,
                        "number out of range".into(),
                        None,
                    );
                    return None;
                }
                Lv::C(Val::Q(Quantity::new(value * s, d)))
            }
            ExprKind::Vector { items, unit } => {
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
                let list = Val::List(vals, e.span);
                Lv::C(match su {
                    Some((s, d)) => scale_val(list, s, d),
                    None => list,
                })
            }
            ExprKind::Path(parts) => {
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
                    e.span,
                    format!("`{name}` is not a value here"),
                    help,
                );
                return None;
            }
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
            ExprKind::Pow { base, exp } => {
                let b = self.walk(base, false)?;
                let x = self.walk(exp, false)?;
                match (b, x) {
                    (Lv::C(Val::Q(b)), Lv::C(Val::Q(x))) if x.dim.is_none() => {
                        if b.dim.is_none() {
                            Lv::C(Val::Q(Quantity::number(b.value.powf(x.value))))
                        } else if x.value.fract() == 0.0 && x.value.abs() <= 8.0 {
                            Lv::C(Val::Q(Quantity::new(
                                b.value.powi(x.value as i32),
                                b.dim.powi(x.value as i8),
                            )))
                        } else {
                            self.err(
                                rules::DIMENSION,
                                e.span,
                                "a dimensioned quantity needs an integer power".into(),
                                None,
                            );
                            return None;
                        }
                    }
                    _ => {
                        self.err(
                            rules::DIMENSION,
                            exp.span,
                            "the exponent must be a dimensionless number".into(),
                            None,
                        );
                        return None;
                    }
                }
            }
            ExprKind::Call { name, args } => {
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
                        e.span,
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
                Lv::C(Val::Q(Quantity::number(f(a.value))))
            }
            ExprKind::Bin { op, lhs, rhs } => {
                let a = self.walk(lhs, allow_vars);
                let b = self.walk(rhs, allow_vars);
                let (a, b) = (a?, b?);
                self.binary(*op, a, b, e.span, lhs.span, rhs.span)?
            }
        })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::SourceFile;
    use crate::syntax;

    fn rhs(src: &str) -> Expr {
        let text = format!("task t {{\n phase p {{\n  artificial {{ {src} }}\n }}\n}}\n");
        let (ast, d) = syntax::parse(&SourceFile::new("t", text));
        assert!(d.is_empty(), "{d:?}");
        match &ast.tasks[0].phases[0].artificial[0].constraints[0] {
            crate::syntax::ast::Constraint::Eq { rhs, .. } => rhs.clone(),
            c => panic!("{c:?}"),
        }
    }

    #[test]
    fn screw_coupling_is_a_velocity() {
        let mut diags = vec![];
        let mut ev = Eval { diags: &mut diags };
        let Some(Lv::L(l)) = ev.linear(&rhs("vz = 0.5 mm/rev * wz")) else {
            panic!()
        };
        assert_eq!(l.kind, Some(VarKind::Velocity));
        assert_eq!(l.dim, Some(Dim::VELOCITY));
        approx::assert_relative_eq!(l.coef[5], 0.5e-3 / (2.0 * std::f64::consts::PI));
        assert!(diags.is_empty());
    }

    #[test]
    fn adding_force_to_velocity_is_a_dimension_error() {
        let mut diags = vec![];
        let mut ev = Eval { diags: &mut diags };
        assert!(ev.linear(&rhs("vz = 2 mm/s + 3 N")).is_none());
        assert_eq!(diags[0].code, rules::DIMENSION);
        assert!(
            diags[0].message.contains("velocity (m/s)") && diags[0].message.contains("force (N)")
        );
    }

    #[test]
    fn operators_follow_precedence_and_associativity() {
        let mut diags = vec![];
        let mut ev = Eval { diags: &mut diags };
        let num = |ev: &mut Eval, s: &str| match ev.constant(&rhs(&format!("x = {s}"))) {
            Some(Val::Q(q)) => q.value,
            v => panic!("{s}: {v:?}"),
        };
        assert_eq!(num(&mut ev, "1 + 2 * 3 ^ 2"), 19.0);
        assert_eq!(num(&mut ev, "-2 ^ 2"), -4.0);
        assert_eq!(num(&mut ev, "8 / 2 / 2"), 2.0);
        assert_eq!(num(&mut ev, "2 ^ 3 ^ 2"), 512.0);
        assert_eq!(num(&mut ev, "10 - 4 - 3"), 3.0);
        assert_eq!(num(&mut ev, "2 * (3 + 4)"), 14.0);
        assert!(diags.is_empty());
    }

    #[test]
    fn frequencies_accept_hz_and_rad_per_s() {
        let mut diags = vec![];
        let mut ev = Eval { diags: &mut diags };
        let hz = |ev: &mut Eval, s: &str| {
            ev.scalar(&rhs(&format!("x = {s}")), Dim::FREQUENCY, "bandwidth")
        };
        assert_eq!(hz(&mut ev, "30 Hz"), Some(30.0));
        assert_eq!(hz(&mut ev, "1 kHz"), Some(1000.0));
        // 60π rad/s = 30 Hz
        let v = hz(&mut ev, "60 * pi * 1 rad/s").unwrap();
        assert!((v - 30.0).abs() < 1e-12, "{v}");
        assert!(ev.diags.is_empty());
        // an angular velocity is not a frequency the other way round: `wz = 2 Hz` stays an error
        assert_eq!(
            ev.scalar(&rhs("x = 2 Hz"), Dim::ANGULAR_VELOCITY, "wz"),
            None
        );
    }

    #[test]
    fn vectors_need_one_dimension() {
        let mut diags = vec![];
        let mut ev = Eval { diags: &mut diags };
        assert_eq!(
            ev.vector(&rhs("x = [1 mm, 2 mm, 0]"), 3, Dim::LENGTH, "p"),
            Some(vec![1e-3, 2e-3, 0.0])
        );
        assert_eq!(
            ev.vector(&rhs("x = [1 mm, 2 N, 0]"), 3, Dim::LENGTH, "p"),
            None
        );
        assert_eq!(diags.len(), 1);
        assert!(
            diags[0].message.contains("one dimension"),
            "{}",
            diags[0].message
        );
    }
}
