//! One outcome vocabulary: how a run ended ([`Ending`], [`FailedBy`]), how a
//! run or a batch case turned out ([`Outcome`]), what a batch case must turn
//! out as ([`Expected`], [`FailReason`]), and the exit status every result and
//! error of the command line maps to ([`ExitStatus`]).

use serde::{Deserialize, Serialize};

/// What a process exits with for a result or an error: 0 success, 1 a
/// finding (a failed run, a lint error, a case not as expected), 2 an error
/// of use, input or environment.
pub trait ExitStatus {
    fn exit_code(&self) -> u8;
}

/// How a run or a batch case turned out. A run's verdict is one of the first
/// three; a batch case can also run out of wall clock or fail to run at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// `done` was reached and every expectation holds.
    Pass,
    /// The run ended in `fail`, at its time limit, or an expectation failed.
    Fail,
    /// The plant state left its bounds (NaN, energy, travel, penetration).
    Diverged,
    /// The case ran past its wall-clock limit (`--case-timeout`).
    CaseTimeout,
    /// The case could not run: its overrides make the task ill-formed, the
    /// simulator cannot model it, or it panicked.
    Error,
}

impl Outcome {
    /// The word people read (`PASS`, `FAIL`, `DIVERGED`, ...).
    pub fn word(self) -> &'static str {
        match self {
            Outcome::Pass => "PASS",
            Outcome::Fail => "FAIL",
            Outcome::Diverged => "DIVERGED",
            Outcome::CaseTimeout => "CASE TIMEOUT",
            Outcome::Error => "ERROR",
        }
    }

    /// A failure of the task itself (not of running it).
    pub fn is_failure(self) -> bool {
        matches!(self, Outcome::Fail | Outcome::Diverged)
    }
}

impl ExitStatus for Outcome {
    fn exit_code(&self) -> u8 {
        match self {
            Outcome::Pass => 0,
            _ => 1,
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::Diverged => "diverged",
            Outcome::CaseTimeout => "case_timeout",
            Outcome::Error => "error",
        })
    }
}

/// What sent a run to `fail` (the batch's `expect: { fail: timeout | abort }`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailedBy {
    /// A phase's `timeout … -> fail`, or the run's time limit.
    Timeout,
    /// An `abort when … -> fail`.
    Abort,
    /// An `until … -> fail` guard, or guards that cycle.
    Guard,
    /// The robot's own protective stop: a joint past its position limit or
    /// faster than its velocity limit (a `plant urdf` arm).
    ProtectiveStop,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Ending {
    Done,
    /// The `fail` phase was entered: by a timeout, an abort, or a transition;
    /// `reason` says which, for people.
    Failed {
        reason: String,
        by: FailedBy,
    },
    Diverged {
        reason: String,
    },
    /// The run's time limit passed before `done` or `fail`.
    TimeLimit,
}

impl Ending {
    /// What sent the run to `fail`; the run's time limit counts as a timeout.
    pub fn failed_by(&self) -> Option<FailedBy> {
        match self {
            Ending::Failed { by, .. } => Some(*by),
            Ending::TimeLimit => Some(FailedBy::Timeout),
            Ending::Done | Ending::Diverged { .. } => None,
        }
    }
}

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ending::Done => f.write_str("reached `done`"),
            Ending::Failed { reason, .. } => write!(f, "failed: {reason}"),
            Ending::Diverged { reason } => write!(f, "diverged: {reason}"),
            Ending::TimeLimit => f.write_str("stopped at the time limit"),
        }
    }
}

/// Why a negative control must fail.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailReason {
    /// The run diverged.
    Diverged,
    /// A phase's timeout (or the run's time limit) ended it.
    Timeout,
    /// An abort condition fired.
    Abort,
    /// The robot's protective stop ended it (a joint past its limits).
    ProtectiveStop,
    /// This expectation failed (its text, or the text before `during`).
    Expectation(String),
}

/// The outcome a batch case must have.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expected {
    Pass,
    /// Fail or diverge, for the reason if one is given.
    Fail(Option<FailReason>),
    /// Any verdict (an exploratory sweep); an error or a case timeout is still unexpected.
    Any,
}

impl std::fmt::Display for Expected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Expected::Pass => write!(f, "pass"),
            Expected::Any => write!(f, "any"),
            Expected::Fail(None) => write!(f, "fail"),
            Expected::Fail(Some(FailReason::Diverged)) => write!(f, "fail: diverged"),
            Expected::Fail(Some(FailReason::Timeout)) => write!(f, "fail: timeout"),
            Expected::Fail(Some(FailReason::Abort)) => write!(f, "fail: abort"),
            Expected::Fail(Some(FailReason::ProtectiveStop)) => write!(f, "fail: protective_stop"),
            Expected::Fail(Some(FailReason::Expectation(t))) => {
                write!(f, "fail: expectation \"{t}\"")
            }
        }
    }
}

/// Whether an expectation's text is the one a manifest names: equal, or equal
/// to its part before ` during ` (white space folded).
pub fn expectation_matches(text: &str, wanted: &str) -> bool {
    let norm = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    let (t, w) = (norm(text), norm(wanted));
    t == w || t.split(" during ").next() == Some(w.as_str())
}

impl Expected {
    /// Whether a case that turned out `outcome`, ended `ending` and failed the
    /// expectations `failed` (their texts) is as expected.
    pub fn met_by<'a>(
        &self,
        outcome: Outcome,
        ending: Option<&Ending>,
        mut failed: impl Iterator<Item = &'a str>,
    ) -> bool {
        match self {
            Expected::Pass => outcome == Outcome::Pass,
            Expected::Any => matches!(outcome, Outcome::Pass | Outcome::Fail | Outcome::Diverged),
            Expected::Fail(reason) => {
                let by = ending.and_then(Ending::failed_by);
                outcome.is_failure()
                    && match reason {
                        None => true,
                        Some(FailReason::Diverged) => outcome == Outcome::Diverged,
                        Some(FailReason::Timeout) => by == Some(FailedBy::Timeout),
                        Some(FailReason::Abort) => by == Some(FailedBy::Abort),
                        Some(FailReason::ProtectiveStop) => by == Some(FailedBy::ProtectiveStop),
                        Some(FailReason::Expectation(text)) => {
                            failed.any(|t| expectation_matches(t, text))
                        }
                    }
            }
        }
    }
}
