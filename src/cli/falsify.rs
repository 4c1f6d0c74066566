//! `taskframe falsify FILE`: search the task's declared uncertainty (and
//! `--vary` ranges) for a failing run; print the worst case and the minimal
//! counterexample; exit 0 when none failed, 1 when one did, 2 on an error.

use super::{Color, Format, Usage, WriteError, fail};
use crate::diagnostic;
use crate::driver::{Override, PrepareError};
use crate::falsify::{self, ProblemError, Report};
use crate::model::text::{escape_controls, fmt_num};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args)]
pub(super) struct FalsifyArgs {
    /// The task file.
    file: PathBuf,
    /// The task to search when the file declares several.
    #[arg(long)]
    task: Option<String>,
    /// Simulations of the search (the nominal, the design and the generations; shrinking adds
    /// at most 9 per dimension).
    #[arg(long, default_value_t = 100)]
    budget: usize,
    /// The master seed: of the search, and of each case's run seed as a batch derives it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (0: one per core).
    #[arg(long, short, default_value_t = 0)]
    jobs: usize,
    /// Search a range too, in the file's units: `--vary 'tool.peg.orientation[1]=0 deg..2.1 deg'`.
    #[arg(long = "vary", value_name = "PATH=LOW..HIGH")]
    vary: Vec<String>,
    /// Fix a parameter for every run, as `run --set` does.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<Override>,
    /// Search under an export target's own law, as `run --as` does.
    #[arg(long = "as", value_enum, value_name = "TARGET")]
    as_target: Option<super::ExportTarget>,
    /// Estimate the failure probability over the ranges with this many samples, by importance
    /// sampling and by plain Monte-Carlo (0: no estimate).
    #[arg(long, value_name = "N", default_value_t = 0)]
    probability: usize,
    /// Give up on a run after this many seconds of wall clock (`inf` for no limit).
    #[arg(long, value_name = "SECONDS", default_value_t = crate::sim::DEFAULT_WALL_LIMIT)]
    case_timeout: f64,
    /// Write the report (falsify.json) and the counterexample, as a manifest row
    /// (counterexample.yaml) and a one-case batch report for `run --replay`
    /// (counterexample.json), into this folder.
    #[arg(long, short, value_name = "DIR")]
    output: Option<PathBuf>,
    /// Run one shard of the search (`K/N`, or `auto` from a Slurm array or a Kubernetes
    /// Indexed Job, as `batch --shard`): every shard runs the same search, each round's
    /// evaluations split among them and exchanged through `--exchange DIR`. Every shard
    /// prints the report; shard 1 writes `-o`.
    #[arg(long, value_name = "K/N|auto", requires = "exchange")]
    shard: Option<String>,
    /// The number of shards for `--shard auto` in a Kubernetes Indexed Job (its `completions`).
    #[arg(long, value_name = "N")]
    shard_count: Option<usize>,
    /// The folder the shards share (a network file system across machines).
    #[arg(long, value_name = "DIR", requires = "shard")]
    exchange: Option<PathBuf>,
    /// Seconds a shard waits for the others' round before it gives up.
    #[arg(long, value_name = "SECONDS", default_value_t = 3600.0)]
    shard_wait: f64,
    #[arg(long, value_enum, default_value = "human")]
    format: Format,
    #[arg(long, value_enum, default_value = "auto")]
    color: Color,
}

pub(super) fn falsify(a: FalsifyArgs) -> ExitCode {
    if a.case_timeout.is_nan() || a.case_timeout <= 0.0 {
        return fail(&Usage(
            "--case-timeout takes a positive number of seconds (`inf` for no limit)".into(),
        ));
    }
    if a.budget == 0 {
        return fail(&Usage("--budget takes at least one simulation".into()));
    }
    let file = match crate::driver::read(&a.file) {
        Ok(f) => std::sync::Arc::new(f),
        Err(e) => return fail(&e),
    };
    let law = a.as_target.map(|t| t.target());
    let shard = match a.shard.as_deref() {
        None => None,
        Some("auto") => {
            match crate::batch::Shard::from_env(|k| std::env::var(k).ok(), a.shard_count) {
                Ok(s) => Some(s),
                Err(e) => return fail(&e),
            }
        }
        Some(s) => match s.parse::<crate::batch::Shard>() {
            Ok(s) => Some(s),
            Err(e) => return fail(&Usage(format!("--shard {e}"))),
        },
    };
    if !(a.shard_wait.is_finite() && a.shard_wait > 0.0) {
        return fail(&Usage(
            "--shard-wait takes a positive, finite number of seconds".into(),
        ));
    }
    let mut problem = match falsify::problem(file, a.task.as_deref(), &a.set, &a.vary, a.seed, law)
    {
        Ok(p) => p,
        Err(ProblemError::Prepare(PrepareError::Structural { file, diagnostics })) => {
            let color = a.color.enabled();
            let mut err = std::io::stderr().lock();
            for d in &diagnostics {
                let _ = writeln!(err, "{}\n", diagnostic::render(&file, d, color));
            }
            return ExitCode::from(2);
        }
        Err(e) => return fail(&e),
    };
    if problem.dims.is_empty() {
        return fail(&Usage(format!(
            "task `{}` declares no uncertainty (no `within` bound with a range) to search: add --vary PATH=LOW..HIGH",
            problem.task
        )));
    }
    if let Some(dir) = &a.output
        && let Err(e) = check_dir(dir)
    {
        return fail(&e);
    }
    let settings = falsify::Settings {
        budget: a.budget,
        jobs: a.jobs.min(512),
        run: crate::batch::RunOptions {
            case_timeout: a.case_timeout,
            ..Default::default()
        },
        probability_samples: a.probability,
        ..Default::default()
    };
    if let (Some(shard), Some(dir)) = (shard, &a.exchange) {
        if let Err(e) = std::fs::create_dir_all(dir) {
            return fail(&WriteError::new(dir, e));
        }
        problem.exchange = Some(std::sync::Arc::new(falsify::exchange::Exchange::new(
            shard,
            dir.to_path_buf(),
            std::time::Duration::from_secs_f64(a.shard_wait),
            problem.search_id(&settings),
        )));
    }
    let bar = progress_bar(a.budget);
    let report = falsify::falsify(&problem, &settings, &|n, _| {
        if let Some(b) = &bar {
            b.set_position(n as u64);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let report = match report {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    // one shard writes the outputs: they are every shard's
    if let Some(dir) = &a.output
        && shard.is_none_or(|s| s.index == 1)
        && let Err(e) = write_outputs(dir, &report)
    {
        return fail(&e);
    }
    let mut out = std::io::stdout().lock();
    let _ = match a.format {
        Format::Json => writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&report).unwrap_or_default()
        ),
        Format::Human => write!(out, "{}", human(&report)),
    };
    if report.counterexample.is_some() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn progress_bar(total: usize) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} simulations, eta {eta}",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    })
}

/// The report for people.
fn human(r: &Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "falsify `{}`{}: {} simulations ({} searching, {} shrinking{}), {} dimension{}",
        escape_controls(&r.task),
        r.law.map_or(String::new(), |t| format!(" as {}", t.name())),
        r.simulations,
        r.search_simulations,
        r.shrink_simulations,
        r.probability.as_ref().map_or(String::new(), |p| format!(
            ", {} estimating",
            p.importance_samples + p.plain_samples
        )),
        r.dimensions.len(),
        if r.dimensions.len() == 1 { "" } else { "s" }
    );
    for d in &r.dimensions {
        let _ = writeln!(
            s,
            "  {:<40} {} .. {} {}{}{}",
            escape_controls(&d.path),
            fmt_num(d.low),
            fmt_num(d.high),
            d.unit,
            if d.log { " (log)" } else { "" },
            d.nominal
                .map_or(String::new(), |n| format!(", nominal {}", fmt_num(n)))
        );
    }
    let found = |label: &str, f: &falsify::Found, s: &mut String| {
        let _ = writeln!(
            s,
            "{label}: {} margin {}{}",
            f.outcome.word(),
            f.margin.map_or("—".into(), fmt_num),
            f.criterion
                .as_ref()
                .map_or(String::new(), |c| format!(" ({})", escape_controls(c)))
        );
        for v in &f.set {
            let _ = writeln!(s, "    --set {}", escape_controls(v));
        }
    };
    found("nominal", &r.nominal, &mut s);
    found("worst", &r.worst, &mut s);
    match &r.counterexample {
        Some(c) => {
            found("counterexample", c, &mut s);
            let _ = writeln!(s, "  replay: {}", escape_controls(&c.run_command));
            if let Some(n) = r.first_failure {
                let _ = writeln!(s, "  first failure after {n} simulations");
            }
        }
        None => {
            let _ = writeln!(
                s,
                "no counterexample in {} simulations; the smallest margin found is {}",
                r.search_simulations,
                r.worst.margin.map_or("—".into(), fmt_num)
            );
        }
    }
    if let Some(p) = &r.probability {
        let _ = writeln!(
            s,
            "failure probability: {} [{}, {}] by importance sampling ({} samples, {} failed); {} [{}, {}] by plain Monte-Carlo ({} samples, {} failed)",
            fmt_num(p.importance),
            fmt_num(p.importance_interval[0]),
            fmt_num(p.importance_interval[1]),
            p.importance_samples,
            p.importance_failures,
            fmt_num(p.plain),
            fmt_num(p.plain_interval[0]),
            fmt_num(p.plain_interval[1]),
            p.plain_samples,
            p.plain_failures
        );
    }
    if r.errors > 0 {
        let _ = writeln!(
            s,
            "{} simulations could not be judged (errors or case timeouts)",
            r.errors
        );
    }
    s
}

/// The output folder can be made and written.
fn check_dir(dir: &Path) -> Result<(), WriteError> {
    if dir.exists() && !dir.is_dir() {
        return Err(WriteError::new(
            dir,
            std::io::Error::new(std::io::ErrorKind::NotADirectory, "is not a folder"),
        ));
    }
    Ok(())
}

/// `path` relative to the folder `base` (both made absolute).
fn relative_to(path: &Path, base: &Path) -> PathBuf {
    let (Ok(p), Ok(b)) = (std::fs::canonicalize(path), std::fs::canonicalize(base)) else {
        return path.to_path_buf();
    };
    let pc: Vec<_> = p.components().collect();
    let bc: Vec<_> = b.components().collect();
    let common = pc.iter().zip(&bc).take_while(|(x, y)| x == y).count();
    let mut r = PathBuf::new();
    for _ in common..bc.len() {
        r.push("..");
    }
    for c in &pc[common..] {
        r.push(c);
    }
    r
}

fn write_outputs(dir: &Path, r: &Report) -> Result<(), WriteError> {
    std::fs::create_dir_all(dir).map_err(|e| WriteError::new(dir, e))?;
    let json = serde_json::to_string_pretty(r).unwrap_or_default() + "\n";
    let report_path = dir.join("falsify.json");
    let yaml_path = dir.join("counterexample.yaml");
    let replay_path = dir.join("counterexample.json");
    let task_file = relative_to(Path::new(&r.file), dir);
    let manifest = r.manifest(&task_file.to_string_lossy());
    let root = std::env::current_dir()
        .ok()
        .map(|d| d.display().to_string());
    let replay = r
        .replay_report(&yaml_path.display().to_string(), root)
        .map(|b| b.to_json());
    match (manifest, replay) {
        (Some(m), Some(j)) => super::write_set(&[
            (report_path.as_path(), json.as_bytes()),
            (yaml_path.as_path(), m.as_bytes()),
            (replay_path.as_path(), j.as_bytes()),
        ]),
        _ => {
            super::write_set(&[(report_path.as_path(), json.as_bytes())])?;
            // an earlier search's counterexample would now mislead: remove
            // it, when it is one (the files falsify writes begin so)
            let ours = std::fs::read_to_string(&yaml_path)
                .is_ok_and(|t| t.starts_with("# taskframe falsify"));
            if ours {
                let _ = std::fs::remove_file(&yaml_path);
                let _ = std::fs::remove_file(&replay_path);
            }
            Ok(())
        }
    }
}
