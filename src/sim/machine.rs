//! The phase machine: which phase runs, since when, and where its aborts,
//! guards and timeout send it (in that order of precedence). Phases entered
//! at one instant more often than there are phases are guards that cycle,
//! which ends the run in `fail`.

use super::signals::{Signals, holds};
use crate::model::artifact::{CompiledPhase, CompiledTask, PhaseId, PhaseRef};
use crate::model::outcome::{Ending, FailedBy};

pub(crate) struct PhaseMachine {
    pub(crate) phase: PhaseId,
    pub(crate) t_enter: f64,
    /// (phase, entry time) in order of visit.
    pub(crate) entries: Vec<(usize, f64)>,
    phases: usize,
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
        }
    }

    /// Where the phase's aborts, then guards, then timeout send it at time t.
    pub(crate) fn next(&mut self, p: &CompiledPhase, sig: &Signals, t: f64) -> Next {
        let fired = p
            .aborts
            .iter()
            .find(|a| holds(&a.when, sig))
            .map(|a| (a.target, format!("abort `{}`", a.text), FailedBy::Abort))
            .or_else(|| {
                p.transitions
                    .iter()
                    .find(|tr| holds(&tr.when, sig))
                    .map(|tr| (tr.target, format!("`{}`", tr.text), FailedBy::Guard))
            })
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
                self.entries.push((i.0, t));
                Next::Entered(i)
            }
        }
    }
}
