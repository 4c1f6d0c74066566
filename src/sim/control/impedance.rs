//! Impedance control (7-5): F = −(K_P + K_A) x̃ − K_D x̃', x̃ = x − x_d with
//! x_d moving with the commanded motion, and the commanded forces fed forward
//! (−F_d), so that the equilibrium against a stiff environment is (7-12). On
//! an arm the force is applied as τ = Jᵀ F + ĝ(q) and nothing else (no
//! inertial or Coriolis compensation: [`Command::force_only`]). The antisymmetric K_A of section 7.2.2.1 frees
//! the stall at a singularity. A phase without a declared stiffness has no
//! impedance: its motion coordinates follow the trajectory loop.

use super::{Command, Coordinates, MotionTick, Tick, m6};
use crate::model::artifact::CompiledPhase;
use nalgebra::{Matrix6, Vector6};

pub(super) struct Impedance {
    /// K_P + K_A and K_D (7-5), when the phase declares a stiffness.
    gains: Option<(Matrix6<f64>, Matrix6<f64>)>,
}

impl Impedance {
    pub(super) fn new(p: &CompiledPhase) -> Impedance {
        Impedance {
            gains: p.gains.impedance.as_ref().map(|imp| {
                let ka = imp.K_A.as_ref().map_or(Matrix6::zeros(), m6);
                (m6(&imp.K_P) + ka, m6(&imp.K_D))
            }),
        }
    }

    pub(super) fn command(
        &mut self,
        c: &mut Coordinates,
        motion: &MotionTick,
        tick: &Tick,
        cmd: &mut Command,
    ) {
        let mut f = match &self.gains {
            Some((kp, kd)) => {
                cmd.force_only = true;
                let x_err = c.to_frame(&(c.x - motion.x_d));
                let v_err = tick.twist - cmd.desired_twist;
                -(kp * x_err) - kd * v_err
            }
            None => {
                cmd.accel = c.to_frame(&motion.u);
                Vector6::zeros()
            }
        };
        c.force_rows(tick, cmd, &mut f, |_, _, s| -s.fd);
        cmd.force = f;
        cmd.wrench = cmd.accel.component_mul(&tick.model.h()) + f;
    }
}
