//! Named values: `let pitch = 0.5 mm/rev`, usable anywhere a value is.
//!
//! A `let` is expanded in the AST before the task is resolved: every use (a
//! bare name) becomes the let's expression, so a named value goes through
//! exactly the unit checks, ranges and lints its text would have in place,
//! and `--set let.NAME=...` edits one place for a sweep. The use keeps its own
//! span on the outer node (a message about the value points at the use); the
//! nodes inside keep the definition's spans (a unit error points at the unit
//! as written in the `let`).
//!
//! Scope: a `let` at file level is visible to the tasks after it; one in a
//! task, to that task. A `let` sees the lets before it (a later one is not
//! yet defined). Names are unique across both scopes and may not be a name
//! the language gives a meaning (an axis variable, a signal, `pi`, a surface's
//! `s`, a function): shadowing would make `fz = 5 N` mean two things. A `let`
//! no task uses is TF0601.

use crate::diagnostic::Diagnostic;
use crate::model::axis::{axis_var, vector_var};
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::*;
use std::collections::HashMap;

/// Names with a meaning of their own in values, conditions or constraints.
const RESERVED: &[&str] = &[
    "pi", "s", "t", "time", "distance", "sin", "cos", "tan", "sqrt", "ramp", "done", "fail",
];

/// The names defined so far, with their expressions (already expanded).
#[derive(Clone, Default)]
pub(super) struct Scope<'a> {
    values: HashMap<&'a str, Expr>,
    defined: HashMap<&'a str, Span>,
}

impl<'a> Scope<'a> {
    /// Define `lets` in order (each sees the ones before it), reporting
    /// duplicates and reserved names; the ones defined are returned.
    pub(super) fn define(
        &mut self,
        lets: impl IntoIterator<Item = &'a Let>,
        diags: &mut Vec<Diagnostic>,
        used: &mut Vec<String>,
    ) -> Vec<&'a Let> {
        let mut out = Vec::new();
        for l in lets {
            let name = l.name.name.as_str();
            if let Some(prev) = self.defined.get(name) {
                diags.push(
                    Diagnostic::new(
                        rules::DUPLICATE,
                        l.name.span,
                        format!("`{name}` is already defined"),
                    )
                    .label(*prev, "first defined here")
                    .help("a name is defined once; rename one of the two"),
                );
                continue;
            }
            self.defined.insert(name, l.name.span);
            if RESERVED.contains(&name) || axis_var(name).is_some() || vector_var(name).is_some() {
                diags.push(
                    Diagnostic::new(
                        rules::DUPLICATE,
                        l.name.span,
                        format!("`{name}` already means something in a task"),
                    )
                    .help("axis variables (`fz`, `vz`, `z`, `f`), signals (`t`, `time`, `distance`), `pi`, `s` and functions keep their meaning: choose another name, e.g. `press_force`"),
                );
                continue;
            }
            let mut value = l.value.clone();
            substitute_expr(&mut value, &self.values, used);
            self.values.insert(name, value);
            out.push(l);
        }
        out
    }

    pub(super) fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The task with every use of a defined name replaced by its value;
    /// the names used are added to `used`.
    pub(super) fn expand(&self, t: &Task, used: &mut Vec<String>) -> Task {
        let mut task = t.clone();
        task.exprs_mut(&mut |e| substitute_expr(e, &self.values, used));
        task
    }
}

/// TF0601 for each of `lets` not in `used`.
pub(super) fn unused(lets: &[&Let], used: &[String], diags: &mut Vec<Diagnostic>) {
    for l in lets {
        if !used.contains(&l.name.name) {
            diags.push(
                Diagnostic::new(
                    rules::UNUSED,
                    l.name.span,
                    format!("`{}` is never used", l.name.name),
                )
                .help("use it as a value (`fz = press_force`) or remove it"),
            );
        }
    }
}

/// Replace the uses of `values` in an expression; `used` collects the names
/// replaced.
fn substitute_expr(e: &mut Expr, values: &HashMap<&str, Expr>, used: &mut Vec<String>) {
    if let ExprKind::Path(parts) = &e.kind
        && let [one] = parts.as_slice()
        && let Some(v) = values.get(one.name.as_str())
    {
        if !used.contains(&one.name) {
            used.push(one.name.clone());
        }
        // parenthesised by construction: the tree keeps `2 * pitch` as
        // 2 × (the let's expression) whatever its operators
        e.kind = v.kind.clone();
        return;
    }
    match &mut e.kind {
        ExprKind::Number { .. } | ExprKind::Path(_) | ExprKind::Text(_) => {}
        ExprKind::Vector { items, .. } => items
            .iter_mut()
            .for_each(|i| substitute_expr(i, values, used)),
        ExprKind::Call { args, .. } => args
            .iter_mut()
            .for_each(|i| substitute_expr(i, values, used)),
        ExprKind::Abs(x) | ExprKind::Neg(x) => substitute_expr(x, values, used),
        ExprKind::Bin { lhs, rhs, .. } => {
            substitute_expr(lhs, values, used);
            substitute_expr(rhs, values, used);
        }
        ExprKind::Pow { base, exp } => {
            substitute_expr(base, values, used);
            substitute_expr(exp, values, used);
        }
    }
}
