# Peg insertion (tasks/peg_insertion.task) over what a cell does not control
# exactly: the lateral misalignment of the peg when the approach starts, the
# friction between peg and hole, and the clearance (the hole's diameter; the
# peg's is 10 mm). 200 random cases map where insertion still succeeds.
#
#   taskframe batch tasks/peg_sweep.yaml --html peg.html --json peg.json
#
# What to expect, from the geometry: the 1 mm chamfer of a 10.1 mm hole
# catches a 10 mm peg only if |x0| < 1.05 mm (half the clearance plus the
# chamfer); beyond it the peg's bottom face lands on the part's outer edge
# and the insertion fails. Inside, the peg slides in, except where the hole
# is tight and rough: on the chamfer the insert phase's torque servo (tx = ty
# = 0 about the tip, Fig. 7-2a's assignment, right in the bore) rotates the
# peg to null the chamfer's moment -r fz, and a peg that reaches two-point
# contact tilted by more than the clearance ratio over mu wedges (Whitney
# 1982) and the insert phase times out. tests/batch.rs checks both.
seed: 2026
cases:
  - task: peg_insertion.task
    label: peg sweep
    sweep:
      random:
        samples: 200
        params:
          tool.peg.start[0]: { uniform: [-1.5 mm, 1.5 mm] }
          environment.hole.friction: { uniform: [0.1, 0.6] }
          environment.hole.diameter: { uniform: [10.02 mm, 10.3 mm] }
    expect: any            # a map, not a test: every outcome but an error is data
