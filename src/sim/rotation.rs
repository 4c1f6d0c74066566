//! The exponential and logarithm of rotations (rotation vector ↔ unit
//! quaternion), by their series for the small rotations a step turns a body
//! by and a wrist deflects by (no sin, cos or atan2 there), exactly beyond.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Below this half-angle a \[rad\] the series are used. The first terms
/// they leave out are a⁸/8! and a⁸/9! in exp (below 3e-21) and x⁸/9 of
/// atan(x)/x in log (x = tan a, below 2e-17 relative): under double precision.
const SERIES_HALF_ANGLE: f64 = 0.01;

/// exp: the rotation by the rotation vector θ (angle |θ| about θ/|θ|),
/// q = (cos a, sin a · θ/|θ|), a = |θ|/2.
pub(crate) fn exp(theta: &Vector3<f64>) -> UnitQuaternion<f64> {
    let half = theta * 0.5;
    let a2 = half.norm_squared();
    if a2 < SERIES_HALF_ANGLE * SERIES_HALF_ANGLE {
        let cos = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0));
        let sinc = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0));
        let v = half * sinc;
        UnitQuaternion::new_unchecked(Quaternion::new(cos, v.x, v.y, v.z))
    } else {
        UnitQuaternion::from_scaled_axis(*theta)
    }
}

/// log: the rotation vector of a unit quaternion (the shorter way round).
pub(crate) fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = (q.w, q.coords.xyz());
    let (v, w) = if w < 0.0 { (-v, -w) } else { (v, w) };
    // x = |v|/w = tan a: the same threshold on tan a as on a, to 3e-5 of it
    let x2 = v.norm_squared() / (w * w);
    if x2 < SERIES_HALF_ANGLE * SERIES_HALF_ANGLE {
        // 2 atan(x)/x · v/w with x = |v|/w = tan a
        v * (2.0 / w * (1.0 - x2 / 3.0 + x2 * x2 / 5.0 - x2 * x2 * x2 / 7.0))
    } else {
        q.scaled_axis()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_series_agree_with_the_trigonometric_maps() {
        // angles from 1e-9 rad to 3 rad about skew axes, both sides of the
        // series' thresholds: exp against nalgebra's, and log(exp θ) = θ
        let axes = [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.3, -0.5, 0.81).normalize(),
            Vector3::new(-0.7, 0.7, 0.1).normalize(),
        ];
        for axis in axes {
            for angle in [1e-9, 1e-5, 1e-3, 0.0199, 0.0201, 0.05, 0.5, 3.0] {
                let theta = axis * angle;
                let q = exp(&theta);
                let reference = UnitQuaternion::from_scaled_axis(theta);
                assert!(
                    (q.coords - reference.coords).amax() < 1e-16,
                    "exp at {angle}: {q:?} vs {reference:?}"
                );
                assert!((q.norm() - 1.0).abs() < 1e-15);
                let back = log(&q);
                assert!(
                    (back - theta).amax() <= 1e-15 * angle.max(1.0),
                    "log at {angle}: {back} vs {theta}"
                );
            }
        }
        assert_eq!(exp(&Vector3::zeros()), UnitQuaternion::identity());
    }
}
