//! The constraint algebra of hybrid control (sections 7.1, 7.3.2, 7.3.3).
//!
//! Twists t = (v, ω) and wrenches w = (f, τ) are 6-vectors referenced at the
//! compliance-frame origin, paired by t·w = v·f + ω·τ. A constraint is a row
//! a with a·t = b (motion) or a·w = b (force), in SI units, axis order
//! x, y, z, rx, ry, rz. Ranks and dependencies are computed on the rows as
//! written in SI (metres and radians); relative tolerance [`TOL`].
//!
//! Task coordinates (Fig. 7-8): the six motion rows, natural and artificial,
//! stacked into R (task = R · twist). σᵢ = 1 where row i is an artificial
//! motion constraint (trajectory-controlled), 0 where it is a natural one
//! (the contact fixes motion, so force is controlled). Then
//!
//! - Σ_traject = R⁻¹ diag(σ) R acts on twists,
//! - Σ_force = Rᵀ (I − diag(σ)) R⁻ᵀ acts on wrenches,
//!
//! and (Σ_force w)·(Σ_traject t) = wᵀ R⁻¹ (I−S) S R t = 0 for all t, w. For a
//! rotation R (R⁻ᵀ = R) this is Example 7-2's Σ_force = I − Σ_traject; for a
//! coupled constraint (the screw) R is a general invertible transform with
//! R⁻¹ ≠ Rᵀ, as the chapter notes under Fig. 7-8.

use crate::model::task::{ConstraintRow, Path, Segment};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Relative tolerance for rank decisions.
pub(crate) const TOL: f64 = 1e-9;

pub(crate) type Row = [f64; 6];

/// Whether each row, taken in order, adds a new direction or repeats the span
/// of earlier independent rows (then `on` lists those rows, by index).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum RowStatus {
    Independent,
    Dependent { on: Vec<usize> },
}

fn norm(r: &Row) -> f64 {
    r.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn dot(a: &Row, b: &Row) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Orthogonalize `v` against an orthonormal basis (twice, for stability).
fn reject(mut v: Row, basis: &[Row]) -> Row {
    for _ in 0..2 {
        for q in basis {
            let c = dot(&v, q);
            v.iter_mut().zip(q).for_each(|(x, y)| *x -= c * y);
        }
    }
    v
}

/// Classify rows in order: each is independent of the earlier independent
/// rows, or a combination of them (with the rows it combines).
pub(crate) fn classify(rows: &[Row]) -> Vec<RowStatus> {
    let mut basis: Vec<Row> = Vec::new();
    let mut indep: Vec<usize> = Vec::new();
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            let n = norm(r);
            if n == 0.0 {
                return RowStatus::Dependent { on: vec![] };
            }
            let res = reject(*r, &basis);
            let rn = norm(&res);
            if rn > TOL.sqrt() * n {
                basis.push(res.map(|x| x / rn));
                indep.push(i);
                RowStatus::Independent
            } else {
                RowStatus::Dependent {
                    on: combination(rows, &indep, r),
                }
            }
        })
        .collect()
}

/// Which of `candidates` (rows by index) carry weight in the least-squares
/// combination that reproduces `r`.
fn combination(rows: &[Row], candidates: &[usize], r: &Row) -> Vec<usize> {
    if candidates.is_empty() {
        return vec![];
    }
    let m = nalgebra::DMatrix::from_fn(6, candidates.len(), |i, j| rows[candidates[j]][i]);
    let b = nalgebra::DVector::from_row_slice(r);
    let Ok(alpha) = m.clone().svd(true, true).solve(&b, 1e-12) else {
        return candidates.to_vec();
    };
    let scale = norm(r);
    candidates
        .iter()
        .enumerate()
        .filter(|(j, k)| (alpha[*j] * norm(&rows[**k])).abs() > 1e-6 * scale)
        .map(|(_, k)| *k)
        .collect()
}

/// Number of independent rows.
/// A motion row's setpoint at phase time t: constants, ramps (linear to
/// `to` over `duration`, then held); natural rows, ranges and paths at zero.
pub(crate) fn setpoint_at(row: &crate::model::task::ConstraintRow, t: f64) -> f64 {
    use crate::model::task::{Origin, Setpoint};
    match (&row.origin, &row.setpoint) {
        (Origin::Natural, _) => 0.0,
        (_, Setpoint::Constant { value }) => *value,
        (_, Setpoint::Ramp { from, to, duration }) => {
            if *duration > 0.0 && t < *duration {
                from + (to - from) * t / duration
            } else {
                *to
            }
        }
        _ => 0.0,
    }
}

/// The inverse of the six stacked motion rows (twist from the rows'
/// values); `None` when they are not six or singular.
pub(crate) fn motion_inverse(
    motion: &[crate::model::task::ConstraintRow],
) -> Option<nalgebra::Matrix6<f64>> {
    if motion.len() != 6 {
        return None;
    }
    nalgebra::Matrix6::from_fn(|i, j| motion[i].coef[j]).try_inverse()
}

/// The twist (compliance frame) the motion rows command at phase time t:
/// the rows solved for it with [`setpoint_at`]'s values (t = ∞: ramps at
/// their end); `None` when the rows are not six or singular.
pub(crate) fn commanded_twist(
    motion: &[crate::model::task::ConstraintRow],
    t: f64,
) -> Option<nalgebra::Vector6<f64>> {
    let inverse = motion_inverse(motion)?;
    Some(inverse * nalgebra::Vector6::from_fn(|i, _| setpoint_at(&motion[i], t)))
}

#[cfg(test)]
pub(crate) fn rank(rows: &[Row]) -> usize {
    classify(rows)
        .iter()
        .filter(|s| **s == RowStatus::Independent)
        .count()
}

/// An orthonormal basis of {x : a·x = 0 for every row a}, built from the
/// coordinate axes first so that free directions read as axes when they are.
pub(crate) fn null_space(rows: &[Row]) -> Vec<Row> {
    let mut basis: Vec<Row> = Vec::new();
    for r in rows {
        let res = reject(*r, &basis);
        let n = norm(&res);
        if n > TOL.sqrt() * norm(r).max(f64::MIN_POSITIVE) {
            basis.push(res.map(|x| x / n));
        }
    }
    let mut out = Vec::new();
    for i in 0..6 {
        let mut e = [0.0; 6];
        e[i] = 1.0;
        let all: Vec<Row> = basis.iter().chain(out.iter()).copied().collect();
        let res = reject(e, &all);
        let n = norm(&res);
        if n > 1e-6 {
            out.push(res.map(|x| x / n));
        }
    }
    out
}

/// Largest |a·b| / (|a||b|) over pairs: 0 when every row of `a` is reciprocal
/// to every row of `b` (t·w = 0).
pub(crate) fn reciprocity_defect(a: &[Row], b: &[Row]) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::new();
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            let d = dot(x, y).abs() / (norm(x) * norm(y)).max(f64::MIN_POSITIVE);
            if d > 1e-6 {
                out.push((i, j, d));
            }
        }
    }
    out
}

/// Assign six independent rows to axis slots: the permutation that maximizes
/// the product of |R\[slot\]\[slot\]|, so a row lands on the axis it mostly
/// constrains (ties broken by the first permutation in lexicographic order).
pub(crate) fn assign_slots(rows: &[Row; 6]) -> [usize; 6] {
    // the 36 logarithms once, not 6 for each of the 720 permutations
    let ln = rows.map(|r| r.map(|x| x.abs().max(1e-300).ln()));
    // the best any completion can add from slot k on: each later slot's
    // largest entry (a bound, rows unused or not)
    let mut tail = [0.0; 7];
    for k in (0..6).rev() {
        tail[k] = tail[k + 1] + (0..6).map(|r| ln[r][k]).fold(f64::NEG_INFINITY, f64::max);
    }
    // the permutations in lexicographic order, as `permutations` visits
    // them, leaving out each subtree whose bound cannot beat the best by
    // the 1e-12 a new best needs (with 1e-9 to spare for the bound's
    // different order of summation): the same best, ties included
    fn go(
        k: usize,
        p: &mut [usize; 6],
        used: &mut [bool; 6],
        partial: f64,
        cx: (&[[f64; 6]; 6], &[f64; 7]),
        best: &mut ([usize; 6], f64),
    ) {
        let (ln, tail) = cx;
        if k == 6 {
            // p[slot] = row index; summed in slot order, as always
            let score: f64 = (0..6).map(|s| ln[p[s]][s]).sum();
            if score > best.1 + 1e-12 {
                *best = (*p, score);
            }
            return;
        }
        if partial + tail[k] + 1e-9 < best.1 + 1e-12 {
            return;
        }
        for r in 0..6 {
            if !used[r] {
                (used[r], p[k]) = (true, r);
                go(k + 1, p, used, partial + ln[r][k], cx, best);
                used[r] = false;
            }
        }
    }
    let mut best = ([0, 1, 2, 3, 4, 5], f64::NEG_INFINITY);
    go(
        0,
        &mut [0; 6],
        &mut [false; 6],
        0.0,
        (&ln, &tail),
        &mut best,
    );
    best.0
}

/// The permutation [`assign_slots`] chooses, by visiting all 720 (its
/// definition, kept for the test that the pruned search agrees).
#[cfg(test)]
fn assign_slots_exhaustive(rows: &[Row; 6]) -> [usize; 6] {
    let mut best = [0, 1, 2, 3, 4, 5];
    let mut best_score = f64::NEG_INFINITY;
    let ln = rows.map(|r| r.map(|x| x.abs().max(1e-300).ln()));
    permutations(&mut |p| {
        let score: f64 = (0..6).map(|s| ln[p[s]][s]).sum();
        if score > best_score + 1e-12 {
            best_score = score;
            best = *p;
        }
    });
    best
}

/// Visit all 720 permutations of 0..6 in lexicographic order.
#[cfg(test)]
fn permutations(f: &mut impl FnMut(&[usize; 6])) {
    fn go(p: &mut [usize; 6], used: &mut [bool; 6], k: usize, f: &mut impl FnMut(&[usize; 6])) {
        if k == 6 {
            return f(p);
        }
        for r in 0..6 {
            if !used[r] {
                (used[r], p[k]) = (true, r);
                go(p, used, k + 1, f);
                used[r] = false;
            }
        }
    }
    go(&mut [0; 6], &mut [false; 6], 0, f);
}

/// blockdiag(Rcᵀ, Rcᵀ): world twist (at the frame origin) → compliance-frame coordinates.
pub(crate) fn frame_transform(rc: &Matrix3<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    let t = rc.transpose();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&t);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&t);
    m
}

/// Σ_traject = R⁻¹ diag(σ) R and Σ_force = Rᵀ (I − diag(σ)) R⁻ᵀ.
pub(crate) fn projections(
    r: &Matrix6<f64>,
    r_inv: &Matrix6<f64>,
    sigma: &[f64; 6],
) -> (Matrix6<f64>, Matrix6<f64>) {
    let s = Matrix6::from_diagonal(&Vector6::from_row_slice(sigma));
    let traject = r_inv * s * r;
    let force = r.transpose() * (Matrix6::identity() - s) * r_inv.transpose();
    (traject, force)
}

/// The world points the tip is planned through in a phase:
/// from `start_tip`, the commanded velocity (the motion rows solved for the
/// twist, natural rows at zero, each row's constant or ramp integrated in
/// time) over `duration` (the phase's timeout), sampled at
/// [`super::two_link::SWEEP_POINTS`] instants; then its paths' vertices (paths are offsets
/// from the start in a plane of the frame). Each point with the time it is
/// reached (paths: the duration). Every phase is placed at `start_tip`: where
/// a phase begins after a guard fires is not known before the run.
pub(crate) fn tip_sweep(
    start_tip: [f64; 3],
    rotation: &[[f64; 3]; 3],
    motion: &[ConstraintRow],
    paths: &[Path],
    duration: f64,
) -> Vec<(f64, Vector3<f64>)> {
    let r = Matrix3::from_fn(|i, j| rotation[j][i]);
    let start = Vector3::from(start_tip);
    let at = |offset_frame: Vector3<f64>| start + r * offset_frame;
    let mut out = vec![(0.0, start)];
    if let Some(inverse) = motion_inverse(motion)
        && duration.is_finite()
        && duration > 0.0
    {
        // trapezoidal integration of the rows' setpoints, 8 steps per sample
        const STEPS: usize = 8 * (super::two_link::SWEEP_POINTS - 1);
        let h = duration / STEPS as f64;
        let velocity = |t: f64| -> Vector3<f64> {
            let b = Vector6::from_fn(|i, _| setpoint_at(&motion[i], t));
            let twist = inverse * b;
            Vector3::new(twist[0], twist[1], twist[2])
        };
        let mut x = Vector3::zeros();
        let mut v0 = velocity(0.0);
        for k in 1..=STEPS {
            let v1 = velocity(k as f64 * h);
            x += (v0 + v1) * (0.5 * h);
            v0 = v1;
            if k % 8 == 0 && x != Vector3::zeros() {
                out.push((k as f64 * h, at(x)));
            }
        }
    }
    for p in paths {
        for s in &p.segments {
            let points = match s {
                Segment::Line { from, to } => vec![*from, *to],
                Segment::Arc {
                    center,
                    radius,
                    from_angle,
                    to_angle,
                } => (0..=4)
                    .map(|k| {
                        let a = from_angle + (to_angle - from_angle) * k as f64 / 4.0;
                        [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
                    })
                    .collect(),
            };
            for pt in points {
                let mut o = Vector3::zeros();
                o[p.axes[0]] = pt[0];
                o[p.axes[1]] = pt[1];
                out.push((duration, at(o)));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Rotation3, Vector3};
    use proptest::prelude::*;

    fn e(i: usize) -> Row {
        let mut r = [0.0; 6];
        r[i] = 1.0;
        r
    }

    fn screw_rows(c: f64) -> [Row; 6] {
        // natural: vx, vy, vz - c wz, wx, wy ; artificial: wz
        [e(0), e(1), [0.0, 0.0, 1.0, 0.0, 0.0, -c], e(3), e(4), e(5)]
    }

    #[test]
    fn screw_commanding_vz_and_wz_is_dependent_on_the_thread() {
        let c = 0.5e-3 / (2.0 * std::f64::consts::PI);
        let rows = [
            e(0),
            e(1),
            e(3),
            e(4),
            [0.0, 0.0, 1.0, 0.0, 0.0, -c],
            e(2),
            e(5),
        ];
        let st = classify(&rows);
        assert_eq!(st[5], RowStatus::Independent, "vz alone is a new direction");
        assert_eq!(
            st[6],
            RowStatus::Dependent { on: vec![4, 5] },
            "wz repeats thread + vz"
        );
    }

    #[test]
    fn screw_frame_is_not_orthogonal_and_projections_reciprocal() {
        let c = 0.5e-3 / (2.0 * std::f64::consts::PI);
        let rows = screw_rows(c);
        let slots = assign_slots(&rows);
        assert_eq!(slots, [0, 1, 2, 3, 4, 5]);
        let r = Matrix6::from_fn(|i, j| rows[slots[i]][j]);
        let r_inv = r.try_inverse().unwrap();
        assert!((r_inv - r.transpose()).norm() > c / 2.0, "R⁻¹ ≠ Rᵀ");
        let sigma = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let (t, f) = projections(&r, &r_inv, &sigma);
        // Σ_traject projects onto the helix t_free = (0,0,c,0,0,1)
        let free = Vector6::new(0.0, 0.0, c, 0.0, 0.0, 1.0);
        assert!((t * free - free).norm() < 1e-15);
        assert_relative_eq!((f.transpose() * t).norm(), 0.0, epsilon = 1e-15);
        // the force-controlled wrench directions do no work along the helix
        assert_relative_eq!((f.transpose() * free).norm(), 0.0, epsilon = 1e-15);
    }

    #[test]
    fn permutations_are_all_720_in_lexicographic_order() {
        let mut seen = Vec::new();
        permutations(&mut |p| seen.push(*p));
        assert_eq!(seen.len(), 720);
        assert!(
            seen.windows(2).all(|w| w[0] < w[1]),
            "strictly increasing, so distinct"
        );
        assert_eq!(
            (seen[0], seen[719]),
            ([0, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 0])
        );
    }

    proptest! {
        /// The pruned search chooses what visiting all 720 permutations
        /// does: on rows of random magnitudes, on rows with zeros (the
        /// axis-aligned frames of most tasks) and on rows with ties.
        #[test]
        fn pruned_slot_assignment_is_the_exhaustive_one(
            m in proptest::array::uniform6(proptest::array::uniform6(
                prop_oneof![Just(0.0), Just(1.0), Just(-0.5), -2.0..2.0f64]
            ))
        ) {
            prop_assert_eq!(assign_slots(&m), assign_slots_exhaustive(&m));
        }
    }

    #[test]
    fn null_space_names_axes_when_it_can() {
        let ns = null_space(&[e(0), e(1), e(2), e(3), e(4)]);
        assert_eq!(ns.len(), 1);
        assert_relative_eq!(ns[0][5], 1.0);
        assert!(null_space(&[e(0), e(1), e(2), e(3), e(4), e(5)]).is_empty());
    }

    fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
        (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64)
            .prop_map(|(a, b, c)| *Rotation3::from_scaled_axis(Vector3::new(a, b, c)).matrix())
    }

    fn sigma() -> impl Strategy<Value = [f64; 6]> {
        proptest::array::uniform6(0..2u8).prop_map(|s| s.map(f64::from))
    }

    proptest! {
        #[test]
        fn rotation_frames_give_example_7_2_projections(rc in rotation(), sigma in sigma()) {
            let r = frame_transform(&rc);
            let r_inv = r.try_inverse().unwrap();
            let (t, f) = projections(&r, &r_inv, &sigma);
            prop_assert!((t * t - t).norm() < 1e-12, "idempotent");
            prop_assert!((f * f - f).norm() < 1e-12, "idempotent");
            prop_assert!((f + t - Matrix6::identity()).norm() < 1e-12, "Σ_force = I − Σ_traject");
            prop_assert!((f.transpose() * t).norm() < 1e-12, "reciprocal");
        }

        #[test]
        fn coupled_frames_keep_projections_reciprocal(
            rc in rotation(),
            sigma in sigma(),
            coupling in proptest::collection::vec(-2.0..2.0f64, 36),
        ) {
            // a general invertible task transform: identity plus a strictly upper coupling
            let mut k = Matrix6::identity();
            for i in 0..6 { for j in (i + 1)..6 { k[(i, j)] = coupling[i * 6 + j]; } }
            let r = k * frame_transform(&rc);
            let r_inv = r.try_inverse().unwrap();
            let (t, f) = projections(&r, &r_inv, &sigma);
            let complement = r_inv * (Matrix6::identity() - Matrix6::from_diagonal(&Vector6::from_row_slice(&sigma))) * r;
            prop_assert!((t * t - t).norm() < 1e-9 * (1.0 + t.norm()));
            prop_assert!((f * f - f).norm() < 1e-9 * (1.0 + f.norm()));
            prop_assert!((t + complement - Matrix6::identity()).norm() < 1e-9 * (1.0 + t.norm()));
            prop_assert!((f.transpose() * t).norm() < 1e-9 * (1.0 + f.norm() * t.norm()));
        }

        #[test]
        fn classify_finds_every_repeated_axis(axes in proptest::collection::vec(0..6usize, 1..12)) {
            let rows: Vec<Row> = axes.iter().map(|&a| e(a)).collect();
            let st = classify(&rows);
            for (i, s) in st.iter().enumerate() {
                let seen_before = axes[..i].contains(&axes[i]);
                prop_assert_eq!(seen_before, *s != RowStatus::Independent);
            }
            let distinct: std::collections::BTreeSet<_> = axes.iter().collect();
            prop_assert_eq!(rank(&rows) + null_space(&rows).len(), 6);
            prop_assert_eq!(rank(&rows), distinct.len());
        }
    }
}
