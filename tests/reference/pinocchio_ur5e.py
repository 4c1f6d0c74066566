#!/usr/bin/env python3
"""Reference values for src/dynamics/reference.rs, from Pinocchio (an
independent implementation of the same algorithms): the UR5e of
robots/ur5e.urdf at one state. Run with `pip install pin` (Pinocchio 4.1.0
gave the committed numbers): python3 tests/reference/pinocchio_ur5e.py
"""
import os
import numpy as np
import pinocchio as pin

here = os.path.dirname(os.path.abspath(__file__))
model = pin.buildModelFromUrdf(os.path.join(here, "..", "..", "robots", "ur5e.urdf"))
model.gravity.linear = np.array([0.0, 0.0, -9.81])
data = model.createData()
q = np.array([0.3, -1.2, 1.0, -0.5, 0.8, 0.2])
qd = np.array([0.5, -0.4, 0.9, 1.2, -0.7, 2.0])
qdd = np.array([1.0, -0.5, 0.3, 2.0, -1.5, 0.7])
tool = model.getFrameId("tool0")

H = pin.crba(model, data, q)
H = np.triu(H) + np.triu(H, 1).T
g = pin.rnea(model, data, q, np.zeros(6), np.zeros(6))
tau = pin.rnea(model, data, q, qd, qdd)
pin.computeJointJacobians(model, data, q)
pin.updateFramePlacements(model, data)
J = pin.getFrameJacobian(model, data, tool, pin.LOCAL_WORLD_ALIGNED)
pin.forwardKinematics(model, data, q, qd, np.zeros(6))
pin.updateFramePlacements(model, data)
a = pin.getFrameClassicalAcceleration(model, data, tool, pin.LOCAL_WORLD_ALIGNED)
tip = data.oMf[tool].translation


def rust(name, m):
    m = np.atleast_2d(m)
    rows = ",\n    ".join("[" + ", ".join(f"{float(x)!r}" for x in r) + "]" for r in m)
    print(f"const {name}: [[f64; {m.shape[1]}]; {m.shape[0]}] = [\n    {rows},\n];")


print(f"// Pinocchio {pin.__version__}, robots/ur5e.urdf, q = {q.tolist()}, q' = {qd.tolist()}, q'' = {qdd.tolist()}, g = -9.81 z")
rust("H", H)
rust("GRAVITY", g)
rust("TAU", tau)
# Pinocchio's rows are [v; w], as ours
rust("JACOBIAN", J)
rust("JDOT_QD", np.concatenate([a.linear, a.angular]))
rust("TIP", tip)
