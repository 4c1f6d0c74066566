//! TF0503 force-loop-unstable: the force law (7-19) uses the estimate k̂_E;
//! with the true k_E the loop gain scales by k_E/k̂_E (underestimating k_E
//! raises the effective bandwidth, section 7.3.1). The sampled closed loop
//! ([`crate::kernel::force_loop`]) is checked across the declared stiffness
//! and mass bounds, for each force-controlled phase with well-posed rows
//! under a (7-19) law; the message names the stiffness where it fails and a
//! bandwidth that is stable. Predictive: `run` still simulates the task.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::kernel::force_loop::force_loop_check;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    let (Some(plant), Some(rate)) = (&r.plant, r.control.as_ref().map(|c| c.rate_hz)) else {
        return;
    };
    for p in &r.phases {
        if !p.rows_ok() || !p.force_controlled() || p.controller.is_impedance() {
            continue;
        }
        let name = &p.ast.name;
        let span = p.gains.spans.force_bandwidth.unwrap_or(name.span);
        for env in &r.envs {
            let k = &env.contact.stiffness.value;
            let Some((k_fail, radius, safe)) = force_loop_check(&plant.mass(), k, &p.gains, rate)
            else {
                continue;
            };
            let [lo, hi] = k.true_range();
            out.push(
                Diagnostic::new(rules::FORCE_LOOP_UNSTABLE, span, format!(
                    "the force loop of phase `{}` is unstable at {} Hz for k_E = {} N/m (spectral radius {})",
                    name.name,
                    fmt_num(rate),
                    fmt_num(k_fail),
                    fmt_num(radius)
                ))
                .label(env.span, format!(
                    "`{}` declares k_E in [{}, {}] N/m around the estimate {} N/m",
                    env.name,
                    fmt_num(lo),
                    fmt_num(hi),
                    fmt_num(k.estimate)
                ))
                .help(format!(
                    "lower `force_bandwidth` below {} Hz, raise the control rate, or tighten the stiffness bound",
                    fmt_num(safe)
                )),
            );
        }
    }
}
