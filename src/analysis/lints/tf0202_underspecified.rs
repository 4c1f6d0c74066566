//! TF0202 underspecified-axis: a phase without a natural or an artificial
//! block, or a direction no constraint of a kind fixes. Natural and
//! artificial motion constraints together must fix all six twist directions,
//! and the force constraints all six wrench directions; the free directions
//! are the null space of the rows. Not reported where a direction is fixed
//! twice (TF0201): the other kind's gap is that error's echo.

use super::Cx;
use crate::analysis::constraints::describe;
use crate::diagnostic::Diagnostic;
use crate::kernel::algebra::Row;
use crate::rules;
use crate::syntax::ast::PhaseDecl;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    for p in &cx.task.phases {
        let ph = p.ast;
        if ph.natural.is_empty() {
            out.push(
                Diagnostic::new(rules::UNDERSPECIFIED, ph.name.span, format!("phase `{}` has no natural constraints", ph.name.name))
                    .help("say what the contact fixes: `natural free` in free space, or `natural { vz = 0; fx = 0; ... }`"),
            );
        }
        if ph.artificial.is_empty() {
            out.push(
                Diagnostic::new(rules::UNDERSPECIFIED, ph.name.span, format!("phase `{}` has no artificial constraints", ph.name.name))
                    .help("say what to command along each free direction: `artificial { v = [0, 0, -10] mm/s; w = 0 }`"),
            );
        }
        let Some(a) = &p.algebra else { continue };
        for free in &a.free_motion {
            out.push(diagnostic(ph, free, true));
        }
        for free in &a.free_wrench {
            out.push(diagnostic(ph, free, false));
        }
    }
}

fn diagnostic(ph: &PhaseDecl, free: &Row, motion: bool) -> Diagnostic {
    let what = if motion { "motion" } else { "force" };
    let dir = describe(free, motion);
    let dual = describe(free, !motion);
    Diagnostic::new(
        rules::UNDERSPECIFIED,
        ph.name.span,
        format!(
            "{what} along `{dir}` is not specified in phase `{}`",
            ph.name.name
        ),
    )
    .primary("in this phase")
    .help(format!(
        "add an artificial constraint on `{dir}` (e.g. `{dir} = 0`), or a natural one if the contact fixes it{}",
        if motion {
            format!(" (then command `{dual}`)")
        } else {
            String::new()
        }
    ))
}
