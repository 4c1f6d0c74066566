//! The wrist force/torque sensor: the true contact wrench (world axes, at the
//! tip) plus the declared bias and seeded Gaussian noise, through a
//! first-order low-pass filter discretized at the control rate,
//! y ← y + α (u − y) with α = 1 − e^(−2π f_c T) (α = 1 without a filter).

use crate::model::spec::Sensor as SensorSpec;
use nalgebra::Vector6;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub(crate) struct Sensor {
    /// Noise σ and bias on forces \[N\] and torques [N·m].
    noise: [f64; 2],
    bias: [f64; 2],
    alpha: f64,
    /// No bias, noise or filter: the wrench is read as it is.
    perfect: bool,
    filtered: Vector6<f64>,
    rng: ChaCha8Rng,
    unit: Normal<f64>,
}

impl Sensor {
    /// The sensor a task declares (a perfect one if none), sampled every `period` \[s\].
    pub(crate) fn new(spec: Option<&SensorSpec>, period: f64, rng: ChaCha8Rng) -> Sensor {
        let noise = spec.map_or([0.0, 0.0], |s| s.noise);
        let bias = spec.map_or([0.0, 0.0], |s| s.bias);
        let alpha = spec.and_then(|s| s.filter_hz).map_or(1.0, |fc| {
            1.0 - (-2.0 * std::f64::consts::PI * fc * period).exp()
        });
        Sensor {
            noise,
            bias,
            alpha,
            perfect: alpha == 1.0 && noise == [0.0; 2] && bias == [0.0; 2],
            filtered: Vector6::zeros(),
            rng,
            unit: Normal::new(0.0, 1.0).expect("a unit normal"),
        }
    }

    /// One sample of the true wrench `w` (world axes): the filtered measurement.
    #[inline]
    pub(crate) fn sample(&mut self, w: &Vector6<f64>) -> Vector6<f64> {
        // a perfect sensor (no bias, noise or filter) reads the wrench as it is
        if self.perfect {
            self.filtered = *w;
            return *w;
        }
        let mut measured = *w;
        for k in 0..6 {
            let (sd, b) = if k < 3 {
                (self.noise[0], self.bias[0])
            } else {
                (self.noise[1], self.bias[1])
            };
            // no draw without noise: a noiseless run skips the generator
            let n = if sd > 0.0 {
                sd * self.unit.sample(&mut self.rng)
            } else {
                0.0
            };
            measured[k] += b + n;
        }
        self.filtered += (measured - self.filtered) * self.alpha;
        self.filtered
    }
}
