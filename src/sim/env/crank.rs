//! The crank of Fig. 7-2b: a handle at radius r on a revolute joint of axis a,
//! J θ̈ = τ − τ_f·sgn θ̇ (Coulomb joint friction regularized below 0.1 rad/s).
//!
//! The gripper holds the handle: a spring-damper with the task's k_E (and a
//! critical damping against the tool's mass) ties the tool tip to the handle
//! point h(θ) = pivot + r(cos θ u + sin θ (a × u)) in all three directions,
//! and the handle spins freely about its own axis (no torque about a). The
//! force the tool exerts turns the crank: τ = ((h − pivot) × F_tool)·a.

use super::{ContactForce, Tip};
use crate::model::spec::{CrankSpec, Environment};
use nalgebra::Vector3;

const OMEGA_EPS: f64 = 0.1;

#[derive(Clone, Debug)]
pub(crate) struct Crank {
    pub pivot: Vector3<f64>,
    pub axis: Vector3<f64>,
    /// Direction of angle 0 (⟂ axis).
    pub zero: Vector3<f64>,
    pub radius: f64,
    pub inertia: f64,
    pub friction: f64,
    pub k: f64,
    pub c: f64,
    /// Crank angle \[rad\] and rate.
    pub theta: f64,
    pub theta_dot: f64,
}

impl Crank {
    pub(crate) fn new(e: &Environment, spec: &CrankSpec) -> Crank {
        Crank {
            pivot: Vector3::from(spec.position),
            axis: Vector3::from(spec.axis).normalize(),
            zero: Vector3::from(spec.zero),
            radius: spec.radius,
            inertia: spec.inertia,
            friction: spec.joint_friction,
            k: e.contact.stiffness.value.value,
            c: e.contact.damping,
            theta: spec.angle,
            theta_dot: 0.0,
        }
    }

    /// Handle point and its velocity.
    pub(crate) fn handle(&self) -> (Vector3<f64>, Vector3<f64>) {
        let radial = self.zero * self.theta.cos() + self.axis.cross(&self.zero) * self.theta.sin();
        let tangent = self.axis.cross(&radial);
        (
            self.pivot + radial * self.radius,
            tangent * (self.radius * self.theta_dot),
        )
    }

    pub(crate) fn contact(&self, tip: &Tip) -> ContactForce {
        let (h, hv) = self.handle();
        let force = -(tip.p - h) * self.k - (tip.v - hv) * self.c;
        ContactForce {
            force,
            torque: Vector3::zeros(),
            // held, so always touching: the depth is the grip's stretch, never zero
            depth: (tip.p - h).norm().max(1e-12),
        }
    }

    pub(crate) fn advance(&mut self, tip: &Tip, dt: f64) {
        let (h, _) = self.handle();
        // the tool pushes the handle with −(force on the tool)
        let on_handle = -self.contact(tip).force;
        let tau = (h - self.pivot).cross(&on_handle).dot(&self.axis);
        let friction =
            self.friction * self.theta_dot / (self.theta_dot.powi(2) + OMEGA_EPS.powi(2)).sqrt();
        self.theta_dot += (tau - friction) / self.inertia * dt;
        self.theta += self.theta_dot * dt;
    }

    /// Stiffest rate [1/s]: the grip on the tool, the grip on the crank's inertia
    /// at the handle, and the regularized joint friction.
    pub(crate) fn rate(&self, m: f64) -> f64 {
        let m_handle = self.inertia / (self.radius * self.radius);
        (self.k / m)
            .sqrt()
            .max((self.k / m_handle).sqrt())
            .max(self.c / m)
            .max(self.friction / (OMEGA_EPS * self.inertia))
    }
}
