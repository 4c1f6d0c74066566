//! Feasible bias wrenches (section 7.4): per phase, the desired wrench on the
//! force-controlled task coordinates that keeps contact despite the declared
//! uncertainty, respects every limit, and is closest to what the user prefers.
//!
//! # Minimum bias bounds
//!
//! A *unilateral* coordinate is a force-controlled artificial row on forces
//! only that commands a push of fixed sign s (a non-zero constant or ramp
//! end, or a range on one side of zero), along a direction that is not the
//! tangent of a `friction` or `stick` contact (there the force is drag). Along it the commanded force y must satisfy
//! s·y ≥ ε', the precision to which the force loop tracks it; otherwise the
//! force error can reach the setpoint and contact is lost.
//!
//! **Hybrid and sliding phases, (7-43).** With β = α_k·α_m the gain margin of
//! (7-39), α = √(hi/lo) of each declared ratio bound (2 for `within x2`, 3/2
//! for [2/3, 3/2], so β = 3), λ = 2π·`force_bandwidth`, k̂_E, m̂ the estimates,
//! D and η the phase's `disturbance` and `eta`, and |ẋ| the speed along the
//! coordinate:
//!
//!   ε' = (2βk̂/(m̂λ²))·[(β−1)(|F̂_d| + 2λm̂|ẋ|) + β(D + η)] + 2k̂|ẋ|/λ
//!      = a·|F_d| + e₀ + e₁·|ẋ|,
//!   a = 2β(β−1)k̂/(m̂λ²),  e₀ = 2β²k̂(D+η)/(m̂λ²),  e₁ = (4β(β−1) + 2)k̂/λ.
//!
//! With β = 3 these are (7-43)'s 12, 18 and 26. The velocity term −2λm̂ẋ of
//! the computed force F̂ carries (β−1) like the rest of F̂; (7-41) as printed
//! puts β on it, which would give 38 instead of (7-43)'s 26. F̈_d = 0: setpoints
//! are constant over a phase (a ramp is taken at its final value). Since
//! |F_d| = s·y, the bound is linear: (1 − a)·s·y ≥ e₀ + e₁|ẋ|. It can be met
//! only if a < 1, i.e. λ > √(2β(β−1)k̂/m̂): the force loop must be faster than
//! the contact's own frequency, which is (7-43)'s sensitivity to k̂_E.
//! (7-19) is the computed part F̂ of the sliding law, so hybrid phases are held
//! to the same bound.
//!
//! **Impedance phases, section 7.4.2.** The minimum bias is k_D·β²·k_dmax/λ with
//! β = α_m (k_E's uncertainty is lumped into the disturbance, as the chapter
//! says), λ = 2π·`bandwidth`, k_D the impedance damping along the coordinate,
//! and k_dmax the sliding gain of (7-47) from the balance conditions, with the
//! estimate (7-17) Ḟ_E ≈ −k̂ẋ in the computed term and its error |k−k̂||ẋ| ≤
//! δ_k k̂|ẋ| added to d:
//!
//!   k_dmax = β[(D + η)/m̂ + δ_k k̂|ẋ|/k_D] + (β−1)·k̂|ẋ|/k_D   (ẍ_d = 0),
//!
//! so a = 0, e₀ = k_D β³ (D+η)/(m̂λ), e₁ = β² k̂ (βδ_k + β − 1)/λ.
//!
//! The speed along a coordinate is |g·ν|: ν the commanded motion rows'
//! values (a path counts at its speed in the worst direction) and g the
//! coordinate's direction through the inverse of the stacked motion rows.
//! The screw's `wz` moves the bit along z by p/2π per radian, which is how the
//! driving speed enters its axial bias.
//!
//! # The bias problem
//!
//! Variables y: the right-hand sides of the phase's artificial wrench rows.
//! The wrench (compliance frame) is w = W y + w₀ with W, w₀ from the inverse of
//! the stacked wrench rows (natural rows at their values, friction rows at 0:
//! the drag lies on motion axes, which carry no bias). Minimize
//! Σ (y_k − p_k)² with p_k the preferred value, or 0 (minimum norm), subject to
//! exact values, ranges, the minimum biases, the plant's force limit on
//! ‖(w_f, μ·w_n)‖ (normal force with the Coulomb drag μ|f_n| the motion axes
//! must overcome), its torque limit on ‖w_τ‖, every environment's damage
//! limits (`max_force`, `max_torque`), and the screw's cam-out condition
//! s·f_axial ≥ τ_drive/`cam_out` when the phase drives the screw. Forces and
//! torques are weighted alike (1 N per N·m, a 1 m characteristic length).
//!
//! When no y exists, clarabel's certificate marks the constraints in conflict,
//! a deletion filter reduces them to an irreducible set, and for each one
//! with a number the user controls (a bound, a limit, a speed, the force
//! bandwidth) the fix is the value at which the problem becomes feasible,
//! found by bisection on re-solves.
//!
//! Environments are not attached to phases: every environment's stiffness
//! bound and damage limits apply to every force-controlled phase (the worst
//! one sets the bound), as in TF0503. Frames are taken at their start pose.

use crate::model::text::fmt_num;
use crate::checked::*;
use crate::diagnostic::Diagnostic;
use crate::qp::{self, Block, Cone, Problem, Status};
use crate::rules;
use crate::source::{SourceFile, Span};
use nalgebra::{Matrix3, Matrix6};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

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
    /// Minimum |force| [N] at the commanded speed; `null` when none exists (a ≥ 1).
    #[serde(with = "crate::checked::inf_as_null")]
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
    #[serde(with = "crate::checked::inf_as_null")]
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

/// A phase's bias and the diagnostics it raised.
pub struct TaskBias {
    pub phases: Vec<Bias>,
    pub diagnostics: Vec<Diagnostic>,
}

// ---------------------------------------------------------------------------
// Inputs: every number the problem depends on, so that a fix can change one
// and rebuild.

#[derive(Clone, Debug)]
enum VarSet {
    Exact(f64),
    Range {
        min: f64,
        max: f64,
        prefer: Option<f64>,
    },
}

#[derive(Clone, Debug)]
struct Var {
    set: VarSet,
    text: String,
    span: Span,
    /// Column of W.
    w: [f64; 6],
    /// Fixed push sign, when unilateral (a pure force row).
    sign: Option<f64>,
    /// Unit direction of the row on the twist (force part only).
    direction: [f64; 6],
}

/// A commanded motion: one row, or a path's two rows at the path speed.
#[derive(Clone, Debug)]
struct Motion {
    text: String,
    span: Span,
    /// Twist per unit value, compliance frame (columns of the inverse motion rows).
    columns: Vec<[f64; 6]>,
    speed: f64,
    angular: bool,
}

#[derive(Clone, Debug)]
enum Bound {
    /// (7-43): β, k̂, m̂, D + η.
    Sliding {
        beta: f64,
        k_hat: f64,
        m_hat: f64,
        d: f64,
    },
    /// 7.4.2: β = α_m, k̂, m̂, D + η, δ_k, k_D.
    Impedance {
        beta: f64,
        k_hat: f64,
        m_hat: f64,
        d: f64,
        delta_k: f64,
        k_d: f64,
    },
}

impl Bound {
    /// (a, e₀, e₁) of ε' = a|F| + e₀ + e₁|ẋ| at bandwidth λ.
    fn coefficients(&self, lambda: f64) -> (f64, f64, f64) {
        match *self {
            Bound::Sliding {
                beta,
                k_hat,
                m_hat,
                d,
            } => {
                let r = k_hat / (m_hat * lambda * lambda);
                (
                    2.0 * beta * (beta - 1.0) * r,
                    2.0 * beta * beta * r * d,
                    (4.0 * beta * (beta - 1.0) + 2.0) * k_hat / lambda,
                )
            }
            Bound::Impedance {
                beta,
                k_hat,
                m_hat,
                d,
                delta_k,
                k_d,
            } => (
                0.0,
                k_d * beta.powi(3) * d / (m_hat * lambda),
                beta * beta * k_hat * (beta * delta_k + beta - 1.0) / lambda,
            ),
        }
    }
    fn beta(&self) -> f64 {
        match *self {
            Bound::Sliding { beta, .. } | Bound::Impedance { beta, .. } => beta,
        }
    }
    fn k_hat(&self) -> f64 {
        match *self {
            Bound::Sliding { k_hat, .. } | Bound::Impedance { k_hat, .. } => k_hat,
        }
    }
    fn m_hat(&self) -> f64 {
        match *self {
            Bound::Sliding { m_hat, .. } | Bound::Impedance { m_hat, .. } => m_hat,
        }
    }
}

#[derive(Clone, Debug)]
struct Unilateral {
    var: usize,
    bound: Bound,
    environment: String,
    env_span: Span,
}

#[derive(Clone, Debug)]
struct Damage {
    env: String,
    span_f: Span,
    span_t: Span,
    force: f64,
    torque: f64,
}

#[derive(Clone, Debug)]
struct CamOut {
    env: String,
    span: Span,
    axis: usize,
    sign: f64,
    /// τ_drive / cam_out [N].
    min_axial: f64,
    torque: f64,
    radius: f64,
}

#[derive(Clone, Debug)]
struct Inputs {
    vars: Vec<Var>,
    w0: [f64; 6],
    motions: Vec<Motion>,
    unilateral: Vec<Unilateral>,
    /// λ [rad/s] of the bound; the span of the gain that sets it.
    lambda: f64,
    lambda_key: &'static str,
    lambda_span: Span,
    friction: Option<(f64, usize, String, Span)>,
    force_limit: f64,
    torque_limit: f64,
    limit_span_f: Span,
    limit_span_t: Span,
    damage: Vec<Damage>,
    cam: Vec<CamOut>,
    /// Friction cones: tangential force axes, μ, normal axis, push sign of the normal.
    sticks: Vec<(Vec<usize>, f64, usize, f64, Span)>,
    phase_span: Span,
}

/// A constraint of the built problem: its block and how to describe it.
#[derive(Clone, Debug)]
struct Con {
    kind: Kind,
    block: Block,
    span: Span,
    /// The index this constraint is about (var, unilateral, damage or cam entry).
    index: usize,
}

fn dot6(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6).map(|i| a[i] * b[i]).sum()
}

impl Inputs {
    fn n(&self) -> usize {
        self.vars.len()
    }

    /// |ẋ| along a unit direction at the commanded speeds.
    fn speed_along(&self, direction: &[f64; 6]) -> f64 {
        self.motions
            .iter()
            .map(|m| coupling(m, direction) * m.speed)
            .sum()
    }

    /// The plant/contact force vector u(y) = M y + c: (w_f, μ w_n).
    fn force_vector(&self) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut m: Vec<Vec<f64>> = (0..3)
            .map(|i| self.vars.iter().map(|v| v.w[i]).collect())
            .collect();
        let mut c: Vec<f64> = (0..3).map(|i| self.w0[i]).collect();
        if let Some((mu, normal, ..)) = &self.friction {
            m.push(self.vars.iter().map(|v| mu * v.w[*normal]).collect());
            c.push(mu * self.w0[*normal]);
        }
        (m, c)
    }

    fn torque_vector(&self) -> (Vec<Vec<f64>>, Vec<f64>) {
        (
            (3..6)
                .map(|i| self.vars.iter().map(|v| v.w[i]).collect())
                .collect(),
            (3..6).map(|i| self.w0[i]).collect(),
        )
    }

    fn build(&self) -> (Problem, Vec<Con>, Vec<VelocityRow>) {
        let n = self.n();
        let unit = |k: usize, x: f64| -> Vec<f64> {
            let mut r = vec![0.0; n];
            r[k] = x;
            r
        };
        let mut cons = Vec::new();
        let mut p = vec![vec![0.0; n]; n];
        let mut q = vec![0.0; n];
        for (k, v) in self.vars.iter().enumerate() {
            p[k][k] = 1.0;
            // one row a·y (cone) b about this variable's line
            let single = |kind, cone, a: Vec<f64>, b: f64| Con {
                kind,
                block: Block {
                    cone,
                    a: vec![a],
                    b: vec![b],
                },
                span: v.span,
                index: k,
            };
            match v.set {
                VarSet::Exact(x) => cons.push(single(Kind::Exact, Cone::Zero, unit(k, 1.0), x)),
                VarSet::Range { min, max, prefer } => {
                    q[k] = -prefer.unwrap_or(0.0);
                    cons.push(single(Kind::RangeMin, Cone::Nonneg, unit(k, -1.0), -min));
                    cons.push(single(Kind::RangeMax, Cone::Nonneg, unit(k, 1.0), max));
                }
            }
        }
        let mut velocity_rows = Vec::new();
        for (i, u) in self.unilateral.iter().enumerate() {
            let v = &self.vars[u.var];
            let s = v.sign.unwrap_or(1.0);
            let (a, e0, e1) = u.bound.coefficients(self.lambda);
            let rhs = e0 + e1 * self.speed_along(&v.direction);
            // (1 − a)·s·y ≥ rhs  ⇔  −(1 − a)·s·y ≤ −rhs
            let row = cons.iter().map(|c: &Con| c.block.b.len()).sum();
            if a < 1.0 {
                velocity_rows.push(VelocityRow {
                    row,
                    e0,
                    e1,
                    direction: v.direction,
                });
            }
            // a ≥ 1: no push is robust; the row 0 ≤ −1 makes that an infeasibility
            let (row_a, row_b) = if a < 1.0 {
                (unit(u.var, -(1.0 - a) * s), -rhs)
            } else {
                (vec![0.0; n], -1.0)
            };
            cons.push(Con {
                kind: Kind::MinBias,
                block: Block {
                    cone: Cone::Nonneg,
                    a: vec![row_a],
                    b: vec![row_b],
                },
                span: v.span,
                index: i,
            });
        }
        let soc = |m: &[Vec<f64>], c: &[f64], limit: f64| Block {
            cone: Cone::Soc,
            a: std::iter::once(vec![0.0; n])
                .chain(m.iter().map(|r| r.iter().map(|x| -x).collect()))
                .collect(),
            b: std::iter::once(limit).chain(c.iter().copied()).collect(),
        };
        let depends = |m: &[Vec<f64>], c: &[f64]| {
            m.iter().flatten().any(|x| x.abs() > 1e-12) || c.iter().any(|x| x.abs() > 1e-12)
        };
        let (fm, fc) = self.force_vector();
        let (tm, tc) = self.torque_vector();
        if self.force_limit.is_finite() && depends(&fm, &fc) {
            cons.push(Con {
                kind: Kind::PlantForce,
                block: soc(&fm, &fc, self.force_limit),
                span: self.limit_span_f,
                index: 0,
            });
        }
        if self.torque_limit.is_finite() && depends(&tm, &tc) {
            cons.push(Con {
                kind: Kind::PlantTorque,
                block: soc(&tm, &tc, self.torque_limit),
                span: self.limit_span_t,
                index: 0,
            });
        }
        for (i, d) in self.damage.iter().enumerate() {
            if d.force.is_finite() && depends(&fm, &fc) {
                cons.push(Con {
                    kind: Kind::DamageForce,
                    block: soc(&fm, &fc, d.force),
                    span: d.span_f,
                    index: i,
                });
            }
            if d.torque.is_finite() && depends(&tm, &tc) {
                cons.push(Con {
                    kind: Kind::DamageTorque,
                    block: soc(&tm, &tc, d.torque),
                    span: d.span_t,
                    index: i,
                });
            }
        }
        for (i, c) in self.cam.iter().enumerate() {
            // s·(W y + w₀)[axis] ≥ min_axial
            let row: Vec<f64> = self.vars.iter().map(|v| -c.sign * v.w[c.axis]).collect();
            cons.push(Con {
                kind: Kind::CamOut,
                block: Block {
                    cone: Cone::Nonneg,
                    a: vec![row],
                    b: vec![c.sign * self.w0[c.axis] - c.min_axial],
                },
                span: c.span,
                index: i,
            });
        }
        for (i, (axes, mu, normal, sign, span)) in self.sticks.iter().enumerate() {
            // s = (μ·σ·w_n, w_t…) ∈ SOC, w = W y + w₀
            let mut a = vec![
                self.vars
                    .iter()
                    .map(|v| -mu * sign * v.w[*normal])
                    .collect(),
            ];
            let mut b = vec![mu * sign * self.w0[*normal]];
            for &ax in axes {
                a.push(self.vars.iter().map(|v| -v.w[ax]).collect());
                b.push(self.w0[ax]);
            }
            cons.push(Con {
                kind: Kind::Stick,
                block: Block {
                    cone: Cone::Soc,
                    a,
                    b,
                },
                span: *span,
                index: i,
            });
        }
        let problem = Problem {
            P: p,
            q,
            blocks: cons.iter().map(|c| c.block.clone()).collect(),
        };
        (problem, cons, velocity_rows)
    }

    fn feasible(&self) -> bool {
        let (p, ..) = self.build();
        matches!(qp::solve(&p), Status::Solved { .. })
    }

    fn wrench(&self, y: &[f64]) -> [f64; 6] {
        std::array::from_fn(|i| {
            let w = self.w0[i]
                + self
                    .vars
                    .iter()
                    .zip(y)
                    .map(|(v, y)| v.w[i] * y)
                    .sum::<f64>();
            if w.abs() < 1e-12 { 0.0 } else { w }
        })
    }
}

/// |g·ν| per unit speed of a motion: the worst direction for a path.
fn coupling(m: &Motion, direction: &[f64; 6]) -> f64 {
    m.columns
        .iter()
        .map(|c| dot6(c, direction).powi(2))
        .sum::<f64>()
        .sqrt()
}

// ---------------------------------------------------------------------------
// Building the inputs from a checked phase.

fn gain_margin(u: &Uncertain) -> f64 {
    let [lo, hi] = u.ratio_bounds;
    if lo > 0.0 && hi >= lo {
        (hi / lo).sqrt()
    } else {
        1.0
    }
}

/// The push sign of a force row's setpoint, if fixed.
fn push_sign(s: &Setpoint) -> Option<f64> {
    let sign = |x: f64| (x != 0.0).then_some(x.signum());
    match *s {
        Setpoint::Constant { value } => sign(value),
        Setpoint::Ramp { to, .. } => sign(to),
        Setpoint::Range { min, max, .. } => {
            if min >= 0.0 && max > 0.0 {
                Some(1.0)
            } else if max <= 0.0 && min < 0.0 {
                Some(-1.0)
            } else {
                None
            }
        }
        _ => None,
    }
}

fn frame_rotation(f: &Frame) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| f.rotation[j][i])
}

fn inputs(task: &CheckedTask, p: &Phase) -> Inputs {
    let b = Matrix6::from_fn(|i, j| p.wrench[i].coef[j]);
    let b_inv = b.try_inverse().unwrap_or_else(Matrix6::zeros);
    let mut w0 = [0.0; 6];
    let mut vars = Vec::new();
    let mut friction: Option<(f64, usize, String, Span)> = None;
    for (i, row) in p.wrench.iter().enumerate() {
        let col: [f64; 6] = std::array::from_fn(|k| b_inv[(k, i)]);
        match (&row.origin, &row.setpoint) {
            (_, Setpoint::Friction { mu, normal_axis }) => {
                if friction.as_ref().is_none_or(|(m, ..)| mu > m) {
                    friction = Some((*mu, *normal_axis, row.text.clone(), row.span));
                }
            }
            (Origin::Natural, s) => {
                let x = s.nominal();
                for k in 0..6 {
                    w0[k] += col[k] * x;
                }
            }
            (Origin::Artificial, s) => {
                let set = match *s {
                    Setpoint::Range { min, max, prefer } => VarSet::Range { min, max, prefer },
                    Setpoint::Ramp { to, .. } => VarSet::Exact(to),
                    ref other => VarSet::Exact(other.nominal()),
                };
                let force_part = (row.coef[..3].iter().map(|x| x * x).sum::<f64>()).sqrt();
                let pure_force = row.coef[3..].iter().all(|x| x.abs() < 1e-12) && force_part > 0.0;
                let direction = std::array::from_fn(|k| {
                    if k < 3 && pure_force {
                        row.coef[k] / force_part
                    } else {
                        0.0
                    }
                });
                vars.push(Var {
                    set,
                    text: row.text.clone(),
                    span: row.span,
                    w: col,
                    sign: if pure_force { push_sign(s) } else { None },
                    direction,
                });
            }
        }
    }
    // commanded motions through the inverse of the stacked motion rows
    let m = Matrix6::from_fn(|i, j| p.motion[i].coef[j]);
    let m_inv = m.try_inverse().unwrap_or_else(Matrix6::zeros);
    let column = |i: usize| -> [f64; 6] { std::array::from_fn(|k| m_inv[(k, i)]) };
    let mut motions: Vec<Motion> = Vec::new();
    let mut path_motion: Vec<Option<usize>> = vec![None; p.paths.len()];
    for (i, row) in p.motion.iter().enumerate() {
        if row.origin != Origin::Artificial {
            continue;
        }
        let angular = row.coef[..3].iter().all(|x| x.abs() < 1e-12);
        match row.setpoint {
            Setpoint::Path { path, .. } => match path_motion.get(path).copied().flatten() {
                Some(j) => motions[j].columns.push(column(i)),
                None => {
                    if let Some(slot) = path_motion.get_mut(path) {
                        *slot = Some(motions.len());
                    }
                    motions.push(Motion {
                        text: row.text.clone(),
                        span: row.span,
                        columns: vec![column(i)],
                        speed: p.paths.get(path).map_or(0.0, |pa| pa.speed),
                        angular: false,
                    });
                }
            },
            ref s => {
                let speed = match *s {
                    Setpoint::Ramp { from, to, .. } => from.abs().max(to.abs()),
                    ref other => other.nominal().abs(),
                };
                motions.push(Motion {
                    text: row.text.clone(),
                    span: row.span,
                    columns: vec![column(i)],
                    speed,
                    angular,
                });
            }
        }
    }
    let g = &p.gains;
    let (lambda, lambda_key) = match p.controller {
        c if c.is_impedance() => (2.0 * PI * g.bandwidth_hz, "bandwidth"),
        _ => (2.0 * PI * g.force_bandwidth_hz, "force_bandwidth"),
    };
    let lambda_span = g.spans.get(lambda_key).copied().unwrap_or(p.span);
    let m_hat = task.plant.mass.estimate;
    let beta_m = gain_margin(&task.plant.mass);
    let d = g.disturbance + g.eta;
    // tangential axes of friction and sticking contacts carry drag, not a push
    let tangential: Vec<usize> = p
        .sticks
        .iter()
        .flat_map(|s| s.axes.iter().copied())
        .chain(p.wrench.iter().filter_map(|r| match r.setpoint {
            Setpoint::Friction { .. } => r.coef[..3].iter().position(|c| c.abs() > 0.5),
            _ => None,
        }))
        .collect();
    for v in vars.iter_mut() {
        if tangential.iter().any(|&ax| v.direction[ax].abs() > 1e-9) {
            v.sign = None;
        }
    }
    let mut unilateral = Vec::new();
    for (k, v) in vars.iter().enumerate() {
        if v.sign.is_none() {
            continue;
        }
        // the environment with the largest bound on this coordinate
        let mut best: Option<(f64, Unilateral)> = None;
        for env in &task.environments {
            let k_hat = env.stiffness.estimate;
            let bound = match p.controller {
                c if c.is_impedance() => {
                    let [lo, hi] = env.stiffness.ratio_bounds;
                    let delta_k = (1.0 / lo - 1.0).max(1.0 - 1.0 / hi).max(0.0);
                    let kd = g.impedance_damping.unwrap_or_else(|| {
                        let w = 2.0 * PI * g.bandwidth_hz;
                        [2.0 * w * m_hat; 6]
                    });
                    let k_d = (0..3).map(|i| v.direction[i].powi(2) * kd[i]).sum();
                    Bound::Impedance {
                        beta: beta_m,
                        k_hat,
                        m_hat,
                        d,
                        delta_k,
                        k_d,
                    }
                }
                _ => Bound::Sliding {
                    beta: gain_margin(&env.stiffness) * beta_m,
                    k_hat,
                    m_hat,
                    d,
                },
            };
            let (a, e0, e1) = bound.coefficients(lambda);
            let score = if a >= 1.0 {
                f64::INFINITY
            } else {
                (e0 + e1) / (1.0 - a)
            };
            if best.as_ref().is_none_or(|(s, _)| score > *s) {
                let env_span = env
                    .params
                    .spans
                    .get("stiffness")
                    .copied()
                    .unwrap_or(env.span);
                best = Some((
                    score,
                    Unilateral {
                        var: k,
                        bound,
                        environment: env.name.clone(),
                        env_span,
                    },
                ));
            }
        }
        if let Some((_, u)) = best {
            unilateral.push(u);
        }
    }
    let mut damage = Vec::new();
    let mut cam = Vec::new();
    let rc = frame_rotation(&task.frames[p.frame]);
    for env in &task.environments {
        let (f, t) = (
            env.params.scalar("max_force"),
            env.params.scalar("max_torque"),
        );
        if f.is_some() || t.is_some() {
            let span = |k: &str| env.params.spans.get(k).copied().unwrap_or(env.span);
            damage.push(Damage {
                env: env.name.clone(),
                span_f: span("max_force"),
                span_t: span("max_torque"),
                force: f.unwrap_or(f64::INFINITY),
                torque: t.unwrap_or(f64::INFINITY),
            });
        }
        if env.kind == EnvKind::Screw
            && let (Some(radius), Some(axis)) =
                (env.params.scalar("cam_out"), env.params.vec3("axis"))
        {
            let torque = env
                .params
                .scalar("seating_torque")
                .unwrap_or(0.0)
                .max(env.params.scalar("thread_friction").unwrap_or(0.0));
            let a = rc.transpose() * nalgebra::Vector3::from(axis);
            let Some(ax) = (0..3).find(|&i| a[i].abs() > 0.999) else {
                continue;
            };
            // the phase drives the screw: a commanded rotation about its axis,
            // and a push along it
            let drives = p
                .motion
                .iter()
                .any(|r| r.origin == Origin::Artificial && r.coef[3 + ax].abs() > 1e-12);
            let push = vars
                .iter()
                .find(|v| v.sign.is_some() && v.direction[ax].abs() > 0.999);
            if let (true, Some(v), true) = (drives, push, torque > 0.0) {
                cam.push(CamOut {
                    env: env.name.clone(),
                    span: env.params.spans.get("cam_out").copied().unwrap_or(env.span),
                    axis: ax,
                    sign: v.sign.unwrap_or(1.0) * v.direction[ax].signum(),
                    min_axial: torque / radius,
                    torque,
                    radius,
                });
            }
        }
    }
    let sticks = p
        .sticks
        .iter()
        .map(|st| {
            let sign = vars
                .iter()
                .find(|v| v.sign.is_some() && v.w[st.normal_axis].abs() > 1e-12)
                .map_or(1.0, |v| {
                    v.sign.unwrap_or(1.0) * v.w[st.normal_axis].signum()
                });
            (st.axes.clone(), st.mu, st.normal_axis, sign, st.span)
        })
        .collect();
    let span = |k: &str| {
        task.plant
            .params
            .spans
            .get(k)
            .copied()
            .unwrap_or(task.plant.span)
    };
    Inputs {
        vars,
        w0,
        motions,
        unilateral,
        lambda,
        lambda_key,
        lambda_span,
        friction,
        force_limit: task.plant.force_limit,
        torque_limit: task.plant.torque_limit,
        limit_span_f: span("limits.force"),
        limit_span_t: span("limits.torque"),
        damage,
        cam,
        sticks,
        phase_span: p.span,
    }
}

// ---------------------------------------------------------------------------
// Solving and reporting.

/// Solve every phase's bias problem; diagnostics for infeasible phases and
/// for approach speeds above the safe entry speed.
pub fn solve(task: &CheckedTask, file: &SourceFile) -> TaskBias {
    let mut diagnostics = Vec::new();
    let all: Vec<Inputs> = task.phases.iter().map(|p| inputs(task, p)).collect();
    let mut uppers = Vec::with_capacity(task.phases.len());
    let mut phases = Vec::with_capacity(task.phases.len());
    for (p, inp) in task.phases.iter().zip(&all) {
        let (bias, diag, upper) = phase_bias(p, inp, file);
        uppers.push(upper);
        diagnostics.extend(diag);
        phases.push(bias);
    }
    entry_speeds(task, &all, &uppers, &mut diagnostics);
    TaskBias {
        phases,
        diagnostics,
    }
}

fn line(file: &SourceFile, span: Span) -> usize {
    file.line_col(span.start).line
}

fn source_text(file: &SourceFile, span: Span) -> String {
    file.text
        .get(span.start..span.end)
        .unwrap_or("")
        .lines()
        .next()
        .unwrap_or("")
        .trim()
        .to_string()
}

/// The phase's bias, its diagnostics, and (when solved) the largest push each
/// unilateral row allows.
fn phase_bias(p: &Phase, inp: &Inputs, file: &SourceFile) -> (Bias, Vec<Diagnostic>, Vec<f64>) {
    let empty = Bias {
        status: BiasStatus::Solved,
        wrench: inp.wrench(&[]),
        coordinates: vec![],
        min_bias: vec![],
        constraints: vec![],
        max_safe_speeds: vec![],
        resolve_every: p.gains.bias_every,
        problem: None,
    };
    if inp.n() == 0 {
        return (empty, vec![], vec![]);
    }
    let (problem, cons, velocity_rows) = inp.build();
    let min_bias = min_bias_report(inp);
    let artifact_problem = BiasProblem {
        qp: problem.clone(),
        velocity_rows,
        W: inp.vars.iter().map(|v| v.w).collect(),
        w0: inp.w0,
    };
    match qp::solve(&problem) {
        Status::Solved { x, .. } => {
            // to 1 nN (1 nN·m): below the solver's accuracy, so that a bias of 12 N
            // reads as 12 and the artifact does not move with solver round-off
            let x: Vec<f64> = x.iter().map(|v| (v * 1e9).round() / 1e9).collect();
            let constraints = cons.iter().map(|c| report(inp, c, &x, file)).collect();
            let upper: Vec<f64> = (0..inp.unilateral.len())
                .map(|i| largest_push(inp, i))
                .collect();
            let bias = Bias {
                status: BiasStatus::Solved,
                wrench: inp.wrench(&x),
                coordinates: inp
                    .vars
                    .iter()
                    .zip(&x)
                    .map(|(v, y)| CoordinateValue {
                        row: v.text.clone(),
                        value: *y,
                        line: line(file, v.span),
                    })
                    .collect(),
                min_bias,
                constraints,
                max_safe_speeds: safe_speeds(inp, &upper),
                resolve_every: p.gains.bias_every,
                problem: Some(artifact_problem),
            };
            (bias, vec![], upper)
        }
        Status::Infeasible { certificate } => {
            let conflict = qp::conflict(&problem, &certificate);
            let d = infeasible(p, inp, &cons, &conflict);
            let constraints = cons
                .iter()
                .map(|c| report(inp, c, &vec![f64::NAN; inp.n()], file))
                .collect();
            (
                Bias {
                    status: BiasStatus::Infeasible,
                    min_bias,
                    constraints,
                    problem: Some(artifact_problem),
                    ..empty
                },
                vec![d],
                vec![],
            )
        }
        Status::Unbounded | Status::Failed(_) => {
            let d = Diagnostic::new(
                rules::BIAS_INFEASIBLE,
                inp.phase_span,
                format!("the bias problem of phase `{}` could not be solved", p.name),
            )
            .help("the solver stopped without an answer; widen a force range or relax a limit, and report the task");
            (
                Bias {
                    status: BiasStatus::Failed,
                    min_bias,
                    problem: Some(artifact_problem),
                    ..empty
                },
                vec![d],
                vec![],
            )
        }
    }
}

fn min_bias_report(inp: &Inputs) -> Vec<MinBias> {
    inp.unilateral
        .iter()
        .map(|u| {
            let v = &inp.vars[u.var];
            let (a, e0, e1) = u.bound.coefficients(inp.lambda);
            let speed = inp.speed_along(&v.direction);
            let value = if a < 1.0 {
                (e0 + e1 * speed) / (1.0 - a)
            } else {
                f64::INFINITY
            };
            MinBias {
                row: v.text.clone(),
                bound: match u.bound {
                    Bound::Sliding { .. } => "7-43".into(),
                    Bound::Impedance { .. } => "7.4.2".into(),
                },
                sign: v.sign.unwrap_or(1.0),
                value,
                speed,
                beta: u.bound.beta(),
                lambda: inp.lambda,
                k_hat: u.bound.k_hat(),
                m_hat: u.bound.m_hat(),
                environment: u.environment.clone(),
                relative: a,
                disturbance_term: e0,
                velocity_coef: e1,
            }
        })
        .collect()
}

/// Axis name of a row's direction, for messages ("fz").
fn var_name(v: &Var) -> String {
    v.text.split([' ', '=']).next().unwrap_or("f").to_string()
}

/// N for a row on forces, N·m for a row on torques only.
fn unit_of(v: &Var) -> &'static str {
    if v.w[..3].iter().all(|x| x.abs() < 1e-12) && v.direction == [0.0; 6] {
        "N·m"
    } else {
        "N"
    }
}

/// The constrained quantity of a constraint at y, and its limit.
fn evaluate(inp: &Inputs, c: &Con, y: &[f64]) -> (f64, f64) {
    let lin = |row: &[f64]| row.iter().zip(y).map(|(a, x)| a * x).sum::<f64>();
    match c.block.cone {
        Cone::Soc if c.kind == Kind::Stick => {
            let norm = (1..c.block.b.len())
                .map(|i| (c.block.b[i] - lin(&c.block.a[i])).powi(2))
                .sum::<f64>()
                .sqrt();
            (norm, c.block.b[0] - lin(&c.block.a[0]))
        }
        Cone::Soc => {
            let norm = (1..c.block.b.len())
                .map(|i| (c.block.b[i] - lin(&c.block.a[i])).powi(2))
                .sum::<f64>()
                .sqrt();
            (norm, c.block.b[0])
        }
        _ => match c.kind {
            Kind::Exact | Kind::RangeMax => (lin(&c.block.a[0]), c.block.b[0]),
            Kind::RangeMin => (-lin(&c.block.a[0]), -c.block.b[0]),
            Kind::MinBias => {
                let u = &inp.unilateral[c.index];
                let s = inp.vars[u.var].sign.unwrap_or(1.0);
                let (a, ..) = u.bound.coefficients(inp.lambda);
                let rhs = -c.block.b[0];
                (
                    s * y[u.var],
                    if a < 1.0 {
                        rhs / (1.0 - a)
                    } else {
                        f64::INFINITY
                    },
                )
            }
            Kind::CamOut => {
                let cam = &inp.cam[c.index];
                (
                    -lin(&c.block.a[0]) + cam.sign * inp.w0[cam.axis],
                    cam.min_axial,
                )
            }
            _ => (lin(&c.block.a[0]), c.block.b[0]),
        },
    }
}

fn describe(inp: &Inputs, c: &Con) -> String {
    let n = |x: f64| fmt_num(x);
    match c.kind {
        Kind::Exact | Kind::RangeMin | Kind::RangeMax => {
            let v = &inp.vars[c.index];
            let (what, x) = match c.kind {
                Kind::Exact => ("exactly", c.block.b[0]),
                Kind::RangeMin => ("at least", -c.block.b[0]),
                _ => ("at most", c.block.b[0]),
            };
            format!("`{}` is {what} {} {}", var_name(v), n(x), unit_of(v))
        }
        Kind::MinBias => {
            let u = &inp.unilateral[c.index];
            let v = &inp.vars[u.var];
            let (a, e0, e1) = u.bound.coefficients(inp.lambda);
            let speed = inp.speed_along(&v.direction);
            let eq = match u.bound {
                Bound::Sliding { .. } => "(7-43)",
                Bound::Impedance { .. } => "(section 7.4.2)",
            };
            if a >= 1.0 {
                format!(
                    "the minimum bias for `{}` {eq} does not exist: its relative term 2β(β−1)k̂/(m̂λ²) = {} ≥ 1",
                    var_name(v),
                    n(a)
                )
            } else {
                format!(
                    "the minimum bias for `{}` is {} N {eq}: ({} N + {} N·s/m × {} m/s) / (1 − {})",
                    var_name(v),
                    n((e0 + e1 * speed) / (1.0 - a)),
                    n(e0),
                    n(e1),
                    n(speed),
                    n(a)
                )
            }
        }
        Kind::PlantForce => match &inp.friction {
            Some((mu, ..)) => format!(
                "the plant's force limit {} N bounds the contact force with its friction drag {}·|f_n|",
                n(inp.force_limit),
                n(*mu)
            ),
            None => format!("the plant's force limit is {} N", n(inp.force_limit)),
        },
        Kind::PlantTorque => format!("the plant's torque limit is {} N·m", n(inp.torque_limit)),
        Kind::DamageForce => {
            let d = &inp.damage[c.index];
            format!(
                "`{}` tolerates at most {} N of contact force",
                d.env,
                n(d.force)
            )
        }
        Kind::DamageTorque => {
            let d = &inp.damage[c.index];
            format!(
                "`{}` tolerates at most {} N·m of contact torque",
                d.env,
                n(d.torque)
            )
        }
        Kind::Stick => {
            let (axes, mu, normal, ..) = &inp.sticks[c.index];
            let names: Vec<&str> = axes.iter().map(|a| ["fx", "fy", "fz"][*a]).collect();
            format!(
                "the contact must not slip: |({})| ≤ {}·|{}|",
                names.join(", "),
                n(*mu),
                ["fx", "fy", "fz"][*normal]
            )
        }
        Kind::CamOut => {
            let cam = &inp.cam[c.index];
            format!(
                "the bit cams out of `{}` unless the axial force is at least {} N ({} N·m / {} m)",
                cam.env,
                n(cam.min_axial),
                n(cam.torque),
                n(cam.radius)
            )
        }
    }
}

fn report(inp: &Inputs, c: &Con, y: &[f64], file: &SourceFile) -> ConstraintReport {
    let (value, limit) = evaluate(inp, c, y);
    let active = match c.kind {
        Kind::Exact => true,
        _ => (value - limit).abs() <= 1e-5 * limit.abs().max(1.0),
    };
    ConstraintReport {
        kind: c.kind,
        text: describe(inp, c),
        source: source_text(file, c.span),
        line: line(file, c.span),
        value,
        limit,
        active: active && value.is_finite(),
    }
}

// ---------------------------------------------------------------------------
// Fixes: the value of one user-controlled number at which the problem becomes
// feasible, found by bisection on re-solves.

#[derive(Clone, Copy, Debug)]
enum Knob {
    RangeMax(usize),
    RangeMin(usize),
    Exact(usize),
    ForceLimit,
    TorqueLimit,
    DamageForce(usize),
    DamageTorque(usize),
    Speed(usize),
    Bandwidth,
}

impl Knob {
    fn get(self, inp: &Inputs) -> f64 {
        match self {
            Knob::RangeMax(k) => match inp.vars[k].set {
                VarSet::Range { max, .. } => max,
                VarSet::Exact(x) => x,
            },
            Knob::RangeMin(k) => match inp.vars[k].set {
                VarSet::Range { min, .. } => min,
                VarSet::Exact(x) => x,
            },
            Knob::Exact(k) => match inp.vars[k].set {
                VarSet::Exact(x) => x,
                VarSet::Range { min, .. } => min,
            },
            Knob::ForceLimit => inp.force_limit,
            Knob::TorqueLimit => inp.torque_limit,
            Knob::DamageForce(i) => inp.damage[i].force,
            Knob::DamageTorque(i) => inp.damage[i].torque,
            Knob::Speed(i) => inp.motions[i].speed,
            Knob::Bandwidth => inp.lambda / (2.0 * PI),
        }
    }

    fn set(self, inp: &mut Inputs, x: f64) {
        match self {
            Knob::RangeMax(k) => {
                if let VarSet::Range { max, .. } = &mut inp.vars[k].set {
                    *max = x
                }
            }
            Knob::RangeMin(k) => {
                if let VarSet::Range { min, .. } = &mut inp.vars[k].set {
                    *min = x
                }
            }
            Knob::Exact(k) => inp.vars[k].set = VarSet::Exact(x),
            Knob::ForceLimit => inp.force_limit = x,
            Knob::TorqueLimit => inp.torque_limit = x,
            Knob::DamageForce(i) => inp.damage[i].force = x,
            Knob::DamageTorque(i) => inp.damage[i].torque = x,
            Knob::Speed(i) => inp.motions[i].speed = x,
            Knob::Bandwidth => inp.lambda = 2.0 * PI * x,
        }
    }

    /// Does raising the knob help? (Otherwise lowering does.)
    fn raise(self, inp: &Inputs) -> bool {
        match self {
            Knob::RangeMin(_) | Knob::Speed(_) => false,
            // an exact value moves towards the side the unilateral bound wants
            Knob::Exact(k) => inp.vars[k].sign.unwrap_or(1.0) > 0.0,
            _ => true,
        }
    }

    fn text(self, inp: &Inputs, x: f64) -> String {
        let n = |x: f64| fmt_num(x);
        match self {
            Knob::RangeMax(k) => format!(
                "allow `{}` up to at least {} N (`{}`)",
                var_name(&inp.vars[k]),
                n(x),
                inp.vars[k].text
            ),
            Knob::RangeMin(k) => format!(
                "lower the minimum of `{}` to {} N or less",
                var_name(&inp.vars[k]),
                n(x)
            ),
            Knob::Exact(k) => format!("command `{}` = {} N", var_name(&inp.vars[k]), n(x)),
            Knob::ForceLimit => format!(
                "raise the plant's `limits {{ force }}` to at least {} N",
                n(x)
            ),
            Knob::TorqueLimit => {
                format!(
                    "raise the plant's `limits {{ torque }}` to at least {} N*m",
                    n(x)
                )
            }
            Knob::DamageForce(i) => format!(
                "`{}` would need to tolerate `max_force` {} N",
                inp.damage[i].env,
                n(x)
            ),
            Knob::DamageTorque(i) => format!(
                "`{}` would need to tolerate `max_torque` {} N*m",
                inp.damage[i].env,
                n(x)
            ),
            Knob::Speed(i) => {
                let m = &inp.motions[i];
                if m.angular {
                    format!(
                        "slow `{}` to at most {} rad/s ({} rev/s)",
                        m.text,
                        n(x),
                        n(x / (2.0 * PI))
                    )
                } else {
                    format!("slow `{}` to at most {} mm/s", m.text, n(x * 1e3))
                }
            }
            Knob::Bandwidth => format!(
                "raise `{}` to at least {} Hz (and check TF0503 at that bandwidth)",
                inp.lambda_key,
                n(x)
            ),
        }
    }
}

/// The knob value at which `inp` becomes feasible, if one exists.
fn threshold(inp: &Inputs, knob: Knob) -> Option<f64> {
    let cur = knob.get(inp);
    let at = |x: f64| {
        let mut t = inp.clone();
        knob.set(&mut t, x);
        t.feasible()
    };
    let (mut bad, mut good);
    if knob.raise(inp) {
        bad = cur;
        let mut step = cur.abs().max(1.0);
        good = cur + step;
        let mut tries = 0;
        while !at(good) {
            step *= 2.0;
            good = cur + step;
            tries += 1;
            if tries > 40 {
                return None;
            }
        }
    } else {
        bad = cur;
        let floor = match knob {
            Knob::Speed(_) => 0.0,
            _ => cur - 1e6_f64.max(cur.abs() * 1e3),
        };
        if !at(floor) {
            return None;
        }
        good = floor;
    }
    for _ in 0..60 {
        let mid = 0.5 * (bad + good);
        if at(mid) {
            good = mid
        } else {
            bad = mid
        }
        if (good - bad).abs() <= 1e-6 * good.abs().max(1e-9) {
            break;
        }
    }
    Some(if good.abs() < 1e-9 { 0.0 } else { good })
}

fn knobs(inp: &Inputs, c: &Con) -> Vec<Knob> {
    match c.kind {
        Kind::Exact => vec![Knob::Exact(c.index)],
        Kind::RangeMax => vec![Knob::RangeMax(c.index)],
        Kind::RangeMin => vec![Knob::RangeMin(c.index)],
        Kind::PlantForce => vec![Knob::ForceLimit],
        Kind::PlantTorque => vec![Knob::TorqueLimit],
        Kind::DamageForce => vec![Knob::DamageForce(c.index)],
        Kind::DamageTorque => vec![Knob::DamageTorque(c.index)],
        Kind::MinBias => {
            let u = &inp.unilateral[c.index];
            let dir = inp.vars[u.var].direction;
            let mut k: Vec<Knob> = inp
                .motions
                .iter()
                .enumerate()
                .filter(|(_, m)| m.speed > 0.0 && coupling(m, &dir) > 1e-12)
                .map(|(i, _)| Knob::Speed(i))
                .collect();
            k.push(Knob::Bandwidth);
            k
        }
        Kind::CamOut | Kind::Stick => vec![],
    }
}

fn infeasible(p: &Phase, inp: &Inputs, cons: &[Con], conflict: &[usize]) -> Diagnostic {
    // the requirement (a minimum bias, cam-out) first, then what bounds it
    let mut conflict = conflict.to_vec();
    conflict.sort_by_key(|&i| !matches!(cons[i].kind, Kind::MinBias | Kind::CamOut));
    let first = conflict.first().map(|&i| &cons[i]);
    let (span, text) = match first {
        Some(c) => (c.span, describe(inp, c)),
        None => (inp.phase_span, "the constraints conflict".into()),
    };
    let mut d = Diagnostic::new(
        rules::BIAS_INFEASIBLE,
        span,
        if conflict.len() == 1 {
            format!("no bias force keeps contact in phase `{}`", p.name)
        } else {
            format!(
                "no bias wrench is feasible in phase `{}`: {} constraints conflict",
                p.name,
                conflict.len()
            )
        },
    )
    .primary(text);
    let mut fixes = Vec::new();
    for (n, &i) in conflict.iter().enumerate() {
        let c = &cons[i];
        if n > 0 {
            d = d.label(c.span, describe(inp, c));
        }
        if c.kind == Kind::MinBias {
            let u = &inp.unilateral[c.index];
            d = d.label(
                u.env_span,
                format!(
                    "k̂_E = {} N/m of `{}` and m̂ = {} kg enter the bound",
                    fmt_num(u.bound.k_hat()),
                    u.environment,
                    fmt_num(u.bound.m_hat())
                ),
            );
            if inp.lambda_span != inp.phase_span {
                d = d.label(
                    inp.lambda_span,
                    format!("λ = 2π × {} Hz", fmt_num(inp.lambda / (2.0 * PI))),
                );
            }
        }
        if c.kind == Kind::PlantForce
            && let Some((_, _, text, span)) = &inp.friction
        {
            d = d.label(*span, format!("the drag `{text}` adds to the plant's load"));
        }
        for knob in knobs(inp, c) {
            if let Some(x) = threshold(inp, knob) {
                fixes.push(knob.text(inp, x));
            }
        }
    }
    let help = if fixes.is_empty() {
        "relax one of the marked constraints".to_string()
    } else {
        format!(
            "any one of these makes a bias feasible: {}",
            fixes.join("; ")
        )
    };
    d.help(help)
}

/// Largest feasible speed per commanded motion coupled into a unilateral
/// coordinate: ((1 − a)·U − e₀ − e₁·(other motions))/(e₁·coupling), where U is
/// the largest push the other constraints allow (an LP, one per coordinate).
fn safe_speeds(inp: &Inputs, upper: &[f64]) -> Vec<SafeSpeed> {
    inp.motions
        .iter()
        .enumerate()
        .map(|(j, m)| {
            let mut max = f64::INFINITY;
            for (i, u) in inp.unilateral.iter().enumerate() {
                let dir = inp.vars[u.var].direction;
                let c = coupling(m, &dir);
                let (a, e0, e1) = u.bound.coefficients(inp.lambda);
                if c * e1 <= 1e-12 {
                    continue;
                }
                let others: f64 = inp
                    .motions
                    .iter()
                    .enumerate()
                    .filter(|(h, _)| *h != j)
                    .map(|(_, o)| coupling(o, &dir) * o.speed)
                    .sum();
                let v = ((1.0 - a) * upper[i] - e0 - e1 * others) / (e1 * c);
                max = max.min(v.max(0.0));
            }
            SafeSpeed {
                motion: m.text.clone(),
                commanded: m.speed,
                max,
            }
        })
        .collect()
}

/// max s·y_k over the constraints without unilateral i's minimum bias (∞ when unbounded).
fn largest_push(inp: &Inputs, i: usize) -> f64 {
    let u = &inp.unilateral[i];
    let mut t = inp.clone();
    t.unilateral.remove(i);
    let (mut p, ..) = t.build();
    let s = inp.vars[u.var].sign.unwrap_or(1.0);
    p.P = vec![vec![0.0; p.n()]; p.n()];
    p.q = vec![0.0; p.n()];
    p.q[u.var] = -s;
    match qp::solve(&p) {
        Status::Solved { x, .. } => s * x[u.var],
        Status::Unbounded => f64::INFINITY,
        _ => f64::NAN,
    }
}

/// TF0505: a phase entered from another whose commanded motion drives the
/// tool along a unilateral coordinate faster than a feasible bias allows.
fn entry_speeds(
    task: &CheckedTask,
    all: &[Inputs],
    uppers: &[Vec<f64>],
    out: &mut Vec<Diagnostic>,
) {
    for (b, (pb, ib)) in task.phases.iter().zip(all).enumerate() {
        if uppers[b].len() != ib.unilateral.len() || ib.unilateral.is_empty() {
            continue;
        }
        let rb = frame_rotation(&task.frames[pb.frame]);
        for (a, pa) in task.phases.iter().enumerate() {
            if a == b || !pa.transitions.iter().any(|t| t.target == pb.name) {
                continue;
            }
            let ia = &all[a];
            let ra = frame_rotation(&task.frames[pa.frame]);
            // twist of phase a's commands, in phase b's frame
            let to_b = rb.transpose() * ra;
            for (i, u) in ib.unilateral.iter().enumerate() {
                let v = &ib.vars[u.var];
                let dir_b = nalgebra::Vector3::new(v.direction[0], v.direction[1], v.direction[2]);
                let dir_a = to_b.transpose() * dir_b;
                let dir: [f64; 6] = [dir_a[0], dir_a[1], dir_a[2], 0.0, 0.0, 0.0];
                let Some((m, speed)) = ia
                    .motions
                    .iter()
                    .map(|m| (m, coupling(m, &dir) * m.speed))
                    .max_by(|x, y| x.1.total_cmp(&y.1))
                else {
                    continue;
                };
                let total = ia.speed_along(&dir);
                let (rel, e0, e1) = u.bound.coefficients(ib.lambda);
                let upper = uppers[b][i];
                if e1 <= 0.0 || !upper.is_finite() || speed <= 0.0 {
                    continue;
                }
                let need = (e0 + e1 * total) / (1.0 - rel);
                if need <= upper {
                    continue;
                }
                let safe = ((1.0 - rel) * upper - e0) / e1;
                out.push(
                    Diagnostic::new(
                        rules::ENTRY_SPEED,
                        m.span,
                        format!(
                            "phase `{}` enters `{}` at {} mm/s along the direction of `{}`, above the {} mm/s at which contact can be kept",
                            pa.name,
                            pb.name,
                            fmt_num(total * 1e3),
                            var_name(v),
                            fmt_num(safe.max(0.0) * 1e3)
                        ),
                    )
                    .primary(format!("drives {} mm/s into the contact", fmt_num(total * 1e3)))
                    .label(
                        v.span,
                        format!(
                            "at that speed the minimum bias is {} N ({}), but at most {} N is allowed",
                            fmt_num(need),
                            match u.bound {
                                Bound::Sliding { .. } => "7-43",
                                Bound::Impedance { .. } => "7.4.2",
                            },
                            fmt_num(upper)
                        ),
                    )
                    .help(format!(
                        "approach at most {} mm/s along the direction of `{}`, or allow a larger force in `{}`",
                        fmt_num(safe.max(0.0) * 1e3),
                        var_name(v),
                        pb.name
                    )),
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Online use.

/// The bias problem of one phase, built once, re-solved as the speed changes.
pub struct OnlineBias {
    solver: qp::Solver,
    b: Vec<f64>,
    rows: Vec<VelocityRow>,
    w: Vec<[f64; 6]>,
    w0: [f64; 6],
}

impl OnlineBias {
    pub fn new(problem: &BiasProblem) -> Result<OnlineBias, String> {
        Ok(OnlineBias {
            solver: qp::Solver::new(&problem.qp)?,
            b: problem.qp.b(),
            rows: problem.velocity_rows.clone(),
            w: problem.W.clone(),
            w0: problem.w0,
        })
    }

    /// The chosen values of the artificial force rows (in their order) for a
    /// measured compliance-frame twist [v; ω], or `None` when no feasible bias
    /// exists at that speed (keep the previous one).
    pub fn update_values(&mut self, twist: &[f64; 6]) -> Option<Vec<f64>> {
        for r in &self.rows {
            let speed = dot6(&r.direction, twist).abs();
            self.b[r.row] = -(r.e0 + r.e1 * speed);
        }
        self.solver.update_b(&self.b).ok()?;
        match self.solver.solve() {
            Status::Solved { x, .. } => Some(x),
            _ => None,
        }
    }

    /// The bias wrench (compliance frame) for a measured twist; see [`Self::update_values`].
    pub fn update(&mut self, twist: &[f64; 6]) -> Option<[f64; 6]> {
        let x = self.update_values(twist)?;
        Some(std::array::from_fn(|i| {
            self.w0[i] + self.w.iter().zip(&x).map(|(c, y)| c[i] * y).sum::<f64>()
        }))
    }
}
