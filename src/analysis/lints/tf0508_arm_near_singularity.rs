//! TF0508 arm-near-singularity: the two-link arm's planned configurations
//! come near its singularity, the stretched or folded elbow, where J loses
//! rank: the manipulability |det J|/(l₁l₂) = |sin q₂| falls below
//! [`MANIPULABILITY`] (q₂ within 5.7° of 0 or 180°). There motion along the
//! arm cannot be commanded, (7-34)'s J⁻¹ grows without bound, and impedance
//! control stalls (section 7.2.2.1, Fig. 7-4). Checked at the declared start
//! (for the first phase) and along each phase's planned motion (the sweep of
//! TF0507). An impedance phase with an antisymmetric K_A, the chapter's cure
//! for the stall, is not warned.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::kernel::two_link;
use crate::model::text::fmt_num;
use crate::rules;

/// The least relative manipulability |sin q₂| a plan may reach.
pub(crate) const MANIPULABILITY: f64 = 0.1;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    urdf(cx, out);
    let Some((plant, tool, arm)) = super::two_link_arm(r) else {
        return;
    };
    for (i, p) in r.phases.iter().enumerate() {
        if p.controller.is_impedance() && p.gains.antisymmetric.is_some() {
            continue;
        }
        let Some(frame) = r.frame_of(p) else {
            continue;
        };
        let mut planned: Vec<(f64, [f64; 2])> = Vec::new();
        if i == 0 {
            planned.push((0.0, arm.start_angles));
        }
        if let Some(until) = super::tf0507_arm_out_of_reach::must_end_by(p) {
            planned.extend(two_link::planned(
                arm,
                tool.start,
                &frame.rotation,
                &p.rows.motion,
                &p.rows.paths,
                until,
            ));
        }
        let Some((t, q)) = planned
            .into_iter()
            .find(|(_, q)| q[1].sin().abs() < MANIPULABILITY)
        else {
            continue;
        };
        let moving = super::moving_row(p);
        let (what, cure) = if p.controller.is_impedance() {
            (
                "impedance control stalls there (Fig. 7-4)",
                "keep the elbow bent, or add `antisymmetric` K_A to the gains (section 7.2.2.1)",
            )
        } else {
            (
                "motion along the arm cannot be commanded there and (7-34)'s J⁻¹ grows without bound",
                "keep the elbow bent along the plan (|q₂| ≥ 5.7° from 0° and 180°)",
            )
        };
        out.push(
            Diagnostic::new(
                rules::ARM_NEAR_SINGULARITY,
                moving,
                format!(
                    "phase `{}` plans the arm near its singularity: at t = {} s the elbow is at q₂ = {}°, manipulability |sin q₂| = {} below {}; {what}",
                    p.ast.name.name,
                    fmt_num(t),
                    fmt_num(q[1].to_degrees()),
                    fmt_num(q[1].sin().abs()),
                    fmt_num(MANIPULABILITY)
                ),
            )
            .label(plant.span, format!(
                "q = ({}°, {}°) there",
                fmt_num(q[0].to_degrees()),
                fmt_num(q[1].to_degrees())
            ))
            .help(cure),
        );
    }
}

/// The least dexterity ([`crate::kernel::serial::dexterity`]) a URDF arm's
/// plan may reach: about 5° from the UR5e's elbow or wrist singularity,
/// where it is 0.1 in a typical working pose.
pub(crate) const DEXTERITY: f64 = 0.01;

/// A URDF arm of 6 or more joints: its Jacobian (linear rows over the arm's
/// reach) nearly loses rank at the start or along a phase's planned path
/// (TF0507's inverse kinematics).
fn urdf(cx: &Cx, out: &mut Vec<Diagnostic>) {
    use crate::kernel::serial;
    let r = cx.task;
    let Some((plant, tool, arm)) = super::urdf_arm(r) else {
        return;
    };
    for (i, p) in r.phases.iter().enumerate() {
        if r.frame_of(p).is_none() {
            continue;
        }
        let mut planned: Vec<(f64, Vec<f64>)> = Vec::new();
        if i == 0 {
            planned.push((0.0, arm.start.clone()));
        }
        if let Some(Ok(path)) = super::urdf_plan(r, p, arm, tool) {
            planned.extend(path);
        }
        let Some((t, q, d)) = planned.into_iter().find_map(|(t, q)| {
            serial::dexterity(arm, &q)
                .filter(|d| *d < DEXTERITY)
                .map(|d| (t, q, d))
        }) else {
            continue;
        };
        let what = if p.controller.is_impedance() {
            "the impedance law's Jᵀ cannot push along the lost direction there and stalls (Fig. 7-4)"
        } else {
            "the lost direction cannot be commanded there and (7-34)'s Λ̂ grows without bound"
        };
        out.push(
            Diagnostic::new(
                rules::ARM_NEAR_SINGULARITY,
                super::moving_row(p),
                format!(
                    "phase `{}` plans the arm near a singularity: at t = {} s its dexterity σ_min/σ_max of J is {}, below {}; {what}",
                    p.ast.name.name,
                    fmt_num(t),
                    fmt_num(d),
                    fmt_num(DEXTERITY)
                ),
            )
            .label(plant.span, format!("q = {} there", super::degrees(&q)))
            .help("keep the elbow bent and the wrist's axes apart along the plan, or move the task to where the arm is dexterous"),
        );
    }
}
