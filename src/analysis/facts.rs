//! What the constraint algebra of section 7.1 finds in one phase's rows,
//! computed once and read by the lints that report it (TF0201–TF0204) and by
//! those that need well-posed rows (TF0503).
//!
//! Rows are taken natural first, then artificial, each in source order. The
//! findings cascade as a person reads them: a direction fixed twice hides the
//! other kind's missing directions (they are its echo), and duality and
//! reciprocity are judged only on complete rows.

use crate::kernel::algebra::{self, Row, RowStatus};
use crate::model::task::{ConstraintRow, Origin, Setpoint};

/// A row that repeats the span of earlier ones: its index in the phase's rows
/// and the indices of the rows it combines.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Repeat {
    pub(super) row: usize,
    pub(super) on: Vec<usize>,
}

/// A natural force row in the span of natural motion rows (TF0203): the force
/// row and the motion rows, by index in the phase's rows.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Overlap {
    pub(super) wrench: usize,
    pub(super) motions: Vec<usize>,
}

/// The algebra's findings on one phase, each list empty when clean or not judged.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Algebra {
    /// Motion and wrench rows fixed twice (TF0201).
    pub(super) repeated_motion: Vec<Repeat>,
    pub(super) repeated_wrench: Vec<Repeat>,
    /// Free directions (the null spaces), judged only when nothing repeats (TF0202).
    pub(super) free_motion: Vec<Row>,
    pub(super) free_wrench: Vec<Row>,
    /// Natural force rows that overlap natural motion rows, and directions
    /// left to neither, judged only on complete rows (TF0203).
    pub(super) overlaps: Vec<Overlap>,
    pub(super) neither: Vec<Row>,
    /// (natural motion row, natural force row) pairs that do work on each
    /// other, judged only when duality holds (TF0204); friction rows exempt.
    pub(super) non_reciprocal: Vec<(usize, usize)>,
}

impl Algebra {
    /// The rows are well posed: six independent motion rows and six
    /// independent wrench rows, dual and reciprocal.
    pub(super) fn is_clean(&self) -> bool {
        *self == Algebra::default()
    }
}

/// Natural rows first, then artificial, each in source order.
pub(super) fn ordered(rows: &[ConstraintRow]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..rows.len())
        .filter(|i| rows[*i].origin == Origin::Natural)
        .collect();
    order.extend((0..rows.len()).filter(|i| rows[*i].origin == Origin::Artificial));
    order
}

fn repeats(rows: &[ConstraintRow]) -> Vec<Repeat> {
    let order = ordered(rows);
    let coefs: Vec<Row> = order.iter().map(|i| rows[*i].coef).collect();
    algebra::classify(&coefs)
        .into_iter()
        .enumerate()
        .filter_map(|(k, st)| match st {
            RowStatus::Dependent { on } => Some(Repeat {
                row: order[k],
                on: on.iter().map(|j| order[*j]).collect(),
            }),
            RowStatus::Independent => None,
        })
        .collect()
}

fn free(rows: &[ConstraintRow]) -> Vec<Row> {
    let coefs: Vec<Row> = ordered(rows).iter().map(|i| rows[*i].coef).collect();
    algebra::null_space(&coefs)
}

/// The algebra of one phase's resolved rows.
pub(super) fn of(motion: &[ConstraintRow], wrench: &[ConstraintRow]) -> Algebra {
    let mut a = Algebra {
        repeated_motion: repeats(motion),
        repeated_wrench: repeats(wrench),
        ..Algebra::default()
    };
    if !a.repeated_motion.is_empty() || !a.repeated_wrench.is_empty() {
        return a;
    }
    a.free_motion = free(motion);
    a.free_wrench = free(wrench);
    if !a.free_motion.is_empty() || !a.free_wrench.is_empty() {
        return a;
    }
    // duality: natural motion rows A_n and natural wrench rows B_n together are
    // six independent rows
    let nat = |rs: &[ConstraintRow]| -> Vec<usize> {
        (0..rs.len())
            .filter(|i| rs[*i].origin == Origin::Natural)
            .collect()
    };
    let (an, bn) = (nat(motion), nat(wrench));
    let stacked: Vec<Row> = an
        .iter()
        .map(|i| motion[*i].coef)
        .chain(bn.iter().map(|i| wrench[*i].coef))
        .collect();
    for (k, st) in algebra::classify(&stacked).into_iter().enumerate() {
        let RowStatus::Dependent { on } = st else {
            continue;
        };
        if k < an.len() {
            continue; // repeated natural motion rows are TF0201's
        }
        let motions: Vec<usize> = on
            .iter()
            .filter(|j| **j < an.len())
            .map(|j| an[*j])
            .collect();
        if motions.is_empty() {
            continue; // repeated natural force rows are TF0201's
        }
        a.overlaps.push(Overlap {
            wrench: bn[k - an.len()],
            motions,
        });
    }
    if a.overlaps.is_empty() {
        a.neither = algebra::null_space(&stacked);
    }
    if !a.overlaps.is_empty() || !a.neither.is_empty() {
        return a;
    }
    // reciprocity: A_n B_nᵀ = 0 for ideal contact (friction rows exempt)
    let ideal: Vec<usize> = bn
        .iter()
        .copied()
        .filter(|i| !matches!(wrench[*i].setpoint, Setpoint::Friction { .. }))
        .collect();
    let am: Vec<Row> = an.iter().map(|i| motion[*i].coef).collect();
    let bm: Vec<Row> = ideal.iter().map(|i| wrench[*i].coef).collect();
    a.non_reciprocal = algebra::reciprocity_defect(&am, &bm)
        .into_iter()
        .map(|(i, j, _)| (an[i], ideal[j]))
        .collect();
    a
}
