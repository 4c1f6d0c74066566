//! A part on a revolute joint of axis a gripped at its handle, at radius r:
//! the crank of Fig. 7-2b, and a hinge (a door or a lever) with a return
//! spring, end stops and a weight.
//!
//! J θ̈ = Q_grip + τ_spring + τ_stops + τ_gravity − friction: the gripper
//! holds the handle by a spring-damper with the part's k_E (and its damping)
//! tying the tool tip to the handle point h(θ) = pivot + r(cos θ u + sin θ
//! (a × u)) in all three directions (the handle spins freely about its own
//! axis: no torque about a). The reaction turns the part: Q = −F·∂h/∂θ =
//! ((h − pivot) × (−F))·a. A hinge's mass sits at r/2 along the handle's
//! radius, so gravity adds Q = m g·(r/2)·tangent.

use super::{JointLoad, JointState, stops};
use crate::model::spec::{CrankSpec, HingeSpec, handle_on};
use crate::sim::mechanism::contact::Law;
use crate::sim::mechanism::element::{Body, Element, Joint, Placed};
use nalgebra::Vector3;

#[derive(Clone, Debug)]
pub(crate) struct Revolute {
    pub pivot: [f64; 3],
    pub axis: [f64; 3],
    /// Direction of angle 0 (⟂ axis).
    pub zero: [f64; 3],
    pub radius: f64,
    pub inertia: f64,
    pub friction: f64,
    pub law: Law,
    /// The hinge's return spring (stiffness, torque at 0), end stops, weight at r/2.
    pub spring: f64,
    pub preload: f64,
    pub stops: [f64; 2],
    /// m·g \[N\], world: the weight of the moving part.
    pub weight: Vector3<f64>,
    pub joint: JointState,
}

impl Revolute {
    pub(crate) fn crank(law: Law, k: &CrankSpec) -> Revolute {
        Revolute {
            pivot: k.position,
            axis: Vector3::from(k.axis).normalize().into(),
            zero: k.zero,
            radius: k.radius,
            inertia: k.inertia,
            friction: k.joint_friction,
            law,
            spring: 0.0,
            preload: 0.0,
            stops: [f64::NEG_INFINITY, f64::INFINITY],
            weight: Vector3::zeros(),
            joint: JointState {
                q: k.angle,
                qd: 0.0,
            },
        }
    }

    pub(crate) fn hinge(law: Law, h: &HingeSpec, gravity: Vector3<f64>) -> Revolute {
        Revolute {
            pivot: h.position,
            axis: Vector3::from(h.axis).normalize().into(),
            zero: h.zero,
            radius: h.radius,
            inertia: h.inertia,
            friction: h.joint_friction,
            law,
            spring: h.spring,
            preload: h.preload,
            stops: h.stops,
            weight: gravity * h.mass,
            joint: JointState {
                q: h.angle,
                qd: 0.0,
            },
        }
    }

    /// Handle point, radial and tangent directions at the current angle.
    pub(crate) fn handle(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (radial, h, tangent) =
            handle_on(self.pivot, self.axis, self.zero, self.radius, self.joint.q);
        (h, radial, tangent)
    }

    pub(crate) fn element(&self, b: &Body) -> Placed {
        let (h, _, tangent) = self.handle();
        let g = tangent * self.radius;
        Placed {
            element: Element::Tie {
                point: b.p,
                target: h,
                target_velocity: g * self.joint.qd,
                k: self.law.k,
                c: self.law.c,
                plane: None,
            },
            joint: Joint::Point(g),
        }
    }

    pub(crate) fn load(&self) -> JointLoad {
        let (_, _, tangent) = self.handle();
        let spring = if self.spring != 0.0 || self.preload != 0.0 {
            -(self.preload + self.spring * self.joint.q)
        } else {
            0.0
        };
        let gravity = self.weight.dot(&tangent) * 0.5 * self.radius;
        JointLoad {
            force: spring
                + gravity
                + stops(&self.joint, self.stops[0], self.stops[1], self.inertia),
            friction: self.friction,
        }
    }
}
