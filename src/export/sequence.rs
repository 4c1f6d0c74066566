//! The phase sequence the ros2 targets ship next to their controller
//! parameters (schema `taskframe/sequence/1`): what a sequencer node does
//! per phase (load the phase's parameter file, command the reference twist
//! or path and the wrench, watch the exits in their order) and where it goes
//! next. Conditions are the artifact's own (`crate::model::task::Condition`),
//! signals in the phase's frame with taskframe's sign (the wrench the
//! environment exerts on the tool, as an F/T sensor reports it).

use super::plan::{Axes, ExitKind, OriginAt, PhasePlan, Plan, clean, quaternion};
use crate::model::artifact::{Condition, Path};
use serde::Serialize;

pub const SCHEMA: &str = "taskframe/sequence/1";

#[derive(Serialize)]
pub struct Sequence {
    pub schema: &'static str,
    pub task: String,
    pub source: String,
    pub target: &'static str,
    pub conventions: Conventions,
    /// The robot's base frame, which is the task's world.
    pub base_frame: String,
    /// The compliance frames, as static transforms from the base (or the
    /// tip link for a frame that turns with the tool).
    pub frames: Vec<FrameOut>,
    /// Where the tool tip must be when the sequence starts.
    pub start: StartOut,
    /// When the F/T sensor is zeroed: `before_first_phase` (the sequencer
    /// calls the driver's zero service, in free space, before it starts),
    /// or `before_contact` (the task starts in contact: by hand, in free
    /// space, before the tool is brought to the start; TF1007).
    pub zero_sensor: super::plan::ZeroSensor,
    /// The parts' joints the exits read (`drawer.travel`, `door.angle`),
    /// with the geometry that gives them from the TCP's position.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<JointOut>,
    pub phases: Vec<PhaseOut>,
}

/// A part's joint a condition reads (`signal: {kind: joint, environment}`):
/// a slider's travel s = (tcp − position)·axis, or a hinge's or crank's angle
/// θ = atan2(r·(axis × zero), r·zero), r = tcp − pivot, unwrapped from angle0.
#[derive(Serialize)]
pub struct JointOut {
    pub environment: usize,
    pub name: String,
    #[serde(flatten)]
    pub geometry: super::plan::JointGeometry,
}

/// The phase's wrench (what the robot applies, control frame) in the tip
/// link's axes at the start (`plan.start_rotation`), which are the F/T
/// sensor's and the end effector's in both ROS exports: ros2's
/// `admittance_controller.cpp` drops a `~/wrench_reference` stamped in any
/// frame but `ft_sensor.frame.id` and adds it to the sensor's values before
/// the rule rotates them (`update_and_write_commands`); FZI's
/// `computeForceError` reads `target_wrench` in `end_effector_link` under
/// `hand_frame_control` (its default, which the export writes). S₀ᵀ R w, R
/// the control frame's axes (at the start, for one turning with the tool).
pub(super) fn in_tip_frame(plan: &Plan, ph: &PhasePlan) -> [f64; 6] {
    let r = match &ph.frame.axes {
        Axes::Fixed(r) | Axes::Tool(r) => *r,
        Axes::Revolute { rotation0, .. } => *rotation0,
        Axes::Surface => return ph.wrench,
    };
    let s = plan.start_rotation;
    // (S₀ᵀ R)ᵢⱼ = Σₖ S₀ₖᵢ Rₖⱼ (rows of the base's matrices)
    let m = |i: usize, j: usize| (0..3).map(|k| s[k][i] * r[k][j]).sum::<f64>();
    let w = ph.wrench;
    std::array::from_fn(|i| {
        let (b, row) = (if i < 3 { 0 } else { 3 }, i % 3);
        let x: f64 = (0..3).map(|j| m(row, j) * w[b + j]).sum();
        // the round-off of the rotation (sin 180°) is not a force
        if x.abs() < super::plan::NUMBER_ZERO * (1.0 + w.iter().fold(0.0f64, |a, v| a.max(v.abs())))
        {
            0.0
        } else {
            x
        }
    })
}

/// The joints the plan's exits read, in environment order.
fn joints(plan: &Plan, art: &crate::model::artifact::CompiledTask) -> Vec<JointOut> {
    let mut read = std::collections::BTreeSet::new();
    for ph in &plan.phases {
        for e in &ph.exits {
            for (signal, _, _) in e.when.iter().flat_map(Condition::comparisons) {
                if let crate::model::task::Signal::Joint { environment, .. } = signal {
                    read.insert(environment.0);
                }
            }
        }
    }
    read.into_iter()
        .filter_map(|k| {
            Some(JointOut {
                environment: k,
                name: art.environments.get(k)?.name.clone(),
                geometry: super::plan::joint_geometry(art, k)?,
            })
        })
        .collect()
}

#[derive(Serialize)]
pub struct Conventions {
    pub units: &'static str,
    pub wrench: &'static str,
    pub signals: &'static str,
}

#[derive(Serialize)]
pub struct FrameOut {
    pub name: String,
    /// The TF frame id the controller's parameters name.
    pub id: String,
    pub parent: String,
    /// \[m\]; `null` when the origin rides the tool (the controllers use the
    /// frame's rotation only).
    pub origin: Option<[f64; 3]>,
    /// [x, y, z, w].
    pub rotation: [f64; 4],
    /// Positions in conditions are measured from here \[m\], base frame.
    pub reference: [f64; 3],
}

#[derive(Serialize)]
pub struct StartOut {
    pub position: [f64; 3],
    pub rotation: [f64; 4],
}

#[derive(Serialize)]
pub struct PhaseOut {
    pub name: String,
    /// The parameter file to load on entry.
    pub parameters: String,
    pub control_frame: String,
    /// Axes x, y, z, rx, ry, rz: true where the force is commanded.
    pub compliant: [bool; 6],
    /// The wrench the robot applies on the compliant axes, control frame [N, N·m].
    pub wrench: [f64; 6],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wrench_ramps: Option<Vec<RampOut>>,
    /// The reference twist on the motion axes, control frame [m/s, rad/s].
    pub twist: [f64; 6],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub twist_ramps: Option<Vec<RampOut>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<Path>,
    /// The controller's force reference while the phase runs (what the
    /// robot applies) in the tip link's axes at the start ([`in_tip_frame`]):
    /// ros2-admittance's `~/wrench_reference` (stamped `ft_sensor.frame.id`;
    /// the controller adds it to the measured wrench, so the force settles
    /// at −wrench_reference), cartesian-controllers' `target_wrench`
    /// (`end_effector_link`, `hand_frame_control`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wrench_reference: Option<[f64; 6]>,
    pub limits: LimitsOut,
    pub exits: Vec<ExitOut>,
    /// When the phase ends the task (`-> done`) with a force setpoint: ramp
    /// the force reference linearly to zero over `duration` \[s\] (the
    /// motion axes held), publish zero until every axis the phase pushed on
    /// (its nonzero `wrench`) reads at most `threshold` \[N, N·m\] in the
    /// control frame, for at most `settle` \[s\], and only then switch the
    /// controller ([`super::plan::Release`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub release: Option<super::plan::Release>,
}

#[derive(Serialize)]
pub struct RampOut {
    pub axis: usize,
    pub from: f64,
    pub to: f64,
    pub duration: f64,
}

#[derive(Serialize)]
pub struct LimitsOut {
    /// On compliant axes [m/s, rad/s]: stop when exceeded.
    pub speed: [f64; 6],
    /// On motion axes [m, rad]: stop when the tool is this far from the reference.
    pub deviation: [f64; 6],
}

#[derive(Serialize)]
pub struct ExitOut {
    pub kind: &'static str,
    pub text: String,
    /// `null` for the timeout.
    pub when: Option<Condition>,
    /// The condition must hold this long \[s\].
    #[serde(rename = "for")]
    pub dwell: f64,
    /// For the timeout: seconds after entry.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub after: Option<f64>,
    /// A phase name, `done` or `fail`.
    pub to: String,
}

pub fn frame_id(name: &str) -> String {
    format!("taskframe_{}", super::ident(name))
}

/// The control frame's TF id of a phase: the tip link for a frame turning
/// with the tool, else the static frame the sequence publishes.
pub fn control_frame(ph: &PhasePlan, tip: &str) -> String {
    match ph.frame.axes {
        Axes::Tool(_) => tip.to_string(),
        _ => frame_id(&ph.frame.name),
    }
}

fn ramps(r: &[Option<super::plan::Ramp>; 6]) -> Option<Vec<RampOut>> {
    let v: Vec<RampOut> = r
        .iter()
        .enumerate()
        .filter_map(|(axis, r)| {
            r.map(|r| RampOut {
                axis,
                from: r.from,
                to: r.to,
                duration: r.duration,
            })
        })
        .collect();
    (!v.is_empty()).then_some(v)
}

/// The sequence of a plan, with each phase's parameter file and extras.
pub fn sequence(
    plan: &Plan,
    art: &crate::model::artifact::CompiledTask,
    target_name: &'static str,
    base: &str,
    tip: &str,
    parameters: &dyn Fn(usize) -> String,
    offset: &dyn Fn(usize) -> Option<[f64; 6]>,
) -> Sequence {
    let mut frames: Vec<FrameOut> = Vec::new();
    for ph in &plan.phases {
        let id = control_frame(ph, tip);
        if frames.iter().any(|f| f.id == id) {
            continue;
        }
        let (parent, rotation) = match &ph.frame.axes {
            Axes::Fixed(r) => (base.to_string(), quaternion(r)),
            Axes::Tool(_) => (tip.to_string(), [0.0, 0.0, 0.0, 1.0]),
            // refused by the targets
            Axes::Revolute { rotation0, .. } => (base.to_string(), quaternion(rotation0)),
            Axes::Surface => (base.to_string(), [0.0, 0.0, 0.0, 1.0]),
        };
        frames.push(FrameOut {
            name: ph.frame.name.clone(),
            id,
            parent,
            origin: match ph.frame.origin {
                OriginAt::Fixed(o) => Some(o),
                OriginAt::Tcp => None,
            },
            rotation: rotation.map(clean),
            reference: ph.frame.reference,
        });
    }
    let phases = plan
        .phases
        .iter()
        .enumerate()
        .map(|(k, ph)| PhaseOut {
            name: ph.name.clone(),
            parameters: parameters(k),
            control_frame: control_frame(ph, tip),
            compliant: ph.compliant,
            wrench: ph.wrench,
            wrench_ramps: ramps(&ph.ramps),
            twist: ph.twist,
            twist_ramps: ramps(&ph.twist_ramps),
            path: ph.path.clone(),
            wrench_reference: offset(k),
            limits: LimitsOut {
                speed: ph.speed_limit,
                deviation: ph.deviation,
            },
            exits: ph
                .exits
                .iter()
                .map(|e| ExitOut {
                    kind: e.kind.name(),
                    text: e.text.replace('\n', " "),
                    when: e.when.clone(),
                    dwell: e.dwell,
                    after: match e.kind {
                        ExitKind::Timeout(a) => Some(a),
                        _ => None,
                    },
                    to: super::plan::target_name(plan, e.target),
                })
                .collect(),
            release: ph.release,
        })
        .collect();
    Sequence {
        schema: SCHEMA,
        task: plan.task.clone(),
        source: plan.source.clone(),
        target: target_name,
        conventions: Conventions {
            units: "SI: m, rad, N, N*m, s",
            wrench: "robot_applies: the wrench the robot applies, -(the task's wrench)",
            signals: "conditions read the phase's frame; wrench signals are what the environment exerts on the tool (an F/T sensor's sign); positions are measured from the frame's reference",
        },
        base_frame: base.to_string(),
        frames,
        zero_sensor: plan.zero_sensor,
        start: StartOut {
            position: plan.start,
            rotation: quaternion(&plan.start_rotation).map(clean),
        },
        joints: joints(plan, art),
        phases,
    }
}

/// A ros2 parameter file, `NODE: ros__parameters: PARAMS`, after its header comments.
pub fn parameter_file<P: Serialize>(
    node: &'static str,
    params: P,
    mut header: String,
    name: String,
    diags: &mut Vec<crate::diagnostic::Diagnostic>,
) -> super::Output {
    #[derive(Serialize)]
    struct Node<P> {
        #[serde(rename = "ros__parameters")]
        params: P,
    }
    let file: std::collections::BTreeMap<&str, Node<P>> =
        std::iter::once((node, Node { params })).collect();
    header.push_str(&super::to_yaml(&file, diags));
    super::Output { name, text: header }
}

/// The sequence file of a ROS export, naming each phase's parameter file.
pub fn sequence_file(
    (plan, art): (&Plan, &crate::model::artifact::CompiledTask),
    target: &'static str,
    (base, tip): (&str, &str),
    parameters: &[super::Output],
    offset: &dyn Fn(usize) -> Option<[f64; 6]>,
    what: &str,
    diags: &mut Vec<crate::diagnostic::Diagnostic>,
) -> super::Output {
    let seq = sequence(
        plan,
        art,
        target,
        base,
        tip,
        &|k| parameters[k].name.clone(),
        offset,
    );
    let mut text = format!(
        "# Generated by taskframe from {} (task `{}`): {what}\n",
        super::plan::comment(&plan.source),
        plan.task
    );
    text.push_str(&super::to_yaml(&seq, diags));
    super::Output {
        name: format!("{}_sequence.yaml", super::ident(&plan.task)),
        text,
    }
}
