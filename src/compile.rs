//! `CheckedTask → CompiledTask`: the serializable artifact the runtime
//! executes (schema `taskframe/compiled/1`).
//!
//! Per phase: the selection vector σ (1 = motion/trajectory-controlled,
//! 0 = force-controlled), R (Cartesian twist at the frame origin, world axes
//! → task coordinates), Σ_traject = R⁻¹ diag(σ) R on twists and
//! Σ_force = Rᵀ (I − diag(σ)) R⁻ᵀ on wrenches (see [`crate::algebra`]), gain
//! matrices and resolved transitions. Matrices are row-major `[[f64; 6]; 6]`.

use crate::algebra;
use crate::model::axis;
use crate::model::text::fmt_num;
use crate::bias::{self, Bias, BiasStatus};
use crate::checked::*;
use crate::diagnostic::Diagnostic;
use crate::source::SourceFile;
use nalgebra::{Matrix3, Matrix6};
use serde::{Deserialize, Serialize};

pub const SCHEMA: &str = "taskframe/compiled/1";

pub type M6 = [[f64; 6]; 6];

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompiledTask {
    pub schema: String,
    pub task: String,
    pub doc: Option<String>,
    /// The `.task` file this was compiled from.
    pub source: String,
    /// Axis order of every 6-vector and matrix.
    pub axes: [String; 6],
    pub plant: Plant,
    pub control: Control,
    pub sensor: Option<Sensor>,
    pub environments: Vec<Environment>,
    pub tools: Vec<Tool>,
    pub frames: Vec<Frame>,
    pub phases: Vec<CompiledPhase>,
    pub expectations: Vec<Expectation>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Motion,
    Force,
}

/// One task coordinate: the motion row that defines it and what controls it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Slot {
    pub axis: String,
    pub mode: Mode,
    /// The motion constraint row of this task coordinate (compliance frame).
    pub row: ConstraintRow,
    /// The wrench constraint dual to it: the natural force constraint of a
    /// motion coordinate, the commanded force of a force coordinate.
    pub dual: String,
}

/// Gain matrices of a phase, task space, row-major 6×6.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct CompiledGains {
    /// Trajectory loop u = ẍ_d + K_D ė + K_P e, F = Ĥ u (Fig. 7-7): K_P [1/s²], K_D [1/s].
    pub K_P: M6,
    pub K_D: M6,
    /// Force loop (7-18), (7-19): α_P [1/s²], α_D [1/s].
    pub alpha_P: f64,
    pub alpha_D: f64,
    /// Impedance control (7-5), when the phase declares a stiffness.
    pub impedance: Option<Impedance>,
    /// Sliding-mode force control (7-37)–(7-41) parameters, for `controller sliding`.
    pub sliding: Option<Sliding>,
    /// The gain parameters as written, in SI (bandwidths in Hz).
    pub params: Gains,
}

/// τ = ĝ(q) − Jᵀ[(K_P + K_A) x̃ + K_D x̃'] (7-5), with the antisymmetric K_A of
/// section 7.2.2.1 against the stall at a singularity.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Impedance {
    /// [N/m] on translations, [N·m/rad] on rotations.
    pub K_P: M6,
    /// [N·s/m], [N·m·s/rad].
    pub K_D: M6,
    /// K_A = a (e_x e_yᵀ − e_y e_xᵀ): rotates K_P x̃ about the frame's z axis [N/m].
    pub K_A: Option<M6>,
}

/// λ = 2π·force_bandwidth [rad/s], Φ [N], D [N], η [N] of (7-37)–(7-40).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sliding {
    pub lambda: f64,
    pub boundary_layer: Option<f64>,
    pub disturbance: f64,
    pub eta: f64,
}

fn diag(d: &[f64; 6]) -> M6 {
    std::array::from_fn(|i| std::array::from_fn(|j| if i == j { d[i] } else { 0.0 }))
}

fn gains(p: &Phase) -> CompiledGains {
    let g = &p.gains;
    let impedance = g.impedance_stiffness.map(|k| Impedance {
        K_P: diag(&k),
        K_D: diag(&g.impedance_damping.unwrap_or([0.0; 6])),
        K_A: g.antisymmetric.map(|a| {
            let mut m = [[0.0; 6]; 6];
            m[0][1] = a;
            m[1][0] = -a;
            m
        }),
    });
    let sliding = (p.controller == ControllerKind::Sliding).then_some(Sliding {
        lambda: 2.0 * std::f64::consts::PI * g.force_bandwidth_hz,
        boundary_layer: g.boundary_layer,
        disturbance: g.disturbance,
        eta: g.eta,
    });
    CompiledGains {
        K_P: diag(&g.kp),
        K_D: diag(&g.kd),
        alpha_P: g.alpha_p,
        alpha_D: g.alpha_d,
        impedance,
        sliding,
        params: g.clone(),
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct CompiledPhase {
    pub name: String,
    pub doc: Option<String>,
    pub frame: String,
    pub controller: ControllerKind,
    pub modes: [Mode; 6],
    pub sigma: [u8; 6],
    pub R: M6,
    pub R_inv: M6,
    pub sigma_traject: M6,
    pub sigma_force: M6,
    /// Task coordinates in axis order: slot i is the motion row R's row i acts on.
    pub slots: Vec<Slot>,
    /// The six wrench rows (natural, then artificial), compliance frame.
    pub wrench_rows: Vec<ConstraintRow>,
    /// Inverse of the stacked wrench rows: w_d = wrench_rows_inv · b(t).
    pub wrench_rows_inv: M6,
    /// Desired wrench at nominal setpoints (preferred values, ramp ends), compliance frame [N, N·m].
    pub setpoint_wrench: [f64; 6],
    pub paths: Vec<Path>,
    pub gains: CompiledGains,
    pub transitions: Vec<Transition>,
    pub timeout: Option<Timeout>,
    pub aborts: Vec<Transition>,
    /// The bias wrench the force loop regulates to, chosen by the bias QP (section 7.4).
    pub bias: Bias,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Timeout {
    pub after: f64,
    pub target: String,
}

fn arr(m: &Matrix6<f64>) -> M6 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

fn clean(m: M6) -> M6 {
    m.map(|r| r.map(|x| if x.abs() < 1e-15 { 0.0 } else { x }))
}

/// Compile a checked task, solving each phase's bias QP. Analysis has proven
/// every phase has six independent motion rows and six independent wrench
/// rows, so the inverses exist. The diagnostics are the bias QP's (TF0504,
/// TF0505); an artifact with an infeasible bias records it in its `bias.status`.
pub fn compile(task: &CheckedTask, file: &SourceFile) -> (CompiledTask, Vec<Diagnostic>) {
    let tb = bias::solve(task, file);
    let phases = task
        .phases
        .iter()
        .zip(tb.phases)
        .map(|(p, b)| phase(task, p, b))
        .collect();
    let artifact = CompiledTask {
        schema: SCHEMA.to_string(),
        task: task.name.clone(),
        doc: task.doc.clone(),
        source: file.path.clone(),
        axes: axis::AXES.map(String::from),
        plant: task.plant.clone(),
        control: task.control.clone(),
        sensor: task.sensor.clone(),
        environments: task.environments.clone(),
        tools: task.tools.clone(),
        frames: task.frames.clone(),
        phases,
        expectations: task.expectations.clone(),
    };
    (artifact, tb.diagnostics)
}

fn phase(task: &CheckedTask, p: &Phase, bias: Bias) -> CompiledPhase {
    let frame = &task.frames[p.frame];
    let rc = Matrix3::from_fn(|i, j| frame.rotation[j][i]);
    // rows to slots
    let rows: [[f64; 6]; 6] = std::array::from_fn(|i| p.motion[i].coef);
    let slot_of = algebra::assign_slots(&rows);
    let r_task = Matrix6::from_fn(|i, j| rows[slot_of[i]][j]);
    let sigma: [u8; 6] =
        std::array::from_fn(|i| u8::from(p.motion[slot_of[i]].origin == Origin::Artificial));
    let r = r_task * algebra::frame_transform(&rc);
    let r_inv = r.try_inverse().unwrap_or_else(Matrix6::zeros);
    let sig_f = sigma.map(f64::from);
    let (st, sf) = algebra::projections(&r, &r_inv, &sig_f);
    let modes = sigma.map(|s| if s == 1 { Mode::Motion } else { Mode::Force });
    let r_task_inv = r_task.try_inverse().unwrap_or_else(Matrix6::zeros);
    let slots = (0..6)
        .map(|i| {
            // dual basis twist b_i (column i of R_task⁻¹); its wrench partner is the
            // opposite-origin wrench row most aligned with it
            let b = r_task_inv.column(i);
            let want = if sigma[i] == 1 {
                Origin::Natural
            } else {
                Origin::Artificial
            };
            let dual = p
                .wrench
                .iter()
                .filter(|w| w.origin == want)
                .map(|w| {
                    let n = w.coef.iter().map(|x| x * x).sum::<f64>().sqrt();
                    ((0..6).map(|k| w.coef[k] * b[k]).sum::<f64>().abs() / n, w)
                })
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, w)| w.text.clone())
                .unwrap_or_default();
            Slot {
                axis: axis::AXES[i].to_string(),
                mode: modes[i],
                row: p.motion[slot_of[i]].clone(),
                dual,
            }
        })
        .collect();
    let b = Matrix6::from_fn(|i, j| p.wrench[i].coef[j]);
    let b_inv = b.try_inverse().unwrap_or_else(Matrix6::zeros);
    let nominal = nalgebra::Vector6::from_fn(|i, _| p.wrench[i].setpoint.nominal());
    let w = b_inv * nominal;
    CompiledPhase {
        name: p.name.clone(),
        doc: p.doc.clone(),
        frame: frame.name.clone(),
        controller: p.controller,
        modes,
        sigma,
        R: clean(arr(&r)),
        R_inv: clean(arr(&r_inv)),
        sigma_traject: clean(arr(&st)),
        sigma_force: clean(arr(&sf)),
        slots,
        wrench_rows: p.wrench.clone(),
        wrench_rows_inv: clean(arr(&b_inv)),
        setpoint_wrench: std::array::from_fn(|i| if w[i].abs() < 1e-15 { 0.0 } else { w[i] }),
        paths: p.paths.clone(),
        gains: gains(p),
        transitions: p.transitions.clone(),
        timeout: p
            .timeout
            .clone()
            .map(|(after, target)| Timeout { after, target }),
        aborts: p.aborts.clone(),
        bias,
    }
}

/// Everything `taskframe lint` reports for a file: analysis diagnostics, then
/// (for tasks that analyse clean of errors) the bias QP's, sorted by position.
pub fn lint(file: &SourceFile) -> crate::analysis::Analysis {
    let mut a = crate::analysis::check(file);
    for t in &a.tasks {
        a.diagnostics.extend(bias::solve(t, file).diagnostics);
    }
    crate::diagnostic::sort(&mut a.diagnostics);
    a
}

/// The readable per-phase table of `compile --explain`.
pub fn explain(c: &CompiledTask) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "task `{}` ({} phases, control at {} Hz)",
        c.task,
        c.phases.len(),
        c.control.rate_hz
    );
    for p in &c.phases {
        let _ = writeln!(
            s,
            "\nphase `{}` — {:?} controller, frame `{}`",
            p.name, p.controller, p.frame
        );
        let _ = writeln!(
            s,
            "  {:<4} {:<7} {:<2}  {:<34} dual force constraint",
            "axis", "mode", "σ", "motion constraint (defines the coordinate)"
        );
        for (i, slot) in p.slots.iter().enumerate() {
            let dual = &slot.dual;
            let _ = writeln!(
                s,
                "  {:<4} {:<7} {:<2}  {:<34} {}",
                slot.axis,
                if slot.mode == Mode::Motion {
                    "motion"
                } else {
                    "force"
                },
                p.sigma[i],
                format!("{} ({})", slot.row.text, origin(slot.row.origin)),
                dual
            );
        }
        for (name, m) in [
            ("R", &p.R),
            ("Σ_traject", &p.sigma_traject),
            ("Σ_force", &p.sigma_force),
        ] {
            let _ = writeln!(s, "  {name} =");
            for row in m {
                let cells: Vec<String> = row
                    .iter()
                    .map(|x| format!("{:>10}", fmt_num(*x)))
                    .collect();
                let _ = writeln!(s, "    [{}]", cells.join(" "));
            }
        }
        let _ = writeln!(
            s,
            "  setpoint wrench (frame) = [{}]",
            p.setpoint_wrench
                .iter()
                .map(|x| fmt_num(*x))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let b = &p.bias;
        if b.status != BiasStatus::Solved {
            let _ = writeln!(s, "  bias: {:?} (see the TF0504 diagnostic)", b.status);
        } else if !b.coordinates.is_empty() {
            let _ = writeln!(
                s,
                "  bias wrench (frame) = [{}]",
                b.wrench.map(fmt_num).join(", ")
            );
            for m in &b.min_bias {
                let _ = writeln!(
                    s,
                    "    minimum bias on `{}`: {} N ({}, β = {}, λ = {} rad/s, |ẋ| = {} m/s)",
                    m.row,
                    fmt_num(m.value),
                    m.bound,
                    fmt_num(m.beta),
                    fmt_num(m.lambda),
                    fmt_num(m.speed)
                );
            }
            for c in &b.constraints {
                let _ = writeln!(
                    s,
                    "    {} {} (line {}: value {}, limit {})",
                    if c.active { "active  " } else { "inactive" },
                    c.text,
                    c.line,
                    fmt_num(c.value),
                    fmt_num(c.limit)
                );
            }
            for v in b.max_safe_speeds.iter().filter(|v| v.max.is_finite()) {
                let _ = writeln!(
                    s,
                    "    max safe speed of `{}`: {} (commanded {})",
                    v.motion,
                    fmt_num(v.max),
                    fmt_num(v.commanded)
                );
            }
        }
        let _ = writeln!(
            s,
            "  gains: K_P = {} 1/s², K_D = {} 1/s, α_P = {} 1/s², α_D = {} 1/s",
            fmt_num(p.gains.K_P[0][0]),
            fmt_num(p.gains.K_D[0][0]),
            fmt_num(p.gains.alpha_P),
            fmt_num(p.gains.alpha_D)
        );
    }
    s
}

fn origin(o: Origin) -> &'static str {
    match o {
        Origin::Natural => "natural",
        Origin::Artificial => "artificial",
    }
}
