//! The simulator against the chapter's closed forms: the force loop (7-18)
//! and its sampled model (the one TF0503 uses), the impedance equilibrium
//! (7-12), the ringing of an underestimated stiffness (section 7.3.1), and
//! determinism for a seed.

mod support;

use nalgebra::Vector2;
use std::f64::consts::PI;
use support::{artifact, artifact_of, failed, phase_samples, prepare, read, run};
use taskframe::kernel::force_loop as gains;
use taskframe::model::artifact::{CompiledTask, ControllerKind};
use taskframe::model::outcome::{Ending, FailedBy, Outcome};
use taskframe::sim::{self, Options, verdict};

/// Set the true contact stiffness of the first environment.
fn set_k(c: &mut CompiledTask, k: f64) {
    c.environments[0].contact.stiffness.value.value = k;
}

#[test]
fn the_force_loop_follows_7_18_and_its_sampled_model() {
    let c = artifact("tasks/force_1dof.task");
    let (trace, v) = run(&c, 0);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    // (7-18) with α_P = λ², α_D = 2λ, exact estimates: F̃ = F̃₀(1 + λt)e^{−λt}, F̃₀ = −10 N
    let lam = 2.0 * PI * 10.0;
    let (k, m, fd, period) = (1e4, 1.0, 10.0, 1e-3);
    let a = gains::force_loop_matrix(m, m, k, k, lam * lam, 2.0 * lam, period);
    // the sampled model on the deviation from equilibrium x* = F_d/k into the wall
    let mut state = Vector2::new(-fd / k, 0.0);
    let mut worst_model: f64 = 0.0;
    let mut worst_closed: f64 = 0.0;
    for s in trace.samples.iter().take(300) {
        let fz = s.wrench_true[2];
        let model = fd + k * state[0];
        worst_model = worst_model.max((fz - model).abs());
        let closed = fd * (1.0 - (1.0 + lam * s.t) * (-lam * s.t).exp());
        worst_closed = worst_closed.max((fz - closed).abs());
        state = a * state;
    }
    // the simulator integrates what TF0503 discretizes exactly: within 0.5 % of F_d
    assert!(worst_model < 0.05, "sampled model: {worst_model} N");
    // and the continuous (7-18) to O(λT) = 6 %
    assert!(worst_closed < 0.5, "closed form: {worst_closed} N");
}

#[test]
fn underestimating_the_stiffness_four_times_rings_with_the_predicted_overshoot() {
    // section 7.3.1: k_E = 4 k̂ doubles the bandwidth and halves the damping ratio:
    // ω_n = 2λ, ζ = ½, so the step overshoots by e^{−πζ/√(1−ζ²)} = 16.3 %
    let mut c = artifact("tasks/force_1dof.task");
    set_k(&mut c, 4e4);
    let (trace, _) = run(&c, 0);
    let peak = trace
        .samples
        .iter()
        .map(|s| s.wrench_true[2])
        .fold(f64::MIN, f64::max);
    let zeta: f64 = 0.5;
    let expected = 10.0 * (1.0 + (-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp());
    // sampling at 1 kHz (ω_n T = 0.126) lowers the peak: the exact sampled model of
    // TF0503 predicts it, the continuous formula to O(ω_n T)
    let lam = 2.0 * PI * 10.0;
    let a = gains::force_loop_matrix(1.0, 1.0, 4e4, 1e4, lam * lam, 2.0 * lam, 1e-3);
    let mut state = Vector2::new(-10.0 / 4e4, 0.0);
    let mut model_peak = f64::MIN;
    for _ in 0..300 {
        model_peak = model_peak.max(10.0 + 4e4 * state[0]);
        state = a * state;
    }
    assert!(
        (peak - model_peak).abs() < 0.05,
        "peak {peak} vs sampled model {model_peak}"
    );
    assert!(
        (peak - expected).abs() < 0.05 * expected,
        "peak {peak} vs continuous {expected}"
    );
    assert!(peak > 11.0, "it rings: {peak}");
}

#[test]
fn an_unstable_sampled_force_loop_diverges_or_fails() {
    // k_E = 4 k̂ at 200 Hz: the smallest force bandwidth at which the sampled model of
    // TF0503 is clearly unstable (spectral radius > 1.05: ×3e8 in 2 s) must not pass in
    // the simulator either
    let (k_hat, k, rate) = (1e4, 4e4, 200.0);
    let f = (1..200)
        .map(f64::from)
        .find(|f| {
            let lam = 2.0 * PI * f;
            gains::force_loop_radius(1.0, 1.0, k, k_hat, lam * lam, 2.0 * lam, 1.0 / rate) > 1.05
        })
        .expect("an unstable bandwidth");
    let mut c = artifact("tasks/force_1dof.task");
    c.control.rate_hz = rate;
    let lam = 2.0 * PI * f;
    c.phases[0].gains.alpha_P = lam * lam;
    c.phases[0].gains.alpha_D = 2.0 * lam;
    set_k(&mut c, k);
    // without the plant's force limit the loop is the linear one TF0503 models
    // (saturation at 100 N would turn the growth into a slower, nonlinear one)
    c.plant.limits.force = None;
    let (trace, v) = run(&c, 0);
    assert_ne!(v.outcome, Outcome::Pass, "{f} Hz: {v:?}");
    // the growing oscillation loses contact, diverges, or rings out of bounds
    let lost = trace.samples.iter().skip(5).any(|s| !s.contact);
    let peak = trace
        .samples
        .iter()
        .map(|s| s.wrench_true[2])
        .fold(0.0, f64::max);
    assert!(
        lost || matches!(trace.ending, Ending::Diverged { .. }) || peak > 20.0,
        "{f} Hz: peak {peak} N"
    );
    // at a third of that bandwidth the loop is well damped and keeps contact
    let lam = 2.0 * PI * (f / 3.0);
    c.phases[0].gains.alpha_P = lam * lam;
    c.phases[0].gains.alpha_D = 2.0 * lam;
    let (trace, _) = run(&c, 0);
    assert!(
        trace.samples.iter().skip(5).all(|s| s.contact),
        "{} Hz",
        f / 3.0
    );
    assert_eq!(trace.ending, Ending::Done);
}

#[test]
fn impedance_control_settles_at_7_12() {
    let c = artifact("tasks/impedance_wall.task");
    let (trace, v) = run(&c, 0);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    // x = (K_P + K_E)⁻¹(K_P x_d + K_E x_E): x_d = −5 mm, x_E = 0, K_P = 400, K_E = 2e4
    let (kp, ke, xd) = (400.0, 2e4, -5e-3);
    let x = kp * xd / (kp + ke);
    let last = trace.samples.last().unwrap();
    assert!(
        (last.position[2] - x).abs() < 1e-3 * x.abs(),
        "{} vs {x}",
        last.position[2]
    );
    assert!((last.wrench_true[2] + ke * x).abs() < 1e-3 * (ke * x).abs());
}

#[test]
fn the_blackboard_writes_its_stroke_at_the_chosen_force() {
    let c = artifact("tasks/blackboard.task");
    let (trace, v) = run(&c, 7);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let names: Vec<&str> = v.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["approach", "write", "lift"]);
    // the stroke: 40 mm, 30 mm, then a half circle of 20 mm ending at (0, 30) mm
    let write = trace.phases.iter().position(|p| p == "write").unwrap();
    let last = trace
        .samples
        .iter()
        .rev()
        .find(|s| s.phase == write)
        .unwrap();
    let first = trace.samples.iter().find(|s| s.phase == write).unwrap();
    let dx = last.position[0] - first.position[0];
    let dy = last.position[1] - first.position[1];
    assert!(
        dx.abs() < 1e-3 && (dy - 0.03).abs() < 1e-3,
        "end of stroke ({dx}, {dy})"
    );
    // the drag the plant overcomes: μ·f_n = 0.3 × 5 N along the motion
    let drags: Vec<f64> = trace
        .samples
        .iter()
        .filter(|s| s.phase == write && s.t > first.t + 0.5 && s.t < first.t + 1.5)
        .map(|s| (s.wrench_true[0].powi(2) + s.wrench_true[1].powi(2)).sqrt())
        .collect();
    let mid = drags.iter().sum::<f64>() / drags.len() as f64;
    assert!((mid - 1.5).abs() < 0.1, "drag {mid}");
}

#[test]
fn runs_are_deterministic_for_a_seed() {
    let c = artifact("tasks/blackboard.task");
    let (a, _) = run(&c, 3);
    let (b, _) = run(&c, 3);
    let (d, _) = run(&c, 4);
    let key = |t: &sim::Trace| serde_json::to_string(&t.samples).unwrap();
    assert_eq!(key(&a), key(&b));
    assert_ne!(key(&a), key(&d));
}

#[test]
fn a_peg_that_does_not_fit_is_refused_not_faked() {
    let mut c = artifact("tasks/peg_insertion.task");
    c.tools[0].diameter = 0.011;
    let e = sim::run(&c, &Options::default()).unwrap_err();
    assert!(e.to_string().contains("does not fit"), "{e}");
}

#[test]
fn sliding_force_control_holds_the_force_despite_a_wrong_model() {
    // (7-37)–(7-41): k_E = 2 k̂ and m = 1.5 m̂, the corners of the declared bounds (β = 3);
    // the force error settles inside the boundary layer's precision
    let mut c = artifact("tasks/force_1dof.task");
    let p = &mut c.phases[0];
    p.controller = ControllerKind::Sliding;
    p.gains.params.boundary_layer = Some(0.2);
    p.gains.params.disturbance = 0.1;
    set_k(&mut c, 2e4);
    c.environments[0].contact.stiffness.value.ratio_bounds = [0.5, 2.0];
    set_mass(&mut c, 1.5, [2.0 / 3.0, 1.5]);
    let (trace, _) = run(&c, 0);
    assert_eq!(trace.ending, Ending::Done);
    let tail: Vec<f64> = trace
        .samples
        .iter()
        .filter(|s| s.t > 0.5)
        .map(|s| (s.wrench_true[2] - 10.0).abs())
        .collect();
    let worst = tail.iter().fold(0.0f64, |m, x| m.max(*x));
    assert!(worst < 0.2, "force error {worst} N");
    // the plain (7-19) law on the same wrong model rings (k = 2k̂ raises its bandwidth √2×)
    // but, being linear and stable here, also settles: the point of sliding is the guarantee
    assert!(trace.samples.iter().skip(5).all(|s| s.contact));
}

#[test]
fn the_online_bias_holds_the_minimum_bias_at_the_commanded_speed() {
    // a press whose range lets the QP pick the minimum bias, re-solved every 5 ticks with
    // the commanded twist (zero along the normal here): steady at the compiled value
    let rel = "tests/fixtures/ok/plane_press.task";
    let text = read(rel)
        .text
        .replace("fz = 5 N", "fz in [0.2 N, 20 N]")
        .replace(
            "gains { force_bandwidth 60 Hz }",
            "gains { force_bandwidth 60 Hz; disturbance 0.5 N; bias_every 5 }",
        );
    let p = prepare(&taskframe::source::SourceFile::new(rel, text), None, &[]);
    assert!(p.diagnostics.is_empty(), "{:?}", p.diagnostics);
    let c = p.artifact;
    // the compiled choice: the larger of the minimum bias and the range's 0.2 N
    let chosen = c.phases[1].bias.wrench[2];
    let mb = c.phases[1].bias.min_bias[0].value;
    assert!((chosen - mb.max(0.2)).abs() < 1e-9, "{chosen} vs {mb}");
    let mb = chosen;
    let (trace, v) = run(&c, 0);
    assert_eq!(trace.ending, Ending::Done, "{v:?}");
    for s in trace.samples.iter().filter(|s| s.phase == 1) {
        assert!(
            (s.setpoint_wrench[2] - mb).abs() < 1e-6,
            "{} vs {mb}",
            s.setpoint_wrench[2]
        );
    }
    let last = trace.samples.last().unwrap();
    assert!(
        (last.wrench_true[2] - mb).abs() < 0.05,
        "{}",
        last.wrench_true[2]
    );
}

#[test]
fn impedance_stalls_at_the_stretched_singularity_and_k_a_frees_it() {
    // Fig. 7-4: stretched along x, x_d pulled back along the arm: Jᵀ K_P x̃ = 0
    let c = artifact_of("tasks/two_link_stall.task", Some("two_link_stall"));
    let (trace, v) = run(&c, 0);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let last = trace.samples.last().unwrap();
    assert!((last.position[0] - 0.9).abs() < 1e-9 && last.position[1].abs() < 1e-9);
    // the reference did move 0.4 m: the error is what the arm cannot act on
    assert!((last.error[0] + 0.4).abs() < 1e-6, "{}", last.error[0]);
    let c = artifact_of("tasks/two_link_stall.task", Some("two_link_unstall"));
    let (trace, v) = run(&c, 0);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let last = trace.samples.last().unwrap();
    let dist = ((last.position[0] - 0.5).powi(2) + last.position[1].powi(2)).sqrt();
    assert!(dist < 0.02, "the tip ends {dist} m from x_d");
}

#[test]
fn the_two_link_arm_presses_and_slides_in_end_effector_space() {
    // (7-34) with the estimated masses; the force loop scaled by Λ̂ = (J Ĥ⁻¹ Jᵀ)⁻¹
    let c = artifact("tasks/two_link_surface.task");
    let (trace, v) = run(&c, 1);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let xs = phase_samples(&trace, "press");
    // slid 50 mm/s × 2 s along the wall (frame x is world −x)
    let moved = xs[0].position[0] - xs[xs.len() - 1].position[0];
    assert!((moved - 0.1).abs() < 0.005, "moved {moved} m");
    // pressing 5 N: the wall at y = 0.652 m is pushed in by 5 N / 2e4 N/m = 0.25 mm
    let y = xs[xs.len() - 1].position[1];
    assert!((y - (0.652 + 5.0 / 2e4)).abs() < 5e-5, "y = {y}");
}

#[test]
fn the_underestimated_stiffness_negative_control_fails_on_its_force_bound() {
    // compiled despite TF0504 (a predictive error): the run shows the failure
    let p = prepare(
        &read("tests/negative/force_loop_underestimated.task"),
        None,
        &[],
    );
    assert_eq!(
        p.diagnostics.iter().map(|d| d.code.0).collect::<Vec<_>>(),
        ["TF0504"]
    );
    let c = p.artifact;
    let (_, v) = run(&c, 0);
    assert_eq!(v.outcome, Outcome::Fail);
    let failed = failed(&v);
    assert_eq!(failed, ["max fz < 12 N"]);
    // ζ = ½ rings about 16 % over in continuous time; sampled at 200 Hz a little more
    let peak = v.expectations[1].measured.unwrap();
    assert!(peak > 12.0 && peak < 13.5, "{peak}");
}

#[test]
fn surface_following_tracks_the_curve_of_example_7_1() {
    let c = artifact("tasks/surface_following.task");
    let (trace, v) = run(&c, 2);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let xs = phase_samples(&trace, "follow");
    // after the first second: on the curve z = 100 mm + 5 mm·sin(2πs/100 mm), s = x − 400 mm,
    // pushed in along the normal by F/k = 10 N / 1e4 N/m = 1 mm
    for s in xs.iter().skip(1000).step_by(250) {
        let (x, z) = (s.position[0], s.position[2]);
        let u = x - 0.4;
        let k = 2.0 * PI / 0.1;
        let slope = 0.005 * k * (k * u).cos();
        let surface = 0.1 + 0.005 * (k * u).sin();
        // the vertical gap of a 1 mm normal penetration on a slope: 1 mm·√(1 + slope²)
        let gap = surface - z;
        let expected = 1e-3 * (1.0 + slope * slope).sqrt();
        assert!(
            (gap - expected).abs() < 1.5e-4,
            "x = {x}: gap {gap} vs {expected}"
        );
        // the commanded 20 mm/s along the tangent (frame x)
        assert!((s.twist[0] - 0.02).abs() < 1e-3, "{}", s.twist[0]);
        // the projections keep the loops apart: no contact force along the motion axes
        // (the surface has no friction), the force loop's 10 N along the normal
        assert!(
            s.wrench_true[0].abs() < 0.05 && s.wrench_true[1].abs() < 0.05,
            "{:?}",
            s.wrench_true
        );
        assert!(
            (s.wrench_true[2] - 10.0).abs() < 0.5,
            "{}",
            s.wrench_true[2]
        );
    }
}

#[test]
fn the_screw_is_driven_to_its_seat_along_the_thread() {
    let c = artifact("tasks/screw_driving.task");
    let (trace, v) = run(&c, 5);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    assert!(trace.events.is_empty(), "{:?}", trace.events);
    let xs = phase_samples(&trace, "drive");
    let (first, last) = (xs[0], xs[xs.len() - 1]);
    // 6 mm of thread at p·|wz| = 0.5 mm/rev × 2 rev/s = 1 mm/s: 6 s, then the seat
    let duration = last.t - first.t;
    assert!((duration - 6.0).abs() < 0.1, "{duration} s");
    // the bit ends 6 mm down plus its spring's compression 12 N / 1e4 N/m
    assert!(
        (last.position[2] - (-6e-3 - 1.2e-3)).abs() < 2e-4,
        "{}",
        last.position[2]
    );
    // mid-thread the bit feels the thread friction (0.05 N·m) and the 12 N axial bias
    let mid: Vec<&&sim::Sample> = xs
        .iter()
        .filter(|s| s.t > first.t + 2.0 && s.t < first.t + 4.0)
        .collect();
    let tz = mid.iter().map(|s| s.wrench_true[5]).sum::<f64>() / mid.len() as f64;
    let fz = mid.iter().map(|s| s.wrench_true[2]).sum::<f64>() / mid.len() as f64;
    assert!((tz - 0.05).abs() < 0.01, "tz {tz}");
    assert!((fz - 12.0).abs() < 0.2, "fz {fz}");
}

#[test]
fn without_axial_bias_the_bit_cams_out() {
    let p = prepare(&read("tests/negative/screw_no_bias.task"), None, &[]);
    assert_eq!(
        p.diagnostics.iter().map(|d| d.code.0).collect::<Vec<_>>(),
        ["TF0504"]
    );
    let c = p.artifact;
    let (trace, v) = run(&c, 0);
    assert_eq!(v.outcome, Outcome::Fail);
    assert!(
        matches!(&trace.ending, Ending::Failed { reason, by: FailedBy::Timeout } if reason.contains("timeout"))
    );
    assert_eq!(v.events.len(), 1, "{:?}", v.events);
    assert!(
        v.events[0].what.contains("cammed out"),
        "{}",
        v.events[0].what
    );
}

#[test]
fn the_crank_turns_once_with_the_predicted_radial_error_and_drag() {
    let c = artifact("tasks/crank.task");
    let (trace, v) = run(&c, 3);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    // one revolution: 6.3 s at 1 rad/s brings the handle back near (600, 0) mm
    let last = trace.samples.last().unwrap();
    let angle = last.position[1].atan2(last.position[0] - 0.5);
    assert!((angle - (6.3 - 2.0 * PI)).abs() < 0.02, "angle {angle}");
    // mid-turn: the (7-19) loop on fx = 0 carries the centripetal force from its error,
    // F_E = (k̂/(m̂ α_P))·m v²/r (x radial, outward), and the motion overcomes the joint
    // friction 0.1 N·m / 0.1 m = 1 N tangentially
    let lam = 2.0 * PI * 20.0;
    let expected = -(5e4 / (1.5 * lam * lam)) * 1.5 * 0.1f64.powi(2) / 0.1;
    let mid: Vec<&sim::Sample> = trace
        .samples
        .iter()
        .filter(|s| s.t > 1.0 && s.t < 5.0)
        .collect();
    let fx = mid.iter().map(|s| s.wrench_true[0]).sum::<f64>() / mid.len() as f64;
    let fy = mid.iter().map(|s| s.wrench_true[1]).sum::<f64>() / mid.len() as f64;
    assert!(
        (fx - expected).abs() < 0.15 * expected.abs(),
        "fx {fx} vs {expected}"
    );
    assert!((fy + 1.0).abs() < 0.05, "fy {fy}");
}

#[test]
fn stiffness_estimates_order_the_rise_times_as_the_chapter_says() {
    // section 7.3.1: underestimating k_E raises the effective bandwidth (faster rise),
    // overestimating slows it; the true wall is 1e4 N/m
    let rise = |k_true: f64| {
        let mut c = artifact("tasks/force_1dof.task");
        set_k(&mut c, k_true);
        let (trace, _) = run(&c, 0);
        trace
            .samples
            .iter()
            .find(|s| s.wrench_true[2] >= 9.0)
            .map(|s| s.t)
            .unwrap()
    };
    // k̂ = 1e4: k = 4e4 means k̂ is a quarter (under), k = 2.5e3 means k̂ is 4× (over)
    let (under, exact, over) = (rise(4e4), rise(1e4), rise(2.5e3));
    assert!(under < exact && exact < over, "{under} {exact} {over}");
    // exact: F̃ = F̃₀(1 + λt)e^{−λt} reaches 90 % at λt = 3.890
    let lam = 2.0 * PI * 10.0;
    assert!(
        (exact - 3.890 / lam).abs() < 0.05 * 3.890 / lam,
        "{exact} vs {}",
        3.890 / lam
    );
}

#[test]
fn the_peg_finds_the_hole_from_its_misalignment() {
    let c = artifact("tasks/peg_insertion.task");
    let (trace, v) = run(&c, 11);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let last = trace.samples.last().unwrap();
    // the peg (behind its wrist) centred within the 0.05 mm radial clearance
    // and the part's deformation, 20 mm deep
    let p = last.tool_position;
    let off = (p[0].powi(2) + p[1].powi(2)).sqrt();
    assert!(off < 0.05e-3 + 1e-6, "off axis by {off}");
    assert!(p[2] <= -0.0199, "{}", p[2]);
    // rigid part: never deeper into it than 5 % of the clearance
    let deepest = trace
        .samples
        .iter()
        .filter(|s| s.tool_position[2] < -1.1e-3)
        .map(|s| {
            ((s.tool_position[0].powi(2) + s.tool_position[1].powi(2)).sqrt() - 0.05e-3).max(0.0)
        })
        .fold(0.0, f64::max);
    assert!(deepest < 0.05 * 0.05e-3, "{deepest}");
    // the chamfer did the centring: a lateral force while the tip crossed it
    let insert = trace.phases.iter().position(|p| p == "insert").unwrap();
    let on_chamfer = trace
        .samples
        .iter()
        .filter(|s| s.phase == insert && s.position[2] > -1e-3)
        .map(|s| s.wrench_true[0].abs())
        .fold(0.0, f64::max);
    assert!(on_chamfer > 0.5, "{on_chamfer}");
}

#[test]
fn under_pure_position_control_the_peg_exceeds_its_force_bound() {
    let c = artifact("tests/negative/peg_position_control.task");
    let (_, v) = run(&c, 11);
    assert_eq!(v.outcome, Outcome::Fail);
    let failed = failed(&v);
    assert_eq!(failed, ["max |fx| < 10 N during insert"], "{v:?}");
    // the support's stiffness sets the force: the wrist in series with the
    // servo, m̂ (2π·30 Hz)², times the misalignment less the clearance
    let servo = 1.0 * (2.0 * std::f64::consts::PI * 30.0).powi(2);
    let k = 1.0 / (1.0 / 24e3 + 1.0 / servo);
    let expected = k * (0.8e-3 - 0.05e-3);
    let measured = v.expectations[1].measured.unwrap();
    assert!(
        (measured - expected).abs() < 0.05 * expected,
        "{measured} vs {expected}"
    );
}

#[test]
fn the_declared_disturbance_acts_and_the_force_loop_rejects_it() {
    // (7-35): m ẍ = F + F_E + d, |d| ≤ D; under (7-19) F̃'' + α_D F̃' + α_P F̃ = −(k/m) d,
    // so d reaches the force amplified by k/(m α_P) (section 7.3.1: proportionally to k_E),
    // at most statically (critically damped: no resonance); the waves span ±D
    let mut c = artifact("tasks/force_1dof.task");
    let spread = |c: &CompiledTask| {
        let (trace, _) = run(c, 0);
        let tail: Vec<f64> = trace
            .samples
            .iter()
            .filter(|s| s.t > 0.5)
            .map(|s| s.wrench_true[2])
            .collect();
        let lo = tail.iter().fold(f64::MAX, |a, b| a.min(*b));
        let hi = tail.iter().fold(f64::MIN, |a, b| a.max(*b));
        (hi - lo, trace.samples.iter().skip(5).all(|s| s.contact))
    };
    let (quiet, _) = spread(&c);
    assert!(quiet < 1e-3, "no disturbance: {quiet} N");
    c.phases[0].gains.params.disturbance = 2.0;
    let (noisy, kept) = spread(&c);
    let gain = 1e4 / (1.0 * (2.0 * PI * 10.0f64).powi(2));
    assert!(
        noisy > 0.1 && noisy <= 2.0 * 2.0 * gain,
        "with D = 2 N: {noisy} N, bound {}",
        4.0 * gain
    );
    assert!(kept, "contact kept");
}

#[test]
fn dynamic_impedance_sliding_control_reaches_the_target_impedance() {
    // (7-44)–(7-47) with the target k_D x̃' + k_P x̃ = F_E (see `dynamic_impedance` on the
    // sign): it rests at (7-12), F_E = K_P K_E (x_E − x_d)/(K_P + K_E), here with the true
    // mass 36 % above the estimate
    let mut c = artifact("tasks/impedance_wall.task");
    c.phases[0].controller = ControllerKind::DynamicImpedance;
    let bounds = c.plant.mass().ratio_bounds;
    set_mass(&mut c, 1.5, bounds);
    let (trace, v) = run(&c, 0);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let (kp, ke, xd) = (400.0, 2e4, -5e-3);
    let f = -kp * ke * xd / (kp + ke);
    let last = trace.samples.last().unwrap();
    assert!(
        (last.wrench_true[2] - f).abs() < 5e-3 * f,
        "{} vs {f}",
        last.wrench_true[2]
    );
    assert!(
        trace.samples.iter().skip(800).all(|s| s.contact),
        "no bounce once in contact"
    );
}

/// impedance_wall under dynamic impedance on a part of stiffness `k_e`, with
/// the exact mass (so that the lint's bound is the plant) and, when given,
/// the impedance damping ratio `zeta`.
fn dynamic_wall(k_e: &str, zeta: Option<f64>) -> taskframe::driver::Prepared {
    let text = read("tasks/impedance_wall.task")
        .text
        .replace("controller impedance", "controller dynamic_impedance")
        .replace(
            "stiffness 2e4 N/m estimate 2e4 N/m within x2",
            &format!("stiffness {k_e} N/m"),
        )
        .replace("model { mass 1.1 kg within [2/3, 3/2] }", "");
    let text = match zeta {
        Some(z) => text.replace(
            "stiffness [400, 400, 400] N/m",
            &format!("stiffness [400, 400, 400] N/m; impedance_damping {z}"),
        ),
        None => text,
    };
    let file = taskframe::source::SourceFile::new("dynamic_wall.task", text);
    taskframe::driver::prepare(&file, None, &[]).unwrap()
}

#[test]
fn dynamic_impedance_rests_at_7_12_exactly_where_tf0503_says_its_sampled_loop_follows() {
    // K_P = 400 N/m, K_D = 2√(K_P m̂) = 40 N·s/m: the target's rate (K_P + k_E)/K_D
    // is 1.76 per tick at k_E = 7e4 N/m and 2.26 at 9e4; the sampled loop's
    // boundary lies between (TF0503's model, independent of the simulator)
    let rests = |k: f64, p: &taskframe::driver::Prepared| {
        let (trace, v) = run(&p.artifact, 0);
        let f = 400.0 * k * 5e-3 / (400.0 + k);
        let last = trace.samples.last().unwrap().wrench_true[2];
        let kept = trace.samples.iter().skip(800).all(|s| s.contact);
        (
            v.outcome == Outcome::Pass && (last - f).abs() < 5e-3 * f && kept,
            last,
        )
    };
    let ok = dynamic_wall("7e4", None);
    assert!(ok.diagnostics.is_empty(), "{:?}", ok.diagnostics);
    assert!(rests(7e4, &ok).0, "rests at (7-12) on 7e4 N/m");

    let bad = dynamic_wall("9e4", None);
    let codes: Vec<_> = bad.diagnostics.iter().map(|d| d.code.0).collect();
    assert_eq!(codes, ["TF0503"]);
    assert!(
        bad.diagnostics[0]
            .message
            .contains("cannot follow its target")
    );
    let (rested, last) = rests(9e4, &bad);
    assert!(!rested, "bounces on 9e4 N/m (final {last} N)");

    // the stiff part: 1e6 N/m bounces at K_D = 40; the help's k_D rests
    let stiff = dynamic_wall("1e6", None);
    let help = stiff.diagnostics[0].help.clone().unwrap();
    let kd: f64 = help
        .split("at least ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{help}"));
    assert!(!rests(1e6, &stiff).0);
    // K_D = 2ζ√(K_P m̂): the ratio that gives 2 % above the suggested k_D
    let zeta = 1.02 * kd / (2.0 * (400.0f64 * 1.0).sqrt());
    let fixed = dynamic_wall("1e6", Some(zeta));
    assert!(fixed.diagnostics.is_empty(), "{:?}", fixed.diagnostics);
    assert!(rests(1e6, &fixed).0, "rests with k_D = {kd}");
}

#[test]
fn a_streamed_run_keeps_nothing_and_writes_the_same_trace() {
    let c = artifact("tasks/blackboard.task");
    let opts = Options {
        seed: 1,
        ..Options::default()
    };
    let full = sim::run(&c, &opts).unwrap();
    let mut rows: Vec<u8> = Vec::new();
    let mut csv = sim::Csv::new(&c);
    csv.header(&mut rows).unwrap();
    let mut judge = verdict::Judge::new(&c.expectations);
    let mut n = 0;
    let streamed = sim::run_with(&c, &opts, &mut |s| {
        csv.row(&mut rows, s).unwrap();
        judge.push(s);
        n += 1;
    })
    .unwrap();
    assert!(streamed.samples.is_empty());
    assert_eq!(n, full.samples.len());
    assert_eq!(String::from_utf8(rows).unwrap(), sim::trace_csv(&full));
    let online = judge.finish(&streamed);
    let offline = verdict::judge(&full, &c.expectations);
    assert_eq!(
        serde_json::to_string(&online).unwrap(),
        serde_json::to_string(&offline).unwrap()
    );
}

/// Set the true mass of a Cartesian plant and the bound on m̂/m.
fn set_mass(c: &mut CompiledTask, value: f64, bounds: [f64; 2]) {
    let taskframe::model::artifact::PlantSpec::Cartesian(p) = &mut c.plant.spec else {
        panic!("a Cartesian plant")
    };
    p.mass.value = value;
    p.mass.ratio_bounds = bounds;
}

/// The motion loop's stiffness K_P = m̂ (2π·10 Hz)² of the drawer and door
/// tasks (1.5 kg, a 10 Hz motion bandwidth), and their grip's 50 kN/m.
const K_P_10HZ: f64 = 1.5 * (2.0 * PI * 10.0) * (2.0 * PI * 10.0);
const K_GRIP: f64 = 5e4;

/// The motion loop and the grip in series: what turns a path error into force.
fn k_series() -> f64 {
    1.0 / (1.0 / K_P_10HZ + 1.0 / K_GRIP)
}

/// The largest |f| of `pick` over a run's samples.
fn peak(trace: &sim::Trace, pick: impl Fn(&sim::Sample) -> f64) -> f64 {
    trace
        .samples
        .iter()
        .map(|s| pick(s).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_drawer_opens_lagging_by_its_resistance_over_the_loop_and_grip_stiffness() {
    // at the commanded 100 mm/s the robot leads the handle by what the
    // drawer resists (guide friction 4 N, soft-close 2 N + 40 N/m·s) over the
    // motion loop and the grip in series: done when the handle reaches 300 mm
    let c = artifact("tasks/drawer_opening.task");
    let (trace, v) = run(&c, 5);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let resist = 4.0 + 2.0 + 40.0 * 0.3;
    let lag = resist / k_series();
    let expected = (0.3 + lag) / 0.1;
    assert!(
        (v.sim_time_s - expected).abs() < 1.5e-3,
        "done at {} s, expected {expected} s",
        v.sim_time_s
    );
    // across the guide the force loops hold zero to the sensor's noise
    let worst = peak(&trace, |s| {
        s.wrench_true[1].abs().max(s.wrench_true[2].abs())
    });
    assert!(worst < 0.5, "lateral force {worst} N");
}

#[test]
fn the_drawer_under_position_control_off_its_guide_aborts_where_the_path_error_says() {
    // the path 2° off the guide: the lateral force K s sin 2° with K the loop
    // and the grip in series reaches the 20 N abort at s = 20/(K sin 2°)
    let c = artifact("tests/negative/drawer_position_control.task");
    let (trace, v) = run(&c, 5);
    assert_eq!(v.outcome, Outcome::Fail);
    assert_eq!(v.ending.failed_by(), Some(FailedBy::Abort), "{v:?}");
    let k = k_series();
    let expected = 20.0 / (k * 2f64.to_radians().sin());
    let travel = 0.6 - trace.samples.last().unwrap().position[0];
    assert!(
        (travel - expected).abs() < 0.05 * expected,
        "aborted after {travel} m, expected {expected} m"
    );
}

#[test]
fn the_door_opens_along_its_arc_lagging_by_its_closer() {
    // 80° at 0.3 rad/s on a 0.75 m radius; the closer (2 N·m + 5 N·m/rad·θ)
    // and the hinge's friction 0.5 N·m over r at the end, over the loop and
    // the grip in series, is the lag
    let c = artifact("tasks/door_opening.task");
    let (trace, v) = run(&c, 5);
    assert_eq!(v.outcome, Outcome::Pass, "{v:?}");
    let (r, theta) = (0.75, 80f64.to_radians());
    let resist = (2.0 + 5.0 * theta + 0.5) / r;
    let lag = resist / k_series();
    let expected = (theta * r + lag) / (0.3 * r);
    assert!(
        (v.sim_time_s - expected).abs() < 1.5e-3,
        "done at {} s, expected {expected} s",
        v.sim_time_s
    );
    // the handle stays on its arc: radial force near zero all the way
    let worst = peak(&trace, |s| s.wrench_true[0]);
    assert!(worst < 1.0, "radial force {worst} N");
}

#[test]
fn the_door_pulled_along_a_straight_line_aborts_where_its_arc_leaves_the_line() {
    // the arc leaves the tangent line by r (1 − cos θ); the radial force K
    // r (1 − cos θ) reaches the 30 N abort at cos θ = 1 − 30/(K r)
    let c = artifact("tests/negative/door_straight_pull.task");
    let (trace, v) = run(&c, 5);
    assert_eq!(v.ending.failed_by(), Some(FailedBy::Abort), "{v:?}");
    let k = k_series();
    let expected = (1.0 - 30.0 / (k * 0.75)).acos();
    let last = trace.samples.last().unwrap();
    let angle = last.joints[0][0];
    // the closer's tangential pull adds to the radial error: within 10 %
    assert!(
        (angle - expected).abs() < 0.1 * expected,
        "aborted at {}°, expected {}°",
        angle.to_degrees(),
        expected.to_degrees()
    );
}

/// An edited artifact whose surface runs backwards is refused with a reason,
/// not simulated into a panic (`clamp` with min > max).
#[test]
fn a_reversed_surface_in_an_artifact_is_refused() {
    let mut c = artifact("tasks/surface_following.task");
    let taskframe::model::spec::EnvSpec::Surface(sp) = &mut c.environments[0].spec else {
        panic!("a surface")
    };
    sp.range = [sp.range[1], sp.range[0]];
    match sim::run(&c, &Options::default()) {
        Err(sim::SimError::Invalid(why)) => assert!(why.contains("surface `wave`"), "{why}"),
        other => panic!("{:?}", other.map(|t| t.ending)),
    }
}

/// TF0509's overshoot is the simulated one: an 8 Hz sensor filter in a 60 Hz
/// force loop on a 1e4 N/m board (exact estimates). The step's peak written
/// out here (the 1 kg plant's exact zero-order hold, the filter
/// y += α(F_E − y), (7-19) on y) is the kernel's, and the simulated true
/// force peaks there to 1 %; the filtered reading the expectation sees
/// peaks lower.
#[test]
fn the_filters_overshoot_is_what_lint_predicts() {
    use taskframe::kernel::force_loop as sampled;
    let p = prepare(
        &read("tests/fixtures/lint/tf0509_slow_filter.task"),
        None,
        &[],
    );
    assert_eq!(
        p.diagnostics.iter().map(|d| d.code.0).collect::<Vec<_>>(),
        ["TF0509"]
    );
    let lam = 2.0 * std::f64::consts::PI * 60.0;
    let alpha = sampled::filter_alpha(Some(8.0), 1e-3);
    let model = sampled::filtered_step_overshoot(
        1.0,
        1.0,
        1e4,
        1e4,
        lam * lam,
        2.0 * lam,
        1e-3,
        alpha,
        3000,
    );
    let (m, k, t, fd) = (1.0_f64, 1e4_f64, 1e-3_f64, 8.0_f64);
    let om = (k / m).sqrt();
    let (c, s) = ((om * t).cos(), (om * t).sin());
    let (mut x, mut v, mut y, mut direct) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for _ in 0..3000 {
        y += alpha * (-k * x - y);
        let f = -y + (m / k) * (2.0 * lam * (-k * v) + lam * lam * (y - fd));
        // m ẍ = f − k x over the period, f held: about the rest point f/k
        let (x0, v0) = (x - f / k, v);
        x = f / k + x0 * c + v0 * s / om;
        v = -x0 * om * s + v0 * c;
        direct = direct.max((-k * x - fd) / fd);
    }
    assert!((model - direct).abs() < 1e-6, "{model} vs {direct}");
    assert!(model > 0.5, "the filter overshoots: {model}");
    let (trace, _) = run(&p.artifact, 0);
    let peak = trace
        .samples
        .iter()
        .map(|s| s.wrench_true[2])
        .fold(0.0, f64::max);
    let predicted = 8.0 * (1.0 + model);
    assert!(
        (peak - predicted).abs() < 0.01 * predicted,
        "{peak} vs {predicted}"
    );
    let read = trace
        .samples
        .iter()
        .map(|s| s.wrench[2])
        .fold(0.0, f64::max);
    assert!(read < peak);
}

/// A guard fires on the sensor's reading at its tick, and the phase it
/// enters is decided at the same instant on the same reading: the sensor is
/// read (its noise drawn, its filter stepped) once per tick. two_link_surface
/// leaves `approach` on `fy > 1 N` through a noisy, filtered sensor; the
/// first sample of `press` is that tick's, so it shows the reading the guard
/// fired on (before, the entry tick read the sensor a second time, and the
/// trace showed 0.975 N at the instant `fy > 1 N` fired), and the entry
/// tick's time is the previous sample's plus one period.
#[test]
fn a_phase_entered_on_a_reading_shows_that_reading() {
    let c = support::example("two_link_surface");
    for seed in [0, 1, 2] {
        let (trace, _) = support::run(&c, seed);
        let i = trace
            .samples
            .iter()
            .position(|s| s.phase == 1)
            .expect("press is entered");
        let (before, entry) = (&trace.samples[i - 1], &trace.samples[i]);
        assert!(
            before.wrench[1] <= 1.0,
            "seed {seed}: approach ran on at {}",
            before.wrench[1]
        );
        assert!(
            entry.wrench[1] > 1.0,
            "seed {seed}: entered press on fy = {}",
            entry.wrench[1]
        );
        assert!((entry.t - before.t - 1e-3).abs() < 1e-12);
    }
}
