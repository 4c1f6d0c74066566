//! Export: what lint proved and the simulator confirmed, in the terms of the
//! controller that will run it. One module per target, all from one
//! [`plan`] of the compiled artifact:
//!
//! - [`urscript`]: a URScript program around UR's `force_mode`;
//! - [`ros2`]: ros2_control `admittance_controller` parameter files and a
//!   phase sequence a sequencer node executes;
//! - [`fzi`]: FZI `cartesian_compliance_controller` parameter files and the
//!   same sequence, with its target wrench;
//! - [`rapid`]: an ABB RAPID module on Force Control.
//!
//! Sign convention on every target: taskframe's wrench is what the
//! environment exerts on the tool (section 7.1's natural constraints); the
//! controllers take the wrench the robot applies, so the exported wrench is
//! −w_d. Positions and frames are in the world, taken to be the robot's base
//! frame. What a target cannot do is refused with a located diagnostic
//! (TF1001–TF1004), never approximated silently; what it does differently
//! is a warning naming the difference.

pub mod derive;
pub mod fzi;
pub mod plan;
pub mod rapid;
pub mod readback;
pub mod ros2;
pub mod sequence;
pub mod urscript;
pub mod verify;

use crate::diagnostic::Diagnostic;
use crate::model::artifact::{CheckedTask, CompiledTask};

/// A controller to export to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Universal Robots' URScript, `force_mode` (e-Series script manual).
    Urscript,
    /// ros2_control's `admittance_controller` (ros-controls/ros2_controllers).
    Ros2Admittance,
    /// FZI's `cartesian_compliance_controller` (fzi-forschungszentrum-informatik/cartesian_controllers).
    CartesianControllers,
    /// ABB RAPID with Force Control.
    Rapid,
}

impl Target {
    pub const ALL: [Target; 4] = [
        Target::Urscript,
        Target::Ros2Admittance,
        Target::CartesianControllers,
        Target::Rapid,
    ];

    /// The name `--target` takes.
    pub fn name(self) -> &'static str {
        match self {
            Target::Urscript => "urscript",
            Target::Ros2Admittance => "ros2-admittance",
            Target::CartesianControllers => "cartesian-controllers",
            Target::Rapid => "rapid",
        }
    }

    /// Whether the export is several files (written into a directory).
    pub fn is_multi_file(self) -> bool {
        matches!(self, Target::Ros2Admittance | Target::CartesianControllers)
    }

    /// The target `--target` names `name`.
    pub fn from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The targets whose law `run --as` and a batch's `as:` simulate (ABB's
    /// damping is not in the exported module, docs/targets.md).
    pub const SIMULATED: [Target; 3] = [
        Target::Urscript,
        Target::Ros2Admittance,
        Target::CartesianControllers,
    ];
}

impl serde::Serialize for Target {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Target {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Target, D::Error> {
        let name = String::deserialize(d)?;
        Target::from_name(&name).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown export target `{name}` (one of {})",
                Target::ALL.map(Target::name).join(", ")
            ))
        })
    }
}

/// What to do with a task coordinate that couples axes (the screw's thread).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Coupling {
    /// Refuse it (TF1001): the target selects compliance per axis.
    #[default]
    Refuse,
    /// A natural coupled row of a compliant axis: the contact enforces it,
    /// and the program commands the coupled speed along that axis (a
    /// warning says so). Targets without a velocity feedforward still refuse.
    Feedforward,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Options {
    pub coupling: Coupling,
}

/// One file of an export.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// File name (no directory).
    pub name: String,
    pub text: String,
}

/// An export: its files, when nothing refused it, and every diagnostic.
#[derive(Clone, Debug)]
pub struct Export {
    pub files: Vec<Output>,
    pub diagnostics: Vec<Diagnostic>,
    /// Each phase's head in the task, in the artifact's order (where a
    /// diagnostic about a phase points).
    pub phase_spans: Vec<crate::source::Span>,
}

impl Export {
    pub fn refused(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Export a compiled task to a target. `task` is the checked task the
/// artifact was compiled from (for the spans of the diagnostics). With an
/// error among the diagnostics, `files` is empty.
pub fn export(
    file: &crate::source::SourceFile,
    task: &CheckedTask,
    artifact: &CompiledTask,
    target: Target,
    opts: &Options,
) -> Export {
    let (plan, mut diagnostics) = plan::plan(file, task, artifact, opts);
    let _ = plan::unwritable();
    let files = match target {
        Target::Urscript => urscript::write(&plan, artifact, &mut diagnostics),
        Target::Ros2Admittance => ros2::write(&plan, artifact, &mut diagnostics),
        Target::CartesianControllers => fzi::write(&plan, artifact, &mut diagnostics),
        Target::Rapid => rapid::write(&plan, artifact, &mut diagnostics),
    };
    if let Some(x) = plan::unwritable() {
        diagnostics.push(unwritable(x));
    }
    // the exported loop under the target's own law, from the files written
    let phase_spans: Vec<_> = plan.phases.iter().map(|p| p.span).collect();
    if !diagnostics.iter().any(Diagnostic::is_error)
        && let Ok(program) = readback::read(target, &files, artifact)
    {
        diagnostics.extend(verify::loop_findings(
            artifact,
            &program,
            target,
            &phase_spans,
        ));
    }
    crate::diagnostic::sort(&mut diagnostics);
    let files = if diagnostics.iter().any(Diagnostic::is_error) {
        Vec::new()
    } else {
        files
    };
    Export {
        files,
        diagnostics,
        phase_spans,
    }
}

/// A file stem from a task name: letters, digits and `_` only.
pub(crate) fn ident(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.starts_with(|c: char| c.is_ascii_digit()) || s.is_empty() {
        format!("t_{s}")
    } else {
        s
    }
}

/// The refusal of an export that would write `x` ([`plan::num`]'s limits).
fn unwritable(x: f64) -> Diagnostic {
    Diagnostic::new(
        crate::rules::EXPORT_UNSUPPORTED,
        crate::source::Span::default(),
        format!(
            "the export would write the number {x:e}: a controller's parameters are finite and below {:e}",
            plan::NUMBER_LIMIT
        ),
    )
    .help("a value of the task (a stiffness, a mass, a gain) is out of any robot's range, or a derived value overflowed: check the task's numbers")
}

/// YAML text of an export file, its numbers under [`plan::num`]'s limit (a
/// non-finite or huge one refuses the export; the YAML writer's shortest
/// form, an exponent where one is due, keeps small ones short); a value
/// YAML cannot write (none of ours should) is an error diagnostic, never a
/// silently empty file.
pub(crate) fn to_yaml<T: serde::Serialize>(value: &T, diags: &mut Vec<Diagnostic>) -> String {
    let out_of_range = |x: f64| !x.is_finite() || x.abs() >= plan::NUMBER_LIMIT;
    if let Some((path, x)) =
        crate::model::finite::first_number_where(value, &|_| false, &out_of_range)
    {
        let mut d = unwritable(x);
        d.message = format!("{} (at `{path}`)", d.message);
        diags.push(d);
        return String::new();
    }
    match crate::yaml::to_string(value) {
        Ok(t) => t,
        Err(e) => {
            diags.push(Diagnostic::new(
                crate::rules::EXPORT_UNSUPPORTED,
                crate::source::Span::default(),
                format!("cannot write the export: {e}"),
            ));
            String::new()
        }
    }
}
