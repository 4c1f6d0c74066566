//! The resolver: one task's AST → its declarations as typed specs, its frames,
//! and per phase the constraint rows, gains and guards, all in SI with every
//! name resolved. Resolution errors (syntax of values, units, unknown names,
//! schemas, duplicates, frames that cannot be built) are reported here, each
//! once; what is sound about the resolved task is the lints' to say.

use super::constraints::{self, PhaseRows};
use super::guards::{self, Names, PhaseGuards, TERMINAL};
use super::{Ctx, expect, facts, frames, gains, specs};
use crate::diagnostic::Diagnostic;
use crate::model::spec::Uncertain;
use crate::model::task::*;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast;
use std::collections::BTreeMap;

/// A task as the resolver leaves it: every part that resolved, aligned with
/// the AST (frames and phases by declaration index), for the lints to read.
pub(super) struct Resolved<'a> {
    pub(super) ast: &'a ast::Task,
    pub(super) doc: Option<String>,
    pub(super) world: World,
    pub(super) plant: Option<Plant>,
    pub(super) control: Option<Control>,
    pub(super) sensor: Option<Sensor>,
    pub(super) envs: Vec<Environment>,
    pub(super) tools: Vec<Tool>,
    /// Per declared frame; `None` where it could not be built.
    pub(super) frames: Vec<Option<Frame>>,
    pub(super) phases: Vec<ResolvedPhase<'a>>,
    pub(super) expectations: Vec<Expectation>,
    /// Tools a frame refers to.
    pub(super) referenced_tools: Vec<String>,
    /// Uncertain values with a declared bound, and where the bound was written (TF0506).
    pub(super) bounded: Vec<(&'static str, Uncertain, Span)>,
}

pub(super) struct ResolvedPhase<'a> {
    pub(super) ast: &'a ast::PhaseDecl,
    /// The phase's frame (by declaration index), when it names one that exists.
    pub(super) frame: Option<FrameId>,
    pub(super) controller: ControllerKind,
    pub(super) rows: PhaseRows,
    /// The algebra of the rows, when they resolved.
    pub(super) algebra: Option<facts::Algebra>,
    pub(super) gains: Gains,
    pub(super) guards: PhaseGuards,
    /// The environments the phase touches (empty: not known, all apply).
    pub(super) contacts: Vec<EnvId>,
    pub(super) limits: PhaseLimits,
}

impl ResolvedPhase<'_> {
    /// Six well-posed motion and wrench rows.
    pub(super) fn rows_ok(&self) -> bool {
        self.algebra.as_ref().is_some_and(facts::Algebra::is_clean)
    }

    /// The directions (frame axes) of the phase's commanded force rows:
    /// each artificial wrench row's force part, where it has one.
    pub(super) fn force_directions(&self) -> Vec<[f64; 3]> {
        self.rows
            .wrench
            .iter()
            .filter(|w| w.origin == Origin::Artificial)
            .map(|w| [w.coef[0], w.coef[1], w.coef[2]])
            .filter(|d| d.iter().any(|c| *c != 0.0))
            .collect()
    }

    /// The phase commands a force (an artificial row on forces).
    pub(super) fn force_controlled(&self) -> bool {
        self.rows
            .wrench
            .iter()
            .any(|r| r.origin == Origin::Artificial && r.coef[..3].iter().any(|c| *c != 0.0))
    }
}

impl Resolved<'_> {
    /// The frame a phase uses, when it was built.
    pub(super) fn frame_of(&self, p: &ResolvedPhase) -> Option<&Frame> {
        p.frame.and_then(|f| self.frames[f.0].as_ref())
    }

    /// The environments a phase's contact checks apply to: its contacts, or
    /// every environment when they are not known.
    pub(super) fn contacts_of<'s>(
        &'s self,
        p: &'s ResolvedPhase,
    ) -> impl Iterator<Item = &'s Environment> + 's {
        self.envs
            .iter()
            .enumerate()
            .filter(move |(i, _)| p.contacts.is_empty() || p.contacts.contains(&EnvId(*i)))
            .map(|(_, e)| e)
    }

    /// The checked task, when everything resolved (the lints' errors decide
    /// separately whether it may be compiled).
    pub(super) fn into_task(self) -> Option<CheckedTask> {
        let frames: Option<Vec<Frame>> = self.frames.into_iter().collect();
        let phases: Option<Vec<Phase>> = self
            .phases
            .into_iter()
            .map(|p| {
                Some(Phase {
                    name: p.ast.name.name.clone(),
                    doc: docs(&p.ast.docs),
                    frame: p.frame?,
                    controller: p.controller,
                    motion: p.rows.motion,
                    wrench: p.rows.wrench,
                    paths: p.rows.paths,
                    sticks: p.rows.sticks,
                    gains: p.gains,
                    transitions: p.guards.transitions,
                    timeout: p.guards.timeout,
                    aborts: p.guards.aborts,
                    contacts: p.contacts,
                    limits: p.limits,
                    span: p.ast.span,
                })
            })
            .collect();
        Some(CheckedTask {
            name: self.ast.name.name.clone(),
            doc: self.doc,
            world: self.world,
            plant: self.plant?,
            control: self.control?,
            sensor: self.sensor,
            environments: self.envs,
            tools: self.tools,
            frames: frames?,
            phases: phases?,
            expectations: self.expectations,
        })
    }
}

fn docs(d: &[ast::StrLit]) -> Option<String> {
    (!d.is_empty()).then(|| {
        d.iter()
            .map(|d| d.value.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    })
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

/// The one block of a kind (later ones are duplicates); a missing required one
/// is reported.
fn single<'a>(
    ctx: &mut Ctx,
    t: &'a ast::Task,
    k: ast::DeclKind,
    required: bool,
) -> Option<&'a ast::Decl> {
    let all: Vec<&ast::Decl> = t.decls.iter().filter(|d| d.kind == k).collect();
    for extra in all.iter().skip(1) {
        ctx.second(
            extra.kind_span,
            all[0].kind_span,
            format!("a second `{}` block", k.keyword()),
            format!("a task has one `{}`", k.keyword()),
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
}

/// Resolve one task.
pub(super) fn task<'a>(ctx: &mut Ctx, t: &'a ast::Task) -> Resolved<'a> {
    let of = |k: ast::DeclKind| t.decls.iter().filter(move |d| d.kind == k);
    let plant = single(ctx, t, ast::DeclKind::Plant, true).and_then(|d| specs::plant(ctx, d));
    let control = single(ctx, t, ast::DeclKind::Control, true).and_then(|d| specs::control(ctx, d));
    let sensor = single(ctx, t, ast::DeclKind::Sensor, false).map(|d| specs::sensor(ctx, d));
    let world = single(ctx, t, ast::DeclKind::World, false)
        .map(|d| specs::world(ctx, d))
        .unwrap_or_default();
    duplicate_names(
        ctx,
        "environment",
        of(ast::DeclKind::Environment).filter_map(|d| d.name.as_ref()),
    );
    duplicate_names(
        ctx,
        "tool",
        of(ast::DeclKind::Tool).filter_map(|d| d.name.as_ref()),
    );
    for d in of(ast::DeclKind::Tool) {
        match specs::tool(ctx, d) {
            Some(x) => ctx.tools.push(x),
            None => ctx.failed.extend(d.name.as_ref().map(|n| n.name.clone())),
        }
    }
    if of(ast::DeclKind::Tool).next().is_none() {
        ctx.diags.push(
            Diagnostic::new(
                rules::MISSING,
                t.name.span,
                format!("task `{}` declares no tool", t.name.name),
            )
            .help("the simulator moves a tool: add `tool probe { start [0, 0, 10] mm }` (its start is where the plant holds it)"),
        );
    }
    // what a grip's default damping is critical against: the tool body behind
    // a wrist, else the plant
    let gripping_mass = match ctx.tools.first() {
        Some(t) if t.wrist.is_some() => t.mass,
        _ => plant.as_ref().map_or(1.0, |p| p.mass().value),
    };
    for d in of(ast::DeclKind::Environment) {
        match specs::environment(ctx, d, gripping_mass) {
            Some(e) => ctx.envs.push(e),
            None => ctx.failed.extend(d.name.as_ref().map(|n| n.name.clone())),
        }
    }

    duplicate_names(ctx, "frame", t.frames.iter().map(|f| &f.name));
    let mut referenced_tools = Vec::new();
    let frames: Vec<Option<Frame>> = t
        .frames
        .iter()
        .map(|f| frames::frame(ctx, f, &mut referenced_tools))
        .collect();
    if t.frames.is_empty() {
        ctx.diags.push(
            Diagnostic::new(rules::MISSING, t.name.span, format!("task `{}` has no compliance frame", t.name.name))
                .help("add `frame task { origin TOOL.tip; z along ENV.axis }`: the frame in which each axis is a pure motion or force problem (section 7.1)"),
        );
    }

    duplicate_names(ctx, "phase", t.phases.iter().map(|p| &p.name));
    if t.phases.is_empty() {
        ctx.diags.push(
            Diagnostic::new(
                rules::MISSING,
                t.name.span,
                "the task has no phases".to_string(),
            )
            .help("add `phase NAME { natural ...; artificial ...; until ... -> done }`"),
        );
    }
    let names = Names::new(t.phases.iter().map(|p| p.name.name.as_str()).collect());
    let inertia_hat = plant.as_ref().map_or([1.0; 6], gains::inertia_estimate);
    let phases = t
        .phases
        .iter()
        .map(|ph| phase(ctx, t, ph, &names, inertia_hat, &frames))
        .collect();
    let expectations = expect::expectations(ctx, &t.expects, &names);
    Resolved {
        ast: t,
        doc: docs(&t.docs),
        world,
        plant,
        control,
        sensor,
        envs: std::mem::take(&mut ctx.envs),
        tools: std::mem::take(&mut ctx.tools),
        frames,
        phases,
        expectations,
        referenced_tools,
        bounded: std::mem::take(&mut ctx.bounded),
    }
}

fn phase<'a>(
    ctx: &mut Ctx,
    t: &ast::Task,
    ph: &'a ast::PhaseDecl,
    names: &Names,
    inertia_hat: [f64; 6],
    frames: &[Option<Frame>],
) -> ResolvedPhase<'a> {
    if TERMINAL.contains(&ph.name.name.as_str()) {
        ctx.diags.push(
            Diagnostic::new(
                rules::DUPLICATE,
                ph.name.span,
                format!("`{}` is a built-in terminal phase", ph.name.name),
            )
            .help("choose another name; transitions go to `done` or `fail` without declaring them"),
        );
    }
    let frame = match ph.frames.first() {
        Some(id) => match t.frames.iter().position(|f| f.name.name == id.name) {
            Some(i) => Some(FrameId(i)),
            None => {
                let names: Vec<&str> = t.frames.iter().map(|f| f.name.name.as_str()).collect();
                ctx.diags.push(
                    Diagnostic::new(
                        rules::UNRESOLVED,
                        id.span,
                        format!("no frame named `{}`", id.name),
                    )
                    .did_you_mean(&id.name, names.iter().copied(), || {
                        format!("frames: {}", names.join(", "))
                    }),
                );
                None
            }
        },
        None => (!t.frames.is_empty()).then_some(FrameId(0)),
    };
    let controller = gains::controller(ctx, ph);
    let frame_spec = frame
        .and_then(|FrameId(i)| frames.get(i))
        .and_then(Option::as_ref);
    let rows = constraints::phase_rows(ctx, ph, frame_spec);
    let algebra = rows.resolved.then(|| facts::of(&rows.motion, &rows.wrench));
    let gains = gains::gains(ctx, ph, inertia_hat);
    // `path done` is the instant the path reference reaches the end of the
    // phase's longest-lasting path (the controller walks it at its speed)
    let path_end = rows
        .paths
        .iter()
        .map(|p| p.length / p.speed)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))));
    let guards = guards::guards(ctx, ph, names, path_end);
    let contacts = contacts(ctx, t, ph, frame);
    let limits = limits(ctx, ph);
    ResolvedPhase {
        ast: ph,
        frame,
        controller,
        rows,
        algebra,
        gains,
        guards,
        contacts,
        limits,
    }
}

/// A phase's `limits { speed; rot_speed; deviation; rot_deviation }`.
fn limits(ctx: &mut Ctx, ph: &ast::PhaseDecl) -> PhaseLimits {
    use crate::model::units::Dim;
    let mut out = PhaseLimits::default();
    for (i, block) in ph.limits.iter().enumerate() {
        if i > 0 {
            ctx.second(
                block.span,
                ph.limits[0].span,
                "a second `limits` block in one phase".to_string(),
                "put all of a phase's limits in one block",
            );
            continue;
        }
        for e in &block.entries {
            let ast::PropEntry::Prop(p) = e else {
                if let ast::PropEntry::Block { name, .. } = e {
                    ctx.diags.push(
                        Diagnostic::new(
                            rules::UNKNOWN_PROPERTY,
                            name.span,
                            format!("`{}` is not a phase limit", name.name),
                        )
                        .help("a phase's limits are speed, rot_speed, deviation and rot_deviation"),
                    );
                }
                continue;
            };
            let (slot, dim, what) = match p.key.name.as_str() {
                "speed" => (&mut out.speed, Dim::VELOCITY, "speed"),
                "rot_speed" => (&mut out.rot_speed, Dim::ANGULAR_VELOCITY, "rot_speed"),
                "deviation" => (&mut out.deviation, Dim::LENGTH, "deviation"),
                "rot_deviation" => (&mut out.rot_deviation, Dim::ANGLE, "rot_deviation"),
                other => {
                    ctx.diags.push(
                        Diagnostic::new(
                            rules::UNKNOWN_PROPERTY,
                            p.key.span,
                            format!("`{other}` is not a phase limit"),
                        )
                        .did_you_mean(
                            other,
                            ["speed", "rot_speed", "deviation", "rot_deviation"],
                            || {
                                "a phase's limits are speed [m/s] and rot_speed [rad/s] on the force-controlled axes, deviation [m] and rot_deviation [rad] on the motion axes".to_string()
                            },
                        ),
                    );
                    continue;
                }
            };
            let [value] = p.values.as_slice() else {
                ctx.diags.push(
                    Diagnostic::new(rules::MISSING, p.span, format!("`{what}` takes one value"))
                        .help("write e.g. `limits { speed 20 mm/s; deviation 5 mm }`"),
                );
                continue;
            };
            let Some(v) = ctx.ev().scalar(value, dim, what) else {
                continue;
            };
            if !(v > 0.0 && v.is_finite()) {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        value.span,
                        format!("a phase's `{what}` limit must be positive"),
                    )
                    .help("a limit of zero would stop the axis: leave the limit out for none"),
                );
                continue;
            }
            *slot = Some(v);
        }
    }
    out
}

/// The environment names the `NAME.feature` paths of a frame's axes and
/// origin refer to, in order of first use.
pub(super) fn frame_envs<'t>(decl: &'t ast::FrameDecl, envs: &[Environment]) -> Vec<&'t str> {
    fn owners<'a>(e: &'a ast::Expr, envs: &[Environment], out: &mut Vec<&'a str>) {
        if let ast::ExprKind::Path(p) = &e.kind
            && let [owner, _] = p.as_slice()
            && envs.iter().any(|x| x.name == owner.name)
            && !out.contains(&owner.name.as_str())
        {
            out.push(owner.name.as_str());
        }
        if let ast::ExprKind::Neg(x) = &e.kind {
            owners(x, envs, out);
        }
    }
    let mut out = Vec::new();
    for a in &decl.axes {
        owners(&a.dir, envs, &mut out);
    }
    for p in &decl.props {
        for v in &p.values {
            owners(v, envs, &mut out);
        }
    }
    out
}

/// The environments a phase touches: the ones `touches` names, else the one
/// its `natural from` names, else (hand-written natural constraints) the one
/// environment its frame is built on. Empty when none of these says.
fn contacts(
    ctx: &mut Ctx,
    t: &ast::Task,
    ph: &ast::PhaseDecl,
    frame: Option<FrameId>,
) -> Vec<EnvId> {
    let id = |ctx: &Ctx, name: &str| ctx.envs.iter().position(|e| e.name == name).map(EnvId);
    if !ph.touches.is_empty() {
        let mut out = Vec::new();
        for n in &ph.touches {
            match id(ctx, &n.name) {
                Some(i) => out.push(i),
                None if ctx.failed.contains(&n.name) => {}
                None => ctx.unknown_environment(n),
            }
        }
        return out;
    }
    let [block] = ph.natural.as_slice() else {
        return Vec::new();
    };
    if let Some((path, _)) = &block.from {
        return id(ctx, &path[0].name).into_iter().collect();
    }
    if block.free.is_some() {
        return Vec::new();
    }
    let Some(decl) = frame.and_then(|FrameId(i)| t.frames.get(i)) else {
        return Vec::new();
    };
    match frame_envs(decl, &ctx.envs).as_slice() {
        [one] => id(ctx, one).into_iter().collect(),
        _ => Vec::new(),
    }
}
