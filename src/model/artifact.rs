//! The compiled artifact (schema `taskframe/compiled/3`): what the runtime
//! executes and the exporters translate. Per phase: the selection vector σ
//! (1 = motion/trajectory-controlled, 0 = force-controlled), R (Cartesian
//! twist at the frame origin, world axes → task coordinates), Σ_traject =
//! R⁻¹ diag(σ) R on twists and Σ_force = Rᵀ (I − diag(σ)) R⁻ᵀ on wrenches,
//! gain matrices, the bias wrench and resolved transitions. Matrices are
//! row-major `[[f64; 6]; 6]`.

pub use super::bias::*;
pub use super::task::*;
use serde::{Deserialize, Serialize};

pub const SCHEMA: &str = "taskframe/compiled/3";

pub type M6 = [[f64; 6]; 6];

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompiledTask {
    pub schema: String,
    pub task: String,
    pub doc: Option<String>,
    /// The `.task` file this was compiled from.
    pub source: String,
    /// Axis order of every 6-vector and matrix.
    pub axes: [String; 6],
    pub world: World,
    pub plant: Plant,
    pub control: Control,
    pub sensor: Option<Sensor>,
    pub environments: Vec<Environment>,
    pub tools: Vec<Tool>,
    pub frames: Vec<Frame>,
    pub phases: Vec<CompiledPhase>,
    pub expectations: Vec<Expectation>,
}

impl super::document::Versioned for CompiledTask {
    const SCHEMA: &'static str = SCHEMA;
    const WHAT: &'static str = "a compiled artifact";
    fn schema(&self) -> &str {
        &self.schema
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Motion,
    Force,
}

/// One task coordinate: the motion row that defines it and what controls it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Slot {
    pub axis: String,
    pub mode: Mode,
    /// The motion constraint row of this task coordinate (compliance frame).
    pub row: ConstraintRow,
    /// The wrench constraint dual to it: the natural force constraint of a
    /// motion coordinate, the commanded force of a force coordinate.
    pub dual: String,
}

/// Gain matrices of a phase, task space, row-major 6×6.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct CompiledGains {
    /// Trajectory loop u = ẍ_d + K_D ė + K_P e, F = Ĥ u (Fig. 7-7): K_P [1/s²], K_D [1/s].
    pub K_P: M6,
    pub K_D: M6,
    /// Force loop (7-18), (7-19): α_P [1/s²], α_D [1/s].
    pub alpha_P: f64,
    pub alpha_D: f64,
    /// Impedance control (7-5), when the phase declares a stiffness.
    pub impedance: Option<Impedance>,
    /// Sliding-mode force control (7-37)–(7-41) parameters, for `controller sliding`.
    pub sliding: Option<Sliding>,
    /// The gain parameters as written, in SI (bandwidths in Hz).
    pub params: Gains,
}

/// τ = ĝ(q) − Jᵀ[(K_P + K_A) x̃ + K_D x̃'] (7-5), with the antisymmetric K_A of
/// section 7.2.2.1 against the stall at a singularity.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Impedance {
    /// [N/m] on translations, [N·m/rad] on rotations.
    pub K_P: M6,
    /// [N·s/m], [N·m·s/rad].
    pub K_D: M6,
    /// K_A = a (e_x e_yᵀ − e_y e_xᵀ): rotates K_P x̃ about the frame's z axis [N/m].
    pub K_A: Option<M6>,
    /// On an arm, the same stiffness in joint space, (7-3): K_q = Jᵀ K_P J at
    /// each configuration the phase can visit, J the tip's Jacobian in the
    /// world (the two-link arm's for (x, y, θ_z); a URDF arm's geometric one,
    /// rows [v; ω]) and K_P the frame's stiffness there [N·m/rad]. Singular
    /// where J is: the stretched arm has no joint stiffness along itself,
    /// which is the stall of Fig. 7-4.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joint_stiffness: Vec<JointStiffness>,
}

/// K_q of (7-3) at one configuration of an arm.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct JointStiffness {
    /// The joint angles \[rad\].
    pub q: Vec<f64>,
    /// [N·m/rad], n × n, row-major.
    pub K_q: Vec<Vec<f64>>,
}

/// λ = 2π·force_bandwidth [rad/s], Φ \[N\], D \[N\], η \[N\] of (7-37)–(7-40).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sliding {
    pub lambda: f64,
    pub boundary_layer: Option<f64>,
    pub disturbance: f64,
    pub eta: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct CompiledPhase {
    pub name: String,
    pub doc: Option<String>,
    pub frame: FrameId,
    pub controller: ControllerKind,
    pub modes: [Mode; 6],
    pub sigma: [u8; 6],
    pub R: M6,
    pub R_inv: M6,
    pub sigma_traject: M6,
    pub sigma_force: M6,
    /// Task coordinates in axis order: slot i is the motion row R's row i acts on.
    pub slots: Vec<Slot>,
    /// The six wrench rows (natural, then artificial), compliance frame.
    pub wrench_rows: Vec<ConstraintRow>,
    /// Inverse of the stacked wrench rows: w_d = wrench_rows_inv · b(t).
    pub wrench_rows_inv: M6,
    /// Desired wrench at nominal setpoints (preferred values, ramp ends), compliance frame [N, N·m].
    pub setpoint_wrench: [f64; 6],
    pub paths: Vec<Path>,
    pub gains: CompiledGains,
    pub transitions: Vec<Transition>,
    pub timeout: Option<Timeout>,
    pub aborts: Vec<Transition>,
    /// The bias wrench the force loop regulates to, chosen by the bias QP (section 7.4).
    pub bias: Bias,
    /// Speed limits on the force rows, deviation limits on the motion coordinates.
    #[serde(default, skip_serializing_if = "PhaseLimits::is_none")]
    pub limits: PhaseLimits,
}
