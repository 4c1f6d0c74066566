//! Unilateral contact with stiction: the environment model (7-14), made
//! unilateral and damped, and Coulomb friction with a static and a kinetic
//! coefficient.
//!
//! **Normal.** At a contact point with unit normal n (the direction the part
//! pushes the tool) and penetration δ, f_n = max(0, k δ − c v_n), v_n the
//! tool's velocity along n relative to the part: the contact never pulls.
//!
//! **Friction.** The elasto-plastic model of Dupont, Hayward, Armstrong and
//! Altpeter ("Single state elastoplastic friction models", IEEE TAC 47(5),
//! 2002) in its rate-independent limit, the anchor form Hayward and Armstrong
//! use for haptic rendering (2000): each contact keeps an anchor on the part;
//! the tangential force is a stiff spring-damper from the anchor,
//! f_t = −k_t d_t − c_t v_t (presliding). As in the elasto-plastic model the
//! elastic part decides: a sticking contact slips when |k_t d_t| would exceed
//! μ_s f_n; then the anchor is dragged so that the spring gives μ_k f_n,
//! opposing the slip (and the micro-damping, which dissipates only the
//! presliding motion, stops), until the spring's force falls back below
//! μ_k f_n and the contact sticks again. Below the cone nothing
//! moves but the presliding deflection |d_t| ≤ μ_s f_n / k_t (a micrometre
//! on a rigid part): a contact held by friction stays put. The tangential
//! stiffness k_t is the normal one (metal on metal, Mindlin's ratio is 0.8–1),
//! and the presliding spring is critically damped against the touching body
//! (Dupont et al.'s σ₁; Canudas de Wit et al.'s LuGre paper chooses it so).
//!
//! An anchor ties two material points: the part's, where the contact stuck
//! (world), and the tool's (in the tool's frame), so the presliding
//! deflection is the tool's material motion, not the contact point's (which
//! a rolling or rotating peg moves along its rim). Anchors are state:
//! [`Anchors`] keeps one per (environment, contact slot), updated once per
//! plant step from the state at its end ([`Anchors::commit`]).

use nalgebra::{UnitQuaternion, Vector3};

/// One contact candidate an environment reports: where the tool touches or
/// would touch it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Touch {
    /// Which contact of the environment this is (a stable id, so that its
    /// friction anchor persists from step to step).
    pub slot: u8,
    /// The contact point on the tool, world \[m\].
    pub point: Vector3<f64>,
    /// Unit normal: the direction the part pushes the tool, world.
    pub normal: Vector3<f64>,
    /// Penetration \[m\]: > 0 in contact, ≤ 0 apart (minus the gap where the
    /// geometry gives it).
    pub depth: f64,
    /// Velocity of the part's material at the point [m/s], world (zero for a
    /// fixed part).
    pub surface_velocity: Vector3<f64>,
}

/// The contact law of one environment.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Law {
    /// Normal and tangential stiffness [N/m], normal damping [N·s/m].
    pub k: f64,
    pub c: f64,
    /// The presliding spring's damping [N·s/m]: critical against the body
    /// that touches, 2√(k m), as the elasto-plastic and LuGre models choose
    /// their micro-damping (a load applied at once does not overshoot the
    /// static cone it stays within).
    pub c_t: f64,
    /// Kinetic and static friction coefficients, μ_s ≥ μ_k.
    pub mu_k: f64,
    pub mu_s: f64,
}

/// The friction state of one contact slot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Anchor {
    /// Where the contact stuck on the part, world \[m\].
    pub point: Vector3<f64>,
    /// The tool's material point that stuck there, from the tip in the tool's
    /// frame \[m\].
    pub on_tool: Vector3<f64>,
    /// Slipping (the kinetic cap applies) or sticking (the static one).
    pub slipping: bool,
}

impl Anchor {
    /// A contact that sticks where it is now.
    pub(crate) fn at(point: Vector3<f64>, tip: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Anchor {
        Anchor {
            point,
            on_tool: q.inverse_transform_vector(&(point - tip)),
            slipping: false,
        }
    }

    /// The tool's stuck material point now.
    pub(crate) fn material(&self, tip: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Vector3<f64> {
        tip + q.transform_vector(&self.on_tool)
    }
}

/// The force one contact exerts on the tool and the anchor it leaves.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Push {
    pub force: Vector3<f64>,
    pub normal_force: f64,
    pub anchor: Option<Anchor>,
}

/// The contact force at a touch on the tool (tip `tip`, orientation `q`),
/// for the tool's velocity `v_point` at the contact point and the slot's
/// anchor (`None`: the contact just began and sticks where it is).
#[inline]
pub(crate) fn push(
    law: &Law,
    t: &Touch,
    tip: &Vector3<f64>,
    q: &UnitQuaternion<f64>,
    v_point: &Vector3<f64>,
    anchor: Option<Anchor>,
) -> Push {
    if t.depth <= 0.0 {
        return Push {
            force: Vector3::zeros(),
            normal_force: 0.0,
            anchor: None,
        };
    }
    let n = t.normal;
    let v = v_point - t.surface_velocity;
    let vn = v.dot(&n);
    let f_n = (law.k * t.depth - law.c * vn).max(0.0);
    if law.mu_s <= 0.0 {
        return Push {
            force: n * f_n,
            normal_force: f_n,
            anchor: None,
        };
    }
    let a = anchor.unwrap_or_else(|| Anchor::at(t.point, tip, q));
    let d = a.material(tip, q) - a.point;
    let d_t = d - n * d.dot(&n);
    let v_t = v - n * vn;
    let elastic = -d_t * law.k;
    let (f_t, next) = tangential(law, f_n, elastic, -v_t * law.c_t, a, t.point, tip, q);
    Push {
        force: n * f_n + f_t,
        normal_force: f_n,
        anchor: Some(next),
    }
}

/// The friction force and the anchor it leaves: stick while the spring's
/// force is inside the cone of the state (static when sticking, kinetic when
/// slipping), adding the presliding damping; else slip at the kinetic cone
/// with the anchor dragged behind the point.
#[allow(clippy::too_many_arguments)]
pub(crate) fn tangential(
    law: &Law,
    f_n: f64,
    elastic: Vector3<f64>,
    damping: Vector3<f64>,
    a: Anchor,
    point: Vector3<f64>,
    tip: &Vector3<f64>,
    q: &UnitQuaternion<f64>,
) -> (Vector3<f64>, Anchor) {
    let cap = if a.slipping { law.mu_k } else { law.mu_s } * f_n;
    let size = elastic.norm();
    if size <= cap {
        return (
            elastic + damping,
            Anchor {
                slipping: false,
                ..a
            },
        );
    }
    let f_t = elastic * (law.mu_k * f_n / size);
    // the tool's material at the contact now, and the part's point where the
    // spring alone gives the kinetic force: −k (p − a) = f_t
    let anchor = Anchor {
        point: point + f_t / law.k,
        slipping: true,
        ..Anchor::at(point, tip, q)
    };
    (f_t, anchor)
}

/// The friction anchors of every (environment, slot).
#[derive(Clone, Debug, Default)]
pub(crate) struct Anchors {
    slots: Vec<((u16, u8), Anchor)>,
    /// The anchors of the evaluation in progress, committed at the step's end.
    pending: Vec<((u16, u8), Anchor)>,
}

impl Anchors {
    pub(crate) fn get(&self, env: usize, slot: u8) -> Option<Anchor> {
        let key = (env as u16, slot);
        self.slots.iter().find(|(k, _)| *k == key).map(|(_, a)| *a)
    }

    /// Start an evaluation: the anchors it leaves are recorded, not applied.
    pub(crate) fn begin(&mut self) {
        self.pending.clear();
    }

    pub(crate) fn record(&mut self, env: usize, slot: u8, anchor: Option<Anchor>) {
        if let Some(a) = anchor {
            self.pending.push(((env as u16, slot), a));
        }
    }

    /// Keep the anchors of the last evaluation (the state at a step's end);
    /// slots it did not touch lose theirs.
    pub(crate) fn commit(&mut self) {
        std::mem::swap(&mut self.slots, &mut self.pending);
        self.pending.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(mu_k: f64, mu_s: f64) -> Law {
        Law {
            k: 1e6,
            c: 0.0,
            c_t: 0.0,
            mu_k,
            mu_s,
        }
    }

    fn touch(x: f64, depth: f64) -> Touch {
        Touch {
            slot: 0,
            point: Vector3::new(x, 0.0, 0.0),
            normal: Vector3::z(),
            depth,
            surface_velocity: Vector3::zeros(),
        }
    }

    /// A touch at the tool's tip (a point contact, as a half-space's).
    fn pushed(l: &Law, t: &Touch, v: &Vector3<f64>, a: Option<Anchor>) -> Push {
        push(l, t, &t.point, &UnitQuaternion::identity(), v, a)
    }

    fn anchor(x: f64, slipping: bool) -> Anchor {
        // the tool's material point at the tip (where the touches are)
        Anchor {
            point: Vector3::new(x, 0.0, 0.0),
            on_tool: Vector3::zeros(),
            slipping,
        }
    }

    #[test]
    fn the_normal_force_is_k_delta_and_never_pulls() {
        let l = Law {
            c: 100.0,
            ..law(0.0, 0.0)
        };
        let p = pushed(&l, &touch(0.0, 1e-5), &Vector3::zeros(), None);
        assert!((p.force.z - 10.0).abs() < 1e-12);
        // leaving fast: the damping would pull, the contact does not
        let p = pushed(&l, &touch(0.0, 1e-5), &Vector3::new(0.0, 0.0, 1.0), None);
        assert_eq!(p.force, Vector3::zeros());
    }

    #[test]
    fn a_contact_sticks_below_the_static_cone_and_slips_at_the_kinetic_one() {
        let (mu_k, mu_s) = (0.3, 0.5);
        let l = law(mu_k, mu_s);
        // 10 N normal; an anchor 4 µm behind: 4 N of friction < μ_s·10 N, it sticks
        let stuck = anchor(-4e-6, false);
        let p = pushed(&l, &touch(0.0, 1e-5), &Vector3::zeros(), Some(stuck));
        assert!((p.force.x + 4.0).abs() < 1e-9, "{}", p.force.x);
        assert_eq!(p.anchor, Some(stuck));
        // 6 µm: 6 N > 5 N, it slips, at μ_k f_n, and the anchor follows
        let far = anchor(-6e-6, false);
        let p = pushed(&l, &touch(0.0, 1e-5), &Vector3::zeros(), Some(far));
        assert!((p.force.x + 3.0).abs() < 1e-9, "{}", p.force.x);
        let a = p.anchor.unwrap();
        assert!(a.slipping && (a.point.x + 3e-6).abs() < 1e-15);
        // slipping, a pull of 4 N (between the cones) keeps it sliding at 3 N
        let p = pushed(
            &l,
            &touch(1e-6, 1e-5),
            &Vector3::zeros(),
            Some(anchor(-3e-6, true)),
        );
        assert!((p.force.x + 3.0).abs() < 1e-9 && p.anchor.unwrap().slipping);
        // once the spring pulls less than μ_k f_n it sticks again
        let p = pushed(&l, &touch(-1e-6, 1e-5), &Vector3::zeros(), Some(a));
        assert!((p.force.x + 2.0).abs() < 1e-9 && !p.anchor.unwrap().slipping);
    }

    #[test]
    fn anchors_are_kept_only_when_committed() {
        let mut a = Anchors::default();
        a.begin();
        let x = anchor(1.0, false);
        a.record(2, 1, Some(x));
        assert_eq!(a.get(2, 1), None);
        a.commit();
        assert_eq!(a.get(2, 1), Some(x));
        a.begin();
        a.commit();
        assert_eq!(a.get(2, 1), None);
    }
}
