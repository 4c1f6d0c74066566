//! URScript for Universal Robots' `force_mode` (the e-Series script manual,
//! SW 5.x: `force_mode(task_frame, selection_vector, wrench, type, limits)`,
//! `force_mode_set_damping`, `force_mode_set_gain_scaling`, `end_force_mode`,
//! `zero_ftsensor`, `get_tcp_force`, `get_actual_tcp_pose`,
//! `get_actual_tcp_speed`, `speedl`, `movel`, `movec`).
//!
//! The program is one `def`: per phase a function that enters force mode
//! (selection 1 = compliant = taskframe's force-controlled axes; the wrench
//! the robot applies, −w_d; `type` 2, the frame as given, re-issued every
//! cycle when the frame moves or a setpoint ramps), runs the phase's motion
//! in a thread (`speedl` at the commanded twist, or the path as `movel` and
//! `movec` moves in the frame), and monitors the exits every control cycle
//! (`sync()`), aborts first, then guards, then the timeout, as the simulator
//! decides them. Signals are read in the phase's frame: `get_tcp_force()`
//! (what the environment exerts on the TCP, taskframe's sign) rotated into
//! it, positions from the frame's reference point.

use super::plan::{
    self, Axes, Exit, ExitKind, JointGeometry, Law, OriginAt, PhasePlan, Plan, cmp_text, list, num,
    rotvec, state_of, target_name,
};
use super::{Output, ident};
use crate::diagnostic::Diagnostic;
use crate::model::artifact::{
    CompiledTask, Condition, ControllerKind, JointQuantity, Segment, Signal,
};
use crate::model::axis::VarKind;
use crate::rules;
use std::collections::BTreeSet;
use std::fmt::Write;

/// UR's documented default of `force_mode_set_damping` (0 … 1).
pub const DAMPING: f64 = 0.005;
/// UR's documented default of `force_mode_set_gain_scaling` (0 … 2).
pub const GAIN_SCALING: f64 = 1.0;
/// Acceleration of `speedl`, `movel` and `movec` [m/s², rad/s²].
pub const ACCEL: f64 = 0.5;
/// How far the TCP may be from the task's start when the program begins \[m\].
pub const START_TOLERANCE: f64 = 0.005;

fn pose(p: [f64; 3], r: [f64; 3]) -> String {
    format!(
        "p[{}, {}, {}, {}, {}, {}]",
        num(p[0]),
        num(p[1]),
        num(p[2]),
        num(r[0]),
        num(r[1]),
        num(r[2])
    )
}

/// What the monitor loop of a phase must compute.
#[derive(Default)]
struct Needs {
    wrench: bool,
    position: bool,
    twist: bool,
    distance: bool,
    time: bool,
    joints: BTreeSet<usize>,
}

fn needs(c: &Condition, n: &mut Needs) {
    for (s, ..) in c.comparisons() {
        match s {
            Signal::Axis { var, .. } | Signal::Norm { var, .. } => match var {
                VarKind::Wrench => n.wrench = true,
                VarKind::Position => n.position = true,
                VarKind::Velocity => n.twist = true,
            },
            Signal::Distance => n.distance = true,
            Signal::Time => n.time = true,
            Signal::PhaseTime => {}
            Signal::Joint { environment, .. } => {
                n.joints.insert(environment.0);
            }
        }
    }
}

fn signal_expr(s: &Signal) -> String {
    let vec = |var: &VarKind| match var {
        VarKind::Wrench => "tf_f",
        VarKind::Position => "tf_x",
        VarKind::Velocity => "tf_v",
    };
    match s {
        Signal::Axis { var, axis, abs } => {
            let e = format!("{}[{axis}]", vec(var));
            if *abs { format!("norm({e})") } else { e }
        }
        Signal::Norm { var, first_axis } => {
            let v = vec(var);
            let k = *first_axis;
            format!("norm([{v}[{k}], {v}[{}], {v}[{}]])", k + 1, k + 2)
        }
        Signal::PhaseTime => "tf_t".into(),
        Signal::Time => "tf_clock".into(),
        Signal::Distance => "tf_dist".into(),
        Signal::Joint {
            environment,
            quantity,
        } => match quantity {
            JointQuantity::Angle => format!("tf_angle_{}", environment.0),
            JointQuantity::Travel => format!("tf_travel_{}", environment.0),
        },
    }
}

fn condition(c: &Condition) -> String {
    match c {
        Condition::Compare {
            signal,
            cmp: c,
            value,
        } => {
            format!("{} {} {}", signal_expr(signal), cmp_text(*c), num(*value))
        }
        Condition::And { all } => {
            let parts: Vec<String> = all.iter().map(|c| format!("({})", condition(c))).collect();
            parts.join(" and ")
        }
        Condition::Or { any } => {
            let parts: Vec<String> = any.iter().map(|c| format!("({})", condition(c))).collect();
            parts.join(" or ")
        }
    }
}

/// Refusals: what URScript's force mode cannot run.
fn check(plan: &Plan, art: &CompiledTask, diags: &mut Vec<Diagnostic>) {
    plan::each_frame(plan, |frame, phases| {
        if !matches!(frame.axes, Axes::Surface) {
            return;
        }
        let mut d = Diagnostic::new(
            rules::EXPORT_MOVING_FRAME,
            frame.span,
            format!(
                "frame `{}` follows a surface's curve, which `force_mode` cannot follow",
                frame.name
            ),
        )
        .primary("its axes turn with the tangent at the contact (Example 7-1)")
        .help("`force_mode` type 3 turns the frame's x along the TCP's motion about the frame's own z, and type 1 points y at a fixed origin; neither is a curve's tangent and normal. Run the phase in a frame fixed in the world, or export to a target that takes a moving frame from the program");
        for ph in phases {
            d = d.label(ph.span, format!("used by phase `{}`", ph.name));
        }
        diags.push(d);
    });
    for ph in &plan.phases {
        if ph.path.is_some() && !matches!(ph.frame.axes, Axes::Fixed(_)) {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_MOVING_FRAME,
                    ph.span,
                    format!("phase `{}` follows a path in a moving frame", ph.name),
                )
                .primary("`movel`/`movec` targets are poses fixed when the phase starts")
                .help("write the path in a frame whose axes are fixed in the world"),
            );
        }
        if ph.path.is_some() && ph.twist.iter().any(|v| *v != 0.0) {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_UNSUPPORTED,
                    ph.span,
                    format!(
                        "phase `{}` follows a path and commands a velocity on another axis",
                        ph.name
                    ),
                )
                .primary("a `movel`/`movec` path cannot be combined with a `speedl` velocity")
                .help("command the other axes at zero speed during the path, or split the phase"),
            );
        }
        if let Law::Impedance { .. } = ph.law {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_UNSUPPORTED,
                    ph.span,
                    format!(
                        "phase `{}` runs impedance control (7-5), which `force_mode` cannot",
                        ph.name
                    ),
                )
                .primary("`force_mode` has no stiffness: an axis is compliant (a force setpoint) or follows the program")
                .help("export it to `ros2-admittance` or `cartesian-controllers`, which take a stiffness per axis, or write the phase as hybrid control with force setpoints"),
            );
        }
        if matches!(
            ph.controller,
            ControllerKind::Sliding | ControllerKind::DynamicImpedance
        ) && !matches!(ph.law, Law::Impedance { .. })
        {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_LAW,
                    ph.span,
                    format!(
                        "phase `{}`: the {} law is exported as UR's force mode",
                        ph.name,
                        if ph.controller == ControllerKind::Sliding {
                            "sliding-mode (7-37)–(7-41)"
                        } else {
                            "dynamic-impedance (7-44)–(7-47)"
                        }
                    ),
                )
                .primary("the robot runs its own force loop on the compliant axes")
                .help("the selection, the wrench and the limits are the phase's; the switching term, its boundary layer and the disturbance bound are not, so the robustness the simulator showed for this law is not carried over: run the task with `controller hybrid` to see the law the robot runs"),
            );
        }
        for e in &ph.exits {
            let Some(c) = &e.when else { continue };
            for (s, ..) in c.comparisons() {
                if let Signal::Joint { environment, .. } = s
                    && plan::joint_geometry(art, environment.0).is_none()
                {
                    diags.push(
                        Diagnostic::new(
                            rules::EXPORT_UNSUPPORTED,
                            e.span,
                            format!(
                                "`{}` cannot be measured on the robot",
                                plan::signal_text(art, &s)
                            ),
                        )
                        .primary("a part's joint is read from the TCP only for a crank, a hinge or a slider")
                        .help("guard on the tool's position or on a force instead"),
                    );
                }
            }
        }
    }
}

/// Write the program; refusals go to `diags`.
pub(super) fn write(plan: &Plan, art: &CompiledTask, diags: &mut Vec<Diagnostic>) -> Vec<Output> {
    check(plan, art, diags);
    let name = ident(&plan.task);
    let mut o = String::new();
    let w = &mut o;
    header(w, plan);
    let _ = writeln!(w, "def tf_{name}():");
    globals(w, plan, art);
    helpers(w);
    for (k, ph) in plan.phases.iter().enumerate() {
        motion_thread(w, k, ph);
        phase_fn(w, plan, art, k, ph);
    }
    main_body(w, plan);
    let _ = writeln!(w, "end");
    vec![Output {
        name: format!("{name}.script"),
        text: o,
    }]
}

fn header(w: &mut String, plan: &Plan) {
    let _ = writeln!(
        w,
        "# Generated by taskframe from {} (task `{}`). Do not edit: change the task and export again.",
        super::plan::comment(&plan.source),
        plan.task
    );
    let _ = writeln!(w, "#");
    let _ = writeln!(
        w,
        "# Conventions (docs/export.md's URScript mapping table has them all):"
    );
    let _ = writeln!(
        w,
        "# - the task's world is the robot's base frame; SI units (m, rad, N, N*m, s)"
    );
    let _ = writeln!(
        w,
        "# - force_mode selection 1 = compliant = an axis taskframe controls in force (sigma = 0)"
    );
    let _ = writeln!(
        w,
        "# - force_mode wrench = what the robot applies = -(the task's wrench, which the environment exerts)"
    );
    let _ = writeln!(
        w,
        "# - get_tcp_force() is what the environment exerts on the TCP: guards read it with the task's sign"
    );
    let _ = writeln!(
        w,
        "# - force_mode_set_damping/gain_scaling are derived from each phase's force_bandwidth and damping"
    );
    let _ = writeln!(
        w,
        "#   over the task's stiffness range, with force mode modelled as a virtual mass (docs/targets.md);"
    );
    let _ = writeln!(
        w,
        "#   UR's defaults in free space. Check them with `taskframe run TASK --as urscript`"
    );
}

fn globals(w: &mut String, plan: &Plan, art: &CompiledTask) {
    let _ = writeln!(w, "  global tf_dt = get_steptime()");
    let _ = writeln!(w, "  global tf_clock = 0");
    let _ = writeln!(w, "  global tf_dist = 0");
    let _ = writeln!(w, "  global tf_frame = p[0, 0, 0, 0, 0, 0]");
    let _ = writeln!(w, "  global tf_twist = [0, 0, 0, 0, 0, 0]");
    let _ = writeln!(w, "  global tf_enter = p[0, 0, 0, 0, 0, 0]");
    match (plan.tcp_length, &plan.tool_name) {
        (Some(l), Some(t)) => {
            let _ = writeln!(
                w,
                "  set_tcp(p[0, 0, {}, 0, 0, 0])  # tool `{t}`: its tip {} m along the flange's z",
                num(l),
                num(l)
            );
        }
        _ => {
            let _ = writeln!(
                w,
                "  # the active TCP must be the tool's tip (the task declares no tool length)"
            );
        }
    }
    let _ = writeln!(
        w,
        "  global tf_start = get_actual_tcp_pose()  # the tool's orientation at the start"
    );
    let _ = writeln!(
        w,
        "  if point_dist(tf_start, {}) > {}:",
        pose(plan.start, rotvec(&plan.start_rotation)),
        num(START_TOLERANCE)
    );
    let _ = writeln!(
        w,
        "    popup(\"taskframe: move the TCP to the task's start [{}, {}, {}] m first\", \"{}\", error=True)",
        num(plan.start[0]),
        num(plan.start[1]),
        num(plan.start[2]),
        plan.task
    );
    let _ = writeln!(w, "    halt");
    let _ = writeln!(w, "  end");
    // the joint helpers first: a global's initialiser calls them
    let joints = tracked_joints(plan, art);
    for &k in &joints {
        match plan::joint_geometry(art, k) {
            Some(JointGeometry::Revolute {
                pivot, axis, zero, ..
            }) => {
                let t = plan::cross(axis, zero);
                let _ = writeln!(
                    w,
                    "  # `{}`: its angle from the zero direction, unwrapped [rad], read from the TCP",
                    art.environments[k].name
                );
                let _ = writeln!(w, "  def tf_joint_raw_{k}():");
                let _ = writeln!(w, "    local q = get_actual_tcp_pose()");
                let _ = writeln!(
                    w,
                    "    local r = [q[0] - {}, q[1] - {}, q[2] - {}]",
                    num(pivot[0]),
                    num(pivot[1]),
                    num(pivot[2])
                );
                let _ = writeln!(
                    w,
                    "    return atan2(r[0] * {} + r[1] * {} + r[2] * {}, r[0] * {} + r[1] * {} + r[2] * {})",
                    num(t[0]),
                    num(t[1]),
                    num(t[2]),
                    num(zero[0]),
                    num(zero[1]),
                    num(zero[2])
                );
                let _ = writeln!(w, "  end");
                let _ = writeln!(w, "  global tf_raw_{k} = tf_joint_raw_{k}()");
                let _ = writeln!(w, "  global tf_angle_{k} = tf_raw_{k}");
            }
            Some(JointGeometry::Slider { position, axis }) => {
                let _ = writeln!(
                    w,
                    "  # `{}`: its travel [m], read from the TCP",
                    art.environments[k].name
                );
                let _ = writeln!(w, "  def tf_joint_travel_{k}():");
                let _ = writeln!(w, "    local q = get_actual_tcp_pose()");
                let _ = writeln!(
                    w,
                    "    return (q[0] - {}) * {} + (q[1] - {}) * {} + (q[2] - {}) * {}",
                    num(position[0]),
                    num(axis[0]),
                    num(position[1]),
                    num(axis[1]),
                    num(position[2]),
                    num(axis[2])
                );
                let _ = writeln!(w, "  end");
                let _ = writeln!(w, "  global tf_travel_{k} = tf_joint_travel_{k}()");
            }
            None => {}
        }
    }
}

/// The parts' joints the program tracks in every phase (unwrapping an angle
/// needs every cycle): those a guard reads or a frame turns with.
fn tracked_joints(plan: &Plan, art: &CompiledTask) -> BTreeSet<usize> {
    let mut joints = BTreeSet::new();
    for ph in &plan.phases {
        let mut n = Needs::default();
        for e in &ph.exits {
            if let Some(c) = &e.when {
                needs(c, &mut n);
            }
        }
        joints.extend(n.joints);
        if let Axes::Revolute { environment, .. } = ph.frame.axes {
            joints.insert(environment);
        }
    }
    joints.retain(|k| plan::joint_geometry(art, *k).is_some());
    joints
}

fn helpers(w: &mut String) {
    w.push_str(
        r#"  # a base-frame 3-vector in the coordinates of frame `f` (R^T v)
  def tf_in(f, v):
    local r = pose_trans(pose_inv(p[0, 0, 0, f[3], f[4], f[5]]), p[v[0], v[1], v[2], 0, 0, 0])
    return [r[0], r[1], r[2]]
  end
  # frame coordinates to the base frame (R v)
  def tf_out(f, v):
    local r = pose_trans(p[0, 0, 0, f[3], f[4], f[5]], p[v[0], v[1], v[2], 0, 0, 0])
    return [r[0], r[1], r[2]]
  end
  # the wrench the environment exerts on the tool, frame coordinates [N, N*m]
  def tf_wrench(f):
    local w = get_tcp_force()
    local a = tf_in(f, [w[0], w[1], w[2]])
    local b = tf_in(f, [w[3], w[4], w[5]])
    return [a[0], a[1], a[2], b[0], b[1], b[2]]
  end
  # the TCP's twist, frame coordinates [m/s, rad/s]
  def tf_twist_of(f):
    local s = get_actual_tcp_speed()
    local a = tf_in(f, [s[0], s[1], s[2]])
    local b = tf_in(f, [s[3], s[4], s[5]])
    return [a[0], a[1], a[2], b[0], b[1], b[2]]
  end
  # position from the reference point and rotation since the start, frame coordinates [m, rad]
  def tf_position(f, ref):
    local q = get_actual_tcp_pose()
    local a = tf_in(f, [q[0] - ref[0], q[1] - ref[1], q[2] - ref[2]])
    local r = pose_trans(p[0, 0, 0, q[3], q[4], q[5]], pose_inv(p[0, 0, 0, tf_start[3], tf_start[4], tf_start[5]]))
    local b = tf_in(f, [r[3], r[4], r[5]])
    return [a[0], a[1], a[2], b[0], b[1], b[2]]
  end
  # a twist in frame coordinates, in the base frame for speedl
  def tf_to_base(f, t):
    local a = tf_out(f, [t[0], t[1], t[2]])
    local b = tf_out(f, [t[3], t[4], t[5]])
    return [a[0], a[1], a[2], b[0], b[1], b[2]]
  end
"#,
    );
}

fn motion_thread(w: &mut String, k: usize, ph: &PhasePlan) {
    let _ = writeln!(w, "  thread tf_move_{}():", k + 1);
    match &ph.path {
        Some(path) => {
            let Axes::Fixed(r) = ph.frame.axes else {
                // refused in `check`
                let _ = writeln!(w, "  end");
                return;
            };
            let start = crate::sim::control::path_point(path, 0.0).0;
            let offset = |q: [f64; 2]| -> [f64; 3] {
                let d = [q[0] - start[0], q[1] - start[1]];
                std::array::from_fn(|i| r[i][path.axes[0]] * d[0] + r[i][path.axes[1]] * d[1])
            };
            let at = |q: [f64; 2]| {
                let o = offset(q);
                format!(
                    "pose_add(tf_enter, p[{}, {}, {}, 0, 0, 0])",
                    num(o[0]),
                    num(o[1]),
                    num(o[2])
                )
            };
            // to the picometre: cos and sin leave 1e-18 m of noise
            let tidy = |x: f64| (x * 1e12).round() / 1e12;
            let on = |seg: &Segment, u: f64| {
                let q = crate::sim::control::segment_point(seg, u).0;
                [tidy(q.x), tidy(q.y)]
            };
            for seg in &path.segments {
                match seg {
                    Segment::Line { .. } => {
                        let _ = writeln!(
                            w,
                            "    movel({}, a={}, v={})",
                            at(on(seg, 1.0)),
                            num(ACCEL),
                            num(path.speed)
                        );
                    }
                    // through the arc's midpoint to its end
                    Segment::Arc { .. } => {
                        let _ = writeln!(
                            w,
                            "    movec({}, {}, a={}, v={}, r=0, mode=1)",
                            at(on(seg, 0.5)),
                            at(on(seg, 1.0)),
                            num(ACCEL),
                            num(path.speed)
                        );
                    }
                }
            }
            let _ = writeln!(w, "    while True:");
            let _ = writeln!(w, "      sync()  # at the path's end the reference holds");
            let _ = writeln!(w, "    end");
        }
        None => {
            let _ = writeln!(w, "    while True:");
            let _ = writeln!(
                w,
                "      speedl(tf_to_base(tf_frame, tf_twist), a={}, t=tf_dt)",
                num(ACCEL)
            );
            let _ = writeln!(w, "    end");
        }
    }
    let _ = writeln!(w, "  end");
}

/// The frame pose at phase entry, and whether it moves (re-issued every cycle).
fn frame_expr(ph: &PhasePlan) -> (String, bool) {
    let origin = match ph.frame.origin {
        OriginAt::Fixed(o) => format!("{}, {}, {}", num(o[0]), num(o[1]), num(o[2])),
        OriginAt::Tcp => "tf_q[0], tf_q[1], tf_q[2]".into(),
    };
    match &ph.frame.axes {
        Axes::Fixed(r) => {
            let v = rotvec(r);
            (
                format!("p[{origin}, {}, {}, {}]", num(v[0]), num(v[1]), num(v[2])),
                false,
            )
        }
        Axes::Tool(r0) => {
            let v = rotvec(r0);
            (
                format!(
                    "tf_with_rotation(p[{origin}, 0, 0, 0], pose_trans(pose_trans(p[0, 0, 0, tf_q[3], tf_q[4], tf_q[5]], pose_inv(p[0, 0, 0, tf_start[3], tf_start[4], tf_start[5]])), p[0, 0, 0, {}, {}, {}]))",
                    num(v[0]),
                    num(v[1]),
                    num(v[2])
                ),
                true,
            )
        }
        Axes::Revolute {
            rotation0,
            axis,
            environment,
        } => {
            let v = rotvec(rotation0);
            let k = *environment;
            // the turn since the start about the axis, a·(θ − θ₀), component by component
            let turn = format!("(tf_angle_{k} - tf_angle0_{k})");
            let c: Vec<String> = axis
                .iter()
                .map(|a| match *a {
                    0.0 => "0".to_string(),
                    1.0 => turn.clone(),
                    -1.0 => format!("-{turn}"),
                    a => format!("{} * {turn}", num(a)),
                })
                .collect();
            (
                format!(
                    "tf_with_rotation(p[{origin}, 0, 0, 0], pose_trans(p[0, 0, 0, {}, {}, {}], p[0, 0, 0, {}, {}, {}]))",
                    c[0],
                    c[1],
                    c[2],
                    num(v[0]),
                    num(v[1]),
                    num(v[2])
                ),
                true,
            )
        }
        Axes::Surface => ("p[0, 0, 0, 0, 0, 0]".into(), false),
    }
}

/// The virtual mass UR's force mode is modelled with \[kg\].
pub(super) fn virtual_mass(art: &CompiledTask) -> f64 {
    art.control
        .virtual_mass
        .unwrap_or(crate::model::spec::DEFAULT_VIRTUAL_MASS)
}

/// `force_mode_set_damping` and `force_mode_set_gain_scaling` of a phase:
/// derived from its force loop ([`super::derive::force_mode`]) at UR's
/// 500 Hz, UR's defaults in free space.
pub(super) fn force_mode_gains(art: &CompiledTask, ph: &PhasePlan) -> (f64, f64) {
    match plan::force_loop(ph) {
        Some((lambda, zeta)) => {
            super::derive::force_mode(lambda, zeta, virtual_mass(art), UR_RATE_HZ, &ph.contact)
        }
        None => (DAMPING, GAIN_SCALING),
    }
}

/// The e-Series controller's cycle rate \[Hz\] (`get_steptime()` = 2 ms).
pub const UR_RATE_HZ: f64 = 500.0;

fn phase_fn(w: &mut String, plan: &Plan, art: &CompiledTask, k: usize, ph: &PhasePlan) {
    let n_phases = plan.phases.len();
    let _ = writeln!(w, "  # ---- phase `{}` ({} of {n_phases})", ph.name, k + 1);
    let _ = writeln!(w, "  def tf_phase_{}():", k + 1);
    for g in [
        "tf_frame", "tf_twist", "tf_enter", "tf_clock", "tf_dist", "tf_start",
    ] {
        let _ = writeln!(w, "    global {g}");
    }
    let mut n = Needs::default();
    for e in &ph.exits {
        if let Some(c) = &e.when {
            needs(c, &mut n);
        }
    }
    let joints = tracked_joints(plan, art);
    for j in &joints {
        match plan::joint_geometry(art, *j) {
            Some(JointGeometry::Revolute { .. }) => {
                let _ = writeln!(w, "    global tf_angle_{j}");
                let _ = writeln!(w, "    global tf_raw_{j}");
            }
            Some(JointGeometry::Slider { .. }) => {
                let _ = writeln!(w, "    global tf_travel_{j}");
            }
            None => {}
        }
    }
    let _ = writeln!(w, "    local tf_q = get_actual_tcp_pose()");
    let _ = writeln!(w, "    tf_enter = tf_q");
    if let Axes::Revolute { environment, .. } = ph.frame.axes {
        // the frame turned with the part since the start: R(θ) = Rot(a, θ − θ₀) R₀
        let theta0 = match plan::joint_geometry(art, environment) {
            Some(JointGeometry::Revolute { angle0, .. }) => angle0,
            _ => 0.0,
        };
        let _ = writeln!(w, "    local tf_angle0_{environment} = {}", num(theta0));
    }
    let (frame, moving) = frame_expr(ph);
    let _ = writeln!(w, "    tf_frame = {frame}");
    let _ = writeln!(w, "    tf_twist = {}", list(&ph.twist));
    let selection: Vec<f64> = ph
        .compliant
        .iter()
        .map(|c| if *c { 1.0 } else { 0.0 })
        .collect();
    let limits: Vec<f64> = (0..6)
        .map(|i| {
            if ph.compliant[i] {
                ph.speed_limit[i]
            } else {
                ph.deviation[i]
            }
        })
        .collect();
    let ramps = ph.ramps.iter().any(Option::is_some) || ph.twist_ramps.iter().any(Option::is_some);
    let comp: Vec<&str> = (0..6)
        .filter(|i| ph.compliant[*i])
        .map(|i| crate::model::axis::AXES[i])
        .collect();
    let _ = writeln!(
        w,
        "    # compliant (force-controlled) axes: {}; wrench = what the robot applies",
        if comp.is_empty() {
            "none, a free-space motion".to_string()
        } else {
            comp.join(" ")
        }
    );
    if let Law::Admittance { gain, .. } = ph.law {
        let _ = writeln!(
            w,
            "    # the phase's admittance gain K_a = {} m/(N*s) is UR's own force-mode gain here",
            num(gain)
        );
    }
    let (damping, gain) = force_mode_gains(art, ph);
    // the derivation is written where it moved the gains off UR's defaults
    // (a phase without a force loop keeps them, see `force_mode_gains`)
    if let Some((lambda, zeta)) =
        plan::force_loop(ph).filter(|_| (damping, gain) != (DAMPING, GAIN_SCALING))
    {
        let _ = writeln!(
            w,
            "    # derived (docs/targets.md): force bandwidth {} Hz at k = {} N/m, damping ratio {} at k = {} N/m, virtual mass {} kg",
            num(plan::clean(lambda / (2.0 * std::f64::consts::PI))),
            crate::model::text::fmt_num(ph.contact.k_hat),
            num(zeta),
            crate::model::text::fmt_num(ph.contact.k_hi),
            num(virtual_mass(art))
        );
    }
    let _ = writeln!(
        w,
        "    force_mode_set_damping({})",
        num(plan::clean(damping))
    );
    let _ = writeln!(
        w,
        "    force_mode_set_gain_scaling({})",
        num(plan::clean(gain))
    );
    let wrench_expr = if ph.ramps.iter().any(Option::is_some) {
        let parts: Vec<String> = (0..6)
            .map(|i| match ph.ramps[i] {
                Some(r) => format!(
                    "{} + ({} - {}) * tf_ramp(tf_t, {})",
                    num(r.from),
                    num(r.to),
                    num(r.from),
                    num(r.duration)
                ),
                None => num(ph.wrench[i]),
            })
            .collect();
        format!("[{}]", parts.join(", "))
    } else {
        list(&ph.wrench)
    };
    let fm = format!(
        "force_mode(tf_frame, {}, {wrench_expr}, 2, {})",
        list(&selection),
        list(&limits)
    );
    let _ = writeln!(w, "    local tf_t = 0");
    let _ = writeln!(w, "    {fm}");
    let _ = writeln!(w, "    local tf_mover = run tf_move_{}()", k + 1);
    let _ = writeln!(w, "    local tf_n = 0");
    let _ = writeln!(w, "    local tf_last = tf_q");
    for (i, e) in ph.exits.iter().enumerate() {
        if e.dwell > 0.0 {
            let _ = writeln!(w, "    local tf_held_{i} = 0");
        }
    }
    // every local is declared once, before the loop
    if n.wrench {
        let _ = writeln!(w, "    local tf_f = [0, 0, 0, 0, 0, 0]");
    }
    if n.position {
        let _ = writeln!(w, "    local tf_x = [0, 0, 0, 0, 0, 0]");
    }
    if n.twist {
        let _ = writeln!(w, "    local tf_v = [0, 0, 0, 0, 0, 0]");
    }
    for j in &joints {
        if let Some(JointGeometry::Revolute { .. }) = plan::joint_geometry(art, *j) {
            let _ = writeln!(w, "    local tf_d_{j} = 0");
        }
    }
    for i in 0..ph.exits.len() {
        let _ = writeln!(w, "    local tf_c{i} = False");
    }
    if ph.release.is_some() {
        let _ = writeln!(w, "    local tf_rf = [0, 0, 0, 0, 0, 0]");
        let _ = writeln!(w, "    local tf_let_go = False");
    }
    let _ = writeln!(w, "    local tf_next = -2");
    let _ = writeln!(w, "    while tf_next == -2:");
    let _ = writeln!(w, "      sync()");
    let _ = writeln!(w, "      tf_n = tf_n + 1");
    let _ = writeln!(w, "      tf_t = tf_n * tf_dt");
    let _ = writeln!(w, "      tf_clock = tf_clock + tf_dt");
    let _ = writeln!(w, "      tf_q = get_actual_tcp_pose()");
    let _ = writeln!(w, "      tf_dist = tf_dist + point_dist(tf_q, tf_last)");
    let _ = writeln!(w, "      tf_last = tf_q");
    for j in &joints {
        match plan::joint_geometry(art, *j) {
            Some(JointGeometry::Revolute { .. }) => {
                let _ = writeln!(w, "      tf_d_{j} = tf_joint_raw_{j}() - tf_raw_{j}");
                let _ = writeln!(w, "      if tf_d_{j} > 3.141592653589793:");
                let _ = writeln!(w, "        tf_d_{j} = tf_d_{j} - 6.283185307179586");
                let _ = writeln!(w, "      elif tf_d_{j} < -3.141592653589793:");
                let _ = writeln!(w, "        tf_d_{j} = tf_d_{j} + 6.283185307179586");
                let _ = writeln!(w, "      end");
                let _ = writeln!(w, "      tf_angle_{j} = tf_angle_{j} + tf_d_{j}");
                let _ = writeln!(w, "      tf_raw_{j} = tf_raw_{j} + tf_d_{j}");
            }
            Some(JointGeometry::Slider { .. }) => {
                let _ = writeln!(w, "      tf_travel_{j} = tf_joint_travel_{j}()");
            }
            None => {}
        }
    }
    if moving {
        let _ = writeln!(w, "      tf_frame = {frame}");
    }
    for (i, r) in ph.twist_ramps.iter().enumerate() {
        if let Some(r) = r {
            let _ = writeln!(
                w,
                "      tf_twist[{i}] = {} + ({} - {}) * tf_ramp(tf_t, {})",
                num(r.from),
                num(r.to),
                num(r.from),
                num(r.duration)
            );
        }
    }
    if moving || ramps {
        let _ = writeln!(w, "      {fm}");
    }
    if n.wrench {
        let _ = writeln!(w, "      tf_f = tf_wrench(tf_frame)");
    }
    if n.position {
        let r = ph.frame.reference;
        let _ = writeln!(
            w,
            "      tf_x = tf_position(tf_frame, [{}, {}, {}])",
            num(r[0]),
            num(r[1]),
            num(r[2])
        );
    }
    if n.twist {
        let _ = writeln!(w, "      tf_v = tf_twist_of(tf_frame)");
    }
    // every exit decided at every cycle, then the first by precedence taken
    for (i, e) in ph.exits.iter().enumerate() {
        let cond = exit_condition(e);
        if e.dwell > 0.0 {
            let _ = writeln!(w, "      if {cond}:");
            let _ = writeln!(w, "        tf_held_{i} = tf_held_{i} + 1");
            let _ = writeln!(w, "      else:");
            let _ = writeln!(w, "        tf_held_{i} = 0");
            let _ = writeln!(w, "      end");
            let _ = writeln!(
                w,
                "      tf_c{i} = tf_held_{i} > 0 and (tf_held_{i} - 1) * tf_dt >= {}",
                num(e.dwell)
            );
        } else {
            let _ = writeln!(w, "      tf_c{i} = {cond}");
        }
    }
    for (i, e) in ph.exits.iter().enumerate() {
        let kw = if i == 0 { "if" } else { "elif" };
        let _ = writeln!(w, "      {kw} tf_c{i}:");
        let _ = writeln!(
            w,
            "        tf_next = {}  # {} `{}` -> {}",
            state_of(e.target),
            e.kind.name(),
            e.text.replace('\n', " "),
            target_name(plan, e.target)
        );
    }
    if !ph.exits.is_empty() {
        let _ = writeln!(w, "      end");
    }
    let _ = writeln!(w, "    end");
    let _ = writeln!(w, "    kill tf_mover");
    if let Some(r) = ph.release {
        release(
            w,
            ph,
            &r,
            &selection,
            &limits,
            moving.then_some(frame.as_str()),
        );
    }
    let _ = writeln!(w, "    return tf_next");
    let _ = writeln!(w, "  end");
}

/// The phase's release before `end_force_mode` ([`plan::Release`]) when it
/// ends the task: the wrench ramped to zero over the release's duration
/// (`W + (0 - W) * tf_ramp(tf_t, d)`, the form the phases' own ramps take),
/// the motion thread stopped, then zero until every pushed axis reads at
/// most the threshold, for at most the settle time, counted in whole cycles
/// of UR's 500 Hz.
fn release(
    w: &mut String,
    ph: &PhasePlan,
    r: &plan::Release,
    selection: &[f64],
    limits: &[f64],
    frame: Option<&str>,
) {
    let most = ((r.duration + r.settle) * UR_RATE_HZ).ceil();
    let ramp = (r.duration * UR_RATE_HZ).ceil();
    let pushed: Vec<usize> = (0..6)
        .filter(|&i| ph.compliant[i] && ph.wrench[i] != 0.0)
        .collect();
    let parts: Vec<String> = (0..6)
        .map(|i| {
            if pushed.contains(&i) {
                let x = num(ph.wrench[i]);
                format!("{x} + (0 - {x}) * tf_ramp(tf_t, {})", num(r.duration))
            } else {
                "0".into()
            }
        })
        .collect();
    let settled: Vec<String> = pushed
        .iter()
        .map(|i| format!("norm(tf_rf[{i}]) <= {}", num(r.threshold)))
        .collect();
    let _ = writeln!(w, "    if tf_next == 0:");
    let _ = writeln!(
        w,
        "      # release (docs/targets.md): the wrench ramped to zero over {} s, the motion axes held, then zero until each pushed axis reads at most {} (at most {} s more), before force mode ends",
        num(r.duration),
        num(r.threshold),
        num(r.settle)
    );
    let _ = writeln!(w, "      tf_n = 0");
    let _ = writeln!(w, "      tf_let_go = False");
    let _ = writeln!(w, "      while tf_n < {} and not tf_let_go:", num(most));
    let _ = writeln!(w, "        sync()");
    let _ = writeln!(w, "        tf_n = tf_n + 1");
    let _ = writeln!(w, "        tf_t = tf_n * tf_dt");
    if let Some(frame) = frame {
        let _ = writeln!(w, "        tf_frame = {frame}");
    }
    let _ = writeln!(
        w,
        "        force_mode(tf_frame, {}, [{}], 2, {})",
        list(selection),
        parts.join(", "),
        list(limits)
    );
    let _ = writeln!(w, "        tf_rf = tf_wrench(tf_frame)");
    let _ = writeln!(
        w,
        "        tf_let_go = tf_n >= {} and {}",
        num(ramp),
        settled.join(" and ")
    );
    let _ = writeln!(w, "      end");
    let _ = writeln!(w, "    end");
}

fn exit_condition(e: &Exit) -> String {
    match (&e.when, e.kind) {
        (Some(c), _) => condition(c),
        // the simulator's `t − t_enter ≥ after` (to within a rounding)
        (None, ExitKind::Timeout(after)) => format!("tf_t >= {}", num(after)),
        (None, _) => "False".into(),
    }
}

fn main_body(w: &mut String, plan: &Plan) {
    w.push_str(
        r#"  # 0 … 1 along a ramp of `d` seconds, then held
  def tf_ramp(t, d):
    if d <= 0 or t >= d:
      return 1
    end
    return t / d
  end
  # pose `a` with the rotation of pose `r`
  def tf_with_rotation(a, r):
    return p[a[0], a[1], a[2], r[3], r[4], r[5]]
  end
"#,
    );
    match plan.zero_sensor {
        plan::ZeroSensor::BeforeFirstPhase => {
            let _ = writeln!(
                w,
                "  zero_ftsensor()  # in free space, before the first contact"
            );
        }
        plan::ZeroSensor::BeforeContact => {
            let _ = writeln!(
                w,
                "  # the task starts in contact: zero the sensor (zero_ftsensor()) by hand in free space, before the tool is brought to the start (TF1007)"
            );
        }
    }
    let _ = writeln!(w, "  local tf_state = 1");
    let _ = writeln!(w, "  while tf_state > 0:");
    for k in 0..plan.phases.len() {
        let kw = if k == 0 { "if" } else { "elif" };
        let _ = writeln!(w, "    {kw} tf_state == {}:", k + 1);
        let _ = writeln!(w, "      tf_state = tf_phase_{}()", k + 1);
    }
    if !plan.phases.is_empty() {
        let _ = writeln!(w, "    end");
    }
    let _ = writeln!(w, "  end");
    let _ = writeln!(w, "  end_force_mode()");
    let _ = writeln!(w, "  stopl({})", num(ACCEL));
    let _ = writeln!(w, "  if tf_state == -1:");
    let _ = writeln!(
        w,
        "    popup(\"taskframe: task `{}` failed\", \"{}\", error=True)",
        plan.task, plan.task
    );
    let _ = writeln!(w, "  end");
}
