//! TF0501 not-critically-damped: the trajectory loop u = ẍ_d + K_D ė + K_P e
//! is critically damped when K_D² = 4 K_P (damping ratio 1, the default).
//! Under-damped loops overshoot into the contact; over-damped loops are slow.
//! Also: explicit `kp` without `kd` (or the reverse), whose partner then
//! comes from the bandwidth.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::model::axis::AXES;
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    for p in &cx.task.phases {
        let g = &p.gains;
        let s = &g.spans;
        let span_of = |x: Option<crate::source::Span>| x.unwrap_or(s.block);
        if s.kp.is_some() != s.kd.is_some() {
            let (k, span) = match s.kp {
                Some(sp) => ("kp", sp),
                None => ("kd", span_of(s.kd)),
            };
            out.push(
                Diagnostic::new(
                    rules::DAMPING,
                    span,
                    format!("`{k}` is given alone; the other gain comes from the bandwidth"),
                )
                .help("give both `kp` and `kd`, or neither"),
            );
        }
        if (g.damping - 1.0).abs() > 1e-6 {
            out.push(
                Diagnostic::new(
                    rules::DAMPING,
                    span_of(s.damping),
                    format!(
                        "trajectory gains are not critically damped: ζ = {}",
                        fmt_num(g.damping)
                    ),
                )
                .help(
                    "use `damping 1` (K_D² = 4 K_P) unless the overshoot or slowness is intended",
                ),
            );
        } else if s.kp.is_some()
            && s.kd.is_some()
            && let Some(i) = (0..6)
                .find(|i| (g.kd[*i] * g.kd[*i] - 4.0 * g.kp[*i]).abs() > 1e-6 * 4.0 * g.kp[*i])
        {
            out.push(
                Diagnostic::new(
                    rules::DAMPING,
                    span_of(s.kd),
                    format!(
                        "trajectory gains are not critically damped on axis {}: K_D = {} but 2√K_P = {}",
                        AXES[i],
                        fmt_num(g.kd[i]),
                        fmt_num(2.0 * g.kp[i].sqrt())
                    ),
                )
                .help("set K_D = 2√K_P for each axis, or give `bandwidth` and `damping 1`"),
            );
        }
    }
}
