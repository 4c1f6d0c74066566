//! Batch execution (issue 5 targets), timed whole-batch (not criterion: one
//! sample is a whole batch of hundreds of runs), the best of 7 interleaved repetitions:
//! - overhead per case under 1 ms beyond the run itself: a case's batch
//!   cost (expansion, scheduling, isolation, judging, its record, its share
//!   of the JSON and JUnit reports) minus what `taskframe run` does for it
//!   (apply the overrides, analyse, compile with the bias QPs, simulate,
//!   judge), both on one thread;
//! - `--jobs 2` at least 1.8× faster than `--jobs 1` on the same seeded batch;
//! - `tasks/peg_sweep.yaml` (200 cases) in under 10 s.
//!
//! `cargo bench --bench batch`

use std::path::Path;
use std::time::Instant;
use taskframe::batch::{self, manifest};

/// The fastest of `n` repetitions, the three measurements interleaved so a
/// busy spell of the machine does not fall on one of them only.
fn best_of(n: usize, fs: &mut [&mut dyn FnMut()]) -> Vec<f64> {
    let mut best = vec![f64::INFINITY; fs.len()];
    for _ in 0..n {
        for (b, f) in best.iter_mut().zip(fs.iter_mut()) {
            *b = b.min(time(f));
        }
    }
    best
}

fn time(mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn load(rel: &str) -> manifest::Manifest {
    manifest::load(Path::new(rel)).unwrap_or_else(|_| panic!("{rel} loads"))
}

fn execute(cases: &[batch::Case], jobs: usize) -> Vec<batch::CaseResult> {
    let opts = batch::RunOptions::default();
    batch::execute(cases, jobs, |c| batch::run_case(c, &opts), |_, _| {}).unwrap()
}

/// The report of a batch, as `taskframe batch` assembles it.
fn report_of(
    m: &manifest::Manifest,
    cases: &[batch::Case],
    results: Vec<batch::CaseResult>,
) -> batch::BatchReport {
    let plan = cases.iter().map(|c| c.id.clone()).collect();
    let records = cases
        .iter()
        .zip(results)
        .map(|(c, r)| batch::CaseRecord::new(c, r))
        .collect();
    batch::BatchReport::new(&m.path, m.seed, plan, None, records)
}

/// Everything `taskframe batch` does, on `jobs` threads, to a finished
/// report (JSON and JUnit text made, not written).
fn whole_batch(m: &manifest::Manifest, jobs: usize) -> usize {
    let cases = batch::expand(m).unwrap();
    let results = execute(&cases, jobs);
    let r = report_of(m, &cases, results);
    let json = r.to_json();
    let junit = batch::junit(&r, Some("r.json")).unwrap();
    std::hint::black_box((json.len(), junit.len()));
    r.cases.len()
}

/// What `taskframe run` does for each case, one after the other.
fn runs_alone(m: &manifest::Manifest) {
    for c in batch::expand(m).unwrap() {
        let a = batch::compile_case(&c).unwrap();
        let opts = taskframe::sim::Options {
            seed: c.seed,
            ..Default::default()
        };
        let run = taskframe::driver::simulate(&a, &opts, &mut |_| {}).unwrap();
        std::hint::black_box(run.verdict);
    }
}

/// One batch on one thread, phase by phase.
fn parts(m: &manifest::Manifest) {
    let t = Instant::now();
    let cases = batch::expand(m).unwrap();
    let t_expand = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let results = execute(&cases, 1);
    let t_exec = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let r = report_of(m, &cases, results);
    let t_rec = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let json = r.to_json();
    let t_json = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let junit = batch::junit(&r, Some("r.json")).unwrap();
    let t_junit = t.elapsed().as_secs_f64();
    std::hint::black_box((json.len(), junit.len()));
    println!(
        "  parts [ms]: expand {:.1}, execute {:.1}, records {:.1}, JSON {:.1}, JUnit {:.1} (all but execute: {:.4} ms/case)",
        1e3 * t_expand,
        1e3 * t_exec,
        1e3 * t_rec,
        1e3 * t_json,
        1e3 * t_junit,
        1e3 * (t_expand + t_rec + t_json + t_junit) / cases.len() as f64
    );
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is accepted and ignored
    for rel in ["tasks/force_robustness.yaml", "tasks/peg_sweep.yaml"] {
        let m = load(rel);
        let n = batch::expand(&m).unwrap().len();
        whole_batch(&m, 1); // warm up
        let t = best_of(
            7,
            &mut [
                &mut || runs_alone(&m),
                &mut || {
                    std::hint::black_box(whole_batch(&m, 1));
                },
                &mut || {
                    std::hint::black_box(whole_batch(&m, 2));
                },
            ],
        );
        let (alone, one, two) = (t[0], t[1], t[2]);
        println!("{rel}: {n} cases");
        parts(&m);
        println!(
            "  runs alone (compile + simulate + judge), 1 thread: {:8.1} ms  ({:.3} ms/case)",
            1e3 * alone,
            1e3 * alone / n as f64
        );
        println!(
            "  batch --jobs 1:                                   {:8.1} ms  (overhead {:+.4} ms/case)",
            1e3 * one,
            1e3 * (one - alone) / n as f64
        );
        println!(
            "  batch --jobs 2:                                   {:8.1} ms  (speed-up {:.2}×)",
            1e3 * two,
            one / two
        );
    }
}
