//! The axis vocabulary every phase shares: the six axes of a compliance
//! frame in their fixed order (x, y, z, rx, ry, rz), the axis variables of
//! each kind (positions, velocities, forces and torques) and their
//! dimensions, and the vector shorthands (`v`, `w`, `f`, `tau`, `p`).

use super::units::Dim;

/// What kind of axis variable: motion at position or velocity level, or wrench.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VarKind {
    Position,
    Velocity,
    Wrench,
}

pub const AXES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
pub const POSITION_VARS: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
pub const VELOCITY_VARS: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];
pub const WRENCH_VARS: [&str; 6] = ["fx", "fy", "fz", "tx", "ty", "tz"];

/// An axis variable by name: its kind, axis index (x, y, z, rx, ry, rz) and dimension.
pub fn axis_var(name: &str) -> Option<(VarKind, usize, Dim)> {
    let find = |set: [&str; 6]| set.iter().position(|v| *v == name);
    if let Some(i) = find(POSITION_VARS) {
        return Some((
            VarKind::Position,
            i,
            if i < 3 { Dim::LENGTH } else { Dim::ANGLE },
        ));
    }
    if let Some(i) = find(VELOCITY_VARS) {
        return Some((
            VarKind::Velocity,
            i,
            if i < 3 {
                Dim::VELOCITY
            } else {
                Dim::ANGULAR_VELOCITY
            },
        ));
    }
    if let Some(i) = find(WRENCH_VARS) {
        return Some((
            VarKind::Wrench,
            i,
            if i < 3 { Dim::FORCE } else { Dim::TORQUE },
        ));
    }
    None
}

/// The variable name of a kind and axis.
pub fn var_name(kind: VarKind, axis: usize) -> &'static str {
    match kind {
        VarKind::Position => POSITION_VARS[axis],
        VarKind::Velocity => VELOCITY_VARS[axis],
        VarKind::Wrench => WRENCH_VARS[axis],
    }
}

/// Vector shorthands: `v`, `w` (velocity), `f`, `tau` (wrench), `p` (position)
/// → kind and first axis.
pub fn vector_var(name: &str) -> Option<(VarKind, usize)> {
    Some(match name {
        "p" => (VarKind::Position, 0),
        "v" => (VarKind::Velocity, 0),
        "w" => (VarKind::Velocity, 3),
        "f" => (VarKind::Wrench, 0),
        "tau" => (VarKind::Wrench, 3),
        _ => return None,
    })
}
