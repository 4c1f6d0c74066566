//! One configuration's dynamics in fixed-size storage, for the simulator's
//! control tick: the tip's pose, the geometric Jacobian J, the joint-space
//! inertia H (CRBA), the bias C(q, q̇)q̇ + g(q) (RNEA at q̈ = 0), the gravity
//! torques g(q) alone and J̇q̇, from one forward and one backward pass
//! without a heap allocation. Arms of up to [`MAX_DOF`] joints; the unused
//! joints of the padded storage are inert (zero Jacobian columns, identity
//! rows of H, zero bias), so a Cholesky factor or a solve of the padded
//! matrices is the n-joint one with the padding left untouched.
//!
//! The algorithms of [`super::Chain::jacobian`], [`super::Chain::mass_matrix`],
//! [`super::Chain::rnea`] and [`super::Chain::jdot_qd`] (Featherstone 2008,
//! Tables 5.1 and 6.2) in their world-coordinate form (Featherstone §5.3,
//! "RNEA in absolute coordinates"): no transform between bodies, half the
//! arithmetic of the body-frame form those use; checked against them at
//! random states of the UR5e and the Panda in `super::tests`.
//!
//! J̇q̇ comes out of the bias's forward pass: with q̈ = 0 and the base
//! accelerating at −g (Featherstone §5.3), every body's classical point
//! acceleration is its J̇q̇ part minus g, so J̇q̇ = a_tip + g on the linear
//! rows and the angular rows are unaffected.

use super::{Chain, Inertia, JointKind, cross_force, cross_motion};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};

/// The most moving joints a [`Snapshot`] holds (a 7-joint arm: Panda, iiwa).
pub const MAX_DOF: usize = 7;

/// Joint-space vectors and matrices, padded to [`MAX_DOF`].
pub type JointVector = SVector<f64, MAX_DOF>;
pub type JointMatrix = SMatrix<f64, MAX_DOF, MAX_DOF>;
/// The tip's Jacobian, rows [v; ω] (world), padded with zero columns.
pub type Jacobian = SMatrix<f64, 6, MAX_DOF>;

/// The dynamics of one state (q, q̇).
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The number of moving joints.
    pub n: usize,
    /// The tip's rotation (its axes in the world) and position \[m\].
    pub tip: (Matrix3<f64>, Vector3<f64>),
    pub jacobian: Jacobian,
    /// H(q) [kg·m² …]; identity on the padding.
    pub mass: JointMatrix,
    /// C(q, q̇)q̇ + g(q) [N·m or N].
    pub bias: JointVector,
    /// g(q): the joint torques gravity's potential asks for.
    pub gravity: JointVector,
    /// J̇q̇: the tip point's acceleration and the tip's angular acceleration
    /// at q̈ = 0 (world).
    pub jdot_qd: Vector6<f64>,
}

impl Chain {
    /// The dynamics at (q, q̇) under gravity `g` (world \[m/s²\]). `None` for
    /// a chain of more than [`MAX_DOF`] joints.
    pub fn snapshot(&self, q: &[f64], qd: &[f64], g: &Vector3<f64>) -> Option<Snapshot> {
        let mut s = Snapshot {
            n: 0,
            tip: (Matrix3::identity(), Vector3::zeros()),
            jacobian: Jacobian::zeros(),
            mass: JointMatrix::identity(),
            bias: JointVector::zeros(),
            gravity: JointVector::zeros(),
            jdot_qd: Vector6::zeros(),
        };
        self.snapshot_into(q, qd, g, &mut s).then_some(s)
    }

    /// [`Chain::snapshot`] into `out` (a tick's storage, reused); false for a
    /// chain of more than [`MAX_DOF`] joints (`out` is then unchanged).
    ///
    /// Everything is in world coordinates about the world's origin O (no
    /// frame transforms between bodies): joint i's motion axis is the
    /// Plücker vector Sᵢ = (zᵢ, oᵢ × zᵢ) (revolute) or (0, zᵢ) (prismatic),
    /// a body's spatial inertia (m, h = m c, I_O = R I_c Rᵀ + m(|c|²1 − c cᵀ));
    /// velocities add along the chain (vᵢ = vᵢ₋₁ + Sᵢq̇ᵢ), accelerations at
    /// q̈ = 0 from the base's −g (aᵢ = aᵢ₋₁ + vᵢ ×m Sᵢq̇ᵢ), forces
    /// fᵢ = Iᵢaᵢ + vᵢ ×f Iᵢvᵢ add back towards the base, τᵢ = Sᵢᵀfᵢ (RNEA);
    /// composite inertias are suffix sums and H_ij = Sᵢᵀ Ic_max(i,j) Sⱼ (CRBA).
    pub fn snapshot_into(
        &self,
        q: &[f64],
        qd: &[f64],
        g: &Vector3<f64>,
        out: &mut Snapshot,
    ) -> bool {
        let n = self.dof();
        if n > MAX_DOF || q.len() < n || qd.len() < n {
            return false;
        }
        // poses, world axes, and world spatial inertias about O
        let zero = Vector3::zeros();
        let mut axes = [(zero, zero); MAX_DOF];
        let mut inertia = [Inertia {
            m: 0.0,
            h: zero,
            i: Matrix3::zeros(),
        }; MAX_DOF];
        let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
        let mut origins = [zero; MAX_DOF];
        for (i, b) in self.bodies.iter().enumerate() {
            let l = self.link(i, q[i]);
            p += r * l.r;
            r *= l.e.transpose();
            let z = r * b.axis;
            axes[i] = match b.kind {
                JointKind::Revolute => (z, p.cross(&z)),
                JointKind::Prismatic => (zero, z),
            };
            origins[i] = p;
            let c = p + r * b.com;
            inertia[i] = Inertia {
                m: b.mass,
                h: c * b.mass,
                i: r * b.inertia * r.transpose() + super::shift(b.mass, &c),
            };
        }
        let tip = (r * self.tip_rotation, p + r * self.tip_translation);

        // the Jacobian of the tip point: [z × (p_tip − o); z] or [z; 0]
        let jacobian = &mut out.jacobian;
        jacobian.fill(0.0);
        for (i, b) in self.bodies.iter().enumerate() {
            let (w, v) = axes[i];
            let lin = match b.kind {
                JointKind::Revolute => v + w.cross(&tip.1),
                JointKind::Prismatic => v,
            };
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
        }

        // RNEA at q̈ = 0, the base accelerating at −g
        let mut force = [(zero, zero); MAX_DOF];
        let (mut w, mut v, mut dw, mut dv) = (zero, zero, zero, -g);
        for i in 0..n {
            let (sw, sv) = (axes[i].0 * qd[i], axes[i].1 * qd[i]);
            (w, v) = (w + sw, v + sv);
            let (cw, cv) = cross_motion((&w, &v), (&sw, &sv));
            (dw, dv) = (dw + cw, dv + cv);
            let (mw, mv) = inertia[i].apply(&dw, &dv);
            let (hw, hv) = inertia[i].apply(&w, &v);
            let (xw, xv) = cross_force((&w, &v), (&hw, &hv));
            force[i] = (mw + xw, mv + xv);
        }
        // J̇q̇: the tip point's classical acceleration from the last body's
        // spatial one, a_O + α × p + ω × (v_O + ω × p), less the base's −g
        let jdot_qd = if n > 0 {
            let pt = tip.1;
            let a = dv + dw.cross(&pt) + w.cross(&(v + w.cross(&pt))) + g;
            Vector6::new(a.x, a.y, a.z, dw.x, dw.y, dw.z)
        } else {
            Vector6::zeros()
        };
        let bias = &mut out.bias;
        bias.fill(0.0);
        let mut acc = (zero, zero);
        for i in (0..n).rev() {
            acc = (acc.0 + force[i].0, acc.1 + force[i].1);
            let (sw, sv) = axes[i];
            bias[i] = sw.dot(&acc.0) + sv.dot(&acc.1);
        }

        // CRBA: composite inertias as suffix sums, H_ij = Sᵢᵀ Ic_i Sⱼ (j ≤ i)
        let mass = &mut out.mass;
        mass.fill_with_identity();
        let mut ic = Inertia {
            m: 0.0,
            h: zero,
            i: Matrix3::zeros(),
        };
        for i in (0..n).rev() {
            ic.add(&inertia[i]);
            let (fw, fv) = ic.apply(&axes[i].0, &axes[i].1);
            for j in 0..=i {
                let (sw, sv) = axes[j];
                let hij = sw.dot(&fw) + sv.dot(&fv);
                mass[(i, j)] = hij;
                mass[(j, i)] = hij;
            }
        }

        // g(q): joint i carries the weight of every body beyond it,
        // gᵢ = −zᵢ·Σⱼ≥ᵢ (cⱼ − oᵢ) × mⱼ g (revolute), −zᵢ·(Σⱼ≥ᵢ mⱼ) g (prismatic)
        let gravity = &mut out.gravity;
        gravity.fill(0.0);
        let (mut m_sum, mut mc_sum) = (0.0, zero);
        for i in (0..n).rev() {
            let b = &self.bodies[i];
            m_sum += inertia[i].m;
            mc_sum += inertia[i].h;
            let o = origins[i];
            gravity[i] = match b.kind {
                JointKind::Revolute => -axes[i].0.dot(&(mc_sum - o * m_sum).cross(g)),
                JointKind::Prismatic => -axes[i].1.dot(&(g * m_sum)),
            };
        }

        out.n = n;
        out.tip = tip;
        out.jdot_qd = jdot_qd;
        true
    }
}
