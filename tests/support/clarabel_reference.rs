//! clarabel called directly on a `qp::Problem`, with its own dense → CSC
//! conversion and cones: the independent reference that `tests/qp.rs`
//! checks the product's solves against and `benches/bias.rs` times them
//! against. It does not go through `taskframe::qp`, which is what they test.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, SupportedConeT};
use taskframe::qp::{Cone, Problem};

/// clarabel's solver for `p` with `settings`, not yet solved.
pub fn solver(p: &Problem, settings: DefaultSettings<f64>) -> DefaultSolver<f64> {
    let rows: Vec<Vec<f64>> = p.blocks.iter().flat_map(|b| b.a.clone()).collect();
    let a = CscMatrix::from(rows.iter().map(|r| r.as_slice()));
    let pm = CscMatrix::from(p.P.iter().map(|r| r.as_slice())).to_triu();
    let cones: Vec<SupportedConeT<f64>> = p
        .blocks
        .iter()
        .map(|b| match b.cone {
            Cone::Zero => SupportedConeT::ZeroConeT(b.b.len()),
            Cone::Nonneg => SupportedConeT::NonnegativeConeT(b.b.len()),
            Cone::Soc => SupportedConeT::SecondOrderConeT(b.b.len()),
        })
        .collect();
    DefaultSolver::new(&pm, &p.q, &a, &p.b(), &cones, settings).expect("a valid problem")
}
