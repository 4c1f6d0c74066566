//! The Cartesian manipulator of section 7.3: a free rigid body driven by the
//! actuator wrench F and the contact wrench F_E, m ẍ = F + F_E + m g (7-13)
//! on translation and Euler's equations I ω̇ + ω × I ω = τ on rotation.
//!
//! Choices: the body's reference point is the tool tip and its centre of mass
//! (so a force at the tip produces no torque, and gravity none either). The
//! simulator steps it with the velocity Verlet scheme of
//! [`crate::sim::mechanism`]: x ← x + h v + ½h² a, ω-rotation by the
//! exponential map q ← exp(h ω + ½h² ω̇) q, which keeps q a unit quaternion.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Mass \[kg\] and body-frame inertia tensor [kg·m²].
#[derive(Clone, Debug)]
pub(crate) struct Inertial {
    pub mass: f64,
    pub inertia: Matrix3<f64>,
}

/// Pose and twist of the body, world frame: tip position \[m\], orientation,
/// linear velocity [m/s], angular velocity [rad/s].
#[derive(Clone, Debug)]
pub(crate) struct Body {
    pub p: Vector3<f64>,
    pub q: UnitQuaternion<f64>,
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
}

impl Body {
    pub(crate) fn at_rest(p: Vector3<f64>, q: UnitQuaternion<f64>) -> Body {
        Body {
            p,
            q,
            v: Vector3::zeros(),
            w: Vector3::zeros(),
        }
    }

    /// The linear and angular acceleration (world) under a world force and a
    /// torque about the tip.
    #[inline]
    pub(crate) fn accel(
        &self,
        m: &Inertial,
        force: &Vector3<f64>,
        torque: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let a = force / m.mass;
        if *torque == Vector3::zeros() && self.w == Vector3::zeros() {
            // no torque on a body at rest in rotation: ω stays zero (exactly)
            return (a, Vector3::zeros());
        }
        let wb = self.q.inverse_transform_vector(&self.w);
        let tb = self.q.inverse_transform_vector(torque);
        let rhs = tb - wb.cross(&(m.inertia * wb));
        let i = &m.inertia;
        let off = i[(0, 1)].abs()
            + i[(0, 2)].abs()
            + i[(1, 0)].abs()
            + i[(1, 2)].abs()
            + i[(2, 0)].abs()
            + i[(2, 1)].abs();
        // a diagonal inertia (principal axes, as declared) inverts per element
        let dwb = if off == 0.0 {
            Vector3::new(rhs.x / i[(0, 0)], rhs.y / i[(1, 1)], rhs.z / i[(2, 2)])
        } else {
            i.try_inverse().map_or(Vector3::zeros(), |inv| inv * rhs)
        };
        (a, self.q.transform_vector(&dwb))
    }

    /// Positions to the step's end under the accelerations at its start, and
    /// the velocities predicted there: x ← x + h v + ½h² a, v ← v + h a.
    #[inline]
    pub(crate) fn drift(&mut self, h: f64, a: &Vector3<f64>, alpha: &Vector3<f64>) {
        self.p += self.v * h + a * (0.5 * h * h);
        let turn = self.w * h + alpha * (0.5 * h * h);
        if turn != Vector3::zeros() {
            self.q = crate::sim::rotation::exp(&turn) * self.q;
        }
        self.v += a * h;
        self.w += alpha * h;
    }

    /// Kinetic energy \[J\].
    pub(crate) fn energy(&self, m: &Inertial) -> f64 {
        let linear = 0.5 * m.mass * self.v.norm_squared();
        if self.w == Vector3::zeros() {
            return linear;
        }
        let wb = self.q.inverse_transform_vector(&self.w);
        linear + 0.5 * wb.dot(&(m.inertia * wb))
    }

    pub(crate) fn is_finite(&self) -> bool {
        // a NaN or an infinity anywhere makes the sum non-finite (so would an
        // overflow of the sum, at magnitudes that are a divergence anyway)
        (self.p.sum() + self.v.sum() + self.w.sum() + self.q.coords.sum()).is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One step of the simulator's scheme under a position-dependent force.
    fn step(b: &mut Body, m: &Inertial, force: &dyn Fn(&Body) -> Vector3<f64>, dt: f64) {
        let (v0, w0) = (b.v, b.w);
        let (a0, al0) = b.accel(m, &force(b), &Vector3::zeros());
        b.drift(dt, &a0, &al0);
        let (a1, al1) = b.accel(m, &force(b), &Vector3::zeros());
        b.v = v0 + (a0 + a1) * (0.5 * dt);
        b.w = w0 + (al0 + al1) * (0.5 * dt);
    }

    #[test]
    fn a_mass_on_a_spring_oscillates_at_sqrt_k_over_m() {
        // k = 1e7 N/m on 0.1 kg (a steel-on-steel contact on a light tool): ω = 1e4 rad/s, dt = 0.2/ω
        let (k, mass) = (1e7, 0.1);
        let m = Inertial {
            mass,
            inertia: Matrix3::identity() * 1e-4,
        };
        let w = (k / mass).sqrt();
        let dt = 0.2 / w;
        let mut b = Body::at_rest(Vector3::new(1e-3, 0.0, 0.0), UnitQuaternion::identity());
        let period = 2.0 * std::f64::consts::PI / w;
        let steps = (10.0 * period / dt).round() as usize;
        let mut max_x: f64 = 0.0;
        let force = |b: &Body| Vector3::new(-k * b.p.x, 0.0, 0.0);
        for _ in 0..steps {
            step(&mut b, &m, &force, dt);
            max_x = max_x.max(b.p.x.abs());
        }
        // velocity Verlet (symplectic): bounded amplitude, no energy drift after ten periods
        assert!(max_x < 1.02e-3, "{max_x}");
        let e = 0.5 * k * b.p.x * b.p.x + b.energy(&m);
        assert!(
            (e - 0.5 * k * 1e-6).abs() < 0.03 * 0.5 * k * 1e-6,
            "energy {e}"
        );
        // ten periods later the phase is back near the start (frequency error (ωdt)²/24)
        assert!(b.p.x > 0.9e-3, "x = {}", b.p.x);
    }

    #[test]
    fn a_torque_free_symmetric_top_keeps_its_spin_and_unit_quaternion() {
        let m = Inertial {
            mass: 1.0,
            inertia: Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.02)),
        };
        let mut b = Body::at_rest(Vector3::zeros(), UnitQuaternion::identity());
        b.w = Vector3::new(0.0, 0.0, 5.0);
        for _ in 0..10_000 {
            step(&mut b, &m, &|_| Vector3::zeros(), 1e-4);
        }
        // one second at 5 rad/s: turned 5 rad about z
        let angle = b.q.scaled_axis().z;
        let expected = 5.0 - 2.0 * std::f64::consts::PI;
        assert!((angle - expected).abs() < 1e-7, "{angle}");
        assert!((b.q.coords.norm() - 1.0).abs() < 1e-12);
        assert!((b.w.z - 5.0).abs() < 1e-9, "{}", b.w.z);
    }
}
