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

/// How far the damping ratio of explicit gains may be from 1 before it is
/// reported: 0.1 %, well above what rounding K_P and K_D to four significant
/// digits does (at most about 0.01 %), well below a deliberate choice.
const ZETA_TOLERANCE: f64 = 1e-3;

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
            && let Some(i) = (0..6).find(|i| {
                // the damping ratio ζ = K_D/(2√K_P) off 1 by more than gains
                // rounded to four digits can be (377 for 2√35530 = 376.99)
                let zeta = g.kd[*i] / (2.0 * g.kp[*i].sqrt());
                g.kp[*i] > 0.0 && (zeta - 1.0).abs() > ZETA_TOLERANCE
            })
        {
            let zeta = g.kd[i] / (2.0 * g.kp[i].sqrt());
            out.push(
                Diagnostic::new(
                    rules::DAMPING,
                    span_of(s.kd),
                    format!(
                        "trajectory gains are not critically damped on axis {}: K_D = {} but 2√K_P = {} (damping ratio {})",
                        AXES[i],
                        fmt_num(g.kd[i]),
                        fmt_num(2.0 * g.kp[i].sqrt()),
                        fmt_num((zeta * 1e3).round() / 1e3)
                    ),
                )
                .help("set K_D = 2√K_P for each axis, or give `bandwidth` and `damping 1`"),
            );
        }
    }
}
