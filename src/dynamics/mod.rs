//! Rigid-body dynamics of serial arms (issue 12): forward kinematics, the
//! geometric Jacobian at the tip, J̇q̇, the joint-space inertia H(q) by the
//! composite-rigid-body algorithm (CRBA), the inverse dynamics
//! τ = H(q)q̈ + C(q, q̇)q̇ + g(q) by the recursive Newton–Euler algorithm
//! (RNEA), and the end-effector inertia Λ = (J H⁻¹ Jᵀ)⁻¹ of (7-29). Written
//! after Featherstone, *Rigid Body Dynamics Algorithms* (2008), §3.5 (RNEA,
//! Table 5.1) and §6.2 (CRBA, Table 6.2), in spatial vectors on nalgebra.
//!
//! **Conventions.** Spatial motion vectors are (ω, v_O), angular first, v_O
//! the velocity of the body point at the frame's origin; force vectors
//! (n_O, f). Body i's frame is its joint's frame: the parent's frame moved by
//! the joint's fixed origin (URDF `<origin>`), then by the joint's motion
//! about (revolute) or along (prismatic) its unit axis. ᶦX_λ(i) maps the
//! parent's motion coordinates to body i's: X m = (E ω, E (v − r × ω)), E
//! the rotation from parent to body coordinates, r the body's origin in the
//! parent's. Gravity enters as the base accelerating at −g (Featherstone
//! §5.3). The Jacobian and J̇q̇ are the tip point's, world axes, rows
//! [v; ω] (linear first, as the compliance frame's twists).

pub mod snapshot;
pub mod urdf;

pub use snapshot::{MAX_DOF, Snapshot};

#[cfg(test)]
mod tests;

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// How a joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// About its axis (URDF `revolute`, or `continuous` without position limits).
    Revolute,
    /// Along its axis.
    Prismatic,
}

/// A joint's limits, as URDF `<limit>` declares them: position \[rad or m\]
/// (infinite for a continuous joint), velocity [rad/s or m/s], effort [N·m or N].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    #[serde(with = "unbounded")]
    pub lower: f64,
    #[serde(with = "unbounded")]
    pub upper: f64,
    #[serde(with = "unbounded")]
    pub velocity: f64,
    #[serde(with = "unbounded")]
    pub effort: f64,
}

/// A limit that may be infinite, written `null` (JSON has no infinity) with
/// its sign kept: `null` reads back as +∞, `"-inf"` as −∞.
mod unbounded {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Bound {
        Finite(f64),
        Text(String),
    }

    pub(super) fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        match *v {
            x if x.is_finite() => s.serialize_f64(x),
            x if x < 0.0 => s.serialize_str("-inf"),
            _ => s.serialize_none(),
        }
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Option::<Bound>::deserialize(d)? {
            None => Ok(f64::INFINITY),
            Some(Bound::Finite(x)) => Ok(x),
            Some(Bound::Text(t)) if t == "-inf" => Ok(f64::NEG_INFINITY),
            Some(Bound::Text(t)) => Err(serde::de::Error::custom(format!(
                "a joint limit is a number, null (+∞) or \"-inf\", not \"{t}\""
            ))),
        }
    }
}

/// One moving joint and the rigid body it carries (with every link fixed
/// to it merged in).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// The joint's name (URDF).
    pub joint: String,
    pub kind: JointKind,
    /// The joint's frame at q = 0 in the parent body's frame: rotation
    /// (columns: the joint frame's axes in the parent's) and origin \[m\].
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
    /// Unit axis in the joint's frame.
    pub axis: Vector3<f64>,
    /// Mass \[kg\], centre of mass \[m\] and rotational inertia about the
    /// centre of mass [kg·m²], in the joint's frame.
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
    pub limits: JointLimits,
    /// Viscous [N·m·s/rad] and Coulomb \[N·m\] friction (URDF `<dynamics>`).
    pub damping: f64,
    pub friction: f64,
}

/// A serial chain from a base fixed in the world to a tip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chain {
    pub bodies: Vec<Body>,
    /// The tip's frame in the last body's frame (the fixed joints after the
    /// last moving one): rotation and origin.
    pub tip_rotation: Matrix3<f64>,
    pub tip_translation: Vector3<f64>,
}

/// A body's spatial inertia about its frame's origin: mass m, first moment
/// h = m c, rotational inertia I_O about the origin.
#[derive(Clone, Copy, Debug)]
struct Inertia {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

impl Inertia {
    fn of(b: &Body) -> Inertia {
        let c = b.com;
        Inertia {
            m: b.mass,
            h: c * b.mass,
            i: b.inertia + shift(b.mass, &c),
        }
    }

    /// I·(ω, v) = (I_O ω + h × v, m v − h × ω): the body's momentum.
    fn apply(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (self.i * w + self.h.cross(v), v * self.m - self.h.cross(w))
    }

    /// In the parent's coordinates: Xᵀ I X (E the rotation parent → body, r
    /// the body's origin in the parent).
    fn in_parent(&self, e: &Matrix3<f64>, r: &Vector3<f64>) -> Inertia {
        let et = e.transpose();
        if self.m == 0.0 {
            return Inertia {
                m: 0.0,
                h: Vector3::zeros(),
                i: et * self.i * e,
            };
        }
        let c_b = self.h / self.m;
        let i_c = self.i - shift(self.m, &c_b);
        let c_a = r + et * c_b;
        Inertia {
            m: self.m,
            h: c_a * self.m,
            i: et * i_c * e + shift(self.m, &c_a),
        }
    }

    fn add(&mut self, o: &Inertia) {
        self.m += o.m;
        self.h += o.h;
        self.i += o.i;
    }
}

/// The parallel-axis term m(|c|²1 − c cᵀ).
fn shift(m: f64, c: &Vector3<f64>) -> Matrix3<f64> {
    (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m
}

/// One body's joint transform at q: E (parent → body coordinates) and r
/// (the body's origin in the parent's frame).
#[derive(Clone, Copy, Debug)]
struct Link {
    e: Matrix3<f64>,
    r: Vector3<f64>,
}

impl Link {
    /// X m for a motion vector (ω, v).
    fn motion(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (self.e * w, self.e * (v - self.r.cross(w)))
    }

    /// Xᵀ f for a force vector (n, f) in body coordinates: the same force in the parent's.
    fn force_to_parent(&self, n: &Vector3<f64>, f: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let et = self.e.transpose();
        let f_a = et * f;
        (et * n + self.r.cross(&f_a), f_a)
    }
}

/// The rotation by `angle` about the unit `axis` (Rodrigues:
/// R = 1 + sin θ \[a\]× + (1 − cos θ)(a aᵀ − 1)).
fn turn(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let (x, y, z) = (axis.x, axis.y, axis.z);
    let t = 1.0 - c;
    Matrix3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// The spatial motion vector s q̇ of a joint: (s, 0) revolute, (0, s) prismatic.
fn subspace(b: &Body, rate: f64) -> (Vector3<f64>, Vector3<f64>) {
    match b.kind {
        JointKind::Revolute => (b.axis * rate, Vector3::zeros()),
        JointKind::Prismatic => (Vector3::zeros(), b.axis * rate),
    }
}

/// Sᵀ f: the joint's generalized force from a force vector (n, f).
fn project(b: &Body, n: &Vector3<f64>, f: &Vector3<f64>) -> f64 {
    match b.kind {
        JointKind::Revolute => b.axis.dot(n),
        JointKind::Prismatic => b.axis.dot(f),
    }
}

/// Motion cross product (ω, v) ×m (ω₂, v₂) = (ω × ω₂, ω × v₂ + v × ω₂).
fn cross_motion(
    (w, v): (&Vector3<f64>, &Vector3<f64>),
    (w2, v2): (&Vector3<f64>, &Vector3<f64>),
) -> (Vector3<f64>, Vector3<f64>) {
    (w.cross(w2), w.cross(v2) + v.cross(w2))
}

/// Force cross product (ω, v) ×f (n, f) = (ω × n + v × f, ω × f).
fn cross_force(
    (w, v): (&Vector3<f64>, &Vector3<f64>),
    (n, f): (&Vector3<f64>, &Vector3<f64>),
) -> (Vector3<f64>, Vector3<f64>) {
    (w.cross(n) + v.cross(f), w.cross(f))
}

/// The tip's pose and every body's, world.
#[derive(Clone, Debug)]
pub struct Poses {
    /// Per body: rotation (body axes in world) and origin.
    pub bodies: Vec<(Matrix3<f64>, Vector3<f64>)>,
    pub tip: (Matrix3<f64>, Vector3<f64>),
}

/// One configuration's joint transforms and poses, computed once and shared
/// by the Jacobian, CRBA, RNEA and J̇q̇ of that configuration (a tick needs
/// them all at the same q).
#[derive(Clone, Debug)]
pub struct Kinematics {
    links: Vec<Link>,
    pub poses: Poses,
}

impl Chain {
    /// The number of moving joints.
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// The total mass \[kg\].
    pub fn mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    fn link(&self, i: usize, q: f64) -> Link {
        let b = &self.bodies[i];
        match b.kind {
            JointKind::Revolute if b.axis == Vector3::z() => {
                // R·Rz(q) mixes R's first two columns: [c R₀ + s R₁, −s R₀ + c R₁, R₂]
                let (s, c) = q.sin_cos();
                let (r0, r1) = (b.rotation.column(0), b.rotation.column(1));
                let x = r0 * c + r1 * s;
                let y = r1 * c - r0 * s;
                let z = b.rotation.column(2);
                Link {
                    e: Matrix3::new(x.x, x.y, x.z, y.x, y.y, y.z, z.x, z.y, z.z),
                    r: b.translation,
                }
            }
            JointKind::Revolute => Link {
                e: (b.rotation * turn(&b.axis, q)).transpose(),
                r: b.translation,
            },
            JointKind::Prismatic => Link {
                e: b.rotation.transpose(),
                r: b.translation + b.rotation * b.axis * q,
            },
        }
    }

    /// The joint transforms and poses at q.
    pub fn kinematics(&self, q: &[f64]) -> Kinematics {
        let links: Vec<Link> = (0..self.dof()).map(|i| self.link(i, q[i])).collect();
        let mut r = Matrix3::identity();
        let mut p = Vector3::zeros();
        let mut bodies = Vec::with_capacity(self.dof());
        for l in &links {
            p += r * l.r;
            r *= l.e.transpose();
            bodies.push((r, p));
        }
        let tip = (r * self.tip_rotation, p + r * self.tip_translation);
        Kinematics {
            links,
            poses: Poses { bodies, tip },
        }
    }

    /// Every body's pose and the tip's, world (the base frame is the world's).
    pub fn poses(&self, q: &[f64]) -> Poses {
        self.kinematics(q).poses
    }

    /// The tip's pose, world.
    pub fn tip(&self, q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
        self.poses(q).tip
    }

    /// The geometric Jacobian of the tip point, world axes, rows [v; ω]:
    /// a revolute joint's column is [z × (p_tip − o); z], a prismatic one's
    /// [z; 0], z its axis and o its origin in the world.
    pub fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        self.jacobian_at(&self.kinematics(q))
    }

    /// [`Chain::jacobian`] at computed kinematics.
    pub fn jacobian_at(&self, k: &Kinematics) -> DMatrix<f64> {
        let poses = &k.poses;
        let tip = poses.tip.1;
        let mut j = DMatrix::zeros(6, self.dof());
        for (i, (b, (r, o))) in self.bodies.iter().zip(&poses.bodies).enumerate() {
            let z = r * b.axis;
            let (lin, ang) = match b.kind {
                JointKind::Revolute => (z.cross(&(tip - o)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        j
    }

    /// The forward pass: per body its transform, spatial velocity and spatial
    /// acceleration (body coordinates), from a base accelerating at `a0`.
    fn forward(
        &self,
        k: &Kinematics,
        qd: &[f64],
        qdd: &[f64],
        a0: Vector3<f64>,
    ) -> Vec<(Link, [Vector3<f64>; 4])> {
        let mut out: Vec<(Link, [Vector3<f64>; 4])> = Vec::with_capacity(self.dof());
        let (mut w, mut v, mut dw, mut dv) =
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), a0);
        for (i, b) in self.bodies.iter().enumerate() {
            let l = k.links[i];
            let (sw, sv) = subspace(b, qd[i]);
            let (aw, av) = subspace(b, qdd[i]);
            let (xw, xv) = l.motion(&w, &v);
            let (nw, nv) = (xw + sw, xv + sv);
            let (xdw, xdv) = l.motion(&dw, &dv);
            let (cw, cv) = cross_motion((&nw, &nv), (&sw, &sv));
            (w, v, dw, dv) = (nw, nv, xdw + aw + cw, xdv + av + cv);
            out.push((l, [w, v, dw, dv]));
        }
        out
    }

    /// Inverse dynamics (RNEA): the joint forces that give q̈ at (q, q̇)
    /// under gravity `g` (world, m/s²), with `tip_wrench` (force and torque
    /// the environment exerts at the tip point, world) acting:
    /// τ = H q̈ + C q̇ + g(q) − Jᵀ w_tip. Joint friction is not in it.
    pub fn rnea(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        g: &Vector3<f64>,
        tip_wrench: Option<&Vector6<f64>>,
    ) -> DVector<f64> {
        self.rnea_at(&self.kinematics(q), qd, qdd, g, tip_wrench)
    }

    /// [`Chain::rnea`] at computed kinematics.
    pub fn rnea_at(
        &self,
        k: &Kinematics,
        qd: &[f64],
        qdd: &[f64],
        g: &Vector3<f64>,
        tip_wrench: Option<&Vector6<f64>>,
    ) -> DVector<f64> {
        let n = self.dof();
        let fw = self.forward(k, qd, qdd, -g);
        let mut f: Vec<(Vector3<f64>, Vector3<f64>)> = self
            .bodies
            .iter()
            .zip(&fw)
            .map(|(b, (_, [w, v, dw, dv]))| {
                let inertia = Inertia::of(b);
                let (mw, mv) = inertia.apply(dw, dv);
                let (hw, hv) = inertia.apply(w, v);
                let (cw, cv) = cross_force((w, v), (&hw, &hv));
                (mw + cw, mv + cv)
            })
            .collect();
        if let (Some(w), Some(last)) = (tip_wrench, n.checked_sub(1)) {
            // the environment's wrench at the tip, into the last body's coordinates at its origin
            let (r, p) = (
                k.poses.bodies[last].0,
                k.poses.tip.1 - k.poses.bodies[last].1,
            );
            let force = Vector3::new(w[0], w[1], w[2]);
            let torque = Vector3::new(w[3], w[4], w[5]);
            let f_b = r.transpose() * force;
            let n_b = r.transpose() * (torque + p.cross(&force));
            f[last].0 -= n_b;
            f[last].1 -= f_b;
        }
        let mut tau = DVector::zeros(n);
        for i in (0..n).rev() {
            let (fn_, ff) = f[i];
            tau[i] = project(&self.bodies[i], &fn_, &ff);
            if i > 0 {
                let (pn, pf) = fw[i].0.force_to_parent(&fn_, &ff);
                f[i - 1].0 += pn;
                f[i - 1].1 += pf;
            }
        }
        tau
    }

    /// The joint-space inertia H(q) (CRBA).
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        self.mass_matrix_at(&self.kinematics(q))
    }

    /// [`Chain::mass_matrix`] at computed kinematics.
    pub fn mass_matrix_at(&self, k: &Kinematics) -> DMatrix<f64> {
        let n = self.dof();
        let links = &k.links;
        let mut ic: Vec<Inertia> = self.bodies.iter().map(Inertia::of).collect();
        for i in (1..n).rev() {
            let to_parent = ic[i].in_parent(&links[i].e, &links[i].r);
            ic[i - 1].add(&to_parent);
        }
        let mut h = DMatrix::zeros(n, n);
        for i in 0..n {
            let (sw, sv) = subspace(&self.bodies[i], 1.0);
            let (mut fn_, mut ff) = ic[i].apply(&sw, &sv);
            h[(i, i)] = project(&self.bodies[i], &fn_, &ff);
            let mut j = i;
            while j > 0 {
                (fn_, ff) = links[j].force_to_parent(&fn_, &ff);
                j -= 1;
                let hij = project(&self.bodies[j], &fn_, &ff);
                h[(i, j)] = hij;
                h[(j, i)] = hij;
            }
        }
        h
    }

    /// C(q, q̇)q̇ + g(q): the inverse dynamics at q̈ = 0.
    pub fn bias(&self, q: &[f64], qd: &[f64], g: &Vector3<f64>) -> DVector<f64> {
        self.bias_at(&self.kinematics(q), qd, g)
    }

    /// [`Chain::bias`] at computed kinematics.
    pub fn bias_at(&self, k: &Kinematics, qd: &[f64], g: &Vector3<f64>) -> DVector<f64> {
        self.rnea_at(k, qd, &vec![0.0; self.dof()], g, None)
    }

    /// J̇q̇: the tip point's acceleration and the tip's angular acceleration
    /// (world, [a; α]) at q̈ = 0, without gravity. The classical
    /// acceleration of a body point t is a_O + ω̇ × t + ω × (v_O + ω × t).
    pub fn jdot_qd(&self, q: &[f64], qd: &[f64]) -> Vector6<f64> {
        self.jdot_qd_at(&self.kinematics(q), qd)
    }

    /// [`Chain::jdot_qd`] at computed kinematics.
    pub fn jdot_qd_at(&self, k: &Kinematics, qd: &[f64]) -> Vector6<f64> {
        let n = self.dof();
        if n == 0 {
            return Vector6::zeros();
        }
        let fw = self.forward(k, qd, &vec![0.0; n], Vector3::zeros());
        let [w, v, dw, dv] = fw[n - 1].1;
        let t = self.tip_translation;
        let a = dv + dw.cross(&t) + w.cross(&(v + w.cross(&t)));
        let r = k.poses.bodies[n - 1].0;
        let (a, alpha) = (r * a, r * dw);
        Vector6::new(a.x, a.y, a.z, alpha.x, alpha.y, alpha.z)
    }

    /// Kinetic energy ½ q̇ᵀ H q̇ \[J\].
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        let v = DVector::from_column_slice(qd);
        0.5 * v.dot(&(self.mass_matrix(q) * &v))
    }

    /// Potential energy of gravity −Σ mᵢ g·cᵢ \[J\] (zero at the base).
    pub fn potential(&self, q: &[f64], g: &Vector3<f64>) -> f64 {
        self.poses(q)
            .bodies
            .iter()
            .zip(&self.bodies)
            .map(|((r, p), b)| -b.mass * g.dot(&(p + r * b.com)))
            .sum()
    }

    /// The end-effector mobility J H⁻¹ Jᵀ (6×6, world, [v; ω]): Λ⁻¹ of (7-29);
    /// `None` when H is singular.
    pub fn mobility(&self, q: &[f64]) -> Option<DMatrix<f64>> {
        let k = self.kinematics(q);
        let j = self.jacobian_at(&k);
        let h = self.mass_matrix_at(&k).cholesky()?;
        Some(&j * h.solve(&j.transpose()))
    }
}

/// The rotation vector of a rotation matrix, accurate for small angles too:
/// the angle as atan2(|v|, (tr − 1)/2) with v the vee of the skew part (acos
/// of the trace alone keeps only √ε of a small angle); near π, nalgebra's.
fn rotation_vector(d: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(
        d[(2, 1)] - d[(1, 2)],
        d[(0, 2)] - d[(2, 0)],
        d[(1, 0)] - d[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let angle = s.atan2((d.trace() - 1.0) * 0.5);
    if angle > 3.0 {
        Rotation3::from_matrix_unchecked(*d).scaled_axis()
    } else if s > 0.0 {
        v * (angle / s)
    } else {
        Vector3::zeros()
    }
}

/// How the inverse kinematics runs: the fictitious arm's gains and step.
#[derive(Clone, Copy, Debug)]
pub struct IkOptions {
    /// K_P on the tip's position and orientation error [1/s²] (unit inertia).
    pub stiffness: f64,
    /// Joint damping [1/s]; 2√K_P is critical for a unit-mobility joint.
    pub damping: f64,
    /// Integration step \[s\] of the fictitious arm and the most steps.
    pub step: f64,
    pub max_steps: usize,
    /// Converged when the position error is below `tolerance` \[m\] and the
    /// orientation error below `tolerance` \[rad\].
    pub tolerance: f64,
    /// Below this error [m, rad] the fictitious arm hands over to damped
    /// least-squares steps, which converge quadratically where Jᵀ's
    /// gradient crawls along the ill-conditioned directions.
    pub polish_below: f64,
}

impl Default for IkOptions {
    fn default() -> IkOptions {
        IkOptions {
            stiffness: 100.0,
            damping: 20.0,
            step: 0.01,
            max_steps: 20_000,
            tolerance: 1e-9,
            polish_below: 2e-2,
        }
    }
}

/// Why the inverse kinematics did not reach its target: the remaining
/// position \[m\] and orientation \[rad\] errors at the configuration it settled in.
#[derive(Clone, Debug, PartialEq)]
pub struct IkFailure {
    pub q: Vec<f64>,
    pub position_error: f64,
    pub orientation_error: f64,
}

impl Chain {
    /// The inverse kinematics of the chapter's remark in section 7.2.2.1: the
    /// impedance law (7-5) simulated on a fictitious arm of the same geometry
    /// with H = I and h = 0, q̈ = Jᵀ K_P e − D q̇, e the tip's position and
    /// orientation error (world; the orientation's as the rotation vector of
    /// R_target R_tipᵀ), from `q0`, the joints held within their limits. The
    /// start chooses among solutions (the fictitious arm settles in the one it
    /// falls into); a redundant arm's extra freedom is damped and stays where
    /// the start puts it. Once within `polish_below`, damped least-squares
    /// steps Δq = Jᵀ(JJᵀ + μ²1)⁻¹e (μ = 10⁻⁶) finish in the basin the
    /// fictitious arm chose. `orientation: false` solves for the position alone.
    pub fn inverse_kinematics(
        &self,
        target: &(Matrix3<f64>, Vector3<f64>),
        orientation: bool,
        q0: &[f64],
        opts: &IkOptions,
    ) -> Result<Vec<f64>, IkFailure> {
        let n = self.dof();
        let mut q: Vec<f64> = q0.iter().copied().take(n).collect();
        q.resize(n, 0.0);
        let mut qd = DVector::zeros(n);
        // the tip's error at computed kinematics (shared with the step's Jacobian)
        let error = |k: &Kinematics| -> (Vector6<f64>, f64, f64) {
            let (r, p) = k.poses.tip;
            let dp = target.1 - p;
            let dr = if orientation {
                rotation_vector(&(target.0 * r.transpose()))
            } else {
                Vector3::zeros()
            };
            (
                Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z),
                dp.norm(),
                dr.norm(),
            )
        };
        let clamp = |q: &mut [f64], qd: &mut DVector<f64>| {
            for (i, b) in self.bodies.iter().enumerate() {
                if q[i] < b.limits.lower || q[i] > b.limits.upper {
                    q[i] = q[i].clamp(b.limits.lower, b.limits.upper);
                    qd[i] = 0.0;
                }
            }
        };
        let rows = if orientation { 6 } else { 3 };
        let mut polished = false;
        for _ in 0..opts.max_steps {
            let k = self.kinematics(&q);
            let (e, ep, er) = error(&k);
            if ep < opts.tolerance && er < opts.tolerance {
                return Ok(q);
            }
            if !polished && ep.max(er) < opts.polish_below {
                polished = true;
                let kept = (q.clone(), qd.clone());
                for _ in 0..50 {
                    let k = self.kinematics(&q);
                    let (e, ep, er) = error(&k);
                    if ep < opts.tolerance && er < opts.tolerance {
                        return Ok(q);
                    }
                    let j = self.jacobian_at(&k).rows(0, rows).into_owned();
                    let e = DVector::from_column_slice(&e.as_slice()[..rows]);
                    let jjt = &j * j.transpose() + DMatrix::identity(rows, rows) * 1e-12;
                    let Some(step) = jjt.cholesky().map(|c| j.transpose() * c.solve(&e)) else {
                        break;
                    };
                    for (qi, d) in q.iter_mut().zip(step.iter()) {
                        *qi += d;
                    }
                    clamp(&mut q, &mut qd);
                }
                // not converged: the fictitious arm goes on from where it was
                (q, qd) = kept;
                continue;
            }
            let j = self.jacobian_at(&k);
            let qdd = j.transpose() * (DVector::from_column_slice(e.as_slice()) * opts.stiffness)
                - &qd * opts.damping;
            // semi-implicit Euler, the joints against their stops
            qd += qdd * opts.step;
            for (qi, v) in q.iter_mut().zip(qd.iter()) {
                *qi += v * opts.step;
            }
            clamp(&mut q, &mut qd);
        }
        let (_, ep, er) = error(&self.kinematics(&q));
        if ep < opts.tolerance.max(1e-6) && er < opts.tolerance.max(1e-6) {
            return Ok(q);
        }
        Err(IkFailure {
            q,
            position_error: ep,
            orientation_error: er,
        })
    }
}
