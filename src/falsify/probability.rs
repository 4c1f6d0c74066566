//! The failure probability over the declared ranges, each taken as uniform
//! over its search coordinate (log-uniform on a log-scaled range), with a
//! 95 % confidence interval: by importance sampling around the failure
//! regions the search found, and by plain Monte-Carlo on as many samples
//! for comparison.
//!
//! The importance density is defensive (Hesterberg, *Weighted average
//! importance sampling and defensive mixture distributions*, 1995):
//! q = β·uniform + (1 − β)·N_C(μ, 2Σ), β = 0.2, N_C the search's last
//! cross-entropy Gaussian, widened, truncated to the cube (its mass there,
//! Z, estimated from 10⁵ Gaussian draws: no simulation). With the uniform
//! nominal density p = 1 the weight is w = 1/q ≤ 1/β, so the estimate
//! P̂ = mean(w·1[fail]) is unbiased with a bounded variance; its interval
//! is P̂ ± 1.96·sd(w·1[fail])/√n (clamped to [0, 1]). The plain estimate's
//! is Wilson's score interval.

use super::{Problem, Settings, cem};
use crate::batch::PoolError;
use nalgebra::{DMatrix, DVector};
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

/// The truncated, widened Gaussian of the search's density.
struct Truncated {
    mean: DVector<f64>,
    l: DMatrix<f64>,
    /// Σ⁻¹ and the normalising constant of N(μ, Σ) times its mass in the cube.
    inv: DMatrix<f64>,
    norm: f64,
}

impl Truncated {
    fn new(c: &cem::Cem, rng: &mut ChaCha8Rng) -> Truncated {
        let d = c.mean.len();
        let cov = &c.cov * 2.0;
        let l = cem::cholesky(&cov);
        let det: f64 = l
            .diagonal()
            .iter()
            .map(|x| x * x)
            .product::<f64>()
            .max(1e-300);
        let inv = cov
            .clone()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::from_diagonal(&cov.diagonal().map(|v| 1.0 / v.max(1e-12))));
        let mut t = Truncated {
            mean: c.mean.clone(),
            l,
            inv,
            norm: 0.0,
        };
        const DRAWS: usize = 100_000;
        let inside = (0..DRAWS)
            .filter(|_| t.draw_raw(rng).iter().all(|x| (0.0..=1.0).contains(x)))
            .count();
        let z = (inside as f64 / DRAWS as f64).max(1.0 / DRAWS as f64);
        t.norm = ((2.0 * std::f64::consts::PI).powi(d as i32) * det).sqrt() * z;
        t
    }

    fn draw_raw(&self, rng: &mut ChaCha8Rng) -> DVector<f64> {
        let z = DVector::from_fn(self.mean.len(), |_, _| StandardNormal.sample(rng));
        &self.mean + &self.l * z
    }

    /// A draw inside the cube (rejection; the uniform after 1000 misses).
    fn draw(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        for _ in 0..1000 {
            let x = self.draw_raw(rng);
            if x.iter().all(|v| (0.0..=1.0).contains(v)) {
                return x.iter().copied().collect();
            }
        }
        (0..self.mean.len()).map(|_| rng.random::<f64>()).collect()
    }

    fn density(&self, u: &[f64]) -> f64 {
        let e = DVector::from_column_slice(u) - &self.mean;
        let q = (e.transpose() * &self.inv * &e)[(0, 0)];
        (-0.5 * q).exp() / self.norm
    }
}

/// Estimate the failure probability of `problem` with `s.probability_samples`
/// samples each way, the importance density built from the search's last
/// `density`.
pub fn estimate(
    problem: &Problem,
    s: &Settings,
    density: &cem::Cem,
    _search: &[super::Evaluation],
    rng: &mut ChaCha8Rng,
) -> Result<Estimate, PoolError> {
    let n = s.probability_samples;
    let d = problem.dims.len();
    let q = Truncated::new(density, rng);
    // importance samples and their weights 1/q(u)
    let us: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            if rng.random::<f64>() < DEFENSIVE {
                (0..d).map(|_| rng.random::<f64>()).collect()
            } else {
                q.draw(rng)
            }
        })
        .collect();
    // the weight at the point the run read (its values rounded)
    let pts: Vec<super::Point> = us.iter().map(|u| problem.point_at(u)).collect();
    let imp = problem.evaluate(&pts, s, &|| {})?;
    let mut terms = Vec::with_capacity(n);
    let mut errors = 0;
    for e in &imp {
        if e.margin().is_none() {
            errors += 1;
            continue;
        }
        let u = problem.position(&e.point);
        let w = 1.0 / (DEFENSIVE + (1.0 - DEFENSIVE) * q.density(&u));
        terms.push(if e.failed() { w } else { 0.0 });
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
        importance_samples: imp.len(),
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
