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

mod crank;
mod half_space;
mod hole;
mod screw;
mod surface;

pub(super) use crank::Crank;
pub(super) use half_space::HalfSpace;
pub(super) use hole::Hole;
pub(super) use screw::Screw;
pub(super) use surface::Surface;

use super::SimError;
use crate::model::spec::{EnvSpec, Environment};
use nalgebra::Vector3;

/// Regularization speed of Coulomb friction [m/s].
pub(super) const V_EPS: f64 = 1e-3;

/// What one environment does to the tool at one instant.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ContactForce {
    /// Force on the tool at its tip, world \[N\].
    pub force: Vector3<f64>,
    /// Torque on the tool, world [N·m] (zero for point contacts).
    pub torque: Vector3<f64>,
    /// Penetration \[m\] (> 0 in contact).
    pub depth: f64,
}

/// The tool as the environments see it: tip position and velocity, angular
/// velocity, and the tool's own axis (its z), world.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tip {
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
    pub axis: Vector3<f64>,
}

/// Any simulated environment.
#[derive(Clone, Debug)]
pub(super) enum Env {
    HalfSpace(HalfSpace),
    Surface(Surface),
    Screw(Screw),
    Crank(Crank),
    Hole(Hole),
}

impl Env {
    /// `tool_radius` \[m\]: the bit's (or peg's) radius. A peg that does not fit
    /// its hole is refused.
    pub(super) fn new(e: &Environment, tool_radius: f64) -> Result<Env, SimError> {
        Ok(match &e.spec {
            EnvSpec::Wall(h) | EnvSpec::Plane(h) => Env::HalfSpace(HalfSpace::new(e, h)),
            EnvSpec::Surface(sf) => Env::Surface(Surface::new(e, sf)),
            EnvSpec::Screw(s) => Env::Screw(Screw::new(e, s, tool_radius)),
            EnvSpec::Crank(k) => Env::Crank(Crank::new(e, k)),
            EnvSpec::Hole(h) => Env::Hole(Hole::new(e, h, tool_radius)?),
        })
    }

    #[inline]
    pub(super) fn contact(&self, tip: &Tip) -> ContactForce {
        match self {
            Env::HalfSpace(h) => h.contact(&tip.p, &tip.v),
            Env::Surface(s) => s.contact(&tip.p, &tip.v),
            Env::Screw(s) => s.contact(tip),
            Env::Crank(c) => c.contact(tip),
            Env::Hole(h) => h.contact(tip),
        }
    }

    /// Advance the environment's own state (the screw's angle) by dt.
    pub(super) fn advance(&mut self, tip: &Tip, dt: f64) {
        match self {
            Env::Screw(s) => s.advance(tip, dt),
            Env::Crank(c) => c.advance(tip, dt),
            _ => {}
        }
    }

    /// Something that happened to the environment (a cam-out), once.
    pub(super) fn take_event(&mut self) -> Option<String> {
        match self {
            Env::Screw(s) => s.take_event(),
            _ => None,
        }
    }

    /// Stiffest rate [1/s] this environment adds for a tool of mass m pushed with ≤ f_max.
    pub(super) fn rate(&self, m: f64, f_max: f64) -> f64 {
        match self {
            Env::HalfSpace(h) => h.rate(m, f_max),
            Env::Surface(s) => s.rate(m, f_max),
            Env::Screw(s) => s.rate(m),
            Env::Crank(c) => c.rate(m),
            Env::Hole(h) => h.rate(m, f_max),
        }
    }
}
