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
    "kinetic (sliding) Coulomb friction coefficient μ_k, typical 0.1–0.6",
);
const STATIC_FRIC: Spec = p(
    "static_friction",
    Scalar(Dim::NONE),
    NonNegative,
    false,
    false,
    "static friction coefficient μ_s ≥ μ_k: a contact held by friction stays put below μ_s·f_n (default μ_k)",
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
        "thread_mu",
        Scalar(Dim::NONE),
        NonNegative,
        false,
        false,
        "thread (flank) friction coefficient μ_t: friction torque μ_t·F·(d₂/2)/cos α grows with the axial load",
    ),
    p(
        "mean_diameter",
        Scalar(Dim::LENGTH),
        Positive,
        false,
        false,
        "the thread's mean (pitch) diameter d₂ [m], M3: 2.675 mm (required with thread_mu)",
    ),
    p(
        "flank_angle",
        Scalar(Dim::ANGLE),
        NonNegative,
        false,
        false,
        "the thread's flank half-angle α (default 30°, ISO metric)",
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
        Positive,
        false,
        false,
        "crank inertia about its axis [kg·m²] (positive: the crank's angle is integrated from it)",
    ),
    p(
        "joint_friction",
        Scalar(Dim::TORQUE),
        NonNegative,
        false,
        false,
        "Coulomb friction torque at the pivot [N·m]",
    ),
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
];

static SLIDER: &[Spec] = &[
    p(
        "position",
        V3L,
        Any,
        true,
        false,
        "the handle at travel 0 (closed) [m]",
    ),
    p("axis", DIR, Direction, true, false, "direction of opening"),
    p(
        "travel",
        Scalar(Dim::LENGTH),
        Positive,
        true,
        false,
        "stroke between the end stops [m]",
    ),
    p(
        "start",
        Scalar(Dim::LENGTH),
        NonNegative,
        false,
        false,
        "travel at the start [m] (default 0)",
    ),
    p(
        "mass",
        Scalar(Dim::MASS),
        Positive,
        false,
        false,
        "moving mass [kg] (default 1)",
    ),
    p(
        "joint_friction",
        Scalar(Dim::FORCE),
        NonNegative,
        false,
        false,
        "Coulomb friction force of the guide [N] (stiction at the same level)",
    ),
    p(
        "spring",
        Scalar(Dim::STIFFNESS),
        NonNegative,
        false,
        false,
        "return spring stiffness towards travel 0 [N/m]",
    ),
    p(
        "preload",
        Scalar(Dim::FORCE),
        Any,
        false,
        false,
        "return spring force at travel 0 [N]",
    ),
];
static HINGE: &[Spec] = &[
    p(
        "position",
        V3L,
        Any,
        true,
        false,
        "a point of the hinge axis [m]",
    ),
    p(
        "axis",
        DIR,
        Direction,
        true,
        false,
        "hinge axis (opening is a right-handed turn about it)",
    ),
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
        "angle at start (default 0)",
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
        "mass",
        Scalar(Dim::MASS),
        NonNegative,
        false,
        false,
        "moving mass [kg], centred at half the radius",
    ),
    p(
        "inertia",
        Scalar(Dim::INERTIA),
        Positive,
        false,
        false,
        "inertia about the axis [kg·m²] (default m·r²/3, or 0.01)",
    ),
    p(
        "joint_friction",
        Scalar(Dim::TORQUE),
        NonNegative,
        false,
        false,
        "Coulomb friction torque of the hinge [N·m] (stiction at the same level)",
    ),
    p(
        "spring",
        Scalar(Dim::ROT_STIFFNESS),
        NonNegative,
        false,
        false,
        "return spring stiffness towards angle 0 [N·m/rad]",
    ),
    p(
        "preload",
        Scalar(Dim::TORQUE),
        Any,
        false,
        false,
        "return spring torque at angle 0 [N·m]",
    ),
    p(
        "stops",
        Vector(Dim::ANGLE, 2),
        Any,
        false,
        false,
        "end stops: the angle range [min, max] (default none)",
    ),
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
    Slider,
    Hinge,
}

/// The contact's properties, which every environment kind has after its own.
static CONTACT: &[Spec] = &[STIFF, DAMP, FRIC, STATIC_FRIC, MAX_F, MAX_T];

/// An environment kind's properties: its own, then the contact's.
pub(in crate::analysis) fn env_schema(kind: EnvKind) -> Vec<Spec> {
    let own = match kind {
        EnvKind::Wall => WALL,
        EnvKind::Plane => PLANE,
        EnvKind::Hole => HOLE,
        EnvKind::Screw => SCREW,
        EnvKind::Crank => CRANK,
        EnvKind::Surface => SURFACE,
        EnvKind::Slider => SLIDER,
        EnvKind::Hinge => HINGE,
    };
    own.iter().chain(CONTACT).copied().collect()
}

pub(in crate::analysis) const ENV_KINDS: &[(&str, EnvKind)] = &[
    ("wall", EnvKind::Wall),
    ("plane", EnvKind::Plane),
    ("hole", EnvKind::Hole),
    ("screw", EnvKind::Screw),
    ("crank", EnvKind::Crank),
    ("surface", EnvKind::Surface),
    ("slider", EnvKind::Slider),
    ("drawer", EnvKind::Slider),
    ("hinge", EnvKind::Hinge),
    ("door", EnvKind::Hinge),
    ("lever", EnvKind::Hinge),
];
