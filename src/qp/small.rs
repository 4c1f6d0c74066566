//! The exact path for small problems: the bias QPs reduce to at most one
//! free component once the equality-fixed ones are substituted, and such a
//! problem is solved in closed form, without an interior-point method.
//!
//! 1. **Elimination.** A `Zero` row with one non-zero coefficient fixes its
//!    component: x_i = b / a_i.
//! 2. **No free component.** The point is checked against every row.
//! 3. **One free component x_k.** Every row bounds it: a `Nonneg` row
//!    a·x ≤ b is a half-line; a second-order cone ‖c − d·x_k‖ ≤ c₀ − d₀x_k
//!    (c, c₀ the rows' b minus the fixed components' part, d, d₀ the
//!    coefficients of x_k) is the interval where
//!    (‖d‖² − d₀²)·x_k² − 2(c·d − c₀d₀)·x_k + (‖c‖² − c₀²) ≤ 0 and the
//!    cone's axis c₀ − d₀x_k is positive. The objective ½P_kk·x_k² + g·x_k
//!    (g = q_k plus the fixed components' cross terms) is minimised on the
//!    intersection [lo, hi]: x_k = clamp(−g/P_kk, lo, hi), or the end −g
//!    points away from when P_kk = 0 (a linear program; unbounded when that
//!    end is infinite).
//! 4. **Multipliers.** The duals satisfy the KKT conditions exactly: zero on
//!    inactive rows; on the row that sets the active bound, the multiplier
//!    that cancels the objective's slope (for a cone, along (t, −u) of its
//!    slack (t, u), so that zᵀs = 0); on each fixing row, what cancels the
//!    gradient of its component.
//!
//! What this path cannot be sure of it leaves to clarabel ([`Small::Unknown`]):
//! more than one free component, a fixing row with several coefficients,
//! a cone that is a ray or a point in x_k, and every tie: a bound, slack or
//! interval within [`TIE`] (relative) of deciding the other way, where
//! clarabel's tolerances decide as they did before this path existed.
//! Checked against clarabel on 10,000 random problems (`tests/qp.rs`).

use super::{Cone, Problem, Status};

/// Relative margin within which a slack, an interval's width or a
/// discriminant counts as a tie (left to clarabel).
pub(super) const TIE: f64 = 1e-9;

/// What the exact path found.
#[derive(Clone, Debug, PartialEq)]
pub enum Small {
    /// The solution (x, duals, slacks) or `Unbounded`.
    Solved(Status),
    /// No x satisfies the rows, by more than [`TIE`]. The certificate is
    /// clarabel's to give.
    Infeasible,
    /// Not a problem this path decides.
    Unknown,
}

/// A tie: |v| within TIE of zero, relative to the magnitudes it comes from.
fn tie(v: f64, scale: f64) -> bool {
    v.abs() <= TIE * scale.max(1.0)
}

/// The symmetric P's entry (i, j) as clarabel reads it: the upper triangle.
fn p_at(p: &Problem, i: usize, j: usize) -> f64 {
    p.P[i.min(j)][i.max(j)]
}

/// Which row set a bound of the free component.
#[derive(Clone, Copy, Debug)]
enum By {
    /// A `Nonneg` row (global index).
    Row(usize),
    /// A cone (block index, its first row's global index).
    Cone(usize, usize),
}

/// Whether the linear objective of free component k falls along a direction
/// no row bounds (where P_kk = 0: a linear program in x_k). The objective's
/// slope is q_k: P's cross terms P_kj vanish with P_kk in a convex problem.
fn unbounded_along(p: &Problem, k: usize) -> bool {
    let g = p.q[k];
    if g == 0.0 {
        return false;
    }
    let d = -g.signum();
    !p.blocks.iter().any(|blk| match blk.cone {
        Cone::Zero => false,
        Cone::Nonneg => blk.a.iter().any(|a| a[k] * d > 0.0),
        Cone::Soc => blk.a[0][k] * d > 0.0 || blk.a[1..].iter().any(|a| a[k] != 0.0),
    })
}

pub(super) fn solve(p: &Problem) -> Small {
    let n = p.n();
    // 1. the fixed components, and the row that fixes each
    let mut fixed: Vec<Option<(f64, usize)>> = vec![None; n];
    let mut row = 0;
    let mut clash = false;
    for blk in &p.blocks {
        for (a, &b) in blk.a.iter().zip(&blk.b) {
            if blk.cone == Cone::Zero {
                let mut nz = a.iter().enumerate().filter(|(_, v)| **v != 0.0);
                let (Some((i, &ai)), None) = (nz.next(), nz.next()) else {
                    return Small::Unknown;
                };
                let v = b / ai;
                match fixed[i] {
                    None => fixed[i] = Some((v, row)),
                    Some((w, _)) if tie(w - v, w.abs().max(v.abs())) => {}
                    Some(_) => clash = true,
                }
            }
            row += 1;
        }
    }
    let mut free = (0..n).filter(|&i| fixed[i].is_none());
    let k = free.next();
    if free.next().is_some() {
        return Small::Unknown;
    }
    // a problem both infeasible and unbounded (a linear objective falling
    // along a direction no row bounds) has two right answers; clarabel's is
    // the one given
    let none = if k.is_some_and(|k| p_at(p, k, k) <= 0.0 && unbounded_along(p, k)) {
        Small::Unknown
    } else {
        Small::Infeasible
    };
    if clash {
        return none;
    }
    let mut x: Vec<f64> = fixed.iter().map(|f| f.map_or(0.0, |(v, _)| v)).collect();
    // a row's b minus its fixed components' part, and the magnitude of the terms
    let rest = |a: &[f64], b: f64| {
        let mut r = b;
        let mut scale = b.abs();
        for (j, (aj, xj)) in a.iter().zip(&x).enumerate() {
            if Some(j) != k {
                r -= aj * xj;
                scale = scale.max((aj * xj).abs());
            }
        }
        (r, scale)
    };
    // 2./3. the interval of the free component (the whole line when there is none)
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let (mut lo_by, mut hi_by): (Option<By>, Option<By>) = (None, None);
    let mut row = 0;
    for (bi, blk) in p.blocks.iter().enumerate() {
        let first = row;
        row += blk.b.len();
        match blk.cone {
            Cone::Zero => {}
            Cone::Nonneg => {
                for (r_i, (a, &b)) in blk.a.iter().zip(&blk.b).enumerate() {
                    let (r, scale) = rest(a, b);
                    let ak = k.map_or(0.0, |k| a[k]);
                    if ak == 0.0 {
                        if tie(r, scale) {
                            return Small::Unknown;
                        }
                        if r < 0.0 {
                            return none;
                        }
                        continue;
                    }
                    let bound = r / ak;
                    if ak > 0.0 && bound < hi {
                        (hi, hi_by) = (bound, Some(By::Row(first + r_i)));
                    } else if ak < 0.0 && bound > lo {
                        (lo, lo_by) = (bound, Some(By::Row(first + r_i)));
                    }
                }
            }
            Cone::Soc => {
                let (c0, s0) = rest(&blk.a[0], blk.b[0]);
                let d0 = k.map_or(0.0, |k| blk.a[0][k]);
                let (mut dd, mut cd, mut cc, mut scale) = (0.0, 0.0, 0.0, s0);
                for (a, &b) in blk.a.iter().zip(&blk.b).skip(1) {
                    let (c, s) = rest(a, b);
                    let d = k.map_or(0.0, |k| a[k]);
                    dd += d * d;
                    cd += c * d;
                    cc += c * c;
                    scale = scale.max(s);
                }
                if dd == 0.0 && d0 == 0.0 {
                    // the cone does not involve the free component: a check
                    let margin = c0 - cc.sqrt();
                    if tie(margin, scale) {
                        return Small::Unknown;
                    }
                    if margin < 0.0 {
                        return none;
                    }
                    continue;
                }
                let qa = dd - d0 * d0;
                let qb = cd - c0 * d0;
                let qc = cc - c0 * c0;
                // a parabola (‖d‖ = |d₀|: the line runs along the cone's surface): clarabel's
                if qa.abs() <= TIE * (dd + d0 * d0) {
                    return Small::Unknown;
                }
                let disc = qb * qb - qa * qc;
                if tie(disc, (qb * qb).max((qa * qc).abs())) {
                    return Small::Unknown;
                }
                if disc < 0.0 {
                    // no root: empty when the quadratic opens upwards; a ray
                    // never lacks one (t crosses zero), so that is round-off
                    return if qa > 0.0 { none } else { Small::Unknown };
                }
                // the roots without cancellation
                let sq = disc.sqrt();
                let big = qb + qb.signum() * sq;
                let (r1, r2) = if big == 0.0 {
                    (-sq / qa, sq / qa)
                } else {
                    let (u, v) = (big / qa, qc / big);
                    (u.min(v), u.max(v))
                };
                let by = Some(By::Cone(bi, first));
                if qa > 0.0 {
                    // on (r1, r2), |t| ≥ ‖u‖; the cone is there when t > 0
                    let mid = 0.5 * (r1 + r2);
                    if c0 - d0 * mid <= 0.0 {
                        return none;
                    }
                    if r1 > lo {
                        (lo, lo_by) = (r1, by);
                    }
                    if r2 < hi {
                        (hi, hi_by) = (r2, by);
                    }
                } else {
                    // |d₀| > ‖d‖: a ray, towards where the axis t = c₀ − d₀x grows
                    let end = if d0 > 0.0 { r1 } else { r2 };
                    if c0 - d0 * end < -TIE * scale.max(1.0) {
                        return Small::Unknown;
                    }
                    if d0 > 0.0 && end < hi {
                        (hi, hi_by) = (end, by);
                    } else if d0 < 0.0 && end > lo {
                        (lo, lo_by) = (end, by);
                    }
                }
            }
        }
    }
    let mut active: Option<By> = None;
    let mut gk = 0.0;
    if let Some(k) = k {
        let width = hi - lo;
        let scale = [lo, hi]
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(0.0, |m: f64, v| m.max(v.abs()));
        if width <= TIE * scale.max(1.0) {
            // empty by more than a tie, or a tie (a point): decided by the width's sign
            return if width < 0.0 && !tie(width, scale) {
                none
            } else {
                Small::Unknown
            };
        }
        let pkk = p_at(p, k, k);
        let g: f64 = p.q[k]
            + (0..n)
                .filter(|&j| j != k)
                .map(|j| p_at(p, k, j) * x[j])
                .sum::<f64>();
        let xk = if pkk > 0.0 {
            let free_min = -g / pkk;
            if free_min <= lo {
                active = lo_by;
                lo
            } else if free_min >= hi {
                active = hi_by;
                hi
            } else {
                free_min
            }
        } else if pkk == 0.0 {
            if tie(g, p.q[k].abs()) {
                return Small::Unknown;
            }
            let (end, by) = if g > 0.0 { (lo, lo_by) } else { (hi, hi_by) };
            if !end.is_finite() {
                return Small::Solved(Status::Unbounded);
            }
            active = by;
            end
        } else {
            return Small::Unknown;
        };
        x[k] = xk;
        gk = pkk * xk + g;
        if active.is_none() {
            gk = 0.0;
        }
    }
    // 4. slacks and multipliers
    let m = p.m();
    let mut s = Vec::with_capacity(m);
    let mut a_rows: Vec<&[f64]> = Vec::with_capacity(m);
    for blk in &p.blocks {
        for (a, &b) in blk.a.iter().zip(&blk.b) {
            let ax: f64 = a.iter().zip(&x).map(|(u, v)| u * v).sum();
            s.push(if blk.cone == Cone::Zero { 0.0 } else { b - ax });
            a_rows.push(a);
        }
    }
    let mut z = vec![0.0; m];
    match (k, active) {
        (Some(k), Some(By::Row(r))) => z[r] = -gk / a_rows[r][k],
        (Some(k), Some(By::Cone(bi, first))) => {
            let len = p.blocks[bi].b.len();
            let t = s[first];
            // z = μ (t, −u): Σ_i a_ik z_i = μ (a_0k t − Σ a_ik u_i) = −g_k
            let den = a_rows[first][k] * t
                - (1..len)
                    .map(|i| a_rows[first + i][k] * s[first + i])
                    .sum::<f64>();
            if tie(den, t.abs()) || tie(t, 1.0) {
                return Small::Unknown;
            }
            let mu = -gk / den;
            z[first] = mu * t;
            for i in 1..len {
                z[first + i] = -mu * s[first + i];
            }
        }
        _ => {}
    }
    // the fixing rows cancel what is left of each fixed component's gradient
    for (i, f) in fixed.iter().enumerate() {
        let Some((_, r)) = *f else { continue };
        let grad: f64 = p.q[i] + (0..n).map(|j| p_at(p, i, j) * x[j]).sum::<f64>();
        let others: f64 = (0..m)
            .filter(|&j| j != r)
            .map(|j| a_rows[j][i] * z[j])
            .sum();
        z[r] = -(grad + others) / a_rows[r][i];
    }
    Small::Solved(Status::Solved { x, z, s })
}
