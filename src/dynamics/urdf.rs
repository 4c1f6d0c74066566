//! A serial chain from a URDF robot description (read by `urdf-rs`, whose
//! types stay in this module): the joints from a base link down to a tip
//! link, revolute, continuous and prismatic joints as bodies, fixed joints
//! folded into the transforms, and the links fixed to a moving body merged
//! into its inertia. URDF's conventions: a joint's `<origin>` places its
//! frame in the parent link's, rpy as R = Rz(yaw)·Ry(pitch)·Rx(roll); the
//! child link's frame is the joint's; a link's `<inertial>` gives its centre
//! of mass and the inertia tensor's frame in the link's frame.

use super::{Body, Chain, JointKind, JointLimits};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::collections::HashMap;

/// Why a description does not give a chain: what is wrong, and where in
/// the description (line and column, from 1) when that is known.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfError {
    pub message: String,
    pub at: Option<(u32, u32)>,
}

impl std::fmt::Display for UrdfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for UrdfError {}

fn err(s: impl Into<String>) -> UrdfError {
    UrdfError {
        message: s.into(),
        at: None,
    }
}

/// How deep a description's elements may nest. URDF's deepest element is
/// four levels down (`robot/link/inertial/inertia`; a visual's mesh five);
/// the parser behind urdf-rs recurses per level, so 100,000 nested elements
/// would overflow the stack.
pub const MAX_DEPTH: usize = 32;

/// The largest mass a link may declare \[kg\], and the largest moment of
/// inertia \[kg·m²\]: past them a number is a typo or an attack (1e300),
/// and the dynamics' products overflow.
pub const MAX_MASS: f64 = 1e6;
pub const MAX_INERTIA: f64 = 1e6;

/// The XML read with positions (roxmltree, which does not recurse), its
/// nesting bounded by [`MAX_DEPTH`]: a malformed or truncated file is an
/// error at its line and column before urdf-rs sees it.
fn xml(text: &str) -> Result<roxmltree::Document<'_>, UrdfError> {
    // a DTD is allowed (some exported URDFs carry a DOCTYPE); roxmltree
    // bounds entity expansion, so a billion-laughs document is an error
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
        let p = e.pos();
        // a file cut short is found at its end, which roxmltree does not name
        let (message, at) = match e {
            roxmltree::Error::UnclosedRootNode | roxmltree::Error::UnexpectedEndOfStream => {
                let line = text.split('\n').count();
                let col = text.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                (
                    "not XML: the file ends before its root element is closed (cut short?)"
                        .to_string(),
                    (line as u32, col as u32),
                )
            }
            _ => (format!("not XML: {e}"), (p.row, p.col)),
        };
        UrdfError {
            message,
            at: Some(at),
        }
    })?;
    // in document order a parent comes before its children: each node's
    // depth from its parent's, with no recursion
    let mut depth = vec![0usize; doc.descendants().count()];
    for n in doc.descendants() {
        let d = n.parent().map_or(0, |p| depth[p.id().get_usize()] + 1);
        depth[n.id().get_usize()] = d;
        if n.is_element() && d > MAX_DEPTH {
            return Err(UrdfError {
                message: format!(
                    "elements nest more than {MAX_DEPTH} levels deep (a URDF nests 5)"
                ),
                at: Some(pos(&doc, n)),
            });
        }
    }
    Ok(doc)
}

fn pos(doc: &roxmltree::Document<'_>, n: roxmltree::Node<'_, '_>) -> (u32, u32) {
    let p = doc.text_pos_at(n.range().start);
    (p.row, p.col)
}

/// Where the element `<tag name="name">` (a link or a joint) starts.
fn locate(doc: &roxmltree::Document<'_>, tag: &str, name: &str) -> Option<(u32, u32)> {
    doc.root_element()
        .children()
        .find(|n| n.has_tag_name(tag) && n.attribute("name") == Some(name))
        .map(|n| pos(doc, n))
}

/// A rigid transform: rotation and translation.
#[derive(Clone, Copy, Debug)]
struct Pose {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}

impl Pose {
    fn identity() -> Pose {
        Pose {
            r: Matrix3::identity(),
            p: Vector3::zeros(),
        }
    }

    fn of(o: &urdf_rs::Pose) -> Pose {
        let [roll, pitch, yaw] = o.rpy.0;
        Pose {
            r: *Rotation3::from_euler_angles(roll, pitch, yaw).matrix(),
            p: Vector3::from(o.xyz.0),
        }
    }

    /// self · o.
    fn then(&self, o: &Pose) -> Pose {
        Pose {
            r: self.r * o.r,
            p: self.p + self.r * o.p,
        }
    }
}

/// A link's mass, centre of mass and inertia about it, in a given frame.
#[derive(Clone, Copy, Debug)]
struct Mass {
    m: f64,
    c: Vector3<f64>,
    i: Matrix3<f64>,
}

impl Mass {
    fn of(link: &urdf_rs::Link) -> Mass {
        let l = &link.inertial;
        let o = Pose::of(&l.origin);
        let t = &l.inertia;
        let i = Matrix3::new(
            t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
        );
        Mass {
            m: l.mass.value,
            c: o.p,
            i: o.r * i * o.r.transpose(),
        }
    }

    /// In the frame where `pose` places this one.
    fn moved(&self, pose: &Pose) -> Mass {
        Mass {
            m: self.m,
            c: pose.p + pose.r * self.c,
            i: pose.r * self.i * pose.r.transpose(),
        }
    }

    /// Two bodies as one.
    fn merged(&self, o: &Mass) -> Mass {
        let m = self.m + o.m;
        if m == 0.0 {
            return *self;
        }
        let c = (self.c * self.m + o.c * o.m) / m;
        let shift = |mass: f64, d: Vector3<f64>| {
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass
        };
        Mass {
            m,
            c,
            i: self.i + shift(self.m, self.c - c) + o.i + shift(o.m, o.c - c),
        }
    }
}

/// Parse a URDF document: the XML first ([`xml`]), then urdf-rs, then
/// [`validate`]; every error located where the description allows.
fn parse(text: &str) -> Result<urdf_rs::Robot, UrdfError> {
    let doc = xml(text)?;
    let root = doc.root_element();
    if !root.has_tag_name("robot") {
        return Err(UrdfError {
            message: format!(
                "not a URDF robot: the root element is `<{}>`, not `<robot>`",
                root.tag_name().name()
            ),
            at: Some(pos(&doc, root)),
        });
    }
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError {
        message: format!("not a URDF robot: {e}"),
        at: Some(pos(&doc, doc.root_element())),
    })?;
    validate(&robot).map_err(|(e, tag, name)| UrdfError {
        at: locate(&doc, tag, &name),
        ..e
    })?;
    Ok(robot)
}

/// A description's own consistency, before any chain is taken from it: the
/// joints form one tree over declared links, and every number is physical.
/// An error names the element (`"link"` or `"joint"` and its name) it is
/// about, for [`locate`].
fn validate(robot: &urdf_rs::Robot) -> Result<(), (UrdfError, &'static str, String)> {
    let fail = |tag: &'static str, name: &str, m: String| Err((err(m), tag, name.to_string()));
    let finite3 = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
    let mut declared: HashMap<&str, usize> = HashMap::new();
    for l in &robot.links {
        if declared.insert(l.name.as_str(), 0).is_some() {
            return fail(
                "link",
                &l.name,
                format!("link `{}` is declared twice", l.name),
            );
        }
    }
    let mut parent: HashMap<&str, &str> = HashMap::new();
    for j in &robot.joints {
        for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !declared.contains_key(link.as_str()) {
                return fail(
                    "joint",
                    &j.name,
                    format!(
                        "joint `{}` names {role} link `{link}`, which the robot does not declare",
                        j.name
                    ),
                );
            }
        }
        if let Some(other) = parent.insert(j.child.link.as_str(), j.parent.link.as_str()) {
            return fail(
                "joint",
                &j.name,
                format!(
                    "link `{}` is the child of two joints (its parents `{other}` and `{}`): a URDF is a tree",
                    j.child.link, j.parent.link
                ),
            );
        }
        let o = &j.origin;
        if !(finite3(&o.xyz.0) && finite3(&o.rpy.0)) {
            return fail(
                "joint",
                &j.name,
                format!(
                    "joint `{}` has a non-finite origin (xyz {:?}, rpy {:?})",
                    j.name, o.xyz.0, o.rpy.0
                ),
            );
        }
        let moving = matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic
        );
        let axis = nalgebra::Vector3::from(j.axis.xyz.0);
        if moving && !(axis.norm().is_finite() && axis.norm() > 1e-9) {
            return fail(
                "joint",
                &j.name,
                format!(
                    "joint `{}` has no axis: {:?} is not a direction",
                    j.name, j.axis.xyz.0
                ),
            );
        }
        let l = &j.limit;
        let limited = matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic
        );
        if limited && !(l.lower.is_finite() && l.upper.is_finite() && l.lower <= l.upper) {
            return fail(
                "joint",
                &j.name,
                format!(
                    "joint `{}` has its limits reversed or not finite (lower {}, upper {})",
                    j.name, l.lower, l.upper
                ),
            );
        }
        if !(l.effort.is_finite() && l.effort >= 0.0 && l.velocity.is_finite() && l.velocity >= 0.0)
        {
            return fail(
                "joint",
                &j.name,
                format!(
                    "joint `{}` has a negative or non-finite effort or velocity limit (effort {}, velocity {})",
                    j.name, l.effort, l.velocity
                ),
            );
        }
        if let Some(d) = &j.dynamics
            && !(d.damping.is_finite()
                && d.damping >= 0.0
                && d.friction.is_finite()
                && d.friction >= 0.0)
        {
            return fail(
                "joint",
                &j.name,
                format!(
                    "joint `{}` has a negative or non-finite damping or friction ({}, {})",
                    j.name, d.damping, d.friction
                ),
            );
        }
    }
    if robot.links.is_empty() {
        return fail(
            "robot",
            "",
            format!("the robot `{}` declares no links", robot.name),
        );
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent.contains_key(l))
        .collect();
    if roots.len() != 1 {
        // at the second root (the first is the one a tree would have)
        let (tag, name) = match (roots.get(1), robot.links.first()) {
            (Some(r), _) => ("link", *r),
            (None, Some(l)) => ("link", l.name.as_str()),
            (None, None) => ("robot", ""),
        };
        let m = if roots.is_empty() {
            "every link is some joint's child: the joints form a loop".to_string()
        } else {
            format!(
                "the robot has {} root links (`{}`): a URDF is one tree, every link but one the child of a joint",
                roots.len(),
                roots.join("`, `")
            )
        };
        return fail(tag, name, m);
    }
    // one root and one parent per link: a link that does not reach the root
    // within as many steps as there are links is on a loop
    for l in &robot.links {
        let mut at = l.name.as_str();
        let mut steps = 0;
        while let Some(p) = parent.get(at) {
            at = p;
            steps += 1;
            if steps > robot.links.len() {
                return fail(
                    "link",
                    &l.name,
                    format!("link `{}` is on a loop of joints: a URDF is a tree", l.name),
                );
            }
        }
    }
    for l in &robot.links {
        if let Err(m) = inertial(&l.inertial) {
            return fail("link", &l.name, format!("link `{}` {m}", l.name));
        }
    }
    Ok(())
}

/// A link's `<inertial>` is physical: a finite origin, a mass in
/// [0, [`MAX_MASS`]], and an inertia tensor that is finite, bounded by
/// [`MAX_INERTIA`], positive semi-definite and whose principal moments obey
/// the triangle inequality (I₁ + I₂ ≥ I₃: no rigid body has others), each
/// to a relative 1e-9 (a URDF's rounded digits).
fn inertial(i: &urdf_rs::Inertial) -> Result<(), UrdfError> {
    let o = &i.origin;
    if !o.xyz.0.iter().chain(&o.rpy.0).all(|x| x.is_finite()) {
        return Err(err(format!(
            "has a non-finite inertial origin (xyz {:?}, rpy {:?})",
            o.xyz.0, o.rpy.0
        )));
    }
    let m = i.mass.value;
    if !m.is_finite() {
        return Err(err(format!("has a mass that is not a number: {m}")));
    }
    if m < 0.0 {
        return Err(err(format!("has a negative mass: {m} kg")));
    }
    if m > MAX_MASS {
        return Err(err(format!(
            "has a mass of {m:e} kg, above the {MAX_MASS:e} kg taskframe accepts"
        )));
    }
    let t = &i.inertia;
    let entries = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if let Some(x) = entries.iter().find(|x| !x.is_finite()) {
        return Err(err(format!(
            "has an inertia entry that is not a number: {x}"
        )));
    }
    if let Some(x) = entries.iter().find(|x| x.abs() > MAX_INERTIA) {
        return Err(err(format!(
            "has an inertia entry of {x:e} kg*m^2, beyond the {MAX_INERTIA:e} kg*m^2 taskframe accepts"
        )));
    }
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let mut e: Vec<f64> = tensor.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(f64::total_cmp);
    let tol = 1e-9 * e[2].abs().max(1e-12);
    if e[0] < -tol {
        return Err(err(format!(
            "has an inertia tensor that is not positive semi-definite (principal moments {:.6e}, {:.6e}, {:.6e} kg*m^2)",
            e[0], e[1], e[2]
        )));
    }
    if e[0] + e[1] < e[2] - tol {
        return Err(err(format!(
            "has principal moments {:.6e} + {:.6e} < {:.6e} kg*m^2: no rigid body has them (the triangle inequality)",
            e[0], e[1], e[2]
        )));
    }
    Ok(())
}

/// The chain from link `base` (fixed in the world) to link `tip` of a URDF
/// document.
pub fn chain(text: &str, base: &str, tip: &str) -> Result<Chain, UrdfError> {
    let robot = parse(text)?;
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    for name in [base, tip] {
        if !links.contains_key(name) {
            let mut known: Vec<&str> = links.keys().copied().collect();
            known.sort_unstable();
            return Err(err(format!(
                "the robot `{}` has no link `{name}` (links: {})",
                robot.name,
                known.join(", ")
            )));
        }
    }
    let by_child: HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    // from the tip up to the base
    let mut path = Vec::new();
    let mut at = tip;
    while at != base {
        let Some(j) = by_child.get(at) else {
            return Err(err(format!(
                "link `{tip}` is not below link `{base}` in robot `{}`",
                robot.name
            )));
        };
        if path.len() > robot.joints.len() {
            return Err(err(format!(
                "the joints of robot `{}` form a loop",
                robot.name
            )));
        }
        path.push(*j);
        at = j.parent.link.as_str();
    }
    path.reverse();
    let mut bodies: Vec<Body> = Vec::new();
    let mut masses: Vec<Mass> = Vec::new();
    // the fixed transform since the last moving body's frame (or the base)
    let mut acc = Pose::identity();
    for j in path {
        let origin = acc.then(&Pose::of(&j.origin));
        let child = links[j.child.link.as_str()];
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                Some(JointKind::Revolute)
            }
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            urdf_rs::JointType::Fixed => None,
            ref other => {
                return Err(err(format!(
                    "joint `{}` is {other:?}: a serial chain has revolute, continuous, prismatic and fixed joints",
                    j.name
                )));
            }
        };
        let Some(kind) = kind else {
            // a fixed link: merged into the body it hangs from (nothing when that is the base)
            if let Some(m) = masses.last_mut() {
                *m = m.merged(&Mass::of(child).moved(&origin));
            }
            acc = origin;
            continue;
        };
        // a direction: `validate` refused a zero or non-finite axis
        let axis = Vector3::from(j.axis.xyz.0);
        let norm = axis.norm();
        let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
        let l = &j.limit;
        let unlimited = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
        let limits = JointLimits {
            lower: if continuous {
                f64::NEG_INFINITY
            } else {
                l.lower
            },
            upper: if continuous { f64::INFINITY } else { l.upper },
            velocity: unlimited(l.velocity),
            effort: unlimited(l.effort),
        };
        let (damping, friction) = j
            .dynamics
            .as_ref()
            .map_or((0.0, 0.0), |d| (d.damping, d.friction));
        bodies.push(Body {
            joint: j.name.clone(),
            kind,
            rotation: origin.r,
            translation: origin.p,
            axis: axis / norm,
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
            limits,
            damping,
            friction,
        });
        masses.push(Mass::of(child));
        acc = Pose::identity();
    }
    if bodies.is_empty() {
        return Err(err(format!(
            "no joint moves between link `{base}` and link `{tip}`"
        )));
    }
    for (b, m) in bodies.iter_mut().zip(&masses) {
        b.mass = m.m;
        b.com = m.c;
        b.inertia = m.i;
    }
    Ok(Chain {
        bodies,
        tip_rotation: acc.r,
        tip_translation: acc.p,
    })
}
