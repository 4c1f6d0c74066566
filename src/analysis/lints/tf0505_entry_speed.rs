//! TF0505 entry-speed-too-high: the velocity term 26·k̂_E·|ẋ|/λ of (7-43) (or
//! its impedance analogue) grows with the speed along the pushing direction;
//! a phase whose commanded motion carries the tool into the next phase's
//! contact faster than the largest speed at which a feasible bias exists may
//! bounce on entry.

use super::BiasCx;
use crate::diagnostic::Diagnostic;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &BiasCx, out: &mut Vec<Diagnostic>) {
    for e in &cx.findings.entry_speeds {
        let mm = |x: f64| fmt_num(x * 1e3);
        out.push(
            Diagnostic::new(
                rules::ENTRY_SPEED,
                e.motion_span,
                format!(
                    "phase `{}` enters `{}` at {} mm/s along the direction of `{}`, above the {} mm/s at which contact can be kept",
                    e.from,
                    e.to,
                    mm(e.speed),
                    e.var,
                    mm(e.safe)
                ),
            )
            .primary(format!("drives {} mm/s into the contact", mm(e.speed)))
            .label(
                e.var_span,
                format!(
                    "at that speed the minimum bias is {} N ({}), but at most {} N is allowed",
                    fmt_num(e.need),
                    e.bound,
                    fmt_num(e.upper)
                ),
            )
            .help(format!(
                "approach at most {} mm/s along the direction of `{}`, or allow a larger force in `{}`",
                mm(e.safe),
                e.var,
                e.to
            )),
        );
    }
}
