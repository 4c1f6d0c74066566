//! The phase machine: which phase runs, since when, and where its aborts,
//! guards and timeout send it (in that order of precedence). Phases entered
//! at one instant more often than there are phases are guards that cycle,
//! which ends the run in `fail`. A guard with a dwell (`for 20 ms`) fires at
//! the first tick its condition has held at every tick since a tick at
//! least that long ago.

use super::signals::{Signals, holds};
use crate::model::artifact::{CompiledPhase, CompiledTask, PhaseId, PhaseRef};
use crate::model::outcome::{Ending, FailedBy};
use crate::model::task::Transition;

pub(crate) struct PhaseMachine {
    pub(crate) phase: PhaseId,
    pub(crate) t_enter: f64,
    /// (phase, entry time) in order of visit.
    pub(crate) entries: Vec<(usize, f64)>,
    phases: usize,
    /// Since when each abort, then each guard, of the phase has held (None:
    /// it did not hold at the last tick).
    held: Vec<Option<f64>>,
}

/// Whether a guard fires at t, tracking since when its condition holds.
fn fires(held: &mut Option<f64>, tr: &Transition, sig: &Signals, t: f64) -> bool {
    if !holds(&tr.when, sig) {
        *held = None;
        return false;
    }
    let since = *held.get_or_insert(t);
    t - since >= tr.dwell - 1e-12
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
    pub(crate) fn new(task: &CompiledTask) -> PhaseMachine {
        PhaseMachine {
            phase: PhaseId(0),
            t_enter: 0.0,
            entries: vec![(0, 0.0)],
            phases: task.phases.len(),
            held: Vec::new(),
        }
    }

    /// Where the phase's aborts, then guards, then timeout send it at time t.
    pub(crate) fn next(&mut self, p: &CompiledPhase, sig: &Signals, t: f64) -> Next {
        let n = p.aborts.len();
        self.held.resize(n + p.transitions.len(), None);
        // every guard is decided at every tick, so each one's dwell is tracked
        let mut abort = None;
        for (a, held) in p.aborts.iter().zip(&mut self.held[..n]) {
            if fires(held, a, sig, t) && abort.is_none() {
                abort = Some(a);
            }
        }
        let mut guard = None;
        for (g, held) in p.transitions.iter().zip(&mut self.held[n..]) {
            if fires(held, g, sig, t) && guard.is_none() {
                guard = Some(g);
            }
        }
        let fired = abort
            .map(|a| (a.target, format!("abort `{}`", a.text), FailedBy::Abort))
            .or_else(|| guard.map(|tr| (tr.target, format!("`{}`", tr.text), FailedBy::Guard)))
            .or_else(|| {
                p.timeout
                    .as_ref()
                    .filter(|to| t - self.t_enter >= to.after - 1e-12)
                    .map(|to| {
                        (
                            to.target,
                            format!("timeout of phase `{}`", p.name),
                            FailedBy::Timeout,
                        )
                    })
            });
        let Some((target, reason, by)) = fired else {
            return Next::Stay;
        };
        match target {
            PhaseRef::Done => Next::Ended(Ending::Done),
            PhaseRef::Fail => Next::Ended(Ending::Failed { reason, by }),
            PhaseRef::Phase(i) => {
                let same_instant = self.entries.iter().rev().take_while(|e| e.1 == t).count();
                if same_instant > self.phases {
                    return Next::Ended(Ending::Failed {
                        reason: format!("the phases' guards cycle at t = {t} s"),
                        by: FailedBy::Guard,
                    });
                }
                self.phase = i;
                self.t_enter = t;
                self.held.clear();
                self.entries.push((i.0, t));
                Next::Entered(i)
            }
        }
    }
}
