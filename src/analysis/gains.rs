//! Phase gains and the discrete-time stability check of the force loop.
//!
//! Trajectory loop: u = ẍ_d + K_D ė + K_P e, F = Ĥ u (Fig. 7-7), with
//! K_P = ω², K_D = 2ζω, ω = 2π·bandwidth (critically damped at ζ = 1).
//! Force loop (7-18), (7-19): α_P = λ², α_D = 2ζ_F λ, λ = 2π·force_bandwidth.
//!
//! Defaults: bandwidth 10 Hz, damping 1, force_bandwidth = bandwidth / 2,
//! force_damping 1; impedance damping ratio 1.

use super::Ctx;
use super::decls::{self, Range, Shape, Spec};
use crate::model::text::fmt_num;
use crate::checked::*;
use crate::diagnostic::Diagnostic;
use crate::rules;
use crate::syntax::ast::{self, PropEntry};
use crate::model::units::Dim;
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

const fn g(key: &'static str, shape: Shape, range: Range, doc: &'static str) -> Spec {
    Spec {
        key,
        shape,
        range,
        required: false,
        uncertain: false,
        doc,
    }
}

pub static GAINS: &[Spec] = &[
    g(
        "bandwidth",
        Shape::Scalar(Dim::FREQUENCY),
        Range::Positive,
        "trajectory loop bandwidth [Hz], typical 5–50 Hz",
    ),
    g(
        "damping",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "trajectory damping ratio ζ (1 = critical)",
    ),
    g(
        "kp",
        Shape::Vector(Dim([0, 0, -2, 0]), 6),
        Range::Positive,
        "explicit K_P per axis [1/s²]",
    ),
    g(
        "kd",
        Shape::Vector(Dim([0, 0, -1, 0]), 6),
        Range::NonNegative,
        "explicit K_D per axis [1/s]",
    ),
    g(
        "force_bandwidth",
        Shape::Scalar(Dim::FREQUENCY),
        Range::Positive,
        "force loop bandwidth λ/2π [Hz] (7-18)",
    ),
    g(
        "force_damping",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "force loop damping ratio",
    ),
    g(
        "stiffness",
        Shape::Vector(Dim::STIFFNESS, 3),
        Range::Positive,
        "impedance K_P, translation [N/m] (7-5)",
    ),
    g(
        "rot_stiffness",
        Shape::Vector(Dim::ROT_STIFFNESS, 3),
        Range::Positive,
        "impedance K_P, rotation [N·m/rad]",
    ),
    g(
        "impedance_damping",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "impedance damping ratio, K_D = 2ζ√(K_P m̂)",
    ),
    g(
        "antisymmetric",
        Shape::Scalar(Dim::STIFFNESS),
        Range::Positive,
        "K_A magnitude against the stall (section 7.2.2.1) [N/m]",
    ),
    g(
        "boundary_layer",
        Shape::Scalar(Dim::FORCE),
        Range::Positive,
        "sliding-mode boundary layer Φ [N] (7-38)",
    ),
    g(
        "disturbance",
        Shape::Scalar(Dim::FORCE),
        Range::NonNegative,
        "disturbance bound D [N] (7-40)",
    ),
    g(
        "bias_every",
        Shape::Scalar(Dim::NONE),
        Range::Positive,
        "re-solve the bias QP online every N control ticks with the measured velocity (7-43)",
    ),
    g(
        "eta",
        Shape::Scalar(Dim::FORCE),
        Range::NonNegative,
        "sliding condition margin η [N] (7-40)",
    ),
];

pub fn controller(ctx: &mut Ctx, ph: &ast::PhaseDecl) -> ControllerKind {
    for (i, c) in ph.controllers.iter().enumerate() {
        if i > 0 {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DUPLICATE,
                    c.span,
                    "a second `controller` in one phase".to_string(),
                )
                .label(ph.controllers[0].span, "first here")
                .help("a phase has one controller"),
            );
        }
    }
    match ph.controllers.first().map(|c| (c, c.name.as_str())) {
        None | Some((_, "hybrid")) => ControllerKind::Hybrid,
        Some((_, "impedance")) => ControllerKind::Impedance,
        Some((_, "sliding")) => ControllerKind::Sliding,
        Some((_, "dynamic_impedance")) => ControllerKind::DynamicImpedance,
        Some((c, other)) => {
            let help = crate::model::text::did_you_mean(
                other,
                ["hybrid", "impedance", "sliding", "dynamic_impedance"],
                || "controllers: hybrid (default), impedance, sliding, dynamic_impedance".into(),
            );
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNRESOLVED,
                    c.span,
                    format!("no controller named `{other}`"),
                )
                .help(help),
            );
            ControllerKind::Hybrid
        }
    }
}

pub fn gains(
    ctx: &mut Ctx,
    ph: &ast::PhaseDecl,
    rate_hz: Option<f64>,
    inertia_hat: [f64; 6],
) -> Gains {
    let empty = ast::Props {
        entries: vec![],
        span: ph.name.span,
    };
    for extra in ph.gains.iter().skip(1) {
        ctx.diags.push(
            Diagnostic::new(
                rules::DUPLICATE,
                extra.span,
                "a second `gains` block in one phase".to_string(),
            )
            .label(ph.gains[0].span, "first here")
            .help("put all gains in one block"),
        );
    }
    let props = ph.gains.first().unwrap_or(&empty);
    let c = decls::check(props, GAINS, &[], "gains", props.span, &mut ctx.ev());
    let p = &c.params;
    let span_of = |k: &str| p.spans.get(k).copied().unwrap_or(props.span);
    let bw = p.scalar("bandwidth").unwrap_or(10.0);
    let zeta = p.scalar("damping").unwrap_or(1.0);
    let w = 2.0 * PI * bw;
    let mut kp = [w * w; 6];
    let mut kd = [2.0 * zeta * w; 6];
    if let Some(v) = p.get("kp") {
        kp.copy_from_slice(v);
    }
    if let Some(v) = p.get("kd") {
        kd.copy_from_slice(v);
    }
    if p.get("kp").is_some() != p.get("kd").is_some() {
        let k = if p.get("kp").is_some() { "kp" } else { "kd" };
        ctx.diags.push(
            Diagnostic::new(
                rules::DAMPING,
                span_of(k),
                format!("`{k}` is given alone; the other gain comes from the bandwidth"),
            )
            .help("give both `kp` and `kd`, or neither"),
        );
    }
    if (zeta - 1.0).abs() > 1e-6 {
        ctx.diags.push(
            Diagnostic::new(
                rules::DAMPING,
                span_of("damping"),
                format!(
                    "trajectory gains are not critically damped: ζ = {}",
                    fmt_num(zeta)
                ),
            )
            .help("use `damping 1` (K_D² = 4 K_P) unless the overshoot or slowness is intended"),
        );
    } else if let Some(i) =
        (0..6).find(|i| (kd[*i] * kd[*i] - 4.0 * kp[*i]).abs() > 1e-6 * 4.0 * kp[*i])
        && p.get("kp").is_some()
        && p.get("kd").is_some()
    {
        {
            ctx.diags.push(
                Diagnostic::new(rules::DAMPING, span_of("kd"), format!(
                    "trajectory gains are not critically damped on axis {}: K_D = {} but 2√K_P = {}",
                    crate::model::axis::AXES[i],
                    fmt_num(kd[i]),
                    fmt_num(2.0 * kp[i].sqrt())
                ))
                .help("set K_D = 2√K_P for each axis, or give `bandwidth` and `damping 1`"),
            );
        }
    }
    let fbw = p.scalar("force_bandwidth").unwrap_or(bw / 2.0);
    let fz = p.scalar("force_damping").unwrap_or(1.0);
    let lam = 2.0 * PI * fbw;
    if let Some(rate) = rate_hz {
        for (key, value) in [("bandwidth", bw), ("force_bandwidth", fbw)] {
            let explicit = p.scalar(key).is_some();
            if value > rate / 10.0 && (explicit || key == "bandwidth") {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::BANDWIDTH,
                        span_of(key),
                        format!(
                            "`{key}` {} Hz is above a tenth of the control rate ({} Hz)",
                            fmt_num(value),
                            fmt_num(rate)
                        ),
                    )
                    .help(format!(
                        "use at most {} Hz, or raise the control rate",
                        fmt_num(rate / 10.0)
                    )),
                );
            }
        }
    }
    let imp_zeta = p.scalar("impedance_damping").unwrap_or(1.0);
    // an axis without a declared stiffness gets the trajectory bandwidth: K_P = ω² Ĥ
    let stiff = match (p.get("stiffness"), p.get("rot_stiffness")) {
        (None, None) => None,
        (s, r) => Some(std::array::from_fn(|i| {
            let given = if i < 3 {
                s.map(|v| v[i])
            } else {
                r.map(|v| v[i - 3])
            };
            given.unwrap_or(w * w * inertia_hat[i])
        })),
    };
    // critically damped against the estimated inertia: K_D = 2ζ√(K_P Ĥ)
    let damp = stiff.map(|k: [f64; 6]| {
        std::array::from_fn(|i| 2.0 * imp_zeta * (k[i] * inertia_hat[i]).sqrt())
    });
    Gains {
        bandwidth_hz: bw,
        damping: zeta,
        kp,
        kd,
        force_bandwidth_hz: fbw,
        force_damping: fz,
        alpha_p: lam * lam,
        alpha_d: 2.0 * fz * lam,
        impedance_stiffness: stiff,
        impedance_damping: damp,
        antisymmetric: p.scalar("antisymmetric"),
        boundary_layer: p.scalar("boundary_layer"),
        disturbance: p.scalar("disturbance").unwrap_or(0.0),
        eta: p.scalar("eta").unwrap_or(0.0),
        bias_every: p.scalar("bias_every").map(|n| n.round().max(1.0) as u32),
        spans: p.spans.clone(),
    }
}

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
    let om = (k / m).sqrt();
    let (c, s) = ((om * period).cos(), (om * period).sin());
    let phi = Matrix2::new(c, s / om, -om * s, c);
    let gamma = Vector2::new((1.0 - c) / k, s / (m * om));
    phi + gamma * force_loop_gain(m_hat, k, k_hat, alpha_p, alpha_d)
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

fn spectral_radius(a: &Matrix2<f64>) -> f64 {
    eigen2(a)
        .iter()
        .map(|(re, im)| re.hypot(*im))
        .fold(0.0, f64::max)
}

/// Check the force loop across the declared stiffness and mass bounds.
/// Returns the smallest failing stiffness, its spectral radius, and the
/// largest force bandwidth that is stable across the bounds.
pub fn force_loop_check(
    plant: &Plant,
    env: &Environment,
    gains: &Gains,
    rate_hz: f64,
) -> Option<(f64, f64, f64)> {
    let [k_lo, k_hi] = env.stiffness.true_range();
    let [m_lo, m_hi] = plant.mass.true_range();
    let (m_hat, k_hat) = (plant.mass.estimate, env.stiffness.estimate);
    let period = 1.0 / rate_hz;
    let worst = |ap: f64, ad: f64| -> Option<(f64, f64)> {
        const N: usize = 48;
        for i in 0..=N {
            let k = k_lo * (k_hi / k_lo).powf(i as f64 / N as f64);
            for m in [m_lo, m_hi, plant.mass.value] {
                let r = force_loop_radius(m, m_hat, k, k_hat, ap, ad, period);
                if r.is_nan() || r >= 1.0 {
                    return Some((k, r));
                }
            }
        }
        None
    };
    let (k_fail, r) = worst(gains.alpha_p, gains.alpha_d)?;
    // largest stable bandwidth by bisection on λ at the same damping ratio
    let zeta = gains.force_damping;
    let (mut lo, mut hi) = (0.0, gains.force_bandwidth_hz);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        let lam = 2.0 * PI * mid;
        if worst(lam * lam, 2.0 * zeta * lam).is_some() {
            hi = mid
        } else {
            lo = mid
        }
    }
    Some((k_fail, r, lo))
}

/// TF0503 for a force-controlled phase.
pub fn check_force_loop(
    ctx: &mut Ctx,
    ph: &ast::PhaseDecl,
    plant: &Plant,
    gains: &Gains,
    rate_hz: f64,
) {
    let span = ph.gains.first().and_then(|g| {
        g.entries.iter().find_map(|e| match e {
            PropEntry::Prop(p) if p.key.name == "force_bandwidth" => Some(p.span),
            _ => None,
        })
    });
    for env in &ctx.envs {
        if let Some((k, r, safe)) = force_loop_check(plant, env, gains, rate_hz) {
            let [lo, hi] = env.stiffness.true_range();
            ctx.diags.push(
                Diagnostic::new(rules::FORCE_LOOP_UNSTABLE, span.unwrap_or(ph.name.span), format!(
                    "the force loop of phase `{}` is unstable at {} Hz for k_E = {} N/m (spectral radius {})",
                    ph.name.name,
                    fmt_num(rate_hz),
                    fmt_num(k),
                    fmt_num(r)
                ))
                .label(env.span, format!(
                    "`{}` declares k_E in [{}, {}] N/m around the estimate {} N/m",
                    env.name,
                    fmt_num(lo),
                    fmt_num(hi),
                    fmt_num(env.stiffness.estimate)
                ))
                .help(format!(
                    "lower `force_bandwidth` below {} Hz, raise the control rate, or tighten the stiffness bound",
                    fmt_num(safe)
                )),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
