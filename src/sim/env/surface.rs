//! The parametric surface of Example 7-1, as a half-space at the curve point
//! nearest the tool.

use super::ContactForce;
use super::half_space::HalfSpace;
use crate::model::formula::Curve;
use crate::model::spec::{Environment, SurfaceSpec};
use nalgebra::Vector3;
use std::cell::Cell;

/// The parametric surface of Example 7-1: the curve (x(s), y(s)) in the plane
/// spanned by `ex`, `ey` at `origin`, extruded along ex × ey; the solid lies
/// on the side opposite the normal (−y', x')/|·| (the side the frame's z
/// points away from). Contact is a half-space at the curve point nearest the
/// tool: accurate while penetration is small against the curvature radius.
#[derive(Clone, Debug)]
pub struct Surface {
    pub plane: HalfSpace,
    pub curve: Curve,
    pub origin: Vector3<f64>,
    pub ex: Vector3<f64>,
    pub ey: Vector3<f64>,
    pub range: [f64; 2],
    /// The last nearest parameter (warm start of the projection) [m].
    pub s: Cell<f64>,
}

impl Surface {
    pub fn new(e: &Environment, sf: &SurfaceSpec) -> Surface {
        Surface {
            plane: HalfSpace {
                name: e.name.clone(),
                point: Vector3::zeros(),
                normal: Vector3::z(),
                k: e.contact.stiffness.value.value,
                c: e.contact.damping,
                mu: e.contact.friction,
            },
            curve: sf.curve.clone(),
            origin: Vector3::from(sf.origin),
            ex: Vector3::from(sf.x_axis).normalize(),
            ey: Vector3::from(sf.y_axis).normalize(),
            range: sf.range,
            s: Cell::new(sf.start),
        }
    }

    /// Point, unit tangent and unit normal of the curve at s (world).
    pub fn at(&self, s: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (x, dx) = self.curve.x.eval(s);
        let (y, dy) = self.curve.y.eval(s);
        let n = (dx * dx + dy * dy).sqrt().max(1e-12);
        (
            self.origin + self.ex * x + self.ey * y,
            (self.ex * dx + self.ey * dy) / n,
            (self.ey * dx - self.ex * dy) / n,
        )
    }

    /// Angle of the tangent in the curve's plane [rad].
    pub fn tangent_angle(&self, s: f64) -> f64 {
        let (_, dx) = self.curve.x.eval(s);
        let (_, dy) = self.curve.y.eval(s);
        dy.atan2(dx)
    }

    /// The parameter of the curve point nearest p: Gauss–Newton from the last one,
    /// clamped to the range.
    pub fn nearest(&self, p: &Vector3<f64>) -> f64 {
        let mut s = self.s.get();
        for _ in 0..4 {
            let (c, _, _) = self.at(s);
            let (_, dx) = self.curve.x.eval(s);
            let (_, dy) = self.curve.y.eval(s);
            let d = self.ex * dx + self.ey * dy;
            let step = -(c - p).dot(&d) / d.norm_squared().max(1e-12);
            s = (s + step).clamp(self.range[0], self.range[1]);
            if step.abs() < 1e-12 {
                break;
            }
        }
        self.s.set(s);
        s
    }

    pub fn contact(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> ContactForce {
        let s = self.nearest(p);
        let (point, _, normal) = self.at(s);
        let plane = HalfSpace {
            point,
            normal,
            ..self.plane.clone()
        };
        plane.contact(p, v)
    }
}
