//! Dimensions and units: a small runtime dimension checker.
//!
//! Base dimensions are length L (m), mass M (kg), time T (s) and angle A
//! (rad). Angle is its own dimension, so N*m (torque, L²MT⁻²) and N*m/rad
//! (rotational stiffness, L²MT⁻²A⁻¹) differ, and mm/rev * rad/s is a velocity.
//! Hz is T⁻¹ (cycles per second), not rad/s: where a frequency is expected,
//! rad/s is accepted too and divided by 2π (see [`frequency_hz`]).

use serde::Serialize;
use std::fmt;

/// Exponents of L, M, T, A.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
pub struct Dim(pub [i8; 4]);

impl Dim {
    pub const NONE: Dim = Dim([0, 0, 0, 0]);
    pub const LENGTH: Dim = Dim([1, 0, 0, 0]);
    pub const MASS: Dim = Dim([0, 1, 0, 0]);
    pub const TIME: Dim = Dim([0, 0, 1, 0]);
    pub const ANGLE: Dim = Dim([0, 0, 0, 1]);
    pub const FREQUENCY: Dim = Dim([0, 0, -1, 0]);
    pub const VELOCITY: Dim = Dim([1, 0, -1, 0]);
    pub const ACCELERATION: Dim = Dim([1, 0, -2, 0]);
    pub const ANGULAR_VELOCITY: Dim = Dim([0, 0, -1, 1]);
    pub const FORCE: Dim = Dim([1, 1, -2, 0]);
    pub const TORQUE: Dim = Dim([2, 1, -2, 0]);
    pub const STIFFNESS: Dim = Dim([0, 1, -2, 0]);
    pub const DAMPING: Dim = Dim([0, 1, -1, 0]);
    pub const ROT_STIFFNESS: Dim = Dim([2, 1, -2, -1]);
    pub const ROT_DAMPING: Dim = Dim([2, 1, -1, -1]);
    pub const INERTIA: Dim = Dim([2, 1, 0, 0]);
    pub const PITCH: Dim = Dim([1, 0, 0, -1]);

    pub fn times(self, o: Dim) -> Dim {
        Dim(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
    pub fn per(self, o: Dim) -> Dim {
        Dim(std::array::from_fn(|i| self.0[i] - o.0[i]))
    }
    pub fn powi(self, n: i8) -> Dim {
        Dim(self.0.map(|e| e * n))
    }
    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }
    /// The same dimension ignoring angle (used only where the torque/angle
    /// convention makes the angle exponent ambiguous; see `analysis::linear`).
    pub fn without_angle(self) -> Dim {
        Dim([self.0[0], self.0[1], self.0[2], 0])
    }
    /// A human name for common dimensions ("velocity"), else None.
    pub fn name(self) -> Option<&'static str> {
        Some(match self {
            Dim::NONE => "dimensionless",
            Dim::LENGTH => "length",
            Dim::MASS => "mass",
            Dim::TIME => "time",
            Dim::ANGLE => "angle",
            Dim::FREQUENCY => "frequency",
            Dim::VELOCITY => "velocity",
            Dim::ACCELERATION => "acceleration",
            Dim::ANGULAR_VELOCITY => "angular velocity",
            Dim::FORCE => "force",
            Dim::TORQUE => "torque",
            Dim::STIFFNESS => "stiffness",
            Dim::DAMPING => "damping",
            Dim::ROT_STIFFNESS => "rotational stiffness",
            Dim::ROT_DAMPING => "rotational damping",
            Dim::INERTIA => "moment of inertia",
            Dim::PITCH => "length per angle",
            _ => return None,
        })
    }
    /// The unit a practitioner writes this dimension in, when it is not the
    /// SI one: a thread's pitch per turn (`mm/rev`; 1 mm/rev is 1.59e-4 m/rad,
    /// so a bare `0.5` read as m/rad would be 3142 mm/rev), lengths in mm,
    /// speeds in mm/s, angles in deg.
    pub fn written_unit(self) -> String {
        match self {
            Dim::PITCH => "mm/rev".into(),
            Dim::LENGTH => "mm".into(),
            Dim::VELOCITY => "mm/s".into(),
            Dim::ANGLE => "deg".into(),
            Dim::ANGULAR_VELOCITY => "deg/s".into(),
            other => other.si_unit(),
        }
    }

    /// The SI unit text of this dimension, e.g. `N/m`, `m/s`, `kg*m^2`.
    pub fn si_unit(self) -> String {
        let named = match self {
            Dim::NONE => Some("1"),
            Dim::FORCE => Some("N"),
            Dim::TORQUE => Some("N*m"),
            Dim::STIFFNESS => Some("N/m"),
            Dim::DAMPING => Some("N*s/m"),
            Dim::ROT_STIFFNESS => Some("N*m/rad"),
            Dim::ROT_DAMPING => Some("N*m*s/rad"),
            Dim::FREQUENCY => Some("Hz"),
            _ => None,
        };
        if let Some(n) = named {
            return n.to_string();
        }
        let names = ["m", "kg", "s", "rad"];
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (i, &e) in self.0.iter().enumerate() {
            let part = |p: i8| {
                if p == 1 {
                    names[i].to_string()
                } else {
                    format!("{}^{p}", names[i])
                }
            };
            if e > 0 {
                num.push(part(e));
            } else if e < 0 {
                den.push(part(-e));
            }
        }
        let num = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        if den.is_empty() {
            num
        } else {
            format!("{num}/{}", den.join("/"))
        }
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(n) => write!(f, "{n} ({})", self.si_unit()),
            None => write!(f, "{}", self.si_unit()),
        }
    }
}

/// A value in SI units with its dimension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantity {
    pub value: f64,
    pub dim: Dim,
}

impl Quantity {
    pub fn new(value: f64, dim: Dim) -> Quantity {
        Quantity { value, dim }
    }
    pub fn number(value: f64) -> Quantity {
        Quantity {
            value,
            dim: Dim::NONE,
        }
    }
}

/// A unit atom: its SI scale and dimension.
pub fn atom(name: &str) -> Option<(f64, Dim)> {
    use std::f64::consts::PI;
    Some(match name {
        "m" => (1.0, Dim::LENGTH),
        "cm" => (1e-2, Dim::LENGTH),
        "mm" => (1e-3, Dim::LENGTH),
        "um" | "µm" | "μm" => (1e-6, Dim::LENGTH),
        "kg" => (1.0, Dim::MASS),
        "g" => (1e-3, Dim::MASS),
        "s" => (1.0, Dim::TIME),
        "ms" => (1e-3, Dim::TIME),
        "us" | "µs" | "μs" => (1e-6, Dim::TIME),
        "sec" => (1.0, Dim::TIME),
        "min" => (60.0, Dim::TIME),
        "rad" => (1.0, Dim::ANGLE),
        "mrad" => (1e-3, Dim::ANGLE),
        "deg" => (PI / 180.0, Dim::ANGLE),
        "rev" => (2.0 * PI, Dim::ANGLE),
        "rpm" => (2.0 * PI / 60.0, Dim::ANGULAR_VELOCITY),
        "Hz" => (1.0, Dim::FREQUENCY),
        "kHz" => (1e3, Dim::FREQUENCY),
        "N" => (1.0, Dim::FORCE),
        "kN" => (1e3, Dim::FORCE),
        "mN" => (1e-3, Dim::FORCE),
        _ => return None,
    })
}

/// Names accepted by [`atom`], for suggestions.
pub const ATOMS: &[&str] = &[
    "m", "cm", "mm", "um", "µm", "kg", "g", "s", "sec", "ms", "us", "µs", "min", "rad", "mrad",
    "deg", "rev", "rpm", "Hz", "kHz", "N", "kN", "mN",
];

/// Text that is not a unit, or not a number with one.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitError(pub String);

impl fmt::Display for UnitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// `-1.5 mm` → (−1.5, "mm", scale to SI, dimension); `0.3` → dimensionless.
pub fn quantity(text: &str) -> Result<(f64, String, f64, Dim), UnitError> {
    let t = text.trim();
    // the longest prefix that is a number
    let split = (1..=t.len())
        .rev()
        .filter(|&i| t.is_char_boundary(i))
        .find(|&i| t[..i].trim().parse::<f64>().is_ok())
        .ok_or_else(|| UnitError(format!("`{t}` is not a number with an optional unit")))?;
    let number: f64 = t[..split]
        .trim()
        .parse()
        .map_err(|_| UnitError(format!("`{t}`")))?;
    if !number.is_finite() {
        return Err(UnitError(format!("`{t}` is not a finite number")));
    }
    let unit = t[split..].trim();
    if unit.is_empty() {
        return Ok((number, String::new(), 1.0, Dim::NONE));
    }
    let (scale, dim) = parse_unit(unit).map_err(|e| UnitError(format!("`{t}`: {e}")))?;
    Ok((number, unit.to_string(), scale, dim))
}

/// Parse a unit text such as `N*m/rad`, `kg*m^2`, `mm/rev` into scale and dimension.
/// `*` and `/` associate left to right (`N/m*s` is (N/m)*s). Errors name the bad atom.
pub fn parse_unit(text: &str) -> Result<(f64, Dim), UnitError> {
    let mut scale = 1.0;
    let mut dim = Dim::NONE;
    let mut op = '*';
    let mut rest = text.trim();
    loop {
        let end = rest.find(['*', '/']).unwrap_or(rest.len());
        let term = rest[..end].trim();
        let (name, exp) = match term.split_once('^') {
            Some((n, e)) => (
                n.trim(),
                e.trim()
                    .parse::<i8>()
                    .map_err(|_| UnitError(format!("bad exponent in `{term}`")))?,
            ),
            None => (term, 1),
        };
        let (s, d) = atom(name).ok_or_else(|| UnitError(format!("unknown unit `{name}`")))?;
        let (s, d) = (s.powi(exp as i32), d.powi(exp));
        if op == '*' {
            scale *= s;
            dim = dim.times(d);
        } else {
            scale /= s;
            dim = dim.per(d);
        }
        if end == rest.len() {
            return Ok((scale, dim));
        }
        op = rest.as_bytes()[end] as char;
        rest = &rest[end + 1..];
    }
}

/// A frequency in Hz from a quantity of dimension T⁻¹ (Hz) or A·T⁻¹ (rad/s).
pub fn frequency_hz(q: Quantity) -> Option<f64> {
    match q.dim {
        Dim::FREQUENCY => Some(q.value),
        Dim::ANGULAR_VELOCITY => Some(q.value / (2.0 * std::f64::consts::PI)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn compound_units_reduce_to_si() {
        let (s, d) = parse_unit("N*m/rad").unwrap();
        assert_eq!((s, d), (1.0, Dim::ROT_STIFFNESS));
        let (s, d) = parse_unit("kg*m^2").unwrap();
        assert_eq!((s, d), (1.0, Dim::INERTIA));
        let (s, d) = parse_unit("mm/rev").unwrap();
        assert_relative_eq!(s, 1e-3 / (2.0 * std::f64::consts::PI));
        assert_eq!(d, Dim::PITCH);
        // mm/rev * rad/s is a velocity
        assert_eq!(d.times(Dim::ANGULAR_VELOCITY), Dim::VELOCITY);
        assert_eq!(parse_unit("N*s/m").unwrap().1, Dim::DAMPING);
        assert_eq!(parse_unit("deg/s").unwrap().1, Dim::ANGULAR_VELOCITY);
        assert!(parse_unit("N*furlong").unwrap_err().0.contains("furlong"));
        assert_ne!(Dim::TORQUE, Dim::ROT_STIFFNESS);
    }

    #[test]
    fn display_names_and_si() {
        assert_eq!(Dim::VELOCITY.to_string(), "velocity (m/s)");
        assert_eq!(
            Dim::ROT_STIFFNESS.to_string(),
            "rotational stiffness (N*m/rad)"
        );
        assert_eq!(Dim([1, 0, -3, 0]).to_string(), "m/s^3");
    }
}

#[cfg(test)]
mod practitioner_units {
    use super::*;

    /// The units people write (issue 13): micrometres with either mu, rpm,
    /// sec, and products written with a dot (normalized to `*` by the parser).
    #[test]
    fn micro_rpm_and_sec_are_units() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        for u in ["um", "µm", "μm"] {
            let (s, d) = parse_unit(u).unwrap();
            assert!(close(s, 1e-6) && d == Dim::LENGTH, "{u}");
        }
        let (s, d) = parse_unit("rpm").unwrap();
        assert!(close(s, 2.0 * std::f64::consts::PI / 60.0) && d == Dim::ANGULAR_VELOCITY);
        assert_eq!(parse_unit("rpm").unwrap(), parse_unit("rev/min").unwrap());
        let (s, d) = parse_unit("mm/sec").unwrap();
        assert!(close(s, 1e-3) && d == Dim::VELOCITY);
        assert_eq!(parse_unit("µs").unwrap(), parse_unit("us").unwrap());
    }
}
