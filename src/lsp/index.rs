//! The names of a file and where each is used, from its AST: what go to
//! definition, find references, rename, hover and the outline read.
//!
//! A name is declared by a task, a `let`, an environment, a tool, a frame
//! or a phase. It is used where an expression's path starts with it
//! (`hole.axis`, `pitch`), where a phase selects a frame or touches a part,
//! in `natural from PART`, and where a transition, timeout, abort or
//! expectation names a phase.

use crate::source::Span;
use crate::syntax::ast::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Task,
    Let,
    Environment,
    Tool,
    Frame,
    Phase,
}

impl Kind {
    pub(crate) fn word(self) -> &'static str {
        match self {
            Kind::Task => "task",
            Kind::Let => "named value",
            Kind::Environment => "environment",
            Kind::Tool => "tool",
            Kind::Frame => "frame",
            Kind::Phase => "phase",
        }
    }
}

#[derive(Clone, Debug)]
pub(crate) struct Def {
    pub(crate) name: String,
    pub(crate) kind: Kind,
    /// The name where it is declared, and the whole declaration.
    pub(crate) name_span: Span,
    pub(crate) span: Span,
    /// The task it belongs to (None: a file-level `let`, or a task itself).
    pub(crate) task: Option<usize>,
    /// An environment declared in the short form (`environment hole { … }`):
    /// its name is also its type, which a rename must keep
    /// (`environment peg_hole: hole { … }`).
    pub(crate) type_is_name: bool,
}

#[derive(Clone, Debug, Default)]
pub(crate) struct Index {
    pub(crate) defs: Vec<Def>,
    /// (definition, span of the use)
    pub(crate) refs: Vec<(usize, Span)>,
}

impl Index {
    pub(crate) fn of(ast: &Ast) -> Index {
        let mut ix = Index::default();
        for l in &ast.lets {
            ix.def(&l.name, Kind::Let, l.span, None);
        }
        for (ti, t) in ast.tasks.iter().enumerate() {
            ix.def(&t.name, Kind::Task, t.span, None);
            for l in &t.lets {
                ix.def(&l.name, Kind::Let, l.span, Some(ti));
            }
            for d in &t.decls {
                let kind = match d.kind {
                    DeclKind::Environment => Kind::Environment,
                    DeclKind::Tool => Kind::Tool,
                    _ => continue,
                };
                if let Some(n) = &d.name {
                    ix.def(n, kind, d.span, Some(ti));
                    if kind == Kind::Environment && d.type_name.is_none() {
                        let last = ix.defs.len() - 1;
                        ix.defs[last].type_is_name = true;
                    }
                }
            }
            for f in &t.frames {
                ix.def(&f.name, Kind::Frame, f.span, Some(ti));
            }
            for p in &t.phases {
                ix.def(&p.name, Kind::Phase, p.span, Some(ti));
            }
        }
        for l in &ast.lets {
            let mut paths: Vec<Vec<Ident>> = Vec::new();
            walk_expr(&l.value, &mut |e| {
                if let ExprKind::Path(parts) = &e.kind {
                    paths.push(parts.clone());
                }
            });
            for parts in &paths {
                ix.path(parts, None);
            }
        }
        for (ti, t) in ast.tasks.iter().enumerate() {
            ix.task(t, ti);
        }
        ix
    }

    fn def(&mut self, name: &Ident, kind: Kind, span: Span, task: Option<usize>) {
        self.defs.push(Def {
            name: name.name.clone(),
            kind,
            name_span: name.span,
            span,
            task,
            type_is_name: false,
        });
    }

    /// The definition `name` of one of `kinds` visible in task `task` (a
    /// task's own first, then the file's `let`s before it).
    fn find(&self, name: &str, task: Option<usize>, kinds: &[Kind]) -> Option<usize> {
        let ok = |d: &Def| d.name == name && kinds.contains(&d.kind);
        self.defs
            .iter()
            .position(|d| ok(d) && d.task == task && task.is_some())
            .or_else(|| self.defs.iter().position(|d| ok(d) && d.task.is_none()))
    }

    fn use_of(&mut self, id: &Ident, task: Option<usize>, kinds: &[Kind]) {
        if let Some(d) = self.find(&id.name, task, kinds) {
            self.refs.push((d, id.span));
        }
    }

    fn task(&mut self, t: &Task, ti: usize) {
        let task = Some(ti);
        let mut paths: Vec<Vec<Ident>> = Vec::new();
        walk_task_exprs(t, &mut |e| {
            if let ExprKind::Path(parts) = &e.kind {
                paths.push(parts.clone());
            }
        });
        for parts in &paths {
            self.path(parts, task);
        }
        let phase = [Kind::Phase];
        for p in &t.phases {
            for b in p.natural.iter().chain(&p.artificial) {
                if let Some((ids, _)) = &b.from
                    && let Some(first) = ids.first()
                {
                    self.use_of(first, task, &[Kind::Environment]);
                }
            }
            for u in &p.untils {
                self.use_of(&u.target, task, &phase);
            }
            for to in &p.timeouts {
                self.use_of(&to.target, task, &phase);
            }
            for tg in p.aborts.iter().filter_map(|a| a.target.as_ref()) {
                self.use_of(tg, task, &phase);
            }
            for f in &p.frames {
                self.use_of(f, task, &[Kind::Frame]);
            }
            for e in &p.touches {
                self.use_of(e, task, &[Kind::Environment]);
            }
        }
        for x in t.expects.iter().flat_map(|b| &b.items) {
            let scopes = match x {
                Expectation::Reach { phase: p, .. } => {
                    self.use_of(p, task, &phase);
                    continue;
                }
                Expectation::No { scopes, .. } | Expectation::Stat { scopes, .. } => scopes,
            };
            for s in scopes {
                if let Scope::During(p) = s {
                    self.use_of(p, task, &phase);
                }
            }
        }
    }

    /// A path's first name: a named value alone (`pitch`), a part or a
    /// tool before a feature (`hole.axis`, `probe.tip`).
    fn path(&mut self, parts: &[Ident], task: Option<usize>) {
        if let Some(first) = parts.first() {
            let kinds: &[Kind] = if parts.len() == 1 {
                &[Kind::Let]
            } else {
                &[Kind::Environment, Kind::Tool]
            };
            self.use_of(first, task, kinds);
        }
    }

    /// The definition whose name or one of whose uses is at `offset`.
    pub(crate) fn at(&self, offset: usize) -> Option<usize> {
        let inside = |s: &Span| s.start <= offset && offset <= s.end;
        self.defs
            .iter()
            .position(|d| inside(&d.name_span))
            .or_else(|| self.refs.iter().find(|(_, s)| inside(s)).map(|(d, _)| *d))
    }

    /// Every span that names definition `d`: its declaration first.
    pub(crate) fn spans_of(&self, d: usize) -> Vec<Span> {
        let mut v = vec![self.defs[d].name_span];
        v.extend(self.refs.iter().filter(|(r, _)| *r == d).map(|(_, s)| *s));
        v
    }
}

/// The innermost number or vector of numbers at `offset`, for hover: its
/// span (with its unit), its values and its unit as written.
pub(crate) fn quantity_at(ast: &Ast, offset: usize) -> Option<(Span, Vec<f64>, Option<String>)> {
    let mut found = None;
    let mut visit = |e: &Expr| {
        if !(e.span.start <= offset && offset <= e.span.end) {
            return;
        }
        let unit = |u: &Option<UnitText>| u.as_ref().map(|u| u.text.clone());
        match &e.kind {
            ExprKind::Number { value, unit: u } => found = Some((e.span, vec![*value], unit(u))),
            ExprKind::Vector { items, unit: u } => {
                let values: Option<Vec<f64>> = items
                    .iter()
                    .map(|i| match &i.kind {
                        ExprKind::Number { value, unit: None } => Some(*value),
                        _ => None,
                    })
                    .collect();
                if let Some(values) = values {
                    found = Some((e.span, values, unit(u)));
                }
            }
            _ => {}
        }
    };
    walk_exprs(ast, &mut visit);
    // a number inside a vector without its own unit takes the vector's
    found
}

/// Call `f` on every expression of the AST, outer before inner.
pub(crate) fn walk_exprs(ast: &Ast, f: &mut dyn FnMut(&Expr)) {
    for l in &ast.lets {
        walk_expr(&l.value, f);
    }
    for t in &ast.tasks {
        walk_task_exprs(t, f);
    }
}

/// An expression and every expression inside it, outer first.
pub(crate) fn walk_expr(e: &Expr, f: &mut dyn FnMut(&Expr)) {
    f(e);
    match &e.kind {
        ExprKind::Call { args, .. } | ExprKind::Vector { items: args, .. } => {
            for a in args {
                walk_expr(a, f);
            }
        }
        ExprKind::Abs(x) | ExprKind::Neg(x) => walk_expr(x, f),
        ExprKind::Bin { lhs, rhs, .. } => {
            walk_expr(lhs, f);
            walk_expr(rhs, f);
        }
        ExprKind::Pow { base, exp } => {
            walk_expr(base, f);
            walk_expr(exp, f);
        }
        _ => {}
    }
}

/// Every expression of one task, the values of its `let`s too, each with
/// the expressions inside it.
pub(crate) fn walk_task_exprs(t: &Task, f: &mut dyn FnMut(&Expr)) {
    for l in &t.lets {
        walk_expr(&l.value, f);
    }
    t.exprs(&mut |e| walk_expr(e, f));
}
