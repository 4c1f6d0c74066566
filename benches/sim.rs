//! The runtime (issue 4 targets): one control tick of the Cartesian hybrid
//! controller ≤ 0.5 µs; 10 s of force_1dof ≥ 5,000× real time (≤ 2 ms);
//! 10 s of peg insertion ≥ 500× (≤ 20 ms); two-link tasks ≥ 2,000× (≤ 5 ms).
//! Issue 12: the UR5e peg insertion ≥ 200× real time; the UR5e dynamics and
//! controller ≤ 3 µs per tick. Each task runs as written; its simulated time
//! is in the benchmark's name.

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
        ("ur5e_peg", "tasks/ur5e_peg.task", 0),
        ("ur5e_wiping", "tasks/ur5e_wiping.task", 0),
        ("panda_screw", "tasks/panda_screw.task", 0),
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

/// Issue 12's target: the UR5e's dynamics and its controller per tick
/// ≤ 3 µs. What the simulator does once per control tick on a `plant urdf`
/// arm ([`taskframe::kernel::serial::Tick`]): the tip pose, J, J̇q̇, H (CRBA),
/// C q̇ + g (RNEA) and g(q), the true and the model's mobility J H⁻¹ Jᵀ, the
/// forward dynamics under the held torques; then the phase's hybrid law
/// (7-19) and its (7-34) torques.
fn dynamics(c: &mut Criterion) {
    use taskframe::dynamics::snapshot::JointVector;
    use taskframe::kernel::serial::{Tick, TickModel};
    let a = artifact("tasks/ur5e_peg.task");
    let taskframe::model::spec::PlantSpec::Urdf(u) = &a.plant.spec else {
        panic!("ur5e_peg is a URDF arm")
    };
    let arm = u.chain.clone();
    let q = JointVector::from_fn(|i, _| [0.3, -1.2, 1.0, -0.5, 0.8, 0.2, 0.0][i]);
    let qd = JointVector::from_fn(|i, _| [0.5, -0.4, 0.9, 1.2, -0.7, 2.0, 0.0][i]);
    let model = TickModel {
        masses: (1.05, 0.0),
        masses_hat: (1.0, 0.0),
        viscous: JointVector::zeros(),
        coulomb: JointVector::zeros(),
        gravity: nalgebra::Vector3::new(0.0, 0.0, -9.81),
    };
    // what a tick does: the dynamics at the new state into the tick's storage
    let mut t = Tick::at(&arm, &q, &qd, &model).unwrap();
    c.bench_function("dynamics/ur5e_tick", |b| {
        b.iter(|| {
            t.update(&arm, black_box(&q), black_box(&qd), &model);
            t.mobility[(0, 0)] + t.mobility_hat[(2, 2)]
        })
    });
    let insert = a.phases.iter().find(|p| p.name == "insert").unwrap();
    let mut ctl = control::Controller::new(insert).unwrap();
    let twist = Vector6::new(0.0, 0.0, -0.005, 0.0, 0.0, 0.0);
    let wrench = Vector6::new(0.3, -0.2, 1.0, 0.01, 0.0, 0.0);
    let mut time = 0.0;
    c.bench_function("dynamics/ur5e_tick_with_controller", |b| {
        b.iter(|| {
            time += 1e-3;
            t.update(&arm, black_box(&q), black_box(&qd), &model);
            let m = control::Model {
                mass: 20.0,
                inertia: [1e-3; 3],
                k_hat: 4e7,
                beta: 3.0,
                beta_m: 1.5,
                delta_k: 1.0,
                tip_mobility: Some(t.mobility_hat.fixed_view::<3, 3>(0, 0).into_owned()),
                wrist_compliance: None,
            };
            let cmd = ctl.command(black_box(time), 1e-3, &twist, &wrench, &m);
            let tau = t.end_effector_torque(&cmd.accel, &cmd.force, cmd.force_only, None);
            t.set_torque(tau);
            t.accel(black_box(&wrench)).0[1]
        })
    });
}

/// Issue 30: the target-law simulation (`run --as`) at no less than half
/// the speed of taskframe's own law on the same task, per simulated second
/// (the target samples its servo several times a cycle: 2 kHz under UR's
/// and ros2's laws, `LawKind::servo_ticks`).
fn targets(c: &mut Criterion) {
    let mut g = c.benchmark_group("run_as");
    g.sample_size(10);
    for rel in ["tasks/force_1dof.task", "tasks/ur5e_wiping.task"] {
        let file = driver::read(std::path::Path::new(rel)).unwrap();
        let own = driver::prepare(&file, None, &[]).unwrap().artifact;
        let name = std::path::Path::new(rel)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .to_string();
        g.bench_function(format!("own/{name}"), |b| {
            b.iter(|| driver::simulate(&own, &sim::Options::default(), &mut |_| {}).unwrap())
        });
        for target in [
            taskframe::export::Target::Urscript,
            taskframe::export::Target::Ros2Admittance,
            taskframe::export::Target::CartesianControllers,
        ] {
            let ex = driver::export(&file, None, &[], target, &Default::default()).unwrap();
            let (art, program) = driver::target_program(&ex, target).unwrap();
            g.bench_function(format!("{}/{name}", target.name()), |b| {
                b.iter(|| {
                    driver::simulate_target(&art, &program, &sim::Options::default(), &mut |_| {})
                        .unwrap()
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, dynamics, targets);
criterion_main!(benches);
