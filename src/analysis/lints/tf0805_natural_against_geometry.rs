//! TF0805 natural-against-geometry: a hand-written natural block that does
//! not block the axes one of its environment's contacts does
//! ([`crate::analysis::constraints::from`] has the contacts). Checked for a
//! phase whose frame is built on the features of exactly one environment (its
//! origin or axes: `z along hole.axis`, `origin crank.handle`): that is the
//! contact the phase is written for. The comparison is by the axes each row
//! constrains and whether it is a motion or a force row (a sticking
//! contact's held tangential axes count as the face's force rows); a coupled
//! thread row's lead is TF0802's.

use super::Cx;
use crate::analysis::constraints::from;
use crate::diagnostic::Diagnostic;
use crate::model::axis::VarKind;
use crate::model::task::{ConstraintRow, FrameId, Origin};
use crate::rules;

fn natural(rows: &[ConstraintRow]) -> Vec<(VarKind, [f64; 6])> {
    rows.iter()
        .filter(|r| r.origin == Origin::Natural)
        .map(|r| (r.kind, r.coef))
        .collect()
}

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    for p in &r.phases {
        let [block] = p.ast.natural.as_slice() else {
            continue;
        };
        if block.free.is_some() || block.from.is_some() || !p.rows.resolved {
            continue;
        }
        let (Some(FrameId(fi)), Some(frame)) = (p.frame, r.frame_of(p)) else {
            continue;
        };
        let Some(decl) = r.ast.frames.get(fi) else {
            continue;
        };
        let used = crate::analysis::resolve::frame_envs(decl, &r.envs);
        let [owner] = used.as_slice() else {
            continue;
        };
        let Some(env) = r.envs.iter().find(|e| e.name == *owner) else {
            continue;
        };
        let mut written = natural(&p.rows.motion);
        written.extend(natural(&p.rows.wrench));
        // a sticking contact (`stick fx, fy <= μ |fz|`) holds its tangential
        // axes still instead of transmitting no force along them: the same
        // face, the friction cone in place of the force rows
        let stuck: Vec<usize> = p.rows.sticks.iter().flat_map(|s| s.axes.clone()).collect();
        for (kind, coef) in &mut written {
            if *kind == VarKind::Velocity
                && let Some(i) = stuck.iter().copied().find(|&i| coef[i] != 0.0)
                && coef.iter().enumerate().all(|(j, c)| j == i || *c == 0.0)
            {
                *kind = VarKind::Wrench;
            }
        }
        let mut expected = None;
        let mut matched = false;
        for &contact in from::contacts(env) {
            let Ok(rows) = from::rows(env, contact, frame) else {
                continue;
            };
            let implied: Vec<(VarKind, [f64; 6])> = rows.iter().map(|g| (g.kind, g.coef)).collect();
            if from::same_axes(&written, &implied) {
                matched = true;
                break;
            }
            expected.get_or_insert((contact, rows));
        }
        if matched {
            continue;
        }
        let Some((contact, rows)) = expected else {
            continue;
        };
        let alternatives = if from::contacts(env).len() > 1 {
            format!(
                " (or `natural from {}.face` where the tool presses on its face)",
                env.name
            )
        } else {
            String::new()
        };
        out.push(
            Diagnostic::new(
                rules::NATURAL_AGAINST_GEOMETRY,
                block.span,
                format!(
                    "these natural constraints are not the {} of `{}` in frame `{}`",
                    contact.name(),
                    env.name,
                    frame.name
                ),
            )
            .label(env.span, format!("`{}` declared here", env.name))
            .help(format!(
                "in this frame, `{}` implies `{}`: write `natural from {}`{alternatives}",
                env.name,
                from::block_text(&rows),
                env.name
            )),
        );
    }
}
