//! The bias QP (section 7.4) against numbers derived by hand: the minimum
//! bias (7-43), known QP answers (a box, a friction cone, an active bound),
//! infeasible tasks whose diagnostics name both constraints in conflict, and
//! the example tasks' chosen forces.

mod support;

use std::f64::consts::PI;
use taskframe::bias::OnlineBias;
use taskframe::diagnostic::Diagnostic;
use taskframe::driver;
use taskframe::model::artifact::{BiasStatus, CompiledTask, Kind};
use taskframe::{rules, source::SourceFile};

/// Analyse and compile a task text without analysis errors: the artifact and
/// its bias QPs' diagnostics.
fn build(name: &str, text: &str) -> (CompiledTask, Vec<Diagnostic>, SourceFile) {
    let file = SourceFile::new(name, text);
    let a = driver::analyse(&file);
    assert!(!a.has_errors(), "{name}: {:?}", a.diagnostics);
    let (c, d) = driver::compile(&a.tasks[0], &file);
    (c, d, file)
}

fn example(name: &str) -> (CompiledTask, Vec<Diagnostic>) {
    let rel = format!("tasks/{name}.task");
    let (c, d, _) = build(&rel, &support::read(&rel).text);
    (c, d)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-12)
}

/// A 1 kg Cartesian plant pressing on a plane; `press` is the phase's body.
fn press_task(limits: &str, env: &str, press: &str, gains: &str) -> String {
    format!(
        "task t {{
  plant cartesian {{ mass 1 kg; inertia [0.01, 0.01, 0.01] kg*m^2; model {{ mass 1 kg within [2/3, 3/2] }}; limits {{ {limits} }} }}
  control {{ rate 1 kHz }}
  environment board: plane {{ point [0, 0, 0] mm; normal [0, 0, 1]; stiffness 5e3 N/m estimate 5e3 N/m within x2{env} }}
  tool probe {{ start [0, 0, 0] mm }}
  frame f {{ origin probe.tip; z along board.normal }}
  phase press {{
{press}
    gains {{ force_bandwidth 60 Hz; {gains} }}
    until t > 1 s -> done
    timeout 3 s -> fail
  }}
}}
"
    )
}

const PRESS: &str = "    natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }";

#[test]
fn minimum_bias_is_7_43_by_hand() {
    // β = 2 (k̂ within x2) × 3/2 (m̂ within [2/3, 3/2]) = 3 (7-39); k̂ = 5000 N/m, m̂ = 1 kg,
    // λ = 2π·60 = 376.99 rad/s, λ² = 142 122; D + η = 1 + 0.2 = 1.2 N; ẋ = 0:
    //   12 k̂/(m̂λ²) = 60 000 / 142 122 = 0.422 17
    //   18 k̂/(m̂λ²)(D+η) = 90 000 / 142 122 × 1.2 = 0.759 91 N
    //   −F_d ≥ ε' = 0.422 17·|F_d| + 0.759 91  ⇒  |F_d| ≥ 0.759 91 / 0.577 83 = 1.315 1 N
    let text = press_task(
        "force 50 N",
        "",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [0.5 N, 10 N] }}"),
        "disturbance 1 N; eta 0.2 N",
    );
    let (c, d, _) = build("t.task", &text);
    assert!(d.is_empty(), "{d:?}");
    let b = &c.phases[0].bias;
    let lam = 2.0 * PI * 60.0;
    let r = 5000.0 / (lam * lam);
    assert!(close(12.0 * r, 0.42217, 1e-4) && close(18.0 * r * 1.2, 0.75991, 1e-4));
    let expected = 18.0 * r * 1.2 / (1.0 - 12.0 * r);
    assert!(close(expected, 1.3151, 1e-4));
    let mb = &b.min_bias[0];
    assert_eq!((mb.bound.as_str(), mb.beta), ("7-43", 3.0));
    assert!(close(mb.value, expected, 1e-12), "{}", mb.value);
    // no preference: the minimum-norm force, which is the minimum bias (active)
    assert!(close(b.wrench[2], expected, 1e-7), "{:?}", b.wrench);
    let active: Vec<Kind> = b
        .constraints
        .iter()
        .filter(|c| c.active)
        .map(|c| c.kind)
        .collect();
    assert!(active.contains(&Kind::MinBias), "{active:?}");
    assert!(!active.contains(&Kind::RangeMin));
}

#[test]
fn the_velocity_term_of_7_43_is_26_k_over_lambda_at_the_screw_speed() {
    // screw_driving: k̂ = 1e4 N/m, m̂ = 2.2 kg, λ = 2π·60, D + η = 0.6 N,
    // |ẋ| = p/2π·|wz| = 0.5 mm/rev × 2 rev/s = 1 mm/s:
    //   a  = 12·1e4/(2.2·142 122)        = 0.383 79
    //   e₀ = 18·1e4/(2.2·142 122)·0.6    = 0.345 41 N
    //   e₁ = 26·1e4/376.99               = 689.67 N·s/m  → 0.689 67 N at 1 mm/s
    //   min bias = (0.345 41 + 0.689 67)/(1 − 0.383 79) = 1.679 8 N
    let (c, d) = example("screw_driving");
    assert!(d.is_empty(), "{d:?}");
    let b = &c.phases[1].bias;
    let mb = &b.min_bias[0];
    assert!(close(mb.speed, 1e-3, 1e-12), "{}", mb.speed);
    assert!(close(mb.velocity_coef, 689.67, 1e-5));
    assert!(close(mb.value, 1.6798, 1e-4), "{}", mb.value);
    // the speed/force trade-off: the largest wz at which the 20 N range still holds the bound,
    // ((1 − a)·20 − e₀)/(e₁·p/2π) = (12.324 − 0.345)/0.054 882 = 218.26 rad/s
    let v = &b.max_safe_speeds[0];
    assert_eq!(v.motion, "wz = -2 rev/s");
    assert!(close(v.commanded, 4.0 * PI, 1e-12));
    assert!(close(v.max, 218.26, 1e-4), "{}", v.max);
}

#[test]
fn the_examples_choose_feasible_contact_forces() {
    for name in [
        "peg_insertion",
        "screw_driving",
        "blackboard",
        "crank",
        "surface_following",
    ] {
        let (c, d) = example(name);
        assert!(d.is_empty(), "{name}: {d:?}");
        for p in &c.phases {
            assert_eq!(p.bias.status, BiasStatus::Solved, "{name}/{}", p.name);
            // zero on motion axes: in world axes (Σ_force acts on world wrenches at the
            // frame origin), the bias is its own projection Σ_force w
            let rc = &c.frames[p.frame.0].rotation;
            let w = &p.bias.wrench;
            let world: Vec<f64> = (0..6)
                .map(|i| {
                    let (r, k) = (i % 3, 3 * (i / 3));
                    (0..3).map(|j| rc[j][r] * w[k + j]).sum()
                })
                .collect();
            for i in 0..6 {
                let sf: f64 = (0..6).map(|j| p.sigma_force[i][j] * world[j]).sum();
                assert!((sf - world[i]).abs() < 1e-9, "{name}/{}: {world:?}", p.name);
            }
        }
    }
    // blackboard: the preferred 5 N lies inside [2, 8] and above the minimum bias
    let (c, _) = example("blackboard");
    let write = c.phases.iter().find(|p| p.name == "write").unwrap();
    assert!(
        close(write.bias.wrench[2], 5.0, 1e-7),
        "{:?}",
        write.bias.wrench
    );
    assert!(write.bias.min_bias[0].value < 2.0);
    // the plant's force limit sees the chalk's drag: ‖(fz, 0.3 fz)‖ = 5·√1.09
    let plant = write
        .bias
        .constraints
        .iter()
        .find(|c| c.kind == Kind::PlantForce)
        .unwrap();
    assert!(
        close(plant.value, 5.0 * 1.09f64.sqrt(), 1e-7),
        "{}",
        plant.value
    );
    // screw: 12 N as preferred, above cam-out's 0.6 N·m / 60 mm = 10 N
    let (c, _) = example("screw_driving");
    let drive = &c.phases[1].bias;
    assert!(close(drive.wrench[2], 12.0, 1e-7));
    // the thread's reciprocal torque tz = −p/2π·fz
    assert!(close(drive.wrench[5], -0.5e-3 / (2.0 * PI) * 12.0, 1e-7));
    let cam = drive
        .constraints
        .iter()
        .find(|c| c.kind == Kind::CamOut)
        .unwrap();
    assert!(close(cam.limit, 10.0, 1e-12) && !cam.active);
}

#[test]
fn a_preferred_value_below_cam_out_is_raised_onto_it() {
    let rel = "tasks/screw_driving.task";
    let text = support::read(rel).text.replace("prefer 12 N", "prefer 8 N");
    let (c, d, _) = build(rel, &text);
    assert!(d.is_empty());
    let b = &c.phases[1].bias;
    assert!(close(b.wrench[2], 10.0, 1e-7), "{:?}", b.wrench);
    assert!(
        b.constraints
            .iter()
            .any(|c| c.kind == Kind::CamOut && c.active)
    );
}

#[test]
fn a_friction_cone_puts_the_solution_on_its_surface() {
    // pull fx = 3 N without slipping, μ = 0.5: fz ≥ 3/0.5 = 6 N, above the preferred 4 N;
    // the projection of 4 onto [6, 20] is 6
    let rel = "tests/fixtures/ok/hold_against_slip.task";
    let text = support::read(rel).text;
    let (c, d, _) = build(rel, &text);
    assert!(d.is_empty(), "{d:?}");
    let b = &c.phases[0].bias;
    assert!(
        close(b.wrench[0], 3.0, 1e-7) && close(b.wrench[2], 6.0, 1e-7),
        "{:?}",
        b.wrench
    );
    let cone = b
        .constraints
        .iter()
        .find(|c| c.kind == Kind::Stick)
        .unwrap();
    assert!(cone.active && close(cone.value, 3.0, 1e-7) && close(cone.limit, 3.0, 1e-7));
    // the tangential row is drag, not a push: one minimum bias only, on fz
    assert_eq!(b.min_bias.len(), 1);
    assert!(b.min_bias[0].row.starts_with("fz"));
}

#[test]
fn a_preference_inside_the_box_is_kept_and_an_exact_value_is_exact() {
    let text = press_task(
        "force 50 N",
        "",
        &format!(
            "{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [2 N, 8 N] prefer 7.5 N }}"
        ),
        "",
    );
    let (c, _, _) = build("t.task", &text);
    assert!(close(c.phases[0].bias.wrench[2], 7.5, 1e-7));
    let text = press_task(
        "force 50 N",
        "",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz = 4 N }}"),
        "",
    );
    let (c, _, _) = build("t.task", &text);
    assert!(close(c.phases[0].bias.wrench[2], 4.0, 1e-7));
}

fn codes(d: &[Diagnostic]) -> Vec<&'static str> {
    d.iter().map(|d| d.code.0).collect()
}

#[test]
fn minimum_bias_above_the_force_limit_names_both_and_the_fix() {
    // D + η = 6.5 N: min bias = 18 r·6.5/(1 − 12 r) = 7.124 N, r = 5000/142 122; limit 5 N
    let text = press_task(
        "force 5 N",
        "",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [1 N, 30 N] }}"),
        "disturbance 6 N; eta 0.5 N",
    );
    let (c, d, file) = build("t.task", &text);
    assert_eq!(codes(&d), ["TF0504"]);
    assert_eq!(c.phases[0].bias.status, BiasStatus::Infeasible);
    let d = &d[0];
    let lam = 2.0 * PI * 60.0;
    let r = 5000.0 / (lam * lam);
    let need = 18.0 * r * 6.5 / (1.0 - 12.0 * r);
    let line_of = |s: taskframe::source::Span| file.line_col(s.start).line;
    // the two constraints in conflict: the minimum bias on the fz line, the limit on the plant line
    assert_eq!(line_of(d.span), 9, "{d:?}");
    assert!(d.message.contains("2 constraints conflict"));
    assert!(
        d.labels
            .iter()
            .any(|l| line_of(l.span) == 2 && l.text.contains("force limit"))
    );
    let help = d.help.as_deref().unwrap();
    let fix = format!("at least {} N", taskframe::model::text::fmt_num(need));
    assert!(help.contains(&fix), "{help} lacks {fix}");
}

#[test]
fn friction_drag_above_the_plant_limit_names_both() {
    // ‖(fz, 0.9 fz)‖ ≤ 5 N ⇒ fz ≤ 5/√1.81 = 3.716 N < 4 N
    let text = press_task(
        "force 5 N",
        "; friction 0.9",
        "    natural    { vz = 0; tx = 0; ty = 0; tz = 0; friction fx, fy = 0.9 * |fz| }\n    artificial { vx = 20 mm/s; vy = 0; w = 0; fz in [4 N, 8 N] }",
        "",
    );
    let (_, d, file) = build("t.task", &text);
    assert_eq!(codes(&d), ["TF0504"]);
    let d = &d[0];
    let lines: Vec<usize> = std::iter::once(d.span)
        .chain(d.labels.iter().map(|l| l.span))
        .map(|s| file.line_col(s.start).line)
        .collect();
    assert!(lines.contains(&9) && lines.contains(&2), "{lines:?}");
    assert!(d.labels.iter().any(|l| l.text.contains("drag")));
    let help = d.help.as_deref().unwrap();
    assert!(
        help.contains("3.716 N") && help.contains("5.381 N"),
        "{help}"
    );
}

#[test]
fn a_slow_force_loop_on_a_stiff_contact_has_no_bias() {
    // a = 12 k̂/(m̂λ²) = 12·5e5/(1·(2π·20)²) = 380 ≥ 1
    let text = press_task(
        "force 50 N",
        "",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [1 N, 30 N] }}"),
        "",
    )
    .replace(
        "stiffness 5e3 N/m estimate 5e3 N/m",
        "stiffness 5e5 N/m estimate 5e5 N/m",
    )
    .replace("force_bandwidth 60 Hz", "force_bandwidth 20 Hz");
    let (_, d, _) = build("t.task", &text);
    assert_eq!(codes(&d), ["TF0504"]);
    // the fix is the bandwidth at which a = 1 exactly: λ = √(12 k̂/m̂) = 2449.5 rad/s = 389.8 Hz
    let f = (12.0f64 * 5e5).sqrt() / (2.0 * PI);
    let help = d[0].help.as_deref().unwrap();
    assert!(
        help.contains(&taskframe::model::text::fmt_num(f)),
        "{help} vs {f}"
    );
}

#[test]
fn driving_in_too_fast_warns_with_the_safe_speed() {
    let rel = "tests/fixtures/lint/tf0505_entry_speed.task";
    let text = support::read(rel).text;
    let (_, d, _) = build(rel, &text);
    assert_eq!(codes(&d), ["TF0505"]);
    // m̂ exact (β_m = 1), k̂ within x2 (β = 2): a = 4k̂/(m̂λ²), e₁ = 10k̂/λ, no D:
    // the largest entry speed with F ≤ 5 N is 5(1 − a)/e₁
    let lam = 2.0 * PI * 60.0;
    let a = 4.0 * 5000.0 / (lam * lam);
    let v = 5.0 * (1.0 - a) / (10.0 * 5000.0 / lam);
    assert!(
        d[0].message.contains(&format!(
            "{} mm/s",
            taskframe::model::text::fmt_num(v * 1e3)
        )),
        "{} vs {v}",
        d[0].message
    );
    assert_eq!(d[0].code, rules::ENTRY_SPEED);
}

#[test]
fn online_re_solve_follows_the_measured_speed() {
    // without a preference the bias is the minimum bias, which grows by e₁/(1 − a) per m/s
    let text = press_task(
        "force 50 N",
        "",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [0.5 N, 30 N] }}"),
        "disturbance 1 N; eta 0.2 N; bias_every 10",
    );
    let (c, _, _) = build("t.task", &text);
    let b = &c.phases[0].bias;
    assert_eq!(b.resolve_every, Some(10));
    let mb = &b.min_bias[0];
    let mut online = OnlineBias::new(b.problem.as_ref().unwrap()).unwrap();
    let at_rest = online.update(&[0.0; 6]).unwrap();
    assert!(close(at_rest[2], mb.value, 1e-7));
    // 10 mm/s into the board (the speed counts either way)
    let moving = online.update(&[0.0, 0.0, -0.01, 0.0, 0.0, 0.0]).unwrap();
    let expected = mb.value + mb.velocity_coef * 0.01 / (1.0 - mb.relative);
    assert!(
        close(moving[2], expected, 1e-7),
        "{} vs {expected}",
        moving[2]
    );
    // too fast for the 30 N range: no feasible bias, the caller keeps the last one
    assert!(online.update(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).is_none());
    let again = online.update(&[0.0; 6]).unwrap();
    assert!(close(again[2], mb.value, 1e-7));
}

#[test]
fn impedance_phases_use_the_7_4_2_bound() {
    // β = α_m = 3/2, λ = 2π·5, k_D = 2√(K_P m̂) with K_P = 400 N/m, m̂ = 1 kg, D + η = 1 N:
    // k_D β² k_dmax/λ with k_dmax = β(D+η)/m̂ at rest = k_D β³ (D+η)/(m̂ λ)
    let text = press_task(
        "force 50 N",
        "",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [0.1 N, 30 N] }}\n    controller impedance"),
        "bandwidth 5 Hz; stiffness [400, 400, 400] N/m; disturbance 0.8 N; eta 0.2 N",
    )
    .replace("force_bandwidth 60 Hz; ", "");
    let (c, d, _) = build("t.task", &text);
    assert!(d.is_empty(), "{d:?}");
    let mb = &c.phases[0].bias.min_bias[0];
    let k_d = 2.0 * (400.0f64 * 1.0).sqrt();
    let expected = k_d * 1.5f64.powi(3) / (2.0 * PI * 5.0);
    assert_eq!(mb.bound, "7.4.2");
    assert!(
        close(mb.value, expected, 1e-12),
        "{} vs {expected}",
        mb.value
    );
}

#[test]
fn a_damage_limit_caps_the_push_and_names_the_environment() {
    // the part tolerates 3 N; fz must be at least 4 N
    let text = press_task(
        "force 50 N",
        "; max_force 3 N",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [4 N, 8 N] }}"),
        "",
    );
    let (_, d, _) = build("t.task", &text);
    assert_eq!(codes(&d), ["TF0504"]);
    assert!(
        d[0].labels
            .iter()
            .any(|l| l.text.contains("`board` tolerates at most 3 N"))
    );
    assert!(
        d[0].help.as_deref().unwrap().contains("`max_force` 4 N"),
        "{:?}",
        d[0].help
    );
    // with room, the limit is reported and inactive
    let text = press_task(
        "force 50 N",
        "; max_force 30 N",
        &format!("{PRESS}\n    artificial {{ vx = 0; vy = 0; w = 0; fz in [4 N, 8 N] }}"),
        "",
    );
    let (c, d, _) = build("t.task", &text);
    assert!(d.is_empty());
    let dmg = c.phases[0]
        .bias
        .constraints
        .iter()
        .find(|c| c.kind == Kind::DamageForce)
        .unwrap();
    assert!(!dmg.active && close(dmg.value, 4.0, 1e-7) && dmg.limit == 30.0);
}

/// A friction torque about the normal, `friction tz = r * |fz|`, is torque
/// the plant supplies while it turns: with a torque limit τ_max the bias QP
/// keeps r·f_z ≤ τ_max, so a preferred 30 N is cut to τ_max / r exactly.
#[test]
fn a_friction_torque_bounds_the_normal_force_by_the_torque_limit() {
    let body =
        "    natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; friction tz = 2 mm * |fz| }
    artificial { vx = 0; vy = 0; wx = 0; wy = 0; wz = 1 rad/s; fz in [5 N, 30 N] prefer 30 N }";
    for (tau_max, want) in [(0.04, 20.0), (0.03, 15.0), (0.1, 30.0)] {
        let text = press_task(&format!("force 50 N; torque {tau_max} N*m"), "", body, "");
        let (c, diags, _) = build("spin.task", &text);
        assert!(diags.is_empty(), "{diags:?}");
        let fz = c.phases[0].bias.coordinates[0].value;
        // the interior-point solver stops within 1e-6 of a bound it approaches
        assert!(close(fz, want, 2e-6), "τ_max {tau_max}: fz {fz} vs {want}");
    }
    // a range entirely above τ_max / r (2 N < 5 N) has no feasible bias
    let text = press_task("force 50 N; torque 0.004 N*m", "", body, "");
    let (_, diags, _) = build("spin.task", &text);
    assert!(
        diags.iter().any(|d| d.code == rules::BIAS_INFEASIBLE),
        "{diags:?}"
    );
}

#[test]
fn skipping_the_findings_changes_no_artifact_only_drops_the_bias_diagnostics() {
    // every task that analyses, among the examples, the negative controls
    // and the lint fixtures: the artifact is byte-identical whether the bias
    // findings are explained (conflicts, fixes, entry speeds) or not, and the
    // diagnostics are the same but for the bias rules' (TF0504, TF0505)
    use taskframe::driver::{self, Fixes};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let (mut compared, mut dropped) = (0, 0);
    for dir in ["tasks", "tests/negative", "tests/fixtures/lint"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "task") {
                continue;
            }
            let file = driver::read(&p).unwrap();
            for t in &driver::analyse(&file).tasks {
                let (a, da) = driver::compile_with(t, &file, Fixes::Compute);
                let (b, db) = driver::compile_with(t, &file, Fixes::Skip);
                assert_eq!(
                    serde_json::to_string(&a).unwrap(),
                    serde_json::to_string(&b).unwrap(),
                    "{}",
                    p.display()
                );
                let bias_rule = |d: &&taskframe::diagnostic::Diagnostic| {
                    d.code == rules::BIAS_INFEASIBLE || d.code == rules::ENTRY_SPEED
                };
                let kept: Vec<_> = da.iter().filter(|d| !bias_rule(d)).collect();
                dropped += da.len() - kept.len();
                assert_eq!(
                    kept.iter()
                        .map(|d| (d.code, d.span, &d.message))
                        .collect::<Vec<_>>(),
                    db.iter()
                        .map(|d| (d.code, d.span, &d.message))
                        .collect::<Vec<_>>(),
                    "{}",
                    p.display()
                );
                compared += 1;
            }
        }
    }
    assert!(
        compared >= 40 && dropped >= 5,
        "{compared} tasks, {dropped} bias diagnostics"
    );
}
