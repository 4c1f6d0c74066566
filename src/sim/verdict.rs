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
use crate::model::axis::VarKind;
use crate::model::margin::{Criterion, Margin, UNMEASURED_FAILURE, signed};
pub use crate::model::outcome::Outcome;
use crate::model::task::{Cmp, ExpectKind, Expectation, PhaseRef, Signal, Stat};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseVisit {
    pub name: String,
    pub t_enter: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checked {
    pub text: String,
    /// The measured value, SI (`null` when there was nothing to measure).
    pub measured: Option<f64>,
    pub passed: bool,
    /// The unit the expectation is written in, and in it the measured
    /// value, the limit and the margin (how far inside the limit the value
    /// is: negative when it is outside).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
}

impl Checked {
    /// The measured value in the expectation's unit (`-7.207 mm`), in SI
    /// without one, `—` for none.
    pub fn measured_text(&self) -> String {
        use crate::model::text::fmt_num;
        match (self.value, &self.unit, self.measured) {
            (Some(v), Some(u), _) => format!("{} {u}", fmt_num(v)),
            (_, _, Some(m)) => fmt_num(m),
            _ => "—".into(),
        }
    }

    /// The margin in the expectation's unit (`-4.993 N`), where it has one.
    pub fn margin_text(&self) -> Option<String> {
        match (&self.unit, self.margin) {
            (Some(u), Some(m)) => Some(format!("{} {u}", crate::model::text::fmt_num(m))),
            _ => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub t: f64,
    pub what: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    pub task: String,
    /// Pass, fail or diverged.
    #[serde(rename = "verdict")]
    pub outcome: Outcome,
    pub phases: Vec<PhaseVisit>,
    pub expectations: Vec<Checked>,
    /// How the run ended (done, fail with its reason, diverged, time limit).
    pub ending: Ending,
    /// What happened in the environments on the way (a cam-out).
    pub events: Vec<Event>,
    pub sim_time_s: f64,
    /// How far the run was from failing each criterion, signed and
    /// normalised ([`crate::model::margin`]): the expectations' first, in
    /// order, then each phase visit's aborts and timeout, then the ending's.
    #[serde(default)]
    pub margins: Vec<Margin>,
    /// The smallest of the margins: the run's robustness (negative exactly
    /// when it failed), `null` for a run with no margin at all.
    #[serde(default)]
    pub robustness: Option<f64>,
}

impl Verdict {
    /// The criterion closest to failing (or failed furthest).
    pub fn critical(&self) -> Option<&Margin> {
        crate::model::margin::smallest(&self.margins)
    }

    /// The robustness the search minimises: the smallest margin, or ±1 for
    /// a run with none (+1 passed, −1 failed).
    pub fn objective(&self) -> f64 {
        self.robustness.unwrap_or(if self.outcome == Outcome::Pass {
            1.0
        } else {
            -1.0
        })
    }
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
        position: &pos,
        ..Signals::of(s)
    };
    sig.value(signal)
}

/// What one expectation keeps while the run goes: O(1) for all but
/// `steady_error`, which keeps (t, |error|) of its phase's samples.
#[derive(Clone, Debug, Default)]
struct Acc {
    n: usize,
    sum: f64,
    sumsq: f64,
    max: f64,
    min: f64,
    last: f64,
    errors: Vec<(f64, f64)>,
    touched: bool,
    lost: Option<f64>,
    /// After the first contact: samples, samples out of contact; once the
    /// force has reached half its setpoint (`armed`), its least magnitude
    /// and the greatest setpoint \[N\].
    after: usize,
    out: usize,
    armed: bool,
    fmin: f64,
    fmax: f64,
}

/// The online judge: fed one sample at a time (so a run need not keep its
/// trace), it gives the [`Verdict`] at the end.
pub struct Judge<'a> {
    expectations: &'a [Expectation],
    /// Phase index each expectation's `during` names (`None`: the whole run;
    /// `Some(None)`: a terminal phase, which no sample is in).
    during: Vec<Option<Option<usize>>>,
    acc: Vec<Acc>,
}

impl<'a> Judge<'a> {
    pub fn new(expectations: &'a [Expectation]) -> Judge<'a> {
        let during = expectations
            .iter()
            .map(|e| {
                let d = match &e.kind {
                    ExpectKind::Stat { during, .. } | ExpectKind::NoContactLoss { during } => {
                        *during
                    }
                    _ => None,
                };
                d.map(|d| match d {
                    PhaseRef::Phase(i) => Some(i.0),
                    PhaseRef::Done | PhaseRef::Fail => None,
                })
            })
            .collect();
        Judge {
            expectations,
            during,
            acc: vec![
                Acc {
                    max: f64::NEG_INFINITY,
                    min: f64::INFINITY,
                    ..Acc::default()
                };
                expectations.len()
            ],
        }
    }

    pub fn push(&mut self, s: &Sample) {
        for (k, e) in self.expectations.iter().enumerate() {
            let matches = match self.during[k] {
                None => true,
                Some(Some(i)) => s.phase == i,
                Some(None) => false,
            };
            if !matches {
                continue;
            }
            let a = &mut self.acc[k];
            match &e.kind {
                ExpectKind::NoContactLoss { .. } => {
                    if s.contact {
                        a.touched = true;
                    } else if a.touched {
                        a.lost.get_or_insert(s.t);
                    }
                    if a.touched {
                        a.after += 1;
                        a.out += usize::from(!s.contact);
                        // the margin: the least contact force once it has
                        // reached half the force setpoint (the touch's own
                        // rise excluded), over that setpoint
                        let norm3 = |w: &[f64; 6]| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
                        let (f, fd) = (norm3(&s.wrench_true), norm3(&s.setpoint_wrench));
                        if !a.armed && fd > 0.0 && f >= 0.5 * fd {
                            a.armed = true;
                            a.fmin = f64::INFINITY;
                        }
                        if a.armed {
                            a.fmin = a.fmin.min(if s.contact { f } else { 0.0 });
                            a.fmax = a.fmax.max(fd);
                        }
                    }
                }
                ExpectKind::Stat {
                    stat: Stat::SteadyError,
                    signal,
                    ..
                } => {
                    let pair = match signal {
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
                    if let Some((v, d)) = pair {
                        a.errors.push((s.t, (v - d).abs()));
                    }
                    a.n += 1;
                    if a.n == 1 {
                        a.min = s.t;
                    }
                    a.max = s.t;
                }
                ExpectKind::Stat { signal, world, .. } => {
                    let v = if *world {
                        world_value(s, signal)
                    } else {
                        Signals::of(s).value(signal)
                    };
                    a.n += 1;
                    a.sum += v;
                    a.sumsq += v * v;
                    a.max = a.max.max(v);
                    a.min = a.min.min(v);
                    a.last = v;
                }
                ExpectKind::Reach { .. } | ExpectKind::NoDivergence => {}
            }
        }
    }

    /// The verdict, given how the run ended (a trace whose samples were pushed).
    pub fn finish(self, trace: &Trace) -> Verdict {
        let diverged = matches!(trace.ending, Ending::Diverged { .. });
        let mut margins = Vec::with_capacity(self.expectations.len() + trace.margins.len());
        let checks: Vec<Checked> = self
            .expectations
            .iter()
            .zip(&self.acc)
            .map(|(e, a)| {
                let (measured, passed) = match &e.kind {
                    ExpectKind::Reach { phase, within } => {
                        let t = match phase {
                            PhaseRef::Done => {
                                (trace.ending == Ending::Done).then_some(trace.sim_time)
                            }
                            PhaseRef::Phase(i) => trace
                                .entries
                                .iter()
                                .find(|(k, _)| *k == i.0)
                                .map(|(_, t)| *t),
                            PhaseRef::Fail => None,
                        };
                        (t, t.is_some_and(|t| within.is_none_or(|w| t <= w)))
                    }
                    ExpectKind::NoDivergence => (None, !diverged),
                    ExpectKind::NoContactLoss { .. } => (a.lost, a.touched && a.lost.is_none()),
                    ExpectKind::Stat {
                        stat, cmp, value, ..
                    } => {
                        let m = (a.n > 0)
                            .then(|| match stat {
                                Stat::Max => Some(a.max),
                                Stat::Min => Some(a.min),
                                Stat::Mean => Some(a.sum / a.n as f64),
                                Stat::Final => Some(a.last),
                                Stat::Rms => Some((a.sumsq / a.n as f64).sqrt()),
                                Stat::SteadyError => {
                                    // the second half of the phase's samples in time
                                    let half = 0.5 * (a.min + a.max);
                                    let tail: Vec<f64> = a
                                        .errors
                                        .iter()
                                        .filter(|(t, _)| *t >= half)
                                        .map(|(_, e)| *e)
                                        .collect();
                                    (!tail.is_empty())
                                        .then(|| tail.iter().sum::<f64>() / tail.len() as f64)
                                }
                            })
                            .flatten();
                        (m, m.is_some_and(|m| compare(m, *cmp, *value)))
                    }
                };
                let shown = |x: f64| e.unit.as_ref().map_or(x, |u| u.of(x));
                let value = measured.map(shown);
                // the limit, and which side of it passes (+1: below)
                let bound = match &e.kind {
                    ExpectKind::Stat { cmp, value: v, .. } => Some((
                        shown(*v),
                        if matches!(cmp, Cmp::Lt | Cmp::Le) {
                            1.0
                        } else {
                            -1.0
                        },
                    )),
                    ExpectKind::Reach {
                        within: Some(w), ..
                    } => Some((shown(*w), 1.0)),
                    _ => None,
                };
                let margin = match (bound, value) {
                    (Some((l, side)), Some(v)) => Some(side * (l - v)),
                    _ => None,
                };
                // normalised by the limit's magnitude, else one unit of the
                // expectation's (SI without one): see `model::margin`
                let normalised = match (margin, bound) {
                    (Some(m), Some((l, _))) if l.abs() > 0.0 => Some(m / l.abs()),
                    (Some(m), _) => Some(m),
                    (None, _) => match &e.kind {
                        ExpectKind::NoContactLoss { .. } if a.out == 0 && a.armed => {
                            Some(a.fmin / a.fmax)
                        }
                        ExpectKind::NoContactLoss { .. } if a.touched => {
                            Some(-(a.out as f64) / a.after.max(1) as f64)
                        }
                        _ if !passed => Some(UNMEASURED_FAILURE),
                        _ => None,
                    },
                };
                if let Some(n) = normalised {
                    margins.push(Margin {
                        criterion: Criterion::Expectation,
                        text: e.text.clone(),
                        phase: None,
                        normalised: signed(n, passed),
                        passed,
                    });
                }
                Checked {
                    text: e.text.clone(),
                    measured,
                    passed,
                    unit: e.unit.as_ref().map(|u| u.name.clone()),
                    value,
                    limit: bound.map(|b| b.0),
                    margin,
                }
            })
            .collect();
        margins.extend(trace.margins.iter().cloned());
        let robustness = crate::model::margin::smallest(&margins).map(|m| m.normalised);
        let verdict = if diverged {
            Outcome::Diverged
        } else if trace.ending == Ending::Done && checks.iter().all(|c| c.passed) {
            Outcome::Pass
        } else {
            Outcome::Fail
        };
        Verdict {
            task: trace.task.clone(),
            outcome: verdict,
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
            margins,
            robustness,
        }
    }
}

/// Judge a run that kept its samples against the task's expectations.
pub fn judge(trace: &Trace, expectations: &[Expectation]) -> Verdict {
    let mut j = Judge::new(expectations);
    for s in &trace.samples {
        j.push(s);
    }
    j.finish(trace)
}

/// The verdict as a table for people.
pub fn table(v: &Verdict, wall_s: f64) -> String {
    use crate::model::text::fmt_num;
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "task `{}`: {}", v.task, v.outcome.word());
    let _ = writeln!(
        s,
        "  {} after {} s simulated ({} s wall)",
        v.ending,
        fmt_num(v.sim_time_s),
        fmt_num(wall_s)
    );
    let _ = writeln!(s, "  phases:");
    for p in &v.phases {
        let _ = writeln!(s, "    {:>9} s  {}", fmt_num(p.t_enter), p.name);
    }
    for e in &v.events {
        let _ = writeln!(s, "  at {} s: {}", fmt_num(e.t), e.what);
    }
    let _ = writeln!(s, "  expectations:");
    for e in &v.expectations {
        // in the expectation's own unit, with the margin to its limit
        let measured = e.measured_text();
        let margin = e
            .margin_text()
            .map_or(String::new(), |m| format!("  (margin {m})"));
        let _ = writeln!(
            s,
            "    {}  {} measured {measured}{margin}",
            if e.passed { "pass" } else { "FAIL" },
            crate::model::text::pad(&e.text, 40),
        );
    }
    s
}
