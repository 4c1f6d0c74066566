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
/// feedforward, sampled [`LawKind::servo_ticks`] times per cycle of the
/// target; the sensed wrench reaches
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

/// The rate the simulation samples the arm's position servo at under a law
/// that integrates its own reference (UR `force_mode`, ros2's admittance
/// rule, ABB's damping law) \[Hz\]: the servo tracks a reference that
/// moves smoothly. Sampled at 16 kHz instead, every example keeps its
/// verdict and every measured value of a passing run moves by at most 2.5 %
/// of itself plus 1 % of its limit (`tests/targets.rs`,
/// `servo_sampling_is_converged`; the largest move measured, 2.4 %).
pub const SERVO_RATE_HZ: f64 = 2000.0;

/// The same under FZI's compliance controller \[Hz\], whose law closes its
/// loop through the servo: every cycle the forward-dynamics model is
/// resynchronised to the measured pose and the reference's rate is the
/// pose's difference over the cycle, so the servo's own damping rests on the
/// difference of two large terms. Sampled at 4 kHz the peg's export failed
/// at its nominal stiffness (56 N against 40 N) and the blackboard's lost
/// contact at the stiff end; at 8 and 16 kHz both pass, and every example's
/// verdict is the same at 8 and 16 kHz.
pub const FZI_SERVO_RATE_HZ: f64 = 8000.0;

impl LawKind {
    /// Servo samples per cycle of the law at `rate_hz`: the servo's sampling
    /// rate ([`SERVO_RATE_HZ`], [`FZI_SERVO_RATE_HZ`]) over the cycle's, at
    /// least one. The arm's servo is continuous in the drive (several kHz);
    /// this is the resolution its simulation needs, not a robot's parameter.
    pub fn servo_ticks(self, rate_hz: f64) -> usize {
        let servo = match self {
            LawKind::Compliance => FZI_SERVO_RATE_HZ,
            LawKind::ForceMode | LawKind::Admittance | LawKind::ForceControl => SERVO_RATE_HZ,
        };
        // 1e-9: a rate that divides the servo's exactly is not rounded up
        ((servo / rate_hz - 1e-9).ceil() as usize).max(1)
    }
}

impl LawParams {
    /// The law these parameters are for.
    pub fn kind(&self) -> LawKind {
        match self {
            LawParams::ForceMode { .. } => LawKind::ForceMode,
            LawParams::Admittance { .. } => LawKind::Admittance,
            LawParams::Compliance { .. } => LawKind::Compliance,
            LawParams::ForceControl { .. } => LawKind::ForceControl,
        }
    }
}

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
    /// The path the motion axes follow, where the phase has one: URScript's
    /// `movel`/`movec` waypoints, the sequence's `path`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<TargetPath>,
    pub params: LawParams,
    /// How the phase lets go of the part when it ends the task, before
    /// force control ends (URScript's loop after the phase's, the
    /// sequence's `release`); `None`: the switch comes at the setpoint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release: Option<Release>,
}

/// A path as the files give it: segments through points in world axes,
/// relative to where the tool was when the phase began \[m\], walked at
/// `speed` \[m/s\] from the first (URScript's `pose_add(tf_enter, p[…])`
/// waypoints; the sequence's segments in its frame's plane, turned into
/// the world by the frame's rotation). The acceleration ramps of `movel`
/// and `movec` (a = 0.5 m/s² in the exports) are not modelled: the
/// reference moves at `speed` from the phase's first cycle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetPath {
    pub speed: f64,
    pub segments: Vec<PathSeg>,
}

/// A segment of a [`TargetPath`]: a line, or the circular arc through
/// three points (`movec`'s via point and end).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PathSeg {
    Line {
        from: [f64; 3],
        to: [f64; 3],
    },
    Arc {
        from: [f64; 3],
        via: [f64; 3],
        to: [f64; 3],
    },
}

/// An arc through three points: centre, radius, unit normal (from → via →
/// to turns positively about it) and the swept angle \[rad\].
struct Circle {
    center: nalgebra::Vector3<f64>,
    radius: f64,
    normal: nalgebra::Vector3<f64>,
    sweep: f64,
}

fn circle(from: [f64; 3], via: [f64; 3], to: [f64; 3]) -> Option<Circle> {
    use nalgebra::Vector3;
    let (a, b, c) = (Vector3::from(from), Vector3::from(via), Vector3::from(to));
    let (u, v) = (b - a, c - a);
    let w = u.cross(&v);
    let w2 = w.norm_squared();
    if w2 <= 1e-30 {
        return None;
    }
    // the circumcentre of the triangle a, b, c
    let center = a + (v.cross(&w) * u.norm_squared() + w.cross(&u) * v.norm_squared()) / (2.0 * w2);
    let normal = w / w2.sqrt();
    let angle = |p: &Vector3<f64>| {
        let (r0, r) = (a - center, p - center);
        normal
            .dot(&r0.cross(&r))
            .atan2(r0.dot(&r))
            .rem_euclid(std::f64::consts::TAU)
    };
    let sweep = angle(&c);
    let radius = (a - center).norm();
    // `via` lies on the way from `from` to `to` about this normal
    (angle(&b) <= sweep).then_some(Circle {
        center,
        radius,
        normal,
        sweep,
    })
}

impl PathSeg {
    /// Length \[m\] (an arc whose three points are collinear or out of order: none).
    pub fn length(&self) -> Option<f64> {
        match *self {
            PathSeg::Line { from, to } => {
                Some((nalgebra::Vector3::from(to) - nalgebra::Vector3::from(from)).norm())
            }
            PathSeg::Arc { from, via, to } => circle(from, via, to).map(|c| c.radius * c.sweep),
        }
    }

    /// The unit tangent (world) at arc length `s` from the segment's start.
    fn tangent(&self, s: f64) -> Option<nalgebra::Vector3<f64>> {
        use nalgebra::{Rotation3, Unit, Vector3};
        match *self {
            PathSeg::Line { from, to } => {
                let d = Vector3::from(to) - Vector3::from(from);
                let n = d.norm();
                (n > 0.0).then(|| d / n)
            }
            PathSeg::Arc { from, via, to } => {
                let c = circle(from, via, to)?;
                let r0 = Vector3::from(from) - c.center;
                let turn = Rotation3::from_axis_angle(&Unit::new_unchecked(c.normal), s / c.radius);
                Some(c.normal.cross(&(turn * r0)) / c.radius)
            }
        }
    }
}

impl TargetPath {
    /// The path's velocity (world) at phase time `t`: `speed` along the
    /// tangent where the path is, zero past its end.
    pub fn velocity_at(&self, t: f64) -> [f64; 3] {
        let mut left = self.speed * t.max(0.0);
        for seg in &self.segments {
            let len = seg.length().unwrap_or(0.0);
            if left < len {
                return seg
                    .tangent(left)
                    .map_or([0.0; 3], |d| (d * self.speed).into());
            }
            left -= len;
        }
        [0.0; 3]
    }

    /// Every segment has a length, the speed is positive and every number finite.
    pub fn is_valid(&self) -> bool {
        self.speed.is_finite()
            && self.speed > 0.0
            && self
                .segments
                .iter()
                .all(|s| s.length().is_some_and(f64::is_finite))
    }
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

/// A release as the files give it: the wrench the robot applies ramped
/// linearly to zero over `duration` \[s\] with the motion axes held, then
/// zero until every axis the phase pushed on senses at most `threshold`
/// \[N, N·m\], for at most `settle` \[s\], then the end of force control.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Release {
    pub duration: f64,
    pub settle: f64,
    pub threshold: f64,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A half circle of radius 20 mm through (20, 0), (0, 20), (−20, 0) about
    /// the origin, after a 40 mm line: πr long, heading +y at its start and
    /// −y at its end, and still past the path's end.
    #[test]
    fn a_path_of_a_line_and_an_arc_through_three_points() {
        let r = 0.02;
        let path = TargetPath {
            speed: 0.01,
            segments: vec![
                PathSeg::Line {
                    from: [-0.02, -0.04, 0.0],
                    to: [r, 0.0, 0.0],
                },
                PathSeg::Arc {
                    from: [r, 0.0, 0.0],
                    via: [0.0, r, 0.0],
                    to: [-r, 0.0, 0.0],
                },
            ],
        };
        assert!(path.is_valid());
        let line = 0.04f64.hypot(0.04);
        assert!((path.segments[1].length().unwrap() - std::f64::consts::PI * r).abs() < 1e-15);
        let v = |s: f64| path.velocity_at(s / path.speed);
        let d = v(0.5 * line);
        assert!((d[0] - 0.01 / 2f64.sqrt()).abs() < 1e-15 && (d[1] - d[0]).abs() < 1e-15);
        let d = v(line + 1e-9);
        assert!(d[0].abs() < 1e-9 && (d[1] - 0.01).abs() < 1e-9, "{d:?}");
        // a quarter round: at (0, r), heading −x
        let d = v(line + 0.5 * std::f64::consts::PI * r);
        assert!((d[0] + 0.01).abs() < 1e-12 && d[1].abs() < 1e-12, "{d:?}");
        let d = v(line + std::f64::consts::PI * r - 1e-9);
        assert!(d[0].abs() < 1e-9 && (d[1] + 0.01).abs() < 1e-9, "{d:?}");
        assert_eq!(v(1.0), [0.0; 3]);
        // three collinear points are no arc
        let flat = PathSeg::Arc {
            from: [0.0; 3],
            via: [1.0, 0.0, 0.0],
            to: [2.0, 0.0, 0.0],
        };
        assert_eq!(flat.length(), None);
    }
}
