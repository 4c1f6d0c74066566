//! The language features a practitioner writes (issue 13), run through the
//! front door and checked against numbers derived here: a guard's dwell
//! fires exactly its duration after the condition began to hold (and never
//! when the condition breaks first), `path done` is the instant L/v, the
//! `distance` signal is the tip's path length (summed here from the trace),
//! and `let` values and `--set` on a `let` or a setpoint change what runs.

mod support;

use support::{prepare, run};
use taskframe::model::outcome::{Ending, FailedBy};
use taskframe::source::SourceFile;

const PERIOD: f64 = 1e-3;

/// A free tool that holds still (or moves at `v`) under one guard.
fn free(v_mm_s: [f64; 3], guard: &str) -> SourceFile {
    let text = format!(
        "task t {{
  plant cartesian {{ mass 1 kg; inertia [0.01, 0.01, 0.01] kg*m^2; limits {{ force 50 N; torque 5 N*m }} }}
  control {{ rate 1 kHz }}
  tool probe {{ start [0, 0, 10] mm }}
  frame f {{ origin probe.tip; z along [0, 0, 1] }}
  phase move {{
    natural free
    artificial {{ v = [{}, {}, {}] mm/s; w = 0 }}
    {guard}
    timeout 2 s -> fail
  }}
}}
",
        v_mm_s[0], v_mm_s[1], v_mm_s[2]
    );
    SourceFile::new("free.task", text)
}

fn end_time(file: &SourceFile) -> (f64, Ending) {
    let p = prepare(file, None, &[]);
    let (trace, v) = run(&p.artifact, 0);
    (trace.sim_time, v.ending)
}

#[test]
fn a_dwell_fires_its_duration_after_the_condition_first_holds() {
    // `t > 0.5 s` first holds at the tick after 0.5 s (0.501 s at 1 kHz)
    let (plain, e) = end_time(&free([0.0; 3], "until t > 0.5 s -> done"));
    assert_eq!(e, Ending::Done);
    assert!((plain - 0.501).abs() < 0.5 * PERIOD, "{plain}");
    // held for 100 ms from there: 0.601 s
    let (dwelt, e) = end_time(&free([0.0; 3], "until t > 0.5 s for 100 ms -> done"));
    assert_eq!(e, Ending::Done);
    assert!((dwelt - 0.601).abs() < 0.5 * PERIOD, "{dwelt}");
}

#[test]
fn a_condition_that_breaks_before_its_dwell_never_fires() {
    // holds for 50 ms only: the guard needs 100 ms, the timeout ends the phase
    let (t, e) = end_time(&free(
        [0.0; 3],
        "until t > 0.2 s and t < 0.25 s for 100 ms -> done",
    ));
    assert!(
        matches!(
            e,
            Ending::Failed {
                by: FailedBy::Timeout,
                ..
            }
        ),
        "{e:?}"
    );
    assert!((t - 2.0).abs() < 1.5 * PERIOD, "{t}");
}

#[test]
fn an_abort_with_a_dwell_waits_too() {
    let (t, e) = end_time(&free(
        [0.0; 3],
        "abort when t > 0.3 s for 200 ms\n    until t > 1 s -> done",
    ));
    assert!(
        matches!(
            e,
            Ending::Failed {
                by: FailedBy::Abort,
                ..
            }
        ),
        "{e:?}"
    );
    assert!((t - 0.501).abs() < 0.5 * PERIOD, "{t}");
}

#[test]
fn path_done_is_the_instant_the_reference_reaches_the_end() {
    let p = prepare(
        &support::read("tests/fixtures/ok/path_done_and_distance.task"),
        None,
        &[],
    );
    let (trace, v) = run(&p.artifact, 0);
    assert_eq!(v.ending, Ending::Done, "{v:?}");
    // the slide's polyline is 30 mm at 20 mm/s: 1.5 s after its entry
    let entered = trace.entries.iter().find(|e| e.0 == 1).unwrap().1;
    let slide = trace.sim_time - entered;
    assert!((slide - 1.5).abs() < 1.5 * PERIOD, "{slide}");
    // and the tip travelled the path (30 mm, less the tracking lag)
    let last = trace.samples.last().unwrap();
    assert!(
        last.distance > 0.029 && last.distance < 0.031,
        "{}",
        last.distance
    );
}

#[test]
fn distance_is_the_path_length_of_the_tip_since_the_phase_began() {
    // 3-4-5 mm/s diagonal: the guard compares the sum of the tip's steps
    let file = free([3.0, 4.0, 0.0], "until distance >= 2 mm -> done");
    let p = prepare(&file, None, &[]);
    let (trace, v) = run(&p.artifact, 0);
    assert_eq!(v.ending, Ending::Done, "{v:?}");
    let mut sum = 0.0;
    for w in trace.samples.windows(2) {
        let d: f64 = (0..3)
            .map(|k| (w[1].position[k] - w[0].position[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        sum += d;
        assert!(
            (w[1].distance - sum).abs() < 1e-12,
            "{} vs {sum}",
            w[1].distance
        );
    }
    // the tick the guard fires at ends the run unrecorded: the last sample
    // is one 5 µm step (5 mm/s × 1 ms) short of 2 mm
    let last = trace.samples.last().unwrap().distance;
    assert!(last < 2e-3 && last > 2e-3 - 2.0 * 5e-6, "{last}");
    // a 5 mm/s tool needs 0.4 s for 2 mm, plus the motion loop's lag
    assert!(
        trace.sim_time > 0.4 && trace.sim_time < 0.5,
        "{}",
        trace.sim_time
    );
}

#[test]
fn a_let_and_set_on_a_let_or_a_setpoint_change_what_runs() {
    let file = support::read("tests/fixtures/ok/named_values.task");
    let settled = |set: &[&str]| {
        let p = prepare(&file, None, set);
        let (trace, v) = run(&p.artifact, 0);
        assert_eq!(v.ending, Ending::Done, "{set:?}: {v:?}");
        trace.samples.last().unwrap().wrench_true[2]
    };
    // the force loop regulates the environment's force to the setpoint
    for (set, want) in [
        (&[][..], 5.0),
        (&["let.press=7 N"][..], 7.0),
        (&["phase.press.artificial.fz=9 N"][..], 9.0),
    ] {
        let f = settled(set);
        assert!((f - want).abs() < 0.02 * want, "{set:?}: {f} vs {want}");
    }
    // a `let` that is not there is a located path error
    let ovs = ["let.pres=7 N".parse().unwrap()];
    let e = taskframe::driver::prepare(&file, None, &ovs).unwrap_err();
    assert!(e.to_string().contains("no `let pres`"), "{e}");
}

/// A force-controlled approach: fz = 5 N commanded 20 mm above a plane.
fn approach(limit: &str) -> SourceFile {
    SourceFile::new(
        "approach.task",
        format!(
            "task t {{
  plant cartesian {{ mass 1 kg; inertia [0.01, 0.01, 0.01] kg*m^2; limits {{ force 50 N; torque 5 N*m }} }}
  control {{ rate 1 kHz }}
  environment board: plane {{ point [0, 0, 0] mm; normal [0, 0, 1]; stiffness 5e3 N/m estimate 5e3 N/m within x2 }}
  tool probe {{ start [0, 0, 20] mm }}
  frame f {{ origin probe.tip; z along board.normal }}
  phase press {{
    natural from board
    artificial {{ vx = 0; vy = 0; w = 0; fz = 5 N }}
    gains {{ force_bandwidth 60 Hz }}
    {limit}
    until t > 1.5 s -> done
    timeout 3 s -> fail
  }}
}}
"
        ),
    )
}

#[test]
fn a_speed_limit_holds_a_force_axis_that_meets_no_force_at_the_limit() {
    // without a limit, (7-19) in free space (F_E = 0) drives the tool at the
    // terminal speed α_P F_d / (α_D k̂) = λ F_d / (2 k̂), λ = 2π·60 Hz
    let lambda = 2.0 * std::f64::consts::PI * 60.0;
    let terminal = lambda * 5.0 / (2.0 * 5e3);
    let speed = |file: &SourceFile| {
        let p = prepare(file, None, &[]);
        let (trace, v) = run(&p.artifact, 0);
        assert_eq!(v.ending, Ending::Done, "{v:?}");
        let free: Vec<f64> = trace
            .samples
            .iter()
            .filter(|s| s.t > 0.05 && s.wrench_true[2] == 0.0)
            .map(|s| s.twist[2].abs())
            .collect();
        let last = trace.samples.last().unwrap().wrench_true[2];
        (free, last)
    };
    let (free, f_end) = speed(&approach(""));
    let fastest = free.iter().cloned().fold(0.0, f64::max);
    assert!(
        (fastest - terminal).abs() < 1e-3 * terminal,
        "{fastest} vs {terminal}"
    );
    assert!((f_end - 5.0).abs() < 0.05);
    // limited to 20 mm/s: the 20 mm take 1 s, at the limit after the first ticks
    let (free, f_end) = speed(&approach("limits { speed 20 mm/s }"));
    assert!(free.iter().all(|v| (v - 0.02).abs() < 2e-4), "{free:?}");
    assert!(free.len() > 850 && free.len() < 960, "{}", free.len());
    assert!((f_end - 5.0).abs() < 0.05, "{f_end}");
}

#[test]
fn a_deviation_limit_stops_the_run_where_an_independent_integration_says() {
    let file = SourceFile::new(
        "push.task",
        "task t {
  plant cartesian { mass 1 kg; inertia [0.01, 0.01, 0.01] kg*m^2; limits { force 100 N; torque 5 N*m } }
  control { rate 1 kHz }
  environment stop: wall { position [5, 0, 0] mm; normal [-1, 0, 0]; stiffness 1e4 N/m }
  tool probe { start [0, 0, 0] mm }
  frame f { origin probe.tip; x along [1, 0, 0]; z along [0, 0, 1] }
  phase push {
    natural free
    artificial { v = [10, 0, 0] mm/s; w = 0 }
    gains { bandwidth 10 Hz }
    limits { deviation 2 mm }
    abort when |f| > 90 N
    until t > 2 s -> done
    timeout 3 s -> fail
  }
}
",
    );
    let p = prepare(&file, None, &[]);
    let (trace, v) = run(&p.artifact, 0);
    assert!(
        matches!(
            v.ending,
            Ending::Failed {
                by: FailedBy::ProtectiveStop,
                ..
            }
        ),
        "{v:?}"
    );
    // m ẍ = m (K_D (v_d − ẋ) + K_P (v_d t − x)) − k max(0, x − 5 mm), exact
    // model, integrated with RK4 at 10 µs: the time the error reaches 2 mm
    let (m, k, vd) = (1.0, 1e4, 0.01);
    let w = 2.0 * std::f64::consts::PI * 10.0;
    let (kp, kd) = (w * w, 2.0 * w);
    let acc = |t: f64, x: f64, xd: f64| {
        let wall = if x > 5e-3 { k * (x - 5e-3) } else { 0.0 };
        (m * (kd * (vd - xd) + kp * (vd * t - x)) - wall) / m
    };
    let (mut t, mut x, mut xd, h) = (0.0, 0.0, 0.0, 1e-5);
    while vd * t - x < 2e-3 {
        let (k1x, k1v) = (xd, acc(t, x, xd));
        let (k2x, k2v) = (
            xd + 0.5 * h * k1v,
            acc(t + 0.5 * h, x + 0.5 * h * k1x, xd + 0.5 * h * k1v),
        );
        let (k3x, k3v) = (
            xd + 0.5 * h * k2v,
            acc(t + 0.5 * h, x + 0.5 * h * k2x, xd + 0.5 * h * k2v),
        );
        let (k4x, k4v) = (xd + h * k3v, acc(t + h, x + h * k3x, xd + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        xd += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        t += h;
    }
    assert!(
        (trace.sim_time - t).abs() < 3e-3,
        "stopped at {} s, integration {t} s",
        trace.sim_time
    );
}

#[test]
fn admittance_settles_at_the_setpoint_along_an_independent_integration() {
    // no sensor noise, no contact damping, the exact mass: the law's own dynamics
    let text = "task t {
  plant cartesian { mass 1 kg; inertia [0.01, 0.01, 0.01] kg*m^2; limits { force 100 N; torque 5 N*m } }
  control { rate 10 kHz }
  environment board: plane { point [0, 0, 0] mm; normal [0, 0, 1]; stiffness 5e3 N/m; damping 0 N*s/m }
  tool probe { start [0, 0, 1] mm }
  frame f { origin probe.tip; z along board.normal }
  phase approach {
    natural free
    artificial { v = [0, 0, -5] mm/s; w = 0 }
    until fz > 1 N -> press
    timeout 3 s -> fail
  }
  phase press {
    natural from board
    artificial { vx = 0; vy = 0; w = 0; fz = 5 N }
    controller admittance
    gains { bandwidth 30 Hz; force_bandwidth 10 Hz }
    until t > 0.5 s -> done
    timeout 3 s -> fail
  }
}
";
    let p = prepare(&SourceFile::new("adm.task", text), None, &[]);
    let (trace, v) = run(&p.artifact, 0);
    assert_eq!(v.ending, Ending::Done, "{v:?}");
    let press: Vec<_> = trace.samples.iter().filter(|s| s.phase == 1).collect();
    let last = press.last().unwrap();
    assert!(
        (last.wrench_true[2] - 5.0).abs() < 1e-3,
        "{}",
        last.wrench_true[2]
    );
    // m z̈ = m (K_D (v_r − ż) + K_P (x_r − (z − z₀))) + k·max(0, −z),
    // ẋ_r = v_r = K_a (F_E − F_d), K_a = 2π·10 Hz / k, from the press's entry
    let (k, fd) = (5e3, 5.0);
    let w = 2.0 * std::f64::consts::PI * 30.0;
    let (kp, kd) = (w * w, 2.0 * w);
    let k_a = 2.0 * std::f64::consts::PI * 10.0 / k;
    let (t0, z0, zd0) = (press[0].t, press[0].position[2], press[0].twist[2]);
    let force = |z: f64| if z < 0.0 { -k * z } else { 0.0 };
    let deriv = |s: [f64; 3]| {
        let (z, zd, xr) = (s[0], s[1], s[2]);
        let vr = k_a * (force(z) - fd);
        [zd, kd * (vr - zd) + kp * (xr - (z - z0)) + force(z), vr]
    };
    let (mut s, mut t, h) = ([z0, zd0, 0.0], t0, 1e-6);
    let mut worst: f64 = 0.0;
    for sample in &press {
        while t < sample.t - 1e-12 {
            let k1 = deriv(s);
            let k2 = deriv(std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
            let k3 = deriv(std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
            let k4 = deriv(std::array::from_fn(|i| s[i] + h * k3[i]));
            s = std::array::from_fn(|i| {
                s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
            t += h;
        }
        worst = worst.max((sample.wrench_true[2] - force(s[0])).abs());
    }
    // sampled at 10 kHz against continuous time: within 2 % of the setpoint
    assert!(worst < 0.02 * fd, "largest difference {worst} N");
    eprintln!("admittance against the integration: largest difference {worst} N");
}

#[test]
fn the_deburring_example_meets_the_plate_at_its_speed_limit_and_runs_its_path() {
    let c = support::example("deburring");
    let (trace, v) = run(&c, 1);
    assert_eq!(v.outcome, taskframe::model::outcome::Outcome::Pass, "{v:?}");
    let entry = |i: usize| trace.entries.iter().find(|e| e.0 == i).unwrap().1;
    // 12 mm at the 15 mm/s limit, then the force up to 5 N (0.25 mm more of
    // the 2e4 N/m mount) and the 20 ms dwell: 0.8 s + about 40 ms
    let touch = entry(1);
    assert!(touch > 0.82 && touch < 0.87, "{touch}");
    // `path done`: 60 mm at 25 mm/s is 2.4 s after the deburr phase began
    let run_time = entry(2) - touch;
    assert!((run_time - 2.4).abs() < 1.5e-3, "{run_time}");
}

#[test]
fn a_named_value_is_usable_in_a_phase_s_limits() {
    // `limits { speed NAME }` once kept the name unresolved (and reported the
    // `let` unused): every statement's expressions are one list now
    let text = std::fs::read_to_string(support::root().join("tasks/force_1dof.task"))
        .unwrap()
        .replace(
            "task force_1dof {",
            "task force_1dof {\n  let lim = 20 mm/s",
        )
        .replace(
            "    gains { bandwidth 20 Hz; force_bandwidth 10 Hz }",
            "    gains { bandwidth 20 Hz; force_bandwidth 10 Hz }\n    limits { speed lim }",
        );
    assert!(text.contains("limits { speed lim }"));
    let file = taskframe::source::SourceFile::new("lim.task", text);
    let a = taskframe::driver::lint(&file);
    assert!(a.diagnostics.is_empty(), "{:?}", a.diagnostics);
    let (artifact, _) = taskframe::driver::compile(&a.tasks[0], &file);
    let speed = artifact.phases[0].limits.speed;
    assert!(speed.is_some_and(|v| (v - 0.02).abs() < 1e-12), "{speed:?}");
}
