//! Fixes for an infeasible bias problem: for each number the user controls
//! in the conflict (a range bound, an exact value, a limit, a commanded
//! speed, the force bandwidth), the value at which the problem becomes
//! feasible, found by bisection on re-solves.

use super::build::Con;
use super::inputs::{Inputs, VarSet, coupling};
use super::report::{describe, var_name};
use super::{Conflicting, Infeasible, MinBiasSource};
use crate::model::bias::Kind;
use crate::model::task::Phase;
use crate::model::text::fmt_num;
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug)]
enum Knob {
    RangeMax(usize),
    RangeMin(usize),
    Exact(usize),
    ForceLimit,
    TorqueLimit,
    DamageForce(usize),
    DamageTorque(usize),
    Speed(usize),
    Bandwidth,
    /// The arm joint's torque limit (every configuration's row of it).
    JointTorque(usize),
}

impl Knob {
    fn get(self, inp: &Inputs) -> f64 {
        match self {
            Knob::RangeMax(k) => match inp.vars[k].set {
                VarSet::Range { max, .. } => max,
                VarSet::Exact(x) => x,
            },
            Knob::RangeMin(k) => match inp.vars[k].set {
                VarSet::Range { min, .. } => min,
                VarSet::Exact(x) => x,
            },
            Knob::Exact(k) => match inp.vars[k].set {
                VarSet::Exact(x) => x,
                VarSet::Range { min, .. } => min,
            },
            Knob::ForceLimit => inp.force_limit,
            Knob::TorqueLimit => inp.torque_limit,
            Knob::DamageForce(i) => inp.damage[i].force,
            Knob::DamageTorque(i) => inp.damage[i].torque,
            Knob::Speed(i) => inp.motions[i].speed,
            Knob::Bandwidth => inp.lambda / (2.0 * PI),
            Knob::JointTorque(j) => inp
                .joint_torques
                .iter()
                .find(|t| t.joint == j)
                .map_or(f64::INFINITY, |t| t.limit),
        }
    }

    fn set(self, inp: &mut Inputs, x: f64) {
        match self {
            Knob::RangeMax(k) => {
                if let VarSet::Range { max, .. } = &mut inp.vars[k].set {
                    *max = x
                }
            }
            Knob::RangeMin(k) => {
                if let VarSet::Range { min, .. } = &mut inp.vars[k].set {
                    *min = x
                }
            }
            Knob::Exact(k) => inp.vars[k].set = VarSet::Exact(x),
            Knob::ForceLimit => inp.force_limit = x,
            Knob::TorqueLimit => inp.torque_limit = x,
            Knob::DamageForce(i) => inp.damage[i].force = x,
            Knob::DamageTorque(i) => inp.damage[i].torque = x,
            Knob::Speed(i) => inp.motions[i].speed = x,
            Knob::Bandwidth => inp.lambda = 2.0 * PI * x,
            Knob::JointTorque(j) => {
                for t in inp.joint_torques.iter_mut().filter(|t| t.joint == j) {
                    t.limit = x;
                }
            }
        }
    }

    /// Does raising the knob help? (Otherwise lowering does.)
    fn raise(self, inp: &Inputs) -> bool {
        match self {
            Knob::RangeMin(_) | Knob::Speed(_) => false,
            // an exact value moves towards the side the unilateral bound wants
            Knob::Exact(k) => inp.vars[k].sign.unwrap_or(1.0) > 0.0,
            _ => true,
        }
    }

    fn text(self, inp: &Inputs, x: f64) -> String {
        let n = |x: f64| fmt_num(x);
        match self {
            Knob::RangeMax(k) => format!(
                "allow `{}` up to at least {} N (`{}`)",
                var_name(&inp.vars[k]),
                n(x),
                inp.vars[k].text
            ),
            Knob::RangeMin(k) => format!(
                "lower the minimum of `{}` to {} N or less",
                var_name(&inp.vars[k]),
                n(x)
            ),
            Knob::Exact(k) => format!("command `{}` = {} N", var_name(&inp.vars[k]), n(x)),
            Knob::ForceLimit => format!(
                "raise the plant's `limits {{ force }}` to at least {} N",
                n(x)
            ),
            Knob::TorqueLimit => {
                format!(
                    "raise the plant's `limits {{ torque }}` to at least {} N*m",
                    n(x)
                )
            }
            Knob::DamageForce(i) => format!(
                "`{}` would need to tolerate `max_force` {} N",
                inp.damage[i].env,
                n(x)
            ),
            Knob::DamageTorque(i) => format!(
                "`{}` would need to tolerate `max_torque` {} N*m",
                inp.damage[i].env,
                n(x)
            ),
            Knob::Speed(i) => {
                let m = &inp.motions[i];
                if m.angular {
                    format!(
                        "slow `{}` to at most {} rad/s ({} rev/s)",
                        m.text,
                        n(x),
                        n(x / (2.0 * PI))
                    )
                } else {
                    format!("slow `{}` to at most {} mm/s", m.text, n(x * 1e3))
                }
            }
            Knob::Bandwidth => format!(
                "raise `{}` to at least {} Hz (and check TF0503 at that bandwidth)",
                inp.lambda_key,
                n(x)
            ),
            Knob::JointTorque(j) => format!(
                "raise {}'s torque limit (`limits {{ torque }}`) to at least {} N*m",
                inp.joint_torques
                    .iter()
                    .find(|t| t.joint == j)
                    .map_or("the joint", |t| t.name.as_str()),
                n(x)
            ),
        }
    }
}

/// The knob value at which `inp` becomes feasible, if one exists, moving the
/// knob the way it helps ([`Knob::raise`]); an exact value that finds
/// nothing that way is tried the other way too (a force above a joint's or
/// the plant's limit is lowered, one below a minimum bias raised).
fn threshold(inp: &Inputs, knob: Knob) -> Option<f64> {
    let raise = knob.raise(inp);
    threshold_towards(inp, knob, raise).or_else(|| match knob {
        Knob::Exact(_) => threshold_towards(inp, knob, !raise),
        _ => None,
    })
}

fn threshold_towards(inp: &Inputs, knob: Knob, raise: bool) -> Option<f64> {
    let cur = knob.get(inp);
    let at = |x: f64| {
        let mut t = inp.clone();
        knob.set(&mut t, x);
        t.feasible()
    };
    let (mut bad, mut good);
    if raise {
        bad = cur;
        let mut step = cur.abs().max(1.0);
        good = cur + step;
        let mut tries = 0;
        while !at(good) {
            step *= 2.0;
            good = cur + step;
            tries += 1;
            if tries > 40 {
                return None;
            }
        }
    } else if let Knob::Exact(_) = knob {
        // down from the value in growing steps, not below zero (an exact
        // force keeps its sign): the first feasible value found, then bisect
        bad = cur;
        let mut step = cur.abs().max(1e-3) / 64.0;
        loop {
            good = cur - step;
            if good.abs() < 1e-12 || good.signum() != cur.signum() {
                good = 0.0;
                if !at(good) {
                    return None;
                }
                break;
            }
            if at(good) {
                break;
            }
            step *= 2.0;
        }
    } else {
        bad = cur;
        let floor = match knob {
            Knob::Speed(_) => 0.0,
            _ => cur - 1e6_f64.max(cur.abs() * 1e3),
        };
        if !at(floor) {
            return None;
        }
        good = floor;
    }
    for _ in 0..60 {
        let mid = 0.5 * (bad + good);
        if at(mid) {
            good = mid
        } else {
            bad = mid
        }
        if (good - bad).abs() <= 1e-6 * good.abs().max(1e-9) {
            break;
        }
    }
    Some(if good.abs() < 1e-9 { 0.0 } else { good })
}

fn knobs(inp: &Inputs, c: &Con) -> Vec<Knob> {
    match c.kind {
        Kind::Exact => vec![Knob::Exact(c.index)],
        Kind::RangeMax => vec![Knob::RangeMax(c.index)],
        Kind::RangeMin => vec![Knob::RangeMin(c.index)],
        Kind::PlantForce => vec![Knob::ForceLimit],
        Kind::PlantTorque => vec![Knob::TorqueLimit],
        Kind::DamageForce => vec![Knob::DamageForce(c.index)],
        Kind::DamageTorque => vec![Knob::DamageTorque(c.index)],
        Kind::MinBias => {
            let u = &inp.unilateral[c.index];
            let dir = inp.vars[u.var].direction;
            let mut k: Vec<Knob> = inp
                .motions
                .iter()
                .enumerate()
                .filter(|(_, m)| m.speed > 0.0 && coupling(m, &dir) > 1e-12)
                .map(|(i, _)| Knob::Speed(i))
                .collect();
            k.push(Knob::Bandwidth);
            k
        }
        Kind::JointTorque => vec![Knob::JointTorque(inp.joint_torques[c.index].joint)],
        Kind::CamOut | Kind::Stick => vec![],
    }
}

/// The finding of an infeasible phase: its conflict (the requirement, a
/// minimum bias or a cam-out, first), and the fixes of every knob in it.
pub(super) fn infeasible(p: &Phase, inp: &Inputs, cons: &[Con], conflict: &[usize]) -> Infeasible {
    let mut conflict = conflict.to_vec();
    conflict.sort_by_key(|&i| !matches!(cons[i].kind, Kind::MinBias | Kind::CamOut));
    let mut fixes = Vec::new();
    let conflict = conflict
        .iter()
        .map(|&i| {
            let c = &cons[i];
            for knob in knobs(inp, c) {
                if let Some(x) = threshold(inp, knob) {
                    fixes.push(knob.text(inp, x));
                }
            }
            Conflicting {
                kind: c.kind,
                span: c.span,
                text: describe(inp, c),
                min_bias: (c.kind == Kind::MinBias).then(|| {
                    let u = &inp.unilateral[c.index];
                    MinBiasSource {
                        environment: u.environment.clone(),
                        stiffness_span: u.env_span,
                        k_hat: u.bound.k_hat(),
                        m_hat: u.bound.m_hat(),
                    }
                }),
            }
        })
        .collect();
    Infeasible {
        phase: p.name.clone(),
        phase_span: inp.phase_span,
        conflict,
        bandwidth: (
            inp.lambda / (2.0 * PI),
            (inp.lambda_span != inp.phase_span).then_some(inp.lambda_span),
        ),
        drag: inp.friction.as_ref().map(|d| (d.text.clone(), d.span)),
        fixes,
    }
}
