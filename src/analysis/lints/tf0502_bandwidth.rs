//! TF0502 bandwidth-too-high: a sampled loop needs its bandwidth well below
//! the control rate; taskframe requires bandwidth ≤ rate / 10 for the
//! trajectory loop and for an explicit force bandwidth (the default force
//! bandwidth, half the trajectory's, follows from it).

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let Some(rate) = cx.task.control.as_ref().map(|c| c.rate_hz) else {
        return;
    };
    for p in &cx.task.phases {
        let g = &p.gains;
        let s = &g.spans;
        for (key, value, span, checked) in [
            ("bandwidth", g.bandwidth_hz, s.bandwidth, true),
            (
                "force_bandwidth",
                g.force_bandwidth_hz,
                s.force_bandwidth,
                s.force_bandwidth.is_some(),
            ),
        ] {
            if checked && value > rate / 10.0 {
                out.push(
                    Diagnostic::new(
                        rules::BANDWIDTH,
                        span.unwrap_or(s.block),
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
}
