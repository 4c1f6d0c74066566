//! The controllers of one phase, in the compliance frame, from the compiled
//! artifact. Inputs each control tick: the twist t (tool tip, compliance frame)
//! and the measured contact wrench w (the environment on the tool). Output:
//! the actuator wrench F, compliance frame, held over the tick (zero-order
//! hold; no computation delay, as TF0503 assumes).
//!
//! * Hybrid control (Fig. 7-7): task coordinates ν = R_task t. On the motion
//!   coordinates (σ = 1), u = ν̇_d + K_D ė + K_P e with e = X_d − X, X = ∫ν the
//!   displacement since the phase began; the acceleration R_task⁻¹ (σ∘u) is
//!   turned into a force by the estimated inertia, F = Ĥ a. On each commanded
//!   force row a·w = F_d, the force law (7-19) with the derivative estimate
//!   (7-17), Ḟ_E ≈ −k̂ ẋ: c = −F_E + (m̂/k̂)(α_D·(−k̂ ẋ) + α_P F̃), F̃ = F_E − F_d,
//!   applied along the row's column of the inverse wrench rows.
//! * Sliding force control ((7-37)–(7-41)): s = F̃' + 2λF̃ + λ²∫F̃ with F̃' ≈ −k̂ẋ − Ḟ_d,
//!   c = −F_E + (m̂/k̂)(−F̈_d + 2λF̃' + λ²F̃ + k·sat(s/Φ)), with
//!   k = (k̂/m̂)[(β−1)(|F̂| + 2λm̂|ẋ|) + β(D + η)] (see `crate::bias` for β and the
//!   (β−1) on the velocity term), and the boundary layer from the balance
//!   condition Φ = k/λ (widened to λ·`boundary_layer`/2 when that is larger). The sign makes ṡ = −(k_E m̂/(m k̂))·k·sat + …,
//!   attracted to s = 0 for any positive stiffness and mass ratio.
//! * Impedance control (7-5) on a Cartesian plant (J = I): F = −(K_P + K_A) x̃ −
//!   K_D x̃', x̃ = x − x_d with x_d moving with the commanded motion, and the
//!   commanded forces fed forward (−F_d), so that the equilibrium against a
//!   stiff environment is (7-12).
//!
//! Rows on torques only (the screw's `tx = 0`) have no declared rotational
//! contact stiffness; they use the stiff limit of (7-19): c = −τ_d − Î α_D ω.

use crate::model::artifact::{
    CompiledPhase, ControllerKind, M6, Mode, Origin, Path, Segment, Setpoint,
};
use nalgebra::{Matrix6, Vector2, Vector6};

/// How one motion coordinate's setpoint evolves.
#[derive(Clone, Debug)]
enum MotionRef {
    /// Constant or ramped velocity [m/s or rad/s]: v(t) = from + (to − from)·min(t/T, 1).
    Velocity { from: f64, to: f64, duration: f64 },
    /// Component `component` of path `path`.
    Path { path: usize, component: usize },
}

#[derive(Clone, Debug)]
enum ForceRef {
    Constant(f64),
    Ramp { from: f64, to: f64, duration: f64 },
}

impl ForceRef {
    /// (F_d, Ḟ_d) at phase time t.
    fn at(&self, t: f64) -> (f64, f64) {
        match *self {
            ForceRef::Constant(v) => (v, 0.0),
            ForceRef::Ramp { from, to, duration } => {
                if t < duration && duration > 0.0 {
                    (from + (to - from) * t / duration, (to - from) / duration)
                } else {
                    (to, 0.0)
                }
            }
        }
    }
}

#[derive(Clone, Debug)]
struct ForceRow {
    coef: [f64; 6],
    /// Column of the inverse wrench rows: the wrench a unit of this row is.
    column: Vector6<f64>,
    /// Unit direction on the twist (force part).
    direction: Vector6<f64>,
    target: ForceRef,
    /// A range: the bias QP picks the value (and may re-pick it online).
    ranged: bool,
    /// A row on torques only.
    torque: bool,
    integral: f64,
}

/// Estimates the controller uses.
#[derive(Clone, Debug)]
pub struct Model {
    /// Estimated mass m̂ [kg] and inertia Î (compliance-frame diagonal) [kg·m²].
    pub mass: f64,
    pub inertia: [f64; 3],
    /// Estimated contact stiffness k̂_E [N/m].
    pub k_hat: f64,
    /// Gain margin β of (7-39), and β_m = α_m of the mass alone (section 7.4.2).
    pub beta: f64,
    pub beta_m: f64,
    /// Largest relative error of k̂_E the bound allows, |k − k̂|/k̂.
    pub delta_k: f64,
    /// Estimated inertia at the tip for forces (compliance frame), when it is
    /// not m̂·I: the arm's (J Ĥ⁻¹ Jᵀ)⁻¹. The force law scales by dᵀΛ̂d along a row.
    pub tip_inertia: Option<nalgebra::Matrix3<f64>>,
}

pub struct PhaseController {
    kind: ControllerKind,
    sigma: [u8; 6],
    r_task: Matrix6<f64>,
    r_task_inv: Matrix6<f64>,
    /// The task coordinates are the frame's axes (R = I, the common case): the
    /// transforms are then skipped (exactly: I·v = v).
    r_identity: bool,
    refs: Vec<Option<MotionRef>>,
    paths: Vec<Path>,
    kp: [f64; 6],
    kd: [f64; 6],
    alpha_p: f64,
    alpha_d: f64,
    lambda: f64,
    boundary_layer: f64,
    disturbance: f64,
    impedance: Option<(Matrix6<f64>, Matrix6<f64>)>,
    /// k_P, k_D of (7-45) for dynamic impedance, when declared.
    impedance_gains: Option<(Matrix6<f64>, Matrix6<f64>)>,
    /// λ = 2π·`bandwidth` [rad/s].
    lambda_motion: f64,
    forces: Vec<ForceRow>,
    /// The bias QP re-solved online every `n` ticks (`gains { bias_every n }`).
    online: Option<(crate::bias::OnlineBias, u32)>,
    ticks: u64,
    /// ∫ν since the phase began (task coordinates).
    x: Vector6<f64>,
    last_nu: Option<Vector6<f64>>,
}

/// The desired wrench and twist of the last command, for the trace.
#[derive(Clone, Copy, Debug, Default)]
pub struct Command {
    /// Actuator wrench for a Cartesian plant: Ĥ·accel + force.
    pub wrench: Vector6<f64>,
    /// The motion part as an acceleration of the tool (compliance frame), and the
    /// force part as a wrench: an articulated plant maps them through (7-34) and Jᵀ.
    pub accel: Vector6<f64>,
    pub force: Vector6<f64>,
    pub setpoint_wrench: Vector6<f64>,
    pub desired_twist: Vector6<f64>,
    pub error: Vector6<f64>,
}

fn m6(a: &M6) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| a[i][j])
}

impl PhaseController {
    pub fn new(p: &CompiledPhase) -> Result<PhaseController, String> {
        let r_task = Matrix6::from_fn(|i, j| p.slots[i].row.coef[j]);
        let r_task_inv = r_task
            .try_inverse()
            .ok_or_else(|| format!("phase `{}`: singular task coordinates", p.name))?;
        let refs = p
            .slots
            .iter()
            .map(|s| match (s.mode, &s.row.setpoint) {
                (Mode::Force, _) => Ok(None),
                (Mode::Motion, Setpoint::Constant { value }) => Ok(Some(MotionRef::Velocity {
                    from: *value,
                    to: *value,
                    duration: 0.0,
                })),
                (Mode::Motion, Setpoint::Ramp { from, to, duration }) => {
                    Ok(Some(MotionRef::Velocity {
                        from: *from,
                        to: *to,
                        duration: *duration,
                    }))
                }
                (Mode::Motion, Setpoint::Path { path, component }) => Ok(Some(MotionRef::Path {
                    path: *path,
                    component: *component,
                })),
                (Mode::Motion, other) => Err(format!(
                    "phase `{}`: a motion coordinate with setpoint {other:?}",
                    p.name
                )),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let b_inv = m6(&p.wrench_rows_inv);
        let mut forces = Vec::new();
        let mut var = 0;
        for (i, row) in p.wrench_rows.iter().enumerate() {
            if row.origin != Origin::Artificial {
                continue;
            }
            let chosen = p.bias.coordinates.get(var).map(|c| c.value);
            var += 1;
            let target = match row.setpoint {
                Setpoint::Ramp { from, to, duration } => ForceRef::Ramp { from, to, duration },
                Setpoint::Constant { value } => ForceRef::Constant(value),
                ref s => ForceRef::Constant(chosen.unwrap_or_else(|| s.nominal())),
            };
            let fpart = row.coef[..3].iter().map(|x| x * x).sum::<f64>().sqrt();
            let tpart = row.coef[3..].iter().map(|x| x * x).sum::<f64>().sqrt();
            let torque = fpart < 1e-12;
            let direction = Vector6::from_fn(|k, _| match (torque, k < 3) {
                (false, true) => row.coef[k] / fpart,
                (true, false) => row.coef[k] / tpart,
                _ => 0.0,
            });
            forces.push(ForceRow {
                coef: row.coef,
                column: b_inv.column(i).into(),
                direction,
                target,
                ranged: matches!(row.setpoint, Setpoint::Range { .. }),
                torque,
                integral: 0.0,
            });
        }
        let g = &p.gains;
        let impedance = g
            .impedance
            .as_ref()
            .filter(|_| p.controller == ControllerKind::Impedance)
            .map(|imp| {
                let ka = imp.K_A.as_ref().map_or(Matrix6::zeros(), m6);
                (m6(&imp.K_P) + ka, m6(&imp.K_D))
            });
        Ok(PhaseController {
            kind: p.controller,
            sigma: p.sigma,
            r_identity: r_task == Matrix6::identity(),
            r_task,
            r_task_inv,
            refs,
            paths: p.paths.clone(),
            kp: std::array::from_fn(|i| g.K_P[i][i]),
            kd: std::array::from_fn(|i| g.K_D[i][i]),
            alpha_p: g.alpha_P,
            alpha_d: g.alpha_D,
            lambda: 2.0 * std::f64::consts::PI * g.params.force_bandwidth_hz,
            boundary_layer: g.params.boundary_layer.unwrap_or(1.0),
            disturbance: g.params.disturbance + g.params.eta,
            impedance,
            impedance_gains: g.impedance.as_ref().map(|imp| (m6(&imp.K_P), m6(&imp.K_D))),
            lambda_motion: 2.0 * std::f64::consts::PI * g.params.bandwidth_hz,
            forces,
            online: match (&p.bias.problem, p.bias.resolve_every) {
                (Some(problem), Some(n)) => Some((crate::bias::OnlineBias::new(problem)?, n)),
                _ => None,
            },
            ticks: 0,
            x: Vector6::zeros(),
            last_nu: None,
        })
    }

    /// Desired (displacement, velocity, acceleration) of motion coordinate i at phase time t.
    fn motion_ref(&self, i: usize, t: f64) -> (f64, f64, f64) {
        match &self.refs[i] {
            None => (0.0, 0.0, 0.0),
            Some(MotionRef::Velocity { from, to, duration }) => {
                if *duration > 0.0 && t < *duration {
                    let a = (to - from) / duration;
                    (from * t + 0.5 * a * t * t, from + a * t, a)
                } else if *duration > 0.0 {
                    let d = 0.5 * (from + to) * duration;
                    (d + to * (t - duration), *to, 0.0)
                } else {
                    (to * t, *to, 0.0)
                }
            }
            Some(MotionRef::Path { path, component }) => {
                let Some(p) = self.paths.get(*path) else {
                    return (0.0, 0.0, 0.0);
                };
                let (pos, vel) = path_point(p, (p.speed * t).min(p.length));
                let start = path_point(p, 0.0).0;
                let moving = p.speed * t < p.length;
                (
                    pos[*component] - start[*component],
                    if moving {
                        vel[*component] * p.speed
                    } else {
                        0.0
                    },
                    0.0,
                )
            }
        }
    }

    /// Frame twist or wrench coordinates → task coordinates.
    #[inline]
    fn to_task(&self, v: &Vector6<f64>) -> Vector6<f64> {
        if self.r_identity { *v } else { self.r_task * v }
    }

    /// Task coordinates → frame coordinates.
    #[inline]
    fn to_frame(&self, v: &Vector6<f64>) -> Vector6<f64> {
        if self.r_identity {
            *v
        } else {
            self.r_task_inv * v
        }
    }

    /// One control tick at phase time t (the period is `dt`).
    pub fn command(
        &mut self,
        t: f64,
        dt: f64,
        twist: &Vector6<f64>,
        wrench: &Vector6<f64>,
        model: &Model,
    ) -> Command {
        let nu = self.to_task(twist);
        // trapezoidal ∫ν over the last tick
        if let Some(last) = self.last_nu {
            self.x += (nu + last) * (0.5 * dt);
        }
        self.last_nu = Some(nu);
        let h = Vector6::new(
            model.mass,
            model.mass,
            model.mass,
            model.inertia[0],
            model.inertia[1],
            model.inertia[2],
        );
        let mut cmd = Command::default();
        let mut nu_d = Vector6::zeros();
        let mut x_d = Vector6::zeros();
        let mut u = Vector6::zeros();
        for i in 0..6 {
            let (xd, vd, ad) = self.motion_ref(i, t);
            x_d[i] = xd;
            nu_d[i] = vd;
            if self.sigma[i] == 1 {
                let e = xd - self.x[i];
                let de = vd - nu[i];
                cmd.error[i] = e;
                u[i] = ad + self.kd[i] * de + self.kp[i] * e;
            }
        }
        cmd.desired_twist = self.to_frame(&nu_d);
        // online bias: re-solve with the commanded twist; ranged rows take the new values.
        // The measured speed would close a loop (a higher bias moves the tool, which raises
        // the bias) that rang in our runs; the commanded twist carries the speed the plan
        // asks for (a ramp, the screw's wz) and is what the bound's |ẋ| stands for.
        let due = self
            .online
            .as_ref()
            .is_some_and(|(_, n)| self.ticks.is_multiple_of(u64::from(*n)));
        let commanded = due.then(|| {
            self.r_task_inv
                * Vector6::from_fn(|i, _| {
                    if self.sigma[i] == 1 {
                        self.motion_ref(i, t).1
                    } else {
                        0.0
                    }
                })
        });
        if let (Some((online, _)), Some(commanded)) = (&mut self.online, commanded) {
            {
                let tw: [f64; 6] = std::array::from_fn(|i| commanded[i]);
                if let Some(values) = online.update_values(&tw) {
                    for (row, y) in self.forces.iter_mut().zip(values) {
                        if row.ranged {
                            row.target = ForceRef::Constant(y);
                        }
                    }
                }
            }
        }
        self.ticks += 1;
        if self.kind == ControllerKind::DynamicImpedance {
            let acc_d = self.r_task_inv
                * Vector6::from_fn(|i, _| {
                    if self.sigma[i] == 1 {
                        self.motion_ref(i, t).2
                    } else {
                        0.0
                    }
                });
            let refs = (x_d, acc_d);
            return self.dynamic_impedance(t, twist, wrench, model, &refs, cmd, &h);
        }
        let mut f = match (&self.kind, &self.impedance) {
            (ControllerKind::Impedance, Some((kp, kd))) => {
                // x̃ = x − x_d in the compliance frame; τ = −Jᵀ(K_P x̃ + K_D x̃') (7-5)
                let x_err = self.to_frame(&(self.x - x_d));
                let v_err = twist - cmd.desired_twist;
                -(kp * x_err) - kd * v_err
            }
            _ => {
                cmd.accel = self.to_frame(&u);
                Vector6::zeros()
            }
        };
        for row in &mut self.forces {
            let (fd, dfd) = row.target.at(t);
            let measured: f64 = (0..6).map(|k| row.coef[k] * wrench[k]).sum();
            let xdot = row.direction.dot(twist);
            let err = measured - fd;
            cmd.setpoint_wrench += row.column * fd;
            let d3 = nalgebra::Vector3::new(row.direction[0], row.direction[1], row.direction[2]);
            let m_hat = model.tip_inertia.map_or(model.mass, |l| d3.dot(&(l * d3)));
            let c = match self.kind {
                ControllerKind::Impedance | ControllerKind::DynamicImpedance => -fd,
                // torques: no rotational contact stiffness is declared, so the law is (7-19)
                // in its stiff limit k̂ → ∞ without the −F_E cancellation: feed the desired
                // torque forward and damp, c = −τ_d − Î α_D ω (passive against any stiffness)
                _ if row.torque => {
                    let d = nalgebra::Vector3::new(
                        row.direction[3],
                        row.direction[4],
                        row.direction[5],
                    );
                    let i_dir = model.inertia[0] * d.x * d.x
                        + model.inertia[1] * d.y * d.y
                        + model.inertia[2] * d.z * d.z;
                    -fd - i_dir * self.alpha_d * xdot
                }
                ControllerKind::Hybrid => {
                    // (7-19) with (7-17)
                    -measured
                        + (m_hat / model.k_hat)
                            * (self.alpha_d * (-model.k_hat * xdot) + self.alpha_p * err)
                }
                ControllerKind::Sliding => {
                    let lam = self.lambda;
                    row.integral += err * dt;
                    let derr = -model.k_hat * xdot - dfd;
                    let s = derr + 2.0 * lam * err + lam * lam * row.integral;
                    let psi = 2.0 * lam * derr + lam * lam * err;
                    let f_hat = -measured + (m_hat / model.k_hat) * psi;
                    let beta = model.beta;
                    let k = (model.k_hat / m_hat)
                        * ((beta - 1.0) * (f_hat.abs() + 2.0 * lam * m_hat * xdot.abs())
                            + beta * self.disturbance);
                    // the balance condition Φ = k/λ (the layer's linear gain k/Φ is the
                    // available bandwidth λ, (6-39)–(6-42)); `boundary_layer` [N], the force
                    // precision 2Φ/λ of (7-42), can only widen it
                    let phi = (0.5 * lam * self.boundary_layer).max(k / lam).max(1e-9);
                    let sat = (s / phi).clamp(-1.0, 1.0);
                    f_hat + (m_hat / model.k_hat) * k * sat
                }
            };
            f += row.column * c;
        }
        cmd.force = f;
        cmd.wrench = cmd.accel.component_mul(&h) + f;
        cmd
    }
}

impl PhaseController {
    /// Dynamic impedance sliding control, (7-44)–(7-47), per axis i of the compliance
    /// frame (axis-aligned task coordinates).
    ///
    /// Sign: (7-45) as printed, k_D x̃' + k_P x̃ = −F_E, rests at x = (k_P x_d − k_E x_E)/(k_P − k_E)
    /// with (7-14), not at (7-12), and its zero dynamics are unstable for k_E > k_P; with F_E
    /// the environment's force on the tool (our convention, (7-13)) the target that rests at
    /// (7-12) is k_D x̃' + k_P x̃ = F_E − F_d (the commanded force F_d shifting it). So
    /// s = x̃' + (k_P/k_D)x̃ − (F_E − F_d)/k_D (7-46), and (7-47) becomes
    ///   F = −F_E + m̂[ẍ_d − (k_P/k_D)x̃' + Ḟ_E/k_D − k·sat(s/Φ) − λs],
    /// with Ḟ_E ≈ −k̂ẋ (7-17) on translations in contact (out of contact (7-46) is a pure
    /// trajectory surface, as section 7.4.2 remarks), k from the balance conditions,
    /// k = β[(D + η)/m̂ + δ_k k̂|ẋ|/k_D] + (β − 1)|û| (β = α_m, δ_k the stiffness estimate's
    /// largest relative error; see `crate::bias`), Φ = k/λ, λ = 2π·`bandwidth`, and the
    /// linear λs so that s → 0 at the available bandwidth even when k = 0. k_P, k_D are the
    /// impedance gains, or m̂ K_P and m̂ K_D of the trajectory loop without a `stiffness`.
    #[allow(clippy::too_many_arguments)]
    fn dynamic_impedance(
        &mut self,
        t: f64,
        twist: &Vector6<f64>,
        wrench: &Vector6<f64>,
        model: &Model,
        (x_d, acc_d): &(Vector6<f64>, Vector6<f64>),
        mut cmd: Command,
        h: &Vector6<f64>,
    ) -> Command {
        let mut f_d = Vector6::zeros();
        for row in &self.forces {
            f_d += row.column * row.target.at(t).0;
        }
        cmd.setpoint_wrench = f_d;
        let x_err = self.to_frame(&(self.x - x_d));
        let v_err = twist - cmd.desired_twist;
        let lam = self.lambda_motion;
        let mut f = Vector6::zeros();
        for i in 0..6 {
            let (kp, kd) = match &self.impedance_gains {
                Some((kp, kd)) => (kp[(i, i)], kd[(i, i)]),
                None => (self.kp[i] * h[i], self.kd[i] * h[i]),
            };
            if kd <= 0.0 {
                continue;
            }
            let touching = (wrench[i].abs() / 0.5).min(1.0);
            let fe_dot = if i < 3 {
                -touching * model.k_hat * twist[i]
            } else {
                0.0
            };
            let s = v_err[i] + (kp / kd) * x_err[i] - (wrench[i] - f_d[i]) / kd;
            let u_hat = acc_d[i] - (kp / kd) * v_err[i] + fe_dot / kd;
            let beta = model.beta_m;
            let dk = if i < 3 {
                touching * model.delta_k * model.k_hat * twist[i].abs() / kd
            } else {
                0.0
            };
            let k = beta * (self.disturbance / h[i] + dk) + (beta - 1.0) * u_hat.abs();
            let phi = (k / lam).max(1e-9);
            let sat = (s / phi).clamp(-1.0, 1.0);
            f[i] = -wrench[i] + h[i] * (u_hat - k * sat - lam * s);
        }
        cmd.force = f;
        cmd.wrench = f;
        cmd
    }
}

/// Point and unit tangent of a path at arc length s (clamped to the path).
pub fn path_point(p: &Path, s: f64) -> (Vector2<f64>, Vector2<f64>) {
    let mut left = s.max(0.0);
    let mut last = (Vector2::zeros(), Vector2::new(1.0, 0.0));
    for seg in &p.segments {
        let len = seg.length();
        let u = if len > 0.0 {
            (left / len).min(1.0)
        } else {
            1.0
        };
        last = match *seg {
            Segment::Line { from, to } => {
                let (a, b) = (Vector2::from(from), Vector2::from(to));
                let d = b - a;
                let n = d.norm();
                (
                    a + d * u,
                    if n > 0.0 {
                        d / n
                    } else {
                        Vector2::new(1.0, 0.0)
                    },
                )
            }
            Segment::Arc {
                center,
                radius,
                from_angle,
                to_angle,
            } => {
                let th = from_angle + (to_angle - from_angle) * u;
                let dir = (to_angle - from_angle).signum();
                (
                    Vector2::from(center) + Vector2::new(th.cos(), th.sin()) * radius,
                    Vector2::new(-th.sin(), th.cos()) * dir,
                )
            }
        };
        if left <= len {
            return last;
        }
        left -= len;
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_of_a_line_and_an_arc_is_walked_by_arc_length() {
        let p = Path {
            axes: [0, 1],
            segments: vec![
                Segment::Line {
                    from: [0.0, 0.0],
                    to: [0.04, 0.0],
                },
                Segment::Arc {
                    center: [0.04, 0.02],
                    radius: 0.02,
                    from_angle: -std::f64::consts::FRAC_PI_2,
                    to_angle: std::f64::consts::FRAC_PI_2,
                },
            ],
            speed: 0.02,
            length: 0.04 + 0.02 * std::f64::consts::PI,
        };
        let (x, t) = path_point(&p, 0.02);
        assert!((x - Vector2::new(0.02, 0.0)).norm() < 1e-15 && (t.x - 1.0).abs() < 1e-15);
        // a quarter of the arc: at the rightmost point, heading +y
        let (x, t) = path_point(&p, 0.04 + 0.01 * std::f64::consts::PI);
        assert!((x - Vector2::new(0.06, 0.02)).norm() < 1e-12, "{x}");
        assert!((t - Vector2::new(0.0, 1.0)).norm() < 1e-12, "{t}");
        // beyond the end: held at the end
        let (x, _) = path_point(&p, 1.0);
        assert!((x - Vector2::new(0.04, 0.04)).norm() < 1e-12, "{x}");
    }
}
