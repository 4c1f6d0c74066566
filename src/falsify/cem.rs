//! The cross-entropy method on the unit cube (Rubinstein, *Optimization of
//! computer simulation models with rare events*, 1997; de Boer, Kroese,
//! Mannor and Rubinstein, *A tutorial on the cross-entropy method*, 2005):
//! a Gaussian sampling density, refitted each generation to the elite (the
//! points of least robustness), smoothed towards the last fit.
//!
//! Chosen over CMA-ES for a noisy, discontinuous objective in a few
//! dimensions on a bounded box: the method needs no step-size adaptation
//! to tune, its elite is robust to ties (a pass/fail step), and it is
//! the rare-event method of importance sampling's literature, which the
//! failure probability ([`super::probability`]) builds on. It is small enough
//! to write here on nalgebra; of the CMA-ES crates, `cmaes` 0.2.2 (December
//! 2024, 73 downloads a month on lib.rs when checked) was not well kept.
//!
//! Points outside the cube are clipped onto it: the declared range is all
//! the search may claim, and its faces are where the stiff end lives.

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The sampling density's state.
#[derive(Clone, Debug)]
pub struct Cem {
    pub mean: DVector<f64>,
    pub cov: DMatrix<f64>,
    /// The smoothing weight of a new fit (de Boer et al.: 0.7).
    pub alpha: f64,
    /// The elite's share of a generation (0.2; at least two points).
    pub elite: f64,
    /// The least standard deviation per axis: the density never collapses
    /// onto a point before the budget is spent.
    pub min_sd: f64,
}

impl Cem {
    /// The density over the cube `d` dimensions wide: centred, with the
    /// uniform distribution's variance 1/12 per axis.
    pub fn new(d: usize) -> Cem {
        Cem {
            mean: DVector::from_element(d, 0.5),
            cov: DMatrix::from_diagonal_element(d, d, 1.0 / 12.0),
            alpha: 0.7,
            elite: 0.2,
            min_sd: 0.02,
        }
    }

    /// `n` points drawn from the density, clipped onto the cube.
    pub fn ask(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let d = self.mean.len();
        let l = cholesky(&self.cov);
        (0..n)
            .map(|_| {
                let z = DVector::from_fn(d, |_, _| StandardNormal.sample(rng));
                let x = &self.mean + &l * z;
                x.iter().map(|v| v.clamp(0.0, 1.0)).collect()
            })
            .collect()
    }

    /// Refit to the elite of `points` by their `values` (the least first;
    /// a NaN value, a point that could not be judged, is never elite).
    pub fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        let d = self.mean.len();
        let mut order: Vec<usize> = (0..points.len()).filter(|&i| !values[i].is_nan()).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
        let k = ((self.elite * order.len() as f64).ceil() as usize)
            .max(2)
            .min(order.len());
        if k == 0 {
            return;
        }
        let elite: Vec<DVector<f64>> = order[..k]
            .iter()
            .map(|&i| DVector::from_column_slice(&points[i]))
            .collect();
        let mean = elite.iter().fold(DVector::zeros(d), |a, x| a + x) / k as f64;
        let cov = elite.iter().fold(DMatrix::zeros(d, d), |a, x| {
            let e = x - &mean;
            a + &e * e.transpose()
        }) / k as f64;
        self.mean = self.alpha * mean + (1.0 - self.alpha) * &self.mean;
        self.cov = self.alpha * cov + (1.0 - self.alpha) * &self.cov;
        for i in 0..d {
            self.cov[(i, i)] = self.cov[(i, i)].max(self.min_sd * self.min_sd);
        }
    }
}

/// The lower Cholesky factor of a covariance, its diagonal's square root
/// where it is not positive definite (an elite on a line).
pub fn cholesky(c: &DMatrix<f64>) -> DMatrix<f64> {
    match c.clone().cholesky() {
        Some(ch) => ch.l(),
        None => DMatrix::from_diagonal(&c.diagonal().map(|v| v.max(0.0).sqrt())),
    }
}

/// A Latin hypercube of `n` points in `d` dimensions: each axis cut into
/// `n` strata, one point in each, the strata paired at random (McKay,
/// Beckman and Conover, 1979): space-filling along every axis.
pub fn latin_hypercube(n: usize, d: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; d]; n];
    for j in 0..d {
        let mut strata: Vec<usize> = (0..n).collect();
        // Fisher–Yates
        for i in (1..n).rev() {
            strata.swap(i, rng.random_range(0..=i));
        }
        for (i, p) in pts.iter_mut().enumerate() {
            p[j] = (strata[i] as f64 + rng.random::<f64>()) / n as f64;
        }
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_latin_hypercube_fills_every_stratum_once() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pts = latin_hypercube(10, 3, &mut rng);
        for j in 0..3 {
            let mut seen = [false; 10];
            for p in &pts {
                seen[(p[j] * 10.0) as usize] = true;
            }
            assert!(seen.iter().all(|s| *s));
        }
    }

    /// The method finds the minimum of a narrow well away from the centre:
    /// f = |x − c|² with c = (0.83, 0.21), within 0.03 in 20 generations of 20.
    #[test]
    fn the_density_closes_on_a_minimum() {
        let c = [0.83, 0.21];
        let f = |x: &[f64]| (x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut cem = Cem::new(2);
        for _ in 0..20 {
            let pts = cem.ask(20, &mut rng);
            let vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
            cem.tell(&pts, &vals);
        }
        assert!((cem.mean[0] - c[0]).abs() < 0.03, "{}", cem.mean);
        assert!((cem.mean[1] - c[1]).abs() < 0.03, "{}", cem.mean);
        // the floor keeps it searching
        assert!(cem.cov[(0, 0)] >= cem.min_sd * cem.min_sd);
    }

    #[test]
    fn unjudged_points_are_never_elite() {
        let mut cem = Cem::new(1);
        let pts = vec![vec![0.1], vec![0.9], vec![0.95]];
        cem.tell(&pts, &[f64::NAN, 1.0, 2.0]);
        // the elite is the two judged points: mean 0.925, smoothed from 0.5
        assert!((cem.mean[0] - (0.7 * 0.925 + 0.3 * 0.5)).abs() < 1e-12);
    }
}
