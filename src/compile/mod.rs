//! `CheckedTask → CompiledTask`: the serializable artifact the runtime
//! executes (schema `taskframe/compiled/3`, [`crate::model::artifact`]), with
//! each phase's bias QP solved. [`phase`] builds σ, R and the projections,
//! [`explain()`] the readable table of `compile --explain`.

mod explain;
mod phase;

pub(crate) use explain::explain;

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
pub(crate) fn compile(task: &CheckedTask, file: &SourceFile) -> (CompiledTask, Vec<Diagnostic>) {
    let tb = bias::solve(task, file);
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
    let diagnostics = lints::bias(&lints::BiasCx {
        findings: &tb.findings,
    });
    (artifact, diagnostics)
}
