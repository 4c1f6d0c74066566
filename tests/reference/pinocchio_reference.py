#!/usr/bin/env python3
"""Reference values for src/dynamics/tests.rs, from Pinocchio (an
independent implementation of the same algorithms): the UR5e of
robots/ur5e.urdf or the Panda of robots/panda.urdf at one state. Run with
`pip install pin` (Pinocchio 4.1.0 gave the committed numbers):
python3 tests/reference/pinocchio_reference.py [ur5e|panda]
"""
import os
import numpy as np
import pinocchio as pin

here = os.path.dirname(os.path.abspath(__file__))
import sys

robot = sys.argv[1] if len(sys.argv) > 1 else "ur5e"
urdf, tip, q, qd, qdd = {
    "ur5e": ("ur5e.urdf", "tool0", [0.3, -1.2, 1.0, -0.5, 0.8, 0.2],
             [0.5, -0.4, 0.9, 1.2, -0.7, 2.0], [1.0, -0.5, 0.3, 2.0, -1.5, 0.7]),
    "panda": ("panda.urdf", "panda_link8", [0.1, -0.5, 0.3, -2.0, 0.4, 1.5, 0.7],
              [0.5, -0.4, 0.9, 1.2, -0.7, 2.0, -1.1], [1.0, -0.5, 0.3, 2.0, -1.5, 0.7, 0.4]),
}[robot]
q, qd, qdd = np.array(q), np.array(qd), np.array(qdd)
model = pin.buildModelFromUrdf(os.path.join(here, "..", "..", "robots", urdf))
model.gravity.linear = np.array([0.0, 0.0, -9.81])
data = model.createData()
tool = model.getFrameId(tip)

H = pin.crba(model, data, q)
H = np.triu(H) + np.triu(H, 1).T
g = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
tau = pin.rnea(model, data, q, qd, qdd)
pin.computeJointJacobians(model, data, q)
pin.updateFramePlacements(model, data)
J = pin.getFrameJacobian(model, data, tool, pin.LOCAL_WORLD_ALIGNED)
pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
pin.updateFramePlacements(model, data)
a = pin.getFrameClassicalAcceleration(model, data, tool, pin.LOCAL_WORLD_ALIGNED)
tip = data.oMf[tool].translation


def rust(name, m):
    m = np.atleast_2d(m)
    rows = ",\n    ".join("[" + ", ".join(f"{float(x)!r}" for x in r) + "]" for r in m)
    print(f"const {name}: [[f64; {m.shape[1]}]; {m.shape[0]}] = [\n    {rows},\n];")


print(f"// Pinocchio {pin.__version__}, robots/{urdf}, q = {q.tolist()}, q' = {qd.tolist()}, q'' = {qdd.tolist()}, g = -9.81 z")
rust("H", H)
rust("GRAVITY", g)
rust("TAU", tau)
# Pinocchio's rows are [v; w], as ours
rust("JACOBIAN", J)
rust("JDOT_QD", np.concatenate([a.linear, a.angular]))
rust("TIP", tip)
