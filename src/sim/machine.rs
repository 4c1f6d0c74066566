//! The phase machine: which phase runs, since when, and where its aborts,
//! guards and timeout send it (in that order of precedence). Phases entered
//! at one instant more often than there are phases are guards that cycle,
//! which ends the run in `fail`. A guard with a dwell (`for 20 ms`) fires at
//! the first tick its condition has held at every tick since a tick at
//! least that long ago.
//!
//! The machine also measures how close each phase came to failing
//! ([`crate::model::margin`]): for each abort (and guard to `fail`) the
//! greatest, over the phase's ticks, of its condition's least robustness
//! over the dwell's window (a monotone deque: O(1) a tick); for a timeout to
//! `fail`, the fraction of it left when a guard moved the phase on, or the
//! best window of its guards when it fired.

use super::signals::{Signals, decide};
use crate::model::artifact::{CompiledPhase, CompiledTask, PhaseId, PhaseRef};
use crate::model::margin::{Criterion, Margin, UNMEASURED_FAILURE, signed};
use crate::model::outcome::{Ending, FailedBy};
use crate::model::task::Transition;
use std::collections::VecDeque;

pub(crate) struct PhaseMachine {
    pub(crate) phase: PhaseId,
    pub(crate) t_enter: f64,
    /// (phase, entry time) in order of visit.
    pub(crate) entries: Vec<(usize, f64)>,
    phases: usize,
    /// Since when each abort, then each guard, of the phase has held (None:
    /// it did not hold at the last tick).
    held: Vec<Option<f64>>,
    /// The same guards' robustness windows, and the margins of the phases
    /// left so far (the run's, once it ended: [`PhaseMachine::finish`]).
    windows: Vec<Window>,
    pub(crate) margins: Vec<Margin>,
    /// The control period \[s\]: ticks within a phase are counted by it.
    period: f64,
    /// Whether the machine ended the run (its margins are complete).
    ended: bool,
}

/// A guard's robustness over its dwell's window ("held at every tick of
/// the last `span` periods"): a deque of (tick, robustness) increasing in
/// robustness, whose front is the window's least.
#[derive(Clone, Debug, Default)]
struct Window {
    span: usize,
    q: VecDeque<(usize, f64)>,
    /// The greatest window minimum so far (−∞ before a whole window).
    best: f64,
}

impl Window {
    fn new(dwell: f64, period: f64) -> Window {
        // the machine fires once t − since ≥ dwell − 1e-12: `span` periods back
        let span = ((dwell - 1e-12) / period).ceil().max(0.0) as usize;
        Window {
            span,
            q: VecDeque::new(),
            best: f64::NEG_INFINITY,
        }
    }

    fn push(&mut self, k: usize, r: f64) {
        while self.q.back().is_some_and(|b| b.1 >= r) {
            self.q.pop_back();
        }
        self.q.push_back((k, r));
        while self.q.front().is_some_and(|f| f.0 + self.span < k) {
            self.q.pop_front();
        }
        if k >= self.span
            && let Some(f) = self.q.front()
        {
            self.best = self.best.max(f.1);
        }
    }
}

/// Whether a guard fires at t, its condition holding there or not
/// (`holds`), tracking since when it holds.
fn fires(held: &mut Option<f64>, tr: &Transition, holds: bool, t: f64) -> bool {
    if !holds {
        *held = None;
        return false;
    }
    let since = *held.get_or_insert(t);
    t - since >= tr.dwell - 1e-12
}

/// How a phase was left: by its abort or guard `i` (aborts first), its
/// timeout, or something else of the run's (a divergence).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Exit {
    Guard(usize),
    Timeout,
    Other,
}

/// What the machine decided at a tick.
pub(crate) enum Next {
    /// Stay in the phase.
    Stay,
    /// A new phase was entered (its controller starts afresh).
    Entered(PhaseId),
    Ended(Ending),
}

impl PhaseMachine {
    /// The machine of `task`, ticking every `period` seconds.
    pub(crate) fn new(task: &CompiledTask, period: f64) -> PhaseMachine {
        PhaseMachine {
            phase: PhaseId(0),
            t_enter: 0.0,
            entries: vec![(0, 0.0)],
            phases: task.phases.len(),
            held: Vec::new(),
            windows: Vec::new(),
            margins: Vec::new(),
            period,
            ended: false,
        }
    }

    /// The margins of phase `p`, left at phase time `tau` by `exit` (None:
    /// the run ended in it another way).
    fn close(&mut self, p: &CompiledPhase, tau: f64, exit: Option<Exit>) {
        let n = p.aborts.len();
        let phase = Some(p.name.clone());
        // aborts, then guards to `fail`: minus how close each came to firing
        let fail_guards = p
            .transitions
            .iter()
            .enumerate()
            .filter(|(_, g)| g.target == PhaseRef::Fail)
            .map(|(i, g)| (n + i, g));
        for (i, tr) in p.aborts.iter().enumerate().chain(fail_guards) {
            let best = self.windows.get(i).map_or(f64::NEG_INFINITY, |w| w.best);
            let fired = exit == Some(Exit::Guard(i));
            self.margins.push(Margin {
                criterion: Criterion::Abort,
                text: tr.text.clone(),
                phase: phase.clone(),
                normalised: signed(-best, !fired),
                passed: !fired,
            });
        }
        // the best window of the guards that move the phase on
        let progress = || {
            p.transitions
                .iter()
                .enumerate()
                .filter(|(_, g)| g.target != PhaseRef::Fail)
                .filter_map(|(i, _)| self.windows.get(n + i).map(|w| w.best))
                .fold(UNMEASURED_FAILURE, f64::max)
        };
        if let Some(to) = p.timeout.as_ref().filter(|to| to.target == PhaseRef::Fail) {
            let (normalised, passed) = match exit {
                Some(Exit::Timeout) => (progress(), false),
                Some(Exit::Guard(i)) if i >= n => ((to.after - tau) / to.after, true),
                _ => (f64::NAN, true),
            };
            if !normalised.is_nan() {
                self.margins.push(Margin {
                    criterion: Criterion::Timeout,
                    text: format!("timeout of phase `{}`", p.name),
                    phase: phase.clone(),
                    normalised: signed(normalised, passed),
                    passed,
                });
            }
        }
        if exit.is_none() {
            self.margins.push(Margin {
                criterion: Criterion::TimeLimit,
                text: format!("the run's time limit, in phase `{}`", p.name),
                phase,
                normalised: signed(progress(), false),
                passed: false,
            });
        }
    }

    /// Complete the margins of a run that ended as `ending` at time `t`
    /// without the machine ending it (a divergence, a protective stop, the
    /// time limit): the current phase's, and the ending's own.
    pub(crate) fn finish(&mut self, task: &CompiledTask, ending: &Ending, t: f64) {
        if self.ended {
            return;
        }
        self.ended = true;
        let p = &task.phases[self.phase.0];
        let tau = t - self.t_enter;
        match ending {
            Ending::TimeLimit => self.close(p, tau, None),
            // ended by nothing of the phase's: its aborts held
            _ => self.close(p, tau, Some(Exit::Other)),
        }
        let (criterion, text) = match ending {
            Ending::Diverged { reason } => (Criterion::Divergence, reason.clone()),
            Ending::Failed { reason, .. } => (Criterion::Ending, reason.clone()),
            _ => return,
        };
        self.margins.push(Margin {
            criterion,
            text,
            phase: Some(p.name.clone()),
            normalised: -1.0,
            passed: false,
        });
    }

    /// Where the phase's aborts, then guards, then timeout send it at time t.
    pub(crate) fn next(&mut self, p: &CompiledPhase, sig: &Signals, t: f64) -> Next {
        let n = p.aborts.len();
        let guards = n + p.transitions.len();
        self.held.resize(guards, None);
        if self.windows.len() != guards {
            self.windows = p
                .aborts
                .iter()
                .chain(&p.transitions)
                .map(|g| Window::new(g.dwell, self.period))
                .collect();
        }
        // the tick's index in the phase
        let k = ((t - self.t_enter) / self.period).round().max(0.0) as usize;
        // every guard is decided at every tick, so each one's dwell is tracked
        let mut fired_at = None;
        for (i, (g, held)) in p
            .aborts
            .iter()
            .chain(&p.transitions)
            .zip(&mut self.held)
            .enumerate()
        {
            let (holds, r) = decide(&g.when, sig);
            self.windows[i].push(k, r);
            // aborts first, then guards, each in order
            if fires(held, g, holds, t) && fired_at.is_none() {
                fired_at = Some(i);
            }
        }
        let tau = t - self.t_enter;
        let fired = fired_at
            .map(|i| {
                let (g, by, reason) = if i < n {
                    (
                        &p.aborts[i],
                        FailedBy::Abort,
                        format!("abort `{}`", p.aborts[i].text),
                    )
                } else {
                    let g = &p.transitions[i - n];
                    (g, FailedBy::Guard, format!("`{}`", g.text))
                };
                (g.target, reason, by, Exit::Guard(i))
            })
            .or_else(|| {
                p.timeout
                    .as_ref()
                    .filter(|to| tau >= to.after - 1e-12)
                    .map(|to| {
                        (
                            to.target,
                            format!("timeout of phase `{}`", p.name),
                            FailedBy::Timeout,
                            Exit::Timeout,
                        )
                    })
            });
        let Some((target, reason, by, exit)) = fired else {
            return Next::Stay;
        };
        match target {
            PhaseRef::Done => {
                self.close(p, tau, Some(exit));
                self.ended = true;
                Next::Ended(Ending::Done)
            }
            PhaseRef::Fail => {
                self.close(p, tau, Some(exit));
                self.ended = true;
                Next::Ended(Ending::Failed { reason, by })
            }
            PhaseRef::Phase(i) => {
                let same_instant = self.entries.iter().rev().take_while(|e| e.1 == t).count();
                if same_instant > self.phases {
                    // not ended here: `finish` records the ending
                    return Next::Ended(Ending::Failed {
                        reason: format!("the phases' guards cycle at t = {t} s"),
                        by: FailedBy::Guard,
                    });
                }
                self.close(p, tau, Some(exit));
                self.phase = i;
                self.t_enter = t;
                self.held.clear();
                self.windows.clear();
                self.entries.push((i.0, t));
                Next::Entered(i)
            }
        }
    }
}
