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
        walk_task(&mut task, &self.values, used);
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

fn walk_props(p: &mut Props, v: &HashMap<&str, Expr>, used: &mut Vec<String>) {
    for e in &mut p.entries {
        match e {
            PropEntry::Prop(p) => walk_prop(p, v, used),
            PropEntry::Block { props, .. } => walk_props(props, v, used),
        }
    }
}

fn walk_prop(p: &mut Prop, v: &HashMap<&str, Expr>, used: &mut Vec<String>) {
    p.values
        .iter_mut()
        .for_each(|e| substitute_expr(e, v, used));
    if let Some(e) = &mut p.estimate {
        substitute_expr(e, v, used);
    }
    if let Some(Within::Range(e)) = &mut p.within {
        substitute_expr(e, v, used);
    }
}

fn walk_cond(c: &mut Cond, v: &HashMap<&str, Expr>, used: &mut Vec<String>) {
    match c {
        Cond::Or(parts, _) | Cond::And(parts, _) => {
            parts.iter_mut().for_each(|p| walk_cond(p, v, used))
        }
        Cond::Cmp { lhs, rhs, .. } => {
            substitute_expr(lhs, v, used);
            substitute_expr(rhs, v, used);
        }
        Cond::PathDone(_) => {}
    }
}

fn walk_task(t: &mut Task, v: &HashMap<&str, Expr>, used: &mut Vec<String>) {
    for d in &mut t.decls {
        walk_props(&mut d.props, v, used);
    }
    for f in &mut t.frames {
        for a in &mut f.axes {
            substitute_expr(&mut a.dir, v, used);
        }
        for p in &mut f.props {
            walk_prop(p, v, used);
        }
    }
    for ph in &mut t.phases {
        for b in ph.natural.iter_mut().chain(ph.artificial.iter_mut()) {
            for c in &mut b.constraints {
                match c {
                    Constraint::Eq { lhs, rhs, .. } => {
                        substitute_expr(lhs, v, used);
                        substitute_expr(rhs, v, used);
                    }
                    Constraint::Range { range, prefer, .. } => {
                        substitute_expr(range, v, used);
                        if let Some(p) = prefer {
                            substitute_expr(p, v, used);
                        }
                    }
                    Constraint::Path { shapes, speed, .. } => {
                        substitute_expr(speed, v, used);
                        for s in shapes {
                            match s {
                                Shape::Polyline { points, .. } => substitute_expr(points, v, used),
                                Shape::Arc {
                                    center,
                                    radius,
                                    from,
                                    to,
                                    ..
                                } => {
                                    for e in [center, radius, from, to] {
                                        substitute_expr(e, v, used);
                                    }
                                }
                            }
                        }
                    }
                    Constraint::Friction { rhs, .. } => substitute_expr(rhs, v, used),
                }
            }
        }
        for g in &mut ph.gains {
            walk_props(g, v, used);
        }
        for u in &mut ph.untils {
            walk_cond(&mut u.cond, v, used);
            if let Some(d) = &mut u.dwell {
                substitute_expr(d, v, used);
            }
        }
        for a in &mut ph.aborts {
            walk_cond(&mut a.cond, v, used);
            if let Some(d) = &mut a.dwell {
                substitute_expr(d, v, used);
            }
        }
        for to in &mut ph.timeouts {
            substitute_expr(&mut to.after, v, used);
        }
    }
    for b in &mut t.expects {
        for x in &mut b.items {
            match x {
                Expectation::Reach { within, .. } => {
                    if let Some(w) = within {
                        substitute_expr(w, v, used);
                    }
                }
                Expectation::No { .. } => {}
                Expectation::Stat { signal, value, .. } => {
                    substitute_expr(signal, v, used);
                    substitute_expr(value, v, used);
                }
            }
        }
    }
}
