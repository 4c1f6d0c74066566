//! Compliance frames (section 7.1): origin, axes and how they move.
//!
//! Axes may be given one, two or three at a time; missing ones are completed
//! by the right-hand rule (z = x × y, x = y × z, y = z × x). With one axis,
//! the next axis in x → y → z order is the first world axis not parallel to it,
//! made orthogonal. A frame whose axes follow a moving feature (the tool, a
//! crank's handle, a surface's tangent) is time-varying; its artifact carries
//! the start rotation plus the rule to update it.

use super::Ctx;
use crate::diagnostic::Diagnostic;
use crate::model::spec::perpendicular;
use crate::model::task::*;
use crate::model::units::Dim;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{Expr, ExprKind, FrameDecl};
use nalgebra::{Matrix3, Vector3};

/// What a feature moves with.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Source {
    Fixed,
    Tool(ToolId),
    /// Turns with a crank or a hinge.
    Revolute(EnvId),
    /// Slides with a slider's handle.
    Slider(EnvId),
    Surface(EnvId),
}

pub(super) enum Feature {
    Point(Vector3<f64>, Source),
    Dir(Vector3<f64>, Source),
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Resolve `name.feature` against environments and tools.
pub(super) fn feature(ctx: &mut Ctx, e: &Expr, used: &mut Vec<String>) -> Option<Feature> {
    let ExprKind::Path(parts) = &e.kind else {
        return None;
    };
    if parts.len() != 2 {
        return None;
    }
    let (owner, feat) = (&parts[0].name, &parts[1].name);
    if let Some((ti, t)) = ctx.tools.iter().enumerate().find(|(_, t)| &t.name == owner) {
        used.push(t.name.clone());
        let out = tool_feature(t, ToolId(ti), feat);
        if out.is_none() {
            let names = &["tip", "axis", "x_axis", "y_axis"];
            bad_feature(ctx, parts[1].span, owner, feat, names);
        }
        return out;
    }
    let Some((ei, env)) = ctx
        .envs
        .iter()
        .enumerate()
        .find(|(_, x)| &x.name == owner)
        .map(|(i, e)| (EnvId(i), e.clone()))
    else {
        if !ctx.failed.contains(owner) {
            // else already reported at its declaration
            unknown_owner(ctx, owner, parts[0].span);
        }
        return None;
    };
    used.push(env.name.clone());
    let (names, out) = env_feature(&env.spec, ei, feat);
    if out.is_none() && !names.contains(&feat.as_str()) {
        bad_feature(ctx, parts[1].span, owner, feat, names);
    }
    out
}

/// A tool's features: its tip at the start, and the axes of its rotation.
fn tool_feature(t: &Tool, id: ToolId, feat: &str) -> Option<Feature> {
    let r = Matrix3::from_fn(|i, j| t.rotation[j][i]);
    let src = Source::Tool(id);
    match feat {
        "tip" => Some(Feature::Point(v3(t.start), src)),
        "axis" | "z_axis" => Some(Feature::Dir(r.column(2).into(), src)),
        "x_axis" => Some(Feature::Dir(r.column(0).into(), src)),
        "y_axis" => Some(Feature::Dir(r.column(1).into(), src)),
        _ => None,
    }
}

/// An environment's feature names, and the one asked for if it has it (a
/// surface's moving features need its start point on the surface).
/// The features of a revolute joint (a crank's or a hinge's): its fixed
/// pivot and axis, and its handle's point, radial and tangent at the start
/// angle (`handle`), which turn with it.
fn revolute_feature(
    position: [f64; 3],
    axis: [f64; 3],
    handle: (Vector3<f64>, Vector3<f64>, Vector3<f64>),
    ei: EnvId,
    feat: &str,
) -> (&'static [&'static str], Option<Feature>) {
    let (radial, point, tangent) = handle;
    let src = Source::Revolute(ei);
    (
        &["position", "axis", "handle", "radial", "tangent"],
        match feat {
            "position" => Some(Feature::Point(v3(position), Source::Fixed)),
            "axis" => Some(Feature::Dir(v3(axis), Source::Fixed)),
            "handle" => Some(Feature::Point(point, src)),
            "radial" => Some(Feature::Dir(radial, src)),
            "tangent" => Some(Feature::Dir(tangent, src)),
            _ => None,
        },
    )
}

fn env_feature(
    spec: &EnvSpec,
    ei: EnvId,
    feat: &str,
) -> (&'static [&'static str], Option<Feature>) {
    let fixed_pt = |v: [f64; 3]| Some(Feature::Point(v3(v), Source::Fixed));
    let fixed_dir = |v: [f64; 3]| Some(Feature::Dir(v3(v), Source::Fixed));
    match spec {
        EnvSpec::Wall(h) => (
            &["position", "normal"],
            match feat {
                "position" => fixed_pt(h.point),
                "normal" => fixed_dir(h.normal),
                _ => None,
            },
        ),
        EnvSpec::Plane(h) => (
            &["point", "normal"],
            match feat {
                "point" => fixed_pt(h.point),
                "normal" => fixed_dir(h.normal),
                _ => None,
            },
        ),
        EnvSpec::Hole(HoleSpec { position, axis, .. })
        | EnvSpec::Screw(ScrewSpec { position, axis, .. }) => (
            &["position", "axis"],
            match feat {
                "position" => fixed_pt(*position),
                "axis" => fixed_dir(*axis),
                _ => None,
            },
        ),
        // a crank and a hinge are the same revolute joint to a frame
        EnvSpec::Crank(k) => revolute_feature(k.position, k.axis, k.handle_at(k.angle), ei, feat),
        EnvSpec::Hinge(k) => revolute_feature(k.position, k.axis, k.handle_at(k.angle), ei, feat),
        EnvSpec::Slider(k) => {
            let handle = v3(k.position) + v3(k.axis).normalize() * k.start;
            (
                &["position", "axis", "handle"],
                match feat {
                    "position" => fixed_pt(k.position),
                    "axis" => fixed_dir(k.axis),
                    "handle" => Some(Feature::Point(handle, Source::Slider(ei))),
                    _ => None,
                },
            )
        }
        EnvSpec::Surface(sf) => {
            let src = Source::Surface(ei);
            let g = sf.at(sf.start);
            (
                &["origin", "point", "tangent", "normal", "plane_normal"],
                match (feat, g) {
                    ("origin", _) => fixed_pt(sf.origin),
                    ("point", Some(g)) => Some(Feature::Point(g.point, src)),
                    ("tangent", Some(g)) => Some(Feature::Dir(g.tangent, src)),
                    ("normal", Some(g)) => Some(Feature::Dir(g.normal, src)),
                    ("plane_normal", Some(_)) => {
                        Some(Feature::Dir(sf.plane_normal().into_inner(), Source::Fixed))
                    }
                    _ => None,
                },
            )
        }
    }
}

fn unknown_owner(ctx: &mut Ctx, owner: &str, span: Span) {
    let mut names: Vec<&str> = ctx.envs.iter().map(|e| e.name.as_str()).collect();
    names.extend(ctx.tools.iter().map(|t| t.name.as_str()));
    ctx.diags.push(
        Diagnostic::new(
            rules::UNRESOLVED,
            span,
            format!("no environment or tool named `{owner}`"),
        )
        .did_you_mean(owner, names.iter().copied(), || {
            let list = if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            };
            format!("declared environments and tools: {list}")
        }),
    );
}

fn bad_feature(ctx: &mut Ctx, span: Span, owner: &str, feat: &str, names: &[&str]) {
    // the span is the feature's: the fix replaces it alone
    let d = Diagnostic::new(
        rules::UNRESOLVED,
        span,
        format!("`{owner}` has no feature `{feat}`"),
    );
    ctx.diags.push(
        match crate::model::text::suggest(feat, names.iter().copied()) {
            Some(s) => d
                .help(format!("did you mean `{owner}.{s}`?"))
                .replace_with(s),
            None => d.help(format!("`{owner}` has: {}", names.join(", "))),
        },
    );
}

/// A point: a feature or a constant vector (fixed in the world).
fn point(ctx: &mut Ctx, e: &Expr, used: &mut Vec<String>) -> Option<(Vector3<f64>, Source)> {
    if matches!(&e.kind, ExprKind::Path(p) if p.len() == 2) {
        return match feature(ctx, e, used)? {
            Feature::Point(p, s) => Some((p, s)),
            Feature::Dir(..) => {
                ctx.diags.push(
                    Diagnostic::new(rules::DIMENSION, e.span, "expected a point, found a direction".to_string())
                        .help("points are `tool.tip`, `hole.position`, `crank.handle`, `surface.point` or `[x, y, z] mm`"),
                );
                None
            }
        };
    }
    let v = ctx.ev().vector(e, 3, Dim::LENGTH, "origin")?;
    Some((Vector3::new(v[0], v[1], v[2]), Source::Fixed))
}

fn direction(ctx: &mut Ctx, e: &Expr, used: &mut Vec<String>) -> Option<(Vector3<f64>, Source)> {
    // `-board.normal`: a fixed feature's direction, reversed
    if let ExprKind::Neg(inner) = &e.kind
        && matches!(&inner.kind, ExprKind::Path(p) if p.len() == 2)
    {
        let (d, source) = direction(ctx, inner, used)?;
        if !matches!(source, Source::Fixed) {
            ctx.diags.push(
                Diagnostic::new(
                    rules::FRAME,
                    e.span,
                    "a moving feature's direction cannot be reversed".to_string(),
                )
                .help("give the axis along the feature itself and choose the other axes so the frame stays right-handed"),
            );
            return None;
        }
        return Some((-d, source));
    }
    if matches!(&e.kind, ExprKind::Path(p) if p.len() == 2) {
        return match feature(ctx, e, used)? {
            Feature::Dir(d, s) => Some((d, s)),
            Feature::Point(..) => {
                ctx.diags.push(
                    Diagnostic::new(rules::DIMENSION, e.span, "expected a direction, found a point".to_string())
                        .help("directions are `hole.axis`, `board.normal`, `crank.tangent`, `tool.axis` or `[x, y, z]`"),
                );
                None
            }
        };
    }
    let v = ctx.ev().vector(e, 3, Dim::NONE, "axis")?;
    Some((Vector3::new(v[0], v[1], v[2]), Source::Fixed))
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

pub(super) fn frame(ctx: &mut Ctx, f: &FrameDecl, used: &mut Vec<String>) -> Option<Frame> {
    let mut origin = None;
    let mut reference = None;
    for p in &f.props {
        let Some(e) = p.values.first() else { continue };
        match p.key.name.as_str() {
            "origin" => origin = point(ctx, e, used),
            "reference" => reference = point(ctx, e, used).map(|(p, _)| p),
            other => {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::UNKNOWN_PROPERTY,
                        p.key.span,
                        format!("frame has no property `{other}`"),
                    )
                    .did_you_mean(other, ["origin", "reference"], || {
                        "a frame takes `origin`, `reference` and `x|y|z along DIRECTION`".into()
                    }),
                );
            }
        }
    }
    if !f.props.iter().any(|p| p.key.name == "origin") {
        ctx.diags.push(
            Diagnostic::new(rules::MISSING, f.name.span, format!("frame `{}` has no `origin`", f.name.name))
                .help("add `origin TOOL.tip` (the compliance centre, usually the contact point) or `origin [x, y, z] mm`"),
        );
    }
    let mut given: [Option<(Vector3<f64>, Source, Span)>; 3] = [None, None, None];
    let mut ok = true;
    for a in &f.axes {
        if let Some((_, _, prev)) = &given[a.axis] {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DUPLICATE,
                    a.span,
                    format!("axis `{}` is given twice", AXIS_NAMES[a.axis]),
                )
                .label(*prev, "first given here")
                .help("give each axis once; missing axes follow from the right-hand rule"),
            );
            ok = false;
            continue;
        }
        match direction(ctx, &a.dir, used) {
            Some((d, _)) if d.norm() < 1e-12 => {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::FRAME,
                        a.dir.span,
                        format!("axis `{}` is degenerate (zero length)", AXIS_NAMES[a.axis]),
                    )
                    .help("give a non-zero direction"),
                );
                ok = false;
            }
            Some((d, s)) => given[a.axis] = Some((d.normalize(), s, a.span)),
            None => ok = false,
        }
    }
    let (origin, origin_src) = origin?;
    if !ok {
        return None;
    }
    let axes = complete(ctx, f, &given)?;
    let rot = Matrix3::from_columns(&axes);
    let axes_rule = axes_rule(ctx, f, &given)?;
    let origin_rule = match origin_src {
        Source::Fixed => OriginRule::Fixed,
        Source::Tool(tool) => OriginRule::Tool { tool },
        Source::Revolute(environment) | Source::Slider(environment) => {
            OriginRule::Handle { environment }
        }
        Source::Surface(environment) => OriginRule::Surface { environment },
    };
    Some(Frame {
        name: f.name.name.clone(),
        origin: origin.into(),
        rotation: std::array::from_fn(|j| std::array::from_fn(|i| rot[(i, j)])),
        origin_rule,
        axes_rule,
        reference: reference.map(Into::into).unwrap_or([0.0; 3]),
        span: f.span,
    })
}

fn complete(
    ctx: &mut Ctx,
    f: &FrameDecl,
    g: &[Option<(Vector3<f64>, Source, Span)>; 3],
) -> Option<[Vector3<f64>; 3]> {
    let d: Vec<Option<Vector3<f64>>> = g.iter().map(|x| x.as_ref().map(|(v, ..)| *v)).collect();
    let span = |i: usize| g[i].as_ref().map(|x| x.2).unwrap_or(f.name.span);
    for (i, j) in [(0, 1), (1, 2), (0, 2)] {
        if let (Some(a), Some(b)) = (d[i], d[j]) {
            let c = a.dot(&b);
            if c.abs() > 1e-6 {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::FRAME,
                        span(j),
                        format!(
                            "axes `{}` and `{}` are not orthogonal: they are {:.2}° apart",
                            AXIS_NAMES[i],
                            AXIS_NAMES[j],
                            c.clamp(-1.0, 1.0).acos().to_degrees()
                        ),
                    )
                    .label(span(i), format!("`{}` given here", AXIS_NAMES[i]))
                    .help("a compliance frame is orthonormal: give orthogonal axes, or give one and let the right-hand rule complete the rest"),
                );
                return None;
            }
        }
    }
    let axes = match (d[0], d[1], d[2]) {
        (Some(x), Some(y), Some(z)) => {
            if x.cross(&y).dot(&z) < 0.0 {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::FRAME,
                        span(2),
                        format!("frame `{}` is left-handed: z = −(x × y)", f.name.name),
                    )
                    .label(span(0), "x given here")
                    .label(span(1), "y given here")
                    .help("flip one axis, or drop `z` and let the right-hand rule give z = x × y"),
                );
                return None;
            }
            [x, y, z]
        }
        (Some(x), Some(y), None) => [x, y, x.cross(&y)],
        (None, Some(y), Some(z)) => [y.cross(&z), y, z],
        (Some(x), None, Some(z)) => [x, z.cross(&x), z],
        (None, None, None) => [Vector3::x(), Vector3::y(), Vector3::z()],
        (x, y, z) => {
            // one axis: the next one (cyclically) from the first non-parallel world axis
            let (k, a) = [(0, x), (1, y), (2, z)]
                .into_iter()
                .find_map(|(k, v)| v.map(|v| (k, v)))?;
            let next = perpendicular(&a);
            let mut out = [Vector3::zeros(); 3];
            out[k] = a;
            out[(k + 1) % 3] = next;
            out[(k + 2) % 3] = a.cross(&next);
            out
        }
    };
    Some(axes)
}

fn axes_rule(
    ctx: &mut Ctx,
    f: &FrameDecl,
    g: &[Option<(Vector3<f64>, Source, Span)>; 3],
) -> Option<AxesRule> {
    let moving: Vec<&(Vector3<f64>, Source, Span)> = g
        .iter()
        .flatten()
        .filter(|x| x.1 != Source::Fixed)
        .collect();
    let Some(first) = moving.first() else {
        return Some(AxesRule::Fixed);
    };
    if let Some(other) = moving.iter().find(|m| m.1 != first.1) {
        ctx.diags.push(
            Diagnostic::new(rules::FRAME, other.2, format!("frame `{}` follows two different moving features", f.name.name))
                .label(first.2, "this axis moves differently")
                .help("let the frame's axes follow one moving feature; give the others fixed only if they stay orthogonal to it"),
        );
        return None;
    }
    let (rule, spin) = match &first.1 {
        Source::Tool(t) => (AxesRule::Tool { tool: *t }, None),
        Source::Revolute(e) => {
            let a = match &ctx.envs.get(e.0)?.spec {
                EnvSpec::Crank(k) => v3(k.axis),
                EnvSpec::Hinge(h) => v3(h.axis),
                _ => return None,
            };
            (
                AxesRule::Revolute {
                    environment: *e,
                    axis: a.into(),
                },
                Some(a),
            )
        }
        Source::Surface(e) => {
            let EnvSpec::Surface(sf) = &ctx.envs.get(e.0)?.spec else {
                return None;
            };
            let pn = sf.plane_normal().into_inner();
            (
                AxesRule::Surface {
                    environment: *e,
                    axis: pn.into(),
                },
                Some(pn),
            )
        }
        // a slider's handle translates: its directions do not turn
        Source::Slider(_) => (AxesRule::Fixed, None),
        Source::Fixed => unreachable!("filtered"),
    };
    // a fixed axis next to a rotating one must lie along the rotation axis, else
    // the frame stops being orthonormal as it turns
    if let Some(spin) = spin {
        for (i, x) in g.iter().enumerate() {
            if let Some((v, Source::Fixed, sp)) = x
                && v.cross(&spin).norm() > 1e-6
            {
                ctx.diags.push(
                    Diagnostic::new(rules::FRAME, *sp, format!("axis `{}` is fixed but the frame turns about another axis", AXIS_NAMES[i]))
                        .label(first.2, "this axis turns")
                        .help("a fixed axis of a turning frame must be its rotation axis; drop it and let the right-hand rule complete the frame"),
                );
                return None;
            }
        }
    } else if g.iter().flatten().any(|x| x.1 == Source::Fixed) {
        let fixed = g.iter().flatten().find(|x| x.1 == Source::Fixed)?;
        ctx.diags.push(
            Diagnostic::new(
                rules::FRAME,
                fixed.2,
                "this axis is fixed in the world while another turns with the tool".to_string(),
            )
            .label(first.2, "attached to the tool")
            .help("attach all axes to the tool, or all to the world"),
        );
        return None;
    }
    Some(rule)
}
