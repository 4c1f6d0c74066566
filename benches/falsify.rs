//! `cargo bench --bench falsify`: how many simulations `falsify` needs to
//! find a planted failure, against uniform sampling, over 20 seeds (a count,
//! not a time; issue 31's benchmark). Printed as a table, the figures
//! docs/falsify.md quotes.
//!
//! - the 1-DOF force loop of `tests/fixtures/falsify/force_loop_edge.task`,
//!   failing in 0.7 % of its declared box (mass × stiffness);
//! - Whitney's peg (`tasks/peg_jamming.task`) over its declared mass and
//!   stiffness and `--vary` tilt 0-2.6° × friction 0.05-0.35: it jams where
//!   the two-point push, about μKθ²/(2cD) (c = 0.0099, D = 10.1 mm,
//!   K = 30 N·m/rad), passes the 50 N abort: in the simulator at θ about
//!   1.2 times the closed form's (2.3° at μ = 0.3, against 1.9°).
//!
//! Uniform sampling's need is measured on the simulator (points drawn
//! uniformly over the same coordinates until one fails, per seed) and set
//! against ln 0.05 / ln(1 − p), p the failing share from 10⁴ (force loop) or
//! 2000 (peg) uniform points.

use rand::{Rng, SeedableRng};
use std::sync::Arc;
use taskframe::falsify::{self, Settings};
use taskframe::source::SourceFile;

fn problem(path: &str, vary: &[&str], seed: u64) -> falsify::Problem {
    let text = std::fs::read_to_string(path).unwrap();
    let file = Arc::new(SourceFile::new(path, text));
    let vary: Vec<String> = vary.iter().map(|s| s.to_string()).collect();
    falsify::problem(file, None, &[], &vary, seed, None).unwrap()
}

/// Uniform points over the search coordinates until one fails (at most `cap`).
fn uniform_until_failure(p: &falsify::Problem, seed: u64, cap: usize) -> Option<usize> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let s = Settings {
        jobs: 0,
        ..Settings::default()
    };
    let batch = 16;
    let mut n = 0;
    while n < cap {
        let pts: Vec<falsify::Point> = (0..batch)
            .map(|_| {
                let u: Vec<f64> = (0..p.dims.len()).map(|_| rng.random::<f64>()).collect();
                p.point_at(&u)
            })
            .collect();
        let ev = p.evaluate(&pts, &s, &|| {}).unwrap();
        if let Some(i) = ev.iter().position(|e| e.failed()) {
            return Some(n + i + 1);
        }
        n += batch;
    }
    None
}

/// The failing share of `n` uniform points.
fn share(p: &falsify::Problem, n: usize) -> f64 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let pts: Vec<falsify::Point> = (0..n)
        .map(|_| {
            let u: Vec<f64> = (0..p.dims.len()).map(|_| rng.random::<f64>()).collect();
            p.point_at(&u)
        })
        .collect();
    let ev = p.evaluate(&pts, &Settings::default(), &|| {}).unwrap();
    ev.iter().filter(|e| e.failed()).count() as f64 / ev.len() as f64
}

fn median(v: &mut [usize]) -> f64 {
    v.sort_unstable();
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2] as f64
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2]) as f64
    }
}

fn report(name: &str, path: &str, vary: &[&str], budget: usize, share_n: usize) {
    let base = problem(path, vary, 0);
    let p = share(&base, share_n);
    if p == 0.0 {
        println!("{name}: no failure in {share_n} uniform points");
        return;
    }
    let n95 = (0.05f64.ln() / (1.0 - p).ln()).ceil();
    println!(
        "{name}: {} dimensions, failing share {p:.4} ({share_n} uniform points): uniform sampling needs {n95} for a 95 % chance of one",
        base.dims.len()
    );
    for corners in [true, false] {
        let mut firsts = Vec::new();
        let mut missed = 0;
        for seed in 0..20 {
            let r = falsify::falsify(
                &problem(path, vary, seed),
                &Settings {
                    budget,
                    corners,
                    ..Settings::default()
                },
                &|_, _| {},
            )
            .unwrap();
            match r.first_failure {
                Some(n) => firsts.push(n),
                None => missed += 1,
            }
        }
        let worst = firsts.iter().copied().max().unwrap_or(0);
        let med = median(&mut firsts);
        println!(
            "  falsify{}: first failure after median {med} (worst {worst}) simulations over 20 seeds, {missed} missed in {budget}; {:.1}x fewer than uniform's 95 % at the median, {:.1}x at the worst",
            if corners {
                ""
            } else {
                " without the ends and corners"
            },
            n95 / med.max(1.0),
            n95 / worst.max(1) as f64
        );
    }
    let mut uni: Vec<usize> = (0..20)
        .filter_map(|seed| uniform_until_failure(&base, 1000 + seed, 4000))
        .collect();
    let found = uni.len();
    println!(
        "  uniform: first failure after median {} simulations ({found} of 20 seeds within 4000)",
        median(&mut uni)
    );
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` runs it too: one pass
    report(
        "force loop (7-19), stiff corner",
        "tests/fixtures/falsify/force_loop_edge.task",
        &[],
        100,
        10_000,
    );
    report(
        "Whitney's peg, tilt x friction",
        "tasks/peg_jamming.task",
        &[
            "tool.peg.orientation[1]=0 deg..2.6 deg",
            "environment.hole.friction=0.05..0.35",
        ],
        100,
        2000,
    );
}
