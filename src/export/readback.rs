//! Reading an export back: the files a target was given, parsed in the
//! target's own syntax into the program its law runs
//! ([`crate::model::target::TargetProgram`]) — so `run --as TARGET`
//! simulates what the files say, and a wrong sign, axis or frame in an
//! exporter is what the simulated robot does.
//!
//! - `urscript`: per phase (`# ---- phase` blocks) the literal `tf_frame`
//!   rotation, `tf_twist`, `force_mode_set_damping`,
//!   `force_mode_set_gain_scaling` and `force_mode(frame, selection, wrench,
//!   type, limits)` (a ramped wrench `a + (b - a) * tf_ramp(tf_t, d)` as its
//!   end value and a ramp; the motion thread's `tf_twist[i] = …` ramps);
//! - `ros2-admittance`, `cartesian-controllers`: the sequence
//!   (`taskframe/sequence/1`: frames, per phase the control frame,
//!   compliant axes, wrench, twist, their ramps, wrench reference) and each phase's
//!   parameter file.
//!
//! ABB's `rapid` is not read back: its damping is a system parameter of
//! the controller (not in the module), so there is no exported number to
//! simulate (docs/targets.md).

use super::{Output, Target};
use crate::model::artifact::CompiledTask;
use crate::model::spec::{DEFAULT_SERVO_HZ, DEFAULT_VIRTUAL_MASS};
use crate::model::target::{
    LawKind, LawParams, PathSeg, Ramp, Release, Robot, TargetPath, TargetPhase, TargetProgram,
};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::Deserialize;

/// Why an export did not read back: the file and what was wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadbackError(pub String);

impl std::fmt::Display for ReadbackError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot read the export back: {}", self.0)
    }
}

impl std::error::Error for ReadbackError {}

fn err<T>(s: impl Into<String>) -> Result<T, ReadbackError> {
    Err(ReadbackError(s.into()))
}

/// The robot a target drives, from the task's `control` block.
pub fn robot(target: Target, art: &CompiledTask) -> Robot {
    let rate_hz = match target {
        Target::Urscript => super::urscript::UR_RATE_HZ,
        Target::Rapid => RAPID_RATE_HZ,
        Target::Ros2Admittance | Target::CartesianControllers => art.control.rate_hz,
    };
    Robot {
        rate_hz,
        servo_hz: art.control.servo_hz.unwrap_or(DEFAULT_SERVO_HZ),
        delay: art.control.delay.unwrap_or(1.0 / rate_hz),
        virtual_mass: art.control.virtual_mass.unwrap_or(DEFAULT_VIRTUAL_MASS),
    }
}

/// ABB's force-control cycle \[Hz\] (a 4 ms position loop).
pub const RAPID_RATE_HZ: f64 = 250.0;

/// The program the files of an export of `art` to `target` give.
pub fn read(
    target: Target,
    files: &[Output],
    art: &CompiledTask,
) -> Result<TargetProgram, ReadbackError> {
    let robot = robot(target, art);
    let (law, phases) = match target {
        Target::Urscript => (LawKind::ForceMode, urscript(files)?),
        Target::Ros2Admittance => (LawKind::Admittance, ros(files, Law::Admittance)?),
        Target::CartesianControllers => (LawKind::Compliance, ros(files, Law::Compliance)?),
        Target::Rapid => {
            return err(
                "`rapid`: ABB Force Control's damping is a system parameter of the controller, not in the exported module, so `--as rapid` has no law to run (docs/targets.md)",
            );
        }
    };
    if phases.len() != art.phases.len() {
        return err(format!(
            "the export has {} phases, the task {}",
            phases.len(),
            art.phases.len()
        ));
    }
    Ok(TargetProgram { law, robot, phases })
}

// ---------------------------------------------------------------------------
// URScript

/// The top-level comma-separated arguments of `name(…)` on a line.
fn call_args<'a>(line: &'a str, name: &str) -> Option<Vec<&'a str>> {
    let start = line.find(&format!("{name}("))? + name.len() + 1;
    let body = &line[start..];
    let (mut depth, mut args, mut from) = (0i32, Vec::new(), 0);
    for (i, c) in body.char_indices() {
        match c {
            '(' | '[' => depth += 1,
            ']' => depth -= 1,
            ')' if depth == 0 => {
                args.push(body[from..i].trim());
                return Some(args);
            }
            ')' => depth -= 1,
            ',' if depth == 0 => {
                args.push(body[from..i].trim());
                from = i + 1;
            }
            _ => {}
        }
    }
    None
}

/// A number, or the end value of a ramp `a + (b - a) * tf_ramp(…)`.
fn number(s: &str) -> Option<f64> {
    if let Ok(x) = s.trim().parse::<f64>() {
        return Some(x);
    }
    ramp(s).map(|(_, to, _)| to)
}

/// A ramp `a + (b - a) * tf_ramp(tf_t, d)`: (a, b, d).
fn ramp(s: &str) -> Option<(f64, f64, f64)> {
    let (a, rest) = s.trim().split_once(" + (")?;
    let (b, rest) = rest.split_once(" - ")?;
    let (a2, rest) = rest.split_once(") * tf_ramp(tf_t, ")?;
    let d = rest.strip_suffix(')')?;
    let (a, b, d): (f64, f64, f64) = (a.parse().ok()?, b.parse().ok()?, d.trim().parse().ok()?);
    (a2.trim().parse::<f64>().ok()? == a).then_some((a, b, d))
}

/// The six top-level items of a list `[a, b, …]`.
fn items6(s: &str) -> Option<[&str; 6]> {
    let inner = s.trim().strip_prefix('[')?.strip_suffix(']')?;
    let mut out = [""; 6];
    let mut n = 0;
    let mut depth = 0;
    let mut from = 0;
    let mut push = |part, n: &mut usize| -> Option<()> {
        *out.get_mut(*n)? = part;
        *n += 1;
        Some(())
    };
    for (i, c) in inner.char_indices() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            ',' if depth == 0 => {
                push(&inner[from..i], &mut n)?;
                from = i + 1;
            }
            _ => {}
        }
    }
    push(&inner[from..], &mut n)?;
    (n == 6).then_some(out)
}

/// A list `[a, b, …]` of six numbers (a ramp read at its end value).
fn list6(s: &str) -> Option<[f64; 6]> {
    let items = items6(s)?;
    let mut out = [0.0; 6];
    for (o, item) in out.iter_mut().zip(items) {
        *o = number(item)?;
    }
    Some(out)
}

/// The ramped items of a list of six.
fn ramps6(s: &str) -> Vec<Ramp> {
    items6(s).map_or_else(Vec::new, |items| {
        items
            .iter()
            .enumerate()
            .filter_map(|(axis, item)| {
                ramp(item).map(|(from, to, duration)| Ramp {
                    axis,
                    from,
                    to,
                    duration,
                })
            })
            .collect()
    })
}

fn rotation_of_rotvec(r: [f64; 3]) -> [[f64; 3]; 3] {
    let m = UnitQuaternion::from_scaled_axis(Vector3::new(r[0], r[1], r[2])).to_rotation_matrix();
    columns(m.matrix())
}

fn columns(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|j| std::array::from_fn(|i| m[(i, j)]))
}

fn urscript(files: &[Output]) -> Result<Vec<TargetPhase>, ReadbackError> {
    let Some(file) = files.iter().find(|f| f.name.ends_with(".script")) else {
        return err("no `.script` file in the export");
    };
    let text = &file.text;
    let mut phases = Vec::new();
    for block in text.split("  # ---- phase `").skip(1) {
        let name = block.split('`').next().unwrap_or("").to_string();
        let at = |what: &str| format!("{}: phase `{name}`: {what}", file.name);
        let line = |prefix: &str| block.lines().map(str::trim).find(|l| l.starts_with(prefix));
        let rotation = match line("tf_frame = ") {
            Some(l) => {
                let rhs = l.trim_start_matches("tf_frame = ");
                rhs.strip_prefix("p[tf_q[0], tf_q[1], tf_q[2], ")
                    .and_then(|r| r.strip_suffix(']'))
                    .and_then(|r| {
                        let v: Vec<f64> =
                            r.split(',').filter_map(|x| x.trim().parse().ok()).collect();
                        (v.len() == 3).then(|| rotation_of_rotvec([v[0], v[1], v[2]]))
                    })
            }
            None => return err(at("no `tf_frame = …`")),
        };
        let twist = line("tf_twist = ")
            .and_then(|l| list6(l.trim_start_matches("tf_twist = ")))
            .ok_or_else(|| ReadbackError(at("no literal `tf_twist = [...]`")))?;
        let scalar = |name: &str| -> Result<f64, ReadbackError> {
            line(&format!("{name}("))
                .and_then(|l| call_args(l, name))
                .and_then(|a| a.first().and_then(|x| x.parse().ok()))
                .ok_or_else(|| ReadbackError(at(&format!("no `{name}(x)`"))))
        };
        let damping = scalar("force_mode_set_damping")?;
        let gain_scaling = scalar("force_mode_set_gain_scaling")?;
        let args = line("force_mode(")
            .and_then(|l| call_args(l, "force_mode"))
            .ok_or_else(|| ReadbackError(at("no `force_mode(…)`")))?;
        if args.len() != 5 {
            return err(at("`force_mode` takes five arguments"));
        }
        let six = |i: usize, what: &str| {
            list6(args[i]).ok_or_else(|| ReadbackError(at(&format!("`force_mode`'s {what}"))))
        };
        let selection = six(1, "selection vector")?;
        let wrench = six(2, "wrench")?;
        if args[3] != "2" {
            return err(at(&format!(
                "`force_mode` type {} (taskframe writes type 2)",
                args[3]
            )));
        }
        let limits = six(4, "limits")?;
        // the motion thread's `tf_twist[i] = a + (b - a) * tf_ramp(tf_t, d)`
        let twist_ramps = block
            .lines()
            .map(str::trim)
            .filter_map(|l| {
                let (lhs, rhs) = l.strip_prefix("tf_twist[")?.split_once("] = ")?;
                let (from, to, duration) = ramp(rhs)?;
                Some(Ramp {
                    axis: lhs.parse().ok().filter(|a: &usize| *a < 6)?,
                    from,
                    to,
                    duration,
                })
            })
            .collect();
        let path = match block
            .lines()
            .map(str::trim)
            .find_map(|l| l.strip_prefix("local tf_mover = run tf_move_"))
            .and_then(|r| r.strip_suffix("()"))
        {
            Some(k) => motion_path(text, k, &at)?,
            None => None,
        };
        let release = urscript_release(block, &wrench, &at)?;
        phases.push(TargetPhase {
            name,
            rotation,
            path,
            compliant: selection.map(|s| s != 0.0),
            wrench,
            twist,
            wrench_ramps: ramps6(args[2]),
            twist_ramps,
            params: LawParams::ForceMode {
                damping,
                gain_scaling,
                limits,
            },
            release,
        });
    }
    Ok(phases)
}

/// A phase's release (`if tf_next == 0:` after its loop): at most
/// `while tf_n < N` cycles of UR's 500 Hz re-issuing `force_mode` with each
/// pushed axis at `W + (0 - W) * tf_ramp(tf_t, d)`, until
/// `tf_let_go = tf_n >= M and norm(tf_rf[i]) <= x and …`. The ramps must
/// start at the phase's wrench, end at zero and share one duration; the
/// axes tested must be the ramped ones, with one threshold.
fn urscript_release(
    block: &str,
    wrench: &[f64; 6],
    at: &dyn Fn(&str) -> String,
) -> Result<Option<Release>, ReadbackError> {
    let fail = |what: &str| ReadbackError(at(what));
    let mut lines = block
        .lines()
        .map(str::trim)
        .skip_while(|l| *l != "if tf_next == 0:");
    if lines.next().is_none() {
        return Ok(None);
    }
    let cycles: f64 = lines
        .find_map(|l| l.strip_prefix("while tf_n < "))
        .and_then(|r| r.strip_suffix(" and not tf_let_go:"))
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| fail("a release without `while tf_n < N and not tf_let_go:`"))?;
    let args = lines
        .find_map(|l| call_args(l, "force_mode"))
        .filter(|a| a.len() == 5)
        .ok_or_else(|| fail("a release without `force_mode(…)`"))?;
    let ramps = ramps6(args[2]);
    let Some(first) = ramps.first() else {
        return Err(fail("a release whose wrench does not ramp"));
    };
    for r in &ramps {
        if r.to != 0.0 || r.duration != first.duration || r.from != wrench[r.axis] {
            return Err(fail(&format!(
                "a release ramp on axis {} from {} to {} over {} s (it must go from the phase's wrench to 0 over one duration)",
                r.axis, r.from, r.to, r.duration
            )));
        }
    }
    let tests = lines
        .find_map(|l| l.strip_prefix("tf_let_go = tf_n >= "))
        .ok_or_else(|| fail("a release without `tf_let_go = …`"))?;
    let mut thresholds = Vec::new();
    for part in tests.split(" and ").skip(1) {
        let (axis, x) = part
            .strip_prefix("norm(tf_rf[")
            .and_then(|p| p.split_once("]) <= "))
            .ok_or_else(|| fail(&format!("a release test `{part}`")))?;
        let axis: usize = axis
            .parse()
            .map_err(|_| fail(&format!("a release test `{part}`")))?;
        if !ramps.iter().any(|r| r.axis == axis) {
            return Err(fail(&format!(
                "a release that tests axis {axis}, which it does not ramp"
            )));
        }
        thresholds.push(
            x.parse::<f64>()
                .map_err(|_| fail(&format!("a release test `{part}`")))?,
        );
    }
    let Some(&threshold) = thresholds.first() else {
        return Err(fail("a release that tests no force"));
    };
    if thresholds.len() != ramps.len() || thresholds.iter().any(|t| *t != threshold) {
        return Err(fail(
            "a release whose tests are not one threshold on each ramped axis",
        ));
    }
    let total = cycles / super::urscript::UR_RATE_HZ;
    Ok(Some(Release {
        duration: first.duration,
        settle: (total - first.duration).max(0.0),
        threshold,
    }))
}

/// The path of motion thread `tf_move_K`: its `movel(pose_add(tf_enter,
/// p[…]), a, v)` and `movec(via, to, a, v, r, mode)` waypoints, offsets in
/// the base frame from the phase's entry pose (none: the thread runs
/// `speedl`).
fn motion_path(
    text: &str,
    k: &str,
    at: &dyn Fn(&str) -> String,
) -> Result<Option<TargetPath>, ReadbackError> {
    let fail = |what: String| Err(ReadbackError(at(&what)));
    let head = format!("  thread tf_move_{k}():");
    let Some(body) = text.split(&head).nth(1) else {
        return fail(format!("no `thread tf_move_{k}()`"));
    };
    let point = |arg: &str| -> Option<[f64; 3]> {
        let inner = arg
            .strip_prefix("pose_add(tf_enter, ")?
            .strip_suffix(')')?
            .strip_prefix('p')?;
        let v = list6(inner)?;
        (v[3..].iter().all(|r| *r == 0.0)).then_some([v[0], v[1], v[2]])
    };
    let speed_of = |arg: &str| arg.strip_prefix("v=").and_then(|v| v.parse::<f64>().ok());
    let (mut segments, mut speed, mut at) = (Vec::new(), None, [0.0; 3]);
    for line in body.lines().map(str::trim) {
        if line.starts_with("while True:") || line == "end" {
            break;
        }
        let (seg, v) = if let Some(a) = call_args(line, "movel") {
            let to = a.first().and_then(|x| point(x));
            let v = a.iter().find_map(|x| speed_of(x));
            match to {
                Some(to) => (PathSeg::Line { from: at, to }, v),
                None => return fail(format!("`{line}`: not a movel to an offset of tf_enter")),
            }
        } else if let Some(a) = call_args(line, "movec") {
            let (via, to) = (
                a.first().and_then(|x| point(x)),
                a.get(1).and_then(|x| point(x)),
            );
            let v = a.iter().find_map(|x| speed_of(x));
            match (via, to) {
                (Some(via), Some(to)) => (PathSeg::Arc { from: at, via, to }, v),
                _ => return fail(format!("`{line}`: not a movec through offsets of tf_enter")),
            }
        } else {
            continue;
        };
        at = match seg {
            PathSeg::Line { to, .. } | PathSeg::Arc { to, .. } => to,
        };
        segments.push(seg);
        speed = speed.or(v);
    }
    if segments.is_empty() {
        return Ok(None);
    }
    let Some(speed) = speed else {
        return fail("the path's moves give no speed `v=`".into());
    };
    let path = TargetPath { speed, segments };
    if !path.is_valid() {
        return fail(
            "the path's moves are not a path (a zero speed, or an arc through collinear points)"
                .into(),
        );
    }
    Ok(Some(path))
}

// ---------------------------------------------------------------------------
// The ROS targets

#[derive(Clone, Copy, PartialEq)]
enum Law {
    Admittance,
    Compliance,
}

#[derive(Deserialize)]
struct Sequence {
    schema: String,
    frames: Vec<SeqFrame>,
    start: SeqStart,
    phases: Vec<SeqPhase>,
}

#[derive(Deserialize)]
struct SeqStart {
    rotation: [f64; 4],
}

#[derive(Deserialize)]
struct SeqFrame {
    id: String,
    rotation: [f64; 4],
}

#[derive(Deserialize)]
struct SeqPhase {
    name: String,
    parameters: String,
    control_frame: String,
    compliant: [bool; 6],
    wrench: [f64; 6],
    twist: [f64; 6],
    #[serde(default)]
    wrench_reference: Option<[f64; 6]>,
    #[serde(default)]
    wrench_ramps: Option<Vec<SeqRamp>>,
    #[serde(default)]
    twist_ramps: Option<Vec<SeqRamp>>,
    /// Exports before the wrench reference (taskframe ≤ 1ecdbc9's ros2
    /// mapping) pressed with a spring S about a reference offset P/S beyond
    /// the contact; read so such an export still runs as it was written.
    #[serde(default)]
    reference_offset: Option<[f64; 6]>,
    #[serde(default)]
    path: Option<crate::model::artifact::Path>,
    #[serde(default)]
    release: Option<Release>,
}

#[derive(Deserialize)]
struct SeqRamp {
    axis: usize,
    from: f64,
    to: f64,
    duration: f64,
}

fn seq_ramps(r: &Option<Vec<SeqRamp>>) -> Vec<Ramp> {
    r.iter()
        .flatten()
        .map(|r| Ramp {
            axis: r.axis,
            from: r.from,
            to: r.to,
            duration: r.duration,
        })
        .collect()
}

#[derive(Deserialize)]
struct AdmittanceFile {
    admittance_controller: RosParams<AdmittanceParams>,
}

#[derive(Deserialize)]
struct RosParams<T> {
    #[serde(rename = "ros__parameters")]
    params: T,
}

#[derive(Deserialize)]
struct AdmittanceParams {
    ft_sensor: FtSensor,
    admittance: AdmittanceBlock,
}

#[derive(Deserialize)]
struct FtSensor {
    filter_coefficient: f64,
}

#[derive(Deserialize)]
struct AdmittanceBlock {
    selected_axes: [bool; 6],
    mass: [f64; 6],
    damping_ratio: [f64; 6],
    stiffness: [f64; 6],
    #[serde(default = "default_joint_damping")]
    joint_damping: f64,
}

fn default_joint_damping() -> f64 {
    super::ros2::JOINT_DAMPING
}

#[derive(Deserialize)]
struct ComplianceFile {
    cartesian_compliance_controller: RosParams<ComplianceParams>,
}

#[derive(Deserialize)]
struct ComplianceParams {
    stiffness: Axes,
    pd_gains: PdAxes,
    solver: Solver,
}

#[derive(Deserialize)]
struct Axes {
    trans_x: f64,
    trans_y: f64,
    trans_z: f64,
    rot_x: f64,
    rot_y: f64,
    rot_z: f64,
}

#[derive(Deserialize)]
struct Pd {
    p: f64,
    #[serde(default)]
    d: f64,
}

#[derive(Deserialize)]
struct PdAxes {
    trans_x: Pd,
    trans_y: Pd,
    trans_z: Pd,
    rot_x: Pd,
    rot_y: Pd,
    rot_z: Pd,
}

#[derive(Deserialize)]
struct Solver {
    error_scale: f64,
    iterations: u32,
    forward_dynamics: ForwardDynamics,
}

#[derive(Deserialize)]
struct ForwardDynamics {
    link_mass: f64,
}

/// A sequence's path (segments in the plane of two axes of its frame, from
/// its start) in world axes from where the phase began, through the frame's
/// rotation (`None`: the world's axes). Arcs go through their midpoints.
fn world_path(
    p: &crate::model::artifact::Path,
    rotation: Option<&[[f64; 3]; 3]>,
) -> Option<TargetPath> {
    use crate::model::artifact::Segment;
    use crate::sim::control::segment_point;
    if p.axes.iter().any(|a| *a >= 3) || p.axes[0] == p.axes[1] {
        return None;
    }
    let start = crate::sim::control::path_point(p, 0.0).0;
    let axis = |i: usize| -> [f64; 3] {
        match rotation {
            Some(r) => r[i],
            None => std::array::from_fn(|j| if j == i { 1.0 } else { 0.0 }),
        }
    };
    let (a, b) = (axis(p.axes[0]), axis(p.axes[1]));
    let world = |q: nalgebra::Vector2<f64>| -> [f64; 3] {
        let d = q - start;
        std::array::from_fn(|i| a[i] * d.x + b[i] * d.y)
    };
    let segments = p
        .segments
        .iter()
        .map(|seg| {
            let from = world(segment_point(seg, 0.0).0);
            let to = world(segment_point(seg, 1.0).0);
            match seg {
                Segment::Line { .. } => PathSeg::Line { from, to },
                Segment::Arc { .. } => PathSeg::Arc {
                    from,
                    via: world(segment_point(seg, 0.5).0),
                    to,
                },
            }
        })
        .collect();
    let path = TargetPath {
        speed: p.speed,
        segments,
    };
    path.is_valid().then_some(path)
}

fn parse<T: serde::de::DeserializeOwned>(f: &Output) -> Result<T, ReadbackError> {
    crate::yaml::from_str(&f.text).map_err(|e| {
        let at = e
            .pos
            .map_or(String::new(), |p| format!(":{}:{}", p.line, p.column));
        ReadbackError(format!("{}{at}: {}", f.name, e.message))
    })
}

fn ros(files: &[Output], law: Law) -> Result<Vec<TargetPhase>, ReadbackError> {
    let Some(seq_file) = files.iter().find(|f| f.name.ends_with("_sequence.yaml")) else {
        return err("no `_sequence.yaml` in the export");
    };
    let seq: Sequence = parse(seq_file)?;
    if seq.schema != "taskframe/sequence/1" {
        return err(format!("{}: schema `{}`", seq_file.name, seq.schema));
    }
    // the F/T sensor's frame (the tip link) at the start: the wrench
    // reference's axes
    let sensor_start = {
        let [x, y, z, w] = seq.start.rotation;
        columns(
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
                .to_rotation_matrix()
                .matrix(),
        )
    };
    let mut phases = Vec::new();
    for ph in seq.phases {
        let Some(file) = files.iter().find(|f| f.name == ph.parameters) else {
            return err(format!(
                "phase `{}`: its parameter file `{}` is not in the export",
                ph.name, ph.parameters
            ));
        };
        let rotation = seq
            .frames
            .iter()
            .find(|f| f.id == ph.control_frame)
            .map(|f| {
                let [x, y, z, w] = f.rotation;
                let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
                columns(q.to_rotation_matrix().matrix())
            });
        let params = match law {
            Law::Admittance => {
                let a: AdmittanceFile = parse(file)?;
                let p = a.admittance_controller.params;
                LawParams::Admittance {
                    mass: p.admittance.mass,
                    stiffness: p.admittance.stiffness,
                    damping_ratio: p.admittance.damping_ratio,
                    selected: p.admittance.selected_axes,
                    joint_damping: p.admittance.joint_damping,
                    filter_coefficient: p.ft_sensor.filter_coefficient,
                    wrench_reference: ph.wrench_reference.unwrap_or([0.0; 6]),
                    reference_offset: ph.reference_offset.unwrap_or([0.0; 6]),
                    reference_frame: ph.wrench_reference.map(|_| sensor_start),
                }
            }
            Law::Compliance => {
                let c: ComplianceFile = parse(file)?;
                let p = c.cartesian_compliance_controller.params;
                let s = p.stiffness;
                let g = p.pd_gains;
                let pd = [g.trans_x, g.trans_y, g.trans_z, g.rot_x, g.rot_y, g.rot_z];
                LawParams::Compliance {
                    stiffness: [s.trans_x, s.trans_y, s.trans_z, s.rot_x, s.rot_y, s.rot_z],
                    p: std::array::from_fn(|i| pd[i].p),
                    d: std::array::from_fn(|i| pd[i].d),
                    error_scale: p.solver.error_scale,
                    iterations: p.solver.iterations,
                    link_mass: p.solver.forward_dynamics.link_mass,
                    target_wrench: ph.wrench_reference.map(|w| (w, sensor_start)),
                }
            }
        };
        let path = match &ph.path {
            Some(p) => Some(world_path(p, rotation.as_ref()).ok_or_else(|| {
                ReadbackError(format!(
                    "{}: phase `{}`: its path is not a path in its frame's plane",
                    seq_file.name, ph.name
                ))
            })?),
            None => None,
        };
        phases.push(TargetPhase {
            name: ph.name,
            rotation,
            path,
            compliant: ph.compliant,
            // the compliance controller adds the target wrench to the net
            // force; the admittance controller's law reads its reference
            // (above), this is the phase's setpoint for the trace
            wrench: ph.wrench,
            twist: ph.twist,
            wrench_ramps: seq_ramps(&ph.wrench_ramps),
            twist_ramps: seq_ramps(&ph.twist_ramps),
            params,
            release: ph.release,
        });
    }
    Ok(phases)
}
