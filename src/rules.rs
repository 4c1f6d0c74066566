//! The lint rules: stable codes, names, default severities and the long
//! descriptions `taskframe explain CODE` prints. One entry per rule; the
//! rule list in docs/lint-rules.md is this table.

use serde::Serialize;

/// How serious a rule's finding is by default (`--deny warnings` raises warnings).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Warning,
    Error,
}

/// A stable diagnostic code such as `TF0201`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Code(pub &'static str);

pub struct Rule {
    pub code: Code,
    pub name: &'static str,
    pub severity: Severity,
    pub summary: &'static str,
    pub description: &'static str,
    pub wrong: &'static str,
    pub right: &'static str,
}

use Severity::{Error, Warning};

macro_rules! rules {
    ($($konst:ident = $code:literal, $name:literal, $sev:expr, $summary:literal, $desc:literal, $wrong:literal, $right:literal;)*) => {
        $(pub const $konst: Code = Code($code);)*
        pub static RULES: &[Rule] = &[
            $(Rule { code: $konst, name: $name, severity: $sev, summary: $summary, description: $desc, wrong: $wrong, right: $right },)*
        ];
    };
}

rules! {
    SYNTAX = "TF0001", "syntax", Error,
        "the file does not follow the .task grammar",
        "The parser could not read the file. The message says what it expected at the marked position. Statements end at `;` or at the end of the line; blocks are `{ ... }`.",
        "task t {\n  control { rate 1 kHz\n}",
        "task t {\n  control { rate 1 kHz }\n}";
    UNKNOWN_UNIT = "TF0101", "unknown-unit", Error,
        "a unit name taskframe does not know",
        "Units are built from m, mm, um, cm, rad, mrad, deg, rev, s, ms, us, min, Hz, kHz, N, kN, mN, kg, g with `*`, `/` and integer powers `^`. Angle is its own dimension: N*m (torque) and N*m/rad (rotational stiffness) differ, and mm/rev * rad/s is a velocity. To multiply a quantity by an axis variable, write `*` between them.",
        "plant cartesian { mass 1.2 kilo }",
        "plant cartesian { mass 1.2 kg }";
    DIMENSION = "TF0102", "dimension-mismatch", Error,
        "a quantity of the wrong dimension",
        "Every value is checked by dimension against what its place expects (a velocity for `vz`, a stiffness for `stiffness`, ...). The message names the expected and the found dimension. Everything is converted to SI once, in analysis.",
        "artificial { vz = 5 N }",
        "artificial { vz = 5 mm/s }";
    MISSING_UNIT = "TF0103", "missing-unit", Error,
        "a bare number where a dimensioned quantity is expected",
        "A number without a unit is accepted only where the quantity is dimensionless (damping ratios, friction coefficients, ratios) or zero. Write the unit, so that 200 is never silently 200 N/m when 200 N/mm was meant.",
        "environment wall { stiffness 200 }",
        "environment wall { stiffness 200 N/mm }";
    OVERSPECIFIED = "TF0201", "overspecified-axis", Error,
        "a direction whose motion, or whose force, is fixed twice",
        "Along every direction of the compliance frame, motion is fixed either by the contact (a natural constraint) or by the user (an artificial constraint), never both; the same holds for force (section 7.1: one cannot specify both voltage and current across a resistor). A constraint that lies in the span of constraints already given fixes the same direction again. With coupled constraints this is a subspace question: commanding `vz` and `wz` separately while a screw thread couples them fixes the helical direction twice.",
        "phase drive {\n  natural    { vx = 0; vy = 0; wx = 0; wy = 0; vz = 0.5 mm/rev * wz; tz = -0.5 mm/rev * fz }\n  artificial { fx = 0; fy = 0; tx = 0; ty = 0; vz = 1 mm/s; wz = 2 rev/s }\n}",
        "phase drive {\n  natural    { vx = 0; vy = 0; wx = 0; wy = 0; vz = 0.5 mm/rev * wz; tz = -0.5 mm/rev * fz }\n  artificial { fx = 0; fy = 0; tx = 0; ty = 0; fz = -10 N; wz = 2 rev/s }\n}";
    UNDERSPECIFIED = "TF0202", "underspecified-axis", Error,
        "a direction with no natural or no artificial constraint",
        "Natural and artificial motion constraints together must fix all six twist directions, and natural and artificial force constraints all six wrench directions. A missing one leaves the controller without a setpoint along that direction; the message names the free direction.",
        "phase slide {\n  natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }\n  artificial { vx = 10 mm/s; vy = 0; fz = 5 N; wx = 0; wy = 0 }\n}",
        "phase slide {\n  natural    { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }\n  artificial { vx = 10 mm/s; vy = 0; fz = 5 N; w = 0 }\n}";
    DUALITY = "TF0203", "duality", Error,
        "natural motion and force constraints overlap or leave a direction to neither",
        "The contact fixes, along each direction, exactly one of motion or force. The natural motion constraints (rows A_n on twists) and the natural force constraints (rows B_n on wrenches) must together be six independent rows: rank A_n + rank B_n = 6 and [A_n; B_n] invertible. Declaring both `vz = 0` and `fz = 0` as natural says the contact fixes both along z.",
        "natural { vz = 0; fz = 0; fx = 0; fy = 0; tx = 0; ty = 0 }",
        "natural { vz = 0; fx = 0; fy = 0; tx = 0; ty = 0; tz = 0 }";
    RECIPROCITY = "TF0204", "non-reciprocal", Error,
        "natural force constraints do work along naturally free motion",
        "An ideal (frictionless) contact's reaction wrench does no work on the motions it allows: every naturally constrained wrench row is reciprocal to every naturally constrained twist row, A_n B_nᵀ = 0 with the pairing v·f + w·tau at the frame origin. A coupled force constraint that violates this is usually a sign or pitch mistake; Coulomb friction, which does dissipate, is written as a `friction` statement.",
        "natural { vx = 0; vy = 0; wx = 0; wy = 0; vz = 0.5 mm/rev * wz; tz = 0.5 mm/rev * fz }",
        "natural { vx = 0; vy = 0; wx = 0; wy = 0; vz = 0.5 mm/rev * wz; tz = -0.5 mm/rev * fz }";
    BAD_CONSTRAINT = "TF0205", "invalid-constraint", Error,
        "a constraint taskframe cannot turn into a linear equation on one kind of variable",
        "A constraint is a linear equation over the axis variables of one kind: positions or velocities (motion) or forces and torques (wrench). Products of two variables, mixed motion and force variables, or a right-hand side that depends on a variable where a setpoint is expected are rejected.",
        "artificial { vz = 2 * fz }",
        "artificial { vz = -5 mm/s }";
    SIGNAL = "TF0206", "invalid-signal", Error,
        "a condition or expectation on something that is not a measured signal",
        "Guards (`until`, `abort when`) and expectations compare a measured signal with a constant: an axis variable in the compliance frame (`fz`, `z`, `vz`), a magnitude (`|fx|`, `|f|`, `|tau|`, `|v|`, `|w|`), `t` (time since the phase began) or `time` (since the run began).",
        "until fz + fx > 3 N -> insert",
        "until fz > 3 N -> insert";
    FRAME = "TF0301", "frame-axes", Error,
        "compliance frame axes that are degenerate, not orthonormal or left-handed",
        "A compliance frame is an orthonormal, right-handed coordinate system (section 7.1). Give one or two axes (the rest are completed by the right-hand rule) or all three, orthogonal and right-handed.",
        "frame f { origin [0, 0, 0] mm; x along [1, 0, 0]; y along [1, 1, 0] }",
        "frame f { origin [0, 0, 0] mm; x along [1, 0, 0]; y along [0, 1, 0] }";
    UNRESOLVED = "TF0302", "unresolved-name", Error,
        "a name that refers to nothing declared",
        "Names of environments, tools, frames, features (`hole.axis`, `peg.tip`), axis variables and controllers must exist. The message lists what is available.",
        "frame f { origin peg.tip; z along hole.axes }",
        "frame f { origin peg.tip; z along hole.axis }";
    UNKNOWN_PHASE = "TF0401", "unknown-phase", Error,
        "a transition to a phase that does not exist",
        "Transitions (`until ... -> P`, `timeout ... -> P`, `abort when ... -> P`) go to a declared phase or to the terminal phases `done` and `fail`.",
        "until fz > 3 N -> insrt",
        "until fz > 3 N -> insert";
    UNREACHABLE = "TF0402", "unreachable-phase", Warning,
        "a phase no transition leads to",
        "Execution starts in the first declared phase and follows transitions. A phase nothing leads to never runs.",
        "phase a { ... until t > 1 s -> done }\nphase b { ... }",
        "phase a { ... until t > 1 s -> b }\nphase b { ... }";
    NO_PATH_TO_DONE = "TF0403", "no-path-to-done", Error,
        "the task can never succeed",
        "From the first phase, some sequence of transitions must reach `done`; otherwise every run ends in `fail` or stalls.",
        "phase a { ... timeout 2 s -> fail }",
        "phase a { ... until z <= -20 mm -> done; timeout 2 s -> fail }";
    STALL = "TF0404", "stall-without-timeout", Warning,
        "a phase that can wait forever",
        "A phase whose guards may never fire stalls the run. Give every phase a `timeout` so that a stuck robot fails in bounded time.",
        "phase approach { ... until fz > 3 N -> insert }",
        "phase approach { ... until fz > 3 N -> insert; timeout 2 s -> fail }";
    GUARD_NEVER_FIRES = "TF0405", "guard-never-fires", Error,
        "a guard whose condition cannot become true",
        "A force guard above the phase's abort threshold or the plant's force limit can never fire first; a force guard whose sign the contact cannot produce (the environment on a unilateral contact can only push, along its normal) never fires at all. A time guard at or beyond the timeout, a guard whose dwell is as long as the timeout, a force guard beyond the force the phase regulates exactly (the loop holds the setpoint: more than 10 % and four noise deviations above it never comes), and an angle guard at or beyond 180° (rotations are rotation vectors, which wrap) cannot fire either. Forces are the wrench the environment exerts on the tool, in the compliance frame.",
        "until fz < -3 N -> insert   # the hole pushes the peg along +z",
        "until fz > 3 N -> insert";
    DAMPING = "TF0501", "not-critically-damped", Warning,
        "trajectory gains that are not critically damped",
        "The trajectory loop u = ẍ_d + K_D ė + K_P e is critically damped when K_D² = 4 K_P (damping ratio 1), the default. Under-damped loops overshoot into the contact; over-damped loops are slow. Say `damping 1` or drop explicit gains.",
        "gains { bandwidth 20 Hz; damping 0.4 }",
        "gains { bandwidth 20 Hz; damping 1 }";
    BANDWIDTH = "TF0502", "bandwidth-too-high", Error,
        "a loop bandwidth too close to the control rate",
        "A sampled loop needs its bandwidth well below the control rate: taskframe requires bandwidth ≤ rate / 10 for trajectory and force loops.",
        "control { rate 100 Hz }\n... gains { bandwidth 30 Hz }",
        "control { rate 1 kHz }\n... gains { bandwidth 30 Hz }";
    FORCE_LOOP_UNSTABLE = "TF0503", "force-loop-unstable", Error,
        "a force or contact loop that is unstable at the control rate for a stiffness within the declared bound",
        "The force law (7-19) uses the estimate k̂_E; with the true k_E the loop gain scales by k_E/k̂_E (underestimating k_E raises the effective bandwidth, section 7.3.1). taskframe discretizes the closed loop (zero-order hold at the control rate, exact spring-mass plant, and the declared sensor's low-pass filter on the force the law reads) at the extremes and across the declared stiffness and mass bounds and reports the stiffness at which the spectral radius reaches 1. On the two-link arm the mass is the effective mass 1/(dᵀΛ⁻¹d) along the force row at each configuration the phase can visit: a stretched arm is light across itself and heavy along itself. Impedance-type phases are checked the same way on each axis a part's stiffness acts along: dynamic impedance control feeds the part's force back through its target k_D x̃' + k_P x̃ = F_E − F_d, whose rate (k_P + k_E)/k_D on a stiff part can be faster than the sampled loop follows (the tool bounces instead of resting at (7-12)); more k_D slows it. Under `controller admittance` the loop is the sampled admittance loop (states x, ẋ, the reference x_r and the sensor's filtered force, the reference moving at K_a·F̃ and the trajectory loop tracking it), checked the same way across the bounds.",
        "control { rate 200 Hz }\nenvironment wall { stiffness 1e7 N/m estimate 2e6 N/m within x5 }\n... gains { force_bandwidth 15 Hz }",
        "control { rate 1 kHz }\nenvironment wall { stiffness 1e6 N/m estimate 8e5 N/m within x2 }\n... gains { force_bandwidth 8 Hz }";
    BIAS_INFEASIBLE = "TF0504", "bias-infeasible", Error,
        "no bias force keeps contact within the limits (a warning where it rests on the minimum bias bound)",
        "Along every direction where a phase pushes on the environment (a force of fixed sign), the commanded force must exceed the minimum bias that keeps contact despite the declared uncertainty: (7-43) for hybrid and sliding force control, k_D·β²·k_dmax/λ (section 7.4.2) for impedance control. The bias QP looks for forces that meet these bounds and the ranges, exact values, plant force and torque limits (with the Coulomb drag μ·|f_n| the motion axes must overcome), damage limits (`max_force`, `max_torque`) and the screw's cam-out condition. When none exists, the diagnostic names the conflicting constraints (from the solver's infeasibility certificate) and, for each, the value that would make the problem feasible. Among exact constraints alone (a force range against a limit, friction's drag, cam-out) that is a proof and an error. Where a minimum bias is among them it is a warning: (7-43) is sufficient only (the bias that keeps contact against the worst estimate the bound allows), so contact is not proved, not shown lost; `lint --confirm` searches the declared range for a run that fails and makes it an error with the counterexample, or says it found none. (7-43) grows as k̂_E/(m̂λ²) and k̂_E·|ẋ|/λ: a fast force loop, a softer contact, a slower motion or a wider force range helps.",
        "plant cartesian { mass 1 kg; limits { force 10 N } }\nenvironment board: plane { ... stiffness 4e4 N/m estimate 4e4 N/m within x2 }\nphase write {\n  artificial { ...; fz in [2 N, 8 N] }\n  gains { force_bandwidth 5 Hz }\n}",
        "plant cartesian { mass 1 kg; limits { force 10 N } }\nenvironment board: plane { ... stiffness 4e3 N/m estimate 4e3 N/m within x2 }\nphase write {\n  artificial { ...; fz in [2 N, 8 N] }\n  gains { force_bandwidth 40 Hz; disturbance 0.5 N }\n}";
    ENTRY_SPEED = "TF0505", "entry-speed-too-high", Warning,
        "a phase drives into a contact faster than contact can be kept",
        "The velocity term 26·k̂_E·|ẋ|/λ of (7-43) (or its impedance analogue) grows with the speed along the pushing direction. When a phase's commanded motion carries the tool into the next phase's contact faster than the largest speed at which a feasible bias exists, the contact may bounce on entry. The same bound gives every phase's `max_safe_speeds` in the compiled artifact.",
        "phase approach { artificial { v = [0, 0, -50] mm/s; w = 0 } until fz > 1 N -> write }",
        "phase approach { artificial { v = [0, 0, -5] mm/s; w = 0 } until fz > 1 N -> write }";
    OUTSIDE_BOUND = "TF0506", "true-value-outside-bound", Error,
        "a true plant or environment value outside the bound declared around its estimate",
        "`stiffness 1e4 N/m estimate 2e4 N/m within x2` says the controller's estimate is within a factor 2 of the truth, and the robustness checks (TF0503, TF0504) are proofs over that bound. When the true value lies outside it, those proofs say nothing about this plant. Like TF0503 and TF0504 this error predicts a failure rather than an ill-formed task: `lint` fails, `run` and `batch` still simulate it, which is how a sweep maps a controller beyond the uncertainty it was designed for.",
        "environment wall { stiffness 1e4 N/m estimate 4e4 N/m within x2 }",
        "environment wall { stiffness 1e4 N/m estimate 4e4 N/m within x4 }";
    ARM_OUT_OF_REACH = "TF0507", "arm-out-of-reach", Error,
        "an arm that cannot put its tip where the task says",
        "The two-link arm reaches the annulus |l₁ − l₂| ≤ |x − base| ≤ l₁ + l₂ around its shoulder. Its `start_angles` must put the tip at the tool's `start` (within 1 mm, as the simulator requires), and a phase's planned motion (its commanded velocity integrated from the tool's start up to its timeout or an earlier `until t >= …`) must stay inside the annulus, and in the arm's plane (no world vz, no turn about a horizontal axis). A URDF arm's `start` must put its tip link at the tool's `start`, and each swept point must have a configuration within the joints' limits (the chapter's fictitious-arm inverse kinematics from the previous point, the tool's orientation held). Phases that may end on another guard first are not swept.",
        "plant two_link { link_lengths [0.5, 0.4] m; ...; start_angles [0, 0] deg }\ntool hand { start [0.9, 0, 0] m }\nphase reach { artificial { vx = 100 mm/s; ... }  until t >= 2 s -> done; timeout 3 s -> fail }",
        "phase reach { artificial { vx = -100 mm/s; ... }  until t >= 2 s -> done; timeout 3 s -> fail }";
    ARM_NEAR_SINGULARITY = "TF0508", "arm-near-singularity", Warning,
        "an arm planned through or near its singularity",
        "Where the two-link arm is stretched or folded (q₂ near 0° or 180°) its Jacobian loses rank: the tip cannot move along the arm, the end-effector law (7-34) divides by det J, and impedance control (7-5), τ = −Jᵀ K_P x̃, stalls when x̃ lies along the arm (section 7.2.2.1, Fig. 7-4). taskframe warns when a phase's planned configurations (the declared start, its commanded motion) bring the manipulability |det J|/(l₁l₂) = |sin q₂| below 0.1. A URDF arm of 6 or more joints is warned where the dexterity σ_min/σ_max of its Jacobian (linear rows divided by the arm's reach) falls below 0.01, about 5° from a UR5e's elbow, wrist or shoulder singularity. An antisymmetric K_A (`antisymmetric`) frees an impedance phase from the stall.",
        "plant two_link { ...; start_angles [0, 0] deg }\nphase pull { controller impedance; artificial { vx = -100 mm/s; ... } ... }",
        "phase pull { controller impedance; artificial { vx = -100 mm/s; ... }  gains { stiffness [200, 200, 200] N/m; antisymmetric 100 N/m } }";
    FILTER_LAGS_FORCE_LOOP = "TF0509", "filter-lags-force-loop", Warning,
        "the sensor's filter makes a force step overshoot",
        "The wrench sensor's low-pass filter is in the force loop: (7-19) acts on the filtered force, so a filter slow against the force bandwidth adds lag the law does not know of, and the loop that (7-18) says is critically damped rings. taskframe steps the sampled loop with the filter (the simulator's discretization, α = 1 − e^(−2π f_c T)) from contact at zero force to F_d at the controller's estimates, and warns when the step overshoots by more than 20 % where without the filter it would not. A filter that makes the loop unstable is TF0503.",
        "sensor wrench { filter 8 Hz }\nphase press { ...; artificial { ...; fz = 8 N }  gains { force_bandwidth 60 Hz } }",
        "sensor wrench { filter 300 Hz }\nphase press { ...; artificial { ...; fz = 8 N }  gains { force_bandwidth 60 Hz } }";
    UNUSED = "TF0601", "unused-declaration", Warning,
        "a declaration nothing uses",
        "A frame no phase uses, a tool no frame refers to when several are declared, a wrench sensor when no phase controls force, or a `let` nothing uses, is dead weight and often a sign of a typo elsewhere. An `# allow(CODE)` comment that silences no warning on its line (or names no rule, or an error, which cannot be allowed) is reported too, so an acknowledgement does not outlive the finding it was written for.",
        "frame spare { origin [0, 0, 0] mm; z along [0, 0, 1] }",
        "(remove the declaration, or use it with `frame spare` in a phase)";
    OUT_OF_RANGE = "TF0701", "value-out-of-range", Error,
        "a parameter outside its physical range",
        "Masses, stiffnesses, rates and lengths are positive; friction coefficients and damping ratios are non-negative; an estimate's bound contains 1 (the estimate can be right). (A true value outside its declared bound is TF0506.)",
        "plant cartesian { mass -1 kg }",
        "plant cartesian { mass 1 kg }";
    MISSING = "TF0702", "missing-property", Error,
        "a required declaration or property is absent",
        "Every task needs a plant with a mass, a control rate, a frame and at least one phase; environments need their geometry and stiffness.",
        "environment wall { position 0 mm }",
        "environment wall { position 0 mm; normal [0, 0, 1]; stiffness 1e6 N/m }";
    DUPLICATE = "TF0703", "duplicate-declaration", Error,
        "the same name or property declared twice",
        "Names of phases, frames, environments, tools and `let` values, and properties within a block, are unique; a `let` may not take a name the language gives a meaning (an axis variable such as `fz`, a signal such as `t` or `distance`, `pi`, `s`, a function).",
        "phase a { ... }\nphase a { ... }",
        "phase a { ... }\nphase b { ... }";
    UNKNOWN_PROPERTY = "TF0704", "unknown-property", Error,
        "a property the block does not have",
        "Each block kind has a fixed set of properties (see the language reference in docs/language.md). The message suggests the closest one.",
        "plant cartesian { weight 1 kg }",
        "plant cartesian { mass 1 kg }";
    FORCE_SIGN = "TF0801", "force-sign-against-contact", Error,
        "a commanded force of the sign the contact cannot produce",
        "Forces in a task are what the environment exerts on the tool, in the compliance frame. A unilateral contact (a wall, a plane, a hole's floor, a screw's head) can only push, along its normal: against a plane whose normal is the frame's +z, `fz` can only be positive. Robot force modes (UR's `force_mode`, ABB's Force Control) take the force the robot applies, which has the opposite sign; a setpoint copied from them asks the contact to pull, and the run loses contact.",
        "environment table: plane { ...; normal [0, 0, 1] }\nframe f { origin tool.tip; z along table.normal }\nphase press { artificial { ...; fz = -10 N } }",
        "phase press { artificial { ...; fz = 10 N } }";
    THREAD_AGAINST_SCREW = "TF0802", "thread-against-screw", Error,
        "a natural thread constraint that is not the declared screw's",
        "A screw's natural constraint couples the advance along its axis to the turn about it, vz = p·wz with p the lead. The phase's constraint must be the declared screw's: its lead the screw's `pitch`, and the axes it couples along the screw's axis (the frame's z along `screw.axis`). A constraint copied from another screw, or written in a frame that is not the screw's, describes a different thread than the one the simulator turns.",
        "environment screw { ...; pitch 0.5 mm/rev }\nphase drive { natural { ...; vz = 0.7 mm/rev * wz; tz = -0.7 mm/rev * fz } }",
        "phase drive { natural { ...; vz = 0.5 mm/rev * wz; tz = -0.5 mm/rev * fz } }";
    MOTION_AGAINST_HANDLE = "TF0803", "motion-against-handle", Error,
        "a gripped handle's tangential speed and turn that do not agree",
        "A handle of radius r turning at ω about its crank's or hinge's axis moves at r·ω along its tangent. A phase whose frame rides the handle and commands both must command them in that ratio: otherwise the grip strains, the part turns by what the speed says and the frame by what ω says, and guards on the angle or the frame's rotation fire at the wrong place.",
        "environment crank { ...; radius 100 mm }\nphase turn { artificial { vy = 80 mm/s; wz = 1 rad/s; ... } }",
        "phase turn { artificial { vy = 100 mm/s; wz = 1 rad/s; ... } }";
    PEG_DOES_NOT_FIT = "TF0804", "peg-does-not-fit", Error,
        "a tool at least as wide as the hole it goes into",
        "Peg-in-hole needs clearance: the tool's `diameter` must be below the hole's. With none, there is no insertion to simulate, and the simulator refuses the task.",
        "environment hole { ...; diameter 10 mm }\ntool peg { diameter 10.02 mm; ... }",
        "environment hole { ...; diameter 10.02 mm }\ntool peg { diameter 10 mm; ... }";
    NATURAL_AGAINST_GEOMETRY = "TF0805", "natural-against-geometry", Error,
        "natural constraints that are not what the declared contact implies",
        "A phase's natural constraints describe the contact (section 7.1): a face blocks motion along its normal and transmits no tangential force (Coulomb friction when the part declares it) and no torque; a hole's bore blocks the lateral motions and rates and transmits no axial force or torque; a screw's thread adds vz = p·wz and its reciprocal; a gripped crank or hinge handle blocks its radial and axial motion and the rates about radial and tangent; a gripped slider blocks the motion across its axis. `natural from ENV` writes those rows in the phase's frame, which needs an axis along each direction concerned. A hand-written natural block in a frame built on one environment's features must block the same axes the same way as one of that environment's contacts (a hole: its bore or its face): a wall that blocks a different axis than the phase says is the geometry and the spec disagreeing, and the controller then commands what the part forbids.",
        "environment wall { ...; normal [0, 0, 1] }\nframe f { origin tool.tip; z along wall.normal }\nphase press { natural { vx = 0; fy = 0; fz = 0; tx = 0; ty = 0; tz = 0 } }",
        "phase press { natural from wall }";
    START_INSIDE_PART = "TF0806", "start-inside-part", Warning,
        "a tool that starts behind the face of a wall or a plane",
        "The tool's `start` is behind the face of a wall or plane (negative distance along its outward normal). The simulator meets the part's full stiffness times the depth at the first step, a force no phase commanded; a real robot started there has already crashed.",
        "environment wall { position [0, 0, 0] mm; normal [0, 0, 1]; ... }\ntool probe { start [0, 0, -2] mm }",
        "tool probe { start [0, 0, 5] mm }";
    UNGUARDED_APPROACH = "TF0807", "unguarded-approach", Warning,
        "position control into a declared contact with no force guard or abort",
        "A phase in free space (`natural free`) that commands a constant velocity into a wall or plane it reaches before its timeout, with no guard or abort on a force, meets the part at full stiffness under position control: the force is then set by the stiffness and the motion loop, not by the task, until the timeout. Guard the approach on the contact force, or abort on it.",
        "phase approach { natural free; artificial { v = [0, 0, -10] mm/s; w = 0 }; until t > 2 s -> press; timeout 3 s -> fail }",
        "phase approach { ...; until fz > 2 N -> press; timeout 3 s -> fail }";
    WORK_LIMIT = "TF0901", "run-exceeds-work-limit", Warning,
        "a run would take more plant steps than `run` and `batch` allow",
        "The simulator steps the plant at ω·h ≤ 0.2 for the stiffest rate ω it meets (a contact's √(k_E/m) on the body it touches, a part's joint), every control tick, until the run's simulated-time limit (the phases' timeouts + 1 s; 10 s for a phase without one). A very stiff contact on a light body, a fast control rate or a long timeout multiplies the steps: 10¹² N/m on 1 kg at 1 kHz is 5,000 steps per tick. `run` and `batch` refuse a run above 10⁸ plant steps before its first tick (`--max-steps` raises the cap); lint warns, with the count, so the refusal is not the first a user hears of it.",
        "plant cartesian { mass 1 kg }\ncontrol { rate 1 kHz }\nenvironment wall { stiffness 1e14 N/m }\nphase press { ...; timeout 60 s -> fail }",
        "plant cartesian { mass 1 kg }\ncontrol { rate 1 kHz }\nenvironment wall { stiffness 1e6 N/m }\nphase press { ...; timeout 2 s -> fail }";
    EXPORT_COUPLED_AXIS = "TF1001", "export-coupled-axis", Error,
        "a task coordinate that combines axes, exported to a per-axis controller",
        "`taskframe export` only: UR's `force_mode`, ros2's admittance_controller, FZI's compliance controller and ABB's Force Control select compliance per axis of their frame. A task coordinate whose motion row combines axes (the screw's `vz = p/2π·wz`) has no axis to select. A natural coupled row of a force-controlled axis can still be exported with `--coupling feedforward`: the contact enforces the coupling, the program commands the coupled speed along the axis, and this becomes a warning saying so. An artificial coupled row, or one on a motion-controlled axis, is always refused.",
        "taskframe export screw_driving.task --target urscript",
        "taskframe export screw_driving.task --target urscript --coupling feedforward";
    EXPORT_MOVING_FRAME = "TF1002", "export-moving-frame", Error,
        "a compliance frame the export target cannot follow",
        "`taskframe export` only: a frame that turns with a part (a crank's or hinge's handle) or follows a surface's curve must be recomputed while the phase runs. The URScript export recomputes handle frames every cycle from the TCP; no target follows a surface's tangent, and the ROS targets and RAPID take a frame fixed in the world or riding a robot link.",
        "frame contact { origin surface.contact; z along surface.normal }\n# exported to urscript",
        "frame f { origin tool.tip }   # fixed axes; the phase commands along them";
    EXPORT_LAW = "TF1003", "export-law-approximated", Warning,
        "the target runs a different control law than the one simulated",
        "`taskframe export` only: the target has no equivalent of the phase's law and runs its nearest one. The warning names the difference (a sliding-mode or dynamic-impedance law run as the target's nearest force loop, the first-order admittance law run through the admittance_controller's mass and damping, motion axes under ABB Force Control, a stiffness's off-diagonal terms dropped), so the simulated robustness is not taken for the robot's.",
        "phase press { controller sliding ... }   # exported to urscript",
        "phase press { controller hybrid ... }";
    EXPORT_UNSUPPORTED = "TF1004", "export-unsupported", Error,
        "a feature the export target cannot express",
        "`taskframe export` only: the phase uses something the target has no instruction or parameter for (impedance on UR's force mode, a path under ABB Force Control, a guard on a screw's angle, a parameter outside the controller's range). The message names it and the help says what the target can do instead.",
        "phase press { controller impedance; gains { stiffness [400, 400, 400] N/m } }   # to urscript",
        "export the phase to ros2-admittance or cartesian-controllers";
    EXPORT_LOOP = "TF1005", "export-loop-fails", Error,
        "the exported force loop fails under the target's own law",
        "`taskframe export` only: each force axis of each phase is stepped as a one-degree-of-freedom loop under the target's own law (UR's force mode, ros2's admittance rule, FZI's forward-dynamics solver), with the exported parameters read back from the files, the robot's position servo and one cycle of delay, at both ends of the declared contact stiffness range (docs/targets.md). A loop that diverges, still rings after 3 s or settles more than 2 % from its setpoint refuses the export: the robot would bounce on the part or press with the wrong force. The message names the stiffness and the help the parameter to change.",
        "control { rate 1 kHz }   # 30 Hz servo\nenvironment table: wall { ...; stiffness 2e4 N/m within x2 }\nphase press { ...; gains { force_bandwidth 90 Hz } }   # exported to ros2-admittance",
        "control { rate 1 kHz; servo 200 Hz }   # the arm's position loop at the tool, measured";
    EXPORT_VERIFY = "TF1006", "export-verify-fails", Error,
        "the task fails its `expect` block under the target's own law",
        "`taskframe export` only, run by default (`--no-verify` skips it): before anything is written, the whole task runs under the target's own law with the exported parameters read back (`run --as TARGET`), at the nominal contact stiffness and at both ends of its declared range. A case that fails the task's `expect` block refuses the export: the diagnostic points at the first expectation that failed, says what was measured in which case, and gives the `taskframe run … --as TARGET` command that replays it. Where TF1005 finds a force loop that cannot settle, this finds a task that settles too late, overshoots a limit, or trips an abort on the way (a 60 Hz force bandwidth behind a 30 Hz servo).",
        "phase rise { ...; gains { force_bandwidth 60 Hz }; until t >= 0.04 s -> hold }\nexpect { min fz > 9 N during hold }   # exported to urscript (30 Hz servo)",
        "phase rise { ...; gains { force_bandwidth 15 Hz }; until t >= 0.15 s -> hold }";
    EXPORT_BIAS_IN_CONTACT = "TF1007", "export-bias-in-contact", Warning,
        "the task starts in contact, so the program cannot zero the F/T sensor in free space",
        "`taskframe export` only: a force-torque sensor is zeroed (UR's `zero_ftsensor()`, ABB's `FCCalib`, a ROS driver's zero service) with nothing touching the tool; zeroed under load it reads the load as zero, and every force setpoint is then off by it (a 10 N press zeroed at 10 N presses 20 N). The exports zero the sensor before the first phase when that phase is in free space (`natural free`). A task whose first phase is already in contact, a grip or a press from rest, cannot: the program leaves it out, the sequence says `zero_sensor: before_contact`, and this warning asks for it to be done by hand, in free space, before the tool is brought to the start. The simulator's sensor has no bias: this is about the robot, not the run.",
        "phase press { natural { vz = 0; ... }; artificial { fz = 10 N; ... } }   # the first phase",
        "phase approach { natural free; artificial { v = [0, 0, -5] mm/s; w = 0 }; until fz > 1 N -> press; timeout 2 s -> fail }";
}

/// The export rules: found by `taskframe export`, not by lint; their
/// fixtures are in `tests/fixtures/export/`.
pub const EXPORT: &[Code] = &[
    EXPORT_COUPLED_AXIS,
    EXPORT_MOVING_FRAME,
    EXPORT_LAW,
    EXPORT_UNSUPPORTED,
    EXPORT_LOOP,
    EXPORT_VERIFY,
    EXPORT_BIAS_IN_CONTACT,
];

/// Errors that predict a failing run rather than an ill-formed task: the task
/// is still analysed and compiled, `lint` and `compile` still fail, and `run`
/// simulates it anyway, to show the failure (the negative controls).
pub const PREDICTIVE: &[Code] = &[FORCE_LOOP_UNSTABLE, BIAS_INFEASIBLE, OUTSIDE_BOUND];

pub fn lookup(code: &str) -> Option<&'static Rule> {
    let code = code.trim().to_ascii_uppercase();
    RULES
        .iter()
        .find(|r| r.code.0 == code || r.name.eq_ignore_ascii_case(&code))
}

impl Code {
    pub fn rule(self) -> &'static Rule {
        RULES
            .iter()
            .find(|r| r.code == self)
            .expect("every Code constant is in RULES")
    }
}

/// The long text `taskframe explain CODE` prints.
pub fn explain(rule: &Rule) -> String {
    let sev = match rule.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    };
    format!(
        "{} {} ({sev}): {}\n\n{}\n\nWrong:\n{}\n\nRight:\n{}\n",
        rule.code.0,
        rule.name,
        rule.summary,
        rule.description,
        indent(rule.wrong),
        indent(rule.right)
    )
}

fn indent(s: &str) -> String {
    s.lines()
        .map(|l| format!("    {l}"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_well_formed() {
        let mut seen = std::collections::HashSet::new();
        for r in RULES {
            assert!(seen.insert(r.code.0), "duplicate {}", r.code.0);
            assert!(r.code.0.starts_with("TF") && r.code.0.len() == 6);
            assert_eq!(r.code.rule().name, r.name);
        }
        assert_eq!(lookup("tf0201").unwrap().name, "overspecified-axis");
        assert_eq!(lookup("duality").unwrap().code, DUALITY);
    }
}
