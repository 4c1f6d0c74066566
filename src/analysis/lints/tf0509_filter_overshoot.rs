//! TF0509 filter-lags-force-loop: the wrench sensor's low-pass filter sits in
//! a force-controlled phase's loop and its lag makes a force step overshoot.
//! (7-19) reads the filtered force (the derivative estimate (7-17) the
//! unfiltered twist); the sampled loop with the filter
//! ([`crate::kernel::force_loop::filtered_step_overshoot`], the simulator's
//! sensor discretization) is stepped from contact at zero force to F_d at the
//! controller's estimates along each force row. Without a filter that step is
//! (7-18)'s critically damped response, which does not overshoot; the rule
//! warns when the filter makes it overshoot by more than [`OVERSHOOT`].
//! An unstable filtered loop is TF0503's.

use super::Cx;
use super::tf0503_force_loop::PhaseMasses;
use crate::diagnostic::Diagnostic;
use crate::kernel::force_loop::{filter_alpha, filtered_step_overshoot};
use crate::model::spec::effective_stiffness;
use crate::model::text::fmt_num;
use crate::rules;

/// The overshoot of a force step, as a fraction of it, above which the rule warns.
pub(crate) const OVERSHOOT: f64 = 0.2;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    let (Some(plant), Some(rate), Some(sensor)) = (
        &r.plant,
        r.control.as_ref().map(|c| c.rate_hz),
        r.sensor.as_ref(),
    ) else {
        return;
    };
    let Some(fc) = sensor.filter_hz else {
        return;
    };
    let period = 1.0 / rate;
    let alpha = filter_alpha(Some(fc), period);
    let steps = (3.0 * rate) as usize;
    for p in &r.phases {
        if p.controller.is_impedance() || !p.rows_ok() || !p.force_controlled() {
            continue;
        }
        let Some(frame) = r.frame_of(p).map(|f| f.rotation) else {
            continue;
        };
        let masses = PhaseMasses::new(r, plant, p);
        let (ap, ad) = (p.gains.alpha_p, p.gains.alpha_d);
        let rows = p.force_directions();
        let mut worst: Option<(f64, String)> = None;
        for d in rows {
            for env in r.contacts_of(p) {
                let k =
                    effective_stiffness(&env.contact.stiffness.value, r.tools.first(), &frame, d);
                for (_, m) in masses.along(d) {
                    let (m_hat, k_hat) = (m.estimate, k.estimate);
                    let filtered = filtered_step_overshoot(
                        m_hat, m_hat, k_hat, k_hat, ap, ad, period, alpha, steps,
                    );
                    let bare = filtered_step_overshoot(
                        m_hat, m_hat, k_hat, k_hat, ap, ad, period, 1.0, steps,
                    );
                    if filtered > OVERSHOOT
                        && bare < 0.5 * OVERSHOOT
                        && worst.as_ref().is_none_or(|w| filtered > w.0)
                    {
                        worst = Some((filtered, env.name.clone()));
                    }
                }
            }
        }
        let Some((over, env)) = worst else {
            continue;
        };
        let span = p.gains.spans.force_bandwidth.unwrap_or(p.ast.name.span);
        out.push(
            Diagnostic::new(
                rules::FILTER_LAGS_FORCE_LOOP,
                span,
                format!(
                    "the sensor's {} Hz filter lags the {} Hz force loop of phase `{}`: a force step on `{env}` overshoots by {} % (without the filter (7-18) does not)",
                    fmt_num(fc),
                    fmt_num(p.gains.force_bandwidth_hz),
                    p.ast.name.name,
                    fmt_num((over * 1e3).round() / 10.0)
                ),
            )
            .label(sensor.span, format!("(7-19) reads the force through this {} Hz low-pass", fmt_num(fc)))
            .help("raise the filter's cut-off well above the force bandwidth (5× or more), or lower `force_bandwidth` towards the filter's"),
        );
    }
}
