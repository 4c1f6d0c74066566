//! The schemas of the declaration blocks (`plant`, `control`, `sensor`,
//! `environment`, `tool`, and a phase's `gains`): each property's dimension,
//! arity, physical range, whether it is required and whether it may carry
//! `estimate` / `within`. The language reference (docs/language.md) lists these tables.

use crate::model::units::Dim;

mod env;
pub(super) use env::{ENV_KINDS, EnvKind, env_schema};

#[derive(Clone, Copy)]
pub(super) enum Shape {
    Scalar(Dim),
    Vector(Dim, usize),
    /// Comma-separated scalars of these dimensions (`noise 0.05 N, 0.002 N*m`).
    Values(&'static [Dim]),
    /// A formula in the curve parameter `s` (a length).
    Curve,
    /// A list of any length, one dimension (`start [0, -90, 90] deg`).
    List(Dim),
    /// Text: a string (`file "robots/ur5e.urdf"`) or a bare name (`tip tool0`).
    Text,
}

#[derive(Clone, Copy)]
pub(super) enum Range {
    Any,
    Positive,
    /// Positive and at most this, in SI, with the bound as the user reads
    /// it (`1 MHz`): beyond it a value is no longer physical for its role
    /// and only multiplies the work of analysis and simulation.
    PositiveUpTo(f64, &'static str),
    NonNegative,
    /// A unit direction is normalized; only zero is rejected.
    Direction,
}

#[derive(Clone, Copy)]
pub(super) struct Spec {
    pub key: &'static str,
    pub shape: Shape,
    pub range: Range,
    pub required: bool,
    /// May carry `estimate` and `within`.
    pub uncertain: bool,
    pub doc: &'static str,
}

pub(super) const fn p(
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

pub(super) const V3L: Shape = Vector(Dim::LENGTH, 3);
pub(super) const DIR: Shape = Vector(Dim::NONE, 3);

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
pub(super) static URDF: &[Spec] = &[
    p(
        "file",
        Text,
        Any,
        true,
        false,
        "the URDF description, relative to the task file",
    ),
    p(
        "base",
        Text,
        Any,
        true,
        false,
        "the link fixed at the world's origin (UR: `base_link`, Panda: `panda_link0`)",
    ),
    p(
        "tip",
        Text,
        Any,
        true,
        false,
        "the link whose origin is the tool tip (UR: `tool0`, Panda: `panda_link8`)",
    ),
    p(
        "start",
        List(Dim::ANGLE),
        Any,
        true,
        false,
        "the joint angles at the start, one per moving joint from the base",
    ),
    p(
        "mass_scale",
        Scalar(Dim::NONE),
        Positive,
        false,
        true,
        "true link masses / the description's (default 1)",
    ),
    p(
        "payload",
        Scalar(Dim::MASS),
        NonNegative,
        false,
        true,
        "a point mass at the tip [kg] (default 0)",
    ),
    p(
        "joint_friction",
        Scalar(Dim::ROT_DAMPING),
        NonNegative,
        false,
        false,
        "viscous joint friction [N·m·s/rad] on every joint (default: the description's `damping`)",
    ),
    p(
        "joint_coulomb",
        Scalar(Dim::TORQUE),
        NonNegative,
        false,
        false,
        "Coulomb joint friction [N·m] on every joint (default: the description's `friction`)",
    ),
];
pub(super) static MODEL_URDF: &[Spec] = &[
    p(
        "mass_scale",
        Scalar(Dim::NONE),
        Positive,
        false,
        true,
        "the controller's link-mass scale (default: the true one)",
    ),
    p(
        "payload",
        Scalar(Dim::MASS),
        NonNegative,
        false,
        true,
        "the controller's payload estimate [kg] (default: the true one)",
    ),
];
pub(super) static LIMITS_URDF: &[Spec] = &[
    p(
        "torque",
        List(Dim::TORQUE),
        Positive,
        false,
        false,
        "joint torque limits [N·m], one per joint (default: the description's `effort`)",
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
pub(super) static CONTROL: &[Spec] = &[
    p(
        "rate",
        Scalar(Dim::FREQUENCY),
        // robot controllers run at 125 Hz–40 kHz; TF0503/TF0509 step the sampled
        // loop for 3 s of ticks, so a rate of 1e33 Hz never finished linting
        PositiveUpTo(1e6, "1 MHz"),
        true,
        false,
        "control rate [Hz], typical 500 Hz–4 kHz",
    ),
    p(
        "servo",
        Scalar(Dim::FREQUENCY),
        PositiveUpTo(1e4, "10 kHz"),
        false,
        false,
        "the robot's position-servo bandwidth at the tool an export target drives (`run --as`) [Hz] (default 30 Hz)",
    ),
    p(
        "delay",
        Scalar(Dim::TIME),
        PositiveUpTo(1.0, "1 s"),
        false,
        false,
        "the transport delay from the F/T sensor to an export target's command [s] (default one cycle of the target)",
    ),
    p(
        "virtual_mass",
        Scalar(Dim::MASS),
        PositiveUpTo(1e4, "10 t"),
        false,
        false,
        "UR force mode's virtual mass [kg], which UR does not publish (default 2 kg)",
    ),
];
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
        "tool body mass [kg]: beyond the wrist when one is declared, else a payload rigid on the flange",
    ),
    p(
        "inertia",
        Vector(Dim::INERTIA, 3),
        Positive,
        false,
        false,
        "principal inertia about the centre of mass, tool axes [kg·m²] (default: a solid cylinder)",
    ),
    p(
        "center_of_mass",
        Scalar(Dim::LENGTH),
        Any,
        false,
        false,
        "centre of mass: distance from the tip along the tool's z [m] (default half the length)",
    ),
];

/// The compliant wrist between flange and tool body (`tool NAME { wrist { ... } }`).
pub(super) static WRIST: &[Spec] = &[
    p(
        "lateral",
        Scalar(Dim::STIFFNESS),
        Positive,
        true,
        false,
        "lateral stiffness along the tool's x and y at the compliance centre [N/m], an RCC 1e4–1e5",
    ),
    p(
        "axial",
        Scalar(Dim::STIFFNESS),
        Positive,
        true,
        false,
        "axial stiffness along the tool's z [N/m], an RCC 1e5–1e6",
    ),
    p(
        "rocking",
        Scalar(Dim::ROT_STIFFNESS),
        Positive,
        true,
        false,
        "rocking stiffness about the tool's x and y [N·m/rad], an RCC 10–200",
    ),
    p(
        "torsion",
        Scalar(Dim::ROT_STIFFNESS),
        Positive,
        true,
        false,
        "torsional stiffness about the tool's z [N·m/rad]",
    ),
    p(
        "center",
        Scalar(Dim::LENGTH),
        Any,
        false,
        false,
        "compliance centre: distance from the tip along the tool's z [m] (default 0, at the tip)",
    ),
    p(
        "damping_ratio",
        Scalar(Dim::NONE),
        NonNegative,
        false,
        false,
        "damping ratio ζ of the wrist's modes against the tool body (default 0.1)",
    ),
];

/// `world { gravity [0, 0, -9.81] m/s^2 }`.
pub(super) static WORLD: &[Spec] = &[p(
    "gravity",
    Vector(Dim::ACCELERATION, 3),
    Any,
    false,
    false,
    "gravitational acceleration, world [m/s²] (default none: weights compensated)",
)];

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
        "admittance",
        Shape::Scalar(Dim([0, -1, 1, 0])),
        Range::Positive,
        "admittance K_a [m/(N·s)]: the reference's speed per newton of force error (`controller admittance`)",
    ),
    g(
        "eta",
        Shape::Scalar(Dim::FORCE),
        Range::NonNegative,
        "sliding condition margin η [N] (7-40)",
    ),
];
