//! Compliant contact: the environment model (7-14), F_E = −k_E (x − x_E),
//! made unilateral, with damping and regularized Coulomb friction.
//!
//! A half-space (`wall`, `plane`) with outward normal n pushes back with
//! f_n = max(0, k δ − c v_n), δ = (x_E − x)·n the penetration and v_n = v·n,
//! so the contact never pulls (no sticky damping). Friction opposes the
//! tangential velocity v_t with the smooth law f_t = −μ f_n v_t / √(|v_t|² + v_ε²),
//! v_ε = 1 mm/s: Coulomb's μ f_n when sliding faster than v_ε, a viscous
//! μ f_n/v_ε below it. The simulator accounts for that viscous rate when it
//! chooses its step, so the regularization stays stable.

use crate::checked::{EnvKind, Environment};
use nalgebra::Vector3;

/// Regularization speed of Coulomb friction [m/s].
pub const V_EPS: f64 = 1e-3;

#[derive(Clone, Debug)]
pub struct HalfSpace {
    pub name: String,
    /// A point of the surface and its outward normal (towards the tool), world.
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
    /// True stiffness k_E [N/m], damping [N·s/m], friction μ.
    pub k: f64,
    pub c: f64,
    pub mu: f64,
}

/// What one environment does to the tool at one instant.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactForce {
    /// Force on the tool at its tip, world [N].
    pub force: Vector3<f64>,
    /// Penetration [m] (> 0 in contact).
    pub depth: f64,
}

impl HalfSpace {
    pub fn from_checked(e: &Environment) -> Result<HalfSpace, String> {
        let point = match e.kind {
            EnvKind::Wall => e.params.vec3("position"),
            EnvKind::Plane => e.params.vec3("point"),
            _ => None,
        }
        .ok_or_else(|| format!("`{}` is not a wall or plane", e.name))?;
        let normal = e
            .params
            .vec3("normal")
            .ok_or_else(|| format!("`{}` has no normal", e.name))?;
        Ok(HalfSpace {
            name: e.name.clone(),
            point: Vector3::from(point),
            normal: Vector3::from(normal).normalize(),
            k: e.stiffness.value,
            c: e.params.scalar("damping").unwrap_or(0.0),
            mu: e.params.scalar("friction").unwrap_or(0.0),
        })
    }

    pub fn contact(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> ContactForce {
        let depth = (self.point - p).dot(&self.normal);
        if depth <= 0.0 {
            return ContactForce {
                force: Vector3::zeros(),
                depth,
            };
        }
        let vn = v.dot(&self.normal);
        let fn_ = (self.k * depth - self.c * vn).max(0.0);
        let vt = v - self.normal * vn;
        let ft = -vt * (self.mu * fn_ / (vt.norm_squared() + V_EPS * V_EPS).sqrt());
        ContactForce {
            force: self.normal * fn_ + ft,
            depth,
        }
    }

    /// Stiffest rate this contact adds to the dynamics of a body of mass m
    /// pushed with at most `f_max`: √(k/m), (c + μ f_max/v_ε)/m [1/s].
    pub fn rate(&self, m: f64, f_max: f64) -> f64 {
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
            name: "p".into(),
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
