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
//!   A free-space phase (an approach) meets no contact until its guard
//!   fires: its p is critically damped on the spring K alone, but no more
//!   than [`fzi_free_epsilon`] lets the loop ring when it meets the part at
//!   k_hi: the roots r e^{±iθ} (r² = 0.9 (1 + ε), 2 r cos θ = 1.9) at a
//!   discrete damping ratio −ln r / √(ln² r + θ²) of [`FZI_CONTACT_DAMPING`].
//!   Designed for the contact, a 10 mm/s approach on a 5e5 N/m peg wrist
//!   lags its target by 126× the free design's time constant and misses
//!   its timeout (ur5e_peg).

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

/// The damping ratio a free phase's FZI loop keeps when it meets the part.
pub const FZI_CONTACT_DAMPING: f64 = 0.5;

/// The discrete damping ratio of FZI's step at ε = s p k h²/m: the roots of
/// z² − 1.9 z + 0.9 (1 + ε) (1 at or below [`FZI_CRITICAL`], where they are real).
pub fn fzi_damping(eps: f64) -> f64 {
    let r2 = FZI_DAMPING_FACTOR * (1.0 + eps);
    let disc = 1.9 * 1.9 - 4.0 * r2;
    if disc >= 0.0 {
        return 1.0;
    }
    let r = r2.sqrt();
    let theta = (1.9 / (2.0 * r)).clamp(-1.0, 1.0).acos();
    -r.ln() / (r.ln().powi(2) + theta * theta).sqrt()
}

const FZI_DAMPING_FACTOR: f64 = crate::sim::target::FZI_DAMPING;

/// The ε = s p k h²/m at which FZI's step has damping ratio `zeta` (< 1),
/// by bisection on [1/360, 1/9] (the damping falls monotonically there).
pub fn fzi_free_epsilon(zeta: f64) -> f64 {
    let (mut lo, mut hi) = (FZI_CRITICAL, FZI_LIMIT);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if fzi_damping(mid) > zeta {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// FZI: the `pd_gains` p of an axis whose loop stiffness reaches `k`
/// (error scale `s`, model mass `m`): critically damped at `k`.
pub fn compliance_p(k: f64, s: f64, m: f64) -> f64 {
    let h = crate::sim::target::FZI_PERIOD;
    FZI_CRITICAL * m / (DAMPING_MARGIN * s * k * h * h)
}

/// FZI: the `pd_gains` p of a free phase's axis with spring `k_spring`
/// that may meet a contact of stiffness up to `k_contact`: critically
/// damped on the spring, capped where the contact leaves
/// [`FZI_CONTACT_DAMPING`] (never below the contact's critical p).
pub fn compliance_p_free(k_spring: f64, k_contact: f64, s: f64, m: f64) -> f64 {
    let h = crate::sim::target::FZI_PERIOD;
    let at_contact = compliance_p(k_spring + k_contact, s, m);
    let free = compliance_p(k_spring, s, m);
    let cap = fzi_free_epsilon(FZI_CONTACT_DAMPING) * m / (s * (k_spring + k_contact) * h * h);
    free.min(cap).max(at_contact)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The roots of z² − 1.9 z + 0.9 (1 + ε) from the quadratic formula in
    /// complex numbers, and the damping ratio of the pole z = e^{(−ζ + i√(1−ζ²)) ω T}:
    /// ζ = −ln|z| / |ln z|.
    fn damping_from_roots(eps: f64) -> f64 {
        let c = 0.9 * (1.0 + eps);
        let disc = 1.9 * 1.9 - 4.0 * c;
        if disc >= 0.0 {
            return 1.0;
        }
        let (re, im) = (0.95, (-disc).sqrt() / 2.0);
        let (ln_r, theta) = ((re * re + im * im).sqrt().ln(), im.atan2(re));
        -ln_r / (ln_r * ln_r + theta * theta).sqrt()
    }

    #[test]
    fn fzi_step_is_critically_damped_at_1_over_360_and_undamped_at_1_over_9() {
        // a double root at 0.95: 1.9² = 4·0.9·(1 + ε) at ε = 1/360
        assert_eq!(fzi_damping(FZI_CRITICAL), 1.0);
        assert!((1.9f64 * 1.9 - 3.6 * (1.0 + FZI_CRITICAL)).abs() < 1e-12);
        // |z|² = 0.9 (1 + ε) = 1 at ε = 1/9: on the unit circle
        assert!(fzi_damping(FZI_LIMIT).abs() < 1e-9);
        for eps in [0.003, 0.005, 0.01, 0.05, 0.1] {
            assert!(
                (fzi_damping(eps) - damping_from_roots(eps)).abs() < 1e-12,
                "{eps}"
            );
        }
    }

    #[test]
    fn a_free_phase_meets_the_part_at_the_contact_damping() {
        let eps = fzi_free_epsilon(FZI_CONTACT_DAMPING);
        assert!((damping_from_roots(eps) - FZI_CONTACT_DAMPING).abs() < 1e-9);
        // docs/targets.md's figure: ε ≈ 1/103
        assert!((1.0 / eps - 103.1).abs() < 0.1, "{}", 1.0 / eps);
        assert!(eps > FZI_CRITICAL && eps < FZI_LIMIT);
        // ur5e_peg's approach on z: spring 3948 N/m, the wrist's axial
        // 5e5 N/m in series with the part: critically damped on the spring
        // would ring at ζ < 0.5 on the part, so the cap holds; and it is
        // never below the contact's own critical p
        let (k, kc, m) = (3947.84, 4.969e5, 1.1);
        let p = compliance_p_free(k, kc, 1.0, m);
        let h = crate::sim::target::FZI_PERIOD;
        let at_contact = p * (k + kc) * h * h / m;
        assert!(
            (at_contact - eps).abs() < 1e-12 * eps.max(1.0),
            "{at_contact} {eps}"
        );
        assert!(p > compliance_p(k + kc, 1.0, m));
        assert!(p < compliance_p(k, 1.0, m));
        // with no contact to meet, the free design is the spring's
        assert_eq!(compliance_p_free(k, 0.0, 1.0, m), compliance_p(k, 1.0, m));
    }
}
