//! The environments' schemas: the contact properties every environment
//! shares, then each kind's geometry.

use super::Range::*;
use super::Shape::*;
use super::{DIR, Spec, V3L, p};
use crate::model::units::Dim;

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

static WALL: &[Spec] = &[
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
static PLANE: &[Spec] = &[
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
static HOLE: &[Spec] = &[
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
static SCREW: &[Spec] = &[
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
static CRANK: &[Spec] = &[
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
static SURFACE: &[Spec] = &[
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
pub(in crate::analysis) enum EnvKind {
    Wall,
    Plane,
    Hole,
    Screw,
    Crank,
    Surface,
}

pub(in crate::analysis) fn env_schema(kind: EnvKind) -> &'static [Spec] {
    match kind {
        EnvKind::Wall => WALL,
        EnvKind::Plane => PLANE,
        EnvKind::Hole => HOLE,
        EnvKind::Screw => SCREW,
        EnvKind::Crank => CRANK,
        EnvKind::Surface => SURFACE,
    }
}

pub(in crate::analysis) const ENV_KINDS: &[(&str, EnvKind)] = &[
    ("wall", EnvKind::Wall),
    ("plane", EnvKind::Plane),
    ("hole", EnvKind::Hole),
    ("screw", EnvKind::Screw),
    ("crank", EnvKind::Crank),
    ("surface", EnvKind::Surface),
];
