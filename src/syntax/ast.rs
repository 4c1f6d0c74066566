//! The abstract syntax tree. Every node carries its [`Span`]; nothing here
//! knows about pest, units or physics (Architecture Invariant: the syntax
//! layer knows nothing of the rest).

use crate::source::Span;

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ast {
    /// `let` statements outside any task: visible to every task after them.
    pub lets: Vec<Let>,
    pub tasks: Vec<Task>,
}

/// `let pitch = 0.5 mm/rev`: a named value. `before` is the index of the
/// first task after it (a file-level `let` is visible to the tasks from there on).
#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
    pub before: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    pub name: Ident,
    pub span: Span,
    pub docs: Vec<StrLit>,
    pub lets: Vec<Let>,
    pub decls: Vec<Decl>,
    pub frames: Vec<FrameDecl>,
    pub phases: Vec<PhaseDecl>,
    pub expects: Vec<ExpectBlock>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StrLit {
    pub value: String,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeclKind {
    Plant,
    Control,
    Sensor,
    Environment,
    Tool,
    World,
}

impl DeclKind {
    pub fn keyword(self) -> &'static str {
        match self {
            DeclKind::Plant => "plant",
            DeclKind::Control => "control",
            DeclKind::Sensor => "sensor",
            DeclKind::Environment => "environment",
            DeclKind::Tool => "tool",
            DeclKind::World => "world",
        }
    }
}

/// `plant cartesian { ... }`, `environment board: plane { ... }`, `control { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    pub kind: DeclKind,
    pub kind_span: Span,
    pub name: Option<Ident>,
    pub type_name: Option<Ident>,
    pub props: Props,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Props {
    pub entries: Vec<PropEntry>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum PropEntry {
    Prop(Prop),
    Block { name: Ident, props: Props },
}

/// `stiffness 1e6 N/m estimate 8e5 N/m within x2`
#[derive(Clone, Debug, PartialEq)]
pub struct Prop {
    pub key: Ident,
    pub values: Vec<Expr>,
    pub estimate: Option<Expr>,
    pub within: Option<Within>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Within {
    /// `within x2`: the true value is within a factor of the estimate.
    Factor { value: f64, span: Span },
    /// `within [2/3, 3/2]`: bounds on the ratio estimate / true.
    Range(Expr),
}

#[derive(Clone, Debug, PartialEq)]
pub struct FrameDecl {
    pub name: Ident,
    pub axes: Vec<FrameAxis>,
    pub props: Vec<Prop>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FrameAxis {
    /// 0 = x, 1 = y, 2 = z
    pub axis: usize,
    pub dir: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PhaseDecl {
    pub name: Ident,
    pub span: Span,
    pub docs: Vec<StrLit>,
    pub natural: Vec<ConstraintBlock>,
    pub artificial: Vec<ConstraintBlock>,
    pub controllers: Vec<Ident>,
    pub gains: Vec<Props>,
    pub untils: Vec<Transition>,
    pub timeouts: Vec<Timeout>,
    pub aborts: Vec<Abort>,
    pub frames: Vec<Ident>,
    /// `touches hole, wall`: the environments the phase is in contact with.
    pub touches: Vec<Ident>,
    /// `limits { speed ..; deviation .. }` blocks.
    pub limits: Vec<Props>,
}

/// `natural { ... }`, `natural free` (then `free` is set) or `artificial { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintBlock {
    pub free: Option<Span>,
    /// `natural from hole` / `natural from hole.face`: the environment (and
    /// contact) whose implied rows the block is, and the statement's span.
    pub from: Option<(Vec<Ident>, Span)>,
    pub constraints: Vec<Constraint>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Constraint {
    /// `lhs = rhs`: a linear equation over axis variables, or a setpoint.
    Eq { lhs: Expr, rhs: Expr, span: Span },
    /// `fz in [2 N, 8 N] prefer 5 N`
    Range {
        var: Ident,
        range: Expr,
        prefer: Option<Expr>,
        span: Span,
    },
    /// `xy = polyline [...] mm, arc ... at 20 mm/s`
    Path {
        plane: Ident,
        shapes: Vec<Shape>,
        speed: Expr,
        span: Span,
    },
    /// `friction fx, fy = 0.2 * |fz|` (sliding), or with `stick`,
    /// `stick fx, fy <= 0.5 * |fz|` (the contact must not slip).
    Friction {
        vars: Vec<Ident>,
        rhs: Expr,
        stick: bool,
        span: Span,
    },
}

impl Constraint {
    pub fn span(&self) -> Span {
        match self {
            Constraint::Eq { span, .. }
            | Constraint::Range { span, .. }
            | Constraint::Path { span, .. }
            | Constraint::Friction { span, .. } => *span,
        }
    }
}

// AST nodes are built once per file; boxing the arc's four expressions buys nothing
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Polyline {
        points: Expr,
        span: Span,
    },
    Arc {
        center: Expr,
        radius: Expr,
        from: Expr,
        to: Expr,
        span: Span,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub cond: Cond,
    /// `for 20 ms`: how long the condition must hold.
    pub dwell: Option<Expr>,
    pub target: Ident,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Timeout {
    pub after: Expr,
    pub target: Ident,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Abort {
    pub cond: Cond,
    pub dwell: Option<Expr>,
    pub target: Option<Ident>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Cond {
    Or(Vec<Cond>, Span),
    And(Vec<Cond>, Span),
    Cmp {
        lhs: Expr,
        op: CmpOp,
        rhs: Expr,
        span: Span,
    },
    /// `path done`: the phase's path reference has reached its end.
    PathDone(Span),
}

impl Cond {
    pub fn span(&self) -> Span {
        match self {
            Cond::Or(_, s) | Cond::And(_, s) | Cond::Cmp { span: s, .. } | Cond::PathDone(s) => *s,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct ExpectBlock {
    pub items: Vec<Expectation>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Scope {
    During(Ident),
    In(Ident),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Expectation {
    Reach {
        phase: Ident,
        within: Option<Expr>,
        span: Span,
    },
    No {
        what: Ident,
        scopes: Vec<Scope>,
        span: Span,
    },
    Stat {
        stat: Ident,
        signal: Expr,
        op: CmpOp,
        value: Expr,
        scopes: Vec<Scope>,
        span: Span,
    },
}

impl Expectation {
    pub fn span(&self) -> Span {
        match self {
            Expectation::Reach { span, .. }
            | Expectation::No { span, .. }
            | Expectation::Stat { span, .. } => *span,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

/// A unit as written after a number or vector. `known` is false when the
/// grammar's fallback rule caught a word that is not a unit atom.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitText {
    pub text: String,
    pub span: Span,
    pub known: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Number {
        value: f64,
        unit: Option<UnitText>,
    },
    Vector {
        items: Vec<Expr>,
        unit: Option<UnitText>,
    },
    /// `peg.tip`, `vz`, `t`
    Path(Vec<Ident>),
    Call {
        name: Ident,
        args: Vec<Expr>,
    },
    Abs(Box<Expr>),
    Neg(Box<Expr>),
    Bin {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Pow {
        base: Box<Expr>,
        exp: Box<Expr>,
    },
    /// `"robots/ur5e.urdf"`: a string, where a property takes text (a file).
    Text(String),
}

impl Expr {
    /// The single identifier this expression is, if it is one (`vz`).
    pub fn as_ident(&self) -> Option<&Ident> {
        match &self.kind {
            ExprKind::Path(p) if p.len() == 1 => Some(&p[0]),
            _ => None,
        }
    }
}

/// The expressions a task's statements hold (not the values of its
/// `let`s), each once and outermost: declarations' properties, frames,
/// constraints, gains, limits, guards, timeouts, aborts, expectations. One
/// list for every pass that visits them ([`Task::exprs`] to read them,
/// [`Task::exprs_mut`] to rewrite them), so no pass misses a statement.
macro_rules! task_exprs {
    ($(#[$doc:meta])* $name:ident $(, $mu:ident)?) => {
        $(#[$doc])*
        pub fn $name(&$($mu)? self, f: &mut dyn FnMut(&$($mu)? Expr)) {
            fn props(ps: &$($mu)? Props, f: &mut dyn FnMut(&$($mu)? Expr)) {
                for e in &$($mu)? ps.entries {
                    match e {
                        PropEntry::Prop(p) => prop(p, f),
                        PropEntry::Block { props: b, .. } => props(b, f),
                    }
                }
            }
            fn prop(p: &$($mu)? Prop, f: &mut dyn FnMut(&$($mu)? Expr)) {
                for v in &$($mu)? p.values {
                    f(v);
                }
                if let Some(e) = &$($mu)? p.estimate {
                    f(e);
                }
                if let Some(Within::Range(e)) = &$($mu)? p.within {
                    f(e);
                }
            }
            fn cond(c: &$($mu)? Cond, f: &mut dyn FnMut(&$($mu)? Expr)) {
                match c {
                    Cond::Or(cs, _) | Cond::And(cs, _) => {
                        for c in cs {
                            cond(c, f);
                        }
                    }
                    Cond::Cmp { lhs, rhs, .. } => {
                        f(lhs);
                        f(rhs);
                    }
                    Cond::PathDone(_) => {}
                }
            }
            for d in &$($mu)? self.decls {
                props(&$($mu)? d.props, f);
            }
            for fr in &$($mu)? self.frames {
                for a in &$($mu)? fr.axes {
                    f(&$($mu)? a.dir);
                }
                for p in &$($mu)? fr.props {
                    prop(p, f);
                }
            }
            for ph in &$($mu)? self.phases {
                let PhaseDecl { natural, artificial, gains, limits, untils, timeouts, aborts, .. } = ph;
                for b in [natural, artificial].into_iter().flatten() {
                    for c in &$($mu)? b.constraints {
                        match c {
                            Constraint::Eq { lhs, rhs, .. } => {
                                f(lhs);
                                f(rhs);
                            }
                            Constraint::Range { range, prefer, .. } => {
                                f(range);
                                if let Some(e) = prefer {
                                    f(e);
                                }
                            }
                            Constraint::Path { shapes, speed, .. } => {
                                f(speed);
                                for s in shapes {
                                    match s {
                                        Shape::Polyline { points, .. } => f(points),
                                        Shape::Arc { center, radius, from, to, .. } => {
                                            for e in [center, radius, from, to] {
                                                f(e);
                                            }
                                        }
                                    }
                                }
                            }
                            Constraint::Friction { rhs, .. } => f(rhs),
                        }
                    }
                }
                for g in [gains, limits].into_iter().flatten() {
                    props(g, f);
                }
                for u in untils {
                    cond(&$($mu)? u.cond, f);
                    if let Some(d) = &$($mu)? u.dwell {
                        f(d);
                    }
                }
                for to in timeouts {
                    f(&$($mu)? to.after);
                }
                for a in aborts {
                    cond(&$($mu)? a.cond, f);
                    if let Some(d) = &$($mu)? a.dwell {
                        f(d);
                    }
                }
            }
            for b in &$($mu)? self.expects {
                for x in &$($mu)? b.items {
                    match x {
                        Expectation::Reach { within: Some(w), .. } => f(w),
                        Expectation::Stat { signal, value, .. } => {
                            f(signal);
                            f(value);
                        }
                        _ => {}
                    }
                }
            }
        }
    };
}

impl Task {
    task_exprs!(
        /// Call `f` on each of the task's statement expressions (see `task_exprs`).
        exprs
    );
    task_exprs!(
        /// Call `f` on each of the task's statement expressions, to rewrite it.
        exprs_mut,
        mut
    );
}
