//! Judging a run: each expectation of the task against the trace.
//!
//! Signals are the measured ones the controller saw (the filtered sensor
//! wrench, the twist, positions relative to the frame's reference), in the
//! compliance frame of the phase each sample belongs to. Statistics are over
//! the samples of the `during` phase (the whole run without it). Choices:
//! `steady_error` is the mean |signal − setpoint| over the second half of the
//! phase, against the phase's desired wrench (force signals) or desired twist
//! (velocity signals); `no contact_loss` fails when a sample of the phase,
//! after the first one in contact, has no environment touching the tool.

use super::{Ending, Sample, Signals, Trace, compare};
use crate::analysis::eval::VarKind;
use crate::checked::{ExpectKind, Expectation, Signal, Stat};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Pass,
    Fail,
    Diverged,
}

#[derive(Clone, Debug, Serialize)]
pub struct PhaseVisit {
    pub name: String,
    pub t_enter: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Checked {
    pub text: String,
    /// The measured value (`null` when there was nothing to measure).
    pub measured: Option<f64>,
    pub passed: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct Event {
    pub t: f64,
    pub what: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    pub task: String,
    pub verdict: Outcome,
    pub phases: Vec<PhaseVisit>,
    pub expectations: Vec<Checked>,
    /// How the run ended (done, fail with its reason, diverged, time limit).
    pub ending: Ending,
    /// What happened in the environments on the way (a cam-out).
    pub events: Vec<Event>,
    pub sim_time_s: f64,
}

/// Entry time of each sample's phase visit.
fn visit_starts(trace: &Trace) -> Vec<f64> {
    let mut out = Vec::with_capacity(trace.samples.len());
    let mut k = 0;
    for s in &trace.samples {
        while k + 1 < trace.entries.len() && trace.entries[k + 1].1 <= s.t {
            k += 1;
        }
        out.push(trace.entries[k].1);
    }
    out
}

fn in_phase<'a>(
    trace: &'a Trace,
    during: &Option<String>,
) -> impl Iterator<Item = (usize, &'a Sample)> + 'a {
    let idx = during
        .as_ref()
        .map(|d| trace.phases.iter().position(|p| p == d));
    trace
        .samples
        .iter()
        .enumerate()
        .filter(move |(_, s)| match idx {
            None => true,
            Some(Some(i)) => s.phase == i,
            Some(None) => false,
        })
}

fn stat(trace: &Trace, starts: &[f64], e: &ExpectKind) -> Option<f64> {
    let ExpectKind::Stat {
        stat,
        signal,
        during,
        world,
        ..
    } = e
    else {
        return None;
    };
    let value = |i: usize, s: &Sample| -> f64 {
        if *world {
            world_value(s, signal)
        } else {
            Signals::of(s, starts[i]).value(signal)
        }
    };
    let xs: Vec<(usize, &Sample)> = in_phase(trace, during).collect();
    if xs.is_empty() {
        return None;
    }
    let vals = || xs.iter().map(|(i, s)| value(*i, s));
    Some(match stat {
        Stat::Max => vals().fold(f64::NEG_INFINITY, f64::max),
        Stat::Min => vals().fold(f64::INFINITY, f64::min),
        Stat::Mean => vals().sum::<f64>() / xs.len() as f64,
        Stat::Final => value(xs[xs.len() - 1].0, xs[xs.len() - 1].1),
        Stat::Rms => (vals().map(|v| v * v).sum::<f64>() / xs.len() as f64).sqrt(),
        Stat::SteadyError => {
            let (t0, t1) = (xs[0].1.t, xs[xs.len() - 1].1.t);
            let half = 0.5 * (t0 + t1);
            let target = |s: &Sample| match signal {
                Signal::Axis {
                    var: VarKind::Wrench,
                    axis,
                    ..
                } => Some((s.wrench[*axis], s.setpoint_wrench[*axis])),
                Signal::Axis {
                    var: VarKind::Velocity,
                    axis,
                    ..
                } => Some((s.twist[*axis], s.setpoint_twist[*axis])),
                _ => None,
            };
            let errs: Vec<f64> = xs
                .iter()
                .filter(|(_, s)| s.t >= half)
                .filter_map(|(_, s)| target(s).map(|(v, d)| (v - d).abs()))
                .collect();
            if errs.is_empty() {
                return None;
            }
            errs.iter().sum::<f64>() / errs.len() as f64
        }
    })
}

/// A signal in world axes (positions from the world origin).
fn world_value(s: &Sample, signal: &Signal) -> f64 {
    let pos = [
        s.position[0],
        s.position[1],
        s.position[2],
        s.rotation[0],
        s.rotation[1],
        s.rotation[2],
    ];
    let sig = Signals {
        position: pos,
        twist: s.twist,
        wrench: s.wrench,
        phase_time: 0.0,
        time: s.t,
    };
    sig.value(signal)
}

fn check(trace: &Trace, starts: &[f64], e: &Expectation, diverged: bool) -> Checked {
    let (measured, passed) = match &e.kind {
        ExpectKind::Reach { phase, within } => {
            let t = if phase == "done" {
                (trace.ending == Ending::Done).then_some(trace.sim_time)
            } else {
                trace
                    .phases
                    .iter()
                    .position(|p| p == phase)
                    .and_then(|i| trace.entries.iter().find(|(k, _)| *k == i))
                    .map(|(_, t)| *t)
            };
            (t, t.is_some_and(|t| within.is_none_or(|w| t <= w)))
        }
        ExpectKind::NoDivergence => (None, !diverged),
        ExpectKind::NoContactLoss { during } => {
            let mut touched = false;
            let mut lost = None;
            for (_, s) in in_phase(trace, during) {
                if s.contact {
                    touched = true;
                } else if touched && lost.is_none() {
                    lost = Some(s.t);
                }
            }
            (lost, touched && lost.is_none())
        }
        ExpectKind::Stat { cmp, value, .. } => {
            let m = stat(trace, starts, &e.kind);
            (m, m.is_some_and(|m| compare(m, *cmp, *value)))
        }
    };
    Checked {
        text: e.text.clone(),
        measured,
        passed,
    }
}

/// Judge a run against the task's expectations.
pub fn judge(trace: &Trace, expectations: &[Expectation]) -> Verdict {
    let diverged = matches!(trace.ending, Ending::Diverged { .. });
    let starts = visit_starts(trace);
    let checks: Vec<Checked> = expectations
        .iter()
        .map(|e| check(trace, &starts, e, diverged))
        .collect();
    let verdict = if diverged {
        Outcome::Diverged
    } else if trace.ending == Ending::Done && checks.iter().all(|c| c.passed) {
        Outcome::Pass
    } else {
        Outcome::Fail
    };
    Verdict {
        task: trace.task.clone(),
        verdict,
        phases: trace
            .entries
            .iter()
            .map(|(i, t)| PhaseVisit {
                name: trace.phases[*i].clone(),
                t_enter: *t,
            })
            .collect(),
        expectations: checks,
        ending: trace.ending.clone(),
        events: trace
            .events
            .iter()
            .map(|(t, w)| Event {
                t: *t,
                what: w.clone(),
            })
            .collect(),
        sim_time_s: trace.sim_time,
    }
}

/// The verdict as a table for people.
pub fn table(v: &Verdict, wall_s: f64) -> String {
    use std::fmt::Write;
    let fmt = |x: Option<f64>| x.map_or("—".to_string(), crate::analysis::eval::fmt_num);
    let mut s = String::new();
    let word = match v.verdict {
        Outcome::Pass => "PASS",
        Outcome::Fail => "FAIL",
        Outcome::Diverged => "DIVERGED",
    };
    let _ = writeln!(s, "task `{}`: {word}", v.task);
    let ending = match &v.ending {
        Ending::Done => "reached `done`".to_string(),
        Ending::Failed { reason } => format!("failed: {reason}"),
        Ending::Diverged { reason } => format!("diverged: {reason}"),
        Ending::TimeLimit => "stopped at the time limit".to_string(),
    };
    let _ = writeln!(
        s,
        "  {ending} after {} s simulated ({} s wall)",
        crate::analysis::eval::fmt_num(v.sim_time_s),
        crate::analysis::eval::fmt_num(wall_s)
    );
    let _ = writeln!(s, "  phases:");
    for p in &v.phases {
        let _ = writeln!(
            s,
            "    {:>9} s  {}",
            crate::analysis::eval::fmt_num(p.t_enter),
            p.name
        );
    }
    for e in &v.events {
        let _ = writeln!(
            s,
            "  at {} s: {}",
            crate::analysis::eval::fmt_num(e.t),
            e.what
        );
    }
    let _ = writeln!(s, "  expectations:");
    for e in &v.expectations {
        let _ = writeln!(
            s,
            "    {}  {:<40} measured {}",
            if e.passed { "pass" } else { "FAIL" },
            e.text,
            fmt(e.measured)
        );
    }
    s
}
