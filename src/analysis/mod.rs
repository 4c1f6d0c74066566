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

pub(crate) mod allow;
pub(crate) mod constraints;
mod decls;
pub mod editor;
mod eval;
mod expect;
mod facts;
mod frames;
mod gains;
mod guards;
mod lets;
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
    /// TF0703 for a second block or statement where one is allowed: at
    /// `extra`, pointing back at the `first` one.
    fn second(&mut self, extra: Span, first: Span, message: String, help: impl Into<String>) {
        self.diags.push(
            Diagnostic::new(rules::DUPLICATE, extra, message)
                .label(first, "first one here")
                .help(help),
        );
    }

    fn ev(&mut self) -> Eval<'_> {
        Eval {
            diags: &mut self.diags,
        }
    }

    /// TF0302 for a name that should be a declared environment.
    fn unknown_environment(&mut self, id: &syntax::ast::Ident) {
        let names: Vec<&str> = self.envs.iter().map(|e| e.name.as_str()).collect();
        self.diags.push(
            Diagnostic::new(
                rules::UNRESOLVED,
                id.span,
                format!("no environment named `{}`", id.name),
            )
            .did_you_mean(&id.name, names.iter().copied(), || {
                format!(
                    "declared environments: {}",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                )
            }),
        );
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
    let (ast, diags) = syntax::parse(file);
    check_parsed(file, &ast, diags)
}

/// Analyse a file already parsed: its AST and the parser's diagnostics (an
/// editor keeps the AST it parsed).
pub fn check_parsed(file: &SourceFile, ast: &ast::Ast, mut diags: Vec<Diagnostic>) -> Analysis {
    if !diags.is_empty() {
        return Analysis {
            tasks: vec![],
            diagnostics: diags,
        };
    }
    let mut a = analyze(file, ast);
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
            .help("write `task NAME { ... }`; see the language reference in docs/language.md"),
        );
    }
    let mut names: BTreeMap<&str, Span> = BTreeMap::new();
    // file-level lets, defined as the tasks after them come (and used by any)
    let mut file_scope = lets::Scope::default();
    let (mut file_lets, mut file_used) = (Vec::new(), Vec::new());
    for (i, orig) in ast.tasks.iter().enumerate() {
        let before_this = ast.lets.iter().filter(|l| l.before == i);
        file_lets.extend(file_scope.define(before_this, &mut diagnostics, &mut file_used));
        let mut scope = file_scope.clone();
        let mut task_used = Vec::new();
        let own = scope.define(&orig.lets, &mut diagnostics, &mut task_used);
        let expanded = (!scope.is_empty()).then(|| scope.expand(orig, &mut task_used));
        lets::unused(&own, &task_used, &mut diagnostics);
        file_used.extend(task_used);
        let t = expanded.as_ref().unwrap_or(orig);
        if let Some(prev) = names.insert(&orig.name.name, orig.name.span) {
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
    let trailing = ast.lets.iter().filter(|l| l.before == ast.tasks.len());
    file_lets.extend(file_scope.define(trailing, &mut diagnostics, &mut file_used));
    lets::unused(&file_lets, &file_used, &mut diagnostics);
    // a value a `let` names is checked at each use: one finding, once
    diagnostic::sort(&mut diagnostics);
    diagnostics.dedup_by(|a, b| a.code == b.code && a.span == b.span && a.message == b.message);
    Analysis { tasks, diagnostics }
}
