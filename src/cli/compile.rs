//! `taskframe compile FILE`: the artifact (JSON or YAML) to stdout or a file,
//! or with `--explain` a readable table; exit 1 when the task has errors
//! (the output is then left untouched).

use super::{ArtifactFormat, fail, write};
use crate::diagnostic::{self, Diagnostic};
use crate::driver;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub(super) fn compile(
    path: &Path,
    format: ArtifactFormat,
    output: Option<PathBuf>,
    task: Option<String>,
    explain: bool,
    color: bool,
) -> ExitCode {
    if let Some(out) = &output
        && let Err(e) = crate::files::refuse_inputs(&[("-o", out)], &[path])
    {
        return fail(&e);
    }
    let file = match driver::read(path) {
        Ok(f) => f,
        Err(e) => return fail(&e),
    };
    let mut stderr = std::io::stderr().lock();
    let mut render = |file: &crate::source::SourceFile, diags: &[Diagnostic]| {
        for d in diags {
            let _ = writeln!(stderr, "{}\n", diagnostic::render(file, d, color));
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
    let a = driver::analyse(&file);
    if a.has_errors() {
        render(&file, &a.diagnostics);
        return ExitCode::from(1);
    }
    let chosen = match driver::choose(&a, &file, task.as_deref()) {
        Ok(t) => t,
        Err(e) => return fail(&e),
    };
    let (artifact, bias) = driver::compile(chosen, &file);
    let mut diags = a.diagnostics;
    diags.extend(bias);
    diagnostic::sort(&mut diags);
    if render(&file, &diags) {
        return ExitCode::from(1);
    }
    let artifact = &artifact;
    let table = || {
        use crate::compile::Nominal;
        let text = match driver::nominal_frames(artifact) {
            Ok(v) => crate::compile::explain(artifact, Nominal::Ran(&v)),
            Err(e) => crate::compile::explain(artifact, Nominal::NotRun(&e.to_string())),
        };
        crate::model::text::escape_controls(&text).into_owned()
    };
    // with -o, --explain writes the artifact to the file and the table to stdout
    if explain && output.is_none() {
        print!("{}", table());
        return ExitCode::SUCCESS;
    }
    let text = {
        let text = match format {
            ArtifactFormat::Json => serde_json::to_string_pretty(artifact)
                .map(|s| s + "\n")
                .map_err(|e| e.to_string()),
            ArtifactFormat::Yaml => crate::yaml::to_string(artifact).map_err(|e| e.to_string()),
        };
        match text {
            Ok(t) => t,
            Err(e) => return fail(&super::Usage(format!("cannot write the artifact: {e}"))),
        }
    };
    if let Some(out) = &output {
        let named = driver::named_inputs(&file.path, artifact);
        if let Err(e) = crate::files::refuse_inputs(&[("-o", out)], &named) {
            return fail(&e);
        }
    }
    match output {
        Some(out) => match write(&out, text.as_bytes()) {
            Ok(()) => {
                if explain {
                    print!("{}", table());
                }
                ExitCode::SUCCESS
            }
            Err(e) => fail(&e),
        },
        None => {
            // JSON and YAML escape their strings; the table is the user's text
            print!("{}", crate::model::text::escape_controls(&text));
            ExitCode::SUCCESS
        }
    }
}
