//! TF0803 motion-against-handle: a phase whose frame rides the handle of a
//! crank or a hinge commands a tangential speed and a turn about the axis
//! that do not agree: the handle of radius r turning at ω about the axis
//! moves at r·ω along its tangent. A gripped handle cannot do otherwise; the
//! simulated grip takes the difference as a strain, and the crank turns by
//! what the commanded speed says while the frame turns by what ω says (a
//! run that "turns 180°" has turned 144° when v = 0.8 r·ω). The commanded
//! twist is the motion rows solved for it (natural rows at zero, ramps at
//! their end: [`crate::kernel::algebra::commanded_twist`]), compared in the
//! world at the start.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::spec::EnvSpec;
use crate::model::task::OriginRule;
use crate::model::text::fmt_num;
use crate::rules;
use nalgebra::{Matrix3, Vector3};

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    for p in &r.phases {
        let Some(frame) = r.frame_of(p) else {
            continue;
        };
        let OriginRule::Handle { environment } = frame.origin_rule else {
            continue;
        };
        let Some(env) = r.envs.get(environment.0) else {
            continue;
        };
        let (centre, axis, radius) = match &env.spec {
            EnvSpec::Crank(c) => (c.position, c.axis, c.radius),
            EnvSpec::Hinge(h) => (h.position, h.axis, h.radius),
            _ => continue,
        };
        let Some(twist) = crate::kernel::algebra::commanded_twist(&p.rows.motion, f64::INFINITY)
        else {
            continue;
        };
        let rot = Matrix3::from_fn(|i, j| frame.rotation[j][i]);
        let v = rot * Vector3::new(twist[0], twist[1], twist[2]);
        let w = rot * Vector3::new(twist[3], twist[4], twist[5]);
        let a = Vector3::from(axis).normalize();
        let arm = Vector3::from(frame.origin) - Vector3::from(centre);
        let arm = arm - a * a.dot(&arm);
        if arm.norm() < 1e-9 {
            continue;
        }
        let tangent = a.cross(&arm).normalize();
        let (v_t, w_a) = (v.dot(&tangent), w.dot(&a));
        let expected = radius * w_a;
        if (v_t - expected).abs() <= 0.01 * v_t.abs().max(expected.abs()) + 1e-9 {
            continue;
        }
        let span = super::moving_row(p);
        out.push(
            Diagnostic::new(
                rules::MOTION_AGAINST_HANDLE,
                span,
                format!(
                    "phase `{}` moves the handle of `{}` at {} mm/s along its tangent but turns at {} rad/s about its axis: on its {} mm radius that turn moves the handle at {} mm/s",
                    p.ast.name.name,
                    env.name,
                    fmt_num(v_t * 1e3),
                    fmt_num(w_a),
                    fmt_num(radius * 1e3),
                    fmt_num(expected * 1e3)
                ),
            )
            .label(env.span, format!("`{}`: radius {} mm", env.name, fmt_num(radius * 1e3)))
            .label(frame.span, format!("frame `{}` rides the handle", frame.name))
            .help(format!(
                "command the tangential speed r·ω = {} mm/s with the turn, or leave one of them natural",
                fmt_num(expected * 1e3)
            )),
        );
    }
}
