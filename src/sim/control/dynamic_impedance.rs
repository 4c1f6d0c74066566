//! Dynamic impedance sliding control, (7-44)–(7-47), per axis i of the
//! compliance frame (axis-aligned task coordinates).
//!
//! Sign: (7-45) as printed, k_D x̃' + k_P x̃ = −F_E, rests at x = (k_P x_d − k_E x_E)/(k_P − k_E)
//! with (7-14), not at (7-12), and its zero dynamics are unstable for k_E > k_P; with F_E
//! the environment's force on the tool (our convention, (7-13)) the target that rests at
//! (7-12) is k_D x̃' + k_P x̃ = F_E − F_d (the commanded force F_d shifting it). So
//! s = x̃' + (k_P/k_D)x̃ − (F_E − F_d)/k_D (7-46), and (7-47) becomes
//!   F = −F_E + m̂[ẍ_d − (k_P/k_D)x̃' + Ḟ_E/k_D − k·sat(s/Φ) − λs],
//! with Ḟ_E ≈ −k̂ẋ (7-17) on translations in contact (out of contact (7-46) is a pure
//! trajectory surface, as section 7.4.2 remarks), k from the balance conditions,
//! k = β[(D + η)/m̂ + δ_k k̂|ẋ|/k_D] + (β − 1)|û| (β = α_m, δ_k the stiffness estimate's
//! largest relative error; see `crate::bias`), Φ = k/λ, λ = 2π·`bandwidth`, and the
//! linear λs so that s → 0 at the available bandwidth even when k = 0. k_P, k_D are the
//! impedance gains, or m̂ K_P and m̂ K_D of the trajectory loop without a `stiffness`.
//! On an arm, m̂ on a translational axis is the effective mass along it,
//! 1/(dᵀΛ̂⁻¹d), as in the force loop. TF0503 checks this loop sampled (its
//! target's rate (k_P + k_E)/k_D on a stiff part can outrun the control rate).

use super::{Command, Coordinates, MotionTick, Tick, m6};
use crate::model::artifact::CompiledPhase;
use nalgebra::{Matrix6, Vector6};

pub(super) struct DynamicImpedance {
    /// k_P, k_D of (7-45), when declared.
    gains: Option<(Matrix6<f64>, Matrix6<f64>)>,
    /// λ = 2π·`bandwidth` [rad/s], D + η \[N\].
    lambda: f64,
    disturbance: f64,
}

impl DynamicImpedance {
    pub(super) fn new(p: &CompiledPhase) -> DynamicImpedance {
        let g = &p.gains;
        DynamicImpedance {
            gains: g.impedance.as_ref().map(|imp| (m6(&imp.K_P), m6(&imp.K_D))),
            lambda: 2.0 * std::f64::consts::PI * g.params.bandwidth_hz,
            disturbance: g.params.disturbance + g.params.eta,
        }
    }

    pub(super) fn command(
        &mut self,
        c: &mut Coordinates,
        motion: &MotionTick,
        tick: &Tick,
        cmd: &mut Command,
    ) {
        let (t, twist, wrench, model) = (tick.t, tick.twist, tick.wrench, tick.model);
        let h = model.h();
        let acc_d = c.commanded(t, 2);
        let mut f_d = Vector6::zeros();
        for row in &c.forces {
            f_d += row.column * row.target.at(t).0;
        }
        cmd.setpoint_wrench = f_d;
        let x_err = c.to_frame(&(c.x - motion.x_d));
        let v_err = twist - cmd.desired_twist;
        let lam = self.lambda;
        let mut f = Vector6::zeros();
        for i in 0..6 {
            let (kp, kd) = match &self.gains {
                Some((kp, kd)) => (kp[(i, i)], kd[(i, i)]),
                None => (c.kp[i] * h[i], c.kd[i] * h[i]),
            };
            if kd <= 0.0 {
                continue;
            }
            let touching = (wrench[i].abs() / 0.5).min(1.0);
            let mut axis = Vector6::zeros();
            axis[i] = 1.0;
            // m̂ along the axis: on an arm its effective mass 1/(dᵀΛ̂⁻¹d)
            let m_hat = if i < 3 { model.mass_along(&axis) } else { h[i] };
            let k_hat = model.k_hat_along(&axis);
            let fe_dot = if i < 3 {
                -touching * k_hat * twist[i]
            } else {
                0.0
            };
            let s = v_err[i] + (kp / kd) * x_err[i] - (wrench[i] - f_d[i]) / kd;
            let u_hat = acc_d[i] - (kp / kd) * v_err[i] + fe_dot / kd;
            let beta = model.beta_m;
            let dk = if i < 3 {
                touching * model.delta_k * k_hat * twist[i].abs() / kd
            } else {
                0.0
            };
            let k = beta * (self.disturbance / m_hat + dk) + (beta - 1.0) * u_hat.abs();
            let phi = (k / lam).max(1e-9);
            let sat = (s / phi).clamp(-1.0, 1.0);
            f[i] = -wrench[i] + m_hat * (u_hat - k * sat - lam * s);
        }
        cmd.force = f;
        cmd.wrench = f;
    }
}
