//! `CheckedTask`: the analysed task, every value in SI, spans kept for later
//! phases' diagnostics (the bias QP names the lines that conflict).

use crate::model::axis::VarKind;
use crate::source::Span;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckedTask {
    pub name: String,
    pub doc: Option<String>,
    #[serde(skip)]
    pub span: Span,
    pub plant: Plant,
    pub control: Control,
    pub sensor: Option<Sensor>,
    pub environments: Vec<Environment>,
    pub tools: Vec<Tool>,
    pub frames: Vec<Frame>,
    pub phases: Vec<Phase>,
    pub expectations: Vec<Expectation>,
}

/// A parameter with a true value, the controller's estimate, and the declared
/// bound on estimate / true (e.g. 2/3 ≤ m̂/m ≤ 3/2, or ½ ≤ k̂_E/k_E ≤ 2 for `within x2`, (7-36)).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Uncertain {
    pub value: f64,
    pub estimate: f64,
    pub ratio_bounds: [f64; 2],
}

impl Uncertain {
    /// The range of true values the bound allows given the estimate.
    pub fn true_range(&self) -> [f64; 2] {
        [
            self.estimate / self.ratio_bounds[1],
            self.estimate / self.ratio_bounds[0],
        ]
    }
}

/// SI values of a declaration's parameters by key, and spans for diagnostics.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Params {
    pub values: BTreeMap<String, Vec<f64>>,
    #[serde(skip)]
    pub spans: BTreeMap<String, Span>,
}

impl Params {
    pub fn get(&self, key: &str) -> Option<&[f64]> {
        self.values.get(key).map(|v| v.as_slice())
    }
    pub fn scalar(&self, key: &str) -> Option<f64> {
        self.get(key).and_then(|v| v.first().copied())
    }
    pub fn vec3(&self, key: &str) -> Option<[f64; 3]> {
        self.get(key).and_then(|v| v.try_into().ok())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    Cartesian,
    TwoLink,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Plant {
    pub kind: PlantKind,
    /// Cartesian: body mass [kg]; two-link: total link mass.
    pub mass: Uncertain,
    pub params: Params,
    /// Plant force limit [N] (infinite when undeclared; `null` in the artifact).
    #[serde(with = "inf_as_null")]
    pub force_limit: f64,
    /// Plant end-effector torque limit [N·m] (infinite when undeclared, and for the
    /// two-link arm, whose `limits.torque` are joint torques in `params`; `null` in the artifact).
    #[serde(with = "inf_as_null")]
    pub torque_limit: f64,
    #[serde(skip)]
    pub span: Span,
}

/// An optional limit: infinity is written `null` (JSON has no infinity) and read back.
pub(crate) mod inf_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_some(v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Control {
    /// Control rate [Hz].
    pub rate_hz: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sensor {
    pub name: String,
    pub params: Params,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvKind {
    Wall,
    Plane,
    Hole,
    Screw,
    Crank,
    Surface,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Environment {
    pub name: String,
    pub kind: EnvKind,
    /// Contact stiffness k_E [N/m], its estimate k̂_E and bound (7-36).
    pub stiffness: Uncertain,
    pub params: Params,
    /// Parametric curve of a `surface` (Example 7-1), in its plane's coordinates.
    pub curve: Option<Curve>,
    #[serde(skip)]
    pub span: Span,
}

/// A planar parametric curve (x_Σ(s), y_Σ(s)), s in metres (Example 7-1).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Curve {
    pub x: Formula,
    pub y: Formula,
}

/// A formula in one parameter `s`, SI constants folded. Evaluates with its
/// derivative (forward-mode dual numbers) for the tangent of Example 7-1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Formula {
    Const(f64),
    Param,
    Add(Box<Formula>, Box<Formula>),
    Sub(Box<Formula>, Box<Formula>),
    Mul(Box<Formula>, Box<Formula>),
    Div(Box<Formula>, Box<Formula>),
    Neg(Box<Formula>),
    Powi(Box<Formula>, i32),
    Sin(Box<Formula>),
    Cos(Box<Formula>),
    Sqrt(Box<Formula>),
    Exp(Box<Formula>),
}

impl Formula {
    /// (value, d value / d s) at s.
    pub fn eval(&self, s: f64) -> (f64, f64) {
        use Formula::*;
        match self {
            Const(c) => (*c, 0.0),
            Param => (s, 1.0),
            Add(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x + y, dx + dy)
            }
            Sub(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x - y, dx - dy)
            }
            Mul(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x * y, dx * y + x * dy)
            }
            Div(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x / y, (dx * y - x * dy) / (y * y))
            }
            Neg(a) => {
                let (x, dx) = a.eval(s);
                (-x, -dx)
            }
            Powi(a, n) => {
                let (x, dx) = a.eval(s);
                (x.powi(*n), f64::from(*n) * x.powi(n - 1) * dx)
            }
            Sin(a) => {
                let (x, dx) = a.eval(s);
                (x.sin(), x.cos() * dx)
            }
            Cos(a) => {
                let (x, dx) = a.eval(s);
                (x.cos(), -x.sin() * dx)
            }
            Sqrt(a) => {
                let (x, dx) = a.eval(s);
                let r = x.sqrt();
                (r, dx / (2.0 * r))
            }
            Exp(a) => {
                let (x, dx) = a.eval(s);
                (x.exp(), x.exp() * dx)
            }
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Tool {
    pub name: String,
    pub params: Params,
    /// Tool tip position at start [m], world frame.
    pub start: [f64; 3],
    /// Tool orientation at start (columns: tool x, y, z axes in world).
    pub rotation: [[f64; 3]; 3],
    #[serde(skip)]
    pub span: Span,
}

/// Where the compliance frame's origin is, over time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum OriginRule {
    /// Fixed in the world.
    Fixed,
    /// At a tool point; moves with the tool.
    Tool { tool: String },
    /// At a crank's handle; turns with the crank.
    Crank { environment: String },
    /// At the point of a surface's curve nearest the tool.
    Surface { environment: String },
}

/// How the compliance frame's axes move.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AxesRule {
    /// Fixed in the world.
    Fixed,
    /// Rotate with the tool.
    Tool { tool: String },
    /// Rotate about the crank axis by the crank angle: R(θ) = Rot(axis, θ − θ₀) R₀.
    Crank { environment: String, axis: [f64; 3] },
    /// Tangent/normal of a surface's curve at the contact (Example 7-1): rotate about
    /// the curve plane's normal `axis` by the change of the tangent angle atan2(y', x').
    Surface { environment: String, axis: [f64; 3] },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Frame {
    pub name: String,
    /// Origin at start [m], world.
    pub origin: [f64; 3],
    /// Rotation at start: columns are the frame's x, y, z axes in world.
    pub rotation: [[f64; 3]; 3],
    pub origin_rule: OriginRule,
    pub axes_rule: AxesRule,
    /// Reference point positions are measured from [m], world (default: the world origin).
    pub reference: [f64; 3],
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    Natural,
    Artificial,
}

/// A setpoint on the right of a constraint row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Setpoint {
    Constant {
        value: f64,
    },
    /// Linear from `from` to `to` over `duration` seconds, then held.
    Ramp {
        from: f64,
        to: f64,
        duration: f64,
    },
    /// An admissible range with a preferred value; the bias QP picks the value.
    Range {
        min: f64,
        max: f64,
        prefer: Option<f64>,
    },
    /// Coulomb friction: |this force| = mu · |normal|, opposing the sliding motion.
    Friction {
        mu: f64,
        normal_axis: usize,
    },
    /// Component `component` (0 or 1) of path `path` of the phase.
    Path {
        path: usize,
        component: usize,
    },
}

impl Setpoint {
    /// A representative value (preferred, final or zero) for static analysis.
    pub fn nominal(&self) -> f64 {
        match self {
            Setpoint::Constant { value } => *value,
            Setpoint::Ramp { to, .. } => *to,
            Setpoint::Range { min, max, prefer } => prefer.unwrap_or(0.5 * (min + max)),
            Setpoint::Friction { .. } | Setpoint::Path { .. } => 0.0,
        }
    }
}

/// One constraint row a·t = b (motion) or a·w = b (wrench), compliance frame, SI.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ConstraintRow {
    pub kind: VarKind,
    pub origin: Origin,
    pub coef: [f64; 6],
    pub setpoint: Setpoint,
    /// The source text of the constraint.
    pub text: String,
    #[serde(skip)]
    pub span: Span,
}

/// A sticking contact: ‖(f_axes)‖ ≤ μ·|f_normal| (`stick fx, fy <= 0.5 * |fz|`);
/// the axes' motion is held at zero by friction. Axes index the force components.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Stick {
    pub axes: Vec<usize>,
    pub mu: f64,
    pub normal_axis: usize,
    pub text: String,
    #[serde(skip)]
    pub span: Span,
}

/// A path in a plane of the frame: polylines and arcs traversed at `speed`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Path {
    /// The two frame axes of the plane (e.g. [0, 1] for xy).
    pub axes: [usize; 2],
    pub segments: Vec<Segment>,
    /// Speed along the path [m/s].
    pub speed: f64,
    /// Total length [m].
    pub length: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Segment {
    Line {
        from: [f64; 2],
        to: [f64; 2],
    },
    Arc {
        center: [f64; 2],
        radius: f64,
        from_angle: f64,
        to_angle: f64,
    },
}

impl Segment {
    pub fn length(&self) -> f64 {
        match self {
            Segment::Line { from, to } => {
                ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt()
            }
            Segment::Arc {
                radius,
                from_angle,
                to_angle,
                ..
            } => radius * (to_angle - from_angle).abs(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Hybrid position/force control (Fig. 7-7, 7-8).
    Hybrid,
    /// Impedance control (7-5).
    Impedance,
    /// Sliding-mode force control (7-37)–(7-41).
    Sliding,
    /// Dynamic impedance sliding control (7-44)–(7-47).
    DynamicImpedance,
}

impl ControllerKind {
    /// Impedance-type control: the 7.4.2 bound applies, not the (7-19) loop of TF0503.
    pub fn is_impedance(self) -> bool {
        matches!(
            self,
            ControllerKind::Impedance | ControllerKind::DynamicImpedance
        )
    }
}

/// Per-phase gains, SI. Trajectory loop: u = ẍ_d + K_D ė + K_P e with
/// K_P = ω², K_D = 2ζω, ω = 2π·bandwidth; force loop (7-18): α_P = λ²,
/// α_D = 2ζ_F λ, λ = 2π·force_bandwidth.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Gains {
    pub bandwidth_hz: f64,
    pub damping: f64,
    pub kp: [f64; 6],
    pub kd: [f64; 6],
    pub force_bandwidth_hz: f64,
    pub force_damping: f64,
    pub alpha_p: f64,
    pub alpha_d: f64,
    /// Impedance stiffness K_P [N/m ×3, N·m/rad ×3] and damping K_D (7-5).
    pub impedance_stiffness: Option<[f64; 6]>,
    pub impedance_damping: Option<[f64; 6]>,
    /// Antisymmetric K_A magnitude added to K_P against the stall (section 7.2.2.1) [N/m].
    pub antisymmetric: Option<f64>,
    /// Sliding-mode boundary layer Φ [N], disturbance bound D [N], η [N].
    pub boundary_layer: Option<f64>,
    pub disturbance: f64,
    pub eta: f64,
    /// Re-solve the bias QP every this many control ticks (online use), if set.
    #[serde(default)]
    pub bias_every: Option<u32>,
    /// Where each gain was written, for diagnostics.
    #[serde(skip)]
    pub spans: BTreeMap<String, Span>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
}

/// A measured signal in conditions and expectations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Signal {
    /// One axis variable in the compliance frame.
    Axis {
        var: VarKind,
        axis: usize,
        abs: bool,
    },
    /// Magnitude of a 3-vector: |f|, |tau|, |v|, |w|, |p|.
    Norm { var: VarKind, first_axis: usize },
    /// Time since the phase was entered [s].
    PhaseTime,
    /// Time since the run started [s].
    Time,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Condition {
    Compare {
        signal: Signal,
        cmp: Cmp,
        value: f64,
    },
    And {
        all: Vec<Condition>,
    },
    Or {
        any: Vec<Condition>,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Transition {
    pub when: Condition,
    pub target: String,
    pub text: String,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Phase {
    pub name: String,
    pub doc: Option<String>,
    /// Index into `CheckedTask::frames`.
    pub frame: usize,
    pub controller: ControllerKind,
    /// Six motion rows (natural then artificial, in source order).
    pub motion: Vec<ConstraintRow>,
    /// Six wrench rows (natural then artificial, in source order).
    pub wrench: Vec<ConstraintRow>,
    pub paths: Vec<Path>,
    /// Sticking contacts (friction cones the bias must stay inside).
    #[serde(default)]
    pub sticks: Vec<Stick>,
    pub gains: Gains,
    pub transitions: Vec<Transition>,
    pub timeout: Option<(f64, String)>,
    pub aborts: Vec<Transition>,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stat {
    Max,
    Min,
    Mean,
    Final,
    Rms,
    SteadyError,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ExpectKind {
    Reach {
        phase: String,
        within: Option<f64>,
    },
    NoContactLoss {
        during: Option<String>,
    },
    NoDivergence,
    Stat {
        stat: Stat,
        signal: Signal,
        cmp: Cmp,
        value: f64,
        during: Option<String>,
        world: bool,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Expectation {
    pub text: String,
    #[serde(flatten)]
    pub kind: ExpectKind,
    #[serde(skip)]
    pub span: Span,
}
