//! The export targets' own laws (`run --as`, TF1005, `export`'s verification):
//! closed forms of the 1-DOF loops, the parameters derived from the task,
//! and the sign and frame round trip of every example against
//! `taskframe run`.

mod support;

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
        wrench_ramps: Vec::new(),
        twist_ramps: Vec::new(),
        path: None,
        params,
        release: None,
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
        reference_frame: None,
    }
}

/// Servo ticks per 2 ms cycle under FZI's law (its servo sampled at 8 kHz,
/// [`taskframe::model::target::FZI_SERVO_RATE_HZ`]).
const FZI_TICKS_500: usize = 16;

#[test]
fn servo_ticks_follow_the_sampling_rate() {
    use taskframe::model::target::LawKind;
    assert_eq!(LawKind::Compliance.servo_ticks(500.0), FZI_TICKS_500);
    assert_eq!(LawKind::Compliance.servo_ticks(1000.0), 8);
    assert_eq!(LawKind::Admittance.servo_ticks(1000.0), 2);
    assert_eq!(LawKind::ForceMode.servo_ticks(500.0), 4);
    assert_eq!(LawKind::ForceControl.servo_ticks(250.0), 8);
    // a cycle slower than the servo's sampling is not sampled less than once
    assert_eq!(LawKind::Admittance.servo_ticks(5000.0), 1);
    assert_eq!(LawKind::Admittance.servo_ticks(1500.0), 2);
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

/// An independent 1-DOF model of a target's loop on the robot, written
/// from the documented laws (src/sim/target.rs's module doc), not from the
/// code: the tool (mass `m`) on a spring k (the environment exerts −k x),
/// a position servo sampled `ticks` times per cycle
/// (a = 3ω²e + 3ω(v_c − ẋ) + ω³∫e on the mass, e = x_c − X, X the
/// trapezoidal integral of ẋ), the
/// plant integrated by semi-implicit Euler at 16 steps per servo tick, and
/// the law `cycle(f, X) -> (x_c, v_c)` run every `ticks`-th tick on the
/// wrench sensed one cycle earlier (zero before the first). Returns −k x at
/// each cycle.
#[allow(clippy::too_many_arguments)]
fn reference_loop(
    ticks: usize,
    rate_hz: f64,
    servo_hz: f64,
    k: f64,
    m: f64,
    duration: f64,
    mut cycle: impl FnMut(f64, f64) -> (f64, f64),
) -> Vec<f64> {
    let dt = 1.0 / (ticks as f64 * rate_hz);
    let w = 2.0 * std::f64::consts::PI * servo_hz;
    let (mut x, mut v) = (0.0, 0.0);
    let (mut big_x, mut last_v) = (0.0, None::<f64>);
    let (mut x_c, mut v_c, mut integral) = (0.0, 0.0, 0.0);
    let mut earlier: Option<f64> = None;
    let mut out = Vec::new();
    for tick in 0..(duration / dt).ceil() as usize {
        let f = -k * x;
        if let Some(lv) = last_v {
            big_x += 0.5 * (lv + v) * dt;
        }
        last_v = Some(v);
        if tick % ticks == 0 {
            out.push(f);
            let delayed = earlier.replace(f).unwrap_or(0.0);
            (x_c, v_c) = cycle(delayed, big_x);
        }
        let e = x_c - big_x;
        integral += e * dt;
        let u = m * (3.0 * w * w * e + 3.0 * w * (v_c - v) + w * w * w * integral);
        let h = dt / 16.0;
        for _ in 0..16 {
            v += (u - k * x) / m * h;
            x += v * h;
        }
        if !x.is_finite() || x.abs() > 1.0 {
            out.push(f64::INFINITY);
            break;
        }
    }
    out
}

/// The largest difference between two force traces, relative to the
/// larger's peak (infinite when one diverged and the other did not, or
/// their lengths differ).
fn trace_gap(a: &[f64], b: &[f64]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    let peak = a.iter().chain(b).fold(0.0f64, |p, f| p.max(f.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| if x == y { 0.0 } else { (x - y).abs() })
        .fold(0.0, f64::max)
        / peak.max(1e-12)
}

/// FZI's forward-dynamics step written from its source (one iteration:
/// e = W + F − stiffness·0, u = s p e, x_m ← X + h v, v ← 0.9 (v + h u/m),
/// m = 1 kg tip + link_mass, h = 0.02 s; x_c = x_m, v_c its rate over T).
fn fzi_cycle(p: f64, w: f64, link_mass: f64, t: f64) -> impl FnMut(f64, f64) -> (f64, f64) {
    let (mut vm, mut last) = (0.0, 0.0);
    move |f, big_x| {
        let u = p * (w + f);
        let xm = big_x + vm * 0.02;
        vm = 0.9 * (vm + 0.02 * u / (1.0 + link_mass));
        let v_c = (xm - last) / t;
        last = xm;
        (xm, v_c)
    }
}

fn compliance(p: f64) -> LawParams {
    LawParams::Compliance {
        stiffness: [0.0; 6],
        p: [p; 6],
        d: [0.0; 6],
        error_scale: 1.0,
        iterations: 1,
        link_mass: 0.1,
        target_wrench: None,
    }
}

/// FZI's forward-dynamics step x ← x + h v, v ← 0.9 (v − h s p k x/m) has
/// the characteristic polynomial z² − 1.9 z + 0.9 (1 + s p k h²/m): |det| < 1
/// needs s p k h²/m < 1/9 (and the other Jury conditions hold below it).
/// On k = 2e4 N/m with m = 1.1 kg, h = 0.02 s and s = 1 the limit is
/// p = 1.1/(9·2e4·4e-4) = 0.01528 (the "p at most about 0.015").
/// On the robot the servo's lag and one cycle of delay lower the threshold:
/// `force_step`'s loop agrees with the independent [`reference_loop`] step
/// by step, and the threshold bisected on each (divergence, or a ripple
/// above half the setpoint in the last 0.3 s) is the same and below the
/// step's own limit.
#[test]
fn compliance_stability_threshold() {
    let (k, m, h): (f64, f64, f64) = (2e4, 1.1, 0.02);
    let p_limit = m / (9.0 * k * h * h);
    assert!((p_limit - 0.015278).abs() < 1e-5);
    let r = robot(500.0, 60.0);
    let ours = |p: f64| force_step(&phase(compliance(p), -10.0), &r, 2, k, 1.0, 3.0);
    let theirs = |p: f64| {
        reference_loop(
            FZI_TICKS_500,
            500.0,
            60.0,
            k,
            1.0,
            3.0,
            fzi_cycle(p, -10.0, 0.1, 0.002),
        )
    };
    for q in [0.05, 0.1, 0.2, 0.5] {
        let gap = trace_gap(&ours(q * p_limit), &theirs(q * p_limit));
        assert!(
            gap < 1e-9,
            "p = {q}·limit: the traces part by {gap} of their peak"
        );
    }
    let unstable = |trace: Vec<f64>| {
        let f = step_figures(&trace, -10.0, 500.0);
        f.diverged || f.ripple > 5.0
    };
    let bisect = |run: &dyn Fn(f64) -> Vec<f64>| {
        assert!(unstable(run(1.25 * p_limit)));
        assert!(!unstable(run(0.05 * p_limit)));
        let (mut lo, mut hi) = (0.05, 1.25);
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            if unstable(run(mid * p_limit)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        lo
    };
    let (a, b) = (bisect(&ours), bisect(&theirs));
    assert!(
        (a - b).abs() < 1e-5,
        "thresholds {a} and {b} of the step's limit"
    );
    assert!(a < 1.0, "the servo and the delay lower the threshold: {a}");
}

/// ros2's admittance rule written from `admittance_rule_impl.hpp` for one
/// axis: F̄ ← α (F + W) + (1 − α) F̄, a = (F̄ − 2ζ√(M S) v − S (X − x_r))/M
/// − c v, v ← v + a T, p ← p + v T; x_c = x_r + p, v_c = v.
fn admittance_cycle(
    (mass, s, zeta, c, alpha): (f64, f64, f64, f64, f64),
    w: f64,
    x_r: f64,
    t: f64,
) -> impl FnMut(f64, f64) -> (f64, f64) {
    let (mut filtered, mut v, mut p) = (0.0, 0.0, 0.0);
    move |f, big_x| {
        filtered = alpha * (f + w) + (1.0 - alpha) * filtered;
        let d = 2.0 * zeta * (mass * s).sqrt();
        let a = (filtered - d * v - s * (big_x - x_r)) / mass - c * v;
        v += a * t;
        p += v * t;
        (x_r + p, v)
    }
}

/// The admittance rule under `force_step` agrees step by step with the
/// independent [`reference_loop`] on the derived force_1dof parameters
/// (M = k̂/λ², S = 0, the force on the wrench reference, a filter) across
/// the declared stiffness range, and with the old mapping (a spring S and
/// an offset reference); both settle at their closed forms (P, and
/// P·k/(k + S)).
#[test]
fn admittance_rule_matches_an_independent_model() {
    let r = robot(1000.0, 30.0);
    let p = 10.0;
    let lambda = 2.0 * std::f64::consts::PI * 10.0;
    let c = export::plan::Contact {
        k_hat: 1e4,
        k_lo: 5e3,
        k_hi: 2e4,
    };
    let (mass, damping) = export::derive::admittance(lambda, 1.0, &c);
    let alpha = 0.6;
    for k in [c.k_lo, c.k_hat, c.k_hi] {
        let params = LawParams::Admittance {
            mass: [mass; 6],
            stiffness: [0.0; 6],
            damping_ratio: [1.0; 6],
            selected: [false, false, true, false, false, false],
            joint_damping: damping,
            filter_coefficient: alpha,
            wrench_reference: [0.0, 0.0, -p, 0.0, 0.0, 0.0],
            reference_offset: [0.0; 6],
            reference_frame: None,
        };
        let ours = force_step(&phase(params, -p), &r, 2, k, 1.0, 3.0);
        let theirs = reference_loop(
            2,
            1000.0,
            30.0,
            k,
            1.0,
            3.0,
            admittance_cycle((mass, 0.0, 1.0, damping, alpha), -p, 0.0, 0.001),
        );
        let gap = trace_gap(&ours, &theirs);
        assert!(
            gap < 1e-9,
            "k = {k}: the traces part by {gap} of their peak"
        );
        let end = *theirs.last().unwrap();
        assert!((end - p).abs() < 2e-3 * p, "k = {k}: settles at {end}");
    }
    let (s, k) = (3947.8417604357433, 1e4);
    let ours = force_step(
        &phase(admittance(s, -p / s, 0.0, 5.0), -p),
        &r,
        2,
        k,
        1.0,
        6.0,
    );
    let theirs = reference_loop(
        2,
        1000.0,
        30.0,
        k,
        1.0,
        6.0,
        admittance_cycle((1.0, s, 1.0, 5.0, 1.0), 0.0, -p / s, 0.001),
    );
    assert!(trace_gap(&ours, &theirs) < 1e-9);
    let end = *theirs.last().unwrap();
    assert!((end - p * k / (k + s)).abs() < 1e-3 * p, "{end}");
}

/// The derived UR parameters meet their design. Per unit time the modelled
/// law v ← (1 − d) v + g T (F + W)/M is the mass M/g with the viscous
/// damping (M/g) d/T on the contact spring k: for the (d, g) derived, that
/// continuous loop has ω_n = λ at k̂ and ζ = 1.3 ζ_task at k_hi. The
/// sampled law itself (z² − (2 − d − g k T²/M) z + (1 − d) = 0, s = ln z / T)
/// departs from the continuous model as d grows: at d ≈ 0.23 (ζ_task = 0.5,
/// λT = 0.13) its ω_n at k̂ is 7 % above λ and its ζ at k_hi 6 % above the
/// design: it is more damped than designed, not less.
#[test]
fn derived_force_mode_parameters() {
    let c = export::plan::Contact {
        k_hat: 1e4,
        k_lo: 5e3,
        k_hi: 2e4,
    };
    let (m, t) = (2.0, 1.0 / 500.0);
    let lambda = 2.0 * std::f64::consts::PI * 10.0;
    // underdamped at k̂ too (ζ(k̂) = 1.3 ζ √(k_hi/k̂) < 1)
    for zeta in [0.3, 0.5] {
        let (d, g) = export::derive::force_mode(lambda, zeta, m, 500.0, &c);
        assert!(
            (0.0..1.0).contains(&d) && (0.0..=2.0).contains(&g),
            "{d} {g}"
        );
        // the continuous loop: (M/g) ẍ + (M/g)(d/T) ẋ + k x = W
        let (mass, b) = (m / g, m / g * d / t);
        let continuous = |k: f64| ((k / mass).sqrt(), b / (2.0 * (k * mass).sqrt()));
        let (wn, _) = continuous(c.k_hat);
        assert!((wn / lambda - 1.0).abs() < 1e-12, "ω_n = {wn}");
        let (_, z_hi) = continuous(c.k_hi);
        assert!((z_hi / (1.3 * zeta) - 1.0).abs() < 1e-12, "ζ = {z_hi}");
        // the sampled law's poles (underdamped at these ζ)
        let pole = |k: f64| {
            let bb = 2.0 - d - g * k * t * t / m;
            let disc = bb * bb - 4.0 * (1.0 - d);
            assert!(disc < 0.0, "ζ {zeta}, k {k}: an underdamped pair");
            let (re, im) = (bb / 2.0, (-disc).sqrt() / 2.0);
            let (sr, si) = ((re * re + im * im).sqrt().ln() / t, im.atan2(re) / t);
            let wn = (sr * sr + si * si).sqrt();
            (wn, -sr / wn)
        };
        let (wn, _) = pole(c.k_hat);
        assert!(
            (wn / lambda - 1.0).abs() < 0.08,
            "ζ {zeta}: sampled ω_n {wn}"
        );
        let (_, z_hi) = pole(c.k_hi);
        let ratio = z_hi / (1.3 * zeta);
        assert!(
            (1.0..1.08).contains(&ratio),
            "ζ {zeta}: sampled ζ at k_hi {z_hi}"
        );
    }
}

/// `file` exported to `target` with the default options.
fn export_to(file: &SourceFile, target: Target) -> driver::Exported {
    driver::export(file, None, &[], target, &Default::default()).unwrap()
}

/// The export's file whose name ends with `suffix`.
fn exported_file<'a>(ex: &'a mut driver::Exported, suffix: &str) -> &'a mut export::Output {
    ex.files
        .iter_mut()
        .find(|f| f.name.ends_with(suffix))
        .unwrap_or_else(|| panic!("no file `*{suffix}` in the export"))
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

/// The servo's sampling is the simulation's resolution, not a robot's
/// parameter, and it is fine enough: with the servo sampled 8× more often
/// and 8× the plant steps (`Options::refine`), every example that a target
/// exports keeps its verdict and every expectation its side of the limit.
/// Under the laws that integrate their own reference (UR's force mode and
/// ros2's admittance rule, servo at 2 kHz) each measured value of a run that
/// passes moves by at most 2.5 % of itself plus 1 % of its limit (a run that
/// fails far outside a limit, as the door under UR's force mode fighting
/// the hinge at 22-24 N of a 3 N bound, is held to its verdict). Under
/// FZI's law (8 kHz) the
/// values move more (its loop closes through the servo: the steady force
/// error on the blackboard moves by about 10 %), and the test holds the
/// verdicts only; at 4 kHz the peg's and the blackboard's verdicts were not
/// converged.
#[test]
fn servo_sampling_is_converged() {
    let fine = taskframe::sim::Options {
        refine: 8,
        ..Default::default()
    };
    let mut compared = 0;
    for path in support::task_files("tasks") {
        let file = support::read(path.to_str().unwrap());
        if driver::prepare(&file, None, &[]).is_err() {
            continue;
        }
        for target in TARGETS {
            let ex = export_to(&file, target);
            if ex.diagnostics.iter().any(|d| d.is_error()) {
                continue;
            }
            let Ok((artifact, program)) = driver::target_program(&ex, target) else {
                continue;
            };
            let run = |opts: &taskframe::sim::Options| {
                driver::simulate_target(&artifact, &program, opts, &mut |_| {})
                    .ok()
                    .map(|r| r.verdict)
            };
            let (Some(a), Some(b)) = (run(&Default::default()), run(&fine)) else {
                continue;
            };
            let what = format!("{} as {}", path.display(), target.name());
            assert_eq!(a.outcome, b.outcome, "{what}");
            for (x, y) in a.expectations.iter().zip(&b.expectations) {
                assert_eq!(x.passed, y.passed, "{what}: `{}`", x.text);
                if target == Target::CartesianControllers || a.outcome.word() != "PASS" {
                    continue;
                }
                if let (Some(u), Some(v)) = (x.measured, y.measured) {
                    let limit = x.limit.unwrap_or(0.0).abs();
                    let allowed = 0.025 * u.abs().max(v.abs()) + 0.01 * limit;
                    assert!(
                        (u - v).abs() <= allowed + 1e-12,
                        "{what}: `{}` measured {u} and, finer, {v}",
                        x.text
                    );
                }
            }
            compared += 1;
        }
    }
    assert!(compared >= 20, "only {compared} example runs compared");
}

/// For every example and target that exports and runs: the target's law
/// pushes and moves the tool the way taskframe's own law does, in every
/// phase (a force component above 1 N, a displacement above 1 mm, in the
/// world's axes).
#[test]
fn sign_and_frame_round_trip() {
    let mut checked = 0;
    for path in support::task_files("tasks") {
        let file = support::read(path.to_str().unwrap());
        let Ok(_) = driver::prepare(&file, None, &[]) else {
            continue;
        };
        let (own, phases) = run_own(&file);
        let own_dirs = directions(&own, phases);
        for target in TARGETS {
            let ex = export_to(&file, target);
            if ex.refused() {
                continue;
            }
            let Some(theirs) = run_as(&ex, target) else {
                continue;
            };
            // known, and not a sign error: under force mode the door's run
            // rings (fy swings ±50 N, |fx| reaches the 30 N abort at 0.34 s),
            // so its per-phase directions are noise. The servo, a triple pole
            // tuned on the tool's 1.5 kg estimate, drives the door (10 kg,
            // m/3 = 3.3 kg at the handle) through the 5e4 N/m grip, whose
            // 19 Hz resonance lies under the 30 Hz servo (docs/targets.md)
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
    let file = support::read("tasks/ur5e_wiping.task");
    let (own, phases) = run_own(&file);
    let own_dirs = directions(&own, phases);

    let mut ex = export_to(&file, Target::Urscript);
    let script = &mut ex.files[0].text;
    assert!(script.contains("[0, 0, -10, 0, 0, 0], 2,"));
    *script = script.replace("[0, 0, -10, 0, 0, 0], 2,", "[0, 0, 10, 0, 0, 0], 2,");
    // the release after the phase ramps from the same (flipped) wrench
    assert!(script.contains("-10 + (0 - -10) * tf_ramp("));
    *script = script.replace("-10 + (0 - -10) * tf_ramp(", "10 + (0 - 10) * tf_ramp(");
    let theirs = run_as(&ex, Target::Urscript).expect("runs");
    assert!(
        pressed_less(&own, &theirs, phases, &own_dirs),
        "a flipped wrench sign went unnoticed"
    );

    let mut ex = export_to(&file, Target::Ros2Admittance);
    let seq = exported_file(&mut ex, "_sequence.yaml");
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
    let file = support::read("tasks/ur5e_wiping.task");
    let ex = export_to(&file, Target::Urscript);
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
    let file = support::read("tasks/force_1dof.task");
    let mut ex = export_to(&file, Target::Ros2Admittance);
    let (p, s, k) = (10.0, 3947.8417604357433, 1e4);
    let offset = -p / s;
    let seq = exported_file(&mut ex, "_sequence.yaml");
    let new = "  wrench_reference:\n  - 0.0\n  - 0.0\n  - -10.0\n";
    assert!(seq.text.contains(new), "{}", seq.text);
    seq.text = seq.text.replacen(
        new,
        &format!("  reference_offset:\n  - 0.0\n  - 0.0\n  - {offset:?}\n"),
        1,
    );
    let params = exported_file(&mut ex, "_press.yaml");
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

/// A run's force figures on its main force axis: the phase and translational
/// axis whose setpoint (at the phase's last sample) is largest; the steady
/// error is the mean of the true force minus that setpoint over the phase's
/// last tenth, the overshoot the peak beyond the setpoint as a fraction of
/// it, the settling time the phase time after which the force stays within
/// 5 % of the setpoint to the phase's end (none when it ends outside).
#[derive(Clone, Copy, Debug)]
struct ForceFigures {
    steady: f64,
    overshoot: f64,
    settle: Option<f64>,
}

fn force_figures(samples: &[taskframe::sim::Sample]) -> Option<(usize, usize, ForceFigures)> {
    let mut best: Option<(usize, usize, f64)> = None;
    let phases = samples.iter().map(|s| s.phase).max()? + 1;
    for phase in 0..phases {
        let Some(last) = samples.iter().rev().find(|s| s.phase == phase) else {
            continue;
        };
        for axis in 0..3 {
            let sp = last.setpoint_wrench[axis];
            // the largest setpoint; of equal ones the later phase (a hold
            // after its rise)
            if sp.abs() > 0.1 && best.is_none_or(|(_, _, b)| sp.abs() >= b.abs()) {
                best = Some((phase, axis, sp));
            }
        }
    }
    let (phase, axis, sp) = best?;
    let run: Vec<_> = samples.iter().filter(|s| s.phase == phase).collect();
    let tail = &run[run.len() - (run.len() / 10).max(1)..];
    let steady = tail.iter().map(|s| s.wrench_true[axis] - sp).sum::<f64>() / tail.len() as f64;
    let peak = run
        .iter()
        .map(|s| s.wrench_true[axis] * sp.signum())
        .fold(f64::NEG_INFINITY, f64::max);
    let outside = run
        .iter()
        .rposition(|s| (s.wrench_true[axis] - sp).abs() > 0.05 * sp.abs());
    let settle = match outside {
        None => Some(0.0),
        Some(i) if i + 1 == run.len() => None,
        Some(i) => Some(run[i + 1].phase_time),
    };
    Some((
        phase,
        axis,
        ForceFigures {
            steady,
            overshoot: ((peak - sp.abs()) / sp.abs()).max(0.0),
            settle,
        },
    ))
}

/// One table row: the law, the verdict, `--verify`'s cases, the figures
/// (a force error in N to the mN, the overshoot to 0.1 %, the settling
/// time to the ms).
fn table_row(
    example: &str,
    law: &str,
    verdict: &str,
    verify: &str,
    figures: Option<(String, ForceFigures)>,
) -> String {
    let (axis, steady, over, settle) = match figures {
        Some((axis, f)) => (
            axis,
            // a steady error that rounds to zero is 0.000, not −0.000
            format!(
                "{:.3} N",
                if f.steady.abs() < 5e-4 { 0.0 } else { f.steady }
            ),
            format!("{:.1} %", 100.0 * f.overshoot),
            f.settle.map_or("—".into(), |t| format!("{t:.3} s")),
        ),
        None => ("—".into(), "—".into(), "—".into(), "—".into()),
    };
    format!("| {example} | {law} | {verdict} | {verify} | {axis} | {steady} | {over} | {settle} |")
}

/// The README's table of every example under taskframe's own law and under
/// each target's, rebuilt from runs: each row's verdict, `export --verify`'s
/// cases (nominal, then k_E at both ends of its declared range) and the
/// force figures of [`force_figures`]. Verdicts and refusals must match the
/// README exactly and the figures within 10 % (plus 0.01 N, 0.5 % and
/// 0.01 s): a run that changes fails here with the table to paste.
#[test]
fn readme_table_of_the_examples_under_each_law() {
    let (mut rows, mut others) = (Vec::new(), Vec::new());
    for path in support::task_files("tasks") {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let file = support::read(path.to_str().unwrap());
        if driver::prepare(&file, None, &[]).is_err() {
            others.push(format!("{name} (declares several tasks)"));
            continue;
        }
        let mut refusals = Vec::new();
        let prepared = driver::prepare(&file, None, &[]).unwrap();
        let phase_names: Vec<String> = prepared
            .artifact
            .phases
            .iter()
            .map(|p| p.name.clone())
            .collect();
        let figures = |s: &[taskframe::sim::Sample]| {
            force_figures(s).map(|(ph, ax, f)| {
                (
                    format!("f{} in `{}`", ["x", "y", "z"][ax], phase_names[ph]),
                    f,
                )
            })
        };
        let mut own = Vec::new();
        let verdict = driver::simulate(&prepared.artifact, &Default::default(), &mut |s| {
            own.push(s.clone())
        })
        .unwrap()
        .verdict
        .outcome
        .word();
        let mut block = vec![table_row(&name, "own", verdict, "—", figures(&own))];
        let mut ran_any = false;
        for target in TARGETS {
            let ex = export_to(&file, target);
            if let Some(d) = ex.diagnostics.iter().find(|d| d.is_error()) {
                refusals.push(format!("{} {}", target.name(), d.code.0));
                block.push(table_row(
                    &name,
                    target.name(),
                    &format!("refused {}", d.code.0),
                    "—",
                    None,
                ));
                continue;
            }
            let Ok((artifact, program)) = driver::target_program(&ex, target) else {
                refusals.push(format!("{} not simulated", target.name()));
                block.push(table_row(&name, target.name(), "not simulated", "—", None));
                continue;
            };
            let mut samples = Vec::new();
            let run = driver::simulate_target(&artifact, &program, &Default::default(), &mut |s| {
                samples.push(s.clone())
            });
            let Ok(run) = run else {
                refusals.push(format!("{} not simulated", target.name()));
                block.push(table_row(&name, target.name(), "not simulated", "—", None));
                continue;
            };
            ran_any = true;
            // what `taskframe export` does: verify, and refuse at the first
            // failing case (TF1006)
            let verify = match driver::export_verified(
                &file,
                None,
                &[],
                target,
                &Default::default(),
                &Default::default(),
            ) {
                Ok((verified, v)) => {
                    let cases = export::verify::cases(&artifact).len();
                    let passed = v.iter().filter(|(_, v)| v.outcome.word() == "PASS").count();
                    let at = ["nominal", "k_lo", "k_hi"];
                    let tf1006 = verified.diagnostics.iter().any(|d| d.code.0 == "TF1006");
                    assert_eq!(tf1006, passed < cases, "{name} {}", target.name());
                    if passed == cases {
                        format!("writes ({passed}/{cases} pass)")
                    } else {
                        format!(
                            "refused TF1006 at {} ({passed}/{cases} pass)",
                            at[v.len() - 1]
                        )
                    }
                }
                Err(e) => format!("error: {e}"),
            };
            block.push(table_row(
                &name,
                target.name(),
                run.verdict.outcome.word(),
                &verify,
                figures(&samples),
            ));
        }
        if ran_any {
            rows.extend(block);
        } else {
            others.push(format!("{name} ({})", refusals.join(", ")));
        }
    }
    let table = format!(
        "| example | law | verdict | `export` | force | steady error | overshoot | settle (5 %) |\n|---|---|---|---|---|---|---|---|\n{}\n\nRun under no target: {}.\n",
        rows.join("\n"),
        others.join("; ")
    );
    let readme = std::fs::read_to_string("README.md").unwrap();
    let marker = "<!-- examples × laws: tests/targets.rs -->\n";
    let ok = readme.find(marker).is_some_and(|s| {
        let theirs: Vec<&str> = readme[s + marker.len()..]
            .lines()
            .take(table.lines().count())
            .collect();
        let ours: Vec<&str> = table.lines().collect();
        theirs.len() == ours.len() && theirs.iter().zip(&ours).all(|(a, b)| cells_agree(a, b))
    });
    assert!(
        ok,
        "README.md's table differs from the runs; the runs give:\n\n{table}"
    );
}

/// Two table rows agree: the same words, and numbers within 10 % plus a
/// small absolute slack.
fn cells_agree(a: &str, b: &str) -> bool {
    let (ca, cb): (Vec<&str>, Vec<&str>) = (a.split('|').collect(), b.split('|').collect());
    ca.len() == cb.len()
        && ca.iter().zip(&cb).all(|(x, y)| {
            let (x, y) = (x.trim(), y.trim());
            let num = |s: &str| {
                let mut it = s.split(' ');
                let v = it.next()?.parse::<f64>().ok()?;
                Some((v, it.next().unwrap_or("").to_string()))
            };
            match (num(x), num(y)) {
                (Some((u, ux)), Some((v, vx))) if ux == vx => {
                    let slack = match ux.as_str() {
                        "N" => 0.01,
                        "%" => 0.5,
                        _ => 0.01,
                    };
                    (u - v).abs() <= 0.1 * u.abs().max(v.abs()) + slack
                }
                _ => x == y,
            }
        })
}

/// A phase's ramps reach the target's law. impedance_wall drives its
/// impedance reference with vz = ramp(−10 mm/s, 0, 2 s): 10 mm down from
/// 5 mm above the wall, so at rest K_P (x_d − x) = k_E (−x) gives the
/// series spring's F = K_P k_E/(K_P + k_E) · 5 mm = 400·2e4/20400 · 5 mm
/// = 1.9608 N (7-5), under ros2's admittance rule and FZI's solver as under
/// taskframe's own law. Before the sequence's `twist_ramps` were read the
/// reference never moved and the force stayed 0.
#[test]
fn twist_ramps_drive_the_target_law() {
    let file = support::read("tasks/impedance_wall.task");
    let expected = 400.0 * 2e4 / (400.0 + 2e4) * 0.005;
    for target in [Target::Ros2Admittance, Target::CartesianControllers] {
        let ex = export_to(&file, target);
        let (_, program) = driver::target_program(&ex, target).unwrap();
        let r = &program.phases[0].twist_ramps;
        assert_eq!(r.len(), 1, "{r:?}");
        assert_eq!(
            (r[0].axis, r[0].from, r[0].to, r[0].duration),
            (2, -0.01, 0.0, 2.0)
        );
        let samples = run_as(&ex, target).expect("runs");
        let f = samples.last().unwrap().wrench_true[2];
        assert!(
            (f / expected - 1.0).abs() < 0.01,
            "{}: final fz {f} vs {expected}",
            target.name()
        );
    }
}

/// A ramped force setpoint, fz = ramp(2 N, 10 N, 0.5 s), is read back from
/// URScript's `a + (b - a) * tf_ramp(tf_t, d)` and from the sequence's
/// `wrench_ramps` as the wrench the robot applies (−2 → −10 N over 0.5 s),
/// and under each law the contact force follows it: rising through the
/// ramp and never more than 0.5 N ahead of it (a step to 10 N, what the
/// law ran before the ramps were read, is far ahead at 0.1 s), and at 10 N
/// at the end.
#[test]
fn wrench_ramps_drive_the_target_law() {
    let text = std::fs::read_to_string("tasks/force_1dof.task")
        .unwrap()
        .replace("fz = 10 N", "fz = ramp(2 N, 10 N, 0.5 s)");
    assert!(text.contains("ramp(2 N"), "force_1dof commands fz = 10 N");
    let file = SourceFile::new("tasks/force_ramp.task", text);
    for target in TARGETS {
        let ex = export_to(&file, target);
        assert!(!ex.refused(), "{}: {:?}", target.name(), ex.diagnostics);
        let (_, program) = driver::target_program(&ex, target).unwrap();
        let r = &program.phases[0].wrench_ramps;
        assert_eq!(r.len(), 1, "{}: {r:?}", target.name());
        assert_eq!(
            (r[0].axis, r[0].from, r[0].to, r[0].duration),
            (2, -2.0, -10.0, 0.5)
        );
        let samples = run_as(&ex, target).expect("runs");
        let at = |t: f64| {
            samples
                .iter()
                .find(|s| s.phase_time >= t - 1e-9)
                .map(|s| s.wrench_true[2])
                .unwrap()
        };
        // rising with the ramp, never ahead of it (a step to 10 N would be)
        let ramp = |t: f64| 2.0 + 16.0 * t;
        let (a, b, c) = (at(0.1), at(0.25), at(0.45));
        assert!(a < b && b < c, "{}: {a} {b} {c} N", target.name());
        for (t, f) in [(0.1, a), (0.25, b), (0.45, c)] {
            assert!(f < ramp(t) + 0.5, "{}: {f} N at {t} s", target.name());
        }
        let end = samples.last().unwrap().wrench_true[2];
        assert!(
            (end - 10.0).abs() < 0.1,
            "{}: {end} N at the end",
            target.name()
        );
    }
}

/// ros2's `admittance_controller` takes `~/wrench_reference` in the F/T
/// sensor's frame only, and FZI's compliance controller `target_wrench` in
/// its end effector's (`admittance_controller.cpp` drops a message stamped
/// in another, and adds the reference to the sensor's values before the rule
/// rotates them). force_1dof with its tool turned upside down (roll 180°:
/// the tip link's z points down, its y too) presses along the frame's +z
/// (the wall's normal) with 10 N: the robot applies −10 N along world z,
/// which in the sensor's axes is +10 N along its z. The sequence must say
/// so, and the law, reading it in the sensor's frame, must still press with
/// 10 N; the reference written in the control frame's axes would pull.
#[test]
fn the_wrench_reference_is_in_the_sensors_frame() {
    let text = std::fs::read_to_string("tasks/force_1dof.task")
        .unwrap()
        .replace(
            "tool probe { start [0, 0, 0] mm }",
            "tool probe { start [0, 0, 0] mm; orientation [180, 0, 0] deg }",
        );
    assert!(text.contains("orientation [180"));
    let file = SourceFile::new("tasks/force_1dof_turned.task", text);
    let mut ex = export_to(&file, Target::Ros2Admittance);
    assert!(!ex.refused(), "{:?}", ex.diagnostics);
    let seq = exported_file(&mut ex, "_sequence.yaml");
    let reference = "  wrench_reference:\n  - 0.0\n  - 0.0\n  - 10.0\n";
    assert!(seq.text.contains(reference), "{}", seq.text);
    assert!(
        seq.text
            .contains("  wrench:\n  - 0.0\n  - 0.0\n  - -10.0\n")
    );
    let samples = run_as(&ex, Target::Ros2Admittance).expect("runs");
    let f = samples.last().unwrap().wrench_true[2];
    assert!((f - 10.0).abs() < 0.05, "presses with {f} N");
    // the reference read in the control frame's axes (what the export wrote
    // before) pulls the tool off the wall
    let seq = exported_file(&mut ex, "_sequence.yaml");
    seq.text = seq.text.replacen(
        reference,
        "  wrench_reference:\n  - 0.0\n  - 0.0\n  - -10.0\n",
        1,
    );
    let samples = run_as(&ex, Target::Ros2Admittance).expect("runs");
    let f = samples.last().unwrap().wrench_true[2];
    assert!(
        f < 1.0,
        "a reference in the wrong axes still pressed with {f} N"
    );
    // FZI's `target_wrench` is read in `end_effector_link` (its default
    // `hand_frame_control`, which the export writes): the same +10 N
    let mut ex = export_to(&file, Target::CartesianControllers);
    assert!(
        exported_file(&mut ex, "_press.yaml")
            .text
            .contains("hand_frame_control: true")
    );
    let seq = exported_file(&mut ex, "_sequence.yaml");
    assert!(seq.text.contains(reference), "{}", seq.text);
    let samples = run_as(&ex, Target::CartesianControllers).expect("runs");
    let f = samples.last().unwrap().wrench_true[2];
    assert!((f - 10.0).abs() < 0.1, "FZI presses with {f} N");
}

/// The distance of a point (mm, from where the stroke starts) from the
/// blackboard's stroke as the task writes it: a line to (40, 0), a line to
/// (40, 30), and the upper half of the circle about (20, 30) of radius 20
/// from (40, 30) to (0, 30).
fn off_the_stroke(x: f64, y: f64) -> f64 {
    let segment = |(ax, ay): (f64, f64), (bx, by): (f64, f64)| {
        let (dx, dy) = (bx - ax, by - ay);
        let u = (((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        ((x - ax - u * dx).powi(2) + (y - ay - u * dy).powi(2)).sqrt()
    };
    let arc = {
        let (rx, ry) = (x - 20.0, y - 30.0);
        if ry >= 0.0 {
            ((rx * rx + ry * ry).sqrt() - 20.0).abs()
        } else {
            // below the diameter: the nearer end, (40, 30) or (0, 30)
            f64::min((x - 40.0).hypot(y - 30.0), x.hypot(y - 30.0))
        }
    };
    segment((0.0, 0.0), (40.0, 0.0))
        .min(segment((40.0, 0.0), (40.0, 30.0)))
        .min(arc)
}

/// Paths under the targets' laws: the blackboard's stroke is exported as
/// URScript `movel`/`movec` waypoints and as the sequence's `path`, read
/// back, and run under each law. The chalk stays within 1 mm of the
/// stroke as the task writes it (derived above, not from the code), goes
/// round it the right way (it passes (40, 30) before (20, 50)), and ends
/// the phase within 1 mm of (0, 30) mm. A flipped axis or a mirrored arc in
/// an exporter puts it centimetres off.
#[test]
fn the_blackboard_stroke_is_followed_under_every_law() {
    let file = support::read("tasks/blackboard.task");
    for target in TARGETS {
        let ex = export_to(&file, target);
        assert!(!ex.refused(), "{}", target.name());
        let samples = run_as(&ex, target).expect("runs under the law");
        let write: Vec<_> = samples.iter().filter(|s| s.phase == 1).collect();
        assert!(write.len() > 100, "{}", target.name());
        let (x0, y0) = (write[0].position[0], write[0].position[1]);
        let mm =
            |s: &taskframe::sim::Sample| ((s.position[0] - x0) * 1e3, (s.position[1] - y0) * 1e3);
        let worst = write
            .iter()
            .map(|s| {
                let (x, y) = mm(s);
                off_the_stroke(x, y)
            })
            .fold(0.0, f64::max);
        assert!(worst < 1.0, "{}: {worst} mm off the stroke", target.name());
        let when = |px: f64, py: f64| {
            write
                .iter()
                .position(|s| {
                    let (x, y) = mm(s);
                    (x - px).hypot(y - py) < 1.0
                })
                .unwrap_or_else(|| panic!("{}: never near ({px}, {py})", target.name()))
        };
        assert!(when(40.0, 30.0) < when(20.0, 50.0), "{}", target.name());
        let (xe, ye) = mm(write.last().unwrap());
        assert!(
            xe.hypot(ye - 30.0) < 1.0,
            "{}: the stroke ends at ({xe}, {ye}) mm",
            target.name()
        );
    }
}

/// Letting go before force control ends (`export::plan::Release`). Every
/// example whose ending phase pushes exports a release under each target
/// that takes it, reads it back as planned (the ramp max(0.1 s, 10/λ), the
/// wait at most max(1 s, 20/λ), within one of UR's cycles, the threshold 5 %
/// of the setpoint), and under the target's law lets go: force control
/// ends once the pushed axes read under the threshold, with the contact
/// force then a fraction of what it was at `done`, never above it on the
/// way. The verdict and the run's time are those without it: the task is
/// judged up to `done`.
#[test]
fn the_release_lets_go_before_force_control_ends() {
    let mut released = Vec::new();
    for path in support::task_files("tasks") {
        let file = support::read(path.to_str().unwrap());
        let Ok(prepared) = driver::prepare(&file, None, &[]) else {
            continue;
        };
        for target in TARGETS {
            let ex = export_to(&file, target);
            if ex.refused() {
                continue;
            }
            let Ok((artifact, program)) = driver::target_program(&ex, target) else {
                continue;
            };
            let run = |program: &taskframe::model::target::TargetProgram| {
                driver::simulate_target(&artifact, program, &Default::default(), &mut |_| {})
                    .unwrap()
            };
            let r = run(&program);
            if r.verdict.ending != taskframe::model::outcome::Ending::Done {
                continue;
            }
            // the phase that reached `done` is the last one entered
            let last = *r.trace.entries.last().map(|(k, _)| k).unwrap();
            let phase = &program.phases[last];
            let what = format!("{} as {}", path.display(), target.name());
            let task_phase = &prepared.artifact.phases[last];
            let pushes = phase
                .compliant
                .iter()
                .zip(&phase.wrench)
                .any(|(c, w)| *c && *w != 0.0);
            let Some(plan) = phase.release else {
                assert!(!pushes, "{what}: ends pushing without a release");
                assert!(r.trace.release.is_none(), "{what}");
                continue;
            };
            // the plan's numbers, from the task's force bandwidth
            let lambda = 2.0 * std::f64::consts::PI * task_phase.gains.params.force_bandwidth_hz;
            let w_max = phase.wrench.iter().fold(0.0f64, |m, w| m.max(w.abs()));
            assert!(
                (plan.duration - (10.0 / lambda).max(0.1)).abs() < 1e-12,
                "{what}"
            );
            let settle = (20.0 / lambda).max(1.0);
            assert!((plan.settle - settle).abs() <= 1.0 / 500.0 + 1e-9, "{what}");
            assert!((plan.threshold - 0.05 * w_max).abs() < 1e-12, "{what}");
            let got = r.trace.release.expect("a release ran");
            assert!(got.let_go, "{what}: the wait ran out: {got:?}");
            assert!(got.time >= plan.duration - 1e-9, "{what}: {got:?}");
            assert!(
                got.force_at_switch < 0.15 * got.force_at_done,
                "{what}: {got:?}"
            );
            assert!(got.peak <= 1.02 * got.force_at_done, "{what}: {got:?}");
            // the release changes nothing the task is judged on
            let mut bare = program.clone();
            bare.phases[last].release = None;
            let b = run(&bare);
            assert!(b.trace.release.is_none());
            assert_eq!(b.verdict.outcome, r.verdict.outcome, "{what}");
            assert_eq!(b.trace.sim_time, r.trace.sim_time, "{what}");
            released.push(what);
        }
    }
    assert!(released.len() >= 8, "only {released:?}");
}

/// A release that does not let go of what the phase pushed is refused when
/// read back, naming the file and the phase: its ramp starting elsewhere
/// than the phase's wrench, or its test on an axis it does not ramp.
#[test]
fn a_release_read_back_must_let_go_of_the_phases_wrench() {
    let file = support::read("tasks/force_1dof.task");
    for (from, to, says) in [
        (
            "-10 + (0 - -10) * tf_ramp(",
            "-5 + (0 - -5) * tf_ramp(",
            "from -5 to 0",
        ),
        ("norm(tf_rf[2]) <=", "norm(tf_rf[1]) <=", "tests axis 1"),
    ] {
        let mut ex = export_to(&file, Target::Urscript);
        let script = &mut ex.files[0].text;
        assert!(script.contains(from), "{from}");
        *script = script.replace(from, to);
        let e = driver::target_program(&ex, Target::Urscript).unwrap_err();
        let e = e.to_string();
        assert!(e.contains("phase `press`") && e.contains(says), "{e}");
    }
}

/// The release's ramp against the closed form. ros2's admittance rule on
/// a spring k, with S = 0, is M ẍ + c M ẋ + k x = −F_ref, the loop (7-18)
/// with ω_n² = k/M and 2ζω_n = c (the joint damping, applied to the
/// velocity). Its force follows a ramp of slope W/T with the type-1 lag
/// 2ζ/ω_n · W/T = (c M / k) · W/T. force_1dof's export has M = k̂/λ² and
/// c = 2·1.3·λ (the damping margin, docs/targets.md): 2.6 N of 10 N at
/// the ramp's end (λ = 2π·10 Hz, T = 10/λ). The servo and the one-cycle
/// delay do not change a type-1 loop's ramp lag, only how it gets there;
/// the figure is within 10 % of the closed form.
#[test]
fn the_release_ramp_lags_as_the_force_loop_says() {
    let file = support::read("tasks/force_1dof.task");
    let ex = export_to(&file, Target::Ros2Admittance);
    let (artifact, program) = driver::target_program(&ex, Target::Ros2Admittance).unwrap();
    let r = driver::simulate_target(&artifact, &program, &Default::default(), &mut |_| {}).unwrap();
    let phase = &program.phases[0];
    let rel = phase.release.unwrap();
    let got = r.trace.release.unwrap();
    let LawParams::Admittance {
        mass,
        stiffness,
        joint_damping,
        ..
    } = &phase.params
    else {
        panic!("ros2's law")
    };
    assert_eq!(stiffness[2], 0.0);
    let (k, w) = (1e4, 10.0);
    let lambda = 2.0 * std::f64::consts::PI * 10.0;
    assert!((rel.duration - 10.0 / lambda).abs() < 1e-12);
    assert!((mass[2] - k / (lambda * lambda)).abs() < 1e-9 * mass[2]);
    assert!((joint_damping - 2.6 * lambda).abs() < 1e-9 * joint_damping);
    let lag = joint_damping * mass[2] / k * w / rel.duration;
    assert!((lag - 2.6).abs() < 1e-9, "{lag}");
    assert!(
        (got.force_at_ramp_end - lag).abs() < 0.1 * lag,
        "at the ramp's end {} N, the closed form {lag} N",
        got.force_at_ramp_end
    );
}
