//! The runtime (issue 4 targets): one control tick of the Cartesian hybrid
//! controller ≤ 0.5 µs; 10 s of force_1dof ≥ 5,000× real time (≤ 2 ms);
//! 10 s of peg insertion ≥ 500× (≤ 20 ms); two-link tasks ≥ 2,000× (≤ 5 ms).
//! Each task runs as written; its simulated time is in the benchmark's name.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector6;
use std::hint::black_box;
use taskframe::driver;
use taskframe::model::artifact::CompiledTask;
use taskframe::sim::{self, control};

fn artifact(rel: &str) -> CompiledTask {
    task_of(rel, 0)
}

/// The `index`-th task of a file, through the front door.
fn task_of(rel: &str, index: usize) -> CompiledTask {
    let file = driver::read(std::path::Path::new(rel)).unwrap();
    let name = driver::analyse(&file).tasks[index].name.clone();
    driver::prepare(&file, Some(&name), &[]).unwrap().artifact
}

fn bench(c: &mut Criterion) {
    let bb = artifact("tasks/blackboard.task");
    let write = bb.phases.iter().find(|p| p.name == "write").unwrap();
    let mut ctl = control::Controller::new(write).unwrap();
    let model = control::Model {
        mass: 2.2,
        inertia: [0.01, 0.01, 0.005],
        k_hat: 4e3,
        beta: 3.0,
        beta_m: 1.5,
        delta_k: 1.0,
        tip_mobility: None,
        wrist_compliance: None,
    };
    let twist = Vector6::new(0.02, 0.0, 0.0, 0.0, 0.0, 0.0);
    let wrench = Vector6::new(-1.5, 0.0, 5.0, 0.0, 0.0, 0.0);
    let mut t = 0.0;
    c.bench_function("control_tick/hybrid_blackboard_write", |b| {
        b.iter(|| {
            t += 1e-3;
            ctl.command(
                black_box(t),
                1e-3,
                black_box(&twist),
                black_box(&wrench),
                &model,
            )
        })
    });
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    for (name, rel, index) in [
        ("force_1dof", "tasks/force_1dof.task", 0),
        ("peg_insertion", "tasks/peg_insertion.task", 0),
        ("two_link_surface", "tasks/two_link_surface.task", 0),
        ("two_link_stall", "tasks/two_link_stall.task", 0),
        ("two_link_unstall", "tasks/two_link_stall.task", 1),
        ("blackboard", "tasks/blackboard.task", 0),
    ] {
        let a = task_of(rel, index);
        // the task as written; the name carries the simulated time, so that
        // "× real time" is simulated / measured
        let sim_time = sim::run(&a, &sim::Options::default()).unwrap().sim_time;
        g.bench_function(format!("{name}/{sim_time:.3}s_simulated"), |b| {
            b.iter(|| {
                sim::run(black_box(&a), &sim::Options::default())
                    .unwrap()
                    .samples
                    .len()
            })
        });
        // what `taskframe run` does: stream into the online judge, keep nothing
        g.bench_function(format!("{name}/{sim_time:.3}s_streamed"), |b| {
            b.iter(|| {
                driver::simulate(black_box(&a), &sim::Options::default(), &mut |_| {})
                    .unwrap()
                    .verdict
                    .expectations
                    .len()
            })
        });
    }
    g.finish();
}

/// Issue 12's target: the UR5e's dynamics and what a controller needs from
/// them per tick ≤ 3 µs (with the controller): the tip pose, J, J̇q̇, H (CRBA),
/// C q̇ + g (RNEA), the mobility J H⁻¹ Jᵀ and the forward dynamics
/// q̈ = H⁻¹(τ − C q̇ − g), from one kinematics.
fn dynamics(c: &mut Criterion) {
    use taskframe::dynamics::urdf;
    let text = std::fs::read_to_string("robots/ur5e.urdf").unwrap();
    let arm = urdf::chain(&text, "base_link", "tool0").unwrap();
    let q = [0.3, -1.2, 1.0, -0.5, 0.8, 0.2];
    let qd = [0.5, -0.4, 0.9, 1.2, -0.7, 2.0];
    let g = nalgebra::Vector3::new(0.0, 0.0, -9.81);
    let tau = nalgebra::DVector::from_column_slice(&[1.0, 20.0, 5.0, 1.0, 0.5, 0.1]);
    c.bench_function("dynamics/ur5e_tick", |b| {
        b.iter(|| {
            let q = black_box(&q);
            let qd = black_box(&qd);
            let k = arm.kinematics(q);
            let tip = &k.poses.tip;
            let j = arm.jacobian_at(&k);
            let a = arm.jdot_qd_at(&k, qd);
            let h = arm.mass_matrix_at(&k);
            let bias = arm.bias_at(&k, qd, &g);
            let chol = h.cholesky().unwrap();
            let mobility = &j * chol.solve(&j.transpose());
            let qdd = chol.solve(&(&tau - bias));
            (tip.1.x, a[0], mobility[(0, 0)], qdd[0])
        })
    });
}

criterion_group!(benches, bench, dynamics);
criterion_main!(benches);
