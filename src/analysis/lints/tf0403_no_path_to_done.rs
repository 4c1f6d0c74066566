//! TF0403 no-path-to-done: from the first phase, some sequence of transitions
//! must reach `done`; otherwise every run ends in `fail` or stalls.

use super::{Cx, first_declarations, reachable};
use crate::diagnostic::Diagnostic;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    // a phase declared twice (TF0703) is reached by its first declaration
    // only: the graph says nothing about the task the author meant
    if first_declarations(cx)
        .iter()
        .enumerate()
        .any(|(i, first)| *first != i)
    {
        return;
    }
    let Some((_, false)) = reachable(cx) else {
        return;
    };
    let first = &cx.task.phases[0].ast.name;
    out.push(
        Diagnostic::new(
            rules::NO_PATH_TO_DONE,
            first.span,
            "no sequence of transitions reaches `done`".to_string(),
        )
        .primary("execution starts here")
        .help("add `until CONDITION -> done` to the last phase"),
    );
}
