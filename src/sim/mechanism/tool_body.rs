//! The tool body behind a compliant wrist: a rigid body of its own (mass,
//! inertia about its centre of mass) held by the wrist's spring-damper at the
//! compliance centre and pushed by the parts.
//!
//! Rigid parts (k_E of 1e6–1e8 N/m) on a light tool have contact frequencies
//! of 10⁴ rad/s and more, far above what the 1 kHz controller can act on. The
//! tool body is therefore stepped by linearized backward Euler (first order,
//! L-stable, as MuJoCo and Drake step stiff contact): every element
//! (`super::element`) and the wrist are linearized at the start of the step,
//! M (V⁺ − V)/h = W(X, V) + K·h V⁺ + D·V⁺ (+ the flange's motion over the
//! step), and the 6×6 system is solved for the twist V⁺ of the centre of mass.
//! Which contacts push (f_n > 0) and which stick (|f_t| ≤ μ f_n) is found by
//! an active-set iteration on that system, so a contact that starts within the
//! step acts within it (an impact on a rigid part is plastic, not a bounce off
//! a penetration). The contact frequencies are not resolved: the tool settles
//! on a part quasi-statically, as Whitney's analysis of compliantly supported
//! rigid parts assumes.

use super::contact::{Anchor, Anchors};
use super::element::{Body, Element, Load, Placed};
use crate::model::spec::{Tool, Wrist, perpendicular};
use crate::sim::rotation;
use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

/// A wrist's stiffness or damping: symmetric about the tool's axis (a
/// remote-centre-compliance device is; [`Wrist`] declares one lateral and one
/// axial value), so in the flange's axes it is diag(across, across, along)
/// and in the world across·I + (along − across)·a aᵀ, a the flange's axis.
#[derive(Clone, Copy, Debug)]
struct Axisymmetric {
    across: f64,
    along: f64,
}

impl Axisymmetric {
    /// K x for a world vector x.
    fn apply(&self, a: &Vector3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
        x * self.across + a * ((self.along - self.across) * a.dot(x))
    }

    /// K in world axes, scaled by s.
    fn matrix(&self, a: &Vector3<f64>, s: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal_element(self.across * s)
            + a * a.transpose() * ((self.along - self.across) * s)
    }

    fn max(&self) -> f64 {
        self.across.max(self.along)
    }

    /// A step's K h + D for this stiffness K and the damping D.
    fn stepped(&self, damping: &Axisymmetric, h: f64) -> Axisymmetric {
        Axisymmetric {
            across: self.across * h + damping.across,
            along: self.along * h + damping.along,
        }
    }
}

/// The wrist's stiffness and damping about the flange's axis, with its centre.
#[derive(Clone, Debug)]
struct WristModel {
    k_t: Axisymmetric,
    k_r: Axisymmetric,
    c_t: Axisymmetric,
    c_r: Axisymmetric,
    /// Compliance centre and centre of mass: distances from the tip along the tool's z \[m\].
    center: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct ToolBody {
    /// Centre of mass, its velocity, orientation (tool axes in world) and
    /// angular velocity, world.
    pub c: Vector3<f64>,
    pub v: Vector3<f64>,
    pub q: UnitQuaternion<f64>,
    pub w: Vector3<f64>,
    pub mass: f64,
    /// Principal inertia about the centre of mass, tool axes.
    pub inertia: Vector3<f64>,
    /// The centre of mass's distance from the tip along the tool's z \[m\].
    pub com: f64,
    /// A load applied to the body besides the wrist, the parts and gravity:
    /// a force at the tip and a torque, world (zero in a run; what the
    /// contact-mechanics tests push with).
    pub external: (Vector3<f64>, Vector3<f64>),
    wrist: WristModel,
    /// Scratch: the touches' rows of the step being solved, and the forces of
    /// the last step by (environment, slot), its warm start.
    rows: Vec<Row>,
    warm: Vec<((usize, u8), Vector3<f64>)>,
}

/// The flange as the wrist sees it: the nominal tool pose (the tool rigid on
/// the flange) and its twist, world.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Flange {
    pub p: Vector3<f64>,
    pub q: UnitQuaternion<f64>,
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
}

/// The wrench the wrist puts on the tool: force at the compliance centre and
/// torque about it, world.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WristWrench {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    r.cross_matrix()
}

/// \[I, −\[r\]×\]: the velocity of a point at r from the centre of mass for a twist (v, ω).
fn point_map(r: &Vector3<f64>) -> nalgebra::Matrix3x6<f64> {
    let mut b = nalgebra::Matrix3x6::zeros();
    b.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&Matrix3::identity());
    b.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(r)));
    b
}

impl ToolBody {
    /// The tool body at its start pose, at rest, on its wrist (`None` when the
    /// tool has no wrist: it is rigid on the flange).
    pub(crate) fn new(tool: &Tool, start: &Flange) -> Option<ToolBody> {
        let w: &Wrist = tool.wrist.as_ref()?;
        let inertia = Vector3::from(tool.inertia);
        let m = tool.mass;
        // rocking about the compliance centre: the inertia across plus m·d²
        let d = tool.center_of_mass - w.center;
        let rock = inertia.x.min(inertia.y) + m * d * d;
        let z = w.damping_ratio;
        let [kt, _, ka] = w.translational();
        let [kr, _, kz] = w.rotational();
        let crit = |k: f64, i: f64| 2.0 * z * (k * i).sqrt();
        let axis = start.q * Vector3::z();
        Some(ToolBody {
            c: start.p + axis * tool.center_of_mass,
            v: Vector3::zeros(),
            q: start.q,
            w: Vector3::zeros(),
            mass: m,
            inertia,
            com: tool.center_of_mass,
            external: (Vector3::zeros(), Vector3::zeros()),
            rows: Vec::new(),
            warm: Vec::new(),
            wrist: WristModel {
                k_t: Axisymmetric {
                    across: kt,
                    along: ka,
                },
                k_r: Axisymmetric {
                    across: kr,
                    along: kz,
                },
                c_t: Axisymmetric {
                    across: crit(kt, m),
                    along: crit(ka, m),
                },
                c_r: Axisymmetric {
                    across: crit(kr, rock),
                    along: crit(kz, inertia.z),
                },
                center: w.center,
            },
        })
    }

    pub(crate) fn axis(&self) -> Vector3<f64> {
        self.q * Vector3::z()
    }

    /// The tool as the parts see it: its tip, moving with the body.
    pub(crate) fn tip(&self) -> Body {
        let axis = self.axis();
        let p = self.c - axis * self.com;
        Body {
            p,
            v: self.v + self.w.cross(&(p - self.c)),
            w: self.w,
            q: self.q,
            axis,
        }
    }

    /// The compliance centre on the tool, world; `u` the tool's axis.
    fn center_on_tool(&self, u: &Vector3<f64>) -> Vector3<f64> {
        self.c + u * (self.wrist.center - self.com)
    }

    /// The compliance centre on the flange (nominal), world; `a` the flange's axis.
    fn center_on_flange(&self, f: &Flange, a: &Vector3<f64>) -> Vector3<f64> {
        f.p + a * self.wrist.center
    }

    /// The wrench the wrist puts on the tool now; `a` the flange's axis.
    fn wrist_wrench(&self, f: &Flange, a: &Vector3<f64>) -> WristWrench {
        let (ct, cf) = (
            self.center_on_tool(&self.axis()),
            self.center_on_flange(f, a),
        );
        let w = &self.wrist;
        let theta = rotation::log(&(self.q * f.q.inverse()));
        let v_ct = self.v + self.w.cross(&(ct - self.c));
        let v_cf = f.v + f.w.cross(&(cf - f.p));
        WristWrench {
            force: -w.k_t.apply(a, &(ct - cf)) - w.c_t.apply(a, &(v_ct - v_cf)),
            torque: -w.k_r.apply(a, &theta) - w.c_r.apply(a, &(self.w - f.w)),
        }
    }

    /// The wrist's reaction on the flange as a force at the flange's tip and a
    /// torque about it (what the plant feels).
    pub(crate) fn on_flange(&self, f: &Flange) -> (Vector3<f64>, Vector3<f64>) {
        let a = f.q * Vector3::z();
        let w = self.wrist_wrench(f, &a);
        let arm = a * self.wrist.center;
        (-w.force, -w.torque + arm.cross(&(-w.force)))
    }

    /// What the flange's sensor reads as the contact wrench at the tip, from
    /// the wrist's reaction on the flange (`on_flange`): less the tool's
    /// weight (the payload compensation), referred to the nominal tip.
    pub(crate) fn sensed(
        &self,
        on_flange: (Vector3<f64>, Vector3<f64>),
        f: &Flange,
        gravity: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (force, torque) = on_flange;
        let weight = gravity * self.mass;
        let com = (f.q * Vector3::z()) * self.com;
        (force - weight, torque - com.cross(&weight))
    }

    /// Kinetic energy \[J\].
    pub(crate) fn energy(&self) -> f64 {
        let wb = self.q.inverse_transform_vector(&self.w);
        0.5 * self.mass * self.v.norm_squared() + 0.5 * wb.dot(&self.inertia.component_mul(&wb))
    }

    pub(crate) fn is_finite(&self) -> bool {
        (self.c.sum() + self.v.sum() + self.w.sum() + self.q.coords.sum()).is_finite()
    }

    /// Stiffest rate the wrist gives the flange's body (mass m, smallest inertia i).
    pub(crate) fn flange_rate(&self, m: f64, i: f64) -> f64 {
        let w = &self.wrist;
        (w.k_t.max() / m).sqrt().max((w.k_r.max() / i).sqrt())
    }

    /// The same for a flange whose mobility is `mobility` (world, [v; ω]
    /// rows, an arm's J H⁻¹ Jᵀ): the largest ω with ω² an eigenvalue of
    /// K M⁻¹ on translations and on rotations, K the wrist's stiffness about
    /// the tool's axis (computed as λ_max of the symmetric K^½ M⁻¹ K^½). An
    /// arm is light across and heavy along some directions; pairing the
    /// stiffest wrist axis with the lightest direction would overstate it.
    pub(crate) fn flange_rate_mobility(&self, mobility: &nalgebra::Matrix6<f64>) -> f64 {
        let w = &self.wrist;
        let a = self.tip().axis;
        let root = |k: &Axisymmetric| Axisymmetric {
            across: k.across.max(0.0).sqrt(),
            along: k.along.max(0.0).sqrt(),
        };
        let rate = |k: &Axisymmetric, m_inv: Matrix3<f64>| {
            let r = root(k).matrix(&a, 1.0);
            (r * m_inv * r)
                .symmetric_eigenvalues()
                .iter()
                .copied()
                .fold(0.0_f64, f64::max)
                .sqrt()
        };
        rate(&w.k_t, mobility.fixed_view::<3, 3>(0, 0).into_owned())
            .max(rate(&w.k_r, mobility.fixed_view::<3, 3>(3, 3).into_owned()))
    }

    /// One backward-Euler step of h as the flange moves from `f0` to `f` (its
    /// pose and twist at the step's end), under the parts' elements at the start (`elements`,
    /// with their environments) and gravity. Returns each element's load over
    /// the step, in the order given, and records the friction anchors.
    pub(crate) fn step(
        &mut self,
        h: f64,
        (f0, f): (&Flange, &Flange),
        elements: &[(usize, Placed)],
        anchors: &mut Anchors,
        gravity: &Vector3<f64>,
        loads: &mut Vec<Load>,
    ) {
        let (mut a0, mut rhs0) = self.free_system(h, (f0, f), gravity);
        // elements that are always held (ties, twists, tilts) go in once; a
        // tilt's term is the only one that is not symmetric
        let tip = self.tip();
        let mut symmetric = true;
        for (_, pl) in elements {
            if !matches!(pl.element, Element::Touch { .. }) {
                self.hold(&pl.element, &tip, h, &mut a0, &mut rhs0);
                symmetric &= !matches!(pl.element, Element::Tilt { .. });
            }
        }
        self.presliding(elements, anchors, &tip, &mut a0, &mut rhs0);
        let Some(factor) = Factor::new(&a0, symmetric) else {
            loads.clear();
            return;
        };
        let v_free = factor.solve(&rhs0);
        // the touches: a soft-constraint complementarity problem on the step's
        // system, solved by projected Gauss–Seidel (as MuJoCo's and Bullet's
        // solvers do): normal forces ≥ 0, friction within the cone
        let mut rows = std::mem::take(&mut self.rows);
        rows.clear();
        for (env, pl) in elements {
            if let Element::Touch { touch, law } = &pl.element {
                rows.push(self.row(
                    *env,
                    touch,
                    law,
                    anchors.get(*env, touch.slot),
                    h,
                    &factor,
                    &tip,
                ));
            }
        }
        // warm start from the last step's forces
        for r in rows.iter_mut() {
            if let Some((_, l)) = self.warm.iter().find(|(k, _)| *k == (r.env, r.slot)) {
                r.lambda = *l;
            }
        }
        active_set_start(&mut rows, &v_free);
        let mut v_next = v_free;
        for r in &rows {
            v_next += r.ainv_gt * r.lambda;
        }
        for _ in 0..200 {
            let mut change: f64 = 0.0;
            let mut scale: f64 = 1e-9;
            for r in rows.iter_mut() {
                let old = r.lambda;
                r.relax(&v_next);
                let d = r.lambda - old;
                v_next += r.ainv_gt * d;
                change = change.max(d.amax());
                scale = scale.max(r.lambda.amax());
            }
            if change <= 1e-10 * scale {
                break;
            }
        }
        // the loads over the step, and the anchors they leave
        loads.clear();
        let mut row = rows.iter();
        for (_, pl) in elements {
            let l = match &pl.element {
                Element::Touch { .. } => {
                    let r = row.next().expect("a row per touch");
                    r.load(h, &v_next, anchors)
                }
                e => self.load_of(e, h, &v_next, &tip),
            };
            loads.push(l);
        }
        self.warm.clear();
        self.warm
            .extend(rows.iter().map(|r| ((r.env, r.slot), r.lambda)));
        self.rows = rows;
        self.v = v_next.fixed_rows::<3>(0).into();
        self.w = v_next.fixed_rows::<3>(3).into();
        self.c += self.v * h;
        if self.w != Vector3::zeros() {
            self.q = rotation::exp(&(self.w * h)) * self.q;
        }
    }

    /// The step's system without the parts: M/h + the wrist's Bᵀ(K h + D)B,
    /// and its right-hand side (momentum, the wrist's spring and the
    /// flange's motion, gravity, the gyroscopic torque, the external load).
    pub(super) fn free_system(
        &self,
        h: f64,
        (f0, f): (&Flange, &Flange),
        gravity: &Vector3<f64>,
    ) -> (Matrix6<f64>, Vector6<f64>) {
        let inv_h = 1.0 / h;
        let u = self.axis();
        let inertia_w = if self.inertia.x == self.inertia.y {
            // a body of revolution: I_x I + (I_z − I_x) u uᵀ
            Axisymmetric {
                across: self.inertia.x,
                along: self.inertia.z,
            }
            .matrix(&u, 1.0)
        } else {
            let rot = self.q.to_rotation_matrix().into_inner();
            rot * Matrix3::from_diagonal(&self.inertia) * rot.transpose()
        };
        // the wrist: spring from the start, the flange's motion over the step,
        // damping against its end twist
        let a_f = f.q * Vector3::z();
        let ct = self.center_on_tool(&u);
        let cf = self.center_on_flange(f, &a_f);
        let w = &self.wrist;
        let theta0 = rotation::log(&(self.q * f0.q.inverse()));
        let dtheta_f = rotation::log(&(f.q * f0.q.inverse()));
        let v_cf = f.v + f.w.cross(&(cf - f.p));
        let y_t = -w.k_t.apply(&a_f, &(ct - cf)) + w.c_t.apply(&a_f, &v_cf);
        let y_r = -w.k_r.apply(&a_f, &(theta0 - dtheta_f)) + w.c_r.apply(&a_f, &f.w);
        // the wrist acts at the compliance centre: with B = [I, −S; 0, I],
        // S = [r]×, r = ct − c, and its block-diagonal stiffness K and damping
        // D, the step's matrix gets Bᵀ (K h + D) B = [A, (S A)ᵀ; S A, B_r − S A S]
        // (A, B_r its translational and rotational blocks: A S = −(S A)ᵀ) and
        // the right-hand side Bᵀ y = [y_t; S y_t + y_r], y = −K e₀ + D v_f.
        // A = α I + β a aᵀ about the flange's axis a, so with b = r × a:
        // S A = α S + β b aᵀ and S A S = α (r rᵀ − |r|² I) − β b bᵀ
        let r = ct - self.c;
        let (ka, kb) = (w.k_t.stepped(&w.c_t, h), w.k_r.stepped(&w.c_r, h));
        let (alpha, beta) = (ka.across, ka.along - ka.across);
        let b = r.cross(&a_f);
        let s_a = skew(&r) * alpha + b * a_f.transpose() * beta;
        let s_a_s = (r * r.transpose() - Matrix3::from_diagonal_element(r.norm_squared())) * alpha
            - b * b.transpose() * beta;
        let top_left = Matrix3::from_diagonal_element(self.mass * inv_h) + ka.matrix(&a_f, 1.0);
        let bottom_right = inertia_w * inv_h + kb.matrix(&a_f, 1.0) - s_a_s;
        let mut a0 = Matrix6::zeros();
        for i in 0..3 {
            for j in 0..3 {
                a0[(i, j)] = top_left[(i, j)];
                a0[(i, j + 3)] = s_a[(j, i)];
                a0[(i + 3, j)] = s_a[(i, j)];
                a0[(i + 3, j + 3)] = bottom_right[(i, j)];
            }
        }
        // momentum over h, the wrist, gravity and the external load (a force
        // at the tip, a torque), and the gyroscopic torque −ω × I ω
        let (fx, tx) = self.external;
        let iw = inertia_w * self.w;
        let p_t = self.v * (self.mass * inv_h) + y_t + gravity * self.mass + fx;
        let p_r =
            iw * inv_h + r.cross(&y_t) + y_r - self.w.cross(&iw) + tx + (-u * self.com).cross(&fx);
        (a0, Vector6::new(p_t.x, p_t.y, p_t.z, p_r.x, p_r.y, p_r.z))
    }

    /// The presliding damping of the touches that stick, into the step's
    /// system (outside the cone: it damps the spring, it does not make a
    /// sudden load slip).
    fn presliding(
        &self,
        elements: &[(usize, Placed)],
        anchors: &Anchors,
        tip: &Body,
        a0: &mut Matrix6<f64>,
        rhs0: &mut Vector6<f64>,
    ) {
        for (env, pl) in elements {
            if let Element::Touch { touch, law } = &pl.element
                && touch.depth > 0.0
                && law.mu_s > 0.0
            {
                let anchor = anchors.get(*env, touch.slot);
                if anchor.is_some_and(|a| a.slipping) {
                    // a slipping touch's force is the kinetic level, undamped
                    continue;
                }
                let material = anchor.map_or(touch.point, |a| a.material(&tip.p, &tip.q));
                let bm = point_map(&(material - self.c));
                // P = I − n nᵀ is a projector: Bᵀ P B = (P B)ᵀ (P B)
                let pb = bm - touch.normal * (touch.normal.transpose() * bm);
                *a0 += pb.transpose() * pb * law.c_t;
                *rhs0 += pb.transpose() * (touch.surface_velocity * law.c_t);
            }
        }
    }

    /// A touch's row in the step's complementarity problem (the step's
    /// matrix factored: `factor`).
    #[allow(clippy::too_many_arguments)]
    fn row(
        &self,
        env: usize,
        touch: &super::contact::Touch,
        law: &super::contact::Law,
        anchor: Option<Anchor>,
        h: f64,
        factor: &Factor,
        tip: &Body,
    ) -> Row {
        let n = touch.normal;
        let t1 = perpendicular(&n);
        let t2 = n.cross(&t1);
        let anchor = anchor.unwrap_or_else(|| Anchor::at(touch.point, &tip.p, &tip.q));
        let material = anchor.material(&tip.p, &tip.q);
        let bc = point_map(&(touch.point - self.c));
        let bm = point_map(&(material - self.c));
        let mut g = nalgebra::Matrix3x6::zeros();
        g.set_row(0, &(n.transpose() * bc));
        g.set_row(1, &(t1.transpose() * bm));
        g.set_row(2, &(t2.transpose() * bm));
        let ainv_gt = factor.solve3(&g.transpose());
        let w = g * ainv_gt;
        // the presliding damping is in the step's matrix, outside the cone
        let (kh, kh_t) = (h * law.k + law.c, h * law.k);
        let (r_n, r_t) = (1.0 / kh, 1.0 / kh_t);
        let d = material - anchor.point;
        let s = touch.surface_velocity;
        let w_tt = nalgebra::Matrix2::new(w[(1, 1)] + r_t, w[(1, 2)], w[(2, 1)], w[(2, 2)] + r_t);
        Row {
            env,
            slot: touch.slot,
            g,
            ainv_gt,
            w_nn: w[(0, 0)],
            w_tt_inv: w_tt.try_inverse().unwrap_or_else(nalgebra::Matrix2::zeros),
            g_s: Vector3::new(n.dot(&s), t1.dot(&s), t2.dot(&s)),
            target: Vector3::new(
                law.k * touch.depth * r_n,
                -law.k * t1.dot(&d) * r_t,
                -law.k * t2.dot(&d) * r_t,
            ),
            r_n,
            r_t,
            mu: if anchor.slipping { law.mu_k } else { law.mu_s },
            mu_k: law.mu_k,
            k: law.k,
            lambda: Vector3::zeros(),
            point: touch.point,
            frame: [n, t1, t2],
            material,
            bm,
            anchor,
            friction: law.mu_s > 0.0,
        }
    }

    /// Add a tie's, a twist's or a tilt's linearized force to the step's system.
    fn hold(&self, e: &Element, tip: &Body, h: f64, a: &mut Matrix6<f64>, rhs: &mut Vector6<f64>) {
        match e {
            Element::Touch { .. } => {}
            Element::Tie {
                point,
                target,
                target_velocity,
                k,
                c,
                plane,
            } => {
                let r = point - self.c;
                let b = point_map(&r);
                let p = match plane {
                    Some(ax) => Matrix3::identity() - ax * ax.transpose(),
                    None => Matrix3::identity(),
                };
                let kh = h * k + c;
                *a += b.transpose() * p * b * kh;
                *rhs += b.transpose() * (p * (-(point - target) * *k + target_velocity * kh));
            }
            Element::Twist {
                axis,
                error,
                rate,
                k,
                c,
            } => {
                let kh = h * k + c;
                let g = Vector6::new(0.0, 0.0, 0.0, axis.x, axis.y, axis.z);
                *a += g * g.transpose() * kh;
                *rhs -= g * (k * error - kh * rate);
            }
            Element::Tilt { axis, k } => {
                let u = tip.axis;
                let lin = (u * axis.transpose() - Matrix3::identity() * u.dot(axis)) * (k * h);
                let mut blk = Matrix6::zeros();
                blk.fixed_view_mut::<3, 3>(3, 3).copy_from(&lin);
                *a -= blk;
                let t = u.cross(axis) * *k;
                {
                    let mut bottom = rhs.fixed_rows_mut::<3>(3);
                    bottom += t;
                }
            }
        }
    }

    /// A tie's, a twist's or a tilt's load at the step's solution `v`.
    fn load_of(&self, e: &Element, h: f64, v: &Vector6<f64>, tip: &Body) -> Load {
        let zero = Load {
            point: tip.p,
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
            normal_force: 0.0,
            anchor: None,
        };
        match e {
            Element::Touch { .. } => zero,
            Element::Tie {
                point,
                target,
                target_velocity,
                k,
                c,
                plane,
            } => {
                let r = point - self.c;
                let vp = point_map(&r) * v;
                let mut f = -(point + vp * h - (target + target_velocity * h)) * *k
                    - (vp - target_velocity) * *c;
                if let Some(ax) = plane {
                    f -= ax * f.dot(ax);
                }
                Load {
                    point: *point,
                    force: f,
                    ..zero
                }
            }
            Element::Twist {
                axis,
                error,
                rate,
                k,
                c,
            } => {
                let wz = Vector3::new(v[3], v[4], v[5]).dot(axis);
                Load {
                    torque: -axis * (k * (error + h * (wz - rate)) + c * (wz - rate)),
                    ..zero
                }
            }
            Element::Tilt { axis, k } => {
                let w = Vector3::new(v[3], v[4], v[5]);
                let u = tip.axis + w.cross(&tip.axis) * h;
                Load {
                    torque: u.cross(axis) * *k,
                    ..zero
                }
            }
        }
    }
}

/// The step's 6×6 matrix, factored once per step: by Cholesky when it is
/// symmetric by construction (no tilt: then it is positive definite; its
/// lower triangle is read), else by LU. Solving
/// for the right-hand side and each touch's three columns costs less than
/// the inverse when few touches press, which is most steps.
// one lives on the stack for a step: the variants' sizes do not matter
#[allow(clippy::large_enum_variant)]
enum Factor {
    Cholesky(Cholesky6),
    Lu(nalgebra::LU<f64, nalgebra::U6, nalgebra::U6>),
}

impl Factor {
    /// `None` if A is singular. `symmetric`: A is, up to the round-off of
    /// the products that formed it.
    fn new(a: &Matrix6<f64>, symmetric: bool) -> Option<Factor> {
        if symmetric && let Some(l) = cholesky6(a) {
            return Some(Factor::Cholesky(l));
        }
        let lu = a.lu();
        lu.is_invertible().then_some(Factor::Lu(lu))
    }

    /// A⁻¹ b.
    fn solve(&self, b: &Vector6<f64>) -> Vector6<f64> {
        match self {
            Factor::Cholesky(c) => c.solve(b),
            Factor::Lu(lu) => lu.solve(b).unwrap_or_else(Vector6::zeros),
        }
    }

    /// A⁻¹ B for a 6×3 B, column by column.
    fn solve3(&self, b: &nalgebra::Matrix6x3<f64>) -> nalgebra::Matrix6x3<f64> {
        let mut out = nalgebra::Matrix6x3::zeros();
        for c in 0..3 {
            out.set_column(c, &self.solve(&b.column(c).into_owned()));
        }
        out
    }
}

/// The Cholesky factor of a symmetric positive-definite 6×6 matrix,
/// A = L Lᵀ, by 3×3 blocks (the step's translational and rotational
/// halves): L₁₁ L₁₁ᵀ = A₁₁, L₂₁ = A₂₁ L₁₁⁻ᵀ, L₂₂ L₂₂ᵀ = A₂₂ − L₂₁ L₂₁ᵀ. Written
/// out on 3×3 blocks, it is straight-line code: nalgebra's generic factor
/// and triangular solves, and 6×6 loops, were a fifth of a peg step.
struct Cholesky6 {
    l11: Cholesky3,
    l21: Matrix3<f64>,
    l22: Cholesky3,
}

/// A 3×3 Cholesky factor: L's entries below the diagonal, and 1/L_ii.
#[derive(Clone, Copy)]
struct Cholesky3 {
    l10: f64,
    l20: f64,
    l21: f64,
    inv: [f64; 3],
}

/// 1/√d for a pivot d, `None` unless d is positive and finite (NaN fails too).
fn inv_sqrt(d: f64) -> Option<f64> {
    (d > 0.0 && d < f64::INFINITY).then(|| 1.0 / d.sqrt())
}

impl Cholesky3 {
    /// From the lower triangle of m.
    fn new(m: &Matrix3<f64>) -> Option<Cholesky3> {
        let i0 = inv_sqrt(m[(0, 0)])?;
        let (l10, l20) = (m[(1, 0)] * i0, m[(2, 0)] * i0);
        let i1 = inv_sqrt(m[(1, 1)] - l10 * l10)?;
        let l21 = (m[(2, 1)] - l20 * l10) * i1;
        let i2 = inv_sqrt(m[(2, 2)] - l20 * l20 - l21 * l21)?;
        Some(Cholesky3 {
            l10,
            l20,
            l21,
            inv: [i0, i1, i2],
        })
    }

    /// L⁻¹ b.
    fn forward(&self, b: &Vector3<f64>) -> Vector3<f64> {
        let y0 = b.x * self.inv[0];
        let y1 = (b.y - self.l10 * y0) * self.inv[1];
        let y2 = (b.z - self.l20 * y0 - self.l21 * y1) * self.inv[2];
        Vector3::new(y0, y1, y2)
    }

    /// L⁻ᵀ y.
    fn back(&self, y: &Vector3<f64>) -> Vector3<f64> {
        let x2 = y.z * self.inv[2];
        let x1 = (y.y - self.l21 * x2) * self.inv[1];
        let x0 = (y.x - self.l10 * x1 - self.l20 * x2) * self.inv[0];
        Vector3::new(x0, x1, x2)
    }
}

/// `None` if A is not positive definite (or not finite). Reads A's lower triangle.
fn cholesky6(a: &Matrix6<f64>) -> Option<Cholesky6> {
    let l11 = Cholesky3::new(&a.fixed_view::<3, 3>(0, 0).into_owned())?;
    let a21 = a.fixed_view::<3, 3>(3, 0);
    // the rows of L₂₁ solve L₁₁ xᵀ = (a row of A₂₁)ᵀ
    let mut l21 = Matrix3::zeros();
    for r in 0..3 {
        let row = l11.forward(&a21.row(r).transpose());
        l21.set_row(r, &row.transpose());
    }
    let schur = a.fixed_view::<3, 3>(3, 3) - l21 * l21.transpose();
    let l22 = Cholesky3::new(&schur)?;
    Some(Cholesky6 { l11, l21, l22 })
}

impl Cholesky6 {
    /// A⁻¹ b: forward (L y = b), then back (Lᵀ x = y) substitution.
    fn solve(&self, b: &Vector6<f64>) -> Vector6<f64> {
        let (b1, b2) = (
            Vector3::new(b[0], b[1], b[2]),
            Vector3::new(b[3], b[4], b[5]),
        );
        let y1 = self.l11.forward(&b1);
        let y2 = self.l22.forward(&(b2 - self.l21 * y1));
        let x2 = self.l22.back(&y2);
        let x1 = self.l11.back(&(y1 - self.l21.tr_mul(&x2)));
        Vector6::new(x1.x, x1.y, x1.z, x2.x, x2.y, x2.z)
    }
}

/// One touch in the step's complementarity problem: the contact velocity
/// u = G V⁺ − g_s (normal, then two tangents, relative to the part), the
/// forces λ = (normal, tangents), and the soft laws
/// λ_n = k δ − (k h + c) u_n ≥ 0 and λ_t = −k d_t − (k h + c_t) u_t inside
/// the cone |λ_t| ≤ μ λ_n (μ_s while the touch sticks, μ_k once it slips).
#[derive(Clone, Debug)]
pub(crate) struct Row {
    env: usize,
    slot: u8,
    g: nalgebra::Matrix3x6<f64>,
    /// A⁻¹ Gᵀ, and the diagonal block of the Delassus matrix G A⁻¹ Gᵀ plus the
    /// laws' regularization R, inverted for the tangents.
    ainv_gt: nalgebra::Matrix6x3<f64>,
    w_nn: f64,
    w_tt_inv: nalgebra::Matrix2<f64>,
    /// u's offset (the part's velocity) and the laws' targets and regularizations.
    g_s: Vector3<f64>,
    target: Vector3<f64>,
    r_n: f64,
    r_t: f64,
    mu: f64,
    mu_k: f64,
    k: f64,
    lambda: Vector3<f64>,
    /// The contact point, its normal and tangents, the anchor's part point and
    /// the tool's material point, and whether the touch has friction.
    point: Vector3<f64>,
    frame: [Vector3<f64>; 3],
    material: Vector3<f64>,
    bm: nalgebra::Matrix3x6<f64>,
    anchor: Anchor,
    friction: bool,
}

/// The start of the Gauss–Seidel sweeps: the touches' forces solved exactly
/// as one linear system (G A⁻¹ Gᵀ + R) λ = b for a guessed contact state
/// (an active-set step), each pressing touch either sticking (three unknowns)
/// or slipping along its last direction d (λ_t = μ λ_n d: one unknown, as a
/// frictionless touch), touches whose force would pull dropped and sticking
/// ones outside their cone turned to slipping, one at a time. It is only a
/// start: the sweeps that follow solve the complementarity problem from it
/// and stop after a pass or two when the guess was right. Two stiff touches
/// coupled through the peg's rotation (a wedged, jammed or two-point sliding
/// peg) are what projected Gauss–Seidel alone converges on slowly: about 84
/// sweeps a step in the jamming task's two-point sliding, whose run this start
/// made twice as fast.
fn active_set_start(rows: &mut [Row], v_free: &Vector6<f64>) {
    /// At most this many pressing touches (three unknowns each) among at
    /// most four times as many get the exact start, solved on the stack; more
    /// are left to the sweeps alone.
    const ROWS: usize = 4;
    const N: usize = 3 * ROWS;
    #[derive(Clone, Copy, PartialEq)]
    enum Mode {
        Off,
        Stick,
        /// slipping, or frictionless: the force is λ_n times this direction
        Along(Vector3<f64>),
    }
    // a touch apart (negative depth) that did not push at the last step
    // starts off the guess
    let apart = |r: &Row| r.target.x <= 0.0 && r.lambda.x <= 0.0;
    let n = rows.len();
    if n == 0 || n > 4 * ROWS || rows.iter().filter(|r| !apart(r)).count() > ROWS {
        return;
    }
    let mut modes = [Mode::Off; 4 * ROWS];
    for (mode, r) in modes.iter_mut().zip(rows.iter()) {
        let (ln, lt) = (
            r.lambda.x,
            (r.lambda.y * r.lambda.y + r.lambda.z * r.lambda.z).sqrt(),
        );
        *mode = if apart(r) {
            Mode::Off
        } else if !r.friction {
            Mode::Along(Vector3::x())
        } else if ln > 0.0 && lt >= r.mu * ln * (1.0 - 1e-6) && lt > 0.0 {
            Mode::Along(Vector3::new(
                1.0,
                r.mu * r.lambda.y / lt,
                r.mu * r.lambda.z / lt,
            ))
        } else {
            Mode::Stick
        };
    }
    let dims = |m: Mode| match m {
        Mode::Off => 0,
        Mode::Stick => 3,
        Mode::Along(_) => 1,
    };
    for _ in 0..2 * n {
        // the active touches, each one's first unknown, and its columns A⁻¹ Gᵀ
        // times each unknown's direction in the touch's frame
        let mut act = [0usize; ROWS];
        let mut offsets = [0usize; ROWS];
        let mut columns = [nalgebra::Matrix6x3::zeros(); ROWS];
        let (mut count, mut size) = (0, 0);
        for i in (0..n).filter(|&i| modes[i] != Mode::Off) {
            if count == ROWS {
                return;
            }
            act[count] = i;
            offsets[count] = size;
            size += dims(modes[i]);
            columns[count] = match modes[i] {
                Mode::Along(d) => {
                    let mut c = nalgebra::Matrix6x3::zeros();
                    c.set_column(0, &(rows[i].ainv_gt * d));
                    c
                }
                _ => rows[i].ainv_gt,
            };
            count += 1;
        }
        if size == 0 {
            return;
        }
        let mut m = [[0.0f64; N]; N];
        let mut b = [0.0f64; N];
        for a in 0..count {
            let i = act[a];
            let (ri, oi, di) = (&rows[i], offsets[a], dims(modes[i]));
            let gv = ri.g * v_free;
            for p in 0..di {
                b[oi + p] = ri.target[p] + ri.g_s[p] - gv[p];
            }
            for c in 0..count {
                let w = ri.g * columns[c];
                for p in 0..di {
                    for q in 0..dims(modes[act[c]]) {
                        m[oi + p][offsets[c] + q] = w[(p, q)];
                    }
                }
            }
            match modes[i] {
                Mode::Along(d) => m[oi][oi] += ri.r_n * d.x,
                _ => {
                    m[oi][oi] += ri.r_n;
                    m[oi + 1][oi + 1] += ri.r_t;
                    m[oi + 2][oi + 2] += ri.r_t;
                }
            }
        }
        if !solve_in_place(&mut m, &mut b, size) {
            return;
        }
        let x = b;
        let mut lambda = [Vector3::zeros(); 4 * ROWS];
        for a in 0..count {
            let (i, o) = (act[a], offsets[a]);
            lambda[i] = match modes[i] {
                Mode::Along(d) => d * x[o],
                _ => Vector3::new(x[o], x[o + 1], x[o + 2]),
            };
        }
        // one change of guess at a time: a pulling touch dropped (the most
        // negative first), else a sticking touch outside its cone let slip
        let worst = (0..n)
            .filter(|&i| modes[i] != Mode::Off)
            .map(|i| (i, lambda[i].x))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, ln)) = worst
            && ln < 0.0
        {
            modes[i] = Mode::Off;
            continue;
        }
        let outside = (0..n).find(|&i| {
            let l = lambda[i];
            modes[i] == Mode::Stick && (l.y * l.y + l.z * l.z).sqrt() > rows[i].mu * l.x
        });
        if let Some(i) = outside {
            let l = lambda[i];
            let lt = (l.y * l.y + l.z * l.z).sqrt();
            modes[i] = Mode::Along(Vector3::new(
                1.0,
                rows[i].mu * l.y / lt,
                rows[i].mu * l.z / lt,
            ));
            continue;
        }
        for (r, l) in rows.iter_mut().zip(lambda) {
            r.lambda = l;
        }
        return;
    }
}

/// Solve the leading `size` × `size` block of m x = b in place (x in b) by
/// Gaussian elimination with partial pivoting; false if it is singular.
fn solve_in_place<const N: usize>(m: &mut [[f64; N]; N], b: &mut [f64; N], size: usize) -> bool {
    for k in 0..size {
        let pivot = (k..size)
            .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
            .unwrap_or(k);
        if m[pivot][k].abs() < 1e-300 || !m[pivot][k].is_finite() {
            return false;
        }
        m.swap(k, pivot);
        b.swap(k, pivot);
        for i in k + 1..size {
            let f = m[i][k] / m[k][k];
            if f != 0.0 {
                let (top, rest) = m.split_at_mut(i);
                for (x, y) in rest[0][k..size].iter_mut().zip(&top[k][k..size]) {
                    *x -= f * y;
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..size).rev() {
        let tail: f64 = (k + 1..size).map(|j| m[k][j] * b[j]).sum();
        b[k] = (b[k] - tail) / m[k][k];
    }
    true
}

impl Row {
    /// Relax this row's forces against the twist `v` (Gauss–Seidel with the
    /// projections onto λ_n ≥ 0 and the friction cone).
    fn relax(&mut self, v: &Vector6<f64>) {
        let u = self.g * v - self.g_s;
        let res_n = u.x + self.r_n * self.lambda.x - self.target.x;
        let ln = (self.lambda.x - res_n / (self.w_nn + self.r_n)).max(0.0);
        self.lambda.x = ln;
        if !self.friction {
            return;
        }
        let res_t = nalgebra::Vector2::new(
            u.y + self.r_t * self.lambda.y - self.target.y,
            u.z + self.r_t * self.lambda.z - self.target.z,
        );
        let lt = nalgebra::Vector2::new(self.lambda.y, self.lambda.z) - self.w_tt_inv * res_t;
        let cap = self.mu * ln;
        let size = lt.norm();
        let lt = if size > cap { lt * (cap / size) } else { lt };
        self.lambda.y = lt.x;
        self.lambda.z = lt.y;
    }

    /// The load this row's forces put on the tool, and the anchor they leave.
    fn load(&self, h: f64, v: &Vector6<f64>, anchors: &mut Anchors) -> Load {
        let [n, t1, t2] = self.frame;
        let f_t = t1 * self.lambda.y + t2 * self.lambda.z;
        if self.friction && self.lambda.x > 0.0 {
            let slipping = f_t.norm() >= self.mu * self.lambda.x * (1.0 - 1e-9);
            let anchor = if slipping {
                // the part's point where the spring gives the kinetic level,
                // from the tool's material at the step's end
                let end = self.material + self.bm * v * h;
                let f_k = f_t * (self.mu_k / self.mu);
                Anchor {
                    point: end + f_k / self.k,
                    slipping: true,
                    ..self.anchor
                }
            } else {
                Anchor {
                    slipping: false,
                    ..self.anchor
                }
            };
            anchors.record(self.env, self.slot, Some(anchor));
        }
        Load {
            point: self.point,
            force: n * self.lambda.x + f_t,
            torque: Vector3::zeros(),
            normal_force: self.lambda.x,
            anchor: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factored_step_matrix_solves_as_its_inverse_does() {
        // a well-conditioned and a badly scaled SPD matrix (the tool step's
        // mass block next to a stiff wrist's), B Bᵀ + D, and a non-symmetric
        // one (a tilt's term): A⁻¹ b against nalgebra's inverse
        let rhs = Vector6::new(1.0, -2.0, 0.5, 3.0, -1.0, 0.25);
        for (scale, skew) in [(1.0, 0.0), (1e6, 0.0), (1.0, 0.3)] {
            let b = Matrix6::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
            let d = Matrix6::from_diagonal(&Vector6::new(1.0, 2.0, 3.0, scale, scale, 0.5));
            let mut a = b * b.transpose() + d;
            a[(4, 5)] += skew;
            let f = Factor::new(&a, skew == 0.0).expect("invertible");
            assert_eq!(matches!(f, Factor::Cholesky(_)), skew == 0.0);
            let reference = a.try_inverse().expect("invertible") * rhs;
            let x = f.solve(&rhs);
            assert!(
                (x - reference).amax() <= 1e-9 * reference.amax(),
                "{x} vs {reference}"
            );
            assert!((a * x - rhs).amax() < 1e-9 * scale);
        }
        // pseudo-random SPD matrices of the step's scales (mass over h next
        // to a stiff wrist, couplings between the halves)
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..50 {
            let b = Matrix6::from_fn(|_, _| next());
            let d = Matrix6::from_diagonal(&Vector6::from_fn(|i, _| {
                if i < 3 {
                    1e3 * (1.0 + next())
                } else {
                    1e-2 * (1.0 + next())
                }
            }));
            let a = b * b.transpose() * 50.0 + d;
            let f = Factor::new(&a, true).expect("positive definite");
            assert!(matches!(f, Factor::Cholesky(_)));
            let x = f.solve(&rhs);
            let reference = a.try_inverse().expect("invertible") * rhs;
            assert!(
                (x - reference).amax() <= 1e-9 * reference.amax(),
                "{x} vs {reference}"
            );
        }
        let mut indefinite = Matrix6::identity();
        indefinite[(3, 3)] = -1.0;
        assert!(cholesky6(&indefinite).is_none());
        // a matrix said to be symmetric that is not positive definite falls back to LU
        let f = Factor::new(&indefinite, true).expect("invertible");
        assert!(matches!(f, Factor::Lu(_)));
        assert!((indefinite * f.solve(&rhs) - rhs).amax() < 1e-12);
    }
}
