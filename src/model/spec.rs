//! Typed specifications of what a task declares: the plant, the controller's
//! rate, the wrench sensor, the tools and the environments. Every field is
//! SI, documents its unit and typical value, and carries its default: the
//! analysis fills a default in once, and every later phase (the bias QP, the
//! simulator, the exporters) reads the same field, so they cannot disagree
//! about what an undeclared property means.
//!
//! The few fields that later diagnostics point at keep the span they were
//! written at ([`Spanned`]); spans never reach the artifact.

use super::formula::Curve;
use crate::source::Span;
use nalgebra::{Unit, Vector3};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A value and where it was written. Serialized as the bare value; read back
/// with an empty span (an artifact does not point into source text).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spanned<T> {
    pub value: T,
    pub span: Span,
}

impl<T> Spanned<T> {
    pub fn new(value: T, span: Span) -> Spanned<T> {
        Spanned { value, span }
    }
}

impl<T: Serialize> Serialize for Spanned<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.value.serialize(s)
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Spanned<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Spanned {
            value: T::deserialize(d)?,
            span: Span::default(),
        })
    }
}

/// A parameter with a true value, the controller's estimate, and the declared
/// bound on estimate / true (e.g. 2/3 ≤ m̂/m ≤ 3/2, or ½ ≤ k̂_E/k_E ≤ 2 for
/// `within x2`, (7-36)). Without `estimate` the controller knows the true value;
/// without `within` the bound is [1, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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

    /// The gain margin α = √(hi/lo) of the bound (2 for `within x2`, 3/2 for
    /// `within [2/3, 3/2]`); β of (7-39) is the product over the uncertain
    /// parameters.
    pub fn gain_margin(&self) -> f64 {
        let [lo, hi] = self.ratio_bounds;
        if lo > 0.0 && hi >= lo {
            (hi / lo).sqrt()
        } else {
            1.0
        }
    }

    /// The largest relative error |true − estimate|/estimate the bound allows.
    pub fn relative_error(&self) -> f64 {
        let [lo, hi] = self.ratio_bounds;
        (1.0 / lo - 1.0).max(1.0 - 1.0 / hi).max(0.0)
    }
}

// ---------------------------------------------------------------------------
// The plant

/// The manipulator the task runs on, with the limits of what it may apply.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Plant {
    #[serde(flatten)]
    pub spec: PlantSpec,
    pub limits: Limits,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantSpec {
    /// The Cartesian manipulator of section 7.3.2: a free 6-DOF rigid body.
    Cartesian(CartesianSpec),
    /// The planar two-link arm of Fig. 7-3.
    TwoLink(TwoLinkSpec),
}

/// A rigid body with its reference point at the tool tip, H = diag(m, m, m, I).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CartesianSpec {
    /// Body mass m \[kg\] (typical 1–20), with the controller's estimate m̂ and the bound on m̂/m.
    pub mass: Uncertain,
    /// Principal moments of inertia [kg·m²] (typical 1e-3–1), true.
    pub inertia: [f64; 3],
    /// The controller's inertia estimate [kg·m²] (`model { inertia }`; default: the true inertia).
    pub inertia_estimate: [f64; 3],
}

/// The arm of Fig. 7-3: point masses at the links' midpoints, in the plane of
/// the base (gravity compensated exactly).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TwoLinkSpec {
    /// l₁, l₂ \[m\].
    pub link_lengths: [f64; 2],
    /// m₁, m₂ \[kg\], true.
    pub link_masses: [f64; 2],
    /// m̂₁, m̂₂ \[kg\] (`model { link_masses }`; default: the true masses).
    pub link_masses_estimate: [f64; 2],
    /// The bound on m̂/m of the link masses (`within`; default [1, 1]).
    pub mass_ratio_bounds: [f64; 2],
    /// Viscous joint friction D [N·m·s/rad] (default 0).
    pub joint_friction: f64,
    /// q₁, q₂ at the start \[rad\].
    pub start_angles: [f64; 2],
    /// Shoulder position in the world \[m\] (default the origin).
    pub base: [f64; 3],
    /// Joint torque limits [N·m] (`limits { torque [τ₁, τ₂] }`; `null`: unlimited).
    #[serde(with = "inf_as_null_2")]
    pub joint_torque_limits: [f64; 2],
}

/// What the plant may apply at the tool, compliance-frame independent norms.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Limits {
    /// Largest force \[N\] (`limits { force }`; `null`: unlimited).
    pub force: Option<Spanned<f64>>,
    /// Largest end-effector torque [N·m] (`limits { torque }` of a Cartesian plant;
    /// a two-link arm's torque limits are joint torques).
    pub torque: Option<Spanned<f64>>,
}

impl Limits {
    /// The force limit \[N\], infinite when undeclared.
    pub fn force(&self) -> f64 {
        self.force.map_or(f64::INFINITY, |f| f.value)
    }
    /// The torque limit [N·m], infinite when undeclared.
    pub fn torque(&self) -> f64 {
        self.torque.map_or(f64::INFINITY, |t| t.value)
    }
}

impl Plant {
    /// The moving mass the force loop acts on: the Cartesian body's, or the
    /// two-link arm's total link mass, with its estimate and bound.
    pub fn mass(&self) -> Uncertain {
        match &self.spec {
            PlantSpec::Cartesian(c) => c.mass,
            PlantSpec::TwoLink(a) => Uncertain {
                value: a.link_masses.iter().sum(),
                estimate: a.link_masses_estimate.iter().sum(),
                ratio_bounds: a.mass_ratio_bounds,
            },
        }
    }
}

/// `[f64; 2]` with infinities written `null`.
mod inf_as_null_2 {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub(super) fn serialize<S: Serializer>(v: &[f64; 2], s: S) -> Result<S::Ok, S::Error> {
        v.map(|x| x.is_finite().then_some(x)).serialize(s)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        Ok(<[Option<f64>; 2]>::deserialize(d)?.map(|x| x.unwrap_or(f64::INFINITY)))
    }
}

/// An optional limit: infinity is written `null` (JSON has no infinity) and read back.
pub mod inf_as_null {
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

// ---------------------------------------------------------------------------
// Control, sensor, tools

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Control {
    /// Control rate \[Hz\] (typical 500 Hz–4 kHz).
    pub rate_hz: f64,
}

/// The wrist force/torque sensor: what the controller measures is the true
/// contact wrench plus `bias` plus Gaussian noise, low-pass filtered.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sensor {
    /// Noise standard deviation on forces \[N\] and torques [N·m] (default 0).
    pub noise: [f64; 2],
    /// Constant offset on forces \[N\] and torques [N·m] (default 0).
    pub bias: [f64; 2],
    /// First-order low-pass cut-off \[Hz\] (default: no filter).
    pub filter_hz: Option<f64>,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Tool {
    pub name: String,
    /// Tool tip position at the start \[m\], world.
    pub start: [f64; 3],
    /// Tool orientation at the start (columns: tool x, y, z axes in world), from
    /// `orientation` roll, pitch, yaw (R = Rz·Ry·Rx, REP 103; default identity).
    pub rotation: [[f64; 3]; 3],
    /// Diameter \[m\] (default 3 mm, a screwdriver bit): the peg's in a hole, the
    /// bit's in a screw's recess.
    pub diameter: f64,
    /// Length \[m\] (informational; not simulated).
    pub length: Option<f64>,
    /// Payload mass beyond the plant \[kg\] (default 0; not simulated).
    pub mass: f64,
    #[serde(skip)]
    pub span: Span,
}

// ---------------------------------------------------------------------------
// Environments

/// One thing the tool can touch: its contact properties and its geometry.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Environment {
    pub name: String,
    pub contact: Contact,
    #[serde(flatten)]
    pub spec: EnvSpec,
    #[serde(skip)]
    pub span: Span,
}

/// What every contact has: the elastic model (7-14) with damping, Coulomb
/// friction, and the damage limits the bias QP respects.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Contact {
    /// Contact stiffness k_E [N/m] (typical 1e4–1e7), its estimate k̂_E and bound (7-36).
    pub stiffness: Spanned<Uncertain>,
    /// Contact damping [N·s/m] (default 0; a crank's grip defaults to critical
    /// damping against the plant's mass, 2√(k_E m)).
    pub damping: f64,
    /// Coulomb friction coefficient μ (typical 0.1–0.6; default 0).
    pub friction: f64,
    /// The largest contact force the part tolerates \[N\] (default unlimited).
    pub max_force: Option<Spanned<f64>>,
    /// The largest contact torque the part tolerates [N·m] (default unlimited).
    pub max_torque: Option<Spanned<f64>>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EnvSpec {
    /// A half-space bounded by a plane through `point` (`position`).
    Wall(HalfSpaceSpec),
    Plane(HalfSpaceSpec),
    /// Peg-in-hole (Fig. 7-2a).
    Hole(HoleSpec),
    /// The screw of Fig. 7-2c.
    Screw(ScrewSpec),
    /// The crank of Fig. 7-2b.
    Crank(CrankSpec),
    /// The parametric surface of Example 7-1.
    Surface(SurfaceSpec),
}

impl EnvSpec {}

/// A wall or a plane: the tool touches it from the side its normal points to.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HalfSpaceSpec {
    /// A point of the surface \[m\], world.
    pub point: [f64; 3],
    /// Unit outward normal (towards the tool), world.
    pub normal: [f64; 3],
}

/// A cylindrical hole with a 45° chamfer at its mouth.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HoleSpec {
    /// Centre of the mouth \[m\], world.
    pub position: [f64; 3],
    /// Unit axis pointing out of the hole.
    pub axis: [f64; 3],
    /// Diameter D \[m\].
    pub diameter: f64,
    /// Chamfer width c \[m\] (default 0).
    pub chamfer: f64,
    /// Depth L \[m\].
    pub depth: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScrewSpec {
    /// Head position \[m\], world.
    pub position: [f64; 3],
    /// Unit axis pointing out of the part (a right-hand thread advances along −axis
    /// when turned about −axis).
    pub axis: [f64; 3],
    /// Lead p [m/rad] (0.5 mm/rev = 7.96e-5 m/rad for M3).
    pub pitch: f64,
    /// Thread length to seat \[m\].
    pub length: f64,
    /// Thread friction torque [N·m] (default 0).
    pub thread_friction: f64,
    /// The torque the seating stop rises to at full depth [N·m] (default 1 N·m).
    pub seating_torque: f64,
    /// Torque per newton of axial force the bit transmits before it cams out,
    /// |τ| ≤ F_axial·cam_out \[m\] (default: never cams out).
    pub cam_out: Option<Spanned<f64>>,
}

/// The default seating torque of a screw [N·m].
pub const DEFAULT_SEATING_TORQUE: f64 = 1.0;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CrankSpec {
    /// Pivot \[m\], world.
    pub position: [f64; 3],
    /// Unit axis of rotation.
    pub axis: [f64; 3],
    /// Handle radius r \[m\].
    pub radius: f64,
    /// Handle angle at the start \[rad\] (default 0).
    pub angle: f64,
    /// Unit direction of angle 0, perpendicular to the axis (default: the first
    /// world axis not within 0.1 of parallel to it, made orthogonal).
    pub zero: [f64; 3],
    /// Inertia about the axis [kg·m²] (default 0.01).
    pub inertia: f64,
    /// Coulomb friction torque at the pivot [N·m] (default 0).
    pub joint_friction: f64,
}

/// The default crank inertia [kg·m²].
pub const DEFAULT_CRANK_INERTIA: f64 = 0.01;

impl CrankSpec {
    /// The handle's radial direction, point and tangent at crank angle θ (world).
    pub fn handle_at(&self, theta: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let axis = Vector3::from(self.axis);
        let zero = Vector3::from(self.zero);
        let radial = zero * theta.cos() + axis.cross(&zero) * theta.sin();
        let handle = Vector3::from(self.position) + radial * self.radius;
        (radial, handle, axis.cross(&radial))
    }
}

/// A direction perpendicular to the unit vector `a`: the first world axis
/// whose part orthogonal to `a` is longer than 0.1, normalized.
pub fn perpendicular(a: &Vector3<f64>) -> Vector3<f64> {
    for e in [Vector3::x(), Vector3::y(), Vector3::z()] {
        let r = e - a * e.dot(a);
        if r.norm() > 0.1 {
            return r.normalize();
        }
    }
    Vector3::x()
}

/// The curve (x(s), y(s)) in the plane spanned by `x_axis`, `y_axis` at
/// `origin`, extruded along x_axis × y_axis (Example 7-1). The solid lies on
/// the side opposite the normal (−y', x')/|·|.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SurfaceSpec {
    /// Origin of the curve's plane \[m\], world.
    pub origin: [f64; 3],
    /// The plane's first axis in the world, unit (default [1, 0, 0]).
    pub x_axis: [f64; 3],
    /// The plane's second axis, unit (default [0, 0, 1]).
    pub y_axis: [f64; 3],
    /// x_Σ(s), y_Σ(s), s a length \[m\].
    pub curve: Curve,
    /// The range of s \[m\].
    pub range: [f64; 2],
    /// s at the start \[m\] (default the range's start).
    pub start: f64,
}

/// A point of a surface's curve with its frame (world coordinates).
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub point: Vector3<f64>,
    pub tangent: Vector3<f64>,
    pub normal: Vector3<f64>,
}

impl SurfaceSpec {
    /// Point, unit tangent and unit normal at s (Example 7-1:
    /// R = (x'² + y'²)^(-1/2) [x' −y'; y' x']); `None` where the tangent vanishes.
    pub fn at(&self, s: f64) -> Option<SurfacePoint> {
        let (dx, dy) = (self.curve.x.eval(s).1, self.curve.y.eval(s).1);
        let n = (dx * dx + dy * dy).sqrt();
        (n.is_finite() && n > 0.0).then(|| self.point(s))
    }

    /// [`SurfaceSpec::at`] everywhere: where the tangent vanishes, the frame of
    /// a tangent of length 1e-12 (what the simulator's projection may visit).
    pub fn point(&self, s: f64) -> SurfacePoint {
        let (x, dx) = self.curve.x.eval(s);
        let (y, dy) = self.curve.y.eval(s);
        let n = (dx * dx + dy * dy).sqrt().max(1e-12);
        let (ex, ey) = (Vector3::from(self.x_axis), Vector3::from(self.y_axis));
        SurfacePoint {
            point: Vector3::from(self.origin) + ex * x + ey * y,
            tangent: (ex * dx + ey * dy) / n,
            normal: (ey * dx - ex * dy) / n,
        }
    }

    /// The normal of the curve's plane, x_axis × y_axis: the axis frames on the
    /// curve turn about.
    pub fn plane_normal(&self) -> Unit<Vector3<f64>> {
        Unit::new_normalize(Vector3::from(self.x_axis).cross(&Vector3::from(self.y_axis)))
    }

    /// Angle of the tangent in the curve's plane at s \[rad\].
    pub fn tangent_angle(&self, s: f64) -> f64 {
        let (_, dx) = self.curve.x.eval(s);
        let (_, dy) = self.curve.y.eval(s);
        dy.atan2(dx)
    }
}
