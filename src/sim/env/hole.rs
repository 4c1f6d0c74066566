//! Peg-in-hole (Fig. 7-2a; Whitney 1982): a cylindrical peg of diameter d and
//! length l_p entering a hole of diameter D > d with a 45° chamfer of width c
//! at its mouth, straight walls and a bottom at depth L.
//!
//! Hole frame: origin at the mouth's centre, z along the axis out of the hole;
//! ρ the distance from the axis. The part's material is below the top face
//! z = 0 for ρ ≥ R_c = D/2 + c, below the chamfer z = ρ − R_c for
//! D/2 ≤ ρ ≤ R_c, and outside the bore ρ = D/2 down to the bottom z = −L. The
//! peg is the tool: its tip is the centre of its bottom face, its axis u the
//! tool's z; its bottom rim is the circle of radius r = d/2 about the tip in
//! the plane ⟂ u.
//!
//! The contacts are where the rigid geometry puts them, found exactly (Newton
//! on the rim's angle, or on the edge circle's, from the side the peg leans
//! to), for any tilt:
//! * slot 0, **rim on the chamfer**: the rim point deepest below the cone,
//!   the maximum of ρ − z (normal (ẑ − ρ̂)/√2, depth (ρ − R_c − z)/√2);
//!   over both local maxima and the rim's crossings of the chamfer's end
//!   (where a tilted, offset rim cuts the part's edge); just below that end
//!   the part is the intersection of the cone's and the wall's half-spaces
//!   (a convex edge) and a point is the cone's where the cone is the nearer
//!   face, slot 4's otherwise;
//! * slots 1–3, **rim on the top face**: the rim's lowest point and the points
//!   ±120° from it, a tripod for a peg landing flat (normal ẑ);
//! * slot 4, **rim on the bore wall**: the rim point farthest from the axis,
//!   below the chamfer (normal −ρ̂, depth ρ − D/2);
//! * slots 5–7, **rim on the bottom**: the tripod again (normal ẑ);
//! * slots 8 and 9, **an edge on the peg**: the bore's edge circle (ρ = D/2,
//!   z = −c) and the chamfer's outer edge (ρ = R_c, z = 0) against the peg's
//!   side, at the edge point nearest the peg's axis (normal ⟂ u from the edge
//!   to the axis, depth r − distance), or against its bottom face when the
//!   edge is closer to it (normal u).
//!
//! A tilted peg in the bore touches the wall with its rim on one side and the
//! bore's edge with its side on the other: Whitney's two-point contact, whose
//! friction cones overlap, and the peg wedges, when the insertion depth is
//! below μ·d.

use crate::model::spec::{Environment, HoleSpec, Tool, perpendicular};
use crate::sim::SimError;
use crate::sim::mechanism::contact::{Law, Touch};
use crate::sim::mechanism::element::{Body, Element, Joint, Placed};
use nalgebra::Vector3;
use std::f64::consts::{FRAC_1_SQRT_2, TAU};

#[derive(Clone, Debug)]
pub(crate) struct Hole {
    pub origin: Vector3<f64>,
    pub axis: Vector3<f64>,
    e1: Vector3<f64>,
    /// Hole radius D/2, chamfer width c, depth L, peg radius d/2 and length \[m\].
    pub radius: f64,
    pub chamfer: f64,
    pub depth: f64,
    pub peg_radius: f64,
    pub peg_length: f64,
    pub law: Law,
}

/// The peg's bottom rim: centre, axis and two unit vectors spanning its plane.
struct Rim {
    p: Vector3<f64>,
    w1: Vector3<f64>,
    w2: Vector3<f64>,
    r: f64,
}

impl Rim {
    /// The rim point of angle (cos, sin) from `w1`.
    fn at(&self, c: f64, s: f64) -> Vector3<f64> {
        self.p + (self.w1 * c + self.w2 * s) * self.r
    }

    /// The rim's points at the height `z` along the hole's axis `a` (from the
    /// hole's origin `o`): none, or the two where the tilted circle crosses
    /// that plane.
    fn crossings(&self, o: &Vector3<f64>, a: &Vector3<f64>, z: f64) -> Option<[Vector3<f64>; 2]> {
        // z(φ) = z_0 + A cos φ + B sin φ
        let (z0, ca, cb) = (
            (self.p - o).dot(a),
            self.w1.dot(a) * self.r,
            self.w2.dot(a) * self.r,
        );
        let m = ca.hypot(cb);
        let k = z - z0;
        if m < 1e-15 || k.abs() > m {
            return None;
        }
        let (base, spread) = (cb.atan2(ca), (k / m).acos());
        Some([base + spread, base - spread].map(|phi| self.at(phi.cos(), phi.sin())))
    }

    /// The rim whose angle 0 points along d (projected on the rim's plane).
    fn towards(p: Vector3<f64>, u: Vector3<f64>, r: f64, d: &Vector3<f64>) -> Rim {
        let w = d - u * d.dot(&u);
        let w1 = if w.norm() > 1e-12 {
            w.normalize()
        } else {
            perpendicular(&u)
        };
        Rim {
            p,
            w1,
            w2: u.cross(&w1),
            r,
        }
    }
}

/// |x(φ)|² for a point moving on an ellipse, x(φ) = x₀ + cos φ·x₁ + sin φ·x₂
/// (a circle's points, projected on a plane), from its six inner products:
/// a quadratic form in (cos φ, sin φ), with its derivatives in φ in closed
/// form (what Newton evaluates a dozen times a step).
#[derive(Clone, Copy, Debug)]
struct SquaredNorm {
    /// |x₀|², |x₁|², |x₂|², x₀·x₁, x₀·x₂, x₁·x₂
    n0: f64,
    n1: f64,
    n2: f64,
    d01: f64,
    d02: f64,
    d12: f64,
}

impl SquaredNorm {
    fn new(x0: &Vector3<f64>, x1: &Vector3<f64>, x2: &Vector3<f64>) -> SquaredNorm {
        SquaredNorm {
            n0: x0.norm_squared(),
            n1: x1.norm_squared(),
            n2: x2.norm_squared(),
            d01: x0.dot(x1),
            d02: x0.dot(x2),
            d12: x1.dot(x2),
        }
    }

    /// (|x|², its first and second derivative in φ) at (cos φ, sin φ).
    fn at(&self, c: f64, s: f64) -> (f64, f64, f64) {
        let (cs, c2s2) = (c * s, c * c - s * s);
        let value = self.n0
            + self.n1 * c * c
            + self.n2 * s * s
            + 2.0 * (self.d01 * c + self.d02 * s + self.d12 * cs);
        let first =
            2.0 * ((self.n2 - self.n1) * cs - self.d01 * s + self.d02 * c + self.d12 * c2s2);
        let second =
            2.0 * ((self.n2 - self.n1) * c2s2 - self.d01 * c - self.d02 * s - 4.0 * self.d12 * cs);
        (value, first, second)
    }
}

/// An allowance \[m per m of position\] for the round-off of a bound
/// computed from positions against the point it bounds (a few units in the
/// last place of positions of order 1 m, with a factor of 1,000 to spare).
const ROUNDING: f64 = 1e-12;

/// (cos, sin) of a + δ from (cos, sin) of a: a rotation, by its series for
/// the small steps Newton ends with.
fn turn(c: f64, s: f64, d: f64) -> (f64, f64) {
    let (sd, cd) = if d.abs() < 0.05 {
        let d2 = d * d;
        (
            d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0))),
            1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0)),
        )
    } else {
        d.sin_cos()
    };
    (c * cd - s * sd, s * cd + c * sd)
}

/// Maximize a smooth function of a circle's angle by Newton from angle 0
/// (the side the peg leans to, where the maximum is for any tilt a peg can
/// enter with), then from ±90° and 180° only if that does not converge to a
/// maximum. `f(cos, sin)` returns (value, first, second derivative); the
/// result is the (cos, sin) of the maximum.
fn maximize(f: impl Fn(f64, f64) -> (f64, f64, f64)) -> (f64, f64) {
    let mut best = (1.0, 0.0, f64::NEG_INFINITY);
    for start in [(1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (-1.0, 0.0)] {
        let (c, s, v, converged) = local_max(&f, start);
        if v > best.2 {
            best = (c, s, v);
        }
        if converged {
            break;
        }
    }
    (best.0, best.1)
}

/// Newton's local maximum of `f` (as in [`maximize`]) from the angle whose
/// (cos, sin) is `start`: (cos, sin, value, whether it converged to a maximum).
fn local_max(f: impl Fn(f64, f64) -> (f64, f64, f64), start: (f64, f64)) -> (f64, f64, f64, bool) {
    let (mut c, mut s) = start;
    for _ in 0..12 {
        let (v, d1, d2) = f(c, s);
        let step = if d2 < -1e-300 {
            -d1 / d2
        } else {
            0.25 * d1.signum()
        };
        let step = step.clamp(-0.5, 0.5);
        (c, s) = turn(c, s, step);
        // quadratic convergence: the point after a step below 1e-7 rad is
        // within ~1e-14 rad (5e-17 m on a 5 mm rim) of the extremum, and is
        // not evaluated again (the value is the last point's, within ~1e-14
        // of the extremum's relative to its curvature)
        if step.abs() < 1e-7 {
            return (c, s, v, d2 < -1e-300);
        }
    }
    let (v, _, _) = f(c, s);
    (c, s, v, false)
}

impl Hole {
    pub(crate) fn new(
        e: &Environment,
        law: Law,
        spec: &HoleSpec,
        tool: &Tool,
    ) -> Result<Hole, SimError> {
        let radius = spec.diameter / 2.0;
        let peg_radius = tool.diameter / 2.0;
        if peg_radius >= radius {
            return Err(SimError::Unsupported(format!(
                "the peg ({:.3} mm) does not fit `{}` ({:.3} mm)",
                2e3 * peg_radius,
                e.name,
                2e3 * radius
            )));
        }
        let axis = Vector3::from(spec.axis).normalize();
        let e1 = perpendicular(&axis);
        Ok(Hole {
            origin: Vector3::from(spec.position),
            axis,
            e1,
            radius,
            chamfer: spec.chamfer,
            depth: spec.depth,
            peg_radius,
            peg_length: tool.length.unwrap_or(1.0),
            law,
        })
    }

    /// Radial vector (⟂ axis) and height of a point, hole frame.
    fn split(&self, x: &Vector3<f64>) -> (Vector3<f64>, f64) {
        let r = x - self.origin;
        let z = r.dot(&self.axis);
        (r - self.axis * z, z)
    }

    fn touch(&self, slot: u8, point: Vector3<f64>, normal: Vector3<f64>, depth: f64) -> Touch {
        Touch {
            slot,
            point,
            normal,
            depth,
            surface_velocity: Vector3::zeros(),
        }
    }

    /// α·ρ − β·z on the rim at angle (cos, sin), with its first and second
    /// derivatives in the angle (for Newton). The rim point is
    /// p + r (w₁ cos φ + w₂ sin φ): its radial part q and its height z are
    /// q₀ + cos φ·q₁ + sin φ·q₂ and z₀ + cos φ·z₁ + sin φ·z₂, so ρ² = |q|² is
    /// a [`SquaredNorm`], ρ' = (ρ²)'/2ρ and ρ'' = ((ρ²)''/2 − ρ'²)/ρ.
    fn rim_objective(
        &self,
        rim: &Rim,
        alpha: f64,
        beta: f64,
    ) -> impl Fn(f64, f64) -> (f64, f64, f64) {
        let a = self.axis;
        let (q0, z0) = self.split(&rim.p);
        let (x1, x2) = (rim.w1 * rim.r, rim.w2 * rim.r);
        let (z1, z2) = (a.dot(&x1), a.dot(&x2));
        let rho_sq = SquaredNorm::new(&q0, &(x1 - a * z1), &(x2 - a * z2));
        move |c: f64, s: f64| {
            let (v, v1, v2) = rho_sq.at(c, s);
            let rho = v.max(0.0).sqrt().max(1e-300);
            let rho1 = 0.5 * v1 / rho;
            let rho2 = (0.5 * v2 - rho1 * rho1) / rho;
            let (z, dz, ddz) = (z0 + z1 * c + z2 * s, z2 * c - z1 * s, -(z1 * c + z2 * s));
            (
                alpha * rho - beta * z,
                alpha * rho1 - beta * dz,
                alpha * rho2 - beta * ddz,
            )
        }
    }

    /// The rim point maximizing α·ρ − β·z (the rim's angle 0 on the side the
    /// peg leans to).
    fn rim_extreme(&self, rim: &Rim, alpha: f64, beta: f64) -> Vector3<f64> {
        let (c, s) = maximize(self.rim_objective(rim, alpha, beta));
        rim.at(c, s)
    }

    /// An edge circle (radius ρ_e at height z_e) against the peg: the edge
    /// point nearest the peg's axis, and the contact there.
    fn edge(&self, slot: u8, rho_e: f64, z_e: f64, b: &Body) -> Option<Touch> {
        let (o, a, u) = (self.origin, self.axis, b.axis);
        // the peg's axis at the edge's height: the side it leans to
        let (c_r, _) = self.axis_at(z_e, b)?;
        let (tip_r, _) = self.split(&b.p);
        let lean = if c_r.norm() > 1e-12 { c_r } else { tip_r };
        // the edge circle's angle 0 on the side the peg leans to
        let e1 = if lean.norm() > 1e-12 {
            lean.normalize()
        } else {
            self.e1
        };
        let e2 = a.cross(&e1);
        let point = |c: f64, s: f64| o + (e1 * c + e2 * s) * rho_e + a * z_e;
        // the edge point's offset from the peg's axis, w = P (e − p) with
        // P = I − u uᵀ: P (o + a z_e − p) + cos·P e₁ ρ_e + sin·P e₂ ρ_e
        let across = |x: Vector3<f64>| x - u * x.dot(&u);
        let w_sq = SquaredNorm::new(
            &across(o + a * z_e - b.p),
            &across(e1 * rho_e),
            &across(e2 * rho_e),
        );
        // minimize |w|²: maximize its negative
        let f = |c: f64, s: f64| {
            let (v, v1, v2) = w_sq.at(c, s);
            (-v, -v1, -v2)
        };
        // the nearest edge point on the side the peg leans to; where that one
        // lies beyond the peg's ends (its axis line, extended, passes the far
        // side closer), the other side's local nearest point, and the deeper
        let (c, s, ..) = local_max(f, (1.0, 0.0));
        let first = self.edge_touch(slot, point(c, s), b, &lean);
        if first.1 {
            return Some(first.0);
        }
        let (c, s, ..) = local_max(f, (-1.0, 0.0));
        let second = self.edge_touch(slot, point(c, s), b, &lean);
        Some(if second.0.depth > first.0.depth {
            second.0
        } else {
            first.0
        })
    }

    /// The peg's axis at height z_e: its radial vector there, and u·a (`None`
    /// for an axis across the hole's).
    fn axis_at(&self, z_e: f64, b: &Body) -> Option<(Vector3<f64>, f64)> {
        let along = b.axis.dot(&self.axis);
        if along.abs() < 1e-9 {
            return None;
        }
        let (_, tip_z) = self.split(&b.p);
        let (c_r, _) = self.split(&(b.p + b.axis * ((z_e - tip_z) / along)));
        Some((c_r, along))
    }

    /// Whether the edge circle (radius ρ_e at height z_e) is certainly more
    /// than `d` from the peg: alongside its side (every edge point between
    /// d above its bottom face and d below its top) and farther than r + d
    /// from its axis. An edge point e and the axis point c at its height
    /// differ horizontally, by at least ρ_e − |c_r|, and a horizontal vector
    /// makes at least 90° − tilt with the axis u: the distance from e to the
    /// axis is at least (ρ_e − |c_r|)·cos(tilt).
    fn edge_apart(&self, rho_e: f64, z_e: f64, b: &Body, d: f64) -> bool {
        let (a, u) = (self.axis, b.axis);
        let Some((c_r, along)) = self.axis_at(z_e, b) else {
            return false;
        };
        let gap = (rho_e - c_r.norm()) * along.abs() - self.peg_radius;
        // the edge points' heights along u: s₀ ± ρ_e·|u across a|
        let s0 = (self.origin + a * z_e - b.p).dot(&u);
        let spread = rho_e * (u - a * along).norm();
        gap > d && s0 - spread > d && s0 + spread < self.peg_length - d
    }

    /// The touch of edge point `e` on the peg: on its side, or its bottom
    /// face where that is nearer, or (`false`: beyond the peg's ends) a
    /// separation along its axis.
    fn edge_touch(
        &self,
        slot: u8,
        e: Vector3<f64>,
        b: &Body,
        lean: &Vector3<f64>,
    ) -> (Touch, bool) {
        let u = b.axis;
        let s = (e - b.p).dot(&u);
        if s <= 0.0 || s >= self.peg_length {
            // the edge is below the peg's bottom face or above its top
            return (self.touch(slot, e, u, s.min(self.peg_length - s)), false);
        }
        let w = (e - b.p) - u * s;
        let dist = w.norm();
        let side = self.peg_radius - dist;
        if side > 0.0 && s < side {
            // closer to the bottom face: the edge pushes the peg up its axis
            return (self.touch(slot, e, u, s), true);
        }
        let n = if dist > 1e-15 {
            -w / dist
        } else {
            -lean.normalize()
        };
        (self.touch(slot, e, n, side), true)
    }

    /// The touches on the peg `b`. `within`: only touches deeper than
    /// −`within` are needed (the tool body's implicit step drops the rest);
    /// `None`: every slot the margin below reaches (the explicit integrator
    /// locates onsets from them).
    pub(crate) fn elements(&self, b: &Body, out: &mut Vec<Placed>, within: Option<f64>) {
        let mut add = |t: Touch| {
            out.push(Placed {
                element: Element::Touch {
                    touch: t,
                    law: self.law,
                },
                joint: Joint::None,
            })
        };
        let (a, u) = (self.axis, b.axis.normalize());
        let (tip_r, _) = self.split(&b.p);
        let lean = if tip_r.norm() > 1e-12 {
            tip_r
        } else {
            // centred: lean to where the rim tilts down and out
            let d = u - a * u.dot(&a);
            if d.norm() > 1e-12 { -d } else { self.e1 }
        };
        // the rim, angle 0 on the side the peg leans to (built only where a
        // slot searches it: most steps need none)
        let rim = std::cell::LazyCell::new(|| Rim::towards(b.p, u, self.peg_radius, &lean));
        let r = self.peg_radius;
        let r_c = self.radius + self.chamfer;
        // what the peg can reach: its rim's height range and radial extent,
        // with a margin no step moves the tool by, 0.1 mm and 10 ms of its
        // motion (a slot out of reach reports nothing)
        let margin = 1e-4 + 0.01 * (b.v.norm() + b.w.norm() * (self.peg_radius + self.peg_length));
        let (_, tip_z) = self.split(&b.p);
        let tilt = u.cross(&a).norm();
        let (z_lo, z_hi) = (tip_z - r * tilt, tip_z + r * tilt);
        let reach = tip_r.norm() + r + margin;
        // the rim's radial extent bounds the depth of slots 0–4 (rim points):
        // with `within`, by twice that (a conservative cut)
        let rim_reach = tip_r.norm() + r + within.map_or(margin, |d| 2.0 * d);
        // slot 4: the rim on the bore wall (its point farthest out, when that
        // is below the chamfer). Its depth ρ − R is at most |tip_r| + r − R (a
        // rim point's radial part is tip_r plus at most r), so with `within`
        // a rim that bound keeps more than `within` from the wall is not
        // searched: the step would drop its touch (depth ≤ −within). That is
        // 6,017 of the 10,156 wall searches of the peg insertion's run
        let slack = ROUNDING * (1.0 + b.p.norm() + self.origin.norm());
        let wall_apart = within.is_some_and(|d| tip_r.norm() + r - self.radius < -d - slack);
        if z_lo <= -self.chamfer + margin && rim_reach >= self.radius && !wall_apart {
            let x = self.rim_extreme(&rim, 1.0, 0.0);
            let (q, z) = self.split(&x);
            let rho = q.norm();
            let depth = if z < -self.chamfer && z > -self.depth {
                rho - self.radius
            } else {
                -1.0
            };
            let out_dir = if rho > 1e-12 { q / rho } else { self.e1 };
            add(self.touch(4, x, -out_dir, depth));
        }
        // slot 0: the rim on the chamfer: its point deepest into the cone.
        // Below the chamfer's end the part is the intersection of the cone's
        // and the wall's half-spaces (a convex edge): a point there is the
        // cone's where the cone is the nearer face (else slot 4's, the wall's)
        if self.chamfer > 0.0
            && rim_reach >= self.radius
            && z_lo <= margin
            && z_hi >= -self.chamfer - margin
        {
            let depth_at = |x: &Vector3<f64>| {
                let (q, z) = self.split(x);
                let rho = q.norm();
                let d_cone = (rho - r_c - z) * FRAC_1_SQRT_2;
                let in_band = rho >= self.radius && rho <= r_c && z >= -self.chamfer;
                let below = z < -self.chamfer
                    && z > -self.depth
                    && rho > self.radius
                    && d_cone <= rho - self.radius;
                if in_band || below { d_cone } else { -1.0 }
            };
            // a tilted rim has a local maximum of ρ − z on each side; the
            // global one can lie inside the bore (no chamfer there) while the
            // other cuts the cone; and where the rim passes the chamfer's end
            // outside the bore it cuts the part's edge even where ρ − z has
            // no maximum in the chamfer's band. The deepest of these pushes
            let f = self.rim_objective(&rim, 1.0, 1.0);
            let local = |start| {
                let (c, s, _, converged) = local_max(&f, start);
                (rim.at(c, s), converged)
            };
            let (lean, lean_converged) = local((1.0, 0.0));
            // the global search starts where `lean` did and stops there when
            // that converged: only otherwise is it a third candidate
            let global = (!lean_converged).then(|| {
                let (c, s) = maximize(&f);
                rim.at(c, s)
            });
            let best = [Some(lean), Some(local((-1.0, 0.0)).0), global]
                .into_iter()
                .flatten()
                .chain(
                    rim.crossings(&self.origin, &a, -self.chamfer)
                        .into_iter()
                        .flatten(),
                )
                .map(|x| (x, depth_at(&x)))
                .reduce(|best, c| if best.1 >= c.1 { best } else { c })
                .expect("two candidates at least");
            let (x, depth) = best;
            let (q, _) = self.split(&x);
            let rho = q.norm();
            let out_dir = if rho > 1e-12 { q / rho } else { self.e1 };
            let normal = (a - out_dir) * FRAC_1_SQRT_2;
            add(self.touch(0, x, normal, depth));
        }
        // the rim's lowest point, and the tripod about it
        let top = reach >= r_c && z_lo <= margin;
        let top_rim = rim_reach >= r_c && z_lo <= margin;
        let bottom = z_lo <= -self.depth + margin;
        if top_rim || bottom {
            let low = {
                let d = -(a - u * a.dot(&u));
                Rim::towards(
                    b.p,
                    u,
                    self.peg_radius,
                    if d.norm() > 1e-9 { &d } else { &lean },
                )
            };
            for k in 0..3u8 {
                let (sk, ck) = (f64::from(k) * TAU / 3.0).sin_cos();
                let x = low.at(ck, sk);
                let (q, z) = self.split(&x);
                let rho = q.norm();
                if top_rim {
                    add(self.touch(1 + k, x, a, if rho >= r_c { -z } else { -1.0 }));
                }
                if bottom {
                    let depth = if rho <= self.radius {
                        -self.depth - z
                    } else {
                        -1.0
                    };
                    add(self.touch(5 + k, x, a, depth));
                }
            }
        }
        // slots 8, 9: the edges on the peg (reached once the peg is below
        // them). An edge that `edge_apart` keeps more than `within` (plus the
        // bound's round-off) from the peg's side, between its ends, faces
        // the side only, at a depth r − dist < −within: the step would drop
        // its touch
        let needed = |rho_e: f64, z_e: f64| {
            within.is_none_or(|d| !self.edge_apart(rho_e, z_e, b, d + slack))
        };
        if z_lo <= -self.chamfer + margin
            && needed(self.radius, -self.chamfer)
            && let Some(t) = self.edge(8, self.radius, -self.chamfer, b)
        {
            add(t);
        }
        if self.chamfer > 0.0
            && top
            && needed(r_c, 0.0)
            && let Some(t) = self.edge(9, r_c, 0.0, b)
        {
            add(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::spec::{Contact, EnvSpec, Spanned, Uncertain};
    use crate::sim::mechanism::contact::{self, Anchor};
    use crate::source::Span;
    use nalgebra::UnitQuaternion;

    const R: f64 = 5.05e-3;
    const C: f64 = 1e-3;
    const RP: f64 = 5e-3;

    fn hole(mu: f64) -> Hole {
        let spec = HoleSpec {
            position: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            diameter: 2.0 * R,
            chamfer: C,
            depth: 25e-3,
        };
        let k = Uncertain {
            value: 1e7,
            estimate: 1e7,
            ratio_bounds: [1.0, 1.0],
        };
        let e = Environment {
            name: "hole".into(),
            contact: Contact {
                stiffness: Spanned::new(k, Span::default()),
                damping: 0.0,
                friction: mu,
                static_friction: mu,
                max_force: None,
                max_torque: None,
            },
            spec: EnvSpec::Hole(spec.clone()),
            span: Span::default(),
        };
        let tool = Tool {
            name: "peg".into(),
            start: [0.0; 3],
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            diameter: 2.0 * RP,
            length: Some(0.04),
            mass: 0.2,
            inertia: [1e-5; 3],
            center_of_mass: 0.02,
            wrist: None,
            span: Span::default(),
        };
        let law = Law {
            k: 1e7,
            c: 0.0,
            c_t: 0.0,
            mu_k: mu,
            mu_s: mu,
        };
        Hole::new(&e, law, &spec, &tool).unwrap()
    }

    fn at(x: f64, z: f64, tilt: f64) -> Body {
        // tilted about y: the axis leans toward −x for a positive tilt
        let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -tilt);
        Body {
            p: Vector3::new(x, 0.0, z),
            v: Vector3::zeros(),
            w: Vector3::zeros(),
            q,
            axis: q * Vector3::z(),
        }
    }

    fn slot(h: &Hole, b: &Body, slot: u8) -> Option<Touch> {
        let mut out = Vec::new();
        h.elements(b, &mut out, None);
        out.into_iter().find_map(|p| match p.element {
            Element::Touch { touch, .. } if touch.slot == slot => Some(touch),
            _ => None,
        })
    }

    #[test]
    fn one_point_chamfer_contact_pushes_at_45_degrees_with_the_moment_minus_r_fz() {
        // an upright peg 0.5 mm off axis, its rim 10 µm into the chamfer: the
        // frictionless chamfer pushes along (−x + z)/√2, f_x/f_z = −1, and about
        // the tip the moment is M_y = −r·f_z
        let h = hole(0.0);
        let x0 = 0.5e-3;
        let rim = x0 + RP;
        let surface = rim - (R + C); // the chamfer's height under the rim, z = ρ − R_c
        let b = at(x0, surface - 10e-6 * 2f64.sqrt(), 0.0);
        let t = slot(&h, &b, 0).expect("a chamfer contact");
        assert!((t.depth - 10e-6).abs() < 1e-12, "{}", t.depth);
        let law = h.law;
        let p = contact::push(&law, &t, &b.p, &b.q, &Vector3::zeros(), None::<Anchor>);
        let f = p.force;
        assert!((f.x / f.z + 1.0).abs() < 1e-12 && f.y.abs() < 1e-12, "{f}");
        let m = (t.point - b.p).cross(&f);
        assert!((m.y + RP * f.z).abs() < 1e-12 * f.z, "{m} vs {}", -RP * f.z);
    }

    /// The height of the tip at which a peg tilted by θ (tip x0 off axis)
    /// first touches the bore's edge with its side, by rigid geometry sampled
    /// finely: the edge circle's least distance to the peg's axis line reaches r.
    fn edge_onset(x0: f64, tilt: f64) -> f64 {
        let u = Vector3::new(-tilt.sin(), 0.0, tilt.cos());
        let clearance = |z: f64| {
            let p = Vector3::new(x0, 0.0, z);
            (0..200_000)
                .map(|i| {
                    let phi = std::f64::consts::TAU * f64::from(i) / 200_000.0;
                    let e = Vector3::new(R * phi.cos(), R * phi.sin(), -C);
                    let w = (e - p) - u * (e - p).dot(&u);
                    // only where the edge is beside the peg, above its tip
                    if (e - p).dot(&u) > 0.0 {
                        w.norm()
                    } else {
                        f64::INFINITY
                    }
                })
                .fold(f64::INFINITY, f64::min)
                - RP
        };
        // from above (the tip at the edge: no side there yet) downwards
        let (mut hi, mut lo) = (-C - 1e-6, -C - 20e-3);
        for _ in 0..40 {
            let mid = 0.5 * (hi + lo);
            if clearance(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        0.5 * (hi + lo)
    }

    #[test]
    fn the_edge_meets_a_tilted_peg_where_rigid_geometry_puts_it() {
        let h = hole(0.2);
        for deg in [1.0f64, 5.0, 10.0] {
            let tilt = deg.to_radians();
            // the peg leans against the +x wall at its rim, its side nears the −x edge
            let x0 = R - RP * tilt.cos() - 1e-6;
            let exact = edge_onset(x0, tilt);
            let depth = |z: f64| slot(&h, &at(x0, z, tilt), 8).map_or(-1.0, |t| t.depth);
            let (mut hi, mut lo) = (-C - 1e-6, -C - 20e-3);
            for _ in 0..60 {
                let mid = 0.5 * (hi + lo);
                if depth(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let found = 0.5 * (hi + lo);
            assert!(
                (found - exact).abs() < 3e-6,
                "{deg}°: onset at {found} m, rigid geometry {exact} m"
            );
        }
    }

    #[test]
    fn a_rim_point_just_below_the_chamfers_end_outside_the_bore_is_pushed_out() {
        // tilted 1.5° (its −x side high), offset to −x so far that its −x
        // corner is 0.2 mm outside the bore and 30 µm below the chamfer's end
        // while the rim's point farthest out (slot 4's) is still above it: the
        // part's convex edge there must push (before, neither the chamfer nor
        // the wall did, and the peg sat on the edge with its bottom face)
        let h = hole(0.3);
        let tilt = -1.5f64.to_radians(); // the axis leans to +x
        let corner_z = -C - 30e-6;
        let x = -(R + 0.2e-3) + RP * tilt.cos();
        let b = at(x, corner_z - RP * tilt.sin().abs(), tilt);
        let t = slot(&h, &b, 0).expect("the chamfer slot");
        assert!(t.depth > 0.0, "no push: depth {}", t.depth);
        // the nearer of the two half-spaces: the corner's distance out of the
        // bore (0.2 mm) against its distance below the cone
        let (q, z) = h.split(&t.point);
        let rho = q.norm();
        let expected = (rho - R).min((rho - (R + C) - z) * FRAC_1_SQRT_2);
        assert!(
            (t.depth - expected).abs() < 1e-9,
            "{} vs {expected}",
            t.depth
        );
        assert!(t.normal.x > 0.5, "pushes into the bore: {:?}", t.normal);
    }

    /// The deepest penetration of the peg's rim into the part near the
    /// chamfer, by brute force: 20,000 rim points, each one's distance out
    /// of the material (the cone's half-space in the chamfer's band, the
    /// nearer of the cone's and the wall's below its end).
    fn sampled_chamfer_depth(b: &Body) -> f64 {
        let u = b.axis;
        let w1 = perpendicular(&u);
        let w2 = u.cross(&w1);
        (0..20_000)
            .map(|i| {
                let phi = f64::from(i) * TAU / 20_000.0;
                let x = b.p + (w1 * phi.cos() + w2 * phi.sin()) * RP;
                let (rho, z) = (x.x.hypot(x.y), x.z);
                let cone = (rho - (R + C) - z) * FRAC_1_SQRT_2;
                if (-C..=0.0).contains(&z) && (R..=R + C).contains(&rho) {
                    cone
                } else if z < -C && rho > R {
                    cone.min(rho - R)
                } else {
                    -1.0
                }
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn a_tilted_offset_rim_cutting_the_chamfers_end_is_pushed_out() {
        // a state the insertion reached (tilted 1.85°, 0.126 mm to −x, its −x
        // corner 2 µm above the chamfer's end and 73 µm outside the bore):
        // ρ − z has no maximum on the rim inside the chamfer's band, and the
        // part's edge cuts the rim where it passes the chamfer's end
        let h = hole(0.12);
        let axis = Vector3::new(0.032346, 0.000442, 0.999477).normalize();
        let q = UnitQuaternion::rotation_between(&Vector3::z(), &axis).expect("a rotation");
        let b = Body {
            p: Vector3::new(-0.125544e-3, -0.006443e-3, -1.160012e-3),
            v: Vector3::zeros(),
            w: Vector3::zeros(),
            q,
            axis,
        };
        let sampled = sampled_chamfer_depth(&b);
        assert!(sampled > 40e-6, "the rim is in the part: {sampled:e}");
        let t = slot(&h, &b, 0).expect("the chamfer slot");
        assert!(
            t.depth > 0.5 * sampled && t.depth <= sampled + 1e-9,
            "depth {:e} against the sampled {sampled:e}",
            t.depth
        );
    }

    #[test]
    fn the_ellipses_squared_norm_and_its_derivatives_are_the_direct_ones() {
        let (x0, x1, x2) = (
            Vector3::new(1e-3, -2e-3, 0.5e-3),
            Vector3::new(4e-3, 1e-3, -2e-3),
            Vector3::new(-1e-3, 3e-3, 1e-3),
        );
        let q = SquaredNorm::new(&x0, &x1, &x2);
        let direct = |phi: f64| (x0 + x1 * phi.cos() + x2 * phi.sin()).norm_squared();
        for phi in [0.0f64, 0.3, 1.7, -2.9, 4.0] {
            let (v, d1, d2) = q.at(phi.cos(), phi.sin());
            let e = 1e-4;
            let fd1 = (direct(phi + e) - direct(phi - e)) / (2.0 * e);
            let fd2 = (direct(phi + e) - 2.0 * direct(phi) + direct(phi - e)) / (e * e);
            let scale = direct(phi).max(1e-12);
            assert!(
                (v - direct(phi)).abs() < 1e-15 * scale.max(1.0),
                "{phi}: {v}"
            );
            assert!((d1 - fd1).abs() < 1e-7 * scale, "{phi}: {d1} vs {fd1}");
            assert!((d2 - fd2).abs() < 1e-5 * scale, "{phi}: {d2} vs {fd2}");
        }
    }

    #[test]
    fn an_edge_said_to_be_apart_is_farther_than_said() {
        // pegs across the bore, tilted either way, from above the edge to
        // deep in: wherever the cheap bound says the bore's edge (slot 8) or
        // the chamfer's outer edge (slot 9) is more than d away, the exact
        // contact is; and the bound does say so for some of them
        let h = hole(0.2);
        let (mut apart, mut cases) = (0, 0);
        for x in [-0.06e-3, -0.03e-3, 0.0, 0.02e-3, 0.045e-3, 0.8e-3] {
            for tilt in [-0.02, -0.004, 0.0, 0.003, 0.01] {
                for z in [1.5e-3, -0.5e-3, -1.2e-3, -5e-3, -15e-3] {
                    let b = at(x, z, tilt);
                    for (slot, rho_e, z_e) in [(8, R, -C), (9, R + C, 0.0)] {
                        for d in [1e-7, 3e-6, 3e-5] {
                            cases += 1;
                            if !h.edge_apart(rho_e, z_e, &b, d) {
                                continue;
                            }
                            apart += 1;
                            let t = h.edge(slot, rho_e, z_e, &b).expect("an edge");
                            assert!(
                                t.depth < -d,
                                "slot {slot} at x {x} z {z} tilt {tilt}: depth {:e} within {d:e}",
                                t.depth
                            );
                        }
                    }
                }
            }
        }
        assert!(
            apart > cases / 10 && apart < cases,
            "{apart} of {cases} apart"
        );
    }

    /// The step asks for the touches deeper than −`within` only and drops the
    /// rest (`Mechanism::substep`); the cuts that leave slots out for it
    /// (the wall's and the edges' bounds) must never leave out one it keeps.
    /// Over poses around the chamfer, in the bore and at its bottom, tilted
    /// and moving: the touches deeper than −within are the same, bit for
    /// bit, with `within` as without.
    #[test]
    fn the_touches_left_out_for_a_step_are_ones_it_would_drop() {
        let h = hole(0.2);
        // a fixed sequence of poses: uniform in [0, 1)
        let mut rng = {
            use rand::SeedableRng;
            rand_chacha::ChaCha8Rng::seed_from_u64(18)
        };
        let mut uniform = move || rand::Rng::random::<f64>(&mut rng);
        let deep = |out: &[Placed], d: f64| -> Vec<Touch> {
            out.iter()
                .filter_map(|p| match p.element {
                    Element::Touch { touch, .. } if touch.depth > -d => Some(touch),
                    _ => None,
                })
                .collect()
        };
        let (mut compared, mut left_out) = (0, 0);
        for _ in 0..20_000 {
            // the tip from the axis to 0.3 mm past the bore's clearance
            let (radial, azimuth) = (uniform() * (R - RP + 0.3e-3), uniform() * TAU);
            let z = -26e-3 + uniform() * 28e-3;
            let (tilt, lean) = ((uniform() - 0.5) * 0.06, uniform() * TAU);
            let axis = Vector3::new(lean.cos(), lean.sin(), 0.0);
            let q = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), tilt);
            let b = Body {
                p: Vector3::new(radial * azimuth.cos(), radial * azimuth.sin(), z),
                v: Vector3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5) * 0.02,
                w: Vector3::new(uniform() - 0.5, uniform() - 0.5, 0.0) * 0.5,
                q,
                axis: q * Vector3::z(),
            };
            for d in [1e-7, 2e-6, 2e-5] {
                let (mut all, mut cut) = (Vec::new(), Vec::new());
                h.elements(&b, &mut all, None);
                h.elements(&b, &mut cut, Some(d));
                let (all_deep, cut_deep) = (deep(&all, d), deep(&cut, d));
                let bits = |t: &[Touch]| -> Vec<(u8, [u64; 7])> {
                    t.iter()
                        .map(|t| {
                            let (x, n) = (t.point, t.normal);
                            (
                                t.slot,
                                [x.x, x.y, x.z, n.x, n.y, n.z, t.depth].map(f64::to_bits),
                            )
                        })
                        .collect()
                };
                assert_eq!(
                    bits(&all_deep),
                    bits(&cut_deep),
                    "tip {:?} axis {:?} within {d:e}",
                    b.p,
                    b.axis
                );
                compared += all_deep.len();
                left_out += all.len() - cut.len();
            }
        }
        // the cuts do fire, and the comparison is not of empty lists
        assert!(
            compared > 10_000 && left_out > 5_000,
            "{compared} compared, {left_out} left out"
        );
    }
}
