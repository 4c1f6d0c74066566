//! The planar two-link arm of Fig. 7-3 in closed form, shared by the
//! simulator's plant and the lints that must see the arm as the simulator
//! does: kinematics, the joint-space inertia H(q), the tip mobility
//! Λ⁻¹ = J H⁻¹ Jᵀ (the inverse of the end-effector inertia of (7-29)), the
//! effective mass 1/(dᵀ Λ⁻¹ d) a force along d meets, the inverse
//! kinematics, and the configurations a phase's commanded motion visits.
//!
//! Point masses m₁, m₂ at the links' midpoints (l_c = l/2):
//!
//!   H₁₁ = m₁l_c1² + m₂(l₁² + l_c2² + 2l₁l_c2 c₂),  H₁₂ = m₂(l_c2² + l₁l_c2 c₂),  H₂₂ = m₂l_c2²,
//!   x = (l₁c₁ + l₂c₁₂, l₁s₁ + l₂s₁₂) from the shoulder,  J = [−l₁s₁ − l₂s₁₂, −l₂s₁₂; l₁c₁ + l₂c₁₂, l₂c₁₂].
//!
//! Out of the arm's plane the tip carries the total link mass (the arm moves
//! in its plane; a force across it meets the whole arm), which is what the
//! simulator's mobility has on its z.

use super::algebra;
use crate::model::spec::TwoLinkSpec;
use crate::model::task::{ConstraintRow, Path, Uncertain};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// Below this |det J| \[m²\] the arm is taken as singular: J is not inverted,
/// and the tip mobility is undefined (the simulator then scales its force
/// loop by the total estimated mass).
pub const SINGULAR_DET: f64 = 1e-6;

/// The sines and cosines of one configuration, computed once and shared by
/// the kinematics and the dynamics of that configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trig {
    pub s1: f64,
    pub c1: f64,
    pub s12: f64,
    pub c12: f64,
    pub s2: f64,
    pub c2: f64,
}

impl Trig {
    pub fn of(q: [f64; 2]) -> Trig {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        // q₁ + q₂ by the addition formulas: two sincos instead of three
        let (s12, c12) = (s1 * c2 + c1 * s2, c1 * c2 - s1 * s2);
        Trig {
            s1,
            c1,
            s12,
            c12,
            s2,
            c2,
        }
    }
}

/// The tip from the shoulder, in the arm's plane \[m\].
#[inline]
pub fn tip(l: [f64; 2], t: &Trig) -> Vector2<f64> {
    Vector2::new(l[0] * t.c1 + l[1] * t.c12, l[0] * t.s1 + l[1] * t.s12)
}

/// J(q): the tip's velocity per joint rate.
#[inline]
pub fn jacobian(l: [f64; 2], t: &Trig) -> Matrix2<f64> {
    let [l1, l2] = l;
    Matrix2::new(
        -l1 * t.s1 - l2 * t.s12,
        -l2 * t.s12,
        l1 * t.c1 + l2 * t.c12,
        l2 * t.c12,
    )
}

/// H(q) for link masses `m`.
#[inline]
pub fn inertia(l: [f64; 2], m: [f64; 2], t: &Trig) -> Matrix2<f64> {
    let [l1, l2] = l;
    let (lc1, lc2) = (l1 / 2.0, l2 / 2.0);
    let h11 = m[0] * lc1 * lc1 + m[1] * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * t.c2);
    let h12 = m[1] * (lc2 * lc2 + l1 * lc2 * t.c2);
    Matrix2::new(h11, h12, h12, m[1] * lc2 * lc2)
}

/// g(q) = −Σ mᵢ J_ciᵀ g: the joint torques gravity's potential asks for
/// (H q̈ + C q̇ + g(q) = τ + JᵀF), gravity `g` in the arm's plane \[m/s²\].
pub fn gravity_torques(l: [f64; 2], m: [f64; 2], t: &Trig, g: &Vector2<f64>) -> Vector2<f64> {
    let [l1, l2] = l;
    let (lc1, lc2) = (l1 / 2.0, l2 / 2.0);
    let c1 = lc1 * (-t.s1 * g.x + t.c1 * g.y);
    let c2a = (-l1 * t.s1 - lc2 * t.s12) * g.x + (l1 * t.c1 + lc2 * t.c12) * g.y;
    let c2b = -lc2 * t.s12 * g.x + lc2 * t.c12 * g.y;
    -Vector2::new(m[0] * c1 + m[1] * c2a, m[1] * c2b)
}

/// The tip mobility for forces in world axes, Λ⁻¹ = J H⁻¹ Jᵀ in the arm's
/// plane and 1/(m₁ + m₂) across it: a unit force along d accelerates the tip
/// by Λ⁻¹ d. `None` at a singularity (|det J| < [`SINGULAR_DET`]).
pub fn mobility(l: [f64; 2], m: [f64; 2], t: &Trig) -> Option<Matrix3<f64>> {
    let j = jacobian(l, t);
    if j.determinant().abs() < SINGULAR_DET {
        return None;
    }
    let w = j * inertia(l, m, t).try_inverse()? * j.transpose();
    Some(Matrix3::new(
        w[(0, 0)],
        w[(0, 1)],
        0.0,
        w[(1, 0)],
        w[(1, 1)],
        0.0,
        0.0,
        0.0,
        1.0 / (m[0] + m[1]),
    ))
}

/// The effective mass 1/(dᵀ Λ⁻¹ d) a tip force along the unit world
/// direction `d` meets \[kg\]: what (7-19) scales by on an arm. At a
/// singularity, the total link mass (what the simulator falls back to).
pub fn effective_mass(l: [f64; 2], m: [f64; 2], q: [f64; 2], d: [f64; 3]) -> f64 {
    let d = Vector3::from(d);
    mobility(l, m, &Trig::of(q))
        .map(|w| d.dot(&(w * d)))
        .filter(|a| *a > 0.0 && a.is_finite())
        .map_or(m[0] + m[1], |a| 1.0 / a)
}

/// The lightest effective mass the tip has in any configuration and
/// direction \[kg\]: m₁m₂/(4(m₁ + m₂)), a quarter of the links' reduced
/// mass, whatever the lengths. It is the tangential mass of the stretched
/// arm (q₂ → 0): with the tip moving at v across the arm, link 1's midpoint
/// at (l₁/2)q̇₁ and link 2's at (v + l₁q̇₁)/2, the kinetic energy is least at
/// q̇₁ = −m₂v/(l₁(m₁ + m₂)), where it is ½v²·m₁m₂/(4(m₁ + m₂)). Bending the
/// elbow only adds to it (the test scans q₂). The simulator's step size
/// takes the contact's rate against this mass.
pub fn lightest_mass(m: [f64; 2]) -> f64 {
    m[0] * m[1] / (4.0 * (m[0] + m[1]))
}

/// The joint angles that put the tip at `x` (from the shoulder, in the arm's
/// plane), on the elbow side `elbow` (the sign of q₂: +1 or −1); `None` when
/// `x` is out of reach. q₂ = ±acos((|x|² − l₁² − l₂²)/(2 l₁ l₂)),
/// q₁ = atan2(x_y, x_x) − atan2(l₂ s₂, l₁ + l₂ c₂).
pub fn inverse(l: [f64; 2], x: Vector2<f64>, elbow: f64) -> Option<[f64; 2]> {
    let [l1, l2] = l;
    let c2 = (x.norm_squared() - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !(-1.0..=1.0).contains(&c2) {
        return None;
    }
    let q2 = elbow.signum() * c2.acos();
    let q1 = x.y.atan2(x.x) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
    Some([q1, q2])
}

/// The mass the force loop meets along the unit world direction `d` at each
/// configuration of `qs`: the true effective mass, the controller's (from the
/// estimated link masses), and the link masses' bound. The bound carries
/// over: H is linear in the link masses with positive semidefinite terms, so
/// m̂ᵢ/mᵢ ∈ [a, b] for both links puts Ĥ between aH and bH, Λ̂ between aΛ
/// and bΛ, and m̂_eff/m_eff in [a, b].
pub fn effective_masses(
    arm: &TwoLinkSpec,
    qs: &[[f64; 2]],
    d: [f64; 3],
) -> Vec<([f64; 2], Uncertain)> {
    qs.iter()
        .map(|q| {
            let l = arm.link_lengths;
            (
                *q,
                Uncertain {
                    value: effective_mass(l, arm.link_masses, *q, d),
                    estimate: effective_mass(l, arm.link_masses_estimate, *q, d),
                    ratio_bounds: arm.mass_ratio_bounds,
                },
            )
        })
        .collect()
}

/// How many points of a phase's planned motion [`sweep`] samples (the ends
/// included).
pub const SWEEP_POINTS: usize = 17;

/// The points of the world plane the tip is planned through in a phase: the
/// xy of [`algebra::tip_sweep`] (see it for how a phase is swept).
pub fn sweep(
    start_tip: [f64; 3],
    rotation: &[[f64; 3]; 3],
    motion: &[ConstraintRow],
    paths: &[Path],
    duration: f64,
) -> Vec<(f64, Vector2<f64>)> {
    algebra::tip_sweep(start_tip, rotation, motion, paths, duration)
        .into_iter()
        .map(|(t, x)| (t, x.xy()))
        .collect()
}

/// The configurations of the arm a phase can visit, for the lints that
/// depend on the configuration (the force loop's and the bias's effective
/// mass, the joints' torques): the declared start and the [`planned`] ones.
pub fn configurations(
    arm: &TwoLinkSpec,
    start_tip: [f64; 3],
    rotation: &[[f64; 3]; 3],
    motion: &[ConstraintRow],
    paths: &[Path],
    duration: f64,
) -> Vec<[f64; 2]> {
    std::iter::once(arm.start_angles)
        .chain(
            planned(arm, start_tip, rotation, motion, paths, duration)
                .into_iter()
                .map(|(_, q)| q),
        )
        .collect()
}

/// The reachable points of the phase's [`sweep`] after its start, as
/// configurations on the declared start's elbow side, with the time each is
/// reached (a separate check reports the points out of reach).
pub fn planned(
    arm: &TwoLinkSpec,
    start_tip: [f64; 3],
    rotation: &[[f64; 3]; 3],
    motion: &[ConstraintRow],
    paths: &[Path],
    duration: f64,
) -> Vec<(f64, [f64; 2])> {
    let elbow = if arm.start_angles[1] < 0.0 { -1.0 } else { 1.0 };
    let base = Vector2::new(arm.base[0], arm.base[1]);
    sweep(start_tip, rotation, motion, paths, duration)
        .into_iter()
        .skip(1)
        .filter_map(|(t, x)| inverse(arm.link_lengths, x - base, elbow).map(|q| (t, q)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_3, FRAC_PI_6};

    const L: [f64; 2] = [0.5, 0.4];
    const M: [f64; 2] = [2.0, 1.5];

    #[test]
    fn the_inverse_kinematics_inverts_the_tip_on_both_elbow_sides() {
        for q in [[0.3, 1.1], [-0.7, 0.2], [1.9, -2.5], [0.0, -0.4]] {
            let x = tip(L, &Trig::of(q));
            let back = inverse(L, x, q[1]).unwrap();
            assert!((back[0] - q[0]).abs() < 1e-12 && (back[1] - q[1]).abs() < 1e-12);
        }
        assert!(inverse(L, Vector2::new(0.95, 0.0), 1.0).is_none());
        assert!(inverse(L, Vector2::new(0.05, 0.0), 1.0).is_none());
    }

    /// The effective mass is what a tip force along d meets: apply F d at the
    /// tip of the arm at rest, q̈ = H⁻¹ Jᵀ F d, and the tip's acceleration
    /// along d is F/m_eff (written from H and J directly, not the mobility).
    #[test]
    fn the_effective_mass_is_the_tips_response_to_a_force_along_d() {
        for (q, d) in [
            ([FRAC_PI_6, FRAC_PI_6], [0.0, 1.0, 0.0]),
            ([0.3, 1.2], [0.6, 0.8, 0.0]),
            ([0.2, 0.0873], [1.0, 0.0, 0.0]),
        ] {
            let t = Trig::of(q);
            let (h, j) = (inertia(L, M, &t), jacobian(L, &t));
            let dv = Vector2::new(d[0], d[1]);
            let qdd = h.try_inverse().unwrap() * j.transpose() * (dv * 10.0);
            let along = (j * qdd).dot(&dv);
            let m = effective_mass(L, M, q, d);
            assert!((10.0 / along - m).abs() < 1e-9 * m, "{q:?} {d:?}: {m}");
        }
        // across the plane, the whole arm
        assert_eq!(effective_mass(L, M, [0.3, 1.0], [0.0, 0.0, 1.0]), 3.5);
        // stretched out, the arm is rigid along itself: the total mass stands in
        assert_eq!(effective_mass(L, M, [0.3, 0.0], [1.0, 0.0, 0.0]), 3.5);
    }

    /// The least eigenvalue of Λ = J⁻ᵀ H J⁻¹ over a scan of the elbow (the
    /// eigenvalues do not depend on q₁) never falls below the closed form,
    /// and approaches it as the arm stretches.
    #[test]
    fn no_configuration_is_lighter_than_the_stretched_arms_tangential_mass() {
        for m in [M, [1.0, 1.0], [5.0, 0.5], [0.5, 5.0]] {
            let closed = lightest_mass(m);
            let mut least = f64::INFINITY;
            for k in 1..2000 {
                let q2 = std::f64::consts::PI * k as f64 / 2000.0;
                let t = Trig::of([0.3, q2]);
                let j = jacobian(L, &t);
                let w = j * inertia(L, m, &t).try_inverse().unwrap() * j.transpose();
                // the largest mobility is the least mass
                let e = w.symmetric_eigenvalues();
                least = least.min(1.0 / e.max());
            }
            assert!(least >= closed * (1.0 - 1e-9), "{m:?}: {least} < {closed}");
            assert!(least < closed * 1.001, "{m:?}: {least} vs {closed}");
        }
    }

    /// A ramp from −0.4 m/s to 0 over 2 s moves the reference 0.4 m and holds
    /// it there: ∫(−0.4 + 0.2t)dt = −0.4t + 0.1t² to t = 2 s.
    #[test]
    fn the_sweep_integrates_a_ramp() {
        use crate::model::axis::VarKind;
        use crate::model::task::{Origin, Setpoint};
        let rows: Vec<ConstraintRow> = (0..6)
            .map(|i| ConstraintRow {
                kind: VarKind::Velocity,
                origin: Origin::Artificial,
                coef: std::array::from_fn(|j| if j == i { 1.0 } else { 0.0 }),
                setpoint: if i == 0 {
                    Setpoint::Ramp {
                        from: -0.4,
                        to: 0.0,
                        duration: 2.0,
                    }
                } else {
                    Setpoint::Constant { value: 0.0 }
                },
                text: String::new(),
                span: Default::default(),
            })
            .collect();
        let eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let pts = sweep([0.9, 0.0, 0.0], &eye, &rows, &[], 6.0);
        for (t, x) in &pts {
            let tt = t.min(2.0);
            let expected = 0.9 - 0.4 * tt + 0.1 * tt * tt;
            // trapezoidal on a piecewise-linear velocity: exact up to the ramp's kink
            assert!((x.x - expected).abs() < 2e-3, "{t}: {} vs {expected}", x.x);
        }
        assert!((pts.last().unwrap().1.x - 0.5).abs() < 1e-3);
    }

    #[test]
    fn a_phases_configurations_follow_its_commanded_motion() {
        use crate::model::axis::VarKind;
        use crate::model::task::{Origin, Setpoint};
        let arm = TwoLinkSpec {
            link_lengths: L,
            link_masses: M,
            link_masses_estimate: M,
            mass_ratio_bounds: [1.0, 1.0],
            joint_friction: 0.0,
            start_angles: [FRAC_PI_6, FRAC_PI_3],
            base: [0.0; 3],
            joint_torque_limits: [f64::INFINITY; 2],
        };
        let start = tip(L, &Trig::of(arm.start_angles));
        // identity frame: vx = 50 mm/s, the other five at zero
        let rows: Vec<ConstraintRow> = (0..6)
            .map(|i| ConstraintRow {
                kind: VarKind::Velocity,
                origin: if i == 0 {
                    Origin::Artificial
                } else {
                    Origin::Natural
                },
                coef: std::array::from_fn(|j| if j == i { 1.0 } else { 0.0 }),
                setpoint: Setpoint::Constant {
                    value: if i == 0 { 0.05 } else { 0.0 },
                },
                text: String::new(),
                span: Default::default(),
            })
            .collect();
        let eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let qs = configurations(&arm, [start.x, start.y, 0.0], &eye, &rows, &[], 2.0);
        assert_eq!(qs.len(), SWEEP_POINTS);
        for (k, q) in qs.iter().enumerate() {
            let x = tip(L, &Trig::of(*q));
            let dx = 0.1 * k as f64 / (SWEEP_POINTS - 1) as f64;
            assert!((x - start - Vector2::new(dx, 0.0)).norm() < 1e-12, "{k}");
            assert!(q[1] > 0.0);
        }
    }
}
