//! A part on a prismatic joint gripped at its handle: a drawer, a slider.
//!
//! m s̈ = Q_grip + F_spring + F_stops + m g·a − friction, s ∈ [0, travel]:
//! the gripper ties the tool tip to the handle h(s) = position + s·a with the
//! part's k_E and damping; the reaction pulls the part along its axis,
//! Q = −F·a; the return spring pulls it back, F_spring = −(preload + k s);
//! the end stops at 0 and at `travel` are stiff spring-dampers.

use super::{JointLoad, JointState, stops};
use crate::model::spec::SliderSpec;
use crate::sim::mechanism::contact::Law;
use crate::sim::mechanism::element::{Body, Element, Joint, Placed};
use nalgebra::Vector3;

#[derive(Clone, Debug)]
pub(crate) struct Slider {
    pub position: Vector3<f64>,
    pub axis: Vector3<f64>,
    pub travel: f64,
    pub mass: f64,
    pub friction: f64,
    pub spring: f64,
    pub preload: f64,
    /// m·g·a \[N\]: the weight along the axis.
    pub weight: f64,
    pub law: Law,
    pub joint: JointState,
}

impl Slider {
    pub(crate) fn new(law: Law, s: &SliderSpec, gravity: Vector3<f64>) -> Slider {
        let axis = Vector3::from(s.axis).normalize();
        Slider {
            position: Vector3::from(s.position),
            axis,
            travel: s.travel,
            mass: s.mass,
            friction: s.joint_friction,
            spring: s.spring,
            preload: s.preload,
            weight: s.mass * gravity.dot(&axis),
            law,
            joint: JointState {
                q: s.start,
                qd: 0.0,
            },
        }
    }

    /// The handle point now.
    pub(crate) fn handle(&self) -> Vector3<f64> {
        self.position + self.axis * self.joint.q
    }

    pub(crate) fn element(&self, b: &Body) -> Placed {
        Placed {
            element: Element::Tie {
                point: b.p,
                target: self.handle(),
                target_velocity: self.axis * self.joint.qd,
                k: self.law.k,
                c: self.law.c,
                plane: None,
            },
            joint: Joint::Point(self.axis),
        }
    }

    pub(crate) fn load(&self) -> JointLoad {
        let spring = if self.spring != 0.0 || self.preload != 0.0 {
            -(self.preload + self.spring * self.joint.q)
        } else {
            0.0
        };
        JointLoad {
            force: spring + self.weight + stops(&self.joint, 0.0, self.travel, self.mass),
            friction: self.friction,
        }
    }
}
