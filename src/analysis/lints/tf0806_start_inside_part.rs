//! TF0806 start-inside-part: the tool starts behind the face of a wall or a
//! plane (the signed distance (p₀ − point)·n along the outward normal is
//! negative). The simulator then meets the part's full stiffness times the
//! depth at the first step, a force no phase asked for.

use super::{Cx, faces};
use crate::diagnostic::Diagnostic;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    let Some(tool) = r.tools.first() else {
        return;
    };
    for (env, _, d) in faces(r, tool.start) {
        // a micrometre of contact at the start is a touch, not a mistake
        if d >= -1e-6 {
            continue;
        }
        let k = env.contact.stiffness.value.value;
        out.push(
            Diagnostic::new(
                rules::START_INSIDE_PART,
                tool.span,
                format!(
                    "tool `{}` starts {} mm inside `{}`",
                    tool.name,
                    fmt_num(-d * 1e3),
                    env.name
                ),
            )
            .label(
                env.span,
                format!(
                    "its face: the first step meets about {} N (stiffness × depth)",
                    fmt_num(k * -d)
                ),
            )
            .help("start the tool on the side the normal points to (in front of the face), and approach it"),
        );
    }
}
