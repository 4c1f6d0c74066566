//! One phase compiled (sections 7.3.2–7.3.3): the selection vector σ
//! (1 = motion/trajectory-controlled, 0 = force-controlled), R (Cartesian
//! twist at the frame origin, world axes → task coordinates), Σ_traject =
//! R⁻¹ diag(σ) R on twists and Σ_force = Rᵀ (I − diag(σ)) R⁻ᵀ on wrenches
//! (see [`crate::kernel::algebra`]), and the gain matrices.

use crate::kernel::algebra;
use crate::model::artifact::*;
use crate::model::axis;
use nalgebra::{Matrix3, Matrix6};

fn arr(m: &Matrix6<f64>) -> M6 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

fn clean(m: M6) -> M6 {
    m.map(|r| r.map(|x| if x.abs() < 1e-15 { 0.0 } else { x }))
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
        joint_stiffness: Vec::new(),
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

/// (7-3) on an arm: K_q = Jᵀ K J at each configuration the phase can visit,
/// K the phase's diagonal stiffness (frame) turned into the world. The
/// two-link arm's J is its tip's (x, y, θ_z) Jacobian (K's xy block and its
/// stiffness about z); a URDF arm's is the geometric one, K = diag(K_lin, K_rot).
fn joint_stiffness(
    task: &CheckedTask,
    p: &Phase,
    k: &[f64; 6],
) -> Vec<crate::model::artifact::JointStiffness> {
    use crate::kernel::two_link as arm;
    use crate::model::artifact::JointStiffness;
    let frame = &task.frames[p.frame.0];
    let rc = Matrix3::from_fn(|i, j| frame.rotation[j][i]);
    let k_lin =
        rc * Matrix3::from_diagonal(&nalgebra::Vector3::new(k[0], k[1], k[2])) * rc.transpose();
    let k_rot =
        rc * Matrix3::from_diagonal(&nalgebra::Vector3::new(k[3], k[4], k[5])) * rc.transpose();
    let rows = |m: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
            .collect()
    };
    // the configurations the bias QP's joint-torque rows use (one planner)
    let configurations = crate::bias::arm_configurations(task, p);
    match &task.plant.spec {
        PlantSpec::TwoLink(spec) => configurations
            .into_iter()
            .map(|q| {
                let j = arm::jacobian(spec.link_lengths, &arm::Trig::of([q[0], q[1]]));
                let kxy = k_lin.fixed_view::<2, 2>(0, 0).into_owned();
                let kq = j.transpose() * kxy * j + nalgebra::Matrix2::repeat(k_rot[(2, 2)]);
                JointStiffness {
                    q,
                    K_q: vec![vec![kq[(0, 0)], kq[(0, 1)]], vec![kq[(1, 0)], kq[(1, 1)]]],
                }
            })
            .collect(),
        PlantSpec::Urdf(spec) => {
            let mut kw = nalgebra::DMatrix::zeros(6, 6);
            kw.view_mut((0, 0), (3, 3)).copy_from(&k_lin);
            kw.view_mut((3, 3), (3, 3)).copy_from(&k_rot);
            configurations
                .into_iter()
                .map(|q| {
                    let j = spec.chain.jacobian(&q);
                    let kq = j.transpose() * &kw * &j;
                    JointStiffness { K_q: rows(&kq), q }
                })
                .collect()
        }
        PlantSpec::Cartesian(_) => Vec::new(),
    }
}

pub(super) fn phase(task: &CheckedTask, p: &Phase, bias: Bias) -> CompiledPhase {
    let frame = &task.frames[p.frame.0];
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
        frame: p.frame,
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
        gains: {
            let mut g = gains(p);
            if let (Some(imp), Some(k)) =
                (g.impedance.as_mut(), p.gains.impedance_stiffness.as_ref())
            {
                imp.joint_stiffness = joint_stiffness(task, p, k);
            }
            g
        },
        transitions: p.transitions.clone(),
        timeout: p.timeout.clone(),
        aborts: p.aborts.clone(),
        bias,
        limits: p.limits,
    }
}
