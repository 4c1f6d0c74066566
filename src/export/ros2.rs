//! ros2_control's `admittance_controller` (ros-controls/ros2_controllers,
//! `admittance_controller/src/admittance_controller_parameters.yaml` and the
//! law in `admittance_rule_impl.hpp`): per phase a parameter file
//! (`admittance.selected_axes`, `mass`, `damping_ratio`, `stiffness`, the
//! control, world and sensor frames) and one sequence file.
//!
//! The controller renders M ẍ + D ẋ + S x = F about a reference trajectory,
//! D = 2ζ√(M S) per axis of the control frame, F the measured wrench plus
//! the `~/wrench_reference` it subscribes to (ros2_controllers #1249, 2024:
//! `admittance_controller.cpp` adds it to the F/T values before the rule).
//! So a commanded force is that reference (what the robot applies) on an
//! axis with no spring, where the rule integrates the force error and the
//! force settles at the setpoint whatever the contact's stiffness. Mapping:
//!
//! - hybrid (and admittance, sliding) compliant axis: selected, S = 0,
//!   M = k̂/λ² on translations (m̂'s inertia on rotations), and the damping
//!   from `joint_damping` ([`super::derive::admittance`]; D = 0 with S = 0);
//! - motion axis: not selected (the reference is followed);
//! - impedance (7-5): every axis selected, S = K_P, ζ = K_D / (2√(m̂ K_P)).

use super::plan::{self, Axes, Law, Plan, num};
use super::{Output, ident, sequence};
use crate::diagnostic::Diagnostic;
use crate::model::artifact::{CompiledTask, ControllerKind, PlantSpec};
use crate::rules;
use serde::Serialize;

/// `admittance.mass` element bounds of the controller's definition.
pub const MASS_BOUNDS: [f64; 2] = [0.0001, 1_000_000.0];
/// `admittance.stiffness` element bounds.
pub const STIFFNESS_BOUNDS: [f64; 2] = [0.0, 100_000_000.0];
/// The kinematics plugin the controller's examples load.
pub const KINEMATICS_PLUGIN: &str = "kinematics_interface_kdl/KinematicsInterfaceKDL";
pub const KINEMATICS_PACKAGE: &str = "kinematics_interface_kdl";

#[derive(Serialize)]
struct Params {
    #[serde(skip_serializing_if = "Option::is_none")]
    joints: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    kinematics: Option<Kinematics>,
    ft_sensor: FtSensor,
    control: FrameRef,
    fixed_world_frame: FrameRef,
    admittance: Admittance,
}

#[derive(Serialize)]
struct Kinematics {
    plugin_name: &'static str,
    plugin_package: &'static str,
    base: String,
    tip: String,
}

#[derive(Serialize)]
struct FtSensor {
    frame: Id,
    filter_coefficient: f64,
}

#[derive(Serialize)]
struct FrameRef {
    frame: Id,
}

#[derive(Serialize)]
struct Id {
    id: String,
}

#[derive(Serialize)]
pub(super) struct Admittance {
    pub(super) selected_axes: [bool; 6],
    pub(super) mass: [f64; 6],
    pub(super) damping_ratio: [f64; 6],
    pub(super) stiffness: [f64; 6],
    pub(super) joint_damping: f64,
}

/// The controller's default `admittance.joint_damping` \[1/s\].
pub const JOINT_DAMPING: f64 = 5.0;

/// The robot's base and tip links: a URDF arm's, else ROS-Industrial's
/// conventional `base_link` and `tool0`.
pub(super) fn links(art: &CompiledTask) -> (String, String, Option<Vec<String>>) {
    match &art.plant.spec {
        PlantSpec::Urdf(u) => (
            u.base.clone(),
            u.tip.clone(),
            Some(u.chain.bodies.iter().map(|b| b.joint.clone()).collect()),
        ),
        _ => ("base_link".into(), "tool0".into(), None),
    }
}

/// The exponential smoothing coefficient of a first-order low-pass at
/// `f_c` sampled at `rate`: α = 1 − exp(−2π f_c / rate) (1: no filter).
pub fn filter_coefficient(filter_hz: Option<f64>, rate_hz: f64) -> f64 {
    match filter_hz {
        Some(fc) => 1.0 - (-2.0 * std::f64::consts::PI * fc / rate_hz).exp(),
        None => 1.0,
    }
}

/// A phase's admittance parameters (see the module doc).
pub(super) fn admittance(ph: &plan::PhasePlan) -> Admittance {
    let m = ph.mass;
    match &ph.law {
        Law::Impedance {
            stiffness, damping, ..
        } => Admittance {
            selected_axes: [true; 6],
            mass: m,
            stiffness: *stiffness,
            damping_ratio: std::array::from_fn(|i| {
                let s = stiffness[i];
                if s > 0.0 {
                    damping[i] / (2.0 * (m[i] * s).sqrt())
                } else {
                    1.0
                }
            }),
            joint_damping: JOINT_DAMPING,
        },
        law => {
            let (lambda, zeta) = match law {
                Law::Hybrid { lambda, zeta, .. } => (*lambda, *zeta),
                // the admittance's rate: λ from the bandwidth, critically damped
                Law::Admittance { omega, .. } => (*omega, 1.0),
                Law::Impedance { .. } => unreachable!("matched above"),
            };
            // a force axis: no spring, the force reference on ~/wrench_reference,
            // damped by joint_damping alone (super::derive::admittance); per
            // translational axis, the contact along it (the wrist in series),
            // and one joint damping serving them all: the largest asked
            let derived = ph
                .contact_axes
                .map(|c| super::derive::admittance(lambda, zeta, &c));
            // (torques alone: the phase's contact, the parts' stiffness)
            let c = (0..3)
                .filter(|&i| ph.compliant[i])
                .map(|i| derived[i].1)
                .reduce(f64::max)
                .unwrap_or_else(|| super::derive::admittance(lambda, zeta, &ph.contact).1);
            let any = ph.compliant.contains(&true);
            Admittance {
                selected_axes: ph.compliant,
                mass: std::array::from_fn(|i| {
                    if ph.compliant[i] && i < 3 {
                        plan::clean(derived[i].0)
                    } else {
                        m[i]
                    }
                }),
                stiffness: [0.0; 6],
                damping_ratio: [1.0; 6],
                joint_damping: if any { plan::clean(c) } else { JOINT_DAMPING },
            }
        }
    }
}

/// Frames the ROS targets cannot publish: a frame turning with a part.
pub(super) fn check_frames(plan: &Plan, target: &str, diags: &mut Vec<Diagnostic>) {
    plan::each_frame(plan, |frame, phases| {
        let what = match frame.axes {
            Axes::Revolute { .. } => "turns with a crank's or a hinge's angle",
            Axes::Surface => "follows a surface's curve",
            _ => return,
        };
        let mut d = Diagnostic::new(
            rules::EXPORT_MOVING_FRAME,
            frame.span,
            format!(
                "frame `{}` {what}: `{target}` takes its control frame from TF",
                frame.name
            ),
        )
        .primary("this frame moves with the part, not with a link of the robot")
        .help("the controller reads the control frame's rotation from a link of the robot description or a static transform; a frame that turns with the part needs a node that publishes it, which the export does not write. Use `urscript`, whose program computes the frame every cycle, or a frame fixed in the world or turning with the tool");
        for ph in phases {
            d = d.label(ph.span, format!("used by phase `{}`", ph.name));
        }
        diags.push(d);
    });
}

pub(super) fn check_laws(plan: &Plan, target: &str, diags: &mut Vec<Diagnostic>) {
    for ph in &plan.phases {
        if matches!(
            ph.controller,
            ControllerKind::Sliding | ControllerKind::DynamicImpedance
        ) {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_LAW,
                    ph.span,
                    format!(
                        "phase `{}`: the {} law is exported to `{target}` as its nearest admittance",
                        ph.name,
                        if ph.controller == ControllerKind::Sliding {
                            "sliding-mode (7-37)–(7-41)"
                        } else {
                            "dynamic-impedance (7-44)–(7-47)"
                        }
                    ),
                )
                .primary("a mass–spring–damper per axis, without the switching term")
                .help("the boundary layer and the disturbance bound do not carry over, nor the robustness the simulator showed for them; simulate the phase with `controller hybrid` to see the law the robot runs"),
            );
        }
    }
}

pub(super) fn write(plan: &Plan, art: &CompiledTask, diags: &mut Vec<Diagnostic>) -> Vec<Output> {
    check_frames(plan, "ros2-admittance", diags);
    check_laws(plan, "ros2-admittance", diags);
    let (base, tip, joints) = links(art);
    let stem = ident(&plan.task);
    let mut files = Vec::new();
    let mut offsets = Vec::new();
    let alpha = filter_coefficient(art.sensor.as_ref().and_then(|s| s.filter_hz), plan.rate_hz);
    for ph in &plan.phases {
        let a = admittance(ph);
        let bad = |v: &[f64; 6], b: [f64; 2]| v.iter().position(|x| !(b[0]..=b[1]).contains(x));
        for (what, v, b) in [
            ("mass", &a.mass, MASS_BOUNDS),
            ("stiffness", &a.stiffness, STIFFNESS_BOUNDS),
        ] {
            if let Some(i) = bad(v, b) {
                diags.push(
                    Diagnostic::new(
                        rules::EXPORT_UNSUPPORTED,
                        ph.span,
                        format!(
                            "phase `{}`: admittance.{what}[{i}] = {} is outside the controller's range [{}, {}]",
                            ph.name,
                            num(v[i]),
                            num(b[0]),
                            num(b[1])
                        ),
                    )
                    .primary("the admittance_controller refuses this parameter")
                    .help("lower the phase's force_bandwidth or stiffness, or the plant's mass estimate"),
                );
            }
        }
        if let Law::Impedance { coupled: true, .. } = ph.law {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_LAW,
                    ph.span,
                    format!(
                        "phase `{}`: the stiffness's off-diagonal terms (K_A) are dropped",
                        ph.name
                    ),
                )
                .primary("the admittance_controller takes a diagonal stiffness")
                .help("the antisymmetric K_A against the stall (section 7.2.2.1) is not exported; near a singularity the arm may stall where the simulation did not"),
            );
        }
        let hybrid_force = !matches!(ph.law, Law::Impedance { .. }) && ph.compliant.contains(&true);
        if hybrid_force && matches!(ph.law, Law::Admittance { .. }) {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_LAW,
                    ph.span,
                    format!(
                        "phase `{}`: the admittance law (the reference moving at K_a times the force error) is exported as the controller's mass and damping",
                        ph.name
                    ),
                )
                .primary("the admittance_controller integrates the force error through a mass")
                .help("the force settles at the reference as the simulated law does, through a second-order rather than a first-order response: `taskframe run TASK --as ros2-admittance` shows it"),
            );
        }
        offsets.push(hybrid_force.then_some(sequence::in_tip_frame(plan, ph)));
        let params = Params {
            joints: joints.clone(),
            kinematics: joints.as_ref().map(|_| Kinematics {
                plugin_name: KINEMATICS_PLUGIN,
                plugin_package: KINEMATICS_PACKAGE,
                base: base.clone(),
                tip: tip.clone(),
            }),
            ft_sensor: FtSensor {
                frame: Id { id: tip.clone() },
                filter_coefficient: alpha,
            },
            control: FrameRef {
                frame: Id {
                    id: sequence::control_frame(ph, &tip),
                },
            },
            fixed_world_frame: FrameRef {
                frame: Id { id: base.clone() },
            },
            admittance: a,
        };
        let mut text = format!(
            "# Generated by taskframe from {} (task `{}`, phase `{}`).\n# admittance_controller parameters; load on entering the phase ({stem}_sequence.yaml).\n",
            super::plan::comment(&plan.source),
            plan.task,
            ph.name
        );
        if joints.is_none() {
            text.push_str("# The task's plant is not a robot description: add `joints`, `kinematics` and the\n# sensor's frame of your robot (base_link and tool0 are ROS-Industrial's names).\n");
        }
        files.push(sequence::parameter_file(
            "admittance_controller",
            params,
            text,
            format!("{stem}_{}.yaml", ident(&ph.name)),
            diags,
        ));
    }
    let seq = sequence::sequence_file(
        (plan, art),
        "ros2-admittance",
        (&base, &tip),
        &files,
        &|k| offsets[k],
        "the phase sequence for a sequencer node.",
        diags,
    );
    files.push(seq);
    files
}
