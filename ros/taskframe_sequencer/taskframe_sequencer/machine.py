"""The decision logic of the taskframe sequencer, without ROS.

A ``taskframe/sequence/1`` file (``taskframe export --target ros2-admittance``
or ``cartesian-controllers``) lists the frames, the start pose and, per phase,
its control frame, setpoints and exits. This module decides, tick by tick,
which phase runs, exactly as taskframe's simulator does
(``src/sim/machine.rs``):

* every exit is decided at every tick; the phase's aborts first, then its
  guards in order, then its timeout (``t - t_enter >= after``);
* a condition with a dwell (``for``) fires at the first tick it has held at
  every tick since a tick at least that long ago;
* entering a phase resets its clock, its dwell tracking and the travelled
  distance, and the new phase's exits are decided at the same instant; more
  entries at one instant than there are phases are guards that cycle, which
  ends the sequence in ``fail``.

Signals are what the conditions read, in the phase's control frame: the
wrench the environment exerts on the tool (an F/T sensor's sign), the tool's
twist, its position and rotation from the frame's ``reference``, the phase
time, the time, the path length since the phase began, and the parts'
joints (a slider's travel, a hinge's angle). :func:`joint_value` computes a
joint from the TCP with the geometry the sequence's ``joints`` give.

Pure Python (the standard library): ``test/replay.py`` drives it from a
taskframe trace, and ``tests/sequencer.rs`` checks it against taskframe's own
phase machine on every example that exports to a ROS target.
"""

import json
import math

SCHEMA = "taskframe/sequence/1"


class SequenceError(Exception):
    """A sequence file this module cannot run."""


def load(path):
    """A sequence from a YAML (needs PyYAML, which ROS 2 ships) or JSON file."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    if path.endswith(".json"):
        data = json.loads(text)
    else:
        import yaml  # ROS 2 depends on PyYAML

        data = yaml.safe_load(text)
    return Sequence(data)


# --- small linear algebra on 3-vectors and 3x3 matrices (lists) ------------


def quat_to_matrix(q):
    """The rotation matrix of a unit quaternion [x, y, z, w] (rows)."""
    x, y, z, w = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def mat_vec(m, v):
    return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)]


def mat_t_vec(m, v):
    """mᵀ v."""
    return [sum(m[k][i] * v[k] for k in range(3)) for i in range(3)]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def norm(a):
    return math.sqrt(dot(a, a))


# --- the sequence ----------------------------------------------------------


class Frame:
    """A static compliance frame: its axes in the base (R, columns) and the
    point positions are measured from."""

    def __init__(self, f):
        self.id = f["id"]
        self.name = f["name"]
        self.parent = f["parent"]
        self.rotation = quat_to_matrix(f["rotation"])
        self.reference = list(f["reference"])

    def to_frame(self, v):
        """A base-frame 3-vector in this frame's axes (Rᵀ v)."""
        return mat_t_vec(self.rotation, v)

    def to_base(self, v):
        return mat_vec(self.rotation, v)


class Exit:
    def __init__(self, e, phases):
        self.kind = e["kind"]
        self.text = e["text"]
        self.when = e.get("when")
        self.dwell = float(e.get("for", 0.0) or 0.0)
        self.after = e.get("after")
        to = e["to"]
        if to in ("done", "fail"):
            self.target = to
        elif to in phases:
            self.target = phases.index(to)
        else:
            raise SequenceError(f"exit `{self.text}` goes to an unknown phase `{to}`")


class Phase:
    def __init__(self, p, phases, frames):
        self.name = p["name"]
        self.parameters = p.get("parameters")
        if p["control_frame"] not in frames:
            raise SequenceError(
                f"phase `{self.name}`: its control frame `{p['control_frame']}` is not in `frames`"
                " (a frame that turns with the tool is not replayed here)"
            )
        self.frame = frames[p["control_frame"]]
        self.compliant = list(p["compliant"])
        self.wrench = list(p["wrench"])
        self.twist = list(p["twist"])
        self.wrench_ramps = p.get("wrench_ramps") or []
        self.twist_ramps = p.get("twist_ramps") or []
        self.wrench_reference = p.get("wrench_reference")
        self.limits = p.get("limits")
        self.release = Release(p["release"], self.wrench) if p.get("release") else None
        exits = [Exit(e, phases) for e in p["exits"]]
        self.aborts = [e for e in exits if e.kind == "abort"]
        self.guards = [e for e in exits if e.kind == "guard"]
        timeouts = [e for e in exits if e.kind == "timeout"]
        self.timeout = timeouts[0] if timeouts else None

    def setpoints(self, phase_time):
        """(wrench the robot applies, twist) at `phase_time`, ramps evaluated
        (from → to over their duration, then held)."""
        w, v = list(self.wrench), list(self.twist)
        for r in self.wrench_ramps:
            w[r["axis"]] = ramp(r, phase_time)
        for r in self.twist_ramps:
            v[r["axis"]] = ramp(r, phase_time)
        return w, v


class Release:
    """How a phase that ends the task lets go of the part before the
    controller is switched (the sequence's ``release``, taskframe's
    ``export::plan::Release``): the wrench the robot applies ramped linearly
    from the phase's to zero over ``duration`` (the motion axes held), then
    zero until every axis the phase pushed on reads at most ``threshold``,
    for at most ``settle`` more seconds."""

    def __init__(self, r, wrench):
        self.duration = r["duration"]
        self.settle = r["settle"]
        self.threshold = r["threshold"]
        self.wrench = list(wrench)
        self.pushed = [i for i, w in enumerate(wrench) if w != 0]

    def wrench_at(self, t):
        """The wrench the robot applies `t` seconds into the release."""
        d = self.duration
        s = 1.0 if d <= 0 or t >= d else t / d
        return [w + (0.0 - w) * s for w in self.wrench]

    def let_go(self, t, wrench):
        """Whether the controller may be switched `t` seconds into the
        release, `wrench` the sensor's reading in the phase's control frame:
        the ramp is over and every pushed axis reads at most the threshold,
        or the settle time has run out."""
        if t >= self.duration + self.settle:
            return True
        return t >= self.duration and all(abs(wrench[i]) <= self.threshold for i in self.pushed)


def ramp(r, t):
    d = r["duration"]
    if d <= 0 or t >= d:
        return r["to"]
    return r["from"] + (r["to"] - r["from"]) * t / d


class Sequence:
    def __init__(self, data):
        if data.get("schema") != SCHEMA:
            raise SequenceError(f"schema `{data.get('schema')}`, not `{SCHEMA}`")
        self.task = data["task"]
        self.target = data["target"]
        self.base_frame = data["base_frame"]
        frames = {f["id"]: Frame(f) for f in data["frames"] if f["parent"] == data["base_frame"]}
        names = [p["name"] for p in data["phases"]]
        self.phases = [Phase(p, names, frames) for p in data["phases"]]
        self.joints = {j["environment"]: j for j in data.get("joints", [])}
        self.start = data["start"]
        # when the F/T sensor is zeroed: before_first_phase (in free space,
        # by the sequencer) or before_contact (by hand; the task starts in
        # contact). Files written before the field: zeroed by hand.
        self.zero_sensor = data.get("zero_sensor", "before_contact")


def joint_value(joint, tcp, unwrap_from=None):
    """A joint from the TCP's position: a slider's travel (tcp − position)·axis,
    or a hinge's or crank's angle atan2(r·(axis × zero), r·zero), r = tcp − pivot,
    continued from `unwrap_from` (the last value) across ±π."""
    if joint["kind"] == "slider":
        return dot(sub(tcp, joint["position"]), joint["axis"])
    r = sub(tcp, joint["pivot"])
    raw = math.atan2(dot(r, cross(joint["axis"], joint["zero"])), dot(r, joint["zero"]))
    last = joint.get("angle0", 0.0) if unwrap_from is None else unwrap_from
    return raw + 2 * math.pi * round((last - raw) / (2 * math.pi))


# --- signals and conditions -------------------------------------------------


class Signals:
    """What the conditions read at one tick, in a phase's control frame."""

    def __init__(self, position, twist, wrench, phase_time, time, distance, joints):
        self.position = position  # [x, y, z, rx, ry, rz] from the frame's reference
        self.twist = twist
        self.wrench = wrench
        self.phase_time = phase_time
        self.time = time
        self.distance = distance
        self.joints = joints  # environment index -> (angle, travel)

    def value(self, s):
        kind = s["kind"]
        pick = {"position": self.position, "velocity": self.twist, "wrench": self.wrench}
        if kind == "axis":
            v = pick[s["var"]][s["axis"]]
            return abs(v) if s.get("abs") else v
        if kind == "norm":
            v = pick[s["var"]]
            k = s["first_axis"]
            return math.sqrt(sum(v[k + i] ** 2 for i in range(3)))
        if kind == "phase_time":
            return self.phase_time
        if kind == "time":
            return self.time
        if kind == "distance":
            return self.distance
        if kind == "joint":
            angle, travel = self.joints.get(s["environment"], (math.nan, math.nan))
            return angle if s["quantity"] == "angle" else travel
        raise SequenceError(f"unknown signal `{kind}`")


def compare(x, cmp, v):
    return {"lt": x < v, "le": x <= v, "gt": x > v, "ge": x >= v}[cmp]


def holds(c, sig):
    op = c["op"]
    if op == "compare":
        return compare(sig.value(c["signal"]), c["cmp"], c["value"])
    if op == "and":
        return all(holds(x, sig) for x in c["all"])
    if op == "or":
        return any(holds(x, sig) for x in c["any"])
    raise SequenceError(f"unknown condition `{op}`")


# --- the phase machine ------------------------------------------------------


class PhaseMachine:
    """Which phase runs, since when, and where its exits send it."""

    def __init__(self, sequence):
        self.seq = sequence
        self.phase = 0
        self.t_enter = 0.0
        self.entries = [(0, 0.0)]
        self.held = {}
        self.ending = None  # ("done", text) or ("fail", reason)

    @property
    def current(self):
        return self.seq.phases[self.phase]

    def _fires(self, key, ex, sig, t):
        if not holds(ex.when, sig):
            self.held.pop(key, None)
            return False
        since = self.held.setdefault(key, t)
        return t - since >= ex.dwell - 1e-12

    def next(self, sig, t):
        """Decide at time `t` on the current phase's signals `sig`: None to
        stay, else the index of the phase entered, or "done" / "fail"
        (then `ending` says why)."""
        p = self.current
        abort = guard = None
        for i, a in enumerate(p.aborts):
            if self._fires(("abort", i), a, sig, t) and abort is None:
                abort = a
        for i, g in enumerate(p.guards):
            if self._fires(("guard", i), g, sig, t) and guard is None:
                guard = g
        if abort is not None:
            target, reason = abort.target, f"abort `{abort.text}`"
        elif guard is not None:
            target, reason = guard.target, f"`{guard.text}`"
        elif p.timeout is not None and t - self.t_enter >= p.timeout.after - 1e-12:
            target, reason = p.timeout.target, f"timeout of phase `{p.name}`"
        else:
            return None
        if target == "done":
            self.ending = ("done", reason)
            return "done"
        if target == "fail":
            self.ending = ("fail", reason)
            return "fail"
        same_instant = 0
        for _, te in reversed(self.entries):
            if te != t:
                break
            same_instant += 1
        if same_instant > len(self.seq.phases):
            self.ending = ("fail", f"the phases' guards cycle at t = {t} s")
            return "fail"
        self.phase = target
        self.t_enter = t
        self.held = {}
        self.entries.append((target, t))
        return target
