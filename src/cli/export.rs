//! `taskframe export FILE --target T`: the controller's program or
//! parameters from a lint-clean task. Refusals and warnings are rendered as
//! lint renders them; exit 1 when the export is refused (nothing is written),
//! 2 on a usage or input error.

use super::{fail, write};
use crate::diagnostic;
use crate::driver::{self, Override, PrepareError};
use crate::export::{Coupling, Options, Target};
use crate::model::text::escape_controls as escape;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub(super) struct ExportArgs {
    pub(super) file: PathBuf,
    pub(super) target: Target,
    pub(super) output: Option<PathBuf>,
    pub(super) task: Option<String>,
    pub(super) set: Vec<Override>,
    pub(super) coupling: Coupling,
    pub(super) verify: Verify,
    pub(super) color: bool,
}

/// Whether `export` runs the task under the target's law first: by
/// default where the law is simulated; `--verify` asks for it (an error
/// where it is not); `--no-verify` skips it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Verify {
    Default,
    Asked,
    Skipped,
}

pub(super) fn export(a: ExportArgs) -> ExitCode {
    // -o over the task file (a folder holding it is refused by write_dir:
    // it holds a file taskframe did not export)
    if let Some(out) = &a.output
        && let Err(e) = crate::files::refuse_inputs(&[("-o", out)], &[a.file.as_path()])
    {
        return fail(&e);
    }
    let file = match driver::read(&a.file) {
        Ok(f) => f,
        Err(e) => return fail(&e),
    };
    let opts = Options {
        coupling: a.coupling,
    };
    let simulated = Target::SIMULATED.contains(&a.target);
    if a.verify == Verify::Asked && !simulated {
        return fail(&super::Usage(format!(
            "--verify: {}'s law is not simulated (docs/targets.md); export without it",
            a.target.name()
        )));
    }
    let sim_opts = crate::sim::Options {
        deadline: crate::sim::deadline_after(
            std::time::Instant::now(),
            crate::sim::DEFAULT_WALL_LIMIT,
        ),
        ..crate::sim::Options::default()
    };
    let made = if a.verify == Verify::Skipped {
        driver::export(&file, a.task.as_deref(), &a.set, a.target, &opts)
            .map(|ex| (ex, Vec::new()))
            .map_err(driver::ExportError::Prepare)
    } else {
        driver::export_verified(&file, a.task.as_deref(), &a.set, a.target, &opts, &sim_opts)
    };
    let (ex, cases) = match made {
        Ok(made) => made,
        Err(driver::ExportError::Prepare(PrepareError::Override(e))) => {
            return fail(&super::Usage(format!("--set: {e}")));
        }
        Err(driver::ExportError::Prepare(e)) => return fail(&e),
        Err(e @ driver::ExportError::Verify(_)) => return fail(&e),
    };
    // and over its robot description
    if let Some(out) = &a.output
        && let Err(e) = crate::files::refuse_inputs(&[("-o", out)], &ex.inputs)
    {
        return fail(&e);
    }
    let mut stderr = std::io::stderr().lock();
    for d in &ex.diagnostics {
        let _ = writeln!(stderr, "{}\n", diagnostic::render(&ex.file, d, a.color));
    }
    if ex.refused() {
        let n = ex.diagnostics.iter().filter(|d| d.is_error()).count();
        let _ = writeln!(
            stderr,
            "error: could not export `{}` to {} ({n} error{})",
            escape(&a.file.display().to_string()),
            a.target.name(),
            if n == 1 { "" } else { "s" }
        );
        return ExitCode::from(1);
    }
    if !cases.is_empty() {
        let labels: Vec<&str> = cases.iter().map(|(c, _)| c.label.as_str()).collect();
        let _ = writeln!(
            stderr,
            "verified under {}'s own law: the expect block passes ({})",
            a.target.name(),
            labels.join("; ")
        );
    } else if a.verify == Verify::Skipped {
        let _ = writeln!(
            stderr,
            "warning: not verified (--no-verify): the task was not run under {}'s own law",
            a.target.name()
        );
    } else if !simulated {
        let _ = writeln!(
            stderr,
            "note: not verified: {}'s law is not simulated (docs/targets.md)",
            a.target.name()
        );
    }
    match &a.output {
        None => {
            let mut out = std::io::stdout().lock();
            let many = ex.files.len() > 1;
            for f in &ex.files {
                if many {
                    let _ = writeln!(out, "# ==> {} <==", f.name);
                }
                let _ = out.write_all(f.text.as_bytes());
            }
            ExitCode::SUCCESS
        }
        Some(out) if a.target.is_multi_file() => write_dir(out, &ex.files),
        Some(out) => match ex.files.first() {
            Some(f) => match write(out, f.text.as_bytes()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => fail(&e),
            },
            None => ExitCode::SUCCESS,
        },
    }
}

/// The files of a multi-file export into a directory, as one set
/// ([`crate::files::replace_dir`]): created, or an earlier export replaced.
fn write_dir(dir: &Path, files: &[crate::export::Output]) -> ExitCode {
    if dir.exists() && !dir.is_dir() {
        return fail(&super::Usage(format!(
            "{}: `--target` writes several files: -o names a directory, and this is a file",
            dir.display()
        )));
    }
    let set: Vec<(&str, &[u8])> = files
        .iter()
        .map(|f| (f.name.as_str(), f.text.as_bytes()))
        .collect();
    match crate::files::replace_dir(dir, &set) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&super::WriteError::new(dir, e)),
    }
}
