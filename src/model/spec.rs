//! Typed specifications of what a task declares: the world (gravity), the
//! plant, the controller's rate, the wrench sensor, the tools with their
//! wrists and the environments. Every field is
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
// The world

/// What acts on everything: gravity. Without a `world` block the plant's,
/// the tool's and the parts' weights are compensated exactly and left out
/// (the chapter's setting).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Gravitational acceleration g [m/s²], world (default zero; on Earth
    /// `[0, 0, -9.81]` with z up).
    pub gravity: [f64; 3],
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
    /// A serial arm from a URDF description (UR5e, Panda): end-effector
    /// control through its dynamics (7-29)–(7-34).
    Urdf(Box<UrdfSpec>),
}

/// A serial arm read from a URDF description (`plant urdf`). The description
/// is the controller's model, as a vendor publishes it; the simulated arm is
/// it with its link masses scaled by `mass_scale` and a point `payload` at the
/// tip, each with the controller's estimate and the bound on estimate/true.
/// Its base is the world's origin; the tool rides the tip link rigidly, with
/// the orientation the tool declares at the start.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct UrdfSpec {
    /// The description as written and where it was read from.
    pub file: String,
    pub base: String,
    pub tip: String,
    /// The chain from `base` to `tip`, as the description gives it.
    pub chain: crate::dynamics::Chain,
    /// Joint positions at the start \[rad\] (one per moving joint).
    pub start: Vec<f64>,
    /// True link masses / the description's (typical 0.9–1.1), with the
    /// controller's estimate and the bound on estimate/true.
    pub mass_scale: Uncertain,
    /// Point mass at the tip \[kg\], true and the controller's estimate.
    pub payload: f64,
    pub payload_estimate: f64,
    /// Per joint: viscous [N·m·s/rad] and Coulomb \[N·m\] friction, and the
    /// torque limit \[N·m\] (`null`: unlimited).
    pub viscous: Vec<f64>,
    pub coulomb: Vec<f64>,
    #[serde(with = "inf_as_null_vec")]
    pub joint_torque_limits: Vec<f64>,
}

impl UrdfSpec {
    /// The true and estimated moving mass \[kg\] (links and payload).
    pub fn mass(&self) -> Uncertain {
        let m = self.chain.mass();
        Uncertain {
            value: m * self.mass_scale.value + self.payload,
            estimate: m * self.mass_scale.estimate + self.payload_estimate,
            ratio_bounds: self.mass_scale.ratio_bounds,
        }
    }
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
            PlantSpec::Urdf(u) => u.mass(),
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

/// `Vec<f64>` with infinities written `null`.
mod inf_as_null_vec {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub(super) fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        v.iter()
            .map(|x| x.is_finite().then_some(*x))
            .collect::<Vec<_>>()
            .serialize(s)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(|x| x.unwrap_or(f64::INFINITY))
            .collect())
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
    /// The robot an export target drives (`run --as`, [`super::target::Robot`]):
    /// its position servo's bandwidth at the tool \[Hz\] (default
    /// [`DEFAULT_SERVO_HZ`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo_hz: Option<f64>,
    /// The transport delay from the sensor to the target's command \[s\]
    /// (default: one cycle of the target).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<f64>,
    /// UR force mode's virtual mass \[kg\] (default [`DEFAULT_VIRTUAL_MASS`]):
    /// UR does not publish its force-mode loop; taskframe models it as a
    /// virtual mass with per-cycle velocity damping (docs/targets.md), and
    /// this is the one constant of that family the manual does not give.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub virtual_mass: Option<f64>,
}

/// The default position-servo bandwidth at the tool of a robot an export
/// target drives \[Hz\]: a stiff industrial joint servo seen at the tool.
pub const DEFAULT_SERVO_HZ: f64 = 30.0;

/// The default virtual mass of UR's force mode \[kg\] (an assumption:
/// declare `control { virtual_mass … }` once it is identified from a trace).
pub const DEFAULT_VIRTUAL_MASS: f64 = 2.0;

/// The wrist force/torque sensor, at the flange: it measures the wrench the
/// tool exerts on the flange (through the compliant wrist when one is
/// declared), with the tool's weight compensated (the payload setting of a
/// robot controller) and referred to the tool tip, plus `bias` plus Gaussian
/// noise, low-pass filtered. Without a wrist the tool is rigid on the flange
/// and this is the contact wrench at the tip.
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
    /// Length \[m\] (the tool body's, for its default inertia and centre of mass).
    pub length: Option<f64>,
    /// Tool body mass \[kg\]: with a wrist, the body beyond it (simulated, with
    /// `inertia`); without one, a payload rigid on the flange, part of the
    /// plant's mass (default 0).
    pub mass: f64,
    /// Principal inertia about the centre of mass, tool axes [kg·m²] (default:
    /// a solid cylinder of the tool's diameter and length with its mass).
    pub inertia: [f64; 3],
    /// Centre of mass: distance from the tip along the tool's z \[m\] (default
    /// half the length).
    pub center_of_mass: f64,
    /// The compliant wrist between the flange and the tool body (default none:
    /// the tool is rigid on the flange).
    pub wrist: Option<Wrist>,
    #[serde(skip)]
    pub span: Span,
}

impl Tool {
    /// The tool's rotation at the start (columns: tool axes in world).
    pub fn rotation_matrix(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::from_fn(|i, j| self.rotation[j][i])
    }

    /// The wrist's translational compliance along a direction given in world
    /// axes, at the tool's start orientation \[m/N\] (0 without a wrist).
    pub fn wrist_compliance_along(&self, d: Vector3<f64>) -> f64 {
        let (Some(w), n) = (&self.wrist, d.norm()) else {
            return 0.0;
        };
        if n == 0.0 {
            return 0.0;
        }
        let local = self.rotation_matrix().transpose() * (d / n);
        w.compliance_along(local.into())
    }
}

/// The contact stiffness a force loop meets along a direction `d` of a
/// compliance frame (its rotation `frame`, columns = axes in world) against a
/// part of stiffness `k`: the part in series with the tool's wrist, (7-14)'s
/// k_E being every compliance between the actuator and the part (section
/// 7.3.1). Without a wrist, the part's.
pub fn effective_stiffness(
    k: &Uncertain,
    tool: Option<&Tool>,
    frame: &[[f64; 3]; 3],
    d: [f64; 3],
) -> Uncertain {
    let Some(tool) = tool else {
        return *k;
    };
    let r = nalgebra::Matrix3::from_fn(|i, j| frame[j][i]);
    k.in_series(tool.wrist_compliance_along(r * Vector3::from(d)))
}

/// A passive compliant wrist (a remote-centre-compliance device, a compliant
/// flange) between the flange and the tool body: a spring-damper at its
/// compliance centre, diagonal in the tool's axes. A force at the centre
/// translates the tool, a torque about it rotates the tool (section 7.2.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wrist {
    /// Lateral stiffness along the tool's x and y [N/m] (an RCC: 1e4–1e5).
    pub lateral: f64,
    /// Axial stiffness along the tool's z [N/m] (an RCC: 1e5–1e6).
    pub axial: f64,
    /// Rocking stiffness about the tool's x and y [N·m/rad] (an RCC: 10–200).
    pub rocking: f64,
    /// Torsional stiffness about the tool's z [N·m/rad].
    pub torsion: f64,
    /// The compliance centre's distance from the tip along the tool's z \[m\]
    /// (default 0: at the tip, what an RCC is chosen for).
    pub center: f64,
    /// Damping ratio ζ of each wrist mode against the tool body (default 0.1).
    pub damping_ratio: f64,
}

/// The default damping ratio of a wrist's modes.
pub const DEFAULT_WRIST_DAMPING: f64 = 0.1;

impl Wrist {
    /// Translational stiffness along the tool's x, y, z [N/m].
    pub fn translational(&self) -> [f64; 3] {
        [self.lateral, self.lateral, self.axial]
    }

    /// Rotational stiffness about the tool's x, y, z [N·m/rad].
    pub fn rotational(&self) -> [f64; 3] {
        [self.rocking, self.rocking, self.torsion]
    }

    /// The translational compliance dᵀK⁻¹d along a unit direction given in the
    /// tool's axes [m/N].
    pub fn compliance_along(&self, d: [f64; 3]) -> f64 {
        let k = self.translational();
        (0..3).map(|i| d[i] * d[i] / k[i]).sum()
    }
}

/// Stiffnesses in series: 1/(1/k + c) with c the compliance of what is in
/// series with k [m/N]. The effective k_E of (7-14) behind a wrist.
pub fn in_series(k: f64, compliance: f64) -> f64 {
    if compliance <= 0.0 {
        k
    } else {
        1.0 / (1.0 / k + compliance)
    }
}

impl Uncertain {
    /// This stiffness in series with a known compliance \[m/N\]: true value and
    /// estimate in series, and the bound on estimate / true of the series
    /// stiffness over the declared true range (series is increasing in k, so
    /// the extremes map to the extremes).
    pub fn in_series(&self, compliance: f64) -> Uncertain {
        if compliance <= 0.0 {
            return *self;
        }
        let est = in_series(self.estimate, compliance);
        let [lo, hi] = self.true_range();
        let (s_lo, s_hi) = (in_series(lo, compliance), in_series(hi, compliance));
        Uncertain {
            value: in_series(self.value, compliance),
            estimate: est,
            ratio_bounds: [est / s_hi, est / s_lo],
        }
    }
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
    /// Kinetic (sliding) friction coefficient μ_k (typical 0.1–0.6; default 0).
    pub friction: f64,
    /// Static friction coefficient μ_s ≥ μ_k: a contact held by friction
    /// stays put under a tangential load below μ_s·f_n (default μ_k).
    pub static_friction: f64,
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
    /// A prismatic joint gripped at its handle: a drawer, a slider.
    Slider(SliderSpec),
    /// A revolute joint with a return spring and end stops, gripped at its
    /// handle: a door, a lever.
    Hinge(HingeSpec),
}

impl EnvSpec {
    /// Whether the tool holds this environment's handle (a bilateral grip,
    /// not a unilateral contact).
    pub fn is_gripped(&self) -> bool {
        matches!(
            self,
            EnvSpec::Crank(_) | EnvSpec::Slider(_) | EnvSpec::Hinge(_)
        )
    }
}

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
    /// Load-independent thread friction torque [N·m] (a prevailing torque; default 0).
    pub thread_friction: f64,
    /// Thread (flank) friction coefficient μ_t (default 0): the thread's
    /// friction torque grows with the axial load F as μ_t·F·(d₂/2)/cos α
    /// (a power screw's, to first order in the lead).
    pub thread_mu: f64,
    /// The thread's mean (pitch) diameter d₂ \[m\] (M3: 2.675 mm; required
    /// with `thread_mu`, else 0).
    pub mean_diameter: f64,
    /// The thread's flank half-angle α \[rad\] (default 30°, ISO metric).
    pub flank_angle: f64,
    /// The torque the seating stop rises to at full depth [N·m] (default 1 N·m).
    pub seating_torque: f64,
    /// Torque per newton of axial force the bit transmits before it cams out,
    /// |τ| ≤ F_axial·cam_out \[m\] (default: never cams out).
    pub cam_out: Option<Spanned<f64>>,
}

/// The default seating torque of a screw [N·m].
pub const DEFAULT_SEATING_TORQUE: f64 = 1.0;

impl ScrewSpec {
    /// The thread's friction torque at axial load `f_axial` \[N\]: τ₀ + μ_t·|F|·(d₂/2)/cos α.
    pub fn friction_torque(&self, f_axial: f64) -> f64 {
        self.thread_friction
            + self.thread_mu * f_axial.abs() * 0.5 * self.mean_diameter / self.flank_angle.cos()
    }
}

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
        handle_on(self.position, self.axis, self.zero, self.radius, theta)
    }
}

/// A drawer or slider: a body on a prismatic joint of axis a, gripped at its
/// handle h(s) = position + s·a, s ∈ [0, travel] between end stops.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SliderSpec {
    /// The handle at travel 0 (closed) \[m\], world.
    pub position: [f64; 3],
    /// Unit direction of opening.
    pub axis: [f64; 3],
    /// Stroke between the end stops \[m\].
    pub travel: f64,
    /// Travel at the start \[m\] (default 0).
    pub start: f64,
    /// Moving mass \[kg\] (default 1).
    pub mass: f64,
    /// Coulomb friction force of the guide \[N\] (default 0; stiction at the same level).
    pub joint_friction: f64,
    /// Return spring stiffness [N/m] pulling towards travel 0 (default 0).
    pub spring: f64,
    /// Return spring force at travel 0 \[N\] (default 0).
    pub preload: f64,
}

/// A door or lever: a body on a revolute joint of axis a, gripped at its
/// handle at radius r, angle θ from `zero`, between end stops.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HingeSpec {
    /// A point of the hinge axis \[m\], world.
    pub position: [f64; 3],
    /// Unit axis of rotation (the door opens towards +θ, right-handed about it).
    pub axis: [f64; 3],
    /// Handle radius r \[m\].
    pub radius: f64,
    /// Angle at the start \[rad\] (default 0).
    pub angle: f64,
    /// Unit direction of angle 0, perpendicular to the axis (default as a crank's).
    pub zero: [f64; 3],
    /// Moving mass \[kg\] (default 0), its centre at r/2 along the handle's radius.
    pub mass: f64,
    /// Inertia about the axis [kg·m²] (default m·r²/3, a uniform panel; 0.01 without a mass).
    pub inertia: f64,
    /// Coulomb friction torque of the hinge [N·m] (default 0; stiction at the same level).
    pub joint_friction: f64,
    /// Return spring torsional stiffness [N·m/rad] towards angle 0 (default 0).
    pub spring: f64,
    /// Return spring torque at angle 0 [N·m] (default 0).
    pub preload: f64,
    /// End stops: the angle range [min, max] \[rad\] (default none: `null`).
    #[serde(with = "inf_as_null_2")]
    pub stops: [f64; 2],
}

/// A revolute joint's handle: radial direction, point and tangent at angle θ
/// (world), for a pivot, unit axis, unit zero direction and radius.
pub fn handle_on(
    pivot: [f64; 3],
    axis: [f64; 3],
    zero: [f64; 3],
    radius: f64,
    theta: f64,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let axis = Vector3::from(axis);
    let zero = Vector3::from(zero);
    let radial = zero * theta.cos() + axis.cross(&zero) * theta.sin();
    let handle = Vector3::from(pivot) + radial * radius;
    (radial, handle, axis.cross(&radial))
}

impl HingeSpec {
    /// The handle's radial direction, point and tangent at angle θ (world).
    pub fn handle_at(&self, theta: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        handle_on(self.position, self.axis, self.zero, self.radius, theta)
    }

    /// The return spring's torque at angle θ, towards angle 0 [N·m].
    pub fn spring_torque(&self, theta: f64) -> f64 {
        -(self.preload + self.spring * theta)
    }
}

impl SliderSpec {
    /// The return spring's force at travel s, towards travel 0 \[N\].
    pub fn spring_force(&self, s: f64) -> f64 {
        -(self.preload + self.spring * s)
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
