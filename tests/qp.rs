//! The exact small-problem path of `qp` against clarabel, on 10,000 random
//! problems shaped like the bias problems (components fixed by equality
//! rows, at most one left free, half-planes and second-order cones on it),
//! and a few beyond its reach (two free components). Where the exact path
//! answers, clarabel must give the same status and x to 1e-9, and the
//! exact duals must satisfy the KKT conditions, checked here from their
//! definition: P x + q + Aᵀz = 0, s = b − A x ∈ K, z ∈ K* = K, zᵀs = 0.
//! Where clarabel misses x by more than 1e-9 (11 of 10,000 here), its own
//! KKT residual must show that it stopped short (above 1e-11), and clarabel
//! at 1e-13 must agree with the exact point to 1e-9.

use clarabel::solver::{DefaultSettingsBuilder, IPSolver};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taskframe::qp::{self, Block, Cone, Exact, Problem, Status};

#[path = "support/clarabel_reference.rs"]
mod clarabel_reference;

fn problem(rng: &mut ChaCha8Rng) -> Problem {
    let n = rng.random_range(1..=5usize);
    // usually one component left free, sometimes none, sometimes two
    let free = match rng.random_range(0..20) {
        0..=2 => 0,
        3 => 2.min(n),
        _ => 1,
    };
    let mut comps: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        comps.swap(i, rng.random_range(0..=i));
    }
    let (free_set, fixed) = comps.split_at(free);
    let mut blocks = Vec::new();
    for &i in fixed {
        let mut a = vec![0.0; n];
        a[i] = rng.random_range(0.5..2.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        blocks.push(Block {
            cone: Cone::Zero,
            a: vec![a],
            b: vec![rng.random_range(-5.0..5.0)],
        });
    }
    let coef = |rng: &mut ChaCha8Rng, p: f64| {
        if rng.random_bool(p) {
            rng.random_range(-2.0..2.0)
        } else {
            0.0
        }
    };
    for _ in 0..rng.random_range(0..5) {
        let a: Vec<f64> = (0..n)
            .map(|j| coef(rng, if free_set.contains(&j) { 0.8 } else { 0.4 }))
            .collect();
        blocks.push(Block {
            cone: Cone::Nonneg,
            a: vec![a],
            b: vec![rng.random_range(-3.0..10.0)],
        });
    }
    for _ in 0..rng.random_range(0..3) {
        let len = rng.random_range(2..=5);
        let mut a = Vec::new();
        let mut b = Vec::new();
        let mut head = vec![0.0; n];
        if let Some(&k) = free_set.first() {
            head[k] = coef(rng, 0.3) * 0.3;
        }
        a.push(head);
        b.push(rng.random_range(1.0..20.0));
        for _ in 1..len {
            a.push((0..n).map(|_| coef(rng, 0.5)).collect());
            b.push(rng.random_range(-3.0..3.0));
        }
        blocks.push(Block {
            cone: Cone::Soc,
            a,
            b,
        });
    }
    let mut pm = vec![vec![0.0; n]; n];
    match rng.random_range(0..10) {
        // a linear program
        0..=1 => {}
        // a full positive definite P = L Lᵀ + I/2
        2..=3 => {
            let l: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect())
                .collect();
            for i in 0..n {
                for j in 0..n {
                    pm[i][j] = (0..n).map(|k| l[i][k] * l[j][k]).sum::<f64>()
                        + if i == j { 0.5 } else { 0.0 };
                }
            }
        }
        _ => {
            for (i, row) in pm.iter_mut().enumerate() {
                row[i] = rng.random_range(0.5..3.0);
            }
        }
    }
    Problem {
        P: pm,
        q: (0..n).map(|_| rng.random_range(-5.0..5.0)).collect(),
        blocks,
    }
}

/// clarabel's x at tolerances a hundred times tighter than the product's
/// (1e-13), with equilibration: the reference where the product's solve
/// stopped short (its own KKT residual above 1e-11).
fn tight(p: &Problem) -> Vec<f64> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-13)
        .tol_gap_rel(1e-13)
        .tol_feas(1e-13)
        .max_iter(400)
        .build()
        .unwrap();
    let mut s = clarabel_reference::solver(p, settings);
    s.solve();
    s.solution.x.clone()
}

/// The KKT residuals of (x, z, s), from their definitions.
fn kkt(p: &Problem, x: &[f64], z: &[f64], s: &[f64]) -> f64 {
    let n = p.n();
    let rows: Vec<(&Vec<f64>, f64)> = p
        .blocks
        .iter()
        .flat_map(|b| b.a.iter().zip(b.b.iter().copied()))
        .collect();
    let mut worst = 0.0f64;
    // stationarity
    for i in 0..n {
        let r = (0..n).map(|j| p.P[i][j] * x[j]).sum::<f64>()
            + p.q[i]
            + rows
                .iter()
                .zip(z)
                .map(|((a, _), zj)| a[i] * zj)
                .sum::<f64>();
        worst = worst.max(r.abs());
    }
    // primal: s = b − A x
    for ((a, b), sj) in rows.iter().zip(s) {
        let ax: f64 = a.iter().zip(x).map(|(u, v)| u * v).sum();
        worst = worst.max((b - ax - sj).abs());
    }
    // cones and complementarity
    let mut at = 0;
    for blk in &p.blocks {
        let len = blk.b.len();
        let (zs, ss) = (&z[at..at + len], &s[at..at + len]);
        match blk.cone {
            Cone::Zero => {}
            Cone::Nonneg => {
                for (zi, si) in zs.iter().zip(ss) {
                    worst = worst.max((-zi).max(0.0)).max((-si).max(0.0));
                }
            }
            Cone::Soc => {
                let tail = |v: &[f64]| v[1..].iter().map(|x| x * x).sum::<f64>().sqrt();
                worst = worst.max((tail(zs) - zs[0]).max(0.0));
                worst = worst.max((tail(ss) - ss[0]).max(0.0));
            }
        }
        if blk.cone != Cone::Zero {
            let dot: f64 = zs.iter().zip(ss).map(|(a, b)| a * b).sum();
            worst = worst.max(dot.abs());
        }
        at += len;
    }
    worst
}

#[test]
fn the_exact_path_agrees_with_clarabel_on_10000_random_problems() {
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let (mut solved, mut infeasible, mut unbounded, mut unknown, mut beyond) = (0, 0, 0, 0, 0);
    let mut stopped_short = 0;
    for case in 0..10_000 {
        let p = problem(&mut rng);
        let mut clarabel = qp::Solver::new(&p).unwrap();
        let reference = clarabel.solve_clarabel();
        match qp::solve_exact(&p) {
            Exact::Solved(Status::Solved { x, z, s }) => {
                solved += 1;
                let Status::Solved { x: xc, .. } = &reference else {
                    panic!("case {case}: exact solved, clarabel {reference:?}\n{p:?}");
                };
                let gap = |xc: &[f64]| {
                    x.iter()
                        .zip(xc)
                        .map(|(a, b)| (a - b).abs() / a.abs().max(1.0))
                        .fold(0.0, f64::max)
                };
                if gap(xc) > 1e-9 {
                    // clarabel stopped short of the exact point: its own KKT
                    // residual says so, and a tighter solve agrees
                    let Status::Solved { z: zc, s: sc, .. } = &reference else {
                        unreachable!()
                    };
                    let rc = kkt(&p, xc, zc, sc);
                    let xt = tight(&p);
                    assert!(
                        rc > 1e-11 && gap(&xt) <= 1e-9,
                        "case {case}: x {x:?} against clarabel's {xc:?} (KKT {rc:e}), tight {xt:?}\n{p:?}"
                    );
                    stopped_short += 1;
                }
                let r = kkt(&p, &x, &z, &s);
                assert!(r <= 1e-9, "case {case}: KKT residual {r:e}\n{p:?}\n{z:?}");
                // solve() is the exact path here
                assert_eq!(qp::solve(&p), Status::Solved { x, z, s });
            }
            Exact::Solved(Status::Unbounded) => {
                unbounded += 1;
                assert_eq!(reference, Status::Unbounded, "case {case}\n{p:?}");
            }
            Exact::Solved(other) => panic!("case {case}: the exact path gave {other:?}"),
            Exact::Infeasible => {
                infeasible += 1;
                assert!(
                    matches!(reference, Status::Infeasible { .. }),
                    "case {case}: exact infeasible, clarabel {reference:?}\n{p:?}"
                );
                assert!(qp::infeasible(&p) && !qp::feasible(&p));
            }
            Exact::Unknown => {
                let free = (0..p.n())
                    .filter(|&i| {
                        !p.blocks
                            .iter()
                            .any(|b| b.cone == Cone::Zero && b.a.iter().any(|r| r[i] != 0.0))
                    })
                    .count();
                if free > 1 {
                    beyond += 1;
                } else {
                    unknown += 1;
                }
                // what the exact path leaves is clarabel's, unchanged
                assert_eq!(qp::solve(&p), reference, "case {case}");
            }
        }
    }
    eprintln!(
        "solved {solved} (clarabel stopped short of 1e-9 on {stopped_short}), \
         infeasible {infeasible}, unbounded {unbounded}, ties left to clarabel {unknown}, \
         two free components {beyond}"
    );
    assert_eq!(solved + infeasible + unbounded + unknown + beyond, 10_000);
    assert!(
        solved > 4_000 && infeasible > 1_000 && unbounded > 50,
        "every answer is exercised"
    );
    assert!(
        unknown < 100,
        "the exact path decides the problems it is for: {unknown} left"
    );
    assert!(
        stopped_short < 50,
        "{stopped_short} cases where clarabel stopped short"
    );
    assert!(beyond > 200, "problems beyond the exact path are generated");
}
