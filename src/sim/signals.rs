//! The signals guards, aborts and expectations read, and how a condition is
//! decided on them.

use super::trace::{JOINT_SIGNALS, Sample};
use crate::model::axis::VarKind;
use crate::model::task::{Cmp, Condition, JointQuantity, Signal};

/// The signals conditions and expectations read, at one tick: a view of
/// arrays a sample (or the tick being made) holds, copied nowhere.
#[derive(Clone, Copy, Debug)]
pub struct Signals<'a> {
    pub position: &'a [f64; 6],
    pub twist: &'a [f64; 6],
    pub wrench: &'a [f64; 6],
    pub phase_time: f64,
    pub time: f64,
    /// Per environment (the first [`JOINT_SIGNALS`]): its angle and travel.
    pub joints: &'a [[f64; 2]; JOINT_SIGNALS],
    /// The tip's path length since the phase was entered \[m\].
    pub distance: f64,
}

impl<'a> Signals<'a> {
    /// The signals of a sample, in the compliance frame.
    pub fn of(s: &'a Sample) -> Signals<'a> {
        Signals {
            position: &s.frame_position,
            twist: &s.twist,
            wrench: &s.wrench,
            phase_time: s.phase_time,
            time: s.t,
            joints: &s.joints,
            distance: s.distance,
        }
    }

    pub fn value(&self, sig: &Signal) -> f64 {
        let pick = |var: &VarKind| match var {
            VarKind::Position => self.position,
            VarKind::Velocity => self.twist,
            VarKind::Wrench => self.wrench,
        };
        match sig {
            Signal::Axis { var, axis, abs } => {
                let v = pick(var)[*axis];
                if *abs { v.abs() } else { v }
            }
            Signal::Norm { var, first_axis } => {
                let v = pick(var);
                (0..3)
                    .map(|k| v[first_axis + k].powi(2))
                    .sum::<f64>()
                    .sqrt()
            }
            Signal::PhaseTime => self.phase_time,
            Signal::Time => self.time,
            Signal::Distance => self.distance,
            Signal::Joint {
                environment,
                quantity,
            } => self
                .joints
                .get(environment.0)
                .map_or(f64::NAN, |j| match quantity {
                    JointQuantity::Angle => j[0],
                    JointQuantity::Travel => j[1],
                }),
        }
    }
}

pub fn compare(x: f64, cmp: Cmp, v: f64) -> bool {
    use Cmp::*;
    match cmp {
        Lt => x < v,
        Le => x <= v,
        Gt => x > v,
        Ge => x >= v,
    }
}

/// Whether a condition holds at one tick, and its robustness there
/// ([`crate::model::margin`]: positive where it holds strictly, negative
/// where it does not, normalised by each comparison's scale; a signal the
/// tick lacks, NaN, does not hold and is −∞), from one read of each signal.
pub(crate) fn decide(c: &Condition, s: &Signals) -> (bool, f64) {
    match c {
        Condition::Compare { signal, cmp, value } => {
            let x = s.value(signal);
            if x.is_nan() {
                return (false, f64::NEG_INFINITY);
            }
            let scale = crate::model::margin::scale_of(*value, signal);
            let r = match cmp {
                Cmp::Gt | Cmp::Ge => (x - value) / scale,
                Cmp::Lt | Cmp::Le => (value - x) / scale,
            };
            (compare(x, *cmp, *value), r)
        }
        Condition::And { all } => all.iter().fold((true, f64::INFINITY), |(h, r), c| {
            let (ch, cr) = decide(c, s);
            (h && ch, r.min(cr))
        }),
        Condition::Or { any } => any.iter().fold((false, f64::NEG_INFINITY), |(h, r), c| {
            let (ch, cr) = decide(c, s);
            (h || ch, r.max(cr))
        }),
    }
}
