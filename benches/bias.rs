//! The bias QP: one solve through `qp` against a bare clarabel solve of the
//! same problem (issue 3: within 1.2× and under 50 µs), the online re-solve
//! with updated data, and whole-task compiles including their QPs (< 300 µs).
//!
//! Issue 18: the screw's drive phase through `qp::solve` (the exact path)
//! ≤ 15 µs and the online re-solve ≤ 10 µs; `qp_solve_clarabel` and
//! `online_update_clarabel` are the same calls through clarabel, as before
//! the exact path, for the ratio in one run.

use clarabel::solver::{DefaultSettingsBuilder, IPSolver};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use taskframe::bias::OnlineBias;
use taskframe::model::bias::{BiasProblem, Problem};
use taskframe::qp;
use taskframe::{driver, source::SourceFile};

#[path = "../tests/support/clarabel_reference.rs"]
mod clarabel_reference;

fn load(name: &str) -> SourceFile {
    let rel = format!("tasks/{name}.task");
    let text = std::fs::read_to_string(rel.clone()).unwrap();
    SourceFile::new(rel, text)
}

/// The screw's drive phase: 5 variables, 16 constraint rows (4 exact, 2 range,
/// 1 minimum bias, cam-out, two 4-row second-order cones).
fn screw_problem() -> BiasProblem {
    let c = driver::prepare(&load("screw_driving"), None, &[])
        .unwrap()
        .artifact;
    c.phases[1].bias.problem.clone().unwrap()
}

/// clarabel called directly, with its own dense → CSC conversion.
fn bare(p: &Problem) -> f64 {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .equilibrate_enable(false)
        .build()
        .unwrap();
    let mut s = clarabel_reference::solver(p, settings);
    s.solve();
    s.solution.x[4]
}

fn bench(c: &mut Criterion) {
    let bp = screw_problem();
    assert_eq!((bp.qp.n(), bp.qp.m()), (5, 16));
    let mut g = c.benchmark_group("bias_qp");
    g.bench_function("bare_clarabel", |b| b.iter(|| bare(black_box(&bp.qp))));
    g.bench_function("qp_solve", |b| {
        b.iter(|| match qp::solve(black_box(&bp.qp)) {
            qp::Status::Solved { x, .. } => x[4],
            _ => f64::NAN,
        })
    });
    g.bench_function("qp_solve_clarabel", |b| {
        b.iter(|| {
            let mut s = qp::Solver::new(black_box(&bp.qp)).unwrap();
            match s.solve_clarabel() {
                qp::Status::Solved { x, .. } => x[4],
                _ => f64::NAN,
            }
        })
    });
    // OnlineBias::update_values's own steps, through clarabel
    let mut solver = qp::Solver::new(&bp.qp).unwrap();
    let mut rhs = bp.qp.b();
    let mut v = 0.0;
    g.bench_function("online_update_clarabel", |b| {
        b.iter(|| {
            v = (v + 1e-4) % 5e-3;
            let twist = black_box([0.0, 0.0, v, 0.0, 0.0, 0.0]);
            for r in &bp.velocity_rows {
                let speed: f64 = r.direction.iter().zip(&twist).map(|(a, b)| a * b).sum();
                rhs[r.row] = -(r.e0 + r.e1 * speed.abs());
            }
            solver.update_b(&rhs).unwrap();
            match solver.solve_clarabel() {
                qp::Status::Solved { x, .. } => x[4],
                _ => f64::NAN,
            }
        })
    });
    let mut online = OnlineBias::new(&bp).unwrap();
    let mut v = 0.0;
    assert!(
        online.update(&[0.0; 6]).is_some(),
        "the exact path solves the screw's drive"
    );
    g.bench_function("online_update", |b| {
        b.iter(|| {
            v = (v + 1e-4) % 5e-3;
            online.update(black_box(&[0.0, 0.0, v, 0.0, 0.0, 0.0]))
        })
    });
    g.finish();
    for name in [
        "peg_insertion",
        "screw_driving",
        "blackboard",
        "crank",
        "surface_following",
    ] {
        let file = load(name);
        let a = driver::analyse(&file);
        let task = &a.tasks[0];
        c.bench_function(&format!("compile_with_qps/{name}"), |b| {
            b.iter(|| driver::compile(black_box(task), &file))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
