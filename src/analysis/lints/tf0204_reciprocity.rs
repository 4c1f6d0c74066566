//! TF0204 non-reciprocal: an ideal (frictionless) contact's reaction wrench
//! does no work on the motions it allows, A_n B_nᵀ = 0 with the pairing
//! v·f + w·tau at the frame origin. A coupled force constraint that violates
//! it is usually a sign or pitch mistake; `friction` rows, which dissipate,
//! are exempt.

use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    for p in &cx.task.phases {
        let Some(a) = &p.algebra else { continue };
        for &(m, f) in &a.non_reciprocal {
            let (m, f) = (&p.rows.motion[m], &p.rows.wrench[f]);
            out.push(
                Diagnostic::new(
                    rules::RECIPROCITY,
                    f.span,
                    format!("natural force constraint `{}` does work along a motion the contact allows", f.text),
                )
                .primary("not reciprocal")
                .label(m.span, format!("to this natural motion constraint: `{}`", m.text))
                .help("an ideal contact's reaction does no work on the motion it allows (v·f + w·tau = 0): check the sign and the coefficient; for Coulomb friction write `friction fx, fy = MU * |fz|`"),
            );
        }
    }
}
