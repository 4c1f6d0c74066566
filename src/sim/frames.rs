//! Moving compliance frames: each phase's frame turns as its rule says,
//! resolved once before the run (no name is looked up in the tick).
//!
//! - fixed: R = R₀;
//! - with the tool: R = (q q₀⁻¹) R₀, the tool's rotation since the start;
//! - with a crank or a hinge: R(θ) = Rot(axis, θ − θ₀) R₀;
//! - on a surface (Example 7-1): about the curve plane's normal by the change
//!   of the tangent angle atan2(y', x') at the contact.

use super::env::Env;
use crate::model::artifact::{AxesRule, CompiledTask, CrankSpec, EnvSpec, FrameId, HingeSpec};
use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};

enum Turn {
    Fixed,
    Tool,
    Surface {
        env: usize,
        s0: f64,
        axis: Unit<Vector3<f64>>,
    },
    Crank {
        env: usize,
        theta0: f64,
        axis: Unit<Vector3<f64>>,
    },
}

/// A phase's frame: its index, start rotation (columns: frame axes in world) and turn.
pub(crate) struct MovingFrame {
    pub(crate) frame: FrameId,
    rc0: Matrix3<f64>,
    turn: Turn,
}

impl MovingFrame {
    pub(crate) fn new(task: &CompiledTask, frame: FrameId) -> MovingFrame {
        let f = &task.frames[frame.0];
        let unit = |a: &[f64; 3]| Unit::new_normalize(Vector3::from(*a));
        let turn = match &f.axes_rule {
            AxesRule::Fixed => Turn::Fixed,
            AxesRule::Tool { .. } => Turn::Tool,
            AxesRule::Surface { environment, axis } => match &task.environments[environment.0].spec
            {
                EnvSpec::Surface(sf) => Turn::Surface {
                    env: environment.0,
                    s0: sf.start,
                    axis: unit(axis),
                },
                _ => Turn::Fixed,
            },
            AxesRule::Revolute { environment, axis } => {
                match &task.environments[environment.0].spec {
                    EnvSpec::Crank(CrankSpec { angle, .. })
                    | EnvSpec::Hinge(HingeSpec { angle, .. }) => Turn::Crank {
                        env: environment.0,
                        theta0: *angle,
                        axis: unit(axis),
                    },
                    _ => Turn::Fixed,
                }
            }
        };
        MovingFrame {
            frame,
            rc0: Matrix3::from_fn(|i, j| f.rotation[j][i]),
            turn,
        }
    }

    /// The frame's axes now (columns in world), for the tool's orientation
    /// `q` (started at `q0`) and the environments' states.
    pub(crate) fn rotation(
        &self,
        q: UnitQuaternion<f64>,
        q0: UnitQuaternion<f64>,
        envs: &[Env],
    ) -> Matrix3<f64> {
        let rc0 = self.rc0;
        match self.turn {
            Turn::Fixed => rc0,
            Turn::Tool => (q * q0.inverse()).to_rotation_matrix().into_inner() * rc0,
            Turn::Surface { env, s0, axis } => match &envs[env] {
                Env::Surface(sf) => {
                    let turn = sf.tangent_angle(sf.s.get()) - sf.tangent_angle(s0);
                    Rotation3::from_axis_angle(&axis, turn).into_inner() * rc0
                }
                _ => rc0,
            },
            Turn::Crank { env, theta0, axis } => match &envs[env] {
                Env::Revolute(r) => {
                    Rotation3::from_axis_angle(&axis, r.joint.q - theta0).into_inner() * rc0
                }
                _ => rc0,
            },
        }
    }
}
