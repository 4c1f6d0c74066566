//! The parts' own coordinates against statics worked out here: the screw's
//! thread (the reciprocal torque of a steep frictionless lead, the friction
//! torque's growth with axial load), a drawer's and a hinge's return springs
//! and end stops, a lever's weight.

use super::tests::{body, env, run, tool};
use super::*;
use crate::model::spec::{EnvSpec, HingeSpec, ScrewSpec, SliderSpec};
use nalgebra::UnitQuaternion;
use std::f64::consts::{FRAC_PI_6, PI};

const K_BIT: f64 = 1e4;

/// A bit pushing with `push` \[N\] down the axis of a screw (head at the
/// origin, axis +z) and turning it with `torque` [N·m] about +z, both held;
/// the plant starts at rest where the head's spring and the recess's torsion
/// already carry them (the screw turned back by τ/K_twist). Returns the
/// screw's turn after `t` from that start \[rad\].
fn screw_turn(spec: ScrewSpec, push: f64, torque: f64, t: f64) -> f64 {
    let e = env(
        "screw",
        K_BIT,
        2.0 * (K_BIT * 1.0f64).sqrt(),
        0.3,
        0.3,
        EnvSpec::Screw(spec.clone()),
    );
    let bit = tool(3e-3, 0.06, 0.0, None);
    let mut envs = vec![Env::new(&e, &bit, 1.0, Vector3::zeros()).unwrap()];
    // the recess passes τ from the bit to the screw through its torsion spring
    let phi0 = -torque / 2.0;
    let Env::Screw(s) = &mut envs[0] else {
        unreachable!()
    };
    s.joint.q = phi0;
    let z = spec.pitch * phi0 - push / K_BIT;
    let mut m = Mechanism::new(
        body(Vector3::new(0.0, 0.0, z), 1.0, UnitQuaternion::identity()),
        None,
        envs,
        Vector3::zeros(),
    );
    let held = Actuation::Wrench(
        Vector3::new(0.0, 0.0, -push),
        Vector3::new(0.0, 0.0, torque),
    );
    run(&mut m, &held, 1e-4, t);
    let Env::Screw(s) = &m.envs[0] else {
        unreachable!()
    };
    s.joint.q - phi0
}

fn screw_spec(lead_per_rev: f64) -> ScrewSpec {
    ScrewSpec {
        position: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        pitch: lead_per_rev / (2.0 * PI),
        length: 0.05,
        thread_friction: 0.0,
        thread_mu: 0.0,
        mean_diameter: 0.0,
        flank_angle: FRAC_PI_6,
        seating_torque: 1.0,
        cam_out: None,
    }
}

#[test]
fn a_frictionless_steep_thread_reacts_the_reciprocal_torque_within_one_percent() {
    // a 20 mm/rev lead pushed with 20 N: the thread turns the push into
    // p·f = (0.02/2π)·20 = 0.0637 N·m driving the screw in (about −z); the
    // bit holds it still with that torque about +z, and 1 % either side
    // turns it out or in
    let spec = screw_spec(0.02);
    let push = 20.0;
    let hold = spec.pitch * push;
    let still = screw_turn(spec.clone(), push, hold, 0.5);
    let out = screw_turn(spec.clone(), push, 1.01 * hold, 0.5);
    let inwards = screw_turn(spec, push, 0.99 * hold, 0.5);
    assert!(out > 0.0 && inwards < 0.0, "out {out}, in {inwards}");
    assert!(
        still.abs() < 0.1 * out.abs().min(inwards.abs()),
        "held at {still} rad; ±1 % turns {out}, {inwards}"
    );
    // the 1 % imbalance accelerates plant and screw together: Δτ/(I + J_s + m p²) t²/2
    let expected =
        0.01 * hold / (0.01 + crate::sim::env::J_SCREW + spec_pitch_sq(0.02)) * 0.25 / 2.0;
    assert!(
        (out - expected).abs() < 0.1 * expected,
        "out {out} rad vs {expected}"
    );
}

fn spec_pitch_sq(lead_per_rev: f64) -> f64 {
    let p = lead_per_rev / (2.0 * PI);
    p * p
}

#[test]
fn the_thread_friction_torque_grows_with_the_axial_load_as_declared() {
    // τ_f = τ₀ + μ_t·F·(d₂/2)/cos α with τ₀ = 0.02 N·m, μ_t = 0.15, d₂ =
    // 2.675 mm (M3), α = 30°, on a 0.5 mm/rev lead. Driving in, the thread's
    // own p·F helps: the screw breaks away at τ_f − p·F; backing out at
    // τ_f + p·F. 3 % below each it holds (its presliding spring, k =
    // J_s·JOINT_RATE², taking the load up to τ_f: a deflection below τ_f/k
    // with 20 % for the damped transient); 3 % above it turns.
    let mut spec = screw_spec(0.5e-3);
    spec.thread_friction = 0.02;
    spec.thread_mu = 0.15;
    spec.mean_diameter = 2.675e-3;
    for push in [10.0, 40.0] {
        let friction = 0.02 + 0.15 * push * 2.675e-3 / 2.0 / FRAC_PI_6.cos();
        let assist = spec.pitch * push;
        for (breakaway, sign) in [(friction - assist, -1.0), (friction + assist, 1.0)] {
            let held = screw_turn(spec.clone(), push, sign * 0.97 * breakaway, 0.3);
            let turned = screw_turn(spec.clone(), push, sign * 1.03 * breakaway, 0.3);
            let presliding = 1.2 * friction / (crate::sim::env::J_SCREW * JOINT_RATE * JOINT_RATE);
            assert!(
                held.abs() < presliding,
                "F {push} N, {:.4} N·m: turned {held} rad",
                0.97 * breakaway
            );
            assert!(
                sign * turned > 5.0 * presliding,
                "F {push} N, {:.4} N·m: turned only {turned} rad",
                1.03 * breakaway
            );
        }
    }
}

/// A plant too heavy to move holding a drawer's handle at travel `s` (or
/// pulling it with `pull` \[N\] if given, with a 1 kg plant); returns
/// (the drawer's travel, the grip's force on the tool along the axis \[N\],
/// the plant's speed) after `t`.
fn drawer(spec: SliderSpec, s: f64, pull: Option<f64>, t: f64) -> (f64, f64, f64) {
    let k = 5e4;
    let e = env(
        "drawer",
        k,
        2.0 * (k * 10.0f64).sqrt(),
        0.0,
        0.0,
        EnvSpec::Slider(SliderSpec {
            start: s,
            ..spec.clone()
        }),
    );
    let hand = tool(0.02, 0.1, 0.0, None);
    let envs = vec![Env::new(&e, &hand, 1.0, Vector3::zeros()).unwrap()];
    let a = Vector3::from(spec.axis);
    let at = Vector3::from(spec.position) + a * s;
    let mass = if pull.is_some() { 1.0 } else { 1e9 };
    let mut m = Mechanism::new(
        body(at, mass, UnitQuaternion::identity()),
        None,
        envs,
        Vector3::zeros(),
    );
    let held = Actuation::Wrench(a * pull.unwrap_or(0.0), Vector3::zeros());
    let ev = run(&mut m, &held, 1e-4, t);
    let Env::Slider(d) = &m.envs[0] else {
        unreachable!()
    };
    let Plant::Rigid { body, .. } = &m.plant else {
        unreachable!()
    };
    (d.joint.q, ev.contact.0.dot(&a), body.v.norm())
}

fn drawer_spec() -> SliderSpec {
    SliderSpec {
        position: [0.5, 0.0, 0.3],
        axis: [1.0, 0.0, 0.0],
        travel: 0.3,
        start: 0.0,
        mass: 2.0,
        joint_friction: 0.0,
        spring: 200.0,
        preload: 5.0,
    }
}

#[test]
fn a_drawers_return_spring_pulls_back_with_preload_plus_k_times_travel() {
    // held at travel 0.1 m: the spring pulls the drawer closed with
    // 5 N + 200 N/m·0.1 m = 25 N, which the grip holds: −25 N on the tool
    // (at the travel the drawer rests at, the grip's 5e4 N/m spring giving 0.5 mm)
    for s in [0.05, 0.1, 0.25] {
        let (travel, grip, _) = drawer(drawer_spec(), s, None, 0.5);
        // at the travel it rests at: the grip's spring gives a little
        let spring = 5.0 + 200.0 * travel;
        assert!(
            (grip + spring).abs() < 1e-3 * spring,
            "travel {s}: grip {grip} N vs {spring}"
        );
        // where the grip's spring k_g balances the drawer's: k_g (s − x) = 5 + 200 x
        let rest = (5e4 * s - 5.0) / (5e4 + 200.0);
        assert!((travel - rest).abs() < 1e-6, "{travel} vs {rest}");
    }
}

#[test]
fn a_drawers_end_stop_holds_the_pull_beyond_its_travel() {
    // pulled open with 100 N from travel 0.29 m: the spring takes 5 + 200·0.3
    // = 65 N at the stop, the stop the other 35 N, and the drawer comes to
    // rest within a millimetre past its 0.3 m travel, the grip passing the pull
    let (travel, grip, v) = drawer(drawer_spec(), 0.29, Some(100.0), 2.0);
    assert!(travel > 0.3 && travel < 0.301, "travel {travel} m");
    assert!(v < 1e-4, "still moving at {v} m/s");
    assert!((grip + 100.0).abs() < 0.1, "grip {grip} N");
}

fn hinge_spec(gravity_mass: f64) -> HingeSpec {
    HingeSpec {
        position: [0.0; 3],
        axis: [0.0, 1.0, 0.0],
        radius: 0.4,
        angle: 0.0,
        zero: [1.0, 0.0, 0.0],
        mass: gravity_mass,
        inertia: if gravity_mass > 0.0 {
            gravity_mass * 0.16 / 3.0
        } else {
            0.05
        },
        joint_friction: 0.0,
        spring: 2.0,
        preload: 0.5,
        stops: [0.0, 1.2],
    }
}

/// A hinge held at angle θ by an immovable plant at its handle (or pushed
/// with `push` \[N\] along the handle's tangent there by a 1 kg plant), the
/// hinge under gravity g (the plant feels none); returns (the angle, the
/// grip's force on the tool, the plant's speed) after `t`.
fn hinge(
    spec: HingeSpec,
    theta: f64,
    push: Option<f64>,
    g: Vector3<f64>,
    t: f64,
) -> (f64, Vector3<f64>, f64) {
    let k = 5e4;
    let e = env(
        "door",
        k,
        2.0 * (k * 10.0f64).sqrt(),
        0.0,
        0.0,
        EnvSpec::Hinge(HingeSpec {
            angle: theta,
            ..spec.clone()
        }),
    );
    let hand = tool(0.02, 0.1, 0.0, None);
    let envs = vec![Env::new(&e, &hand, 1.0, g).unwrap()];
    let (_, h, tangent) =
        crate::model::spec::handle_on(spec.position, spec.axis, spec.zero, spec.radius, theta);
    let mass = if push.is_some() { 1.0 } else { 1e9 };
    let mut m = Mechanism::new(
        body(h, mass, UnitQuaternion::identity()),
        None,
        envs,
        Vector3::zeros(),
    );
    let held = Actuation::Wrench(tangent * push.unwrap_or(0.0), Vector3::zeros());
    let ev = run(&mut m, &held, 1e-4, t);
    let Env::Revolute(r) = &m.envs[0] else {
        unreachable!()
    };
    let Plant::Rigid { body, .. } = &m.plant else {
        unreachable!()
    };
    (r.joint.q, ev.contact.0, body.v.norm())
}

#[test]
fn a_hinges_return_spring_and_weight_are_what_the_grip_holds() {
    // a 0.4 m lever about +y, angle 0 along +x, opening towards −z: the
    // spring's torque 0.5 N·m + 2 N·m/rad·θ closes it; its 3 kg at r/2 pull
    // it down, m g (r/2) cos θ about +y opening it. The grip holds the rest
    // with a tangential force at r: F_t = (τ_spring − τ_weight)/r
    let g = Vector3::new(0.0, 0.0, -9.81);
    for (mass, theta) in [(0.0, 0.3), (3.0, 0.3), (3.0, 1.0)] {
        let (angle, grip, _) = hinge(hinge_spec(mass), theta, None, g, 0.5);
        let a = Vector3::new(0.0, 1.0, 0.0);
        // at the angle it rests at (the grip's spring gives a little)
        let radial = Vector3::x() * angle.cos() + a.cross(&Vector3::x()) * angle.sin();
        let tangent = a.cross(&radial);
        let weight = (radial * 0.2).cross(&(g * mass)).dot(&a);
        let spring = 0.5 + 2.0 * angle;
        // the handle pulls the tool with −F where F is what turns the hinge
        let turning = (radial * 0.4).cross(&(-grip)).dot(&a);
        assert!(
            (turning - (spring - weight)).abs() < 1e-3 * spring.abs().max(1.0),
            "m {mass}, θ {theta}: grip turns {turning} N·m vs {}",
            spring - weight
        );
        // and the grip holds it tangentially (along the chord the handle
        // moved on, half its small turn off the tangent): the pivot, not the
        // grip, carries the radial load
        assert!(
            (grip - tangent * grip.dot(&tangent)).norm() < 1e-3 * grip.norm(),
            "m {mass}, θ {theta}: {grip} {tangent}"
        );
        assert!((angle - theta).abs() < 1e-3, "{angle}");
    }
}

#[test]
fn a_hinges_end_stop_holds_the_push_beyond_it() {
    // pushed open with 40 N at 0.4 m (16 N·m) from 1.15 rad against the
    // stop at 1.2 rad: the spring takes 0.5 + 2·1.2 = 2.9 N·m, the stop the
    // rest, within a milliradian past it, and the door comes to rest
    let (angle, grip, v) = hinge(hinge_spec(0.0), 1.15, Some(40.0), Vector3::zeros(), 1.0);
    assert!(angle > 1.2 && angle < 1.201, "angle {angle} rad");
    assert!(v < 1e-3, "still moving at {v} m/s");
    assert!((grip.norm() - 40.0).abs() < 2.0, "grip {grip} N");
}
