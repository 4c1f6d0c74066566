//! `taskframe batch MANIFEST|DIR` and `taskframe merge SHARD.json...`: expand,
//! run in parallel with progress on stderr, summarize on stdout, write the
//! reports; exit 0 when every case is as expected, 1 when any is not.

use super::progress::Progress;
use super::{Color, Usage, fail};
use crate::batch::{self, BatchReport, html, manifest};
use crate::model::outcome::ExitStatus;
use crate::model::text::escape_controls;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub(super) struct ReportArgs {
    /// Write every case (parameters, seed, outcome, measured values) as JSON (atomically).
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write JUnit XML, one testcase per case (atomically).
    #[arg(long, value_name = "FILE")]
    junit: Option<PathBuf>,
    /// Write a self-contained HTML report with sweep plots and the worst traces (atomically).
    #[arg(long, value_name = "FILE")]
    html: Option<PathBuf>,
}

#[derive(Args)]
pub(super) struct BatchArgs {
    /// A batch manifest (YAML), or a directory whose `*.task` files (or a `.task` file whose
    /// tasks) run once each, expecting pass.
    #[arg(required = true, value_name = "MANIFEST|DIR")]
    path: Option<PathBuf>,
    /// Worker threads (0: one per core; at most one per case, 8 per core and 512).
    #[arg(long, short, default_value_t = 0)]
    jobs: usize,
    #[command(flatten)]
    out: ReportArgs,
    /// Run only the slice K of N of the case list (`2/4`), or `auto` from a
    /// Slurm array or Kubernetes Indexed Job.
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<String>,
    /// The number of shards for `--shard auto` in a Kubernetes Indexed Job (its `completions`).
    #[arg(long, value_name = "N")]
    shard_count: Option<usize>,
    /// Give up on a case after this many seconds of wall clock (recorded as `case_timeout`;
    /// `inf` for no limit).
    #[arg(long, value_name = "SECONDS", default_value_t = crate::sim::DEFAULT_WALL_LIMIT)]
    case_timeout: f64,
    /// Stop each case after this much simulated time (default: its timeouts + 1 s; recorded
    /// in the report, so replay uses it).
    #[arg(long, value_name = "SECONDS")]
    max_time: Option<f64>,
    /// Refuse a case whose run would take more plant steps than this (recorded as `error`).
    #[arg(long, value_name = "N", default_value_t = crate::sim::DEFAULT_MAX_STEPS, value_parser = super::steps)]
    max_steps: u64,
    /// The master seed (default: the manifest's `seed`, else 0).
    #[arg(long)]
    seed: Option<u64>,
    /// Run every case under that export target's own law, as `run --as` does (an entry's
    /// own `as:` wins).
    #[arg(long = "as", value_enum, value_name = "TARGET")]
    as_target: Option<super::ExportTarget>,
    #[arg(long, value_enum, default_value = "auto")]
    color: Color,
}

/// The reports asked for, by flag.
fn outputs(out: &ReportArgs) -> Vec<(&'static str, &std::path::Path)> {
    [
        ("--json", &out.json),
        ("--junit", &out.junit),
        ("--html", &out.html),
    ]
    .into_iter()
    .filter_map(|(flag, p)| p.as_deref().map(|p| (flag, p)))
    .collect()
}

/// Fail before a long batch runs, not after, when a report could not be written.
fn check_outputs(out: &ReportArgs) -> Result<(), crate::files::OutputError> {
    crate::files::check_outputs(&outputs(out))
}

/// Write the reports asked for as one set: every report's text made first
/// (the HTML's worst cases re-run for their traces), then all published
/// together ([`super::write_set`]), so an interrupted batch leaves the old
/// reports or the new ones. The first error, if any: a report that could
/// not be made is missing from the set, the others are written.
/// `jobs`: the threads the JUnit report's cases are built on.
fn write_reports(r: &BatchReport, out: &ReportArgs, jobs: usize) -> Result<(), Box<dyn Failure>> {
    let json_path = out.json.as_ref().map(|p| p.display().to_string());
    let mut texts: Vec<(&PathBuf, String)> = Vec::new();
    let mut first: Option<Box<dyn Failure>> = None;
    if let Some(p) = &out.json {
        texts.push((p, r.to_json()));
    }
    if let Some(p) = &out.junit {
        match batch::junit(r, json_path.as_deref(), jobs) {
            Ok(t) => texts.push((p, t)),
            Err(e) => {
                first.get_or_insert(Box::new(e));
            }
        }
    }
    if let Some(p) = &out.html {
        // the worst cases run again for their traces
        let traces: Vec<(String, String)> = html::worst(r, 3)
            .into_iter()
            .filter_map(|rec| {
                // a merged report is rendered from wherever `merge` runs
                let file = r.locate(&rec.file, p);
                let svg = batch::Case::from_record(rec, &file)
                    .map_err(|e| e.to_string())
                    .and_then(|c| batch::trace_svg(&c, r.max_time_s).map_err(|e| e.to_string()));
                match svg {
                    Ok(svg) => Some((rec.id.clone(), svg)),
                    Err(e) => {
                        eprintln!(
                            "warning: no trace of case {} in the HTML report: {}",
                            rec.id,
                            escape_controls(&e)
                        );
                        None
                    }
                }
            })
            .collect();
        match html::render(r, &traces, json_path.as_deref()) {
            Ok(t) => texts.push((p, t)),
            Err(e) => {
                first.get_or_insert(Box::new(e));
            }
        }
    }
    let set: Vec<(&std::path::Path, &[u8])> = texts
        .iter()
        .map(|(p, t)| (p.as_path(), t.as_bytes()))
        .collect();
    if let Err(e) = super::write_set(&set) {
        first.get_or_insert(Box::new(e));
    }
    first.map_or(Ok(()), Err)
}

/// An error the command prints and exits with.
trait Failure: std::fmt::Display + ExitStatus {}

impl<T: std::fmt::Display + ExitStatus> Failure for T {}

fn batch_exit(r: &BatchReport, written: Result<(), Box<dyn Failure>>) -> ExitCode {
    match written {
        Err(e) => {
            eprintln!("error: {}", escape_controls(&e.to_string()));
            ExitCode::from(e.exit_code())
        }
        Ok(()) if r.all_as_expected() => ExitCode::SUCCESS,
        Ok(()) => ExitCode::from(1),
    }
}

pub(super) fn merge(paths: &[PathBuf], verify: usize, out: &ReportArgs) -> ExitCode {
    if let Err(e) = check_outputs(out) {
        return fail(&e);
    }
    if let Err(e) = crate::files::refuse_inputs(&outputs(out), paths) {
        return fail(&e);
    }
    let mut shards = Vec::new();
    for p in paths {
        match BatchReport::read(p) {
            Ok(r) => shards.push((p.display().to_string(), r)),
            Err(e) => return fail(&e),
        }
    }
    let locate = |k: usize, c: &batch::CaseRecord| shards[k].1.locate(&c.file, &paths[k]);
    let verify = batch::Verify {
        per_shard: verify,
        locate: &locate,
    };
    let merged = match batch::merge(&shards, &verify) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let json_path = out.json.as_ref().map(|p| p.display().to_string());
    print!("{}", batch::summary(&merged, None, json_path.as_deref()));
    batch_exit(&merged, write_reports(&merged, out, 1))
}

pub(super) fn batch(args: &BatchArgs) -> ExitCode {
    let Some(path) = &args.path else {
        return fail(&Usage("batch needs a manifest or a directory".into()));
    };
    // `batch merge` was the merge command; a path named `merge` is batched
    if path.as_os_str() == "merge" && !path.exists() {
        return fail(&Usage(
            "no manifest or directory `merge`: shard reports are merged with `taskframe merge SHARD.json...`".into(),
        ));
    }
    if let Err(e) = check_outputs(&args.out) {
        return fail(&e);
    }
    // NaN and non-positive limits are refused; `inf` (or a limit past what a
    // clock holds) is no limit
    if args.case_timeout.is_nan() || args.case_timeout <= 0.0 {
        return fail(&Usage(
            "--case-timeout takes a positive number of seconds (`inf` for no limit)".into(),
        ));
    }
    let mut m = match load(path, args.color.enabled()) {
        Ok(m) => m,
        Err(code) => return code,
    };
    if let Some(t) = args.as_target.map(super::ExportTarget::target) {
        if !crate::export::Target::SIMULATED.contains(&t) {
            return fail(&Usage(format!(
                "--as {}: its law is not simulated (docs/targets.md); one of {}",
                t.name(),
                crate::export::Target::SIMULATED
                    .map(|t| t.name())
                    .join(", ")
            )));
        }
        for e in &mut m.entries {
            e.law = e.law.or(Some(t));
        }
    }
    // a report over the manifest or a task it runs would replace it
    let inputs: Vec<std::path::PathBuf> = std::iter::once(path.clone())
        .chain(m.entries.iter().flat_map(|e| {
            e.targets
                .iter()
                .map(|(f, _)| std::path::PathBuf::from(&f.path))
        }))
        .collect();
    if let Err(e) = crate::files::refuse_inputs(&outputs(&args.out), &inputs) {
        return fail(&e);
    }
    if let Some(s) = args.seed {
        m.seed = s;
    }
    let shard = match shard(args) {
        Ok(s) => s,
        Err(code) => return code,
    };
    // a shard makes only its own cases; the plan is every case's id
    let (plan, cases) = match batch::expand_owned(&m, |i| shard.is_none_or(|s| s.owns(i))) {
        Ok(c) => c,
        Err(e) => return fail(&Usage(format!("{}: {e}", path.display()))),
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = if args.jobs == 0 { cores } else { args.jobs };
    // more threads than cases run nothing, and a pool of 100 000 threads
    // stalls the machine: at most one per case, JOBS_PER_CORE per core and
    // MAX_JOBS (the cases are CPU-bound: threads beyond the cores only share them)
    let jobs = jobs
        .min(cases.len().max(1))
        .min(cores.saturating_mul(JOBS_PER_CORE))
        .min(MAX_JOBS);
    if args.max_time.is_some_and(|t| !t.is_finite() || t <= 0.0) {
        return fail(&Usage(
            "--max-time takes a positive, finite number of seconds".into(),
        ));
    }
    let opts = batch::RunOptions {
        case_timeout: args.case_timeout,
        max_steps: args.max_steps,
        max_time: args.max_time,
    };
    let (results, wall_s) = run_cases(&cases, jobs, opts);
    let results = match results {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let records = cases
        .iter()
        .zip(results)
        .map(|(c, r)| batch::CaseRecord::new(c, r))
        .collect();
    let mut report = batch::BatchReport::new(&m.path, m.seed, plan, shard, records);
    report.max_time_s = args.max_time;
    report.root = std::env::current_dir()
        .ok()
        .map(|d| d.display().to_string());
    let json_path = args.out.json.as_ref().map(|p| p.display().to_string());
    print!(
        "{}",
        batch::summary(&report, Some((wall_s, jobs)), json_path.as_deref())
    );
    batch_exit(&report, write_reports(&report, &args.out, jobs))
}

/// A manifest, or a directory (or one task file) run as one.
fn load(path: &std::path::Path, color: bool) -> Result<manifest::Manifest, ExitCode> {
    if path.is_dir() || path.extension().is_some_and(|e| e == "task") {
        return manifest::of_directory(path).map_err(|e| fail(&e));
    }
    manifest::load(path).map_err(|(file, errors)| {
        for e in &errors {
            eprintln!("{}\n", manifest::render(&file, e, color));
        }
        eprintln!(
            "error: {} is not a valid batch manifest ({} error{}); nothing ran",
            escape_controls(&path.display().to_string()),
            errors.len(),
            if errors.len() == 1 { "" } else { "s" }
        );
        ExitCode::from(2)
    })
}

/// `--shard K/N`, or `--shard auto` from the CI's environment.
fn shard(args: &BatchArgs) -> Result<Option<batch::Shard>, ExitCode> {
    match args.shard.as_deref() {
        None => Ok(None),
        Some("auto") => batch::Shard::from_env(|k| std::env::var(k).ok(), args.shard_count)
            .map(Some)
            .map_err(|e| fail(&e)),
        Some(s) => s
            .parse::<batch::Shard>()
            .map(Some)
            .map_err(|e| fail(&Usage(format!("--shard {e}")))),
    }
}

/// The most worker threads a batch starts, whatever `--jobs` asks.
const MAX_JOBS: usize = 512;

/// The most worker threads per core a batch starts.
const JOBS_PER_CORE: usize = 8;

/// Run the cases on `jobs` threads with a progress bar; the results and the
/// wall time in seconds.
fn run_cases(
    cases: &[batch::Case],
    jobs: usize,
    opts: batch::RunOptions,
) -> (Result<Vec<batch::CaseResult>, batch::PoolError>, f64) {
    let progress = Progress::new(cases.len());
    // a panicking case is recorded as that case's error; its message is in
    // the report, so the default hook's print would only scramble the output
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let wall = std::time::Instant::now();
    let results = batch::execute(
        cases,
        jobs,
        |c| batch::run_case(c, &opts),
        |c, r| progress.done(c, r),
    );
    let wall_s = wall.elapsed().as_secs_f64();
    std::panic::set_hook(hook);
    progress.finish();
    (results, wall_s)
}
