//! `compile --explain`: a readable table per phase.

use crate::model::artifact::*;
use crate::model::text::fmt_num;
use std::fmt::Write;

/// A phase's frame as a run found it: the phase, its entry and exit times
/// \[s\] and the frame's axes (columns in world) at each.
pub(crate) struct FrameVisit {
    pub phase: usize,
    pub t_enter: f64,
    pub t_exit: f64,
    pub entry: [[f64; 3]; 3],
    pub exit: [[f64; 3]; 3],
}

/// What a nominal run found of the frames: each phase visit's (what a frame
/// that turns points at is known only by running), or why there is none.
pub(crate) enum Nominal<'a> {
    Ran(&'a [FrameVisit]),
    NotRun(&'a str),
}

/// The readable per-phase table of `compile --explain`.
pub(crate) fn explain(c: &CompiledTask, visits: Nominal<'_>) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "task `{}` ({} phase{}, control at {} Hz)",
        c.task,
        c.phases.len(),
        if c.phases.len() == 1 { "" } else { "s" },
        c.control.rate_hz
    );
    for (index, p) in c.phases.iter().enumerate() {
        let _ = writeln!(
            s,
            "\nphase `{}` — {:?} controller, frame `{}`",
            p.name, p.controller, c.frames[p.frame.0].name
        );
        frame(&mut s, c, p);
        moving(&mut s, c, p, index, &visits);
        slots(&mut s, p);
        for (name, m) in [
            ("R", &p.R),
            ("Σ_traject", &p.sigma_traject),
            ("Σ_force", &p.sigma_force),
        ] {
            let _ = writeln!(s, "  {name} =");
            for row in m {
                let cells: Vec<String> =
                    row.iter().map(|x| format!("{:>10}", fmt_num(*x))).collect();
                let _ = writeln!(s, "    [{}]", cells.join(" "));
            }
        }
        let _ = writeln!(
            s,
            "  setpoint wrench (frame) = [{}] [N ×3, N·m ×3]",
            p.setpoint_wrench.map(fmt_num).join(", ")
        );
        bias(&mut s, p);
        let _ = writeln!(
            s,
            "  gains: K_P = {} 1/s², K_D = {} 1/s, α_P = {} 1/s², α_D = {} 1/s",
            fmt_num(p.gains.K_P[0][0]),
            fmt_num(p.gains.K_D[0][0]),
            fmt_num(p.gains.alpha_P),
            fmt_num(p.gains.alpha_D)
        );
    }
    s
}

/// One line per axis: its mode, σ, the constraint that defines it and its dual.
fn slots(s: &mut String, p: &CompiledPhase) {
    let _ = writeln!(
        s,
        "  {:<4} {:<7} {:<2}  {:<34} dual force constraint",
        "axis", "mode", "σ", "motion constraint (defines the coordinate)"
    );
    for (i, slot) in p.slots.iter().enumerate() {
        let mode = if slot.mode == Mode::Motion {
            "motion"
        } else {
            "force"
        };
        let _ = writeln!(
            s,
            "  {:<4} {:<7} {:<2}  {:<34} {}",
            slot.axis,
            mode,
            p.sigma[i],
            format!("{} ({})", slot.row.text, origin(slot.row.origin)),
            slot.dual
        );
    }
}

/// The phase's compliance frame in world coordinates: its axes and origin
/// at the start of the run, and what turns it (an upside-down frame shows
/// here before a trace is read).
fn frame(s: &mut String, c: &CompiledTask, p: &CompiledPhase) {
    let f = &c.frames[p.frame.0];
    let axis = |j: usize| format!("[{}]", f.rotation[j].map(fmt_num).join(", "));
    let turns = match &f.axes_rule {
        AxesRule::Fixed => "fixed in the world".to_string(),
        AxesRule::Tool { .. } => "turning with the tool".to_string(),
        AxesRule::Revolute { environment, .. } => format!(
            "turning with `{}`",
            c.environments
                .get(environment.0)
                .map_or("?", |e| e.name.as_str())
        ),
        AxesRule::Surface { environment, .. } => format!(
            "following `{}`'s curve",
            c.environments
                .get(environment.0)
                .map_or("?", |e| e.name.as_str())
        ),
    };
    let _ = writeln!(
        s,
        "  frame `{}` in world at the start: x = {}, y = {}, z = {}; origin [{}] m; axes {turns}",
        f.name,
        axis(0),
        axis(1),
        axis(2),
        f.origin.map(fmt_num).join(", ")
    );
}

/// A turning frame's axes at each entry and exit of its phase in the
/// nominal run (seed 0, the true parameters).
fn moving(s: &mut String, c: &CompiledTask, p: &CompiledPhase, index: usize, visits: &Nominal<'_>) {
    if matches!(c.frames[p.frame.0].axes_rule, AxesRule::Fixed) {
        return;
    }
    let axes = |r: &[[f64; 3]; 3]| {
        let a = |j: usize| format!("[{}]", r[j].map(|x| fmt_num(clean(x))).join(", "));
        format!("x = {}, y = {}, z = {}", a(0), a(1), a(2))
    };
    match visits {
        Nominal::NotRun(why) => {
            let _ = writeln!(s, "  (no nominal run to show the turning frame: {why})");
        }
        Nominal::Ran(vs) => {
            let mine: Vec<&FrameVisit> = vs.iter().filter(|v| v.phase == index).collect();
            if mine.is_empty() {
                let _ = writeln!(s, "  the nominal run (seed 0) never enters this phase");
            }
            for v in mine {
                let _ = writeln!(
                    s,
                    "  in the nominal run (seed 0), at entry (t = {} s): {}\n    at exit (t = {} s): {}",
                    fmt_num(v.t_enter),
                    axes(&v.entry),
                    fmt_num(v.t_exit),
                    axes(&v.exit)
                );
            }
        }
    }
}

/// A direction cosine as it reads: `0`, not `6.1e-17`.
fn clean(x: f64) -> f64 {
    if x.abs() < 1e-12 { 0.0 } else { x }
}

/// The unit of a wrench row (`fz …` N, `tz …` N·m), from its text.
fn wrench_unit(row: &str) -> &'static str {
    if row.trim_start().starts_with('t') {
        "N·m"
    } else {
        "N"
    }
}

/// The bias wrench the QP chose and why (section 7.5): minimum biases, the
/// constraints and whether they bind, the safe speeds.
fn bias(s: &mut String, p: &CompiledPhase) {
    let b = &p.bias;
    if b.status != BiasStatus::Solved {
        let _ = writeln!(s, "  bias: {:?} (see the TF0504 diagnostic)", b.status);
        return;
    }
    if b.coordinates.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "  bias wrench (frame) = [{}] [N ×3, N·m ×3]",
        b.wrench.map(fmt_num).join(", ")
    );
    for m in &b.min_bias {
        let _ = writeln!(
            s,
            "    minimum bias on `{}`: {} {} ({}, β = {}, λ = {} rad/s, |ẋ| = {} m/s)",
            m.row,
            fmt_num(m.value),
            wrench_unit(&m.row),
            m.bound,
            fmt_num(m.beta),
            fmt_num(m.lambda),
            fmt_num(m.speed)
        );
    }
    for c in &b.constraints {
        let unit = match c.kind {
            Kind::PlantForce | Kind::DamageForce => "N",
            Kind::PlantTorque | Kind::DamageTorque | Kind::JointTorque | Kind::CamOut => "N·m",
            _ => wrench_unit(&c.source),
        };
        let _ = writeln!(
            s,
            "    {} {} (line {}: value {} {unit}, limit {} {unit})",
            if c.active { "active  " } else { "inactive" },
            c.text,
            c.line,
            fmt_num(c.value),
            fmt_num(c.limit)
        );
    }
    for v in b.max_safe_speeds.iter().filter(|v| v.max.is_finite()) {
        // a rotation's row is on an axis from rx on
        let rotation = p
            .slots
            .iter()
            .enumerate()
            .any(|(i, sl)| i >= 3 && sl.row.text == v.motion);
        let unit = if rotation { "rad/s" } else { "m/s" };
        let _ = writeln!(
            s,
            "    max safe speed of `{}`: {} {unit} (commanded {} {unit})",
            v.motion,
            fmt_num(v.max),
            fmt_num(v.commanded)
        );
    }
}

fn origin(o: Origin) -> &'static str {
    match o {
        Origin::Natural => "natural",
        Origin::Artificial => "artificial",
    }
}
