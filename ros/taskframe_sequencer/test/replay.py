#!/usr/bin/env python3
"""Drive the sequencer's phase machine from a taskframe trace.

    replay.py SEQUENCE.(json|yaml) TRACE.csv

TRACE is `taskframe run TASK --trace TRACE.csv` (or `--as TARGET`): per tick
the time, the phase taskframe ran, the tool's position and rotation (world,
the rotation from the start as a rotation vector), its twist and the sensed
wrench in that phase's control frame, and each part's joint
(`NAME.angle[rad]`, `NAME.travel[m]`). The machine reads each tick's signals
in the phase *it* is in (the trace's vectors turned through the sequence's
frames when the two differ), so its decisions are its own, and prints them
as JSON: the phases entered with their times, and the ending. It also
prints, per joint the sequence names, the largest difference between the
joint computed from the TCP with the sequence's geometry and the trace's
(what a sequencer on a robot computes against what the part did).
"""

import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from taskframe_sequencer import machine  # noqa: E402


def rotvec_matrix(r):
    theta = machine.norm(r)
    if theta < 1e-15:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    k = [x / theta for x in r]
    c, s, v = math.cos(theta), math.sin(theta), 1 - math.cos(theta)
    x, y, z = k
    return [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]


def main(seq_path, trace_path):
    seq = machine.load(seq_path)
    names = [p.name for p in seq.phases]
    with open(trace_path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if len(rows) < 2:
        raise SystemExit("the trace has fewer than two ticks")
    period = float(rows[1]["t[s]"]) - float(rows[0]["t[s]"])
    joint_cols = {}
    for j, spec in seq.joints.items():
        joint_cols[j] = (f"{spec['name']}.angle[rad]", f"{spec['name']}.travel[m]")
    m = machine.PhaseMachine(seq)
    distance, last_p = 0.0, None
    joint_gap = {spec["name"]: 0.0 for spec in seq.joints.values()}
    unwrapped = {}
    for row in rows:
        t = float(row["t[s]"])
        row_phase = names.index(row["phase"])
        p = [float(row[k]) for k in ("x[m]", "y[m]", "z[m]")]
        rot = [float(row[k]) for k in ("rx[rad]", "ry[rad]", "rz[rad]")]
        twist_row = [float(row[k]) for k in ("vx[m/s]", "vy[m/s]", "vz[m/s]", "wx[rad/s]", "wy[rad/s]", "wz[rad/s]")]
        wrench_row = [float(row[k]) for k in ("fx[N]", "fy[N]", "fz[N]", "tx[N*m]", "ty[N*m]", "tz[N*m]")]
        if last_p is not None:
            distance += machine.norm(machine.sub(p, last_p))
        last_p = p
        joints = {}
        for j, (ca, ct) in joint_cols.items():
            joints[j] = (float(row[ca]), float(row[ct]))
            spec = seq.joints[j]
            computed = machine.joint_value(spec, p, unwrapped.get(j))
            unwrapped[j] = computed
            measured = joints[j][1] if spec["kind"] == "slider" else joints[j][0]
            joint_gap[spec["name"]] = max(joint_gap[spec["name"]], abs(computed - measured))
        # the trace's vectors are in its phase's frame; to the base, then to ours
        src = seq.phases[row_phase].frame
        base = lambda v: src.to_base(v[:3]) + src.to_base(v[3:])  # noqa: E731
        twist_b, wrench_b = base(twist_row), base(wrench_row)
        while True:
            fr = m.current.frame
            sig = machine.Signals(
                position=fr.to_frame(machine.sub(p, fr.reference)) + fr.to_frame(rot),
                twist=fr.to_frame(twist_b[:3]) + fr.to_frame(twist_b[3:]),
                wrench=fr.to_frame(wrench_b[:3]) + fr.to_frame(wrench_b[3:]),
                phase_time=round((t - m.t_enter) / period) * period,
                time=t,
                distance=distance,
                joints=joints,
            )
            decided = m.next(sig, t)
            if decided is None:
                break
            if decided in ("done", "fail"):
                break
            distance = 0.0
        if m.ending is not None:
            break
    out = {
        "entries": [[names[i], te] for i, te in m.entries],
        "ending": m.ending[0] if m.ending else "running",
        "reason": m.ending[1] if m.ending else None,
        "joint_gap": joint_gap,
    }
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2])
