//! Batch execution: task suites and parameter sweeps (issue 5).
//!
//! `Manifest → expand → [Case] → execute (rayon) → [CaseRecord] → BatchReport → reports`.
//!
//! Invariants (tested in `tests/batch.rs`):
//! - **Expansion is deterministic.** The case list depends only on the
//!   manifest, the task files' contents and the master seed: never on threads,
//!   order of completion or the clock. Random sweeps draw their points from a
//!   ChaCha8 generator seeded by (master seed, entry index).
//! - **A case id is a content hash**: BLAKE3 of the task file's text, the task
//!   name, the overrides (path=value, in order) and the entry's seed; 16 hex
//!   digits. The case's run seed is BLAKE3(master seed, id): so results do not
//!   depend on the thread count, and `taskframe run FILE --task T --seed S
//!   --set …` replays a case bit for bit (`run --replay REPORT ID` does that
//!   from a report, after checking the file still hashes to the id).
//! - **Cases are isolated.** A panic is caught and recorded as that case's
//!   `error`; a wall-clock limit (`--case-timeout`) ends the simulation
//!   cooperatively (checked every 64 ticks) as `case_timeout`; the batch goes on.
//! - **Shards are a deterministic slice**: case i (in plan order) belongs to
//!   shard (i mod N) + 1. Every shard report carries the whole plan (the ids in
//!   order), so `merge` can tell a missing case from a smaller batch.

pub mod html;
pub mod manifest;
pub mod report;

use crate::overrides::Override;
use crate::sim::FailedBy;
use crate::sim::verdict::{Judge, Outcome};
use crate::source::SourceFile;
use manifest::{Dist, Sweep, Value, number_text};
pub use manifest::{Expected, FailReason, Manifest};
use rand::SeedableRng;
use rand_distr::Distribution;
pub use report::{BatchReport, CaseRecord};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A parameter of a case: the override path, its value as the task reads it,
/// and the number in the written unit (for plots).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub path: String,
    pub value: String,
    pub number: f64,
    pub unit: String,
    /// Whether a sweep chose it (else a fixed `set`).
    pub swept: bool,
}

/// One run to make.
#[derive(Clone, Debug)]
pub struct Case {
    pub id: String,
    /// The entry of the manifest it comes from, and the report group.
    pub entry: usize,
    pub group: String,
    pub file: Arc<SourceFile>,
    pub task: String,
    pub params: Vec<Param>,
    /// The run's seed, from the master seed and the id.
    pub seed: u64,
    /// The entry's `seed` (part of the id).
    pub entry_seed: u64,
    pub expected: Expected,
}

impl Case {
    /// The case's parameters as `run --set` overrides. A parameter that does
    /// not parse is an error, never dropped: the case would run without it.
    pub fn overrides(&self) -> Result<Vec<Override>, String> {
        self.params
            .iter()
            .map(|p| format!("{}={}", p.path, p.value).parse())
            .collect()
    }

    /// The `taskframe run` command that replays this case bit for bit.
    pub fn run_command(&self) -> String {
        let mut s = format!(
            "taskframe run {} --task {} --seed {}",
            shell_word(&self.file.path),
            self.task,
            self.seed
        );
        for p in &self.params {
            s.push_str(&format!(
                " --set {}",
                shell_word(&format!("{}={}", p.path, p.value))
            ));
        }
        s
    }
}

/// Quote a word for a POSIX shell when it needs it.
pub fn shell_word(w: &str) -> String {
    if w.chars()
        .all(|c| c.is_ascii_alphanumeric() || "-_./=:@%+,".contains(c))
    {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', r"'\''"))
    }
}

/// The stable id of a case (16 hex digits of BLAKE3).
pub fn case_id(text: &str, task: &str, overrides: &[(String, String)], seed: u64) -> String {
    let mut h = blake3::Hasher::new();
    h.update(b"taskframe-case/1\0");
    h.update(text.as_bytes());
    h.update(b"\0");
    h.update(task.as_bytes());
    h.update(b"\0");
    for (p, v) in overrides {
        h.update(p.as_bytes());
        h.update(b"=");
        h.update(v.as_bytes());
        h.update(b"\0");
    }
    h.update(&seed.to_le_bytes());
    h.finalize().to_hex()[..16].to_string()
}

/// The run seed of a case: from the master seed and its id.
pub fn run_seed(master: u64, id: &str) -> u64 {
    let mut h = blake3::Hasher::new();
    h.update(b"taskframe-seed/1\0");
    h.update(&master.to_le_bytes());
    h.update(id.as_bytes());
    let b = h.finalize();
    u64::from_le_bytes(b.as_bytes()[..8].try_into().unwrap_or([0; 8]))
}

/// The points of an entry's sweep: each a list of (path, value).
fn points(m: &Manifest, e: &manifest::Entry) -> Vec<Vec<(String, Value)>> {
    match &e.sweep {
        Sweep::None => vec![Vec::new()],
        Sweep::Grid(params) => {
            let mut out: Vec<Vec<(String, Value)>> = vec![Vec::new()];
            for (path, vals) in params {
                out = out
                    .into_iter()
                    .flat_map(|p| {
                        vals.iter().map(move |v| {
                            let mut q = p.clone();
                            q.push((path.clone(), v.clone()));
                            q
                        })
                    })
                    .collect();
            }
            out
        }
        Sweep::Random { samples, params } => {
            let mut h = blake3::Hasher::new();
            h.update(b"taskframe-sweep/1\0");
            h.update(&m.seed.to_le_bytes());
            h.update(&(e.index as u64).to_le_bytes());
            let mut rng = rand_chacha::ChaCha8Rng::from_seed(*h.finalize().as_bytes());
            (0..*samples)
                .map(|_| {
                    params
                        .iter()
                        .map(|(path, d, unit)| {
                            let x = match *d {
                                Dist::Uniform { lo, hi } => rand_distr::Uniform::new(lo, hi)
                                    .map_or(lo, |u| u.sample(&mut rng)),
                                Dist::LogUniform { lo, hi } => {
                                    let u = rand_distr::Uniform::new(lo.ln(), hi.ln())
                                        .map_or(lo.ln(), |u| u.sample(&mut rng));
                                    u.exp()
                                }
                                Dist::Normal { mean, sd } => rand_distr::Normal::new(mean, sd)
                                    .map_or(mean, |n| n.sample(&mut rng)),
                            };
                            // six significant digits: readable, and exactly what the task reads
                            let x: f64 = format!("{x:.6e}").parse().unwrap_or(x);
                            (
                                path.clone(),
                                Value {
                                    text: number_text(x, unit),
                                    number: x,
                                    unit: unit.clone(),
                                },
                            )
                        })
                        .collect()
                })
                .collect()
        }
    }
}

/// Expand a manifest into its cases, in a deterministic order. Two cases
/// with the same id (the same task, overrides and seed twice) are an error.
pub fn expand(m: &Manifest) -> Result<Vec<Case>, String> {
    let mut cases = Vec::new();
    let mut seen = std::collections::HashMap::new();
    for e in &m.entries {
        let per_point: usize = e.targets.iter().map(|(_, names)| names.len()).sum();
        let planned = e.sweep.point_count();
        if cases
            .len()
            .saturating_add(planned.saturating_mul(per_point))
            > manifest::MAX_CASES
        {
            return Err(format!(
                "the batch expands to more than {} cases (entry {} alone makes {})",
                manifest::MAX_CASES,
                e.index + 1,
                planned.saturating_mul(per_point)
            ));
        }
        let pts = points(m, e);
        for (file, names) in &e.targets {
            for name in names {
                for pt in &pts {
                    let mut params: Vec<Param> = e
                        .set
                        .iter()
                        .map(|(p, v)| Param {
                            path: p.clone(),
                            value: v.text.clone(),
                            number: v.number,
                            unit: v.unit.clone(),
                            swept: false,
                        })
                        .collect();
                    for (p, v) in pt {
                        params.push(Param {
                            path: p.clone(),
                            value: v.text.clone(),
                            number: v.number,
                            unit: v.unit.clone(),
                            swept: true,
                        });
                    }
                    let ovs: Vec<(String, String)> = params
                        .iter()
                        .map(|p| (p.path.clone(), p.value.clone()))
                        .collect();
                    let id = case_id(&file.text, name, &ovs, e.seed);
                    if let Some(prev) = seen.insert(id.clone(), e.index) {
                        return Err(format!(
                            "manifest entries {} and {} both make case {id} (task `{name}` with the same overrides and seed); give one a different `seed`",
                            prev + 1,
                            e.index + 1
                        ));
                    }
                    let group = e.label.clone().unwrap_or_else(|| {
                        if matches!(e.sweep, Sweep::None) {
                            name.clone()
                        } else {
                            format!("{name} sweep")
                        }
                    });
                    cases.push(Case {
                        seed: run_seed(m.seed, &id),
                        entry_seed: e.seed,
                        id,
                        entry: e.index,
                        group,
                        file: file.clone(),
                        task: name.clone(),
                        params,
                        expected: e.expected.clone(),
                    });
                }
            }
        }
    }
    Ok(cases)
}

/// `K/N` (1-based K).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: write the shard as K/N, e.g. 2/4"))?;
        let (k, n): (usize, usize) = (
            k.trim()
                .parse()
                .map_err(|_| format!("`{s}`: K is not a number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("`{s}`: N is not a number"))?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(format!("`{s}`: the shard K/N needs 1 ≤ K ≤ N"));
        }
        Ok(Shard { index: k, count: n })
    }
}

impl Shard {
    /// The shard this process is in a Slurm array or a Kubernetes Indexed Job:
    /// `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`, so arrays may start
    /// at 0 or 1) of `SLURM_ARRAY_TASK_COUNT`, or `JOB_COMPLETION_INDEX` (0-based)
    /// of `count` (`--shard-count`).
    pub fn from_env(
        get: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<Shard, String> {
        let num = |k: &str| -> Result<Option<usize>, String> {
            match get(k) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| format!("{k}={v} is not a number")),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let n = num("SLURM_ARRAY_TASK_COUNT")?
                .or(count)
                .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not (or pass --shard-count)")?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let k = id
                .checked_sub(min)
                .ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?;
            return format!("{}/{n}", k + 1).parse();
        }
        if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let n = count.ok_or(
                "JOB_COMPLETION_INDEX is set: pass --shard-count N (the Job's `completions`)",
            )?;
            return format!("{}/{n}", i + 1).parse();
        }
        Err("--shard auto: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set".into())
    }

    /// Whether the case at `i` in plan order belongs to this shard.
    pub fn owns(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseOutcome {
    Pass,
    Fail,
    Diverged,
    /// The wall-clock limit of `--case-timeout` passed.
    CaseTimeout,
    /// The case could not run: it does not compile with its overrides, the
    /// simulator cannot model it, or it panicked.
    Error,
}

impl std::fmt::Display for CaseOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CaseOutcome::Pass => "pass",
            CaseOutcome::Fail => "fail",
            CaseOutcome::Diverged => "diverged",
            CaseOutcome::CaseTimeout => "case_timeout",
            CaseOutcome::Error => "error",
        })
    }
}

/// One expectation's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckRecord {
    pub text: String,
    pub measured: Option<f64>,
    pub passed: bool,
}

/// A phase and when it was entered [s].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseRecord {
    pub name: String,
    pub t_enter: f64,
}

/// What running a case gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    pub outcome: CaseOutcome,
    /// How the run ended: `done`, `fail: REASON`, `diverged: REASON`,
    /// `time limit`, or the error.
    pub ending: String,
    /// What sent the run to `fail` (a time limit counts as a timeout).
    pub failed_by: Option<FailedBy>,
    pub expectations: Vec<CheckRecord>,
    pub phases: Vec<PhaseRecord>,
    pub events: Vec<String>,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
}

impl CaseResult {
    pub fn error(message: impl Into<String>, wall: f64) -> CaseResult {
        CaseResult {
            outcome: CaseOutcome::Error,
            ending: message.into(),
            failed_by: None,
            expectations: Vec::new(),
            phases: Vec::new(),
            events: Vec::new(),
            sim_time_s: 0.0,
            wall_time_s: wall,
        }
    }
}

/// Per-case run options.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Wall-clock limit per case [s].
    pub case_timeout: Option<f64>,
}

/// Compile a case (its file with its overrides) into the artifact the runtime executes.
pub fn compile_case(case: &Case) -> Result<crate::compile::CompiledTask, String> {
    let file = crate::overrides::apply(&case.file, Some(&case.task), &case.overrides()?)?;
    let a = crate::analysis::check(&file);
    if let Some(d) = a.diagnostics.iter().find(|d| d.is_structural()) {
        return Err(d.one_line(&file));
    }
    let t = a
        .tasks
        .iter()
        .find(|t| t.name == case.task)
        .ok_or_else(|| format!("{} has no task `{}`", file.path, case.task))?;
    Ok(crate::compile::compile(t, &file).0)
}

/// Run one case: compile, simulate with the online judge (nothing keeps the
/// trace), record.
pub fn run_case(case: &Case, opts: &RunOptions) -> CaseResult {
    let wall = std::time::Instant::now();
    let artifact = match compile_case(case) {
        Ok(a) => a,
        Err(m) => return CaseResult::error(m, wall.elapsed().as_secs_f64()),
    };
    let phases: Vec<String> = artifact.phases.iter().map(|p| p.name.clone()).collect();
    let mut judge = Judge::new(&phases, &artifact.expectations);
    let sim_opts = crate::sim::Options {
        seed: case.seed,
        max_time: None,
        deadline: opts
            .case_timeout
            .map(|s| wall + std::time::Duration::from_secs_f64(s.max(0.0))),
    };
    let run = crate::sim::run_with(&artifact, &sim_opts, &mut |s| judge.push(s));
    let trace = match run {
        Ok(t) => t,
        Err(crate::sim::SimError::Deadline { sim_time }) => {
            let mut r = CaseResult::error(
                format!(
                    "the wall-clock limit of {:.3} s passed after {sim_time:.3} s simulated",
                    opts.case_timeout.unwrap_or(0.0)
                ),
                wall.elapsed().as_secs_f64(),
            );
            r.outcome = CaseOutcome::CaseTimeout;
            r.sim_time_s = sim_time;
            return r;
        }
        Err(e) => return CaseResult::error(e.to_string(), wall.elapsed().as_secs_f64()),
    };
    let v = judge.finish(&trace);
    // the run's time limit counts as a timeout, as `expect: { fail: timeout }` reads it
    let failed_by = match &v.ending {
        crate::sim::Ending::Failed { by, .. } => Some(*by),
        crate::sim::Ending::TimeLimit => Some(FailedBy::Timeout),
        _ => None,
    };
    let ending = match &v.ending {
        crate::sim::Ending::Done => "done".to_string(),
        crate::sim::Ending::Failed { reason, .. } => format!("fail: {reason}"),
        crate::sim::Ending::Diverged { reason } => format!("diverged: {reason}"),
        crate::sim::Ending::TimeLimit => "time limit".to_string(),
    };
    CaseResult {
        outcome: match v.verdict {
            Outcome::Pass => CaseOutcome::Pass,
            Outcome::Fail => CaseOutcome::Fail,
            Outcome::Diverged => CaseOutcome::Diverged,
        },
        ending,
        failed_by,
        expectations: v
            .expectations
            .iter()
            .map(|c| CheckRecord {
                text: c.text.clone(),
                measured: c.measured,
                passed: c.passed,
            })
            .collect(),
        phases: v
            .phases
            .iter()
            .map(|p| PhaseRecord {
                name: p.name.clone(),
                t_enter: p.t_enter,
            })
            .collect(),
        events: v
            .events
            .iter()
            .map(|e| format!("{:.4} s: {}", e.t, e.what))
            .collect(),
        sim_time_s: v.sim_time_s,
        wall_time_s: wall.elapsed().as_secs_f64(),
    }
}

/// Whether a result is the outcome the case must have.
pub fn meets(expected: &Expected, r: &CaseResult) -> bool {
    match expected {
        Expected::Pass => r.outcome == CaseOutcome::Pass,
        Expected::Any => matches!(
            r.outcome,
            CaseOutcome::Pass | CaseOutcome::Fail | CaseOutcome::Diverged
        ),
        Expected::Fail(reason) => {
            let failed = matches!(r.outcome, CaseOutcome::Fail | CaseOutcome::Diverged);
            failed
                && match reason {
                    None => true,
                    Some(FailReason::Diverged) => r.outcome == CaseOutcome::Diverged,
                    Some(FailReason::Timeout) => r.failed_by == Some(FailedBy::Timeout),
                    Some(FailReason::Abort) => r.failed_by == Some(FailedBy::Abort),
                    Some(FailReason::Expectation(text)) => r
                        .expectations
                        .iter()
                        .any(|c| !c.passed && manifest::expectation_matches(&c.text, text)),
                }
        }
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
) -> Result<Vec<CaseResult>, String>
where
    R: Fn(&Case) -> CaseResult + Sync,
    P: Fn(&Case, &CaseResult) + Sync,
{
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| format!("cannot start {jobs} worker threads: {e}"))?;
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
                        CaseResult::error(format!("panicked: {msg}"), wall.elapsed().as_secs_f64())
                    });
                progress(c, &r);
                r
            })
            .collect()
    }))
}

impl Case {
    /// The case a report record ran, with its task file read again and checked
    /// against the id (the file must hash to it): what `run --replay` and the
    /// HTML report's traces re-run.
    pub fn from_record(rec: &CaseRecord) -> Result<Case, String> {
        let text = std::fs::read_to_string(&rec.file)
            .map_err(|e| format!("cannot read {}: {e}", rec.file))?;
        rec.verify(&text)?;
        Ok(Case {
            id: rec.id.clone(),
            entry: rec.entry,
            group: rec.group.clone(),
            file: Arc::new(SourceFile::new(rec.file.clone(), text)),
            task: rec.task.clone(),
            params: rec.params.clone(),
            seed: rec.seed,
            entry_seed: rec.entry_seed,
            expected: rec.expected.clone(),
        })
    }
}

/// Run a case again and plot its force and position per axis (SVG, at
/// most 4,096 samples kept, see [`crate::sim::Decimator`]).
pub fn trace_svg(case: &Case) -> Result<String, String> {
    let artifact = compile_case(case)?;
    let mut kept = crate::sim::Decimator::new(4096);
    let opts = crate::sim::Options {
        seed: case.seed,
        max_time: None,
        deadline: None,
    };
    let mut trace =
        crate::sim::run_with(&artifact, &opts, &mut |s| kept.push(s)).map_err(|e| e.to_string())?;
    trace.samples = kept.into_samples();
    crate::sim::plot::svg(&trace, artifact.plant.force_limit)
}
