//! TF0201 overspecified-axis: a direction whose motion, or whose force, is
//! fixed twice (section 7.1: one cannot specify both voltage and current
//! across a resistor). A row in the span of the rows before it (natural
//! first, then artificial) repeats them; with a coupled natural constraint
//! (the screw's thread) this is a subspace question, and the help names the
//! dual variable to command instead.

use super::Cx;
use crate::analysis::constraints::describe;
use crate::analysis::facts::Repeat;
use crate::diagnostic::Diagnostic;
use crate::model::task::{ConstraintRow, Origin};
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    for p in &cx.task.phases {
        let Some(a) = &p.algebra else { continue };
        for r in &a.repeated_motion {
            out.push(diagnostic(&p.rows.motion, r, true));
        }
        for r in &a.repeated_wrench {
            out.push(diagnostic(&p.rows.wrench, r, false));
        }
    }
}

fn origin_word(o: Origin) -> &'static str {
    match o {
        Origin::Natural => "natural constraint",
        Origin::Artificial => "commanded",
    }
}

fn diagnostic(rows: &[ConstraintRow], r: &Repeat, motion: bool) -> Diagnostic {
    let what = if motion { "motion" } else { "force" };
    let row = &rows[r.row];
    let dir = describe(&row.coef, motion);
    let mut d = Diagnostic::new(
        rules::OVERSPECIFIED,
        row.span,
        format!("{what} along `{dir}` is fixed twice"),
    )
    .primary(format!(
        "{} here",
        if row.origin == Origin::Natural {
            "natural constraint again"
        } else {
            "commanded again"
        }
    ));
    for j in &r.on {
        let other = &rows[*j];
        d = d.label(
            other.span,
            format!("{} here: `{}`", origin_word(other.origin), other.text),
        );
    }
    let dual = |c: &[f64; 6]| describe(c, !motion);
    let coupled =
        r.on.iter()
            .any(|j| rows[*j].coef.iter().filter(|c| c.abs() > 0.0).count() > 1);
    let other_cmd =
        r.on.iter()
            .map(|j| &rows[*j])
            .find(|r| r.origin == Origin::Artificial);
    let help = match (
        row.origin,
        r.on.iter().any(|j| rows[*j].origin == Origin::Natural),
    ) {
        (Origin::Artificial, true) if coupled => match other_cmd {
            Some(o) => format!(
                "the natural constraint couples these axes, so they leave one free direction, not two: keep `{}` and replace `{}` with a {} constraint (`{} = ...`)",
                row.text,
                o.text,
                if motion { "force" } else { "motion" },
                dual(&o.coef)
            ),
            None => format!(
                "the natural constraint already fixes this combination: command the {} `{}` instead",
                if motion { "force" } else { "motion" },
                dual(&row.coef)
            ),
        },
        (Origin::Artificial, true) => format!(
            "the contact already fixes {what} along `{dir}`: command the {} `{}` instead",
            if motion { "force" } else { "motion" },
            dual(&row.coef)
        ),
        (Origin::Artificial, false) => format!("remove one of the commands on `{dir}`"),
        (Origin::Natural, _) => "remove the repeated natural constraint".to_string(),
    };
    d.help(help)
}
