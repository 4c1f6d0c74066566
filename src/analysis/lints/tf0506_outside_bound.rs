//! TF0506 true-value-outside-bound: `stiffness 1e4 N/m estimate 2e4 N/m
//! within x2` says the controller's estimate is within a factor 2 of the
//! truth, and the robustness checks (TF0503, TF0504) are proofs over that
//! bound; a true value outside it makes them say nothing about this plant.
//! Predictive: `run` and `batch` still simulate it (that is how a sweep maps a
//! controller beyond its design bound).

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    for (key, u, span) in &cx.task.bounded {
        let ratio = u.estimate / u.value;
        let [lo, hi] = u.ratio_bounds;
        if ratio < lo * (1.0 - 1e-9) || ratio > hi * (1.0 + 1e-9) {
            out.push(
                Diagnostic::new(
                    rules::OUTSIDE_BOUND,
                    *span,
                    format!(
                        "the true `{key}` is outside the declared bound: estimate/true = {} is not in [{}, {}]",
                        fmt_num(ratio),
                        fmt_num(lo),
                        fmt_num(hi)
                    ),
                )
                .help("widen the bound or correct the estimate: the robustness checks (TF0503, TF0504) hold only within it"),
            );
        }
    }
}
