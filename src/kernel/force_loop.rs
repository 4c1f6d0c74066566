//! The sampled 1-DOF force loop of (7-13), (7-14) and (7-19) with the
//! derivative estimate (7-17): its exact zero-order-hold discretization at the
//! control rate, and the stability check across the declared stiffness and
//! mass bounds that TF0503 reports; and the same sampled contact under the
//! impedance laws (7-5) and (7-44)–(7-47), whose loop on a stiff part is as
//! fast as the part. The simulator holds its command over the tick without
//! delay, which is this model, so the lint's verdict predicts the run's.

use crate::model::task::{Gains, Uncertain};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// Spectral radius of the sampled 1-DOF force loop: plant m ẍ = F + F_E,
/// F_E = −k x (7-13), (7-14), zero-order hold at period T, exact
/// discretization; control (7-19) with F̃ = F_E − F_d measured and the
/// derivative from (7-17), Ḟ_E ≈ −k̂ ẋ:
///
/// F = −F_E + (m̂/k̂)(α_D·(−k̂ ẋ) + α_P F̃)  ⇒  F = K·[x, ẋ] + const,
/// K = [k − m̂ α_P k / k̂, −m̂ α_D].
///
/// The continuous closed loop is ẍ + (m̂/m) α_D ẋ + (m̂ k)/(m k̂) α_P x = 0:
/// underestimating k_E raises the effective bandwidth (section 7.3.1). No
/// computation delay is modelled: the measurement at tick n drives the output
/// held over [n, n+1).
pub fn force_loop_radius(
    m: f64,
    m_hat: f64,
    k: f64,
    k_hat: f64,
    alpha_p: f64,
    alpha_d: f64,
    period: f64,
) -> f64 {
    spectral_radius(&force_loop_matrix(
        m, m_hat, k, k_hat, alpha_p, alpha_d, period,
    ))
}

/// The sampled closed-loop matrix Φ + Γ K of [`force_loop_radius`], on the state [x, ẋ].
pub fn force_loop_matrix(
    m: f64,
    m_hat: f64,
    k: f64,
    k_hat: f64,
    alpha_p: f64,
    alpha_d: f64,
    period: f64,
) -> Matrix2<f64> {
    sampled_matrix(
        m,
        k,
        period,
        force_loop_gain(m_hat, k, k_hat, alpha_p, alpha_d),
    )
}

/// [`force_loop_matrix`] with the wrench sensor's first-order filter in the
/// loop, on the state [xₙ, ẋₙ, yₙ₋₁], y the filtered force the law reads:
/// yₙ = yₙ₋₁ + α(F_E(xₙ) − yₙ₋₁), α = 1 − e^(−2π f_c T) as the simulator's
/// sensor has it ([`crate::sim`]), and (7-19) on the filtered force,
/// F = −yₙ + (m̂/k̂)(α_D(−k̂ ẋₙ) + α_P(yₙ − F_d)) = c_y yₙ − m̂ α_D ẋₙ + const,
/// c_y = m̂ α_P/k̂ − 1 (the derivative estimate (7-17) reads the unfiltered
/// twist). With α = 1 it is [`force_loop_matrix`] plus an eigenvalue at 0.
#[allow(clippy::too_many_arguments)]
pub fn filtered_force_loop_matrix(
    m: f64,
    m_hat: f64,
    k: f64,
    k_hat: f64,
    alpha_p: f64,
    alpha_d: f64,
    period: f64,
    filter: f64,
) -> nalgebra::Matrix3<f64> {
    let (a, gamma) = zero_order_hold(m, k, period);
    let c_y = m_hat * alpha_p / k_hat - 1.0;
    let c_v = -m_hat * alpha_d;
    // u = c_y (−α k xₙ + (1 − α) yₙ₋₁) + c_v ẋₙ
    let gain = nalgebra::RowVector3::new(-c_y * filter * k, c_v, c_y * (1.0 - filter));
    let mut out = nalgebra::Matrix3::zeros();
    for i in 0..2 {
        for j in 0..2 {
            out[(i, j)] = a[(i, j)];
        }
        for j in 0..3 {
            out[(i, j)] += gamma[i] * gain[j];
        }
    }
    out[(2, 0)] = -filter * k;
    out[(2, 2)] = 1.0 - filter;
    out
}

/// The spectral radius of [`filtered_force_loop_matrix`].
#[allow(clippy::too_many_arguments)]
pub fn filtered_force_loop_radius(
    m: f64,
    m_hat: f64,
    k: f64,
    k_hat: f64,
    alpha_p: f64,
    alpha_d: f64,
    period: f64,
    filter: f64,
) -> f64 {
    if filter >= 1.0 {
        return force_loop_radius(m, m_hat, k, k_hat, alpha_p, alpha_d, period);
    }
    let a = filtered_force_loop_matrix(m, m_hat, k, k_hat, alpha_p, alpha_d, period, filter);
    bounded_radius(a.as_slice(), 3)
}

/// The spectral radius of an n×n matrix (column-major entries), without
/// hanging: nalgebra's `complex_eigenvalues` iterates without bound, and
/// forever on a matrix with a NaN. A non-finite loop is unstable, and a Schur
/// form that does not converge in 10⁴ sweeps (never seen on these small
/// loops) is reported as unbounded rather than hanging lint.
fn bounded_radius(entries: &[f64], n: usize) -> f64 {
    if entries.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    let a = nalgebra::DMatrix::from_column_slice(n, n, entries);
    nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 10_000).map_or(f64::INFINITY, |s| {
        s.complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max)
    })
}

/// The spectral radius of the sampled admittance loop (`controller
/// admittance`, [`crate::sim`]'s law) on one force row against a contact of
/// stiffness k, with the sensor's low-pass filter α (1: none) as the
/// simulator has it: states [x, ẋ, x_r, y] (F_E = −k x, y the filtered
/// force); per period T the filter y' = (1 − α) y + α F_E, the reference
/// x_r' = x_r + T K_a y with v_r = K_a y, and the force
/// u = m̂ (K_D (v_r − ẋ) + K_P (x_r' − x)) held over the period on the plant
/// m ẍ = −k x + u (zero-order hold).
#[allow(clippy::too_many_arguments)]
pub fn admittance_loop_radius(
    m: f64,
    m_hat: f64,
    k: f64,
    k_a: f64,
    kp: f64,
    kd: f64,
    period: f64,
    filter: f64,
) -> f64 {
    let (a, gamma) = zero_order_hold(m, k, period);
    let gv = kd * k_a + kp * period * k_a;
    // u = g · [x, ẋ, x_r, y] (the states before the tick)
    let g = [
        m_hat * (-gv * filter * k - kp),
        -m_hat * kd,
        m_hat * kp,
        m_hat * gv * (1.0 - filter),
    ];
    let mut out = nalgebra::Matrix4::zeros();
    for i in 0..2 {
        for j in 0..2 {
            out[(i, j)] = a[(i, j)];
        }
        for (j, gj) in g.iter().enumerate() {
            out[(i, j)] += gamma[i] * gj;
        }
    }
    out[(2, 0)] = -period * k_a * filter * k;
    out[(2, 2)] = 1.0;
    out[(2, 3)] = period * k_a * (1.0 - filter);
    out[(3, 0)] = -filter * k;
    out[(3, 3)] = 1.0 - filter;
    bounded_radius(out.as_slice(), 4)
}

/// The peak of a force step in the sampled loop of
/// [`filtered_force_loop_matrix`], as a fraction of the step: from contact
/// at zero force (the filter reading zero) to F_d, the largest
/// (F_E − F_d)/F_d over `steps` periods (0 for a response that never passes
/// F_d). In error coordinates [x̃, ẋ, ỹ] the recurrence is homogeneous:
/// x̃₀ = F_d/k (F_E = −k x), ỹ₋₁ = −F_d, and F_E − F_d = −k x̃.
#[allow(clippy::too_many_arguments)]
pub fn filtered_step_overshoot(
    m: f64,
    m_hat: f64,
    k: f64,
    k_hat: f64,
    alpha_p: f64,
    alpha_d: f64,
    period: f64,
    filter: f64,
    steps: usize,
) -> f64 {
    let a = filtered_force_loop_matrix(m, m_hat, k, k_hat, alpha_p, alpha_d, period, filter);
    // per unit of F_d
    let mut s = nalgebra::Vector3::new(1.0 / k, 0.0, -1.0);
    let scale = nalgebra::Vector3::new(k, 1.0, 1.0);
    let mut peak: f64 = 0.0;
    for _ in 0..steps {
        s = a * s;
        peak = peak.max(-k * s[0]);
        // settled: nothing left to pass the peak (and no subnormal arithmetic)
        if s.component_mul(&scale).amax() < 1e-9 * (1.0 + peak) {
            break;
        }
    }
    peak
}

/// Whether [`filtered_force_loop_matrix`]'s loop is stable (spectral radius
/// < 1), by Jury's criterion on its characteristic polynomial
/// z³ + a₂z² + a₁z + a₀: p(1) > 0, −p(−1) > 0, |a₀| < 1 and
/// |a₀² − 1| > |a₀a₂ − a₁| (no eigenvalue solve: the sweep of
/// [`force_loop_check`] asks it thousands of times).
#[allow(clippy::too_many_arguments)]
pub fn filtered_force_loop_stable(
    m: f64,
    m_hat: f64,
    k: f64,
    k_hat: f64,
    alpha_p: f64,
    alpha_d: f64,
    period: f64,
    filter: f64,
) -> bool {
    if filter >= 1.0 {
        return force_loop_radius(m, m_hat, k, k_hat, alpha_p, alpha_d, period) < 1.0;
    }
    let a = filtered_force_loop_matrix(m, m_hat, k, k_hat, alpha_p, alpha_d, period, filter);
    let minors = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)] + a[(0, 0)] * a[(2, 2)]
        - a[(0, 2)] * a[(2, 0)]
        + a[(1, 1)] * a[(2, 2)]
        - a[(1, 2)] * a[(2, 1)];
    let (a2, a1, a0) = (-a.trace(), minors, -a.determinant());
    let p = |z: f64| z * z * z + a2 * z * z + a1 * z + a0;
    p(1.0) > 0.0 && -p(-1.0) > 0.0 && a0.abs() < 1.0 && (a0 * a0 - 1.0).abs() > (a0 * a2 - a1).abs()
}

/// The sensor filter's α = 1 − e^(−2π f_c T) at the control period T (1
/// without a filter): the simulator's discretization.
pub fn filter_alpha(filter_hz: Option<f64>, period: f64) -> f64 {
    filter_hz.map_or(1.0, |fc| 1.0 - (-2.0 * PI * fc * period).exp())
}

/// The contact m ẍ = F − k x (k > 0) under a law F = K·[x, ẋ] + const held
/// over each period: Φ + Γ K, Φ and Γ its exact zero-order-hold
/// discretization.
pub fn sampled_matrix(
    m: f64,
    k: f64,
    period: f64,
    gain: nalgebra::RowVector2<f64>,
) -> Matrix2<f64> {
    let (phi, gamma) = zero_order_hold(m, k, period);
    phi + gamma * gain
}

/// The exact zero-order-hold discretization (Φ, Γ) of m ẍ = F − k x over a
/// period T: [x, ẋ]ₙ₊₁ = Φ [x, ẋ]ₙ + Γ Fₙ.
fn zero_order_hold(m: f64, k: f64, period: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let om = (k / m).sqrt();
    let (c, s) = ((om * period).cos(), (om * period).sin());
    (
        Matrix2::new(c, s / om, -om * s, c),
        Vector2::new((1.0 - c) / k, s / (m * om)),
    )
}

/// K of dynamic impedance sliding control in contact ([`crate::sim`]'s
/// (7-44)–(7-47) with the target k_D x̃' + k_P x̃ = F_E − F_d), on one axis
/// at rest in the sliding term (k = 0, the linear λs acting), with the
/// measured F_E = −k x and its derivative estimate Ḟ_E ≈ −k̂ ẋ (7-17):
///
/// F = −F_E + m̂[−(k_P/k_D) ẋ + Ḟ_E/k_D − λ s],  s = ẋ + (k_P/k_D) x − (F_E − F_d)/k_D
///   ⇒ K = [k − m̂λ(k_P + k)/k_D, −m̂((k_P + k̂)/k_D + λ)].
///
/// With exact estimates the continuous loop has its poles at −λ and at
/// −(k_P + k_E)/k_D, the target's own rate: on a stiff part that rate is
/// fast, and the sampled loop follows it only while it is slow against the
/// control rate.
pub fn dynamic_impedance_gain(
    m_hat: f64,
    k: f64,
    k_hat: f64,
    k_p: f64,
    k_d: f64,
    lambda: f64,
) -> nalgebra::RowVector2<f64> {
    nalgebra::RowVector2::new(
        k - m_hat * lambda * (k_p + k) / k_d,
        -m_hat * ((k_p + k_hat) / k_d + lambda),
    )
}

/// K of impedance control (7-5) in contact, F = −K_P x − K_D ẋ about the
/// reference: the programmed spring and damper, no force feedback.
pub fn impedance_gain(k_p: f64, k_d: f64) -> nalgebra::RowVector2<f64> {
    nalgebra::RowVector2::new(-k_p, -k_d)
}

/// The sampled contact loop of an impedance law `gain(m̂, k, k_D)` across
/// the declared stiffness and mass bounds, as [`force_loop_check`] does for
/// (7-19): `None` when stable everywhere, else the smallest failing stiffness,
/// its spectral radius, and the damping k_D nearest the declared one that is
/// stable across the bounds, searched upwards (`upward`: more damping slows
/// the dynamic impedance target) or downwards (less damping for (7-5), whose
/// K_D is a gain on the sampled velocity), within a factor 10⁶; `None` when
/// none is.
pub fn impedance_loop_check(
    mass: &Uncertain,
    stiffness: &Uncertain,
    k_d: f64,
    rate_hz: f64,
    upward: bool,
    gain: impl Fn(f64, f64, f64) -> nalgebra::RowVector2<f64>,
) -> Option<(f64, f64, Option<f64>)> {
    let [k_lo, k_hi] = stiffness.true_range();
    let [m_lo, m_hi] = mass.true_range();
    let m_hat = mass.estimate;
    let period = 1.0 / rate_hz;
    let worst = |kd: f64| -> Option<(f64, f64)> {
        const N: usize = 48;
        for i in 0..=N {
            let k = k_lo * (k_hi / k_lo).powf(i as f64 / N as f64);
            for m in [m_lo, m_hi, mass.value] {
                let r = spectral_radius(&sampled_matrix(m, k, period, gain(m_hat, k, kd)));
                if r.is_nan() || r >= 1.0 {
                    return Some((k, r));
                }
            }
        }
        None
    };
    let (k_fail, r) = worst(k_d)?;
    // the stable k_D nearest the declared one: step by 2 to a stable one, then
    // bisect (geometrically) between it and the last unstable one
    let step = if upward { 2.0 } else { 0.5 };
    let mut stable = k_d;
    while worst(stable).is_some() {
        stable *= step;
        if !(1e-6..=1e6).contains(&(stable / k_d)) {
            return Some((k_fail, r, None));
        }
    }
    let mut unstable = stable / step;
    for _ in 0..40 {
        let mid = (stable * unstable).sqrt();
        if worst(mid).is_some() {
            unstable = mid
        } else {
            stable = mid
        }
    }
    Some((k_fail, r, Some(stable)))
}

/// K with F = K·[x, ẋ] + const for the law (7-19) with (7-17).
pub fn force_loop_gain(
    m_hat: f64,
    k: f64,
    k_hat: f64,
    alpha_p: f64,
    alpha_d: f64,
) -> nalgebra::RowVector2<f64> {
    nalgebra::RowVector2::new(k - m_hat * alpha_p * k / k_hat, -m_hat * alpha_d)
}

/// Eigenvalues of a 2×2 matrix as (re, im) pairs.
pub fn eigen2(a: &Matrix2<f64>) -> [(f64, f64); 2] {
    let (tr, det) = (a.trace(), a.determinant());
    let disc = tr * tr - 4.0 * det;
    if disc >= 0.0 {
        let r = disc.sqrt();
        [((tr + r) / 2.0, 0.0), ((tr - r) / 2.0, 0.0)]
    } else {
        let i = (-disc).sqrt() / 2.0;
        [(tr / 2.0, i), (tr / 2.0, -i)]
    }
}

pub fn spectral_radius(a: &Matrix2<f64>) -> f64 {
    eigen2(a)
        .iter()
        .map(|(re, im)| re.hypot(*im))
        .fold(0.0, f64::max)
}

/// Which declared bound a failing force loop needs: stable at the true
/// mass across the stiffness bound, it is the mass bound that fails; stable
/// at the true stiffness across the mass bound, the stiffness bound; else both.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Blame {
    Stiffness,
    Mass,
    Both,
}

/// What [`force_loop_check`] finds when the loop fails somewhere in the bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopFailure {
    /// The smallest failing stiffness \[N/m\], and the mass it fails with \[kg\].
    pub stiffness: f64,
    pub mass: f64,
    /// Its spectral radius.
    pub radius: f64,
    /// The largest force bandwidth stable across the bounds \[Hz\].
    pub safe_bandwidth: f64,
    pub blame: Blame,
}

/// Check the force loop across the declared stiffness and mass bounds.
pub fn force_loop_check(
    mass: &Uncertain,
    stiffness: &Uncertain,
    gains: &Gains,
    rate_hz: f64,
    filter_hz: Option<f64>,
) -> Option<LoopFailure> {
    let [k_lo, k_hi] = stiffness.true_range();
    let [m_lo, m_hi] = mass.true_range();
    let (m_hat, k_hat) = (mass.estimate, stiffness.estimate);
    let period = 1.0 / rate_hz;
    let filter = filter_alpha(filter_hz, period);
    // the first (k, m) of the sweep where the loop is not stable
    let worst = |ap: f64, ad: f64, ks: &[f64], ms: &[f64]| -> Option<(f64, f64, f64)> {
        for &k in ks {
            for &m in ms {
                if !filtered_force_loop_stable(m, m_hat, k, k_hat, ap, ad, period, filter) {
                    let r = filtered_force_loop_radius(m, m_hat, k, k_hat, ap, ad, period, filter);
                    return Some((k, m, r));
                }
            }
        }
        None
    };
    const N: usize = 48;
    let ks: Vec<f64> = (0..=N)
        .map(|i| k_lo * (k_hi / k_lo).powf(i as f64 / N as f64))
        .collect();
    let ms = [m_lo, m_hi, mass.value];
    let (ap, ad) = (gains.alpha_p, gains.alpha_d);
    let (k_fail, m_fail, r) = worst(ap, ad, &ks, &ms)?;
    let blame = match (
        worst(ap, ad, &ks, &[mass.value]).is_some(),
        worst(ap, ad, &[stiffness.value], &ms).is_some(),
    ) {
        (false, _) => Blame::Mass,
        (true, false) => Blame::Stiffness,
        (true, true) => Blame::Both,
    };
    // largest stable bandwidth by bisection on λ at the same damping ratio
    let zeta = gains.force_damping;
    let (mut lo, mut hi) = (0.0, gains.force_bandwidth_hz);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        let lam = 2.0 * PI * mid;
        if worst(lam * lam, 2.0 * zeta * lam, &ks, &ms).is_some() {
            hi = mid
        } else {
            lo = mid
        }
    }
    Some(LoopFailure {
        stiffness: k_fail,
        mass: m_fail,
        radius: r,
        safe_bandwidth: lo,
        blame,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The admittance loop's radius against its recurrence stepped directly
    /// (the plant's exact zero-order hold written out here): the growth per
    /// step of a long run is the spectral radius, on both sides of 1.
    #[test]
    fn the_admittance_radius_is_the_growth_of_its_recurrence() {
        let (m, period) = (1.0_f64, 1e-3);
        let w = 2.0 * PI * 30.0;
        let (kp, kd) = (w * w, 2.0 * w);
        let cases = [
            (2e5, 0.02, 1.0),
            (1e5, 0.01, 1.0),
            (5e3, 2.0 * PI * 10.0 / 5e3, 1.0),
            (5e4, 0.005, 1.0),
            (1e5, 0.01, filter_alpha(Some(200.0), period)),
            (5e4, 0.005, filter_alpha(Some(50.0), period)),
        ];
        for (k, k_a, alpha) in cases {
            let om: f64 = (k / m).sqrt();
            let (c, s) = ((om * period).cos(), (om * period).sin());
            // x, ẋ, x_r and the filtered force y
            let mut st = [-1e-5_f64, 0.0, 0.0, 0.0];
            let size = |v: &[f64; 4]| {
                (v[0] * v[0] * k + v[1] * v[1] + v[2] * v[2] * k + v[3] * v[3] / k).sqrt()
            };
            let n = 6000;
            let mut log_growth = 0.0;
            for _ in 0..n {
                let before = size(&st).max(1e-300);
                let [x, xd, xr, y] = st;
                let y = (1.0 - alpha) * y + alpha * (-k * x);
                let vr = k_a * y;
                let xr = xr + period * vr;
                let u = m * (kd * (vr - xd) + kp * (xr - x));
                let next = [
                    c * x + s / om * xd + (1.0 - c) / k * u,
                    -om * s * x + c * xd + s / (m * om) * u,
                    xr,
                    y,
                ];
                let after = size(&next).max(1e-300);
                log_growth += (after / before).ln();
                st = next.map(|v| v * 1e-5 / after);
            }
            let growth = (log_growth / f64::from(n)).exp();
            let r = admittance_loop_radius(m, m, k, k_a, kp, kd, period, alpha);
            assert!(
                (growth - r).abs() < 2e-3,
                "k {k}, K_a {k_a}, α {alpha}: growth {growth} vs radius {r}"
            );
        }
    }

    /// Integrate m ẍ = F − k x with RK4 at a fine step, F held over each sample.
    fn simulate(
        m: f64,
        k: f64,
        gain: nalgebra::RowVector2<f64>,
        period: f64,
        samples: usize,
        x0: Vector2<f64>,
    ) -> Vector2<f64> {
        let mut x = x0;
        let sub = 2000;
        let h = period / sub as f64;
        for _ in 0..samples {
            let f = (gain * x)[0];
            let d = |s: Vector2<f64>| Vector2::new(s[1], (f - k * s[0]) / m);
            for _ in 0..sub {
                let k1 = d(x);
                let k2 = d(x + k1 * (h / 2.0));
                let k3 = d(x + k2 * (h / 2.0));
                let k4 = d(x + k3 * h);
                x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
        }
        x
    }

    #[test]
    fn exact_discretization_matches_a_fine_simulation() {
        // stiff contact, ωT ≈ 0.91 at 1 kHz: far from the continuous limit
        let (m, m_hat, k, k_hat, t) = (1.2, 1.0, 1e6, 8e5, 1e-3);
        let lam = 2.0 * PI * 8.0;
        let a = force_loop_matrix(m, m_hat, k, k_hat, lam * lam, 2.0 * lam, t);
        let x0 = Vector2::new(1e-5, 0.0);
        let predicted = a.pow(20) * x0;
        let simulated = simulate(
            m,
            k,
            force_loop_gain(m_hat, k, k_hat, lam * lam, 2.0 * lam),
            t,
            20,
            x0,
        );
        assert!(
            (predicted - simulated).norm() < 1e-9 * x0.norm(),
            "{predicted} vs {simulated}"
        );
    }

    #[test]
    fn near_the_continuous_limit_exact_estimates_put_a_double_pole_at_exp_minus_lambda_t() {
        // (7-18) with α_P = λ², α_D = 2λ: (s + λ)², sampled at e^{−λT}; soft contact so ωT ≪ 1
        let lam = 2.0 * PI * 8.0;
        let t = 1e-4;
        let r = force_loop_radius(1.0, 1.0, 1e3, 1e3, lam * lam, 2.0 * lam, t);
        assert!(
            (r - (-lam * t).exp()).abs() < 2e-3,
            "r = {r}, e^(-λT) = {}",
            (-lam * t).exp()
        );
    }

    #[test]
    fn underestimating_stiffness_raises_the_effective_bandwidth() {
        // k = 4 k̂: F̃'' + α_D F̃' + 4 α_P F̃ = 0 ⇒ ω_n = 2λ, ζ = ½, poles −λ ± j√3 λ;
        // sampled, the eigenvalue angle is √3 λ T (section 7.3.1)
        let lam = 2.0 * PI * 8.0;
        let t = 1e-4;
        let a = force_loop_matrix(1.0, 1.0, 4e3, 1e3, lam * lam, 2.0 * lam, t);
        let [(re, im), _] = eigen2(&a);
        let angle = im.abs().atan2(re);
        assert!(
            (angle - 3f64.sqrt() * lam * t).abs() < 0.02 * 3f64.sqrt() * lam * t,
            "angle {angle}"
        );
        // overestimating (k = k̂/4) slows it: poles −λ ± λ√(3/4)… real, the slow one at −λ(1 − √(3/4))
        let slow = force_loop_radius(1.0, 1.0, 0.25e3, 1e3, lam * lam, 2.0 * lam, t);
        let expected = (-lam * (1.0 - 0.75f64.sqrt()) * t).exp();
        assert!((slow - expected).abs() < 1e-4, "slow {slow} vs {expected}");
    }

    /// Jury's test on the filtered loop agrees with its eigenvalues over a
    /// grid of stiffness, bandwidth and filter (both sides of the boundary).
    #[test]
    fn the_filtered_loops_stability_test_agrees_with_its_eigenvalues() {
        let mut both = [0, 0];
        for k in [1e3, 1e4, 1e5, 1e6, 1e7] {
            for bw in [5.0, 20.0, 60.0, 150.0, 300.0] {
                for fc in [2.0, 8.0, 30.0, 100.0, 400.0] {
                    for ratio in [0.5, 1.0, 2.0] {
                        let lam = 2.0 * PI * bw;
                        let a = filter_alpha(Some(fc), 1e-3);
                        let args = (1.0, 1.0, k * ratio, k, lam * lam, 2.0 * lam, 1e-3, a);
                        let r = filtered_force_loop_radius(
                            args.0, args.1, args.2, args.3, args.4, args.5, args.6, args.7,
                        );
                        let s = filtered_force_loop_stable(
                            args.0, args.1, args.2, args.3, args.4, args.5, args.6, args.7,
                        );
                        if (r - 1.0).abs() > 1e-9 {
                            assert_eq!(
                                s,
                                r < 1.0,
                                "k {k} bw {bw} fc {fc} ratio {ratio}: radius {r}"
                            );
                            both[usize::from(s)] += 1;
                        }
                    }
                }
            }
        }
        assert!(both[0] > 10 && both[1] > 10, "{both:?}");
    }

    /// The filtered loop's recurrence against a direct sampling of the
    /// plant (RK4 within each period) with the sensor's filter and (7-19) on
    /// the filtered force written out, and without a filter equal to the
    /// unfiltered matrix's radius.
    #[test]
    fn the_filtered_loop_is_the_sampled_plant_with_the_filter() {
        let (m, k, t, fd) = (1.0, 1e4, 1e-3, 8.0);
        let lam = 2.0 * PI * 60.0;
        let (ap, ad) = (lam * lam, 2.0 * lam);
        let alpha = filter_alpha(Some(8.0), t);
        // direct: contact at zero force, F_E = −k x measured through the filter
        let (mut x, mut y) = (Vector2::new(0.0, 0.0), 0.0);
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            y += alpha * (-k * x[0] - y);
            let f = -y + (m / k) * (ad * (-k * x[1]) + ap * (y - fd));
            x = simulate(m, k, nalgebra::RowVector2::zeros(), t, 1, x) + {
                // the held F's contribution: Γ F (the free motion is simulate's)
                let om = (k / m).sqrt();
                let (c, s) = ((om * t).cos(), (om * t).sin());
                Vector2::new((1.0 - c) / k, s / (m * om)) * f
            };
            peak = peak.max((-k * x[0] - fd) / fd);
        }
        let model = filtered_step_overshoot(m, m, k, k, ap, ad, t, alpha, 2000);
        assert!((peak - model).abs() < 1e-6, "{peak} vs {model}");
        assert!(model > 0.3, "the 8 Hz filter overshoots: {model}");
        // no filter: (7-18)'s critically damped step does not overshoot
        assert!(filtered_step_overshoot(m, m, k, k, ap, ad, t, 1.0, 2000) < 0.01);
        let r2 = force_loop_radius(m, m, k, k, ap, ad, t);
        let r3 = filtered_force_loop_matrix(m, m, k, k, ap, ad, t, 1.0)
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!((r2 - r3).abs() < 1e-9, "{r2} vs {r3}");
    }

    #[test]
    fn spectral_radius_agrees_with_jury_on_a_stable_and_an_unstable_loop() {
        // Jury for z² − tr z + det: stable iff |det| < 1 and |tr| < 1 + det,
        // a criterion independent of the eigenvalue code
        let jury = |a: &Matrix2<f64>| {
            let (tr, det) = (a.trace(), a.determinant());
            det.abs() < 1.0 && tr.abs() < 1.0 + det
        };
        // the TF0503 fixture: 15 Hz force bandwidth at 200 Hz, k_E a quarter of k̂
        let lam = 2.0 * PI * 15.0;
        let bad = force_loop_matrix(1.0, 1.0, 2.5e5, 1e6, lam * lam, 2.0 * lam, 1.0 / 200.0);
        assert!(!jury(&bad), "Jury: unstable");
        assert!(spectral_radius(&bad) > 1.0);
        // the peg's insert phase at its worst corner: k_E = 2 k̂, m = m̂/(2/3), 8 Hz at 1 kHz
        let lam = 2.0 * PI * 8.0;
        let good = force_loop_matrix(1.5, 1.0, 1.6e6, 8e5, lam * lam, 2.0 * lam, 1e-3);
        assert!(jury(&good), "Jury: stable");
        assert!(spectral_radius(&good) < 1.0);
    }
}
