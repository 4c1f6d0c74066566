//! TF0601 unused-declaration: a frame no phase uses, a tool no frame refers
//! to when several are declared, or a wrench sensor when no phase controls
//! force or reads it in a guard or expectation: dead weight, and often the
//! sign of a typo elsewhere.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::axis::VarKind;
use crate::model::task::*;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    if !r.phases.is_empty() {
        for (i, f) in r.ast.frames.iter().enumerate() {
            if !r.phases.iter().any(|p| p.frame == Some(FrameId(i))) {
                out.push(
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
    }
    if r.tools.len() > 1 {
        for tl in &r.tools {
            if !r.referenced_tools.contains(&tl.name) {
                out.push(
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
    if let Some(s) = &r.sensor {
        let used = r.phases.iter().filter(|p| p.frame.is_some()).any(|p| {
            p.rows.wrench.iter().any(|w| w.origin == Origin::Artificial)
                || p.guards
                    .transitions
                    .iter()
                    .chain(&p.guards.aborts)
                    .any(|tr| condition_reads_wrench(&tr.when))
        }) || r.expectations.iter().any(
            |e| matches!(&e.kind, ExpectKind::Stat { signal, .. } if signal_is_wrench(signal)),
        );
        if !used {
            out.push(
                Diagnostic::new(rules::UNUSED, s.span, "the wrench sensor is never used".to_string())
                    .help("no phase controls force or reads it in a guard or expectation: remove the sensor, or use it"),
            );
        }
    }
}

fn signal_is_wrench(s: &Signal) -> bool {
    matches!(
        s,
        Signal::Axis {
            var: VarKind::Wrench,
            ..
        } | Signal::Norm {
            var: VarKind::Wrench,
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
