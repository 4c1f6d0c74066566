//! The command line: argument parsing, rendering and exit codes only, one
//! file per command. The only module that prints (Architecture Invariant);
//! everything it does goes through [`crate::driver`] and [`crate::batch`].

mod batch;
mod compile;
mod explain;
mod export;
mod falsify;
mod lint;
mod progress;
mod run;

use crate::model::outcome::ExitStatus;
use clap::{Parser, Subcommand, ValueEnum};
use std::io::IsTerminal;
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
enum Format {
    Human,
    Json,
}

/// How `lint` reports: rustc-style text, a JSON array, SARIF 2.1.0 (GitHub
/// code scanning) or GitHub workflow annotations.
#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum LintFormat {
    Human,
    Json,
    Sarif,
    Github,
}

#[derive(Clone, Copy, ValueEnum)]
enum ArtifactFormat {
    Json,
    Yaml,
}

#[derive(Clone, Copy, ValueEnum)]
enum ExportTarget {
    Urscript,
    #[value(name = "ros2-admittance")]
    Ros2Admittance,
    #[value(name = "cartesian-controllers")]
    CartesianControllers,
    Rapid,
}

impl ExportTarget {
    fn target(self) -> crate::export::Target {
        use crate::export::Target;
        match self {
            ExportTarget::Urscript => Target::Urscript,
            ExportTarget::Ros2Admittance => Target::Ros2Admittance,
            ExportTarget::CartesianControllers => Target::CartesianControllers,
            ExportTarget::Rapid => Target::Rapid,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum CouplingArg {
    Refuse,
    Feedforward,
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

impl Color {
    /// Whether to colour what goes to stderr.
    fn enabled(self) -> bool {
        match self {
            Color::Always => true,
            Color::Never => false,
            Color::Auto => {
                std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
            }
        }
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Check task files (and directories of `*.task`) for errors and warnings.
    Lint {
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// `sarif`: SARIF 2.1.0 on stdout, for GitHub code scanning; `github`:
        /// workflow commands on stdout, which annotate the lines in a pull request.
        #[arg(long, value_enum, default_value = "human")]
        format: LintFormat,
        /// `--deny warnings` makes warnings fail the lint.
        #[arg(long, value_enum)]
        deny: Vec<Deny>,
        #[arg(long, value_enum, default_value = "auto")]
        color: Color,
        /// Files linted at once (0: one per core); the output is the same for any number.
        #[arg(long, short, default_value_t = 0)]
        jobs: usize,
        /// Decide each warning that rests on a sufficient-only bound (TF0504 from (7-43)) by
        /// searching the declared range for a failing run (`falsify`, N simulations): an error
        /// with the counterexample, or a warning that says what the search found (`--confirm=N`;
        /// default 40).
        #[arg(long, value_name = "N", num_args = 0..=1, require_equals = true, default_missing_value = "40")]
        confirm: Option<usize>,
    },
    /// Compile a task into the runtime's artifact (schema taskframe/compiled/3).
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
    /// Print a shell completion script: `taskframe completions bash > /etc/bash_completion.d/taskframe`.
    Completions {
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff): `taskframe man > taskframe.1`.
    Man,
    /// Run the language server on stdin/stdout, for an editor (diagnostics,
    /// hover, completion, go to definition, rename, quick fixes, highlighting).
    Lsp,
    /// Export a lint-clean task to a robot controller: a URScript program, ros2
    /// admittance_controller or FZI cartesian_controllers parameters with a
    /// phase sequence, or an ABB RAPID module.
    Export {
        file: PathBuf,
        #[arg(long, value_enum)]
        target: ExportTarget,
        /// Write here (atomically): the file, or for the ROS targets a
        /// directory of files; without it, to stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The task to export when the file declares several.
        #[arg(long)]
        task: Option<String>,
        /// Override a parameter by its path, with the file's units.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<crate::driver::Override>,
        /// A task coordinate that couples axes (the screw's thread): refuse
        /// it, or export it with the coupled speed fed forward (a warning).
        #[arg(long, value_enum, default_value = "refuse")]
        coupling: CouplingArg,
        /// Before writing, simulate the target's own law with the exported
        /// parameters (`run --as`) at the nominal stiffness and both ends of
        /// the declared range; write nothing unless the `expect` block passes
        /// (TF1006). The default for urscript, ros2-admittance and
        /// cartesian-controllers; given, an error for a target whose law is
        /// not simulated (rapid).
        #[arg(long, conflicts_with = "no_verify")]
        verify: bool,
        /// Write the export without running it under the target's law (a
        /// warning says it is unverified).
        #[arg(long)]
        no_verify: bool,
        #[arg(long, value_enum, default_value = "auto")]
        color: Color,
    },
    /// Simulate a task (a `.task` file or a compiled artifact) and judge it against its `expect` block.
    Run(run::RunArgs),
    /// Search a task's declared uncertainty (and `--vary` ranges) for the run that fails:
    /// the worst case, a minimal counterexample and the command that replays it.
    Falsify(falsify::FalsifyArgs),
    /// Run a batch: a manifest of tasks, overrides and sweeps (or every `*.task`
    /// below a directory, expecting pass), in parallel, with reports.
    Batch(batch::BatchArgs),
    /// Merge shard reports (`--json` of `batch --shard K/N`) into the report of one run.
    Merge {
        #[arg(required = true, value_name = "SHARD.json")]
        shards: Vec<PathBuf>,
        /// Cases of each shard re-run from their task files and compared with
        /// what the shard records (drawn at random; 0: none).
        #[arg(long, value_name = "N", default_value_t = crate::batch::VERIFY_PER_SHARD)]
        verify: usize,
        #[command(flatten)]
        out: batch::ReportArgs,
    },
}

pub fn main() -> ExitCode {
    restore_sigpipe();
    clean_up_on_interrupt();
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Lint {
            paths,
            format,
            deny,
            color,
            jobs,
            confirm,
        } => lint::lint(
            &paths,
            format,
            deny.contains(&Deny::Warnings),
            color.enabled(),
            jobs.min(512),
            confirm,
        ),
        Cmd::Compile {
            file,
            format,
            output,
            task,
            explain,
            color,
        } => compile::compile(&file, format, output, task, explain, color.enabled()),
        Cmd::Explain { code } => explain::explain(code),
        Cmd::Completions { shell } => {
            use clap::CommandFactory;
            let mut cmd = Cli::command();
            clap_complete::generate(shell, &mut cmd, "taskframe", &mut std::io::stdout());
            ExitCode::SUCCESS
        }
        Cmd::Lsp => match crate::lsp::run_stdio() {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(&e),
        },
        Cmd::Man => {
            use clap::CommandFactory;
            let mut out = Vec::new();
            match clap_mangen::Man::new(Cli::command()).render(&mut out) {
                Ok(()) => {
                    use std::io::Write;
                    let _ = std::io::stdout().write_all(&out);
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&Usage(format!("cannot render the man page: {e}"))),
            }
        }
        Cmd::Export {
            file,
            target,
            output,
            task,
            set,
            coupling,
            verify,
            no_verify,
            color,
        } => export::export(export::ExportArgs {
            verify: match (verify, no_verify) {
                (_, true) => export::Verify::Skipped,
                (true, false) => export::Verify::Asked,
                (false, false) => export::Verify::Default,
            },
            file,
            target: target.target(),
            output,
            task,
            set,
            coupling: match coupling {
                CouplingArg::Refuse => crate::export::Coupling::Refuse,
                CouplingArg::Feedforward => crate::export::Coupling::Feedforward,
            },
            color: color.enabled(),
        }),
        Cmd::Run(args) => run::run(args),
        Cmd::Merge {
            shards,
            verify,
            out,
        } => batch::merge(&shards, verify, &out),
        Cmd::Batch(args) => batch::batch(&args),
        Cmd::Falsify(args) => falsify::falsify(args),
    }
}

/// Print an error and give its exit status.
fn fail(e: &(impl std::fmt::Display + ExitStatus)) -> ExitCode {
    // paths and names in the message are the user's: no control characters
    // reach the terminal
    eprintln!(
        "error: {}",
        crate::model::text::escape_controls(&e.to_string())
    );
    ExitCode::from(e.exit_code())
}

/// A count of plant steps: an integer, written plainly or as `1e9`.
fn steps(s: &str) -> Result<u64, NotSteps> {
    if let Ok(n) = s.parse::<u64>() {
        return Ok(n);
    }
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x <= u64::MAX as f64 => {
            Ok(x as u64)
        }
        _ => Err(NotSteps(s.to_string())),
    }
}

/// `--max-steps` given something that is not a whole number.
#[derive(Debug)]
struct NotSteps(String);

impl std::fmt::Display for NotSteps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}` is not a whole number of steps (write 100000000 or 1e8)",
            self.0
        )
    }
}

impl std::error::Error for NotSteps {}

/// An error of use the command line finds itself (exit status 2).
#[derive(Debug)]
struct Usage(String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl ExitStatus for Usage {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// An output that could not be written (exit status 2).
#[derive(Debug)]
struct WriteError {
    path: PathBuf,
    error: String,
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.error)
    }
}

impl ExitStatus for WriteError {
    fn exit_code(&self) -> u8 {
        2
    }
}

impl WriteError {
    fn new(path: &std::path::Path, error: impl std::fmt::Display) -> WriteError {
        WriteError {
            path: path.to_path_buf(),
            error: error.to_string(),
        }
    }
}

/// Write an output atomically.
fn write(path: &std::path::Path, contents: &[u8]) -> Result<(), WriteError> {
    crate::files::write_atomic(path, contents).map_err(|e| WriteError::new(path, e))
}

/// Write several files as one set ([`crate::files::commit_all`]): all of
/// them replaced, or (on an error before the renames) none.
fn write_set(files: &[(&std::path::Path, &[u8])]) -> Result<(), WriteError> {
    let mut open = Vec::with_capacity(files.len());
    for &(path, contents) in files {
        let mut f = crate::files::AtomicFile::create(path).map_err(|e| WriteError::new(path, e))?;
        f.writer()
            .write_all(contents)
            .map_err(|e| WriteError::new(path, e))?;
        open.push(f);
    }
    let where_ = files.first().map_or(std::path::Path::new("."), |f| f.0);
    crate::files::commit_all(open).map_err(|e| WriteError::new(where_, e))
}

/// On SIGINT (Ctrl-C) and SIGTERM (a scheduler's cancel, `kill`), remove
/// the temporary files of unfinished writes, then die of the signal as the
/// default action would (status 128 + 2 or 128 + 15 in a shell): the
/// targets are untouched and no `.name.XXXXXX.tmp` stays beside them. The
/// handler runs on signal-hook's own thread, not in the signal context.
fn clean_up_on_interrupt() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
            // without the handler an interrupt still ends the process; only
            // the clean-up is lost
            return;
        };
        std::thread::spawn(move || {
            if let Some(sig) = signals.forever().next() {
                // held until the process dies: no write starts or publishes after it
                let _held = crate::files::remove_temporaries();
                let _ = signal_hook::low_level::emulate_default_handler(sig);
                std::process::exit(128 + sig);
            }
        });
    }
}

/// Rust ignores SIGPIPE, so a write to a pipe whose reader has gone
/// (`taskframe lint --format json | head`) fails and `print!` panics. A
/// command-line tool should end quietly instead, as cat and grep do: the
/// default action terminates the process (status 128 + 13 in a shell).
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to SIG_DFL at start-up, before
    // any thread is spawned, has no memory effects
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
