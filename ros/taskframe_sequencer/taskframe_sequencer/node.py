"""The ROS 2 node that runs a `taskframe/sequence/1` file.

    ros2 run taskframe_sequencer sequencer --ros-args \\
        -p sequence:=/path/to/TASK_sequence.yaml -p controller:=admittance_controller

Per phase it loads the phase's parameter file into the running controller
(its `set_parameters` service), publishes the phase's force reference (the
ros2 admittance controller's `~/wrench_reference`, the FZI compliance
controller's `target_wrench`) with its ramps, moves the FZI controller's
`target_frame` at the phase's twist, and decides the phase's exits every
cycle with :mod:`taskframe_sequencer.machine` (the decision logic
`tests/sequencer.rs` checks against taskframe's own phase machine) on the
F/T sensor's wrench and the TCP's pose from TF, in the phase's control frame.
On `fail` it zeroes the force reference and stops. On `done`, a phase that
pushes first lets go (the sequence's `release`): it ramps the force reference
to zero, holds zero until the pushed axes read below the release's threshold
(or its settle time runs out), and only then stops, so the controller switch
does not come at the full setpoint.

The ros2 admittance controller follows its joint-space reference on the
motion axes; this node does not compute one (that needs the robot's inverse
kinematics): with `ros2-admittance` the motion axes hold the reference the
controller has, or the one a trajectory node publishes to it.

Not run here: taskframe's CI has no ROS 2 distribution. What runs in CI is
the machine, on taskframe's traces.
"""

import math

import rclpy
import yaml
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import Trigger
from rclpy.node import Node
from tf2_ros import Buffer, TransformListener

from . import machine


def _param_value(v):
    pv = ParameterValue()
    if isinstance(v, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, v
    elif isinstance(v, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, v
    elif isinstance(v, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, v
    elif isinstance(v, str):
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, v
    elif isinstance(v, list) and all(isinstance(x, bool) for x in v):
        pv.type, pv.bool_array_value = ParameterType.PARAMETER_BOOL_ARRAY, v
    elif isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
        pv.type, pv.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, [float(x) for x in v]
    elif isinstance(v, list):
        pv.type, pv.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, [str(x) for x in v]
    else:
        raise machine.SequenceError(f"parameter value {v!r} has no ROS type")
    return pv


def flatten(prefix, d, out):
    """A parameter file's nested mapping as ROS's dotted names."""
    for k, v in d.items():
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            flatten(name, v, out)
        else:
            out.append((name, v))
    return out


def quat_rotvec(q):
    """The rotation vector of a unit quaternion [x, y, z, w]."""
    x, y, z, w = q
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-15:
        return [0.0, 0.0, 0.0]
    angle = 2 * math.atan2(s, w)
    return [angle * x / s, angle * y / s, angle * z / s]


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]


def quat_conj(q):
    return [-q[0], -q[1], -q[2], q[3]]


class Sequencer(Node):
    def __init__(self):
        super().__init__("taskframe_sequencer")
        path = self.declare_parameter("sequence", "").value
        self.controller = self.declare_parameter("controller", "admittance_controller").value
        self.tip = self.declare_parameter("tip", "tool0").value
        rate = self.declare_parameter("rate", 500.0).value
        wrench_topic = self.declare_parameter("wrench_topic", "/force_torque_sensor_broadcaster/wrench").value
        # the driver's service that zeroes the F/T sensor (ur_robot_driver's
        # io_and_status_controller; empty: never called)
        zero_service = self.declare_parameter("zero_service", "/io_and_status_controller/zero_ftsensor").value
        self.seq = machine.load(path)
        self.base = self.seq.base_frame
        self.dir = path.rsplit("/", 1)[0] if "/" in path else "."
        self.m = machine.PhaseMachine(self.seq)
        self.period = 1.0 / rate
        self.tf = Buffer()
        self.listener = TransformListener(self.tf, self)
        self.wrench = None
        self.create_subscription(WrenchStamped, wrench_topic, self.on_wrench, 10)
        fzi = self.seq.target == "cartesian-controllers"
        self.wrench_pub = self.create_publisher(
            WrenchStamped, f"/{self.controller}/target_wrench" if fzi else f"/{self.controller}/wrench_reference", 10
        )
        self.frame_pub = self.create_publisher(PoseStamped, f"/{self.controller}/target_frame", 10) if fzi else None
        self.params = self.create_client(SetParameters, f"/{self.controller}/set_parameters")
        self.t0 = None
        self.q_start = self.seq.start["rotation"]
        self.distance, self.last_p, self.unwrapped = 0.0, None, {}
        self.target_p = None
        # the instant `done` was reached by a phase that lets go (its release)
        self.release_t0 = None
        self.ref_frame = None
        self.zero_sensor(zero_service)
        self.enter(0)
        self.timer = self.create_timer(self.period, self.tick)

    def zero_sensor(self, service):
        """Zero the F/T sensor before the first phase, which is in free space;
        a task that starts in contact must have been zeroed by hand (TF1007)."""
        if self.seq.zero_sensor != "before_first_phase":
            self.get_logger().warn(
                "the task starts in contact: zero the F/T sensor by hand in free space before the tool is brought to the start"
            )
            return
        if not service:
            return
        client = self.create_client(Trigger, service)
        if not client.wait_for_service(timeout_sec=2.0):
            raise RuntimeError(f"{service} is not available: the F/T sensor cannot be zeroed before the first phase")
        future = client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(self, future, timeout_sec=2.0)
        result = future.result()
        if result is None or not result.success:
            raise RuntimeError(f"{service} did not zero the F/T sensor")

    def on_wrench(self, msg):
        self.wrench = msg

    def enter(self, k):
        """Load phase k's parameter file into the controller."""
        ph = self.seq.phases[k]
        with open(f"{self.dir}/{ph.parameters}", encoding="utf-8") as f:
            data = yaml.safe_load(f)
        node = next(iter(data.values()))["ros__parameters"]
        # the frame the controller reads its force reference in: ros2's
        # ft_sensor.frame.id, FZI's end_effector_link (hand_frame_control)
        self.ref_frame = node.get("ft_sensor", {}).get("frame", {}).get("id") or node.get(
            "end_effector_link"
        )
        req = SetParameters.Request()
        req.parameters = [Parameter(name=n, value=_param_value(v)) for n, v in flatten("", node, [])]
        self.params.call_async(req)
        self.get_logger().info(f"phase `{ph.name}`")
        self.distance = 0.0

    def lookup(self, frame):
        tr = self.tf.lookup_transform(self.base, frame, rclpy.time.Time())
        t, r = tr.transform.translation, tr.transform.rotation
        return [t.x, t.y, t.z], [r.x, r.y, r.z, r.w]

    def tick(self):
        if self.wrench is None:
            return
        try:
            p, q = self.lookup(self.tip)
            _, qs = self.lookup(self.wrench.header.frame_id)
        except Exception as e:  # TF not ready yet
            self.get_logger().warn(f"waiting for TF: {e}", throttle_duration_sec=2.0)
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        if self.t0 is None:
            self.t0 = now
        t = round((now - self.t0) / self.period) * self.period
        if self.last_p is not None:
            self.distance += machine.norm(machine.sub(p, self.last_p))
        v = [(a - b) / self.period for a, b in zip(p, self.last_p)] if self.last_p else [0.0] * 3
        self.last_p = p
        rot = quat_rotvec(quat_mul(q, quat_conj(self.q_start)))
        # the sensor's wrench in the base: its force and torque turned by the sensor's rotation
        ws = machine.quat_to_matrix(qs)
        f, tq = self.wrench.wrench.force, self.wrench.wrench.torque
        f_b = machine.mat_vec(ws, [f.x, f.y, f.z])
        t_b = machine.mat_vec(ws, [tq.x, tq.y, tq.z])
        joints = {}
        for j, spec in self.seq.joints.items():
            value = machine.joint_value(spec, p, self.unwrapped.get(j))
            self.unwrapped[j] = value
            joints[j] = (value, math.nan) if spec["kind"] != "slider" else (math.nan, value)
        if self.release_t0 is not None:
            # letting go: the ramped reference until the force has died
            fr, rel = self.m.current.frame, self.m.current.release
            into = t - self.release_t0
            if rel.let_go(into, fr.to_frame(f_b) + fr.to_frame(t_b)):
                self.finish()
                return
            self.publish_wrench(fr, rel.wrench_at(into))
            return
        while True:
            fr = self.m.current.frame
            sig = machine.Signals(
                position=fr.to_frame(machine.sub(p, fr.reference)) + fr.to_frame(rot),
                twist=fr.to_frame(v) + [0.0, 0.0, 0.0],
                wrench=fr.to_frame(f_b) + fr.to_frame(t_b),
                phase_time=round((t - self.m.t_enter) / self.period) * self.period,
                time=t,
                distance=self.distance,
                joints=joints,
            )
            decided = self.m.next(sig, t)
            if decided is None:
                break
            if decided == "done" and self.m.current.release is not None:
                self.release_t0 = t
                self.publish_wrench(self.m.current.frame, self.m.current.release.wrench_at(0.0))
                return
            if decided in ("done", "fail"):
                self.finish()
                return
            self.enter(decided)
        self.publish(t, p)

    def publish(self, t, p):
        ph = self.m.current
        w, twist = ph.setpoints(t - self.m.t_enter)
        fr = ph.frame
        msg = self.publish_wrench(fr, w)
        if self.frame_pub is not None:
            if self.target_p is None:
                self.target_p = list(p)
            step = fr.to_base(twist[:3])
            self.target_p = [a + b * self.period for a, b in zip(self.target_p, step)]
            pose = PoseStamped()
            pose.header = msg.header
            pose.header.frame_id = self.base
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = self.target_p
            x, y, z, qw = self.seq.start["rotation"]
            pose.pose.orientation.x, pose.pose.orientation.y = x, y
            pose.pose.orientation.z, pose.pose.orientation.w = z, qw
            self.frame_pub.publish(pose)

    def publish_wrench(self, fr, w):
        """Publish `w` (what the robot applies, control frame `fr`) as the
        controller's force reference; returns the message."""
        msg = WrenchStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = fr.id
        if self.ref_frame:
            # the phase's wrench (control frame, ramps evaluated) in the
            # reference frame's axes now: fixed in the world as the tool turns
            # (the sequence's `wrench_reference` is this at the start)
            _, qr = self.lookup(self.ref_frame)
            r = machine.quat_to_matrix(qr)
            w = machine.mat_t_vec(r, fr.to_base(w[:3])) + machine.mat_t_vec(r, fr.to_base(w[3:]))
            msg.header.frame_id = self.ref_frame
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = w[:3]
        msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = w[3:]
        self.wrench_pub.publish(msg)
        return msg

    def finish(self):
        kind, reason = self.m.ending
        msg = WrenchStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.m.current.frame.id
        self.wrench_pub.publish(msg)
        log = self.get_logger().info if kind == "done" else self.get_logger().error
        log(f"sequence `{self.seq.task}`: {kind} ({reason})")
        self.timer.cancel()
        raise SystemExit(0 if kind == "done" else 1)


def main():
    rclpy.init()
    node = Sequencer()
    try:
        rclpy.spin(node)
    except SystemExit as e:
        code = e.code
    else:
        code = 0
    node.destroy_node()
    rclpy.shutdown()
    return code
