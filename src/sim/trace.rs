//! What a run leaves: a [`Sample`] per control tick (streamed to a sink, or
//! kept), the [`Trace`] of the run, the CSV form of both, and the
//! [`Decimator`] that keeps a bounded copy for plots.

use super::Ending;
use crate::model::artifact::{CompiledTask, EnvSpec};
use serde::Serialize;

/// How many contact points a sample records.
pub const CONTACT_POINTS: usize = 4;
/// How many environments' coordinates the signals and samples carry (the
/// first ones declared).
pub const JOINT_SIGNALS: usize = 8;

/// The most arm joints a sample records (a 7-joint arm's).
pub const ARM_JOINTS: usize = 7;

/// One control tick, compliance frame of the phase unless noted.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Sample {
    /// Time since the start \[s\].
    pub t: f64,
    /// Index of the phase, and the time since it was entered \[s\].
    pub phase: usize,
    pub phase_time: f64,
    /// Tool tip position, world \[m\]; tool rotation vector since the start, world \[rad\].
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
    /// The tool's tip, world \[m\]: the tool body's behind a wrist (what
    /// `position` is without one).
    pub tool_position: [f64; 3],
    /// How many contacts push the tool, and the first [`CONTACT_POINTS`] of
    /// their points, world \[m\] (NaN where there are fewer).
    pub contacts: u8,
    pub contact_points: [[f64; 3]; CONTACT_POINTS],
    /// Per environment (the first [`JOINT_SIGNALS`]): its angle \[rad\] and
    /// travel \[m\] (zero for a fixed part).
    pub joints: [[f64; 2]; JOINT_SIGNALS],
    /// Per arm joint (the first [`ARM_JOINTS`]; zero without an arm): its
    /// angle \[rad\], rate [rad/s] and the torque held over the tick [N·m]
    /// (the controller's, saturated, with the gravity compensation).
    pub arm: [[f64; 3]; ARM_JOINTS],
    /// The path length the tip has travelled since the phase was entered
    /// \[m\] (the signal `distance`).
    pub distance: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Trace {
    pub task: String,
    pub phases: Vec<String>,
    /// The environments with a coordinate (index, name), as the CSV's columns.
    pub joints: Vec<(usize, String)>,
    /// How many arm joints the samples record (0 without an arm).
    #[serde(default)]
    pub arm_joints: usize,
    /// (phase index, entry time) in order of visit.
    pub entries: Vec<(usize, f64)>,
    pub samples: Vec<Sample>,
    /// What happened in the environments (a cam-out), with its time \[s\].
    pub events: Vec<(f64, String)>,
    pub ending: Ending,
    pub sim_time: f64,
    /// The control rate the run ticked at \[Hz\].
    #[serde(default)]
    pub rate_hz: f64,
    /// The compliance frame's axes at each visit of a phase, one per entry
    /// of `entries`: where a plot shows which way a frame pointed.
    #[serde(default)]
    pub frames: Vec<FrameVisit>,
    /// Under an export target's law, how the phase that ended the task let
    /// go of the part after `done` ([`Released`]): not judged (the verdict
    /// is the task's, up to `done`), shown where force control ends.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub release: Option<Released>,
    /// The margins of the run's aborts, timeouts and ending
    /// ([`crate::model::margin`]; the expectations' are the verdict's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub margins: Vec<crate::model::margin::Margin>,
}

/// What a release did ([`crate::model::target::Release`], run after
/// `done` under the target's law): how long it took \[s\] and whether the
/// pushed axes read below the threshold by then (`let_go`; false: the
/// settle time ran out), and the contact force's magnitude \[N\] at
/// `done`, its largest during the release, and at its end, where force
/// control ends (`end_force_mode`, the controller switch).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Released {
    pub duration: f64,
    pub settle: f64,
    pub threshold: f64,
    pub time: f64,
    pub let_go: bool,
    pub force_at_done: f64,
    pub peak: f64,
    /// At the ramp's last cycle: the loop's lag behind the ramp.
    pub force_at_ramp_end: f64,
    pub force_at_switch: f64,
}

/// A phase's compliance frame as the run found it: its axes (columns in
/// world) at the phase's first tick and at its last.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrameVisit {
    pub entry: [[f64; 3]; 3],
    pub exit: [[f64; 3]; 3],
}

/// The per-task columns of a trace's CSV: the parts' coordinates and the
/// arm's joints.
#[derive(Clone, Debug, Default)]
pub struct Columns {
    /// The environments with a coordinate (index, name).
    pub joints: Vec<(usize, String)>,
    /// How many arm joints (0 without an arm).
    pub arm: usize,
}

/// The CSV columns of a task's trace.
pub fn columns(task: &CompiledTask) -> Columns {
    Columns {
        joints: joint_columns(task),
        arm: arm_joints(task),
    }
}

/// How many joints the task's arm has (0 for the Cartesian body).
pub(super) fn arm_joints(task: &CompiledTask) -> usize {
    match &task.plant.spec {
        crate::model::artifact::PlantSpec::TwoLink(_) => 2,
        crate::model::artifact::PlantSpec::Urdf(u) => u.chain.dof(),
        crate::model::artifact::PlantSpec::Cartesian(_) => 0,
    }
}

/// The environments of a task with a coordinate (index, name): the joint
/// columns of its CSV.
pub fn joint_columns(task: &CompiledTask) -> Vec<(usize, String)> {
    task.environments
        .iter()
        .enumerate()
        .take(JOINT_SIGNALS)
        .filter(|(_, e)| {
            matches!(
                e.spec,
                EnvSpec::Screw(_) | EnvSpec::Crank(_) | EnvSpec::Hinge(_) | EnvSpec::Slider(_)
            )
        })
        .map(|(i, e)| (i, e.name.clone()))
        .collect()
}

/// The trace as CSV (see [`Csv`]).
pub fn trace_csv(trace: &Trace) -> String {
    let mut out = Vec::new();
    let mut csv = Csv {
        cols: Columns {
            joints: trace.joints.clone(),
            arm: trace.arm_joints,
        },
        phases: trace.phases.clone(),
        rate_hz: trace.rate_hz,
        last_rotation: None,
    };
    let _ = csv.header(&mut out);
    for x in &trace.samples {
        let _ = csv.row(&mut out, x);
    }
    String::from_utf8(out).unwrap_or_default()
}

/// A trace written as CSV, row by row. Columns, each named with its unit
/// (`fz\[N\]`): `t\[s\]` (tick / rate, the tick's exact time as a decimal),
/// `phase` (name), tool tip `x y z` [m, world], rotation vector `rx ry rz`
/// [rad, world] unwrapped (continued past ±π along its axis, so a turn reads
/// as a growing angle, not a jump), then in the phase's compliance frame:
/// twist `vx vy vz wx wy wz`, measured wrench `fx fy fz tx ty tz`, true
/// wrench `true_fx …`, actuator command `cmd_fx …`, desired wrench `sp_fx …`,
/// desired twist `sp_vx …`, motion errors `e_x … e_rz` (X_d − X per task
/// coordinate), `contact` (0/1), the tool body's tip `tool_x tool_y tool_z`
/// [m, world], the number of pushing contacts `contacts` and the first four
/// points `c1_x … c4_z` [m, world, empty where there are fewer], per part
/// with a coordinate `NAME.angle` \[rad\] and `NAME.travel` \[m\], and per arm
/// joint k `qk` \[rad\], `qk_dot` [rad/s] and `tauk` [N·m].
pub struct Csv {
    cols: Columns,
    phases: Vec<String>,
    rate_hz: f64,
    last_rotation: Option<[f64; 3]>,
}

impl Csv {
    /// The CSV of a task's runs.
    pub fn new(task: &CompiledTask) -> Csv {
        Csv {
            cols: columns(task),
            phases: task.phases.iter().map(|p| p.name.clone()).collect(),
            rate_hz: task.control.rate_hz,
            last_rotation: None,
        }
    }

    /// The header line.
    pub fn header(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        const TRANS: [&str; 3] = ["m", "m", "m"];
        let groups: [(&str, [&str; 6], [&str; 2]); 7] = [
            ("", ["vx", "vy", "vz", "wx", "wy", "wz"], ["m/s", "rad/s"]),
            ("", ["fx", "fy", "fz", "tx", "ty", "tz"], ["N", "N*m"]),
            ("true_", ["fx", "fy", "fz", "tx", "ty", "tz"], ["N", "N*m"]),
            ("cmd_", ["fx", "fy", "fz", "tx", "ty", "tz"], ["N", "N*m"]),
            ("sp_", ["fx", "fy", "fz", "tx", "ty", "tz"], ["N", "N*m"]),
            (
                "sp_",
                ["vx", "vy", "vz", "wx", "wy", "wz"],
                ["m/s", "rad/s"],
            ),
            ("e_", ["x", "y", "z", "rx", "ry", "rz"], ["m", "rad"]),
        ];
        write!(w, "t[s],phase,x[m],y[m],z[m],rx[rad],ry[rad],rz[rad]")?;
        for (pre, names, units) in groups {
            for (k, n) in names.iter().enumerate() {
                write!(w, ",{pre}{n}[{}]", units[k / 3])?;
            }
        }
        write!(w, ",contact")?;
        for (n, u) in ["tool_x", "tool_y", "tool_z"].iter().zip(TRANS) {
            write!(w, ",{n}[{u}]")?;
        }
        write!(w, ",contacts")?;
        for k in 1..=CONTACT_POINTS {
            write!(w, ",c{k}_x[m],c{k}_y[m],c{k}_z[m]")?;
        }
        for (_, name) in &self.cols.joints {
            write!(w, ",{name}.angle[rad],{name}.travel[m]")?;
        }
        for k in 1..=self.cols.arm.min(ARM_JOINTS) {
            write!(w, ",q{k}[rad],q{k}_dot[rad/s],tau{k}[N*m]")?;
        }
        writeln!(w)
    }

    /// One row, written without allocating.
    pub fn row(&mut self, w: &mut dyn std::io::Write, x: &Sample) -> std::io::Result<()> {
        let rot = unwrap_rotation(self.last_rotation, x.rotation);
        self.last_rotation = Some(rot);
        let t = tick_time(x.t, self.rate_hz);
        write!(w, "{t},{}", self.phases[x.phase])?;
        for v in x
            .position
            .iter()
            .chain(&rot)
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
        write!(w, ",{}", u8::from(x.contact))?;
        for v in &x.tool_position {
            write!(w, ",{v}")?;
        }
        write!(w, ",{}", x.contacts)?;
        for p in &x.contact_points {
            for v in p {
                if v.is_nan() {
                    write!(w, ",")?;
                } else {
                    write!(w, ",{v}")?;
                }
            }
        }
        for (i, _) in &self.cols.joints {
            let [a, t] = x.joints[*i];
            write!(w, ",{a},{t}")?;
        }
        for [q, qd, tau] in x.arm.iter().take(self.cols.arm) {
            write!(w, ",{q},{qd},{tau}")?;
        }
        writeln!(w)
    }
}

/// A sample's time as its tick's, ticks / rate: t is ticks × period, so the
/// tick is exact, and the quotient prints as the decimal (`0.009`, not
/// `0.009000000000000001`).
pub fn tick_time(t: f64, rate_hz: f64) -> f64 {
    if rate_hz > 0.0 && rate_hz.is_finite() {
        (t * rate_hz).round() / rate_hz
    } else {
        t
    }
}

/// The rotation vector `r` (angle in [0, π]) continued from the previous
/// unwrapped one: of the equivalent vectors u·(θ + 2πk), u = r/|r|, the one
/// nearest `prev`. A steady turn about one axis reads as its angle, past π.
pub fn unwrap_rotation(prev: Option<[f64; 3]>, r: [f64; 3]) -> [f64; 3] {
    use std::f64::consts::TAU;
    let Some(p) = prev else { return r };
    let theta = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let pn = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    // the axis: r's own, or (at the identity) the previous one's
    let (u, theta) = if theta > 0.0 {
        ([r[0] / theta, r[1] / theta, r[2] / theta], theta)
    } else if pn > 0.0 {
        ([p[0] / pn, p[1] / pn, p[2] / pn], 0.0)
    } else {
        return r;
    };
    let along = p[0] * u[0] + p[1] * u[1] + p[2] * u[2];
    let k0 = ((along - theta) / TAU).round();
    let mut best = r;
    let mut best_d = f64::INFINITY;
    for k in [k0 - 1.0, k0, k0 + 1.0] {
        let a = theta + TAU * k;
        let c = [u[0] * a, u[1] * a, u[2] * a];
        let d = (0..3).map(|i| (c[i] - p[i]).powi(2)).sum::<f64>();
        if d < best_d {
            best_d = d;
            best = c;
        }
    }
    best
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
