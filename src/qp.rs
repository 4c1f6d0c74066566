//! A small convex QP/SOCP, solved with clarabel. The only module that sees
//! clarabel types (Architecture Invariant); nalgebra-free dense rows in,
//! a [`Status`] out.
//!
//! Problem (clarabel's standard form):
//!
//!   minimize ½ xᵀ P x + qᵀ x   subject to   A x + s = b,  s ∈ K
//!
//! where K is a product of cones, one per [`Block`]: `Zero` (equalities
//! a·x = b), `Nonneg` (a·x ≤ b) and `Soc` (second-order cone: for rows
//! r₀, r₁…, ‖b₁ − r₁·x, …‖ ≤ b₀ − r₀·x). [`Solver::update_b`] changes b
//! in place (presolve is off: clarabel refuses data updates after presolving).
//!
//! A problem with at most one component left free by its equality rows is
//! solved exactly, without clarabel ([`small`]): every bias problem of the
//! examples is one. Clarabel stays the general solver, and decides every
//! tie and every infeasible problem's certificate.

mod small;

pub use crate::model::bias::{Block, Cone, Problem};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
#[doc(hidden)]
pub use small::Small as Exact;

/// The exact path's answer alone (for the tests and benchmarks that compare
/// it with clarabel): [`Exact::Unknown`] where [`solve`] would use clarabel.
#[doc(hidden)]
pub fn solve_exact(p: &Problem) -> Exact {
    if validate(p).is_err() {
        return Exact::Unknown;
    }
    small::solve(p)
}

/// A problem the solver cannot take: wrong dimensions or non-finite data
/// (the caller's mistake), or clarabel's refusal.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverError(pub String);

impl std::fmt::Display for SolverError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the QP solver: {}", self.0)
    }
}

impl std::error::Error for SolverError {}

/// Dimension errors are programming errors of the caller.
fn validate(p: &Problem) -> Result<(), SolverError> {
    let n = p.n();
    if p.P.len() != n || p.P.iter().any(|r| r.len() != n) {
        return Err(SolverError(format!("P must be {n}×{n}")));
    }
    for (i, blk) in p.blocks.iter().enumerate() {
        if blk.a.len() != blk.b.len() || blk.a.iter().any(|r| r.len() != n) {
            return Err(SolverError(format!(
                "block {i}: rows of A must have length {n}, one per b"
            )));
        }
        if blk.b.is_empty() || (blk.cone == Cone::Soc && blk.b.len() < 2) {
            return Err(SolverError(format!("block {i}: too few rows for its cone")));
        }
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(&p.q)
        || p.P.iter().any(|r| !finite(r))
        || p.blocks
            .iter()
            .any(|b| !finite(&b.b) || b.a.iter().any(|r| !finite(r)))
    {
        return Err(SolverError("the problem data must be finite".into()));
    }
    Ok(())
}

/// The outcome of a solve. Never an error: an infeasible problem is an answer.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// An optimal x, the constraint duals z (one per row of A) and the slacks s.
    Solved {
        x: Vec<f64>,
        z: Vec<f64>,
        s: Vec<f64>,
    },
    /// No x satisfies the constraints. `certificate` is clarabel's dual ray
    /// z ∈ K*, Aᵀz = 0, bᵀz < 0: its non-zero entries mark the rows in conflict
    /// (a Farkas certificate: the positive combination of those rows is 0 ≤ bᵀz < 0).
    Infeasible { certificate: Vec<f64> },
    /// The objective is unbounded below (cannot happen with P ≻ 0).
    Unbounded,
    /// The solver stopped without an answer (iteration limit, numerical trouble).
    Failed(String),
}

/// `CscMatrix` from dense rows, keeping exact non-zeros only (a sparser KKT
/// system is faster). With `upper`, only the upper triangle (clarabel's P).
/// The pattern is fixed at construction: the online re-solve changes b and q,
/// never A or P.
fn csc(rows: &[Vec<f64>], ncols: usize, upper: bool) -> CscMatrix<f64> {
    let m = rows.len();
    let mut colptr = Vec::with_capacity(ncols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..ncols {
        for (i, row) in rows.iter().enumerate() {
            if (!upper || i <= j) && row[j] != 0.0 {
                rowval.push(i);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, ncols, colptr, rowval, nzval)
}

/// A solver for one problem's structure; its b can be updated and the
/// problem re-solved (the runtime's online bias re-solve). Each solve takes
/// the exact path of [`small`] when it decides the problem, else clarabel,
/// whose solver is built on the first solve that needs it and then kept.
pub struct Solver {
    problem: Problem,
    inner: Option<DefaultSolver<f64>>,
}

/// clarabel's solver for a problem (its data as it is now).
fn clarabel(p: &Problem) -> Result<DefaultSolver<f64>, SolverError> {
    let n = p.n();
    let a_rows: Vec<Vec<f64>> = p.blocks.iter().flat_map(|b| b.a.iter().cloned()).collect();
    let a = csc(&a_rows, n, false);
    let pm = csc(&p.P, n, true);
    let cones: Vec<SupportedConeT<f64>> = p
        .blocks
        .iter()
        .map(|b| match b.cone {
            Cone::Zero => SupportedConeT::ZeroConeT(b.b.len()),
            Cone::Nonneg => SupportedConeT::NonnegativeConeT(b.b.len()),
            Cone::Soc => SupportedConeT::SecondOrderConeT(b.b.len()),
        })
        .collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        // forces to ~1e-10 N: the bias module rounds them to 1 nN
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        // the bias problems are scaled in N and N·m, all O(1): equilibration
        // costs a third of the iterations here and buys nothing
        .equilibrate_enable(false)
        .build()
        .map_err(|e| SolverError(format!("settings: {e:?}")))?;
    DefaultSolver::new(&pm, &p.q, &a, &p.b(), &cones, settings)
        .map_err(|e| SolverError(format!("setup: {e}")))
}

impl Solver {
    pub fn new(p: &Problem) -> Result<Solver, SolverError> {
        validate(p)?;
        Ok(Solver {
            problem: p.clone(),
            inner: None,
        })
    }

    /// Replace b (length m, same block order). Finite values only.
    pub fn update_b(&mut self, b: &[f64]) -> Result<(), SolverError> {
        let m = self.problem.m();
        if b.len() != m || b.iter().any(|x| !x.is_finite()) {
            return Err(SolverError(format!("b must be {m} finite values")));
        }
        let rows = self
            .problem
            .blocks
            .iter_mut()
            .flat_map(|blk| blk.b.iter_mut());
        for (v, x) in rows.zip(b) {
            *v = *x;
        }
        if let Some(inner) = &mut self.inner {
            inner
                .update_b(&b.to_vec())
                .map_err(|e| SolverError(format!("{e:?}")))?;
        }
        Ok(())
    }

    pub fn solve(&mut self) -> Status {
        if let small::Small::Solved(s) = small::solve(&self.problem) {
            return s;
        }
        self.solve_clarabel()
    }

    /// clarabel's answer, whatever the exact path would say (for the tests
    /// and the benchmark that compare the two).
    #[doc(hidden)]
    pub fn solve_clarabel(&mut self) -> Status {
        if self.inner.is_none() {
            match clarabel(&self.problem) {
                Ok(s) => self.inner = Some(s),
                Err(e) => return Status::Failed(e.0),
            }
        }
        run(self.inner.as_mut().expect("built above"))
    }
}

/// Solve with clarabel and translate its status.
fn run(inner: &mut DefaultSolver<f64>) -> Status {
    inner.solve();
    let sol = &inner.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Status::Solved {
            x: sol.x.clone(),
            z: sol.z.clone(),
            s: sol.s.clone(),
        },
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Status::Infeasible {
                certificate: sol.z.clone(),
            }
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => Status::Unbounded,
        other => Status::Failed(format!("{other:?}")),
    }
}

/// [`solve`], except that an infeasibility the exact path proves is
/// answered without clarabel: `Infeasible` with an empty certificate, for a
/// caller that reads the status only (a batch's bias, which explains nothing).
pub fn solve_uncertified(p: &Problem) -> Status {
    if validate(p).is_ok() && small::solve(p) == small::Small::Infeasible {
        return Status::Infeasible {
            certificate: Vec::new(),
        };
    }
    solve(p)
}

/// Whether the problem has a solution (`solve` gives `Solved`), deciding
/// without clarabel when the exact path can, infeasibility included (no
/// certificate is needed).
pub fn feasible(p: &Problem) -> bool {
    answer(p) == Answer::Solved
}

/// Whether `solve` gives `Infeasible`, deciding without clarabel when the
/// exact path can.
pub fn infeasible(p: &Problem) -> bool {
    answer(p) == Answer::Infeasible
}

/// Which of its answers `solve` gives, for [`feasible`] and [`infeasible`]
/// (an invalid problem is neither); clarabel only where the exact path
/// does not decide.
#[derive(PartialEq)]
enum Answer {
    Solved,
    Infeasible,
    Other,
}

fn answer(p: &Problem) -> Answer {
    let of = |s: &Status| match s {
        Status::Solved { .. } => Answer::Solved,
        Status::Infeasible { .. } => Answer::Infeasible,
        _ => Answer::Other,
    };
    if validate(p).is_err() {
        return Answer::Other;
    }
    match small::solve(p) {
        small::Small::Solved(s) => of(&s),
        small::Small::Infeasible => Answer::Infeasible,
        small::Small::Unknown => of(&solve(p)),
    }
}

/// Blocks in conflict: starting from the blocks the certificate marks (dual
/// weight above 1e-6 of the largest), a deletion filter drops each block
/// whose removal leaves the rest infeasible. What remains is an irreducible
/// infeasible subset: removing any one of its blocks makes the problem
/// feasible. An interior-point certificate is not sparse (a redundant row may
/// carry a small weight), which is why the filter is needed.
pub fn conflict(p: &Problem, certificate: &[f64]) -> Vec<usize> {
    let mut offset = 0;
    let mut weight = Vec::with_capacity(p.blocks.len());
    for blk in &p.blocks {
        let w = certificate[offset..offset + blk.b.len()]
            .iter()
            .map(|z| z * z)
            .sum::<f64>()
            .sqrt();
        weight.push(w);
        offset += blk.b.len();
    }
    let top = weight.iter().fold(0.0f64, |m, w| m.max(*w));
    let mut keep: Vec<usize> = (0..p.blocks.len())
        .filter(|&i| weight[i] > 1e-6 * top)
        .collect();
    let infeasible = |set: &[usize]| {
        let sub = Problem {
            P: p.P.clone(),
            q: p.q.clone(),
            blocks: set.iter().map(|&i| p.blocks[i].clone()).collect(),
        };
        !set.is_empty() && infeasible(&sub)
    };
    if !infeasible(&keep) {
        // the support missed a block at this tolerance: start from all of them
        keep = (0..p.blocks.len()).collect();
    }
    // try the lightest first: they are the likeliest to be redundant
    let mut order = keep.clone();
    order.sort_by(|a, b| weight[*a].total_cmp(&weight[*b]));
    for i in order {
        let without: Vec<usize> = keep.iter().copied().filter(|&k| k != i).collect();
        if infeasible(&without) {
            keep = without;
        }
    }
    keep
}

/// Build and solve once.
pub fn solve(p: &Problem) -> Status {
    if let Err(e) = validate(p) {
        return Status::Failed(e.0);
    }
    if let small::Small::Solved(s) = small::solve(p) {
        return s;
    }
    match clarabel(p) {
        Ok(mut inner) => run(&mut inner),
        Err(e) => Status::Failed(e.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eye(n: usize, w: f64) -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| (0..n).map(|j| if i == j { w } else { 0.0 }).collect())
            .collect()
    }

    #[test]
    fn projection_onto_a_box() {
        // min ½‖x − p‖², p = (3, −2, 0.5), box [−1, 1]³ ⇒ x = (1, −1, 0.5)
        let p = [3.0, -2.0, 0.5];
        let mut a = Vec::new();
        let mut b = Vec::new();
        for i in 0..3 {
            let mut r = vec![0.0; 3];
            r[i] = 1.0;
            a.push(r.clone());
            b.push(1.0);
            r[i] = -1.0;
            a.push(r);
            b.push(1.0);
        }
        let prob = Problem {
            P: eye(3, 1.0),
            q: p.iter().map(|x| -x).collect(),
            blocks: vec![Block {
                cone: Cone::Nonneg,
                a,
                b,
            }],
        };
        let Status::Solved { x, z, .. } = solve(&prob) else {
            panic!("not solved")
        };
        for (xi, want) in x.iter().zip([1.0, -1.0, 0.5]) {
            assert!((xi - want).abs() < 1e-7, "{x:?}");
        }
        // active upper bound on x0 and lower bound on x1 carry the multipliers p − x
        assert!(
            (z[0] - 2.0).abs() < 1e-6 && (z[3] - 1.0).abs() < 1e-6,
            "{z:?}"
        );
        assert!(z[4].abs() < 1e-6 && z[5].abs() < 1e-6);
    }

    #[test]
    fn a_point_outside_a_cone_projects_onto_its_surface() {
        // min ½‖x − p‖² s.t. ‖(x0, x1)‖ ≤ μ x2, μ = 0.5, p = (2, 0, 1):
        // the projection onto the cone {‖u‖ ≤ μ t} of (u, t) = (2, 1) is
        // ((μ·2 + 1)/(1 + μ²))·(μ, 1) in (‖u‖, t): (1.6/1.25, 2/1.25)·… = (0.8, 1.6)
        let mu = 0.5;
        let prob = Problem {
            P: eye(3, 1.0),
            q: vec![-2.0, 0.0, -1.0],
            blocks: vec![Block {
                cone: Cone::Soc,
                // s = b − A x = (μ x2, x0, x1)
                a: vec![
                    vec![0.0, 0.0, -mu],
                    vec![-1.0, 0.0, 0.0],
                    vec![0.0, -1.0, 0.0],
                ],
                b: vec![0.0; 3],
            }],
        };
        let Status::Solved { x, .. } = solve(&prob) else {
            panic!()
        };
        let scale = (mu * 2.0 + 1.0) / (1.0 + mu * mu);
        assert!((x[0] - scale * mu).abs() < 1e-6, "{x:?}");
        assert!(x[1].abs() < 1e-6);
        assert!((x[2] - scale).abs() < 1e-6);
        assert!(
            ((x[0] * x[0] + x[1] * x[1]).sqrt() - mu * x[2]).abs() < 1e-6,
            "on the surface"
        );
    }

    #[test]
    fn infeasible_bounds_give_a_certificate_on_both_rows() {
        // x ≥ 3 and x ≤ 2, plus an unrelated row x ≤ 10
        let row = |a: f64, b: f64| Block {
            cone: Cone::Nonneg,
            a: vec![vec![a]],
            b: vec![b],
        };
        let prob = Problem {
            P: eye(1, 1.0),
            q: vec![0.0],
            blocks: vec![row(-1.0, -3.0), row(1.0, 10.0), row(1.0, 2.0)],
        };
        let Status::Infeasible { certificate: z } = solve(&prob) else {
            panic!("expected infeasible")
        };
        // a Farkas ray: z ≥ 0, Aᵀz = 0, bᵀz < 0
        assert!(z.iter().all(|v| *v >= -1e-9));
        assert!((-z[0] + z[1] + z[2]).abs() < 1e-6 * z[0]);
        assert!(-3.0 * z[0] + 10.0 * z[1] + 2.0 * z[2] < 0.0);
        // the redundant x ≤ 10 is not part of the conflict
        assert_eq!(conflict(&prob, &z), vec![0, 2]);
    }

    #[test]
    fn updating_b_re_solves_in_place() {
        let prob = Problem {
            P: eye(1, 1.0),
            q: vec![0.0],
            blocks: vec![Block {
                cone: Cone::Nonneg,
                a: vec![vec![-1.0]],
                b: vec![-1.0],
            }],
        };
        let mut s = Solver::new(&prob).unwrap();
        let Status::Solved { x, .. } = s.solve() else {
            panic!()
        };
        assert!((x[0] - 1.0).abs() < 1e-7);
        s.update_b(&[-4.0]).unwrap();
        let Status::Solved { x, .. } = s.solve() else {
            panic!()
        };
        assert!((x[0] - 4.0).abs() < 1e-7);
        assert!(s.update_b(&[f64::NAN]).is_err());
        assert!(s.update_b(&[1.0, 2.0]).is_err());
    }

    #[test]
    fn bad_dimensions_are_errors_not_panics() {
        let prob = Problem {
            P: eye(2, 1.0),
            q: vec![0.0],
            blocks: vec![],
        };
        assert!(matches!(solve(&prob), Status::Failed(_)));
    }
}
