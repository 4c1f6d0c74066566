//! The runtime: a compiled task executed on a simulated plant in contact.
//!
//! `CompiledTask → sim::run → Trace → verdict::judge → Verdict`.
//!
//! One control tick every T = 1/rate: the wrench sensor is sampled, guards,
//! aborts and the timeout are evaluated, the phase's controller computes the
//! actuator wrench, which is held (zero-order hold) while the plant is
//! sub-stepped. The sub-step is chosen from the stiffest contact rate and the
//! lightest mass so that ω·dt ≤ 0.2 (see [`rigid`]), at least
//! [`MIN_SUBSTEPS`] per tick; at k_E = 1e7 N/m on 0.1 kg and 1 kHz that is 50
//! sub-steps per tick. The ω·dt rule alone keeps the sampled loop on the exact
//! zero-order-hold model TF0503 analyses (leapfrog, second order): force_1dof
//! at ω·T = 0.1 with one step per tick stays within 7 mN of it on 10 N (1.8 mN
//! with two steps; the test allows 50 mN). Everything is
//! deterministic for a seed: the only randomness is the sensor noise and the
//! disturbance's waves, drawn from a ChaCha8 generator seeded with it. The
//! disturbance d of (7-35) is the phase's declared bound D, as a sum of two
//! sinusoids (1–10 Hz) per frame axis with |d| ≤ D, so that the minimum bias
//! of (7-43) is exercised at its own bound. A run diverges on NaN, 1 MJ of
//! kinetic energy, 10 m of travel or 5 cm of penetration.
//!
//! Modelled so far: the Cartesian plant (6-DOF rigid body) and the planar
//! two-link arm of Fig. 7-3 (end-effector-space control (7-34)), walls,
//! planes and parametric surfaces with damping and Coulomb friction, the
//! screw (thread, seating, cam-out), the crank, the chamfered hole, the wrench sensor (noise, bias,
//! first-order filter), hybrid (7-19), sliding-mode ((7-37)–(7-41)) and
//! impedance (7-5) control, frames fixed, moving with the tool or riding on a
//! surface's curve (Example 7-1) or turning with a crank. What cannot be
//! modelled (a peg that does not fit) is refused with [`SimError::Unsupported`].

pub mod arm;
pub mod control;
pub mod crank;
pub mod env;
pub mod hole;
pub mod plant;
pub mod plot;
pub mod rigid;
pub mod screw;
pub mod verdict;

use crate::model::artifact::{
    AxesRule, CompiledTask, Condition, FrameId, PhaseRef, PlantSpec, Signal,
};
use crate::model::axis::VarKind;
pub use crate::model::outcome::{Ending, FailedBy};
use control::{Model, PhaseController};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3, Vector6};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// The task needs a model the simulator does not have yet.
    Unsupported(String),
    /// The wall-clock deadline of [`Options::deadline`] passed at this simulated time [s].
    Deadline { sim_time: f64 },
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::Unsupported(s) => write!(f, "cannot simulate this task yet: {s}"),
            SimError::Deadline { sim_time } => write!(
                f,
                "the wall-clock limit passed after {sim_time:.3} s simulated"
            ),
        }
    }
}

impl std::error::Error for SimError {}

impl crate::model::outcome::ExitStatus for SimError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// Penetration beyond which a run has diverged [m]: no compliant contact
/// deforms 5 cm.
pub const RUNAWAY_DEPTH: f64 = 0.05;

/// Fewest plant steps per control tick (the ω·dt ≤ 0.2 rule decides above it).
pub const MIN_SUBSTEPS: usize = 1;

/// Run options.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Stop after this much simulated time [s] (default: the sum of the phases' timeouts + 1 s).
    pub max_time: Option<f64>,
    /// Give up with [`SimError::Deadline`] when the wall clock passes this
    /// instant (checked every 64 ticks): a batch's `--case-timeout`.
    pub deadline: Option<std::time::Instant>,
}

/// One control tick, compliance frame of the phase unless noted.
#[derive(Clone, Debug, Serialize)]
pub struct Sample {
    /// Time since the start [s].
    pub t: f64,
    /// Index of the phase, and the time since it was entered [s].
    pub phase: usize,
    pub phase_time: f64,
    /// Tool tip position, world [m]; tool rotation vector since the start, world [rad].
    pub position: [f64; 3],
    pub rotation: [f64; 3],
    /// The phase's signal values: positions relative to the frame's reference, in frame axes.
    pub frame_position: [f64; 6],
    pub twist: [f64; 6],
    /// Measured (noisy, filtered) and true contact wrench.
    pub wrench: [f64; 6],
    pub wrench_true: [f64; 6],
    /// Actuator wrench commanded.
    pub command: [f64; 6],
    /// Desired contact wrench and twist.
    pub setpoint_wrench: [f64; 6],
    pub setpoint_twist: [f64; 6],
    /// Motion errors X_d − X of the motion coordinates.
    pub error: [f64; 6],
    /// Whether an environment touched the tool at the sample and at every
    /// plant step until the next one (a bounce between samples counts as a loss).
    pub contact: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct Trace {
    pub task: String,
    pub phases: Vec<String>,
    /// (phase index, entry time) in order of visit.
    pub entries: Vec<(usize, f64)>,
    pub samples: Vec<Sample>,
    /// What happened in the environments (a cam-out), with its time [s].
    pub events: Vec<(f64, String)>,
    pub ending: Ending,
    pub sim_time: f64,
}

fn v6(v: &Vector6<f64>) -> [f64; 6] {
    std::array::from_fn(|i| v[i])
}

/// blockdiag(Rᵀ, Rᵀ) · w: world → frame.
fn to_frame(r: &Matrix3<f64>, w: &Vector6<f64>) -> Vector6<f64> {
    let f = r.transpose() * w.fixed_rows::<3>(0);
    let t = r.transpose() * w.fixed_rows::<3>(3);
    Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
}

/// Simulate a compiled task, keeping every sample in the trace.
pub fn run(task: &CompiledTask, opts: &Options) -> Result<Trace, SimError> {
    let mut samples = Vec::new();
    let mut trace = run_with(task, opts, &mut |s: &Sample| samples.push(s.clone()))?;
    trace.samples = samples;
    Ok(trace)
}

/// Simulate a compiled task, handing each sample to `sink` as it is made and
/// keeping none (the returned trace's `samples` is empty): a run then holds
/// what its sink keeps, and the loop allocates nothing per tick.
pub fn run_with(
    task: &CompiledTask,
    opts: &Options,
    sink: &mut dyn FnMut(&Sample),
) -> Result<Trace, SimError> {
    let tool = task
        .tools
        .first()
        .ok_or_else(|| SimError::Unsupported("the task declares no tool".into()))?;
    let tool_radius = tool.diameter / 2.0;
    let mut envs = Vec::new();
    for e in &task.environments {
        envs.push(env::Env::new(e, tool_radius).map_err(SimError::Unsupported)?);
    }
    let (inertia, i_hat) = match &task.plant.spec {
        PlantSpec::Cartesian(c) => (c.inertia, c.inertia_estimate),
        PlantSpec::TwoLink(_) => ([1e-3; 3], [1e-3; 3]),
    };
    let mass = task.plant.mass();
    let k_hat = task
        .environments
        .iter()
        .map(|e| e.contact.stiffness.value.estimate)
        .fold(0.0, f64::max);
    let beta_k = task
        .environments
        .iter()
        .map(|e| e.contact.stiffness.value.gain_margin())
        .fold(1.0, f64::max);
    let model = Model {
        // the arm's hybrid law uses Ĥ(q) through (7-34); m̂ is its (7-19) scale
        mass: mass.estimate,
        inertia: i_hat,
        k_hat: if k_hat > 0.0 { k_hat } else { 1.0 },
        beta: beta_k * mass.gain_margin(),
        beta_m: mass.gain_margin(),
        delta_k: task
            .environments
            .iter()
            .map(|e| e.contact.stiffness.value.relative_error())
            .fold(0.0, f64::max),
        tip_inertia: None,
    };
    let mut controllers = Vec::new();
    let mut phase_frames = Vec::new();
    for p in &task.phases {
        controllers.push(PhaseController::new(p).map_err(SimError::Unsupported)?);
        phase_frames.push(phase_frame(task, p.frame));
    }
    let q0 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        Matrix3::from_fn(|i, j| tool.rotation[j][i]),
    ));
    let mut body = initial_plant(task, tool, q0, inertia)?;
    let start = body.p();
    let period = 1.0 / task.control.rate_hz;
    let (force_limit, torque_limit) = (task.plant.limits.force(), task.plant.limits.torque());
    let f_limit = if force_limit.is_finite() {
        force_limit
    } else {
        1e3
    };
    let m_light = body.lightest_mass();
    // stability needs ω·dt ≤ 0.2 for the stiffest rate: the contact springs, and the
    // viscous rate μ f_n/(v_ε m) of regularized friction, which grows with the normal
    // force. That one is re-evaluated every tick from the contact force now (twice it,
    // at least 1 N, at most the plant's limit), so that light contact is not stepped as
    // finely as the heaviest push the plant could make. Leapfrog's accuracy for the
    // slower closed loop needs a few steps per tick.
    let substeps_for = |envs: &[env::Env], f_now: f64| {
        let f = (2.0 * f_now).clamp(1.0, f_limit);
        let rate = envs.iter().map(|e| e.rate(m_light, f)).fold(0.0, f64::max);
        ((period * rate / 0.2).ceil() as usize).max(MIN_SUBSTEPS)
    };
    let max_time = opts.max_time.unwrap_or_else(|| {
        1.0 + task
            .phases
            .iter()
            .map(|p| p.timeout.as_ref().map_or(10.0, |t| t.after))
            .sum::<f64>()
    });

    // sensor: noise [N, N·m], bias, first-order filter
    let sensor = task.sensor.as_ref();
    let noise = sensor.map_or([0.0, 0.0], |s| s.noise);
    let bias = sensor.map_or([0.0, 0.0], |s| s.bias);
    let alpha = sensor.and_then(|s| s.filter_hz).map_or(1.0, |fc| {
        1.0 - (-2.0 * std::f64::consts::PI * fc * period).exp()
    });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let unit = Normal::new(0.0, 1.0).expect("a unit normal");
    // disturbance waves per frame axis: frequencies in [1, 10] Hz, phases, from the seed
    let dist_waves: [(f64, f64, f64, f64); 3] = std::array::from_fn(|_| {
        let u = |rng: &mut rand_chacha::ChaCha8Rng| rand::Rng::random::<f64>(rng);
        (
            1.0 + 9.0 * u(&mut rng),
            1.0 + 9.0 * u(&mut rng),
            2.0 * std::f64::consts::PI * u(&mut rng),
            2.0 * std::f64::consts::PI * u(&mut rng),
        )
    });

    let mut filtered = Vector6::zeros();
    let mut entries = vec![(0usize, 0.0)];
    let mut events = Vec::new();
    let mut phase = 0usize;
    let mut t_enter = 0.0;
    let mut t = 0.0;
    let names: Vec<String> = task.phases.iter().map(|p| p.name.clone()).collect();
    // the contact wrench on the tool and the deepest penetration [m]
    let contact_depth = |envs: &[env::Env], tip: &env::Tip| {
        let (mut f, mut m) = (Vector3::zeros(), Vector3::zeros());
        let mut depth = f64::NEG_INFINITY;
        for e in envs {
            let c = e.contact(tip);
            f += c.force;
            m += c.torque;
            depth = depth.max(c.depth);
        }
        (Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z), depth)
    };
    let mut ticks = 0u64;
    let ending = loop {
        let p = &task.phases[phase];
        let pf = &phase_frames[phase];
        let frame = &task.frames[pf.frame.0];
        let rc0 = pf.rc0;
        let rc = match pf.turn {
            Turn::Fixed => rc0,
            Turn::Tool => (body.q() * q0.inverse()).to_rotation_matrix().into_inner() * rc0,
            // Example 7-1: turn about the curve plane's normal with the tangent
            Turn::Surface { env, s0, axis } => match &envs[env] {
                env::Env::Surface(sf) => {
                    let turn = sf.tangent_angle(sf.s.get()) - sf.tangent_angle(s0);
                    Rotation3::from_axis_angle(&axis, turn).into_inner() * rc0
                }
                _ => rc0,
            },
            // R(θ) = Rot(axis, θ − θ₀) R₀: the frame turns with the crank
            Turn::Crank { env, theta0, axis } => match &envs[env] {
                env::Env::Crank(ck) => {
                    Rotation3::from_axis_angle(&axis, ck.theta - theta0).into_inner() * rc0
                }
                _ => rc0,
            },
        };
        let tip_now = body.tip();
        let (true_w, depth) = contact_depth(&envs, &tip_now);
        let touching = depth > 0.0;
        let mut measured = true_w;
        for k in 0..6 {
            let (sd, b) = if k < 3 {
                (noise[0], bias[0])
            } else {
                (noise[1], bias[1])
            };
            // no draw without noise: a noiseless run skips the generator
            let n = if sd > 0.0 {
                sd * unit.sample(&mut rng)
            } else {
                0.0
            };
            measured[k] += b + n;
        }
        filtered += (measured - filtered) * alpha;
        let w_frame = to_frame(&rc, &filtered);
        let (bv, bw) = (tip_now.v, tip_now.w);
        let twist_world = Vector6::new(bv.x, bv.y, bv.z, bw.x, bw.y, bw.z);
        let twist = to_frame(&rc, &twist_world);
        let rot = (body.q() * q0.inverse()).scaled_axis();
        let bp = tip_now.p;
        let rel = rc.transpose() * (bp - Vector3::from(frame.reference));
        let rrel = rc.transpose() * rot;
        let frame_position = [rel.x, rel.y, rel.z, rrel.x, rrel.y, rrel.z];
        let sig = Signals {
            position: frame_position,
            twist: v6(&twist),
            wrench: v6(&w_frame),
            phase_time: t - t_enter,
            time: t,
        };
        if !body.is_finite()
            || body.energy() > 1e6
            || (bp - start).norm() > 10.0
            || depth > RUNAWAY_DEPTH
        {
            break Ending::Diverged {
                reason: format!("the plant state left bounds at t = {t:.4} s"),
            };
        }
        // transitions: aborts, then guards, then the timeout
        let next = p
            .aborts
            .iter()
            .find(|a| holds(&a.when, &sig))
            .map(|a| (a.target, format!("abort `{}`", a.text), FailedBy::Abort))
            .or_else(|| {
                p.transitions
                    .iter()
                    .find(|tr| holds(&tr.when, &sig))
                    .map(|tr| (tr.target, format!("`{}`", tr.text), FailedBy::Guard))
            })
            .or_else(|| {
                p.timeout
                    .as_ref()
                    .filter(|to| t - t_enter >= to.after - 1e-12)
                    .map(|to| {
                        (
                            to.target,
                            format!("timeout of phase `{}`", p.name),
                            FailedBy::Timeout,
                        )
                    })
            });
        if let Some((target, why, by)) = next {
            match target {
                PhaseRef::Done => break Ending::Done,
                PhaseRef::Fail => break Ending::Failed { reason: why, by },
                PhaseRef::Phase(i) => {
                    let same_instant = entries.iter().rev().take_while(|e| e.1 == t).count();
                    if same_instant > names.len() {
                        break Ending::Failed {
                            reason: format!("the phases' guards cycle at t = {t} s"),
                            by: FailedBy::Guard,
                        };
                    }
                    phase = i.0;
                    t_enter = t;
                    entries.push((phase, t));
                    controllers[phase] =
                        PhaseController::new(&task.phases[phase]).map_err(SimError::Unsupported)?;
                    continue;
                }
            }
        }
        if t >= max_time {
            break Ending::TimeLimit;
        }
        ticks += 1;
        if let Some(deadline) = opts.deadline
            && ticks.is_multiple_of(64)
            && std::time::Instant::now() >= deadline
        {
            return Err(SimError::Deadline { sim_time: t });
        }
        // the arm's force loop scales by the estimated tip inertia Λ̂ = (J Ĥ⁻¹ Jᵀ)⁻¹ (7-29)
        let tick_model = Model {
            tip_inertia: body.tip_inertia().map(|l| rc.transpose() * l * rc),
            ..model.clone()
        };
        let cmd = controllers[phase].command(t - t_enter, period, &twist, &w_frame, &tick_model);
        // saturated at the plant's limits, held over the tick
        let (held, wc) = body.actuate(&cmd, &rc, force_limit, torque_limit);
        let mut sample = Sample {
            t,
            phase,
            phase_time: t - t_enter,
            position: [bp.x, bp.y, bp.z],
            rotation: [rot.x, rot.y, rot.z],
            frame_position,
            twist: v6(&twist),
            wrench: v6(&w_frame),
            wrench_true: v6(&to_frame(&rc, &true_w)),
            command: v6(&wc),
            setpoint_wrench: v6(&cmd.setpoint_wrench),
            setpoint_twist: v6(&cmd.desired_twist),
            error: v6(&cmd.error),
            contact: touching,
        };
        // contact over the whole tick: a bounce between two samples is a loss too
        let mut lost = false;
        let substeps = substeps_for(&envs, true_w.fixed_rows::<3>(0).norm());
        let dt = period / substeps as f64;
        // the bounded disturbance d of (7-35), |d| ≤ D (the phase's `disturbance`):
        // a seeded sum of two sinusoids per axis of the frame, held over the tick
        let d_bound = p.gains.params.disturbance;
        let dist = if d_bound > 0.0 {
            let d = Vector3::from_fn(|i, _| {
                let (f1, f2, ph1, ph2) = dist_waves[i];
                0.5 * d_bound
                    * ((2.0 * std::f64::consts::PI * f1 * t + ph1).sin()
                        + (2.0 * std::f64::consts::PI * f2 * t + ph2).sin())
            });
            rc * d
        } else {
            Vector3::zeros()
        };
        for _ in 0..substeps {
            let tip = body.leapfrog(&held, dt, |tip| {
                let (cw, depth) = contact_depth(&envs, tip);
                lost |= depth <= 0.0;
                (
                    Vector3::new(cw[0], cw[1], cw[2]) + dist,
                    Vector3::new(cw[3], cw[4], cw[5]),
                )
            });
            for e in envs.iter_mut() {
                e.advance(&tip, dt);
                if let Some(ev) = e.take_event() {
                    events.push((t, ev));
                }
            }
        }
        sample.contact &= !lost;
        sink(&sample);
        t += period;
    };
    Ok(Trace {
        task: task.task.clone(),
        phases: names,
        entries,
        samples: Vec::new(),
        events,
        ending,
        sim_time: t,
    })
}

/// How a phase's compliance frame turns, resolved once before the run.
enum Turn {
    Fixed,
    Tool,
    Surface {
        env: usize,
        s0: f64,
        axis: nalgebra::Unit<Vector3<f64>>,
    },
    Crank {
        env: usize,
        theta0: f64,
        axis: nalgebra::Unit<Vector3<f64>>,
    },
}

/// A phase's frame: its index, start rotation (columns: frame axes in world) and turn.
struct PhaseFrame {
    frame: FrameId,
    rc0: Matrix3<f64>,
    turn: Turn,
}

/// How a phase's frame turns, resolved once before the run.
fn phase_frame(task: &CompiledTask, frame: FrameId) -> PhaseFrame {
    let f = &task.frames[frame.0];
    let env = |e: &crate::model::task::EnvId| &task.environments[e.0].spec;
    let unit = |a: &[f64; 3]| nalgebra::Unit::new_normalize(Vector3::from(*a));
    let turn = match &f.axes_rule {
        AxesRule::Fixed => Turn::Fixed,
        AxesRule::Tool { .. } => Turn::Tool,
        AxesRule::Surface { environment, axis } => match env(environment) {
            crate::model::spec::EnvSpec::Surface(sf) => Turn::Surface {
                env: environment.0,
                s0: sf.start,
                axis: unit(axis),
            },
            _ => Turn::Fixed,
        },
        AxesRule::Crank { environment, axis } => match env(environment) {
            crate::model::spec::EnvSpec::Crank(k) => Turn::Crank {
                env: environment.0,
                theta0: k.angle,
                axis: unit(axis),
            },
            _ => Turn::Fixed,
        },
    };
    PhaseFrame {
        frame,
        rc0: Matrix3::from_fn(|i, j| f.rotation[j][i]),
        turn,
    }
}

/// The plant at the start: the rigid body at the tool's start pose, or the arm
/// at its start angles (whose tip must be where the tool starts).
fn initial_plant(
    task: &CompiledTask,
    tool: &crate::model::spec::Tool,
    q0: UnitQuaternion<f64>,
    inertia: [f64; 3],
) -> Result<plant::Plant, SimError> {
    match &task.plant.spec {
        PlantSpec::Cartesian(c) => Ok(plant::Plant::Rigid {
            body: rigid::Body::at_rest(Vector3::from(tool.start), q0),
            inertial: rigid::Inertial {
                mass: c.mass.value,
                inertia: Matrix3::from_diagonal(&Vector3::from(inertia)),
            },
        }),
        PlantSpec::TwoLink(a) => {
            let q = a.start_angles;
            let base = a.base;
            let arm = arm::TwoLink {
                l: a.link_lengths,
                m: a.link_masses,
                m_hat: a.link_masses_estimate,
                d: a.joint_friction,
                base: nalgebra::Vector2::new(base[0], base[1]),
                tau_max: a.joint_torque_limits,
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
            Ok(plant::Plant::Arm {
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

/// The signals conditions and expectations read, at one tick.
#[derive(Clone, Copy, Debug)]
pub struct Signals {
    pub position: [f64; 6],
    pub twist: [f64; 6],
    pub wrench: [f64; 6],
    pub phase_time: f64,
    pub time: f64,
}

impl Signals {
    pub fn of(s: &Sample) -> Signals {
        Signals {
            position: s.frame_position,
            twist: s.twist,
            wrench: s.wrench,
            phase_time: s.phase_time,
            time: s.t,
        }
    }

    pub fn value(&self, sig: &Signal) -> f64 {
        let pick = |var: &VarKind| match var {
            VarKind::Position => &self.position,
            VarKind::Velocity => &self.twist,
            VarKind::Wrench => &self.wrench,
        };
        match sig {
            Signal::Axis { var, axis, abs } => {
                let v = pick(var)[*axis];
                if *abs { v.abs() } else { v }
            }
            Signal::Norm { var, first_axis } => {
                let v = pick(var);
                (0..3)
                    .map(|k| v[first_axis + k].powi(2))
                    .sum::<f64>()
                    .sqrt()
            }
            Signal::PhaseTime => self.phase_time,
            Signal::Time => self.time,
        }
    }
}

pub fn compare(x: f64, cmp: crate::model::task::Cmp, v: f64) -> bool {
    use crate::model::task::Cmp::*;
    match cmp {
        Lt => x < v,
        Le => x <= v,
        Gt => x > v,
        Ge => x >= v,
    }
}

fn holds(c: &Condition, s: &Signals) -> bool {
    match c {
        Condition::Compare { signal, cmp, value } => compare(s.value(signal), *cmp, *value),
        Condition::And { all } => all.iter().all(|c| holds(c, s)),
        Condition::Or { any } => any.iter().any(|c| holds(c, s)),
    }
}

/// The trace as CSV. Columns: `t` [s], `phase` (name), tool tip `x y z` [m, world],
/// rotation vector `rx ry rz` [rad, world], then in the phase's compliance frame:
/// twist `vx vy vz wx wy wz`, measured wrench `fx fy fz tx ty tz`, true wrench
/// `true_fx …`, actuator command `cmd_fx …`, desired wrench `sp_fx …`, desired
/// twist `sp_vx …`, motion errors `e_x … e_rz` (X_d − X per task coordinate),
/// and `contact` (0/1).
pub fn trace_csv(trace: &Trace) -> String {
    let mut out = Vec::new();
    let _ = csv_header(&mut out);
    for x in &trace.samples {
        let _ = csv_row(&mut out, &trace.phases, x);
    }
    String::from_utf8(out).unwrap_or_default()
}

/// The CSV header line of [`trace_csv`].
pub fn csv_header(w: &mut dyn std::io::Write) -> std::io::Result<()> {
    let groups: [(&str, [&str; 6]); 7] = [
        ("", ["vx", "vy", "vz", "wx", "wy", "wz"]),
        ("", ["fx", "fy", "fz", "tx", "ty", "tz"]),
        ("true_", ["fx", "fy", "fz", "tx", "ty", "tz"]),
        ("cmd_", ["fx", "fy", "fz", "tx", "ty", "tz"]),
        ("sp_", ["fx", "fy", "fz", "tx", "ty", "tz"]),
        ("sp_", ["vx", "vy", "vz", "wx", "wy", "wz"]),
        ("e_", ["x", "y", "z", "rx", "ry", "rz"]),
    ];
    write!(w, "t,phase,x,y,z,rx,ry,rz")?;
    for (pre, names) in groups {
        for n in names {
            write!(w, ",{pre}{n}")?;
        }
    }
    writeln!(w, ",contact")
}

/// One CSV row of [`trace_csv`], written without allocating.
pub fn csv_row(w: &mut dyn std::io::Write, phases: &[String], x: &Sample) -> std::io::Result<()> {
    write!(w, "{},{}", x.t, phases[x.phase])?;
    for v in x
        .position
        .iter()
        .chain(&x.rotation)
        .chain(&x.twist)
        .chain(&x.wrench)
        .chain(&x.wrench_true)
        .chain(&x.command)
        .chain(&x.setpoint_wrench)
        .chain(&x.setpoint_twist)
        .chain(&x.error)
    {
        write!(w, ",{v}")?;
    }
    writeln!(w, ",{}", u8::from(x.contact))
}

/// A decimated copy of a streamed trace, for plots: every `stride`-th sample,
/// the stride doubling (and every other kept sample dropped) whenever `cap`
/// samples are kept, so a run of any length keeps between cap/2 and cap.
pub struct Decimator {
    kept: Vec<Sample>,
    stride: usize,
    seen: usize,
    cap: usize,
}

impl Decimator {
    /// Keep at most `cap` samples (the plots use 4,096).
    pub fn new(cap: usize) -> Decimator {
        Decimator {
            kept: Vec::new(),
            stride: 1,
            seen: 0,
            cap: cap.max(2),
        }
    }

    pub fn push(&mut self, s: &Sample) {
        if self.seen.is_multiple_of(self.stride) {
            self.kept.push(s.clone());
            if self.kept.len() >= self.cap {
                let mut i = 0;
                self.kept.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
                self.stride *= 2;
            }
        }
        self.seen += 1;
    }

    pub fn into_samples(self) -> Vec<Sample> {
        self.kept
    }
}
