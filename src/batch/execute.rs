//! Running cases: each compiled through the front door and simulated with
//! the online judge, isolated (a panic is that case's `error`, a wall-clock
//! limit its `case_timeout`), on a rayon pool; results come back in the
//! cases' order.

use super::case::Case;
use crate::driver;
use crate::model::artifact::CompiledTask;
use crate::model::outcome::{Ending, ExitStatus, Expected, Outcome};
use crate::sim::verdict::{Checked, Verdict};
use crate::sim::{self, SimError};
use serde::{Deserialize, Serialize};

/// What running a case gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    pub outcome: Outcome,
    /// The run's verdict (absent when the case could not run to its end).
    pub verdict: Option<Verdict>,
    /// Why the case could not run, or where its wall-clock limit stopped it.
    pub error: Option<String>,
    pub wall_time_s: f64,
}

impl CaseResult {
    /// A run to its end.
    pub fn ran(verdict: Verdict, wall: f64) -> CaseResult {
        CaseResult {
            outcome: verdict.outcome,
            verdict: Some(verdict),
            error: None,
            wall_time_s: wall,
        }
    }

    /// A case that could not run (or ran out of wall clock: `outcome` says which).
    pub fn error(outcome: Outcome, message: impl Into<String>, wall: f64) -> CaseResult {
        CaseResult {
            outcome,
            verdict: None,
            error: Some(message.into()),
            wall_time_s: wall,
        }
    }

    pub fn ending(&self) -> Option<&Ending> {
        self.verdict.as_ref().map(|v| &v.ending)
    }

    /// The expectations the run checked (none when it did not run).
    pub fn expectations(&self) -> &[Checked] {
        self.verdict.as_ref().map_or(&[], |v| &v.expectations)
    }

    pub fn sim_time_s(&self) -> f64 {
        self.verdict.as_ref().map_or(0.0, |v| v.sim_time_s)
    }

    /// How the run ended, or why it did not, in a few words.
    pub fn ending_text(&self) -> String {
        match (&self.verdict, &self.error) {
            (Some(v), _) => v.ending.to_string(),
            (None, Some(e)) => e.clone(),
            (None, None) => String::new(),
        }
    }
}

/// Whether a result is the outcome the case must have.
pub fn meets(expected: &Expected, r: &CaseResult) -> bool {
    expected.met_by(
        r.outcome,
        r.ending(),
        r.expectations()
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.text.as_str()),
    )
}

/// Per-case run options.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Wall-clock limit per case \[s\] (default [`sim::DEFAULT_WALL_LIMIT`];
    /// `f64::INFINITY` for none).
    pub case_timeout: f64,
    /// The cap on a case's plant steps (default [`sim::DEFAULT_MAX_STEPS`]).
    pub max_steps: u64,
    /// The simulated-time limit \[s\] (default: each task's, its timeouts + 1 s).
    pub max_time: Option<f64>,
}

impl Default for RunOptions {
    fn default() -> RunOptions {
        RunOptions {
            case_timeout: sim::DEFAULT_WALL_LIMIT,
            max_steps: sim::DEFAULT_MAX_STEPS,
            max_time: None,
        }
    }
}

/// Compile a case (its file with its overrides) into the artifact the runtime
/// executes; a task that does not compile is its first structural error.
pub fn compile_case(case: &Case) -> Result<CompiledTask, driver::PrepareError> {
    // a batch reads no diagnostic: the bias findings are not explained
    driver::prepare_with(
        &case.file,
        Some(&case.task),
        &case.overrides,
        driver::Fixes::Skip,
    )
    .map(|p| p.artifact)
}

/// What a case runs: its artifact, and under an export target's law
/// (`as:`) the program read back from the export
/// ([`driver::prepare_target`]; a refused export is the case's error).
fn prepared(
    case: &Case,
) -> Result<(CompiledTask, Option<crate::model::target::TargetProgram>), driver::TargetError> {
    match case.law {
        None => compile_case(case)
            .map(|a| (a, None))
            .map_err(driver::TargetError::Prepare),
        Some(t) => driver::prepare_target(&case.file, Some(&case.task), &case.overrides, t)
            .map(|(a, p)| (a, Some(p))),
    }
}

/// Simulate under taskframe's own law or the target's program.
fn simulate(
    artifact: &CompiledTask,
    program: Option<&crate::model::target::TargetProgram>,
    opts: &sim::Options,
    sink: &mut dyn FnMut(&sim::Sample),
) -> Result<driver::Run, SimError> {
    match program {
        None => driver::simulate(artifact, opts, sink),
        Some(p) => driver::simulate_target(artifact, p, opts, sink),
    }
}

/// Run one case: compile (or export and read back, under a target's law),
/// simulate with the online judge (nothing keeps the trace), record.
pub fn run_case(case: &Case, opts: &RunOptions) -> CaseResult {
    let wall = std::time::Instant::now();
    let elapsed = || wall.elapsed().as_secs_f64();
    let (artifact, program) = match prepared(case) {
        Ok(a) => a,
        Err(e) => return CaseResult::error(Outcome::Error, e.to_string(), elapsed()),
    };
    let sim_opts = sim::Options {
        seed: case.seed,
        max_time: opts.max_time,
        deadline: sim::deadline_after(wall, opts.case_timeout),
        refine: 1,
        max_steps: Some(opts.max_steps),
    };
    match simulate(&artifact, program.as_ref(), &sim_opts, &mut |_| {}) {
        Ok(run) => CaseResult::ran(run.verdict, elapsed()),
        Err(SimError::Deadline { sim_time }) => CaseResult::error(
            Outcome::CaseTimeout,
            format!(
                "the wall-clock limit of {:.3} s passed after {sim_time:.3} s simulated",
                opts.case_timeout
            ),
            elapsed(),
        ),
        Err(e) => CaseResult::error(Outcome::Error, e.to_string(), elapsed()),
    }
}

/// The pool could not be started.
#[derive(Debug)]
pub struct PoolError {
    pub jobs: usize,
    pub error: String,
}

impl std::fmt::Display for PoolError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cannot start {} worker threads: {}",
            self.jobs, self.error
        )
    }
}

impl std::error::Error for PoolError {}

impl ExitStatus for PoolError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// Run cases on `jobs` threads (0: all cores), each isolated: a panic
/// becomes that case's `error`. `progress` is called as each case finishes
/// (from the worker threads). Results come back in the cases' order.
pub fn execute<R, P>(
    cases: &[Case],
    jobs: usize,
    run: R,
    progress: P,
) -> Result<Vec<CaseResult>, PoolError>
where
    R: Fn(&Case) -> CaseResult + Sync,
    P: Fn(&Case, &CaseResult) + Sync,
{
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| PoolError {
            jobs,
            error: e.to_string(),
        })?;
    Ok(pool.install(|| {
        cases
            .par_iter()
            .map(|c| {
                let wall = std::time::Instant::now();
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(c)))
                    .unwrap_or_else(|payload| {
                        let msg = payload
                            .downcast_ref::<&str>()
                            .map(|s| s.to_string())
                            .or_else(|| payload.downcast_ref::<String>().cloned())
                            .unwrap_or_else(|| "a panic with no message".into());
                        CaseResult::error(
                            Outcome::Error,
                            format!("panicked: {msg}"),
                            wall.elapsed().as_secs_f64(),
                        )
                    });
                progress(c, &r);
                r
            })
            .collect()
    }))
}

/// A case's trace could not be drawn.
#[derive(Debug)]
pub enum TraceError {
    Prepare(driver::TargetError),
    Sim(SimError),
    Plot(crate::sim::DrawError),
}

impl std::fmt::Display for TraceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TraceError::Prepare(e) => e.fmt(f),
            TraceError::Sim(e) => e.fmt(f),
            TraceError::Plot(e) => e.fmt(f),
        }
    }
}

/// Run a case again and plot its force and position per axis (SVG, at
/// most 4,096 samples kept, see [`crate::sim::Decimator`]).
/// `max_time` is the batch's `--max-time` (the report's `max_time_s`).
pub fn trace_svg(case: &Case, max_time: Option<f64>) -> Result<String, TraceError> {
    let (artifact, program) = prepared(case).map_err(TraceError::Prepare)?;
    let mut kept = sim::Decimator::new(4096);
    let opts = sim::Options {
        seed: case.seed,
        max_time,
        ..sim::Options::default()
    };
    let mut run = simulate(&artifact, program.as_ref(), &opts, &mut |s| kept.push(s))
        .map_err(TraceError::Sim)?;
    run.trace.samples = kept.into_samples();
    sim::plot::svg(&run.trace, &artifact).map_err(TraceError::Plot)
}
