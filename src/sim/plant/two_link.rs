//! The planar two-link arm of Fig. 7-3: H(q) q̈ + C(q, q̇) q̇ + D q̇ = τ + Jᵀ F_E.
//!
//! Point masses m₁, m₂ at the links' midpoints (l_c = l/2), as the language's
//! `link_masses` says, moving in the plane z = const. Gravity's component in
//! that plane loads the joints, g(q) = −Σ m_i J_ciᵀ g (none for a horizontal
//! arm); the controller compensates ĝ(q) with the estimated masses.
//!
//!   H₁₁ = m₁l_c1² + m₂(l₁² + l_c2² + 2l₁l_c2 c₂),  H₁₂ = m₂(l_c2² + l₁l_c2 c₂),  H₂₂ = m₂l_c2²,
//!   C q̇ = h·[−q̇₂(2q̇₁ + q̇₂), q̇₁²]ᵀ with h = m₂l₁l_c2 s₂,
//!   x = base + (l₁c₁ + l₂c₁₂, l₁s₁ + l₂s₁₂),  J = [−l₁s₁ − l₂s₁₂, −l₂s₁₂; l₁c₁ + l₂c₁₂, l₂c₁₂]
//!
//! (the Jᵀ of section 7.2.2.1). End-effector-space control, (7-29)–(7-34):
//! τ = Ĥ J⁻¹ (u − J̇q̇) + Ĉq̇ + Jᵀ F_force, with the estimated masses; J is
//! inverted only away from a singularity (|det J| > 1e-6 m²); there the
//! motion part is dropped and only Jᵀ terms act, which is where the impedance
//! law stalls (Fig. 7-4).

use nalgebra::{Matrix2, Vector2};
use std::cell::Cell;

#[derive(Clone, Debug)]
pub(crate) struct TwoLink {
    pub l: [f64; 2],
    /// True and estimated link masses \[kg\].
    pub m: [f64; 2],
    pub m_hat: [f64; 2],
    /// Viscous joint friction D [N·m·s/rad].
    pub d: f64,
    pub base: Vector2<f64>,
    /// Joint torque limits [N·m] (∞ when undeclared).
    pub tau_max: [f64; 2],
    /// Gravity in the arm's plane [m/s²] (x, y of the world's).
    pub gravity: Vector2<f64>,
    pub q: Vector2<f64>,
    pub qd: Vector2<f64>,
    /// The [`Trig`] of the last q it was computed for: the configuration
    /// changes only at a drift, and between two drifts the tick, the contact
    /// and the kick all read it.
    pub trig_cache: Cell<Option<(Vector2<f64>, Trig)>>,
}

use crate::kernel::two_link as closed;
pub(crate) use crate::kernel::two_link::Trig;

impl TwoLink {
    pub(crate) fn trig(&self) -> Trig {
        if let Some((q, t)) = self.trig_cache.get()
            && q == self.q
        {
            return t;
        }
        let t = self.trig_of_q();
        self.trig_cache.set(Some((self.q, t)));
        t
    }

    fn trig_of_q(&self) -> Trig {
        Trig::of([self.q[0], self.q[1]])
    }

    pub(crate) fn tip(&self) -> Vector2<f64> {
        self.tip_at(&self.trig())
    }

    pub(crate) fn tip_at(&self, t: &Trig) -> Vector2<f64> {
        self.base + closed::tip(self.l, t)
    }

    pub(crate) fn jacobian_at(&self, t: &Trig) -> Matrix2<f64> {
        closed::jacobian(self.l, t)
    }

    /// J̇ q̇.
    pub(crate) fn jdot_qd_at(&self, t: &Trig) -> Vector2<f64> {
        let (w1, w12) = (self.qd[0], self.qd[0] + self.qd[1]);
        let [l1, l2] = self.l;
        Vector2::new(
            -l1 * t.c1 * w1 * w1 - l2 * t.c12 * w12 * w12,
            -l1 * t.s1 * w1 * w1 - l2 * t.s12 * w12 * w12,
        )
    }

    /// H(q) for link masses `m`.
    pub(crate) fn inertia(&self, m: [f64; 2]) -> Matrix2<f64> {
        self.inertia_at(m, &self.trig())
    }

    pub(crate) fn inertia_at(&self, m: [f64; 2], t: &Trig) -> Matrix2<f64> {
        closed::inertia(self.l, m, t)
    }

    /// C(q, q̇) q̇ for link masses `m`.
    pub(crate) fn coriolis_at(&self, m: [f64; 2], t: &Trig) -> Vector2<f64> {
        let h = m[1] * self.l[0] * self.l[1] / 2.0 * t.s2;
        let (w1, w2) = (self.qd[0], self.qd[1]);
        Vector2::new(-h * w2 * (2.0 * w1 + w2), h * w1 * w1)
    }

    /// g(q) = −Σ m_i J_ciᵀ g for link masses `m`: the joint torques gravity's
    /// potential asks for (H q̈ + C q̇ + D q̇ + g(q) = τ + JᵀF).
    pub(crate) fn gravity_at(&self, m: [f64; 2], t: &Trig) -> Vector2<f64> {
        closed::gravity_torques(self.l, m, t, &self.gravity)
    }

    /// q̈ under joint torques and a force at the tip (world xy), at the
    /// configuration whose [`Trig`] is `t` and the current q̇.
    pub(crate) fn accel_at(
        &self,
        t: &Trig,
        tau: &Vector2<f64>,
        f_tip: &Vector2<f64>,
    ) -> Vector2<f64> {
        let m = self.inertia_at(self.m, t);
        let rhs = tau + self.jacobian_at(t).transpose() * f_tip
            - self.coriolis_at(self.m, t)
            - self.qd * self.d
            - self.gravity_at(self.m, t);
        m.try_inverse().map_or(Vector2::zeros(), |inv| inv * rhs)
    }

    /// Potential energy of gravity −Σ m_i g·c_i \[J\] (zero at the base).
    #[cfg(test)]
    pub(crate) fn potential(&self) -> f64 {
        let t = self.trig();
        let [l1, l2] = self.l;
        let c1 = Vector2::new(t.c1, t.s1) * (l1 / 2.0);
        let c2 = Vector2::new(t.c1, t.s1) * l1 + Vector2::new(t.c12, t.s12) * (l2 / 2.0);
        -(self.m[0] * self.gravity.dot(&c1) + self.m[1] * self.gravity.dot(&c2))
    }

    /// Kinetic energy ½ q̇ᵀHq̇ \[J\].
    pub(crate) fn energy(&self) -> f64 {
        0.5 * self.qd.dot(&(self.inertia(self.m) * self.qd))
    }

    /// Saturate at the joint torque limits.
    pub(crate) fn clamp(&self, tau: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            tau[0].clamp(-self.tau_max[0], self.tau_max[0]),
            tau[1].clamp(-self.tau_max[1], self.tau_max[1]),
        )
    }

    /// (7-34): τ = Ĥ J⁻¹(u − J̇q̇) + Ĉq̇ + ĝ(q) + Jᵀ F for a tip acceleration u
    /// and a tip force F (world xy). Near a singularity only Jᵀ F (and ĝ) acts.
    pub(crate) fn torque(&self, u: &Vector2<f64>, f: &Vector2<f64>) -> Vector2<f64> {
        let t = self.trig();
        let j = self.jacobian_at(&t);
        let motion = if j.determinant().abs() > closed::SINGULAR_DET {
            j.try_inverse().map_or(Vector2::zeros(), |ji| {
                self.inertia_at(self.m_hat, &t) * (ji * (u - self.jdot_qd_at(&t)))
            })
        } else {
            Vector2::zeros()
        };
        motion
            + self.coriolis_at(self.m_hat, &t)
            + self.gravity_at(self.m_hat, &t)
            + j.transpose() * f
    }

    /// (7-5) on the arm: τ = Jᵀ F + ĝ(q) for a tip force F (world xy).
    pub(crate) fn force_torque(&self, f: &Vector2<f64>) -> Vector2<f64> {
        let t = self.trig();
        self.jacobian_at(&t).transpose() * f + self.gravity_at(self.m_hat, &t)
    }

    pub(crate) fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite())
    }
}

#[cfg(test)]
impl TwoLink {
    /// The tests' arm: links of 0.5 m and 0.4 m, 2 kg and 1.5 kg, modelled
    /// exactly, without friction, gravity or torque limits, at rest at `q`.
    pub(crate) fn reference(q: [f64; 2]) -> TwoLink {
        TwoLink {
            l: [0.5, 0.4],
            m: [2.0, 1.5],
            m_hat: [2.0, 1.5],
            d: 0.0,
            base: Vector2::zeros(),
            tau_max: [f64::INFINITY; 2],
            gravity: Vector2::zeros(),
            q: Vector2::from(q),
            qd: Vector2::zeros(),
            trig_cache: Cell::new(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm(q: [f64; 2]) -> TwoLink {
        TwoLink::reference(q)
    }

    /// One step of the simulator's scheme (velocity Verlet with a predicted
    /// velocity) under held joint torques, no contact.
    fn leapfrog(a: &mut TwoLink, tau: &Vector2<f64>, dt: f64) {
        let (qd0, acc0) = (a.qd, a.accel_at(&a.trig(), tau, &Vector2::zeros()));
        a.q += a.qd * dt + acc0 * (0.5 * dt * dt);
        a.qd += acc0 * dt;
        let acc1 = a.accel_at(&a.trig(), tau, &Vector2::zeros());
        a.qd = qd0 + (acc0 + acc1) * (0.5 * dt);
    }

    #[test]
    fn the_jacobian_is_the_derivative_of_the_tip() {
        let mut a = arm([0.3, 1.1]);
        let j = a.jacobian_at(&a.trig());
        let x0 = a.tip();
        let h = 1e-7;
        for k in 0..2 {
            a.q[k] += h;
            let col = (a.tip() - x0) / h;
            a.q[k] -= h;
            assert!(
                (col - j.column(k)).norm() < 1e-6,
                "{col} vs {}",
                j.column(k)
            );
        }
        // singular stretched and folded (section 7.2.2.1)
        let det = |a: TwoLink| a.jacobian_at(&a.trig()).determinant();
        assert!(det(arm([0.4, 0.0])).abs() < 1e-12);
        assert!(det(arm([0.4, std::f64::consts::PI])).abs() < 1e-12);
    }

    #[test]
    fn the_trig_cache_follows_the_configuration() {
        let mut a = arm([0.3, 1.1]);
        let _ = a.tip();
        a.q = Vector2::new(-0.7, 2.0);
        let fresh = arm([-0.7, 2.0]);
        assert_eq!(a.tip(), fresh.tip());
        assert_eq!(a.jacobian_at(&a.trig()), fresh.jacobian_at(&fresh.trig()));
        // the addition formulas for q₁ + q₂ agree with sin and cos of the sum
        let t = a.trig();
        assert!((t.s12 - 1.3f64.sin()).abs() < 1e-15 && (t.c12 - 1.3f64.cos()).abs() < 1e-15);
    }

    #[test]
    fn free_motion_conserves_energy() {
        // no torque, no friction: ½q̇ᵀHq̇ is constant (Ḣ − 2C skew-symmetric)
        let mut a = arm([0.2, 0.9]);
        a.qd = Vector2::new(1.0, -2.0);
        let e0 = a.energy();
        for _ in 0..20_000 {
            leapfrog(&mut a, &Vector2::zeros(), 5e-5);
        }
        assert!(
            (a.energy() - e0).abs() < 1e-3 * e0,
            "{} vs {e0}",
            a.energy()
        );
    }

    #[test]
    fn gravity_torques_are_the_gradient_of_the_potential() {
        let mut a = arm([0.4, -0.9]);
        a.gravity = Vector2::new(0.0, -9.81);
        let g = a.gravity_at(a.m, &a.trig());
        let h = 1e-7;
        for k in 0..2 {
            let u0 = a.potential();
            a.q[k] += h;
            let du = (a.potential() - u0) / h;
            a.q[k] -= h;
            assert!((du - g[k]).abs() < 1e-5, "{du} vs {}", g[k]);
        }
        // hanging straight down (q₁ = −90°, q₂ = 0) is an equilibrium
        let down = TwoLink {
            gravity: Vector2::new(0.0, -9.81),
            ..arm([-std::f64::consts::FRAC_PI_2, 0.0])
        };
        assert!(down.gravity_at(down.m, &down.trig()).norm() < 1e-12);
    }

    #[test]
    fn computed_torque_gives_the_commanded_tip_acceleration() {
        // (7-33) with the exact model: ẍ = u
        let mut a = arm([0.3, 1.2]);
        a.qd = Vector2::new(0.5, -0.7);
        let u = Vector2::new(0.3, -1.1);
        let tau = a.torque(&u, &Vector2::zeros());
        let v0 = a.jacobian_at(&a.trig()) * a.qd;
        let dt = 1e-7;
        leapfrog(&mut a, &tau, dt);
        let acc = ((a.jacobian_at(&a.trig()) * a.qd) - v0) / dt;
        assert!((acc - u).norm() < 1e-4, "{acc} vs {u}");
    }
}
