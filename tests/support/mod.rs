//! What the integration tests share: files of the crate read through the
//! front door (`taskframe::driver`), runs that keep their samples, and the
//! binary driven as a user would.

#![allow(dead_code)] // each test binary uses a part

use assert_cmd::Command;
use std::path::Path;
use taskframe::driver::{self, Override, Prepared};
use taskframe::model::artifact::CompiledTask;
use taskframe::sim::{Options, Sample, Trace, verdict::Verdict};
use taskframe::source::SourceFile;

/// The crate's root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The `.task` files of a folder of the crate, by their paths from the root
/// (`tasks/crank.task`), sorted.
pub fn task_files(dir: &str) -> Vec<std::path::PathBuf> {
    let mut paths: Vec<_> = std::fs::read_dir(root().join(dir))
        .unwrap()
        .map(|e| Path::new(dir).join(e.unwrap().file_name()))
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .collect();
    paths.sort();
    paths
}

/// A file of the crate, by its path from the root (which is its name in messages).
pub fn read(rel: &str) -> SourceFile {
    let text = std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
    SourceFile::new(rel, text)
}

/// A file's task (the only one, or `task`) prepared with overrides.
pub fn prepare(file: &SourceFile, task: Option<&str>, set: &[&str]) -> Prepared {
    let ovs: Vec<Override> = set.iter().map(|s| s.parse().unwrap()).collect();
    driver::prepare(file, task, &ovs).unwrap_or_else(|e| panic!("{}: {e}", file.path))
}

/// The task of a file that analyses and compiles without any diagnostic.
pub fn artifact_of(rel: &str, task: Option<&str>) -> CompiledTask {
    let p = prepare(&read(rel), task, &[]);
    // the file's analysis covers all its tasks
    let expected = EXPECTED_WARNINGS
        .iter()
        .find(|(file, _)| *file == rel)
        .map_or(&[][..], |(_, codes)| *codes);
    let codes: Vec<&str> = p.diagnostics.iter().map(|d| d.code.0).collect();
    assert_eq!(codes, expected, "{rel}: {:?}", p.diagnostics);
    p.artifact
}

/// The example files whose lint warns by design, with the codes: the stall
/// demonstration is planned at the stretched singularity (TF0508 says so).
const EXPECTED_WARNINGS: &[(&str, &[&str])] = &[("tasks/two_link_stall.task", &["TF0508"])];

/// The (first or only) task of a file, compiled without any diagnostic.
pub fn artifact(rel: &str) -> CompiledTask {
    let file = read(rel);
    let a = driver::analyse(&file);
    let name = a.tasks.first().map(|t| t.name.clone());
    artifact_of(rel, name.as_deref())
}

/// An example task of `tasks/`.
pub fn example(name: &str) -> CompiledTask {
    artifact(&format!("tasks/{name}.task"))
}

/// Simulate through the front door, keeping every sample in the trace.
pub fn run(c: &CompiledTask, seed: u64) -> (Trace, Verdict) {
    let opts = Options {
        seed,
        ..Options::default()
    };
    let mut samples = Vec::new();
    let mut r = driver::simulate(c, &opts, &mut |s| samples.push(s.clone())).expect("simulates");
    r.trace.samples = samples;
    (r.trace, r.verdict)
}

/// The texts of the expectations a run failed.
pub fn failed(v: &Verdict) -> Vec<&str> {
    v.expectations
        .iter()
        .filter(|e| !e.passed)
        .map(|e| e.text.as_str())
        .collect()
}

/// The samples of one phase of a run.
pub fn phase_samples<'a>(trace: &'a Trace, phase: &str) -> Vec<&'a Sample> {
    let i = trace.phases.iter().position(|p| p == phase).unwrap();
    trace.samples.iter().filter(|s| s.phase == i).collect()
}

/// The `taskframe` binary, run in the crate root.
pub fn tf() -> Command {
    let mut c = Command::cargo_bin("taskframe").unwrap();
    c.current_dir(root());
    c
}

/// Run `taskframe ARGS` in the crate root, assert its exit code, return its output.
pub fn cli(args: &[&str], code: i32) -> std::process::Output {
    tf().args(args).assert().code(code).get_output().clone()
}

pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

pub fn json(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(out)))
}

/// A scratch directory.
pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}
