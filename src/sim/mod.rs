//! The runtime: a compiled task executed on a simulated plant in contact.
//!
//! `CompiledTask → Runtime::new → step… → Trace` with the samples streamed
//! to a sink ([`run_with`]; the online judge of [`verdict`] takes them), or
//! kept ([`run`]).
//!
//! Parts: [`runtime`] (the tick), [`mechanism`] (the plant, the tool body
//! behind a wrist and the parts' coordinates under one integrator), [`plant`]
//! (the rigid body and the two-link arm), [`env`](mod@env) (walls, planes,
//! surfaces, the hole, the screw, cranks, hinges and sliders), [`control`]
//! (one law per type), the sensor, the
//! disturbance d of (7-35), the phase machine and the moving frames; [`trace`]
//! (samples, CSV) and [`plot`].
//!
//! The plant step is chosen from the stiffest rate the explicit integrator
//! sees so that ω·dt ≤ 0.2, at least [`MIN_SUBSTEPS`] per tick ([`mechanism`]
//! states the rule); at k_E = 1e7 N/m on 0.1 kg and 1 kHz that is 50
//! sub-steps per tick. The ω·dt rule alone keeps the sampled loop on the exact
//! zero-order-hold model TF0503 analyses (second order): force_1dof at ω·T = 0.1 with one step per tick
//! stays within 7 mN of it on 10 N (1.8 mN with two steps; the test allows 50
//! mN). Everything is deterministic for a seed: the only randomness is the
//! sensor noise and the disturbance's waves, drawn from a ChaCha8 generator
//! seeded with it. A run diverges on NaN, 1 MJ of kinetic energy, 10 m of
//! travel or 5 cm of penetration. What cannot be modelled (a peg that does not
//! fit) is refused with [`SimError::Unsupported`], an artifact whose parts do
//! not fit together with [`SimError::Invalid`].

pub mod control;
mod disturbance;
mod env;
mod frames;
mod machine;
pub(crate) mod mechanism;
mod plant;
pub(crate) mod plot;
mod rotation;
mod runtime;
mod sensor;
mod signals;
pub mod target;
mod trace;
pub mod verdict;

use crate::model::artifact::CompiledTask;
pub use crate::model::outcome::{Ending, FailedBy};
use crate::model::text::fmt_num;
pub use crate::model::work::{STEP_RATE, Work};
pub use plot::DrawError;
pub use runtime::{Runtime, Step};
pub use signals::{Signals, compare};
pub use trace::{
    ARM_JOINTS, CONTACT_POINTS, Columns, Csv, Decimator, JOINT_SIGNALS, Sample, Trace, columns,
    joint_columns, tick_time, trace_csv, unwrap_rotation,
};

#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// The task needs a model the simulator does not have yet.
    Unsupported(String),
    /// The artifact's parts do not fit together (an edited or corrupted file).
    Invalid(String),
    /// The wall-clock deadline of [`Options::deadline`] passed at this simulated time \[s\].
    Deadline { sim_time: f64 },
    /// The run would take more plant steps than [`Options::max_steps`]
    /// allows; refused before its first tick.
    WorkLimit { work: Work, limit: u64 },
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::Unsupported(s) => write!(f, "cannot simulate this task yet: {s}"),
            SimError::Invalid(s) => write!(f, "not a runnable artifact: {s}"),
            SimError::Deadline { sim_time } => write!(
                f,
                "the wall-clock limit passed after {sim_time:.3} s simulated"
            ),
            SimError::WorkLimit { work, limit } => write!(
                f,
                "this run would take {work}, above the limit of {} plant steps (raise it with --max-steps)",
                fmt_num(*limit as f64)
            ),
        }
    }
}

impl std::error::Error for SimError {}

impl crate::model::outcome::ExitStatus for SimError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// Penetration beyond which a run has diverged \[m\]: no compliant contact
/// deforms 5 cm.
pub const RUNAWAY_DEPTH: f64 = 0.05;

/// Fewest plant steps per control tick (the ω·h ≤ [`STEP_RATE`] rule decides above it).
pub const MIN_SUBSTEPS: usize = 1;

/// Run options.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Stop after this much simulated time \[s\] (default: the sum of the phases' timeouts + 1 s).
    pub max_time: Option<f64>,
    /// Give up with [`SimError::Deadline`] when the wall clock passes this
    /// instant (checked every 64 ticks): a batch's `--case-timeout`.
    pub deadline: Option<std::time::Instant>,
    /// Take this many times the plant steps the step rule picks (0 or 1: as
    /// picked), and under an export target's law sample its servo this many
    /// times more often, for convergence studies.
    pub refine: usize,
    /// Refuse a run whose [`Work`] exceeds this many plant steps (default
    /// [`DEFAULT_MAX_STEPS`]).
    pub max_steps: Option<u64>,
}

/// The default cap on a run's plant steps: 10⁸, two thousand times what
/// the largest example needs (the screw, 5·10⁴; `run --max-steps 0` prints a
/// run's count in its refusal).
pub const DEFAULT_MAX_STEPS: u64 = 100_000_000;

/// The default wall-clock limit of a `run` and of each `batch` case \[s\]:
/// ten minutes, far above any example (the slowest takes under a second)
/// and short enough that a run that cannot end is noticed.
pub const DEFAULT_WALL_LIMIT: f64 = 600.0;

/// The instant `secs` of wall clock after `start`; a limit too large for a
/// `Duration` or an `Instant` (`1e308`, `inf`) is no limit at all.
pub fn deadline_after(start: std::time::Instant, secs: f64) -> Option<std::time::Instant> {
    std::time::Duration::try_from_secs_f64(secs.max(0.0))
        .ok()
        .and_then(|d| start.checked_add(d))
}

/// What a run of `task` under `opts` will cost, or why it cannot start.
pub fn work(task: &CompiledTask, opts: &Options) -> Result<Work, SimError> {
    let opts = Options {
        max_steps: Some(u64::MAX),
        ..opts.clone()
    };
    Runtime::new(task, &opts).map(|rt| rt.work())
}

/// Simulate a compiled task, keeping every sample in the trace.
pub fn run(task: &CompiledTask, opts: &Options) -> Result<Trace, SimError> {
    let mut samples = Vec::new();
    let mut trace = run_with(task, opts, &mut |s: &Sample| samples.push(s.clone()))?;
    trace.samples = samples;
    Ok(trace)
}

/// The artifact a target's program runs on: ticking at the target's cycle
/// rate (the exits judged and the samples taken once a cycle, as the
/// exported programs monitor them; the servo re-commands the plant
/// [`LawKind::servo_ticks`](crate::model::target::LawKind::servo_ticks)
/// times a cycle inside the tick) and, under ros2's admittance controller, without the task's
/// sensor filter (the exported `filter_coefficient` is that filter).
pub fn target_artifact(
    task: &CompiledTask,
    program: &crate::model::target::TargetProgram,
) -> CompiledTask {
    let mut t = task.clone();
    t.control.rate_hz = program.robot.rate_hz;
    if program.law == crate::model::target::LawKind::Admittance
        && let Some(s) = &mut t.sensor
    {
        s.filter_hz = None;
    }
    t
}

/// Simulate an export target's program on `task` (made by
/// [`target_artifact`]), handing each sample to `sink`.
pub fn run_target_with(
    task: &CompiledTask,
    program: &crate::model::target::TargetProgram,
    opts: &Options,
    sink: &mut dyn FnMut(&Sample),
) -> Result<Trace, SimError> {
    let mut rt = Runtime::with_target(task, Some(program), opts)?;
    loop {
        if let Step::Ended(ending) = rt.step(sink)? {
            if ending == crate::model::outcome::Ending::Done {
                rt.release()?;
            }
            return Ok(rt.into_trace(ending));
        }
    }
}

/// Step a runtime to its end, handing each sample to `sink`.
fn run_runtime(mut rt: Runtime, sink: &mut dyn FnMut(&Sample)) -> Result<Trace, SimError> {
    loop {
        if let Step::Ended(ending) = rt.step(sink)? {
            return Ok(rt.into_trace(ending));
        }
    }
}

/// Simulate a compiled task, handing each sample to `sink` as it is made and
/// keeping none (the returned trace's `samples` is empty): a run then holds
/// what its sink keeps, and the loop allocates nothing per tick.
pub fn run_with(
    task: &CompiledTask,
    opts: &Options,
    sink: &mut dyn FnMut(&Sample),
) -> Result<Trace, SimError> {
    run_runtime(Runtime::new(task, opts)?, sink)
}
