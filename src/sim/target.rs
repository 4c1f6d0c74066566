//! The export targets' own laws on the robot they drive (`run --as TARGET`).
//!
//! The simulated robot is a position-servoed arm
//! ([`crate::model::target::Robot`]): each cycle of the target (period T) its
//! law turns the delayed sensed wrench into a pose reference x_c and its rate
//! v_c per axis of the control frame; the servo, sampled
//! [`LawKind::servo_ticks`](crate::model::target::LawKind::servo_ticks)
//! times per cycle, commands the tool's acceleration
//! a = 3ω_s² e + 3ω_s ė + ω_s³ ∫e, e = x_c − X, on the controller's mass
//! estimate (a PID loop with a triple pole at ω_s = 2π·`servo`: the
//! integral holds a steady load with no pose error, as a joint position
//! servo with integral action does), with X = ∫ν the
//! tool's displacement since the phase began, in the control frame. The
//! contact wrench acts on the tool as a disturbance of that servo, as on a
//! position-controlled robot: nothing feeds it forward.
//!
//! Laws, one cycle each, per axis of the control frame, F the sensed wrench
//! the environment exerts (an F/T sensor's sign) and W the wrench the robot
//! applies as the target's file gives it:
//!
//! - **UR `force_mode`** (URScript manual, e-Series 5.x: `force_mode`,
//!   `force_mode_set_damping`, `force_mode_set_gain_scaling`). UR does not
//!   publish the loop; taskframe models the compliant axes as a virtual mass
//!   M with per-cycle velocity damping d and the gain scaling g on the force,
//!   v ← (1 − d) v + g T (F + W)/M, |v| ≤ `limits[i]`, x_c ← x_c + v T,
//!   which at rest gives F = −W (the manual's "the robot applies W"), and
//!   keeps the speed when d = 0 and stops it in one cycle when d = 1 (the
//!   manual's reading of the damping). M is `control { virtual_mass }`
//!   ([`crate::model::spec::DEFAULT_VIRTUAL_MASS`]); rotations take M·(0.1 m)².
//!   The other axes follow `speedl` at the phase's twist.
//! - **ros2_control `admittance_controller`** (ros-controls/ros2_controllers
//!   `admittance_controller/include/admittance_controller/admittance_rule_impl.hpp`:
//!   `AdmittanceRule::update`, `process_wrench_measurements`,
//!   `calculate_admittance_rule`; `admittance_controller.cpp`'s `update_and_write_commands`
//!   adds the `~/wrench_reference` to the measured wrench before the rule):
//!   F̄ ← α (F + W) + (1 − α) F̄ (`filters::exponentialSmoothing`, α the
//!   `filter_coefficient`), a = M⁻¹ (s∘F̄ − D v − S (X − x_r)) − c v with
//!   D = 2ζ√(M S) (`damping_ratio`), c the `joint_damping` (applied to joint
//!   velocities: the same rate at the tool away from singularities) and s the
//!   `selected_axes`; v ← v + a T, p ← p + v T (semi-implicit Euler, as the
//!   source), x_c = x_r + p, v_c = ẋ_r + v, x_r the reference trajectory
//!   (the phase's twist, plus `reference_offset`). W, the wrench
//!   reference, is in the F/T sensor's frame (the controller drops one
//!   stamped in another), the tip link's: the sequence gives it in the
//!   link's axes at the start, and the sequencer re-expresses it as the
//!   tool turns, so it stays fixed in the world.
//! - **FZI `cartesian_compliance_controller`** (fzi-forschungszentrum-informatik/
//!   cartesian_controllers: `cartesian_compliance_controller.cpp`
//!   `update`/`computeComplianceError`, `cartesian_controller_base.cpp`
//!   `computeJointControlCmds`, `PDController.cpp`, `ForwardDynamicsSolver.cpp`
//!   `getJointControlCmds`/`buildGenericModel`): each cycle the model is
//!   synchronised to the robot (x_m = X), then `iterations` times with the
//!   internal period h = 0.02 s: e = K (x_t − x_m) + W + F (net wrench; W
//!   the `target_wrench`, in `end_effector_link` under `hand_frame_control`),
//!   u = error_scale (p e + d (e − e₋)/h), x_m ← x_m + v h, v ← 0.9 (v + h u/m)
//!   (forward Euler with the last velocity, 10 % damping); x_c = x_m. The
//!   generic model is 1 kg at the tip plus `link_mass` (translations) and
//!   1 kg·m² (rotations) — the tip's inertia of the chain the source builds,
//!   taken without the links' lever arms. x_t moves at the phase's twist.
//! - **ABB Force Control** (*Application manual — Force Control*, 3HAC050377,
//!   the damping-controlled force loop): v = (W + F)/B on force axes (the
//!   robot's force error over the damping), the commanded speed on the others.
//!
//! The velocity feedforward v_c of FZI and ABB is the reference's rate over
//! the cycle, (x_c − x_c₋)/T. A phase's ramped wrench and twist axes
//! ([`crate::model::target::Ramp`]) are evaluated at each cycle's phase
//! time (the first cycle at 0), as URScript's `tf_ramp(tf_t, d)` and a
//! sequencer publishing the sequence's ramps do; under ros2's rule the
//! wrench reference moves with the ramp's offset from its end value. A
//! phase's path ([`crate::model::target::TargetPath`], URScript's
//! `movel`/`movec` waypoints or the sequence's `path`) adds its velocity at
//! the cycle's phase time to the translational twist, zero past its end.

use super::control::{Command, Model};
use crate::model::target::{LawParams, Robot, TargetPhase};
use nalgebra::{Matrix3, Vector6};
use std::collections::VecDeque;

/// FZI's internal forward-dynamics period \[s\] (`cartesian_compliance_controller.cpp`).
pub const FZI_PERIOD: f64 = 0.02;
/// FZI's per-step velocity factor (10 % global damping, `ForwardDynamicsSolver.cpp`).
pub const FZI_DAMPING: f64 = 0.9;
/// The tip mass of FZI's generic model \[kg\] and its inertia [kg·m²].
pub const FZI_TIP_MASS: f64 = 1.0;
pub const FZI_TIP_INERTIA: f64 = 1.0;
/// The radius of gyration of UR's virtual mass for rotations \[m\].
pub const UR_GYRATION: f64 = 0.1;

/// A phase's target law in motion.
pub(crate) struct TargetLaw {
    phase: TargetPhase,
    robot: Robot,
    /// Servo ticks since the phase began, and per cycle of the law.
    ticks: usize,
    per_cycle: usize,
    /// Cycles the sensed wrench is late (≥ 1).
    delay_cycles: usize,
    /// Sensed wrenches of the last cycles, control frame of the file.
    sensed: VecDeque<Vector6<f64>>,
    /// X = ∫ν since the phase began (task frame, trapezoidal) and the last ν.
    x: Vector6<f64>,
    last_nu: Option<Vector6<f64>>,
    /// The reference x_c and its rate v_c (file frame).
    x_c: Vector6<f64>,
    v_c: Vector6<f64>,
    /// The law's own state: a velocity per axis (UR, ros2, FZI), the
    /// admittance offset p (ros2), the filtered wrench (ros2), the PD's last
    /// error (FZI) and the reference trajectory x_r/x_t.
    v: Vector6<f64>,
    p: Vector6<f64>,
    filtered: Vector6<f64>,
    last_error: Option<Vector6<f64>>,
    x_r: Vector6<f64>,
    /// The servo's integral of the pose error, world axes [m·s, rad·s]: the
    /// robot's, kept across phases ([`TargetLaw::enter`]).
    integral: Vector6<f64>,
    /// The wrench the robot applies and the twist this cycle (the phase's,
    /// its ramps evaluated at the cycle's phase time), file frame.
    wrench_now: Vector6<f64>,
    twist_now: Vector6<f64>,
    /// The transpose of the file's control frame (columns in world axes),
    /// built once from `phase.rotation`; `None` where the file's frame is
    /// the task's.
    file_t: Option<Matrix3<f64>>,
    /// What the servo's ticks in a cycle share, set at the cycle's first:
    /// x_c and v_c in the task's control frame, the wrench setpoint there,
    /// and ω_s = 2π·`servo` \[rad/s\].
    servo_ref: (Vector6<f64>, Vector6<f64>),
    setpoint: Vector6<f64>,
    omega: f64,
    /// The reference's axes (the tip link's at the start, columns in the
    /// world) where the law reads a wrench reference, and ros2's damping
    /// D = 2ζ√(M S) per axis: the phase's constants, built once.
    reference_axes: Option<Matrix3<f64>>,
    damping: Vector6<f64>,
    /// The sensed wrench the last cycle read (file frame, delayed).
    reading: Vector6<f64>,
}

fn v6(a: &[f64; 6]) -> Vector6<f64> {
    Vector6::from_column_slice(a)
}

/// A 6-vector with its two 3-vectors rotated by `r`.
fn rotate(r: &Matrix3<f64>, v: &Vector6<f64>) -> Vector6<f64> {
    let a = r * v.fixed_rows::<3>(0);
    let b = r * v.fixed_rows::<3>(3);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

impl TargetLaw {
    /// The law of `phase` on `robot`, its servo sampled `per_cycle` times a
    /// cycle (at least once).
    pub(crate) fn new(phase: &TargetPhase, robot: &Robot, per_cycle: usize) -> TargetLaw {
        let cycle = 1.0 / robot.rate_hz;
        let delay_cycles = ((robot.delay / cycle).round() as usize).max(1);
        TargetLaw {
            phase: phase.clone(),
            robot: *robot,
            ticks: 0,
            per_cycle: per_cycle.max(1),
            delay_cycles,
            sensed: VecDeque::with_capacity(delay_cycles + 1),
            x: Vector6::zeros(),
            last_nu: None,
            x_c: Vector6::zeros(),
            v_c: Vector6::zeros(),
            v: Vector6::zeros(),
            p: Vector6::zeros(),
            filtered: Vector6::zeros(),
            last_error: None,
            x_r: match &phase.params {
                LawParams::Admittance {
                    reference_offset, ..
                } => v6(reference_offset),
                _ => Vector6::zeros(),
            },
            integral: Vector6::zeros(),
            wrench_now: v6(&phase.wrench),
            twist_now: v6(&phase.twist),
            file_t: phase
                .rotation
                .as_ref()
                .map(|cols| Matrix3::from_fn(|i, j| cols[i][j])),
            servo_ref: (Vector6::zeros(), Vector6::zeros()),
            setpoint: Vector6::zeros(),
            omega: 2.0 * std::f64::consts::PI * robot.servo_hz,
            reference_axes: match &phase.params {
                LawParams::Admittance {
                    reference_frame: Some(s0),
                    ..
                }
                | LawParams::Compliance {
                    target_wrench: Some((_, s0)),
                    ..
                } => Some(Matrix3::from_fn(|i, j| s0[j][i])),
                _ => None,
            },
            damping: match &phase.params {
                LawParams::Admittance {
                    mass,
                    stiffness,
                    damping_ratio,
                    ..
                } => Vector6::from_fn(|k, _| {
                    damping_ratio[k] * 2.0 * (mass[k] * stiffness[k]).sqrt()
                }),
                _ => Vector6::zeros(),
            },
            reading: Vector6::zeros(),
        }
    }

    /// The law of the next phase on the same robot: the servo's integral
    /// carries over (it holds the load the servo held), the rest starts anew.
    pub(crate) fn enter(&mut self, phase: &TargetPhase) {
        let integral = self.integral;
        *self = TargetLaw::new(phase, &self.robot, self.per_cycle);
        self.integral = integral;
    }

    /// Let go of the part (the phase's release, after `done`): from the next
    /// cycle on, each axis the phase pushes on ramps from the phase's wrench
    /// to zero over the release's duration, and the twist and the path stop;
    /// the law's state carries on, its phase time restarting at the next
    /// cycle (the program's release loop counts its own cycles). Called
    /// between cycles.
    pub(crate) fn release(&mut self, r: &crate::model::target::Release) {
        let ph = &mut self.phase;
        ph.wrench_ramps = (0..6)
            .filter(|&i| ph.compliant[i] && ph.wrench[i] != 0.0)
            .map(|axis| crate::model::target::Ramp {
                axis,
                from: ph.wrench[axis],
                to: 0.0,
                duration: r.duration,
            })
            .collect();
        ph.twist = [0.0; 6];
        ph.twist_ramps.clear();
        ph.path = None;
        self.ticks = 0;
    }

    /// Whether a release may end: every axis it ramps read at most
    /// `threshold` at the last cycle (URScript's `norm(tf_rf[i]) <= x`,
    /// the sequencer's test on the control frame's wrench).
    pub(crate) fn let_go(&self, threshold: f64) -> bool {
        self.phase
            .wrench_ramps
            .iter()
            .all(|r| self.reading[r.axis].abs() <= threshold)
    }

    /// The rotation from the task's control frame (axes `rc`, world) to the
    /// file's: the identity where the file's frame is the task's.
    fn to_file(&self, rc: &Matrix3<f64>) -> Matrix3<f64> {
        match &self.file_t {
            Some(rf_t) => rf_t * rc,
            None => Matrix3::identity(),
        }
    }

    /// One servo tick (period `dt`): the law's cycle every `per_cycle`
    /// ticks, then the servo's command. `twist` and `wrench` are the tool's
    /// twist and the sensed wrench in the task's control frame `rc`.
    pub(crate) fn command_into(
        &mut self,
        dt: f64,
        twist: &Vector6<f64>,
        wrench: &Vector6<f64>,
        rc: &Matrix3<f64>,
        model: &Model,
        cmd: &mut Command,
    ) {
        if let Some(last) = self.last_nu {
            self.x += 0.5 * (last + twist) * dt;
        }
        self.last_nu = Some(*twist);
        if self.ticks.is_multiple_of(self.per_cycle) {
            let g = self.to_file(rc);
            self.sensed.push_back(rotate(&g, wrench));
            let x = rotate(&g, &self.x);
            // the wrench sampled `delay_cycles` cycles ago (zero before the first)
            let f = if self.sensed.len() > self.delay_cycles {
                self.sensed.pop_front().unwrap_or_default()
            } else {
                Vector6::zeros()
            };
            let world_to_file = g * rc.transpose();
            // the reference's axes (the tip link's at the start) in the file's:
            // world → file times those axes in the world. The sequencer
            // re-expresses the reference in the tip link's axes every cycle
            // (TF), so it stays fixed in the world as the tool turns.
            let sensor = match &self.reference_axes {
                Some(s0) => world_to_file * s0,
                None => Matrix3::identity(),
            };
            self.reading = f;
            self.cycle(&f, &x, &sensor, &world_to_file, 1.0 / self.robot.rate_hz);
            // the reference is held over the cycle's servo ticks (the frame
            // `rc` is the tick's, the same at each of them)
            let gt = g.transpose();
            self.servo_ref = (rotate(&gt, &self.x_c), rotate(&gt, &self.v_c));
            self.setpoint = -rotate(&gt, &self.wrench_now);
        }
        self.ticks += 1;
        // the servo, in the task's frame: PID with a triple pole at ω_s
        let (x_c, v_c) = self.servo_ref;
        let w = self.omega;
        let e = x_c - self.x;
        self.integral += rotate(rc, &e) * dt;
        let integral = rotate(&rc.transpose(), &self.integral);
        let accel = 3.0 * w * w * e + 3.0 * w * (v_c - twist) + w * w * w * integral;
        let (m, i) = (model.mass, model.inertia);
        let h = Vector6::new(m, m, m, i[0], i[1], i[2]);
        *cmd = Command {
            wrench: accel.component_mul(&h),
            accel,
            force: Vector6::zeros(),
            setpoint_wrench: self.setpoint,
            desired_twist: v_c,
            error: Vector6::zeros(),
            force_only: false,
        };
    }

    /// One cycle of the law: sensed wrench `f` and displacement `x` (file
    /// frame), cycle period `t`.
    fn cycle(
        &mut self,
        f: &Vector6<f64>,
        x: &Vector6<f64>,
        sensor: &Matrix3<f64>,
        world_to_file: &Matrix3<f64>,
        t: f64,
    ) {
        // the cycle's phase time: the first cycle of a phase runs at 0
        let t_phase = (self.ticks / self.per_cycle) as f64 * t;
        let mut w = v6(&self.phase.wrench);
        for r in &self.phase.wrench_ramps {
            w[r.axis] = r.at(t_phase);
        }
        let mut twist = v6(&self.phase.twist);
        for r in &self.phase.twist_ramps {
            twist[r.axis] = r.at(t_phase);
        }
        // a path: its velocity at the cycle's phase time, added to the
        // translational twist in the file's axes (zero past its end)
        if let Some(path) = &self.phase.path {
            let v = world_to_file * nalgebra::Vector3::from(path.velocity_at(t_phase));
            for i in 0..3 {
                twist[i] += v[i];
            }
        }
        (self.wrench_now, self.twist_now) = (w, twist);
        let compliant = self.phase.compliant;
        match &self.phase.params {
            LawParams::ForceMode {
                damping,
                gain_scaling,
                limits,
            } => {
                let m = self.robot.virtual_mass;
                for k in 0..6 {
                    if compliant[k] {
                        let mk = if k < 3 {
                            m
                        } else {
                            m * UR_GYRATION * UR_GYRATION
                        };
                        let v = (1.0 - damping) * self.v[k] + gain_scaling * t * (f[k] + w[k]) / mk;
                        self.v[k] = v.clamp(-limits[k], limits[k]);
                    } else {
                        self.v[k] = twist[k];
                    }
                }
                self.x_c += self.v * t;
                self.v_c = self.v;
            }
            LawParams::Admittance {
                mass,
                stiffness,
                selected,
                joint_damping,
                filter_coefficient,
                wrench_reference,
                ..
            } => {
                let a = *filter_coefficient;
                // the reference (the sensor's frame) in the file's axes; the
                // sequencer publishes it along the phase's wrench ramps: the
                // ramp's offset from its end value
                let reference =
                    rotate(sensor, &v6(wrench_reference)) + (w - v6(&self.phase.wrench));
                self.filtered = a * (f + reference) + (1.0 - a) * self.filtered;
                self.x_r += twist * t;
                for k in 0..6 {
                    let s = if selected[k] { self.filtered[k] } else { 0.0 };
                    let d = self.damping[k];
                    let acc = (s - d * self.v[k] - stiffness[k] * (x[k] - self.x_r[k])) / mass[k]
                        - joint_damping * self.v[k];
                    self.v[k] += acc * t;
                    self.p[k] += self.v[k] * t;
                }
                self.x_c = self.x_r + self.p;
                self.v_c = twist + self.v;
            }
            LawParams::Compliance {
                stiffness,
                p,
                d,
                error_scale,
                iterations,
                link_mass,
                target_wrench,
            } => {
                let (k, pg, dg) = (v6(stiffness), v6(p), v6(d));
                // `target_wrench` (the end effector's axes) in the file's,
                // along the phase's ramps as the sequencer publishes it
                let w = match target_wrench {
                    Some((tw, _)) => rotate(sensor, &v6(tw)) + (w - v6(&self.phase.wrench)),
                    None => w,
                };
                self.x_r += twist * t;
                let mut xm = *x;
                let m = FZI_TIP_MASS + link_mass;
                for _ in 0..*iterations {
                    let e = k.component_mul(&(self.x_r - xm)) + w + f;
                    let de = self.last_error.map_or(Vector6::zeros(), |l| e - l);
                    self.last_error = Some(e);
                    let u =
                        *error_scale * (pg.component_mul(&e) + dg.component_mul(&de) / FZI_PERIOD);
                    let acc =
                        Vector6::from_fn(|i, _| u[i] / if i < 3 { m } else { FZI_TIP_INERTIA });
                    xm += self.v * FZI_PERIOD;
                    self.v = FZI_DAMPING * (self.v + acc * FZI_PERIOD);
                }
                let last = self.x_c;
                self.x_c = xm;
                self.v_c = (xm - last) / t;
            }
            LawParams::ForceControl { damping } => {
                for k in 0..6 {
                    self.v[k] = if compliant[k] {
                        (w[k] + f[k]) / damping[k]
                    } else {
                        twist[k]
                    };
                }
                let last = self.x_c;
                self.x_c += self.v * t;
                self.v_c = (self.x_c - last) / t;
            }
        }
    }
}

/// Whether `program` can run on `task`: one phase each, finite and
/// positive parameters where the laws divide by them, and nothing the
/// target models leave out (a path's pose reference).
pub(crate) fn check(
    task: &crate::model::artifact::CompiledTask,
    program: &crate::model::target::TargetProgram,
) -> Result<(), super::SimError> {
    use super::SimError::Invalid;
    let r = &program.robot;
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !positive(r.rate_hz) || !positive(r.servo_hz) || !positive(r.virtual_mass) {
        return Err(Invalid(format!(
            "the target's robot needs a positive rate, servo bandwidth and virtual mass, not {r:?}"
        )));
    }
    if !(r.delay.is_finite() && r.delay >= 0.0) {
        return Err(Invalid(format!("the target's delay {} s", r.delay)));
    }
    if program.phases.len() != task.phases.len() {
        return Err(Invalid(format!(
            "the target's program has {} phases, the task {}",
            program.phases.len(),
            task.phases.len()
        )));
    }
    for (p, tp) in task.phases.iter().zip(&program.phases) {
        if tp.path.as_ref().is_some_and(|path| !path.is_valid()) {
            return Err(Invalid(format!("phase `{}`'s path", p.name)));
        }
        let ramps_ok = tp.wrench_ramps.iter().chain(&tp.twist_ramps).all(|r| {
            r.axis < 6 && r.from.is_finite() && r.to.is_finite() && r.duration.is_finite()
        });
        let finite = ramps_ok && tp.wrench.iter().chain(&tp.twist).all(|x| x.is_finite());
        let ok = finite
            && match &tp.params {
                LawParams::ForceMode {
                    damping,
                    gain_scaling,
                    limits,
                } => {
                    (0.0..=1.0).contains(damping)
                        && (0.0..=2.0).contains(gain_scaling)
                        && limits.iter().all(|l| l.is_finite() && *l >= 0.0)
                }
                LawParams::Admittance {
                    mass,
                    stiffness,
                    damping_ratio,
                    joint_damping,
                    filter_coefficient,
                    wrench_reference,
                    reference_offset,
                    reference_frame,
                    ..
                } => {
                    mass.iter().all(|m| positive(*m))
                        && stiffness
                            .iter()
                            .chain(damping_ratio)
                            .all(|x| x.is_finite() && *x >= 0.0)
                        && joint_damping.is_finite()
                        && *joint_damping >= 0.0
                        && (0.0..=1.0).contains(filter_coefficient)
                        && wrench_reference
                            .iter()
                            .chain(reference_offset)
                            .chain(reference_frame.iter().flatten().flatten())
                            .all(|x| x.is_finite())
                }
                LawParams::Compliance {
                    stiffness,
                    p,
                    d,
                    error_scale,
                    iterations,
                    link_mass,
                    target_wrench,
                } => {
                    stiffness
                        .iter()
                        .chain(p)
                        .chain(d)
                        .all(|x| x.is_finite() && *x >= 0.0)
                        && target_wrench.as_ref().is_none_or(|(w, r)| {
                            w.iter().chain(r.iter().flatten()).all(|x| x.is_finite())
                        })
                        && error_scale.is_finite()
                        && *error_scale >= 0.0
                        && (1..=1000).contains(iterations)
                        && link_mass.is_finite()
                        && *link_mass >= 0.0
                }
                LawParams::ForceControl { damping } => damping
                    .iter()
                    .zip(&tp.compliant)
                    .all(|(b, c)| !c || positive(*b)),
            };
        if !ok {
            return Err(Invalid(format!(
                "phase `{}`: the target's parameters are out of their ranges: {:?}",
                tp.name, tp.params
            )));
        }
    }
    Ok(())
}

/// A force step on one axis of a target's law: the 1-DOF robot (tool mass
/// `mass` behind the servo) starting at rest, touching a spring of
/// stiffness `k` along `axis` of the file's control frame (the environment
/// pushes back with −k x), the phase's law run for `duration` seconds.
/// Returns the contact force the environment exerts along the axis at each cycle of the target (the
/// F/T sensor's sign). The servo and the spring are integrated with
/// semi-implicit Euler at 16 steps per servo tick, more where the spring
/// needs them: ω·h ≤ 0.1 for ω = √(k/m).
///
/// This is the sampled-loop check of the exported loop (TF1005): the same
/// law code as `run --as`, on the one degree of freedom that decides
/// stability in stiff contact.
pub fn force_step(
    phase: &TargetPhase,
    robot: &Robot,
    axis: usize,
    k: f64,
    mass: f64,
    duration: f64,
) -> Vec<f64> {
    let per_cycle = phase.params.kind().servo_ticks(robot.rate_hz);
    let mut law = TargetLaw::new(phase, robot, per_cycle);
    let tick = 1.0 / (robot.rate_hz * per_cycle as f64);
    let n_sub = ((10.0 * (k / mass).sqrt() * tick).ceil() as usize).max(16);
    let h = tick / n_sub as f64;
    let model = Model {
        mass,
        inertia: [mass; 3],
        k_hat: k,
        beta: 1.0,
        beta_m: 1.0,
        delta_k: 0.0,
        tip_mobility: None,
        wrist_compliance: None,
    };
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let mut out = Vec::new();
    let ticks = (duration / tick).ceil() as usize;
    let mut cmd = Command::default();
    // the step runs along the file's own axis: the task's control frame is
    // the file's (the law's rotation into the file's frame is the identity)
    let rc = law
        .file_t
        .map_or_else(Matrix3::identity, |rf_t| rf_t.transpose());
    for i in 0..ticks {
        let f_env = -k * x;
        let mut nu = Vector6::zeros();
        nu[axis] = v;
        let mut w = Vector6::zeros();
        w[axis] = f_env;
        law.command_into(tick, &nu, &w, &rc, &model, &mut cmd);
        if i.is_multiple_of(per_cycle) {
            out.push(f_env);
        }
        let u = cmd.wrench[axis];
        for _ in 0..n_sub {
            let a = (u - k * x) / mass;
            v += a * h;
            x += v * h;
        }
        if !x.is_finite() || x.abs() > 1.0 {
            out.push(f64::INFINITY);
            break;
        }
    }
    out
}

/// What a force step shows ([`force_step`]'s trace, the wrench the robot
/// applies on that axis `w`): the steady force error (mean of the last
/// tenth minus −w), the overshoot beyond −w as a fraction of it, the 2 %
/// settle time, and whether the loop diverged (a force 20× the setpoint, or
/// not finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepFigures {
    pub steady_error: f64,
    pub overshoot: f64,
    pub settle: Option<f64>,
    pub diverged: bool,
    /// The force's range over the last tenth (a ring that does not die out).
    pub ripple: f64,
}

/// [`StepFigures`] of a force step sampled at `rate_hz`.
pub fn step_figures(trace: &[f64], w: f64, rate_hz: f64) -> StepFigures {
    let target = -w;
    let diverged = trace
        .iter()
        .any(|f| !f.is_finite() || f.abs() > 20.0 * target.abs().max(1e-9));
    let tail = &trace[trace.len() - (trace.len() / 10).max(1)..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), f| {
            (a.min(*f), b.max(*f))
        });
    let peak = trace
        .iter()
        .map(|f| f * target.signum())
        .fold(f64::NEG_INFINITY, f64::max);
    let band = 0.02 * target.abs();
    // the time after which the force stays within 2 %: none when it is
    // outside at the end
    let settle = match trace.iter().rposition(|f| (f - target).abs() > band) {
        None => Some(0.0),
        Some(i) if i + 1 == trace.len() => None,
        Some(i) => Some((i + 1) as f64 / rate_hz),
    };
    StepFigures {
        steady_error: mean - target,
        overshoot: ((peak - target.abs()) / target.abs()).max(0.0),
        settle: if diverged { None } else { settle },
        diverged,
        ripple: hi - lo,
    }
}
