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
//! next tick the dynamics are evaluated again and the joint velocities take
//! the trapezoid of the arm's own accelerations over the tick,
//! q̇ += ½T(a₁ − a₀) (velocity Verlet at the tick's scale), and the tip is
//! placed where the joints put it (forward kinematics). Measured on 0.3 s of
//! the UR5e's free fall against RK4: second order in the control period
//! (orders 1.995 and 1.998, 1.3e-5 rad at 1 kHz), and the tip's re-placement
//! a third-order remainder, 23 nm at 1 kHz (`tests` below). The contact's
//! fast dynamics are the tip's and stay resolved at every step. Held per tick
//! the arm costs one dynamics evaluation per tick, not per contact step:
//! what makes a stiff contact on a 6-joint arm cheap.
//!
//! **Control.** (7-34) with the model's Λ̂ = (J Ĥ⁻¹ Jᵀ)⁻¹:
//! τ = Jᵀ(Λ̂(u − J̇q̇) + F) + Ĉq̇ + ĝ + Nᵀτ₀, which for a square J is
//! Ĥ J⁻¹(u − J̇q̇) + Ĉq̇ + ĝ + JᵀF; the impedance law (7-5) is τ = JᵀF + ĝ.
//! Λ̂ is inverted with a small Tikhonov term (1e-9 of each block's trace), which only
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
    /// Time integrated since the dynamics were evaluated \[s\].
    pub elapsed: f64,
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
            elapsed: 0.0,
        })
    }

    /// Evaluate the dynamics at the current (q, q̇) for the tick, place the
    /// tip where the joints put it, and keep the held torques. The arm's own
    /// accelerations were held over the last tick at its start's value a₀;
    /// with the value a₁ now (same torques, the state the tick ended in, q̇
    /// as predicted) the joint velocities take the trapezoid,
    /// q̇ += ½T(a₁ − a₀): velocity Verlet at the tick's scale, second order
    /// in T for the arm's own dynamics (positions already are:
    /// q₁ = q₀ + T q̇₀ + ½T² a₀).
    pub(crate) fn refresh(&mut self) {
        let before = self.held.free_joint_accel();
        if !self
            .held
            .update(&self.chain, &self.q, &self.qd, &self.model)
        {
            // a non-positive-definite H (a non-finite state): the runtime's
            // divergence check ends the run
            return;
        }
        if self.elapsed > 0.0 {
            self.qd += (self.held.free_joint_accel() - before) * (0.5 * self.elapsed);
            self.elapsed = 0.0;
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
        self.elapsed += h;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::urdf;
    use nalgebra::DVector;

    const UR5E: &str = include_str!("../../../robots/ur5e.urdf");

    fn arm(q: &[f64]) -> Serial {
        let chain = urdf::chain(UR5E, "base_link", "tool0").unwrap();
        Serial::new(
            std::sync::Arc::new(chain),
            q,
            (1.0, 0.0),
            (1.0, 0.0),
            &[0.0; 6],
            &[0.0; 6],
            &[f64::INFINITY; 6],
            Vector3::new(0.0, 0.0, -9.81),
            UnitQuaternion::identity(),
        )
        .unwrap()
    }

    /// The arm falling under gravity with zero torques for `duration`, ticks
    /// of `period` with `substeps` steps each, as the mechanism steps it
    /// without contact; returns q at the end and the largest jump of the tip
    /// at a tick's re-evaluation (integrated tip vs forward kinematics).
    fn fall(q0: &[f64], period: f64, substeps: usize, duration: f64) -> (Vec<f64>, f64) {
        let mut s = arm(q0);
        let h = period / substeps as f64;
        let mut jump: f64 = 0.0;
        let ticks = (duration / period).round() as usize;
        for _ in 0..ticks {
            let before = s.tip.p;
            s.refresh();
            jump = jump.max((s.tip.p - before).norm());
            s.set_torque(JointVector::zeros());
            for _ in 0..substeps {
                let (qdd, tip) = s.accel(&Vector6::zeros());
                s.drift(h, &qdd, &tip);
            }
        }
        s.refresh();
        ((0..6).map(|i| s.q[i]).collect(), jump)
    }

    /// RK4 on H(q)q̈ + C q̇ + g = 0 with the dynamics module's H and bias
    /// (checked against Pinocchio in `crate::dynamics`), fine steps.
    fn reference(q0: &[f64], duration: f64) -> Vec<f64> {
        let chain = urdf::chain(UR5E, "base_link", "tool0").unwrap();
        let g = Vector3::new(0.0, 0.0, -9.81);
        let f = |q: &DVector<f64>, v: &DVector<f64>| -> DVector<f64> {
            let h = chain.mass_matrix(q.as_slice());
            let b = chain.bias(q.as_slice(), v.as_slice(), &g);
            h.cholesky().unwrap().solve(&(-b))
        };
        let steps = 20_000;
        let dt = duration / steps as f64;
        let (mut q, mut v) = (DVector::from_column_slice(q0), DVector::zeros(6));
        for _ in 0..steps {
            let a1 = f(&q, &v);
            let (q2, v2) = (&q + &v * (dt / 2.0), &v + &a1 * (dt / 2.0));
            let a2 = f(&q2, &v2);
            let (q3, v3) = (&q + &v2 * (dt / 2.0), &v + &a2 * (dt / 2.0));
            let a3 = f(&q3, &v3);
            let (q4, v4) = (&q + &v3 * dt, &v + &a3 * dt);
            let a4 = f(&q4, &v4);
            q += (&v + &v2 * 2.0 + &v3 * 2.0 + &v4) * (dt / 6.0);
            v += (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (dt / 6.0);
        }
        q.iter().copied().collect()
    }

    /// The arm's own dynamics held over a tick and corrected by the
    /// trapezoid at the next are second order in the control period: the
    /// error of 0.3 s of free fall (the arm swinging through 0.79 rad)
    /// against RK4 falls 4× per halving of the period (measured orders 1.995
    /// and 1.998; 1.3e-5 rad at 1 kHz), and the tip's re-placement at a tick,
    /// the third-order remainder, is 23 nm at 1 kHz (181 nm at 500 Hz).
    #[test]
    fn the_held_dynamics_are_second_order_in_the_control_period() {
        let q0 = [0.3, -1.2, 1.0, -0.5, 0.8, 0.2];
        let duration = 0.3;
        let exact = reference(&q0, duration);
        let moved: f64 = exact
            .iter()
            .zip(&q0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(moved > 0.3, "the arm should swing: {moved}");
        let err = |period: f64| {
            let (q, jump) = fall(&q0, period, 4, duration);
            let e = q
                .iter()
                .zip(&exact)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            (e, jump)
        };
        let (e1, jump) = err(2e-3);
        let (e2, _) = err(1e-3);
        let (e3, _) = err(5e-4);
        let (o1, o2) = ((e1 / e2).log2(), (e2 / e3).log2());
        assert!(
            o1 > 1.9 && o2 > 1.9,
            "orders {o1:.3}, {o2:.3} (errors {e1:.3e}, {e2:.3e}, {e3:.3e})"
        );
        let (_, jump_1khz) = fall(&q0, 1e-3, 4, duration);
        assert!(jump_1khz < 1e-7, "{jump_1khz}");
        // the re-placement is the third-order remainder: 8× per doubling of T
        assert!(jump / jump_1khz > 6.0, "{jump} vs {jump_1khz}");
    }
}
