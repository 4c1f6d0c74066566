//! Robustness margins: how far a run was from failing each of its criteria,
//! signed and dimensionless, in the spirit of the quantitative semantics of
//! signal temporal logic (Donzé and Maler, *Robust satisfaction of temporal
//! logic over real-valued signals*, 2010): a comparison `s > v` has the
//! robustness (s − v)/scale, a conjunction the least of its parts', a
//! disjunction the greatest, "at some tick, held for the dwell" the greatest
//! over ticks of the least over the dwell's window.
//!
//! The scale makes criteria of different units comparable: the limit's
//! magnitude where it is not zero, else one reference unit of the signal
//! ([`reference_scale`]: 1 N, 0.1 N·m, 1 mm, 1°, 1 mm/s, 1°/s, 1 s). So a
//! force that peaked at 8 N under `max |fx| < 10 N` has the margin 0.2, and a
//! guard `fz > 5 N` that reached 4 N before its phase timed out has −0.2.
//!
//! Invariant: a margin is ≥ 0 exactly when its criterion held, and the run
//! passes exactly when every margin is ≥ 0 and it reached `done` (a run that
//! failed with no quantitative criterion to show it carries a margin for its
//! ending). Where a criterion failed with no measure of by how much (a phase
//! never entered), its margin is the smallest negative number: the
//! quantitative criteria that failed with it come first.

use crate::model::axis::VarKind;
use crate::model::task::Signal;
use serde::{Deserialize, Serialize};

/// What a margin is of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// An `expect` line: the margin of its measured value to its limit.
    Expectation,
    /// An `abort` of a phase, or a guard that sends it to `fail`: minus how
    /// close its condition came to firing (held for its dwell).
    Abort,
    /// A phase timeout that sends it to `fail`: the fraction of the timeout
    /// left when a guard moved the phase on, or (timed out) how close the
    /// best of its guards came to firing.
    Timeout,
    /// The run's simulated-time limit: how close the last phase's guards
    /// came to firing.
    TimeLimit,
    /// The run diverged (−1).
    Divergence,
    /// The run ended in `fail` another way (a protective stop, guards that
    /// cycle): −1.
    Ending,
}

impl Criterion {
    pub fn word(self) -> &'static str {
        match self {
            Criterion::Expectation => "expectation",
            Criterion::Abort => "abort",
            Criterion::Timeout => "timeout",
            Criterion::TimeLimit => "time limit",
            Criterion::Divergence => "divergence",
            Criterion::Ending => "ending",
        }
    }
}

/// One criterion's margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Margin {
    pub criterion: Criterion,
    /// The expectation's text, the abort's or guard's statement, or
    /// `timeout of phase `NAME``.
    pub text: String,
    /// The phase it belongs to (aborts and timeouts), by name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<String>,
    /// Signed and dimensionless (the module's scale): ≥ 0 where the
    /// criterion held.
    pub normalised: f64,
    pub passed: bool,
}

impl Margin {
    /// What the margin's criterion is, for people: `expectation "max |fx| <
    /// 10 N"`, `abort "abort if |fx| > 14 N" of phase insert`.
    pub fn describe(&self) -> String {
        match &self.phase {
            Some(p) if self.criterion == Criterion::Abort => {
                format!("{} `{}` of phase `{p}`", self.criterion.word(), self.text)
            }
            _ => format!("{} `{}`", self.criterion.word(), self.text),
        }
    }
}

/// The smallest negative margin: a failure with no measure of its depth.
pub const UNMEASURED_FAILURE: f64 = -f64::MIN_POSITIVE;

/// A margin whose sign agrees with whether its criterion held: a held
/// criterion's is at least 0 and a failed one's below it (a quantity right
/// at a strict limit, or a window the machine's tick tolerance decided).
pub fn signed(normalised: f64, passed: bool) -> f64 {
    // finite, so that every report reads back (JSON has no infinity): an
    // abort whose window never filled is as far from firing as can be
    let m = if normalised.is_nan() {
        if passed { 0.0 } else { UNMEASURED_FAILURE }
    } else {
        normalised.clamp(-f64::MAX, f64::MAX)
    };
    if passed {
        m.max(0.0)
    } else {
        m.min(UNMEASURED_FAILURE)
    }
}

/// One reference unit of a signal (SI), the scale of a comparison with a
/// zero limit: 1 N, 0.1 N·m, 1 mm, 1°, 1 mm/s, 1°/s, 1 s, 1 mm of path.
pub fn reference_scale(signal: &Signal) -> f64 {
    const DEG: f64 = std::f64::consts::PI / 180.0;
    let axis = |var: &VarKind, rotational: bool| match (var, rotational) {
        (VarKind::Wrench, false) => 1.0,
        (VarKind::Wrench, true) => 0.1,
        (VarKind::Position | VarKind::Velocity, false) => 1e-3,
        (VarKind::Position | VarKind::Velocity, true) => DEG,
    };
    match signal {
        Signal::Axis { var, axis: a, .. } => axis(var, *a >= 3),
        Signal::Norm { var, first_axis } => axis(var, *first_axis >= 3),
        Signal::PhaseTime | Signal::Time => 1.0,
        Signal::Distance => 1e-3,
        Signal::Joint { quantity, .. } => match quantity {
            crate::model::task::JointQuantity::Angle => DEG,
            crate::model::task::JointQuantity::Travel => 1e-3,
        },
    }
}

/// The scale of a limit `value` on `signal`: its magnitude, or the signal's
/// reference unit for a zero limit.
pub fn scale_of(value: f64, signal: &Signal) -> f64 {
    if value.abs() > 0.0 && value.is_finite() {
        value.abs()
    } else {
        reference_scale(signal)
    }
}

/// The smallest of some margins (the run's robustness), the first where
/// several tie.
pub fn smallest(margins: &[Margin]) -> Option<&Margin> {
    margins
        .iter()
        .fold(None, |best: Option<&Margin>, m| match best {
            Some(b) if b.normalised <= m.normalised => Some(b),
            _ => Some(m),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sign_follows_the_criterion() {
        assert_eq!(signed(0.3, true), 0.3);
        assert_eq!(signed(-0.0, true), 0.0);
        assert!(signed(0.0, false) < 0.0);
        assert!(signed(0.2, false) < 0.0);
        assert_eq!(signed(-0.4, false), -0.4);
        assert!(signed(f64::NAN, false) < 0.0);
        assert_eq!(signed(f64::NAN, true), 0.0);
        assert_eq!(signed(f64::INFINITY, true), f64::MAX);
        assert_eq!(signed(f64::NEG_INFINITY, false), -f64::MAX);
    }

    #[test]
    fn a_zero_limit_takes_the_signal_unit() {
        let fx = Signal::Axis {
            var: VarKind::Wrench,
            axis: 0,
            abs: true,
        };
        assert_eq!(scale_of(10.0, &fx), 10.0);
        assert_eq!(scale_of(0.0, &fx), 1.0);
        let x = Signal::Axis {
            var: VarKind::Position,
            axis: 0,
            abs: false,
        };
        assert_eq!(scale_of(-0.0, &x), 1e-3);
    }
}
