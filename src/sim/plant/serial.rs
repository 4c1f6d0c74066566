//! A serial arm from a URDF description (`plant urdf`, issue 12):
//! H(q)q̈ + C(q, q̇)q̇ + g(q) + τ_f(q̇) = τ + Jᵀ F_E, with end-effector control
//! by (7-34) generalized to n joints.
//!
//! **The arm as its tip sees it, held over a control tick.** At each tick the
//! dynamics are evaluated once at the tick's (q, q̇) ([`Chain::snapshot`]: J,
//! H by CRBA, C q̇ + g by RNEA, J̇q̇): the true arm's (the description with its
//! links scaled by `mass_scale` and the payload at the tip) and the
//! controller's (its estimates), from the same evaluation
//! ([`crate::kernel::serial`]). Within the tick the contact is stepped many
//! times ([`crate::sim::mechanism`]); there the arm's H, C q̇ + g, J and the
//! friction torques are held at the tick's values, so the tip moves as a
//! body of mobility Λ⁻¹ = J H⁻¹ Jᵀ (7-29):
//!
//!   ẍ = J H⁻¹(τ − C q̇ − g − τ_f) + J̇q̇ + Λ⁻¹ w,   q̈ = H⁻¹(τ − C q̇ − g − τ_f) + H⁻¹Jᵀ w,
//!
//! w the wrench at the tip (force and torque about it, world), and the tip
//! and the joints are integrated together with the mechanism's scheme. At the
//! next tick the tip is placed where the joints put it (forward kinematics);
//! the two differ by the third-order terms of the held dynamics over a tick
//! (the arm's own motion is slow against 1 kHz; the contact's fast dynamics
//! are the tip's and stay resolved at every step). Held per tick the arm
//! costs one dynamics evaluation per tick, not per contact step: what makes
//! a stiff contact on a 6-joint arm cheap.
//!
//! **Control.** (7-34) with the model's Λ̂ = (J Ĥ⁻¹ Jᵀ)⁻¹:
//! τ = Jᵀ(Λ̂(u − J̇q̇) + F) + Ĉq̇ + ĝ + Nᵀτ₀, which for a square J is
//! Ĥ J⁻¹(u − J̇q̇) + Ĉq̇ + ĝ + JᵀF; the impedance law (7-5) is τ = JᵀF + ĝ.
//! Λ̂ is inverted with a small Tikhonov term (1e-8 of its trace), which only
//! matters at a singularity, where it bounds Λ̂ instead of letting the motion
//! torques grow without limit. A redundant arm (the Panda) adds a posture
//! damper in the null space of the task, τ₀ = −Ĥ_diag (ω_n²(q − q_start) + 2ω_n q̇)
//! at ω_n = 2π·1 Hz, through the dynamically consistent projector
//! Nᵀ = 1 − Jᵀ J̄ᵀ, J̄ = Ĥ⁻¹JᵀΛ̂, which leaves the tip's dynamics untouched.
//!
//! **Friction and limits.** Viscous D q̇ and Coulomb F_c·tanh(q̇/ε) joint
//! friction (ε = 0.01 rad/s, a regularized sign, so a joint at rest has no
//! chatter), held over the tick. Joint torques are saturated at their limits;
//! a joint past its position limit or faster than its velocity limit stops
//! the robot, as UR's and Franka's controllers do (a protective stop:
//! the run fails with the joint named).

use super::rigid::Body;
use crate::dynamics::Chain;
use crate::dynamics::snapshot::{JointVector, MAX_DOF};
use crate::kernel::serial::{self as arm, Tick, TickModel};
use nalgebra::{Matrix3, UnitQuaternion, Vector3, Vector6};

#[derive(Clone, Debug)]
pub(crate) struct Serial {
    /// Shared: a step that may split at a contact event clones the plant.
    pub chain: std::sync::Arc<Chain>,
    pub n: usize,
    pub model: TickModel,
    pub tau_max: JointVector,
    pub q: JointVector,
    pub qd: JointVector,
    pub q_start: JointVector,
    /// The tool's orientation on the tip link: R_tool = R_tip · offset.
    pub offset: UnitQuaternion<f64>,
    /// The tip (the tool tip), integrated within a tick.
    pub tip: Body,
    /// The tick's dynamics.
    pub held: Tick,
}

/// A rotation matrix as a unit quaternion (Shepperd's closed form, not
/// nalgebra's iterative `from_matrix`: the kinematics' R is orthonormal).
fn rotation(r: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(*r))
}

fn joint_vector(v: &[f64]) -> JointVector {
    JointVector::from_fn(|i, _| v.get(i).copied().unwrap_or(0.0))
}

impl Serial {
    /// The arm at rest at `q`, carrying a tool whose orientation at the start is `tool_q`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        chain: std::sync::Arc<Chain>,
        q: &[f64],
        masses: (f64, f64),
        masses_hat: (f64, f64),
        viscous: &[f64],
        coulomb: &[f64],
        tau_max: &[f64],
        gravity: Vector3<f64>,
        tool_q: UnitQuaternion<f64>,
    ) -> Option<Serial> {
        let n = chain.dof();
        if n == 0 || n > MAX_DOF || q.len() != n {
            return None;
        }
        let model = TickModel {
            masses,
            masses_hat,
            viscous: joint_vector(viscous),
            coulomb: joint_vector(coulomb),
            gravity,
        };
        let q = joint_vector(q);
        let qd = JointVector::zeros();
        let held = Tick::at(&chain, &q, &qd, &model)?;
        let (r_tip, p_tip) = held.snap.tip;
        let offset = rotation(&r_tip).inverse() * tool_q;
        Some(Serial {
            n,
            model,
            tau_max: JointVector::from_fn(|i, _| tau_max.get(i).copied().unwrap_or(f64::INFINITY)),
            q,
            qd,
            q_start: q,
            offset,
            tip: Body::at_rest(p_tip, tool_q),
            held,
            chain,
        })
    }

    /// Evaluate the dynamics at the current (q, q̇) for the tick, place the
    /// tip where the joints put it, and keep the held torques.
    pub(crate) fn refresh(&mut self) {
        if !self
            .held
            .update(&self.chain, &self.q, &self.qd, &self.model)
        {
            // a non-positive-definite H (a non-finite state): the runtime's
            // divergence check ends the run
            return;
        }
        let (r, p) = self.held.snap.tip;
        let twist = self.held.snap.jacobian * self.qd;
        self.tip = Body {
            p,
            q: rotation(&r) * self.offset,
            v: Vector3::new(twist[0], twist[1], twist[2]),
            w: Vector3::new(twist[3], twist[4], twist[5]),
        };
    }

    /// Hold joint torques over the tick.
    pub(crate) fn set_torque(&mut self, tau: JointVector) {
        self.held.set_torque(tau);
    }

    /// (q̈, tip acceleration [a; α]) under the held torques and a tip wrench w.
    #[inline]
    pub(crate) fn accel(&self, w: &Vector6<f64>) -> (JointVector, Vector6<f64>) {
        self.held.accel(w)
    }

    /// What changing the held torques by `d_tau` adds to (q̈, tip acceleration).
    pub(crate) fn torque_delta(&self, d_tau: &JointVector) -> (JointVector, Vector6<f64>) {
        self.held.torque_delta(d_tau)
    }

    /// Saturate at the joint torque limits.
    pub(crate) fn clamp(&self, tau: JointVector) -> JointVector {
        JointVector::from_fn(|i, _| {
            if i < self.n {
                tau[i].clamp(-self.tau_max[i], self.tau_max[i])
            } else {
                0.0
            }
        })
    }

    /// (7-34) for a tip acceleration `u` and a tip wrench `f` (world), or
    /// (7-5) when `force_only` ([`Tick::end_effector_torque`]).
    pub(crate) fn torque(
        &self,
        u: &Vector6<f64>,
        f: &Vector6<f64>,
        force_only: bool,
    ) -> JointVector {
        self.held
            .end_effector_torque(u, f, force_only, Some((&self.q, &self.qd, &self.q_start)))
    }

    /// Positions to the step's end and velocities predicted there.
    #[inline]
    pub(crate) fn drift(&mut self, h: f64, qdd: &JointVector, tip: &Vector6<f64>) {
        self.q += self.qd * h + qdd * (0.5 * h * h);
        self.qd += qdd * h;
        self.tip.drift(
            h,
            &Vector3::new(tip[0], tip[1], tip[2]),
            &Vector3::new(tip[3], tip[4], tip[5]),
        );
    }

    /// Kinetic energy ½ q̇ᵀ H q̇ \[J\] (H held over the tick).
    pub(crate) fn energy(&self) -> f64 {
        let (scale, payload) = self.model.masses;
        let h = arm::inertia(&self.held.snap, scale, payload);
        0.5 * self.qd.dot(&(h * self.qd))
    }

    pub(crate) fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite())
            && self.tip.p.iter().all(|x| x.is_finite())
    }

    /// The first joint past its position limit or faster than its velocity
    /// limit, as a protective stop's reason.
    pub(crate) fn limit_violation(&self) -> Option<String> {
        for (i, b) in self.chain.bodies.iter().enumerate() {
            let (q, qd) = (self.q[i], self.qd[i]);
            if q < b.limits.lower || q > b.limits.upper {
                return Some(format!(
                    "joint `{}` at {:.1} deg left its limits [{:.1}, {:.1}] deg",
                    b.joint,
                    q.to_degrees(),
                    b.limits.lower.to_degrees(),
                    b.limits.upper.to_degrees()
                ));
            }
            if qd.abs() > b.limits.velocity {
                return Some(format!(
                    "joint `{}` at {:.3} rad/s exceeds its velocity limit {:.3} rad/s",
                    b.joint,
                    qd.abs(),
                    b.limits.velocity
                ));
            }
        }
        None
    }

    /// The lightest effective mass and inertia at the tip now.
    pub(crate) fn lightest(&self) -> (f64, f64) {
        arm::lightest(&self.held.mobility)
    }
}
