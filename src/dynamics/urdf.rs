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

/// Why a description does not give a chain.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfError(pub String);

impl std::fmt::Display for UrdfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UrdfError {}

fn err(s: impl Into<String>) -> UrdfError {
    UrdfError(s.into())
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

/// Parse a URDF document.
fn parse(text: &str) -> Result<urdf_rs::Robot, UrdfError> {
    urdf_rs::read_from_string(text).map_err(|e| err(format!("not a URDF robot: {e}")))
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
        let axis = Vector3::from(j.axis.xyz.0);
        let norm = axis.norm();
        if !(norm.is_finite() && norm > 1e-9) {
            return Err(err(format!("joint `{}` has no axis", j.name)));
        }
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
        if !continuous
            && (limits.lower > limits.upper || limits.lower.is_nan() || limits.upper.is_nan())
        {
            return Err(err(format!(
                "joint `{}` has its lower limit {} above its upper limit {}",
                j.name, limits.lower, limits.upper
            )));
        }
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
        if !(m.m.is_finite() && m.m >= 0.0) {
            return Err(err(format!(
                "the links of joint `{}` have a negative mass",
                b.joint
            )));
        }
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
