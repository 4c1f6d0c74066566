//! The command line. The only module that prints.

use crate::analysis;
use crate::compile;
use crate::diagnostic::{self, Severity};
use crate::files;
use crate::rules;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "taskframe",
    version,
    about = "Compile, check and run compliant-motion robot tasks"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum LintFormat {
    Human,
    Json,
}

#[derive(Clone, Copy, ValueEnum)]
enum ArtifactFormat {
    Json,
    Yaml,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum Deny {
    Warnings,
}

#[derive(Clone, Copy, ValueEnum)]
enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Subcommand)]
enum Cmd {
    /// Check task files (and directories of `*.task`) for errors and warnings.
    Lint {
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        #[arg(long, value_enum, default_value = "human")]
        format: LintFormat,
        /// `--deny warnings` makes warnings fail the lint.
        #[arg(long, value_enum)]
        deny: Vec<Deny>,
        #[arg(long, value_enum, default_value = "auto")]
        color: Color,
    },
    /// Compile a task into the runtime's artifact (schema taskframe/compiled/1).
    Compile {
        file: PathBuf,
        #[arg(long, value_enum, default_value = "json")]
        format: ArtifactFormat,
        /// Write the artifact here (atomically) instead of to stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The task to compile when the file declares several.
        #[arg(long)]
        task: Option<String>,
        /// Print a readable table per phase instead of the artifact.
        #[arg(long)]
        explain: bool,
        #[arg(long, value_enum, default_value = "auto")]
        color: Color,
    },
    /// Explain a lint rule (`taskframe explain TF0201`), or list them all.
    Explain { code: Option<String> },
    /// Simulate a task (a `.task` file or a compiled artifact) and judge it against its `expect` block.
    Run {
        /// The task file or artifact; with `--replay`, the case id (a unique prefix will do).
        #[arg(value_name = "FILE|CASE_ID")]
        file: PathBuf,
        /// Re-run one case of a batch report bit for bit: `run --replay r.json 3f9c…`.
        #[arg(long, value_name = "REPORT.json")]
        replay: Option<PathBuf>,
        /// Seed of the sensor noise (runs are deterministic for a seed; default 0).
        #[arg(long)]
        seed: Option<u64>,
        /// The task to run when the file declares several.
        #[arg(long)]
        task: Option<String>,
        /// Write the trace here as CSV (atomically).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Write force and position plots per axis here as SVG (atomically).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Override a parameter by its path, with the file's units: `--set environment.hole.friction=0.4`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<crate::overrides::Override>,
        #[arg(long, value_enum, default_value = "human")]
        format: LintFormat,
        #[arg(long, value_enum, default_value = "auto")]
        color: Color,
    },
    /// Run a batch: a manifest of tasks, overrides and sweeps (or every `*.task`
    /// below a directory, expecting pass), in parallel, with reports.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Batch {
        #[command(subcommand)]
        sub: Option<BatchCmd>,
        #[command(flatten)]
        args: BatchArgs,
    },
}

#[derive(Subcommand)]
enum BatchCmd {
    /// Merge shard reports (`--json` of `batch --shard K/N`) into the report of one run.
    Merge {
        #[arg(required = true, value_name = "SHARD.json")]
        shards: Vec<PathBuf>,
        #[command(flatten)]
        out: ReportArgs,
    },
}

#[derive(Args)]
struct ReportArgs {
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
struct BatchArgs {
    /// A batch manifest (YAML), or a directory whose `*.task` files (or a `.task` file whose
    /// tasks) run once each, expecting pass.
    #[arg(required = true, value_name = "MANIFEST|DIR")]
    path: Option<PathBuf>,
    /// Worker threads (0: one per core).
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
    /// Give up on a case after this many seconds of wall clock (recorded as `case_timeout`).
    #[arg(long, value_name = "SECONDS")]
    case_timeout: Option<f64>,
    /// The master seed (default: the manifest's `seed`, else 0).
    #[arg(long)]
    seed: Option<u64>,
    #[arg(long, value_enum, default_value = "auto")]
    color: Color,
}

fn use_color(c: Color) -> bool {
    match c {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none(),
    }
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Lint {
            paths,
            format,
            deny,
            color,
        } => lint(
            &paths,
            format,
            deny.contains(&Deny::Warnings),
            use_color(color),
        ),
        Cmd::Compile {
            file,
            format,
            output,
            task,
            explain,
            color,
        } => compile_cmd(&file, format, output, task, explain, use_color(color)),
        Cmd::Explain { code } => explain(code),
        Cmd::Run {
            file,
            replay,
            seed,
            task,
            trace,
            plot,
            set,
            format,
            color,
        } => match replay {
            Some(_) if seed.is_some() || task.is_some() || !set.is_empty() => io_error(
                "--replay takes the case's seed, task and overrides from the report: drop --seed, --task and --set",
            ),
            Some(report) => replay_cmd(
                &report,
                &file.to_string_lossy(),
                (trace, plot),
                format,
                use_color(color),
            ),
            None => run_cmd(
                &file,
                seed.unwrap_or(0),
                task,
                (trace, plot),
                &set,
                format,
                use_color(color),
            ),
        },
        Cmd::Batch {
            sub: Some(BatchCmd::Merge { shards, out }),
            ..
        } => merge_cmd(&shards, &out),
        Cmd::Batch { sub: None, args } => batch_cmd(&args),
    }
}

fn io_error(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

fn check_file(
    path: &std::path::Path,
    full: bool,
) -> std::io::Result<(crate::source::SourceFile, analysis::Analysis)> {
    let bytes = std::fs::read(path)
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
    let (file, bad) = files::source_from_bytes(&path.display().to_string(), &bytes);
    let a = match bad {
        Some(d) => analysis::Analysis {
            tasks: vec![],
            diagnostics: vec![d],
        },
        None if full => compile::lint(&file),
        None => analysis::check(&file),
    };
    Ok((file, a))
}

fn lint(paths: &[PathBuf], format: LintFormat, deny_warnings: bool, color: bool) -> ExitCode {
    let files = match files::collect(paths) {
        Ok(f) => f,
        Err(e) => return io_error(e),
    };
    let mut json = Vec::new();
    let (mut errors, mut warnings) = (0usize, 0usize);
    let mut stderr = std::io::stderr().lock();
    for path in &files {
        let (file, a) = match check_file(path, true) {
            Ok(x) => x,
            Err(e) => return io_error(e),
        };
        for mut d in a.diagnostics {
            if deny_warnings {
                d.severity = Severity::Error;
            }
            match d.severity {
                Severity::Error => errors += 1,
                Severity::Warning => warnings += 1,
            }
            match format {
                LintFormat::Human => {
                    let _ = writeln!(stderr, "{}\n", diagnostic::render(&file, &d, color));
                }
                LintFormat::Json => json.push(diagnostic::to_json(&file, &d)),
            }
        }
    }
    match format {
        LintFormat::Json => println!(
            "{}",
            serde_json::to_string_pretty(&json).unwrap_or_else(|_| "[]".into())
        ),
        LintFormat::Human => {
            let _ = writeln!(
                stderr,
                "{} file{} checked: {errors} error{}, {warnings} warning{}",
                files.len(),
                if files.len() == 1 { "" } else { "s" },
                if errors == 1 { "" } else { "s" },
                if warnings == 1 { "" } else { "s" }
            );
        }
    }
    if errors > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn compile_cmd(
    path: &std::path::Path,
    format: ArtifactFormat,
    output: Option<PathBuf>,
    task: Option<String>,
    explain: bool,
    color: bool,
) -> ExitCode {
    let (file, a) = match check_file(path, false) {
        Ok(x) => x,
        Err(e) => return io_error(e),
    };
    let mut stderr = std::io::stderr().lock();
    let failed = |stderr: &mut std::io::StderrLock, diags: &[diagnostic::Diagnostic]| {
        for d in diags {
            let _ = writeln!(stderr, "{}\n", diagnostic::render(&file, d, color));
        }
        let n = diags.iter().filter(|d| d.is_error()).count();
        if n > 0 {
            let _ = writeln!(
                stderr,
                "error: could not compile `{}` ({n} error{})",
                path.display(),
                if n == 1 { "" } else { "s" }
            );
        }
        n > 0
    };
    if a.has_errors() {
        failed(&mut stderr, &a.diagnostics);
        return ExitCode::from(1);
    }
    let chosen = match (&task, a.tasks.len()) {
        (Some(name), _) => match a.tasks.iter().find(|t| &t.name == name) {
            Some(t) => t,
            None => return io_error(format!("no task `{name}` in {}", path.display())),
        },
        (None, 1) => &a.tasks[0],
        (None, _) => {
            let names: Vec<&str> = a.tasks.iter().map(|t| t.name.as_str()).collect();
            return io_error(format!(
                "{} declares several tasks ({}): choose one with --task",
                path.display(),
                names.join(", ")
            ));
        }
    };
    let (artifact, bias_diags) = compile::compile(chosen, &file);
    let mut diags = a.diagnostics;
    diags.extend(bias_diags);
    diagnostic::sort(&mut diags);
    if failed(&mut stderr, &diags) {
        return ExitCode::from(1);
    }
    let text = if explain {
        compile::explain(&artifact)
    } else {
        match format {
            ArtifactFormat::Json => match serde_json::to_string_pretty(&artifact) {
                Ok(s) => s + "\n",
                Err(e) => return io_error(e),
            },
            ArtifactFormat::Yaml => match crate::yaml::to_string(&artifact) {
                Ok(s) => s,
                Err(e) => return io_error(e),
            },
        }
    };
    match output {
        Some(out) => {
            if let Err(e) = files::write_atomic(&out, text.as_bytes()) {
                return io_error(format!("{}: {e}", out.display()));
            }
        }
        None => print!("{text}"),
    }
    ExitCode::SUCCESS
}

fn explain(code: Option<String>) -> ExitCode {
    match code {
        None => {
            for r in rules::RULES {
                let sev = if r.severity == Severity::Error {
                    "error"
                } else {
                    "warning"
                };
                println!("{}  {:<24} {:<8} {}", r.code.0, r.name, sev, r.summary);
            }
            ExitCode::SUCCESS
        }
        Some(c) => match rules::lookup(&c) {
            Some(r) => {
                print!("{}", rules::explain(r));
                ExitCode::SUCCESS
            }
            None => io_error(format!("no rule `{c}`; `taskframe explain` lists them")),
        },
    }
}

/// The artifact to run: a compiled JSON artifact as is, or a `.task` compiled now.
fn load_artifact(
    path: &std::path::Path,
    task: Option<String>,
    set: &[crate::overrides::Override],
    color: bool,
) -> Result<compile::CompiledTask, ExitCode> {
    let bytes = std::fs::read(path).map_err(|e| io_error(format!("{}: {e}", path.display())))?;
    let is_json = path.extension().is_some_and(|e| e == "json")
        || bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{');
    if is_json && !set.is_empty() {
        return Err(io_error(format!(
            "{}: --set needs a .task file (an artifact's values are already compiled)",
            path.display()
        )));
    }
    if is_json {
        let a: compile::CompiledTask = serde_json::from_slice(&bytes).map_err(|e| {
            io_error(format!(
                "{}:{}:{}: not a compiled artifact: {e}",
                path.display(),
                e.line(),
                e.column()
            ))
        })?;
        if a.schema != compile::SCHEMA {
            return Err(io_error(format!(
                "{}: schema `{}`, expected `{}`",
                path.display(),
                a.schema,
                compile::SCHEMA
            )));
        }
        return Ok(a);
    }
    let (file, a) = check_file(path, false).map_err(io_error)?;
    let (file, a) = if set.is_empty() || a.tasks.is_empty() && a.has_errors() {
        (file, a)
    } else {
        let file = crate::overrides::apply(&file, task.as_deref(), set)
            .map_err(|e| io_error(format!("--set: {e}")))?;
        let a = analysis::check(&file);
        (file, a)
    };
    let mut stderr = std::io::stderr().lock();
    let render = |stderr: &mut std::io::StderrLock, d: &diagnostic::Diagnostic| {
        let _ = writeln!(stderr, "{}\n", diagnostic::render(&file, d, color));
    };
    if a.diagnostics.iter().any(|d| d.is_structural()) || a.tasks.is_empty() {
        for d in &a.diagnostics {
            render(&mut stderr, d);
        }
        return Err(ExitCode::from(2));
    }
    let chosen = match (&task, a.tasks.len()) {
        (Some(name), _) => a.tasks.iter().find(|t| &t.name == name),
        (None, 1) => a.tasks.first(),
        _ => None,
    };
    let Some(chosen) = chosen else {
        return Err(io_error(format!(
            "{}: choose one task with --task (it declares {})",
            path.display(),
            a.tasks
                .iter()
                .map(|t| t.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    };
    let (artifact, diags) = compile::compile(chosen, &file);
    for d in a.diagnostics.iter().chain(&diags) {
        render(&mut stderr, d);
    }
    if a.diagnostics.iter().chain(&diags).any(|d| d.is_error()) {
        let _ = writeln!(
            stderr,
            "note: lint predicts that this task fails; simulating it anyway"
        );
    }
    Ok(artifact)
}

fn run_cmd(
    path: &std::path::Path,
    seed: u64,
    task: Option<String>,
    (trace_out, plot_out): (Option<PathBuf>, Option<PathBuf>),
    set: &[crate::overrides::Override],
    format: LintFormat,
    color: bool,
) -> ExitCode {
    let artifact = match load_artifact(path, task, set, color) {
        Ok(a) => a,
        Err(code) => return code,
    };
    // the run streams: the judge and the CSV take each sample as it is made, the plot
    // keeps a decimated copy (at most 4,096 samples), nothing else keeps the trace
    let phases: Vec<String> = artifact.phases.iter().map(|p| p.name.clone()).collect();
    let mut judge = crate::sim::verdict::Judge::new(&phases, &artifact.expectations);
    let mut csv = match &trace_out {
        Some(out) => match files::AtomicFile::create(out) {
            Ok(mut f) => {
                if let Err(e) = crate::sim::csv_header(f.writer()) {
                    return io_error(format!("{}: {e}", out.display()));
                }
                Some(f)
            }
            Err(e) => return io_error(format!("{}: {e}", out.display())),
        },
        None => None,
    };
    let mut csv_error = None;
    let mut kept = plot_out.as_ref().map(|_| crate::sim::Decimator::new(4096));
    let wall = std::time::Instant::now();
    let run = crate::sim::run_with(
        &artifact,
        &crate::sim::Options {
            seed,
            max_time: None,
            deadline: None,
        },
        &mut |s| {
            judge.push(s);
            if let Some(f) = csv.as_mut()
                && csv_error.is_none()
                && let Err(e) = crate::sim::csv_row(f.writer(), &phases, s)
            {
                csv_error = Some(e);
            }
            if let Some(k) = kept.as_mut() {
                k.push(s);
            }
        },
    );
    let mut trace = match run {
        Ok(t) => t,
        Err(e) => return io_error(format!("{}: {e}", path.display())),
    };
    let wall_s = wall.elapsed().as_secs_f64();
    let verdict = judge.finish(&trace);
    if let (Some(f), Some(out)) = (csv, &trace_out) {
        if let Some(e) = csv_error {
            return io_error(format!("{}: {e}", out.display()));
        }
        if let Err(e) = f.commit() {
            return io_error(format!("{}: {e}", out.display()));
        }
    }
    if let Some(out) = plot_out {
        trace.samples = kept
            .map(crate::sim::Decimator::into_samples)
            .unwrap_or_default();
        let svg = match crate::sim::plot::svg(&trace, artifact.plant.force_limit) {
            Ok(s) => s,
            Err(e) => return io_error(format!("plot: {e}")),
        };
        if let Err(e) = files::write_atomic(&out, svg.as_bytes()) {
            return io_error(format!("{}: {e}", out.display()));
        }
    }
    match format {
        LintFormat::Json => {
            let mut v = serde_json::to_value(&verdict).unwrap_or_default();
            v["wall_time_s"] = serde_json::json!(wall_s);
            println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        }
        LintFormat::Human => print!("{}", crate::sim::verdict::table(&verdict, wall_s)),
    }
    if verdict.verdict == crate::sim::verdict::Outcome::Pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// `run --replay REPORT ID`: the case's file (checked against its id), task,
/// seed and overrides from the report, then exactly `run`.
fn replay_cmd(
    report: &std::path::Path,
    id: &str,
    outputs: (Option<PathBuf>, Option<PathBuf>),
    format: LintFormat,
    color: bool,
) -> ExitCode {
    let r = match read_report(report) {
        Ok(r) => r,
        Err(e) => return io_error(e),
    };
    let found: Vec<&crate::batch::CaseRecord> = r
        .cases
        .iter()
        .filter(|c| !id.is_empty() && c.id.starts_with(id))
        .collect();
    let rec = match found.as_slice() {
        [c] => *c,
        [] => {
            return io_error(format!(
                "{}: no case `{id}` among its {} cases",
                report.display(),
                r.cases.len()
            ));
        }
        many => {
            return io_error(format!(
                "`{id}` is the start of {} case ids ({}): give more digits",
                many.len(),
                many.iter()
                    .map(|c| c.id.as_str())
                    .take(5)
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    };
    let overrides = match crate::batch::Case::from_record(rec).and_then(|c| c.overrides()) {
        Ok(o) => o,
        Err(e) => return io_error(e),
    };
    eprintln!("replaying case {}: {}", rec.id, rec.run_command);
    run_cmd(
        std::path::Path::new(&rec.file),
        rec.seed,
        Some(rec.task.clone()),
        outputs,
        &overrides,
        format,
        color,
    )
}

fn read_report(path: &std::path::Path) -> Result<crate::batch::BatchReport, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    crate::batch::BatchReport::from_json(&text, &path.display().to_string())
}

/// Fail before a long batch runs, not after, when a report could not be written.
fn check_outputs(out: &ReportArgs) -> Result<(), String> {
    for p in [&out.json, &out.junit, &out.html].into_iter().flatten() {
        let dir = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."));
        if !dir.is_dir() {
            return Err(format!(
                "{}: the directory {} does not exist",
                p.display(),
                dir.display()
            ));
        }
        if p.is_dir() {
            return Err(format!("{}: is a directory", p.display()));
        }
    }
    Ok(())
}

/// Write the reports asked for (each atomically); the first error, if any.
fn write_reports(r: &crate::batch::BatchReport, out: &ReportArgs) -> Result<(), String> {
    use crate::batch::{html, report};
    let json_path = out.json.as_ref().map(|p| p.display().to_string());
    let mut first_error = None;
    let mut put = |p: &PathBuf, text: Result<String, String>| {
        let res = text.and_then(|t| {
            files::write_atomic(p, t.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))
        });
        if let Err(e) = res {
            first_error.get_or_insert(e);
        }
    };
    if let Some(p) = &out.json {
        put(p, Ok(r.to_json()));
    }
    if let Some(p) = &out.junit {
        put(p, report::junit(r, json_path.as_deref()));
    }
    if let Some(p) = &out.html {
        // the worst cases run again for their traces
        let traces: Vec<(String, String)> = html::worst(r, 3)
            .into_iter()
            .filter_map(|rec| {
                let svg =
                    crate::batch::Case::from_record(rec).and_then(|c| crate::batch::trace_svg(&c));
                match svg {
                    Ok(svg) => Some((rec.id.clone(), svg)),
                    Err(e) => {
                        eprintln!(
                            "warning: no trace of case {} in the HTML report: {e}",
                            rec.id
                        );
                        None
                    }
                }
            })
            .collect();
        put(p, html::render(r, &traces));
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

fn batch_exit(r: &crate::batch::BatchReport, written: Result<(), String>) -> ExitCode {
    match written {
        Err(e) => io_error(e),
        Ok(()) if r.all_as_expected() => ExitCode::SUCCESS,
        Ok(()) => ExitCode::from(1),
    }
}

fn merge_cmd(paths: &[PathBuf], out: &ReportArgs) -> ExitCode {
    if let Err(e) = check_outputs(out) {
        return io_error(e);
    }
    let mut shards = Vec::new();
    for p in paths {
        match read_report(p) {
            Ok(r) => shards.push((p.display().to_string(), r)),
            Err(e) => return io_error(e),
        }
    }
    let merged = match crate::batch::report::merge(&shards) {
        Ok(r) => r,
        Err(e) => return io_error(e),
    };
    let json_path = out.json.as_ref().map(|p| p.display().to_string());
    print!(
        "{}",
        crate::batch::report::summary(&merged, None, json_path.as_deref())
    );
    batch_exit(&merged, write_reports(&merged, out))
}

fn batch_cmd(args: &BatchArgs) -> ExitCode {
    use crate::batch::{self, manifest};
    let color = use_color(args.color);
    let Some(path) = &args.path else {
        return io_error("batch needs a manifest or a directory");
    };
    if let Err(e) = check_outputs(&args.out) {
        return io_error(e);
    }
    if args
        .case_timeout
        .is_some_and(|t| !(t > 0.0 && t.is_finite()))
    {
        return io_error("--case-timeout takes a positive number of seconds");
    }
    let mut m = if path.is_dir() || path.extension().is_some_and(|e| e == "task") {
        match manifest::of_directory(path) {
            Ok(m) => m,
            Err(e) => return io_error(e),
        }
    } else {
        match manifest::load(path) {
            Ok(m) => m,
            Err((file, errors)) => {
                for e in &errors {
                    eprintln!("{}\n", manifest::render(&file, e, color));
                }
                eprintln!(
                    "error: {} is not a valid batch manifest ({} error{}); nothing ran",
                    path.display(),
                    errors.len(),
                    if errors.len() == 1 { "" } else { "s" }
                );
                return ExitCode::from(2);
            }
        }
    };
    if let Some(s) = args.seed {
        m.seed = s;
    }
    let all = match batch::expand(&m) {
        Ok(c) => c,
        Err(e) => return io_error(format!("{}: {e}", path.display())),
    };
    let shard = match args.shard.as_deref() {
        None => None,
        Some("auto") => match batch::Shard::from_env(|k| std::env::var(k).ok(), args.shard_count) {
            Ok(s) => Some(s),
            Err(e) => return io_error(e),
        },
        Some(s) => match s.parse::<batch::Shard>() {
            Ok(s) => Some(s),
            Err(e) => return io_error(format!("--shard {e}")),
        },
    };
    let plan: Vec<String> = all.iter().map(|c| c.id.clone()).collect();
    let cases: Vec<batch::Case> = all
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.is_none_or(|s| s.owns(*i)))
        .map(|(_, c)| c)
        .collect();
    let jobs = if args.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        args.jobs
    };
    let opts = batch::RunOptions {
        case_timeout: args.case_timeout,
    };
    let progress = Progress::new(cases.len());
    // a panicking case is recorded as that case's error; its message is in
    // the report, so the default hook's print would only scramble the output
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let wall = std::time::Instant::now();
    let results = batch::execute(
        &cases,
        jobs,
        |c| batch::run_case(c, &opts),
        |c, r| progress.done(c, r),
    );
    let wall_s = wall.elapsed().as_secs_f64();
    std::panic::set_hook(hook);
    progress.finish();
    let results = match results {
        Ok(r) => r,
        Err(e) => return io_error(e),
    };
    let records = cases
        .iter()
        .zip(results)
        .map(|(c, r)| batch::CaseRecord::new(c, r))
        .collect();
    let report = batch::BatchReport::new(&m.path, m.seed, plan, shard, records);
    let json_path = args.out.json.as_ref().map(|p| p.display().to_string());
    print!(
        "{}",
        batch::report::summary(&report, Some((wall_s, jobs)), json_path.as_deref())
    );
    batch_exit(&report, write_reports(&report, &args.out))
}

/// Progress of a batch on stderr: a bar on a terminal, a line per case otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    done: std::sync::atomic::AtomicUsize,
    bad: std::sync::atomic::AtomicUsize,
    total: usize,
}

impl Progress {
    fn new(total: usize) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} cases, eta {eta}  {msg}",
            ) {
                b.set_style(style.progress_chars("=> "));
            }
            b
        });
        Progress {
            bar,
            done: 0.into(),
            bad: 0.into(),
            total,
        }
    }

    fn done(&self, c: &crate::batch::Case, r: &crate::batch::CaseResult) {
        use std::sync::atomic::Ordering::Relaxed;
        let n = self.done.fetch_add(1, Relaxed) + 1;
        let ok = crate::batch::meets(&c.expected, r);
        let line = format!(
            "[{n:>w$}/{}] {:<12} {} [{}] ({:.3} s){}",
            self.total,
            r.outcome.to_string(),
            c.task,
            c.id,
            r.wall_time_s,
            if ok { "" } else { "  NOT AS EXPECTED" },
            w = self.total.to_string().len()
        );
        match &self.bar {
            Some(b) => {
                if !ok {
                    let bad = self.bad.fetch_add(1, Relaxed) + 1;
                    b.println(line);
                    b.set_message(format!("{bad} not as expected"));
                }
                b.inc(1);
            }
            None => eprintln!("{line}"),
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
