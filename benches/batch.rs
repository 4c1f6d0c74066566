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
//! Issue 18, on a 1,000-case force_robustness batch (the manifest's random
//! sweep with 1,000 samples): CPU per case, and the simulation's share of
//! it (the time to simulate every case's artifact, from artifacts compiled
//! beforehand, over the whole batch's time), one thread.
//!
//! `cargo bench --bench batch`

use std::path::Path;
use std::time::Instant;
use taskframe::batch::{self, manifest};

/// The allocator `taskframe` itself runs on (src/main.rs): a batch's cases
/// allocate on two threads, and its figures are the command's.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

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
    let junit = batch::junit(&r, Some("r.json"), jobs).unwrap();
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
    let junit = batch::junit(&r, Some("r.json"), 1).unwrap();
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

/// The 1,000-case force_robustness batch: its random sweep with 1,000 samples.
fn force_1000() -> manifest::Manifest {
    let dir = std::env::temp_dir().join(format!("taskframe-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(
        "tasks/force_robustness.task",
        dir.join("force_robustness.task"),
    )
    .unwrap();
    let text = std::fs::read_to_string("tasks/force_robustness.yaml").unwrap();
    // the manifest's first part: its seed and the random sweep (the grid follows a blank line)
    let random = text
        .split("\n\n")
        .next()
        .filter(|part| part.contains("random:") && part.contains("seed: 736"))
        .expect("the seed and the random sweep come first");
    let yaml = random.replace("samples: 200", "samples: 1000");
    let path = dir.join("force_1000.yaml");
    std::fs::write(&path, yaml).unwrap();
    let m = manifest::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    m
}

fn issue_18() {
    let m = force_1000();
    let cases = batch::expand(&m).unwrap();
    let n = cases.len();
    assert_eq!(n, 1000);
    let artifacts: Vec<_> = cases
        .iter()
        .map(|c| batch::compile_case(c).unwrap())
        .collect();
    let simulate_all = || {
        for (c, a) in cases.iter().zip(&artifacts) {
            let opts = taskframe::sim::Options {
                seed: c.seed,
                ..Default::default()
            };
            let run = taskframe::driver::simulate(a, &opts, &mut |_| {}).unwrap();
            std::hint::black_box(run.verdict);
        }
    };
    let compile_all = || {
        for c in &cases {
            std::hint::black_box(batch::compile_case(c).unwrap());
        }
    };
    whole_batch(&m, 1); // warm up
    let t = best_of(
        5,
        &mut [
            &mut || {
                std::hint::black_box(whole_batch(&m, 1));
            },
            &mut || {
                std::hint::black_box(execute(&batch::expand(&m).unwrap(), 1).len());
            },
            &mut || compile_all(),
            &mut || simulate_all(),
        ],
    );
    let (whole, cases_only, compile, sim) = (t[0], t[1], t[2], t[3]);
    let per = |x: f64| 1e3 * x / n as f64;
    println!("force_robustness, 1000 random cases, 1 thread [ms/case]:");
    println!(
        "  batch with its JSON and JUnit reports {:.3}; without the reports {:.3}; compile alone {:.3}, simulate alone {:.3}",
        per(whole),
        per(cases_only),
        per(compile),
        per(sim),
    );
    println!(
        "  simulation: {:.0} % of the batch with its reports, {:.0} % without",
        100.0 * sim / whole,
        100.0 * sim / cases_only
    );
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is accepted and ignored
    issue_18();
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
        if rel == "tasks/force_robustness.yaml" {
            // the cases alone, without the reports the threads wait for
            let cases = batch::expand(&m).unwrap();
            let t = best_of(
                7,
                &mut [
                    &mut || {
                        std::hint::black_box(execute(&cases, 1).len());
                    },
                    &mut || {
                        std::hint::black_box(execute(&cases, 2).len());
                    },
                ],
            );
            println!(
                "  the cases without the reports: --jobs 1 {:.1} ms, --jobs 2 {:.1} ms (speed-up {:.2}×)",
                1e3 * t[0],
                1e3 * t[1],
                t[0] / t[1]
            );
        }
    }
}
