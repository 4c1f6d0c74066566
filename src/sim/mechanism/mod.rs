//! The mechanical system and its integrator: the plant, the tool body behind
//! a compliant wrist (when one is declared), the parts and their coordinates,
//! and the friction anchors of every contact.
//!
//! **Integration.** Velocity Verlet with a predicted velocity, one force
//! evaluation per step (reused as the next step's start):
//!
//!   x₁ = x₀ + h v₀ + ½h² a₀,   ṽ₁ = v₀ + h a₀,   a₁ = a(x₁, ṽ₁),   v₁ = v₀ + ½h (a₀ + a₁).
//!
//! For forces that depend on positions only this is the symplectic velocity
//! Verlet; the predicted velocity makes it second order for velocity-dependent
//! forces too (contact and grip damping, Coriolis, joint damping): the error
//! of ṽ₁ is O(h²), so a₁'s is, and v₁'s local error stays O(h³). Applied to
//! the plant and the parts' coordinates together (a crank's angle is not
//! staggered behind the hand that turns it). A damped contact's force jumps
//! when the contact begins (c·v_n at zero depth): the step that meets it is
//! split at the onset (linear interpolation of the depth), so the jump costs
//! O(h²), not O(h), and the method stays second order through impacts
//! (`src/sim/mechanism/tests.rs` measures the order). The tool body behind a wrist is
//! stepped implicitly within each step ([`tool_body`]): first order, and
//! stable on rigid parts.
//!
//! **Step size.** The runtime takes n = ⌈T·ω_max/0.2⌉ equal steps per control
//! period T, ω_max the stiffest rate the explicit part sees: √(k/m) and c/m
//! of each contact and grip on the plant (without a wrist), of the wrist on
//! the plant (with one; on a URDF arm from its mobility along each wrist
//! axis, λ_max of K^½ J H⁻¹ Jᵀ K^½, at the start), of each part's coordinate (its stops and stiction
//! springs, [`crate::sim::env::JOINT_RATE`], and the grip on its inertia).
//! At ω·h = 0.2 the scheme's phase error is (ωh)²/24 < 0.2 %.

pub(crate) mod contact;
pub(crate) mod element;
pub(crate) mod tool_body;

use super::env::{Env, JOINT_DAMPING, JOINT_RATE};
use super::plant::{Accel, Actuation, Plant, Velocity};
use contact::{Anchor, Anchors, Touch};
use element::{Body, Element, Load, Placed};
use nalgebra::Vector3;
use tool_body::{Flange, ToolBody};

/// A damped touch's state at an evaluation, for locating its events: its
/// environment and slot, depth, and unclamped normal force k δ − c v_n.
#[derive(Clone, Copy, Debug)]
struct Depth {
    env: usize,
    slot: u8,
    depth: f64,
    force: f64,
    /// The normal velocity (into the part, positive) and the law's k and c.
    closing: f64,
    k: f64,
    c: f64,
}

impl Depth {
    /// Whether the touch can begin or release within a step of h: its depth
    /// within twice what its closing speed covers, or its force within what
    /// that changes it by.
    fn may_change(&self, h: f64) -> bool {
        let reach = 2.0 * self.closing.abs() * h + 1e-12;
        self.depth.abs() <= reach
            || (self.depth > 0.0
                && self.force <= (self.k * h + self.c) * 2.0 * self.closing.abs() + self.k * reach)
    }
}

/// Where in a step a damped touch begins (its force jumps to c·|v_n|) or
/// releases (its force reaches zero), by linear interpolation.
#[derive(Clone, Copy, Debug)]
struct Event {
    fraction: f64,
    /// The touch that begins (left out of the first part of the step).
    onset: Option<(usize, u8)>,
}

/// The state a step starts from.
#[derive(Clone, Debug)]
struct Saved {
    plant: Plant,
    joints: Vec<super::env::JointState>,
    anchors: Anchors,
    joint_acc: Vec<f64>,
}

/// What an evaluation sums over the elements.
struct Accumulated {
    f: Vector3<f64>,
    t: Vector3<f64>,
    touching: bool,
    deepest: f64,
    joints: bool,
    record_depths: bool,
    points: Vec<Vector3<f64>>,
    depths: Vec<Depth>,
}

impl Accumulated {
    /// Add one element's load to the wrench on the tool, the parts'
    /// generalized forces and the contact record.
    #[inline]
    fn tally(
        &mut self,
        env: usize,
        pl: &Placed,
        l: &Load,
        b: &Body,
        q_env: &mut [f64],
        axial: &mut [f64],
    ) {
        self.f += l.force;
        self.t += (l.point - b.p).cross(&l.force) + l.torque;
        if self.joints {
            q_env[env] += l.reaction(&pl.joint);
        }
        let Element::Touch { touch, law } = &pl.element else {
            self.touching = true;
            return;
        };
        if self.joints {
            axial[env] += l.normal_force;
        }
        self.deepest = self.deepest.max(touch.depth);
        if touch.depth > 0.0 {
            self.touching = true;
            self.points.push(touch.point);
        }
        if self.record_depths {
            let vn = (b.velocity_at(&touch.point) - touch.surface_velocity).dot(&touch.normal);
            self.depths.push(Depth {
                env,
                slot: touch.slot,
                depth: touch.depth,
                force: law.k * touch.depth - law.c * vn,
                closing: -vn,
                k: law.k,
                c: law.c,
            });
        }
    }
}

/// How an evaluation treats a touch at its onset.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Onset {
    None,
    /// Left out: the instant before it begins.
    Before((usize, u8)),
    /// In contact at zero depth: the instant it has begun.
    At((usize, u8)),
}

/// The slot of a part's joint friction among its friction anchors.
const JOINT_SLOT: u8 = 255;

/// What one evaluation of the state gives.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Eval {
    pub plant: Accel,
    /// The wrench the parts exert on the tool: force at the tool tip and
    /// torque about it, world.
    pub contact: (Vector3<f64>, Vector3<f64>),
    /// What the wrist sensor reads as that wrench (at the nominal tip): the
    /// contact wrench without a wrist, the wrist's reaction less the tool's
    /// weight with one.
    pub sensed: (Vector3<f64>, Vector3<f64>),
    /// Some part touches or holds the tool.
    pub touching: bool,
    /// The deepest penetration of a touch \[m\].
    pub deepest: f64,
    /// The wrench the plant was accelerated by (world force at the tip, with
    /// the disturbance, and torque about it): the parts', or the wrist's.
    pub on_plant: (Vector3<f64>, Vector3<f64>),
}

#[derive(Clone, Debug)]
pub(crate) struct Mechanism {
    pub plant: Plant,
    pub tool: Option<ToolBody>,
    pub envs: Vec<Env>,
    pub anchors: Anchors,
    pub gravity: Vector3<f64>,
    /// The bounded disturbance d of (7-35) on the plant, world \[N\], held over a tick.
    pub disturbance: Vector3<f64>,
    /// The parts' coordinate accelerations at the current state.
    joint_acc: Vec<f64>,
    /// Whether a part can touch the plant (its contact events are located),
    /// and whether a part moves.
    touches: bool,
    joints: bool,
    /// Whether a part can change on its own after a step (a screw cams out).
    settles: bool,
    /// The state a step started from, while it may be split at an event.
    saved: Option<Saved>,
    /// Scratch: the elements of the last evaluation (with their environment),
    /// the tool body's loads, and the touches' depths at a step's start and end.
    elements: Vec<(usize, Placed)>,
    placed: Vec<Placed>,
    loads: Vec<Load>,
    depths: Vec<Depth>,
    depths_start: Vec<Depth>,
    q_env: Vec<f64>,
    axial: Vec<f64>,
    joint_v0: Vec<(f64, f64)>,
    /// The points of the touches that push, world, at the last evaluation.
    pub points: Vec<Vector3<f64>>,
    /// What happened in the parts (a cam-out) since the last call of [`Mechanism::take_events`].
    events: Vec<String>,
}

impl Mechanism {
    pub(crate) fn new(
        plant: Plant,
        tool: Option<ToolBody>,
        envs: Vec<Env>,
        gravity: Vector3<f64>,
    ) -> Mechanism {
        let touches = envs.iter().any(Env::has_touches);
        let joints = envs.iter().any(|e| e.joint().is_some());
        let settles = envs.iter().any(|e| matches!(e, Env::Screw(_)));
        Mechanism {
            joint_acc: vec![0.0; envs.len()],
            plant,
            tool,
            envs,
            anchors: Anchors::default(),
            gravity,
            disturbance: Vector3::zeros(),
            touches,
            joints,
            settles,
            saved: None,
            elements: Vec::new(),
            placed: Vec::new(),
            loads: Vec::new(),
            depths: Vec::new(),
            depths_start: Vec::new(),
            q_env: Vec::new(),
            axial: Vec::new(),
            joint_v0: Vec::new(),
            points: Vec::new(),
            events: Vec::new(),
        }
    }

    /// The tool as the parts see it: the tool body, or the plant's tip.
    pub(crate) fn tool_tip(&self) -> Body {
        match &self.tool {
            Some(t) => t.tip(),
            None => self.plant.tip(),
        }
    }

    fn flange(&self) -> Flange {
        let b = self.plant.tip();
        Flange {
            p: b.p,
            q: b.q,
            v: b.v,
            w: b.w,
        }
    }

    /// The stiffest rate the explicit integrator meets [1/s] (see the module doc).
    pub(crate) fn rate(&self) -> f64 {
        let (m, i) = (self.plant.lightest_mass(), self.plant.smallest_inertia());
        let joints = self.envs.iter().map(Env::joint_rate).fold(0.0, f64::max);
        match &self.tool {
            None => self
                .envs
                .iter()
                .map(|e| e.contact_rate(m, i))
                .fold(joints, f64::max),
            Some(t) => match self.plant.true_mobility() {
                Some(mobility) => t.flange_rate_mobility(&mobility),
                None => t.flange_rate(m, i),
            }
            .max(joints),
        }
    }

    /// Gather the parts' elements on `b` (with their environment); touches
    /// farther apart than `within` may be left out.
    fn gather(&mut self, b: &Body, within: f64) {
        self.elements.clear();
        let mut placed = std::mem::take(&mut self.placed);
        for (i, e) in self.envs.iter().enumerate() {
            placed.clear();
            e.elements(b, &mut placed, Some(within));
            self.elements.extend(placed.iter().map(|p| (i, *p)));
        }
        self.placed = placed;
    }

    /// The accelerations at the current state under the held actuation. With a
    /// wrist the tool body's last step's loads stand for the parts' forces (and
    /// its anchors are already recorded).
    pub(crate) fn evaluate(&mut self, held: &Actuation) -> Eval {
        self.evaluate_at(held, Onset::None)
    }

    /// [`Mechanism::evaluate`] at a touch's onset: the instant before it
    /// begins (left out) or the instant it has (in contact at zero depth).
    fn evaluate_at(&mut self, held: &Actuation, onset: Onset) -> Eval {
        let b = self.tool_tip();
        let n = if self.joints { self.envs.len() } else { 0 };
        let (mut q_env, mut axial) = (
            std::mem::take(&mut self.q_env),
            std::mem::take(&mut self.axial),
        );
        q_env.clear();
        q_env.resize(n, 0.0);
        axial.clear();
        axial.resize(n, 0.0);
        self.points.clear();
        self.depths.clear();
        let mut acc = Accumulated {
            f: Vector3::zeros(),
            t: Vector3::zeros(),
            touching: false,
            deepest: f64::NEG_INFINITY,
            joints: self.joints,
            record_depths: self.touches && self.tool.is_none(),
            points: std::mem::take(&mut self.points),
            depths: std::mem::take(&mut self.depths),
        };
        if self.tool.is_none() {
            // the plant touches the parts: evaluate every element at this state
            self.anchors.begin();
            let mut placed = std::mem::take(&mut self.placed);
            for (env, e) in self.envs.iter().enumerate() {
                placed.clear();
                e.elements(&b, &mut placed, None);
                for pl in &placed {
                    match (&pl.element, onset) {
                        (Element::Touch { touch, .. }, Onset::Before(key))
                            if key == (env, touch.slot) => {}
                        (Element::Touch { touch, law }, _) => {
                            let anchor = self.anchors.get(env, touch.slot);
                            // at its onset, in contact at zero depth
                            let at = onset == Onset::At((env, touch.slot));
                            let touch = Touch {
                                depth: if at {
                                    touch.depth.max(f64::MIN_POSITIVE)
                                } else {
                                    touch.depth
                                },
                                ..*touch
                            };
                            let l = element::touch_load(&touch, law, &b, anchor);
                            self.anchors.record(env, touch.slot, l.anchor);
                            acc.tally(env, pl, &l, &b, &mut q_env, &mut axial);
                        }
                        (e, _) => {
                            let l = element::load(e, &b, None);
                            acc.tally(env, pl, &l, &b, &mut q_env, &mut axial);
                        }
                    }
                }
            }
            self.placed = placed;
        } else {
            // the tool body's step left its loads on its elements
            let (elements, loads) = (
                std::mem::take(&mut self.elements),
                std::mem::take(&mut self.loads),
            );
            for ((env, pl), l) in elements.iter().zip(&loads) {
                acc.tally(*env, pl, l, &b, &mut q_env, &mut axial);
            }
            self.elements = elements;
            self.loads = loads;
        }
        if self.joints {
            for (i, e) in self.envs.iter().enumerate() {
                self.joint_acc[i] = joint_accel(e, i, q_env[i], axial[i], &mut self.anchors);
            }
        }
        self.q_env = q_env;
        self.axial = axial;
        let (f, t) = (acc.f, acc.t);
        let (touching, deepest) = (acc.touching, acc.deepest);
        self.points = acc.points;
        self.depths = acc.depths;
        let g = self.gravity;
        let d = self.disturbance;
        let (on_plant, sensed) = match &self.tool {
            None => ((f + d, t), (f, t)),
            Some(tool) => {
                let fl = self.flange();
                let (fw, tw) = tool.on_flange(&fl);
                let sensed = tool.sensed((fw, tw), &fl, &g);
                ((fw + d, tw), sensed)
            }
        };
        let plant = self.plant.accel(held, &on_plant.0, &on_plant.1, &g);
        Eval {
            plant,
            contact: (f, t),
            sensed,
            touching,
            deepest,
            on_plant,
        }
    }

    /// The last evaluation's plant accelerations again, for the same wrench
    /// on the plant: after a serial arm's dynamics are evaluated anew at a
    /// tick (its tip re-placed by nanometres, which the next step's
    /// evaluation takes up), without evaluating the parts again.
    pub(crate) fn reaccelerate(&self, e: &mut Eval, held: &Actuation) {
        e.plant = self
            .plant
            .accel(held, &e.on_plant.0, &e.on_plant.1, &self.gravity);
    }

    /// The last evaluation with the actuation `old` replaced by `new`, in
    /// place (the accelerations are linear in it; the contacts are not
    /// evaluated again).
    pub(crate) fn reactuate(&self, e: &mut Eval, old: &Actuation, new: &Actuation) {
        e.plant = e.plant.plus(&self.plant.actuation_delta(new, old));
    }

    /// Kinetic energy of the plant and the tool body \[J\].
    pub(crate) fn energy(&self) -> f64 {
        self.plant.energy() + self.tool.as_ref().map_or(0.0, ToolBody::energy)
    }

    pub(crate) fn is_finite(&self) -> bool {
        self.plant.is_finite() && self.tool.as_ref().is_none_or(ToolBody::is_finite)
    }

    /// One step of h from the state whose evaluation is `a0`; returns the
    /// evaluation at the step's end. A damped contact that begins within the
    /// step splits it at the onset.
    pub(crate) fn step(&mut self, held: &Actuation, h: f64, a0: &Eval) -> Eval {
        if !self.touches || self.tool.is_some() || !self.depths.iter().any(|d| d.may_change(h)) {
            return self.substep(held, h, a0, Onset::None);
        }
        self.depths_start.clone_from(&self.depths);
        self.save();
        let a1 = self.substep(held, h, a0, Onset::None);
        let Some(ev) = event(&self.depths_start, &self.depths) else {
            return a1;
        };
        self.restore();
        let s = ev.fraction;
        // to the event, with a beginning touch still apart; then from it, in contact
        let before = ev.onset.map_or(Onset::None, Onset::Before);
        let am = self.substep(held, s * h, a0, before);
        let am = match ev.onset {
            Some(key) => self.evaluate_at(held, Onset::At(key)),
            None => am,
        };
        self.substep(held, (1.0 - s) * h, &am, Onset::None)
    }

    /// Keep the state a step starts from (into reused buffers).
    fn save(&mut self) {
        let mut saved = self.saved.take().unwrap_or_else(|| Saved {
            plant: self.plant.clone(),
            joints: Vec::new(),
            anchors: Anchors::default(),
            joint_acc: Vec::new(),
        });
        saved.plant.clone_from(&self.plant);
        saved.joints.clear();
        saved.joints.extend(
            self.envs
                .iter()
                .map(|e| e.joint().copied().unwrap_or_default()),
        );
        saved.anchors.clone_from(&self.anchors);
        saved.joint_acc.clone_from(&self.joint_acc);
        self.saved = Some(saved);
    }

    /// Back to the state [`Mechanism::save`] kept.
    fn restore(&mut self) {
        let Some(saved) = self.saved.as_ref() else {
            return;
        };
        self.plant.clone_from(&saved.plant);
        for (e, j) in self.envs.iter_mut().zip(&saved.joints) {
            if let Some(x) = e.joint_mut() {
                *x = *j;
            }
        }
        self.anchors.clone_from(&saved.anchors);
        self.joint_acc.clone_from(&saved.joint_acc);
    }

    fn substep(&mut self, held: &Actuation, h: f64, a0: &Eval, onset: Onset) -> Eval {
        let v0: Velocity = self.plant.velocity();
        let mut joint_v0 = std::mem::take(&mut self.joint_v0);
        joint_v0.clear();
        joint_v0.extend(
            self.envs
                .iter()
                .zip(&self.joint_acc)
                .map(|(e, a)| (e.joint().map_or(0.0, |j| j.qd), *a)),
        );
        // the tool body's elements at the step's start
        let tool_start = self.tool.as_ref().map(|t| (t.tip(), self.flange()));
        if let Some((tip, _)) = &tool_start {
            // a touch farther than the tool can move in the step cannot begin in it
            let reach = 2.0 * h * (tip.v.norm() + tip.w.norm() * 0.1) + 1e-7;
            self.gather(tip, reach);
            self.elements.retain(|(_, pl)| match &pl.element {
                Element::Touch { touch, .. } => {
                    touch.depth > -(reach + 2.0 * h * touch.surface_velocity.norm())
                }
                _ => true,
            });
        }
        self.plant.drift(h, &a0.plant);
        for (e, a) in self.envs.iter_mut().zip(&self.joint_acc) {
            if let Some(j) = e.joint_mut() {
                j.q += j.qd * h + a * (0.5 * h * h);
                j.qd += a * h;
            }
        }
        if let Some((_, f0)) = tool_start {
            let f1 = self.flange();
            let g = self.gravity;
            if let Some(tool) = self.tool.as_mut() {
                self.anchors.begin();
                tool.step(
                    h,
                    (&f0, &f1),
                    &self.elements,
                    &mut self.anchors,
                    &g,
                    &mut self.loads,
                );
            }
        }
        let a1 = self.evaluate_at(held, onset);
        self.plant.correct(&v0, h, &a0.plant, &a1.plant);
        for ((e, a), (qd0, acc0)) in self.envs.iter_mut().zip(&self.joint_acc).zip(&joint_v0) {
            if let Some(j) = e.joint_mut() {
                j.qd = qd0 + (acc0 + a) * (0.5 * h);
            }
        }
        self.joint_v0 = joint_v0;
        self.anchors.commit();
        if self.settles {
            let b = self.tool_tip();
            for e in self.envs.iter_mut() {
                if let Some(ev) = e.settle(&b) {
                    self.events.push(ev);
                }
            }
        }
        a1
    }

    /// The events since the last call.
    pub(crate) fn take_events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }
}

/// A part's coordinate acceleration: (Q + own load + joint friction)/J. The
/// friction sticks below its level (a presliding spring of rate
/// [`JOINT_RATE`]) and slips at it.
fn joint_accel(e: &Env, i: usize, q_elements: f64, axial: f64, anchors: &mut Anchors) -> f64 {
    let Some(j) = e.joint() else {
        return 0.0;
    };
    let inertia = e.joint_inertia();
    let load = e.joint_load(axial);
    let mut friction = 0.0;
    if load.friction > 0.0 {
        let k = inertia * JOINT_RATE * JOINT_RATE;
        let c = 2.0 * JOINT_DAMPING * inertia * JOINT_RATE;
        let a = anchors.get(i, JOINT_SLOT).unwrap_or(Anchor {
            point: Vector3::new(j.q, 0.0, 0.0),
            on_tool: Vector3::zeros(),
            slipping: false,
        });
        let trial = -k * (j.q - a.point.x) - c * j.qd;
        let next = if trial.abs() <= load.friction {
            friction = trial;
            Anchor {
                slipping: false,
                ..a
            }
        } else {
            friction = load.friction * trial.signum();
            Anchor {
                point: Vector3::new(j.q + friction / k, 0.0, 0.0),
                on_tool: Vector3::zeros(),
                slipping: true,
            }
        };
        anchors.record(i, JOINT_SLOT, Some(next));
    }
    (q_elements + load.force + friction) / inertia
}

/// The earliest event of a step: a damped touch that begins (its depth
/// crosses zero upward) or releases (its unclamped normal force, or its depth,
/// crosses zero downward), from its state at the step's start and end.
fn event(start: &[Depth], end: &[Depth]) -> Option<Event> {
    let mut first: Option<Event> = None;
    let mut consider = |fraction: f64, onset: Option<(usize, u8)>| {
        if fraction > 1e-9 && fraction < 1.0 - 1e-9 && first.is_none_or(|f| fraction < f.fraction) {
            first = Some(Event { fraction, onset });
        }
    };
    for d1 in end {
        let Some(d0) = start.iter().find(|d| d.env == d1.env && d.slot == d1.slot) else {
            continue;
        };
        let cross = |a: f64, b: f64| a / (a - b);
        if d0.depth <= 0.0 && d1.depth > 0.0 {
            consider(cross(d0.depth, d1.depth), Some((d1.env, d1.slot)));
        } else if d0.depth > 0.0 && d1.depth > 0.0 && d0.force > 0.0 && d1.force <= 0.0 {
            consider(cross(d0.force, d1.force), None);
        } else if d0.depth > 0.0 && d0.force > 0.0 && d1.depth <= 0.0 {
            // released within the step: at the earlier of the force's and the depth's zero
            let f = if d1.force <= 0.0 {
                cross(d0.force, d1.force)
            } else {
                1.0
            };
            consider(f.min(cross(d0.depth, d1.depth)), None);
        }
    }
    first
}

#[cfg(test)]
mod joint_tests;
#[cfg(test)]
mod tests;
