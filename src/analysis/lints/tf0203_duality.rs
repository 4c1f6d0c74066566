//! TF0203 duality: the contact fixes, along each direction, exactly one of
//! motion or force. The natural motion rows A_n and natural force rows B_n
//! must be six independent rows together (rank A_n + rank B_n = 6 and
//! [A_n; B_n] invertible): a natural force row in the span of natural motion
//! rows says the contact fixes both, and a direction in neither's span says
//! it fixes neither.

use super::Cx;
use crate::analysis::constraints::describe;
use crate::diagnostic::Diagnostic;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    for p in &cx.task.phases {
        let Some(a) = &p.algebra else { continue };
        for o in &a.overlaps {
            let row = &p.rows.wrench[o.wrench];
            let dir = describe(&row.coef, false);
            let mut d = Diagnostic::new(
                rules::DUALITY,
                row.span,
                format!(
                    "the contact is said to fix both motion and force along `{}`",
                    describe(&row.coef, true)
                ),
            )
            .primary(format!("natural force constraint on `{dir}`"));
            for m in &o.motions {
                let m = &p.rows.motion[*m];
                d = d.label(m.span, format!("natural motion constraint: `{}`", m.text));
            }
            out.push(d.help(format!(
                "along each direction the contact fixes motion or force, not both: drop `{}` from `natural` and command it in `artificial`",
                row.text
            )));
        }
        let ph = p.ast;
        for free in &a.neither {
            let (m, f) = (describe(free, true), describe(free, false));
            out.push(
                Diagnostic::new(rules::DUALITY, ph.name.span, format!("along `{m}`/`{f}` the contact fixes neither motion nor force in phase `{}`", ph.name.name))
                    .primary("in this phase")
                    .help(format!(
                        "add the natural constraint this contact imposes: `{m} = 0` if it blocks the motion, `{f} = 0` if it cannot push back; then command the other one"
                    )),
            );
        }
    }
}
