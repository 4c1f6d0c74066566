//! TF0505's finding: a phase whose commanded motion carries the tool into the
//! next phase's contact faster than a bias there can keep it.

use super::EntrySpeed;
use super::inputs::{Bound, Inputs, coupling, frame_rotation};
use super::report::var_name;
use crate::model::task::{CheckedTask, PhaseId, PhaseRef};

/// TF0505: a phase entered from another whose commanded motion drives the
/// tool along a unilateral coordinate faster than a feasible bias allows.
pub(super) fn entry_speeds(
    task: &CheckedTask,
    all: &[Inputs],
    uppers: &[Vec<f64>],
) -> Vec<EntrySpeed> {
    let mut out = Vec::new();
    // the phases with a transition into each phase, in declaration order
    // (one pass, not a scan of every phase per phase)
    let mut preds: Vec<Vec<usize>> = vec![Vec::new(); task.phases.len()];
    for (a, pa) in task.phases.iter().enumerate() {
        for t in &pa.transitions {
            if let PhaseRef::Phase(PhaseId(b)) = t.target
                && b != a
                && b < preds.len()
                && preds[b].last() != Some(&a)
            {
                preds[b].push(a);
            }
        }
    }
    for (b, (pb, ib)) in task.phases.iter().zip(all).enumerate() {
        if uppers[b].len() != ib.unilateral.len() || ib.unilateral.is_empty() {
            continue;
        }
        let rb = frame_rotation(&task.frames[pb.frame.0]);
        for &a in &preds[b] {
            let pa = &task.phases[a];
            let ia = &all[a];
            let ra = frame_rotation(&task.frames[pa.frame.0]);
            // twist of phase a's commands, in phase b's frame
            let to_b = rb.transpose() * ra;
            for (i, u) in ib.unilateral.iter().enumerate() {
                let v = &ib.vars[u.var];
                let dir_b = nalgebra::Vector3::new(v.direction[0], v.direction[1], v.direction[2]);
                let dir_a = to_b.transpose() * dir_b;
                let dir: [f64; 6] = [dir_a[0], dir_a[1], dir_a[2], 0.0, 0.0, 0.0];
                let Some((m, speed)) = ia
                    .motions
                    .iter()
                    .map(|m| (m, coupling(m, &dir) * m.speed))
                    .max_by(|x, y| x.1.total_cmp(&y.1))
                else {
                    continue;
                };
                let total = ia.speed_along(&dir);
                let (rel, e0, e1) = u.bound.coefficients(ib.lambda);
                let upper = uppers[b][i];
                if e1 <= 0.0 || !upper.is_finite() || speed <= 0.0 {
                    continue;
                }
                let need = (e0 + e1 * total) / (1.0 - rel);
                if need <= upper {
                    continue;
                }
                let safe = ((1.0 - rel) * upper - e0) / e1;
                out.push(EntrySpeed {
                    from: pa.name.clone(),
                    to: pb.name.clone(),
                    motion_span: m.span,
                    speed: total,
                    safe: safe.max(0.0),
                    var: var_name(v),
                    var_span: v.span,
                    need,
                    bound: match u.bound {
                        Bound::Sliding { .. } => "7-43",
                        Bound::Impedance { .. } => "7.4.2",
                    },
                    upper,
                });
            }
        }
    }
    out
}
