//! The screw of Fig. 7-2c: a helical constraint between the bit and the part.
//!
//! The screw turns by φ about its axis a (out of the part) and advances p·φ
//! along it (right-hand thread: φ < 0 drives it in), so its head surface is at
//! a·x = a·x₀ + pφ. Its own dynamics: J_s φ̈ = τ − τ_thread − τ_seat with the
//! thread friction τ_f regularized below ω_ε = 0.5 rad/s and, once the head
//! seats (depth −pφ ≥ `length`), a stop that rises to `seating_torque` over
//! 0.2 rad. J_s = 1e-4 kg·m² (a screw and the bit's drive train).
//!
//! The bit and the head interact while the bit touches the head (δ = head − tip
//! along a > 0):
//! * axially, a unilateral spring-damper with the task's k_E (the bit's spring):
//!   f_a = max(0, kδ − c·(v_a − pφ̇));
//! * laterally and in tilt, the recess centres the bit: −k·r_⊥ and k·r_b²·(bit axis × a)
//!   with r_b the bit's radius;
//! * in torsion, the recess drives the head through a stiff spring-damper on the
//!   angle between bit and screw, τ = k_φ(θ_b − φ) + c_φ(ω_b − φ̇), k_φ = 2 N·m/rad;
//! * cam-out: the bit holds |τ| ≤ f_a·`cam_out`; beyond it, the bit rides out of
//!   the recess and stays out: no torsion, lateral or tilt coupling from then on.

use super::{ContactForce, Tip};
use crate::model::spec::{Environment, ScrewSpec};
use nalgebra::Vector3;

const J_SCREW: f64 = 1e-4;
const K_TWIST: f64 = 2.0;
const OMEGA_EPS: f64 = 0.5;
const SEAT_ANGLE: f64 = 0.2;

#[derive(Clone, Debug)]
pub(crate) struct Screw {
    pub name: String,
    pub axis: Vector3<f64>,
    pub position: Vector3<f64>,
    /// Pitch p [m/rad], length \[m\].
    pub pitch: f64,
    pub length: f64,
    pub k: f64,
    pub c: f64,
    pub thread_friction: f64,
    pub seating_torque: f64,
    /// Torque per newton of axial force the recess holds \[m\] (∞ when undeclared).
    pub cam_out: f64,
    pub tilt_k: f64,
    /// Screw angle \[rad\] and rate, bit angle about the axis \[rad\].
    pub phi: f64,
    pub phi_dot: f64,
    pub bit_angle: f64,
    pub cammed_out: bool,
    /// An event for the trace, taken by [`Screw::take_event`].
    event: Option<String>,
}

impl Screw {
    pub(crate) fn new(e: &Environment, spec: &ScrewSpec, bit_radius: f64) -> Screw {
        let k = e.contact.stiffness.value.value;
        Screw {
            name: e.name.clone(),
            axis: Vector3::from(spec.axis).normalize(),
            position: Vector3::from(spec.position),
            pitch: spec.pitch,
            length: spec.length,
            k,
            c: e.contact.damping,
            thread_friction: spec.thread_friction,
            seating_torque: spec.seating_torque,
            cam_out: spec.cam_out.map_or(f64::INFINITY, |c| c.value),
            tilt_k: k * bit_radius * bit_radius,
            phi: 0.0,
            phi_dot: 0.0,
            bit_angle: 0.0,
            cammed_out: false,
            event: None,
        }
    }

    /// Depth the screw has gone in \[m\].
    pub(crate) fn depth(&self) -> f64 {
        -self.pitch * self.phi
    }

    fn delta(&self, tip: &Tip) -> f64 {
        self.axis.dot(&(self.position - tip.p)) + self.pitch * self.phi
    }

    /// The axial force and the torsion the recess transmits (before cam-out).
    fn coupling(&self, tip: &Tip) -> (f64, f64) {
        let delta = self.delta(tip);
        if delta <= 0.0 {
            return (0.0, 0.0);
        }
        let va = tip.v.dot(&self.axis) - self.pitch * self.phi_dot;
        let fa = (self.k * delta - self.c * va).max(0.0);
        let twist = if self.cammed_out {
            0.0
        } else {
            let wb = tip.w.dot(&self.axis);
            let c_twist = 2.0 * (K_TWIST * J_SCREW).sqrt();
            K_TWIST * (self.bit_angle - self.phi) + c_twist * (wb - self.phi_dot)
        };
        (fa, twist)
    }

    pub(crate) fn contact(&self, tip: &Tip) -> ContactForce {
        let delta = self.delta(tip);
        let (fa, twist) = self.coupling(tip);
        if delta <= 0.0 {
            return ContactForce {
                depth: delta,
                ..Default::default()
            };
        }
        let mut force = self.axis * fa;
        let mut torque = -self.axis * twist;
        if !self.cammed_out {
            let r = tip.p - self.position;
            let lateral = r - self.axis * r.dot(&self.axis);
            force -= lateral * self.k;
            torque += tip.axis.cross(&self.axis) * self.tilt_k;
        }
        ContactForce {
            force,
            torque,
            depth: delta,
        }
    }

    pub(crate) fn advance(&mut self, tip: &Tip, dt: f64) {
        let (fa, twist) = self.coupling(tip);
        if !self.cammed_out && twist.abs() > fa * self.cam_out {
            self.cammed_out = true;
            self.event = Some(format!(
                "the bit cammed out of `{}`: {:.3} N·m needed, {:.3} N·m held by {:.2} N axially, at {:.2} mm depth",
                self.name,
                twist.abs(),
                fa * self.cam_out,
                fa,
                self.depth() * 1e3
            ));
        }
        let twist = if self.cammed_out { 0.0 } else { twist };
        let friction =
            self.thread_friction * self.phi_dot / (self.phi_dot.powi(2) + OMEGA_EPS.powi(2)).sqrt();
        let over = self.depth() - self.length;
        let seat = if over > 0.0 {
            -(self.seating_torque / SEAT_ANGLE) * over / self.pitch
        } else {
            0.0
        };
        // seat < 0 drives φ down; the stop pushes φ back up (torque +a)
        let acc = (twist - friction - seat) / J_SCREW;
        self.phi_dot += acc * dt;
        self.phi += self.phi_dot * dt;
        self.bit_angle += tip.w.dot(&self.axis) * dt;
    }

    /// The event since the last call, if any.
    pub(crate) fn take_event(&mut self) -> Option<String> {
        self.event.take()
    }

    /// Stiffest rate [1/s]: the bit's spring on the tool, the recess in torsion,
    /// and the regularized thread friction.
    pub(crate) fn rate(&self, m: f64) -> f64 {
        (self.k / m)
            .sqrt()
            .max((K_TWIST / J_SCREW).sqrt())
            .max(self.thread_friction / (OMEGA_EPS * J_SCREW))
            .max((self.seating_torque / SEAT_ANGLE / J_SCREW).sqrt())
    }
}
