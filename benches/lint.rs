//! Lint throughput (parse + analysis of typical task files) against pest
//! parsing alone, the full `taskframe lint` (analysis + bias QPs), and
//! compile time (with the bias QPs since issue 3; `benches/bias.rs` has them
//! alone).
//!
//! `cargo bench --bench lint`; targets (issue 2): ≥ 10,000 files/s on one
//! core, within 3× of pest alone; compile under 100 µs (issue 3: 300 µs with QPs).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use taskframe::{driver, source::SourceFile, syntax};

/// The allocator `taskframe lint` runs on (src/main.rs).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn files(sub: &str) -> Vec<(String, String)> {
    let dir = format!("{}/{sub}", env!("CARGO_MANIFEST_DIR"));
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .map(|p| {
            // named by its path, so a `plant urdf` description resolves
            (
                p.to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

fn bench(c: &mut Criterion) {
    // the five examples (1.3–2 KB, commented) and two small task files (~0.7 KB)
    for (group, sub) in [("examples", "tasks"), ("small_tasks", "tests/fixtures/ok")] {
        let files = files(sub);
        let mut g = c.benchmark_group(group);
        g.throughput(criterion::Throughput::Elements(files.len() as u64));
        g.bench_function("pest_only", |b| {
            b.iter(|| files.iter().all(|(_, t)| syntax::pest_only(black_box(t))))
        });
        g.bench_function("parse_to_ast", |b| {
            b.iter(|| {
                files
                    .iter()
                    .map(|(n, t)| {
                        syntax::parse(&SourceFile::new(n.as_str(), black_box(t.as_str())))
                            .0
                            .tasks
                            .len()
                    })
                    .sum::<usize>()
            })
        });
        g.bench_function("lint_with_bias", |b| {
            b.iter(|| {
                files
                    .iter()
                    .map(|(n, t)| {
                        driver::lint(&SourceFile::new(n.as_str(), black_box(t.as_str())))
                            .diagnostics
                            .len()
                    })
                    .sum::<usize>()
            })
        });
        g.bench_function("lint", |b| {
            b.iter(|| {
                files
                    .iter()
                    .map(|(n, t)| {
                        driver::analyse(&SourceFile::new(n.as_str(), black_box(t.as_str())))
                            .diagnostics
                            .len()
                    })
                    .sum::<usize>()
            })
        });
        g.finish();
    }
    let files = files("tasks");
    for (name, text) in &files {
        let file = SourceFile::new(name.as_str(), text.as_str());
        let a = driver::analyse(&file);
        let task = &a.tasks[0];
        let short = name.rsplit('/').next().unwrap_or(name);
        c.bench_function(&format!("compile/{short}"), |b| {
            b.iter(|| driver::compile(black_box(task), &file))
        });
    }
}

/// A task of `n` chained force phases (about 250 bytes each).
fn chain(n: usize) -> String {
    let mut t = String::from(
        "task many {\n  plant cartesian { mass 1 kg; inertia [0.01, 0.01, 0.01] kg*m^2; limits { force 100 N; torque 10 N*m } }\n  control { rate 1 kHz }\n  environment wall { position [0, 0, 0] mm; normal [0, 0, 1]; stiffness 1e4 N/m }\n  tool probe { start [0, 0, 0] mm }\n  frame f { origin probe.tip; z along wall.normal }\n",
    );
    for i in 0..n {
        let next = if i + 1 < n {
            format!("p{}", i + 1)
        } else {
            "done".into()
        };
        t.push_str(&format!(
            "  phase p{i} {{\n    natural {{ vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }}\n    artificial {{ vx = 0; vy = 0; w = 0; fz = 10 N }}\n    gains {{ bandwidth 20 Hz; force_bandwidth 10 Hz }}\n    until t >= 1 ms -> {next}\n    timeout 2 s -> fail\n  }}\n"
        ));
    }
    t.push_str("}\n");
    t
}

/// Lint is linear in the number of phases (issue 14: 8,000 phases took 31 s,
/// name lookups and the entry-speed rule compared phases pair by pair):
/// per-phase time at 250 and 2,000 phases should agree.
fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10);
    for n in [250usize, 2000] {
        let text = chain(n);
        g.throughput(criterion::Throughput::Elements(n as u64));
        g.bench_function(format!("lint_{n}_phases"), |b| {
            b.iter(|| {
                driver::lint(&SourceFile::new("many.task", black_box(text.as_str())))
                    .diagnostics
                    .len()
            })
        });
    }
    g.finish();
}

/// `lint` over 1,000 files (the examples and the lint fixtures, copied to
/// a scratch directory until there are 1,000) on 1 and on 2 threads, as
/// `taskframe lint --jobs N` runs them (issue 18: 2 jobs ≥ 1.8× 1 job).
fn parallel(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("taskframe-lint-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut sources = files("tasks");
    sources.extend(
        files("tests/fixtures/lint")
            .into_iter()
            .filter(|(n, _)| !n.contains("urdf")),
    );
    let paths: Vec<std::path::PathBuf> = (0..1000)
        .map(|i| {
            let p = dir.join(format!("f{i:04}.task"));
            std::fs::write(&p, &sources[i % sources.len()].1).unwrap();
            p
        })
        .collect();
    let mut g = c.benchmark_group("lint_1000_files");
    g.throughput(criterion::Throughput::Elements(paths.len() as u64));
    g.sample_size(10);
    for jobs in [1, 2] {
        g.bench_function(format!("jobs_{jobs}"), |b| {
            b.iter(|| driver::lint_files(black_box(&paths), jobs).len())
        });
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_secs(1));
    targets = bench, scaling, parallel
}
criterion_main!(benches);
