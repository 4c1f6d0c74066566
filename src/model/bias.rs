//! The bias section of a compiled phase (section 7.4): the bias wrench the
//! QP chose, the minimum biases and constraints behind it, and the QP itself
//! as data, so that the runtime can rebuild the solver and re-solve it online.

use serde::{Deserialize, Serialize};

/// The artifact's `bias` section of one phase.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bias {
    pub status: BiasStatus,
    /// Desired wrench, compliance frame, SI [N ×3, N·m ×3]; zero on motion axes.
    pub wrench: [f64; 6],
    /// The chosen value of each force-controlled row.
    pub coordinates: Vec<CoordinateValue>,
    pub min_bias: Vec<MinBias>,
    pub constraints: Vec<ConstraintReport>,
    /// Per commanded motion, the largest speed at which a feasible bias still exists.
    pub max_safe_speeds: Vec<SafeSpeed>,
    /// Re-solve online every N control ticks with the measured speed (`gains { bias_every N }`).
    pub resolve_every: Option<u32>,
    /// The QP itself, for the runtime's online re-solve; `None` when the phase has no force rows.
    pub problem: Option<BiasProblem>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BiasStatus {
    Solved,
    Infeasible,
    Failed,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CoordinateValue {
    /// The artificial row, as written.
    pub row: String,
    pub value: f64,
    pub line: usize,
}

/// The minimum bias along one unilateral coordinate.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MinBias {
    pub row: String,
    /// The equation: "7-43" (hybrid, sliding) or "7.4.2" (impedance).
    pub bound: String,
    /// +1 when the environment pushes along +axis, −1 along −axis.
    pub sign: f64,
    /// Minimum |force| \[N\] at the commanded speed; `null` when none exists (a ≥ 1).
    #[serde(with = "super::spec::inf_as_null")]
    pub value: f64,
    /// Speed along the coordinate used [m/s].
    pub speed: f64,
    /// Gain margin β, bandwidth λ [rad/s], the estimates used, and the environment.
    pub beta: f64,
    pub lambda: f64,
    pub k_hat: f64,
    pub m_hat: f64,
    pub environment: String,
    /// ε' = relative·|F_d| + disturbance_term + velocity_coef·|ẋ| [—, N, N·s/m].
    pub relative: f64,
    pub disturbance_term: f64,
    pub velocity_coef: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Exact,
    RangeMin,
    RangeMax,
    MinBias,
    PlantForce,
    PlantTorque,
    DamageForce,
    DamageTorque,
    CamOut,
    /// A sticking contact's friction cone ‖f_t‖ ≤ μ·f_n.
    Stick,
    /// An arm joint's torque limit at one configuration the phase visits:
    /// |τᵢ| ≤ τ_max with τ = g(q) − Jᵀ(q)F the torque that holds the bias.
    JointTorque,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ConstraintReport {
    pub kind: Kind,
    /// What the constraint says, with numbers.
    pub text: String,
    /// The task line it comes from (source text and 1-based line).
    pub source: String,
    pub line: usize,
    /// The constrained quantity at the solution and its limit.
    pub value: f64,
    pub limit: f64,
    pub active: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SafeSpeed {
    /// The commanded motion row(s), as written.
    pub motion: String,
    /// Commanded speed [m/s or rad/s].
    pub commanded: f64,
    /// Largest speed keeping a feasible bias; `null` when unlimited.
    #[serde(with = "super::spec::inf_as_null")]
    pub max: f64,
}

/// The QP and what the runtime needs to update it.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct BiasProblem {
    pub qp: Problem,
    /// Rows of b that depend on the measured speed: b = −(e₀ + e₁·|direction · twist|).
    pub velocity_rows: Vec<VelocityRow>,
    /// w = W y + w₀: column k of W (6 values) per variable.
    pub W: Vec<[f64; 6]>,
    pub w0: [f64; 6],
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct VelocityRow {
    /// Index into the stacked b.
    pub row: usize,
    pub e0: f64,
    pub e1: f64,
    /// Unit direction on the compliance-frame twist [v; ω].
    pub direction: [f64; 6],
}

// ---------------------------------------------------------------------------
// The QP as data (clarabel's standard form; see `crate::qp`).

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cone {
    /// a·x = b.
    Zero,
    /// a·x ≤ b.
    Nonneg,
    /// ‖(b − A x)₁…‖ ≤ (b − A x)₀.
    Soc,
}

/// A block of rows of A and b that share one cone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Block {
    pub cone: Cone,
    /// Dense rows of A, each of length n.
    pub a: Vec<Vec<f64>>,
    pub b: Vec<f64>,
}

/// The problem data: P (dense n×n, symmetric), q, and the constraint blocks.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Problem {
    pub P: Vec<Vec<f64>>,
    pub q: Vec<f64>,
    pub blocks: Vec<Block>,
}

impl Problem {
    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// Number of rows of A.
    pub fn m(&self) -> usize {
        self.blocks.iter().map(|b| b.b.len()).sum()
    }

    /// The stacked b vector.
    pub fn b(&self) -> Vec<f64> {
        self.blocks
            .iter()
            .flat_map(|b| b.b.iter().copied())
            .collect()
    }
}
