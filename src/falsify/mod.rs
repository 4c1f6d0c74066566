//! `taskframe falsify`: an adversarial search over a task's declared
//! uncertainty for the run that fails, or comes closest to failing.
//!
//! `Problem (task, dimensions) → design (nominal, box corners, Latin
//! hypercube) → cross-entropy generations (`cem`) → worst case → shrink
//! (towards the nominal, keeping only failing points) → Report`.
//!
//! The objective is a run's robustness ([`crate::model::margin`]): its
//! smallest normalised margin, negative exactly when it fails. Every point
//! is a batch case (the id a batch gives it) run on the same noise, the
//! master seed (common random numbers: the search compares parameters, not
//! noise realisations), so a counterexample replays bit for bit through
//! `taskframe run … --seed S --set …`, `run --replay` of the report `-o`
//! writes, or a batch of the manifest row it writes (`run_seed: S`). Generations run in parallel on the
//! batch's pool and come back in order: the search does not depend on
//! `--jobs`.
//!
//! Invariants (tested in `tests/falsify.rs`): the counterexample failed
//! (shrinking accepts only points it ran and saw fail); the report's
//! margins are the runs' own, reproduced by replay; the same problem,
//! budget and seed give the same report.

pub mod cem;
pub mod exchange;
pub mod probability;
pub mod space;

use crate::batch::{self, Case, CaseResult, Param, PoolError, RunOptions};
use crate::model::outcome::{Expected, Outcome};
use crate::source::SourceFile;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

pub use space::{Dimension, Origin, VaryError, declared_dimensions, vary};

/// A point of the space: per dimension a value in its unit, or `None` for
/// the task's own (no override).
pub type Point = Vec<Option<f64>>;

/// What is searched.
#[derive(Clone, Debug)]
pub struct Problem {
    pub file: Arc<SourceFile>,
    pub task: String,
    pub dims: Vec<Dimension>,
    /// `--set` overrides every point keeps (path, value as written).
    pub fixed: Vec<(String, String)>,
    pub master_seed: u64,
    /// Under an export target's law (`--as`), or taskframe's own.
    pub law: Option<crate::export::Target>,
    /// Across processes (`--shard`): each round of evaluations split among
    /// the shards and merged through a shared folder ([`exchange::Exchange`]).
    pub exchange: Option<Arc<exchange::Exchange>>,
}

/// How the search runs.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Simulations of the search (the nominal, the design and the
    /// generations); shrinking and the probability estimate add their own.
    pub budget: usize,
    /// Worker threads (0: one per core).
    pub jobs: usize,
    pub run: RunOptions,
    /// Bisection steps per dimension when shrinking (0: no shrinking).
    pub shrink_steps: usize,
    /// Samples of the failure-probability estimate (0: none).
    pub probability_samples: usize,
    /// Whether the design starts with each range's ends (the others at the
    /// nominal) and the box's corners (the benchmark measures the search
    /// without them too).
    pub corners: bool,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            budget: 100,
            jobs: 0,
            run: RunOptions::default(),
            shrink_steps: 8,
            probability_samples: 0,
            corners: true,
        }
    }
}

/// One simulation of the search.
#[derive(Clone, Debug)]
pub struct Evaluation {
    pub point: Point,
    pub case: Case,
    pub result: CaseResult,
}

impl Evaluation {
    /// The robustness (the smallest normalised margin), `None` for a case
    /// that did not run to an end (an error, a case timeout).
    pub fn margin(&self) -> Option<f64> {
        self.result.verdict.as_ref().map(|v| v.objective())
    }

    /// Whether the run failed (or diverged).
    pub fn failed(&self) -> bool {
        self.result.outcome.is_failure()
    }

    /// The criterion closest to failing, described.
    pub fn criterion(&self) -> Option<String> {
        self.result
            .verdict
            .as_ref()
            .and_then(|v| v.critical())
            .map(|m| m.describe())
    }
}

/// A case the report names: its margin, the criterion that decided it and
/// its values.
#[derive(Clone, Debug, Serialize)]
pub struct Found {
    pub id: String,
    pub margin: Option<f64>,
    pub criterion: Option<String>,
    pub outcome: Outcome,
    /// Every dimension's value in SI (the task's own where not overridden,
    /// when the file writes it as a number).
    pub values: BTreeMap<String, f64>,
    /// The overrides as the run read them.
    pub set: Vec<String>,
    /// The command that reproduces the run bit for bit.
    pub run_command: String,
}

/// What `falsify` found.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub task: String,
    pub file: String,
    pub master_seed: u64,
    #[serde(rename = "as", skip_serializing_if = "Option::is_none")]
    pub law: Option<crate::export::Target>,
    pub dimensions: Vec<Dimension>,
    /// Simulations run in all, in the search, in shrinking and in the
    /// probability estimate.
    pub simulations: usize,
    pub search_simulations: usize,
    pub shrink_simulations: usize,
    /// Cases that could not be judged (an error or a case timeout).
    pub errors: usize,
    /// How many simulations the search had run when it first saw a failure.
    pub first_failure: Option<usize>,
    pub nominal_margin: Option<f64>,
    pub nominal: Found,
    /// The least robust case the search ran.
    pub worst: Found,
    /// The worst case shrunk towards the nominal while it still fails:
    /// `None` when no case failed.
    pub counterexample: Option<Found>,
    pub probability: Option<probability::Estimate>,
    #[serde(skip)]
    pub evaluations: Vec<Evaluation>,
    #[serde(skip)]
    pub counterexample_eval: Option<Evaluation>,
}

impl Problem {
    /// The batch case of a point: the fixed overrides, then the point's, in
    /// the dimensions' order; id and run seed as a batch makes them.
    pub fn case(&self, p: &Point) -> Result<Case, batch::CaseError> {
        let mut params: Vec<Param> = self
            .fixed
            .iter()
            .map(|(path, value)| {
                let (number, unit) = crate::model::units::quantity(value)
                    .map_or((f64::NAN, String::new()), |(n, u, _, _)| (n, u));
                Param {
                    path: path.clone(),
                    value: value.clone(),
                    number,
                    unit,
                    swept: false,
                }
            })
            .collect();
        for (d, x) in self.dims.iter().zip(p) {
            if let Some(x) = x {
                params.push(Param {
                    path: d.path.clone(),
                    value: d.text(*x),
                    number: *x,
                    unit: d.unit.clone(),
                    swept: true,
                });
            }
        }
        let ovs: Vec<(String, String)> = params
            .iter()
            .map(|p| (p.path.clone(), p.value.clone()))
            .collect();
        let overrides = batch::overrides_of(&params)?;
        let id = batch::case_id(&self.file.text, &self.task, &ovs, 0, self.law);
        Ok(Case {
            // common random numbers: every point runs on the same noise, so
            // the search compares parameters, not noise realisations
            seed: self.master_seed,
            pinned_seed: true,
            id,
            entry: 0,
            group: format!("falsify {}", self.task),
            file: self.file.clone(),
            task: self.task.clone(),
            params,
            overrides,
            entry_seed: 0,
            expected: Expected::Pass,
            law: self.law,
        })
    }

    /// The point at `u` of the unit cube.
    pub fn point_at(&self, u: &[f64]) -> Point {
        self.dims
            .iter()
            .zip(u)
            .map(|(d, u)| Some(d.at(*u)))
            .collect()
    }

    /// Where a point is in the unit cube (the task's own value at its
    /// position, the middle where the file writes none).
    pub fn position(&self, p: &Point) -> Vec<f64> {
        self.dims
            .iter()
            .zip(p)
            .map(|(d, x)| match x.or(d.nominal) {
                Some(x) => d.position(x),
                None => 0.5,
            })
            .collect()
    }

    /// Run points in parallel, in order; `progress` after each. Sharded,
    /// this process runs its share of them and the rest come from the
    /// other shards.
    pub fn evaluate(
        &self,
        points: &[Point],
        s: &Settings,
        progress: &(dyn Fn() + Sync),
    ) -> Result<Vec<Evaluation>, PoolError> {
        let cases: Vec<Result<Case, batch::CaseError>> =
            points.iter().map(|p| self.case(p)).collect();
        let runnable: Vec<Case> = cases
            .iter()
            .filter_map(|c| c.as_ref().ok().cloned())
            .collect();
        let opts = s.run;
        let run = |cases: &[Case]| {
            batch::execute(
                cases,
                s.jobs,
                |c| batch::run_case(c, &opts),
                |_, _| progress(),
            )
        };
        let results = match &self.exchange {
            None => run(&runnable)?,
            Some(x) => x.round(&runnable, run)?,
        };
        let mut results = results.into_iter();
        Ok(points
            .iter()
            .zip(cases)
            .filter_map(|(p, c)| match c {
                Ok(case) => results.next().map(|result| Evaluation {
                    point: p.clone(),
                    case,
                    result,
                }),
                Err(_) => None,
            })
            .collect())
    }

    fn found(&self, e: &Evaluation) -> Found {
        let values = self
            .dims
            .iter()
            .zip(&e.point)
            .filter_map(|(d, x)| x.or(d.nominal).map(|x| (d.path.clone(), d.si(x))))
            .collect();
        Found {
            id: e.case.id.clone(),
            margin: e.margin(),
            criterion: e.criterion(),
            outcome: e.result.outcome,
            values,
            set: e
                .case
                .params
                .iter()
                .map(|p| format!("{}={}", p.path, p.value))
                .collect(),
            run_command: e.case.run_command(),
        }
    }
}

/// The least robust of some evaluations (the first of equals); `None`
/// where none ran to an end.
fn worst(evals: &[Evaluation]) -> Option<&Evaluation> {
    evals
        .iter()
        .filter(|e| e.margin().is_some())
        .fold(None, |w: Option<&Evaluation>, e| match w {
            Some(w) if w.margin() <= e.margin() => Some(w),
            _ => Some(e),
        })
}

/// The corners of the unit cube, when there are few enough (2^d ≤ `most`).
fn corners(d: usize, most: usize) -> Vec<Vec<f64>> {
    if d >= usize::BITS as usize - 1 || (1usize << d) > most {
        return Vec::new();
    }
    (0..1usize << d)
        .map(|m| (0..d).map(|j| ((m >> j) & 1) as f64).collect())
        .collect()
}

/// Search `problem` within `s.budget` simulations; `progress(done, planned)`.
pub fn falsify(
    problem: &Problem,
    s: &Settings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Report, PoolError> {
    let d = problem.dims.len();
    let budget = s.budget.max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(problem.master_seed ^ 0x7466_6661_6c73_6966);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(n, budget);
    };
    // the nominal, then a design (below), then generations of the
    // cross-entropy density
    let mut evals = problem.evaluate(&[vec![None; d]], s, &tick)?;
    if evals.is_empty() {
        return Err(PoolError {
            jobs: s.jobs,
            error: format!(
                "the nominal case of task `{}` could not be made",
                problem.task
            ),
        });
    }
    // each range's two ends with the others at the nominal (what export's
    // verification runs), then the box's corners: a central composite design
    let mut design: Vec<Vec<f64>> = if s.corners {
        let centre = problem.position(&vec![None; d]);
        let mut axial = Vec::with_capacity(2 * d);
        for j in 0..d {
            for end in [0.0, 1.0] {
                let mut u = centre.clone();
                u[j] = end;
                axial.push(u);
            }
        }
        axial.extend(corners(d, (budget - 1) / 3));
        axial
    } else {
        Vec::new()
    };
    let lhs = (2 * d + 2)
        .max(budget / 10)
        .min((budget - 1).saturating_sub(design.len()));
    design.extend(cem::latin_hypercube(lhs, d, &mut rng));
    design.truncate(budget - 1);
    let pts: Vec<Point> = design.iter().map(|u| problem.point_at(u)).collect();
    evals.extend(problem.evaluate(&pts, s, &tick)?);
    let mut density = cem::Cem::new(d);
    if d > 0 {
        let (us, vs): (Vec<Vec<f64>>, Vec<f64>) = evals
            .iter()
            .map(|e| (problem.position(&e.point), e.margin().unwrap_or(f64::NAN)))
            .unzip();
        density.tell(&us, &vs);
        let generation = (4 * d).max(8);
        while evals.len() < budget {
            let n = generation.min(budget - evals.len());
            let us = density.ask(n, &mut rng);
            let pts: Vec<Point> = us.iter().map(|u| problem.point_at(u)).collect();
            let new = problem.evaluate(&pts, s, &tick)?;
            let vs: Vec<f64> = new.iter().map(|e| e.margin().unwrap_or(f64::NAN)).collect();
            let us: Vec<Vec<f64>> = new.iter().map(|e| problem.position(&e.point)).collect();
            density.tell(&us, &vs);
            if new.is_empty() {
                break;
            }
            evals.extend(new);
        }
    }
    let search_simulations = evals.len();
    let first_failure = evals.iter().position(|e| e.failed()).map(|i| i + 1);
    let nominal = evals[0].clone();
    let worst_eval = worst(&evals).unwrap_or(&evals[0]).clone();
    let (counterexample_eval, shrink_simulations) = if worst_eval.failed() {
        let (c, n) = shrink(problem, s, worst_eval.clone())?;
        (Some(c), n)
    } else {
        (None, 0)
    };
    let probability = if s.probability_samples > 0 && d > 0 {
        Some(probability::estimate(problem, s, &evals, &mut rng)?)
    } else {
        None
    };
    let prob_sims = probability
        .as_ref()
        .map_or(0, |p| p.importance_samples + p.plain_samples);
    let errors = evals.iter().filter(|e| e.margin().is_none()).count();
    Ok(Report {
        task: problem.task.clone(),
        file: problem.file.path.clone(),
        master_seed: problem.master_seed,
        law: problem.law,
        dimensions: problem.dims.clone(),
        simulations: search_simulations + shrink_simulations + prob_sims,
        search_simulations,
        shrink_simulations,
        errors,
        first_failure,
        nominal_margin: nominal.margin(),
        nominal: problem.found(&nominal),
        worst: problem.found(&worst_eval),
        counterexample: counterexample_eval.as_ref().map(|e| problem.found(e)),
        probability,
        evaluations: evals,
        counterexample_eval,
    })
}

/// Move a failing case towards the nominal, one dimension at a time: the
/// task's own value if the run still fails there, else the bisection of the
/// way between (`s.shrink_steps` steps), keeping the failing end. Only
/// points that ran and failed are kept, so the result fails.
fn shrink(
    problem: &Problem,
    s: &Settings,
    mut cur: Evaluation,
) -> Result<(Evaluation, usize), PoolError> {
    let mut runs = 0;
    let one = |p: &Point, runs: &mut usize| -> Result<Option<Evaluation>, PoolError> {
        *runs += 1;
        Ok(problem
            .evaluate(std::slice::from_ref(p), &Settings { jobs: 1, ..*s }, &|| {})?
            .pop())
    };
    if s.shrink_steps == 0 {
        return Ok((cur, 0));
    }
    for i in 0..problem.dims.len() {
        let Some(x) = cur.point[i] else { continue };
        let mut cand = cur.point.clone();
        cand[i] = None;
        if let Some(e) = one(&cand, &mut runs)?.filter(|e| e.failed()) {
            cur = e;
            continue;
        }
        let dim = &problem.dims[i];
        let Some(nom) = dim.nominal else { continue };
        let (u0, u1) = (dim.position(nom), dim.position(x));
        // λ = 0 passes (the nominal), λ = 1 fails (the current point)
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..s.shrink_steps {
            let mid = 0.5 * (lo + hi);
            let y = dim.at(u0 + mid * (u1 - u0));
            if Some(y) == cur.point[i] || Some(y) == Some(nom) {
                break;
            }
            let mut cand = cur.point.clone();
            cand[i] = Some(y);
            match one(&cand, &mut runs)? {
                Some(e) if e.failed() => {
                    hi = mid;
                    cur = e;
                }
                _ => lo = mid,
            }
        }
    }
    Ok((cur, runs))
}

/// Why a problem cannot be set up.
#[derive(Debug)]
pub enum ProblemError {
    /// The task does not prepare (its structural errors, a bad `--set`).
    Prepare(crate::driver::PrepareError),
    Vary(VaryError),
    /// Two dimensions on one path (a `--vary` of a declared range).
    Duplicate(String),
}

impl std::fmt::Display for ProblemError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProblemError::Prepare(e) => e.fmt(f),
            ProblemError::Vary(e) => write!(f, "--vary {e}"),
            ProblemError::Duplicate(p) => write!(
                f,
                "--vary {p}: the path is searched twice (a declared `within` range, or two --vary); give it once"
            ),
        }
    }
}

impl std::error::Error for ProblemError {}

impl crate::model::outcome::ExitStatus for ProblemError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// The problem of task `task` of `file` (the only one when `None`): its
/// declared uncertainty, with `fixed` overrides applied (`--set`), then the
/// `varies` (`--vary PATH=LOW..HIGH`).
pub fn problem(
    file: Arc<SourceFile>,
    task: Option<&str>,
    fixed: &[crate::driver::Override],
    varies: &[String],
    master_seed: u64,
    law: Option<crate::export::Target>,
) -> Result<Problem, ProblemError> {
    let prepared = crate::driver::prepare_with(&file, task, fixed, crate::driver::Fixes::Skip)
        .map_err(ProblemError::Prepare)?;
    let task_name = prepared.artifact.task.clone();
    let mut dims = declared_dimensions(&prepared.artifact);
    for v in varies {
        let path = v.split_once('=').map_or(v.as_str(), |(p, _)| p).trim();
        // the value a fixed --set gives, else the file's
        let current = fixed
            .iter()
            .rev()
            .find(|o| o.path.join(".") == path)
            .map(|o| o.value.clone())
            .or_else(|| crate::driver::current_text(&file, Some(&task_name), path));
        let d = vary(v, current.as_deref()).map_err(ProblemError::Vary)?;
        // the path must be one an override can set
        let probe: crate::driver::Override =
            format!("{}={}", d.path, d.text(d.low)).parse().map_err(
                |e: crate::driver::OverrideError| ProblemError::Vary(VaryError(e.to_string())),
            )?;
        let mut with = fixed.to_vec();
        with.push(probe);
        match crate::driver::prepare_with(
            &file,
            Some(&task_name),
            &with,
            crate::driver::Fixes::Skip,
        ) {
            Ok(_) => {}
            Err(crate::driver::PrepareError::Structural { diagnostics, .. }) => {
                let first = diagnostics
                    .iter()
                    .find(|d| d.is_structural())
                    .map_or_else(|| "the task does not analyse".into(), |d| d.message.clone());
                return Err(ProblemError::Vary(VaryError(format!(
                    "{v}: at its low end, {first}"
                ))));
            }
            Err(e) => return Err(ProblemError::Vary(VaryError(format!("{v}: {e}")))),
        }
        if dims.iter().any(|x| x.path == d.path) {
            return Err(ProblemError::Duplicate(d.path));
        }
        dims.push(d);
    }
    // a fixed --set on a searched path would be overridden twice
    if let Some(o) = fixed
        .iter()
        .find(|o| dims.iter().any(|d| d.path == o.path.join(".")))
    {
        return Err(ProblemError::Duplicate(o.path.join(".")));
    }
    Ok(Problem {
        file,
        task: task_name,
        dims,
        fixed: fixed
            .iter()
            .map(|o| (o.path.join("."), o.value.clone()))
            .collect(),
        master_seed,
        law,
        exchange: None,
    })
}

impl Problem {
    /// The search's identity across shards: a hash of everything that
    /// decides its rounds (the file, the task, the dimensions, the fixed
    /// overrides, the seed, the law and the settings).
    pub fn search_id(&self, s: &Settings) -> String {
        let mut h = blake3::Hasher::new();
        h.update(b"taskframe-falsify/1\0");
        h.update(self.file.text.as_bytes());
        h.update(self.task.as_bytes());
        for d in &self.dims {
            h.update(format!("\0{}={}..{} {}", d.path, d.low, d.high, d.unit).as_bytes());
        }
        for (p, v) in &self.fixed {
            h.update(format!("\0{p}={v}").as_bytes());
        }
        h.update(&self.master_seed.to_le_bytes());
        h.update(self.law.map_or("", |t| t.name()).as_bytes());
        h.update(
            format!(
                "\0{} {} {} {}",
                s.budget, s.shrink_steps, s.probability_samples, s.corners
            )
            .as_bytes(),
        );
        h.finalize().to_hex()[..16].to_string()
    }
}

impl Report {
    /// The counterexample as a batch manifest (YAML) of one entry that
    /// reproduces it: the task file relative to `dir`, where the manifest
    /// goes. `None` without a counterexample.
    pub fn manifest(&self, task_file: &str) -> Option<String> {
        let c = self.counterexample_eval.as_ref()?;
        let mut s = format!(
            "# taskframe falsify: the counterexample of task `{}` (margin {})\n# {}\nseed: {}\ncases:\n  - task: {}\n    name: {}\n",
            self.task,
            c.margin().map_or("—".into(), crate::model::text::fmt_num),
            c.criterion().unwrap_or_default(),
            self.master_seed,
            yaml_string(task_file),
            yaml_string(&self.task),
        );
        if !c.case.params.is_empty() {
            s.push_str("    set:\n");
            for p in &c.case.params {
                s.push_str(&format!(
                    "      {}: {}\n",
                    yaml_string(&p.path),
                    yaml_string(&p.value)
                ));
            }
        }
        if let Some(t) = self.law {
            s.push_str(&format!("    as: {}\n", t.name()));
        }
        s.push_str(&format!("    run_seed: {}\n", c.case.seed));
        s.push_str("    expect: pass\n");
        Some(s)
    }

    /// The counterexample as a batch report of one case (`run --replay`
    /// re-runs it), the manifest named `manifest`, relative files found
    /// under `root`.
    pub fn replay_report(
        &self,
        manifest: &str,
        root: Option<String>,
    ) -> Option<batch::BatchReport> {
        let c = self.counterexample_eval.as_ref()?;
        let mut r = batch::BatchReport::new(
            manifest,
            self.master_seed,
            vec![c.case.id.clone()],
            None,
            vec![batch::CaseRecord::new(&c.case, c.result.clone())],
        );
        r.root = root;
        Some(r)
    }
}

/// A YAML double-quoted string.
fn yaml_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| format!("\"{s}\""))
}

/// Whether a diagnostic is a predictive warning that rests on a bound
/// (`lint --confirm` decides it): TF0504 from a minimum bias.
pub fn rests_on_a_bound(d: &crate::diagnostic::Diagnostic) -> bool {
    d.code == crate::rules::BIAS_INFEASIBLE && d.severity == crate::diagnostic::Severity::Warning
}

/// `lint --confirm`: for each task of `file` with a warning that rests on a
/// bound ([`rests_on_a_bound`]), search its declared range (`budget`
/// simulations, seed 0) for a failing run. Found: the warning becomes an
/// error naming the counterexample and its replay. Not found: it stays a
/// warning and says how far the search got and the smallest margin.
pub fn confirm(
    file: &SourceFile,
    diags: &mut [crate::diagnostic::Diagnostic],
    budget: usize,
    jobs: usize,
) {
    if !diags.iter().any(rests_on_a_bound) {
        return;
    }
    let (ast, errors) = crate::syntax::parse(file);
    if !errors.is_empty() {
        return;
    }
    let shared = Arc::new(file.clone());
    for t in &ast.tasks {
        let inside = |d: &crate::diagnostic::Diagnostic| {
            rests_on_a_bound(d) && d.span.start >= t.span.start && d.span.end <= t.span.end
        };
        if !diags.iter().any(inside) {
            continue;
        }
        let settings = Settings {
            budget,
            jobs,
            ..Settings::default()
        };
        let outcome = problem(shared.clone(), Some(&t.name.name), &[], &[], 0, None)
            .map_err(|e| e.to_string())
            .and_then(|p| {
                if p.dims.is_empty() {
                    Err("the task declares no range to search".into())
                } else {
                    falsify(&p, &settings, &|_, _| {}).map_err(|e| e.to_string())
                }
            });
        for d in diags.iter_mut().filter(|d| inside(d)) {
            let help = d.help.take().unwrap_or_default();
            match &outcome {
                Ok(r) => match &r.counterexample {
                    Some(c) => {
                        d.severity = crate::diagnostic::Severity::Error;
                        d.message = format!(
                            "{}; confirmed: a run within the declared range fails",
                            d.message
                        );
                        d.help = Some(format!(
                            "{help}; the counterexample ({}, margin {}): `{}`",
                            c.criterion.as_deref().unwrap_or("the run failed"),
                            c.margin.map_or("—".into(), crate::model::text::fmt_num),
                            c.run_command
                        ));
                    }
                    None => {
                        d.help = Some(format!(
                            "{help}; `lint --confirm` ran {} simulations over the declared range and none failed (smallest margin {}{})",
                            r.search_simulations,
                            r.worst
                                .margin
                                .map_or("—".into(), crate::model::text::fmt_num),
                            r.worst
                                .criterion
                                .as_ref()
                                .map_or(String::new(), |c| format!(", {c}"))
                        ));
                    }
                },
                Err(e) => d.help = Some(format!("{help}; `lint --confirm` could not search: {e}")),
            }
        }
    }
}
