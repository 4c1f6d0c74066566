//! The bounded disturbance d of (7-35), |d| ≤ D with D the phase's declared
//! `disturbance`: per axis of the phase's frame, a seeded sum of two
//! sinusoids of frequencies in [1, 10] Hz and amplitude D/2 each, so that the
//! minimum bias of (7-43) is exercised at its own bound.

use nalgebra::{Matrix3, Vector3};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

pub(crate) struct Disturbance {
    /// Per frame axis: two frequencies \[Hz\] and two phases \[rad\].
    waves: [(f64, f64, f64, f64); 3],
}

impl Disturbance {
    /// Draw the waves from the run's generator.
    pub(crate) fn new(rng: &mut ChaCha8Rng) -> Disturbance {
        let mut u = || rand::Rng::random::<f64>(rng);
        Disturbance {
            waves: std::array::from_fn(|_| {
                (
                    1.0 + 9.0 * u(),
                    1.0 + 9.0 * u(),
                    2.0 * PI * u(),
                    2.0 * PI * u(),
                )
            }),
        }
    }

    /// d at time t \[s\] for the bound D \[N\], world axes (frame axes `rc`).
    pub(crate) fn at(&self, t: f64, bound: f64, rc: &Matrix3<f64>) -> Vector3<f64> {
        if bound <= 0.0 {
            return Vector3::zeros();
        }
        let d = Vector3::from_fn(|i, _| {
            let (f1, f2, ph1, ph2) = self.waves[i];
            0.5 * bound * ((2.0 * PI * f1 * t + ph1).sin() + (2.0 * PI * f2 * t + ph2).sin())
        });
        rc * d
    }
}
