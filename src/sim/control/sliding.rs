//! Sliding-mode force control ((7-37)–(7-41)) on each commanded force row,
//! with the trajectory loop of hybrid control on the motion coordinates:
//! s = F̃' + 2λF̃ + λ²∫F̃ with F̃' ≈ −k̂ẋ − Ḟ_d,
//! c = −F_E + (m̂/k̂)(−F̈_d + 2λF̃' + λ²F̃ + k·sat(s/Φ)), with
//! k = (k̂/m̂)[(β−1)(|F̂| + 2λm̂|ẋ|) + β(D + η)] (see `crate::bias` for β and the
//! (β−1) on the velocity term), and the boundary layer from the balance
//! condition Φ = k/λ (widened to λ·`boundary_layer`/2 when that is larger).
//! The sign makes ṡ = −(k_E m̂/(m k̂))·k·sat + …, attracted to s = 0 for any
//! positive stiffness and mass ratio.

use super::{Command, Coordinates, MotionTick, Tick, stiff_torque};
use crate::model::artifact::CompiledPhase;
use nalgebra::Vector6;

pub(super) struct Sliding {
    /// λ = 2π·`force_bandwidth` [rad/s], the boundary layer \[N\], D + η \[N\].
    lambda: f64,
    boundary_layer: f64,
    disturbance: f64,
    alpha_d: f64,
    /// ∫F̃ per force row.
    integrals: Vec<f64>,
}

impl Sliding {
    pub(super) fn new(p: &CompiledPhase, rows: usize) -> Sliding {
        let g = &p.gains;
        Sliding {
            lambda: 2.0 * std::f64::consts::PI * g.params.force_bandwidth_hz,
            boundary_layer: g.params.boundary_layer.unwrap_or(1.0),
            disturbance: g.params.disturbance + g.params.eta,
            alpha_d: g.alpha_D,
            integrals: vec![0.0; rows],
        }
    }

    pub(super) fn command(
        &mut self,
        c: &mut Coordinates,
        motion: &MotionTick,
        tick: &Tick,
        cmd: &mut Command,
    ) {
        let (model, dt) = (tick.model, tick.dt);
        cmd.accel = c.to_frame(&motion.u);
        let (lam, layer, dist, ad) = (
            self.lambda,
            self.boundary_layer,
            self.disturbance,
            self.alpha_d,
        );
        let integrals = &mut self.integrals;
        let mut f = Vector6::zeros();
        c.force_rows(tick, cmd, &mut f, |k, row, s| {
            if row.torque {
                return stiff_torque(row, &s, model, ad);
            }
            let (m_hat, k_hat) = model.estimates_along(row.direction);
            integrals[k] += s.err * dt;
            let derr = -k_hat * s.xdot - s.dfd;
            let sv = derr + 2.0 * lam * s.err + lam * lam * integrals[k];
            let psi = 2.0 * lam * derr + lam * lam * s.err;
            let f_hat = -s.measured + (m_hat / k_hat) * psi;
            let beta = model.beta;
            let gain = (k_hat / m_hat)
                * ((beta - 1.0) * (f_hat.abs() + 2.0 * lam * m_hat * s.xdot.abs()) + beta * dist);
            // the balance condition Φ = k/λ (the layer's linear gain k/Φ is the
            // available bandwidth λ, (6-39)–(6-42)); `boundary_layer` [N], the force
            // precision 2Φ/λ of (7-42), can only widen it
            let phi = (0.5 * lam * layer).max(gain / lam).max(1e-9);
            let sat = (sv / phi).clamp(-1.0, 1.0);
            f_hat + (m_hat / k_hat) * gain * sat
        });
        cmd.force = f;
        cmd.wrench = cmd.accel.component_mul(&model.h()) + f;
    }
}
