//! The plants behind one interface: the Cartesian rigid body ([`rigid`]), the
//! two-link arm ([`two_link`]) and a URDF serial arm ([`serial`]). A tick's command is turned into a held
//! actuation (a world wrench, or joint torques by (7-34)) and saturated at the
//! plant's limits, plus the robot's own gravity compensation with its model
//! (m̂ g, ĝ(q), and the tool's weight); the integrator then asks the plant for
//! its accelerations under the actuation, the wrench at its tip and gravity.

mod rigid;
mod serial;
mod two_link;

pub(crate) use rigid::{Body, Inertial};
pub(crate) use serial::Serial;
pub(crate) use two_link::{Trig, TwoLink};

use crate::dynamics::snapshot::JointVector;

use super::control::Command;
use super::mechanism::element;
use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3, Vector6};

#[derive(Clone, Debug)]
pub(crate) enum Plant {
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
    /// A serial arm from its description.
    Serial(Box<Serial>),
}

/// What is held over a control tick.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Actuation {
    /// World force and torque at the tip.
    Wrench(Vector3<f64>, Vector3<f64>),
    /// Joint torques.
    Joints(Vector2<f64>),
    /// A serial arm's joint torques.
    Torques(JointVector),
}

/// The plant's accelerations at one state.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Accel {
    /// Linear and angular, world.
    Rigid(Vector3<f64>, Vector3<f64>),
    /// q̈.
    Arm(Vector2<f64>),
    /// A serial arm's q̈ and its tip's [a; α] (world).
    Serial(JointVector, Vector6<f64>),
}

impl Accel {
    /// self + d.
    pub(crate) fn plus(&self, d: &Accel) -> Accel {
        match (self, d) {
            (Accel::Rigid(l, r), Accel::Rigid(dl, dr)) => Accel::Rigid(l + dl, r + dr),
            (Accel::Arm(q), Accel::Arm(dq)) => Accel::Arm(q + dq),
            (Accel::Serial(q, x), Accel::Serial(dq, dx)) => Accel::Serial(q + dq, x + dx),
            _ => *self,
        }
    }
}

/// The plant's velocities (to correct from at a step's end).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Velocity {
    Rigid(Vector3<f64>, Vector3<f64>),
    Arm(Vector2<f64>),
    /// q̇, and the tip's v and ω.
    Serial(JointVector, Vector3<f64>, Vector3<f64>),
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
    /// The tool as the environments (or the wrist) see it: the tip, one
    /// evaluation of the arm's kinematics.
    #[inline]
    pub(crate) fn tip(&self) -> element::Body {
        match self {
            Plant::Rigid { body, .. } => element::Body {
                p: body.p,
                v: body.v,
                w: body.w,
                q: body.q,
                axis: body.q * Vector3::z(),
            },
            Plant::Arm { arm, .. } => self.arm_tip(arm, &arm.trig()),
            Plant::Serial(s) => element::Body {
                p: s.tip.p,
                v: s.tip.v,
                w: s.tip.w,
                q: s.tip.q,
                axis: s.tip.q * Vector3::z(),
            },
        }
    }

    fn arm_tip(&self, arm: &TwoLink, t: &Trig) -> element::Body {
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
        element::Body {
            p: Vector3::new(p.x, p.y, *z),
            v: Vector3::new(v.x, v.y, 0.0),
            w: Vector3::new(0.0, 0.0, arm.qd[0] + arm.qd[1]),
            q: self.q(),
            axis: Vector3::new(c * a0.x - s * a0.y, s * a0.x + c * a0.y, a0.z),
        }
    }

    pub(crate) fn p(&self) -> Vector3<f64> {
        match self {
            Plant::Rigid { body, .. } => body.p,
            Plant::Arm { arm, z, .. } => {
                let t = arm.tip();
                Vector3::new(t.x, t.y, *z)
            }
            Plant::Serial(s) => s.tip.p,
        }
    }

    pub(crate) fn q(&self) -> UnitQuaternion<f64> {
        match self {
            Plant::Rigid { body, .. } => body.q,
            Plant::Arm {
                arm, q0, angle0, ..
            } => {
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), arm.q[0] + arm.q[1] - angle0)
                    * q0
            }
            Plant::Serial(s) => s.tip.q,
        }
    }

    /// Kinetic energy \[J\].
    pub(crate) fn energy(&self) -> f64 {
        match self {
            Plant::Rigid { body, inertial } => body.energy(inertial),
            Plant::Arm { arm, .. } => arm.energy(),
            Plant::Serial(s) => s.energy(),
        }
    }

    pub(crate) fn is_finite(&self) -> bool {
        match self {
            Plant::Rigid { body, .. } => body.is_finite(),
            Plant::Arm { arm, .. } => arm.is_finite(),
            Plant::Serial(s) => s.is_finite(),
        }
    }

    /// The estimated mobility at the tip for forces, world axes: Λ̂⁻¹ = J Ĥ⁻¹ Jᵀ
    /// of the arm in its plane (7-29), with the total estimated mass out of it;
    /// a unit tip force along d accelerates the tip by Λ̂⁻¹ d. `None` for the
    /// rigid body (its m̂ applies) and at a singularity.
    pub(crate) fn tip_mobility(&self) -> Option<Matrix3<f64>> {
        match self {
            Plant::Arm { arm, .. } => {
                crate::kernel::two_link::mobility(arm.l, arm.m_hat, &arm.trig())
            }
            Plant::Serial(s) => Some(s.held.mobility_hat.fixed_view::<3, 3>(0, 0).into_owned()),
            Plant::Rigid { .. } => None,
        }
    }

    /// The true mobility at the tip (world, [v; ω]): the serial arm's
    /// J H⁻¹ Jᵀ at its current configuration; `None` for the other plants.
    pub(crate) fn true_mobility(&self) -> Option<nalgebra::Matrix6<f64>> {
        match self {
            Plant::Serial(s) => Some(s.held.mobility),
            _ => None,
        }
    }

    /// The estimated mobility for torques about the tip (world): the serial
    /// arm's angular block of J Ĥ⁻¹ Jᵀ; `None` for the other plants (their
    /// declared inertia applies).
    pub(crate) fn tip_rot_mobility(&self) -> Option<Matrix3<f64>> {
        match self {
            Plant::Serial(s) => Some(s.held.mobility_hat.fixed_view::<3, 3>(3, 3).into_owned()),
            _ => None,
        }
    }

    /// The lightest effective mass at the tip \[kg\], for the step size: the
    /// body's mass, or the arm's lightest over every configuration and
    /// direction ([`crate::kernel::two_link::lightest_mass`]).
    pub(crate) fn lightest_mass(&self) -> f64 {
        match self {
            Plant::Rigid { inertial, .. } => inertial.mass,
            Plant::Arm { arm, .. } => crate::kernel::two_link::lightest_mass(arm.m),
            // at the start's configuration: ω·h = 0.2 is a tenth of the
            // scheme's stability limit, which covers a tip 100× lighter
            Plant::Serial(s) => s.lightest().0,
        }
    }

    /// The smallest rotational inertia at the tip [kg·m²] (for the step size).
    pub(crate) fn smallest_inertia(&self) -> f64 {
        match self {
            Plant::Rigid { inertial, .. } => {
                let i = &inertial.inertia;
                i[(0, 0)].min(i[(1, 1)]).min(i[(2, 2)])
            }
            Plant::Arm { arm, .. } => arm.m[1] * arm.l[1] * arm.l[1] / 4.0,
            Plant::Serial(s) => s.lightest().1,
        }
    }

    /// Turn a command (compliance frame, axes `rc`) into what is held over the
    /// tick, saturated, plus the robot's gravity compensation `hold_up` (a
    /// world force at the tip: −(m̂ + tool) g); and the Cartesian wrench that
    /// stands for the command (frame).
    #[inline]
    pub(crate) fn actuate(
        &mut self,
        cmd: &Command,
        rc: &Matrix3<f64>,
        force_limit: f64,
        torque_limit: f64,
        hold_up: &Vector3<f64>,
    ) -> (Actuation, Vector6<f64>) {
        let world =
            |v: &Vector6<f64>, off: usize| rc * Vector3::new(v[off], v[off + 1], v[off + 2]);
        match self {
            Plant::Rigid { .. } => {
                let f = saturate(world(&cmd.wrench, 0), force_limit);
                let t = saturate(world(&cmd.wrench, 3), torque_limit);
                let (fc, tc) = (rc.transpose() * f, rc.transpose() * t);
                (
                    Actuation::Wrench(f + hold_up, t),
                    Vector6::new(fc.x, fc.y, fc.z, tc.x, tc.y, tc.z),
                )
            }
            Plant::Arm { arm, .. } => {
                let f = world(&cmd.force, 0) + hold_up;
                let tau = if cmd.force_only {
                    arm.clamp(arm.force_torque(&f.xy()))
                } else {
                    let u = world(&cmd.accel, 0);
                    arm.clamp(arm.torque(&u.xy(), &f.xy()))
                };
                (Actuation::Joints(tau), cmd.wrench)
            }
            Plant::Serial(s) => {
                let f = world(&cmd.force, 0) + hold_up;
                let t = world(&cmd.force, 3);
                let f6 = Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z);
                let (ua, ur) = (world(&cmd.accel, 0), world(&cmd.accel, 3));
                let u = Vector6::new(ua.x, ua.y, ua.z, ur.x, ur.y, ur.z);
                let tau = s.clamp(s.torque(&u, &f6, cmd.force_only));
                s.set_torque(tau);
                (Actuation::Torques(tau), cmd.wrench)
            }
        }
    }

    /// The accelerations under the held actuation, a world force `f` at the tip
    /// and a torque `t` about it, and gravity `g`.
    #[inline]
    pub(crate) fn accel(
        &self,
        held: &Actuation,
        f: &Vector3<f64>,
        t: &Vector3<f64>,
        g: &Vector3<f64>,
    ) -> Accel {
        match (self, held) {
            (Plant::Rigid { body, inertial }, Actuation::Wrench(fa, ta)) => {
                let (a, alpha) = body.accel(inertial, &(fa + f + g * inertial.mass), &(ta + t));
                Accel::Rigid(a, alpha)
            }
            (Plant::Arm { arm, .. }, Actuation::Joints(tau)) => {
                // a torque about z at the tip loads both joints
                let trig = arm.trig();
                Accel::Arm(arm.accel_at(&trig, &(tau + Vector2::new(t.z, t.z)), &f.xy()))
            }
            (Plant::Serial(s), Actuation::Torques(_)) => {
                // the held torques are the serial arm's (set by `actuate`)
                let (qdd, tip) = s.accel(&Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z));
                Accel::Serial(qdd, tip)
            }
            _ => unreachable!("a plant is actuated as it is"),
        }
    }

    /// What replacing the held actuation `old` by `new` changes in the
    /// accelerations (they are linear in it): a new tick's actuation is added
    /// to the last evaluation without evaluating the contacts again.
    pub(crate) fn actuation_delta(&self, new: &Actuation, old: &Actuation) -> Accel {
        match (self, new, old) {
            (
                Plant::Rigid { body, inertial },
                Actuation::Wrench(f1, t1),
                Actuation::Wrench(f0, t0),
            ) => {
                let dt = t1 - t0;
                let alpha = if dt == Vector3::zeros() {
                    Vector3::zeros()
                } else {
                    let still = Body {
                        w: Vector3::zeros(),
                        ..body.clone()
                    };
                    still.accel(inertial, &Vector3::zeros(), &dt).1
                };
                Accel::Rigid((f1 - f0) / inertial.mass, alpha)
            }
            (Plant::Arm { arm, .. }, Actuation::Joints(t1), Actuation::Joints(t0)) => {
                let m = arm.inertia_at(arm.m, &arm.trig());
                Accel::Arm(
                    m.try_inverse()
                        .map_or(Vector2::zeros(), |inv| inv * (t1 - t0)),
                )
            }
            (Plant::Serial(s), Actuation::Torques(t1), Actuation::Torques(t0)) => {
                let (dq, dx) = s.torque_delta(&(t1 - t0));
                Accel::Serial(dq, dx)
            }
            _ => unreachable!("a plant is actuated as it is"),
        }
    }

    pub(crate) fn velocity(&self) -> Velocity {
        match self {
            Plant::Rigid { body, .. } => Velocity::Rigid(body.v, body.w),
            Plant::Arm { arm, .. } => Velocity::Arm(arm.qd),
            Plant::Serial(s) => Velocity::Serial(s.qd, s.tip.v, s.tip.w),
        }
    }

    /// Positions to the step's end and velocities predicted there.
    #[inline]
    pub(crate) fn drift(&mut self, h: f64, a: &Accel) {
        match (self, a) {
            (Plant::Rigid { body, .. }, Accel::Rigid(lin, ang)) => body.drift(h, lin, ang),
            (Plant::Arm { arm, .. }, Accel::Arm(qdd)) => {
                arm.q += arm.qd * h + qdd * (0.5 * h * h);
                arm.qd += qdd * h;
            }
            (Plant::Serial(s), Accel::Serial(qdd, tip)) => s.drift(h, qdd, tip),
            _ => {}
        }
    }

    /// The velocities at the step's end: v₀ + ½h (a₀ + a₁).
    #[inline]
    pub(crate) fn correct(&mut self, v0: &Velocity, h: f64, a0: &Accel, a1: &Accel) {
        match (self, v0, a0, a1) {
            (
                Plant::Rigid { body, .. },
                Velocity::Rigid(v, w),
                Accel::Rigid(l0, r0),
                Accel::Rigid(l1, r1),
            ) => {
                body.v = v + (l0 + l1) * (0.5 * h);
                body.w = w + (r0 + r1) * (0.5 * h);
            }
            (Plant::Arm { arm, .. }, Velocity::Arm(qd), Accel::Arm(a0), Accel::Arm(a1)) => {
                arm.qd = qd + (a0 + a1) * (0.5 * h);
            }
            (
                Plant::Serial(s),
                Velocity::Serial(qd, v, w),
                Accel::Serial(q0, x0),
                Accel::Serial(q1, x1),
            ) => {
                s.qd = qd + (q0 + q1) * (0.5 * h);
                let x = (x0 + x1) * (0.5 * h);
                s.tip.v = v + Vector3::new(x[0], x[1], x[2]);
                s.tip.w = w + Vector3::new(x[3], x[4], x[5]);
            }
            _ => {}
        }
    }
}
