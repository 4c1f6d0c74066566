//! The search space: the task's declared uncertainty (each `within` bound,
//! as the range of true values it allows, (7-36)) and the ranges added with
//! `--vary PATH=LOW..HIGH`, each an override path with its range in the
//! unit its values are written in.

use crate::model::artifact::CompiledTask;
use crate::model::spec::{PlantSpec, Uncertain};
use crate::model::units::{self, Dim};
use crate::source::Span;
use serde::Serialize;

/// Where a dimension comes from.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Origin {
    /// A `within` bound of the task: the true values it allows.
    Declared {
        #[serde(skip)]
        span: Span,
    },
    /// `--vary`.
    Vary,
}

/// One searched parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dimension {
    /// The override path (`environment.wall.stiffness`, `tool.peg.orientation[1]`).
    pub path: String,
    /// The unit values are written in (`N/m`, `deg`; empty: a pure number),
    /// and one of it in SI.
    pub unit: String,
    #[serde(skip)]
    pub scale: f64,
    /// The range, in `unit`, rounded inwards to six significant digits.
    pub low: f64,
    pub high: f64,
    /// The value the task has, in `unit` (`None`: the file does not write
    /// a number there): what a counterexample is shrunk towards.
    pub nominal: Option<f64>,
    /// Searched on a log scale (a multiplicative bound, or a positive range
    /// over more than a decade), else linearly.
    pub log: bool,
    pub origin: Origin,
}

/// Round to six significant digits (what a batch writes), towards `dir`
/// (−1 down, +1 up, 0 nearest).
fn round6(x: f64, dir: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32 - 5;
    let q = 10f64.powi(e);
    let r = match dir {
        // a hair of slack: 1e-5 is not a binary fraction, and a bound that is
        // a six-digit number already stays itself
        d if d < 0 => (x / q + 1e-9).floor(),
        d if d > 0 => (x / q - 1e-9).ceil(),
        _ => (x / q).round(),
    } * q;
    // through text: the shortest form of the rounded number
    format!("{r:.5e}").parse().unwrap_or(r)
}

impl Dimension {
    fn new(
        path: String,
        unit: String,
        scale: f64,
        range: [f64; 2],
        nominal: Option<f64>,
        log: bool,
        origin: Origin,
    ) -> Dimension {
        let (low, high) = (round6(range[0], 1), round6(range[1], -1));
        Dimension {
            path,
            unit,
            scale,
            low: low.min(high),
            high: high.max(low),
            nominal,
            log: log && low > 0.0,
            origin,
        }
    }

    /// The value at `u` ∈ [0, 1] of the range, in `unit`, rounded to six
    /// significant digits and kept inside the range.
    pub fn at(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let x = if self.log {
            (self.low.ln() + u * (self.high / self.low).ln()).exp()
        } else {
            self.low + u * (self.high - self.low)
        };
        round6(x, 0).clamp(self.low, self.high)
    }

    /// Where `x` (in `unit`) lies in the range, 0 to 1.
    pub fn position(&self, x: f64) -> f64 {
        let u = if self.high <= self.low {
            0.5
        } else if self.log {
            (x / self.low).ln() / (self.high / self.low).ln()
        } else {
            (x - self.low) / (self.high - self.low)
        };
        u.clamp(0.0, 1.0)
    }

    /// A value as an override's text: `12000 N/m`, `0.25`.
    pub fn text(&self, x: f64) -> String {
        crate::batch::manifest::number_text(x, &self.unit)
    }

    /// A value in SI.
    pub fn si(&self, x: f64) -> f64 {
        x * self.scale
    }
}

/// A declared uncertain parameter as a dimension: its true values
/// `estimate / hi ..= estimate / lo`, on a log scale (the bound is a ratio).
fn declared(path: String, unit: &str, u: &Uncertain, span: Span) -> Option<Dimension> {
    let [lo, hi] = u.ratio_bounds;
    if !(lo > 0.0 && hi > lo && u.estimate > 0.0) {
        return None;
    }
    let range = u.true_range();
    Some(Dimension::new(
        path,
        unit.to_string(),
        1.0,
        range,
        Some(u.value),
        true,
        Origin::Declared { span },
    ))
}

/// The task's declared uncertainty, in the order of the task: the plant's
/// mass (a two-link arm's link masses, a URDF arm's mass scale), then each
/// environment's stiffness. Values in SI.
pub fn declared_dimensions(task: &CompiledTask) -> Vec<Dimension> {
    let mut dims = Vec::new();
    let span = task.plant.span;
    match &task.plant.spec {
        PlantSpec::Cartesian(c) => dims.extend(declared("plant.mass".into(), "kg", &c.mass, span)),
        PlantSpec::TwoLink(a) => {
            for i in 0..2 {
                let u = Uncertain {
                    value: a.link_masses[i],
                    estimate: a.link_masses_estimate[i],
                    ratio_bounds: a.mass_ratio_bounds,
                };
                dims.extend(declared(format!("plant.link_masses[{i}]"), "kg", &u, span));
            }
        }
        PlantSpec::Urdf(u) => {
            dims.extend(declared("plant.mass_scale".into(), "", &u.mass_scale, span))
        }
    }
    for e in &task.environments {
        let k = &e.contact.stiffness;
        dims.extend(declared(
            format!("environment.{}.stiffness", e.name),
            "N/m",
            &k.value,
            k.span,
        ));
    }
    dims
}

/// A `--vary` that cannot be read.
#[derive(Clone, Debug, PartialEq)]
pub struct VaryError(pub String);

impl std::fmt::Display for VaryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for VaryError {}

/// `PATH=LOW..HIGH` (`tool.peg.orientation[1]=0 deg..2.1 deg`), its bounds
/// in the file's units (of one dimension; the first's unit is the
/// dimension's), the nominal the file's value there (`current`, as
/// written: [`crate::driver::current_text`]) when it is a number of
/// that dimension.
pub fn vary(text: &str, current: Option<&str>) -> Result<Dimension, VaryError> {
    let (path, range) = text.split_once('=').ok_or_else(|| {
        VaryError(format!(
            "`{text}`: expected PATH=LOW..HIGH, e.g. 'environment.hole.friction=0.1..0.4'"
        ))
    })?;
    let path = path.trim();
    let (lo, hi) = range.split_once("..").ok_or_else(|| {
        VaryError(format!(
            "`{text}`: the range is LOW..HIGH, e.g. `0 deg..2.1 deg`"
        ))
    })?;
    let q = |s: &str| units::quantity(s).map_err(|e| VaryError(format!("`{text}`: {}", e.0)));
    let (a, unit, sa, da) = q(lo)?;
    let (b, _, sb, db) = q(hi)?;
    if da != db {
        return Err(VaryError(format!(
            "`{text}`: the bounds differ in dimension ({} and {})",
            da.si_unit(),
            db.si_unit()
        )));
    }
    let b = b * sb / sa;
    if b <= a {
        return Err(VaryError(format!(
            "`{text}`: the upper bound is not above the lower one"
        )));
    }
    let nominal = current.and_then(|c| {
        let (x, _, sx, dx): (f64, String, f64, Dim) = units::quantity(c).ok()?;
        (dx == da).then(|| x * sx / sa)
    });
    let log = a > 0.0 && b / a > 10.0;
    Ok(Dimension::new(
        path.to_string(),
        unit,
        sa,
        [a, b],
        nominal,
        log,
        Origin::Vary,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_round_inwards_and_values_stay_inside() {
        let d = Dimension::new(
            "p".into(),
            "N/m".into(),
            1.0,
            [1.0 / 3.0, 2.0 / 3.0],
            None,
            false,
            Origin::Vary,
        );
        assert_eq!(d.low, 0.333334);
        assert_eq!(d.high, 0.666666);
        assert_eq!(d.at(0.0), d.low);
        assert_eq!(d.at(1.0), d.high);
        let x = d.at(0.37);
        assert_eq!(format!("{x}").trim_start_matches("0.").len(), 6);
        assert!((d.position(x) - 0.37).abs() < 1e-5);
    }

    #[test]
    fn a_vary_reads_the_files_units() {
        let d = vary("tool.peg.orientation[1]=0 deg..2.1 deg", Some("0.5 deg")).unwrap();
        assert_eq!(d.unit, "deg");
        assert_eq!((d.low, d.high), (0.0, 2.1));
        assert_eq!(d.nominal, Some(0.5));
        assert!((d.si(2.1) - 2.1f64.to_radians()).abs() < 1e-15);
        assert!(!d.log);
        let mixed = vary("tool.peg.start[0]=-1 mm..0.1 cm", Some("0.8")).unwrap();
        assert_eq!(mixed.high, 1.0);
        // a bare number is not a length: no nominal
        assert_eq!(mixed.nominal, None);
        assert!(vary("x.y=1 N..2 mm", None).is_err());
        assert!(vary("x.y=2..1", None).is_err());
        assert!(vary("x.y", None).is_err());
        assert!(vary("x.y=1e3 N/m..1e5 N/m", None).unwrap().log);
    }
}
