//! What every target exports, decided once: per phase the compliant axes
//! (taskframe's force-controlled coordinates, σᵢ = 0), the wrench the robot
//! applies on them (−w_d: taskframe's wrench is what the environment exerts
//! on the tool, section 7.1; a robot's force mode takes what it applies), the
//! commanded twist on the motion axes, the speed and deviation limits, the
//! law and its gains, the frame's rule and the exits (aborts, guards,
//! timeout, in the simulator's order of precedence).
//!
//! The plan refuses, with a located diagnostic, what no per-axis controller
//! can run: a task coordinate that is not one frame axis (a coupled row such
//! as the screw's `vz = p/2π·wz`, unless `--coupling feedforward` is asked for
//! and the row is natural: the contact enforces it and the program feeds the
//! coupled speed forward), and a motion setpoint at position level. What a
//! target cannot follow (a moving frame, a signal it cannot measure) is each
//! target's own refusal.

use super::{Coupling, Options};
use crate::diagnostic::Diagnostic;
use crate::model::artifact::{
    AxesRule, CheckedTask, Cmp, CompiledPhase, CompiledTask, Condition, ControllerKind, EnvSpec,
    Mode, Origin, Path, PhaseRef, PlantSpec, Setpoint, Signal, Transition,
};
use crate::model::axis::{AXES, VarKind, var_name};
use crate::rules;
use crate::source::{SourceFile, Span};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Rotation matrix, row-major: `m[i][j]` is row i, column j; columns are
/// the frame's axes in world.
pub type M3 = [[f64; 3]; 3];

/// Speed limit on a compliant translation when the phase declares none:
/// twice the fastest commanded translation of the phase, at least this [m/s].
pub const DEFAULT_SPEED: f64 = 0.01;
/// The same on a compliant rotation [rad/s].
pub const DEFAULT_ROT_SPEED: f64 = 0.2;
/// Deviation limit on a motion translation when the phase declares none \[m\].
pub const DEFAULT_DEVIATION: f64 = 0.005;
/// The same on a motion rotation \[rad\].
pub const DEFAULT_ROT_DEVIATION: f64 = 0.1;
/// The admittance's virtual mass when the plant has no Cartesian mass (an
/// arm): \[kg\] on translations.
pub const DEFAULT_MASS: f64 = 1.0;
/// The same on rotations [kg·m²].
pub const DEFAULT_INERTIA: f64 = 0.01;

/// How a phase's frame axes move, as a target must reproduce them.
#[derive(Clone, Debug, PartialEq)]
pub enum Axes {
    /// Fixed in the world: R.
    Fixed(M3),
    /// Turning with the tool: R(t) = R_tcp(t) R_tcp(0)ᵀ R₀.
    Tool(M3),
    /// Turning with a crank's or a hinge's angle: R(θ) = Rot(axis, θ − θ₀) R₀.
    Revolute {
        rotation0: M3,
        axis: [f64; 3],
        environment: usize,
    },
    /// On a surface's curve (Example 7-1): no controller here follows it.
    Surface,
}

/// Where the frame's origin is: fixed (a pose a target can name once) or
/// riding the tool or a handle (the TCP, which the program reads).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OriginAt {
    Fixed([f64; 3]),
    Tcp,
}

#[derive(Clone, Debug)]
pub struct FramePlan {
    pub name: String,
    pub origin: OriginAt,
    pub axes: Axes,
    /// Positions in conditions are measured from here \[m\], world.
    pub reference: [f64; 3],
    pub span: Span,
}

/// The law a phase runs, with what a target's parameters are made from.
#[derive(Clone, Debug, PartialEq)]
pub enum Law {
    /// Hybrid control (Fig. 7-7): the force loop (7-19) on the compliant
    /// axes, λ = 2π·force_bandwidth [rad/s], ζ_F its damping ratio; the
    /// trajectory loop K_P = ω² on the motion axes.
    Hybrid {
        lambda: f64,
        zeta: f64,
        omega: f64,
        damping: f64,
    },
    /// Impedance control (7-5): K_P [N/m, N·m/rad] and K_D diagonals, and
    /// whether K_P had off-diagonal terms (the antisymmetric K_A).
    Impedance {
        stiffness: [f64; 6],
        damping: [f64; 6],
        coupled: bool,
    },
    /// Admittance: the reference moves at K_a (F_E − F_d) [m/(N·s)].
    Admittance { gain: f64, omega: f64 },
}

/// A ramp on a compliant axis, in the robot's sign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    pub from: f64,
    pub to: f64,
    pub duration: f64,
}

/// A way out of a phase, in the simulator's order: aborts, guards, timeout.
#[derive(Clone, Debug)]
pub struct Exit {
    pub kind: ExitKind,
    /// `None` for the timeout.
    pub when: Option<Condition>,
    pub dwell: f64,
    pub target: PhaseRef,
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExitKind {
    Abort,
    Guard,
    Timeout(f64),
}

impl ExitKind {
    pub fn name(self) -> &'static str {
        match self {
            ExitKind::Abort => "abort",
            ExitKind::Guard => "guard",
            ExitKind::Timeout(_) => "timeout",
        }
    }
}

/// One phase, target-independent.
#[derive(Clone, Debug)]
pub struct PhasePlan {
    pub name: String,
    pub frame: FramePlan,
    pub controller: ControllerKind,
    /// Axis i is compliant (force-controlled, σᵢ = 0).
    pub compliant: [bool; 6],
    /// The wrench the robot applies on the compliant axes, frame
    /// coordinates [N, N·m]: −w_d of the bias QP; 0 on motion axes.
    pub wrench: [f64; 6],
    /// Ramps on compliant axes (the robot's sign); `wrench` holds their end.
    pub ramps: [Option<Ramp>; 6],
    /// Commanded twist on the motion axes, frame coordinates [m/s, rad/s];
    /// with `--coupling feedforward`, the coupled speed of a compliant axis.
    pub twist: [f64; 6],
    /// Velocity ramps on motion axes (from, to, duration), frame coordinates.
    pub twist_ramps: [Option<Ramp>; 6],
    pub path: Option<Path>,
    /// Speed limit per compliant axis [m/s, rad/s] (0 on motion axes).
    pub speed_limit: [f64; 6],
    /// Deviation limit per motion axis [m, rad] (0 on compliant axes).
    pub deviation: [f64; 6],
    pub law: Law,
    /// The controller's mass estimate per axis [kg, kg·m²] (the admittance's
    /// virtual mass on targets that need one).
    pub mass: [f64; 6],
    pub exits: Vec<Exit>,
    /// A free-space phase (every axis under motion control).
    pub free: bool,
    /// The contact this phase's force loops meet ([`Contact::of_phase`]),
    /// and a loop along each translational axis ([`Contact::along`]).
    pub contact: Contact,
    pub contact_axes: [Contact; 3],
    /// How the phase lets go of the part when it ends the task in contact
    /// ([`Release`]); `None` without a force setpoint or an exit to `done`.
    pub release: Option<Release>,
    pub span: Span,
}

/// Letting go of the part before force control ends (`end_force_mode`, a
/// controller switch): a phase that can end the task (`-> done`) with a
/// force setpoint ramps the wrench the robot applies linearly to zero over
/// `duration`, the motion axes held, then holds zero until every axis it
/// pushed on reads at most `threshold` (the sensed force), for at most
/// `settle`, and only then leaves force control. Without it the switch
/// happens at the full setpoint: the position controller takes over a pose
/// pressed into the part, and a ROS sequencer's zeroed reference is a step
/// (the field's "jump when force mode ends").
///
/// `duration` = max(0.1 s, 10/λ): a critically damped loop of bandwidth λ
/// follows the ramp W/T with the lag 2W/(λT) (type-1 error of
/// s² + 2λs + λ², (7-18)), a fifth of W at the ramp's end, which dies as
/// (1 + λt) e^{−λt}: below 5 % of it by 6/λ. The robot's own loop may be
/// slower than the task's λ (FZI's solver, damped for the stiff end), so
/// the wait is on the force, capped at `settle` = max(1 s, 20/λ);
/// `threshold` is 5 % of the largest component pushed. The type is the
/// one the files are read back into and the sequence writes.
pub use crate::model::target::Release;

/// Shortest release ramp \[s\].
pub const RELEASE_MIN: f64 = 0.1;
/// The release waits at most this long for the force to die \[s\] (or 20/λ).
pub const RELEASE_SETTLE_MAX: f64 = 1.0;
/// The force the release waits for, as a fraction of the setpoint.
pub const RELEASE_FRACTION: f64 = 0.05;

/// The release of a phase with force loop `lambda` \[rad/s\] pushing with
/// `wrench` on its compliant axes ([`Release`]).
pub fn release(lambda: f64, wrench: &[f64; 6]) -> Release {
    Release {
        duration: (10.0 / lambda).max(RELEASE_MIN),
        settle: (20.0 / lambda).max(RELEASE_SETTLE_MAX),
        threshold: RELEASE_FRACTION * wrench.iter().fold(0.0f64, |m, w| m.max(w.abs())),
    }
}

/// The phase's force loop: its bandwidth λ \[rad/s\] and damping ratio,
/// `None` without a compliant axis or under impedance (no force loop).
pub fn force_loop(ph: &PhasePlan) -> Option<(f64, f64)> {
    if !ph.compliant.contains(&true) {
        return None;
    }
    match ph.law {
        Law::Hybrid { lambda, zeta, .. } => Some((lambda, zeta)),
        Law::Admittance { omega, .. } => Some((omega, 1.0)),
        Law::Impedance { .. } => None,
    }
}

/// The target-independent plan of a task.
#[derive(Clone, Debug)]
pub struct Plan {
    pub task: String,
    pub source: String,
    pub phases: Vec<PhasePlan>,
    /// The tool's tip offset along the flange's z \[m\] (its length), if declared.
    pub tcp_length: Option<f64>,
    pub tool_name: Option<String>,
    /// The tool tip's start position \[m\] and rotation (rows of the
    /// matrix whose columns are the tool's axes, world): a URDF arm's tip
    /// link's axes from its start angles.
    pub start: [f64; 3],
    pub start_rotation: M3,
    /// The control rate the task was simulated at \[Hz\].
    pub rate_hz: f64,
    /// When the F/T sensor is zeroed ([`ZeroSensor`]).
    pub zero_sensor: ZeroSensor,
}

/// When an export zeroes the force-torque sensor: before the first phase,
/// which is in free space; or, where the task starts in contact, not in the
/// program (by hand, in free space, before the tool is brought to the
/// start: TF1007).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ZeroSensor {
    BeforeFirstPhase,
    BeforeContact,
}

/// Columns-as-arrays (`rotation[j]` is axis j, the model's layout) → row-major.
fn rows_of(cols: &[[f64; 3]; 3]) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = cols[j][i];
        }
    }
    m
}

pub fn matrix(m: &M3) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[i][j])
}

/// The rotation vector (axis·angle) of a rotation matrix, as robot poses take it.
pub fn rotvec(m: &M3) -> [f64; 3] {
    // through the quaternion (Shepperd's method): robust at a half turn,
    // where the matrix's antisymmetric part vanishes
    let v = unit_quaternion(m).scaled_axis();
    [v.x, v.y, v.z].map(clean)
}

fn unit_quaternion(m: &M3) -> nalgebra::UnitQuaternion<f64> {
    nalgebra::UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(matrix(m)))
}

/// The unit quaternion [x, y, z, w] of a rotation matrix (ROS order).
pub fn quaternion(m: &M3) -> [f64; 4] {
    let q = unit_quaternion(m);
    let (w, v) = (q.w, q.vector());
    // one sign for one rotation
    let s = if w < 0.0 { -1.0 } else { 1.0 };
    [s * v.x, s * v.y, s * v.z, s * w]
}

/// Plan a task for export: the plan, or the diagnostics that refuse it.
pub fn plan(
    file: &SourceFile,
    task: &CheckedTask,
    art: &CompiledTask,
    opts: &Options,
) -> (Plan, Vec<Diagnostic>) {
    let mut diags = Vec::new();
    let tool = art.tools.first();
    let mass = match &art.plant.spec {
        PlantSpec::Cartesian(c) => [
            c.mass.estimate,
            c.mass.estimate,
            c.mass.estimate,
            c.inertia_estimate[0],
            c.inertia_estimate[1],
            c.inertia_estimate[2],
        ],
        _ => [
            DEFAULT_MASS,
            DEFAULT_MASS,
            DEFAULT_MASS,
            DEFAULT_INERTIA,
            DEFAULT_INERTIA,
            DEFAULT_INERTIA,
        ],
    };
    let phases: Vec<PhasePlan> = art
        .phases
        .iter()
        .enumerate()
        .map(|(i, p)| phase(file, task, art, i, p, mass, opts, &mut diags))
        .collect();
    let zero_sensor = match phases.first() {
        Some(first) if !first.free => {
            diags.push(bias_in_contact(first));
            ZeroSensor::BeforeContact
        }
        _ => ZeroSensor::BeforeFirstPhase,
    };
    let (start, mut start_rotation) = match tool {
        Some(t) => (t.start, rows_of(&t.rotation)),
        None => (
            art.frames.first().map_or([0.0; 3], |f| f.origin),
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ),
    };
    // a URDF arm's tip link (the exports' TCP, F/T sensor and end effector)
    // is where its joints put it, whatever the tool declares of itself:
    // the UR5e's tool0 points down at the wipe's start
    if let crate::model::spec::PlantSpec::Urdf(u) = &art.plant.spec {
        let (r, _) = u.chain.tip(&u.start);
        start_rotation = std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)]));
    }
    (
        Plan {
            task: art.task.clone(),
            source: art.source.clone(),
            phases,
            tcp_length: tool.and_then(|t| t.length),
            tool_name: tool.map(|t| t.name.clone()),
            start,
            start_rotation,
            rate_hz: art.control.rate_hz,
            zero_sensor,
        },
        diags,
    )
}

/// TF1007: the first phase is in contact, so the program cannot zero the
/// F/T sensor in free space.
fn bias_in_contact(first: &PhasePlan) -> Diagnostic {
    Diagnostic::new(
        rules::EXPORT_BIAS_IN_CONTACT,
        first.span,
        format!(
            "the task starts in contact (phase `{}`): the program cannot zero the force-torque sensor in free space",
            first.name
        ),
    )
    .with_severity(rules::Severity::Warning)
    .primary("the first phase is not `natural free`")
    .help("zero the sensor by hand with nothing touching the tool (UR: zero_ftsensor(); ABB: FCCalib; ROS: the driver's zero service), then bring the tool to the start; or begin with a free approach phase, before which the export zeroes it. Zeroed under load, the sensor reads the load as zero and every setpoint is off by it")
}

/// The contact stiffness the exported force loops meet: the largest
/// estimate k̂_E among the environments and the true range their `within`
/// bounds allow, lowest to highest \[N/m\] (no environment: a nominal
/// 1e4 N/m, exactly known).
///
/// Per phase ([`Contact::of_phase`]) it is what the phase's force loops meet
/// along their translational axes: the part in series with the tool's wrist
/// (section 7.3.1: k_E is every compliance between actuator and part), as
/// taskframe's own law and TF0503 take it. A peg in a 24 N/mm RCC wrist
/// meets 2.4e4 N/m across, not the part's 4e7 N/m: designing UR's gain for
/// the part would leave the lateral axes 1700× too stiff to follow the
/// chamfer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub k_hat: f64,
    pub k_lo: f64,
    pub k_hi: f64,
}

impl Contact {
    /// The parts' stiffness, no wrist: the stiffest estimate and the widest
    /// true range.
    pub fn of(art: &CompiledTask) -> Contact {
        Contact::spanning(
            art.environments
                .iter()
                .map(|e| e.contact.stiffness.value)
                .collect(),
        )
    }

    /// What a loop along translational axis `axis` of phase `p`'s frame
    /// meets: each part in series with the wrist along that axis.
    pub fn along(art: &CompiledTask, p: &CompiledPhase, axis: usize) -> Contact {
        let frame = &art.frames[p.frame.0].rotation;
        let d = std::array::from_fn(|j| if j == axis { 1.0 } else { 0.0 });
        Contact::spanning(
            art.environments
                .iter()
                .map(|e| {
                    crate::model::spec::effective_stiffness(
                        &e.contact.stiffness.value,
                        art.tools.first(),
                        frame,
                        d,
                    )
                })
                .collect(),
        )
    }

    /// What a phase's force loops meet, from its contact along each
    /// translational axis ([`Contact::along`]): the widest over its
    /// compliant ones (one gain serves them all on UR). A phase with no
    /// compliant translational axis meets the parts' stiffness.
    pub fn of_phase(art: &CompiledTask, compliant: &[bool; 6], axes: &[Contact; 3]) -> Contact {
        Contact::widest((0..3).filter(|&i| compliant[i]).map(|i| axes[i]))
            .unwrap_or_else(|| Contact::of(art))
    }

    /// The stiffest estimate and the widest true range of several
    /// (none: `None`).
    fn widest(cs: impl Iterator<Item = Contact>) -> Option<Contact> {
        cs.reduce(|a, b| Contact {
            k_hat: a.k_hat.max(b.k_hat),
            k_lo: a.k_lo.min(b.k_lo),
            k_hi: a.k_hi.max(b.k_hi),
        })
    }

    /// The contact of several parts' stiffnesses (none known: a nominal
    /// 1e4 N/m, exactly known).
    fn spanning(ks: Vec<crate::model::spec::Uncertain>) -> Contact {
        let each = ks
            .into_iter()
            .filter(|k| k.estimate > 0.0 && k.estimate.is_finite())
            .map(|k| {
                let [k_lo, k_hi] = k.true_range();
                Contact {
                    k_hat: k.estimate,
                    k_lo,
                    k_hi,
                }
            });
        Contact::widest(each).unwrap_or(Contact {
            k_hat: 1e4,
            k_lo: 1e4,
            k_hi: 1e4,
        })
    }
}

fn frame_plan(task: &CheckedTask, art: &CompiledTask, p: &CompiledPhase) -> FramePlan {
    let f = &art.frames[p.frame.0];
    let r0 = rows_of(&f.rotation);
    let origin = match f.origin_rule {
        crate::model::artifact::OriginRule::Fixed => OriginAt::Fixed(f.origin),
        _ => OriginAt::Tcp,
    };
    let axes = match &f.axes_rule {
        AxesRule::Fixed => Axes::Fixed(r0),
        AxesRule::Tool { .. } => Axes::Tool(r0),
        AxesRule::Revolute { axis, environment } => Axes::Revolute {
            rotation0: r0,
            axis: *axis,
            environment: environment.0,
        },
        AxesRule::Surface { .. } => Axes::Surface,
    };
    FramePlan {
        name: f.name.clone(),
        origin,
        axes,
        reference: f.reference,
        span: task
            .frames
            .get(p.frame.0)
            .map_or(Span::default(), |f| f.span),
    }
}

/// Whether a row acts on axis i alone.
fn on_axis(coef: &[f64; 6], i: usize) -> bool {
    coef[i] != 0.0 && coef.iter().enumerate().all(|(j, c)| j == i || *c == 0.0)
}

/// The first line of a span: a phase's `phase NAME {`, not its whole block.
fn head(file: &SourceFile, span: Span) -> Span {
    let text = file.text.get(span.start..span.end).unwrap_or("");
    match text.find('\n') {
        Some(n) => Span::new(span.start, span.start + text[..n].trim_end().len()),
        None => span,
    }
}

#[allow(clippy::too_many_arguments)]
fn phase(
    file: &SourceFile,
    task: &CheckedTask,
    art: &CompiledTask,
    index: usize,
    p: &CompiledPhase,
    mass: [f64; 6],
    opts: &Options,
    diags: &mut Vec<Diagnostic>,
) -> PhasePlan {
    let span = head(
        file,
        task.phases.get(index).map_or(Span::default(), |ph| ph.span),
    );
    let compliant: [bool; 6] = std::array::from_fn(|i| p.modes[i] == Mode::Force);
    let mut twist = [0.0; 6];
    let mut twist_ramps = [None; 6];
    let mut path = None;
    // a natural coupled row of a compliant axis: fed forward from the others
    let mut coupled: Vec<(usize, [f64; 6])> = Vec::new();
    for (i, slot) in p.slots.iter().enumerate().take(6) {
        let row = &slot.row;
        let axis_only = on_axis(&row.coef, i);
        if !axis_only {
            let natural = row.origin == Origin::Natural;
            if natural && opts.coupling == Coupling::Feedforward && compliant[i] {
                coupled.push((i, row.coef));
                diags.push(
                    Diagnostic::new(
                        rules::EXPORT_COUPLED_AXIS,
                        row.span,
                        format!(
                            "`{}` couples axis {} to other axes; exported with the coupling fed forward",
                            row.text, AXES[i]
                        ),
                    )
                    .with_severity(rules::Severity::Warning)
                    .primary("the contact enforces this row; the controller selects per axis")
                    .help(format!(
                        "axis {} is compliant (its force is commanded) and the program also commands its coupled speed, so the contact does not have to drag it; the simulator's hybrid controller commands the same helix, but the robot's force loop now sees the feedforward as a disturbance it does not model",
                        AXES[i]
                    )),
                );
            } else {
                let how = if natural && !compliant[i] {
                    "the coupled axis is motion-controlled: a per-axis controller cannot command a motion along a combination of axes"
                } else if natural {
                    "pass `--coupling feedforward` to export it with the coupled speed commanded by the program (the contact enforces the coupling)"
                } else {
                    "an artificial row that couples axes commands a combination of them, which a per-axis controller cannot do: command each axis, or let the contact couple them (write the coupling as a natural constraint)"
                };
                diags.push(
                    Diagnostic::new(
                        rules::EXPORT_COUPLED_AXIS,
                        row.span,
                        format!(
                            "`{}` is not one axis of frame `{}`: the target selects compliance per axis",
                            row.text, art.frames[p.frame.0].name
                        ),
                    )
                    .primary(format!("task coordinate {} combines several axes", AXES[i]))
                    .label(span, format!("in phase `{}`", p.name))
                    .help(how),
                );
            }
            continue;
        }
        if compliant[i] {
            continue;
        }
        if let Setpoint::Path { path: k, .. } = &row.setpoint {
            path = p.paths.get(*k).cloned();
            continue;
        }
        if row.kind != VarKind::Velocity {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_UNSUPPORTED,
                    row.span,
                    format!("`{}` is a position-level motion setpoint", row.text),
                )
                .primary("the exporters command velocities and paths")
                .help("command the velocity (`vz = ...`), or a path (`xy = polyline ... at SPEED`), and end the phase on the position with a guard (`until z <= ...`)"),
            );
            continue;
        }
        let scale = 1.0 / row.coef[i];
        match &row.setpoint {
            Setpoint::Constant { value } => twist[i] = value * scale,
            Setpoint::Ramp { from, to, duration } => {
                twist[i] = to * scale;
                twist_ramps[i] = Some(Ramp {
                    from: from * scale,
                    to: to * scale,
                    duration: *duration,
                });
            }
            Setpoint::Path { path: k, .. } => path = p.paths.get(*k).cloned(),
            Setpoint::Range { .. } | Setpoint::Friction { .. } => {
                // analysis admits neither on a motion row; nothing to command
            }
        }
    }
    for (i, coef) in coupled {
        // a·t = 0: t_i = −Σ_{j≠i} a_j t_j / a_i over the commanded axes
        let others: f64 = (0..6).filter(|j| *j != i).map(|j| coef[j] * twist[j]).sum();
        twist[i] = -others / coef[i];
    }
    // the wrench the robot applies: −w_d on the compliant axes
    let mut wrench = [0.0; 6];
    let mut ramps = [None; 6];
    for i in 0..6 {
        if compliant[i] {
            wrench[i] = clean(-p.bias.wrench[i]);
        }
    }
    for row in p
        .wrench_rows
        .iter()
        .filter(|r| r.origin == Origin::Artificial)
    {
        if let Setpoint::Ramp { from, to, duration } = row.setpoint
            && let Some(i) = (0..6).find(|i| on_axis(&row.coef, *i))
            && compliant[i]
        {
            let s = -1.0 / row.coef[i];
            ramps[i] = Some(Ramp {
                from: clean(from * s),
                to: clean(to * s),
                duration,
            });
        }
    }
    let lim = p.limits;
    let fastest = |range: std::ops::Range<usize>| {
        let mut m = range.clone().map(|j| twist[j].abs()).fold(0.0, f64::max);
        if let Some(pt) = &path
            && range.start == 0
        {
            m = m.max(pt.speed);
        }
        m
    };
    let mut speed_limit = [0.0; 6];
    let mut deviation = [0.0; 6];
    for i in 0..6 {
        let trans = i < 3;
        if compliant[i] {
            speed_limit[i] = if trans {
                lim.speed
                    .unwrap_or(f64::max(2.0 * fastest(0..3), DEFAULT_SPEED))
            } else {
                lim.rot_speed
                    .unwrap_or(f64::max(2.0 * fastest(3..6), DEFAULT_ROT_SPEED))
            };
            // a coupled speed fed forward stays inside the limit
            speed_limit[i] = speed_limit[i].max(2.0 * twist[i].abs());
        } else {
            deviation[i] = if trans {
                lim.deviation.unwrap_or(DEFAULT_DEVIATION)
            } else {
                lim.rot_deviation.unwrap_or(DEFAULT_ROT_DEVIATION)
            };
        }
    }
    let g = &p.gains;
    let omega = 2.0 * std::f64::consts::PI * g.params.bandwidth_hz;
    let law = match p.controller {
        ControllerKind::Impedance | ControllerKind::DynamicImpedance if g.impedance.is_some() => {
            let imp = g.impedance.as_ref().expect("checked");
            let off = (0..6).any(|i| (0..6).any(|j| i != j && imp.K_P[i][j] != 0.0));
            Law::Impedance {
                stiffness: std::array::from_fn(|i| imp.K_P[i][i]),
                damping: std::array::from_fn(|i| imp.K_D[i][i]),
                coupled: off || imp.K_A.is_some(),
            }
        }
        ControllerKind::Admittance => Law::Admittance {
            gain: g.params.admittance.unwrap_or(0.0),
            omega,
        },
        _ => Law::Hybrid {
            lambda: 2.0 * std::f64::consts::PI * g.params.force_bandwidth_hz,
            zeta: g.params.force_damping,
            omega,
            damping: g.params.damping,
        },
    };
    let mut exits = Vec::new();
    let mut add = |kind: ExitKind, t: &Transition| {
        exits.push(Exit {
            kind,
            when: Some(t.when.clone()),
            dwell: t.dwell,
            target: t.target,
            text: t.text.clone(),
            span: t.span,
        })
    };
    for a in &p.aborts {
        add(ExitKind::Abort, a);
    }
    for t in &p.transitions {
        add(ExitKind::Guard, t);
    }
    if let Some(to) = &p.timeout {
        exits.push(Exit {
            kind: ExitKind::Timeout(to.after),
            when: None,
            dwell: 0.0,
            target: to.target,
            text: format!("timeout {} s", to.after),
            span: to.span,
        });
    }
    let contact_axes = std::array::from_fn(|i| Contact::along(art, p, i));
    let ends_task = exits.iter().any(|e| e.target == PhaseRef::Done);
    let pushes = (0..6).any(|i| compliant[i] && wrench[i] != 0.0);
    let mut ph = PhasePlan {
        name: p.name.clone(),
        frame: {
            let mut f = frame_plan(task, art, p);
            f.span = head(file, f.span);
            f
        },
        controller: p.controller,
        compliant,
        wrench,
        ramps,
        twist: twist.map(clean),
        twist_ramps,
        path,
        speed_limit,
        deviation,
        law,
        mass,
        exits,
        free: compliant.iter().all(|c| !c),
        contact: Contact::of_phase(art, &compliant, &contact_axes),
        contact_axes,
        release: None,
        span,
    };
    if ends_task && pushes {
        let pushed: [f64; 6] = std::array::from_fn(|i| if compliant[i] { wrench[i] } else { 0.0 });
        ph.release = force_loop(&ph).map(|(lambda, _)| release(lambda, &pushed));
    }
    ph
}

/// −0 and the last bits of a sign flip are not what a user reads.
pub fn clean(x: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x }
}

/// The largest magnitude an export writes: past it (1e300 from a typo, or
/// an overflow) no controller parameter means anything, and the plain
/// decimal form would run to hundreds of digits. Such a number, or one that
/// is not finite, refuses the export ([`unwritable`]).
pub const NUMBER_LIMIT: f64 = 1e16;

/// Magnitudes below this are written as 0: a picometre, a piconewton, the
/// round-off of a rotation (cos 90° = 6.1e-17); in plain decimal they would
/// take 30 characters and more.
pub const NUMBER_ZERO: f64 = 1e-12;

/// The most characters [`num`] writes: a sign, `0.`, eleven zeros and 17
/// significant digits (`-0.000000000001234…`), or 16 integer digits and
/// their fraction.
pub const MAX_NUMBER_CHARS: usize = 32;

thread_local! {
    /// The first number [`num`] was asked to write and could not, since
    /// [`unwritable`] last looked.
    static UNWRITABLE: std::cell::Cell<Option<f64>> = const { std::cell::Cell::new(None) };
}

/// A number as the targets write it: the shortest plain decimal that reads
/// back to the same f64 (Rust's `Display`, no exponent, which URScript,
/// RAPID and YAML all read), never `-0`, 0 below [`NUMBER_ZERO`]. A number
/// that is not finite or reaches [`NUMBER_LIMIT`] is written as 0 and
/// recorded: [`crate::export::export`] then refuses the export, so the text
/// is never written.
pub fn num(x: f64) -> String {
    if !x.is_finite() || x.abs() >= NUMBER_LIMIT {
        UNWRITABLE.with(|c| {
            if c.get().is_none() {
                c.set(Some(x));
            }
        });
        return "0".into();
    }
    if x.abs() < NUMBER_ZERO {
        return "0".into();
    }
    format!("{}", clean(x))
}

/// The first number [`num`] could not write since the last call (on this
/// thread), and forget it.
pub fn unwritable() -> Option<f64> {
    UNWRITABLE.with(|c| c.take())
}

/// User text (the task's path as given) for a comment of any target: every
/// control character escaped, so a newline in a path cannot end the
/// comment and put text into the program.
pub fn comment(s: &str) -> String {
    crate::model::text::escape_controls_but(s, &[]).into_owned()
}

/// A list of numbers as the targets write it: `[a, b, c]`.
pub fn list(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| num(*x)).collect();
    format!("[{}]", parts.join(", "))
}

/// A program's phase state: 1-based phase numbers, 0 for `done`, −1 for `fail`.
pub fn state_of(target: PhaseRef) -> i64 {
    match target {
        PhaseRef::Done => 0,
        PhaseRef::Fail => -1,
        PhaseRef::Phase(p) => p.0 as i64 + 1,
    }
}

/// Where a transition goes, by name: a phase's, `done` or `fail`.
pub fn target_name(plan: &Plan, target: PhaseRef) -> String {
    match target {
        PhaseRef::Done => "done".into(),
        PhaseRef::Fail => "fail".into(),
        PhaseRef::Phase(p) => plan.phases[p.0].name.clone(),
    }
}

/// A comparison as URScript and RAPID write it.
pub fn cmp_text(c: Cmp) -> &'static str {
    match c {
        Cmp::Lt => "<",
        Cmp::Le => "<=",
        Cmp::Gt => ">",
        Cmp::Ge => ">=",
    }
}

/// A signal as the task writes it (`|fx|`, `door.angle`).
pub fn signal_text(art: &CompiledTask, s: &Signal) -> String {
    match s {
        Signal::Axis { var, axis, abs } => {
            let n = var_name(*var, *axis);
            if *abs {
                format!("|{n}|")
            } else {
                n.to_string()
            }
        }
        Signal::Norm { var, first_axis } => match (var, first_axis) {
            (VarKind::Wrench, 0) => "|f|".into(),
            (VarKind::Wrench, _) => "|tau|".into(),
            (VarKind::Velocity, 0) => "|v|".into(),
            (VarKind::Velocity, _) => "|w|".into(),
            _ => "|p|".into(),
        },
        Signal::PhaseTime => "t".into(),
        Signal::Time => "time".into(),
        Signal::Distance => "distance".into(),
        Signal::Joint {
            environment,
            quantity,
        } => format!(
            "{}.{}",
            art.environments
                .get(environment.0)
                .map_or("?", |e| e.name.as_str()),
            match quantity {
                crate::model::artifact::JointQuantity::Angle => "angle",
                crate::model::artifact::JointQuantity::Travel => "travel",
            }
        ),
    }
}

/// What a joint signal needs from the geometry, for a program that computes
/// it from the TCP: a hinge's or crank's pivot, axis and zero direction, or a
/// slider's handle line. `None`: not measurable from the TCP (a screw's).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JointGeometry {
    /// θ = atan2(r·(a×zero), r·zero), r = tcp − pivot, unwrapped from θ₀.
    Revolute {
        pivot: [f64; 3],
        axis: [f64; 3],
        zero: [f64; 3],
        angle0: f64,
    },
    /// s = (tcp − position)·axis.
    Slider { position: [f64; 3], axis: [f64; 3] },
}

pub fn joint_geometry(art: &CompiledTask, env: usize) -> Option<JointGeometry> {
    match &art.environments.get(env)?.spec {
        EnvSpec::Crank(c) => Some(JointGeometry::Revolute {
            pivot: c.position,
            axis: c.axis,
            zero: c.zero,
            angle0: c.angle,
        }),
        EnvSpec::Hinge(h) => Some(JointGeometry::Revolute {
            pivot: h.position,
            axis: h.axis,
            zero: h.zero,
            angle0: h.angle,
        }),
        EnvSpec::Slider(s) => Some(JointGeometry::Slider {
            position: s.position,
            axis: s.axis,
        }),
        _ => None,
    }
}

/// a × b.
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    let c = Vector3::from(a).cross(&Vector3::from(b));
    [c.x, c.y, c.z]
}

/// Each frame the phases use, once, with the phases that use it (in order).
pub fn each_frame(plan: &Plan, mut f: impl FnMut(&FramePlan, &[&PhasePlan])) {
    let mut seen: Vec<&str> = Vec::new();
    for ph in &plan.phases {
        if seen.contains(&ph.frame.name.as_str()) {
            continue;
        }
        seen.push(&ph.frame.name);
        let users: Vec<&PhasePlan> = plan
            .phases
            .iter()
            .filter(|q| q.frame.name == ph.frame.name)
            .collect();
        f(&ph.frame, &users);
    }
}
