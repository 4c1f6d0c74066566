//! TF0802 thread-against-screw: a phase's natural thread constraint
//! vz = p·wz (a row coupling one translational and one rotational axis of
//! the frame) must be the declared screw's: its lead equal to the screw's
//! `pitch` (to 1 %), and the two axes it couples along the screw's axis. A
//! thread written from another screw, or a frame whose z is not the screw's
//! axis, otherwise lints clean and the simulated bit cams out or jams.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::spec::EnvSpec;
use crate::model::task::Origin;
use crate::model::text::fmt_num;
use crate::rules;
use std::f64::consts::PI;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    let screws: Vec<_> = r
        .envs
        .iter()
        .filter_map(|e| match &e.spec {
            EnvSpec::Screw(s) => Some((e, s)),
            _ => None,
        })
        .collect();
    let [(env, screw)] = screws[..] else {
        // several screws: which one a phase means is not said
        return;
    };
    for p in &r.phases {
        let Some(frame) = r.frame_of(p) else {
            continue;
        };
        for row in p.rows.motion.iter().filter(|r| r.origin == Origin::Natural) {
            let lin: Vec<usize> = (0..3).filter(|j| row.coef[*j] != 0.0).collect();
            let rot: Vec<usize> = (3..6).filter(|j| row.coef[*j] != 0.0).collect();
            let ([l], [w]) = (&lin[..], &rot[..]) else {
                continue;
            };
            // a·v_l + b·w_w = 0: the lead |b/a| [m/rad]
            let lead = (row.coef[*w] / row.coef[*l]).abs();
            let axis_of = |k: usize| frame.rotation[k];
            let along = |k: usize| {
                (0..3)
                    .map(|i| axis_of(k)[i] * screw.axis[i])
                    .sum::<f64>()
                    .abs()
            };
            let per_rev = |x: f64| fmt_num(x * 2.0 * PI * 1e3);
            let problem = if along(*l) < 0.999 || along(*w - 3) < 0.999 {
                Some(format!(
                    "phase `{}` couples frame axes that are not `{}`'s axis: the thread turns about and advances along the screw's axis",
                    p.ast.name.name, env.name
                ))
            } else if (lead - screw.pitch).abs() > 0.01 * screw.pitch {
                Some(format!(
                    "phase `{}` says the thread advances {} mm/rev, but `{}` has a pitch of {} mm/rev",
                    p.ast.name.name,
                    per_rev(lead),
                    env.name,
                    per_rev(screw.pitch)
                ))
            } else {
                None
            };
            if let Some(message) = problem {
                out.push(
                    Diagnostic::new(rules::THREAD_AGAINST_SCREW, row.span, message)
                        .label(env.span, format!(
                            "`{}`: pitch {} mm/rev along ({}, {}, {})",
                            env.name,
                            per_rev(screw.pitch),
                            fmt_num(screw.axis[0]),
                            fmt_num(screw.axis[1]),
                            fmt_num(screw.axis[2])
                        ))
                        .label(frame.span, format!("frame `{}`", frame.name))
                        .help(format!(
                            "write the natural constraint with the screw's pitch, in a frame whose z is its axis: `vz = {} mm/rev * wz`",
                            per_rev(screw.pitch)
                        )),
                );
            }
        }
    }
}
