//! TF0507 arm-out-of-reach: the two-link arm cannot put its tip where the
//! task says: its `start_angles` put the tip more than 1 mm from the tool's
//! `start` (the simulator refuses such a task), or a phase plans the tip out
//! of the annulus |l₁ − l₂| ≤ |x − base| ≤ l₁ + l₂ the arm reaches, or out
//! of its plane (a world vz, a turn about a horizontal axis). The
//! planned motion is the phase's commanded velocity integrated from the
//! tool's start ([`crate::kernel::two_link::sweep`]) up to the time the phase
//! must end: its timeout, or an earlier `until t >= …` guard. Phases that
//! can end on another guard (a force, a position) are not swept, since the
//! guard may fire before the tip gets far.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::kernel::two_link;
use crate::model::task::{Cmp, Condition, Signal};
use crate::model::text::fmt_num;
use crate::rules;

/// How far the start angles may put the tip from the tool's start \[m\] (the simulator's own check).
const START_GAP: f64 = 1e-3;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    urdf(cx, out);
    let Some((plant, tool, arm)) = super::two_link_arm(r) else {
        return;
    };
    let [l1, l2] = arm.link_lengths;
    let tip = two_link::tip(arm.link_lengths, &two_link::Trig::of(arm.start_angles));
    let at = nalgebra::Vector3::new(tip.x + arm.base[0], tip.y + arm.base[1], arm.base[2]);
    if let Some(d) = start_off_tool(
        plant,
        tool,
        &arm.start_angles,
        "its tip",
        at,
        "set `start_angles` to the inverse kinematics of the tool's start, or move the tool's `start` to the arm's tip".into(),
    ) {
        out.push(d);
        return;
    }
    let base = nalgebra::Vector2::new(arm.base[0], arm.base[1]);
    for p in &r.phases {
        let Some(frame) = r.frame_of(p) else {
            continue;
        };
        if let Some(d) = out_of_plane(p, frame, plant.span) {
            out.push(d);
            continue;
        }
        let Some(until) = must_end_by(p) else {
            continue;
        };
        let points = two_link::sweep(
            tool.start,
            &frame.rotation,
            &p.rows.motion,
            &p.rows.paths,
            until,
        );
        let Some((t, x)) = points.into_iter().find(|(_, x)| {
            let d = (x - base).norm();
            d > l1 + l2 + 1e-9 || d < (l1 - l2).abs() - 1e-9
        }) else {
            continue;
        };
        let d = (x - base).norm();
        let (side, bound) = if d > l1 + l2 {
            ("beyond", format!("l₁ + l₂ = {} m", fmt_num(l1 + l2)))
        } else {
            (
                "within",
                format!("|l₁ − l₂| = {} m", fmt_num((l1 - l2).abs())),
            )
        };
        let moving = super::moving_row(p);
        out.push(
            Diagnostic::new(
                rules::ARM_OUT_OF_REACH,
                moving,
                format!(
                    "phase `{}` plans the arm's tip out of its reach: at t = {} s it is at ({}, {}) m, {} m from the shoulder, {side} {bound}",
                    p.ast.name.name,
                    fmt_num(t),
                    fmt_num(x.x),
                    fmt_num(x.y),
                    fmt_num(d)
                ),
            )
            .label(plant.span, format!(
                "the arm reaches {} m to {} m from its shoulder at ({}, {}) m",
                fmt_num((l1 - l2).abs()),
                fmt_num(l1 + l2),
                fmt_num(base.x),
                fmt_num(base.y)
            ))
            .help("slow or shorten the motion, end the phase sooner, or move the task into the arm's workspace"),
        );
    }
}

/// The planar arm moves its tip in the plane z = base and turns it about z
/// only: a phase commanding a world vz, wx or wy (its motion rows solved for
/// the twist, natural rows at zero, ramps at their end:
/// [`crate::kernel::algebra::commanded_twist`]) asks for what it
/// cannot do.
fn out_of_plane(
    p: &super::super::resolve::ResolvedPhase,
    frame: &crate::model::task::Frame,
    plant_span: crate::source::Span,
) -> Option<Diagnostic> {
    use nalgebra::{Matrix3, Vector3};
    let twist = crate::kernel::algebra::commanded_twist(&p.rows.motion, f64::INFINITY)?;
    let rot = Matrix3::from_fn(|i, j| frame.rotation[j][i]);
    let v = rot * Vector3::new(twist[0], twist[1], twist[2]);
    let w = rot * Vector3::new(twist[3], twist[4], twist[5]);
    let (what, value, unit) = if v.z.abs() > 1e-9 {
        (
            "moves the tip out of the arm's plane at",
            v.z * 1e3,
            "mm/s along world z",
        )
    } else if w.x.hypot(w.y) > 1e-9 {
        (
            "tilts the tip out of the arm's plane at",
            w.x.hypot(w.y),
            "rad/s about a horizontal axis",
        )
    } else {
        return None;
    };
    Some(
        Diagnostic::new(
            rules::ARM_OUT_OF_REACH,
            super::moving_row(p),
            format!("phase `{}` {what} {} {unit}", p.ast.name.name, fmt_num(value)),
        )
        .label(plant_span, "the two-link arm moves in its horizontal plane and turns about z only")
        .help("command motion in the arm's plane (world x, y and rotation about z), or hold the other axes with `= 0`"),
    )
}

/// The time by which a phase ends for sure, when only time can end it: its
/// timeout, or an earlier `until t >= T` / `until t > T` guard; `None` when
/// another guard may end it first (or it has no timeout).
pub(super) fn must_end_by(p: &super::super::resolve::ResolvedPhase) -> Option<f64> {
    let mut end = p.guards.timeout.as_ref()?.after;
    for tr in &p.guards.transitions {
        match &tr.when {
            Condition::Compare {
                signal: Signal::PhaseTime,
                cmp: Cmp::Ge | Cmp::Gt,
                value,
            } => end = end.min(*value),
            _ => return None,
        }
    }
    Some(end)
}

/// A URDF arm: its `start` angles put the tip (forward kinematics) more than
/// 1 mm from the tool's start, or a phase plans the tip where the inverse
/// kinematics ([`crate::kernel::serial::planned`], the fictitious arm of
/// section 7.2.2.1, the joints within their limits) finds no configuration.
fn urdf(cx: &Cx, out: &mut Vec<Diagnostic>) {
    use crate::kernel::serial;
    let r = cx.task;
    let Some((plant, tool, arm)) = super::urdf_arm(r) else {
        return;
    };
    let at = arm.chain.tip(&arm.start).1;
    let help = format!(
        "move the tool's `start` to the tip, [{}, {}, {}] mm, or set `start` to angles that put the tip at the tool",
        fmt_num(at.x * 1e3),
        fmt_num(at.y * 1e3),
        fmt_num(at.z * 1e3)
    );
    if let Some(d) = start_off_tool(plant, tool, &arm.start, &format!("`{}`", arm.tip), at, help) {
        out.push(d);
        return;
    }
    for p in &r.phases {
        let Some(Err((t, x))) = super::urdf_plan(r, p, arm, tool) else {
            continue;
        };
        out.push(
            Diagnostic::new(
                rules::ARM_OUT_OF_REACH,
                super::moving_row(p),
                format!(
                    "phase `{}` plans the arm's tip out of its reach: at t = {} s it is at ({}, {}, {}) m, where no configuration within the joints' limits puts `{}` with the start's orientation",
                    p.ast.name.name,
                    fmt_num(t),
                    fmt_num(x.x),
                    fmt_num(x.y),
                    fmt_num(x.z),
                    arm.tip
                ),
            )
            .label(plant.span, format!(
                "the arm of `{}` reaches about {} m from its base",
                arm.file,
                fmt_num(serial::reach(arm))
            ))
            .help("slow or shorten the motion, end the phase sooner, or move the task into the arm's workspace"),
        );
    }
}

/// The start angles put the arm's tip `at` more than [`START_GAP`] from the
/// tool's start (the simulator refuses such a task): the diagnostic, on the
/// plant with the tool's start labelled.
fn start_off_tool(
    plant: &crate::model::spec::Plant,
    tool: &crate::model::spec::Tool,
    angles: &[f64],
    tip: &str,
    at: nalgebra::Vector3<f64>,
    help: String,
) -> Option<Diagnostic> {
    let gap = (at - nalgebra::Vector3::from(tool.start)).norm();
    (gap > START_GAP).then(|| {
        Diagnostic::new(
            rules::ARM_OUT_OF_REACH,
            plant.span,
            format!(
                "the arm's start angles {} put {tip} at ({}, {}, {}) m, {} mm from where tool `{}` starts",
                super::degrees(angles),
                fmt_num(at.x),
                fmt_num(at.y),
                fmt_num(at.z),
                fmt_num(gap * 1e3),
                tool.name
            ),
        )
        .label(
            tool.span,
            format!(
                "`{}` starts at ({}, {}, {}) m",
                tool.name,
                fmt_num(tool.start[0]),
                fmt_num(tool.start[1]),
                fmt_num(tool.start[2])
            ),
        )
        .help(help)
    })
}
