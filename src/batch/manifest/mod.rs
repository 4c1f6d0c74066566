//! The batch manifest (YAML, through [`crate::yaml`]): what to run, with which
//! overrides and sweeps, and what outcome each case must have. Reading it
//! checks everything that can be checked before a case runs: files exist and
//! lint, every override path exists and its value has the unit the task
//! expects (by applying it and analysing the result, exactly as `run --set`
//! does), distributions are known and their bounds agree in dimension. Each
//! error carries the manifest position of the value that caused it.
//!
//! ```yaml
//! seed: 7                      # master seed (default 0)
//! cases:
//!   - task: peg_insertion.task # a file (relative to the manifest) or a directory of *.task
//!     name: peg_insertion      # which task of the file (default: all of them)
//!     label: peg sweep         # the group in reports (default: the task's name)
//!     seed: 0                  # part of the case id (default 0)
//!     set: { environment.hole.friction: 0.3 }
//!     sweep:
//!       random:
//!         samples: 200
//!         params:
//!           tool.peg.start[0]: { uniform: [-1.5 mm, 1.5 mm] }
//!           environment.hole.friction: { log_uniform: [0.1, 0.6] }
//!     expect: any              # pass (default) | fail | any | { fail: diverged | timeout | abort | protective_stop | expectation "TEXT" }
//! ```
//!
//! A `grid` sweep is `sweep: { grid: { PATH: [v1, v2, …], … } }`: the product
//! of the lists, in the order written.

mod entry;
mod error;
mod raw;

pub use error::{ManifestError, render};

use crate::driver;
use crate::model::outcome::{ExitStatus, Expected};
use crate::model::units::{self, Dim};
use crate::source::SourceFile;
use crate::yaml::{self, Located};
use raw::{RawManifest, Scalar};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The most cases one batch expands to (a sweep beyond it is a manifest error).
pub const MAX_CASES: usize = 1_000_000;

/// A value of a parameter: its text for the task, and its number in the
/// unit written (for plots).
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    pub text: String,
    pub number: f64,
    pub unit: String,
}

/// A sampling distribution; bounds in `unit` (the unit of the first bound).
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    Uniform { lo: f64, hi: f64 },
    Normal { mean: f64, sd: f64 },
    LogUniform { lo: f64, hi: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Sweep {
    None,
    /// Every combination, the first parameter varying slowest.
    Grid(Vec<(String, Vec<Value>)>),
    Random {
        samples: usize,
        params: Vec<(String, Dist, String)>,
    },
}

impl Sweep {
    /// How many points the sweep makes (saturating: a huge grid stays huge).
    pub fn point_count(&self) -> usize {
        match self {
            Sweep::None => 1,
            Sweep::Grid(params) => params
                .iter()
                .fold(1usize, |n, (_, v)| n.saturating_mul(v.len())),
            Sweep::Random { samples, .. } => *samples,
        }
    }
}

/// One entry of the manifest, resolved: the task files it names and what to do with them.
#[derive(Clone, Debug)]
pub struct Entry {
    pub index: usize,
    /// (file, task names to run) in path order.
    pub targets: Vec<(Arc<SourceFile>, Vec<String>)>,
    pub label: Option<String>,
    pub seed: u64,
    /// `run_seed:`: every case's run seed, pinned (else from the master
    /// seed and the case's id).
    pub run_seed: Option<u64>,
    pub set: Vec<(String, Value)>,
    pub sweep: Sweep,
    pub expected: Expected,
    /// `as: TARGET`: the entry's cases run under that export target's law.
    pub law: Option<crate::export::Target>,
}

#[derive(Clone, Debug)]
pub struct Manifest {
    /// The manifest's path, or the directory run without one.
    pub path: String,
    pub seed: u64,
    pub entries: Vec<Entry>,
}

/// Format a number so that it reads back exactly (Rust's shortest round-trip form).
pub fn number_text(x: f64, unit: &str) -> String {
    if unit.is_empty() {
        format!("{x}")
    } else {
        format!("{x} {unit}")
    }
}

pub(super) fn value_of(
    s: &Located<Scalar>,
    file: &SourceFile,
) -> Result<(Value, f64, Dim), ManifestError> {
    let text = s.value.text();
    let (number, unit, scale, dim) =
        units::quantity(&text).map_err(|e| {
            ManifestError::at(s.pos, file, "not a value").label(e.0).help(
            "write a number with an optional unit, as in the task: `0.4`, `1.5 mm`, `2e4 N/m`",
        )
        })?;
    Ok((Value { text, number, unit }, scale, dim))
}

/// Read and check a manifest. `path` is the manifest file.
pub fn load(path: &Path) -> Result<Manifest, (SourceFile, Vec<ManifestError>)> {
    let text = crate::files::read_input_string(path, crate::files::Input::Given).map_err(|e| {
        (
            SourceFile::new(path.display().to_string(), String::new()),
            vec![ManifestError {
                message: format!("cannot read {}: {e}", path.display()),
                span: None,
                label: None,
                help: None,
            }],
        )
    })?;
    let file = SourceFile::new(path.display().to_string(), text);
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    parse(&file, &base).map_err(|e| (file, e))
}

/// Parse and check manifest text; task paths are relative to `base`.
pub fn parse(file: &SourceFile, base: &Path) -> Result<Manifest, Vec<ManifestError>> {
    let raw: RawManifest = yaml::from_str(&file.text).map_err(|e| {
        vec![match e.pos {
            Some(p) => ManifestError::at(p, file, e.message)
                .help("a manifest is `cases:` with a list of entries; see docs/batches.md"),
            None => ManifestError {
                message: e.message,
                span: None,
                label: None,
                help: None,
            },
        }]
    })?;
    let mut errors = Vec::new();
    let mut entries = Vec::new();
    if raw.cases.value.is_empty() {
        errors.push(ManifestError::at(
            raw.cases.pos,
            file,
            "the manifest lists no cases",
        ));
    }
    for (index, e) in raw.cases.value.into_iter().enumerate() {
        match entry::entry(index, e, file, base) {
            Ok(en) => entries.push(en),
            Err(mut es) => errors.append(&mut es),
        }
    }
    // in the order of the text (an entry checks its parts in its own order)
    errors.sort_by_key(|e| e.span.map_or(0, |s| s.start));
    if errors.is_empty() {
        Ok(Manifest {
            path: file.path.clone(),
            seed: raw.seed.map_or(0, |s| s.value),
            entries,
        })
    } else {
        Err(errors)
    }
}

/// `a/b/../c` → `a/c`, `./a` → `a`: the path as reports show it (lexically,
/// without touching the file system; a leading `..` stays).
pub fn clean(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

/// Every `*.task` below `dir`, sorted: the walk `lint DIR` takes
/// ([`crate::files::collect`]), which follows no link to a directory and
/// reads no entry that is not a regular file.
pub fn task_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = crate::files::collect(&[dir.to_path_buf()])?.files;
    out.sort();
    Ok(out)
}

/// A task file a batch cannot run.
#[derive(Debug)]
pub enum TaskFileError {
    Read {
        path: String,
        error: std::io::Error,
    },
    /// Its first structural error, on one line.
    Structural(String),
    NoTask {
        path: String,
    },
}

impl std::fmt::Display for TaskFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TaskFileError::Read { path, error } => write!(f, "cannot read {path}: {error}"),
            TaskFileError::Structural(line) => f.write_str(line),
            TaskFileError::NoTask { path } => write!(f, "{path} declares no task"),
        }
    }
}

/// Why a directory cannot be run as a batch.
#[derive(Debug)]
pub enum DirectoryError {
    Walk { dir: String, error: std::io::Error },
    Empty { dir: String },
    TaskFile(TaskFileError),
}

impl std::fmt::Display for DirectoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DirectoryError::Walk { dir, error } => write!(f, "{dir}: {error}"),
            DirectoryError::Empty { dir } => write!(f, "{dir}: no *.task files below it"),
            DirectoryError::TaskFile(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for DirectoryError {}

impl ExitStatus for DirectoryError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// The manifest `taskframe batch DIR` runs: every task below DIR once,
/// expecting pass (or a single `.task` file's tasks).
pub fn of_directory(dir: &Path) -> Result<Manifest, DirectoryError> {
    let files = if dir.is_file() {
        vec![dir.to_path_buf()]
    } else {
        task_files(dir).map_err(|error| DirectoryError::Walk {
            dir: dir.display().to_string(),
            error,
        })?
    };
    if files.is_empty() {
        return Err(DirectoryError::Empty {
            dir: dir.display().to_string(),
        });
    }
    let mut targets = Vec::new();
    for f in files {
        let sf = read_task(&f).map_err(DirectoryError::TaskFile)?;
        let names = lint_names(&sf).map_err(DirectoryError::TaskFile)?;
        targets.push((Arc::new(sf), names));
    }
    Ok(Manifest {
        path: dir.display().to_string(),
        seed: 0,
        entries: vec![Entry {
            index: 0,
            targets,
            label: None,
            seed: 0,
            run_seed: None,
            set: Vec::new(),
            sweep: Sweep::None,
            expected: Expected::Pass,
            law: None,
        }],
    })
}

pub(super) fn read_task(p: &Path) -> Result<SourceFile, TaskFileError> {
    crate::files::read_input_string(p, crate::files::Input::Named)
        .map(|t| SourceFile::new(p.display().to_string(), t))
        .map_err(|error| TaskFileError::Read {
            path: p.display().to_string(),
            error,
        })
}

/// The tasks of a file, or the first structural error that keeps it from running.
pub(super) fn lint_names(f: &SourceFile) -> Result<Vec<String>, TaskFileError> {
    let a = driver::analyse(f);
    if let Some(d) = a.diagnostics.iter().find(|d| d.is_structural()) {
        return Err(TaskFileError::Structural(d.one_line(f)));
    }
    if a.tasks.is_empty() {
        return Err(TaskFileError::NoTask {
            path: f.path.clone(),
        });
    }
    Ok(a.tasks.iter().map(|t| t.name.clone()).collect())
}

#[cfg(test)]
mod tests {
    use super::clean;
    use std::path::Path;

    #[test]
    fn paths_are_cleaned_lexically() {
        assert_eq!(
            clean(Path::new("tasks/../tests/n.task")),
            Path::new("tests/n.task")
        );
        assert_eq!(
            clean(Path::new("./tasks/./a.task")),
            Path::new("tasks/a.task")
        );
        assert_eq!(clean(Path::new("../x/../y")), Path::new("../y"));
        assert_eq!(clean(Path::new("tasks/..")), Path::new("."));
        assert_eq!(clean(Path::new("/a/../b")), Path::new("/b"));
    }
}
