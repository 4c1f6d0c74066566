//! `taskframe lint PATH...`: every diagnostic of every file, rustc-style on
//! stderr or as one JSON array on stdout; exit 1 on any error.

use super::{LintFormat as Format, fail};
use crate::diagnostic::{self, Severity};
use crate::driver;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

pub(super) fn lint(
    paths: &[PathBuf],
    format: Format,
    deny_warnings: bool,
    color: bool,
    jobs: usize,
    confirm: Option<usize>,
) -> ExitCode {
    let crate::files::Collected { files, skipped } = match crate::files::collect(paths) {
        Ok(f) => f,
        Err(e) => return fail(&super::Usage(e.to_string())),
    };
    let mut json = Vec::new();
    let mut linted = Vec::new();
    let (mut errors, mut warnings) = (0usize, 0usize);
    let mut stderr = std::io::stderr().lock();
    for (path, why) in &skipped {
        let _ = writeln!(
            stderr,
            "note: {}: {why}",
            crate::model::text::escape_controls(&path.display().to_string())
        );
    }
    // linted in parallel, printed in the files' order: the output is the
    // same for every --jobs
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = if jobs == 0 { cores } else { jobs }.min(files.len().max(1));
    for result in driver::lint_files(&files, jobs) {
        let (file, mut diags) = match result {
            Ok(r) => r,
            Err(e) => return fail(&e),
        };
        // a warning that rests on a bound: searched for a counterexample
        if let Some(budget) = confirm {
            crate::falsify::confirm(&file, &mut diags, budget, jobs);
        }
        for d in &mut diags {
            if deny_warnings {
                d.severity = Severity::Error;
            }
            match d.severity {
                Severity::Error => errors += 1,
                Severity::Warning => warnings += 1,
            }
            match format {
                Format::Human => {
                    let _ = writeln!(stderr, "{}\n", diagnostic::render(&file, d, color));
                }
                Format::Json => json.push(diagnostic::to_json(&file, d)),
                Format::Github => println!("{}", crate::sarif::github(&file, d)),
                Format::Sarif => {}
            }
        }
        if format == Format::Sarif {
            linted.push((file, diags));
        }
    }
    match format {
        Format::Sarif => {
            let files: Vec<_> = linted.iter().map(|(f, d)| (f, d.as_slice())).collect();
            println!(
                "{}",
                serde_json::to_string_pretty(&crate::sarif::log(&files))
                    .unwrap_or_else(|_| "{}".into())
            );
        }
        Format::Github => {}
        Format::Json => println!(
            "{}",
            serde_json::to_string_pretty(&json).unwrap_or_else(|_| "[]".into())
        ),
        Format::Human => {
            let plural = |n: usize| if n == 1 { "" } else { "s" };
            let _ = writeln!(
                stderr,
                "{} file{} checked: {errors} error{}, {warnings} warning{}",
                files.len(),
                plural(files.len()),
                plural(errors),
                plural(warnings)
            );
        }
    }
    ExitCode::from(u8::from(errors > 0))
}
