//! The batch report (`--json`, schema `taskframe/batch/2`): every case with
//! what it ran and what it gave. A report is a pure function of the plan and
//! the case results: merging the shards of a batch gives the report of the
//! single-machine run, field for field (only the measured `wall_time_s` of
//! each case differs between two executions).

use super::case::{Case, CaseError, Param, case_id};
use super::execute::{CaseResult, meets};
use super::shard::Shard;
use crate::model::document::{self, DocumentError, Versioned};
use crate::model::outcome::{ExitStatus, Expected};
use crate::model::text::fmt_num;
use serde::{Deserialize, Serialize};

pub const SCHEMA: &str = "taskframe/batch/2";

/// A report that cannot be read, or merged, or that lacks a case.
#[derive(Debug)]
pub enum ReportError {
    Read {
        path: String,
        error: std::io::Error,
    },
    /// Not a report of this schema.
    Document(DocumentError),
    /// No case, or several, has an id starting with this.
    NoCase {
        path: String,
        id: String,
        cases: usize,
    },
    Ambiguous {
        id: String,
        matches: Vec<String>,
    },
    /// Shards that cannot be merged into one report.
    Merge(String),
}

impl std::fmt::Display for ReportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReportError::Read { path, error } => write!(f, "{path}: {error}"),
            ReportError::Document(e) => e.fmt(f),
            ReportError::NoCase { path, id, cases } => {
                write!(f, "{path}: no case `{id}` among its {cases} cases")
            }
            ReportError::Ambiguous { id, matches } => write!(
                f,
                "`{id}` is the start of {} case ids ({}): give more digits",
                matches.len(),
                matches
                    .iter()
                    .take(5)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            ReportError::Merge(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for ReportError {}

impl Versioned for BatchReport {
    const SCHEMA: &'static str = SCHEMA;
    const WHAT: &'static str = "a batch report";
    fn schema(&self) -> &str {
        &self.schema
    }
}

impl ExitStatus for ReportError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// One case of a report: what ran and what it gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    pub id: String,
    pub group: String,
    pub entry: usize,
    pub file: String,
    pub task: String,
    pub params: Vec<Param>,
    /// The run's seed, and the entry's seed that is part of the id.
    pub seed: u64,
    pub entry_seed: u64,
    /// The run seed the manifest pinned (`run_seed:`), when it did: `seed`
    /// is then it, not derived from the master seed and the id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_seed: Option<u64>,
    pub expected: Expected,
    /// The export target whose law the case ran under (absent: taskframe's own).
    #[serde(default, rename = "as", skip_serializing_if = "Option::is_none")]
    pub law: Option<crate::export::Target>,
    /// Whether the outcome is the expected one.
    pub as_expected: bool,
    /// What the run gave (its fields inline in the JSON).
    #[serde(flatten)]
    pub result: CaseResult,
    /// The command that re-runs this case bit for bit.
    pub run_command: String,
}

impl CaseRecord {
    /// Check that the task file still is what the case ran (its id is a hash
    /// of the content), and give the file to replay.
    pub fn verify(&self, text: &str) -> Result<(), CaseError> {
        let ovs: Vec<(String, String)> = self
            .params
            .iter()
            .map(|p| (p.path.clone(), p.value.clone()))
            .collect();
        let id = case_id(text, &self.task, &ovs, self.entry_seed, self.law);
        if id == self.id {
            Ok(())
        } else {
            Err(CaseError::Changed {
                file: self.file.clone(),
                id: self.id.clone(),
                hashes_to: id,
            })
        }
    }

    pub fn new(c: &Case, r: CaseResult) -> CaseRecord {
        CaseRecord {
            id: c.id.clone(),
            group: c.group.clone(),
            entry: c.entry,
            file: c.file.path.clone(),
            task: c.task.clone(),
            params: c.params.clone(),
            seed: c.seed,
            entry_seed: c.entry_seed,
            run_seed: c.pinned_seed.then_some(c.seed),
            law: c.law,
            as_expected: meets(&c.expected, &r),
            expected: c.expected.clone(),
            result: r,
            run_command: c.run_command(),
        }
    }

    /// The case's name in JUnit and listings: the task and its swept values.
    pub fn name(&self) -> String {
        let swept: Vec<String> = self
            .params
            .iter()
            .filter(|p| p.swept)
            .map(|p| format!("{}={}", p.path, p.value))
            .collect();
        let task = match self.law {
            Some(t) => format!("{} as {}", self.task, t.name()),
            None => self.task.clone(),
        };
        if swept.is_empty() {
            format!("{task} [{}]", self.id)
        } else {
            format!("{task} {{{}}} [{}]", swept.join(", "), self.id)
        }
    }

    /// Why the case is not as expected (or what failed), in one line.
    pub fn why(&self) -> String {
        let failed: Vec<String> = self
            .result
            .expectations()
            .iter()
            .filter(|c| !c.passed)
            .map(|c| match (c.value, &c.unit, c.measured) {
                (Some(v), Some(u), _) => format!("`{}` measured {} {u}", c.text, fmt_num(v)),
                (_, _, Some(m)) => format!("`{}` measured {}", c.text, fmt_num(m)),
                _ => format!("`{}` (nothing measured)", c.text),
            })
            .collect();
        let mut s = format!("expected {}, got {}", self.expected, self.result.outcome);
        if self.result.ending() != Some(&crate::model::outcome::Ending::Done) {
            s.push_str(&format!(" ({})", self.result.ending_text()));
        }
        if !failed.is_empty() {
            s.push_str(&format!("; failed {}", failed.join(", ")));
        }
        s
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatchReport {
    pub schema: String,
    /// The manifest (or directory) the batch was expanded from.
    pub manifest: String,
    pub master_seed: u64,
    /// Every case id of the batch in order (all shards).
    pub plan: Vec<String>,
    /// The slice this report holds (`null`: the whole batch).
    pub shard: Option<Shard>,
    /// The simulated-time limit every case ran under \[s\] (`batch
    /// --max-time`; absent: each task's own, its timeouts + 1 s). Replay and
    /// the HTML report's traces run under it too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_time_s: Option<f64>,
    /// The directory the batch ran in (absolute): the cases' relative `file`
    /// paths are relative to it, so `run --replay` finds them from anywhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root: Option<String>,
    pub cases: Vec<CaseRecord>,
}

impl BatchReport {
    pub fn new(
        manifest: &str,
        master_seed: u64,
        plan: Vec<String>,
        shard: Option<Shard>,
        cases: Vec<CaseRecord>,
    ) -> BatchReport {
        BatchReport {
            schema: SCHEMA.into(),
            manifest: manifest.into(),
            master_seed,
            plan,
            shard,
            max_time_s: None,
            root: None,
            cases,
        }
    }

    /// Where a case's task file is: an absolute path as it is; a relative
    /// one under the batch's `root`, else from the current directory, else
    /// beside the report (a tree moved with its report). The first that
    /// exists; the `root` one (or the path as recorded) when none does, for
    /// the error to name.
    pub fn locate(&self, file: &str, report: &std::path::Path) -> std::path::PathBuf {
        use std::path::{Path, PathBuf};
        let p = Path::new(file);
        if p.is_absolute() {
            return p.to_path_buf();
        }
        let beside = report.parent().map(|d| d.join(p));
        let candidates: Vec<PathBuf> = self
            .root
            .iter()
            .map(|r| Path::new(r).join(p))
            .chain(std::iter::once(p.to_path_buf()))
            .chain(beside)
            .collect();
        candidates
            .iter()
            .find(|c| c.is_file())
            .cloned()
            .unwrap_or_else(|| candidates[0].clone())
    }

    pub fn all_as_expected(&self) -> bool {
        self.cases.iter().all(|c| c.as_expected)
    }

    pub fn from_json(text: &str, path: &str) -> Result<BatchReport, ReportError> {
        document::from_json(path, text.as_bytes()).map_err(ReportError::Document)
    }

    /// Read a report file.
    pub fn read(path: &std::path::Path) -> Result<BatchReport, ReportError> {
        let p = path.display().to_string();
        let text =
            crate::files::read_input_string(path, crate::files::Input::Given).map_err(|error| {
                ReportError::Read {
                    path: p.clone(),
                    error,
                }
            })?;
        BatchReport::from_json(&text, &p)
    }

    /// The case whose id starts with `id` (a unique prefix will do).
    pub fn find(&self, id: &str) -> Result<&CaseRecord, ReportError> {
        let found: Vec<&CaseRecord> = self
            .cases
            .iter()
            .filter(|c| !id.is_empty() && c.id.starts_with(id))
            .collect();
        match found.as_slice() {
            [c] => Ok(c),
            [] => Err(ReportError::NoCase {
                path: self.manifest.clone(),
                id: id.to_string(),
                cases: self.cases.len(),
            }),
            many => Err(ReportError::Ambiguous {
                id: id.to_string(),
                matches: many.iter().map(|c| c.id.clone()).collect(),
            }),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
}
