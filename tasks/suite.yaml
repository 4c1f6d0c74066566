# The example suite: every example task once, expecting pass, and the
# negative controls, each expecting the failure it exists to show.
#
#   taskframe batch tasks/suite.yaml --junit r.xml --json r.json --html r.html
#
# Paths are relative to this file.
seed: 1
cases:
  - task: .                 # every *.task in this directory (and below), once each
    expect: pass

  # pure position control jams the peg against the chamfer: the lateral force
  # during the insertion exceeds the tool's 10 N limit (Fig. 7-7 without Σ_force)
  - task: ../tests/negative/peg_position_control.task
    label: negative controls
    expect: { fail: expectation "max |fx| < 10 N" }

  # about 1 N axially cannot hold the thread torque: the bit cams out and the
  # drive phase times out with the screw unseated
  - task: ../tests/negative/screw_no_bias.task
    label: negative controls
    expect: { fail: timeout }

  # k̂_E a quarter of k_E raises the force loop's bandwidth fourfold (7-19):
  # at 1 kHz the response rings above its 12 N bound
  - task: ../tests/negative/force_loop_underestimated.task
    label: negative controls
    expect: { fail: expectation "max fz < 12 N" }

  # a drawer pulled by position control along a path 2° off its guide: the
  # lateral force grows as K s sin 2° and aborts at 20 N after about 110 mm
  - task: ../tests/negative/drawer_position_control.task
    label: negative controls
    expect: { fail: abort }

  # a door pulled along a straight line: the handle's arc leaves the line by
  # r (1 − cos θ) and the radial force aborts at 30 N after about 7°
  - task: ../tests/negative/door_straight_pull.task
    label: negative controls
    expect: { fail: abort }

  # a UR5e pressing 350 N 0.61 m in front of its shoulder: wrist 1 (28 N·m)
  # and the shoulder lift (150 N·m) cannot hold it (TF0504); simulated, wrist
  # 1 saturates and gives way at about 300 N
  - task: ../tests/negative/ur5e_heavy_press.task
    label: negative controls
    expect: { fail: expectation "final fz > 345 N" }

  # the Panda's screw at 0.5 rev/s: joint 7 turns the bit past its 2.61 rad/s
  # limit, and the robot's protective stop ends the drive
  - task: ../tests/negative/panda_screw_too_fast.task
    label: negative controls
    expect: { fail: protective_stop }

  # ur5e_peg with the arm 2 % heavier than the controller's model: the tilts'
  # stiff-limit torque law has no torque feedback, the flange turns under the
  # gravity error until the peg wedges, and the abort fires
  - task: ../tests/negative/ur5e_peg_gravity_error.task
    label: negative controls
    expect: { fail: abort }
