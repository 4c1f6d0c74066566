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
//! limits (`max_force`, `max_torque`), the screw's cam-out condition
//! s·f_axial ≥ τ_drive/`cam_out` when the phase drives the screw, and on the
//! two-link arm every joint's torque limit |τᵢ| ≤ τ_max,i, τ = g(q) − JᵀF_xy − t_z
//! (the torque that holds the bias), at each configuration the phase can visit. Forces and
//! torques are weighted alike (1 N per N·m, a 1 m characteristic length).
//!
//! When no y exists, clarabel's certificate marks the constraints in conflict,
//! a deletion filter reduces them to an irreducible set, and for each one
//! with a number the user controls (a bound, a limit, a speed, the force
//! bandwidth) the fix is the value at which the problem becomes feasible,
//! found by bisection on re-solves ([`fixes`]). What the QP finds is data
//! ([`Findings`]); the lints TF0504 and TF0505 turn it into diagnostics.
//!
//! Parts: [`inputs`] (the numbers a phase's problem depends on), [`build`]
//! (the QP), [`report`] (the artifact's bias section), [`fixes`] (the values
//! that make an infeasible problem feasible), [`entry`] (the entry speeds of
//! TF0505) and [`online`] (the runtime's re-solve).
//!
//! Environments are not attached to phases: every environment's stiffness
//! bound and damage limits apply to every force-controlled phase (the worst
//! one sets the bound), as in TF0503. Frames are taken at their start pose.

mod build;
mod entry;
mod fixes;
mod inputs;
mod online;
mod report;

pub(crate) use inputs::arm_configurations;
pub use online::OnlineBias;

/// How much of what the bias QPs find is explained. The artifact is the
/// same either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fixes {
    /// Everything, for people (`lint`, `compile`, `run`, the editor): an
    /// infeasible phase's conflict (from clarabel's certificate) and the
    /// value of each knob at which a bias becomes feasible (a bisection of
    /// solves per knob), the entry speeds (TF0505), and the bias rules'
    /// diagnostics.
    Compute,
    /// The artifact only, for a batch, which reads no diagnostic: an
    /// infeasible phase is marked so in its bias section and nothing more
    /// is searched (no certificate, conflict, fixes or entry speeds), and
    /// the bias rules (TF0504, TF0505) report nothing.
    Skip,
}

use crate::model::bias::{Bias, Kind};
use crate::model::task::CheckedTask;
use crate::source::{SourceFile, Span};
use inputs::Inputs;

/// What the bias QPs of a task found beyond the artifact's bias sections:
/// the phases without a feasible bias, those the solver gave up on, and the
/// phases entered faster than contact can be kept.
#[derive(Clone, Debug, Default)]
pub(crate) struct Findings {
    pub(crate) infeasible: Vec<Infeasible>,
    pub(crate) unsolved: Vec<Unsolved>,
    pub(crate) entry_speeds: Vec<EntrySpeed>,
}

/// A phase whose bias problem has no solution.
#[derive(Clone, Debug)]
pub(crate) struct Infeasible {
    pub(crate) phase: String,
    pub(crate) phase_span: Span,
    /// An irreducible set of constraints in conflict, the requirements (a
    /// minimum bias, a cam-out) first.
    pub(crate) conflict: Vec<Conflicting>,
    /// λ/2π \[Hz\] of the bound, and where it was written (when it was).
    pub(crate) bandwidth: (f64, Option<Span>),
    /// The friction drag the motion axes overcome (its row text and span).
    pub(crate) drag: Option<(String, Span)>,
    /// For each number the user controls, the value that makes the problem
    /// feasible, as a phrase ("raise the plant's `limits { force }` to at least 7.124 N").
    pub(crate) fixes: Vec<String>,
}

/// One constraint of a conflict.
#[derive(Clone, Debug)]
pub(crate) struct Conflicting {
    pub(crate) kind: Kind,
    pub(crate) span: Span,
    /// What the constraint says, with its numbers.
    pub(crate) text: String,
    /// For a minimum bias: the environment whose k̂_E sets it.
    pub(crate) min_bias: Option<MinBiasSource>,
}

#[derive(Clone, Debug)]
pub(crate) struct MinBiasSource {
    pub(crate) environment: String,
    pub(crate) stiffness_span: Span,
    pub(crate) k_hat: f64,
    pub(crate) m_hat: f64,
}

/// A phase whose bias problem the solver gave up on.
#[derive(Clone, Debug)]
pub(crate) struct Unsolved {
    pub(crate) phase: String,
    pub(crate) phase_span: Span,
}

/// A phase entered from another whose commanded motion drives the tool along
/// a unilateral coordinate faster than a feasible bias allows.
#[derive(Clone, Debug)]
pub(crate) struct EntrySpeed {
    pub(crate) from: String,
    pub(crate) to: String,
    /// The motion that drives into the contact.
    pub(crate) motion_span: Span,
    /// The speed along the contact's direction [m/s], and the largest at which
    /// contact can be kept.
    pub(crate) speed: f64,
    pub(crate) safe: f64,
    /// The pushing row of the entered phase: its variable, span, the minimum
    /// bias at that speed \[N\], its bound's equation and the largest push allowed \[N\].
    pub(crate) var: String,
    pub(crate) var_span: Span,
    pub(crate) need: f64,
    pub(crate) bound: &'static str,
    pub(crate) upper: f64,
}

/// Every phase's bias section, and what the QPs found.
pub(crate) struct TaskBias {
    pub(crate) phases: Vec<Bias>,
    pub(crate) findings: Findings,
}

/// To 1 nN (1 nN·m), and −0 as 0: below the solver's accuracy (1e-10), so
/// that a bias of 12 N reads as 12 and the artifact (and the online re-solve)
/// moves neither with the solver's round-off, nor with which path solved it
/// (clarabel or the exact one), nor with the sign of a zero it returns.
pub(crate) fn nano(v: f64) -> f64 {
    (v * 1e9).round() / 1e9 + 0.0
}

/// Solve every phase's bias problem.
pub(crate) fn solve(task: &CheckedTask, file: &SourceFile, fixes: Fixes) -> TaskBias {
    let mut findings = Findings::default();
    let all: Vec<Inputs> = task
        .phases
        .iter()
        .map(|p| inputs::inputs(task, p))
        .collect();
    let mut uppers = Vec::with_capacity(task.phases.len());
    let mut phases = Vec::with_capacity(task.phases.len());
    for (p, inp) in task.phases.iter().zip(&all) {
        let (bias, upper) = report::phase_bias(p, inp, file, fixes, &mut findings);
        uppers.push(upper);
        phases.push(bias);
    }
    if fixes == Fixes::Compute {
        findings.entry_speeds = entry::entry_speeds(task, &all, &uppers);
    }
    TaskBias { phases, findings }
}
