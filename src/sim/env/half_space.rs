//! A half-space (`wall`, `plane`) with outward normal n: one contact at the
//! tool tip, penetration δ = (x_E − x)·n.

use crate::model::spec::HalfSpaceSpec;
use crate::sim::mechanism::contact::{Law, Touch};
use crate::sim::mechanism::element::{Body, Element, Joint, Placed};
use nalgebra::Vector3;

#[derive(Clone, Debug)]
pub(crate) struct HalfSpace {
    /// A point of the surface and its outward normal (towards the tool), world.
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
    pub law: Law,
}

impl HalfSpace {
    pub(crate) fn new(law: Law, h: &HalfSpaceSpec) -> HalfSpace {
        HalfSpace {
            point: Vector3::from(h.point),
            normal: Vector3::from(h.normal).normalize(),
            law,
        }
    }

    pub(crate) fn touch(&self, p: &Vector3<f64>) -> Touch {
        Touch {
            slot: 0,
            point: *p,
            normal: self.normal,
            depth: (self.point - p).dot(&self.normal),
            surface_velocity: Vector3::zeros(),
        }
    }

    #[inline]
    pub(crate) fn element(&self, b: &Body) -> Placed {
        Placed {
            element: Element::Touch {
                touch: self.touch(&b.p),
                law: self.law,
            },
            joint: Joint::None,
        }
    }
}
