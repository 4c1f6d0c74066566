//! TF0503 force-loop-unstable: the force law (7-19) uses the estimate k̂_E;
//! with the true k_E the loop gain scales by k_E/k̂_E (underestimating k_E
//! raises the effective bandwidth, section 7.3.1). The sampled closed loop
//! ([`crate::kernel::force_loop`]) is checked across the declared stiffness
//! and mass bounds, for each force-controlled phase with well-posed rows
//! under a (7-19) law; the message names the stiffness where it fails and a
//! bandwidth that is stable. Behind a compliant wrist, k_E along each
//! commanded force row is the part's in series with the wrist's along it.
//! Predictive: `run` still simulates the task.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::kernel::force_loop::force_loop_check;
use crate::model::spec::effective_stiffness;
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
        // the directions the phase commands a force along (frame axes)
        let rows: Vec<[f64; 3]> = p
            .rows
            .wrench
            .iter()
            .filter(|w| w.origin == crate::model::task::Origin::Artificial)
            .map(|w| [w.coef[0], w.coef[1], w.coef[2]])
            .filter(|d| d.iter().any(|c| *c != 0.0))
            .collect();
        let frame = r.frame_of(p).map(|f| f.rotation);
        for env in &r.envs {
            let declared = &env.contact.stiffness.value;
            let failing = rows.iter().find_map(|d| {
                let k = match &frame {
                    Some(f) => effective_stiffness(declared, r.tools.first(), f, *d),
                    None => *declared,
                };
                force_loop_check(&plant.mass(), &k, &p.gains, rate).map(|f| (f, k))
            });
            let Some(((k_fail, radius, safe), k)) = failing else {
                continue;
            };
            let (verb, behind) = if k == *declared {
                ("declares", "")
            } else {
                ("gives", " (the part in series with the wrist)")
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
                    "`{}` {verb} k_E in [{}, {}] N/m around the estimate {} N/m{behind}",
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
