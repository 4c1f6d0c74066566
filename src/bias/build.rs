//! The bias problem built from its inputs: variables y (the artificial wrench
//! rows' values), the objective Σ (y − prefer)², and one constraint block per
//! requirement, each with the span of the line that caused it.

use super::inputs::{Inputs, VarSet, coupling};
use crate::model::bias::{Block, Cone, Kind, Problem, VelocityRow};
use crate::qp;
use crate::source::Span;

/// A constraint of the built problem: its block and how to describe it.
#[derive(Clone, Debug)]
pub(super) struct Con {
    pub(super) kind: Kind,
    pub(super) block: Block,
    pub(super) span: Span,
    /// The index this constraint is about (var, unilateral, damage or cam entry).
    pub(super) index: usize,
}

impl Inputs {
    pub(super) fn n(&self) -> usize {
        self.vars.len()
    }

    /// |ẋ| along a unit direction at the commanded speeds.
    pub(super) fn speed_along(&self, direction: &[f64; 6]) -> f64 {
        self.motions
            .iter()
            .map(|m| coupling(m, direction) * m.speed)
            .sum()
    }

    /// The plant/contact force vector u(y) = M y + c: (w_f, μ w_n).
    fn force_vector(&self) -> (Vec<Vec<f64>>, Vec<f64>) {
        self.with_drag(0..3, self.friction.as_ref())
    }

    /// The actuator's torque vector: (w_τ, r w_n) with a friction torque
    /// r·|f_n| the plant must also supply (`friction tz = r * |fz|`).
    fn torque_vector(&self) -> (Vec<Vec<f64>>, Vec<f64>) {
        self.with_drag(3..6, self.torque_friction.as_ref())
    }

    /// Rows `rows` of the wrench w = W y + w₀, and the drag μ·w_n a
    /// friction adds to them, as M y + c.
    fn with_drag(
        &self,
        rows: std::ops::Range<usize>,
        drag: Option<&super::inputs::Drag>,
    ) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut m: Vec<Vec<f64>> = rows
            .clone()
            .map(|i| self.vars.iter().map(|v| v.w[i]).collect())
            .collect();
        let mut c: Vec<f64> = rows.map(|i| self.w0[i]).collect();
        if let Some(d) = drag {
            m.push(self.vars.iter().map(|v| d.mu * v.w[d.normal]).collect());
            c.push(d.mu * self.w0[d.normal]);
        }
        (m, c)
    }

    fn unit(&self, k: usize, x: f64) -> Vec<f64> {
        let mut r = vec![0.0; self.n()];
        r[k] = x;
        r
    }

    /// The problem, its constraints (in block order) and the rows of b that
    /// depend on the speed (for the online re-solve).
    pub(super) fn build(&self) -> (Problem, Vec<Con>, Vec<VelocityRow>) {
        let n = self.n();
        let mut cons = Vec::new();
        let mut p = vec![vec![0.0; n]; n];
        let mut q = vec![0.0; n];
        for (k, v) in self.vars.iter().enumerate() {
            p[k][k] = 1.0;
            // one row a·y (cone) b about this variable's line
            let single = |kind, cone, a: Vec<f64>, b: f64| Con {
                kind,
                block: Block {
                    cone,
                    a: vec![a],
                    b: vec![b],
                },
                span: v.span,
                index: k,
            };
            match v.set {
                VarSet::Exact(x) => {
                    cons.push(single(Kind::Exact, Cone::Zero, self.unit(k, 1.0), x))
                }
                VarSet::Range { min, max, prefer } => {
                    q[k] = -prefer.unwrap_or(0.0);
                    cons.push(single(
                        Kind::RangeMin,
                        Cone::Nonneg,
                        self.unit(k, -1.0),
                        -min,
                    ));
                    cons.push(single(Kind::RangeMax, Cone::Nonneg, self.unit(k, 1.0), max));
                }
            }
        }
        let velocity_rows = self.min_biases(&mut cons);
        self.limits(&mut cons);
        self.cam_and_sticks(&mut cons);
        let problem = Problem {
            P: p,
            q,
            blocks: cons.iter().map(|c| c.block.clone()).collect(),
        };
        (problem, cons, velocity_rows)
    }

    /// (1 − a)·s·y ≥ e₀ + e₁|ẋ| per unilateral row; the rows whose right side
    /// the speed changes.
    fn min_biases(&self, cons: &mut Vec<Con>) -> Vec<VelocityRow> {
        let n = self.n();
        let mut velocity_rows = Vec::new();
        for (i, u) in self.unilateral.iter().enumerate() {
            let v = &self.vars[u.var];
            let s = v.sign.unwrap_or(1.0);
            let (a, e0, e1) = u.bound.coefficients(self.lambda);
            let rhs = e0 + e1 * self.speed_along(&v.direction);
            // (1 − a)·s·y ≥ rhs  ⇔  −(1 − a)·s·y ≤ −rhs
            let row = cons.iter().map(|c: &Con| c.block.b.len()).sum();
            if a < 1.0 {
                velocity_rows.push(VelocityRow {
                    row,
                    e0,
                    e1,
                    direction: v.direction,
                });
            }
            // a ≥ 1: no push is robust; the row 0 ≤ −1 makes that an infeasibility
            let (row_a, row_b) = if a < 1.0 {
                (self.unit(u.var, -(1.0 - a) * s), -rhs)
            } else {
                (vec![0.0; n], -1.0)
            };
            cons.push(Con {
                kind: Kind::MinBias,
                block: Block {
                    cone: Cone::Nonneg,
                    a: vec![row_a],
                    b: vec![row_b],
                },
                span: v.span,
                index: i,
            });
        }
        velocity_rows
    }

    /// The plant's force and torque limits and every environment's damage
    /// limits, as second-order cones on the wrench.
    fn limits(&self, cons: &mut Vec<Con>) {
        let n = self.n();
        let soc = |m: &[Vec<f64>], c: &[f64], limit: f64| Block {
            cone: Cone::Soc,
            a: std::iter::once(vec![0.0; n])
                .chain(m.iter().map(|r| r.iter().map(|x| -x).collect()))
                .collect(),
            b: std::iter::once(limit).chain(c.iter().copied()).collect(),
        };
        let depends = |m: &[Vec<f64>], c: &[f64]| {
            m.iter().flatten().any(|x| x.abs() > 1e-12) || c.iter().any(|x| x.abs() > 1e-12)
        };
        let (fm, fc) = self.force_vector();
        let (tm, tc) = self.torque_vector();
        let mut add = |kind, m: &[Vec<f64>], c: &[f64], limit: f64, span, index| {
            if limit.is_finite() && depends(m, c) {
                cons.push(Con {
                    kind,
                    block: soc(m, c, limit),
                    span,
                    index,
                });
            }
        };
        add(
            Kind::PlantForce,
            &fm,
            &fc,
            self.force_limit,
            self.limit_span_f,
            0,
        );
        add(
            Kind::PlantTorque,
            &tm,
            &tc,
            self.torque_limit,
            self.limit_span_t,
            0,
        );
        for (i, d) in self.damage.iter().enumerate() {
            add(Kind::DamageForce, &fm, &fc, d.force, d.span_f, i);
            add(Kind::DamageTorque, &tm, &tc, d.torque, d.span_t, i);
        }
        // the arm's joints: −L ≤ τ = a·(W y + w₀) + g ≤ L at each configuration
        for (i, jt) in self.joint_torques.iter().enumerate() {
            let row: Vec<f64> = self
                .vars
                .iter()
                .map(|v| super::inputs::dot6(&jt.a, &v.w))
                .collect();
            let c = super::inputs::dot6(&jt.a, &self.w0) + jt.g;
            if !jt.limit.is_finite() || !(row.iter().any(|x| x.abs() > 1e-12) || c.abs() > 1e-12) {
                continue;
            }
            cons.push(Con {
                kind: Kind::JointTorque,
                block: Block {
                    cone: Cone::Nonneg,
                    a: vec![row.clone(), row.iter().map(|x| -x).collect()],
                    b: vec![jt.limit - c, jt.limit + c],
                },
                span: self.plant_span,
                index: i,
            });
        }
    }

    /// The screws' cam-out conditions and the sticking contacts' cones.
    fn cam_and_sticks(&self, cons: &mut Vec<Con>) {
        for (i, c) in self.cam.iter().enumerate() {
            // s·(W y + w₀)[axis] ≥ min_axial
            let row: Vec<f64> = self.vars.iter().map(|v| -c.sign * v.w[c.axis]).collect();
            cons.push(Con {
                kind: Kind::CamOut,
                block: Block {
                    cone: Cone::Nonneg,
                    a: vec![row],
                    b: vec![c.sign * self.w0[c.axis] - c.min_axial],
                },
                span: c.span,
                index: i,
            });
        }
        for (i, (axes, mu, normal, sign, span)) in self.sticks.iter().enumerate() {
            // s = (μ·σ·w_n, w_t…) ∈ SOC, w = W y + w₀
            let mut a = vec![
                self.vars
                    .iter()
                    .map(|v| -mu * sign * v.w[*normal])
                    .collect(),
            ];
            let mut b = vec![mu * sign * self.w0[*normal]];
            for &ax in axes {
                a.push(self.vars.iter().map(|v| -v.w[ax]).collect());
                b.push(self.w0[ax]);
            }
            cons.push(Con {
                kind: Kind::Stick,
                block: Block {
                    cone: Cone::Soc,
                    a,
                    b,
                },
                span: *span,
                index: i,
            });
        }
    }

    pub(super) fn feasible(&self) -> bool {
        let (p, ..) = self.build();
        qp::feasible(&p)
    }

    /// The wrench w = W y + w₀ (compliance frame), tiny values cleaned to zero.
    pub(super) fn wrench(&self, y: &[f64]) -> [f64; 6] {
        std::array::from_fn(|i| {
            let w = self.w0[i]
                + self
                    .vars
                    .iter()
                    .zip(y)
                    .map(|(v, y)| v.w[i] * y)
                    .sum::<f64>();
            if w.abs() < 1e-12 { 0.0 } else { w }
        })
    }
}
