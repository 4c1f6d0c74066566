//! TF0801 force-sign-against-contact: a phase commands a force of the sign
//! its contact cannot produce. Forces are what the environment exerts on the
//! tool, in the compliance frame; a unilateral contact (a wall, a plane, a
//! hole's floor, a screw's head) only pushes, along its normal. Robot force
//! modes (UR's `force_mode`, ABB's Force Control) take the force the robot
//! applies, the opposite sign: copying a setpoint from them flips it. The
//! run then loses contact (there is nothing to regulate the force against).
//! Checked for artificial force rows along one frame axis that the declared
//! contacts' normals all lie along (the geometry decides the sign).

use super::Cx;
use super::tf0405_guard_never_fires::reaction_sign;
use crate::diagnostic::Diagnostic;
use crate::model::axis::{VarKind, WRENCH_VARS};
use crate::model::task::{Origin, Setpoint};
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    for p in &r.phases {
        let Some(frame) = r.frame_of(p) else {
            continue;
        };
        for row in &p.rows.wrench {
            if row.origin != Origin::Artificial || row.kind != VarKind::Wrench {
                continue;
            }
            // one translational axis, ±1
            let axes: Vec<usize> = (0..6).filter(|j| row.coef[*j] != 0.0).collect();
            let [axis] = axes[..] else {
                continue;
            };
            if axis >= 3 {
                continue;
            }
            // the sign of the force the row asks for, when it has one
            let c = row.coef[axis].signum();
            let asks = match row.setpoint {
                Setpoint::Constant { value } if value != 0.0 => value.signum() * c,
                Setpoint::Ramp { from, to, .. }
                    if from * to >= 0.0 && (from != 0.0 || to != 0.0) =>
                {
                    (from + to).signum() * c
                }
                Setpoint::Range { min, max, .. } if max <= 0.0 && min < 0.0 => -c,
                Setpoint::Range { min, max, .. } if min >= 0.0 && max > 0.0 => c,
                // a range across zero: its preferred value has the sign
                Setpoint::Range {
                    prefer: Some(value),
                    ..
                } if value != 0.0 => value.signum() * c,
                _ => continue,
            };
            let Some(can) = reaction_sign(r.contacts_of(p), frame, axis) else {
                continue;
            };
            if asks == can {
                continue;
            }
            let name = WRENCH_VARS[axis];
            let flipped = match row.setpoint {
                Setpoint::Constant { value } => format!("{name} = {} N", fmt_num(-value)),
                Setpoint::Range {
                    min,
                    max,
                    prefer: Some(value),
                } if min < 0.0 && max > 0.0 => format!(
                    "{name} in [{} N, {} N] prefer {} N",
                    fmt_num(min),
                    fmt_num(max),
                    fmt_num(-value)
                ),
                Setpoint::Range { min, max, .. } => {
                    format!("{name} in [{} N, {} N]", fmt_num(-max), fmt_num(-min))
                }
                _ => format!("the opposite sign on `{name}`"),
            };
            let d = Diagnostic::new(
                    rules::FORCE_SIGN,
                    row.span,
                    format!(
                        "phase `{}` asks the contact to pull: it can only push `{name}` {}",
                        p.ast.name.name,
                        if can > 0.0 { "positive" } else { "negative" }
                    ),
                )
                .label(
                    frame.span,
                    format!("`{name}` is along the contact normal in frame `{}`", frame.name),
                )
                .help(format!(
                    "forces are what the environment exerts on the tool (a robot's force mode takes the force it applies, the opposite sign); did you mean `{flipped}`?"
                ));
            // the fix is the flipped row when there is one to write (not the
            // words of the fallback)
            let is_row = flipped.starts_with(&format!("{name} "));
            out.push(if is_row { d.replace_with(flipped) } else { d });
        }
    }
}
