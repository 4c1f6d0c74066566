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

use crate::model::formula::Curve;
use crate::model::spec::{EnvSpec, Environment, HalfSpaceSpec, SurfaceSpec};
use nalgebra::Vector3;
use std::cell::Cell;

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
    /// Torque on the tool, world [N·m] (zero for point contacts).
    pub torque: Vector3<f64>,
    /// Penetration [m] (> 0 in contact).
    pub depth: f64,
}

/// The tool as the environments see it: tip position and velocity, angular
/// velocity, and the tool's own axis (its z), world.
#[derive(Clone, Copy, Debug)]
pub struct Tip {
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
    pub axis: Vector3<f64>,
}

impl HalfSpace {
    pub fn new(e: &Environment, h: &HalfSpaceSpec) -> HalfSpace {
        HalfSpace {
            name: e.name.clone(),
            point: Vector3::from(h.point),
            normal: Vector3::from(h.normal).normalize(),
            k: e.contact.stiffness.value.value,
            c: e.contact.damping,
            mu: e.contact.friction,
        }
    }

    #[inline]
    pub fn contact(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> ContactForce {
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
    pub fn rate(&self, m: f64, f_max: f64) -> f64 {
        (self.k / m)
            .sqrt()
            .max((self.c + self.mu * f_max / V_EPS) / m)
    }
}

/// The parametric surface of Example 7-1: the curve (x(s), y(s)) in the plane
/// spanned by `ex`, `ey` at `origin`, extruded along ex × ey; the solid lies
/// on the side opposite the normal (−y', x')/|·| (the side the frame's z
/// points away from). Contact is a half-space at the curve point nearest the
/// tool: accurate while penetration is small against the curvature radius.
#[derive(Clone, Debug)]
pub struct Surface {
    pub plane: HalfSpace,
    pub curve: Curve,
    pub origin: Vector3<f64>,
    pub ex: Vector3<f64>,
    pub ey: Vector3<f64>,
    pub range: [f64; 2],
    /// The last nearest parameter (warm start of the projection) [m].
    pub s: Cell<f64>,
}

impl Surface {
    pub fn new(e: &Environment, sf: &SurfaceSpec) -> Surface {
        Surface {
            plane: HalfSpace {
                name: e.name.clone(),
                point: Vector3::zeros(),
                normal: Vector3::z(),
                k: e.contact.stiffness.value.value,
                c: e.contact.damping,
                mu: e.contact.friction,
            },
            curve: sf.curve.clone(),
            origin: Vector3::from(sf.origin),
            ex: Vector3::from(sf.x_axis).normalize(),
            ey: Vector3::from(sf.y_axis).normalize(),
            range: sf.range,
            s: Cell::new(sf.start),
        }
    }

    /// Point, unit tangent and unit normal of the curve at s (world).
    pub fn at(&self, s: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (x, dx) = self.curve.x.eval(s);
        let (y, dy) = self.curve.y.eval(s);
        let n = (dx * dx + dy * dy).sqrt().max(1e-12);
        (
            self.origin + self.ex * x + self.ey * y,
            (self.ex * dx + self.ey * dy) / n,
            (self.ey * dx - self.ex * dy) / n,
        )
    }

    /// Angle of the tangent in the curve's plane [rad].
    pub fn tangent_angle(&self, s: f64) -> f64 {
        let (_, dx) = self.curve.x.eval(s);
        let (_, dy) = self.curve.y.eval(s);
        dy.atan2(dx)
    }

    /// The parameter of the curve point nearest p: Gauss–Newton from the last one,
    /// clamped to the range.
    pub fn nearest(&self, p: &Vector3<f64>) -> f64 {
        let mut s = self.s.get();
        for _ in 0..4 {
            let (c, _, _) = self.at(s);
            let (_, dx) = self.curve.x.eval(s);
            let (_, dy) = self.curve.y.eval(s);
            let d = self.ex * dx + self.ey * dy;
            let step = -(c - p).dot(&d) / d.norm_squared().max(1e-12);
            s = (s + step).clamp(self.range[0], self.range[1]);
            if step.abs() < 1e-12 {
                break;
            }
        }
        self.s.set(s);
        s
    }

    pub fn contact(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> ContactForce {
        let s = self.nearest(p);
        let (point, _, normal) = self.at(s);
        let plane = HalfSpace {
            point,
            normal,
            ..self.plane.clone()
        };
        plane.contact(p, v)
    }
}

/// Any simulated environment.
#[derive(Clone, Debug)]
pub enum Env {
    HalfSpace(HalfSpace),
    Surface(Surface),
    Screw(super::screw::Screw),
    Crank(super::crank::Crank),
    Hole(super::hole::Hole),
}

impl Env {
    /// `tool_radius` [m]: the bit's (or peg's) radius. A peg that does not fit
    /// its hole is refused.
    pub fn new(e: &Environment, tool_radius: f64) -> Result<Env, String> {
        Ok(match &e.spec {
            EnvSpec::Wall(h) | EnvSpec::Plane(h) => Env::HalfSpace(HalfSpace::new(e, h)),
            EnvSpec::Surface(sf) => Env::Surface(Surface::new(e, sf)),
            EnvSpec::Screw(s) => Env::Screw(super::screw::Screw::new(e, s, tool_radius)),
            EnvSpec::Crank(k) => Env::Crank(super::crank::Crank::new(e, k)),
            EnvSpec::Hole(h) => Env::Hole(super::hole::Hole::new(e, h, tool_radius)?),
        })
    }

    pub fn name(&self) -> &str {
        match self {
            Env::HalfSpace(h) => &h.name,
            Env::Surface(s) => &s.plane.name,
            Env::Screw(s) => &s.name,
            Env::Crank(c) => &c.name,
            Env::Hole(h) => &h.name,
        }
    }

    #[inline]
    pub fn contact(&self, tip: &Tip) -> ContactForce {
        match self {
            Env::HalfSpace(h) => h.contact(&tip.p, &tip.v),
            Env::Surface(s) => s.contact(&tip.p, &tip.v),
            Env::Screw(s) => s.contact(tip),
            Env::Crank(c) => c.contact(tip),
            Env::Hole(h) => h.contact(tip),
        }
    }

    /// Advance the environment's own state (the screw's angle) by dt.
    pub fn advance(&mut self, tip: &Tip, dt: f64) {
        match self {
            Env::Screw(s) => s.advance(tip, dt),
            Env::Crank(c) => c.advance(tip, dt),
            _ => {}
        }
    }

    /// Something that happened to the environment (a cam-out), once.
    pub fn take_event(&mut self) -> Option<String> {
        match self {
            Env::Screw(s) => s.take_event(),
            _ => None,
        }
    }

    /// Stiffest rate [1/s] this environment adds for a tool of mass m pushed with ≤ f_max.
    pub fn rate(&self, m: f64, f_max: f64) -> f64 {
        match self {
            Env::HalfSpace(h) => h.rate(m, f_max),
            Env::Surface(s) => s.plane.rate(m, f_max),
            Env::Screw(s) => s.rate(m),
            Env::Crank(c) => c.rate(m),
            Env::Hole(h) => h.rate(m, f_max),
        }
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
