# The uncertainty study of section 7.4.1 (7-36) on the 1-DOF force loop:
# tasks/force_robustness.task pressed on a 1e4 N/m wall by a 1 kg mass, the
# controller's estimates swept over k^_E / k_E in [1/4, 4] (log-uniform) and
# m^ / m in [2/3, 3/2].
#
#   taskframe batch tasks/force_robustness.yaml --html force.html
#
# The task declares the chapter's bound `within x2` on k_E, over which lint
# proves the sampled loop stable (TF0503) and a bias feasible (TF0504); the
# sweep goes beyond it (each case outside the bound is a TF0506, simulated
# anyway). The chapter predicts the two edges of the region: an
# underestimated k_E raises the effective bandwidth and lowers the damping
# (the force rings past 12 N), an overestimated one is sluggish (the force
# has not reached 9 N when `hold` begins).
seed: 736
cases:
  - task: force_robustness.task
    label: robustness (random)
    sweep:
      random:
        samples: 200
        params:
          environment.wall.stiffness.estimate: { log_uniform: [2.5e3 N/m, 4e4 N/m] }
          plant.model.mass: { uniform: [0.6667 kg, 1.5 kg] }
    expect: any

  # the same plane on a grid: the HTML report draws it as a heat map
  - task: force_robustness.task
    label: robustness (grid)
    sweep:
      grid:
        environment.wall.stiffness.estimate: [2500 N/m, 3969 N/m, 6300 N/m, 1e4 N/m, 15874 N/m, 25198 N/m, 4e4 N/m]
        plant.model.mass: [0.6667 kg, 0.8165 kg, 1 kg, 1.2247 kg, 1.5 kg]
    expect: any
