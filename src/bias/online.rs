//! The runtime's online bias: the phase's problem built once from the
//! artifact, re-solved with updated speed rows every `bias_every` ticks.

use super::inputs::dot6;
use crate::model::bias::{BiasProblem, VelocityRow};
use crate::qp::{self, SolverError, Status};

/// The bias problem of one phase, built once, re-solved as the speed changes.
pub struct OnlineBias {
    solver: qp::Solver,
    b: Vec<f64>,
    rows: Vec<VelocityRow>,
    w: Vec<[f64; 6]>,
    w0: [f64; 6],
}

impl OnlineBias {
    pub fn new(problem: &BiasProblem) -> Result<OnlineBias, SolverError> {
        Ok(OnlineBias {
            solver: qp::Solver::new(&problem.qp)?,
            b: problem.qp.b(),
            rows: problem.velocity_rows.clone(),
            w: problem.W.clone(),
            w0: problem.w0,
        })
    }

    /// The chosen values of the artificial force rows (in their order) for a
    /// measured compliance-frame twist [v; ω], or `None` when no feasible bias
    /// exists at that speed (keep the previous one).
    pub fn update_values(&mut self, twist: &[f64; 6]) -> Option<Vec<f64>> {
        for r in &self.rows {
            let speed = dot6(&r.direction, twist).abs();
            self.b[r.row] = -(r.e0 + r.e1 * speed);
        }
        self.solver.update_b(&self.b).ok()?;
        match self.solver.solve() {
            // to 1 nN, as the compiled bias
            Status::Solved { x, .. } => Some(x.into_iter().map(super::nano).collect()),
            _ => None,
        }
    }

    /// The bias wrench (compliance frame) for a measured twist; see [`Self::update_values`].
    pub fn update(&mut self, twist: &[f64; 6]) -> Option<[f64; 6]> {
        let x = self.update_values(twist)?;
        Some(std::array::from_fn(|i| {
            self.w0[i] + self.w.iter().zip(&x).map(|(c, y)| c[i] * y).sum::<f64>()
        }))
    }
}
