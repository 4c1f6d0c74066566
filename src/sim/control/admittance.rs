//! Admittance control, as position-controlled robots run force control
//! (UR's and ABB's force modes, ros2_control's `admittance_controller` with
//! zero virtual mass and spring): on each commanded force row the reference
//! moves at a speed proportional to the force error,
//! ẋ_r = K_a (F_E − F_d) (too much push moves the tool back, along the row),
//! and the trajectory loop tracks that reference as it tracks any motion,
//! c = m̂ (K_D (ẋ_r − ẋ) + K_P (x_r − x)), with the contact force left to the
//! loop as a disturbance (no −F_E feedforward, unlike (7-19)). At rest
//! ẋ_r = 0, so F_E = F_d exactly. With a loop stiff against the contact the
//! force follows a first-order lag of rate K_a k_E; the default
//! K_a = 2π·`force_bandwidth` / k̂_E puts that rate at the force bandwidth for
//! the estimated stiffness. Continuous-time the loop is
//! m s³ + m̂K_D s² + (m̂K_P + k + K_a k m̂ K_D) s + K_a k m̂ K_P, stable for a
//! critically damped trajectory loop with m̂ = m at any K_a; the sampled loop
//! is what TF0503 checks ([`crate::kernel::force_loop::admittance_loop_radius`]).
//! A phase's `limits { speed }` bounds the reference's speed (so it cannot
//! wind up ahead of the speed-capped tool). Torque rows take hybrid
//! control's stiff-limit law.

use super::{Command, Coordinates, MotionTick, Tick, stiff_torque};
use crate::model::artifact::CompiledPhase;
use nalgebra::Vector6;

pub(super) struct Admittance {
    /// K_a [m/(N·s)] when given; else 2π·force_bandwidth / k̂ along the row.
    gain: Option<f64>,
    lambda_force: f64,
    kp: f64,
    kd: f64,
    alpha_d: f64,
    /// Per force row: the reference x_r and the position x along the row
    /// since the phase began (trapezoidal), and the last speed.
    x_ref: Vec<f64>,
    x: Vec<f64>,
    last_xdot: Vec<Option<f64>>,
}

impl Admittance {
    pub(super) fn new(p: &CompiledPhase, rows: usize) -> Admittance {
        let g = &p.gains.params;
        let w = 2.0 * std::f64::consts::PI * g.bandwidth_hz;
        Admittance {
            gain: g.admittance,
            lambda_force: 2.0 * std::f64::consts::PI * g.force_bandwidth_hz,
            kp: w * w,
            kd: 2.0 * g.damping * w,
            alpha_d: p.gains.alpha_D,
            x_ref: vec![0.0; rows],
            x: vec![0.0; rows],
            last_xdot: vec![None; rows],
        }
    }

    pub(super) fn command(
        &mut self,
        c: &mut Coordinates,
        motion: &MotionTick,
        tick: &Tick,
        cmd: &mut Command,
    ) {
        let model = tick.model;
        cmd.accel = c.to_frame(&motion.u);
        let mut f = Vector6::zeros();
        let (kp, kd, ad) = (self.kp, self.kd, self.alpha_d);
        let dt = tick.dt;
        // a phase's speed limit bounds the reference's speed itself: a
        // reference that ran on at the unlimited speed would wind up against
        // the capped tool and slam it into the part on contact
        let lim = c.speed_limit[0];
        c.force_rows(tick, cmd, &mut f, |k, row, s| {
            if row.torque {
                return stiff_torque(row, &s, model, ad);
            }
            let (m_hat, k_hat) = model.estimates_along(row.direction);
            let k_a = self.gain.unwrap_or(self.lambda_force / k_hat);
            if let Some(last) = self.last_xdot[k] {
                self.x[k] += 0.5 * (last + s.xdot) * dt;
            }
            self.last_xdot[k] = Some(s.xdot);
            let v_ref = (k_a * s.err).clamp(-lim, lim);
            self.x_ref[k] += v_ref * dt;
            m_hat * (kd * (v_ref - s.xdot) + kp * (self.x_ref[k] - self.x[k]))
        });
        cmd.force = f;
        cmd.wrench = cmd.accel.component_mul(&model.h()) + f;
    }
}
