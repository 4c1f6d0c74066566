//! TF0807 unguarded-approach: a phase in free space commands a constant
//! velocity into a wall or a plane that it reaches before its timeout, and
//! no guard or abort of the phase reads a force. Position control meets the
//! part at full stiffness: with nothing to stop it on contact, the motion
//! loop pushes on until the timeout, with a force set by the part's
//! stiffness and the loop's gain, not by the task (section 7.1's reason for
//! force control in contact).

use super::{Cx, faces};
use crate::diagnostic::Diagnostic;
use crate::model::axis::VarKind;
use crate::model::task::*;
use crate::model::text::fmt_num;
use crate::rules;
use nalgebra::Vector3;

/// Whether a condition reads a force or torque.
fn reads_wrench(c: &Condition) -> bool {
    match c {
        Condition::Compare { signal, .. } => matches!(
            signal,
            Signal::Axis {
                var: VarKind::Wrench,
                ..
            } | Signal::Norm {
                var: VarKind::Wrench,
                ..
            }
        ),
        Condition::And { all } => all.iter().any(reads_wrench),
        Condition::Or { any } => any.iter().any(reads_wrench),
    }
}

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    let Some(tool) = r.tools.first() else {
        return;
    };
    for p in &r.phases {
        let [block] = p.ast.natural.as_slice() else {
            continue;
        };
        if block.free.is_none() {
            continue;
        }
        let Some(frame) = r.frame_of(p) else {
            continue;
        };
        if frame.axes_rule != AxesRule::Fixed {
            continue;
        }
        let g = &p.guards;
        if g.transitions
            .iter()
            .chain(&g.aborts)
            .any(|t| reads_wrench(&t.when))
        {
            continue;
        }
        // the commanded linear velocity, frame axes: constant unit rows only
        let mut v = [None; 3];
        for row in p
            .rows
            .motion
            .iter()
            .filter(|m| m.origin == Origin::Artificial)
        {
            if row.kind != VarKind::Velocity {
                continue;
            }
            let Setpoint::Constant { value } = row.setpoint else {
                continue;
            };
            let Some(i) = (0..3).find(|&i| row.coef[i] != 0.0) else {
                continue;
            };
            if (0..6).all(|j| j == i || row.coef[j] == 0.0) {
                v[i] = Some(value / row.coef[i]);
            }
        }
        let [Some(a), Some(b), Some(c)] = v else {
            continue;
        };
        let axis = |k: usize| Vector3::from(frame.rotation[k]);
        let vw = axis(0) * a + axis(1) * b + axis(2) * c;
        let timeout = g.timeout.as_ref().map_or(f64::INFINITY, |t| t.after);
        for (env, n, gap) in faces(r, tool.start) {
            let closing = -vw.dot(&n);
            if gap < 0.0 || closing <= 0.0 || gap / closing >= timeout {
                continue;
            }
            out.push(
                Diagnostic::new(
                    rules::UNGUARDED_APPROACH,
                    p.ast.name.span,
                    format!(
                        "phase `{}` moves into `{}` under position control, and nothing stops it on a force",
                        p.ast.name.name, env.name
                    ),
                )
                .label(
                    env.span,
                    format!(
                        "reached after about {} s at {} mm/s",
                        fmt_num(gap / closing),
                        fmt_num(closing * 1e3)
                    ),
                )
                .help("add a guard on the contact force (`until fz > 2 N -> press`) or an abort (`abort when |f| > 20 N`)"),
            );
        }
    }
}
