//! TF0504 bias-infeasible: along every direction where a phase pushes on the
//! environment, the commanded force must exceed the minimum bias that keeps
//! contact despite the declared uncertainty ((7-43) for hybrid and sliding
//! control, k_D·β²·k_dmax/λ of section 7.4.2 for impedance control), within
//! the ranges, exact values, plant, damage, friction and cam-out limits. When
//! the bias QP finds no such force, this names the conflicting lines (from the
//! solver's infeasibility certificate) and, for each number in them the user
//! controls, the value that makes it feasible. Predictive: `run` still
//! simulates the task.
//!
//! Sound: an infeasibility among exact constraints (a force range against a
//! damage or plant limit, friction, cam-out) is an error, a proof that no
//! force does. One that rests on a minimum bias is a warning: (7-43) (and
//! section 7.4.2's impedance bound) is sufficient only, the bias that keeps
//! contact against the worst estimate within the bound, so where no force
//! meets it contact is not proved, not lost. `lint --confirm` searches the
//! declared range for a run that fails (`crate::falsify::confirm`) and
//! makes it an error with the counterexample, or says what it found.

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
        // a conflict that holds a minimum bias rests on its bound
        let bound = f.conflict.iter().find(|c| c.min_bias.is_some()).map(|c| {
            if c.text.contains("7.4.2") {
                "section 7.4.2's"
            } else {
                "(7-43)'s"
            }
        });
        let mut d = Diagnostic::new(
            rules::BIAS_INFEASIBLE,
            span,
            match (&bound, f.conflict.len()) {
                (Some(b), 1) => format!(
                    "contact is not proved in phase `{}`: no bias force meets {b} minimum bias over the declared uncertainty",
                    f.phase
                ),
                (Some(b), n) => format!(
                    "contact is not proved in phase `{}`: no bias wrench meets {b} minimum bias over the declared uncertainty: {n} constraints conflict",
                    f.phase
                ),
                (None, 1) => format!("no bias force keeps contact in phase `{}`", f.phase),
                (None, n) => format!(
                    "no bias wrench is feasible in phase `{}`: {n} constraints conflict",
                    f.phase
                ),
            },
        )
        .primary(text);
        if bound.is_some() {
            d.severity = crate::diagnostic::Severity::Warning;
        }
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
        let fix = if f.fixes.is_empty() {
            "relax one of the marked constraints".to_string()
        } else {
            format!(
                "any one of these makes a bias feasible: {}",
                f.fixes.join("; ")
            )
        };
        out.push(d.help(match bound {
            Some(_) => format!(
                "{fix}; the bound is sufficient only: `taskframe lint --confirm` searches the declared range for a run that fails"
            ),
            None => fix,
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
