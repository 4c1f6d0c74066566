//! The example tasks in `tasks/`: each lints without a diagnostic (but the
//! stall demonstration's TF0508 warning, by design) and compiles; the compiled
//! artifacts are snapshots, and the matrices are checked against the algebra
//! of sections 7.3.2–7.3.3.

mod support;

use nalgebra::Matrix6;
use support::{artifact as compiled_at, example as compiled};
use taskframe::model::artifact::{AxesRule, CompiledTask, M6, PlantSpec};

fn m(a: &M6) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| a[i][j])
}

const EXAMPLES: [&str; 12] = [
    "force_1dof",
    "impedance_wall",
    "two_link_surface",
    "two_link_stall",
    "peg_insertion",
    "screw_driving",
    "blackboard",
    "crank",
    "surface_following",
    "peg_jamming",
    "drawer_opening",
    "door_opening",
];

#[test]
fn artifacts_are_snapshots() {
    for name in EXAMPLES {
        let c = compiled(name);
        assert_eq!(c.schema, "taskframe/compiled/3");
        insta::assert_json_snapshot!(name, c);
    }
}

#[test]
fn every_phase_has_reciprocal_idempotent_projections() {
    for name in EXAMPLES {
        for p in compiled(name).phases {
            let (r, ri, t, f) = (m(&p.R), m(&p.R_inv), m(&p.sigma_traject), m(&p.sigma_force));
            assert!(
                (r * ri - Matrix6::identity()).norm() < 1e-9,
                "{name}/{}: R R⁻¹ = I",
                p.name
            );
            assert!(
                (t * t - t).norm() < 1e-9,
                "{name}/{}: Σ_traject idempotent",
                p.name
            );
            assert!(
                (f * f - f).norm() < 1e-9,
                "{name}/{}: Σ_force idempotent",
                p.name
            );
            assert!(
                (f.transpose() * t).norm() < 1e-9,
                "{name}/{}: reciprocal",
                p.name
            );
            let rank = p.sigma.iter().map(|s| *s as f64).sum::<f64>();
            assert!(
                (t.trace() - rank).abs() < 1e-9,
                "{name}/{}: trace Σ_traject = Σσ",
                p.name
            );
        }
    }
}

#[test]
fn peg_insert_selects_motion_on_z_and_rz() {
    let c = compiled("peg_insertion");
    let insert = c.phases.iter().find(|p| p.name == "insert").unwrap();
    assert_eq!(insert.sigma, [0, 0, 1, 0, 0, 1]);
    let approach = c.phases.iter().find(|p| p.name == "approach").unwrap();
    assert_eq!(approach.sigma, [1; 6]);
    // a rotation frame: R⁻¹ = Rᵀ and Σ_force = I − Σ_traject (Example 7-2)
    let r = m(&insert.R);
    assert!((r.transpose() - m(&insert.R_inv)).norm() < 1e-12);
    assert!(
        (m(&insert.sigma_force) + m(&insert.sigma_traject) - Matrix6::identity()).norm() < 1e-12
    );
    // gains from 30 Hz, ζ = 1: K_P = (2π·30)², K_D = 2·2π·30; force 20 Hz: α_P = (2π·20)²
    let w = 2.0 * std::f64::consts::PI * 30.0;
    assert!(
        (insert.gains.K_P[0][0] - w * w).abs() < 1e-9
            && (insert.gains.K_D[5][5] - 2.0 * w).abs() < 1e-9
    );
    assert_eq!(insert.gains.K_P[0][1], 0.0, "diagonal in task space");
    let l = 2.0 * std::f64::consts::PI * 20.0;
    assert!(
        (insert.gains.alpha_P - l * l).abs() < 1e-9
            && (insert.gains.alpha_D - 2.0 * l).abs() < 1e-9
    );
}

#[test]
fn screw_drive_has_a_coupled_non_orthogonal_frame() {
    let c = compiled("screw_driving");
    let drive = c.phases.iter().find(|p| p.name == "drive").unwrap();
    assert_eq!(drive.sigma, [0, 0, 0, 0, 0, 1]);
    let (r, ri) = (m(&drive.R), m(&drive.R_inv));
    let p = 0.5e-3 / (2.0 * std::f64::consts::PI); // 0.5 mm/rev in m/rad
    // R's z row is the thread: vz − p·wz
    assert!((r[(2, 2)] - 1.0).abs() < 1e-12 && (r[(2, 5)] + p).abs() < 1e-15);
    assert!((ri - r.transpose()).norm() > p / 2.0, "R⁻¹ ≠ Rᵀ");
    // Σ_traject maps any twist onto the helix (0, 0, p, 0, 0, 1)
    let helix = nalgebra::Vector6::new(0.0, 0.0, p, 0.0, 0.0, 1.0);
    assert!((m(&drive.sigma_traject) * helix - helix).norm() < 1e-12);
    // the force projection does no work on the helix
    assert!((m(&drive.sigma_force).transpose() * helix).norm() < 1e-12);
    // the nominal axial force is the range's preferred value, the torque its thread reaction
    assert!((drive.setpoint_wrench[2] - 12.0).abs() < 1e-9);
    assert!((drive.setpoint_wrench[5] + p * 12.0).abs() < 1e-12);
}

#[test]
fn blackboard_stroke_and_surface_frame() {
    let c = compiled("blackboard");
    let write = c.phases.iter().find(|p| p.name == "write").unwrap();
    assert_eq!(write.sigma, [1, 1, 0, 1, 1, 1]);
    let len = write.paths[0].length;
    let expected = 0.040 + 0.030 + std::f64::consts::PI * 0.020;
    assert!((len - expected).abs() < 1e-12, "{len}");
    // surface following: the frame turns with the tangent (Example 7-1)
    let s = compiled("surface_following");
    let f = &s.frames[0];
    // at s = 0, x' = 1 and y' = 5 mm · 2π / 100 mm
    let d = 5.0 * 2.0 * std::f64::consts::PI / 100.0;
    let n = (1.0 + d * d).sqrt();
    let x_axis = f.rotation[0];
    assert!(
        (x_axis[0] - 1.0 / n).abs() < 1e-12 && (x_axis[2] - d / n).abs() < 1e-12,
        "{x_axis:?}"
    );
    let z_axis = f.rotation[2];
    assert!(
        (z_axis[0] + d / n).abs() < 1e-12 && (z_axis[2] - 1.0 / n).abs() < 1e-12,
        "{z_axis:?}"
    );
    assert!(matches!(f.axes_rule, AxesRule::Surface { .. }));
    // crank: the frame rides the handle
    let k = compiled("crank");
    assert!(matches!(k.frames[0].axes_rule, AxesRule::Revolute { .. }));
    assert_eq!(k.frames[0].origin, [0.6, 0.0, 0.2]);
}

#[test]
fn artifacts_round_trip_through_json() {
    for name in EXAMPLES
        .iter()
        .copied()
        .chain(["../tests/fixtures/ok/plane_press"])
    {
        let mut c = compiled_at(&format!("tasks/{name}.task"));
        if name.ends_with("plane_press") {
            // a plant without torque limit: unlimited survives as null
            c.plant.limits.torque = None;
        }
        let json = serde_json::to_string(&c).unwrap();
        let back: CompiledTask = serde_json::from_str(&json).unwrap();
        assert_eq!(serde_json::to_string(&back).unwrap(), json, "{name}");
        assert_eq!(
            back.plant.limits.torque().is_infinite(),
            c.plant.limits.torque().is_infinite()
        );
    }
}

#[test]
fn impedance_and_sliding_gains_follow_their_definitions() {
    let c = compiled_at("tests/fixtures/ok/impedance_and_sliding.task");
    let imp = c.phases[0]
        .gains
        .impedance
        .as_ref()
        .expect("impedance gains");
    // (7-5): K_P as declared on translations, ω²Î on rotations (ω = 2π·5 Hz, Î = model inertia)
    let w = 2.0 * std::f64::consts::PI * 5.0;
    assert_eq!((imp.K_P[0][0], imp.K_P[2][2]), (400.0, 200.0));
    assert!(
        (imp.K_P[3][3] - w * w * 0.024).abs() < 1e-12
            && (imp.K_P[5][5] - w * w * 0.012).abs() < 1e-12
    );
    // critically damped against the estimate: K_D = 2√(K_P m̂), m̂ = 2.4 kg
    assert!((imp.K_D[0][0] - 2.0 * (400.0f64 * 2.4).sqrt()).abs() < 1e-12);
    assert!((imp.K_D[4][4] - 2.0 * (w * w * 0.024 * 0.024).sqrt()).abs() < 1e-12);
    // K_A is antisymmetric (section 7.2.2.1)
    let ka = imp.K_A.expect("K_A");
    assert_eq!((ka[0][1], ka[1][0]), (50.0, -50.0));
    assert!((0..6).all(|i| (0..6).all(|j| ka[i][j] == -ka[j][i])));
    let sl = c.phases[1]
        .gains
        .sliding
        .as_ref()
        .expect("sliding parameters");
    assert!((sl.lambda - 2.0 * std::f64::consts::PI * 40.0).abs() < 1e-12);
    assert_eq!(
        (sl.boundary_layer, sl.disturbance, sl.eta),
        (Some(0.5), 1.0, 0.2)
    );
    // the ramp's nominal value is its end
    assert_eq!(c.phases[1].setpoint_wrench[2], 10.0);
}

#[test]
fn two_link_joint_torques_are_not_an_end_effector_limit() {
    let c = compiled_at("tasks/two_link_surface.task");
    let PlantSpec::TwoLink(arm) = &c.plant.spec else {
        panic!("a two-link plant")
    };
    assert_eq!(arm.joint_torque_limits, [30.0, 20.0]);
    assert!(c.plant.limits.torque().is_infinite());
    // link masses 2 + 1.5 kg, estimates 2.2 + 1.4 kg
    let mass = c.plant.mass();
    assert_eq!((mass.value, mass.estimate), (3.5, 3.6));
    assert_eq!(c.phases[1].sigma, [1, 0, 1, 1, 1, 1]);
}
