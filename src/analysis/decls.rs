//! Declarations (`plant`, `control`, `sensor`, `environment`, `tool`) are
//! checked against declarative schemas: each property's dimension, arity,
//! physical range and whether it may carry `estimate` / `within`. The README's
//! language reference lists these tables.

use super::eval::Eval;
use crate::checked::*;
use crate::diagnostic::Diagnostic;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{self, Expr, ExprKind, PropEntry, Props, Within};
use crate::model::units::Dim;
use std::collections::BTreeMap;

#[derive(Clone, Copy)]
pub enum Shape {
    Scalar(Dim),
    Vector(Dim, usize),
    /// Comma-separated scalars of these dimensions (`noise 0.05 N, 0.002 N*m`).
    Values(&'static [Dim]),
    /// A formula in the curve parameter `s` (a length).
    Formula,
}

#[derive(Clone, Copy)]
pub enum Range {
    Any,
    Positive,
    NonNegative,
    /// A unit direction is normalized; only zero is rejected.
    Direction,
}

pub struct Spec {
    pub key: &'static str,
    pub shape: Shape,
    pub range: Range,
    pub required: bool,
    /// May carry `estimate` and `within`.
    pub uncertain: bool,
    pub doc: &'static str,
}

const fn p(
    key: &'static str,
    shape: Shape,
    range: Range,
    required: bool,
    uncertain: bool,
    doc: &'static str,
) -> Spec {
    Spec {
        key,
        shape,
        range,
        required,
        uncertain,
        doc,
    }
}

use Range::*;
use Shape::*;

const V3L: Shape = Vector(Dim::LENGTH, 3);
const DIR: Shape = Vector(Dim::NONE, 3);

pub static CARTESIAN: &[Spec] = &[
    p(
        "mass",
        Scalar(Dim::MASS),
        Positive,
        true,
        true,
        "true body mass m [kg], typical 1–20",
    ),
    p(
        "inertia",
        Vector(Dim::INERTIA, 3),
        Positive,
        true,
        true,
        "principal inertia [kg·m²], typical 1e-3–1",
    ),
];
pub static TWO_LINK: &[Spec] = &[
    p(
        "link_lengths",
        Vector(Dim::LENGTH, 2),
        Positive,
        true,
        false,
        "l₁, l₂ [m] (Fig. 7-3)",
    ),
    p(
        "link_masses",
        Vector(Dim::MASS, 2),
        Positive,
        true,
        true,
        "m₁, m₂ [kg], mass at each link's midpoint",
    ),
    p(
        "joint_friction",
        Scalar(Dim::ROT_DAMPING),
        NonNegative,
        false,
        false,
        "viscous joint friction D [N·m·s/rad]",
    ),
    p(
        "start_angles",
        Vector(Dim::ANGLE, 2),
        Any,
        true,
        false,
        "q₁, q₂ at start",
    ),
    p(
        "base",
        V3L,
        Any,
        false,
        false,
        "shoulder position in the world [m]",
    ),
];
pub static MODEL_CARTESIAN: &[Spec] = &[
    p(
        "mass",
        Scalar(Dim::MASS),
        Positive,
        false,
        true,
        "controller's mass estimate m̂ [kg]",
    ),
    p(
        "inertia",
        Vector(Dim::INERTIA, 3),
        Positive,
        false,
        true,
        "controller's inertia estimate [kg·m²]",
    ),
];
pub static MODEL_TWO_LINK: &[Spec] = &[p(
    "link_masses",
    Vector(Dim::MASS, 2),
    Positive,
    false,
    true,
    "estimated link masses [kg]",
)];
pub static LIMITS_CARTESIAN: &[Spec] = &[
    p(
        "force",
        Scalar(Dim::FORCE),
        Positive,
        false,
        false,
        "largest force the plant may apply [N]",
    ),
    p(
        "torque",
        Scalar(Dim::TORQUE),
        Positive,
        false,
        false,
        "largest torque the plant may apply [N·m]",
    ),
];
pub static LIMITS_TWO_LINK: &[Spec] = &[
    p(
        "torque",
        Vector(Dim::TORQUE, 2),
        Positive,
        false,
        false,
        "joint torque limits [N·m]",
    ),
    p(
        "force",
        Scalar(Dim::FORCE),
        Positive,
        false,
        false,
        "largest end-effector force [N]",
    ),
];
pub static CONTROL: &[Spec] = &[p(
    "rate",
    Scalar(Dim::FREQUENCY),
    Positive,
    true,
    false,
    "control rate [Hz], typical 500 Hz–4 kHz",
)];
pub static SENSOR: &[Spec] = &[
    p(
        "noise",
        Values(&[Dim::FORCE, Dim::TORQUE]),
        NonNegative,
        false,
        false,
        "white noise σ on force [N] and torque [N·m]",
    ),
    p(
        "filter",
        Scalar(Dim::FREQUENCY),
        Positive,
        false,
        false,
        "first-order low-pass cut-off [Hz]",
    ),
    p(
        "bias",
        Values(&[Dim::FORCE, Dim::TORQUE]),
        Any,
        false,
        false,
        "constant offset on force [N] and torque [N·m]",
    ),
];
pub static TOOL: &[Spec] = &[
    p(
        "start",
        V3L,
        Any,
        true,
        false,
        "tool tip position at start, world [m]",
    ),
    p(
        "orientation",
        Vector(Dim::ANGLE, 3),
        Any,
        false,
        false,
        "roll, pitch, yaw at start (R = Rz·Ry·Rx, REP 103)",
    ),
    p(
        "diameter",
        Scalar(Dim::LENGTH),
        Positive,
        false,
        false,
        "tool diameter [m]",
    ),
    p(
        "length",
        Scalar(Dim::LENGTH),
        Positive,
        false,
        false,
        "tool length [m]",
    ),
    p(
        "mass",
        Scalar(Dim::MASS),
        NonNegative,
        false,
        false,
        "payload mass beyond the plant [kg]",
    ),
];

const STIFF: Spec = p(
    "stiffness",
    Scalar(Dim::STIFFNESS),
    Positive,
    true,
    true,
    "contact stiffness k_E [N/m], typical 1e4–1e7 (7-14)",
);
const DAMP: Spec = p(
    "damping",
    Scalar(Dim::DAMPING),
    NonNegative,
    false,
    false,
    "contact damping [N·s/m]",
);
const FRIC: Spec = p(
    "friction",
    Scalar(Dim::NONE),
    NonNegative,
    false,
    false,
    "Coulomb friction coefficient μ, typical 0.1–0.6",
);

const MAX_F: Spec = p(
    "max_force",
    Scalar(Dim::FORCE),
    Positive,
    false,
    false,
    "damage limit: the largest contact force the part tolerates [N]; the bias QP keeps |f| below it",
);
const MAX_T: Spec = p(
    "max_torque",
    Scalar(Dim::TORQUE),
    Positive,
    false,
    false,
    "damage limit: the largest contact torque the part tolerates [N·m]",
);

pub static WALL: &[Spec] = &[
    p("position", V3L, Any, true, false, "a point on the wall [m]"),
    p(
        "normal",
        DIR,
        Direction,
        true,
        false,
        "outward normal (towards the tool)",
    ),
    STIFF,
    DAMP,
    FRIC,
    MAX_F,
    MAX_T,
];
pub static PLANE: &[Spec] = &[
    p("point", V3L, Any, true, false, "a point on the plane [m]"),
    p(
        "normal",
        DIR,
        Direction,
        true,
        false,
        "outward normal (towards the tool)",
    ),
    STIFF,
    DAMP,
    FRIC,
    MAX_F,
    MAX_T,
];
pub static HOLE: &[Spec] = &[
    p(
        "position",
        V3L,
        Any,
        true,
        false,
        "centre of the hole's mouth [m]",
    ),
    p(
        "axis",
        DIR,
        Direction,
        true,
        false,
        "hole axis, pointing out of the hole",
    ),
    p(
        "diameter",
        Scalar(Dim::LENGTH),
        Positive,
        true,
        false,
        "hole diameter [m]",
    ),
    p(
        "chamfer",
        Scalar(Dim::LENGTH),
        NonNegative,
        false,
        false,
        "chamfer width [m]",
    ),
    p(
        "depth",
        Scalar(Dim::LENGTH),
        Positive,
        true,
        false,
        "hole depth [m]",
    ),
    STIFF,
    DAMP,
    FRIC,
    MAX_F,
    MAX_T,
];
pub static SCREW: &[Spec] = &[
    p("position", V3L, Any, true, false, "screw head position [m]"),
    p(
        "axis",
        DIR,
        Direction,
        true,
        false,
        "screw axis, pointing out of the part",
    ),
    p(
        "pitch",
        Scalar(Dim::PITCH),
        Positive,
        true,
        false,
        "thread pitch [m/rad], e.g. 0.5 mm/rev for M3",
    ),
    p(
        "length",
        Scalar(Dim::LENGTH),
        Positive,
        true,
        false,
        "thread length to seat [m]",
    ),
    p(
        "thread_friction",
        Scalar(Dim::TORQUE),
        NonNegative,
        false,
        false,
        "thread friction torque [N·m]",
    ),
    p(
        "seating_torque",
        Scalar(Dim::TORQUE),
        Positive,
        false,
        false,
        "torque rise at full depth [N·m]",
    ),
    p(
        "cam_out",
        Scalar(Dim::LENGTH),
        Positive,
        false,
        false,
        "torque per newton of axial force the bit transmits before it cams out (|τ| ≤ F·cam_out) [m]",
    ),
    STIFF,
    DAMP,
    FRIC,
    MAX_F,
    MAX_T,
];
pub static CRANK: &[Spec] = &[
    p("position", V3L, Any, true, false, "pivot position [m]"),
    p("axis", DIR, Direction, true, false, "crank axis"),
    p(
        "radius",
        Scalar(Dim::LENGTH),
        Positive,
        true,
        false,
        "handle radius [m]",
    ),
    p(
        "angle",
        Scalar(Dim::ANGLE),
        Any,
        false,
        false,
        "handle angle at start",
    ),
    p(
        "zero",
        DIR,
        Direction,
        false,
        false,
        "direction of angle 0, perpendicular to the axis",
    ),
    p(
        "inertia",
        Scalar(Dim::INERTIA),
        NonNegative,
        false,
        false,
        "crank inertia about its axis [kg·m²]",
    ),
    p(
        "joint_friction",
        Scalar(Dim::TORQUE),
        NonNegative,
        false,
        false,
        "Coulomb friction torque at the pivot [N·m]",
    ),
    STIFF,
    DAMP,
    FRIC,
    MAX_F,
    MAX_T,
];
pub static SURFACE: &[Spec] = &[
    p(
        "origin",
        V3L,
        Any,
        true,
        false,
        "origin of the curve's plane [m]",
    ),
    p(
        "x_axis",
        DIR,
        Direction,
        false,
        false,
        "the plane's first axis in the world (default [1, 0, 0])",
    ),
    p(
        "y_axis",
        DIR,
        Direction,
        false,
        false,
        "the plane's second axis in the world (default [0, 0, 1])",
    ),
    p(
        "curve_x",
        Formula,
        Any,
        true,
        false,
        "x_Σ(s), s a length (Example 7-1)",
    ),
    p("curve_y", Formula, Any, true, false, "y_Σ(s)"),
    p(
        "range",
        Vector(Dim::LENGTH, 2),
        Any,
        true,
        false,
        "range of s [m]",
    ),
    p(
        "start",
        Scalar(Dim::LENGTH),
        Any,
        false,
        false,
        "s at start [m]",
    ),
    STIFF,
    DAMP,
    FRIC,
    MAX_F,
    MAX_T,
];

pub fn env_schema(kind: EnvKind) -> &'static [Spec] {
    match kind {
        EnvKind::Wall => WALL,
        EnvKind::Plane => PLANE,
        EnvKind::Hole => HOLE,
        EnvKind::Screw => SCREW,
        EnvKind::Crank => CRANK,
        EnvKind::Surface => SURFACE,
    }
}

pub const ENV_KINDS: &[(&str, EnvKind)] = &[
    ("wall", EnvKind::Wall),
    ("plane", EnvKind::Plane),
    ("hole", EnvKind::Hole),
    ("screw", EnvKind::Screw),
    ("crank", EnvKind::Crank),
    ("surface", EnvKind::Surface),
];

/// An uncertain parameter's `estimate` and `within` bound (estimate / true), as written.
pub struct Estimate {
    pub estimate: Option<Vec<f64>>,
    pub bounds: Option<[f64; 2]>,
    pub span: Span,
}

/// Checked values of one props block.
#[derive(Default)]
pub struct Checked {
    pub params: Params,
    /// key → (estimate, ratio bounds estimate/true)
    pub estimates: BTreeMap<String, Estimate>,
    pub curves: BTreeMap<String, crate::checked::Formula>,
    pub blocks: BTreeMap<String, Checked>,
}

/// Check a props block against a schema and the allowed sub-blocks.
pub fn check(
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
    let help = match suggestion {
        Some(s) => format!("did you mean `{s}`?"),
        None => format!("{what} takes: {}", names.join(", ")),
    };
    ev.diags.push(
        Diagnostic::new(
            rules::UNKNOWN_PROPERTY,
            span,
            format!("{what} has no property `{key}`"),
        )
        .primary("unknown")
        .help(help),
    );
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
        Formula => None,
    }
}

fn prop(pr: &ast::Prop, spec: &Spec, out: &mut Checked, ev: &mut Eval) {
    if let Formula = spec.shape {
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
        Within::Range(e) => (
            <[f64; 2]>::try_from(ev.vector(e, 2, Dim::NONE, "within")?).ok()?,
            e.span,
        ),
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
    let bad = match r {
        Any => None,
        Positive => vals.iter().find(|v| **v <= 0.0).map(|_| "positive"),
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
fn formula(e: &Expr, ev: &mut Eval) -> Option<crate::checked::Formula> {
    let (f, d) = formula_dim(e, ev)?;
    if d != Dim::LENGTH && !(d.is_none() && f == crate::checked::Formula::Const(0.0)) {
        ev.diags.push(
            Diagnostic::new(rules::DIMENSION, e.span, format!("a curve coordinate must be a length, found {d}"))
                .help("write the curve in terms of `s` (a length), e.g. `curve_y 5 mm * sin(2 * pi * s / 100 mm)`"),
        );
        return None;
    }
    Some(f)
}

fn formula_dim(e: &Expr, ev: &mut Eval) -> Option<(crate::checked::Formula, Dim)> {
    use crate::checked::Formula as F;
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

/// Combine a true value with its estimate and bound from the same prop or a `model` block.
/// Reports a true value outside the declared bound.
pub fn uncertain(
    key: &str,
    main: &Checked,
    model: Option<&Checked>,
    ev: &mut Eval,
) -> Option<Uncertain> {
    let value = main.params.scalar(key)?;
    let mut estimate = value;
    let mut bounds = [1.0, 1.0];
    let mut span = main.params.spans.get(key).copied().unwrap_or_default();
    if let Some(model) = model
        && let Some(v) = model.params.scalar(key)
    {
        estimate = v;
        span = model.params.spans.get(key).copied().unwrap_or(span);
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
    let ratio = estimate / value;
    if ratio < bounds[0] * (1.0 - 1e-9) || ratio > bounds[1] * (1.0 + 1e-9) {
        ev.diags.push(
            Diagnostic::new(
                rules::OUTSIDE_BOUND,
                span,
                format!(
                    "the true `{key}` is outside the declared bound: estimate/true = {} is not in [{}, {}]",
                    crate::model::text::fmt_num(ratio),
                    crate::model::text::fmt_num(bounds[0]),
                    crate::model::text::fmt_num(bounds[1])
                ),
            )
            .help("widen the bound or correct the estimate: the robustness checks (TF0503, TF0504) hold only within it"),
        );
    }
    Some(Uncertain {
        value,
        estimate,
        ratio_bounds: bounds,
    })
}
