//! `CheckedTask → CompiledTask`: the serializable artifact the runtime
//! executes (schema `taskframe/compiled/3`, [`crate::model::artifact`]), with
//! each phase's bias QP solved. [`phase`] builds σ, R and the projections,
//! [`explain()`] the readable table of `compile --explain`.

mod explain;
mod phase;

pub(crate) use explain::{FrameVisit, Nominal, explain};

use crate::analysis::lints;
use crate::bias;
use crate::diagnostic::Diagnostic;
use crate::model::artifact::*;
use crate::model::axis;
use crate::source::SourceFile;

/// Compile a checked task, solving each phase's bias QP. Analysis has proven
/// every phase has six independent motion rows and six independent wrench
/// rows, so the inverses exist. The diagnostics are the bias QP's (TF0504,
/// TF0505); an artifact with an infeasible bias records it in its `bias.status`.
pub(crate) fn compile(
    task: &CheckedTask,
    file: &SourceFile,
    fixes: bias::Fixes,
) -> (CompiledTask, Vec<Diagnostic>) {
    let tb = bias::solve(task, file, fixes);
    let phases = task
        .phases
        .iter()
        .zip(tb.phases)
        .map(|(p, b)| phase::phase(task, p, b))
        .collect();
    let artifact = CompiledTask {
        schema: SCHEMA.to_string(),
        task: task.name.clone(),
        doc: task.doc.clone(),
        source: file.path.clone(),
        axes: axis::AXES.map(String::from),
        world: task.world.clone(),
        plant: task.plant.clone(),
        control: task.control.clone(),
        sensor: task.sensor.clone(),
        environments: task.environments.clone(),
        tools: task.tools.clone(),
        frames: task.frames.clone(),
        phases,
        expectations: task.expectations.clone(),
    };
    let mut diagnostics = match fixes {
        bias::Fixes::Compute => lints::bias(&lints::BiasCx {
            findings: &tb.findings,
        }),
        bias::Fixes::Skip => Vec::new(),
    };
    // an infeasible phase's bias report holds no solution (NaN values, and
    // TF0504 says why); everything else must be a number
    use crate::model::finite::Seg;
    let infeasible: Vec<usize> = artifact
        .phases
        .iter()
        .enumerate()
        .filter(|(_, p)| p.bias.status != crate::model::bias::BiasStatus::Solved)
        .map(|(i, _)| i)
        .collect();
    let skip = |path: &[Seg]| matches!(path, [Seg::Key("phases"), Seg::Index(i), Seg::Key("bias")] if infeasible.contains(i));
    if let Some(path) = crate::model::finite::first_non_finite_except(&artifact, &skip) {
        diagnostics.push(not_finite(task, &path));
    }
    (artifact, diagnostics)
}

/// A compiled value that overflowed (every declared value is finite, but a
/// derived one is not: a tool inertia from a 1e300 mm diameter, gains from
/// a 1e300 kg mass): TF0701 at the declaration its path starts in.
fn not_finite(task: &CheckedTask, path: &crate::model::finite::Path) -> Diagnostic {
    use crate::model::finite::Seg;
    let span = match path.0.as_slice() {
        [Seg::Key("tools"), Seg::Index(i), ..] => task.tools.get(*i).map(|t| t.span),
        [Seg::Key("environments"), Seg::Index(i), ..] => task.environments.get(*i).map(|e| e.span),
        [Seg::Key("phases"), Seg::Index(i), ..] => task.phases.get(*i).map(|p| p.span),
        [Seg::Key("sensor"), ..] => task.sensor.as_ref().map(|s| s.span),
        _ => None,
    }
    .unwrap_or(task.plant.span);
    Diagnostic::new(
        crate::rules::OUT_OF_RANGE,
        span,
        format!("a value derived from this declaration is not a finite number (`{path}` of the compiled task)"),
    )
    .primary("a value here is too large or too small for what is computed from it")
    .help("use magnitudes a robot cell has: the compiled task multiplies and squares them")
}
