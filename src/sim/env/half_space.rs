//! A half-space (`wall`, `plane`) with outward normal n: f_n = max(0, k δ − c v_n),
//! δ = (x_E − x)·n the penetration and v_n = v·n, so the contact never pulls;
//! friction opposes the tangential velocity by the smooth law
//! f_t = −μ f_n v_t / √(|v_t|² + v_ε²).

use super::{ContactForce, V_EPS};
use crate::model::spec::{Environment, HalfSpaceSpec};
use nalgebra::Vector3;

#[derive(Clone, Debug)]
pub(crate) struct HalfSpace {
    /// A point of the surface and its outward normal (towards the tool), world.
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
    /// True stiffness k_E [N/m], damping [N·s/m], friction μ.
    pub k: f64,
    pub c: f64,
    pub mu: f64,
}

impl HalfSpace {
    pub(crate) fn new(e: &Environment, h: &HalfSpaceSpec) -> HalfSpace {
        HalfSpace {
            point: Vector3::from(h.point),
            normal: Vector3::from(h.normal).normalize(),
            k: e.contact.stiffness.value.value,
            c: e.contact.damping,
            mu: e.contact.friction,
        }
    }

    #[inline]
    pub(crate) fn contact(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> ContactForce {
        let depth = (self.point - p).dot(&self.normal);
        if depth <= 0.0 {
            return ContactForce {
                depth,
                ..Default::default()
            };
        }
        let vn = v.dot(&self.normal);
        let fn_ = (self.k * depth - self.c * vn).max(0.0);
        let mut force = self.normal * fn_;
        if self.mu > 0.0 {
            let vt = v - self.normal * vn;
            force -= vt * (self.mu * fn_ / (vt.norm_squared() + V_EPS * V_EPS).sqrt());
        }
        ContactForce {
            force,
            torque: Vector3::zeros(),
            depth,
        }
    }

    /// Stiffest rate this contact adds to the dynamics of a body of mass m
    /// pushed with at most `f_max`: √(k/m), (c + μ f_max/v_ε)/m [1/s].
    pub(crate) fn rate(&self, m: f64, f_max: f64) -> f64 {
        (self.k / m)
            .sqrt()
            .max((self.c + self.mu * f_max / V_EPS) / m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(mu: f64) -> HalfSpace {
        HalfSpace {
            point: Vector3::zeros(),
            normal: Vector3::z(),
            k: 1e4,
            c: 10.0,
            mu,
        }
    }

    #[test]
    fn the_contact_pushes_out_in_proportion_to_depth_and_never_pulls() {
        let c = plane(0.0).contact(&Vector3::new(0.0, 0.0, -1e-3), &Vector3::zeros());
        assert!((c.force.z - 10.0).abs() < 1e-12 && c.depth == 1e-3);
        // leaving fast: the damping would pull, the contact does not
        let c = plane(0.0).contact(&Vector3::new(0.0, 0.0, -1e-3), &Vector3::new(0.0, 0.0, 5.0));
        assert_eq!(c.force.z, 0.0);
        let c = plane(0.0).contact(&Vector3::new(0.0, 0.0, 1e-3), &Vector3::zeros());
        assert_eq!(c.force, Vector3::zeros());
    }

    #[test]
    fn sliding_friction_is_coulomb_above_the_regularization_speed() {
        let c = plane(0.3).contact(
            &Vector3::new(0.0, 0.0, -1e-3),
            &Vector3::new(0.02, 0.0, 0.0),
        );
        // μ f_n = 3 N at 20 v_ε: within 0.2 %
        assert!((c.force.x + 3.0).abs() < 3.0 * 2e-3, "{}", c.force.x);
        assert_eq!(c.force.y, 0.0);
    }
}
