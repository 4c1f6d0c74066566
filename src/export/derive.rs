//! The targets' parameters derived from the task, so that each target's own
//! loop ([`crate::sim::target`]) meets the phase's `force_bandwidth` λ and
//! force damping ζ over the declared contact stiffness range
//! [k_lo, k_hi] ([`super::plan::Contact`]) at the target's cycle T. Each
//! derivation is for the 1-DOF force loop in contact (the stiff direction
//! decides stability); the sampled loop with the servo and the delay is
//! then checked by stepping it ([`super::verify::loop_findings`], TF1005).
//!
//! - **UR force mode.** On a compliant axis the modelled law
//!   v ← (1 − d) v + g T (F + W)/M is, per unit time, the mass M/g with
//!   the viscous damping B = (M/g) d/T against the contact spring k:
//!   ω_n = √(g k/M), ζ = d √(M/(g k)) / (2T). The gain scaling puts ω_n at λ
//!   for k̂: g = λ² M / k̂ (within UR's [0, 2]); the damping gives ζ at the
//!   stiff end, where it is least: d = 2 T ζ √(g k_hi / M) (within [0, 1]).
//! - **ros2 admittance.** A force axis has stiffness 0 and the force
//!   reference on `~/wrench_reference` (added to the measured wrench before
//!   the rule), so it settles at F = −W exactly; then D = 2ζ√(M·0) = 0 and
//!   only `joint_damping` c damps it: M ẍ + M c ẋ + k x = W, ω_n = √(k/M),
//!   ζ = (c/2)√(M/k). M = k̂/λ² puts ω_n at λ for k̂, and c = 2 ζ λ √(k_hi/k̂)
//!   gives ζ at the stiff end.
//! - **FZI compliance.** One forward-dynamics step (h = 0.02 s, the 10 %
//!   velocity damping, the model mass m, the loop's stiffness k: the
//!   contact's on a force axis, the spring's plus the contact's on a
//!   translational motion axis) is x ← x + h v, v ← 0.9 (v − h s p k x/m)
//!   (s the `error_scale`): z² − 1.9 z + 0.9 (1 + s p k h²/m) = 0. It is
//!   unstable for s p k h²/m > 1/9 and critically damped (a double root at
//!   z = 0.95) at s p k h²/m = 1/360, which the derived p puts at k_hi.

use super::plan::Contact;

/// The damping the derivations design for, over the task's: the servo's lag
/// and the delay of one cycle take damping from the sampled loop. At 1.3 ζ
/// force_1dof overshoots 0.0 % under each target (the README's table,
/// rebuilt by `tests/targets.rs`); the sampled UR law is more damped than
/// the continuous design, not less (`derived_force_mode_parameters`).
pub const DAMPING_MARGIN: f64 = 1.3;

/// UR force mode: (damping, gain scaling) for a compliant axis.
pub fn force_mode(
    lambda: f64,
    zeta: f64,
    virtual_mass: f64,
    rate_hz: f64,
    c: &Contact,
) -> (f64, f64) {
    let t = 1.0 / rate_hz;
    let g = (lambda * lambda * virtual_mass / c.k_hat).clamp(1e-3, 2.0);
    let d = (2.0 * t * DAMPING_MARGIN * zeta * (g * c.k_hi / virtual_mass).sqrt()).clamp(0.0, 1.0);
    (d, g)
}

/// ros2 admittance: (mass M on a translational force axis, joint damping c).
pub fn admittance(lambda: f64, zeta: f64, c: &Contact) -> (f64, f64) {
    let m = c.k_hat / (lambda * lambda);
    let damping = 2.0 * DAMPING_MARGIN * zeta * lambda * (c.k_hi / c.k_hat).sqrt();
    (m, damping)
}

/// FZI's critically damped loop: s p k h²/m.
pub const FZI_CRITICAL: f64 = 1.0 / 360.0;
/// FZI's stability limit: s p k h²/m.
pub const FZI_LIMIT: f64 = 1.0 / 9.0;

/// FZI: the `pd_gains` p of an axis whose loop stiffness reaches `k`
/// (error scale `s`, model mass `m`): critically damped at `k`.
pub fn compliance_p(k: f64, s: f64, m: f64) -> f64 {
    let h = crate::sim::target::FZI_PERIOD;
    FZI_CRITICAL * m / (DAMPING_MARGIN * s * k * h * h)
}
