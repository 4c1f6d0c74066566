//! The parts the tool touches or holds, each as force elements
//! ([`crate::sim::mechanism::element`]) at the current state: unilateral
//! contacts (walls, planes, surfaces, the hole, a screw's head), grips on a
//! handle (crank, hinge, slider), and a screw's recess.
//!
//! Parts that move have one coordinate q (a screw's, a crank's or a hinge's
//! angle, a slider's travel) with its own dynamics J q̈ = Q_elements + Q_own:
//! the reactions of the elements on it, and its own spring, end stops,
//! gravity and joint friction. Joint friction has stiction like contact
//! friction: a presliding spring of rate [`JOINT_RATE`] to an anchor, capped
//! at the friction level (a drawer held by less than its friction does not
//! creep). End stops are spring-dampers of the same rate.

mod half_space;
mod hole;
mod revolute;
mod screw;
mod slider;
mod surface;

pub(crate) use half_space::HalfSpace;
pub(crate) use hole::Hole;
pub(crate) use revolute::Revolute;
#[cfg(test)]
pub(crate) use screw::J_SCREW;
pub(crate) use screw::Screw;
pub(crate) use slider::Slider;
pub(crate) use surface::Surface;

use super::SimError;
use super::mechanism::contact::Law;
use super::mechanism::element::{Body, Placed};
use crate::model::spec::{EnvSpec, Environment, Tool};
use crate::model::task::JointQuantity;
use nalgebra::Vector3;

/// The rate of a joint's stiction spring and end stops [rad/s] (their
/// stiffness is J·ω², their damping ratio [`JOINT_DAMPING`]).
pub(crate) const JOINT_RATE: f64 = 1000.0;
pub(crate) const JOINT_DAMPING: f64 = 0.7;

/// The state of a part's coordinate: q, q̇ (rad or m, and per second).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct JointState {
    pub q: f64,
    pub qd: f64,
}

/// What a part's own dynamics needs besides the elements' reactions.
#[derive(Clone, Copy, Debug)]
pub(crate) struct JointLoad {
    /// Generalized force of the spring, the stops and gravity (not friction).
    pub force: f64,
    /// The friction level the joint's stiction caps at (≥ 0).
    pub friction: f64,
}

/// Any simulated part.
#[derive(Clone, Debug)]
pub(crate) enum Env {
    HalfSpace(HalfSpace),
    Surface(Surface),
    Screw(Screw),
    Revolute(Revolute),
    Slider(Slider),
    Hole(Hole),
}

impl Env {
    /// `tool`: the tool the parts act on (its radius and length shape the
    /// hole's contacts and the screw's recess); `touching` \[kg\]: the mass
    /// of the body that touches them (the tool body behind a wrist, else the
    /// plant); `gravity` [m/s²] loads the parts that move. A peg that does
    /// not fit its hole is refused.
    pub(crate) fn new(
        e: &Environment,
        tool: &Tool,
        touching: f64,
        gravity: Vector3<f64>,
    ) -> Result<Env, SimError> {
        let k = e.contact.stiffness.value.value;
        let law = Law {
            k,
            c: e.contact.damping,
            c_t: 2.0 * (k * touching).sqrt(),
            mu_k: e.contact.friction,
            mu_s: e.contact.static_friction.max(e.contact.friction),
        };
        Ok(match &e.spec {
            EnvSpec::Wall(h) | EnvSpec::Plane(h) => Env::HalfSpace(HalfSpace::new(law, h)),
            EnvSpec::Surface(sf) => Env::Surface(Surface::new(law, sf)),
            EnvSpec::Screw(s) => Env::Screw(Screw::new(e, law, s, tool.diameter / 2.0)),
            EnvSpec::Crank(k) => Env::Revolute(Revolute::crank(law, k)),
            EnvSpec::Hinge(h) => Env::Revolute(Revolute::hinge(law, h, gravity)),
            EnvSpec::Slider(s) => Env::Slider(Slider::new(law, s, gravity)),
            EnvSpec::Hole(h) => Env::Hole(Hole::new(e, law, h, tool)?),
        })
    }

    /// The part's elements on the tool `b` at the current state. `within`:
    /// touches farther apart than this may be left out (see [`Hole::elements`];
    /// the other parts report their few elements always).
    #[inline]
    pub(crate) fn elements(&self, b: &Body, out: &mut Vec<Placed>, within: Option<f64>) {
        match self {
            Env::HalfSpace(h) => out.push(h.element(b)),
            Env::Surface(s) => out.push(s.element(b)),
            Env::Screw(s) => s.elements(b, out),
            Env::Revolute(r) => out.push(r.element(b)),
            Env::Slider(s) => out.push(s.element(b)),
            Env::Hole(h) => h.elements(b, out, within),
        }
    }

    /// Whether the part has unilateral contacts (a grip has none).
    pub(crate) fn has_touches(&self) -> bool {
        !matches!(self, Env::Revolute(_) | Env::Slider(_))
    }

    /// The part's coordinate, if it moves.
    pub(crate) fn joint(&self) -> Option<&JointState> {
        match self {
            Env::Screw(s) => Some(&s.joint),
            Env::Revolute(r) => Some(&r.joint),
            Env::Slider(s) => Some(&s.joint),
            _ => None,
        }
    }

    pub(crate) fn joint_mut(&mut self) -> Option<&mut JointState> {
        match self {
            Env::Screw(s) => Some(&mut s.joint),
            Env::Revolute(r) => Some(&mut r.joint),
            Env::Slider(s) => Some(&mut s.joint),
            _ => None,
        }
    }

    /// The coordinate's inertia (kg·m² or kg).
    pub(crate) fn joint_inertia(&self) -> f64 {
        match self {
            Env::Screw(_) => screw::J_SCREW,
            Env::Revolute(r) => r.inertia,
            Env::Slider(s) => s.mass,
            _ => 1.0,
        }
    }

    /// The coordinate's own load at the current state; `axial` \[N\] is the
    /// normal force the tool puts on the part (a screw's thread friction
    /// grows with it).
    pub(crate) fn joint_load(&self, axial: f64) -> JointLoad {
        match self {
            Env::Screw(s) => s.load(axial),
            Env::Revolute(r) => r.load(),
            Env::Slider(s) => s.load(),
            _ => JointLoad {
                force: 0.0,
                friction: 0.0,
            },
        }
    }

    /// A signal of the part: its angle \[rad\] or travel \[m\].
    pub(crate) fn joint_value(&self, q: JointQuantity) -> f64 {
        match (self, q) {
            (Env::Screw(s), JointQuantity::Angle) => -s.joint.q,
            (Env::Screw(s), JointQuantity::Travel) => s.depth(),
            (Env::Revolute(r), _) => r.joint.q,
            (Env::Slider(s), _) => s.joint.q,
            _ => 0.0,
        }
    }

    /// After a plant step: what happened to the part (a cam-out), once.
    pub(crate) fn settle(&mut self, b: &Body) -> Option<String> {
        match self {
            Env::Screw(s) => s.settle(b),
            _ => None,
        }
    }

    /// The contact law (stiffness, damping, friction).
    pub(crate) fn law(&self) -> &Law {
        match self {
            Env::HalfSpace(h) => &h.law,
            Env::Surface(s) => &s.law,
            Env::Screw(s) => &s.law,
            Env::Revolute(r) => &r.law,
            Env::Slider(s) => &s.law,
            Env::Hole(h) => &h.law,
        }
    }

    /// Stiffest rate [1/s] the part's contacts and grips give the body that
    /// touches them (mass m, smallest rotational inertia `inertia`).
    pub(crate) fn contact_rate(&self, m: f64, inertia: f64) -> f64 {
        let law = self.law();
        let rate = (law.k / m).sqrt().max(law.c / m);
        match self {
            // the recess's tilt and torsion on the tool's rotation
            Env::Screw(s) => rate
                .max((s.tilt_k / inertia).sqrt())
                .max(s.twist_rate(inertia)),
            _ => rate,
        }
    }

    /// Stiffest rate [1/s] of the part's own coordinate: its stops and
    /// stiction, the grip on its inertia, a screw's recess and seat.
    pub(crate) fn joint_rate(&self) -> f64 {
        let law = self.law();
        match self {
            Env::Screw(s) => s.rate().max(JOINT_RATE),
            Env::Revolute(r) => {
                let m_handle = r.inertia / (r.radius * r.radius);
                (law.k / m_handle)
                    .sqrt()
                    .max(law.c / m_handle)
                    .max(JOINT_RATE)
            }
            Env::Slider(s) => (law.k / s.mass).sqrt().max(law.c / s.mass).max(JOINT_RATE),
            _ => 0.0,
        }
    }
}

/// A joint's own end stops: a spring-damper of [`JOINT_RATE`] on the
/// coordinate beyond [lo, hi].
pub(crate) fn stops(j: &JointState, lo: f64, hi: f64, inertia: f64) -> f64 {
    let k = inertia * JOINT_RATE * JOINT_RATE;
    let c = 2.0 * JOINT_DAMPING * inertia * JOINT_RATE;
    if j.q < lo {
        (k * (lo - j.q) - c * j.qd).max(0.0)
    } else if j.q > hi {
        -(k * (j.q - hi) + c * j.qd).max(0.0)
    } else {
        0.0
    }
}
