//! The serial arm's quantities that the lints, the bias QP and the simulator
//! share (`plant urdf`, issue 12), on [`crate::dynamics`]: the inertia of the
//! arm as simulated and as its controller models it, the tip's mobility
//! Λ⁻¹ = J H⁻¹ Jᵀ of (7-29) and the effective mass 1/(dᵀΛ⁻¹d) along a force
//! direction d, and the configurations a phase's planned path visits (the
//! chapter's inverse kinematics of section 7.2.2.1).
//!
//! **The model's deviations.** The description is the controller's model;
//! the simulated arm has its link masses scaled by `mass_scale` and a point
//! payload at the tip. Both enter H linearly with positive semidefinite
//! terms: H = s·H_desc + m_p J_vᵀJ_v, the bias s·b_desc + m_p J_vᵀ((J̇q̇)_v − g),
//! gravity s·g_desc − m_p J_vᵀ g (J_v the Jacobian's linear rows). So one
//! evaluation of the description at a state gives both the true and the
//! estimated dynamics, and ŝ/s ∈ [a, b] with equal payloads puts Λ̂ between
//! aΛ and bΛ, the effective mass's ratio in [a, b].

use super::algebra;
use crate::dynamics::snapshot::{JointMatrix, JointVector, MAX_DOF};
use crate::dynamics::{IkOptions, Snapshot};
use crate::model::spec::UrdfSpec;
use crate::model::task::{ConstraintRow, Path, Uncertain};
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};

/// Which of the two arms: the simulated one or the controller's model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Which {
    True,
    Estimated,
}

/// (link-mass scale, payload \[kg\]) of an arm.
pub fn masses(spec: &UrdfSpec, which: Which) -> (f64, f64) {
    match which {
        Which::True => (spec.mass_scale.value, spec.payload),
        Which::Estimated => (spec.mass_scale.estimate, spec.payload_estimate),
    }
}

/// The description's dynamics at (q, q̇) under gravity `g`.
pub fn snapshot(spec: &UrdfSpec, q: &[f64], qd: &[f64], g: &Vector3<f64>) -> Option<Snapshot> {
    spec.chain.snapshot(q, qd, g)
}

/// H = s·H_desc + m_p J_vᵀJ_v (identity on the padding).
pub fn inertia(s: &Snapshot, scale: f64, payload: f64) -> JointMatrix {
    let mut h = s.mass * scale;
    if payload != 0.0 {
        let jv = s.jacobian.fixed_rows::<3>(0);
        h += jv.transpose() * jv * payload;
    }
    for i in s.n..h.nrows() {
        h[(i, i)] = 1.0;
    }
    h
}

/// C(q, q̇)q̇ + g(q) of the scaled arm with its payload.
pub fn bias(s: &Snapshot, scale: f64, payload: f64, g: &Vector3<f64>) -> JointVector {
    if payload == 0.0 {
        return s.bias * scale;
    }
    let jv = s.jacobian.fixed_rows::<3>(0);
    let a = Vector3::new(s.jdot_qd[0], s.jdot_qd[1], s.jdot_qd[2]) - g;
    s.bias * scale + jv.transpose() * a * payload
}

/// g(q) of the scaled arm with its payload.
pub fn gravity(s: &Snapshot, scale: f64, payload: f64, g: &Vector3<f64>) -> JointVector {
    if payload == 0.0 {
        return s.gravity * scale;
    }
    let jv = s.jacobian.fixed_rows::<3>(0);
    s.gravity * scale - jv.transpose() * g * payload
}

/// The tip's mobility J H⁻¹ Jᵀ (world, rows [v; ω]) for the inertia `h`:
/// Λ⁻¹ of (7-29). `None` when H is not positive definite.
pub fn mobility_of(s: &Snapshot, h: &JointMatrix) -> Option<Matrix6<f64>> {
    let chol = h.cholesky()?;
    let hinv_jt: SMatrix<f64, 7, 6> = chol.solve(&s.jacobian.transpose());
    Some(s.jacobian * hinv_jt)
}

/// The mobility of an arm at configuration q.
pub fn mobility(spec: &UrdfSpec, q: &[f64], which: Which) -> Option<Matrix6<f64>> {
    let zero = [0.0; crate::dynamics::MAX_DOF];
    let s = snapshot(spec, q, &zero[..q.len()], &Vector3::zeros())?;
    let (scale, payload) = masses(spec, which);
    mobility_of(&s, &inertia(&s, scale, payload))
}

/// The effective mass 1/(dᵀΛ⁻¹d) \[kg\] a tip force along the unit world
/// direction `d` meets; at a singularity along d (no mobility) infinite.
pub fn effective_mass(spec: &UrdfSpec, q: &[f64], d: [f64; 3], which: Which) -> f64 {
    let d = Vector3::from(d);
    mobility(spec, q, which)
        .map(|w| d.dot(&(w.fixed_view::<3, 3>(0, 0) * d)))
        .filter(|a| *a > 0.0 && a.is_finite())
        .map_or(f64::INFINITY, |a| 1.0 / a)
}

/// The mass the force loop meets along `d` at each configuration: true,
/// the controller's, and the mass scale's bound (see the module doc).
pub fn effective_masses(spec: &UrdfSpec, qs: &[Vec<f64>], d: [f64; 3]) -> Vec<Uncertain> {
    qs.iter()
        .map(|q| Uncertain {
            value: effective_mass(spec, q, d, Which::True),
            estimate: effective_mass(spec, q, d, Which::Estimated),
            ratio_bounds: spec.mass_scale.ratio_bounds,
        })
        .collect()
}

/// The lightest effective mass \[kg\] and rotational inertia [kg·m²] at the tip
/// over every direction: 1/λ_max of the mobility's linear and angular blocks.
pub fn lightest(mobility: &Matrix6<f64>) -> (f64, f64) {
    let most = |m: Matrix3<f64>| {
        m.symmetric_eigenvalues()
            .iter()
            .copied()
            .fold(0.0_f64, f64::max)
    };
    let lin = most(mobility.fixed_view::<3, 3>(0, 0).into_owned());
    let rot = most(mobility.fixed_view::<3, 3>(3, 3).into_owned());
    (1.0 / lin.max(1e-12), 1.0 / rot.max(1e-12))
}

/// Configurations with the time each is reached.
pub type Planned = Vec<(f64, Vec<f64>)>;

/// The configurations a phase visits along its planned path
/// ([`algebra::tip_sweep`]): each point's inverse kinematics from the last
/// one's, the tip's orientation held at the start's (a phase's turns are
/// not swept), with the time it is reached; `Err` at the first point out of
/// reach, with that point and time.
pub fn planned(
    spec: &UrdfSpec,
    start_tip: [f64; 3],
    rotation: &[[f64; 3]; 3],
    motion: &[ConstraintRow],
    paths: &[Path],
    duration: f64,
) -> Result<Planned, (f64, Vector3<f64>)> {
    let points = algebra::tip_sweep(start_tip, rotation, motion, paths, duration);
    // the same arm and points give the same plan: several rules (and a
    // batch's cases) ask for it; remembered per thread by the plan's content
    let key = plan_key(spec, &points);
    if let Some(hit) = PLANS.with(|p| p.borrow().get(&key).cloned()) {
        return hit;
    }
    let plan = solve_plan(spec, &points);
    PLANS.with(|p| {
        let mut p = p.borrow_mut();
        if p.len() >= PLAN_CACHE {
            p.clear();
        }
        p.insert(key, plan.clone());
    });
    plan
}

/// How many plans a thread remembers before it starts again.
const PLAN_CACHE: usize = 256;

type PlanResult = Result<Planned, (f64, Vector3<f64>)>;

thread_local! {
    static PLANS: std::cell::RefCell<std::collections::HashMap<Vec<u64>, PlanResult>> =
        std::cell::RefCell::new(std::collections::HashMap::new());
}

/// Everything a plan depends on, bit for bit: the chain's geometry and
/// limits, the start, and the swept points with their times.
fn plan_key(spec: &UrdfSpec, points: &[(f64, Vector3<f64>)]) -> Vec<u64> {
    let mut k: Vec<u64> = Vec::new();
    for b in &spec.chain.bodies {
        k.extend(
            b.rotation
                .iter()
                .chain(b.translation.iter())
                .chain(b.axis.iter())
                .map(|x| x.to_bits()),
        );
        k.extend([b.limits.lower, b.limits.upper].map(f64::to_bits));
        k.push(u64::from(b.kind == crate::dynamics::JointKind::Prismatic));
    }
    k.extend(
        spec.chain
            .tip_rotation
            .iter()
            .chain(spec.chain.tip_translation.iter())
            .map(|x| x.to_bits()),
    );
    k.extend(spec.start.iter().map(|x| x.to_bits()));
    for (t, x) in points {
        k.push(t.to_bits());
        k.extend(x.iter().map(|c| c.to_bits()));
    }
    k
}

/// [`planned`]'s inverse kinematics along the swept points (the first is the start).
fn solve_plan(spec: &UrdfSpec, points: &[(f64, Vector3<f64>)]) -> PlanResult {
    let orientation = spec.chain.tip(&spec.start).0;
    let mut q = spec.start.clone();
    let mut out = Vec::new();
    for &(t, x) in points.iter().skip(1) {
        // consecutive points are close: the fictitious arm hands over to the
        // damped least-squares polish within 5 cm
        let opts = IkOptions {
            tolerance: 1e-7,
            polish_below: 5e-2,
            ..IkOptions::default()
        };
        match spec
            .chain
            .inverse_kinematics(&(orientation, x), true, &q, &opts)
        {
            Ok(next) => {
                q = next;
                out.push((t, q.clone()));
            }
            Err(_) => return Err((t, x)),
        }
    }
    Ok(out)
}

/// The declared start and the reachable planned configurations of a phase.
pub fn configurations(
    spec: &UrdfSpec,
    start_tip: [f64; 3],
    rotation: &[[f64; 3]; 3],
    motion: &[ConstraintRow],
    paths: &[Path],
    duration: f64,
) -> Vec<Vec<f64>> {
    let planned = planned(spec, start_tip, rotation, motion, paths, duration).unwrap_or_default();
    std::iter::once(spec.start.clone())
        .chain(planned.into_iter().map(|(_, q)| q))
        .collect()
}

/// The arm's reach \[m\]: the summed distances between consecutive joint
/// origins and to the tip (the length that makes the Jacobian's linear rows
/// comparable with its angular ones).
pub fn reach(spec: &UrdfSpec) -> f64 {
    spec.chain
        .bodies
        .iter()
        .skip(1)
        .map(|b| b.translation.norm())
        .sum::<f64>()
        + spec.chain.tip_translation.norm()
}

/// The tip's dexterity at q: the inverse condition number σ_min/σ_max of the
/// Jacobian with its linear rows divided by the arm's [`reach`], 1 for an
/// isotropic tip and 0 at a singularity (of the position or of the wrist).
/// `None` for an arm of fewer than 6 joints (it lacks directions everywhere).
pub fn dexterity(spec: &UrdfSpec, q: &[f64]) -> Option<f64> {
    let zero = [0.0; crate::dynamics::MAX_DOF];
    let s = snapshot(spec, q, &zero[..q.len()], &Vector3::zeros())?;
    if s.n < 6 {
        return None;
    }
    let l = reach(spec).max(1e-9);
    let mut j = s.jacobian.columns(0, s.n).into_owned();
    for r in 0..3 {
        for c in 0..s.n {
            j[(r, c)] /= l;
        }
    }
    let sv = j.singular_values();
    let (lo, hi) = sv.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), x| {
        (lo.min(*x), hi.max(*x))
    });
    Some(if hi > 0.0 { lo / hi } else { 0.0 })
}

/// The regularization speed of Coulomb friction [rad/s].
pub const COULOMB_SPEED: f64 = 0.01;
/// The Tikhonov term added to each diagonal block of J Ĥ⁻¹ Jᵀ before it is
/// inverted for Λ̂, relative to the block's trace: 1e-9 changes Λ̂ by about
/// that much away from a singularity and bounds it at one.
pub const TIKHONOV: f64 = 1e-9;
/// The null-space posture damper's natural frequency [rad/s].
pub const POSTURE_OMEGA: f64 = 2.0 * std::f64::consts::PI;

/// One control tick's dynamics of a serial arm, true and modelled, from one
/// evaluation of the description at (q, q̇) (see the module doc for how the
/// deviations enter), and what the simulator and the controller compute
/// from them: the forward dynamics under held torques and a tip wrench, and
/// the (7-34) torques.
#[derive(Clone, Debug)]
pub struct Tick {
    pub snap: Snapshot,
    /// Cholesky factor of the true H; H⁻¹Jᵀ; the true mobility J H⁻¹ Jᵀ.
    chol: nalgebra::Cholesky<f64, nalgebra::U7>,
    g_map: SMatrix<f64, 7, 6>,
    pub mobility: Matrix6<f64>,
    /// The true C q̇ + g, and the joint friction torques at q̇.
    bias: JointVector,
    friction: JointVector,
    /// The model's Ĥ, Ĉq̇ + ĝ, ĝ, and its mobility J Ĥ⁻¹ Jᵀ.
    pub h_hat: JointMatrix,
    pub bias_hat: JointVector,
    pub gravity_hat: JointVector,
    pub mobility_hat: Matrix6<f64>,
    /// The held torques, and the joint and tip accelerations under them
    /// without a tip wrench.
    tau: JointVector,
    free_qdd: JointVector,
    free_tip: nalgebra::Vector6<f64>,
}

/// What a [`Tick`] needs besides the state: the true and estimated
/// (mass scale, payload), per-joint viscous and Coulomb friction, gravity.
#[derive(Clone, Debug)]
pub struct TickModel {
    pub masses: (f64, f64),
    pub masses_hat: (f64, f64),
    pub viscous: JointVector,
    pub coulomb: JointVector,
    pub gravity: Vector3<f64>,
}

impl Tick {
    /// The dynamics at (q, q̇) (padded joint vectors); `None` when H is not
    /// positive definite (a non-finite state).
    pub fn at(
        chain: &crate::dynamics::Chain,
        q: &JointVector,
        qd: &JointVector,
        m: &TickModel,
    ) -> Option<Tick> {
        // the storage at rest, then the state's dynamics into it
        let snap = chain.snapshot(&[0.0; MAX_DOF], &[0.0; MAX_DOF], &Vector3::zeros())?;
        let identity = JointMatrix::identity();
        let mut t = Tick {
            chol: identity.cholesky()?,
            g_map: SMatrix::zeros(),
            mobility: Matrix6::zeros(),
            bias: JointVector::zeros(),
            friction: JointVector::zeros(),
            h_hat: identity,
            bias_hat: JointVector::zeros(),
            gravity_hat: JointVector::zeros(),
            mobility_hat: Matrix6::zeros(),
            tau: JointVector::zeros(),
            free_qdd: JointVector::zeros(),
            free_tip: nalgebra::Vector6::zeros(),
            snap,
        };
        t.update(chain, q, qd, m).then_some(t)
    }

    /// The dynamics at a new (q, q̇) in place, keeping the held torques
    /// (a tick's storage is reused); false, and `self` unchanged but for
    /// its snapshot, when H is not positive definite.
    pub fn update(
        &mut self,
        chain: &crate::dynamics::Chain,
        q: &JointVector,
        qd: &JointVector,
        m: &TickModel,
    ) -> bool {
        let n = chain.dof();
        let g = m.gravity;
        if !chain.snapshot_into(&q.as_slice()[..n], &qd.as_slice()[..n], &g, &mut self.snap) {
            return false;
        }
        let ((s, p), (s_hat, p_hat)) = (m.masses, m.masses_hat);
        let snap = &self.snap;
        let Some(chol) = inertia(snap, s, p).cholesky() else {
            return false;
        };
        self.g_map = chol.solve(&snap.jacobian.transpose());
        self.chol = chol;
        self.mobility = snap.jacobian * self.g_map;
        self.h_hat = inertia(snap, s_hat, p_hat);
        self.mobility_hat = if p == 0.0 && p_hat == 0.0 && s_hat > 0.0 {
            self.mobility * (s / s_hat)
        } else {
            mobility_of(snap, &self.h_hat).unwrap_or(self.mobility)
        };
        self.friction = JointVector::from_fn(|i, _| {
            if i < n && (m.viscous[i] != 0.0 || m.coulomb[i] != 0.0) {
                m.viscous[i] * qd[i] + m.coulomb[i] * (qd[i] / COULOMB_SPEED).tanh()
            } else {
                0.0
            }
        });
        self.bias = bias(snap, s, p, &g);
        self.bias_hat = bias(snap, s_hat, p_hat, &g);
        self.gravity_hat = gravity(snap, s_hat, p_hat, &g);
        self.set_torque(self.tau);
        true
    }

    /// q̈ under the held torques without a tip wrench: the arm's own
    /// dynamics, H⁻¹(τ − C q̇ − g − τ_f).
    pub fn free_joint_accel(&self) -> JointVector {
        self.free_qdd
    }

    /// The held torques.
    pub fn torque_held(&self) -> JointVector {
        self.tau
    }

    /// Hold joint torques `tau` over the tick: the free accelerations under them.
    pub fn set_torque(&mut self, tau: JointVector) {
        self.tau = tau;
        self.free_qdd = self.chol.solve(&(tau - self.bias - self.friction));
        for i in self.snap.n..self.free_qdd.len() {
            self.free_qdd[i] = 0.0;
        }
        self.free_tip = self.snap.jacobian * self.free_qdd + self.snap.jdot_qd;
    }

    /// (q̈, tip acceleration [a; α]) under the held torques and a tip wrench
    /// w (force at the tip and torque about it, world).
    #[inline]
    pub fn accel(&self, w: &nalgebra::Vector6<f64>) -> (JointVector, nalgebra::Vector6<f64>) {
        (
            self.free_qdd + self.g_map * w,
            self.free_tip + self.mobility * w,
        )
    }

    /// What changing the held torques by `d_tau` adds to (q̈, tip acceleration).
    pub fn torque_delta(&self, d_tau: &JointVector) -> (JointVector, nalgebra::Vector6<f64>) {
        let mut dq = self.chol.solve(d_tau);
        for i in self.snap.n..dq.len() {
            dq[i] = 0.0;
        }
        (dq, self.snap.jacobian * dq)
    }

    /// (7-34) for a tip acceleration `u` and a tip wrench `f` (world, rows
    /// [v; ω]): τ = Jᵀ(Λ̂(u − J̇q̇) + f) + Ĉq̇ + ĝ, with Λ̂ = (J Ĥ⁻¹ Jᵀ + εI)⁻¹,
    /// ε [`TIKHONOV`] of each block's trace (bounds Λ̂ at a singularity); for a redundant
    /// arm plus the posture damper Nᵀτ₀ toward `posture` (see the plant's doc).
    /// `force_only` is (7-5): τ = Jᵀ f + ĝ.
    pub fn end_effector_torque(
        &self,
        u: &nalgebra::Vector6<f64>,
        f: &nalgebra::Vector6<f64>,
        force_only: bool,
        posture: Option<(&JointVector, &JointVector, &JointVector)>,
    ) -> JointVector {
        let j = &self.snap.jacobian;
        let jt_f = j.transpose() * f;
        if force_only {
            return self.gravity_hat + jt_f;
        }
        // the Tikhonov term per block (the blocks' units differ: 1/kg, 1/(kg·m²))
        let mut m = self.mobility_hat;
        for block in [0..3, 3..6] {
            let tr: f64 = block.clone().map(|i| m[(i, i)]).sum();
            for i in block {
                m[(i, i)] += TIKHONOV * tr.abs().max(1e-12);
            }
        }
        let Some(lam) = m.cholesky() else {
            return self.bias_hat + jt_f;
        };
        let accel = u - self.snap.jdot_qd;
        let mut tau = self.bias_hat + j.transpose() * lam.solve(&accel) + jt_f;
        let n = self.snap.n;
        if let Some((q, qd, q0)) = posture.filter(|_| n > 6) {
            // posture damping in the task's null space: Nᵀτ₀ = τ₀ − Jᵀ Λ̂ J Ĥ⁻¹ τ₀
            let tau0 = JointVector::from_fn(|i, _| {
                if i < n {
                    -self.h_hat[(i, i)]
                        * (POSTURE_OMEGA * POSTURE_OMEGA * (q[i] - q0[i])
                            + 2.0 * POSTURE_OMEGA * qd[i])
                } else {
                    0.0
                }
            });
            if let Some(hc) = self.h_hat.cholesky() {
                let x = j * hc.solve(&tau0);
                tau += tau0 - j.transpose() * lam.solve(&x);
            }
        }
        for i in n..tau.len() {
            tau[i] = 0.0;
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::urdf;
    use nalgebra::{DVector, Vector6};

    fn model(g: f64) -> TickModel {
        TickModel {
            masses: (1.0, 0.0),
            masses_hat: (1.0, 0.0),
            viscous: JointVector::zeros(),
            coulomb: JointVector::zeros(),
            gravity: Vector3::new(0.0, 0.0, -g),
        }
    }

    fn pad(v: &[f64]) -> JointVector {
        JointVector::from_fn(|i, _| v.get(i).copied().unwrap_or(0.0))
    }

    /// On the 6-joint UR5e (7-34) through Λ̂ is Ĥ J⁻¹(u − J̇q̇) + Ĉq̇ + ĝ + JᵀF,
    /// written here with the dynamics module's dense H, J, bias and J̇q̇.
    #[test]
    fn on_a_square_jacobian_the_torque_law_is_7_34() {
        let chain =
            urdf::chain(include_str!("../../robots/ur5e.urdf"), "base_link", "tool0").unwrap();
        let (q, qd) = (
            [0.3, -1.2, 1.0, -0.5, 0.8, 0.2],
            [0.5, -0.4, 0.9, 1.2, -0.7, 2.0],
        );
        let t = Tick::at(&chain, &pad(&q), &pad(&qd), &model(9.81)).unwrap();
        let u = Vector6::new(0.3, -0.2, 0.5, 0.1, -0.4, 0.2);
        let f = Vector6::new(2.0, -1.0, 10.0, 0.1, 0.05, -0.2);
        let tau = t.end_effector_torque(&u, &f, false, None);
        let j = chain.jacobian(&q);
        let h = chain.mass_matrix(&q);
        let b = chain.bias(&q, &qd, &Vector3::new(0.0, 0.0, -9.81));
        let a = DVector::from_column_slice((u - chain.jdot_qd(&q, &qd)).as_slice());
        let want = &h * j.clone().try_inverse().unwrap() * a
            + b
            + j.transpose() * DVector::from_column_slice(f.as_slice());
        for i in 0..6 {
            assert!(
                (tau[i] - want[i]).abs() < 1e-6 * (1.0 + want[i].abs()),
                "{i}: {} vs {}",
                tau[i],
                want[i]
            );
        }
        assert_eq!(tau[6], 0.0);
        // (7-5): Jᵀ F + ĝ alone
        let imp = t.end_effector_torque(&u, &f, true, None);
        let g = chain.rnea(
            &q,
            &[0.0; 6],
            &[0.0; 6],
            &Vector3::new(0.0, 0.0, -9.81),
            None,
        );
        let want = g + j.transpose() * DVector::from_column_slice(f.as_slice());
        for i in 0..6 {
            assert!((imp[i] - want[i]).abs() < 1e-9 * (1.0 + want[i].abs()));
        }
    }

    /// On the 7-joint Panda the posture damper acts in the task's null space:
    /// the tip's acceleration J H⁻¹ Δτ under the torques it adds is zero (to
    /// the Tikhonov term), while the joints do feel it.
    #[test]
    fn the_pandas_posture_torques_leave_the_tip_alone() {
        let chain = urdf::chain(
            include_str!("../../robots/panda.urdf"),
            "panda_link0",
            "panda_link8",
        )
        .unwrap();
        let q = pad(&[0.1, -0.5, 0.2, -2.0, 0.1, 1.6, 0.7]);
        let qd = pad(&[0.2, -0.1, 0.3, 0.1, -0.2, 0.4, 0.5]);
        let start = pad(&[0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.8]);
        let t = Tick::at(&chain, &q, &qd, &model(0.0)).unwrap();
        let (u, f) = (
            Vector6::new(0.1, 0.0, -0.2, 0.0, 0.1, 0.0),
            Vector6::zeros(),
        );
        let with = t.end_effector_torque(&u, &f, false, Some((&q, &qd, &start)));
        let without = t.end_effector_torque(&u, &f, false, None);
        let d = DVector::from_iterator(7, (with - without).iter().copied());
        assert!(d.norm() > 1e-2, "the damper acts: {d}");
        let h = chain.mass_matrix(q.as_slice());
        let j = chain.jacobian(q.as_slice());
        let tip: DVector<f64> = &j * h.cholesky().unwrap().solve(&d);
        assert!(tip.norm() < 1e-6 * d.norm(), "{tip}");
    }
}
