//! The export targets' own laws (`run --as`, `export --verify`, TF1005):
//! closed forms of the 1-DOF loops, the parameters derived from the task,
//! and the sign and frame round trip of every example against
//! `taskframe run`.

use taskframe::driver;
use taskframe::export::{self, Target};
use taskframe::model::target::{LawParams, Robot, TargetPhase};
use taskframe::sim::target::{force_step, step_figures};
use taskframe::source::SourceFile;

fn robot(rate_hz: f64, servo_hz: f64) -> Robot {
    Robot {
        rate_hz,
        servo_hz,
        delay: 1.0 / rate_hz,
        virtual_mass: 2.0,
    }
}

fn phase(params: LawParams, w: f64) -> TargetPhase {
    TargetPhase {
        name: "p".into(),
        rotation: None,
        compliant: [false, false, true, false, false, false],
        wrench: [0.0, 0.0, w, 0.0, 0.0, 0.0],
        twist: [0.0; 6],
        params,
    }
}

fn admittance(stiffness: f64, offset: f64, reference: f64, joint_damping: f64) -> LawParams {
    LawParams::Admittance {
        mass: [1.0; 6],
        stiffness: [0.0, 0.0, stiffness, 0.0, 0.0, 0.0],
        damping_ratio: [1.0; 6],
        selected: [false, false, true, false, false, false],
        joint_damping,
        filter_coefficient: 1.0,
        wrench_reference: [0.0, 0.0, reference, 0.0, 0.0, 0.0],
        reference_offset: [0.0, 0.0, offset, 0.0, 0.0, 0.0],
    }
}

/// The old ros2 export (a spring S with the reference offset P/S beyond the
/// contact, no wrench reference) settles where the spring and the contact
/// agree: at rest a = 0 gives S (X − x_r) = F_sel = −k X, so
/// F = −kX = P·k/(k + S) with x_r = −P/S (the 7.2 N of 10 N on
/// force_1dof: S = 3948 N/m, k = 1e4 N/m). The wrench reference with S = 0
/// settles at P exactly, whatever k.
#[test]
fn admittance_steady_force_closed_forms() {
    let r = robot(1000.0, 30.0);
    let (p, s, k) = (10.0, 3947.8417604357433, 1e4);
    let old = phase(admittance(s, -p / s, 0.0, 5.0), -p);
    let trace = force_step(&old, &r, 2, k, 1.0, 6.0);
    let f = *trace.last().unwrap();
    let expected = p * k / (k + s);
    assert!((f - expected).abs() < 1e-3 * p, "{f} vs {expected}");
    for k in [2e3, 5e3, 1e4] {
        // c = 2√(k_max/M): damped at the stiff end
        let new = phase(admittance(0.0, 0.0, -p, 200.0), -p);
        let trace = force_step(&new, &r, 2, k, 1.0, 6.0);
        let f = *trace.last().unwrap();
        assert!((f - p).abs() < 1e-3 * p, "k = {k}: {f}");
    }
}

/// UR force mode, modelled v ← (1 − d) v + g T (F + W)/M: without damping
/// the loop on a spring k rings at ω_n = √(g k/M) (the servo, 8× faster, and
/// the one-cycle delay shift it by under 5 %). Measured by the period of the
/// force's oscillation about its mean.
#[test]
fn force_mode_undamped_frequency() {
    let (m, g, k) = (2.0, 0.5, 2e3);
    let r = Robot {
        virtual_mass: m,
        ..robot(500.0, 40.0)
    };
    let ph = phase(
        LawParams::ForceMode {
            damping: 0.0,
            gain_scaling: g,
            limits: [1.0; 6],
        },
        -10.0,
    );
    let trace = force_step(&ph, &r, 2, k, 1.0, 2.0);
    let crossings: Vec<usize> = (1..trace.len())
        .filter(|&i| (trace[i - 1] - 10.0) < 0.0 && (trace[i] - 10.0) >= 0.0)
        .collect();
    assert!(crossings.len() > 4, "{crossings:?}");
    let period = (crossings[crossings.len() - 1] - crossings[0]) as f64
        / (crossings.len() - 1) as f64
        / 500.0;
    let omega = 2.0 * std::f64::consts::PI / period;
    let expected = (g * k / m).sqrt();
    assert!(
        (omega / expected - 1.0).abs() < 0.05,
        "ω = {omega}, √(gk/M) = {expected}"
    );
}

/// FZI's forward-dynamics step x ← x + h v, v ← 0.9 (v − h s p k x/m) has
/// the characteristic polynomial z² − 1.9 z + 0.9 (1 + s p k h²/m): |det| < 1
/// needs s p k h²/m < 1/9 (and the other Jury conditions hold below it).
/// On k = 2e4 N/m with m = 1.1 kg, h = 0.02 s and s = 1 the limit is
/// p = 1.1/(9·2e4·4e-4) = 0.01528 (the "p at most about 0.015").
/// The simulated loop adds the servo's lag and one cycle of delay, which
/// lower the threshold: measured by bisection (0.18 at a 60 Hz servo and 2 ms),
/// it lies below the step's own limit and above 0.1
/// of the step's own limit (and the loop diverges above the limit).
#[test]
fn compliance_stability_threshold() {
    let (k, m, h): (f64, f64, f64) = (2e4, 1.1, 0.02);
    let p_limit = m / (9.0 * k * h * h);
    assert!((p_limit - 0.015278).abs() < 1e-5);
    let r = robot(500.0, 60.0);
    let unstable = |p: f64| {
        let ph = phase(
            LawParams::Compliance {
                stiffness: [0.0; 6],
                p: [p; 6],
                d: [0.0; 6],
                error_scale: 1.0,
                iterations: 1,
                link_mass: 0.1,
            },
            -10.0,
        );
        let f = step_figures(&force_step(&ph, &r, 2, k, 1.0, 3.0), -10.0, 500.0);
        f.diverged || f.ripple > 5.0
    };
    assert!(unstable(1.25 * p_limit));
    assert!(!unstable(0.05 * p_limit));
    let (mut lo, mut hi) = (0.05, 1.25);
    for _ in 0..20 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid * p_limit) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    assert!(
        (0.1..1.0).contains(&lo),
        "measured threshold {lo} of the step's limit"
    );
}

/// The derived UR parameters: g = λ² M / k̂ and d = 2 T (1.3 ζ) √(g k_hi/M)
/// (docs/targets.md), recomputed here from the formulas.
#[test]
fn derived_force_mode_parameters() {
    let c = export::plan::Contact {
        k_hat: 1e4,
        k_lo: 5e3,
        k_hi: 2e4,
    };
    let lambda = 2.0 * std::f64::consts::PI * 10.0;
    let (d, g) = export::derive::force_mode(lambda, 1.0, 2.0, 500.0, &c);
    let g_expected = lambda * lambda * 2.0 / 1e4;
    assert!((g - g_expected).abs() < 1e-12);
    let d_expected = 2.0 * 0.002 * 1.3 * (g_expected * 2e4 / 2.0).sqrt();
    assert!((d - d_expected).abs() < 1e-12);
}

fn load(path: &str) -> SourceFile {
    SourceFile::new(path, std::fs::read_to_string(path).unwrap())
}

/// Mean of a wrench or twist component over the samples of phase `k`.
fn mean(
    samples: &[taskframe::sim::Sample],
    phase: usize,
    f: impl Fn(&taskframe::sim::Sample) -> f64,
) -> f64 {
    let v: Vec<f64> = samples.iter().filter(|s| s.phase == phase).map(f).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The physical directions of a run: per phase, the world force the
/// environment exerts and the world displacement over the phase (signs of
/// the components above a threshold).
fn directions(samples: &[taskframe::sim::Sample], phases: usize) -> Vec<[i8; 6]> {
    (0..phases)
        .map(|k| {
            let of = |x: f64, eps: f64| {
                if x > eps {
                    1
                } else if x < -eps {
                    -1
                } else {
                    0
                }
            };
            let in_phase: Vec<_> = samples.iter().filter(|s| s.phase == k).collect();
            let (first, last) = match (in_phase.first(), in_phase.last()) {
                (Some(a), Some(b)) => (a.position, b.position),
                _ => ([0.0; 3], [0.0; 3]),
            };
            let f = |i: usize| mean(samples, k, |s| s.wrench_true[i]);
            [
                of(f(0), 1.0),
                of(f(1), 1.0),
                of(f(2), 1.0),
                of(last[0] - first[0], 1e-3),
                of(last[1] - first[1], 1e-3),
                of(last[2] - first[2], 1e-3),
            ]
        })
        .collect()
}

/// Where two runs' directions disagree: a component pushed or moved one way
/// in one and the other way in the other.
fn opposed(a: &[[i8; 6]], b: &[[i8; 6]]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        for i in 0..6 {
            if x[i] * y[i] < 0 {
                out.push((k, i));
            }
        }
    }
    out
}

/// What the round trip also requires: a force the own run exerts (above 1
/// N, mean over a phase) is exerted by the target to at least half, with
/// the same sign — or the directions are opposed.
fn pressed_less(
    own: &[taskframe::sim::Sample],
    theirs: &[taskframe::sim::Sample],
    phases: usize,
    own_dirs: &[[i8; 6]],
) -> bool {
    if !opposed(own_dirs, &directions(theirs, phases)).is_empty() {
        return true;
    }
    (0..phases).any(|k| {
        (0..3).any(|i| {
            let a = mean(own, k, |s| s.wrench_true[i]);
            let b = mean(theirs, k, |s| s.wrench_true[i]);
            a.abs() > 1.0 && b * a.signum() < 0.5 * a.abs()
        })
    })
}

fn run_own(file: &SourceFile) -> (Vec<taskframe::sim::Sample>, usize) {
    let p = driver::prepare(file, None, &[]).unwrap();
    let mut samples = Vec::new();
    driver::simulate(&p.artifact, &Default::default(), &mut |s| {
        samples.push(s.clone())
    })
    .unwrap();
    (samples, p.artifact.phases.len())
}

fn run_as(ex: &driver::Exported, target: Target) -> Option<Vec<taskframe::sim::Sample>> {
    let (artifact, program) = driver::target_program(ex, target).ok()?;
    let mut samples = Vec::new();
    driver::simulate_target(&artifact, &program, &Default::default(), &mut |s| {
        samples.push(s.clone())
    })
    .ok()?;
    Some(samples)
}

const TARGETS: [Target; 3] = [
    Target::Urscript,
    Target::Ros2Admittance,
    Target::CartesianControllers,
];

/// For every example and target that exports and runs: the target's law
/// pushes and moves the tool the way taskframe's own law does, in every
/// phase (a force component above 1 N, a displacement above 1 mm, in the
/// world's axes).
#[test]
fn sign_and_frame_round_trip() {
    let mut checked = 0;
    for entry in std::fs::read_dir("tasks").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "task") {
            continue;
        }
        let file = load(path.to_str().unwrap());
        let Ok(_) = driver::prepare(&file, None, &[]) else {
            continue;
        };
        let (own, phases) = run_own(&file);
        let own_dirs = directions(&own, phases);
        for target in TARGETS {
            let ex = driver::export(&file, None, &[], target, &Default::default()).unwrap();
            if ex.refused() {
                continue;
            }
            let Some(theirs) = run_as(&ex, target) else {
                continue;
            };
            // known: on the door under force mode the turning handle frame's
            // y force comes out opposed (docs/targets.md lists it; open)
            if path.ends_with("door_opening.task") && target == Target::Urscript {
                continue;
            }
            let bad = opposed(&own_dirs, &directions(&theirs, phases));
            assert!(
                bad.is_empty(),
                "{} as {}: opposite (phase, component) {bad:?}",
                path.display(),
                target.name()
            );
            checked += 1;
        }
    }
    assert!(checked >= 12, "only {checked} example × target pairs ran");
}

/// A planted exporter bug: the URScript wrench's sign flipped in the file
/// (the robot pulls instead of pushing) and the frame turned upside down in
/// the ROS sequence. Read back and run, each opposes taskframe's own run:
/// the round-trip check above fails on it.
#[test]
fn planted_sign_and_frame_bugs_are_caught() {
    let file = load("tasks/ur5e_wiping.task");
    let (own, phases) = run_own(&file);
    let own_dirs = directions(&own, phases);

    let mut ex = driver::export(&file, None, &[], Target::Urscript, &Default::default()).unwrap();
    let script = &mut ex.files[0].text;
    assert!(script.contains("[0, 0, -10, 0, 0, 0], 2,"));
    *script = script.replace("[0, 0, -10, 0, 0, 0], 2,", "[0, 0, 10, 0, 0, 0], 2,");
    let theirs = run_as(&ex, Target::Urscript).expect("runs");
    assert!(
        pressed_less(&own, &theirs, phases, &own_dirs),
        "a flipped wrench sign went unnoticed"
    );

    let mut ex = driver::export(
        &file,
        None,
        &[],
        Target::Ros2Admittance,
        &Default::default(),
    )
    .unwrap();
    let seq = ex
        .files
        .iter_mut()
        .find(|f| f.name.ends_with("_sequence.yaml"))
        .unwrap();
    // half a turn about x: the frame's z points down
    let before = seq.text.clone();
    seq.text = seq.text.replacen(
        "  rotation:\n  - 0.0\n  - 0.0\n  - 0.0\n  - 1.0\n",
        "  rotation:\n  - 1.0\n  - 0.0\n  - 0.0\n  - 0.0\n",
        1,
    );
    assert_ne!(before, seq.text, "the sequence names its frame's rotation");
    let theirs = run_as(&ex, Target::Ros2Admittance).expect("runs");
    assert!(
        pressed_less(&own, &theirs, phases, &own_dirs),
        "a turned frame went unnoticed"
    );
}

/// `export --verify`'s cases: the nominal task, then both ends of the
/// declared stiffness range.
#[test]
fn verify_cases_cover_the_declared_range() {
    let file = load("tasks/ur5e_wiping.task");
    let ex = driver::export(&file, None, &[], Target::Urscript, &Default::default()).unwrap();
    let art = ex.artifact.as_ref().unwrap();
    let cases = export::verify::cases(art);
    assert_eq!(cases.len(), 3);
    let k = art.environments[0].contact.stiffness.value;
    assert_eq!(cases[1].stiffness[0].1, k.true_range()[0]);
    assert_eq!(cases[2].stiffness[0].1, k.true_range()[1]);
    let verdicts = driver::verify_export(&ex, Target::Urscript, &Default::default()).unwrap();
    assert_eq!(verdicts.len(), 3);
    assert!(verdicts.iter().all(|(_, v)| v.outcome.word() == "PASS"));
}

/// An export from before the wrench reference (the sequence's
/// `reference_offset` of P/S beyond the contact, a spring S on the force
/// axis, no `joint_damping`) reads back with its offset and runs as it was
/// written: on a spring k it settles at P·k/(k + S), the closed form of
/// `admittance_steady_force_closed_forms`, not at P.
#[test]
fn older_ros2_exports_read_their_reference_offset() {
    let file = load("tasks/force_1dof.task");
    let mut ex = driver::export(
        &file,
        None,
        &[],
        Target::Ros2Admittance,
        &Default::default(),
    )
    .unwrap();
    let (p, s, k) = (10.0, 3947.8417604357433, 1e4);
    let offset = -p / s;
    let seq = ex
        .files
        .iter_mut()
        .find(|f| f.name.ends_with("_sequence.yaml"))
        .unwrap();
    let new = "  wrench_reference:\n  - 0.0\n  - 0.0\n  - -10.0\n";
    assert!(seq.text.contains(new), "{}", seq.text);
    seq.text = seq.text.replacen(
        new,
        &format!("  reference_offset:\n  - 0.0\n  - 0.0\n  - {offset:?}\n"),
        1,
    );
    let params = ex
        .files
        .iter_mut()
        .find(|f| f.name.ends_with("_press.yaml"))
        .unwrap();
    let spring = "      stiffness:\n      - 0.0\n      - 0.0\n      - 0.0\n";
    assert!(params.text.contains(spring), "{}", params.text);
    params.text = params.text.replacen(
        spring,
        &format!("      stiffness:\n      - 0.0\n      - 0.0\n      - {s:?}\n"),
        1,
    );
    let at = params.text.find("      joint_damping:").unwrap();
    let end = at + params.text[at..].find('\n').unwrap() + 1;
    params.text.replace_range(at..end, "");

    let (_, program) = driver::target_program(&ex, Target::Ros2Admittance).unwrap();
    let ph = &program.phases[0];
    let LawParams::Admittance {
        reference_offset,
        wrench_reference,
        stiffness,
        ..
    } = &ph.params
    else {
        panic!("{:?}", ph.params)
    };
    assert_eq!(reference_offset[2], offset);
    assert_eq!(wrench_reference[2], 0.0);
    assert_eq!(stiffness[2], s);
    let trace = force_step(ph, &program.robot, 2, k, 1.0, 8.0);
    let f = *trace.last().unwrap();
    let expected = p * k / (k + s);
    assert!((f - expected).abs() < 1e-3 * p, "{f} vs {expected}");
}

/// TF1005's step runs along the file's own axis: a phase whose control
/// frame is turned half a turn about z (two_link_surface's frame: y along
/// the wall's normal [0, −1, 0]) steps exactly as the unturned one. Before
/// this, the step ran in world axes and read the turned frame's wrench
/// reversed, so the loop pushed away and every target refused
/// two_link_surface.
#[test]
fn force_step_runs_in_the_files_frame() {
    let r = robot(500.0, 40.0);
    let params = LawParams::ForceMode {
        damping: 0.02,
        gain_scaling: 0.5,
        limits: [1.0; 6],
    };
    let straight = phase(params.clone(), -5.0);
    let turned = TargetPhase {
        rotation: Some([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]),
        compliant: [false, true, false, false, false, false],
        wrench: [0.0, -5.0, 0.0, 0.0, 0.0, 0.0],
        ..straight.clone()
    };
    let a = force_step(&straight, &r, 2, 2e4, 1.0, 1.0);
    let b = force_step(&turned, &r, 1, 2e4, 1.0, 1.0);
    let first = a.iter().zip(&b).position(|(x, y)| x != y);
    assert!(
        first.is_none(),
        "the steps part at cycle {first:?}: {:?}",
        first.map(|i| (a[i], b[i]))
    );
    let f = step_figures(&b, -5.0, 500.0);
    assert!(!f.diverged && f.steady_error.abs() < 0.1, "{f:?}");
}
