//! The runtime: a compiled task's plant, environments, sensor, disturbance,
//! phase machine, moving frames and the current phase's controller, advanced
//! one control tick at a time. [`Runtime::new`] validates the artifact and
//! builds every part (as Clarabel's solver validates at construction);
//! [`Runtime::step`] cannot meet a malformed task.
//!
//! One tick at t: the frame's axes now; the wrench the sensor reads (the
//! contact wrench at the tip, or the wrist's reaction at the flange); the
//! signals (frame positions, twist, wrench, times, the parts' coordinates);
//! the divergence check; the phase machine (aborts, then guards, then the
//! timeout; a new phase is entered at the same t and the tick starts over);
//! the time limit and the wall-clock deadline; the controller's command,
//! saturated and held (zero-order hold, no delay: TF0503's model) with the
//! robot's gravity compensation, while the mechanism ([`super::mechanism`])
//! is sub-stepped under it and the disturbance.

use super::control::{Command, Controller, Model};
use super::disturbance::Disturbance;
use super::env::Env;
use super::frames::MovingFrame;
use super::machine::{Next, PhaseMachine};
use super::mechanism::tool_body::{Flange, ToolBody};
use super::mechanism::{Eval, Mechanism};
use super::plant::{self, Actuation, Plant};
use super::sensor::Sensor;
use super::signals::Signals;
use super::target::TargetLaw;
use super::trace::{CONTACT_POINTS, JOINT_SIGNALS, Sample, Trace};
use super::{DEFAULT_MAX_STEPS, MIN_SUBSTEPS, Options, RUNAWAY_DEPTH, STEP_RATE, SimError, Work};
use crate::model::artifact::{
    AxesRule, CompiledPhase, CompiledTask, JointQuantity, OriginRule, PhaseRef, PlantSpec, Tool,
};
use crate::model::outcome::Ending;
use crate::model::spec::Wrist;
use crate::model::target::TargetProgram;
use crate::model::task::{Condition, Environment, Signal, Timeout, World};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3, Vector6};
use rand::SeedableRng;

/// Where the run is after a call of [`Runtime::step`].
pub enum Step {
    /// A control tick ran (its sample went to the sink), or a new phase was
    /// entered at the same instant and the tick starts over.
    Running,
    /// The run is over.
    Ended(Ending),
}

pub struct Runtime<'a> {
    task: &'a CompiledTask,
    opts: Options,
    mech: Mechanism,
    /// The last evaluation of the mechanism (at the current state) and the
    /// actuation it was made under.
    last: Eval,
    held: Actuation,
    /// The robot's gravity compensation: −(m̂ + tool) g at the tip \[N\], world.
    hold_up: Vector3<f64>,
    sensor: Sensor,
    /// The sensor's reading at the last tick it was read, and that tick's
    /// time: a phase entered at an instant is decided again at the same
    /// instant, on the same reading (the sensor is sampled, and its filter
    /// stepped, once per tick).
    sensed_at: Option<(f64, Vector6<f64>)>,
    disturbance: Disturbance,
    machine: PhaseMachine,
    /// Each phase's frame, resolved once.
    frames: Vec<MovingFrame>,
    controller: Controller,
    /// The export target's program and its law in the current phase, when
    /// the run simulates a target (`run --as`): it replaces `controller`.
    target: Option<(&'a TargetProgram, TargetLaw)>,
    /// Servo ticks per tick under a target's law (1 under taskframe's own).
    servo_ticks: usize,
    /// Stepping the ending phase's release ([`Runtime::release`]), and
    /// what it did.
    releasing: bool,
    released: Option<super::trace::Released>,
    model: Model,
    /// The wrist's translational compliance in the flange's axes (diagonal,
    /// constant), when the tool has a wrist.
    wrist_compliance: Option<Matrix3<f64>>,
    /// The tool's orientation and position at the start.
    q0: UnitQuaternion<f64>,
    start: Vector3<f64>,
    period: f64,
    force_limit: f64,
    torque_limit: f64,
    /// Plant steps per tick.
    substeps: usize,
    /// What the run costs at its simulated-time limit.
    work: Work,
    /// The environments with a coordinate (their signals).
    trace_joints: Vec<(usize, String)>,
    max_time: f64,
    t: f64,
    ticks: u64,
    /// What happened in the environments (a cam-out), with its time \[s\].
    events: Vec<(f64, String)>,
    /// The tick's command and sample, rewritten in place every tick.
    cmd: Command,
    sample: Sample,
    /// The tip at the last tick, for the phase's `distance` (None before the first).
    last_tip: Option<Vector3<f64>>,
    /// The frame's axes at each phase visit: at its first tick and its last.
    frame_visits: Vec<super::trace::FrameVisit>,
}

/// A rotation's columns (the frame's axes in world).
fn columns(r: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|j| [r[(0, j)], r[(1, j)], r[(2, j)]])
}

fn v6(v: &Vector6<f64>) -> [f64; 6] {
    std::array::from_fn(|i| v[i])
}

/// blockdiag(Rᵀ, Rᵀ) · w: world → frame.
#[inline]
fn to_frame(r: &Matrix3<f64>, w: &Vector6<f64>) -> Vector6<f64> {
    let f = r.tr_mul(&w.fixed_rows::<3>(0));
    let t = r.tr_mul(&w.fixed_rows::<3>(3));
    Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
}

/// A motion coordinate off its reference by more than the phase's
/// `deviation` (linear) or `rot_deviation` (angular) limit: what UR's force
/// mode stops the robot for.
fn deviation_exceeded(p: &CompiledPhase, error: &Vector6<f64>) -> Option<String> {
    let l = &p.limits;
    if l.deviation.is_none() && l.rot_deviation.is_none() {
        return None;
    }
    for (i, slot) in p.slots.iter().enumerate() {
        if p.sigma[i] != 1 {
            continue;
        }
        let c = &slot.row.coef;
        let angular = c[..3].iter().all(|x| *x == 0.0);
        let (limit, unit, scale) = if angular {
            (l.rot_deviation, "deg", 180.0 / std::f64::consts::PI)
        } else {
            (l.deviation, "mm", 1e3)
        };
        if let Some(limit) = limit
            && error[i].abs() > limit
        {
            return Some(format!(
                "`{}` is {:.3} {unit} off its reference, beyond the phase's limit of {:.3} {unit}",
                slot.row.text,
                error[i].abs() * scale,
                limit * scale
            ));
        }
    }
    None
}

/// An artifact whose parts do not fit together (an edited or corrupted file).
fn invalid(what: impl Into<String>) -> SimError {
    SimError::Invalid(what.into())
}

/// A signal the sample has: an axis of the six, the norm of the first or
/// the last three.
fn signal_ok(s: &Signal) -> bool {
    match s {
        Signal::Axis { axis, .. } => *axis < 6,
        Signal::Norm { first_axis, .. } => *first_axis == 0 || *first_axis == 3,
        _ => true,
    }
}

/// Every signal of a condition exists (the nesting is bounded by the JSON
/// reader's recursion limit).
fn condition_ok(c: &Condition) -> bool {
    match c {
        Condition::Compare { signal, .. } => signal_ok(signal),
        Condition::And { all } => all.iter().all(condition_ok),
        Condition::Or { any } => any.iter().all(condition_ok),
    }
}

/// Check the references and numbers `step` relies on.
fn validate(task: &CompiledTask) -> Result<(), SimError> {
    let rate = task.control.rate_hz;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(invalid(format!(
            "the control rate {rate} Hz is not positive"
        )));
    }
    if task.phases.is_empty() {
        return Err(invalid("the task has no phases"));
    }
    let (n_phases, n_frames, n_envs, n_tools) = (
        task.phases.len(),
        task.frames.len(),
        task.environments.len(),
        task.tools.len(),
    );
    let phase_ok = |r: &PhaseRef| !matches!(r, PhaseRef::Phase(i) if i.0 >= n_phases);
    for p in &task.phases {
        if p.frame.0 >= n_frames {
            return Err(invalid(format!("phase `{}` names no frame", p.name)));
        }
        let targets = p
            .transitions
            .iter()
            .chain(&p.aborts)
            .map(|t| &t.target)
            .chain(p.timeout.as_ref().map(|t| &t.target));
        if !targets.into_iter().all(phase_ok) {
            return Err(invalid(format!(
                "phase `{}` goes to a phase that does not exist",
                p.name
            )));
        }
    }
    for p in &task.phases {
        let conditions = p.transitions.iter().chain(&p.aborts).map(|t| &t.when);
        if !conditions.into_iter().all(condition_ok) {
            return Err(invalid(format!(
                "phase `{}` has a condition on a signal that does not exist",
                p.name
            )));
        }
    }
    for e in &task.expectations {
        use crate::model::task::ExpectKind;
        let ok = match &e.kind {
            ExpectKind::Reach { phase, within } => {
                phase_ok(phase) && within.is_none_or(|w| w.is_finite())
            }
            ExpectKind::NoContactLoss { during } => during.as_ref().is_none_or(phase_ok),
            ExpectKind::NoDivergence => true,
            ExpectKind::Stat { signal, during, .. } => {
                signal_ok(signal) && during.as_ref().is_none_or(phase_ok)
            }
        };
        if !ok {
            return Err(invalid(format!(
                "expectation `{}` reads a signal or a phase that does not exist",
                e.text
            )));
        }
    }
    for e in &task.environments {
        if let crate::model::spec::EnvSpec::Surface(sp) = &e.spec
            && !(sp.range[0] < sp.range[1] && (sp.range[0]..=sp.range[1]).contains(&sp.start))
        {
            return Err(invalid(format!(
                "surface `{}` has a range that does not run upwards through its start",
                e.name
            )));
        }
    }
    for f in &task.frames {
        // the origin's and the axes' references, each checked (an origin on
        // one part and axes on another are two references)
        let origin_env = match &f.origin_rule {
            OriginRule::Handle { environment } | OriginRule::Surface { environment } => {
                Some(environment.0)
            }
            _ => None,
        };
        let axes_env = match &f.axes_rule {
            AxesRule::Revolute { environment, .. } | AxesRule::Surface { environment, .. } => {
                Some(environment.0)
            }
            _ => None,
        };
        let origin_tool = match &f.origin_rule {
            OriginRule::Tool { tool } => Some(tool.0),
            _ => None,
        };
        let axes_tool = match &f.axes_rule {
            AxesRule::Tool { tool } => Some(tool.0),
            _ => None,
        };
        let env_bad = [origin_env, axes_env]
            .into_iter()
            .flatten()
            .any(|e| e >= n_envs);
        let tool_bad = [origin_tool, axes_tool]
            .into_iter()
            .flatten()
            .any(|t| t >= n_tools);
        if env_bad || tool_bad {
            return Err(invalid(format!(
                "frame `{}` follows something the task does not declare",
                f.name
            )));
        }
    }
    Ok(())
}

/// What a run's mechanism is built from.
struct Parts<'p> {
    world: &'p World,
    plant: &'p crate::model::spec::Plant,
    tools: &'p [Tool],
    environments: &'p [Environment],
}

/// The mechanism at the start and what the run needs of its making.
struct Built {
    q0: UnitQuaternion<f64>,
    start: Vector3<f64>,
    hold_up: Vector3<f64>,
    mech: Mechanism,
}

/// Build the plant, the tool body behind a wrist and the parts at the start.
fn build(parts: &Parts) -> Result<Built, SimError> {
    let tool = parts
        .tools
        .first()
        .ok_or_else(|| SimError::Unsupported("the task declares no tool".into()))?;
    let gravity = Vector3::from(parts.world.gravity);
    let q0 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        tool.rotation_matrix(),
    ));
    let plant = initial_plant(parts.plant, tool, q0, gravity)?;
    // the body that touches the parts: the tool body behind a wrist, else the plant
    let touching = match &tool.wrist {
        Some(_) => tool.mass,
        None => plant.lightest_mass(),
    };
    let envs = parts
        .environments
        .iter()
        .map(|e| Env::new(e, tool, touching, gravity))
        .collect::<Result<Vec<_>, _>>()?;
    let start = plant.p();
    let flange = {
        let b = plant.tip();
        Flange {
            p: b.p,
            q: b.q,
            v: b.v,
            w: b.w,
        }
    };
    let tool_body = ToolBody::new(tool, &flange);
    // the robot holds up its own mass as its model has it, and the tool's
    let payload = if tool_body.is_some() { tool.mass } else { 0.0 };
    // an arm's own weight is in its ĝ(q)
    let own = match plant {
        Plant::Rigid { .. } => parts.plant.mass().estimate,
        Plant::Arm { .. } | Plant::Serial(_) => 0.0,
    };
    let hold_up = -gravity * (own + payload);
    let mech = Mechanism::new(plant, tool_body, envs, gravity);
    Ok(Built {
        q0,
        start,
        hold_up,
        mech,
    })
}

/// The simulated-time limit: `max_time`, else the phases' timeouts + 1 s
/// (10 s for a phase without one).
fn max_time_of<'t>(
    max_time: Option<f64>,
    timeouts: impl Iterator<Item = Option<&'t Timeout>>,
) -> f64 {
    max_time.unwrap_or_else(|| {
        1.0 + timeouts
            .map(|t| t.map_or(crate::model::work::DEFAULT_PHASE_TIME, |t| t.after))
            .sum::<f64>()
    })
}

/// What a run of `mech` at `rate_hz` to `max_time` costs.
fn work_of(mech: &Mechanism, rate_hz: f64, max_time: f64, refine: usize) -> Work {
    let (period, rate) = (1.0 / rate_hz, mech.rate());
    Work {
        rate,
        period,
        max_time,
        ticks: (max_time / period).ceil().max(1.0),
        substeps: substeps_for(period, rate) * refine.max(1) as f64,
    }
}

impl<'a> Runtime<'a> {
    /// Validate the artifact and build every part of the run.
    pub fn new(task: &'a CompiledTask, opts: &Options) -> Result<Runtime<'a>, SimError> {
        Runtime::with_target(task, None, opts)
    }

    /// [`Runtime::new`], the phases run by an export target's program
    /// instead of taskframe's own laws ([`super::target`]): `task` is then
    /// the artifact at the target's cycle rate ([`super::target_artifact`]).
    pub fn with_target(
        task: &'a CompiledTask,
        program: Option<&'a TargetProgram>,
        opts: &Options,
    ) -> Result<Runtime<'a>, SimError> {
        validate(task)?;
        if let Some(p) = program {
            super::target::check(task, p)?;
        }
        let Built {
            q0,
            start,
            hold_up,
            mut mech,
        } = build(&Parts {
            world: &task.world,
            plant: &task.plant,
            tools: &task.tools,
            environments: &task.environments,
        })?;
        // every phase's controller builds: a phase entered later cannot fail
        for p in &task.phases {
            Controller::new(p)?;
        }
        let controller = Controller::new(&task.phases[0])?;
        let frames = task
            .phases
            .iter()
            .map(|p| MovingFrame::new(task, p.frame))
            .collect();
        let period = 1.0 / task.control.rate_hz;
        let held = Actuation::Wrench(Vector3::zeros(), Vector3::zeros());
        let held = match &mech.plant {
            Plant::Arm { .. } => Actuation::Joints(nalgebra::Vector2::zeros()),
            Plant::Serial(_) => Actuation::Torques(Default::default()),
            _ => held,
        };
        let last = mech.evaluate(&held);
        let (force_limit, torque_limit) = (task.plant.limits.force(), task.plant.limits.torque());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
        let disturbance = Disturbance::new(&mut rng);
        let max_time = max_time_of(
            opts.max_time,
            task.phases.iter().map(|p| p.timeout.as_ref()),
        );
        let mut work = work_of(&mech, task.control.rate_hz, max_time, opts.refine);
        // the servo re-commands the plant `servo_ticks` times a cycle
        // (`refine` times more in a convergence study): whole runs of plant
        // steps between its ticks
        let servo_ticks = program.map_or(1, |p| {
            p.law.servo_ticks(p.robot.rate_hz) * opts.refine.max(1)
        });
        if program.is_some() {
            let n = servo_ticks as f64;
            work.substeps = (work.substeps / n).ceil() * n;
        }
        let limit = opts.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
        if !work.within(limit) {
            return Err(SimError::WorkLimit { work, limit });
        }
        // within the limit, so within a usize
        let substeps = work.substeps as usize;
        Ok(Runtime {
            task,
            opts: opts.clone(),
            start,
            mech,
            last,
            held,
            hold_up,
            sensor: Sensor::new(task.sensor.as_ref(), period, rng),
            sensed_at: None,
            disturbance,
            machine: PhaseMachine::new(task, period),
            frames,
            controller,
            target: program.map(|p| (p, TargetLaw::new(&p.phases[0], &p.robot, servo_ticks))),
            servo_ticks,
            releasing: false,
            released: None,
            model: model(task),
            wrist_compliance: task.tools[0].wrist.as_ref().map(wrist_compliance),
            q0,
            period,
            force_limit,
            torque_limit,
            substeps,
            work,
            trace_joints: super::trace::joint_columns(task),
            max_time,
            t: 0.0,
            ticks: 0,
            events: Vec::new(),
            cmd: Command::default(),
            sample: Sample::default(),
            last_tip: None,
            frame_visits: Vec::new(),
        })
    }

    /// Advance one control tick, handing its sample to `sink` (or enter a
    /// phase, or end the run).
    pub fn step(&mut self, sink: &mut dyn FnMut(&Sample)) -> Result<Step, SimError> {
        let t = self.t;
        let phase = self.machine.phase;
        let p = &self.task.phases[phase.0];
        let mf = &self.frames[phase.0];
        let frame = &self.task.frames[mf.frame.0];
        if let Plant::Serial(s) = &mut self.mech.plant {
            // the tick's dynamics, the tip where the joints put it
            s.refresh();
            if let Some(reason) = s.limit_violation() {
                return Ok(Step::Ended(Ending::Failed {
                    reason: format!("protective stop at t = {t:.4} s: {reason}"),
                    by: crate::model::outcome::FailedBy::ProtectiveStop,
                }));
            }
            self.mech.reaccelerate(&mut self.last, &self.held);
        }
        let tip_now = self.mech.plant.tip();
        let q = tip_now.q;
        let rc = mf.rotation(q, self.q0, &self.mech.envs);
        // a phase's first tick records its frame; its exit is recorded when
        // it is left (below) or the run ends (`into_trace`): off the hot path
        if self.frame_visits.len() < self.machine.entries.len() {
            let axes = columns(&rc);
            self.frame_visits.push(super::trace::FrameVisit {
                entry: axes,
                exit: axes,
            });
        }
        let (cf, ct) = self.last.contact;
        let true_w = Vector6::new(cf.x, cf.y, cf.z, ct.x, ct.y, ct.z);
        let (sf, st) = self.last.sensed;
        let sensed = Vector6::new(sf.x, sf.y, sf.z, st.x, st.y, st.z);
        let reading = match self.sensed_at {
            Some((at, w)) if at == t => w,
            _ => {
                let w = self.sensor.sample(&sensed);
                self.sensed_at = Some((t, w));
                w
            }
        };
        let w_frame = to_frame(&rc, &reading);
        let (bv, bw) = (tip_now.v, tip_now.w);
        let twist = to_frame(&rc, &Vector6::new(bv.x, bv.y, bv.z, bw.x, bw.y, bw.z));
        let rot = (q * self.q0.inverse()).scaled_axis();
        let bp = tip_now.p;
        let rel = rc.transpose() * (bp - Vector3::from(frame.reference));
        let rrel = rc.transpose() * rot;
        // a whole number of periods, as exactly as the run's time is
        let phase_time = ((t - self.machine.t_enter) / self.period).round() * self.period;
        // the tick's sample is built in place; the signals read its arrays
        let sample = &mut self.sample;
        sample.t = t;
        sample.phase = phase.0;
        sample.phase_time = phase_time;
        if let Some(last) = self.last_tip {
            sample.distance += (bp - last).norm();
        }
        self.last_tip = Some(bp);
        sample.position = [bp.x, bp.y, bp.z];
        sample.rotation = [rot.x, rot.y, rot.z];
        sample.frame_position = [rel.x, rel.y, rel.z, rrel.x, rrel.y, rrel.z];
        sample.twist = v6(&twist);
        sample.wrench = v6(&w_frame);
        joints(&self.trace_joints, &self.mech.envs, &mut sample.joints);
        if !self.mech.is_finite()
            || self.mech.energy() > 1e6
            || (bp - self.start).norm_squared() > 100.0
            || self.last.deepest > RUNAWAY_DEPTH
        {
            return Ok(Step::Ended(Ending::Diverged {
                reason: format!("the plant state left bounds at t = {t:.4} s"),
            }));
        }
        let next = if self.releasing {
            Next::Stay
        } else {
            self.machine.next(p, &Signals::of(&self.sample), t)
        };
        match next {
            Next::Stay => {}
            Next::Ended(e) => return Ok(Step::Ended(e)),
            Next::Entered(i) => {
                // this tick's frame is the left phase's last
                if let Some(v) = self.frame_visits.last_mut() {
                    v.exit = columns(&rc);
                }
                self.controller = Controller::new(&self.task.phases[i.0])?;
                if let Some((program, law)) = &mut self.target {
                    law.enter(&program.phases[i.0]);
                }
                self.sample.distance = 0.0;
                return Ok(Step::Running);
            }
        }
        if t >= self.max_time && !self.releasing {
            return Ok(Step::Ended(Ending::TimeLimit));
        }
        self.ticks += 1;
        if let Some(deadline) = self.opts.deadline
            && self.ticks.is_multiple_of(64)
            && std::time::Instant::now() >= deadline
        {
            return Err(SimError::Deadline { sim_time: t });
        }
        // the arm's force loop scales by the effective mass 1/(dᵀ Λ̂⁻¹ d) along a row,
        // Λ̂⁻¹ = J Ĥ⁻¹ Jᵀ (7-29); behind a wrist, k̂_E along a row is the part's in
        // series with the wrist's
        self.model.tip_mobility = self
            .mech
            .plant
            .tip_mobility()
            .map(|l| rc.transpose() * l * rc);
        if let Some(rot) = self.mech.plant.tip_rot_mobility() {
            // the tip's effective inertia about each frame axis, 1/(eᵀ Λ̂⁻¹ e)
            let m = rc.transpose() * rot * rc;
            self.model.inertia = std::array::from_fn(|i| 1.0 / m[(i, i)].max(1e-12));
        }
        if let Some(c) = &self.wrist_compliance {
            let r = rc.transpose() * q.to_rotation_matrix().into_inner();
            self.model.wrist_compliance = Some(r * c * r.transpose());
        }
        let cmd = &mut self.cmd;
        match &mut self.target {
            // the cycle's first servo tick: the law's cycle on the sensed
            // wrench, then the servo (the rest run in `advance`)
            Some((_, law)) => law.command_into(
                self.period / self.servo_ticks as f64,
                &twist,
                &w_frame,
                &rc,
                &self.model,
                cmd,
            ),
            None => self.controller.command_into(
                phase_time,
                self.period,
                &twist,
                &w_frame,
                &self.model,
                cmd,
            ),
        }
        if let Some(reason) = deviation_exceeded(p, &cmd.error) {
            return Ok(Step::Ended(Ending::Failed {
                reason: format!("protective stop at t = {t:.4} s: {reason}"),
                by: crate::model::outcome::FailedBy::ProtectiveStop,
            }));
        }
        // saturated at the plant's limits, held over the tick
        let (held, wc) =
            self.mech
                .plant
                .actuate(cmd, &rc, self.force_limit, self.torque_limit, &self.hold_up);
        let tool_tip = match &self.mech.tool {
            Some(t) => t.tip().p,
            None => tip_now.p,
        };
        let sample = &mut self.sample;
        sample.wrench_true = v6(&to_frame(&rc, &true_w));
        sample.command = v6(&wc);
        sample.setpoint_wrench = v6(&cmd.setpoint_wrench);
        sample.setpoint_twist = v6(&cmd.desired_twist);
        sample.error = v6(&cmd.error);
        sample.contact = self.last.touching;
        sample.tool_position = [tool_tip.x, tool_tip.y, tool_tip.z];
        sample.contacts = contact_points(&self.mech.points, &mut sample.contact_points);
        match (&self.mech.plant, &held) {
            (Plant::Arm { arm, .. }, Actuation::Joints(tau)) => {
                for k in 0..2 {
                    sample.arm[k] = [arm.q[k], arm.qd[k], tau[k]];
                }
            }
            (Plant::Serial(s), Actuation::Torques(tau)) => {
                for k in 0..s.n.min(sample.arm.len()) {
                    sample.arm[k] = [s.q[k], s.qd[k], tau[k]];
                }
            }
            _ => {}
        }
        let held_on = self.advance(held, &rc, p)?;
        self.sample.contact &= held_on;
        sink(&self.sample);
        // time is the tick count times the period, not a running sum: a
        // guard `t > 0.5 s` fires at tick 501 at 1 kHz, not at 500 when
        // 500 additions of 1 ms round to 0.5000000000000003
        self.t = self.ticks as f64 * self.period;
        Ok(Step::Running)
    }

    /// Sub-step the mechanism over the tick under the held actuation and the
    /// bounded disturbance d of (7-35) (the phase's `disturbance`, held over
    /// the tick); true when contact held at every plant step (a bounce
    /// between two samples is a loss too).
    ///
    /// The wall-clock deadline is polled here too, every
    /// [`DEADLINE_POLL`] plant steps: one tick of a stiff contact can take
    /// millions of them.
    ///
    /// Under an export target's law the tick is the target's cycle, and the
    /// robot's position servo re-commands the plant `servo_ticks` times
    /// in it ([`Runtime::servo_tick`]), the arm's dynamics held over the
    /// cycle as over any tick.
    fn advance(
        &mut self,
        mut held: Actuation,
        rc: &Matrix3<f64>,
        p: &CompiledPhase,
    ) -> Result<bool, SimError> {
        let h = self.period / self.substeps as f64;
        self.mech.disturbance = self.disturbance.at(self.t, p.gains.params.disturbance, rc);
        self.mech.reactuate(&mut self.last, &self.held, &held);
        // the disturbance changes with the tick: evaluate anew when it acts
        if self.mech.disturbance != Vector3::zeros() {
            self.last = self.mech.evaluate(&held);
        }
        let mut touching = true;
        let segments = self.servo_ticks;
        for segment in 0..segments {
            if segment > 0 {
                let next = self.servo_tick(rc);
                self.mech.reactuate(&mut self.last, &held, &next);
                held = next;
            }
            touching &= self.plant_steps(&held, h, self.substeps / segments)?;
        }
        for ev in self.mech.take_events() {
            self.events.push((self.t, ev));
        }
        self.held = held;
        Ok(touching)
    }

    /// `n` plant steps of `h` under `held`; true when contact held at every
    /// one. In runs of [`DEADLINE_POLL`] steps, the clock looked at between
    /// them: nothing is added to the step itself.
    fn plant_steps(&mut self, held: &Actuation, h: f64, n: usize) -> Result<bool, SimError> {
        let mut touching = true;
        let mut left = n;
        while left > 0 {
            let n = left.min(DEADLINE_POLL);
            for _ in 0..n {
                let a = self.mech.step(held, h, &self.last);
                touching &= a.touching;
                self.last = a;
            }
            left -= n;
            if left > 0
                && let Some(deadline) = self.opts.deadline
                && std::time::Instant::now() >= deadline
            {
                return Err(SimError::Deadline { sim_time: self.t });
            }
        }
        Ok(touching)
    }

    /// One of the servo's ticks inside a target's cycle: the target law's
    /// servo on the tool's twist now (the cycle's law ran at the tick's
    /// start), saturated at the plant's limits.
    fn servo_tick(&mut self, rc: &Matrix3<f64>) -> Actuation {
        let tip = self.mech.plant.tip();
        let twist = to_frame(
            rc,
            &Vector6::new(tip.v.x, tip.v.y, tip.v.z, tip.w.x, tip.w.y, tip.w.z),
        );
        if let Some((_, law)) = &mut self.target {
            // the wrench is read only at the cycle's first tick
            law.command_into(
                self.period / self.servo_ticks as f64,
                &twist,
                &Vector6::zeros(),
                rc,
                &self.model,
                &mut self.cmd,
            );
        }
        let (held, _) = self.mech.plant.actuate(
            &self.cmd,
            rc,
            self.force_limit,
            self.torque_limit,
            &self.hold_up,
        );
        held
    }

    /// What the run costs at its simulated-time limit.
    pub fn work(&self) -> Work {
        self.work
    }

    /// The trace of the run (without samples: they went to the caller).
    pub fn into_trace(mut self, ending: Ending) -> Trace {
        // the run ended at a tick that did not move the plant: the frame
        // now is the last phase's at its last tick
        let q = self.mech.plant.tip().q;
        let rc = self.frames[self.machine.phase.0].rotation(q, self.q0, &self.mech.envs);
        if let Some(v) = self.frame_visits.last_mut() {
            v.exit = columns(&rc);
        }
        self.machine.finish(self.task, &ending, self.t);
        Trace {
            task: self.task.task.clone(),
            phases: self.task.phases.iter().map(|p| p.name.clone()).collect(),
            joints: self.trace_joints,
            arm_joints: super::trace::arm_joints(self.task),
            entries: self.machine.entries,
            samples: Vec::new(),
            events: self.events,
            ending,
            sim_time: self.t,
            rate_hz: self.task.control.rate_hz,
            frames: self.frame_visits,
            release: self.released,
            margins: self.machine.margins,
        }
    }

    /// After `done` under an export target's law: the ending phase's
    /// release ([`crate::model::target::Release`]), as the exported program
    /// runs it before force control ends: the ramp's whole cycles, then
    /// cycles until every pushed axis reads at most the threshold, at most
    /// the settle time's. The phase machine is not consulted and the
    /// samples go nowhere (the verdict is the task's, up to `done`); the
    /// run's time and events stay those at `done` (the last phase's frame is
    /// read where the release ends, its motion axes held). Nothing without
    /// a target or a release.
    pub fn release(&mut self) -> Result<(), SimError> {
        let phase = self.machine.phase.0;
        let Some((program, law)) = &mut self.target else {
            return Ok(());
        };
        let Some(r) = program.phases.get(phase).and_then(|p| p.release) else {
            return Ok(());
        };
        law.release(&r);
        let (t_done, ticks, events) = (self.t, self.ticks, self.events.len());
        let force_at_done = self.last.contact.0.norm();
        // whole cycles, as the program counts them
        let rate = self.task.control.rate_hz;
        let most = ((r.duration + r.settle) * rate).ceil().max(0.0) as usize;
        let ramp = (r.duration * rate).ceil().max(0.0) as usize;
        let mut peak = force_at_done;
        self.releasing = true;
        let mut result = Ok(());
        let (mut cycles, mut let_go) = (0, false);
        let mut at_ramp_end = force_at_done;
        while cycles < most && !let_go {
            match self.step(&mut |_| {}) {
                Ok(Step::Running) => peak = peak.max(self.last.contact.0.norm()),
                Ok(Step::Ended(_)) => break,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
            cycles += 1;
            if cycles == ramp {
                at_ramp_end = self.last.contact.0.norm();
            }
            let_go = cycles >= ramp
                && self
                    .target
                    .as_ref()
                    .is_some_and(|(_, law)| law.let_go(r.threshold));
        }
        self.releasing = false;
        self.released = Some(super::trace::Released {
            duration: r.duration,
            settle: r.settle,
            threshold: r.threshold,
            time: cycles as f64 / rate,
            let_go,
            force_at_done,
            peak,
            force_at_ramp_end: at_ramp_end,
            force_at_switch: self.last.contact.0.norm(),
        });
        (self.t, self.ticks) = (t_done, ticks);
        self.events.truncate(events);
        result
    }
}

/// Plant steps between two looks at the wall clock inside a tick.
const DEADLINE_POLL: usize = 4096;

/// Plant steps per control period for the stiffest rate the explicit
/// integrator meets: ω·h ≤ [`STEP_RATE`], at least [`MIN_SUBSTEPS`].
/// A float: for an absurd rate it need not fit an integer ([`Work`] caps it).
pub(crate) fn substeps_for(period: f64, rate: f64) -> f64 {
    (period * rate / STEP_RATE).ceil().max(MIN_SUBSTEPS as f64)
}

/// The wrist's translational compliance in the tool's axes \[m/N\].
fn wrist_compliance(w: &Wrist) -> Matrix3<f64> {
    let k = w.translational();
    Matrix3::from_diagonal(&Vector3::new(1.0 / k[0], 1.0 / k[1], 1.0 / k[2]))
}

/// The first [`CONTACT_POINTS`] contact points into `out`, NaN where there
/// are fewer; returns how many there are.
#[inline]
fn contact_points(points: &[Vector3<f64>], out: &mut [[f64; 3]; CONTACT_POINTS]) -> u8 {
    for (k, o) in out.iter_mut().enumerate() {
        *o = points.get(k).map_or([f64::NAN; 3], |p| [p.x, p.y, p.z]);
    }
    points.len().min(255) as u8
}

/// The parts' coordinates for the signals into `out`: per environment (the
/// first [`JOINT_SIGNALS`]), its angle and its travel (zero for a part
/// without a coordinate).
fn joints(trace_joints: &[(usize, String)], envs: &[Env], out: &mut [[f64; 2]; JOINT_SIGNALS]) {
    if trace_joints.is_empty() {
        return;
    }
    for (o, e) in out.iter_mut().zip(envs) {
        if e.joint().is_some() {
            *o = [
                e.joint_value(JointQuantity::Angle),
                e.joint_value(JointQuantity::Travel),
            ];
        }
    }
}

/// The estimates the controllers use: m̂ and Î, the largest k̂_E among the
/// environments with its gain margin β = α_k·α_m (7-39), and δ_k.
fn model(task: &CompiledTask) -> Model {
    let mass = task.plant.mass();
    let stiffness = || task.environments.iter().map(|e| e.contact.stiffness.value);
    let k_hat = stiffness().map(|k| k.estimate).fold(0.0, f64::max);
    let beta_k = stiffness().map(|k| k.gain_margin()).fold(1.0, f64::max);
    Model {
        // the arm's hybrid law uses Ĥ(q) through (7-34); m̂ is its (7-19) scale
        mass: mass.estimate,
        inertia: match &task.plant.spec {
            PlantSpec::Cartesian(c) => c.inertia_estimate,
            // the arms' are their tip's effective inertia, set per tick
            PlantSpec::TwoLink(_) | PlantSpec::Urdf(_) => [1e-3; 3],
        },
        k_hat: if k_hat > 0.0 { k_hat } else { 1.0 },
        beta: beta_k * mass.gain_margin(),
        beta_m: mass.gain_margin(),
        delta_k: stiffness().map(|k| k.relative_error()).fold(0.0, f64::max),
        tip_mobility: None,
        wrist_compliance: None,
    }
}

/// The plant at the start: the rigid body at the tool's start pose, or the arm
/// at its start angles (whose tip must be where the tool starts).
fn initial_plant(
    plant: &crate::model::spec::Plant,
    tool: &Tool,
    q0: UnitQuaternion<f64>,
    gravity: Vector3<f64>,
) -> Result<Plant, SimError> {
    match &plant.spec {
        PlantSpec::Cartesian(c) => Ok(Plant::Rigid {
            body: plant::Body::at_rest(Vector3::from(tool.start), q0),
            inertial: plant::Inertial {
                mass: c.mass.value,
                inertia: Matrix3::from_diagonal(&Vector3::from(c.inertia)),
            },
        }),
        PlantSpec::Urdf(u) => {
            let s = plant::Serial::new(
                std::sync::Arc::new(u.chain.clone()),
                &u.start,
                (u.mass_scale.value, u.payload),
                (u.mass_scale.estimate, u.payload_estimate),
                &u.viscous,
                &u.coulomb,
                &u.joint_torque_limits,
                gravity,
                q0,
            )
            .ok_or_else(|| {
                SimError::Unsupported(format!(
                    "the arm `{}` has no positive-definite inertia at its start",
                    u.file
                ))
            })?;
            let tip = s.tip.p;
            let gap = (tip - Vector3::from(tool.start)).norm();
            if gap > 1e-3 {
                return Err(SimError::Unsupported(format!(
                    "the arm's start angles put its tip at ({:.4}, {:.4}, {:.4}) m, but tool `{}` starts at ({:.4}, {:.4}, {:.4}) m",
                    tip.x, tip.y, tip.z, tool.name, tool.start[0], tool.start[1], tool.start[2]
                )));
            }
            Ok(Plant::Serial(Box::new(s)))
        }
        PlantSpec::TwoLink(a) => {
            let q = a.start_angles;
            let base = a.base;
            let arm = plant::TwoLink {
                l: a.link_lengths,
                m: a.link_masses,
                m_hat: a.link_masses_estimate,
                d: a.joint_friction,
                base: nalgebra::Vector2::new(base[0], base[1]),
                tau_max: a.joint_torque_limits,
                gravity: gravity.xy(),
                q: nalgebra::Vector2::from(q),
                qd: nalgebra::Vector2::zeros(),
                trig_cache: std::cell::Cell::new(None),
            };
            let tip = arm.tip();
            let gap = ((tip.x - tool.start[0]).powi(2)
                + (tip.y - tool.start[1]).powi(2)
                + (base[2] - tool.start[2]).powi(2))
            .sqrt();
            if gap > 1e-3 {
                return Err(SimError::Unsupported(format!(
                    "the arm's start angles put its tip at ({:.4}, {:.4}, {:.4}) m, but tool `{}` starts at ({:.4}, {:.4}, {:.4}) m",
                    tip.x, tip.y, base[2], tool.name, tool.start[0], tool.start[1], tool.start[2]
                )));
            }
            Ok(Plant::Arm {
                angle0: q[0] + q[1],
                angle0_sc: (q[0] + q[1]).sin_cos(),
                axis0: q0 * Vector3::z(),
                arm,
                z: base[2],
                q0,
            })
        }
    }
}
