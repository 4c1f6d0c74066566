//! FZI's `cartesian_compliance_controller`
//! (fzi-forschungszentrum-informatik/cartesian_controllers, its README's
//! parameters: `end_effector_link`, `robot_base_link`, `ft_sensor_ref_link`,
//! `compliance_ref_link`, `joints`, `stiffness.{trans,rot}_{x,y,z}`,
//! `pd_gains.*.p`, and the `target_wrench` and `target_frame` topics).
//!
//! The controller drives its forward-dynamics model with the net wrench
//! stiffness·(target_frame − pose) + target_wrench + the sensed wrench, so
//! the target wrench is what the robot applies (−w_d) and the stiffness is a
//! spring per axis of `compliance_ref_link`. Mapping per phase:
//!
//! - compliant axis: stiffness 0, the target wrench the phase's;
//! - motion axis: stiffness m̂ω², the trajectory loop's own (K_P = ω² on the
//!   estimated mass, Fig. 7-7), the target frame moving at the phase's twist;
//! - impedance (7-5): stiffness K_P on every axis.
//!
//! `pd_gains.*.p` are derived ([`super::derive::compliance_p`]): the
//! forward-dynamics step of the solver (h = 0.02 s, one iteration, the
//! generic 1.1 kg model with `link_mass` 0.1 kg, `error_scale` 1) is
//! critically damped at the stiffest loop the axis meets over the declared
//! range — the contact's k_hi on a force axis, the spring plus k_hi on a
//! translational motion axis, the spring on a rotational one.

use super::plan::{self, Law, Plan, list};
use super::{Output, ident, ros2, sequence};
use crate::diagnostic::Diagnostic;
use crate::model::artifact::CompiledTask;
use crate::rules;
use serde::Serialize;

/// The README's example `pd_gains` p on translations and rotations (an
/// axis whose loop has no stiffness keeps them).
pub const PD_TRANS: f64 = 0.05;
pub const PD_ROT: f64 = 0.01;
/// The solver settings the export writes: `solver.error_scale`,
/// `solver.iterations` (the controller's defaults) and
/// `solver.forward_dynamics.link_mass` (its default) \[kg\].
pub const ERROR_SCALE: f64 = 1.0;
pub const ITERATIONS: u32 = 1;
pub const LINK_MASS: f64 = 0.1;

#[derive(Serialize)]
struct Params {
    end_effector_link: String,
    robot_base_link: String,
    ft_sensor_ref_link: String,
    compliance_ref_link: String,
    /// `target_wrench` in `end_effector_link` (the controller's default,
    /// written: the sequence's `wrench_reference` is in that frame).
    hand_frame_control: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    joints: Option<Vec<String>>,
    stiffness: Axes6,
    pd_gains: Gains6,
    solver: Solver,
}

#[derive(Serialize)]
struct Solver {
    error_scale: f64,
    iterations: u32,
    forward_dynamics: ForwardDynamics,
}

#[derive(Serialize)]
struct ForwardDynamics {
    link_mass: f64,
}

/// The derived `pd_gains.*.p` of a phase (see the module doc).
pub(super) fn gains(ph: &plan::PhasePlan) -> [f64; 6] {
    let k = stiffness(ph);
    let m = crate::sim::target::FZI_TIP_MASS + LINK_MASS;
    std::array::from_fn(|i| {
        let (mass, contact_k) = if i < 3 {
            (m, ph.contact_axes[i].k_hi)
        } else {
            (crate::sim::target::FZI_TIP_INERTIA, 0.0)
        };
        let loop_k = k[i] + contact_k;
        if loop_k <= 0.0 {
            return if i < 3 { PD_TRANS } else { PD_ROT };
        }
        if ph.free && k[i] > 0.0 {
            // an approach: fast in free space, damped where it meets the part
            return plan::clean(super::derive::compliance_p_free(
                k[i],
                contact_k,
                ERROR_SCALE,
                mass,
            ));
        }
        plan::clean(super::derive::compliance_p(loop_k, ERROR_SCALE, mass))
    })
}

#[derive(Serialize)]
pub(super) struct Axes6 {
    pub(super) trans_x: f64,
    pub(super) trans_y: f64,
    pub(super) trans_z: f64,
    pub(super) rot_x: f64,
    pub(super) rot_y: f64,
    pub(super) rot_z: f64,
}

impl Axes6 {
    fn of(v: [f64; 6]) -> Axes6 {
        Axes6 {
            trans_x: v[0],
            trans_y: v[1],
            trans_z: v[2],
            rot_x: v[3],
            rot_y: v[4],
            rot_z: v[5],
        }
    }
}

#[derive(Serialize)]
struct P {
    p: f64,
}

#[derive(Serialize)]
struct Gains6 {
    trans_x: P,
    trans_y: P,
    trans_z: P,
    rot_x: P,
    rot_y: P,
    rot_z: P,
}

/// A phase's stiffness per axis (see the module doc).
pub(super) fn stiffness(ph: &plan::PhasePlan) -> [f64; 6] {
    match &ph.law {
        Law::Impedance { stiffness, .. } => *stiffness,
        Law::Hybrid { omega, .. } | Law::Admittance { omega, .. } => std::array::from_fn(|i| {
            if ph.compliant[i] {
                0.0
            } else {
                ph.mass[i] * omega * omega
            }
        }),
    }
}

pub(super) fn write(plan: &Plan, art: &CompiledTask, diags: &mut Vec<Diagnostic>) -> Vec<Output> {
    ros2::check_frames(plan, "cartesian-controllers", diags);
    ros2::check_laws(plan, "cartesian-controllers", diags);
    let (base, tip, joints) = ros2::links(art);
    let stem = ident(&plan.task);
    let mut files = Vec::new();
    for ph in &plan.phases {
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
                .primary("the compliance controller takes a stiffness per axis")
                .help("the antisymmetric K_A against the stall (section 7.2.2.1) is not exported"),
            );
        }
        let params = Params {
            end_effector_link: tip.clone(),
            robot_base_link: base.clone(),
            ft_sensor_ref_link: tip.clone(),
            compliance_ref_link: sequence::control_frame(ph, &tip),
            hand_frame_control: true,
            joints: joints.clone(),
            stiffness: Axes6::of(stiffness(ph)),
            pd_gains: {
                let p = gains(ph);
                Gains6 {
                    trans_x: P { p: p[0] },
                    trans_y: P { p: p[1] },
                    trans_z: P { p: p[2] },
                    rot_x: P { p: p[3] },
                    rot_y: P { p: p[4] },
                    rot_z: P { p: p[5] },
                }
            },
            solver: Solver {
                error_scale: ERROR_SCALE,
                iterations: ITERATIONS,
                forward_dynamics: ForwardDynamics {
                    link_mass: LINK_MASS,
                },
            },
        };
        let mut text = format!(
            "# Generated by taskframe from {} (task `{}`, phase `{}`).\n# cartesian_compliance_controller parameters; the phase's wrench (what the robot applies,\n# N and N*m in its control frame) is {}: publish the sequence's wrench_reference\n# ({stem}_sequence.yaml, in end_effector_link) on target_wrench.\n# pd_gains.p are derived: {how} (k up to {} N/m);{then}check them with `taskframe run TASK --as cartesian-controllers`.\n",
            super::plan::comment(&plan.source),
            plan.task,
            ph.name,
            list(&ph.wrench),
            crate::model::text::fmt_num(ph.contact_axes.iter().map(|c| c.k_hi).fold(0.0, f64::max)),
            how = if ph.free {
                "critically damped on the spring in free space, capped where meeting\n# the part would leave the step less than 0.5 damped"
            } else {
                "the solver's step critically damped at the stiffest loop the axis\n# meets"
            },
            then = if ph.free { "\n# " } else { " " },
        );
        if joints.is_none() {
            text.push_str("# The task's plant is not a robot description: add `joints` and your robot's links\n# (base_link and tool0 are ROS-Industrial's names).\n");
        }
        files.push(sequence::parameter_file(
            "cartesian_compliance_controller",
            params,
            text,
            format!("{stem}_{}.yaml", ident(&ph.name)),
            diags,
        ));
    }
    let seq = sequence::sequence_file(
        (plan, art),
        "cartesian-controllers",
        (&base, &tip),
        &files,
        &|k| {
            let ph = &plan.phases[k];
            ph.compliant
                .contains(&true)
                .then(|| sequence::in_tip_frame(plan, ph))
        },
        "the phase sequence; publish each phase's\n# `wrench_reference` on target_wrench (in end_effector_link) and move target_frame at its\n# `twist` (or along its `path`).",
        diags,
    );
    files.push(seq);
    files
}
