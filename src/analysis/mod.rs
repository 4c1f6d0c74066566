//! `Ast → CheckedTask`: resolve names, check units, and collect **all**
//! diagnostics in one pass. Each check reports and carries on; a task is
//! produced only when no error was found.
//!
//! Architecture Invariant: analysis never prints and never panics on user
//! input; every problem is a [`Diagnostic`] with a span.

pub mod constraints;
pub mod decls;
pub mod eval;
pub mod frames;
pub mod gains;
pub mod phases;

use crate::checked::*;
use crate::diagnostic::{self, Diagnostic};
use crate::rules;
use crate::source::{SourceFile, Span};
use crate::syntax::{self, ast};
use eval::Eval;
use std::collections::BTreeMap;

/// Shared state of one task's analysis.
pub struct Ctx<'a> {
    pub file: &'a SourceFile,
    pub diags: Vec<Diagnostic>,
    pub envs: Vec<Environment>,
    pub tools: Vec<Tool>,
    /// Declared environments and tools that failed their own checks: references
    /// to them are not reported again.
    pub failed: Vec<String>,
}

impl Ctx<'_> {
    pub fn ev(&mut self) -> Eval<'_> {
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

pub fn analyze(file: &SourceFile, ast: &ast::Ast) -> Analysis {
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
        let (task, mut d) = analyze_task(file, t);
        diagnostics.append(&mut d);
        if let Some(task) = task {
            tasks.push(task);
        }
    }
    Analysis { tasks, diagnostics }
}

fn duplicate_names<'a>(ctx: &mut Ctx, what: &str, items: impl Iterator<Item = &'a ast::Ident>) {
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    for id in items {
        if let Some(prev) = seen.insert(&id.name, id.span) {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DUPLICATE,
                    id.span,
                    format!("{what} `{}` is declared twice", id.name),
                )
                .primary("declared again here")
                .label(prev, "first declared here")
                .help(format!("rename one of the two {what}s")),
            );
        }
    }
}

fn merged(c: &decls::Checked) -> Params {
    let mut p = c.params.clone();
    for (block, sub) in &c.blocks {
        for (k, v) in &sub.params.values {
            p.values.insert(format!("{block}.{k}"), v.clone());
        }
        for (k, s) in &sub.params.spans {
            p.spans.insert(format!("{block}.{k}"), *s);
        }
    }
    p
}

fn plant(ctx: &mut Ctx, d: &ast::Decl) -> Option<Plant> {
    let kind_name = d.name.as_ref().map(|n| n.name.as_str()).unwrap_or("");
    let (kind, schema, model, limits) = match kind_name {
        "cartesian" => (
            PlantKind::Cartesian,
            decls::CARTESIAN,
            decls::MODEL_CARTESIAN,
            decls::LIMITS_CARTESIAN,
        ),
        "two_link" => (
            PlantKind::TwoLink,
            decls::TWO_LINK,
            decls::MODEL_TWO_LINK,
            decls::LIMITS_TWO_LINK,
        ),
        other => {
            let span = d.name.as_ref().map(|n| n.span).unwrap_or(d.kind_span);
            let help = crate::model::text::did_you_mean(other, ["cartesian", "two_link"], || {
                "plants: `cartesian` (6-DOF rigid body) and `two_link` (planar arm of Fig. 7-3)"
                    .into()
            });
            ctx.diags.push(
                Diagnostic::new(rules::UNRESOLVED, span, format!("unknown plant `{other}`"))
                    .help(help),
            );
            return None;
        }
    };
    let c = decls::check(
        &d.props,
        schema,
        &[("model", model), ("limits", limits)],
        &format!("plant {kind_name}"),
        d.kind_span
            .to(d.name.as_ref().map(|n| n.span).unwrap_or(d.kind_span)),
        &mut ctx.ev(),
    );
    let mass = match kind {
        PlantKind::Cartesian => decls::uncertain("mass", &c, c.blocks.get("model"), &mut ctx.ev())?,
        PlantKind::TwoLink => {
            let m: f64 = c.params.get("link_masses")?.iter().sum();
            let model = c.blocks.get("model");
            let est = model
                .and_then(|x| x.params.get("link_masses"))
                .map(|v| v.iter().sum())
                .unwrap_or(m);
            let bounds = [Some(&c), model]
                .into_iter()
                .flatten()
                .find_map(|x| x.estimates.get("link_masses").and_then(|e| e.bounds))
                .unwrap_or([1.0, 1.0]);
            Uncertain {
                value: m,
                estimate: est,
                ratio_bounds: bounds,
            }
        }
    };
    let params = merged(&c);
    let lim = |k: &str| {
        params
            .scalar(&format!("limits.{k}"))
            .unwrap_or(f64::INFINITY)
    };
    // a two-link arm's `limits.torque` are joint torques (they reach the end
    // effector through Jᵀ at a configuration), not an end-effector torque limit
    let torque_limit = if kind == PlantKind::Cartesian {
        lim("torque")
    } else {
        f64::INFINITY
    };
    Some(Plant {
        kind,
        mass,
        force_limit: lim("force"),
        torque_limit,
        params,
        span: d.span,
    })
}

fn environment(ctx: &mut Ctx, d: &ast::Decl) -> Option<Environment> {
    let Some(name) = &d.name else {
        ctx.diags.push(
            Diagnostic::new(
                rules::MISSING,
                d.kind_span,
                "an environment needs a name".to_string(),
            )
            .help("write `environment hole { ... }` or `environment board: plane { ... }`"),
        );
        return None;
    };
    let ty = d.type_name.as_ref().unwrap_or(name);
    let Some((_, kind)) = decls::ENV_KINDS.iter().find(|(n, _)| *n == ty.name) else {
        let kinds: Vec<&str> = decls::ENV_KINDS.iter().map(|k| k.0).collect();
        let help = match (
            d.type_name.is_some(),
            crate::model::text::suggest(&ty.name, kinds.iter().copied()),
        ) {
            (_, Some(s)) => format!("did you mean `{s}`?"),
            (false, None) => format!(
                "give the kind after a colon: `environment {}: plane {{ ... }}`; kinds: {}",
                name.name,
                kinds.join(", ")
            ),
            (true, None) => format!("kinds: {}", kinds.join(", ")),
        };
        ctx.diags.push(
            Diagnostic::new(
                rules::UNRESOLVED,
                ty.span,
                format!("unknown environment kind `{}`", ty.name),
            )
            .help(help),
        );
        return None;
    };
    let c = decls::check(
        &d.props,
        decls::env_schema(*kind),
        &[],
        &format!("environment `{}`", name.name),
        name.span,
        &mut ctx.ev(),
    );
    let stiffness = decls::uncertain("stiffness", &c, None, &mut ctx.ev())?;
    let curve = match (c.curves.get("curve_x"), c.curves.get("curve_y")) {
        (Some(x), Some(y)) => Some(Curve {
            x: x.clone(),
            y: y.clone(),
        }),
        _ => None,
    };
    let env = Environment {
        name: name.name.clone(),
        kind: *kind,
        stiffness,
        params: c.params,
        curve,
        span: d.span,
    };
    if *kind == EnvKind::Surface && frames::surface_geometry(&env).is_none() {
        ctx.diags.push(
            Diagnostic::new(
                rules::FRAME,
                name.span,
                format!("the curve of `{}` has no tangent at its start", name.name),
            )
            .help("the curve's derivative (x'(s), y'(s)) must be non-zero where the task starts"),
        );
        return None;
    }
    if *kind == EnvKind::Crank
        && let (Some(a), Some(z)) = (env.params.vec3("axis"), env.params.vec3("zero"))
        && (a[0] * z[0] + a[1] * z[1] + a[2] * z[2]).abs() > 0.999
    {
        ctx.diags.push(
            Diagnostic::new(
                rules::FRAME,
                env.params.spans["zero"],
                "the crank's `zero` direction is along its axis".to_string(),
            )
            .help("give a direction perpendicular to the axis"),
        );
        return None;
    }
    Some(env)
}

fn tool(ctx: &mut Ctx, d: &ast::Decl) -> Option<Tool> {
    let Some(name) = &d.name else {
        ctx.diags.push(
            Diagnostic::new(
                rules::MISSING,
                d.kind_span,
                "a tool needs a name".to_string(),
            )
            .help("write `tool peg { start [0, 0, 10] mm }`"),
        );
        return None;
    };
    let c = decls::check(
        &d.props,
        decls::TOOL,
        &[],
        &format!("tool `{}`", name.name),
        name.span,
        &mut ctx.ev(),
    );
    let start = c.params.vec3("start")?;
    let [roll, pitch, yaw] = c.params.vec3("orientation").unwrap_or([0.0; 3]);
    let r = nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw);
    let m = r.matrix();
    Some(Tool {
        name: name.name.clone(),
        params: c.params,
        start,
        rotation: std::array::from_fn(|j| std::array::from_fn(|i| m[(i, j)])),
        span: d.span,
    })
}

fn analyze_task(file: &SourceFile, t: &ast::Task) -> (Option<CheckedTask>, Vec<Diagnostic>) {
    let mut ctx = Ctx {
        file,
        diags: Vec::new(),
        envs: Vec::new(),
        tools: Vec::new(),
        failed: Vec::new(),
    };
    let doc = (!t.docs.is_empty()).then(|| {
        t.docs
            .iter()
            .map(|d| d.value.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    });

    let of = |k: ast::DeclKind| t.decls.iter().filter(move |d| d.kind == k);
    let single = |ctx: &mut Ctx, k: ast::DeclKind, required: bool| -> Option<&ast::Decl> {
        let all: Vec<&ast::Decl> = of(k).collect();
        for extra in all.iter().skip(1) {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DUPLICATE,
                    extra.kind_span,
                    format!("a second `{}` block", k.keyword()),
                )
                .label(all[0].kind_span, "first one here")
                .help(format!("a task has one `{}`", k.keyword())),
            );
        }
        if all.is_empty() && required {
            ctx.diags.push(
                Diagnostic::new(
                    rules::MISSING,
                    t.name.span,
                    format!("task `{}` has no `{}` block", t.name.name, k.keyword()),
                )
                .help(match k {
                    ast::DeclKind::Plant => {
                        "add `plant cartesian { mass 1 kg; inertia [0.01, 0.01, 0.01] kg*m^2 }`"
                    }
                    _ => "add `control { rate 1 kHz }`",
                }),
            );
        }
        all.first().copied()
    };
    let plant_decl = single(&mut ctx, ast::DeclKind::Plant, true);
    let plant = plant_decl.and_then(|d| plant(&mut ctx, d));
    let control = single(&mut ctx, ast::DeclKind::Control, true).and_then(|d| {
        if let Some(n) = &d.name {
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNKNOWN_PROPERTY,
                    n.span,
                    "`control` takes no name".to_string(),
                )
                .help("write `control { rate 1 kHz }`"),
            );
        }
        let c = decls::check(
            &d.props,
            decls::CONTROL,
            &[],
            "control",
            d.kind_span,
            &mut ctx.ev(),
        );
        c.params.scalar("rate").map(|rate_hz| Control { rate_hz })
    });
    let sensor = single(&mut ctx, ast::DeclKind::Sensor, false).map(|d| {
        let name = d
            .name
            .as_ref()
            .map(|n| n.name.clone())
            .unwrap_or_else(|| "wrench".into());
        if name != "wrench" {
            let span = d.name.as_ref().map(|n| n.span).unwrap_or(d.kind_span);
            ctx.diags.push(
                Diagnostic::new(rules::UNRESOLVED, span, format!("unknown sensor `{name}`"))
                    .help("the sensor is `sensor wrench { ... }` (a wrist force/torque sensor)"),
            );
        }
        let c = decls::check(
            &d.props,
            decls::SENSOR,
            &[],
            "sensor wrench",
            d.kind_span,
            &mut ctx.ev(),
        );
        Sensor {
            name,
            params: c.params,
            span: d.span,
        }
    });
    duplicate_names(
        &mut ctx,
        "environment",
        of(ast::DeclKind::Environment).filter_map(|d| d.name.as_ref()),
    );
    duplicate_names(
        &mut ctx,
        "tool",
        of(ast::DeclKind::Tool).filter_map(|d| d.name.as_ref()),
    );
    for d in of(ast::DeclKind::Environment) {
        match environment(&mut ctx, d) {
            Some(e) => ctx.envs.push(e),
            None => ctx.failed.extend(d.name.as_ref().map(|n| n.name.clone())),
        }
    }
    for d in of(ast::DeclKind::Tool) {
        match tool(&mut ctx, d) {
            Some(x) => ctx.tools.push(x),
            None => ctx.failed.extend(d.name.as_ref().map(|n| n.name.clone())),
        }
    }

    duplicate_names(&mut ctx, "frame", t.frames.iter().map(|f| &f.name));
    let mut referenced = Vec::new();
    let mut frames = Vec::new();
    let mut frame_ok = true;
    for f in &t.frames {
        match frames::frame(&mut ctx, f, &mut referenced) {
            Some(fr) => frames.push(fr),
            None => frame_ok = false,
        }
    }
    if t.frames.is_empty() {
        ctx.diags.push(
            Diagnostic::new(rules::MISSING, t.name.span, format!("task `{}` has no compliance frame", t.name.name))
                .help("add `frame task { origin TOOL.tip; z along ENV.axis }`: the frame in which each axis is a pure motion or force problem (section 7.1)"),
        );
    }

    duplicate_names(&mut ctx, "phase", t.phases.iter().map(|p| &p.name));
    let rate = control.as_ref().map(|c| c.rate_hz);
    let mut used_frames = vec![false; t.frames.len()];
    let mut phases_out = Vec::new();
    let mut all_guards = Vec::new();
    for ph in &t.phases {
        if phases::TERMINAL.contains(&ph.name.name.as_str()) {
            ctx.diags.push(
                Diagnostic::new(rules::DUPLICATE, ph.name.span, format!("`{}` is a built-in terminal phase", ph.name.name))
                    .help("choose another name; transitions go to `done` or `fail` without declaring them"),
            );
        }
        let frame_idx = match ph.frames.first() {
            Some(id) => match t.frames.iter().position(|f| f.name.name == id.name) {
                Some(i) => Some(i),
                None => {
                    let names: Vec<&str> = t.frames.iter().map(|f| f.name.name.as_str()).collect();
                    let help = crate::model::text::did_you_mean(&id.name, names.iter().copied(), || {
                        format!("frames: {}", names.join(", "))
                    });
                    ctx.diags.push(
                        Diagnostic::new(
                            rules::UNRESOLVED,
                            id.span,
                            format!("no frame named `{}`", id.name),
                        )
                        .help(help),
                    );
                    None
                }
            },
            None => (!t.frames.is_empty()).then_some(0),
        };
        if let Some(i) = frame_idx {
            used_frames[i] = true;
        }
        let frame = frame_idx
            .and_then(|i| frames.iter().find(|f| f.name == t.frames[i].name.name))
            .cloned();
        let controller = gains::controller(&mut ctx, ph);
        let rows = constraints::phase_rows(&mut ctx, ph);
        let g = gains::gains(
            &mut ctx,
            ph,
            rate,
            plant.as_ref().map(inertia_estimate).unwrap_or([1.0; 6]),
        );
        let guards = phases::guards(&mut ctx, ph, plant.as_ref(), frame.as_ref());
        let force_controlled = rows
            .wrench
            .iter()
            .any(|r| r.origin == Origin::Artificial && r.coef[..3].iter().any(|c| *c != 0.0));
        if rows.ok
            && force_controlled
            && !controller.is_impedance()
            && let (Some(p), Some(rate)) = (&plant, rate)
        {
            gains::check_force_loop(&mut ctx, ph, p, &g, rate);
        }
        if let Some(fi) = frame_idx {
            phases_out.push(Phase {
                name: ph.name.name.clone(),
                doc: (!ph.docs.is_empty()).then(|| {
                    ph.docs
                        .iter()
                        .map(|d| d.value.as_str())
                        .collect::<Vec<_>>()
                        .join("\n")
                }),
                frame: fi,
                controller,
                motion: rows.motion,
                wrench: rows.wrench,
                paths: rows.paths,
                sticks: rows.sticks,
                gains: g,
                transitions: guards.transitions.clone(),
                timeout: guards.timeout.clone(),
                aborts: guards.aborts.clone(),
                span: ph.span,
            });
        }
        all_guards.push(guards);
    }
    phases::graph(&mut ctx, &t.phases, &all_guards, t.name.span);
    let expectations = phases::expectations(&mut ctx, &t.expects, &t.phases);

    // unused declarations
    for (f, used) in t.frames.iter().zip(&used_frames) {
        if !used && !t.phases.is_empty() {
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNUSED,
                    f.name.span,
                    format!("frame `{}` is never used", f.name.name),
                )
                .help(format!(
                    "use it with `frame {}` in a phase, or remove it",
                    f.name.name
                )),
            );
        }
    }
    if ctx.tools.len() > 1 {
        for tl in ctx.tools.clone() {
            if !referenced.contains(&tl.name) {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::UNUSED,
                        tl.span,
                        format!("tool `{}` is never referenced", tl.name),
                    )
                    .help("refer to it in a frame (`origin TOOL.tip`) or remove it"),
                );
            }
        }
    }
    if let Some(s) = &sensor {
        let reads_wrench = |c: &Condition| condition_reads_wrench(c);
        let used = phases_out.iter().any(|p| {
            p.wrench.iter().any(|r| r.origin == Origin::Artificial)
                || p.transitions
                    .iter()
                    .chain(&p.aborts)
                    .any(|tr| reads_wrench(&tr.when))
        }) || expectations.iter().any(
            |e| matches!(&e.kind, ExpectKind::Stat { signal, .. } if signal_is_wrench(signal)),
        );
        if !used {
            ctx.diags.push(
                Diagnostic::new(rules::UNUSED, s.span, "the wrench sensor is never used".to_string())
                    .help("no phase controls force or reads it in a guard or expectation: remove the sensor, or use it"),
            );
        }
    }

    // a predictive error (TF0503) still yields the task, for `run` to show the failure
    let has_errors = ctx.diags.iter().any(|d| d.is_structural());
    let task = match (plant, control, has_errors, frame_ok) {
        (Some(plant), Some(control), false, true) => Some(CheckedTask {
            name: t.name.name.clone(),
            doc,
            span: t.span,
            plant,
            control,
            sensor,
            environments: ctx.envs.clone(),
            tools: ctx.tools.clone(),
            frames,
            phases: phases_out,
            expectations,
        }),
        _ => None,
    };
    (task, ctx.diags)
}

/// The controller's diagonal inertia estimate Ĥ in the frame: m̂ on translations,
/// the inertia estimate (or the true inertia scaled by m̂/m) on rotations. For
/// the two-link arm, the total link mass and m̂·l² about the shoulder.
fn inertia_estimate(p: &Plant) -> [f64; 6] {
    let m = p.mass.estimate;
    let scale = m / p.mass.value;
    let rot = match p.kind {
        PlantKind::Cartesian => p
            .params
            .get("model.inertia")
            .map(|v| [v[0], v[1], v[2]])
            .or_else(|| p.params.vec3("inertia").map(|v| v.map(|x| x * scale)))
            // inertia is required: without it the task has errors and never compiles
            .unwrap_or([0.0; 3]),
        PlantKind::TwoLink => {
            let l: f64 = p
                .params
                .get("link_lengths")
                .map(|v| v.iter().sum())
                .unwrap_or(1.0);
            [m * l * l; 3]
        }
    };
    [m, m, m, rot[0], rot[1], rot[2]]
}

fn signal_is_wrench(s: &Signal) -> bool {
    matches!(
        s,
        Signal::Axis {
            var: crate::model::axis::VarKind::Wrench,
            ..
        } | Signal::Norm {
            var: crate::model::axis::VarKind::Wrench,
            ..
        }
    )
}

fn condition_reads_wrench(c: &Condition) -> bool {
    match c {
        Condition::Compare { signal, .. } => signal_is_wrench(signal),
        Condition::And { all } => all.iter().any(condition_reads_wrench),
        Condition::Or { any } => any.iter().any(condition_reads_wrench),
    }
}
