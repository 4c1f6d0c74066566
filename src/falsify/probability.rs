//! The failure probability over the declared ranges, each taken as uniform
//! over its search coordinate (log-uniform on a log-scaled range), with a
//! 95 % confidence interval: by importance sampling around the failure
//! regions the search found, and by plain Monte-Carlo on as many samples
//! for comparison.
//!
//! The importance density is defensive (Hesterberg, *Weighted average
//! importance sampling and defensive mixture distributions*, 1995):
//! q = β·uniform + (1 − β)·K, β = 0.2, K a kernel mixture truncated to the
//! cube around every failing point the search ran ([`Mixture`]), in two
//! stages of half the samples: the second's kernels also sit on the first's
//! failures (each stage's terms unbiased under its own density). With the
//! uniform nominal density p = 1 the weight is w = 1/q ≤ 1/β, so the
//! estimate P̂ = mean(w·1\[fail\]) is unbiased with a bounded variance; its
//! interval is P̂ ± 1.96·sd(w·1\[fail\])/√n (clamped to \[0, 1\]). Without a
//! failure to centre on, q is the uniform density: plain Monte-Carlo. The
//! plain estimate's interval is Wilson's score interval.

use super::{Problem, Settings};
use crate::batch::PoolError;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

/// The defensive mixture's uniform weight.
pub const DEFENSIVE: f64 = 0.2;

#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    /// Importance sampling: samples, failures among them, the estimate and
    /// its 95 % interval.
    pub importance_samples: usize,
    pub importance_failures: usize,
    pub importance: f64,
    pub importance_interval: [f64; 2],
    /// Plain Monte-Carlo on the uniform density.
    pub plain_samples: usize,
    pub plain_failures: usize,
    pub plain: f64,
    pub plain_interval: [f64; 2],
    /// Samples that could not be judged (left out of both).
    pub errors: usize,
}

/// A diagonal Gaussian kernel mixture truncated to the cube: one component
/// at each failing point the search ran, the bandwidth per axis Silverman's
/// 1.06·σ·K^(−1/5) of the failing points' spread (at least [`MIN_BANDWIDTH`]).
/// A failure region that is a thin band (a stiffness above a limit over a
/// range of masses) is covered along its length, where one Gaussian fitted
/// to an elite covers a part.
struct Mixture {
    centres: Vec<Vec<f64>>,
    h: Vec<f64>,
    /// Each component's mass inside the cube.
    mass: Vec<f64>,
}

/// The least kernel bandwidth, a share of a range.
pub const MIN_BANDWIDTH: f64 = 0.1;

/// Φ, the standard normal distribution function (Abramowitz and Stegun
/// 7.1.26 for erf, |error| < 1.5e-7).
fn phi(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    0.5 * (1.0 + if x >= 0.0 { erf } else { -erf })
}

impl Mixture {
    fn new(centres: Vec<Vec<f64>>, d: usize) -> Mixture {
        let k = centres.len().max(1) as f64;
        let h: Vec<f64> = (0..d)
            .map(|j| {
                let mean = centres.iter().map(|c| c[j]).sum::<f64>() / k;
                let var = centres.iter().map(|c| (c[j] - mean).powi(2)).sum::<f64>() / k;
                (1.06 * var.sqrt() * k.powf(-0.2)).max(MIN_BANDWIDTH)
            })
            .collect();
        let mass = centres
            .iter()
            .map(|c| {
                (0..d)
                    .map(|j| phi((1.0 - c[j]) / h[j]) - phi(-c[j] / h[j]))
                    .product::<f64>()
                    .max(1e-300)
            })
            .collect();
        Mixture { centres, h, mass }
    }

    /// A draw inside the cube: a component, then each axis by rejection.
    fn draw(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let c = &self.centres[rng.random_range(0..self.centres.len())];
        c.iter()
            .zip(&self.h)
            .map(|(x, h)| {
                for _ in 0..1000 {
                    let z: f64 = StandardNormal.sample(rng);
                    let y = x + h * z;
                    if (0.0..=1.0).contains(&y) {
                        return y;
                    }
                }
                x.clamp(0.0, 1.0)
            })
            .collect()
    }

    fn density(&self, u: &[f64]) -> f64 {
        let norm: f64 = self
            .h
            .iter()
            .map(|h| h * (2.0 * std::f64::consts::PI).sqrt())
            .product();
        self.centres
            .iter()
            .zip(&self.mass)
            .map(|(c, m)| {
                let q: f64 = c
                    .iter()
                    .zip(u)
                    .zip(&self.h)
                    .map(|((c, u), h)| ((u - c) / h).powi(2))
                    .sum();
                (-0.5 * q).exp() / (norm * m)
            })
            .sum::<f64>()
            / self.centres.len() as f64
    }
}

/// Estimate the failure probability of `problem` with `s.probability_samples`
/// samples each way, the importance density built around the failing points
/// of the search's evaluations `search`.
pub fn estimate(
    problem: &Problem,
    s: &Settings,
    search: &[super::Evaluation],
    rng: &mut ChaCha8Rng,
) -> Result<Estimate, PoolError> {
    let n = s.probability_samples;
    let d = problem.dims.len();
    let mut failing: Vec<Vec<f64>> = search
        .iter()
        .filter(|e| e.failed())
        .map(|e| problem.position(&e.point))
        .collect();
    // two stages: the second's kernels also sit on the failures the first
    // found, so a band the search saw part of is covered along its length;
    // each stage's terms are unbiased under its own density
    let mut terms = Vec::with_capacity(n);
    let mut errors = 0;
    let mut runs = 0;
    for stage in 0..2 {
        let size = if stage == 0 { n / 2 } else { n - n / 2 };
        let q = (!failing.is_empty()).then(|| Mixture::new(failing.clone(), d));
        let beta = if q.is_some() { DEFENSIVE } else { 1.0 };
        let us: Vec<Vec<f64>> = (0..size)
            .map(|_| match &q {
                Some(q) if rng.random::<f64>() >= beta => q.draw(rng),
                _ => (0..d).map(|_| rng.random::<f64>()).collect(),
            })
            .collect();
        // the weight at the point the run read (its values rounded)
        let pts: Vec<super::Point> = us.iter().map(|u| problem.point_at(u)).collect();
        let imp = problem.evaluate(&pts, s, &|| {})?;
        runs += imp.len();
        for e in &imp {
            if e.margin().is_none() {
                errors += 1;
                continue;
            }
            let u = problem.position(&e.point);
            let w = 1.0 / (beta + (1.0 - beta) * q.as_ref().map_or(0.0, |q| q.density(&u)));
            terms.push(if e.failed() { w } else { 0.0 });
            if e.failed() {
                failing.push(u);
            }
        }
    }
    let m = terms.len().max(1) as f64;
    let mean = terms.iter().sum::<f64>() / m;
    let var = terms.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (m - 1.0).max(1.0);
    let half = 1.959_963_984_540_054 * (var / m).sqrt();
    let importance_failures = terms.iter().filter(|t| **t > 0.0).count();
    // plain Monte-Carlo, as many samples
    let plain_pts: Vec<super::Point> = (0..n)
        .map(|_| {
            let u: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
            problem.point_at(&u)
        })
        .collect();
    let plain = problem.evaluate(&plain_pts, s, &|| {})?;
    let judged: Vec<&super::Evaluation> = plain.iter().filter(|e| e.margin().is_some()).collect();
    errors += plain.len() - judged.len();
    let k = judged.iter().filter(|e| e.failed()).count();
    let (lo, hi) = crate::batch::wilson(k, judged.len());
    Ok(Estimate {
        importance_samples: runs,
        importance_failures,
        importance: mean.min(1.0),
        importance_interval: [(mean - half).max(0.0), (mean + half).min(1.0)],
        plain_samples: plain.len(),
        plain_failures: k,
        plain: k as f64 / judged.len().max(1) as f64,
        plain_interval: [lo, hi],
        errors,
    })
}
