//! TF0901 run-exceeds-work-limit: the simulator steps the plant at ω·h ≤ 0.2
//! for the stiffest rate ω it meets (a contact's √(k/m), a part's joint), so
//! a stiff contact on a light body, a fast control rate or a long timeout
//! multiplies the plant steps of a run. `run` and `batch` refuse a run whose
//! steps to its simulated-time limit exceed their cap (10⁸ by default,
//! `--max-steps`); lint says so before anything runs.

use super::RunCx;
use crate::diagnostic::Diagnostic;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &RunCx, out: &mut Vec<Diagnostic>) {
    let w = cx.work;
    if w.within(cx.limit) {
        return;
    }
    let t = cx.task;
    let mut d = Diagnostic::new(
        rules::WORK_LIMIT,
        t.plant.span,
        format!(
            "a run of `{}` would take {} plant steps, above the limit of {}",
            t.name,
            fmt_num(w.plant_steps()),
            fmt_num(cx.limit as f64)
        ),
    )
    .primary(format!(
        "{} plant steps per {} ms tick for the stiffest rate ω = {} rad/s",
        fmt_num(w.substeps),
        fmt_num(w.period * 1e3),
        fmt_num(w.rate)
    ));
    for e in &t.environments {
        d = d.label(
            e.span,
            format!(
                "`{}`: k = {} N/m",
                e.name,
                fmt_num(e.contact.stiffness.value.value)
            ),
        );
    }
    out.push(d.help(format!(
        "the run lasts up to {} s simulated ({} ticks, the phases' timeouts + 1 s): soften the stiffest contact, make the body it touches heavier, shorten the timeouts, or raise the limit with `run --max-steps` / `batch --max-steps`",
        fmt_num(w.max_time),
        fmt_num(w.ticks)
    )));
}
