//! The mechanics against closed forms: friction with stiction (an incline, a
//! push), restitution of a damped wall (Schwager and Pöschel's closed form for
//! the linear dashpot), the integrator's convergence order, Whitney's peg in
//! two-point and one-point contact, the screw's thread, a drawer's and a
//! hinge's statics. Every expected number is derived here, not read from the
//! simulator.

use super::*;
use crate::model::spec::{
    Contact, CrankSpec, EnvSpec, Environment, HalfSpaceSpec, HoleSpec, Spanned, Tool, Uncertain,
    Wrist,
};
use crate::sim::plant::{Body as Rigid, Inertial, TwoLink};
use crate::source::Span;
use nalgebra::{Matrix3, UnitQuaternion, Vector2};
use std::f64::consts::PI;

pub(super) fn env(name: &str, k: f64, c: f64, mu_k: f64, mu_s: f64, spec: EnvSpec) -> Environment {
    Environment {
        name: name.into(),
        contact: Contact {
            stiffness: Spanned::new(
                Uncertain {
                    value: k,
                    estimate: k,
                    ratio_bounds: [1.0, 1.0],
                },
                Span::default(),
            ),
            damping: c,
            friction: mu_k,
            static_friction: mu_s,
            max_force: None,
            max_torque: None,
        },
        spec,
        span: Span::default(),
    }
}

pub(super) fn plane(point: [f64; 3], normal: [f64; 3]) -> EnvSpec {
    EnvSpec::Plane(HalfSpaceSpec { point, normal })
}

pub(super) fn tool(diameter: f64, length: f64, mass: f64, wrist: Option<Wrist>) -> Tool {
    Tool {
        name: "t".into(),
        start: [0.0; 3],
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        diameter,
        length: Some(length),
        mass,
        inertia: [1e-4, 1e-4, 1e-4],
        center_of_mass: 0.0,
        wrist,
        span: Span::default(),
    }
}

pub(super) fn body(p: Vector3<f64>, mass: f64, q: UnitQuaternion<f64>) -> Plant {
    Plant::Rigid {
        body: Rigid::at_rest(p, q),
        inertial: Inertial {
            mass,
            inertia: Matrix3::identity() * 0.01,
        },
    }
}

pub(super) fn wrench(f: Vector3<f64>) -> Actuation {
    Actuation::Wrench(f, Vector3::zeros())
}

/// Run for `t` seconds in steps of h under a held actuation.
pub(super) fn run(m: &mut Mechanism, held: &Actuation, h: f64, t: f64) -> Eval {
    let mut a = m.evaluate(held);
    for _ in 0..(t / h).round() as usize {
        a = m.step(held, h, &a);
    }
    a
}

fn rigid_state(m: &Mechanism) -> (Vector3<f64>, Vector3<f64>) {
    match &m.plant {
        Plant::Rigid { body, .. } => (body.p, body.v),
        _ => unreachable!(),
    }
}

/// A 1 kg block resting on a plane, gravity tilted by θ from its normal;
/// returns its displacement along the slope and speed after `t`.
fn incline(theta: f64, mu_k: f64, mu_s: f64, t: f64) -> (f64, f64) {
    let (k, m): (f64, f64) = (1e6, 1.0);
    let c = 2.0 * 0.5 * (k * m).sqrt();
    let g = Vector3::new(9.81 * theta.sin(), 0.0, -9.81 * theta.cos());
    let e = env("p", k, c, mu_k, mu_s, plane([0.0; 3], [0.0, 0.0, 1.0]));
    let t0 = tool(3e-3, 0.01, 0.0, None);
    let depth = m * 9.81 * theta.cos() / k;
    let envs = vec![Env::new(&e, &t0, m, g).unwrap()];
    let mut mech = Mechanism::new(
        body(
            Vector3::new(0.0, 0.0, -depth),
            m,
            UnitQuaternion::identity(),
        ),
        None,
        envs,
        g,
    );
    run(&mut mech, &wrench(Vector3::zeros()), 1e-4, t);
    let (p, v) = rigid_state(&mech);
    (p.x, v.x)
}

#[test]
fn a_block_on_an_incline_holds_below_the_static_angle_and_slides_above_it() {
    let (mu_k, mu_s) = (0.4, 0.5);
    // tan θ = 0.48 < μ_s: held, within the presliding deflection μ_s m g cos θ / k
    let (x, v) = incline(0.48f64.atan(), mu_k, mu_s, 1.0);
    assert!(
        x.abs() < 0.5 * 9.81 / 1e6 && v.abs() < 1e-6,
        "crept {x} m at {v} m/s"
    );
    // tan θ = 0.52 > μ_s: slides at g (sin θ − μ_k cos θ)
    let th = 0.52f64.atan();
    let (x, v) = incline(th, mu_k, mu_s, 1.0);
    let a = 9.81 * (th.sin() - mu_k * th.cos());
    assert!((v - a).abs() < 0.01 * a, "speed {v} vs {a}");
    assert!(
        (x - 0.5 * a).abs() < 0.01 * 0.5 * a,
        "travel {x} vs {}",
        0.5 * a
    );
}

#[test]
fn a_block_pushed_sideways_holds_below_the_static_force_and_slides_above_it() {
    let (k, m, mu_k, mu_s) = (1e6, 2.0, 0.4, 0.6);
    let g = Vector3::new(0.0, 0.0, -9.81);
    let f_n = m * 9.81;
    // the state after 0.25 s and after 0.5 s
    let push = |f: f64| {
        let e = env(
            "p",
            k,
            2.0 * (k * m).sqrt(),
            mu_k,
            mu_s,
            plane([0.0; 3], [0.0, 0.0, 1.0]),
        );
        let envs = vec![Env::new(&e, &tool(3e-3, 0.01, 0.0, None), m, g).unwrap()];
        let start = Vector3::new(0.0, 0.0, -f_n / k);
        let mut mech = Mechanism::new(body(start, m, UnitQuaternion::identity()), None, envs, g);
        let held = wrench(Vector3::new(f, 0.0, 0.0));
        run(&mut mech, &held, 1e-4, 0.25);
        let first = rigid_state(&mech);
        run(&mut mech, &held, 1e-4, 0.25);
        (first, rigid_state(&mech))
    };
    // 0.95 μ_s f_n: held
    let (_, (p, v)) = push(0.95 * mu_s * f_n);
    assert!(p.x.abs() < mu_s * f_n / k && v.x.abs() < 1e-6, "{p} {v}");
    // 1.05 μ_s f_n: slides at (F − μ_k f_n)/m
    let f = 1.05 * mu_s * f_n;
    let ((_, v1), (_, v2)) = push(f);
    let (a, measured) = ((f - mu_k * f_n) / m, (v2.x - v1.x) / 0.25);
    assert!((measured - a).abs() < 0.005 * a, "{measured} vs {a}");
}

/// A wrist too soft to matter: the tool body moves as if free.
fn soft_wrist() -> Wrist {
    Wrist {
        lateral: 1e-6,
        axial: 1e-6,
        rocking: 1e-9,
        torsion: 1e-9,
        center: 0.0,
        damping_ratio: 0.0,
    }
}

/// The tool body on a wrist too soft to matter, resting on a plane under
/// gravity tilted by θ: the implicit step's stiction.
fn incline_on_tool_body(theta: f64, mu_k: f64, mu_s: f64, t: f64) -> (f64, f64) {
    let (k, m) = (1e7, 0.5);
    let g = Vector3::new(9.81 * theta.sin(), 0.0, -9.81 * theta.cos());
    let soft = soft_wrist();
    let t0 = tool(3e-3, 0.01, m, Some(soft));
    let e = env("p", k, 0.0, mu_k, mu_s, plane([0.0; 3], [0.0, 0.0, 1.0]));
    let envs = vec![Env::new(&e, &t0, m, g).unwrap()];
    let depth = m * 9.81 * theta.cos() / k;
    let start = Vector3::new(0.0, 0.0, -depth);
    // a flange held still (its weight held up)
    let flange = body(start, 1e3, UnitQuaternion::identity());
    let fl = Flange {
        p: start,
        q: UnitQuaternion::identity(),
        v: Vector3::zeros(),
        w: Vector3::zeros(),
    };
    let tb = ToolBody::new(&t0, &fl).unwrap();
    let mut mech = Mechanism::new(flange, Some(tb), envs, g);
    run(&mut mech, &wrench(-g * 1e3), 2.5e-4, t);
    let tb = mech.tool.as_ref().unwrap();
    (tb.c.x, tb.v.x)
}

#[test]
fn the_tool_body_holds_on_an_incline_below_the_static_angle_and_slides_above_it() {
    let (mu_k, mu_s) = (0.3, 0.45);
    let (x, v) = incline_on_tool_body(0.43f64.atan(), mu_k, mu_s, 1.0);
    assert!(x.abs() < 1e-6 && v.abs() < 1e-6, "crept {x} m at {v} m/s");
    let th = 0.47f64.atan();
    let (_, v) = incline_on_tool_body(th, mu_k, mu_s, 1.0);
    let a = 9.81 * (th.sin() - mu_k * th.cos());
    // backward Euler on a sliding block is exact in the steady slide
    assert!((v - a).abs() < 0.01 * a, "speed {v} vs {a}");
}

/// Restitution of a linear spring-dashpot contact that releases when its
/// force reaches zero (Schwager & Pöschel, Granular Matter 9, 2007):
/// ω₀² = k/m, β = c/2m, ω = √(ω₀² − β²), contact ends at t_c with
/// tan(ω t_c) = −2βω/(ω² − β²) (the branch in (π/2ω, π/ω)), e = |δ̇(t_c)|/v₀.
fn restitution(k: f64, c: f64, m: f64) -> f64 {
    let (w0, beta) = ((k / m).sqrt(), c / (2.0 * m));
    let w = (w0 * w0 - beta * beta).sqrt();
    let mut wt = (-2.0 * beta * w).atan2(w * w - beta * beta);
    if wt <= 0.0 {
        wt += PI;
    }
    if wt < PI / 2.0 {
        wt += PI;
    }
    let t = wt / w;
    // δ̇(t) = v₀ e^(−βt) (cos ωt − β/ω sin ωt)
    ((-beta * t).exp() * ((w * t).cos() - beta / w * (w * t).sin())).abs()
}

/// A body dropped at v₀ onto a damped wall (no gravity): its speed after.
fn bounce(k: f64, c: f64, m: f64, v0: f64, h: f64) -> f64 {
    let e = env("w", k, c, 0.0, 0.0, plane([0.0; 3], [0.0, 0.0, 1.0]));
    let envs = vec![Env::new(&e, &tool(3e-3, 0.01, 0.0, None), m, Vector3::zeros()).unwrap()];
    // start 0.37 steps above the wall, so the onset falls within a step
    let p0 = Vector3::new(0.0, 0.0, 0.37 * v0 * h);
    let mut mech = Mechanism::new(
        body(p0, m, UnitQuaternion::identity()),
        None,
        envs,
        Vector3::zeros(),
    );
    if let Plant::Rigid { body, .. } = &mut mech.plant {
        body.v = Vector3::new(0.0, 0.0, -v0);
    }
    let period = PI / (k / m).sqrt();
    run(&mut mech, &wrench(Vector3::zeros()), h, 3.0 * period);
    rigid_state(&mech).1.z
}

#[test]
fn a_damped_wall_gives_the_closed_form_restitution_at_second_order() {
    let (k, m, v0): (f64, f64, f64) = (1e6, 1.2, 0.1);
    let c = 2.0 * 0.1 * (k * m).sqrt();
    let exact = restitution(k, c, m);
    let w = (k / m).sqrt();
    // at the step the simulator takes (ω h ≤ 0.2): within 0.5 %
    let e = bounce(k, c, m, v0, 0.2 / w) / v0;
    assert!((e - exact).abs() < 0.005 * exact, "{e} vs {exact}");
    // the order: the slope of log error against log step, halving it three times
    let steps = [0.2, 0.1, 0.05, 0.025];
    let errs: Vec<f64> = steps
        .iter()
        .map(|f| (bounce(k, c, m, v0, f / w) / v0 - exact).abs())
        .collect();
    let order = slope(&steps, &errs);
    assert!(order > 1.9, "order {order} from {errs:?}");
}

/// The least-squares slope of log(error) against log(step): the order of convergence.
fn slope(steps: &[f64], errs: &[f64]) -> f64 {
    let (x, y): (Vec<f64>, Vec<f64>) = steps
        .iter()
        .zip(errs)
        .map(|(h, e)| (h.ln(), e.ln()))
        .unzip();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// The arm as the plant, in the plane z = 0, its tool at `angle0` \[rad\].
fn arm_plant(arm: TwoLink, angle0: f64) -> Plant {
    Plant::Arm {
        arm,
        z: 0.0,
        q0: UnitQuaternion::identity(),
        angle0,
        angle0_sc: angle0.sin_cos(),
        axis0: Vector3::z(),
    }
}

/// The two-link arm in free motion with joint damping (Coriolis and damping
/// both velocity-dependent): its state after 0.5 s.
fn arm_free(h: f64) -> Vector2<f64> {
    let arm = TwoLink {
        d: 0.3,
        gravity: Vector2::new(0.0, -9.81),
        qd: Vector2::new(2.0, -3.0),
        ..TwoLink::reference([0.3, 0.9])
    };
    let mut mech = Mechanism::new(arm_plant(arm, 1.2), None, Vec::new(), Vector3::zeros());
    run(&mut mech, &Actuation::Joints(Vector2::zeros()), h, 0.5);
    match &mech.plant {
        Plant::Arm { arm, .. } => arm.q,
        _ => unreachable!(),
    }
}

#[test]
fn the_arm_in_free_motion_converges_at_second_order() {
    let reference = arm_free(1e-6);
    let errs: Vec<f64> = [4e-3, 2e-3, 1e-3, 5e-4]
        .iter()
        .map(|h| (arm_free(*h) - reference).norm())
        .collect();
    for pair in errs.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(order > 1.9, "order {order} from {errs:?}");
    }
}

/// A body holding a crank's handle (a critically damped grip), pushed along
/// the handle's tangent: the crank angle and the grip's radial force after 0.3 s.
fn crank(h: f64) -> (f64, f64) {
    let (k, m) = (5e4, 1.2);
    let spec = CrankSpec {
        position: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        radius: 0.1,
        angle: 0.0,
        zero: [1.0, 0.0, 0.0],
        inertia: 0.01,
        joint_friction: 0.0,
    };
    let e = env(
        "crank",
        k,
        2.0 * (k * m).sqrt(),
        0.0,
        0.0,
        EnvSpec::Crank(spec),
    );
    let envs = vec![Env::new(&e, &tool(3e-3, 0.01, 0.0, None), m, Vector3::zeros()).unwrap()];
    let mut mech = Mechanism::new(
        body(Vector3::new(0.1, 0.0, 0.0), m, UnitQuaternion::identity()),
        None,
        envs,
        Vector3::zeros(),
    );
    let a = run(&mut mech, &wrench(Vector3::new(0.0, 2.0, 0.0)), h, 0.3);
    let Env::Revolute(r) = &mech.envs[0] else {
        unreachable!()
    };
    let (_, radial, _) = r.handle();
    (r.joint.q, a.contact.0.dot(&radial))
}

#[test]
fn the_crank_converges_at_second_order_and_is_within_half_a_percent_at_the_default_step() {
    let (theta_ref, radial_ref) = crank(2e-6);
    // the default step at 1 kHz: the rule ω h ≤ 0.2 on the grip's rates
    let (k, m, j, r): (f64, f64, f64, f64) = (5e4, 1.2, 0.01, 0.1);
    let c = 2.0 * (k * m).sqrt();
    let m_handle = j / (r * r);
    let rate = (k / m)
        .sqrt()
        .max(c / m)
        .max((k / m_handle).sqrt())
        .max(c / m_handle)
        .max(1000.0);
    let h = 1e-3 / crate::sim::runtime::substeps_for(1e-3, rate);
    let (theta, radial) = crank(h);
    assert!(
        (radial - radial_ref).abs() < 0.005 * radial_ref.abs(),
        "radial force {radial} vs {radial_ref}"
    );
    assert!(
        (theta - theta_ref).abs() < 0.005 * theta_ref.abs(),
        "angle {theta} vs {theta_ref}"
    );
    let errs: Vec<f64> = [4e-4, 2e-4, 1e-4, 5e-5]
        .iter()
        .map(|h| (crank(*h).0 - theta_ref).abs())
        .collect();
    for pair in errs.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(order > 1.9, "order {order} from {errs:?}");
    }
}

// --- Whitney's peg in a hole (1982) -----------------------------------------
//
// The hole's frame: axis z, bore radius R, chamfer c; the peg (radius r) tilts
// by θ in the x–z plane, its axis u = (−sin θ, 0, cos θ): its bottom rim
// touches the bore on the +x side (contact A, at depth l below the bore's
// edge) and its side the edge on the −x side (contact B).

const R_BORE: f64 = 5.05e-3;
const R_PEG: f64 = 5e-3;
const CHAMFER: f64 = 1e-3;

/// The tip (x, z) and tilt θ of a peg in two-point contact with its rim l
/// below the edge, in a bore of radius `r_bore` (the peg's rim on the +x wall,
/// its side on the −x edge), by bisection on θ:
/// s = 2(R − r cos θ)/sin θ along the side from the rim to the edge, and
/// l = s cos θ − 2r sin θ.
fn two_point(l: f64, r_bore: f64) -> (f64, f64, f64) {
    let depth = |th: f64| {
        let s = 2.0 * (r_bore - R_PEG * th.cos()) / th.sin();
        s * th.cos() - 2.0 * R_PEG * th.sin()
    };
    let (mut lo, mut hi) = (1e-5, 0.5);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        // depth falls as the tilt grows
        if depth(mid) > l {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let th = 0.5 * (lo + hi);
    let s = 2.0 * (r_bore - R_PEG * th.cos()) / th.sin();
    let tz = -CHAMFER + R_PEG * th.sin() - s * th.cos();
    (r_bore - R_PEG * th.cos(), tz, th)
}

/// A free peg (a wrist too soft to matter, on a flange held still) at tip
/// (x, z) tilted by θ, in the bore, with a load at its tip; its tip after
/// `t` seconds.
fn peg_in_bore(
    x: f64,
    z: f64,
    th: f64,
    k: f64,
    mu: f64,
    load: (Vector3<f64>, Vector3<f64>),
    t: f64,
) -> Vector3<f64> {
    peg_in_bore_with(x, z, th, k, mu, load, t).0
}

/// [`peg_in_bore`], with the deepest penetration at the end.
fn peg_in_bore_with(
    x: f64,
    z: f64,
    th: f64,
    k: f64,
    mu: f64,
    load: (Vector3<f64>, Vector3<f64>),
    t: f64,
) -> (Vector3<f64>, f64) {
    let soft = soft_wrist();
    let mut peg = tool(2.0 * R_PEG, 0.04, 0.2, Some(soft));
    peg.center_of_mass = 0.02;
    peg.inertia = [3e-5, 3e-5, 2.5e-6];
    let spec = EnvSpec::Hole(HoleSpec {
        position: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        diameter: 2.0 * R_BORE,
        chamfer: CHAMFER,
        depth: 0.03,
    });
    let e = env("hole", k, 0.0, mu, mu, spec);
    let envs = vec![Env::new(&e, &peg, peg.mass, Vector3::zeros()).unwrap()];
    let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -th);
    let p = Vector3::new(x, 0.0, z);
    let fl = Flange {
        p,
        q,
        v: Vector3::zeros(),
        w: Vector3::zeros(),
    };
    let mut tb = ToolBody::new(&peg, &fl).unwrap();
    tb.external = load;
    let mut mech = Mechanism::new(body(p, 1e3, q), Some(tb), envs, Vector3::zeros());
    let a = run(&mut mech, &wrench(Vector3::zeros()), 2.5e-4, t);
    (mech.tool.as_ref().unwrap().tip().p, a.deepest)
}

#[test]
fn the_two_point_contact_geometry_is_what_the_hole_finds() {
    // placed by the formula above, both contacts are at zero depth (within 1 nm)
    for l in [1e-3, 3e-3, 6e-3] {
        let (x, z, th) = two_point(l, R_BORE);
        let tip = peg_in_bore(
            x,
            z,
            th,
            1e9,
            0.3,
            (Vector3::zeros(), Vector3::zeros()),
            2.5e-4,
        );
        assert!(
            (tip - Vector3::new(x, 0.0, z)).norm() < 1e-9,
            "l {l}: moved to {tip}"
        );
    }
}

#[test]
fn a_wedged_peg_holds_its_push_below_mu_d_and_slides_in_above_it() {
    // Whitney's wedging: with the two contacts l apart and d across, the
    // line between them lies inside both friction cones when l < μd, so a
    // squeeze between them holds itself; pushed with P it holds while
    // P < 2(μ − l/d)·N₀ (N₀ the squeeze, here ≈ 4 kN from 4 µm of interference
    // at 1e9 N/m), a band of P/(2N₀)·d = 0.25 mm below μd; above μd nothing
    // holds and the peg slides in.
    let (k, mu) = (1e9, 0.3);
    let d = 2.0 * R_PEG;
    let push = (Vector3::new(0.0, 0.0, -200.0), Vector3::zeros());
    for (l, holds) in [
        (0.6 * mu * d, true),
        (0.9 * mu * d, true),
        (1.1 * mu * d, false),
        (1.5 * mu * d, false),
    ] {
        // 4 µm of interference: placed for a bore that much wider
        let (x, z, th) = two_point(l, R_BORE + 4e-6);
        let tip = peg_in_bore(x, z, th, k, mu, push, 0.1);
        let moved = z - tip.z;
        if holds {
            assert!(
                moved.abs() < 5e-6,
                "l = {:.2} μd: moved {moved} m",
                l / (mu * d)
            );
        } else {
            assert!(
                moved > 1e-3,
                "l = {:.2} μd: moved only {moved} m",
                l / (mu * d)
            );
        }
    }
}

#[test]
fn whitneys_one_point_contact_jams_above_one_over_mu_and_slides_below() {
    // the rim on the +x wall 5 mm down, tilted 0.1° (two-point contact would
    // need 57 mm): N = F_x, friction f up to μN at the rim point A = r (cos θ,
    // sin θ) from the tip; the peg does not turn when M = r sin θ·N + r cos θ·f.
    // Held (f = F_z) it stays iff F_z ≤ μ F_x; sliding (f = μ F_x) it goes in.
    let (k, mu) = (1e8, 0.3);
    let th: f64 = 0.1f64.to_radians();
    let (x, z) = (
        R_BORE - R_PEG * th.cos(),
        -CHAMFER - 5e-3 - R_PEG * th.sin(),
    );
    let (ax, az) = (R_PEG * th.cos(), R_PEG * th.sin());
    let fz = 10.0;
    let jam = 1.3 / mu * fz;
    let m = az * jam + ax * fz;
    let tip = peg_in_bore(
        x,
        z,
        th,
        k,
        mu,
        (Vector3::new(jam, 0.0, -fz), Vector3::new(0.0, m, 0.0)),
        0.05,
    );
    assert!((tip.z - z).abs() < 5e-6, "jammed peg moved {}", tip.z - z);
    let slide = 0.7 / mu * fz;
    let m = az * slide + ax * mu * slide;
    let tip = peg_in_bore(
        x,
        z,
        th,
        k,
        mu,
        (Vector3::new(slide, 0.0, -fz), Vector3::new(0.0, m, 0.0)),
        0.05,
    );
    assert!(z - tip.z > 1e-3, "sliding peg moved only {}", z - tip.z);
}

#[test]
fn whitneys_two_point_contact_jams_below_his_line_and_moves_above_it() {
    // two-point contact, l = 5 mm > μd (no wedging): contact forces N_A at the
    // rim (on the +x wall), N_B at the −x edge l above, friction up to μN at
    // each. Holding F_z (down), F_x (toward A) and M (about y at the tip)
    // needs N_A = F_x + N_B, f_A + f_B = F_z and M = r f_A − r f_B − l N_B;
    // the largest M is reached at the cones' edges with the least N_B,
    // Whitney's line M/(r F_z) = μX(1 + λ) − λ, X = F_x/F_z, λ = l/(μd). Below
    // it the peg jams; above it the contacts cannot hold it and it moves
    // (tested 0.1·r·F_z either side of the line).
    let (k, mu, l) = (1e8, 0.3, 5e-3);
    let (x, z, th) = two_point(l, R_BORE);
    let (r, d, fz) = (R_PEG, 2.0 * R_PEG, 10.0);
    let lambda = l / (mu * d);
    for fx in [0.0, 5.0] {
        let line = (mu * fx / fz * (1.0 + lambda) - lambda) * r * fz;
        for (m, holds) in [(line - 0.1 * r * fz, true), (line + 0.1 * r * fz, false)] {
            let tip = peg_in_bore(
                x,
                z,
                th,
                k,
                mu,
                (Vector3::new(fx, 0.0, -fz), Vector3::new(0.0, m, 0.0)),
                0.05,
            );
            let moved = (tip - Vector3::new(x, 0.0, z)).norm();
            if holds {
                assert!(
                    moved < 5e-6,
                    "F_x {fx}, M {m}: moved {moved} below the line {line}"
                );
            } else {
                assert!(
                    moved > 5e-5,
                    "F_x {fx}, M {m}: moved only {moved} above the line {line}"
                );
            }
        }
    }
}

#[test]
fn a_rigid_part_deforms_less_than_five_percent_of_the_clearance_at_the_force_limit() {
    // the peg pushed sideways into the bore's wall with the plant's 60 N, on
    // the example's 5e7 N/m part: 1.2 µm, within 5 % of the 50 µm radial clearance
    let (k, mu) = (5e7, 0.2);
    let th = 0.0;
    let (x, z) = (R_BORE - R_PEG, -CHAMFER - 8e-3);
    let soft = (Vector3::new(60.0, 0.0, 0.0), Vector3::zeros());
    let (_, penetration) = peg_in_bore_with(x - 1e-6, z, th, k, mu, soft, 0.05);
    assert!(
        penetration > 0.0 && penetration < 0.05 * (R_BORE - R_PEG),
        "{penetration}"
    );
    assert!(
        (penetration - 60.0 / k).abs() < 0.05 * 60.0 / k,
        "{penetration} vs {}",
        60.0 / k
    );
}

/// The tool step's system written out as the plain block products: M/h +
/// Bᵀ (K h + D) B with K = R diag(k) Rᵀ and D alike in the flange's axes,
/// B = [I, −S; 0, I], S = [ct − c]×; right-hand side M V/h + Bᵀ y with
/// y = −K e₀ + D v_f, gravity on the centre of mass, −ω × I ω, and an
/// external force at the tip and torque. Against the closed forms the step
/// builds (axisymmetric wrist, body of revolution or not).
#[test]
fn the_tool_steps_system_is_the_wrists_block_products() {
    let wrist = Wrist {
        lateral: 2.4e4,
        axial: 5e5,
        rocking: 30.0,
        torsion: 50.0,
        center: 0.012,
        damping_ratio: 0.3,
    };
    let (h, g) = (2.5e-4, Vector3::new(0.3, -0.2, -9.81));
    for inertia in [[2e-4, 2e-4, 5e-5], [2e-4, 3e-4, 5e-5]] {
        let mut t = tool(10e-3, 0.04, 0.2, Some(wrist.clone()));
        t.inertia = inertia;
        t.center_of_mass = 0.02;
        let q_f0 = UnitQuaternion::from_euler_angles(0.05, -0.03, 0.4);
        let f0 = Flange {
            p: Vector3::new(1e-3, -2e-3, 5e-3),
            q: q_f0,
            v: Vector3::new(0.01, 0.0, -0.005),
            w: Vector3::new(0.1, -0.2, 0.05),
        };
        let mut tb = ToolBody::new(&t, &f0).unwrap();
        // the body off its rest pose and moving, the flange moved over the step
        tb.c += Vector3::new(2e-5, -1e-5, 3e-5);
        tb.q = UnitQuaternion::from_euler_angles(0.01, 0.02, -0.01) * tb.q;
        tb.v = Vector3::new(-0.02, 0.01, 0.03);
        tb.w = Vector3::new(0.3, 0.1, -0.4);
        tb.external = (
            Vector3::new(1.0, -2.0, 0.5),
            Vector3::new(0.01, 0.02, -0.03),
        );
        let f1 = Flange {
            p: f0.p + f0.v * h,
            q: UnitQuaternion::from_scaled_axis(f0.w * h) * f0.q,
            ..f0
        };
        let (a, rhs) = tb.free_system(h, (&f0, &f1), &g);

        // the reference, from the declared wrist
        let m = t.mass;
        let d = t.center_of_mass - wrist.center;
        let i = Vector3::from(inertia);
        let rock = i.x.min(i.y) + m * d * d;
        let crit = |k: f64, inertia: f64| 2.0 * wrist.damping_ratio * (k * inertia).sqrt();
        let rf = f1.q.to_rotation_matrix().into_inner();
        let world =
            |x: f64, z: f64| rf * Matrix3::from_diagonal(&Vector3::new(x, x, z)) * rf.transpose();
        let kt = world(wrist.lateral, wrist.axial);
        let kr = world(wrist.rocking, wrist.torsion);
        let ct_ = world(crit(wrist.lateral, m), crit(wrist.axial, m));
        let cr = world(crit(wrist.rocking, rock), crit(wrist.torsion, i.z));
        let u = tb.q * Vector3::z();
        let c_tool = tb.c + u * (wrist.center - t.center_of_mass);
        let c_fl = f1.p + (f1.q * Vector3::z()) * wrist.center;
        let s = (c_tool - tb.c).cross_matrix();
        let mut b = nalgebra::Matrix6::identity();
        b.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-s));
        let mut kd = nalgebra::Matrix6::zeros();
        kd.fixed_view_mut::<3, 3>(0, 0).copy_from(&(kt * h + ct_));
        kd.fixed_view_mut::<3, 3>(3, 3).copy_from(&(kr * h + cr));
        let rot = tb.q.to_rotation_matrix().into_inner();
        let i_w = rot * Matrix3::from_diagonal(&i) * rot.transpose();
        let mut mass = nalgebra::Matrix6::zeros();
        mass.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m));
        mass.fixed_view_mut::<3, 3>(3, 3).copy_from(&i_w);
        let reference = mass / h + b.transpose() * kd * b;
        let theta = (tb.q * f0.q.inverse()).scaled_axis() - (f1.q * f0.q.inverse()).scaled_axis();
        let v_cf = f1.v + f1.w.cross(&(c_fl - f1.p));
        let y_t = -(kt * (c_tool - c_fl)) + ct_ * v_cf;
        let y_r = -(kr * theta) + cr * f1.w;
        let y = nalgebra::Vector6::new(y_t.x, y_t.y, y_t.z, y_r.x, y_r.y, y_r.z);
        let (fx, tx) = tb.external;
        let top = m * g + fx;
        let bottom = -tb.w.cross(&(i_w * tb.w)) + tx + (-u * t.center_of_mass).cross(&fx);
        let v = nalgebra::Vector6::new(tb.v.x, tb.v.y, tb.v.z, tb.w.x, tb.w.y, tb.w.z);
        let reference_rhs = mass * v / h
            + b.transpose() * y
            + nalgebra::Vector6::new(top.x, top.y, top.z, bottom.x, bottom.y, bottom.z);
        assert!(
            (a - reference).amax() <= 1e-12 * reference.amax(),
            "{inertia:?}: {a} vs {reference}"
        );
        assert!(
            (rhs - reference_rhs).amax() <= 1e-9 * reference_rhs.amax(),
            "{inertia:?}: {rhs} vs {reference_rhs}"
        );
    }
}

/// The force loop's mass along a row on the arm is what a unit tip force
/// along the row accelerates: m = 1/(dᵀ a), a the tip's acceleration J q̈
/// under that force from rest (the arm's forward dynamics, no gravity) — the
/// effective mass 1/(dᵀΛ̂⁻¹d), not dᵀΛ̂d (2.75× heavier at (30°, 30°) on
/// this arm, 125× at q₂ = 5°).
#[test]
fn the_arms_force_loop_mass_is_what_a_unit_tip_force_accelerates() {
    let deg = PI / 180.0;
    for (q1, q2) in [(30.0, 30.0), (10.0, 100.0), (60.0, 8.0)] {
        let arm = TwoLink::reference([q1 * deg, q2 * deg]);
        let t = arm.trig();
        let plant = arm_plant(arm.clone(), 0.0);
        let model = crate::sim::control::Model {
            mass: 1.0,
            inertia: [1e-3; 3],
            k_hat: 1e4,
            beta: 1.0,
            beta_m: 1.0,
            delta_k: 0.0,
            tip_mobility: plant.tip_mobility(),
            wrist_compliance: None,
        };
        for angle in [0.0f64, 40.0, 90.0, 135.0] {
            let d2 = Vector2::new((angle * deg).cos(), (angle * deg).sin());
            let qdd = arm.accel_at(&t, &Vector2::zeros(), &d2);
            let a = arm.jacobian_at(&t) * qdd;
            let probe = 1.0 / d2.dot(&a);
            let d = nalgebra::Vector6::new(d2.x, d2.y, 0.0, 0.0, 0.0, 0.0);
            let m = model.mass_along(&d);
            assert!(
                (m - probe).abs() < 1e-9 * probe,
                "q ({q1}°, {q2}°) along {angle}°: {m} kg vs the probe's {probe} kg"
            );
        }
    }
}

/// `controller impedance` on the arm is (7-5) and nothing else: τ = Jᵀ F +
/// ĝ(q), the same whatever the joints' speeds (no Ĉq̇, no Ĥ J⁻¹ J̇q̇, which
/// grow as 1/sin q₂ near the stretched singularity); J and ĝ written out here.
#[test]
fn impedance_on_the_arm_applies_the_transpose_jacobian_force_and_gravity_only() {
    let (l1, l2, m1, m2, g) = (0.5, 0.4, 2.0, 1.5, 9.81);
    let deg = PI / 180.0;
    let (q1, q2) = (20.0 * deg, 1.0 * deg);
    // the reference arm's links, written out for J and ĝ below
    let arm = |qd: Vector2<f64>| {
        let arm = TwoLink {
            d: 0.1,
            gravity: Vector2::new(0.0, -g),
            qd,
            ..TwoLink::reference([q1, q2])
        };
        assert_eq!((arm.l, arm.m_hat), ([l1, l2], [m1, m2]));
        arm_plant(arm, 0.0)
    };
    let f = Vector3::new(-3.0, 1.5, 0.0);
    let cmd = crate::sim::control::Command {
        force: nalgebra::Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0),
        force_only: true,
        ..Default::default()
    };
    let (s1, c1, s12, c12) = (q1.sin(), q1.cos(), (q1 + q2).sin(), (q1 + q2).cos());
    let jt_f = Vector2::new(
        (-l1 * s1 - l2 * s12) * f.x + (l1 * c1 + l2 * c12) * f.y,
        -l2 * s12 * f.x + l2 * c12 * f.y,
    );
    // holding the links' weight: ∂V/∂q, V = g Σ m_i y_i (centres at mid-link)
    let grav = Vector2::new(
        g * (m1 * l1 / 2.0 * c1 + m2 * (l1 * c1 + l2 / 2.0 * c12)),
        g * m2 * l2 / 2.0 * c12,
    );
    for qd in [Vector2::zeros(), Vector2::new(2.0, -3.0)] {
        let (held, _) = arm(qd).actuate(
            &cmd,
            &Matrix3::identity(),
            f64::INFINITY,
            f64::INFINITY,
            &Vector3::zeros(),
        );
        let Actuation::Joints(tau) = held else {
            panic!("an arm is actuated by its joints");
        };
        assert!(
            (tau - (jt_f + grav)).amax() < 1e-12,
            "q̇ {qd}: {tau} vs {}",
            jt_f + grav
        );
    }
}
