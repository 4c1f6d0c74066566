//! TF0402 unreachable-phase: execution starts in the first declared phase and
//! follows transitions; a phase nothing leads to never runs.

use super::{Cx, first_declarations, reachable};
use crate::diagnostic::Diagnostic;
use crate::model::task::PhaseId;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let Some((seen, _)) = reachable(cx) else {
        return;
    };
    // a duplicate name is one phase to the graph (TF0703 reports the name)
    let first = first_declarations(cx);
    for (i, p) in cx.task.phases.iter().enumerate().skip(1) {
        if !seen.contains(&PhaseId(first[i])) {
            let name = &p.ast.name;
            out.push(
                Diagnostic::new(
                    rules::UNREACHABLE,
                    name.span,
                    format!("phase `{}` is unreachable", name.name),
                )
                .primary("no transition leads here")
                .help(format!(
                    "add a transition `-> {}` from an earlier phase, or remove it",
                    name.name
                )),
            );
        }
    }
}
