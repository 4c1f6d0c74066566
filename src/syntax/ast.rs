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
