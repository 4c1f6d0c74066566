//! Formulas in one parameter: the curve of a parametric surface (Example 7-1).

use serde::{Deserialize, Serialize};

/// A planar parametric curve (x_Σ(s), y_Σ(s)), s in metres (Example 7-1).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Curve {
    pub x: Formula,
    pub y: Formula,
}

/// A formula in one parameter `s`, SI constants folded. Evaluates with its
/// derivative (forward-mode dual numbers) for the tangent of Example 7-1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Formula {
    Const(f64),
    Param,
    Add(Box<Formula>, Box<Formula>),
    Sub(Box<Formula>, Box<Formula>),
    Mul(Box<Formula>, Box<Formula>),
    Div(Box<Formula>, Box<Formula>),
    Neg(Box<Formula>),
    Powi(Box<Formula>, i32),
    Sin(Box<Formula>),
    Cos(Box<Formula>),
    Sqrt(Box<Formula>),
    Exp(Box<Formula>),
}

impl Formula {
    /// (value, d value / d s) at s.
    pub fn eval(&self, s: f64) -> (f64, f64) {
        use Formula::*;
        match self {
            Const(c) => (*c, 0.0),
            Param => (s, 1.0),
            Add(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x + y, dx + dy)
            }
            Sub(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x - y, dx - dy)
            }
            Mul(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x * y, dx * y + x * dy)
            }
            Div(a, b) => {
                let ((x, dx), (y, dy)) = (a.eval(s), b.eval(s));
                (x / y, (dx * y - x * dy) / (y * y))
            }
            Neg(a) => {
                let (x, dx) = a.eval(s);
                (-x, -dx)
            }
            Powi(a, n) => {
                let (x, dx) = a.eval(s);
                (x.powi(*n), f64::from(*n) * x.powi(n - 1) * dx)
            }
            Sin(a) => {
                let (x, dx) = a.eval(s);
                (x.sin(), x.cos() * dx)
            }
            Cos(a) => {
                let (x, dx) = a.eval(s);
                (x.cos(), -x.sin() * dx)
            }
            Sqrt(a) => {
                let (x, dx) = a.eval(s);
                let r = x.sqrt();
                (r, dx / (2.0 * r))
            }
            Exp(a) => {
                let (x, dx) = a.eval(s);
                (x.exp(), x.exp() * dx)
            }
        }
    }
}
