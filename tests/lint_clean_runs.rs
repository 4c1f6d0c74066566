//! Invariant (issue 13): **lint clean ⇒ run simulates.** Whatever `run`
//! refuses about a task's content (geometry that does not fit, inconsistent
//! start states, reversed ranges) is a lint error first, and `run` never
//! panics on a task lint passes.
//!
//! The example tasks are mutated the way a user edits them (a number scaled,
//! negated or zeroed, a line deleted or doubled, one axis name swapped for
//! another), a few thousand times from a fixed seed. Every mutant that lints
//! without an error is prepared and simulated to its end; preparing
//! must succeed and simulating must neither panic nor refuse the task
//! (`SimError::Unsupported` / `Invalid`). A wall-clock deadline bounds each
//! run; a run that reaches it did simulate.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};
use taskframe::driver;
use taskframe::sim::{Options, SimError};
use taskframe::source::SourceFile;

/// The examples and the clean fixtures: every file that lints without error.
fn corpus() -> Vec<(String, String)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = Vec::new();
    for dir in ["tasks", "tests/fixtures/ok"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|e| e == "task") {
                v.push((
                    p.display().to_string(),
                    std::fs::read_to_string(&p).unwrap(),
                ));
            }
        }
    }
    v.sort();
    v
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as usize
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.next() % v.len()]
    }
}

/// Byte ranges of the numeric literals of a text (not inside identifiers,
/// strings or comments).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut in_comment = false;
    let mut in_string = false;
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            in_comment = false;
            in_string = false;
            i += 1;
            continue;
        }
        if in_comment {
            i += 1;
            continue;
        }
        if c == b'"' {
            in_string = !in_string;
            i += 1;
            continue;
        }
        if in_string {
            i += 1;
            continue;
        }
        if c == b'#' || (c == b'/' && b.get(i + 1) == Some(&b'/')) {
            in_comment = true;
            i += 1;
            continue;
        }
        let prev_ident = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if c.is_ascii_digit() && !prev_ident {
            let s = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                let mut j = i + 1;
                if j < b.len() && (b[j] == b'-' || b[j] == b'+') {
                    j += 1;
                }
                if j < b.len() && b[j].is_ascii_digit() {
                    i = j;
                    while i < b.len() && b[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            out.push((s, i));
            continue;
        }
        i += 1;
    }
    out
}

const AXES: &[&str] = &[
    "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz", "tx", "ty", "tz",
];
const FACTORS: &[f64] = &[0.0, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, -1.0, -0.5];

fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut t = text.to_string();
    for _ in 0..1 + rng.next() % 3 {
        match rng.next() % 8 {
            // a number scaled, negated or zeroed (most of what a user edits)
            0..=4 => {
                let nums = numbers(&t);
                if nums.is_empty() {
                    continue;
                }
                let (s, e) = *rng.pick(&nums);
                let Ok(v) = t[s..e].parse::<f64>() else {
                    continue;
                };
                let w = v * rng.pick(FACTORS);
                // a negative value written where only a literal was: `-` is
                // the grammar's unary minus, so `x 5` becomes `x -5`
                t.replace_range(s..e, &format!("{w}"));
            }
            // a line deleted or doubled
            5 | 6 => {
                let lines: Vec<&str> = t.lines().collect();
                let i = rng.next() % lines.len().max(1);
                let dup = rng.next().is_multiple_of(2);
                let mut out = String::new();
                for (k, l) in lines.iter().enumerate() {
                    if k == i && !dup {
                        continue;
                    }
                    out.push_str(l);
                    out.push('\n');
                    if k == i && dup {
                        out.push_str(l);
                        out.push('\n');
                    }
                }
                t = out;
            }
            // one axis name for another at one of its uses
            _ => {
                let from = rng.pick(AXES);
                let to = rng.pick(AXES);
                let hits: Vec<usize> = t
                    .match_indices(from)
                    .map(|(i, _)| i)
                    .filter(|&i| {
                        let b = t.as_bytes();
                        let before =
                            i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
                        let after = b
                            .get(i + from.len())
                            .is_none_or(|c| !(c.is_ascii_alphanumeric() || *c == b'_'));
                        before && after
                    })
                    .collect();
                if hits.is_empty() {
                    continue;
                }
                let i = *rng.pick(&hits);
                t.replace_range(i..i + from.len(), to);
            }
        }
    }
    t
}

#[test]
fn lint_clean_mutants_simulate() {
    let corpus = corpus();
    // TF_MUTANT_SEED explores other mutants; CI runs the fixed seed
    let seed = std::env::var("TF_MUTANT_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or(0);
    let mut rng = Rng(0x2545_f491_4f6c_dd1d ^ seed.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let n = 2400;
    let (mut clean, mut deadline) = (0, 0);
    let mut failures = Vec::new();
    for k in 0..n {
        let (path, text) = rng.pick(&corpus).clone();
        let mutant = mutate(&text, &mut rng);
        let file = SourceFile::new(format!("{path}~{k}"), mutant.clone());
        // to find a mutant that hangs: TF_MUTANT_LOG=/tmp/m.task keeps the latest
        if let Some(log) = std::env::var_os("TF_MUTANT_LOG") {
            std::fs::write(log, &mutant).unwrap();
        }
        let linted = driver::lint(&file);
        if linted.has_errors() || linted.tasks.is_empty() {
            continue;
        }
        clean += 1;
        let names: Vec<String> = linted.tasks.iter().map(|t| t.name.clone()).collect();
        // TF0901 warns of the runs `run` refuses for their work, and only of those
        let over_limit = linted
            .diagnostics
            .iter()
            .any(|d| d.code == taskframe::rules::WORK_LIMIT);
        for name in names {
            let outcome = catch_unwind(AssertUnwindSafe(|| {
                let p = driver::prepare(&file, Some(&name), &[])
                    .map_err(|e| format!("lint is clean but prepare refused: {e}"))?;
                let opts = Options {
                    seed: 1,
                    max_time: None,
                    deadline: Some(Instant::now() + Duration::from_secs(3)),
                    refine: 0,
                    max_steps: None,
                };
                match driver::simulate(&p.artifact, &opts, &mut |_| {}) {
                    Err(SimError::WorkLimit { .. }) if over_limit => Ok(false),
                    _ if over_limit && linted.tasks.len() == 1 => {
                        Err("lint warned TF0901 but run did not refuse the work".into())
                    }
                    Ok(_) => Ok(false),
                    Err(SimError::Deadline { .. }) => Ok(true),
                    Err(e) => Err(format!("lint is clean but run refused: {e}")),
                }
            }));
            match outcome {
                Ok(Ok(hit_deadline)) => deadline += usize::from(hit_deadline),
                Ok(Err(why)) => failures.push(format!("{}: {why}\n{mutant}", file.path)),
                Err(_) => failures.push(format!("{}: run panicked\n{mutant}", file.path)),
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {clean} lint-clean mutants did not simulate; the first:\n{}",
        failures.len(),
        failures[0]
    );
    // the test is not vacuous: most mutants that lint clean are new tasks
    assert!(clean >= n / 4, "only {clean} of {n} mutants linted clean");
    assert!(deadline <= clean / 50, "{deadline} runs hit the wall clock");
    eprintln!("{n} mutants, {clean} lint clean, all simulated ({deadline} to the wall clock)");
}
