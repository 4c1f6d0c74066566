# Whitney's wedging and jamming (1982) mapped by simulation: the position-
# driven peg of tasks/peg_jamming.task in its RCC wrist, over the friction
# between peg and hole, the peg's initial tilt and its lateral offset.
#
#   taskframe batch tasks/peg_jamming.yaml --html jam.html --json jam.json
#
# What to expect (c = (D - d)/D = 0.0099, d = 10 mm, the wrist's rocking
# stiffness K = 30 N*m/rad about the peg's tip, the abort at 50 N):
# - wedging: a peg tilted by theta meets the bore's far wall at the depth
#   l = c d / theta; the two contacts' friction cones overlap when l < mu d,
#   i.e. theta > c / mu, and only then can the peg wedge;
# - two-point jamming: deeper in two-point contact the bore straightens the
#   peg to c D / l and the wrist pushes back with M = K (theta - c D / l);
#   the contacts then carry N = M / l each and the push needed, about 2 mu N,
#   peaks at mu K theta^2 / (2 c D), above the abort at a large tilt even
#   where mu is small;
# - chamfer jamming: the chamfer must push the tip over by |x0| - (D - d)/2
#   against the wrist's 24 N/mm, which on a 45 degree face takes (1 + mu) /
#   (1 - mu) times that lateral force.
# tests/batch.rs checks the map against all three: every case passes where
# none can act and fails where one must (beyond twice the wedging tilt, or a
# jamming push well above the abort).
seed: 1982
cases:
  - task: peg_jamming.task
    label: peg jamming
    sweep:
      random:
        samples: 240
        params:
          environment.hole.friction: { uniform: [0.05, 0.6] }
          tool.peg.orientation[1]: { uniform: [0 deg, 4 deg] }
          tool.peg.start[0]: { uniform: [-0.8 mm, 0.8 mm] }
    expect: any            # a map, not a test: every outcome but an error is data
