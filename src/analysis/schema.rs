//! The schemas of the declaration blocks (`plant`, `control`, `sensor`,
//! `environment`, `tool`, and a phase's `gains`): each property's dimension,
//! arity, physical range, whether it is required and whether it may carry
//! `estimate` / `within`. The README's language reference lists these tables.

use crate::model::units::Dim;

#[derive(Clone, Copy)]
pub(super) enum Shape {
    Scalar(Dim),
    Vector(Dim, usize),
    /// Comma-separated scalars of these dimensions (`noise 0.05 N, 0.002 N*m`).
    Values(&'static [Dim]),
    /// A formula in the curve parameter `s` (a length).
    Curve,
}

#[derive(Clone, Copy)]
pub(super) enum Range {
    Any,
    Positive,
    NonNegative,
    /// A unit direction is normalized; only zero is rejected.
    Direction,
}

pub(super) struct Spec {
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

pub(super) static CARTESIAN: &[Spec] = &[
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
pub(super) static TWO_LINK: &[Spec] = &[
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
pub(super) static MODEL_CARTESIAN: &[Spec] = &[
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
pub(super) static MODEL_TWO_LINK: &[Spec] = &[p(
    "link_masses",
    Vector(Dim::MASS, 2),
    Positive,
    false,
    true,
    "estimated link masses [kg]",
)];
pub(super) static LIMITS_CARTESIAN: &[Spec] = &[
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
pub(super) static LIMITS_TWO_LINK: &[Spec] = &[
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
pub(super) static CONTROL: &[Spec] = &[p(
    "rate",
    Scalar(Dim::FREQUENCY),
    Positive,
    true,
    false,
    "control rate [Hz], typical 500 Hz–4 kHz",
)];
pub(super) static SENSOR: &[Spec] = &[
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
pub(super) static TOOL: &[Spec] = &[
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

pub(super) static WALL: &[Spec] = &[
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
pub(super) static PLANE: &[Spec] = &[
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
pub(super) static HOLE: &[Spec] = &[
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
pub(super) static SCREW: &[Spec] = &[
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
pub(super) static CRANK: &[Spec] = &[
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
pub(super) static SURFACE: &[Spec] = &[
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
        Curve,
        Any,
        true,
        false,
        "x_Σ(s), s a length (Example 7-1)",
    ),
    p("curve_y", Curve, Any, true, false, "y_Σ(s)"),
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

/// The kind of an environment declaration, before it is resolved into an
/// [`crate::model::spec::EnvSpec`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum EnvKind {
    Wall,
    Plane,
    Hole,
    Screw,
    Crank,
    Surface,
}

pub(super) fn env_schema(kind: EnvKind) -> &'static [Spec] {
    match kind {
        EnvKind::Wall => WALL,
        EnvKind::Plane => PLANE,
        EnvKind::Hole => HOLE,
        EnvKind::Screw => SCREW,
        EnvKind::Crank => CRANK,
        EnvKind::Surface => SURFACE,
    }
}

pub(super) const ENV_KINDS: &[(&str, EnvKind)] = &[
    ("wall", EnvKind::Wall),
    ("plane", EnvKind::Plane),
    ("hole", EnvKind::Hole),
    ("screw", EnvKind::Screw),
    ("crank", EnvKind::Crank),
    ("surface", EnvKind::Surface),
];

const fn g(key: &'static str, shape: Shape, range: Range, doc: &'static str) -> Spec {
    Spec {
        key,
        shape,
        range,
        required: false,
        uncertain: false,
        doc,
    }
}

pub(super) static GAINS: &[Spec] = &[
    g(
        "bandwidth",
        Shape::Scalar(Dim::FREQUENCY),
        Range::Positive,
        "trajectory loop bandwidth [Hz], typical 5–50 Hz",
    ),
    g(
        "damping",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "trajectory damping ratio ζ (1 = critical)",
    ),
    g(
        "kp",
        Shape::Vector(Dim([0, 0, -2, 0]), 6),
        Range::Positive,
        "explicit K_P per axis [1/s²]",
    ),
    g(
        "kd",
        Shape::Vector(Dim([0, 0, -1, 0]), 6),
        Range::NonNegative,
        "explicit K_D per axis [1/s]",
    ),
    g(
        "force_bandwidth",
        Shape::Scalar(Dim::FREQUENCY),
        Range::Positive,
        "force loop bandwidth λ/2π [Hz] (7-18)",
    ),
    g(
        "force_damping",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "force loop damping ratio",
    ),
    g(
        "stiffness",
        Shape::Vector(Dim::STIFFNESS, 3),
        Range::Positive,
        "impedance K_P, translation [N/m] (7-5)",
    ),
    g(
        "rot_stiffness",
        Shape::Vector(Dim::ROT_STIFFNESS, 3),
        Range::Positive,
        "impedance K_P, rotation [N·m/rad]",
    ),
    g(
        "impedance_damping",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "impedance damping ratio, K_D = 2ζ√(K_P m̂)",
    ),
    g(
        "antisymmetric",
        Shape::Scalar(Dim::STIFFNESS),
        Range::Positive,
        "K_A magnitude against the stall (section 7.2.2.1) [N/m]",
    ),
    g(
        "boundary_layer",
        Shape::Scalar(Dim::FORCE),
        Range::Positive,
        "sliding-mode boundary layer Φ [N] (7-38)",
    ),
    g(
        "disturbance",
        Shape::Scalar(Dim::FORCE),
        Range::NonNegative,
        "disturbance bound D [N] (7-40)",
    ),
    g(
        "bias_every",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "re-solve the bias QP online every N control ticks with the measured velocity (7-43)",
    ),
    g(
        "eta",
        Shape::Scalar(Dim::FORCE),
        Range::NonNegative,
        "sliding condition margin η [N] (7-40)",
    ),
];
