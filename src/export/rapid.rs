//! ABB RAPID on Force Control (ABB's application manual *Force Control*,
//! 3HAC050377: `FCCalib`, `FCAct`, `FCRefForce`, `FCRefTorque`,
//! `FCRefLine`, `FCRefRot`, `FCCondForce`, `FCCondTorque`, `FCCondPos`,
//! `FCCondWaitWhile`, `FCRefStart`, `FCRefStop`, `FCGetForce`, `FCDeact`).
//!
//! One PROC per phase: Force Control is activated with the compliance frame
//! as the work object and force frame (`\ForceFrameRef:=FC_REFFRAME_WOBJ`),
//! the wrench the robot applies (−w_d) as the force and torque references,
//! the commanded motion as one reference movement (`FCRefLine` along one
//! translation or `FCRefRot` about one rotation, at the commanded speed for
//! the distance the phase's timeout allows), and every exit as a condition
//! that holds while the exit has not fired; `FCCondWaitWhile` waits while
//! all hold, then the program reads the force, the position and the clock
//! to decide which exit fired, aborts first, then guards, then the timeout.
//!
//! RAPID's units: mm, degrees, N, N·m, s; quaternions [q1, q2, q3, q4] =
//! [w, x, y, z]. Force Control's force references and conditions are the
//! force the robot applies, so a guard `fz > 3 N` on what the environment
//! exerts is `Fz < −3 N` here. What this subset cannot say (a path, motion
//! along several axes, a dwell, a joint's angle, a speed) is refused.

use super::plan::{
    self, Axes, ExitKind, Law, PhasePlan, Plan, cmp_text, num, quaternion, state_of,
};
use super::{Output, ident};
use crate::diagnostic::Diagnostic;
use crate::model::artifact::{Cmp, CompiledTask, Condition, Signal};
use crate::model::axis::VarKind;
use crate::rules;
use std::fmt::Write;

/// A bound that never binds in a force or position box (RAPID's `9E9`).
pub const OPEN: f64 = 9e9;
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// One side of an exit, as RAPID's boxes say it: the exit fires when the
/// robot-side value of `axis` leaves [min, max] (in RAPID units).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Side {
    kind: VarKind,
    axis: usize,
    min: f64,
    max: f64,
}

/// The parts of an exit's condition (an `or` of comparisons), each the box
/// the measured value stays in while the exit has not fired; `Err` names
/// what RAPID's conditions cannot say.
fn sides(c: &Condition, out: &mut Vec<Side>) -> Result<(), &'static str> {
    match c {
        Condition::Or { any } => any.iter().try_for_each(|c| sides(c, out)),
        Condition::And { .. } => Err("a conjunction (`and`) of conditions"),
        Condition::Compare { signal, cmp, value } => {
            let (kind, axis, abs) = match signal {
                Signal::Axis { var, axis, abs } => (*var, *axis, *abs),
                Signal::PhaseTime => return Ok(()), // the timeout's argument
                Signal::Norm { .. } => return Err("the magnitude of a vector (`|f|`)"),
                Signal::Time => return Err("the time since the run started"),
                Signal::Distance => return Err("the distance travelled"),
                Signal::Joint { .. } => return Err("a part's joint"),
            };
            if kind == VarKind::Velocity {
                return Err("a velocity");
            }
            if kind == VarKind::Position && axis >= 3 {
                return Err("a rotation");
            }
            // units: mm for positions, N and N·m for the robot's wrench
            let (scale, flip) = match kind {
                VarKind::Position => (1000.0, false),
                _ => (1.0, true),
            };
            let v = value * scale;
            // staying while not (x cmp v): x < v → stay in [v, ∞); x > v → (−∞, v]
            let (mut lo, mut hi) = match cmp {
                Cmp::Lt | Cmp::Le => (v, OPEN),
                Cmp::Gt | Cmp::Ge => (-OPEN, v),
            };
            if abs {
                // |x| > v stays in [−v, v]; |x| < v would stay outside a box
                match cmp {
                    Cmp::Gt | Cmp::Ge => {
                        lo = -v;
                        hi = v;
                    }
                    _ => return Err("`|x| < value` (the inside of a box as the exit)"),
                }
            }
            if flip {
                // the robot applies the opposite wrench
                (lo, hi) = (-hi, -lo);
            }
            out.push(Side {
                kind,
                axis,
                min: lo,
                max: hi,
            });
            Ok(())
        }
    }
}

fn refuse(diags: &mut Vec<Diagnostic>, span: crate::source::Span, msg: String, help: &str) {
    diags.push(
        Diagnostic::new(rules::EXPORT_UNSUPPORTED, span, msg)
            .primary("not in the RAPID subset the export writes")
            .help(help),
    );
}

fn check(plan: &Plan, diags: &mut Vec<Diagnostic>) {
    plan::each_frame(plan, |frame, phases| {
        if matches!(frame.axes, Axes::Fixed(_)) {
            return;
        }
        let mut d = Diagnostic::new(
            rules::EXPORT_MOVING_FRAME,
            frame.span,
            format!(
                "frame `{}` moves: the RAPID export activates Force Control in a work object fixed when the phase starts",
                frame.name
            ),
        )
        .primary("its axes turn with the tool or the part")
        .help("write the phase in a frame whose axes are fixed in the world, or export to `urscript`, whose program computes a moving frame every cycle");
        for ph in phases {
            d = d.label(ph.span, format!("used by phase `{}`", ph.name));
        }
        diags.push(d);
    });
    for ph in &plan.phases {
        if ph.path.is_some() {
            refuse(
                diags,
                ph.span,
                format!("phase `{}` follows a path", ph.name),
                "a path under Force Control is FCPressL/FCPressC between robtargets, which this export does not write; split the path into phases that each move along one axis",
            );
        }
        let moving: Vec<usize> = (0..6).filter(|i| ph.twist[*i] != 0.0).collect();
        if moving.len() > 1 {
            refuse(
                diags,
                ph.span,
                format!(
                    "phase `{}` commands motion along {} axes",
                    ph.name,
                    moving.len()
                ),
                "the export writes one reference movement per phase (FCRefLine along one translation, FCRefRot about one rotation): command one axis, or split the phase",
            );
        }
        if ph.twist_ramps.iter().chain(&ph.ramps).any(Option::is_some) {
            refuse(
                diags,
                ph.span,
                format!("phase `{}` ramps a setpoint", ph.name),
                "FCRefForce and the reference movements hold a value per phase: split the ramp into phases, or command its end value",
            );
        }
        if let Law::Impedance { .. } = ph.law {
            refuse(
                diags,
                ph.span,
                format!("phase `{}` runs impedance control (7-5)", ph.name),
                "Force Control's directions are a force reference with damping, without a stiffness: export the phase to `ros2-admittance` or `cartesian-controllers`",
            );
        }
        if ph.compliant.iter().any(|c| !c) && !matches!(ph.law, Law::Impedance { .. }) {
            diags.push(
                Diagnostic::new(
                    rules::EXPORT_LAW,
                    ph.span,
                    format!(
                        "phase `{}`: the motion axes run under Force Control",
                        ph.name
                    ),
                )
                .primary("ABB Force Control regulates force in every direction of its frame")
                .help("the motion axes get a zero force reference and, where the phase moves, a reference movement (FCRefLine/FCRefRot) at the commanded speed; they are not held by a position loop as in the simulated hybrid controller, so a disturbance along them moves the tool"),
            );
        }
        for e in &ph.exits {
            let Some(c) = &e.when else { continue };
            if e.dwell > 0.0 {
                refuse(
                    diags,
                    e.span,
                    format!("`{}` holds for a time before it fires", e.text),
                    "FCCondWaitWhile ends at the first instant a condition fails; drop the `for` or guard on a force that does not need filtering",
                );
            }
            let mut s = Vec::new();
            if let Err(what) = sides(c, &mut s) {
                refuse(
                    diags,
                    e.span,
                    format!("`{}` reads {what}", e.text),
                    "the export writes conditions on a force or torque along an axis of the frame (FCCondForce, FCCondTorque) and on a position along one (FCCondPos), joined by `or`",
                );
            }
        }
    }
}

pub(super) fn write(plan: &Plan, art: &CompiledTask, diags: &mut Vec<Diagnostic>) -> Vec<Output> {
    check(plan, diags);
    let stem = ident(&plan.task);
    let mut o = String::new();
    let w = &mut o;
    let _ = writeln!(w, "MODULE TF_{stem}");
    let _ = writeln!(
        w,
        "  ! Generated by taskframe from {} (task `{}`). Do not edit: change the task and export again.",
        super::plan::comment(&plan.source),
        plan.task
    );
    let _ = writeln!(
        w,
        "  ! Units mm, deg, N, N*m, s. Force references and conditions: what the robot applies,"
    );
    let _ = writeln!(
        w,
        "  ! -(the task's wrench). The task's world is the robot's base frame (wobj0)."
    );
    let tool = art.tools.first();
    let (length, mass, com) = match tool {
        Some(t) => (t.length.unwrap_or(0.0), t.mass, t.center_of_mass),
        None => (0.0, 0.0, 0.0),
    };
    // the tool's TCP at its tip along the flange's z; its load at the centre of mass
    let load = format!(
        "[{}, [0, 0, {}], [1, 0, 0, 0], 0, 0, 0]",
        num(mass.max(0.001)),
        num(((length - com) * 1000.0).max(0.0))
    );
    let _ = writeln!(
        w,
        "  PERS tooldata tf_tool := [TRUE, [[0, 0, {}], [1, 0, 0, 0]], {load}];",
        num(length * 1000.0)
    );
    let _ = writeln!(w, "  PERS loaddata tf_load := {load};");
    // one work object per frame: its origin the frame's reference point, its axes the frame's
    let mut frames: Vec<(String, String)> = Vec::new();
    for ph in &plan.phases {
        let wname = format!("tf_wobj_{}", ident(&ph.frame.name));
        if frames.iter().any(|(n, _)| *n == wname) {
            continue;
        }
        let r = match &ph.frame.axes {
            Axes::Fixed(r) => *r,
            _ => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let q = quaternion(&r);
        let o = ph.frame.reference;
        let text = format!(
            "  PERS wobjdata {wname} := [FALSE, TRUE, \"\", [[{}, {}, {}], [{}, {}, {}, {}]], [[0, 0, 0], [1, 0, 0, 0]]];",
            num(o[0] * 1000.0),
            num(o[1] * 1000.0),
            num(o[2] * 1000.0),
            num(q[3]),
            num(q[0]),
            num(q[1]),
            num(q[2])
        );
        let _ = writeln!(w, "{text}");
        frames.push((wname, text));
    }
    let _ = writeln!(w, "  VAR num tf_state := 1;");
    let _ = writeln!(w, "  VAR clock tf_clk;");
    let _ = writeln!(w, "  VAR fcforcevector tf_f;");
    let _ = writeln!(w, "  VAR robtarget tf_p;");
    let _ = writeln!(w);
    let _ = writeln!(w, "  PROC main()");
    let start = plan.start;
    let _ = writeln!(w, "    tf_p := CRobT(\\Tool:=tf_tool \\WObj:=wobj0);");
    let _ = writeln!(
        w,
        "    IF Distance(tf_p.trans, [{}, {}, {}]) > 5 THEN",
        num(start[0] * 1000.0),
        num(start[1] * 1000.0),
        num(start[2] * 1000.0)
    );
    let _ = writeln!(
        w,
        "      TPWrite \"taskframe: move the TCP to the task's start first\";"
    );
    let _ = writeln!(w, "      Stop;");
    let _ = writeln!(w, "    ENDIF");
    match plan.zero_sensor {
        super::plan::ZeroSensor::BeforeFirstPhase => {
            let _ = writeln!(
                w,
                "    FCCalib tf_load;  ! in free space, before the first contact"
            );
        }
        super::plan::ZeroSensor::BeforeContact => {
            let _ = writeln!(
                w,
                "    ! the task starts in contact: calibrate (FCCalib tf_load) by hand in free space, before the tool is brought to the start (TF1007)"
            );
        }
    }
    let _ = writeln!(w, "    WHILE tf_state > 0 DO");
    let _ = writeln!(w, "      TEST tf_state");
    for k in 0..plan.phases.len() {
        let _ = writeln!(w, "      CASE {}:", k + 1);
        let _ = writeln!(w, "        tf_phase_{};", k + 1);
    }
    let _ = writeln!(w, "      ENDTEST");
    let _ = writeln!(w, "    ENDWHILE");
    let _ = writeln!(w, "    IF tf_state = -1 THEN");
    let _ = writeln!(
        w,
        "      TPWrite \"taskframe: task `{}` failed\";",
        plan.task
    );
    let _ = writeln!(w, "    ENDIF");
    let _ = writeln!(w, "  ENDPROC");
    for (k, ph) in plan.phases.iter().enumerate() {
        phase(w, plan, k, ph);
    }
    let _ = writeln!(w, "ENDMODULE");
    vec![Output {
        name: format!("TF_{stem}.mod"),
        text: o,
    }]
}

const LIN: [&str; 3] = ["FC_LIN_X", "FC_LIN_Y", "FC_LIN_Z"];
const ROT: [&str; 3] = ["FC_ROT_X", "FC_ROT_Y", "FC_ROT_Z"];
const FNAME: [&str; 6] = ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"];
const BOX: [&str; 3] = ["X", "Y", "Z"];

fn phase(w: &mut String, plan: &Plan, k: usize, ph: &PhasePlan) {
    let wobj = format!("tf_wobj_{}", ident(&ph.frame.name));
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "  ! ---- phase `{}` ({} of {})",
        ph.name,
        k + 1,
        plan.phases.len()
    );
    let _ = writeln!(w, "  PROC tf_phase_{}()", k + 1);
    let _ = writeln!(
        w,
        "    FCAct tf_tool \\WObj:={wobj} \\ForceFrameRef:=FC_REFFRAME_WOBJ;"
    );
    let forces: Vec<String> = (0..3)
        .map(|i| format!("\\{}:={}", FNAME[i], num(ph.wrench[i])))
        .collect();
    let torques: Vec<String> = (3..6)
        .map(|i| format!("\\{}:={}", FNAME[i], num(ph.wrench[i])))
        .collect();
    let comp: Vec<&str> = (0..6)
        .filter(|i| ph.compliant[*i])
        .map(|i| crate::model::axis::AXES[i])
        .collect();
    let _ = writeln!(
        w,
        "    ! force-controlled axes of the task: {}",
        if comp.is_empty() {
            "none (a free-space motion)".to_string()
        } else {
            comp.join(" ")
        }
    );
    let _ = writeln!(w, "    FCRefForce {};", forces.join(" "));
    let _ = writeln!(w, "    FCRefTorque {};", torques.join(" "));
    let timeout = ph
        .exits
        .iter()
        .find_map(|e| match e.kind {
            ExitKind::Timeout(t) => Some(t),
            _ => None,
        })
        .unwrap_or(crate::model::work::DEFAULT_PHASE_TIME);
    // a guard on the phase's time ends the wait as the timeout does
    let time_guard = ph
        .exits
        .iter()
        .filter_map(|e| match &e.when {
            Some(Condition::Compare {
                signal: Signal::PhaseTime,
                value,
                ..
            }) => Some(*value),
            _ => None,
        })
        .fold(timeout, f64::min);
    if let Some(i) = (0..6).find(|i| ph.twist[*i] != 0.0) {
        let v = ph.twist[i];
        if i < 3 {
            let _ = writeln!(
                w,
                "    FCRefLine {}, {}, {};",
                LIN[i],
                num(v * time_guard * 1000.0),
                num(v.abs() * 1000.0)
            );
        } else {
            let _ = writeln!(
                w,
                "    FCRefRot {}, {}, {};",
                ROT[i - 3],
                num(v * time_guard * DEG),
                num(v.abs() * DEG)
            );
        }
    }
    // every exit's sides: the wait goes on while all hold
    for e in &ph.exits {
        let Some(c) = &e.when else { continue };
        let mut s = Vec::new();
        if sides(c, &mut s).is_err() {
            continue;
        }
        for side in s {
            let b = BOX[side.axis % 3];
            match side.kind {
                VarKind::Wrench => {
                    let instr = if side.axis < 3 {
                        "FCCondForce"
                    } else {
                        "FCCondTorque"
                    };
                    let _ = writeln!(
                        w,
                        "    {instr} \\{b}Min:={} \\{b}Max:={}, {};  ! {}",
                        num(side.min),
                        num(side.max),
                        num(time_guard),
                        e.text.replace('\n', " ")
                    );
                }
                VarKind::Position => {
                    let mut bx = [-OPEN, OPEN, -OPEN, OPEN, -OPEN, OPEN];
                    bx[2 * side.axis] = side.min;
                    bx[2 * side.axis + 1] = side.max;
                    let parts: Vec<String> = bx.iter().map(|x| num(*x)).collect();
                    let _ = writeln!(
                        w,
                        "    FCCondPos \\Box:=[{}], {};  ! {}",
                        parts.join(", "),
                        num(time_guard),
                        e.text.replace('\n', " ")
                    );
                }
                VarKind::Velocity => {}
            }
        }
    }
    let _ = writeln!(w, "    ClkReset tf_clk;");
    let _ = writeln!(w, "    ClkStart tf_clk;");
    let _ = writeln!(w, "    FCRefStart;");
    let _ = writeln!(w, "    FCCondWaitWhile;");
    let _ = writeln!(w, "    FCRefStop;");
    let _ = writeln!(w, "    ClkStop tf_clk;");
    let _ = writeln!(w, "    tf_f := FCGetForce(\\WObj:={wobj} \\ContactForce);");
    let _ = writeln!(w, "    tf_p := CRobT(\\Tool:=tf_tool \\WObj:={wobj});");
    // which exit fired, in the simulator's precedence
    let mut first = true;
    for e in &ph.exits {
        let cond = match (&e.when, e.kind) {
            (Some(c), _) => match rapid_condition(c) {
                Some(s) => s,
                None => continue,
            },
            (None, ExitKind::Timeout(t)) => format!("ClkRead(tf_clk) >= {}", num(t)),
            _ => continue,
        };
        let kw = if first { "IF" } else { "ELSEIF" };
        first = false;
        let _ = writeln!(w, "    {kw} {cond} THEN");
        let _ = writeln!(
            w,
            "      tf_state := {};  ! {} `{}`",
            state_of(e.target),
            e.kind.name(),
            e.text.replace('\n', " ")
        );
    }
    if !first {
        let _ = writeln!(w, "    ELSE");
    }
    let _ = writeln!(
        w,
        "{}tf_state := -1;  ! Force Control ended the wait for none of the phase's exits",
        if first { "    " } else { "      " }
    );
    if !first {
        let _ = writeln!(w, "    ENDIF");
    }
    let _ = writeln!(w, "    FCDeact;");
    let _ = writeln!(w, "  ENDPROC");
}

/// A condition as a RAPID expression on `tf_f` (the robot's wrench in the
/// work object), `tf_p` (mm) and the clock.
fn rapid_condition(c: &Condition) -> Option<String> {
    match c {
        Condition::Or { any } => {
            let parts: Option<Vec<String>> = any.iter().map(rapid_condition).collect();
            Some(
                parts?
                    .into_iter()
                    .map(|p| format!("({p})"))
                    .collect::<Vec<_>>()
                    .join(" OR "),
            )
        }
        Condition::And { all } => {
            let parts: Option<Vec<String>> = all.iter().map(rapid_condition).collect();
            Some(
                parts?
                    .into_iter()
                    .map(|p| format!("({p})"))
                    .collect::<Vec<_>>()
                    .join(" AND "),
            )
        }
        Condition::Compare { signal, cmp, value } => {
            let op = cmp_text(*cmp);
            let field = [
                "xforce", "yforce", "zforce", "xtorque", "ytorque", "ztorque",
            ];
            let (lhs, v) = match signal {
                // the environment's wrench is minus the robot's
                Signal::Axis {
                    var: VarKind::Wrench,
                    axis,
                    abs,
                } => {
                    let e = format!("-tf_f.{}", field[*axis]);
                    (if *abs { format!("Abs({e})") } else { e }, *value)
                }
                Signal::Axis {
                    var: VarKind::Position,
                    axis,
                    abs,
                } if *axis < 3 => {
                    let e = format!("tf_p.trans.{}", ["x", "y", "z"][*axis]);
                    (if *abs { format!("Abs({e})") } else { e }, value * 1000.0)
                }
                Signal::PhaseTime => ("ClkRead(tf_clk)".into(), *value),
                _ => return None,
            };
            Some(format!("{lhs} {op} {}", num(v)))
        }
    }
}
