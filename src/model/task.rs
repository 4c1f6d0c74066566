//! `CheckedTask`: the analysed task, every value in SI, every reference
//! resolved to an index ([`PhaseRef`], [`FrameId`], [`EnvId`], [`ToolId`]),
//! spans kept for later phases' diagnostics (the bias QP names the lines that
//! conflict). The compiled artifact reuses these types.

use super::axis::VarKind;
pub use super::spec::*;
use crate::source::Span;
use serde::{Deserialize, Serialize};

macro_rules! id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub usize);
    };
}

id!(
    /// A phase, by its index in the task (declaration order).
    PhaseId
);
id!(
    /// A compliance frame, by its index in the task.
    FrameId
);
id!(
    /// An environment, by its index in the task.
    EnvId
);
id!(
    /// A tool, by its index in the task.
    ToolId
);

/// Where a transition goes: a phase, or one of the terminal phases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseRef {
    Phase(PhaseId),
    Done,
    Fail,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckedTask {
    pub name: String,
    pub doc: Option<String>,
    pub world: World,
    pub plant: Plant,
    pub control: Control,
    pub sensor: Option<Sensor>,
    pub environments: Vec<Environment>,
    pub tools: Vec<Tool>,
    pub frames: Vec<Frame>,
    pub phases: Vec<Phase>,
    pub expectations: Vec<Expectation>,
}

/// Where the compliance frame's origin is, over time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum OriginRule {
    /// Fixed in the world.
    Fixed,
    /// At a tool point; moves with the tool.
    Tool { tool: ToolId },
    /// At the handle of a crank, a hinge or a slider; moves with it.
    Handle { environment: EnvId },
    /// At the point of a surface's curve nearest the tool.
    Surface { environment: EnvId },
}

/// How the compliance frame's axes move.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AxesRule {
    /// Fixed in the world.
    Fixed,
    /// Rotate with the tool.
    Tool { tool: ToolId },
    /// Turn with a crank or a hinge, about its axis by its angle:
    /// R(θ) = Rot(axis, θ − θ₀) R₀.
    Revolute { environment: EnvId, axis: [f64; 3] },
    /// Tangent/normal of a surface's curve at the contact (Example 7-1): rotate about
    /// the curve plane's normal `axis` by the change of the tangent angle atan2(y', x').
    Surface { environment: EnvId, axis: [f64; 3] },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Frame {
    pub name: String,
    /// Origin at start \[m\], world.
    pub origin: [f64; 3],
    /// Rotation at start: columns are the frame's x, y, z axes in world.
    pub rotation: [[f64; 3]; 3],
    pub origin_rule: OriginRule,
    pub axes_rule: AxesRule,
    /// Reference point positions are measured from \[m\], world (default: the world origin).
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
    /// Total length \[m\].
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
    /// Admittance control: on the force rows the reference moves at
    /// K_a (F_E − F_d) and the trajectory loop tracks it (a position-controlled
    /// robot's force mode; `crate::sim` has the law).
    Admittance,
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
    /// Sliding-mode boundary layer Φ \[N\], disturbance bound D \[N\], η \[N\].
    pub boundary_layer: Option<f64>,
    pub disturbance: f64,
    pub eta: f64,
    /// Re-solve the bias QP every this many control ticks (online use), if set.
    #[serde(default)]
    pub bias_every: Option<u32>,
    /// Admittance K_a [m/(N·s)]: the reference's speed per newton of force
    /// error (`controller admittance`; default 2π·force_bandwidth / k̂_E).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub admittance: Option<f64>,
    /// Where the gains were written, for diagnostics.
    #[serde(skip)]
    pub spans: GainSpans,
}

/// Where a phase's gains block and its gains were written (`None`: not given).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GainSpans {
    /// The `gains { }` block, or the phase's name when it has none.
    pub block: Span,
    pub bandwidth: Option<Span>,
    pub damping: Option<Span>,
    pub kp: Option<Span>,
    pub kd: Option<Span>,
    pub force_bandwidth: Option<Span>,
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
    /// Time since the phase was entered \[s\].
    PhaseTime,
    /// Time since the run started \[s\].
    Time,
    /// The path length the tool's tip has travelled since the phase was
    /// entered \[m\] (the sum of its displacements tick to tick, world).
    Distance,
    /// The joint coordinate of a part: a crank's, a hinge's or a screw's angle
    /// \[rad\], a slider's or a screw's travel \[m\] (`door.angle`, `drawer.travel`).
    Joint {
        environment: EnvId,
        quantity: JointQuantity,
    },
}

/// What a [`Signal::Joint`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointQuantity {
    /// The angle from the start's zero direction \[rad\] (a screw: turned in, positive).
    Angle,
    /// The travel \[m\] (a slider: opened; a screw: driven in).
    Travel,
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

impl Condition {
    /// Every comparison in the condition, in order, whatever joins them.
    pub fn comparisons(&self) -> Vec<(Signal, Cmp, f64)> {
        fn walk(c: &Condition, out: &mut Vec<(Signal, Cmp, f64)>) {
            match c {
                Condition::Compare { signal, cmp, value } => {
                    out.push((signal.clone(), *cmp, *value))
                }
                Condition::And { all } => all.iter().for_each(|x| walk(x, out)),
                Condition::Or { any } => any.iter().for_each(|x| walk(x, out)),
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Transition {
    pub when: Condition,
    /// `for DURATION` \[s\]: the condition must have held at every tick for
    /// this long (0: it fires at the first tick it holds).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub dwell: f64,
    pub target: PhaseRef,
    /// The statement as written.
    pub text: String,
    #[serde(skip)]
    pub span: Span,
    /// The condition alone.
    #[serde(skip)]
    pub cond_span: Span,
}

/// `timeout DURATION -> TARGET`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Timeout {
    /// \[s\] after the phase was entered.
    pub after: f64,
    pub target: PhaseRef,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Phase {
    pub name: String,
    pub doc: Option<String>,
    pub frame: FrameId,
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
    pub timeout: Option<Timeout>,
    pub aborts: Vec<Transition>,
    /// The environments the phase is in contact with (stated with `touches`,
    /// or the one its `natural from` or its frame is built on); empty when
    /// not known, and then every environment applies to the contact checks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<EnvId>,
    #[serde(default, skip_serializing_if = "PhaseLimits::is_none")]
    pub limits: PhaseLimits,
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
        phase: PhaseRef,
        within: Option<f64>,
    },
    /// `during` a phase (`None`: the whole run; a terminal phase has no samples).
    NoContactLoss {
        during: Option<PhaseRef>,
    },
    NoDivergence,
    Stat {
        stat: Stat,
        signal: Signal,
        cmp: Cmp,
        value: f64,
        during: Option<PhaseRef>,
        world: bool,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Expectation {
    pub text: String,
    #[serde(flatten)]
    pub kind: ExpectKind,
    /// The unit the expectation's value is written in (`mm` in `final z <
    /// -5.5 mm`), for reporting the measurement in it; `None`: no value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<ShownUnit>,
    /// Where the expectation is written (an artifact read back from JSON
    /// written before spans were kept: the empty span).
    #[serde(default)]
    pub span: Span,
}

/// A unit to show a quantity in: its name and its size in SI (1 mm is 0.001).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShownUnit {
    pub name: String,
    pub si: f64,
}

impl ShownUnit {
    /// An SI value in this unit.
    pub fn of(&self, si: f64) -> f64 {
        si / self.si
    }
}

/// A phase's `limits { }`: what UR's `force_mode` calls its `limits` and ABB's
/// Force Control supervises. On the force-controlled rows, the speed the
/// tool may reach along (or about) them \[m/s, rad/s\]: the force law is
/// overridden by a velocity loop that holds the speed at the limit, so a
/// force that is not met (no contact yet, a part that gives way) cannot run
/// the tool away. On the motion coordinates, the deviation from the
/// reference the run tolerates \[m, rad\]: beyond it the robot stops (a
/// protective stop, the run fails).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseLimits {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rot_speed: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deviation: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rot_deviation: Option<f64>,
}

impl PhaseLimits {
    pub fn is_none(&self) -> bool {
        *self == PhaseLimits::default()
    }
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
