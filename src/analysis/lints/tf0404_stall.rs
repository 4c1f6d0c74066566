//! TF0404 stall-without-timeout: a phase whose guards may never fire stalls
//! the run; every phase gets a `timeout` so that a stuck robot fails in
//! bounded time.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    for p in &cx.task.phases {
        if p.ast.timeouts.is_empty() {
            let name = &p.ast.name;
            out.push(
                Diagnostic::new(
                    rules::STALL,
                    name.span,
                    format!("phase `{}` has no timeout", name.name),
                )
                .primary("can wait forever")
                .help("add `timeout DURATION -> fail` so that a stuck run fails in bounded time"),
            );
        }
    }
}
