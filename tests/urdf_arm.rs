//! `plant urdf` (issue 12) against references outside the crate: the UR5e's
//! effective mass and gravity torques as Pinocchio 4.1 computes them on
//! robots/ur5e.urdf (numbers recorded from
//! `tests/reference/pinocchio_reference.py`'s model, quoted where used), the
//! chapter's closed forms for the force loop ((7-18) and the sampled model
//! of (7-13), (7-14), (7-19)), and the arm's negative controls: a wrench the
//! pose cannot exert (TF0504 naming the joint), a start that does not put
//! the tip at the tool, a plan out of reach or through a singularity, a
//! joint past its velocity limit (a protective stop).

mod support;

use nalgebra::Vector2;
use std::f64::consts::PI;
use support::run;
use taskframe::driver::{self, Prepared};
use taskframe::kernel::force_loop as sampled;
use taskframe::model::outcome::{Ending, FailedBy, Outcome};
use taskframe::source::SourceFile;

/// The UR5e's tool0 at q = (0, −60°, 100°, −130°, −90°, 0), pointing down
/// (Pinocchio: `framesForwardKinematics`), \[m\].
const TIP: [f64; 3] = [-0.61264263, -0.1333, 0.1788595];
/// Pinocchio's 1/(e_zᵀ J H⁻¹ Jᵀ e_z) there, J the LOCAL_WORLD_ALIGNED frame
/// Jacobian of tool0 and H from `crba` \[kg\].
const M_EFF_Z: f64 = 2.4249042942441186;
/// Pinocchio's `computeGeneralizedGravity` there, g = 9.81 m/s² down [N·m].
const GRAVITY: [f64; 6] = [0.0, -36.6089584, -15.9503246, -1.8251142, 0.0, 0.0];

fn prepare(text: String) -> Prepared {
    let file = SourceFile::new("ur5e.task", text);
    driver::prepare(&file, None, &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn codes(p: &Prepared) -> Vec<&'static str> {
    p.diagnostics.iter().map(|d| d.code.0).collect()
}

/// A UR5e pressing `fd` N on a table under its tool (the table's top at the
/// tip: contact at zero force), force loop at `bw` Hz, `extra` props in the
/// plant, under gravity when `gravity`.
fn press(fd: f64, k: f64, bw: f64, extra: &str, gravity: bool) -> String {
    let [x, y, z] = TIP;
    let world = if gravity {
        "world { gravity [0, 0, -9.81] m/s^2 }"
    } else {
        ""
    };
    format!(
        "task press {{
  {world}
  plant urdf {{
    file \"robots/ur5e.urdf\"; base base_link; tip tool0
    start [0, -60, 100, -130, -90, 0] deg
    {extra}
  }}
  control {{ rate 1 kHz }}
  environment table: wall {{ position [{x}, {y}, {z}] m; normal [0, 0, 1]; stiffness {k} N/m }}
  tool hand {{ start [{x}, {y}, {z}] m }}
  frame f {{ origin hand.tip; z along table.normal; x along [1, 0, 0] }}
  phase press {{
    natural    {{ vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }}
    artificial {{ vx = 0; vy = 0; w = 0; fz = {fd} N }}
    gains {{ bandwidth 8 Hz; force_bandwidth {bw} Hz }}
    until t > 1 s -> done
    timeout 2 s -> fail
  }}
  expect {{
    reach done within 2 s
    no contact_loss during press
  }}
}}
"
    )
}

/// The UR5e holds 10 N on the table as (7-18) says, with the effective mass
/// Pinocchio gives the tip along z: the force follows the sampled model of
/// (7-13), (7-14), (7-19) to 1 % of F_d and the closed form
/// F_d(1 − (1 + λt)e^{−λt}) to O(λT + ωT); the other axes hold still.
#[test]
fn the_ur5e_holds_10_n_as_7_18_says() {
    let (k, rate, bw, fd) = (2e4, 1000.0, 10.0, 10.0);
    let lam = 2.0 * PI * bw;
    let p = prepare(press(fd, k, bw, "", true));
    assert!(p.diagnostics.is_empty(), "{:?}", p.diagnostics);
    let (trace, v) = run(&p.artifact, 0);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let a = sampled::force_loop_matrix(M_EFF_Z, M_EFF_Z, k, k, lam * lam, 2.0 * lam, 1.0 / rate);
    let mut state = Vector2::new(-fd / k, 0.0);
    let (mut worst_model, mut worst_closed): (f64, f64) = (0.0, 0.0);
    for s in trace.samples.iter().take(400) {
        let f = s.wrench_true[2];
        worst_model = worst_model.max((f - (fd + k * state[0])).abs());
        let closed = fd * (1.0 - (1.0 + lam * s.t) * (-lam * s.t).exp());
        worst_closed = worst_closed.max((f - closed).abs());
        state = a * state;
    }
    assert!(
        worst_model < 0.01 * fd,
        "sampled model off by {worst_model} N"
    );
    let omega_t = (k / M_EFF_Z).sqrt() / rate;
    assert!(
        worst_closed < fd * (lam / rate + omega_t),
        "(7-18) off by {worst_closed} N"
    );
    let last = trace.samples.last().unwrap();
    assert!((last.wrench_true[2] - fd).abs() < 0.01 * fd);
    for k in [0, 1] {
        assert!(
            (last.position[k] - TIP[k]).abs() < 1e-4,
            "{k}: {:?}",
            last.position
        );
    }
    // at rest the joints hold gravity and the press: τ = g(q) − Jᵀ F, the
    // shoulder's and elbow's gravity torques Pinocchio's to 0.5 %
    assert_eq!(trace.arm_joints, 6);
    let tau: Vec<f64> = (0..6).map(|j| last.arm[j][2]).collect();
    let arm = match &p.artifact.plant.spec {
        taskframe::model::spec::PlantSpec::Urdf(u) => u.chain.clone(),
        _ => unreachable!(),
    };
    let q: Vec<f64> = (0..6).map(|j| last.arm[j][0]).collect();
    let j = arm.jacobian(&q);
    for i in 1..3 {
        let press = -j[(2, i)] * fd;
        assert!(
            (tau[i] - (GRAVITY[i] + press)).abs() < 5e-3 * GRAVITY[i].abs(),
            "joint {i}: τ = {} vs g + press = {}",
            tau[i],
            GRAVITY[i] + press
        );
    }
}

/// Holding F = 350 N down on a table in front of the arm takes joint i
/// τᵢ = gᵢ − J_{z,i} F: the shoulder lift 177.8 N·m (J_{z,1} = −0.6126 m),
/// past its 150 N·m, and wrist 1 33.1 N·m (J_{z,3} = −0.0997 m), past its
/// 28 N·m (Pinocchio's J and g). The bias QP is infeasible; TF0504 names a
/// saturating joint, and the fix is the largest force every joint holds,
/// wrist 1's (28 − g₃)/0.0997 = 299.1 N. Simulated, wrist 1 saturates at its
/// limit and gives way.
#[test]
fn a_force_the_pose_cannot_exert_names_the_saturating_joint() {
    let text = press(350.0, 2e4, 10.0, "limits { force 500 N }", true)
        .replace("no contact_loss during press", "final fz > 345 N");
    let p = prepare(text);
    assert_eq!(codes(&p), ["TF0504"], "{:?}", p.diagnostics);
    let d = &p.diagnostics[0];
    assert!(
        d.labels.iter().any(|l| l
            .text
            .contains("joint `shoulder_lift_joint`'s torque limit is 150 N·m")),
        "{d:?}"
    );
    let help = d.help.as_deref().unwrap_or("");
    let wrist = (28.0 - GRAVITY[3]) / 0.0997;
    assert!((wrist - 299.1).abs() < 0.1);
    assert!(help.contains("command `fz` = 299.1 N"), "{help}");
    // the simulated wrist 1 saturates at its 28 N·m: the press stops there
    let (trace, v) = run(&p.artifact, 0);
    assert_eq!(v.outcome, Outcome::Fail, "{v:?}");
    let last = trace.samples.last().unwrap();
    assert!((last.arm[3][2] - 28.0).abs() < 1e-9, "{:?}", last.arm[3]);
    // saturated, wrist 1 gives way: it turns (the table's point contact
    // cannot hold a torque) and the press never builds to 345 N
    assert!(last.arm[3][1].abs() > 0.1, "{:?}", last.arm[3]);
    assert!(trace.samples.iter().all(|s| s.wrench_true[2] < 345.0));
}

/// Start angles that do not put the tip at the tool are a lint error
/// (TF0507) before they are a refusal of the simulator: q₃ = 95° puts tool0
/// at (−0.6418, −0.1333, 0.2151) m, 46.48 mm from the tool (Pinocchio).
#[test]
fn a_start_away_from_the_tool_is_an_error() {
    let text = press(10.0, 2e4, 10.0, "", false).replace(
        "start [0, -60, 100, -130, -90, 0] deg",
        "start [0, -60, 95, -130, -90, 0] deg",
    );
    let file = SourceFile::new("ur5e.task", text);
    let a = driver::lint(&file);
    let d: Vec<_> = a.diagnostics.iter().map(|d| d.code.0).collect();
    assert_eq!(d, ["TF0507"], "{:?}", a.diagnostics);
    assert!(
        a.diagnostics[0].message.contains(
            "put `tool0` at (-0.6418, -0.1333, 0.2151) m, 46.48 mm from where tool `hand` starts"
        ),
        "{}",
        a.diagnostics[0].message
    );
}

/// A plan that stretches the arm: a phase driving the tool 0.5 m further
/// out along −x leaves the workspace, and TF0507 errs at the first point no
/// configuration reaches.
#[test]
fn a_plan_out_of_reach_is_an_error() {
    let text = press(10.0, 2e4, 10.0, "", false)
        .replace(
            "natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }\n    artificial { vx = 0; vy = 0; w = 0; fz = 10 N }",
            "natural free\n    artificial { v = [-250, 0, 0] mm/s; w = 0 }",
        )
        .replace("until t > 1 s -> done", "until t >= 2 s -> done")
        .replace("timeout 2 s -> fail", "timeout 3 s -> fail");
    let a = driver::lint(&SourceFile::new("ur5e.task", text));
    let d: Vec<_> = a.diagnostics.iter().map(|d| d.code.0).collect();
    assert_eq!(d, ["TF0507"], "{:?}", a.diagnostics);
    assert!(a.diagnostics[0].message.contains("out of its reach"));
}

/// A plan through the shoulder's singularity: driving the tool 0.6 m along
/// +x takes the wrist centre over the base's axis, where (Pinocchio, the
/// tool's orientation held) the dexterity σ_min/σ_max of J, linear rows over
/// the 1.312 m reach, falls from 0.10 to 0.003 at x ≈ −13 mm: TF0508 warns on
/// the motion row.
#[test]
fn a_plan_through_the_shoulder_singularity_is_warned() {
    let text = press(10.0, 2e4, 10.0, "", false)
        .replace(
            "natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }\n    artificial { vx = 0; vy = 0; w = 0; fz = 10 N }",
            "natural free\n    artificial { v = [300, 0, 0] mm/s; w = 0 }",
        )
        .replace("until t > 1 s -> done", "until t >= 2 s -> done")
        .replace("timeout 2 s -> fail", "timeout 3 s -> fail")
        .replace("no contact_loss during press", "final x > 0 mm");
    let a = driver::lint(&SourceFile::new("ur5e.task", text));
    let d: Vec<_> = a.diagnostics.iter().map(|d| d.code.0).collect();
    assert_eq!(d, ["TF0508"], "{:?}", a.diagnostics);
    let m = &a.diagnostics[0].message;
    assert!(m.contains("near a singularity"), "{m}");
}

/// A joint faster than the description's velocity limit stops the robot: a
/// UR5e's wrist joints are rated π rad/s; spinning the tool about its axis
/// at 4 rad/s ends the run as a protective stop naming the joint.
#[test]
fn a_joint_past_its_velocity_limit_is_a_protective_stop() {
    let text = press(10.0, 2e4, 10.0, "", false)
        .replace(
            "natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }\n    artificial { vx = 0; vy = 0; w = 0; fz = 10 N }",
            "natural free\n    artificial { v = [0, 0, 5] mm/s; wx = 0; wy = 0; wz = 4 rad/s }",
        )
        .replace("no contact_loss during press", "final z > 0 mm");
    let p = prepare(text);
    let (trace, v) = run(&p.artifact, 0);
    assert_eq!(v.outcome, Outcome::Fail, "{v:?}");
    match &trace.ending {
        Ending::Failed { reason, by } => {
            assert_eq!(*by, FailedBy::ProtectiveStop);
            assert!(
                reason.contains("wrist_3_joint") && reason.contains("velocity limit 3.142"),
                "{reason}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// ur5e_peg.task's comment: with the arm 1 % heavier than its description
/// the peg still goes in; 2 % tilts the flange until the peg jams and the
/// abort fires (the torque rows' stiff-limit law has no torque feedback).
#[test]
fn the_pegs_sensitivity_to_the_gravity_model_is_as_documented() {
    let base = support::read("tasks/ur5e_peg.task");
    for (scale, outcome) in [(1.01, Outcome::Pass), (1.02, Outcome::Fail)] {
        let text = base.text.replace(
            "    model { mass_scale 1.0",
            &format!("    mass_scale {scale}\n    model {{ mass_scale 1.0"),
        );
        let p = driver::prepare(&SourceFile::new(&base.path, text), None, &[]).unwrap();
        let (trace, v) = run(&p.artifact, 0);
        assert_eq!(v.outcome, outcome, "{scale}: {:?}", trace.ending);
        if outcome == Outcome::Fail {
            assert!(
                matches!(
                    &trace.ending,
                    Ending::Failed {
                        by: FailedBy::Abort,
                        ..
                    }
                ),
                "{:?}",
                trace.ending
            );
        }
    }
}

/// (7-3) on the UR5e: an impedance phase's task stiffness K_P appears in the
/// artifact as K_q = Jᵀ K_P J at its configurations; checked against the
/// forward kinematics: for small joint displacements δq, δqᵀ K_q δq is
/// the spring energy 2·½ ΔxᵀK_PΔx of the tip displacement Δx (position and
/// rotation vector) the displacement causes, to first order.
#[test]
fn the_urdf_arms_impedance_is_given_as_joint_stiffness() {
    let text = press(10.0, 2e4, 10.0, "", false)
        .replace(
            "natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }\n    artificial { vx = 0; vy = 0; w = 0; fz = 10 N }\n    gains { bandwidth 8 Hz; force_bandwidth 10 Hz }",
            "controller impedance\n    natural free\n    artificial { vx = 0; vy = 0; vz = -2 mm/s; w = 0 }\n    gains { bandwidth 5 Hz; stiffness [400, 800, 1200] N/m }",
        )
        .replace("no contact_loss during press", "final fz > 0 N");
    let p = prepare(text);
    let imp = p.artifact.phases[0].gains.impedance.as_ref().unwrap();
    let first = &imp.joint_stiffness[0];
    assert_eq!(first.q.len(), 6);
    let arm = match &p.artifact.plant.spec {
        taskframe::model::spec::PlantSpec::Urdf(u) => u.chain.clone(),
        _ => unreachable!(),
    };
    let k_p = imp.K_P;
    let (r0, p0) = arm.tip(&first.q);
    for dir in [
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.3, -0.5, 0.8, 0.1, -0.2, 0.4],
        [0.0, 0.0, 0.0, 1.0, 1.0, 0.0],
    ] {
        let eps = 1e-6;
        let q: Vec<f64> = first.q.iter().zip(dir).map(|(a, d)| a + eps * d).collect();
        let (r1, p1) = arm.tip(&q);
        let dp = p1 - p0;
        let dr = nalgebra::Rotation3::from_matrix_unchecked(r1 * r0.transpose()).scaled_axis();
        // the frame is the world's here (z along the table's normal, x along x)
        let dx = [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z];
        let energy: f64 = (0..6)
            .map(|i| (0..6).map(|j| dx[i] * k_p[i][j] * dx[j]).sum::<f64>())
            .sum();
        let dq: Vec<f64> = dir.iter().map(|d| eps * d).collect();
        let joint: f64 = (0..6)
            .map(|i| (0..6).map(|j| dq[i] * first.K_q[i][j] * dq[j]).sum::<f64>())
            .sum();
        assert!(
            (energy - joint).abs() < 1e-4 * joint.abs().max(1e-18),
            "{energy} vs {joint}"
        );
    }
}
