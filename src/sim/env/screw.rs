//! The screw of Fig. 7-2c: a helical constraint between the part and the
//! screw, driven by the bit.
//!
//! The screw turns by φ about its axis a (out of the part) and advances p·φ
//! along it (right-hand thread: φ < 0 drives it in), so its head surface is at
//! a·x = a·x₀ + pφ. Its own dynamics: J_s φ̈ = Q − τ_friction − τ_seat with
//! J_s = 1e-4 kg·m² (a screw and the bit's drive train). The thread carries
//! the axial load: the bit's push f_a on the head is the reaction the thread
//! turns into torque, Q_thread = −f_a·p (the virtual work of the head moving
//! a·p per radian), so a frictionless thread of lead p reacts on the bit with
//! τ_z = −p·f_z, the reciprocal natural constraint of the task. The thread's
//! friction grows with the axial load, τ_f = τ₀ + μ_t·f_a·(d₂/2)/cos α (a
//! power screw's, to first order in the lead), with stiction. Once the head
//! seats (depth −pφ ≥ `length`), a stop rises to `seating_torque` over 0.2 rad.
//!
//! The bit and the head interact while the bit touches the head (δ = head − tip
//! along a > 0):
//! * axially, a unilateral spring-damper with the task's k_E (the bit's spring);
//! * laterally and in tilt, the recess centres the bit: −k·r_⊥ and
//!   k·r_b²·(bit axis × a) with r_b the bit's radius;
//! * in torsion, the recess drives the head through a stiff spring-damper on the
//!   angle between bit and screw, τ = k_φ(θ_b − φ) + c_φ(ω_b − φ̇), k_φ = 2 N·m/rad;
//! * cam-out: the bit holds |τ| ≤ f_a·`cam_out`; beyond it, the bit rides out of
//!   the recess and stays out: no torsion, lateral or tilt coupling from then on.

use super::{JointLoad, JointState};
use crate::model::spec::{Environment, ScrewSpec};
use crate::sim::mechanism::contact::{Law, Touch};
use crate::sim::mechanism::element::{self, Body, Element, Joint, Placed};
use nalgebra::{UnitQuaternion, Vector3};
use std::cell::Cell;

pub(crate) const J_SCREW: f64 = 1e-4;
const K_TWIST: f64 = 2.0;
const SEAT_ANGLE: f64 = 0.2;

#[derive(Clone, Debug)]
pub(crate) struct Screw {
    pub name: String,
    pub axis: Vector3<f64>,
    pub position: Vector3<f64>,
    pub spec: ScrewSpec,
    /// The head contact's law (frictionless: the recess holds the bit laterally).
    pub law: Law,
    /// Torque per newton of axial force the recess holds \[m\] (∞ when undeclared).
    pub cam_out: f64,
    pub tilt_k: f64,
    pub joint: JointState,
    /// The tool's orientation at the start, and the bit's angle about the axis
    /// since then, unwrapped from the last value read.
    pub q0: Cell<Option<UnitQuaternion<f64>>>,
    pub bit_angle: Cell<f64>,
    pub cammed_out: bool,
}

impl Screw {
    pub(crate) fn new(e: &Environment, law: Law, spec: &ScrewSpec, bit_radius: f64) -> Screw {
        Screw {
            name: e.name.clone(),
            axis: Vector3::from(spec.axis).normalize(),
            position: Vector3::from(spec.position),
            spec: spec.clone(),
            law: Law {
                mu_k: 0.0,
                mu_s: 0.0,
                ..law
            },
            cam_out: spec.cam_out.map_or(f64::INFINITY, |c| c.value),
            tilt_k: law.k * bit_radius * bit_radius,
            joint: JointState::default(),
            q0: Cell::new(None),
            bit_angle: Cell::new(0.0),
            cammed_out: false,
        }
    }

    /// Depth the screw has gone in \[m\].
    pub(crate) fn depth(&self) -> f64 {
        -self.spec.pitch * self.joint.q
    }

    /// The bit's turn about the axis since the start \[rad\], unwrapped.
    fn bit_angle_of(&self, q: &UnitQuaternion<f64>) -> f64 {
        let q0 = match self.q0.get() {
            Some(q0) => q0,
            None => {
                self.q0.set(Some(*q));
                *q
            }
        };
        let r = q * q0.inverse();
        let raw = 2.0 * r.coords.xyz().dot(&self.axis).atan2(r.w);
        let prev = self.bit_angle.get();
        let tau = std::f64::consts::TAU;
        let a = prev + (raw - prev + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI;
        self.bit_angle.set(a);
        a
    }

    fn head(&self, b: &Body) -> Touch {
        Touch {
            slot: 0,
            point: b.p,
            normal: self.axis,
            depth: self.axis.dot(&(self.position - b.p)) + self.spec.pitch * self.joint.q,
            surface_velocity: self.axis * (self.spec.pitch * self.joint.qd),
        }
    }

    pub(crate) fn elements(&self, b: &Body, out: &mut Vec<Placed>) {
        let touch = self.head(b);
        let pitch = self.spec.pitch;
        out.push(Placed {
            element: Element::Touch {
                touch,
                law: self.law,
            },
            joint: Joint::Point(self.axis * pitch),
        });
        let bit = self.bit_angle_of(&b.q);
        if touch.depth <= 0.0 || self.cammed_out {
            return;
        }
        let r = b.p - self.position;
        out.push(Placed {
            element: Element::Tie {
                point: b.p,
                target: self.position + self.axis * r.dot(&self.axis),
                target_velocity: Vector3::zeros(),
                k: self.law.k,
                c: self.law.c,
                plane: Some(self.axis),
            },
            joint: Joint::None,
        });
        out.push(Placed {
            element: Element::Tilt {
                axis: self.axis,
                k: self.tilt_k,
            },
            joint: Joint::None,
        });
        out.push(Placed {
            element: Element::Twist {
                axis: self.axis,
                error: bit - self.joint.q,
                rate: self.joint.qd,
                k: K_TWIST,
                c: 2.0 * (K_TWIST * J_SCREW).sqrt(),
            },
            joint: Joint::Axis(self.axis),
        });
    }

    /// The seat's torque (pushing φ back up past the seating depth) and the
    /// thread's friction at axial load `axial` \[N\].
    pub(crate) fn load(&self, axial: f64) -> JointLoad {
        let over = self.depth() - self.spec.length;
        let seat = if over > 0.0 {
            (self.spec.seating_torque / SEAT_ANGLE) * over / self.spec.pitch
        } else {
            0.0
        };
        JointLoad {
            force: seat,
            friction: self.spec.friction_torque(axial),
        }
    }

    /// After a plant step: cam out when the recess would have to transmit more
    /// torque than the axial force holds (once, for good).
    pub(crate) fn settle(&mut self, b: &Body) -> Option<String> {
        if self.cammed_out {
            return None;
        }
        let touch = self.head(b);
        if touch.depth <= 0.0 {
            return None;
        }
        let v = b.velocity_at(&touch.point) - touch.surface_velocity;
        let fa = (self.law.k * touch.depth - self.law.c * v.dot(&self.axis)).max(0.0);
        let twist = element::load(
            &Element::Twist {
                axis: self.axis,
                error: self.bit_angle.get() - self.joint.q,
                rate: self.joint.qd,
                k: K_TWIST,
                c: 2.0 * (K_TWIST * J_SCREW).sqrt(),
            },
            b,
            None,
        )
        .torque
        .dot(&self.axis)
        .abs();
        if twist <= fa * self.cam_out {
            return None;
        }
        self.cammed_out = true;
        Some(format!(
            "the bit cammed out of `{}`: {:.3} N·m needed, {:.3} N·m held by {:.2} N axially, at {:.2} mm depth",
            self.name,
            twist,
            fa * self.cam_out,
            fa,
            self.depth() * 1e3
        ))
    }

    /// The recess's torsion on a tool of rotational inertia i [1/s].
    pub(crate) fn twist_rate(&self, i: f64) -> f64 {
        (K_TWIST / i)
            .sqrt()
            .max(2.0 * (K_TWIST * J_SCREW).sqrt() / i)
    }

    /// Stiffest rate [1/s] of the screw's own coordinate: the recess in
    /// torsion, the seat, and the head's spring through the thread.
    pub(crate) fn rate(&self) -> f64 {
        let p = self.spec.pitch;
        (K_TWIST / J_SCREW)
            .sqrt()
            .max((self.spec.seating_torque / SEAT_ANGLE / J_SCREW).sqrt())
            .max((self.law.k * p * p / J_SCREW).sqrt())
    }
}
