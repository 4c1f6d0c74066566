//! `Ast → CheckedTask`: resolve names, check units, and collect **all**
//! diagnostics in one pass. The resolver ([`resolve`]) turns each task's AST
//! into typed specs, frames and per-phase rows, gains and guards, reporting
//! what cannot be resolved; the lints ([`lints`]) then judge the resolved
//! task. A task is produced when nothing structural was found (predictive
//! errors, which say a run will fail rather than that the task is
//! ill-formed, still yield it).
//!
//! Architecture Invariant: analysis never prints and never panics on user
//! input; every problem is a [`Diagnostic`] with a span.

mod constraints;
mod decls;
mod eval;
mod expect;
mod facts;
mod frames;
mod gains;
mod guards;
pub(crate) mod lints;
mod resolve;
mod schema;
mod specs;

use crate::diagnostic::{self, Diagnostic};
use crate::model::spec::{Environment, Tool, Uncertain};
use crate::model::task::CheckedTask;
use crate::rules;
use crate::source::{SourceFile, Span};
use crate::syntax::{self, ast};
use eval::Eval;
use std::collections::BTreeMap;

/// The rules whose findings the front end makes while resolving (the parser's
/// syntax errors included); every other rule is a lint of its own.
#[cfg(test)]
pub(crate) const RESOLVER_CODES: &[rules::Code] = &[
    rules::SYNTAX,
    rules::UNKNOWN_UNIT,
    rules::DIMENSION,
    rules::MISSING_UNIT,
    rules::BAD_CONSTRAINT,
    rules::SIGNAL,
    rules::FRAME,
    rules::UNRESOLVED,
    rules::UNKNOWN_PHASE,
    rules::OUT_OF_RANGE,
    rules::MISSING,
    rules::DUPLICATE,
    rules::UNKNOWN_PROPERTY,
];

/// The resolver's state while it works through one task.
struct Ctx<'a> {
    file: &'a SourceFile,
    diags: Vec<Diagnostic>,
    envs: Vec<Environment>,
    tools: Vec<Tool>,
    /// Declared environments and tools that failed their own checks: references
    /// to them are not reported again.
    failed: Vec<String>,
    /// Uncertain values with their bound's span, for TF0506.
    bounded: Vec<(&'static str, Uncertain, Span)>,
}

impl Ctx<'_> {
    fn ev(&mut self) -> Eval<'_> {
        Eval {
            diags: &mut self.diags,
        }
    }
}

/// The result of checking one file.
#[derive(Debug)]
pub struct Analysis {
    pub tasks: Vec<CheckedTask>,
    pub diagnostics: Vec<Diagnostic>,
}

impl Analysis {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Parse and analyse a source file.
pub fn check(file: &SourceFile) -> Analysis {
    let (ast, mut diags) = syntax::parse(file);
    if !diags.is_empty() {
        return Analysis {
            tasks: vec![],
            diagnostics: diags,
        };
    }
    let mut a = analyze(file, &ast);
    diags.append(&mut a.diagnostics);
    diagnostic::sort(&mut diags);
    a.diagnostics = diags;
    a
}

fn analyze(file: &SourceFile, ast: &ast::Ast) -> Analysis {
    let mut tasks = Vec::new();
    let mut diagnostics = Vec::new();
    if ast.tasks.is_empty() {
        diagnostics.push(
            Diagnostic::new(
                rules::MISSING,
                Span::new(0, 0),
                "the file declares no task".to_string(),
            )
            .help("write `task NAME { ... }`; see the language reference in README.md"),
        );
    }
    let mut names: BTreeMap<&str, Span> = BTreeMap::new();
    for t in &ast.tasks {
        if let Some(prev) = names.insert(&t.name.name, t.name.span) {
            diagnostics.push(
                Diagnostic::new(
                    rules::DUPLICATE,
                    t.name.span,
                    format!("task `{}` is declared twice", t.name.name),
                )
                .label(prev, "first declared here")
                .help("rename one of the two tasks"),
            );
        }
        let mut ctx = Ctx {
            file,
            diags: Vec::new(),
            envs: Vec::new(),
            tools: Vec::new(),
            failed: Vec::new(),
            bounded: Vec::new(),
        };
        let resolved = resolve::task(&mut ctx, t);
        let mut diags = ctx.diags;
        diags.extend(lints::task(&lints::Cx { task: &resolved }));
        // a predictive error (TF0503) still yields the task, for `run` to show the failure
        let structural = diags.iter().any(Diagnostic::is_structural);
        diagnostics.append(&mut diags);
        if !structural && let Some(task) = resolved.into_task() {
            tasks.push(task);
        }
    }
    Analysis { tasks, diagnostics }
}
