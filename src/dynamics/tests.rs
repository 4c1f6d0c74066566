//! The dynamics against identities every rigid-body model satisfies, the
//! planar arm's closed forms, and finite differences of the kinematics.

use super::urdf::chain;
use super::*;
use crate::kernel::two_link as closed;

const UR5E: &str = include_str!("../../robots/ur5e.urdf");
const TWO_LINK: &str = include_str!("../../robots/two_link.urdf");

fn ur5e() -> Chain {
    chain(UR5E, "base_link", "tool0").unwrap()
}

/// Deterministic configurations spread over the joints' range.
fn configurations(n: usize, count: usize) -> Vec<Vec<f64>> {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..count)
        .map(|_| (0..n).map(|_| 3.0 * next()).collect())
        .collect()
}

fn g() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -9.81)
}

#[test]
fn the_planar_urdf_is_the_closed_form_two_link_arm() {
    let c = chain(TWO_LINK, "base", "tip").unwrap();
    assert_eq!(c.dof(), 2);
    let gravity = Vector3::new(0.0, -9.81, 0.0);
    for q in [[0.3, 1.1], [-0.7, 0.2], [1.9, -2.5], [0.0, 0.0]] {
        let t = closed::Trig::of(q);
        let h = c.mass_matrix(&q);
        let hc = closed::inertia([0.5, 0.4], [2.0, 1.5], &t);
        assert!(
            (h.fixed_view::<2, 2>(0, 0) - hc).abs().max() < 1e-12,
            "{q:?}"
        );
        let tip = c.tip(&q).1;
        let tc = closed::tip([0.5, 0.4], &t);
        assert!((tip.xy() - tc).norm() < 1e-12 && tip.z.abs() < 1e-15);
        let j = c.jacobian(&q);
        let jc = closed::jacobian([0.5, 0.4], &t);
        assert!((j.fixed_view::<2, 2>(0, 0) - jc).abs().max() < 1e-12);
        // rotation about z only: the angular rows are [0, 0, 1, 1]
        assert!((j[(5, 0)] - 1.0).abs() < 1e-15 && (j[(5, 1)] - 1.0).abs() < 1e-15);
        // gravity in the plane: g(q) = −Σ mᵢ J_ciᵀ g, the midpoints' Jacobians written out
        let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
        let jc1 = [-0.25 * s1, 0.25 * c1];
        let jc2 = [
            [-0.5 * s1 - 0.2 * s12, -0.2 * s12],
            [0.5 * c1 + 0.2 * c12, 0.2 * c12],
        ];
        let gq = [
            -(2.0 * jc1[1] + 1.5 * jc2[1][0]) * gravity.y,
            -(1.5 * jc2[1][1]) * gravity.y,
        ];
        let tau = c.rnea(&q, &[0.0; 2], &[0.0; 2], &gravity, None);
        assert!(
            (tau[0] - gq[0]).abs() < 1e-12 && (tau[1] - gq[1]).abs() < 1e-12,
            "{q:?}: {tau} vs {gq:?}"
        );
        // and the simulator's arm uses the same mobility
        if let Some(wc) = closed::mobility([0.5, 0.4], [2.0, 1.5], &t) {
            let w = c.mobility(&q).unwrap();
            assert!(
                (w.fixed_view::<2, 2>(0, 0) - wc.fixed_view::<2, 2>(0, 0))
                    .abs()
                    .max()
                    < 1e-9
            );
        }
    }
}

#[test]
fn the_inertia_is_symmetric_positive_definite() {
    let c = ur5e();
    for q in configurations(6, 20) {
        let h = c.mass_matrix(&q);
        assert!((&h - h.transpose()).abs().max() < 1e-14);
        let e = h.clone().symmetric_eigen().eigenvalues;
        assert!(e.min() > 1e-4, "{q:?}: {e}");
    }
}

#[test]
fn gravity_torques_are_the_gradient_of_the_potential() {
    let c = ur5e();
    for q in configurations(6, 10) {
        let tau = c.rnea(&q, &[0.0; 6], &[0.0; 6], &g(), None);
        for i in 0..6 {
            let eps = 1e-6;
            let (mut a, mut b) = (q.clone(), q.clone());
            a[i] += eps;
            b[i] -= eps;
            let grad = (c.potential(&a, &g()) - c.potential(&b, &g())) / (2.0 * eps);
            assert!(
                (tau[i] - grad).abs() < 1e-6,
                "{q:?} joint {i}: {} vs {grad}",
                tau[i]
            );
        }
    }
}

#[test]
fn inverse_dynamics_is_the_inertia_times_acceleration_plus_the_bias() {
    let c = ur5e();
    let qs = configurations(6, 30);
    for k in 0..10 {
        let (q, qd, qdd) = (&qs[3 * k], &qs[3 * k + 1], &qs[3 * k + 2]);
        let tau = c.rnea(q, qd, qdd, &g(), None);
        let expected = c.mass_matrix(q) * DVector::from_column_slice(qdd) + c.bias(q, qd, &g());
        assert!((tau - expected).abs().max() < 1e-9);
    }
}

/// q̇ᵀḢq̇ = 2q̇ᵀ(C q̇): the identity behind Ḣ − 2C being skew (the energy
/// the Coriolis forces do is zero), Ḣ by central differences along q̇.
#[test]
fn the_coriolis_forces_do_no_work() {
    let c = ur5e();
    let qs = configurations(6, 20);
    for k in 0..10 {
        let (q, qd) = (&qs[2 * k], &qs[2 * k + 1]);
        let eps = 1e-6;
        let along = |s: f64| -> Vec<f64> { q.iter().zip(qd).map(|(a, b)| a + s * b).collect() };
        let hdot = (c.mass_matrix(&along(eps)) - c.mass_matrix(&along(-eps))) / (2.0 * eps);
        let v = DVector::from_column_slice(qd);
        let cq = c.bias(q, qd, &Vector3::zeros());
        let lhs = v.dot(&(hdot * &v));
        assert!(
            (lhs - 2.0 * v.dot(&cq)).abs() < 1e-6 * (1.0 + lhs.abs()),
            "{lhs} vs {}",
            2.0 * v.dot(&cq)
        );
    }
}

#[test]
fn the_jacobian_is_the_derivative_of_the_tip_pose() {
    let c = ur5e();
    for q in configurations(6, 10) {
        let j = c.jacobian(&q);
        for i in 0..6 {
            let eps = 1e-6;
            let (mut a, mut b) = (q.clone(), q.clone());
            a[i] += eps;
            b[i] -= eps;
            let ((ra, pa), (rb, pb)) = (c.tip(&a), c.tip(&b));
            let lin = (pa - pb) / (2.0 * eps);
            // the small rotation R₊R₋ᵀ ≈ 1 + 2ε ω×: its skew part's vee (acos of the
            // trace would lose the angle's digits)
            let d = ra * rb.transpose();
            let turn = Vector3::new(
                d[(2, 1)] - d[(1, 2)],
                d[(0, 2)] - d[(2, 0)],
                d[(1, 0)] - d[(0, 1)],
            ) / (4.0 * eps);
            let col = j.column(i);
            assert!((lin - col.fixed_rows::<3>(0)).norm() < 1e-7, "{q:?} {i}");
            assert!(
                (turn - col.fixed_rows::<3>(3)).norm() < 1e-7,
                "{q:?} {i}: {turn} vs {}",
                col.fixed_rows::<3>(3)
            );
        }
    }
}

#[test]
fn jdot_qdot_is_the_derivative_of_the_jacobian_along_the_motion() {
    let c = ur5e();
    let qs = configurations(6, 20);
    for k in 0..10 {
        let (q, qd) = (&qs[2 * k], &qs[2 * k + 1]);
        let eps = 1e-6;
        let along = |s: f64| -> Vec<f64> { q.iter().zip(qd).map(|(a, b)| a + s * b).collect() };
        let jdot = (c.jacobian(&along(eps)) - c.jacobian(&along(-eps))) / (2.0 * eps);
        let expected = jdot * DVector::from_column_slice(qd);
        let got = c.jdot_qd(q, qd);
        for r in 0..6 {
            assert!(
                (got[r] - expected[r]).abs() < 1e-6,
                "{k} row {r}: {} vs {}",
                got[r],
                expected[r]
            );
        }
    }
}

#[test]
fn a_tip_wrench_enters_as_minus_the_transpose_jacobian() {
    let c = ur5e();
    let q = &configurations(6, 1)[0];
    let w = Vector6::new(3.0, -2.0, 5.0, 0.4, 0.1, -0.3);
    let zero = [0.0; 6];
    let with = c.rnea(q, &zero, &zero, &g(), Some(&w));
    let without = c.rnea(q, &zero, &zero, &g(), None);
    let jt = c.jacobian(q).transpose() * DVector::from_column_slice(w.as_slice());
    assert!((without - with - jt).abs().max() < 1e-12);
}

/// Free motion under gravity with zero joint torque, RK4 at 0.1 ms: the
/// energy ½q̇ᵀHq̇ + V holds to the integrator's error.
#[test]
fn free_motion_conserves_energy() {
    let c = ur5e();
    let mut q = vec![0.3, -1.2, 1.0, -0.5, 0.8, 0.2];
    let mut qd = vec![0.5, -0.4, 0.9, 1.2, -0.7, 2.0];
    let energy = |q: &[f64], qd: &[f64]| c.kinetic_energy(q, qd) + c.potential(q, &g());
    let e0 = energy(&q, &qd);
    let accel = |q: &[f64], qd: &[f64]| -> Vec<f64> {
        let h = c.mass_matrix(q);
        let rhs = -c.bias(q, qd, &g());
        h.cholesky().unwrap().solve(&rhs).as_slice().to_vec()
    };
    let dt = 1e-4;
    for _ in 0..3000 {
        let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + s * y).collect()
        };
        let k1 = (qd.clone(), accel(&q, &qd));
        let k2 = (
            add(&qd, &k1.1, dt / 2.0),
            accel(&add(&q, &k1.0, dt / 2.0), &add(&qd, &k1.1, dt / 2.0)),
        );
        let k3 = (
            add(&qd, &k2.1, dt / 2.0),
            accel(&add(&q, &k2.0, dt / 2.0), &add(&qd, &k2.1, dt / 2.0)),
        );
        let k4 = (
            add(&qd, &k3.1, dt),
            accel(&add(&q, &k3.0, dt), &add(&qd, &k3.1, dt)),
        );
        for i in 0..6 {
            q[i] += dt / 6.0 * (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i]);
            qd[i] += dt / 6.0 * (k1.1[i] + 2.0 * k2.1[i] + 2.0 * k3.1[i] + k4.1[i]);
        }
    }
    let e1 = energy(&q, &qd);
    assert!((e1 - e0).abs() < 1e-7 * e0.abs().max(1.0), "{e0} → {e1}");
}

#[test]
fn a_description_that_is_not_a_chain_is_refused_with_a_reason() {
    let e = |text: &str, base: &str, tip: &str| chain(text, base, tip).unwrap_err().message;
    assert!(e(UR5E, "base_link", "gripper").contains("no link `gripper`"));
    assert!(e(UR5E, "tool0", "base_link").contains("is not below"));
    assert!(e("<robot name=\"x\"><link name=\"a\"", "a", "a").contains("not XML"));
    assert!(e("not xml at all", "a", "b").contains("not XML"));
    assert!(e("<root/>", "a", "b").contains("not a URDF robot"));
    let floating = r#"<robot name="f"><link name="a"/><link name="b"/>
        <joint name="j" type="floating"><parent link="a"/><child link="b"/></joint></robot>"#;
    assert!(e(floating, "a", "b").contains("is Floating"));
    assert!(e(TWO_LINK, "base", "base").contains("no joint moves"));
}

/// Pinocchio's numbers for one state of a chain (`tests/reference/pinocchio_reference.py`).
struct Reference<'a, const N: usize> {
    q: [f64; N],
    qd: [f64; N],
    qdd: [f64; N],
    h: &'a [[f64; N]; N],
    jacobian: &'a [[f64; N]; 6],
    gravity: &'a [f64; N],
    tau: &'a [f64; N],
    jdot_qd: &'a [f64; 6],
    tip: &'a [f64; 3],
}

/// The chain's H, J, g(q), RNEA, J̇q̇ and tip against the reference, to 1e-9.
fn matches<const N: usize>(c: &Chain, r: &Reference<N>) {
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() < 1e-9 * (1.0 + want.abs()),
            "{what}: {got} vs {want}"
        );
    };
    let (q, qd, qdd) = (&r.q, &r.qd, &r.qdd);
    let h = c.mass_matrix(q);
    let j = c.jacobian(q);
    let gq = c.rnea(q, &[0.0; N], &[0.0; N], &g(), None);
    let tau = c.rnea(q, qd, qdd, &g(), None);
    let a = c.jdot_qd(q, qd);
    let tip = c.tip(q).1;
    for k in 0..N {
        for i in 0..N {
            close(h[(i, k)], r.h[i][k], "H");
        }
        for i in 0..6 {
            close(j[(i, k)], r.jacobian[i][k], "J");
        }
        close(gq[k], r.gravity[k], "g(q)");
        close(tau[k], r.tau[k], "RNEA");
    }
    for k in 0..6 {
        close(a[k], r.jdot_qd[k], "J'q'");
    }
    for k in 0..3 {
        close(tip[k], r.tip[k], "tip");
    }
}

/// The UR5e of `robots/ur5e.urdf` against Pinocchio, an independent
/// implementation (`tests/reference/pinocchio_reference.py` wrote these numbers).
mod pinocchio {
    use super::*;

    // Pinocchio 4.1.0, robots/ur5e.urdf, q = [0.3, -1.2, 1.0, -0.5, 0.8, 0.2], q' = [0.5, -0.4, 0.9, 1.2, -0.7, 2.0], q'' = [1.0, -0.5, 0.3, 2.0, -1.5, 0.7], g = -9.81 z
    const H: [[f64; 6]; 6] = [
        [
            1.7912116180366824,
            -0.4069912777568153,
            -0.021142512140320452,
            0.016921007141455998,
            -0.03355173035475214,
            0.00011860222557944007,
        ],
        [
            -0.4069912777568153,
            3.1664912107596823,
            1.2028196274337168,
            0.0492671631481765,
            -0.0033183131257138385,
            0.00017880324532854985,
        ],
        [
            -0.021142512140320452,
            1.2028196274337168,
            0.7938146191077516,
            0.07187832134199323,
            -0.011434476917918214,
            0.00017880324532854985,
        ],
        [
            0.016921007141455998,
            0.0492671631481765,
            0.07187832134199323,
            0.022779599506234635,
            -0.003944689996121592,
            0.00017880324532854985,
        ],
        [
            -0.03355173035475214,
            -0.0033183131257138385,
            -0.011434476917918214,
            -0.003944689996121592,
            0.006266823155564996,
            -5.26378877985234e-14,
        ],
        [
            0.00011860222557944007,
            0.00017880324532854985,
            0.00017880324532854985,
            0.00017880324532854985,
            -5.26378877985234e-14,
            0.000256640625,
        ],
    ];
    const GRAVITY: [[f64; 6]; 1] = [[
        0.0,
        -34.5267278790712,
        -19.555095606659158,
        -1.4834983785219285,
        0.2517342802661893,
        0.0,
    ]];
    const TAU: [[f64; 6]; 1] = [[
        1.6643936017155478,
        -36.917953355611075,
        -19.872933303707136,
        -1.376374673488734,
        0.1907467653158852,
        0.0006791747665103697,
    ]];
    const JACOBIAN: [[f64; 6]; 6] = [
        [
            0.38787254986349134,
            -0.423986408221145,
            -0.04556175526260886,
            0.02887625987653064,
            -0.07181797719094829,
            5.551115123125783e-17,
        ],
        [
            -0.5680045151213281,
            -0.13115436526347507,
            -0.014093902390521384,
            0.008932473958480458,
            0.052573102519013704,
            2.7755575615628914e-17,
        ],
        [
            0.0,
            -0.6572596153774215,
            -0.5032575697248353,
            -0.11887545789550025,
            0.04470354620973252,
            5.551115123125783e-17,
        ],
        [
            0.0,
            0.29552020666133955,
            0.29552020666133955,
            0.29552020666133955,
            -0.6154446636652444,
            -0.318268021294841,
        ],
        [
            0.0,
            -0.955336489125606,
            -0.955336489125606,
            -0.955336489125606,
            -0.19037934372156445,
            -0.8277306999887133,
        ],
        [
            1.0,
            -2.0510348974767112e-10,
            -2.0510348974767112e-10,
            -2.0510348974767112e-10,
            -0.7648421872844885,
            0.4621334817098426,
        ],
    ];
    const JDOT_QD: [[f64; 6]; 1] = [[
        0.6890306300435607,
        0.5195253664057972,
        0.10825770558788994,
        0.2120362957772648,
        -1.3239581471101458,
        -1.7272023369109846,
    ]];
    const TIP: [[f64; 3]; 1] = [[
        -0.5680045151213281,
        -0.38787254986349134,
        0.6063084517525907,
    ]];

    #[test]
    fn the_ur5e_matches_pinocchio() {
        matches(
            &ur5e(),
            &Reference {
                q: [0.3, -1.2, 1.0, -0.5, 0.8, 0.2],
                qd: [0.5, -0.4, 0.9, 1.2, -0.7, 2.0],
                qdd: [1.0, -0.5, 0.3, 2.0, -1.5, 0.7],
                h: &H,
                jacobian: &JACOBIAN,
                gravity: &GRAVITY[0],
                tau: &TAU[0],
                jdot_qd: &JDOT_QD[0],
                tip: &TIP[0],
            },
        );
    }
}

/// The fictitious-arm inverse kinematics (7.2.2.1's remark) puts the UR5e's
/// tool where forward kinematics of a known configuration put it, from a
/// start 0.3 rad off in every joint; a target 2 m away is reported with its
/// remaining error.
#[test]
fn the_fictitious_arm_finds_a_pose_and_reports_one_out_of_reach() {
    let c = ur5e();
    let opts = IkOptions::default();
    for q in configurations(6, 5) {
        let target = c.tip(&q);
        let q0: Vec<f64> = q.iter().map(|x| x + 0.3).collect();
        let found = c.inverse_kinematics(&target, true, &q0, &opts).unwrap();
        let (r, p) = c.tip(&found);
        assert!((p - target.1).norm() < 1e-8, "{q:?}");
        assert!((r - target.0).abs().max() < 1e-8);
    }
    let far = (Matrix3::identity(), Vector3::new(2.0, 0.0, 0.5));
    let miss = c
        .inverse_kinematics(&far, false, &[0.0, -1.0, 1.0, 0.0, 0.0, 0.0], &opts)
        .unwrap_err();
    // the arm stretches towards it: the miss is the distance beyond its reach
    let reach = 0.425 + 0.3922 + 0.1333 + 0.0997 + 0.0996 + 0.1625;
    assert!(
        miss.position_error > (2.0f64.hypot(0.5) - reach) * 0.9,
        "{miss:?}"
    );
}

/// The Panda of `robots/panda.urdf` (7 joints) against Pinocchio, and the
/// fictitious-arm inverse kinematics on a redundant arm.
mod panda {
    use super::*;

    const PANDA: &str = include_str!("../../robots/panda.urdf");

    fn panda() -> Chain {
        chain(PANDA, "panda_link0", "panda_link8").unwrap()
    }

    // Pinocchio 4.1.0, robots/panda.urdf, q = [0.1, -0.5, 0.3, -2.0, 0.4, 1.5, 0.7], q' = [0.5, -0.4, 0.9, 1.2, -0.7, 2.0, -1.1], q'' = [1.0, -0.5, 0.3, 2.0, -1.5, 0.7, 0.4], g = -9.81 z
    const H: [[f64; 7]; 7] = [
        [
            0.6218206729023242,
            -0.3376670721518614,
            0.7009025985886054,
            0.1210923648360272,
            0.02754206996184145,
            -0.023969088947763353,
            -0.007248263152055331,
        ],
        [
            -0.3376670721518614,
            1.788425574900991,
            -0.21029447761670014,
            -0.7803887432134371,
            -0.02329369351753102,
            -0.04282119709151689,
            0.0028839361181559496,
        ],
        [
            0.7009025985886054,
            -0.21029447761670014,
            1.1182368285127566,
            -0.012411908499708073,
            0.014473805934792968,
            -0.04098148064891081,
            -0.006987845008040164,
        ],
        [
            0.1210923648360272,
            -0.7803887432134371,
            -0.012411908499708073,
            0.7873533148686498,
            0.03625405764039592,
            0.08304232451428335,
            -0.004439335089394107,
        ],
        [
            0.02754206996184145,
            -0.02329369351753102,
            0.014473805934792968,
            0.03625405764039592,
            0.028989931932851126,
            0.0009044201136895872,
            -0.0013202688300028684,
        ],
        [
            -0.023969088947763353,
            -0.04282119709151689,
            -0.04098148064891081,
            0.08304232451428335,
            0.0009044201136895872,
            0.03240076603135449,
            -0.0014968510918322601,
        ],
        [
            -0.007248263152055331,
            0.0028839361181559496,
            -0.006987845008040164,
            -0.004439335089394107,
            -0.0013202688300028684,
            -0.0014968510918322601,
            0.004909651967360946,
        ],
    ];
    const GRAVITY: [[f64; 7]; 1] = [[
        2.220446049250313e-15,
        -8.148085745152244,
        -4.113084626488607,
        18.083983881377776,
        0.7837917506143746,
        1.6284422947312702,
        -0.01936295437323342,
    ]];
    const TAU: [[f64; 7]; 1] = [[
        2.415827958147423,
        -14.646169734237224,
        -2.4538855958796346,
        20.529755331155858,
        0.9750184173918508,
        1.5697149699289068,
        -0.06129509192064521,
    ]];
    const JACOBIAN: [[f64; 7]; 6] = [
        [
            -0.2229580669220966,
            0.3098186763434746,
            -0.21056732060361666,
            -0.02586917933222521,
            -0.04112006674770563,
            0.10880831096853871,
            0.0,
        ],
        [
            0.3340488015366283,
            0.031085555223768026,
            0.44169038880750844,
            0.060596833421582036,
            0.10120334702204303,
            0.02056391592240997,
            5.551115123125783e-17,
        ],
        [
            0.0,
            -0.3546386145248828,
            -0.09036930347636643,
            0.46001558736828674,
            0.028744908384689363,
            0.08325188782309884,
            0.0,
        ],
        [
            0.0,
            -0.09983341664682815,
            -0.4770304078493363,
            0.35342224933445654,
            0.930222161236029,
            0.36403344591107106,
            -0.11222911506218194,
        ],
        [
            0.0,
            0.9950041652780258,
            -0.047862689571586195,
            -0.9246726501586032,
            0.3633984993030225,
            -0.8959470664983572,
            0.22903729011440369,
        ],
        [
            1.0,
            -2.0510348974767112e-10,
            0.8775825618903728,
            0.14167993409102966,
            0.05126657243938325,
            -0.254476922904808,
            -0.9669263392158733,
        ],
    ];
    const JDOT_QD: [[f64; 6]; 1] = [[
        -2.794057516616907,
        0.22183933833304703,
        0.8572371192106787,
        1.5643984678845981,
        0.15487731370827307,
        2.2627147854653384,
    ]];
    const TIP: [[f64; 3]; 1] = [[0.3340488015366283, 0.2229580669220966, 0.6443742505903731]];

    #[test]
    fn the_panda_matches_pinocchio() {
        let c = panda();
        assert_eq!(c.dof(), 7);
        matches(
            &c,
            &Reference {
                q: [0.1, -0.5, 0.3, -2.0, 0.4, 1.5, 0.7],
                qd: [0.5, -0.4, 0.9, 1.2, -0.7, 2.0, -1.1],
                qdd: [1.0, -0.5, 0.3, 2.0, -1.5, 0.7, 0.4],
                h: &H,
                jacobian: &JACOBIAN,
                gravity: &GRAVITY[0],
                tau: &TAU[0],
                jdot_qd: &JDOT_QD[0],
                tip: &TIP[0],
            },
        );
    }

    /// Seven joints for a six-dimensional pose: the fictitious arm settles in
    /// one of infinitely many solutions, within the joint limits.
    #[test]
    fn the_redundant_panda_reaches_a_pose_within_its_limits() {
        let c = panda();
        let opts = IkOptions::default();
        let q_star = [0.1, -0.5, 0.3, -2.0, 0.4, 1.5, 0.7];
        let target = c.tip(&q_star);
        let q0 = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        let found = c.inverse_kinematics(&target, true, &q0, &opts).unwrap();
        let (r, p) = c.tip(&found);
        assert!((p - target.1).norm() < 1e-8 && (r - target.0).abs().max() < 1e-8);
        for (qi, b) in found.iter().zip(&c.bodies) {
            assert!(*qi >= b.limits.lower && *qi <= b.limits.upper, "{found:?}");
        }
    }
}

#[test]
fn the_snapshot_is_the_separate_algorithms_at_one_state() {
    const PANDA: &str = include_str!("../../robots/panda.urdf");
    let panda = chain(PANDA, "panda_link0", "panda_link8").unwrap();
    for c in [ur5e(), panda] {
        let n = c.dof();
        for (q, qd) in configurations(n, 6)
            .iter()
            .zip(configurations(n, 7).iter().skip(1))
        {
            let s = c.snapshot(q, qd, &g()).unwrap();
            assert_eq!(s.n, n);
            let (r, p) = c.tip(q);
            assert!((s.tip.0 - r).abs().max() < 1e-13 && (s.tip.1 - p).norm() < 1e-13);
            let j = c.jacobian(q);
            let h = c.mass_matrix(q);
            let b = c.bias(q, qd, &g());
            let gq = c.rnea(q, &vec![0.0; n], &vec![0.0; n], &g(), None);
            let jd = c.jdot_qd(q, qd);
            for i in 0..6 {
                for k in 0..super::MAX_DOF {
                    let want = if k < n { j[(i, k)] } else { 0.0 };
                    assert!((s.jacobian[(i, k)] - want).abs() < 1e-12, "J {i},{k}");
                }
            }
            for i in 0..super::MAX_DOF {
                for k in 0..super::MAX_DOF {
                    let want = match (i < n, k < n) {
                        (true, true) => h[(i, k)],
                        _ => f64::from(u8::from(i == k)),
                    };
                    assert!((s.mass[(i, k)] - want).abs() < 1e-11, "H {i},{k}");
                }
                let (bw, gw) = if i < n { (b[i], gq[i]) } else { (0.0, 0.0) };
                assert!(
                    (s.bias[i] - bw).abs() < 1e-10,
                    "bias {i}: {} {bw}",
                    s.bias[i]
                );
                assert!(
                    (s.gravity[i] - gw).abs() < 1e-10,
                    "g {i}: {} {gw}",
                    s.gravity[i]
                );
            }
            assert!((s.jdot_qd - jd).norm() < 1e-10, "{} {}", s.jdot_qd, jd);
        }
    }
}

#[test]
fn a_chain_serializes_and_reads_back_with_its_unbounded_limits() {
    let mut c = ur5e();
    c.bodies[0].limits.lower = f64::NEG_INFINITY;
    c.bodies[0].limits.upper = f64::INFINITY;
    let text = serde_json::to_string(&c).unwrap();
    let back: Chain = serde_json::from_str(&text).unwrap();
    assert_eq!(back, c);
    assert!(serde_json::from_str::<Chain>(&text.replacen("\"-inf\"", "\"-infinity\"", 1)).is_err());
}
