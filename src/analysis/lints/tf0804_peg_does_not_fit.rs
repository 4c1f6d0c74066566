//! TF0804 peg-does-not-fit: the tool is at least as wide as the hole it is
//! to go into (the simulator refuses such a task: a peg-in-hole with no
//! clearance has no insertion to simulate). Checked for every `hole` against
//! the first tool, the one the simulator inserts.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::spec::EnvSpec;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    let Some(tool) = r.tools.first() else {
        return;
    };
    for env in &r.envs {
        let EnvSpec::Hole(h) = &env.spec else {
            continue;
        };
        if tool.diameter < h.diameter {
            continue;
        }
        out.push(
            Diagnostic::new(
                rules::PEG_DOES_NOT_FIT,
                tool.span,
                format!(
                    "tool `{}` ({} mm across) does not fit `{}` ({} mm)",
                    tool.name,
                    fmt_num(tool.diameter * 1e3),
                    env.name,
                    fmt_num(h.diameter * 1e3)
                ),
            )
            .label(env.span, format!("`{}` is {} mm across", env.name, fmt_num(h.diameter * 1e3)))
            .help("the peg's `diameter` must be below the hole's: a clearance of 10–50 µm is typical for a press-free fit"),
        );
    }
}
