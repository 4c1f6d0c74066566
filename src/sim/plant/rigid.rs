//! The Cartesian manipulator of section 7.3: a free rigid body driven by the
//! actuator wrench F and the contact wrench F_E, m ẍ = F + F_E (7-13) on
//! translation and Euler's equations I ω̇ + ω × I ω = τ on rotation.
//!
//! Choices: the body's reference point is the tool tip and its centre of mass
//! (so a force at the tip produces no torque); gravity is compensated exactly
//! and left out. The simulator steps it by leapfrog with [`Body::kick`] and
//! [`Body::drift`] (kick ½dt, drift dt, kick ½dt, second order), the
//! orientation by the exponential map q ← exp(ω dt) q, which keeps q a unit
//! quaternion. For a spring of frequency ω it is stable for ω·dt < 2; the
//! simulator keeps ω·dt ≤ 0.2 (leapfrog's frequency error (ωdt)²/24 < 0.2 %).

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

    /// Velocity update over h under a world force and torque at the tip (a "kick").
    pub(crate) fn kick(
        &mut self,
        m: &Inertial,
        force: &Vector3<f64>,
        torque: &Vector3<f64>,
        h: f64,
    ) {
        self.v += force * (h / m.mass);
        if *torque == Vector3::zeros() && self.w == Vector3::zeros() {
            // no torque on a body at rest in rotation: ω stays zero (exactly)
            return;
        }
        let wb = self.q.inverse_transform_vector(&self.w);
        let tb = self.q.inverse_transform_vector(torque);
        let iw = m.inertia * wb;
        // a diagonal inertia (principal axes, as declared) inverts per element
        let rhs = tb - wb.cross(&iw);
        let i = &m.inertia;
        let off = i[(0, 1)].abs()
            + i[(0, 2)].abs()
            + i[(1, 0)].abs()
            + i[(1, 2)].abs()
            + i[(2, 0)].abs()
            + i[(2, 1)].abs();
        let dwb = if off == 0.0 {
            Vector3::new(
                rhs.x / m.inertia[(0, 0)],
                rhs.y / m.inertia[(1, 1)],
                rhs.z / m.inertia[(2, 2)],
            )
        } else {
            m.inertia
                .try_inverse()
                .map_or(Vector3::zeros(), |inv| inv * rhs)
        };
        self.w = self.q.transform_vector(&(wb + dwb * h));
    }

    /// Position and orientation update over dt with the current velocities (a "drift").
    pub(crate) fn drift(&mut self, dt: f64) {
        self.p += self.v * dt;
        if self.w != Vector3::zeros() {
            self.q = UnitQuaternion::from_scaled_axis(self.w * dt) * self.q;
        }
    }

    /// Kinetic energy \[J\].
    pub(crate) fn energy(&self, m: &Inertial) -> f64 {
        let wb = self.q.inverse_transform_vector(&self.w);
        0.5 * m.mass * self.v.norm_squared() + 0.5 * wb.dot(&(m.inertia * wb))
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
            b.kick(&m, &force(&b), &Vector3::zeros(), 0.5 * dt);
            b.drift(dt);
            b.kick(&m, &force(&b), &Vector3::zeros(), 0.5 * dt);
            max_x = max_x.max(b.p.x.abs());
        }
        // leapfrog (symplectic): bounded amplitude, no energy drift after ten periods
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
            b.kick(&m, &Vector3::zeros(), &Vector3::zeros(), 0.5e-4);
            b.drift(1e-4);
            b.kick(&m, &Vector3::zeros(), &Vector3::zeros(), 0.5e-4);
        }
        // one second at 5 rad/s: turned 5 rad about z
        let angle = b.q.scaled_axis().z;
        let expected = 5.0 - 2.0 * std::f64::consts::PI;
        assert!((angle - expected).abs() < 1e-7, "{angle}");
        assert!((b.q.coords.norm() - 1.0).abs() < 1e-12);
        assert!((b.w.z - 5.0).abs() < 1e-9, "{}", b.w.z);
    }
}
