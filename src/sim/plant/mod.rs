//! The plants behind one interface: the Cartesian rigid body ([`rigid`]) and
//! the two-link arm ([`two_link`]). A tick's command is turned into a held
//! actuation (a world wrench, or joint torques by (7-34)) and saturated at the
//! plant's limits; the plant is then stepped under it and the contact force.

mod rigid;
mod two_link;

pub(super) use rigid::{Body, Inertial};
pub(super) use two_link::{Trig, TwoLink};

use super::control::Command;
use super::env::Tip;
use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3, Vector6};

pub(super) enum Plant {
    Rigid {
        body: Body,
        inertial: Inertial,
    },
    /// The arm moves in the plane z = `z`; its tool turns about z with q₁ + q₂.
    Arm {
        arm: TwoLink,
        z: f64,
        q0: UnitQuaternion<f64>,
        angle0: f64,
        /// sin and cos of `angle0`, and the tool's axis at the start (q0·z).
        angle0_sc: (f64, f64),
        axis0: Vector3<f64>,
    },
}

/// What is held over a control tick.
#[derive(Clone, Copy, Debug)]
pub(super) enum Actuation {
    /// World force and torque at the tip.
    Wrench(Vector3<f64>, Vector3<f64>),
    /// Joint torques.
    Joints(Vector2<f64>),
}

fn saturate(v: Vector3<f64>, lim: f64) -> Vector3<f64> {
    // compared squared: the square root only when the limit is hit
    let n2 = v.norm_squared();
    if lim.is_finite() && n2 > lim * lim {
        v * (lim / n2.sqrt())
    } else {
        v
    }
}

impl Plant {
    /// The tool as the environments see it (one evaluation of the arm's
    /// kinematics).
    pub(super) fn tip(&self) -> Tip {
        match self {
            Plant::Rigid { body, .. } => Tip {
                p: body.p,
                v: body.v,
                w: body.w,
                axis: body.q * Vector3::z(),
            },
            Plant::Arm { arm, .. } => self.arm_tip(arm, &arm.trig()),
        }
    }

    fn arm_tip(&self, arm: &TwoLink, t: &Trig) -> Tip {
        let Plant::Arm {
            z,
            angle0_sc,
            axis0: a0,
            ..
        } = self
        else {
            unreachable!("arm_tip is called for the arm only")
        };
        let p = arm.tip_at(t);
        let v = arm.jacobian_at(t) * arm.qd;
        // the tool turns about z with q₁ + q₂ from its start angle0
        let (sa, ca) = *angle0_sc;
        let (s, c) = (t.s12 * ca - t.c12 * sa, t.c12 * ca + t.s12 * sa);
        Tip {
            p: Vector3::new(p.x, p.y, *z),
            v: Vector3::new(v.x, v.y, 0.0),
            w: Vector3::new(0.0, 0.0, arm.qd[0] + arm.qd[1]),
            axis: Vector3::new(c * a0.x - s * a0.y, s * a0.x + c * a0.y, a0.z),
        }
    }

    pub(super) fn p(&self) -> Vector3<f64> {
        match self {
            Plant::Rigid { body, .. } => body.p,
            Plant::Arm { arm, z, .. } => {
                let t = arm.tip();
                Vector3::new(t.x, t.y, *z)
            }
        }
    }

    pub(super) fn q(&self) -> UnitQuaternion<f64> {
        match self {
            Plant::Rigid { body, .. } => body.q,
            Plant::Arm {
                arm, q0, angle0, ..
            } => {
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), arm.q[0] + arm.q[1] - angle0)
                    * q0
            }
        }
    }

    pub(super) fn energy(&self) -> f64 {
        match self {
            Plant::Rigid { body, inertial } => body.energy(inertial),
            Plant::Arm { arm, .. } => arm.energy(),
        }
    }

    pub(super) fn is_finite(&self) -> bool {
        match self {
            Plant::Rigid { body, .. } => body.is_finite(),
            Plant::Arm { arm, .. } => arm.is_finite(),
        }
    }

    /// The estimated inertia at the tip for forces, world axes: (J Ĥ⁻¹ Jᵀ)⁻¹ of
    /// the arm in its plane (7-29), with the total estimated mass out of it;
    /// `None` for the rigid body (its m̂ applies) and at a singularity.
    pub(super) fn tip_inertia(&self) -> Option<Matrix3<f64>> {
        let Plant::Arm { arm, .. } = self else {
            return None;
        };
        let t = arm.trig();
        let j = arm.jacobian_at(&t);
        let lam =
            (j * arm.inertia_at(arm.m_hat, &t).try_inverse()? * j.transpose()).try_inverse()?;
        if j.determinant().abs() < 1e-6 {
            return None;
        }
        let total = arm.m_hat[0] + arm.m_hat[1];
        Some(Matrix3::new(
            lam[(0, 0)],
            lam[(0, 1)],
            0.0,
            lam[(1, 0)],
            lam[(1, 1)],
            0.0,
            0.0,
            0.0,
            total,
        ))
    }

    /// The lightest effective mass at the tip \[kg\], for the step size: the
    /// body's mass, or for the arm m₂/4 (link 2 turning about joint 2 moves its
    /// midpoint mass at half the tip's speed).
    pub(super) fn lightest_mass(&self) -> f64 {
        match self {
            Plant::Rigid { inertial, .. } => inertial.mass,
            Plant::Arm { arm, .. } => arm.m[1] / 4.0,
        }
    }

    /// Turn a command (compliance frame, axes `rc`) into what is held over the
    /// tick, saturated; and the Cartesian wrench that stands for it (frame).
    pub(super) fn actuate(
        &self,
        cmd: &Command,
        rc: &Matrix3<f64>,
        force_limit: f64,
        torque_limit: f64,
    ) -> (Actuation, Vector6<f64>) {
        let world =
            |v: &Vector6<f64>, off: usize| rc * Vector3::new(v[off], v[off + 1], v[off + 2]);
        match self {
            Plant::Rigid { .. } => {
                let f = saturate(world(&cmd.wrench, 0), force_limit);
                let t = saturate(world(&cmd.wrench, 3), torque_limit);
                let (fc, tc) = (rc.transpose() * f, rc.transpose() * t);
                (
                    Actuation::Wrench(f, t),
                    Vector6::new(fc.x, fc.y, fc.z, tc.x, tc.y, tc.z),
                )
            }
            Plant::Arm { arm, .. } => {
                let u = world(&cmd.accel, 0);
                let f = world(&cmd.force, 0);
                let tau = arm.clamp(arm.torque(&u.xy(), &f.xy()));
                (Actuation::Joints(tau), cmd.wrench)
            }
        }
    }

    /// One leapfrog step under the held actuation and the contact wrench, which
    /// `contact` evaluates (world force and torque at the tip) at the start and
    /// after the drift: kick ½dt, drift dt, kick ½dt. Returns the tip at the
    /// start of the step (what the environments advance from).
    pub(super) fn leapfrog(
        &mut self,
        a: &Actuation,
        dt: f64,
        mut contact: impl FnMut(&Tip) -> (Vector3<f64>, Vector3<f64>),
    ) -> Tip {
        let mut start = None;
        for half in 0..2 {
            let trig = match self {
                Plant::Arm { arm, .. } => Some(arm.trig()),
                Plant::Rigid { .. } => None,
            };
            let tip = match (&*self, &trig) {
                (Plant::Arm { arm, .. }, Some(t)) => self.arm_tip(arm, t),
                _ => self.tip(),
            };
            let (f, t) = contact(&tip);
            start.get_or_insert(tip);
            match (&mut *self, a) {
                (Plant::Rigid { body, inertial }, Actuation::Wrench(fa, ta)) => {
                    body.kick(inertial, &(fa + f), &(ta + t), 0.5 * dt);
                    if half == 0 {
                        body.drift(dt);
                    }
                }
                (Plant::Arm { arm, .. }, Actuation::Joints(tau)) => {
                    // a torque about z at the tip loads both joints
                    let trig = trig.unwrap_or_else(|| arm.trig());
                    arm.kick_at(&trig, &(tau + Vector2::new(t.z, t.z)), &f.xy(), 0.5 * dt);
                    if half == 0 {
                        arm.drift(dt);
                    }
                }
                _ => {}
            }
        }
        start.unwrap_or_else(|| self.tip())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_no_control_and_no_damping_plant_and_contact_energy_is_conserved() {
        // a 0.1 kg body bouncing on a 1e7 N/m wall (the stiffest case) with leapfrog at ω·dt = 0.2
        use crate::sim::env::HalfSpace;
        let wall = HalfSpace {
            point: nalgebra::Vector3::zeros(),
            normal: nalgebra::Vector3::z(),
            k: 1e7,
            c: 0.0,
            mu: 0.0,
        };
        let mut plant = Plant::Rigid {
            body: Body::at_rest(
                nalgebra::Vector3::new(0.0, 0.0, 1e-4),
                nalgebra::UnitQuaternion::identity(),
            ),
            inertial: Inertial {
                mass: 0.1,
                inertia: nalgebra::Matrix3::identity() * 1e-5,
            },
        };
        if let Plant::Rigid { body, .. } = &mut plant {
            body.v = nalgebra::Vector3::new(0.0, 0.0, -0.1);
        }
        let energy = |p: &Plant| {
            let depth = (-p.p().z).max(0.0);
            p.energy() + 0.5 * wall.k * depth * depth
        };
        let e0 = energy(&plant);
        let dt = 0.2 / (1e7f64 / 0.1).sqrt();
        let held = Actuation::Wrench(nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros());
        let mut worst: f64 = 0.0;
        for _ in 0..200_000 {
            plant.leapfrog(&held, dt, |tip| {
                (
                    wall.contact(&tip.p, &tip.v).force,
                    nalgebra::Vector3::zeros(),
                )
            });
            worst = worst.max((energy(&plant) - e0).abs());
        }
        // second order: the energy error stays bounded at O((ω dt)²), it does not drift
        assert!(worst < 0.02 * e0, "energy error {worst} of {e0}");
    }
}
