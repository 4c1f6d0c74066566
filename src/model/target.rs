//! What an export target runs, as read back from the files it was given
//! (`run --as TARGET`): per phase the control frame, the compliant axes, the
//! wrench the robot applies, the commanded twist and the parameters of the
//! target's own law. The exits stay the artifact's (the exported programs
//! decide them in the simulator's order; `tests/export.rs` reads them back).
//!
//! Every number here is the target's, in the target's sign: the wrench is
//! what the **robot applies** (−w_d of the task), and the frames are the
//! files' own. A sign or a frame that an exporter got wrong is therefore
//! what the simulated target runs, and a round trip against `taskframe run`
//! shows it.

use serde::{Deserialize, Serialize};

/// The laws the export targets run (one per target).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// UR `force_mode`.
    ForceMode,
    /// ros2_control `admittance_controller`.
    Admittance,
    /// FZI `cartesian_compliance_controller`.
    Compliance,
    /// ABB Force Control's damping law.
    ForceControl,
}

/// The robot the target drives: a position-servoed arm.
///
/// The target's law turns the sensed wrench into a pose reference each of
/// its cycles; the arm's joint servo tracks it. The servo is modelled at the
/// tool as a PID loop with a triple pole at `servo_hz` (integral action: no
/// steady pose error under a load) with the reference's rate as velocity
/// feedforward, sampled
/// [`SERVO_TICKS`] times per cycle of the target; the sensed wrench reaches
/// the law `delay` seconds late (whole cycles, at least one: the value a
/// cycle reads was sampled at the cycle before).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    /// The target controller's cycle rate \[Hz\] (UR e-Series 500 Hz; ABB 250 Hz;
    /// a ros2_control controller manager's `update_rate`).
    pub rate_hz: f64,
    /// Bandwidth of the arm's position servo at the tool \[Hz\] (typical 10–50 Hz).
    pub servo_hz: f64,
    /// Transport delay from the F/T sensor to the command \[s\] (typical 2–8 ms).
    pub delay: f64,
    /// UR force mode's virtual mass \[kg\] (UR does not publish it; see
    /// [`crate::model::spec::Control::virtual_mass`]).
    pub virtual_mass: f64,
}

/// Servo samples per cycle of the target's law.
pub const SERVO_TICKS: usize = 4;

/// A target's program, read back from its files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetProgram {
    pub law: LawKind,
    pub robot: Robot,
    /// One per phase of the artifact, in its order.
    pub phases: Vec<TargetPhase>,
}

/// One phase as the target runs it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetPhase {
    pub name: String,
    /// The control frame's axes (columns, world) as the files give it; `None`
    /// when the program recomputes it every cycle (a frame turning with a
    /// part or the tool): the simulated frame is then the task's.
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Compliant (force-controlled) axes of the control frame.
    pub compliant: [bool; 6],
    /// The wrench the robot applies, control frame [N, N·m].
    pub wrench: [f64; 6],
    /// The commanded twist on the other axes, control frame [m/s, rad/s].
    pub twist: [f64; 6],
    /// Axes of `wrench` and `twist` ramped along the phase (their value
    /// above is the ramp's end).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub wrench_ramps: Vec<Ramp>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub twist_ramps: Vec<Ramp>,
    pub params: LawParams,
}

/// A setpoint ramped from `from` to `to` over the phase's first `duration`
/// seconds, then held: URScript's `a + (b - a) * tf_ramp(tf_t, d)`, the
/// sequence's `wrench_ramps` and `twist_ramps`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ramp {
    /// The axis of the control frame (0–5).
    pub axis: usize,
    pub from: f64,
    pub to: f64,
    /// \[s\]
    pub duration: f64,
}

impl Ramp {
    /// The value `t` seconds into the phase (URScript's `tf_ramp`: the end
    /// value for a zero duration and after it).
    pub fn at(&self, t: f64) -> f64 {
        if self.duration <= 0.0 || t >= self.duration {
            self.to
        } else {
            self.from + (self.to - self.from) * t / self.duration
        }
    }
}

/// A law's parameters for one phase, with the target's names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum LawParams {
    /// `force_mode_set_damping(d)`, `force_mode_set_gain_scaling(g)` and the
    /// `limits` of `force_mode` (speeds on compliant axes).
    ForceMode {
        damping: f64,
        gain_scaling: f64,
        limits: [f64; 6],
    },
    /// `admittance.{mass, stiffness, damping_ratio, selected_axes,
    /// joint_damping}`, `ft_sensor.filter_coefficient`; the sequence's
    /// `wrench_reference` (published on `~/wrench_reference`, what the robot
    /// applies) and `reference_offset` (the reference's offset from the
    /// start, written by exports before the wrench reference: a spring S
    /// pressed with P by an offset P/S beyond the contact).
    Admittance {
        mass: [f64; 6],
        stiffness: [f64; 6],
        damping_ratio: [f64; 6],
        selected: [bool; 6],
        joint_damping: f64,
        filter_coefficient: f64,
        wrench_reference: [f64; 6],
        reference_offset: [f64; 6],
        /// The axes `wrench_reference` is in: the F/T sensor's frame at the
        /// start (columns, world; it turns with the tool), as the sequence's
        /// `start.rotation` gives it. `None`: the control frame's (a program
        /// built by hand).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reference_frame: Option<[[f64; 3]; 3]>,
    },
    /// `stiffness.*`, `pd_gains.*.{p, d}`, `solver.{error_scale, iterations}`
    /// and the forward-dynamics model's `solver.forward_dynamics.link_mass`.
    Compliance {
        stiffness: [f64; 6],
        p: [f64; 6],
        d: [f64; 6],
        error_scale: f64,
        iterations: u32,
        link_mass: f64,
        /// The sequence's `wrench_reference`, published on `target_wrench`,
        /// and the axes it is in (`end_effector_link` at the start, columns,
        /// world; it turns with the tool). `None`: the phase's `wrench` in
        /// the control frame (a program built by hand).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        target_wrench: Option<([f64; 6], [[f64; 3]; 3])>,
    },
    /// Per axis the damping B of v = (F_ref − F)/B [N·s/m, N·m·s/rad].
    ForceControl { damping: [f64; 6] },
}
