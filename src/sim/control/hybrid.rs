//! Hybrid control (Fig. 7-7, 7-8): the trajectory loop's acceleration
//! R_task⁻¹(σ∘u) on the motion coordinates (turned into a force by Ĥ, or by
//! (7-34) on an arm), and on each commanded force row a·w = F_d the force law
//! (7-19) with the derivative estimate (7-17), Ḟ_E ≈ −k̂ ẋ:
//! c = −F_E + (m̂/k̂)(α_D·(−k̂ ẋ) + α_P F̃), F̃ = F_E − F_d, applied along the
//! row's column of the inverse wrench rows.

use super::{Command, Coordinates, MotionTick, Tick, stiff_torque};
use crate::model::artifact::CompiledPhase;
use nalgebra::Vector6;

pub(super) struct Hybrid {
    alpha_p: f64,
    alpha_d: f64,
}

impl Hybrid {
    pub(super) fn new(p: &CompiledPhase) -> Hybrid {
        Hybrid {
            alpha_p: p.gains.alpha_P,
            alpha_d: p.gains.alpha_D,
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
        let (ap, ad) = (self.alpha_p, self.alpha_d);
        let mut f = Vector6::zeros();
        c.force_rows(tick, cmd, &mut f, |_, row, s| {
            if row.torque {
                return stiff_torque(row, &s, model, ad);
            }
            let (m_hat, k_hat) = model.estimates_along(row.direction);
            -s.measured + (m_hat / k_hat) * (ad * (-k_hat * s.xdot) + ap * s.err)
        });
        cmd.force = f;
        cmd.wrench = cmd.accel.component_mul(&model.h()) + f;
    }
}
