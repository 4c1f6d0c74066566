//! The command line. The only module that prints.

use crate::analysis;
use crate::compile;
use crate::diagnostic::{self, Severity};
use crate::files;
use crate::rules;
use clap::{Parser, Subcommand, ValueEnum};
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
        file: PathBuf,
        /// Seed of the sensor noise (runs are deterministic for a seed).
        #[arg(long, default_value_t = 0)]
        seed: u64,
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
            seed,
            task,
            trace,
            plot,
            set,
            format,
            color,
        } => run_cmd(
            &file,
            seed,
            task,
            (trace, plot),
            &set,
            format,
            use_color(color),
        ),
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
    let structural =
        |d: &diagnostic::Diagnostic| d.is_error() && !crate::rules::PREDICTIVE.contains(&d.code);
    if a.diagnostics.iter().any(structural) || a.tasks.is_empty() {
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
    let (mut kept, mut stride, mut seen) = (Vec::new(), 1usize, 0usize);
    let wall = std::time::Instant::now();
    let run = crate::sim::run_with(
        &artifact,
        &crate::sim::Options {
            seed,
            max_time: None,
        },
        &mut |s| {
            judge.push(s);
            if let Some(f) = csv.as_mut()
                && csv_error.is_none()
                && let Err(e) = crate::sim::csv_row(f.writer(), &phases, s)
            {
                csv_error = Some(e);
            }
            if plot_out.is_some() {
                if seen.is_multiple_of(stride) {
                    kept.push(s.clone());
                    if kept.len() >= 4096 {
                        // halve: keep every other, sample half as often from now on
                        let mut i = 0;
                        kept.retain(|_| {
                            i += 1;
                            i % 2 == 1
                        });
                        stride *= 2;
                    }
                }
                seen += 1;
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
        trace.samples = kept;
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
