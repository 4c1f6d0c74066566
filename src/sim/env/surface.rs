//! The parametric surface of Example 7-1, as a half-space at the curve point
//! nearest the tool.

use crate::model::spec::SurfaceSpec;
use crate::sim::mechanism::contact::{Law, Touch};
use crate::sim::mechanism::element::{Body, Element, Joint, Placed};
use nalgebra::Vector3;
use std::cell::Cell;

/// The parametric surface of Example 7-1: the curve (x(s), y(s)) in the plane
/// spanned by `x_axis`, `y_axis` at `origin`, extruded along their cross
/// product; the solid lies on the side opposite the normal (−y', x')/|·| (the
/// side the frame's z points away from). Contact is a half-space at the curve
/// point nearest the tool: accurate while penetration is small against the
/// curvature radius.
#[derive(Clone, Debug)]
pub(crate) struct Surface {
    pub law: Law,
    spec: SurfaceSpec,
    /// The last nearest parameter (warm start of the projection) \[m\].
    pub(crate) s: Cell<f64>,
}

impl Surface {
    pub(crate) fn new(law: Law, sf: &SurfaceSpec) -> Surface {
        Surface {
            law,
            spec: sf.clone(),
            s: Cell::new(sf.start),
        }
    }

    /// Angle of the tangent in the curve's plane \[rad\].
    pub(crate) fn tangent_angle(&self, s: f64) -> f64 {
        self.spec.tangent_angle(s)
    }

    /// The parameter of the curve point nearest p: Gauss–Newton from the last one,
    /// clamped to the range.
    fn nearest(&self, p: &Vector3<f64>) -> f64 {
        let sp = &self.spec;
        let (ex, ey) = (Vector3::from(sp.x_axis), Vector3::from(sp.y_axis));
        let mut s = self.s.get();
        for _ in 0..4 {
            let c = sp.point(s).point;
            let d = ex * sp.curve.x.eval(s).1 + ey * sp.curve.y.eval(s).1;
            let step = -(c - p).dot(&d) / d.norm_squared().max(1e-12);
            s = (s + step).clamp(sp.range[0], sp.range[1]);
            if step.abs() < 1e-12 {
                break;
            }
        }
        self.s.set(s);
        s
    }

    #[inline]
    pub(crate) fn element(&self, b: &Body) -> Placed {
        let at = self.spec.point(self.nearest(&b.p));
        Placed {
            element: Element::Touch {
                touch: Touch {
                    slot: 0,
                    point: b.p,
                    normal: at.normal,
                    depth: (at.point - b.p).dot(&at.normal),
                    surface_velocity: Vector3::zeros(),
                },
                law: self.law,
            },
            joint: Joint::None,
        }
    }
}
