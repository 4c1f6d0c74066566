//! The front door: the one path from a file to a verdict that the command
//! line, the batch runner, the benchmarks and the tests all take.
//!
//! ```text
//! read ─▶ SourceFile ─▶ lint | analyse ─▶ Analysis ─▶ choose ─▶ CheckedTask ─▶ compile ─▶ CompiledTask ─▶ simulate ─▶ Run
//!                          └──────────── prepare (overrides, analyse, choose, compile) ──────────────┘
//! ```
//!
//! [`prepare`] is what `run`, a batch case and a test need: the file with its
//! overrides applied, analysed, one task chosen and compiled, with every
//! diagnostic. A structural error stops it ([`PrepareError::Structural`]);
//! predictive ones (TF0503, TF0504, TF0506) do not: the artifact shows the
//! failure when simulated. [`simulate`] runs an artifact with the online
//! judge, handing each sample to a sink.

use crate::analysis::{self, Analysis};
use crate::diagnostic::{self, Diagnostic};
use crate::model::artifact::{CheckedTask, CompiledTask};
use crate::model::outcome::ExitStatus;
use crate::sim::verdict::{Judge, Verdict};
use crate::sim::{self, Options, Sample, SimError, Trace};
use crate::source::SourceFile;
use std::path::Path;

pub use crate::bias::Fixes;
pub(crate) use crate::overrides::current_text;
pub use crate::overrides::{Override, OverrideError};

/// A file that could not be read.
#[derive(Debug)]
pub struct ReadError {
    pub path: String,
    pub error: std::io::Error,
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.error)
    }
}

impl std::error::Error for ReadError {}

/// Read a task file. Bytes that are not UTF-8 are the parser's TF0001, not an
/// error here.
pub fn read(path: &Path) -> Result<SourceFile, ReadError> {
    let bytes =
        crate::files::read_input(path, crate::files::Input::Given).map_err(|error| ReadError {
            path: path.display().to_string(),
            error,
        })?;
    Ok(SourceFile::from_bytes(path.display().to_string(), &bytes))
}

/// Parse and analyse a file: every task that resolves, and every diagnostic.
pub fn analyse(file: &SourceFile) -> Analysis {
    let mut a = analysis::check(file);
    analysis::allow::filter(file, &mut a.diagnostics, false);
    a
}

/// [`analyse`] a file with overrides applied, from the AST they were spliced
/// into when there is one (the same analysis: see [`crate::syntax::splice`]).
pub(crate) fn analyse_applied(applied: &crate::overrides::Applied) -> Analysis {
    let Some(ast) = &applied.ast else {
        return analyse(&applied.file);
    };
    let mut a = analysis::check_parsed(&applied.file, ast, Vec::new());
    analysis::allow::filter(&applied.file, &mut a.diagnostics, false);
    a
}

/// Everything `taskframe lint` reports for a file: the analysis, then, for
/// each task it yields, its bias QPs' findings (TF0504, TF0505) and what its
/// run would cost (TF0901), sorted by position.
pub fn lint(file: &SourceFile) -> Analysis {
    let (ast, parse_errors) = crate::syntax::parse(file);
    lint_parsed(file, &ast, parse_errors)
}

/// [`lint`] of a file already parsed (its AST and the parser's diagnostics).
pub fn lint_parsed(
    file: &SourceFile,
    ast: &crate::syntax::ast::Ast,
    parse_errors: Vec<Diagnostic>,
) -> Analysis {
    let mut a = analysis::check_parsed(file, ast, parse_errors);
    for t in &a.tasks {
        // compiled, for the bias QPs' findings and the finite check of
        // everything derived (TF0701), and asked of the simulator what its
        // run would cost (TF0901)
        let (artifact, bias) = compile(t, file);
        a.diagnostics.extend(bias);
        // an artifact the simulator cannot start has its own diagnostics
        if let Ok(work) = sim::work(&artifact, &Options::default()) {
            a.diagnostics
                .extend(analysis::lints::run(&analysis::lints::RunCx {
                    task: t,
                    work: &work,
                    limit: sim::DEFAULT_MAX_STEPS,
                }));
        }
    }
    diagnostic::sort(&mut a.diagnostics);
    analysis::allow::filter(file, &mut a.diagnostics, true);
    a
}

/// Read and lint `paths` on `jobs` threads (rayon); the results in the
/// paths' order, so that what is printed from them does not depend on
/// `jobs`. Each file is linted exactly as [`lint`] lints it. A pool that
/// cannot start (no threads to be had) lints on this thread.
pub fn lint_files(
    paths: &[std::path::PathBuf],
    jobs: usize,
) -> Vec<Result<(SourceFile, Vec<Diagnostic>), ReadError>> {
    crate::parallel::map_in_order(paths, jobs, |p| {
        read(p).map(|f| {
            let d = lint(&f).diagnostics;
            (f, d)
        })
    })
}

/// Which task of a file to use.
#[derive(Clone, Debug, PartialEq)]
pub enum ChooseError {
    /// `--task NAME` names no task of the file.
    NoSuch { file: String, name: String },
    /// The file declares several tasks and none was named.
    Several { file: String, names: Vec<String> },
    /// The file yields no task (its errors say why).
    None { file: String },
}

impl std::fmt::Display for ChooseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ChooseError::NoSuch { file, name } => write!(f, "no task `{name}` in {file}"),
            ChooseError::Several { file, names } => write!(
                f,
                "{file} declares several tasks ({}): choose one with --task",
                names.join(", ")
            ),
            ChooseError::None { file } => write!(f, "{file} declares no task that analyses"),
        }
    }
}

impl std::error::Error for ChooseError {}

/// The task `name` of an analysis, or its only task.
pub fn choose<'a>(
    a: &'a Analysis,
    file: &SourceFile,
    name: Option<&str>,
) -> Result<&'a CheckedTask, ChooseError> {
    match (name, a.tasks.as_slice()) {
        (Some(n), tasks) => tasks
            .iter()
            .find(|t| t.name == n)
            .ok_or_else(|| ChooseError::NoSuch {
                file: file.path.clone(),
                name: n.to_string(),
            }),
        (None, [one]) => Ok(one),
        (None, []) => Err(ChooseError::None {
            file: file.path.clone(),
        }),
        (None, many) => Err(ChooseError::Several {
            file: file.path.clone(),
            names: many.iter().map(|t| t.name.clone()).collect(),
        }),
    }
}

/// Compile a checked task: the artifact, and the diagnostics of its bias QPs.
pub fn compile(task: &CheckedTask, file: &SourceFile) -> (CompiledTask, Vec<Diagnostic>) {
    compile_with(task, file, Fixes::Compute)
}

/// [`compile`], choosing how much of the bias QPs' findings is explained
/// ([`Fixes`]: with `Skip`, none, and no bias diagnostic; the artifact is the same).
pub fn compile_with(
    task: &CheckedTask,
    file: &SourceFile,
    fixes: Fixes,
) -> (CompiledTask, Vec<Diagnostic>) {
    crate::compile::compile(task, file, fixes)
}

/// A task ready to run.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The file as analysed, with the overrides applied.
    pub file: SourceFile,
    /// Every diagnostic (the file's analysis and the chosen task's bias QPs),
    /// sorted; errors among them are predictive.
    pub diagnostics: Vec<Diagnostic>,
    pub artifact: CompiledTask,
}

impl Prepared {
    /// Lint predicts that the task fails (a predictive error).
    pub fn predicts_failure(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Why a task could not be prepared.
#[derive(Debug)]
pub enum PrepareError {
    Override(OverrideError),
    /// The task has structural errors: it cannot be compiled.
    Structural {
        file: SourceFile,
        diagnostics: Vec<Diagnostic>,
    },
    Choose(ChooseError),
}

impl std::fmt::Display for PrepareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PrepareError::Override(e) => e.fmt(f),
            PrepareError::Structural { file, diagnostics } => {
                match diagnostics.iter().find(|d| d.is_structural()) {
                    Some(d) => f.write_str(&d.one_line(file)),
                    None => write!(f, "{}: the task has errors", file.path),
                }
            }
            PrepareError::Choose(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for PrepareError {}

/// Apply overrides to a file, analyse it, choose a task and compile it.
pub fn prepare(
    file: &SourceFile,
    task: Option<&str>,
    overrides: &[Override],
) -> Result<Prepared, PrepareError> {
    prepare_with(file, task, overrides, Fixes::Compute)
}

/// [`prepare`], choosing whether the diagnostics list a bias's fixes (a
/// batch prints none, and skips them).
pub fn prepare_with(
    file: &SourceFile,
    task: Option<&str>,
    overrides: &[Override],
    fixes: Fixes,
) -> Result<Prepared, PrepareError> {
    let applied = match crate::overrides::apply(file, task, overrides) {
        Ok(f) => f,
        // the file's own errors say more than "cannot apply --set"
        Err(OverrideError::NotParsed { .. }) => {
            return Err(PrepareError::Structural {
                diagnostics: analyse(file).diagnostics,
                file: file.clone(),
            });
        }
        Err(e) => return Err(PrepareError::Override(e)),
    };
    let a = analyse_applied(&applied);
    let file = applied.file;
    if a.diagnostics.iter().any(Diagnostic::is_structural) || a.tasks.is_empty() {
        return Err(PrepareError::Structural {
            diagnostics: a.diagnostics,
            file,
        });
    }
    let chosen = choose(&a, &file, task).map_err(PrepareError::Choose)?;
    let (artifact, bias) = compile_with(chosen, &file, fixes);
    // the analysis had no structural error, so one now is the compile's (a
    // derived value that is not finite): nothing to run
    let structural = bias.iter().any(Diagnostic::is_structural);
    let mut diagnostics = a.diagnostics;
    diagnostics.extend(bias);
    if structural {
        return Err(PrepareError::Structural { diagnostics, file });
    }
    diagnostic::sort(&mut diagnostics);
    analysis::allow::filter(&file, &mut diagnostics, false);
    Ok(Prepared {
        file,
        diagnostics,
        artifact,
    })
}

/// An export: the file as analysed, every diagnostic (the analysis, the bias
/// QPs and the export's own refusals and warnings, sorted) and the files,
/// none when any diagnostic is an error.
#[derive(Clone, Debug)]
pub struct Exported {
    pub file: SourceFile,
    pub diagnostics: Vec<Diagnostic>,
    pub files: Vec<crate::export::Output>,
    /// The files the task was made from besides itself ([`named_inputs`]).
    pub inputs: Vec<std::path::PathBuf>,
    /// The artifact the export was made from (none when analysis refused it).
    pub artifact: Option<CompiledTask>,
    /// Each phase's head in the task, the artifact's order (empty when
    /// analysis refused it).
    pub phase_spans: Vec<crate::source::Span>,
}

impl Exported {
    pub fn refused(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Apply overrides, analyse, choose, compile and export a task. A task with
/// any error (predictive ones too, as `compile` refuses them) is not
/// exported: what reaches a robot is what lint passes.
pub fn export(
    file: &SourceFile,
    task: Option<&str>,
    overrides: &[Override],
    target: crate::export::Target,
    opts: &crate::export::Options,
) -> Result<Exported, PrepareError> {
    let applied = match crate::overrides::apply(file, task, overrides) {
        Ok(f) => f,
        Err(OverrideError::NotParsed { .. }) => {
            return Ok(Exported {
                diagnostics: analyse(file).diagnostics,
                file: file.clone(),
                files: Vec::new(),
                inputs: Vec::new(),
                artifact: None,
                phase_spans: Vec::new(),
            });
        }
        Err(e) => return Err(PrepareError::Override(e)),
    };
    let a = analyse_applied(&applied);
    let file = applied.file;
    if a.has_errors() {
        return Ok(Exported {
            diagnostics: a.diagnostics,
            file,
            files: Vec::new(),
            inputs: Vec::new(),
            artifact: None,
            phase_spans: Vec::new(),
        });
    }
    let chosen = choose(&a, &file, task).map_err(PrepareError::Choose)?;
    let (artifact, bias) = compile(chosen, &file);
    let inputs = named_inputs(&file.path, &artifact);
    let mut diagnostics = a.diagnostics.clone();
    diagnostics.extend(bias);
    let (mut files, mut phase_spans) = (Vec::new(), Vec::new());
    if !diagnostics.iter().any(Diagnostic::is_error) {
        let ex = crate::export::export(&file, chosen, &artifact, target, opts);
        diagnostics.extend(ex.diagnostics);
        files = ex.files;
        phase_spans = ex.phase_spans;
    }
    diagnostic::sort(&mut diagnostics);
    analysis::allow::filter(&file, &mut diagnostics, false);
    if diagnostics.iter().any(Diagnostic::is_error) {
        files.clear();
    }
    Ok(Exported {
        file,
        diagnostics,
        files,
        inputs,
        artifact: Some(artifact),
        phase_spans,
    })
}

/// What an export runs (`run --as TARGET`): the artifact at the target's
/// servo rate and the program read back from the export's files
/// ([`crate::export::readback`]).
pub fn target_program(
    exported: &Exported,
    target: crate::export::Target,
) -> Result<
    (CompiledTask, crate::model::target::TargetProgram),
    crate::export::readback::ReadbackError,
> {
    let Some(artifact) = &exported.artifact else {
        return Err(crate::export::readback::ReadbackError(
            "the task did not compile".into(),
        ));
    };
    let program = crate::export::readback::read(target, &exported.files, artifact)?;
    Ok((sim::target_artifact(artifact, &program), program))
}

/// Why a task cannot run under an export target's law: it does not
/// prepare, its export is refused (the first error's code and message), or
/// its files do not read back into a program.
#[derive(Debug)]
pub enum TargetError {
    Prepare(PrepareError),
    Refused {
        target: crate::export::Target,
        code: &'static str,
        message: String,
    },
    Readback(crate::export::readback::ReadbackError),
}

impl std::fmt::Display for TargetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TargetError::Prepare(e) => e.fmt(f),
            TargetError::Refused {
                target,
                code,
                message,
            } => write!(
                f,
                "the export to {} is refused: error[{code}]: {message}",
                target.name()
            ),
            TargetError::Readback(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for TargetError {}

/// Export a task to `target` and read the files back as the program the
/// target runs: [`export`] then [`target_program`], what a batch case with
/// `as:` runs.
pub fn prepare_target(
    file: &SourceFile,
    task: Option<&str>,
    overrides: &[Override],
    target: crate::export::Target,
) -> Result<(CompiledTask, crate::model::target::TargetProgram), TargetError> {
    let ex = export(
        file,
        task,
        overrides,
        target,
        &crate::export::Options::default(),
    )
    .map_err(TargetError::Prepare)?;
    if let Some(d) = ex.diagnostics.iter().find(|d| d.is_error()) {
        return Err(TargetError::Refused {
            target,
            code: d.code.0,
            message: d.message.clone(),
        });
    }
    target_program(&ex, target).map_err(TargetError::Readback)
}

/// Simulate an export target's program (`run --as`), judging it online:
/// `artifact` is [`target_program`]'s.
pub fn simulate_target(
    artifact: &CompiledTask,
    program: &crate::model::target::TargetProgram,
    opts: &Options,
    sink: &mut dyn FnMut(&Sample),
) -> Result<Run, SimError> {
    judged(artifact, sink, |sink| {
        sim::run_target_with(artifact, program, opts, sink)
    })
}

/// A run judged online against `artifact`'s expectations: `run` is handed
/// the sink that judges each sample and passes it on to `sink`.
fn judged(
    artifact: &CompiledTask,
    sink: &mut dyn FnMut(&Sample),
    run: impl FnOnce(&mut dyn FnMut(&Sample)) -> Result<Trace, SimError>,
) -> Result<Run, SimError> {
    let mut judge = Judge::new(&artifact.expectations);
    let trace = run(&mut |s| {
        judge.push(s);
        sink(s);
    })?;
    Ok(Run {
        verdict: judge.finish(&trace),
        trace,
    })
}

/// The files a task compiled from `task_path` was made from besides the
/// task itself: a `plant urdf` description, found as analysis found it
/// (relative to the task's folder). An output over one of them is refused
/// as over the task ([`crate::files::refuse_inputs`]).
pub fn named_inputs(task_path: &str, artifact: &CompiledTask) -> Vec<std::path::PathBuf> {
    match &artifact.plant.spec {
        crate::model::spec::PlantSpec::Urdf(u) => {
            let dir = Path::new(task_path).parent().unwrap_or(Path::new(""));
            vec![dir.join(&u.file)]
        }
        _ => Vec::new(),
    }
}

/// A compiled artifact that did not read.
pub type ArtifactError = crate::model::document::DocumentError;

/// Whether a file's bytes are a JSON artifact rather than task text.
pub fn is_artifact(path: &Path, bytes: &[u8]) -> bool {
    path.extension().is_some_and(|e| e == "json")
        || bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{')
}

/// Read a compiled artifact (JSON).
pub fn load_artifact(path: &str, bytes: &[u8]) -> Result<CompiledTask, ArtifactError> {
    crate::model::document::from_json(path, bytes)
}

/// A finished run: how it went (the trace without its samples, which went to
/// the sink) and the verdict on it.
#[derive(Clone, Debug)]
pub struct Run {
    pub trace: Trace,
    pub verdict: Verdict,
}

/// The frames a nominal run (seed 0, no samples kept) finds at each phase
/// visit, for `compile --explain`: where a frame that turns with the tool
/// or a part points is known only by running.
pub(crate) fn nominal_frames(
    artifact: &CompiledTask,
) -> Result<Vec<crate::compile::FrameVisit>, SimError> {
    let run = simulate(artifact, &Options::default(), &mut |_| {})?;
    let t = &run.trace;
    Ok(t.entries
        .iter()
        .zip(&t.frames)
        .enumerate()
        .map(|(i, ((phase, t_enter), v))| crate::compile::FrameVisit {
            phase: *phase,
            t_enter: *t_enter,
            t_exit: t.entries.get(i + 1).map_or(t.sim_time, |e| e.1),
            entry: v.entry,
            exit: v.exit,
        })
        .collect())
}

/// Simulate an artifact, judging it online and handing each sample to `sink`.
pub fn simulate(
    artifact: &CompiledTask,
    opts: &Options,
    sink: &mut dyn FnMut(&Sample),
) -> Result<Run, SimError> {
    judged(artifact, sink, |sink| sim::run_with(artifact, opts, sink))
}

macro_rules! usage_or_input_error {
    ($($t:ty),*) => {
        $(impl ExitStatus for $t {
            /// An error of use or input: exit status 2.
            fn exit_code(&self) -> u8 {
                2
            }
        })*
    };
}

usage_or_input_error!(
    ReadError,
    ChooseError,
    PrepareError,
    ArtifactError,
    OverrideError,
    ExportError,
    crate::files::OutputError
);

/// Why `export`'s verification could not judge an export.
#[derive(Debug)]
pub enum VerifyError {
    Readback(crate::export::readback::ReadbackError),
    Sim(SimError),
}

impl std::fmt::Display for VerifyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VerifyError::Readback(e) => e.fmt(f),
            VerifyError::Sim(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for VerifyError {}

/// `export`'s verification: the task's `expect` block under the target's own law
/// ([`target_program`]) at each case of [`crate::export::verify::cases`],
/// in order, stopping at the first that does not pass. The verdicts of the
/// cases run, with the case.
pub fn verify_export(
    exported: &Exported,
    target: crate::export::Target,
    opts: &Options,
) -> Result<Vec<(crate::export::verify::Case, Verdict)>, VerifyError> {
    let (artifact, program) = target_program(exported, target).map_err(VerifyError::Readback)?;
    let mut out = Vec::new();
    for case in crate::export::verify::cases(&artifact) {
        let a = crate::export::verify::case_artifact(&artifact, &case);
        let run = simulate_target(&a, &program, opts, &mut |_| {}).map_err(VerifyError::Sim)?;
        let passed = run.verdict.outcome == crate::model::outcome::Outcome::Pass;
        out.push((case, run.verdict));
        if !passed {
            break;
        }
    }
    Ok(out)
}

/// What `taskframe export` does unless `--no-verify`: export, then (for a
/// target whose law the simulator runs, [`crate::export::Target::SIMULATED`])
/// run the task under that law at each [`crate::export::verify::cases`]
/// case ([`verify_export`]). The first case that fails becomes a TF1006
/// error ([`crate::export::verify::failure`]) and the files are dropped:
/// nothing is written. The cases run are returned with their verdicts
/// (none for a refused export or an unsimulated target).
pub fn export_verified(
    file: &SourceFile,
    task: Option<&str>,
    overrides: &[Override],
    target: crate::export::Target,
    opts: &crate::export::Options,
    sim_opts: &Options,
) -> Result<(Exported, Vec<(crate::export::verify::Case, Verdict)>), ExportError> {
    let mut ex = export(file, task, overrides, target, opts).map_err(ExportError::Prepare)?;
    if ex.refused() || !crate::export::Target::SIMULATED.contains(&target) {
        return Ok((ex, Vec::new()));
    }
    let cases = verify_export(&ex, target, sim_opts).map_err(ExportError::Verify)?;
    if let Some((case, v)) = cases
        .last()
        .filter(|(_, v)| v.outcome != crate::model::outcome::Outcome::Pass)
        && let Some(art) = &ex.artifact
    {
        ex.diagnostics.push(crate::export::verify::failure(
            art,
            target,
            case,
            v,
            &file.path,
            &crate::export::verify::Replay {
                task: task.map(str::to_string),
                overrides: overrides.iter().map(ToString::to_string).collect(),
            },
            &ex.phase_spans,
        ));
        ex.files.clear();
    }
    Ok((ex, cases))
}

/// Why [`export_verified`] could not decide: the task did not prepare, or
/// its export could not be run.
#[derive(Debug)]
pub enum ExportError {
    Prepare(PrepareError),
    Verify(VerifyError),
}

impl std::fmt::Display for ExportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExportError::Prepare(e) => e.fmt(f),
            ExportError::Verify(e) => write!(
                f,
                "verifying the export: {e} (nothing was written; `--no-verify` writes it unverified)"
            ),
        }
    }
}

impl std::error::Error for ExportError {}
