//! The force elements between the tool and the parts, and how each loads the
//! part's own degree of freedom.
//!
//! Every environment describes itself, at a state, as a few elements:
//! unilateral contacts with friction ([`Touch`]), bilateral spring-dampers
//! (a gripper holding a handle, a recess centring a bit: [`Element::Tie`]),
//! torsional spring-dampers (a recess driving a screw: [`Element::Twist`])
//! and aligning torques ([`Element::Tilt`]). The explicit integrator evaluates
//! their forces; the tool body's implicit step linearizes them
//! (`super::tool_body`). Both read the same elements, so the two integrators
//! cannot disagree about what a contact does.
//!
//! A part that moves (a screw turning, a crank, a hinge, a slider) feels the
//! reaction of each element: the generalized force on its coordinate q is
//! Q = −F·g for an element whose part-side point moves by g·dq, and
//! Q = −τ·a for a twist about the part's axis a.

use super::contact::{self, Anchor, Law, Touch};
use nalgebra::{UnitQuaternion, Vector3};

/// How an element's reaction loads the part's coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Joint {
    /// The part is fixed (or the element does not move it).
    None,
    /// The part-side point moves by g·dq: Q = −F·g.
    Point(Vector3<f64>),
    /// The part turns about a with dq: Q = −τ·a.
    Axis(Vector3<f64>),
}

#[derive(Clone, Copy, Debug)]
pub(crate) enum Element {
    /// A unilateral contact with the part's contact law.
    Touch { touch: Touch, law: Law },
    /// A spring-damper from a tool point to a part point, in every direction or
    /// (with `plane`) only perpendicular to that unit axis:
    /// F = −P(k (p − target) + c (ṗ − target_velocity)).
    Tie {
        point: Vector3<f64>,
        target: Vector3<f64>,
        target_velocity: Vector3<f64>,
        k: f64,
        c: f64,
        plane: Option<Vector3<f64>>,
    },
    /// A torsional spring-damper about a unit axis: τ = −(k·error + c·(ω·a − rate))·a,
    /// `error` the tool's angle about a less the part's.
    Twist {
        axis: Vector3<f64>,
        error: f64,
        rate: f64,
        k: f64,
        c: f64,
    },
    /// An aligning torque k·(u × a) on the tool's axis u towards the unit axis a.
    Tilt { axis: Vector3<f64>, k: f64 },
}

/// An element of one environment, with how it loads the part.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Placed {
    pub element: Element,
    pub joint: Joint,
}

/// The tool as an element sees it: its tip with the tip's velocity, the
/// angular velocity, the orientation and the tool's axis (its z), world.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Body {
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
    pub q: UnitQuaternion<f64>,
    pub axis: Vector3<f64>,
}

impl Body {
    /// Velocity of the tool's material at a point.
    pub(crate) fn velocity_at(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.v + self.w.cross(&(x - self.p))
    }
}

/// What one element does: the force at `point` and the torque on the tool,
/// the normal force of a touch, and its friction anchor.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Load {
    pub point: Vector3<f64>,
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    pub normal_force: f64,
    pub anchor: Option<Anchor>,
}

impl Load {
    /// The generalized force this load's reaction puts on the part's coordinate.
    pub(crate) fn reaction(&self, joint: &Joint) -> f64 {
        match joint {
            Joint::None => 0.0,
            Joint::Point(g) => -self.force.dot(g),
            Joint::Axis(a) => -self.torque.dot(a),
        }
    }
}

/// A touch's load on the tool `b` under its law, its friction anchor being `anchor`.
#[inline]
pub(crate) fn touch_load(touch: &Touch, law: &Law, b: &Body, anchor: Option<Anchor>) -> Load {
    let p = contact::push(law, touch, &b.p, &b.q, &b.velocity_at(&touch.point), anchor);
    Load {
        point: touch.point,
        force: p.force,
        torque: Vector3::zeros(),
        normal_force: p.normal_force,
        anchor: p.anchor,
    }
}

/// The load of one element on the tool `b`, the friction anchor of a touch
/// being `anchor`.
#[inline]
pub(crate) fn load(e: &Element, b: &Body, anchor: Option<Anchor>) -> Load {
    let none = |point| Load {
        point,
        force: Vector3::zeros(),
        torque: Vector3::zeros(),
        normal_force: 0.0,
        anchor: None,
    };
    match e {
        Element::Touch { touch, law } => touch_load(touch, law, b, anchor),
        Element::Tie {
            point,
            target,
            target_velocity,
            k,
            c,
            plane,
        } => {
            let mut f = -(point - target) * *k - (b.velocity_at(point) - target_velocity) * *c;
            if let Some(a) = plane {
                f -= a * f.dot(a);
            }
            Load {
                force: f,
                ..none(*point)
            }
        }
        Element::Twist {
            axis,
            error,
            rate,
            k,
            c,
        } => Load {
            torque: -axis * (k * error + c * (b.w.dot(axis) - rate)),
            ..none(b.p)
        },
        Element::Tilt { axis, k } => Load {
            torque: b.axis.cross(axis) * *k,
            ..none(b.p)
        },
    }
}
