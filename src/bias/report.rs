//! The artifact's bias section of a phase: the chosen wrench, the minimum
//! biases, every constraint with its value and limit at the solution, and the
//! largest safe speed of each commanded motion.

use super::build::Con;
use super::inputs::{Bound, Inputs, Var, coupling};
use super::{Findings, Unsolved, fixes, nano};
use crate::model::bias::*;
use crate::model::task::Phase;
use crate::model::text::fmt_num;
use crate::qp::{self, Status};
use crate::source::{SourceFile, Span};

fn line(file: &SourceFile, span: Span) -> usize {
    file.line_col(span.start).line
}

fn source_text(file: &SourceFile, span: Span) -> String {
    file.text
        .get(span.start..span.end)
        .unwrap_or("")
        .lines()
        .next()
        .unwrap_or("")
        .trim()
        .to_string()
}

/// The phase's bias (its findings go to `findings`), and (when solved) the
/// largest push each unilateral row allows.
pub(super) fn phase_bias(
    p: &Phase,
    inp: &Inputs,
    file: &SourceFile,
    with_fixes: super::Fixes,
    findings: &mut Findings,
) -> (Bias, Vec<f64>) {
    let empty = Bias {
        status: BiasStatus::Solved,
        wrench: inp.wrench(&[]),
        coordinates: vec![],
        min_bias: vec![],
        constraints: vec![],
        max_safe_speeds: vec![],
        resolve_every: p.gains.bias_every,
        problem: None,
    };
    if inp.n() == 0 {
        return (empty, vec![]);
    }
    let (problem, cons, velocity_rows) = inp.build();
    let min_bias = min_bias_report(inp);
    let artifact_problem = BiasProblem {
        qp: problem.clone(),
        velocity_rows,
        W: inp.vars.iter().map(|v| v.w).collect(),
        w0: inp.w0,
    };
    let status = match with_fixes {
        super::Fixes::Compute => qp::solve(&problem),
        super::Fixes::Skip => qp::solve_uncertified(&problem),
    };
    match status {
        Status::Solved { x, .. } => {
            let x: Vec<f64> = x.iter().copied().map(nano).collect();
            let constraints =
                tightest_joints(inp, cons.iter().map(|c| (c, report(inp, c, &x, file))));
            let upper: Vec<f64> = (0..inp.unilateral.len())
                .map(|i| largest_push(inp, i))
                .collect();
            let bias = Bias {
                status: BiasStatus::Solved,
                wrench: inp.wrench(&x),
                coordinates: inp
                    .vars
                    .iter()
                    .zip(&x)
                    .map(|(v, y)| CoordinateValue {
                        row: v.text.clone(),
                        value: *y,
                        line: line(file, v.span),
                    })
                    .collect(),
                min_bias,
                constraints,
                max_safe_speeds: safe_speeds(inp, &upper),
                resolve_every: p.gains.bias_every,
                problem: Some(artifact_problem),
            };
            (bias, upper)
        }
        Status::Infeasible { certificate } => {
            if with_fixes == super::Fixes::Compute {
                let conflict = qp::conflict(&problem, &certificate);
                findings
                    .infeasible
                    .push(fixes::infeasible(p, inp, &cons, &conflict));
            }
            let constraints = cons
                .iter()
                .map(|c| report(inp, c, &vec![f64::NAN; inp.n()], file))
                .collect();
            (
                Bias {
                    status: BiasStatus::Infeasible,
                    min_bias,
                    constraints,
                    problem: Some(artifact_problem),
                    ..empty
                },
                vec![],
            )
        }
        Status::Unbounded | Status::Failed(_) => {
            findings.unsolved.push(Unsolved {
                phase: p.name.clone(),
                phase_span: inp.phase_span,
            });
            (
                Bias {
                    status: BiasStatus::Failed,
                    min_bias,
                    problem: Some(artifact_problem),
                    ..empty
                },
                vec![],
            )
        }
    }
}

fn min_bias_report(inp: &Inputs) -> Vec<MinBias> {
    inp.unilateral
        .iter()
        .map(|u| {
            let v = &inp.vars[u.var];
            let (a, e0, e1) = u.bound.coefficients(inp.lambda);
            let speed = inp.speed_along(&v.direction);
            let value = if a < 1.0 {
                (e0 + e1 * speed) / (1.0 - a)
            } else {
                f64::INFINITY
            };
            MinBias {
                row: v.text.clone(),
                bound: match u.bound {
                    Bound::Sliding { .. } => "7-43".into(),
                    Bound::Impedance { .. } => "7.4.2".into(),
                },
                sign: v.sign.unwrap_or(1.0),
                value,
                speed,
                beta: u.bound.beta(),
                lambda: inp.lambda,
                k_hat: u.bound.k_hat(),
                m_hat: u.bound.m_hat(),
                environment: u.environment.clone(),
                relative: a,
                disturbance_term: e0,
                velocity_coef: e1,
            }
        })
        .collect()
}

/// Axis name of a row's direction, for messages ("fz").
pub(super) fn var_name(v: &Var) -> String {
    v.text.split([' ', '=']).next().unwrap_or("f").to_string()
}

/// N for a row on forces, N·m for a row on torques only.
fn unit_of(v: &Var) -> &'static str {
    if v.w[..3].iter().all(|x| x.abs() < 1e-12) && v.direction == [0.0; 6] {
        "N·m"
    } else {
        "N"
    }
}

/// The two-link arm's joints by index.
/// The constrained quantity of a constraint at y, and its limit.
fn evaluate(inp: &Inputs, c: &Con, y: &[f64]) -> (f64, f64) {
    let lin = |row: &[f64]| row.iter().zip(y).map(|(a, x)| a * x).sum::<f64>();
    match c.block.cone {
        Cone::Soc if c.kind == Kind::Stick => {
            let norm = (1..c.block.b.len())
                .map(|i| (c.block.b[i] - lin(&c.block.a[i])).powi(2))
                .sum::<f64>()
                .sqrt();
            (norm, c.block.b[0] - lin(&c.block.a[0]))
        }
        Cone::Soc => {
            let norm = (1..c.block.b.len())
                .map(|i| (c.block.b[i] - lin(&c.block.a[i])).powi(2))
                .sum::<f64>()
                .sqrt();
            (norm, c.block.b[0])
        }
        _ => match c.kind {
            Kind::Exact | Kind::RangeMax => (lin(&c.block.a[0]), c.block.b[0]),
            Kind::RangeMin => (-lin(&c.block.a[0]), -c.block.b[0]),
            Kind::MinBias => {
                let u = &inp.unilateral[c.index];
                let s = inp.vars[u.var].sign.unwrap_or(1.0);
                let (a, ..) = u.bound.coefficients(inp.lambda);
                let rhs = -c.block.b[0];
                (
                    s * y[u.var],
                    if a < 1.0 {
                        rhs / (1.0 - a)
                    } else {
                        f64::INFINITY
                    },
                )
            }
            Kind::CamOut => {
                let cam = &inp.cam[c.index];
                (
                    -lin(&c.block.a[0]) + cam.sign * inp.w0[cam.axis],
                    cam.min_axial,
                )
            }
            Kind::JointTorque => {
                // |τ| from the block's two rows: b₀ = L − c, so τ = lin + c
                let jt = &inp.joint_torques[c.index];
                let tau = lin(&c.block.a[0]) + (jt.limit - c.block.b[0]);
                (tau.abs(), jt.limit)
            }
            _ => (lin(&c.block.a[0]), c.block.b[0]),
        },
    }
}

pub(super) fn describe(inp: &Inputs, c: &Con) -> String {
    let n = |x: f64| fmt_num(x);
    match c.kind {
        Kind::Exact | Kind::RangeMin | Kind::RangeMax => {
            let v = &inp.vars[c.index];
            let (what, x) = match c.kind {
                Kind::Exact => ("exactly", c.block.b[0]),
                Kind::RangeMin => ("at least", -c.block.b[0]),
                _ => ("at most", c.block.b[0]),
            };
            format!("`{}` is {what} {} {}", var_name(v), n(x), unit_of(v))
        }
        Kind::MinBias => {
            let u = &inp.unilateral[c.index];
            let v = &inp.vars[u.var];
            let (a, e0, e1) = u.bound.coefficients(inp.lambda);
            let speed = inp.speed_along(&v.direction);
            let eq = match u.bound {
                Bound::Sliding { .. } => "(7-43)",
                Bound::Impedance { .. } => "(section 7.4.2)",
            };
            if a >= 1.0 {
                format!(
                    "the minimum bias for `{}` {eq} does not exist: its relative term 2β(β−1)k̂/(m̂λ²) = {} ≥ 1",
                    var_name(v),
                    n(a)
                )
            } else {
                format!(
                    "the minimum bias for `{}` is {} N {eq}: ({} N + {} N·s/m × {} m/s) / (1 − {})",
                    var_name(v),
                    n((e0 + e1 * speed) / (1.0 - a)),
                    n(e0),
                    n(e1),
                    n(speed),
                    n(a)
                )
            }
        }
        Kind::PlantForce => match &inp.friction {
            Some(d) => format!(
                "the plant's force limit {} N bounds the contact force with its friction drag {}·|f_n|",
                n(inp.force_limit),
                n(d.mu)
            ),
            None => format!("the plant's force limit is {} N", n(inp.force_limit)),
        },
        Kind::PlantTorque => format!("the plant's torque limit is {} N·m", n(inp.torque_limit)),
        Kind::DamageForce => {
            let d = &inp.damage[c.index];
            format!(
                "`{}` tolerates at most {} N of contact force",
                d.env,
                n(d.force)
            )
        }
        Kind::DamageTorque => {
            let d = &inp.damage[c.index];
            format!(
                "`{}` tolerates at most {} N·m of contact torque",
                d.env,
                n(d.torque)
            )
        }
        Kind::Stick => {
            let (axes, mu, normal, ..) = &inp.sticks[c.index];
            let names: Vec<&str> = axes.iter().map(|a| ["fx", "fy", "fz"][*a]).collect();
            format!(
                "the contact must not slip: |({})| ≤ {}·|{}|",
                names.join(", "),
                n(*mu),
                ["fx", "fy", "fz"][*normal]
            )
        }
        Kind::JointTorque => {
            let jt = &inp.joint_torques[c.index];
            // the torque per unit of each commanded row
            let per: Vec<String> = inp
                .vars
                .iter()
                .map(|v| (super::inputs::dot6(&jt.a, &v.w), v))
                .filter(|(k, _)| k.abs() > 1e-12)
                .map(|(k, v)| format!("{} N·m per {} of `{}`", n(k.abs()), unit_of(v), var_name(v)))
                .collect();
            format!(
                "{}'s torque limit is {} N·m, and at q = {} holding the bias takes {}{}",
                jt.name,
                n(jt.limit),
                crate::model::text::fmt_degrees(&jt.configuration),
                per.join(", "),
                if jt.g.abs() > 1e-12 {
                    format!(" plus {} N·m of gravity", n(jt.g))
                } else {
                    String::new()
                }
            )
        }
        Kind::CamOut => {
            let cam = &inp.cam[c.index];
            format!(
                "the bit cams out of `{}` unless the axial force is at least {} N ({} N·m / {} m)",
                cam.env,
                n(cam.min_axial),
                n(cam.torque),
                n(cam.radius)
            )
        }
    }
}

/// The reports, with an arm joint's torque rows (one per configuration the
/// phase visits) reduced to the tightest of each joint, in place of its first.
fn tightest_joints<'c>(
    inp: &Inputs,
    reports: impl Iterator<Item = (&'c Con, ConstraintReport)>,
) -> Vec<ConstraintReport> {
    let mut out: Vec<ConstraintReport> = Vec::new();
    // per joint: where its report is in `out`
    let mut slot: Vec<Option<usize>> = Vec::new();
    for (c, r) in reports {
        if c.kind != Kind::JointTorque {
            out.push(r);
            continue;
        }
        let j = inp.joint_torques[c.index].joint;
        if slot.len() <= j {
            slot.resize(j + 1, None);
        }
        match slot[j] {
            Some(k) if out[k].value / out[k].limit >= r.value / r.limit => {}
            Some(k) => out[k] = r,
            None => {
                slot[j] = Some(out.len());
                out.push(r);
            }
        }
    }
    out
}

fn report(inp: &Inputs, c: &Con, y: &[f64], file: &SourceFile) -> ConstraintReport {
    let (value, limit) = evaluate(inp, c, y);
    let active = match c.kind {
        Kind::Exact => true,
        _ => (value - limit).abs() <= 1e-5 * limit.abs().max(1.0),
    };
    ConstraintReport {
        kind: c.kind,
        text: describe(inp, c),
        source: source_text(file, c.span),
        line: line(file, c.span),
        value,
        limit,
        active: active && value.is_finite(),
    }
}

fn safe_speeds(inp: &Inputs, upper: &[f64]) -> Vec<SafeSpeed> {
    inp.motions
        .iter()
        .enumerate()
        .map(|(j, m)| {
            let mut max = f64::INFINITY;
            for (i, u) in inp.unilateral.iter().enumerate() {
                let dir = inp.vars[u.var].direction;
                let c = coupling(m, &dir);
                let (a, e0, e1) = u.bound.coefficients(inp.lambda);
                if c * e1 <= 1e-12 {
                    continue;
                }
                let others: f64 = inp
                    .motions
                    .iter()
                    .enumerate()
                    .filter(|(h, _)| *h != j)
                    .map(|(_, o)| coupling(o, &dir) * o.speed)
                    .sum();
                let v = ((1.0 - a) * upper[i] - e0 - e1 * others) / (e1 * c);
                max = max.min(v.max(0.0));
            }
            SafeSpeed {
                motion: m.text.clone(),
                commanded: m.speed,
                max,
            }
        })
        .collect()
}

/// max s·y_k over the constraints without unilateral i's minimum bias (∞ when
/// unbounded), to 1 nN like the bias.
fn largest_push(inp: &Inputs, i: usize) -> f64 {
    let u = &inp.unilateral[i];
    let mut t = inp.clone();
    t.unilateral.remove(i);
    let (mut p, ..) = t.build();
    let s = inp.vars[u.var].sign.unwrap_or(1.0);
    p.P = vec![vec![0.0; p.n()]; p.n()];
    p.q = vec![0.0; p.n()];
    p.q[u.var] = -s;
    match qp::solve(&p) {
        Status::Solved { x, .. } => s * nano(x[u.var]),
        Status::Unbounded => f64::INFINITY,
        _ => f64::NAN,
    }
}
