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
use crate::model::spec::{Tool, Wrist};
use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

/// The wrist's stiffness and damping in the flange's axes, with its centre.
#[derive(Clone, Debug)]
struct WristModel {
    k_t: Vector3<f64>,
    k_r: Vector3<f64>,
    c_t: Vector3<f64>,
    c_r: Vector3<f64>,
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
    /// Scratch: how each element is held in the step being solved.
    holds: Vec<Hold>,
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

/// The rotation vector of a unit quaternion, by its series for the small
/// rotations of a wrist's deflection (no atan2), exactly beyond.
fn rotation_vector(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = (q.w, q.coords.xyz());
    let (v, w) = if w < 0.0 { (-v, -w) } else { (v, w) };
    let x2 = v.norm_squared() / (w * w);
    if x2 < 1e-4 {
        // 2 atan(x)/x · v/w with x = |v|/w
        v * (2.0 / w * (1.0 - x2 / 3.0 + x2 * x2 / 5.0))
    } else {
        q.scaled_axis()
    }
}

fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    r.cross_matrix()
}

/// [I, −[r]×]: the velocity of a point at r from the centre of mass for a twist (v, ω).
fn point_map(r: &Vector3<f64>) -> nalgebra::Matrix3x6<f64> {
    let mut b = nalgebra::Matrix3x6::zeros();
    b.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
    b.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(r)));
    b
}

/// How one element's contact is held in this step's linearization.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Hold {
    /// Not pushing.
    Free,
    /// Pushing and sticking (or a tie, twist or tilt).
    Stick,
    /// Pushing and slipping along the unit direction (the friction force's).
    Slip(Vector3<f64>),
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
            holds: Vec::new(),
            wrist: WristModel {
                k_t: Vector3::new(kt, kt, ka),
                k_r: Vector3::new(kr, kr, kz),
                c_t: Vector3::new(crit(kt, m), crit(kt, m), crit(ka, m)),
                c_r: Vector3::new(crit(kr, rock), crit(kr, rock), crit(kz, inertia.z)),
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

    /// The compliance centre on the tool and on the flange (nominal), world.
    fn centers(&self, f: &Flange) -> (Vector3<f64>, Vector3<f64>) {
        let on_tool = self.c + self.axis() * (self.wrist.center - self.com);
        let on_flange = f.p + (f.q * Vector3::z()) * self.wrist.center;
        (on_tool, on_flange)
    }

    /// The wrist's stiffness and damping as world 6×6 blocks (flange axes).
    fn wrist_matrices(&self, f: &Flange) -> (Matrix6<f64>, Matrix6<f64>) {
        let r = f.q.to_rotation_matrix().into_inner();
        let w = &self.wrist;
        let block = |t: &Vector3<f64>, rot: &Vector3<f64>| {
            let mut m = Matrix6::zeros();
            m.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(r * Matrix3::from_diagonal(t) * r.transpose()));
            m.fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(r * Matrix3::from_diagonal(rot) * r.transpose()));
            m
        };
        (block(&w.k_t, &w.k_r), block(&w.c_t, &w.c_r))
    }

    /// The wrench the wrist puts on the tool now (computed in the flange's
    /// axes, where the wrist's stiffness is diagonal).
    pub(crate) fn wrist_wrench(&self, f: &Flange) -> WristWrench {
        let (ct, cf) = self.centers(f);
        let w = &self.wrist;
        let theta = rotation_vector(&(self.q * f.q.inverse()));
        let v_ct = self.v + self.w.cross(&(ct - self.c));
        let v_cf = f.v + f.w.cross(&(cf - f.p));
        let local = |x: Vector3<f64>| f.q.inverse_transform_vector(&x);
        let force = -w.k_t.component_mul(&local(ct - cf)) - w.c_t.component_mul(&local(v_ct - v_cf));
        let torque = -w.k_r.component_mul(&local(theta)) - w.c_r.component_mul(&local(self.w - f.w));
        WristWrench {
            force: f.q.transform_vector(&force),
            torque: f.q.transform_vector(&torque),
        }
    }

    /// The wrist's reaction on the flange as a force at the flange's tip and a
    /// torque about it (what the plant feels).
    pub(crate) fn on_flange(&self, f: &Flange) -> (Vector3<f64>, Vector3<f64>) {
        let w = self.wrist_wrench(f);
        let cf = f.p + (f.q * Vector3::z()) * self.wrist.center;
        (-w.force, -w.torque + (cf - f.p).cross(&(-w.force)))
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

    /// One backward-Euler step of h to the flange's pose `f` at the step's end
    /// (its twist there), under the parts' elements at the start (`elements`,
    /// with their environments) and gravity. Returns each element's load over
    /// the step, in the order given, and records the friction anchors.
    pub(crate) fn step(
        &mut self,
        h: f64,
        f0: &Flange,
        f: &Flange,
        elements: &[(usize, Placed)],
        anchors: &mut Anchors,
        gravity: &Vector3<f64>,
        loads: &mut Vec<Load>,
    ) {
        let rot = self.q.to_rotation_matrix().into_inner();
        let inertia_w = rot * Matrix3::from_diagonal(&self.inertia) * rot.transpose();
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia_w);
        let v = Vector6::new(self.v.x, self.v.y, self.v.z, self.w.x, self.w.y, self.w.z);
        // the wrist: spring from the start, the flange's motion over the step, damping against its end twist
        let (ct, cf0) = self.centers(f0);
        let (_, cf) = self.centers(f);
        let (kw, dw) = self.wrist_matrices(f);
        let theta0 = rotation_vector(&(self.q * f0.q.inverse()));
        let dtheta_f = rotation_vector(&(f.q * f0.q.inverse()));
        let e0 = {
            let dp = (ct - cf0) - (cf - cf0);
            let dt = theta0 - dtheta_f;
            Vector6::new(dp.x, dp.y, dp.z, dt.x, dt.y, dt.z)
        };
        let v_cf = f.v + f.w.cross(&(cf - f.p));
        let vf = Vector6::new(v_cf.x, v_cf.y, v_cf.z, f.w.x, f.w.y, f.w.z);
        let bc = {
            let mut b = Matrix6::identity();
            b.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&(ct - self.c))));
            b
        };
        let mut a0 = m / h + bc.transpose() * (kw * h + dw) * bc;
        let mut rhs0 = m * v / h + bc.transpose() * (-(kw * e0) + dw * vf);
        { let mut top = rhs0.fixed_rows_mut::<3>(0); top += gravity * self.mass; }
        let gyro = -self.w.cross(&(inertia_w * self.w));
        let (fx, tx) = self.external;
        let tip_arm = -(self.q * Vector3::z()) * self.com;
        {
            let mut top = rhs0.fixed_rows_mut::<3>(0);
            top += fx;
        }
        let gyro = gyro + tx + tip_arm.cross(&fx);
        { let mut bottom = rhs0.fixed_rows_mut::<3>(3); bottom += gyro; }
        // elements that are always held (ties, twists, tilts) go in once
        let tip = self.tip();
        for (_, pl) in elements {
            if !matches!(pl.element, Element::Touch { .. }) {
                self.hold(&pl.element, None, &tip, h, Hold::Stick, &mut a0, &mut rhs0);
            }
        }
        // the active set of the touches: start from the trial at the current twist
        let mut holds = std::mem::take(&mut self.holds);
        holds.clear();
        holds.extend(elements.iter().map(|(env, pl)| match &pl.element {
            Element::Touch { touch, law } => {
                let lin = self.touch_forces(touch, law, anchors.get(*env, touch.slot), h, &v);
                lin.hold(law, anchors.get(*env, touch.slot))
            }
            _ => Hold::Stick,
        }));
        let mut v_next = v;
        for _ in 0..8 {
            let (mut a, mut rhs) = (a0, rhs0);
            for ((env, pl), hold) in elements.iter().zip(&holds) {
                if let Element::Touch { touch, .. } = &pl.element
                    && *hold != Hold::Free
                {
                    let anchor = anchors.get(*env, touch.slot);
                    self.hold(&pl.element, anchor, &tip, h, *hold, &mut a, &mut rhs);
                }
            }
            v_next = solve6(a, &rhs).unwrap_or(v);
            let mut changed = false;
            for ((env, pl), hold) in elements.iter().zip(holds.iter_mut()) {
                if let Element::Touch { touch, law } = &pl.element {
                    let anchor = anchors.get(*env, touch.slot);
                    let next = self
                        .touch_forces(touch, law, anchor, h, &v_next)
                        .hold(law, anchor);
                    // a slip keeps its direction within the iteration unless it stops
                    let next = match (*hold, next) {
                        (Hold::Slip(d), Hold::Slip(_)) => Hold::Slip(d),
                        _ => next,
                    };
                    if next != *hold {
                        *hold = next;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        // the loads over the step, and the anchors they leave
        loads.clear();
        for ((env, pl), hold) in elements.iter().zip(&holds) {
            loads.push(self.load_of(&pl.element, *env, *hold, h, &v_next, &tip, anchors));
        }
        self.holds = holds;
        self.v = v_next.fixed_rows::<3>(0).into();
        self.w = v_next.fixed_rows::<3>(3).into();
        self.c += self.v * h;
        if self.w != Vector3::zeros() {
            self.q = UnitQuaternion::from_scaled_axis(self.w * h) * self.q;
        }
    }

    /// A touch's normal force and trial sticking force over the step for the
    /// twist `v` (linearized at the start).
    fn touch_forces(
        &self,
        touch: &super::contact::Touch,
        law: &super::contact::Law,
        anchor: Option<Anchor>,
        h: f64,
        v: &Vector6<f64>,
    ) -> TouchForces {
        let r = touch.point - self.c;
        let n = touch.normal;
        let vp = point_map(&r) * v - touch.surface_velocity;
        let vn = vp.dot(&n);
        let kh = h * law.k + law.c;
        let f_n = law.k * touch.depth - kh * vn;
        let a = anchor.map_or(touch.point, |a| a.point);
        let d = touch.point - a;
        let d_t = d - n * d.dot(&n);
        let v_t = vp - n * vn;
        // the spring at the step's end decides sticking; the damping adds to it
        let elastic = -(d_t + v_t * h) * law.k;
        let stick = elastic - v_t * law.c_t;
        TouchForces {
            f_n,
            elastic,
            stick,
        }
    }

    /// Add an element's linearized force to the step's system (a touch's
    /// friction spring from its anchor).
    #[allow(clippy::too_many_arguments)]
    fn hold(
        &self,
        e: &Element,
        anchor: Option<Anchor>,
        tip: &Body,
        h: f64,
        hold: Hold,
        a: &mut Matrix6<f64>,
        rhs: &mut Vector6<f64>,
    ) {
        match e {
            Element::Touch { touch, law } => {
                let r = touch.point - self.c;
                let n = touch.normal;
                let kh = h * law.k + law.c;
                let j = Vector6::new(n.x, n.y, n.z, 0.0, 0.0, 0.0);
                let rn = r.cross(&n);
                let j = Vector6::new(j.x, j.y, j.z, rn.x, rn.y, rn.z);
                let f0 = law.k * touch.depth + kh * n.dot(&touch.surface_velocity);
                *a += j * j.transpose() * kh;
                *rhs += j * f0;
                let b = point_map(&r);
                let p = Matrix3::identity() - n * n.transpose();
                match hold {
                    Hold::Stick if law.mu_s > 0.0 => {
                        let at = anchor.map_or(touch.point, |x| x.point);
                        let kh_t = h * law.k + law.c_t;
                        *a += b.transpose() * p * b * kh_t;
                        let s = p * (touch.surface_velocity * kh_t - (touch.point - at) * law.k);
                        *rhs += b.transpose() * s;
                    }
                    Hold::Slip(dir) => {
                        let t = b.transpose() * dir * law.mu_k;
                        // f_t = −μ_k dir (f0 − kh J V)
                        *a -= t * j.transpose() * kh;
                        *rhs -= t * f0;
                    }
                    _ => {}
                }
            }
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
                { let mut bottom = rhs.fixed_rows_mut::<3>(3); bottom += t; }
            }
        }
    }

    /// An element's load at the step's solution `v`, and the anchor it leaves.
    #[allow(clippy::too_many_arguments)]
    fn load_of(
        &self,
        e: &Element,
        env: usize,
        hold: Hold,
        h: f64,
        v: &Vector6<f64>,
        tip: &Body,
        anchors: &mut Anchors,
    ) -> Load {
        let zero = Load {
            point: tip.p,
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
            normal_force: 0.0,
            anchor: None,
        };
        match e {
            Element::Touch { touch, law } => {
                if hold == Hold::Free {
                    return Load {
                        point: touch.point,
                        ..zero
                    };
                }
                let anchor = anchors.get(env, touch.slot);
                let tf = self.touch_forces(touch, law, anchor, h, v);
                let f_n = tf.f_n.max(0.0);
                let r = touch.point - self.c;
                let end = touch.point + point_map(&r) * v * h;
                let (f_t, next) = match hold {
                    Hold::Slip(dir) => {
                        let f_t = -dir * (law.mu_k * f_n);
                        (
                            f_t,
                            Anchor {
                                point: end + f_t / law.k,
                                slipping: true,
                            },
                        )
                    }
                    _ if law.mu_s > 0.0 => (
                        tf.stick,
                        anchor.map_or(
                            Anchor {
                                point: touch.point,
                                slipping: false,
                            },
                            |a| Anchor {
                                slipping: false,
                                ..a
                            },
                        ),
                    ),
                    _ => (Vector3::zeros(), Anchor {
                        point: touch.point,
                        slipping: false,
                    }),
                };
                anchors.record(env, touch.slot, (law.mu_s > 0.0).then_some(next));
                Load {
                    point: touch.point,
                    force: touch.normal * f_n + f_t,
                    torque: Vector3::zeros(),
                    normal_force: f_n,
                    anchor: Some(next),
                }
            }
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

/// A touch's linearized forces for one twist.
struct TouchForces {
    f_n: f64,
    /// The presliding spring's force at the step's end, and with its damping.
    elastic: Vector3<f64>,
    stick: Vector3<f64>,
}

impl TouchForces {
    /// Whether the touch pushes, and sticks or slips (the static cone while
    /// sticking, the kinetic one while slipping).
    fn hold(&self, law: &super::contact::Law, anchor: Option<Anchor>) -> Hold {
        if self.f_n <= 0.0 {
            return Hold::Free;
        }
        if law.mu_s <= 0.0 {
            return Hold::Stick;
        }
        let slipping = anchor.is_some_and(|a| a.slipping);
        let cap = if slipping { law.mu_k } else { law.mu_s } * self.f_n;
        let s = self.elastic.norm();
        if s <= cap {
            Hold::Stick
        } else {
            Hold::Slip(-self.elastic / s)
        }
    }
}

/// Solve A x = b for the step's 6×6 system: by Cholesky when A is symmetric
/// (no slipping contact, no tilt: then it is positive definite), else LU.
fn solve6(a: Matrix6<f64>, b: &Vector6<f64>) -> Option<Vector6<f64>> {
    // symmetric up to the round-off of its products (Cholesky reads the lower triangle)
    let symmetric = (0..6).all(|i| {
        (0..i).all(|j| (a[(i, j)] - a[(j, i)]).abs() <= 1e-12 * (a[(i, j)].abs() + a[(j, i)].abs()))
    });
    if symmetric && let Some(c) = a.cholesky() {
        return Some(c.solve(b));
    }
    a.lu().solve(b)
}
