//! The bias problem's inputs: every number it depends on, taken from a
//! checked phase, so that a fix can change one number and rebuild
//! ([`super::fixes`]).

use crate::model::task::*;
use crate::source::Span;
use nalgebra::{Matrix3, Matrix6, Vector3};
use std::f64::consts::PI;

#[derive(Clone, Debug)]
pub(super) enum VarSet {
    Exact(f64),
    Range {
        min: f64,
        max: f64,
        prefer: Option<f64>,
    },
}

#[derive(Clone, Debug)]
pub(super) struct Var {
    pub(super) set: VarSet,
    pub(super) text: String,
    pub(super) span: Span,
    /// Column of W.
    pub(super) w: [f64; 6],
    /// Fixed push sign, when unilateral (a pure force row).
    pub(super) sign: Option<f64>,
    /// Unit direction of the row on the twist (force part only).
    pub(super) direction: [f64; 6],
}

/// A commanded motion: one row, or a path's two rows at the path speed.
#[derive(Clone, Debug)]
pub(super) struct Motion {
    pub(super) text: String,
    pub(super) span: Span,
    /// Twist per unit value, compliance frame (columns of the inverse motion rows).
    pub(super) columns: Vec<[f64; 6]>,
    pub(super) speed: f64,
    pub(super) angular: bool,
}

#[derive(Clone, Debug)]
pub(super) enum Bound {
    /// (7-43): β, k̂, m̂, D + η.
    Sliding {
        beta: f64,
        k_hat: f64,
        m_hat: f64,
        d: f64,
    },
    /// 7.4.2: β = α_m, k̂, m̂, D + η, δ_k, k_D.
    Impedance {
        beta: f64,
        k_hat: f64,
        m_hat: f64,
        d: f64,
        delta_k: f64,
        k_d: f64,
    },
}

impl Bound {
    /// (a, e₀, e₁) of ε' = a|F| + e₀ + e₁|ẋ| at bandwidth λ.
    pub(super) fn coefficients(&self, lambda: f64) -> (f64, f64, f64) {
        match *self {
            Bound::Sliding {
                beta,
                k_hat,
                m_hat,
                d,
            } => {
                let r = k_hat / (m_hat * lambda * lambda);
                (
                    2.0 * beta * (beta - 1.0) * r,
                    2.0 * beta * beta * r * d,
                    (4.0 * beta * (beta - 1.0) + 2.0) * k_hat / lambda,
                )
            }
            Bound::Impedance {
                beta,
                k_hat,
                m_hat,
                d,
                delta_k,
                k_d,
            } => (
                0.0,
                k_d * beta.powi(3) * d / (m_hat * lambda),
                beta * beta * k_hat * (beta * delta_k + beta - 1.0) / lambda,
            ),
        }
    }
    pub(super) fn beta(&self) -> f64 {
        match *self {
            Bound::Sliding { beta, .. } | Bound::Impedance { beta, .. } => beta,
        }
    }
    pub(super) fn k_hat(&self) -> f64 {
        match *self {
            Bound::Sliding { k_hat, .. } | Bound::Impedance { k_hat, .. } => k_hat,
        }
    }
    pub(super) fn m_hat(&self) -> f64 {
        match *self {
            Bound::Sliding { m_hat, .. } | Bound::Impedance { m_hat, .. } => m_hat,
        }
    }
}

#[derive(Clone, Debug)]
pub(super) struct Unilateral {
    pub(super) var: usize,
    pub(super) bound: Bound,
    pub(super) environment: String,
    pub(super) env_span: Span,
}

#[derive(Clone, Debug)]
pub(super) struct Damage {
    pub(super) env: String,
    pub(super) span_f: Span,
    pub(super) span_t: Span,
    pub(super) force: f64,
    pub(super) torque: f64,
}

#[derive(Clone, Debug)]
pub(super) struct CamOut {
    pub(super) env: String,
    pub(super) span: Span,
    pub(super) axis: usize,
    pub(super) sign: f64,
    /// τ_drive / cam_out \[N\].
    pub(super) min_axial: f64,
    pub(super) torque: f64,
    pub(super) radius: f64,
}

/// One arm joint's torque at one configuration, affine in the frame wrench w
/// the environment exerts: τ = a·w + g (holding w takes −Jᵀ of it, gravity
/// takes g(q) with the true masses), and the joint's limit.
#[derive(Clone, Debug)]
pub(super) struct JointTorque {
    /// The joint's index from the base (two-link: 0 the shoulder, 1 the
    /// elbow) and how a message names it.
    pub(super) joint: usize,
    pub(super) name: String,
    pub(super) configuration: Vec<f64>,
    pub(super) a: [f64; 6],
    pub(super) g: f64,
    pub(super) limit: f64,
}

/// A `friction` row: μ, the normal force's axis, and the row as written.
#[derive(Clone, Debug)]
pub(super) struct Drag {
    pub(super) mu: f64,
    pub(super) normal: usize,
    pub(super) text: String,
    pub(super) span: Span,
}

#[derive(Clone, Debug)]
pub(super) struct Inputs {
    pub(super) vars: Vec<Var>,
    pub(super) w0: [f64; 6],
    pub(super) motions: Vec<Motion>,
    pub(super) unilateral: Vec<Unilateral>,
    /// λ [rad/s] of the bound; the span of the gain that sets it.
    pub(super) lambda: f64,
    pub(super) lambda_key: &'static str,
    pub(super) lambda_span: Span,
    /// The strongest Coulomb drag of the phase's natural force rows.
    pub(super) friction: Option<Drag>,
    /// The strongest friction torque of its natural torque rows
    /// (`friction tz = r * |fz|`, `mu` the radius r \[m\]).
    pub(super) torque_friction: Option<Drag>,
    pub(super) force_limit: f64,
    pub(super) torque_limit: f64,
    pub(super) limit_span_f: Span,
    pub(super) limit_span_t: Span,
    pub(super) damage: Vec<Damage>,
    pub(super) cam: Vec<CamOut>,
    /// Friction cones: tangential force axes, μ, normal axis, push sign of the normal.
    pub(super) sticks: Vec<(Vec<usize>, f64, usize, f64, Span)>,
    /// The arm's joint torques at the configurations the phase visits, and
    /// where the plant is declared.
    pub(super) joint_torques: Vec<JointTorque>,
    pub(super) plant_span: Span,
    pub(super) phase_span: Span,
}

pub(super) fn dot6(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6).map(|i| a[i] * b[i]).sum()
}

/// |g·ν| per unit speed of a motion: the worst direction for a path.
pub(super) fn coupling(m: &Motion, direction: &[f64; 6]) -> f64 {
    m.columns
        .iter()
        .map(|c| dot6(c, direction).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The push sign of a force row's setpoint, if fixed.
fn push_sign(s: &Setpoint) -> Option<f64> {
    let sign = |x: f64| (x != 0.0).then_some(x.signum());
    match *s {
        Setpoint::Constant { value } => sign(value),
        Setpoint::Ramp { to, .. } => sign(to),
        Setpoint::Range { min, max, .. } => {
            if min >= 0.0 && max > 0.0 {
                Some(1.0)
            } else if max <= 0.0 && min < 0.0 {
                Some(-1.0)
            } else {
                None
            }
        }
        _ => None,
    }
}

pub(super) fn frame_rotation(f: &Frame) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| f.rotation[j][i])
}

/// The phase's bias problem inputs.
pub(super) fn inputs(task: &CheckedTask, p: &Phase) -> Inputs {
    let (mut vars, w0, friction, torque_friction) = variables(p);
    // tangential axes of friction and sticking contacts carry drag, not a push
    let tangential: Vec<usize> = p
        .sticks
        .iter()
        .flat_map(|s| s.axes.iter().copied())
        .chain(p.wrench.iter().filter_map(|r| match r.setpoint {
            Setpoint::Friction { .. } => r.coef[..3].iter().position(|c| c.abs() > 0.5),
            _ => None,
        }))
        .collect();
    for v in vars.iter_mut() {
        if tangential.iter().any(|&ax| v.direction[ax].abs() > 1e-9) {
            v.sign = None;
        }
    }
    let g = &p.gains;
    // admittance renders an impedance (damping 1/K_a behind the position
    // loop): its bound is 7.4.2's at the position loop's bandwidth
    let impedance_like = p.controller.is_impedance() || p.controller == ControllerKind::Admittance;
    let (lambda, lambda_key, lambda_span) = if impedance_like {
        (2.0 * PI * g.bandwidth_hz, "bandwidth", g.spans.bandwidth)
    } else {
        (
            2.0 * PI * g.force_bandwidth_hz,
            "force_bandwidth",
            g.spans.force_bandwidth,
        )
    };
    // the arm's configurations the phase can visit, shared by its mass and torque bounds
    let configurations = arm_configurations(task, p);
    let unilateral = unilateral(task, p, &vars, lambda, &configurations);
    let (damage, cam) = limits_of_environments(task, p, &vars);
    let sticks = p
        .sticks
        .iter()
        .map(|st| {
            let sign = vars
                .iter()
                .find(|v| v.sign.is_some() && v.w[st.normal_axis].abs() > 1e-12)
                .map_or(1.0, |v| {
                    v.sign.unwrap_or(1.0) * v.w[st.normal_axis].signum()
                });
            (st.axes.clone(), st.mu, st.normal_axis, sign, st.span)
        })
        .collect();
    let limits = &task.plant.limits;
    Inputs {
        vars,
        w0,
        motions: motions(p),
        unilateral,
        lambda,
        lambda_key,
        lambda_span: lambda_span.unwrap_or(p.span),
        friction,
        torque_friction,
        force_limit: limits.force(),
        torque_limit: limits.torque(),
        limit_span_f: limits.force.map_or(task.plant.span, |f| f.span),
        limit_span_t: limits.torque.map_or(task.plant.span, |t| t.span),
        damage,
        cam,
        sticks,
        joint_torques: joint_torques(task, p, &configurations),
        plant_span: task.plant.span,
        phase_span: p.span,
    }
}

/// An arm's joint torques at the configurations the phase can visit
/// ([`arm_configurations`]), for the joints with a finite limit. At
/// equilibrium H q̈ + … = τ + Jᵀ w − g(q) = 0 with w the environment's wrench
/// at the tip, so the torque that holds w is τ = g(q) − Jᵀ w, g with the true
/// masses. The two-link arm's J is the planar one of its tip's (x, y) and a
/// torque about z loads both joints; a URDF arm's J is its geometric
/// Jacobian ([`crate::kernel::serial`]).
fn joint_torques(task: &CheckedTask, p: &Phase, configurations: &[Vec<f64>]) -> Vec<JointTorque> {
    use crate::kernel::two_link as arm;
    let r = frame_rotation(&task.frames[p.frame.0]);
    let mut out = Vec::new();
    match &task.plant.spec {
        PlantSpec::TwoLink(spec) => {
            let gravity = nalgebra::Vector2::new(task.world.gravity[0], task.world.gravity[1]);
            for q in configurations {
                let Ok(q) = <[f64; 2]>::try_from(q.as_slice()) else {
                    continue;
                };
                let t = arm::Trig::of(q);
                let j = arm::jacobian(spec.link_lengths, &t);
                let g = arm::gravity_torques(spec.link_lengths, spec.link_masses, &t, &gravity);
                for (i, limit) in spec.joint_torque_limits.iter().enumerate() {
                    if !limit.is_finite() {
                        continue;
                    }
                    // −(Jᵀ)_i · (R f)_xy − (R t)_z, as coefficients on the frame wrench
                    let a = std::array::from_fn(|k| {
                        if k < 3 {
                            -(j[(0, i)] * r[(0, k)] + j[(1, i)] * r[(1, k)])
                        } else {
                            -r[(2, k - 3)]
                        }
                    });
                    out.push(JointTorque {
                        joint: i,
                        name: format!("the {} joint", ["shoulder", "elbow"][i]),
                        configuration: q.to_vec(),
                        a,
                        g: g[i],
                        limit: *limit,
                    });
                }
            }
        }
        PlantSpec::Urdf(spec) => {
            use crate::kernel::serial;
            let gw = nalgebra::Vector3::from(task.world.gravity);
            let (scale, payload) = serial::masses(spec, serial::Which::True);
            for q in configurations {
                let zero = vec![0.0; q.len()];
                let Some(snap) = serial::snapshot(spec, q, &zero, &gw) else {
                    continue;
                };
                let g = serial::gravity(&snap, scale, payload, &gw);
                for (i, limit) in spec.joint_torque_limits.iter().enumerate() {
                    if !limit.is_finite() {
                        continue;
                    }
                    // −J_iᵀ · [R f; R t], as coefficients on the frame wrench
                    let a = std::array::from_fn(|k| {
                        let (off, col) = if k < 3 { (0, k) } else { (3, k - 3) };
                        -(0..3)
                            .map(|row| snap.jacobian[(off + row, i)] * r[(row, col)])
                            .sum::<f64>()
                    });
                    out.push(JointTorque {
                        joint: i,
                        name: format!("joint `{}`", spec.chain.bodies[i].joint),
                        configuration: q.clone(),
                        a,
                        g: g[i],
                        limit: *limit,
                    });
                }
            }
        }
        PlantSpec::Cartesian(_) => {}
    }
    out
}

/// The variables (the artificial wrench rows), the wrench w₀ of the natural
/// rows, and the strongest friction drag among the natural rows.
fn variables(p: &Phase) -> (Vec<Var>, [f64; 6], Option<Drag>, Option<Drag>) {
    let b = Matrix6::from_fn(|i, j| p.wrench[i].coef[j]);
    let b_inv = b.try_inverse().unwrap_or_else(Matrix6::zeros);
    let mut w0 = [0.0; 6];
    let mut vars = Vec::new();
    let mut friction: Option<Drag> = None;
    let mut torque_friction: Option<Drag> = None;
    for (i, row) in p.wrench.iter().enumerate() {
        let col: [f64; 6] = std::array::from_fn(|k| b_inv[(k, i)]);
        match (&row.origin, &row.setpoint) {
            (_, Setpoint::Friction { mu, normal_axis }) => {
                let on_torque = row.coef[..3].iter().all(|c| *c == 0.0);
                let slot = if on_torque {
                    &mut torque_friction
                } else {
                    &mut friction
                };
                if slot.as_ref().is_none_or(|d| *mu > d.mu) {
                    *slot = Some(Drag {
                        mu: *mu,
                        normal: *normal_axis,
                        text: row.text.clone(),
                        span: row.span,
                    });
                }
            }
            (Origin::Natural, s) => {
                let x = s.nominal();
                for k in 0..6 {
                    w0[k] += col[k] * x;
                }
            }
            (Origin::Artificial, s) => {
                let set = match *s {
                    Setpoint::Range { min, max, prefer } => VarSet::Range { min, max, prefer },
                    Setpoint::Ramp { to, .. } => VarSet::Exact(to),
                    ref other => VarSet::Exact(other.nominal()),
                };
                let force_part = (row.coef[..3].iter().map(|x| x * x).sum::<f64>()).sqrt();
                let pure_force = row.coef[3..].iter().all(|x| x.abs() < 1e-12) && force_part > 0.0;
                let direction = std::array::from_fn(|k| {
                    if k < 3 && pure_force {
                        row.coef[k] / force_part
                    } else {
                        0.0
                    }
                });
                vars.push(Var {
                    set,
                    text: row.text.clone(),
                    span: row.span,
                    w: col,
                    sign: if pure_force { push_sign(s) } else { None },
                    direction,
                });
            }
        }
    }
    (vars, w0, friction, torque_friction)
}

/// The commanded motions, through the inverse of the stacked motion rows.
fn motions(p: &Phase) -> Vec<Motion> {
    let m = Matrix6::from_fn(|i, j| p.motion[i].coef[j]);
    let m_inv = m.try_inverse().unwrap_or_else(Matrix6::zeros);
    let column = |i: usize| -> [f64; 6] { std::array::from_fn(|k| m_inv[(k, i)]) };
    let mut motions: Vec<Motion> = Vec::new();
    let mut path_motion: Vec<Option<usize>> = vec![None; p.paths.len()];
    for (i, row) in p.motion.iter().enumerate() {
        if row.origin != Origin::Artificial {
            continue;
        }
        let angular = row.coef[..3].iter().all(|x| x.abs() < 1e-12);
        match row.setpoint {
            Setpoint::Path { path, .. } => match path_motion.get(path).copied().flatten() {
                Some(j) => motions[j].columns.push(column(i)),
                None => {
                    if let Some(slot) = path_motion.get_mut(path) {
                        *slot = Some(motions.len());
                    }
                    motions.push(Motion {
                        text: row.text.clone(),
                        span: row.span,
                        columns: vec![column(i)],
                        speed: p.paths.get(path).map_or(0.0, |pa| pa.speed),
                        angular: false,
                    });
                }
            },
            ref s => {
                let speed = match *s {
                    Setpoint::Ramp { from, to, .. } => from.abs().max(to.abs()),
                    ref other => other.nominal().abs(),
                };
                motions.push(Motion {
                    text: row.text.clone(),
                    span: row.span,
                    columns: vec![column(i)],
                    speed,
                    angular,
                });
            }
        }
    }
    motions
}

/// The controller's mass along a force direction `d` (compliance frame):
/// the body's m̂, or on an arm the least estimated effective mass
/// 1/(dᵀΛ̂⁻¹d) over the configurations the phase can visit (the bounds of
/// (7-43) and 7.4.2 fall with m̂, so the lightest is the conservative one).
fn mass_along(task: &CheckedTask, p: &Phase, configurations: &[Vec<f64>], d: [f64; 3]) -> f64 {
    let estimate = task.plant.mass().estimate;
    if d.iter().all(|c| *c == 0.0) || matches!(task.plant.spec, PlantSpec::Cartesian(_)) {
        return estimate;
    }
    let frame = &task.frames[p.frame.0].rotation;
    let w: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| frame[j][i] * d[j]).sum());
    let n = w.iter().map(|c| c * c).sum::<f64>().sqrt();
    let w = w.map(|c| c / n);
    let least = configurations
        .iter()
        .map(|q| match &task.plant.spec {
            PlantSpec::TwoLink(arm) => {
                <[f64; 2]>::try_from(q.as_slice()).map_or(f64::INFINITY, |q| {
                    crate::kernel::two_link::effective_mass(
                        arm.link_lengths,
                        arm.link_masses_estimate,
                        q,
                        w,
                    )
                })
            }
            PlantSpec::Urdf(arm) => crate::kernel::serial::effective_mass(
                arm,
                q,
                w,
                crate::kernel::serial::Which::Estimated,
            ),
            PlantSpec::Cartesian(_) => estimate,
        })
        .fold(f64::INFINITY, f64::min);
    if least.is_finite() { least } else { estimate }
}

/// The arm configurations a phase can visit (none for a free body): the
/// declared start and the planned path's.
pub(crate) fn arm_configurations(task: &CheckedTask, p: &Phase) -> Vec<Vec<f64>> {
    let Some(tool) = task.tools.first() else {
        return Vec::new();
    };
    let rotation = &task.frames[p.frame.0].rotation;
    let timeout = p.timeout.as_ref().map_or(0.0, |t| t.after);
    match &task.plant.spec {
        PlantSpec::TwoLink(arm) => crate::kernel::two_link::configurations(
            arm, tool.start, rotation, &p.motion, &p.paths, timeout,
        )
        .into_iter()
        .map(|q| q.to_vec())
        .collect(),
        PlantSpec::Urdf(arm) => crate::kernel::serial::configurations(
            arm, tool.start, rotation, &p.motion, &p.paths, timeout,
        ),
        PlantSpec::Cartesian(_) => Vec::new(),
    }
}

/// The environments a phase touches (every one when the phase does not say).
fn touched<'t>(task: &'t CheckedTask, p: &'t Phase) -> impl Iterator<Item = &'t Environment> + 't {
    task.environments
        .iter()
        .enumerate()
        .filter(move |(i, _)| p.contacts.is_empty() || p.contacts.contains(&EnvId(*i)))
        .map(|(_, e)| e)
}

/// Per unilateral variable, the minimum-bias bound of the environment that
/// demands the most among those the phase touches ([`Phase::contacts`]; all
/// of them when it does not say).
fn unilateral(
    task: &CheckedTask,
    p: &Phase,
    vars: &[Var],
    lambda: f64,
    configurations: &[Vec<f64>],
) -> Vec<Unilateral> {
    let g = &p.gains;
    let mass = task.plant.mass();
    let beta_m = mass.gain_margin();
    let dist = g.disturbance + g.eta;
    let mut out = Vec::new();
    for (k, v) in vars.iter().enumerate() {
        if v.sign.is_none() {
            continue;
        }
        let mut best: Option<(f64, Unilateral)> = None;
        let frame = &task.frames[p.frame.0].rotation;
        let d = [v.direction[0], v.direction[1], v.direction[2]];
        let m_hat = mass_along(task, p, configurations, d);
        for env in touched(task, p) {
            // behind a wrist, the part in series with the wrist along the row
            let stiffness =
                &effective_stiffness(&env.contact.stiffness.value, task.tools.first(), frame, d);
            let k_hat = stiffness.estimate;
            let bound = if p.controller.is_impedance() || p.controller == ControllerKind::Admittance
            {
                let kd = if p.controller == ControllerKind::Admittance {
                    // the rendered damping 1/K_a, K_a = 2π·force_bandwidth / k̂ by default
                    let k_a = g
                        .admittance
                        .unwrap_or(2.0 * PI * g.force_bandwidth_hz / k_hat);
                    [1.0 / k_a; 6]
                } else {
                    g.impedance_damping.unwrap_or_else(|| {
                        let w = 2.0 * PI * g.bandwidth_hz;
                        [2.0 * w * m_hat; 6]
                    })
                };
                Bound::Impedance {
                    beta: beta_m,
                    k_hat,
                    m_hat,
                    d: dist,
                    delta_k: stiffness.relative_error(),
                    k_d: (0..3).map(|i| v.direction[i].powi(2) * kd[i]).sum(),
                }
            } else {
                Bound::Sliding {
                    beta: stiffness.gain_margin() * beta_m,
                    k_hat,
                    m_hat,
                    d: dist,
                }
            };
            let (a, e0, e1) = bound.coefficients(lambda);
            let score = if a >= 1.0 {
                f64::INFINITY
            } else {
                (e0 + e1) / (1.0 - a)
            };
            if best.as_ref().is_none_or(|(s, _)| score > *s) {
                best = Some((
                    score,
                    Unilateral {
                        var: k,
                        bound,
                        environment: env.name.clone(),
                        env_span: env.contact.stiffness.span,
                    },
                ));
            }
        }
        out.extend(best.map(|(_, u)| u));
    }
    out
}

/// The environments' damage limits, and the cam-out condition of every screw
/// the phase drives (a commanded rotation about its axis and a push along it).
fn limits_of_environments(
    task: &CheckedTask,
    p: &Phase,
    vars: &[Var],
) -> (Vec<Damage>, Vec<CamOut>) {
    let mut damage = Vec::new();
    let mut cam = Vec::new();
    let rc = frame_rotation(&task.frames[p.frame.0]);
    for env in touched(task, p) {
        let c = &env.contact;
        if c.max_force.is_some() || c.max_torque.is_some() {
            damage.push(Damage {
                env: env.name.clone(),
                span_f: c.max_force.map_or(env.span, |f| f.span),
                span_t: c.max_torque.map_or(env.span, |t| t.span),
                force: c.max_force.map_or(f64::INFINITY, |f| f.value),
                torque: c.max_torque.map_or(f64::INFINITY, |t| t.value),
            });
        }
        let EnvSpec::Screw(s) = &env.spec else {
            continue;
        };
        let Some(radius) = s.cam_out else { continue };
        let torque = s.seating_torque.max(s.thread_friction);
        let a = rc.transpose() * Vector3::from(s.axis);
        let Some(ax) = (0..3).find(|&i| a[i].abs() > 0.999) else {
            continue;
        };
        let drives = p
            .motion
            .iter()
            .any(|r| r.origin == Origin::Artificial && r.coef[3 + ax].abs() > 1e-12);
        let push = vars
            .iter()
            .find(|v| v.sign.is_some() && v.direction[ax].abs() > 0.999);
        if let (true, Some(v), true) = (drives, push, torque > 0.0) {
            cam.push(CamOut {
                env: env.name.clone(),
                span: radius.span,
                axis: ax,
                sign: v.sign.unwrap_or(1.0) * v.direction[ax].signum(),
                min_axial: torque / radius.value,
                torque,
                radius: radius.value,
            });
        }
    }
    (damage, cam)
}
