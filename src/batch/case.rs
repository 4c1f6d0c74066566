//! A case: one run of a batch, with its content-hashed id, its run seed, its
//! overrides and what it must show.

use super::report::CaseRecord;
use crate::driver::{Override, OverrideError};
use crate::model::outcome::{ExitStatus, Expected};
use crate::source::SourceFile;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A parameter of a case: the override path, its value as the task reads it,
/// and the number in the written unit (for plots).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub path: String,
    pub value: String,
    pub number: f64,
    pub unit: String,
    /// Whether a sweep chose it (else a fixed `set`).
    pub swept: bool,
}

/// One run to make.
#[derive(Clone, Debug)]
pub struct Case {
    pub id: String,
    /// The entry of the manifest it comes from, and the report group.
    pub entry: usize,
    pub group: String,
    pub file: Arc<SourceFile>,
    pub task: String,
    pub params: Vec<Param>,
    /// The parameters as `run --set` overrides (parsed once, when the case is made).
    pub overrides: Vec<Override>,
    /// The run's seed, from the master seed and the id (or pinned: `pinned_seed`).
    pub seed: u64,
    /// Whether `seed` was pinned by the manifest's `run_seed:` (a
    /// counterexample `falsify` found, on its noise) rather than derived.
    pub pinned_seed: bool,
    /// The entry's `seed` (part of the id).
    pub entry_seed: u64,
    pub expected: Expected,
    /// The export target whose law the case runs under (`as:` in the
    /// manifest, `batch --as`; part of the id), or taskframe's own.
    pub law: Option<crate::export::Target>,
}

/// Why a case cannot be made or replayed.
#[derive(Debug)]
pub enum CaseError {
    /// A parameter that is not an override (the manifest checks prevent it;
    /// a hand-edited report does not).
    Override(OverrideError),
    /// The task file a record names cannot be read.
    Read { file: String, error: std::io::Error },
    /// The task file changed since the case ran: its content hashes to another id.
    Changed {
        file: String,
        id: String,
        hashes_to: String,
    },
}

impl std::fmt::Display for CaseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CaseError::Override(e) => write!(f, "a case parameter is not an override: {e}"),
            CaseError::Read { file, error } => write!(f, "cannot read {file}: {error}"),
            CaseError::Changed {
                file,
                id,
                hashes_to,
            } => write!(
                f,
                "{file} changed since the report was written (the case hashes to {hashes_to}, not {id}): the replay would not be the same run"
            ),
        }
    }
}

impl std::error::Error for CaseError {}

impl ExitStatus for CaseError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// The `run --set` overrides of some parameters.
pub(crate) fn overrides_of(params: &[Param]) -> Result<Vec<Override>, CaseError> {
    params
        .iter()
        .map(|p| format!("{}={}", p.path, p.value).parse())
        .collect::<Result<_, _>>()
        .map_err(CaseError::Override)
}

impl Case {
    /// The `taskframe run` command that replays this case bit for bit.
    pub fn run_command(&self) -> String {
        let mut s = format!(
            "taskframe run {} --task {} --seed {}",
            shell_word(&self.file.path),
            self.task,
            self.seed
        );
        if let Some(t) = self.law {
            s.push_str(&format!(" --as {}", t.name()));
        }
        for p in &self.params {
            s.push_str(&format!(
                " --set {}",
                shell_word(&format!("{}={}", p.path, p.value))
            ));
        }
        s
    }

    /// The case a report record ran, with its task file read again and checked
    /// against the id (the file must hash to it): what `run --replay` and the
    /// HTML report's traces re-run.
    /// `file` is where the record's task file is now
    /// ([`super::BatchReport::locate`]).
    pub fn from_record(rec: &CaseRecord, file: &std::path::Path) -> Result<Case, CaseError> {
        let text =
            crate::files::read_input_string(file, crate::files::Input::Named).map_err(|error| {
                CaseError::Read {
                    file: file.display().to_string(),
                    error,
                }
            })?;
        rec.verify(&text)?;
        Ok(Case {
            id: rec.id.clone(),
            entry: rec.entry,
            group: rec.group.clone(),
            file: Arc::new(SourceFile::new(rec.file.clone(), text)),
            task: rec.task.clone(),
            overrides: overrides_of(&rec.params)?,
            params: rec.params.clone(),
            seed: rec.seed,
            pinned_seed: rec.run_seed.is_some(),
            entry_seed: rec.entry_seed,
            expected: rec.expected.clone(),
            law: rec.law,
        })
    }
}

/// Quote a word for a POSIX shell when it needs it.
pub fn shell_word(w: &str) -> String {
    if w.chars()
        .all(|c| c.is_ascii_alphanumeric() || "-_./=:@%+,".contains(c))
    {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', r"'\''"))
    }
}

/// The stable id of a case (16 hex digits of BLAKE3).
pub fn case_id(
    text: &str,
    task: &str,
    overrides: &[(String, String)],
    seed: u64,
    law: Option<crate::export::Target>,
) -> String {
    case_id_after(&id_prefix(text), task, overrides, seed, law)
}

/// The hash state of [`case_id`] after the task file's text: computed once
/// per file and cloned for each of its cases.
pub(crate) fn id_prefix(text: &str) -> blake3::Hasher {
    let mut h = blake3::Hasher::new();
    h.update(b"taskframe-case/1\0");
    h.update(text.as_bytes());
    h.update(b"\0");
    h
}

/// [`case_id`] from the file's [`id_prefix`].
pub(crate) fn case_id_after(
    prefix: &blake3::Hasher,
    task: &str,
    overrides: &[(String, String)],
    seed: u64,
    law: Option<crate::export::Target>,
) -> String {
    let mut h = prefix.clone();
    h.update(task.as_bytes());
    h.update(b"\0");
    for (p, v) in overrides {
        h.update(p.as_bytes());
        h.update(b"=");
        h.update(v.as_bytes());
        h.update(b"\0");
    }
    h.update(&seed.to_le_bytes());
    // a target's law only when there is one: the ids of own-law cases stay
    // what earlier reports hold
    if let Some(t) = law {
        h.update(b"\0as=");
        h.update(t.name().as_bytes());
    }
    h.finalize().to_hex()[..16].to_string()
}

/// The seed a record must have: the one it pins (`run_seed`), else the
/// one the master seed and its id derive; anything else was edited.
pub fn expected_seed(master: u64, id: &str, pinned: Option<u64>) -> u64 {
    pinned.unwrap_or_else(|| run_seed(master, id))
}

/// The run seed of a case: from the master seed and its id.
pub fn run_seed(master: u64, id: &str) -> u64 {
    let mut h = blake3::Hasher::new();
    h.update(b"taskframe-seed/1\0");
    h.update(&master.to_le_bytes());
    h.update(id.as_bytes());
    let b = h.finalize();
    u64::from_le_bytes(b.as_bytes()[..8].try_into().unwrap_or([0; 8]))
}
