//! One configuration's dynamics in fixed-size storage, for the simulator's
//! control tick: the tip's pose, the geometric Jacobian J, the joint-space
//! inertia H (CRBA), the bias C(q, q̇)q̇ + g(q) (RNEA at q̈ = 0), the gravity
//! torques g(q) alone and J̇q̇, from one forward and one backward pass
//! without a heap allocation. Arms of up to [`MAX_DOF`] joints; the unused
//! joints of the padded storage are inert (zero Jacobian columns, identity
//! rows of H, zero bias), so a Cholesky factor or a solve of the padded
//! matrices is the n-joint one with the padding left untouched.
//!
//! The same algorithms as [`super::Chain::jacobian`], [`super::Chain::mass_matrix`],
//! [`super::Chain::rnea`] and [`super::Chain::jdot_qd`] (Featherstone 2008,
//! Tables 5.1 and 6.2), checked against them in `super::tests`.
//!
//! J̇q̇ comes out of the bias's forward pass: with q̈ = 0 and the base
//! accelerating at −g (Featherstone §5.3), every body's classical point
//! acceleration is its J̇q̇ part minus g, so J̇q̇ = a_tip + g on the linear
//! rows and the angular rows are unaffected.

use super::{Chain, Inertia, JointKind, Link, cross_force, cross_motion, project, subspace};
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
        let zero_link = Link {
            e: Matrix3::identity(),
            r: Vector3::zeros(),
        };
        let mut links = [zero_link; MAX_DOF];
        let mut poses = [(Matrix3::identity(), Vector3::zeros()); MAX_DOF];
        let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
        for i in 0..n {
            links[i] = self.link(i, q[i]);
            p += r * links[i].r;
            r *= links[i].e.transpose();
            poses[i] = (r, p);
        }
        let tip = (r * self.tip_rotation, p + r * self.tip_translation);

        // the Jacobian: [z × (p_tip − o); z] revolute, [z; 0] prismatic
        let jacobian = &mut out.jacobian;
        jacobian.fill(0.0);
        for (i, (b, (ri, o))) in self.bodies.iter().zip(&poses).enumerate() {
            let z = ri * b.axis;
            let (lin, ang) = match b.kind {
                JointKind::Revolute => (z.cross(&(tip.1 - o)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }

        // CRBA: composite inertias from the tip inward, then H's columns
        let inertia: [Inertia; MAX_DOF] = std::array::from_fn(|i| match self.bodies.get(i) {
            Some(b) if i < n => Inertia::of(b),
            _ => Inertia {
                m: 0.0,
                h: Vector3::zeros(),
                i: Matrix3::zeros(),
            },
        });
        let mut ic = inertia;
        for i in (1..n).rev() {
            let to_parent = ic[i].in_parent(&links[i].e, &links[i].r);
            ic[i - 1].add(&to_parent);
        }
        let mass = &mut out.mass;
        mass.fill_with_identity();
        for i in 0..n {
            let (sw, sv) = subspace(&self.bodies[i], 1.0);
            let (mut fn_, mut ff) = ic[i].apply(&sw, &sv);
            mass[(i, i)] = project(&self.bodies[i], &fn_, &ff);
            let mut j = i;
            while j > 0 {
                (fn_, ff) = links[j].force_to_parent(&fn_, &ff);
                j -= 1;
                let hij = project(&self.bodies[j], &fn_, &ff);
                mass[(i, j)] = hij;
                mass[(j, i)] = hij;
            }
        }

        // RNEA at q̈ = 0, the base accelerating at −g
        let mut motion = [[Vector3::zeros(); 4]; MAX_DOF];
        let (mut w, mut v, mut dw, mut dv) =
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), -g);
        for i in 0..n {
            let b = &self.bodies[i];
            let l = &links[i];
            let (sw, sv) = subspace(b, qd[i]);
            let (xw, xv) = l.motion(&w, &v);
            let (nw, nv) = (xw + sw, xv + sv);
            let (xdw, xdv) = l.motion(&dw, &dv);
            let (cw, cv) = cross_motion((&nw, &nv), (&sw, &sv));
            (w, v, dw, dv) = (nw, nv, xdw + cw, xdv + cv);
            motion[i] = [w, v, dw, dv];
        }
        let mut force = [(Vector3::zeros(), Vector3::zeros()); MAX_DOF];
        for i in 0..n {
            let [w, v, dw, dv] = &motion[i];
            let (mw, mv) = inertia[i].apply(dw, dv);
            let (hw, hv) = inertia[i].apply(w, v);
            let (cw, cv) = cross_force((w, v), (&hw, &hv));
            force[i] = (mw + cw, mv + cv);
        }
        let bias = &mut out.bias;
        bias.fill(0.0);
        for i in (0..n).rev() {
            let (fn_, ff) = force[i];
            bias[i] = project(&self.bodies[i], &fn_, &ff);
            if i > 0 {
                let (pn, pf) = links[i].force_to_parent(&fn_, &ff);
                force[i - 1].0 += pn;
                force[i - 1].1 += pf;
            }
        }

        // J̇q̇ from the last body's acceleration (see the module doc)
        let jdot_qd = match n.checked_sub(1) {
            Some(last) => {
                let [w, v, dw, dv] = motion[last];
                let t = self.tip_translation;
                let a = dv + dw.cross(&t) + w.cross(&(v + w.cross(&t)));
                let rl = poses[last].0;
                let (a, alpha) = (rl * a + g, rl * dw);
                Vector6::new(a.x, a.y, a.z, alpha.x, alpha.y, alpha.z)
            }
            None => Vector6::zeros(),
        };

        // g(q): joint i carries the weight of every body beyond it,
        // gᵢ = −zᵢ·Σⱼ≥ᵢ (cⱼ − oᵢ) × mⱼ g (revolute), −zᵢ·(Σⱼ≥ᵢ mⱼ) g (prismatic)
        let gravity = &mut out.gravity;
        gravity.fill(0.0);
        let (mut m_sum, mut mc_sum) = (0.0, Vector3::zeros());
        for i in (0..n).rev() {
            let b = &self.bodies[i];
            let (ri, o) = &poses[i];
            m_sum += b.mass;
            mc_sum += (o + ri * b.com) * b.mass;
            let z = ri * b.axis;
            gravity[i] = match b.kind {
                JointKind::Revolute => -z.dot(&(mc_sum - o * m_sum).cross(g)),
                JointKind::Prismatic => -z.dot(&(g * m_sum)),
            };
        }

        out.n = n;
        out.tip = tip;
        out.jdot_qd = jdot_qd;
        true
    }
}
