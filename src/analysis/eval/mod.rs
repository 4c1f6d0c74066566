//! Expression evaluation with dimension checking.
//!
//! Two evaluators share one walk over [`Expr`]:
//! - constants ([`Val`]): numbers and nested lists in SI with their dimension;
//! - linear forms ([`Lin`]) over the axis variables, for constraints
//!   `Σ cᵢ·varᵢ = b`.
//!
//! Zero needs no unit (`w = 0`, `position [0, 0, 0]`): zero is zero in every unit.

mod walk;

use crate::diagnostic::Diagnostic;
use crate::model::axis::{VarKind, axis_var, vector_var};
use crate::model::text::fmt_num;
use crate::model::units::{self, Dim, Quantity};
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{Expr, UnitText};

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

/// A linear form Σ coef\[i\]·var\[i\] + constant over one kind of variable.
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
            // the fix replaces the misspelt atom and keeps the rest of the unit
            d.help(format!(
                "did you mean `{s}`? units are built from {}",
                units::ATOMS.join(", ")
            ))
            .replace_with(format!("{s}{}", &u.text[word.len()..]))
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
                Some(if want.written_unit() == want.si_unit() {
                    format!(
                        "write the unit, e.g. `{} {}`",
                        fmt_num(q.value),
                        want.si_unit()
                    )
                } else {
                    format!(
                        "write the unit, e.g. `{} {}` (or in SI, {})",
                        fmt_num(q.value),
                        want.written_unit(),
                        want.si_unit()
                    )
                }),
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
    /// A list of any length of one dimension (`[0, -90, 90] deg`).
    pub(super) fn list(&mut self, e: &Expr, want: Dim, what: &str) -> Option<Vec<f64>> {
        self.numbers(e, want, what, None)
    }

    /// A list of `n` numbers of one dimension; a scalar zero is `n` zeros.
    pub(super) fn vector(&mut self, e: &Expr, n: usize, want: Dim, what: &str) -> Option<Vec<f64>> {
        self.numbers(e, want, what, Some(n))
    }

    /// The numbers of a list of one dimension, `n` of them when given (a
    /// scalar zero is then `n` zeros).
    fn numbers(&mut self, e: &Expr, want: Dim, what: &str, n: Option<usize>) -> Option<Vec<f64>> {
        let v = self.constant(e)?;
        if let (Some(n), Val::Q(q)) = (n, &v)
            && q.value == 0.0
        {
            self.check_dim(*q, want, e.span, what)?;
            return Some(vec![0.0; n]);
        }
        let blanks = |n: usize| vec!["…"; n].join(", ");
        let Some((nums, dim)) = v.scalars() else {
            let (message, help) = match n {
                Some(n) => (
                    format!("`{what}` expects a list of {n} numbers of one dimension"),
                    format!("write `[{}]` with one unit after the bracket", blanks(n)),
                ),
                None => (
                    format!("`{what}` expects a list of numbers of one dimension"),
                    "write `[…, …]` with one unit after the bracket".into(),
                ),
            };
            self.err(rules::DIMENSION, e.span, message, Some(help));
            return None;
        };
        if let Some(n) = n
            && nums.len() != n
        {
            self.err(
                rules::DIMENSION,
                e.span,
                format!("`{what}` expects {n} components, found {}", nums.len()),
                Some(format!("write `[{}]` with a unit", blanks(n))),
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
