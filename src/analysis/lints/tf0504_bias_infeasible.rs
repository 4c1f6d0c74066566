//! TF0504 bias-infeasible: along every direction where a phase pushes on the
//! environment, the commanded force must exceed the minimum bias that keeps
//! contact despite the declared uncertainty ((7-43) for hybrid and sliding
//! control, k_D·β²·k_dmax/λ of section 7.4.2 for impedance control), within
//! the ranges, exact values, plant, damage, friction and cam-out limits. When
//! the bias QP finds no such force, this names the conflicting lines (from the
//! solver's infeasibility certificate) and, for each number in them the user
//! controls, the value that makes it feasible. Predictive: `run` still
//! simulates the task.

use super::BiasCx;
use crate::diagnostic::Diagnostic;
use crate::model::bias::Kind;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &BiasCx, out: &mut Vec<Diagnostic>) {
    for f in &cx.findings.infeasible {
        let (span, text) = match f.conflict.first() {
            Some(c) => (c.span, c.text.clone()),
            None => (f.phase_span, "the constraints conflict".into()),
        };
        let mut d = Diagnostic::new(
            rules::BIAS_INFEASIBLE,
            span,
            if f.conflict.len() == 1 {
                format!("no bias force keeps contact in phase `{}`", f.phase)
            } else {
                format!(
                    "no bias wrench is feasible in phase `{}`: {} constraints conflict",
                    f.phase,
                    f.conflict.len()
                )
            },
        )
        .primary(text);
        for (n, c) in f.conflict.iter().enumerate() {
            if n > 0 {
                d = d.label(c.span, c.text.clone());
            }
            if let Some(m) = &c.min_bias {
                d = d.label(
                    m.stiffness_span,
                    format!(
                        "k̂_E = {} N/m of `{}` and m̂ = {} kg enter the bound",
                        fmt_num(m.k_hat),
                        m.environment,
                        fmt_num(m.m_hat)
                    ),
                );
                if let (hz, Some(at)) = f.bandwidth {
                    d = d.label(at, format!("λ = 2π × {} Hz", fmt_num(hz)));
                }
            }
            if c.kind == Kind::PlantForce
                && let Some((text, span)) = &f.drag
            {
                d = d.label(*span, format!("the drag `{text}` adds to the plant's load"));
            }
        }
        out.push(d.help(if f.fixes.is_empty() {
            "relax one of the marked constraints".to_string()
        } else {
            format!(
                "any one of these makes a bias feasible: {}",
                f.fixes.join("; ")
            )
        }));
    }
    for u in &cx.findings.unsolved {
        out.push(
            Diagnostic::new(
                rules::BIAS_INFEASIBLE,
                u.phase_span,
                format!("the bias problem of phase `{}` could not be solved", u.phase),
            )
            .help("the solver stopped without an answer; widen a force range or relax a limit, and report the task"),
        );
    }
}
