//! Peg-in-hole (Fig. 7-2a): a cylindrical peg of diameter d entering a hole of
//! diameter D > d with a 45° chamfer of width c at its mouth, straight walls
//! and a bottom at depth L.
//!
//! Hole frame: origin at the mouth's centre, z along the axis out of the hole.
//! The peg is the tool: its tip is the centre of its bottom face and its axis
//! the tool's z. Contacts are penalty spring-dampers (the task's k_E) with
//! regularized Coulomb friction, each at a point of the peg:
//! * **rim on the chamfer or the top face**: the bottom rim point farthest from
//!   the axis; the chamfer's surface is z = −(R_c − r) for D/2 ≤ r ≤ R_c = D/2 + c,
//!   its normal (−r̂ + ẑ)/√2, the top face z = 0 beyond R_c;
//! * **wall**: the peg's side against the cylinder r = D/2 below the chamfer.
//!   The peg's axis is a line, so its distance to the hole's axis over the
//!   inserted length is largest at an end: the bottom rim, or the peg's side at
//!   the chamfer's lower edge (z = −c). Both are checked; with a tilt both touch
//!   on opposite sides (two-point contact), which with friction is how the peg
//!   wedges and jams;
//! * **bottom**: the lowest rim point against z = −L.
//!
//! Forces act at the contact points, so the contact also produces torques about
//! the tip: the tilting moments the task regulates with `tx = 0; ty = 0`.

use super::{ContactForce, Tip, V_EPS};
use crate::model::spec::{Environment, HoleSpec};
use crate::sim::SimError;
use nalgebra::Vector3;

#[derive(Clone, Debug)]
pub(crate) struct Hole {
    pub origin: Vector3<f64>,
    pub axis: Vector3<f64>,
    /// Hole radius D/2, chamfer width c, depth L, peg radius d/2 \[m\].
    pub radius: f64,
    pub chamfer: f64,
    pub depth: f64,
    pub peg_radius: f64,
    pub k: f64,
    pub c: f64,
    pub mu: f64,
}

impl Hole {
    pub(crate) fn new(e: &Environment, spec: &HoleSpec, peg_radius: f64) -> Result<Hole, SimError> {
        let radius = spec.diameter / 2.0;
        if peg_radius >= radius {
            return Err(SimError::Unsupported(format!(
                "the peg ({:.3} mm) does not fit `{}` ({:.3} mm)",
                2e3 * peg_radius,
                e.name,
                2e3 * radius
            )));
        }
        Ok(Hole {
            origin: Vector3::from(spec.position),
            axis: Vector3::from(spec.axis).normalize(),
            radius,
            chamfer: spec.chamfer,
            depth: spec.depth,
            peg_radius,
            k: e.contact.stiffness.value.value,
            c: e.contact.damping,
            mu: e.contact.friction,
        })
    }

    /// The force of one penalty contact at point `at` with outward normal `n`
    /// and penetration `delta`, and its torque about the tip.
    fn push(
        &self,
        tip: &Tip,
        at: Vector3<f64>,
        n: Vector3<f64>,
        delta: f64,
        out: &mut ContactForce,
    ) {
        if delta <= 0.0 {
            return;
        }
        let v = tip.v + tip.w.cross(&(at - tip.p));
        let vn = v.dot(&n);
        let fn_ = (self.k * delta - self.c * vn).max(0.0);
        let vt = v - n * vn;
        let ft = -vt * (self.mu * fn_ / (vt.norm_squared() + V_EPS * V_EPS).sqrt());
        let f = n * fn_ + ft;
        out.force += f;
        out.torque += (at - tip.p).cross(&f);
        out.depth = out.depth.max(delta);
    }

    pub(crate) fn contact(&self, tip: &Tip) -> ContactForce {
        let a = self.axis;
        let mut out = ContactForce {
            depth: f64::NEG_INFINITY,
            ..Default::default()
        };
        // radial part (⟂ axis) of a point relative to the hole's axis, and its height
        let split = |x: Vector3<f64>| {
            let r = x - self.origin;
            let z = r.dot(&a);
            (r - a * z, z)
        };
        let u = tip.axis.normalize();
        let (tip_r, tip_z) = split(tip.p);
        // the bottom rim point farthest out: along the tip's radial direction, in the rim plane
        let dir = if tip_r.norm() > 1e-12 {
            tip_r.normalize()
        } else {
            let t = if a.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            (t - a * t.dot(&a)).normalize()
        };
        let rim_dir = (dir - u * dir.dot(&u)).normalize();
        let rim = tip.p + rim_dir * self.peg_radius;
        let (rim_r, rim_z) = split(rim);
        let r = rim_r.norm();
        let r_c = self.radius + self.chamfer;
        let outward = if r > 1e-12 { rim_r / r } else { dir };
        // rim on the top face or the chamfer
        if r > r_c {
            self.push(tip, rim, a, -rim_z, &mut out);
        } else if r > self.radius && rim_z > -self.chamfer {
            let surface = -(r_c - r);
            let n = (a - outward) / 2f64.sqrt();
            self.push(tip, rim, n, (surface - rim_z) / 2f64.sqrt(), &mut out);
        }
        // wall: the rim below the chamfer, and the peg's side at the chamfer's lower edge
        if rim_z < -self.chamfer && rim_z > -self.depth {
            self.push(tip, rim, -outward, r - self.radius, &mut out);
        }
        let edge_z = -self.chamfer;
        let along = u.dot(&a);
        if tip_z < edge_z && along.abs() > 1e-6 {
            // the peg's axis at the edge's height, and the side point farthest out there
            let s = (edge_z - tip_z) / along;
            let c = tip.p + u * s;
            let (c_r, _) = split(c);
            if c_r.norm() > 1e-12 {
                let out_dir = c_r.normalize();
                let side = c + (out_dir - u * out_dir.dot(&u)).normalize() * self.peg_radius;
                let (side_r, _) = split(side);
                self.push(tip, side, -out_dir, side_r.norm() - self.radius, &mut out);
            }
        }
        // bottom: the lowest rim point (the rim tilts down on the side the axis leans from)
        let low_dir = {
            let d = -(a - u * a.dot(&u));
            if d.norm() > 1e-9 {
                d.normalize()
            } else {
                rim_dir
            }
        };
        let low = tip.p + low_dir * self.peg_radius;
        let (_, low_z) = split(low);
        self.push(tip, low, a, -self.depth - low_z, &mut out);
        out
    }

    /// Stiffest rate [1/s] for a tool of mass m pushed with ≤ f_max.
    pub(crate) fn rate(&self, m: f64, f_max: f64) -> f64 {
        (self.k / m)
            .sqrt()
            .max((self.c + self.mu * f_max / V_EPS) / m)
    }
}
