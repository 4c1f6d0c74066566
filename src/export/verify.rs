//! Checking an export by its target's own law before it is written.
//!
//! - [`loop_findings`] (TF1005, every export): each phase's force axes
//!   stepped as a 1-DOF loop under the target's law, servo and delay
//!   ([`crate::sim::target::force_step`]) at both ends of the declared
//!   contact stiffness range; a loop that diverges, still rings after 3 s
//!   (a force ripple above 5 % of the setpoint over the last 0.3 s) or does
//!   not reach its setpoint within 2 % refuses the export.
//! - [`cases`] (`export`'s verification): the task's own `expect` block under the
//!   target's law at the nominal stiffness and at both ends of the declared
//!   range (every environment's true k_E at its bound's low, then high,
//!   end); [`crate::driver::verify_export`] runs them, and
//!   [`crate::driver::export_verified`] (what `taskframe export` does unless
//!   `--no-verify`) refuses the export with [`failure`] (TF1006) at the
//!   first case that fails.

use super::plan::Contact;
use crate::diagnostic::Diagnostic;
use crate::model::artifact::CompiledTask;
use crate::model::target::{LawParams, TargetProgram};
use crate::model::text::fmt_num;
use crate::sim::target::{StepFigures, force_step, step_figures};

/// How long a force axis is stepped \[s\].
pub const STEP_SECONDS: f64 = 3.0;

/// The TF1005 findings of a program read back from an export.
pub fn loop_findings(
    art: &CompiledTask,
    program: &TargetProgram,
    target: super::Target,
    spans: &[crate::source::Span],
) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for (k, tp) in program.phases.iter().enumerate() {
        let mass = art.plant.mass().estimate;
        for axis in 0..3 {
            let w = tp.wrench[axis];
            let force_axis = tp.compliant[axis] && w != 0.0;
            if !force_axis {
                continue;
            }
            // the contact along the axis, the wrist in series (the program's
            // phases are the task's, in order)
            let c = art
                .phases
                .get(k)
                .map_or_else(|| Contact::of(art), |p| Contact::along(art, p, axis));
            for (end, kk) in [("low", c.k_lo), ("high", c.k_hi)] {
                let trace = force_step(tp, &program.robot, axis, kk, mass, STEP_SECONDS);
                let f = step_figures(&trace, w, program.robot.rate_hz);
                let tail_ripple = f.ripple > 0.05 * w.abs();
                let off = f.steady_error.abs() > 0.02 * w.abs();
                let what = if f.diverged {
                    "is unstable"
                } else if tail_ripple {
                    "still rings after 3 s"
                } else if off {
                    "does not reach its force"
                } else {
                    continue;
                };
                let span = spans.get(k).copied().unwrap_or_default();
                out.push(
                    Diagnostic::new(
                        crate::rules::EXPORT_LOOP,
                        span,
                        format!(
                            "phase `{}`: under `{}`'s own law the force loop on {} {what} at k_E = {} N/m (the {end} end of [{}, {}] N/m)",
                            tp.name,
                            target.name(),
                            crate::model::axis::AXES[axis],
                            fmt_num(kk),
                            fmt_num(c.k_lo),
                            fmt_num(c.k_hi)
                        ),
                    )
                    .primary(step_label(w, &f))
                    .help(parameter_help(&tp.params)),
                );
                break;
            }
        }
    }
    out
}

/// What a stepped force axis did, for TF1005's label: where it ends, its
/// overshoot and its 2 % settling time ([`StepFigures`]).
fn step_label(w: f64, f: &StepFigures) -> String {
    if f.diverged {
        return format!("a {} N step diverges", fmt_num(-w));
    }
    let head = format!(
        "a {} N step settles to {} N",
        fmt_num(-w),
        fmt_num(-w + f.steady_error)
    );
    let settle = match f.settle {
        Some(t) => format!("within 2 % after {} s", fmt_num(t)),
        None => format!("not within 2 % after {} s", fmt_num(STEP_SECONDS)),
    };
    format!(
        "{head}, overshoots by {} %, {settle}",
        fmt_num(100.0 * f.overshoot)
    )
}

fn parameter_help(p: &LawParams) -> String {
    match p {
        LawParams::ForceMode { .. } => "lower the phase's force_bandwidth (gain scaling follows it), or narrow the declared stiffness range (force_mode_set_damping is derived at its stiff end); `control { virtual_mass }` states the mass UR's loop is modelled with".into(),
        LawParams::Admittance { .. } => "lower the phase's force_bandwidth (admittance.mass follows it) or raise its force damping (admittance.joint_damping follows it), or narrow the declared stiffness range".into(),
        LawParams::Compliance { .. } => "the solver's step is derived at the stiff end of the range (pd_gains.p): narrow the declared stiffness range, or add a compliant wrist".into(),
        LawParams::ForceControl { .. } => "raise the damping".into(),
    }
}

/// One case of `export`'s verification: the true k_E of every environment (or
/// none: the task's own values) and a label.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub label: String,
    /// The task's own stiffnesses (the first case).
    pub nominal: bool,
    /// Per environment with a contact (name, true stiffness, estimate).
    pub stiffness: Vec<(String, f64, f64)>,
}

/// The cases `export`'s verification runs: the nominal task, then every
/// environment at the low and at the high end of its declared range (only
/// the nominal case when nothing is uncertain).
pub fn cases(art: &CompiledTask) -> Vec<Case> {
    let envs: Vec<_> = art
        .environments
        .iter()
        .map(|e| (e.name.clone(), e.contact.stiffness.value))
        .collect();
    let mut out = vec![Case {
        label: "nominal".into(),
        nominal: true,
        stiffness: envs
            .iter()
            .map(|(n, k)| (n.clone(), k.value, k.estimate))
            .collect(),
    }];
    if envs.iter().any(|(_, k)| k.ratio_bounds != [1.0, 1.0]) {
        for (end, i) in [("low", 0), ("high", 1)] {
            out.push(Case {
                label: format!("k_E at the {end} end of its range"),
                nominal: false,
                stiffness: envs
                    .iter()
                    .map(|(n, k)| (n.clone(), k.true_range()[i], k.estimate))
                    .collect(),
            });
        }
    }
    out
}

/// The artifact of a case (true stiffnesses set, estimates kept).
pub fn case_artifact(art: &CompiledTask, case: &Case) -> CompiledTask {
    let mut a = art.clone();
    for (e, (_, k, _)) in a.environments.iter_mut().zip(&case.stiffness) {
        e.contact.stiffness.value.value = *k;
    }
    a
}

/// TF1006: case `case` of the task failed under `target`'s law. The
/// diagnostic points at the first expectation that failed (or, when every
/// expectation held and the run still failed, at the phase it failed in),
/// labels the stiffness the case set, and its help is the replay command.
pub fn failure(
    art: &CompiledTask,
    target: super::Target,
    case: &Case,
    verdict: &crate::sim::verdict::Verdict,
    path: &str,
    how: &Replay,
    phase_spans: &[crate::source::Span],
) -> Diagnostic {
    let law = format!("`{}`'s own law", target.name());
    let at = if case.nominal {
        "at the nominal stiffness".to_string()
    } else {
        format!("with {}", case.label)
    };
    let failed = verdict
        .expectations
        .iter()
        .zip(&art.expectations)
        .find(|(c, _)| !c.passed);
    let ending = match &verdict.ending {
        crate::model::outcome::Ending::Failed { reason, .. }
        | crate::model::outcome::Ending::Diverged { reason } => Some(reason.clone()),
        crate::model::outcome::Ending::TimeLimit => Some("the run's time limit passed".into()),
        crate::model::outcome::Ending::Done => None,
    };
    let mut d = match failed {
        Some((c, e)) => {
            let measured = if c.value.or(c.measured).is_some() {
                format!("measured {}", c.measured_text())
            } else {
                "nothing to measure".to_string()
            };
            let margin = c
                .margin_text()
                .map_or(String::new(), |m| format!(" (margin {m})"));
            Diagnostic::new(
                crate::rules::EXPORT_VERIFY,
                e.span,
                format!("under {law} the task fails `{}` {at}", c.text),
            )
            .primary(format!("{measured}{margin} under {law}"))
        }
        None => {
            let phase = verdict.phases.last().map(|v| v.name.as_str());
            let span = art
                .phases
                .iter()
                .position(|p| Some(p.name.as_str()) == phase)
                .and_then(|i| phase_spans.get(i).copied())
                .unwrap_or_default();
            Diagnostic::new(
                crate::rules::EXPORT_VERIFY,
                span,
                format!("under {law} the task fails {at}"),
            )
            .primary(ending.clone().unwrap_or_else(|| "the run failed".into()))
        }
    };
    if !case.nominal {
        for (e, (_, k, _)) in art.environments.iter().zip(&case.stiffness) {
            let s = e.contact.stiffness.span;
            if s.end > s.start {
                d = d.label(s, format!("the case sets k_E = {} N/m", fmt_num(*k)));
            }
        }
    }
    // one help line: the rule's `taskframe explain` (Diagnostic::new's),
    // how the run ended (where the primary label does not say it), the replay
    let ended = match (failed, &ending) {
        (Some(_), Some(reason)) => Some(format!("the run ended: {reason}")),
        _ => None,
    };
    let replay = format!(
        "replay it: `{}`; write it anyway with `--no-verify` (the loop is then unproven on the robot)",
        replay_command(path, how, target, case)
    );
    let help: Vec<String> = d
        .help
        .take()
        .into_iter()
        .chain(ended)
        .chain([replay])
        .collect();
    d.help(help.join("; "))
}

/// The command that replays a case: the task (`--task` where the file
/// declares several), the user's own overrides, then the case's stiffness
/// (the last `--set` of a path wins).
pub fn replay_command(path: &str, how: &Replay, target: super::Target, case: &Case) -> String {
    let mut s = format!(
        "taskframe run {} --as {}",
        crate::batch::shell_word(path),
        target.name()
    );
    if let Some(t) = &how.task {
        s.push_str(&format!(" --task {}", crate::batch::shell_word(t)));
    }
    for o in &how.overrides {
        s.push_str(&format!(" --set {}", crate::batch::shell_word(o)));
    }
    for (name, k, est) in case.stiffness.iter().filter(|_| !case.nominal) {
        s.push_str(&format!(
            " --set 'environment.{name}.stiffness={} N/m' --set 'environment.{name}.stiffness.estimate={} N/m'",
            fmt_num(*k),
            fmt_num(*est)
        ));
    }
    s
}

/// How the export being verified was asked for: what its replay repeats.
#[derive(Clone, Debug, Default)]
pub struct Replay {
    pub task: Option<String>,
    /// `PATH=VALUE`, as given to `--set`.
    pub overrides: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A second-order step f(t) = P (1 − e^(−ζωt)(cos ω_d t + ζ/√(1−ζ²) sin ω_d t))
    /// overshoots by e^(−πζ/√(1−ζ²)) (16.3 % at ζ = 0.5) and, sampled long
    /// enough, ends at P; the label reports both, and the settling time
    /// lies at the envelope's 2 % point or before it (t ≤ −ln(0.02 √(1−ζ²))/(ζω)).
    #[test]
    fn label_reports_overshoot_and_settling_of_a_second_order_step() {
        let (p, zeta, omega, rate) = (10.0, 0.5f64, 20.0, 1000.0);
        let wd = omega * (1.0 - zeta * zeta).sqrt();
        let trace: Vec<f64> = (0..3000)
            .map(|i| {
                let t = i as f64 / rate;
                let e = (-zeta * omega * t).exp();
                p * (1.0
                    - e * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
            })
            .collect();
        let f = step_figures(&trace, -p, rate);
        let expected = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(
            (f.overshoot - expected).abs() < 1e-3,
            "{} vs {expected}",
            f.overshoot
        );
        let envelope = -(0.02 * (1.0 - zeta * zeta).sqrt()).ln() / (zeta * omega);
        let settle = f.settle.unwrap();
        assert!(
            settle <= envelope && settle > 0.5 * envelope,
            "{settle} vs {envelope}"
        );
        let label = step_label(-p, &f);
        assert!(
            label.starts_with("a 10 N step settles to 10 N, overshoots by 16.3"),
            "{label}"
        );
        assert!(
            label.contains(&format!("within 2 % after {} s", fmt_num(settle))),
            "{label}"
        );

        let diverged = StepFigures {
            diverged: true,
            settle: None,
            ..f
        };
        assert_eq!(step_label(-p, &diverged), "a 10 N step diverges");
        let slow = StepFigures { settle: None, ..f };
        assert!(step_label(-p, &slow).ends_with("not within 2 % after 3 s"));
    }
}
