//! `natural from ENV`: the natural constraints a declared contact implies
//! (section 7.1, Fig. 7-2), in the phase's compliance frame.
//!
//! Each environment kind has the contact patterns of the chapter's figures,
//! written in the directions of its geometry and mapped onto the frame axis
//! along each direction (the frame must have one: an axis along the normal,
//! the hole's or screw's axis, the handle's radial and the joint's axis):
//!
//! | contact | motion rows (natural) | force rows (natural) |
//! |---|---|---|
//! | face (wall, plane, surface; `hole.face`, `screw.face`) | v·n = 0 | the two tangential forces 0 (Coulomb `μ·|f_n|` when the part declares friction), all torques 0 |
//! | bore (hole, Fig. 7-2a) | the two lateral velocities and rates 0 | f·a = 0, τ·a = 0 |
//! | thread (screw, Fig. 7-2c) | as the bore, and v·a = p ω·a | τ·a = −p f·a (the reciprocal of the thread) |
//! | grip on a revolute handle (crank, hinge; Fig. 7-2b) | v·r = 0, v·a = 0, ω·r = 0, ω·t = 0 | f·t = 0, τ·a = 0 |
//! | grip on a prismatic handle (slider) | the two velocities across the axis 0 | f·a = 0, all torques 0 |
//!
//! (n the face's normal, a the axis, r the handle's radial, t = a × r, p the
//! screw's lead.) [`contacts`] and [`rows`] are also what hand-written natural constraints
//! are checked against (TF0805).

use super::{PhaseRows, push, unit_row};
use crate::model::axis::{VarKind, var_name};
use crate::model::spec::{EnvSpec, Environment};
use crate::model::task::{Frame, Origin, Setpoint};
use crate::source::Span;
use nalgebra::Vector3;

/// One natural constraint a contact implies, in frame coordinates.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Row {
    pub(crate) kind: VarKind,
    pub(crate) coef: [f64; 6],
    pub(crate) setpoint: Setpoint,
    pub(crate) text: String,
}

/// Which of an environment's contacts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Contact {
    Face,
    Bore,
    Thread,
    RevoluteGrip,
    PrismaticGrip,
}

impl Contact {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Contact::Face => "face",
            Contact::Bore => "bore",
            Contact::Thread => "thread",
            Contact::RevoluteGrip | Contact::PrismaticGrip => "grip",
        }
    }
}

/// A direction the frame must have an axis along, by name, for a message.
pub(crate) struct Missing {
    pub(crate) feature: String,
}

/// The frame axis along `d` (world) and its sign, if one is.
fn along(frame: &Frame, d: Vector3<f64>) -> Option<(usize, f64)> {
    let d = d.try_normalize(1e-12)?;
    (0..3).find_map(|k| {
        // `rotation` is stored by columns: rotation[k] is axis k in world
        let axis = v3(frame.rotation[k]);
        let dot = axis.dot(&d);
        (dot.abs() > 1.0 - 1e-6).then_some((k, dot.signum()))
    })
}

fn zero(kind: VarKind, index: usize) -> Row {
    Row {
        kind,
        coef: unit_row(index),
        setpoint: Setpoint::Constant { value: 0.0 },
        text: format!("{} = 0", name(kind, index)),
    }
}

fn name(kind: VarKind, index: usize) -> &'static str {
    var_name(kind, index)
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// The contacts an environment offers, the first its default for
/// `natural from ENV`.
pub(crate) fn contacts(env: &Environment) -> &'static [Contact] {
    match env.spec {
        EnvSpec::Wall(_) | EnvSpec::Plane(_) | EnvSpec::Surface(_) => &[Contact::Face],
        EnvSpec::Hole(_) => &[Contact::Bore, Contact::Face],
        EnvSpec::Screw(_) => &[Contact::Thread, Contact::Face],
        EnvSpec::Crank(_) | EnvSpec::Hinge(_) => &[Contact::RevoluteGrip],
        EnvSpec::Slider(_) => &[Contact::PrismaticGrip],
    }
}

/// The natural rows of `contact` of `env` in `frame` (at the start: a frame
/// that turns with the part keeps its axes on the part's directions).
pub(crate) fn rows(
    env: &Environment,
    contact: Contact,
    frame: &Frame,
) -> Result<Vec<Row>, Missing> {
    let n = &env.name;
    let missing = |f: &str| Missing {
        feature: format!("{n}.{f}"),
    };
    let mut out = Vec::new();
    match contact {
        Contact::Face => {
            let (normal, feature) = match &env.spec {
                EnvSpec::Wall(h) | EnvSpec::Plane(h) => (v3(h.normal), "normal"),
                EnvSpec::Hole(h) => (v3(h.axis), "axis"),
                EnvSpec::Screw(s) => (v3(s.axis), "axis"),
                EnvSpec::Surface(sf) => match sf.at(sf.start) {
                    Some(g) => (g.normal, "normal"),
                    None => return Err(missing("normal")),
                },
                _ => return Err(missing("normal")),
            };
            let (k, _) = along(frame, normal).ok_or_else(|| missing(feature))?;
            out.push(zero(VarKind::Velocity, k));
            let mu = env.contact.friction;
            for i in (0..3).filter(|&i| i != k) {
                out.push(if mu > 0.0 {
                    Row {
                        kind: VarKind::Wrench,
                        coef: unit_row(i),
                        setpoint: Setpoint::Friction { mu, normal_axis: k },
                        text: format!(
                            "friction {} = {} * |{}|",
                            name(VarKind::Wrench, i),
                            crate::model::text::fmt_num(mu),
                            name(VarKind::Wrench, k)
                        ),
                    }
                } else {
                    zero(VarKind::Wrench, i)
                });
            }
            out.extend((3..6).map(|i| zero(VarKind::Wrench, i)));
        }
        Contact::Bore | Contact::Thread => {
            let axis = match &env.spec {
                EnvSpec::Hole(h) => v3(h.axis),
                EnvSpec::Screw(s) => v3(s.axis),
                _ => return Err(missing("axis")),
            };
            let (k, _) = along(frame, axis).ok_or_else(|| missing("axis"))?;
            for i in (0..3).filter(|&i| i != k) {
                out.push(zero(VarKind::Velocity, i));
            }
            for i in (0..3).filter(|&i| i != k) {
                out.push(zero(VarKind::Velocity, 3 + i));
            }
            if contact == Contact::Bore {
                out.push(zero(VarKind::Wrench, k));
                out.push(zero(VarKind::Wrench, 3 + k));
            } else {
                let EnvSpec::Screw(s) = &env.spec else {
                    return Err(missing("pitch"));
                };
                // v·a = p ω·a and τ·a = −p f·a are unchanged when the frame's
                // axis is −a (both sides change sign)
                let p = s.pitch;
                let pitch = crate::model::text::fmt_num(p * 1e3 * std::f64::consts::TAU);
                let mut m = [0.0; 6];
                m[k] = 1.0;
                m[3 + k] = -p;
                out.push(Row {
                    kind: VarKind::Velocity,
                    coef: m,
                    setpoint: Setpoint::Constant { value: 0.0 },
                    text: format!(
                        "{} = {pitch} mm/rev * {}",
                        name(VarKind::Velocity, k),
                        name(VarKind::Velocity, 3 + k)
                    ),
                });
                let mut w = [0.0; 6];
                w[3 + k] = 1.0;
                w[k] = p;
                out.push(Row {
                    kind: VarKind::Wrench,
                    coef: w,
                    setpoint: Setpoint::Constant { value: 0.0 },
                    text: format!(
                        "{} = -{pitch} mm/rev * {}",
                        name(VarKind::Wrench, 3 + k),
                        name(VarKind::Wrench, k)
                    ),
                });
            }
        }
        Contact::RevoluteGrip => {
            let (axis, (radial, _, tangent)) = match &env.spec {
                EnvSpec::Crank(c) => (v3(c.axis), c.handle_at(c.angle)),
                EnvSpec::Hinge(h) => (v3(h.axis), h.handle_at(h.angle)),
                _ => return Err(missing("axis")),
            };
            let (ka, _) = along(frame, axis).ok_or_else(|| missing("axis"))?;
            let (kr, _) = along(frame, radial).ok_or_else(|| missing("radial"))?;
            let (kt, _) = along(frame, tangent).ok_or_else(|| missing("tangent"))?;
            out.push(zero(VarKind::Velocity, kr));
            out.push(zero(VarKind::Velocity, ka));
            out.push(zero(VarKind::Velocity, 3 + kr));
            out.push(zero(VarKind::Velocity, 3 + kt));
            out.push(zero(VarKind::Wrench, kt));
            out.push(zero(VarKind::Wrench, 3 + ka));
        }
        Contact::PrismaticGrip => {
            let EnvSpec::Slider(s) = &env.spec else {
                return Err(missing("axis"));
            };
            let (k, _) = along(frame, v3(s.axis)).ok_or_else(|| missing("axis"))?;
            for i in (0..3).filter(|&i| i != k) {
                out.push(zero(VarKind::Velocity, i));
            }
            out.push(zero(VarKind::Wrench, k));
            out.extend((3..6).map(|i| zero(VarKind::Wrench, i)));
        }
    }
    Ok(out)
}

/// Push generated rows into a phase's rows, as natural constraints written
/// at `span` (the `natural from ...` statement).
pub(super) fn push_rows(rows: Vec<Row>, span: Span, out: &mut PhaseRows) {
    for r in rows {
        push(
            out,
            r.kind,
            Origin::Natural,
            r.coef,
            r.setpoint,
            r.text,
            span,
        );
    }
}

/// The rows as a block the user could write: `natural { vx = 0; ... }`.
pub(crate) fn block_text(rows: &[Row]) -> String {
    let items: Vec<&str> = rows.iter().map(|r| r.text.as_str()).collect();
    format!("natural {{ {} }}", items.join("; "))
}

/// Whether two sets of natural rows constrain the same axes the same way:
/// each row of one is, up to scale, a row of the other of the same kind
/// (motion or force). A friction row stands for its force axis, and a
/// coupled row for the axes it couples, whatever its coefficient (a pitch
/// that differs is TF0802's to report).
pub(crate) fn same_axes(a: &[(VarKind, [f64; 6])], b: &[(VarKind, [f64; 6])]) -> bool {
    let support = |c: &[f64; 6]| -> u8 {
        (0..6)
            .filter(|&i| c[i].abs() > 1e-12)
            .fold(0u8, |m, i| m | (1 << i))
    };
    let key = |rows: &[(VarKind, [f64; 6])]| {
        let mut k: Vec<(bool, u8)> = rows
            .iter()
            .map(|(kind, c)| (*kind != VarKind::Wrench, support(c)))
            .collect();
        k.sort();
        k
    };
    key(a) == key(b)
}
