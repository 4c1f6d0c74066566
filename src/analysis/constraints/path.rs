//! `path xy: polyline [...] mm, arc(...) at SPEED`: a planar position path
//! the controller tracks at constant speed along its arc length.

use crate::analysis::Ctx;
use crate::analysis::eval::Val;
use crate::diagnostic::Diagnostic;
use crate::model::task::*;
use crate::model::units::Dim;
use crate::rules;
use crate::source::Span;
use crate::syntax::ast::{self, Expr};

pub(super) fn path(
    ctx: &mut Ctx,
    plane: &ast::Ident,
    shapes: &[ast::Shape],
    speed: &Expr,
) -> Option<Path> {
    let axes = match plane.name.as_str() {
        "xy" => [0, 1],
        "yz" => [1, 2],
        _ => [2, 0],
    };
    let mut segments = Vec::new();
    let mut ok = true;
    for s in shapes {
        let shape = match s {
            ast::Shape::Polyline { points, span } => polyline(ctx, points, *span),
            ast::Shape::Arc {
                center,
                radius,
                from,
                to,
                ..
            } => arc(ctx, center, radius, from, to).map(|a| vec![a]),
        };
        match shape {
            Some(s) => segments.extend(s),
            None => ok = false,
        }
    }
    let speed_v = match ctx.ev().scalar(speed, Dim::VELOCITY, "path speed") {
        Some(v) if v > 0.0 => v,
        Some(_) => {
            ctx.diags.push(Diagnostic::new(rules::OUT_OF_RANGE, speed.span, "a path's speed must be positive".to_string()).help("the path is traversed in the order written; reverse the points to go the other way"));
            return None;
        }
        None => return None,
    };
    if !ok {
        return None;
    }
    let length = segments.iter().map(Segment::length).sum();
    Some(Path {
        axes,
        segments,
        speed: speed_v,
        length,
    })
}

/// `polyline [[x, y], ...] mm`: at least two points of length.
fn polyline(ctx: &mut Ctx, points: &Expr, span: Span) -> Option<Vec<Segment>> {
    let v = ctx.ev().constant(points)?;
    let pts: Option<Vec<[f64; 2]>> = match &v {
        Val::List(items, _) => items
            .iter()
            .map(|it| {
                let (n, d) = it.scalars()?;
                (n.len() == 2 && d.is_none_or(|d| d == Dim::LENGTH)).then(|| [n[0], n[1]])
            })
            .collect(),
        _ => None,
    };
    match pts {
        Some(p) if p.len() >= 2 => Some(
            p.windows(2)
                .map(|w| Segment::Line {
                    from: w[0],
                    to: w[1],
                })
                .collect(),
        ),
        _ => {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DIMENSION,
                    span,
                    "a polyline is a list of at least two points [a, b] of length".to_string(),
                )
                .help("write `polyline [[0, 0], [40, 0], [40, 20]] mm`"),
            );
            None
        }
    }
}

/// `arc(center, radius, from, to)`: a circular arc swept from angle `from`
/// to angle `to` (counter-clockwise when `to > from`).
fn arc(ctx: &mut Ctx, center: &Expr, radius: &Expr, from: &Expr, to: &Expr) -> Option<Segment> {
    let c = ctx.ev().vector(center, 2, Dim::LENGTH, "arc center");
    let r = ctx.ev().scalar(radius, Dim::LENGTH, "arc radius");
    let a = ctx.ev().scalar(from, Dim::ANGLE, "arc start angle");
    let b = ctx.ev().scalar(to, Dim::ANGLE, "arc end angle");
    match (c, r, a, b) {
        (Some(c), Some(r), Some(a), Some(b)) if r > 0.0 => Some(Segment::Arc {
            center: [c[0], c[1]],
            radius: r,
            from_angle: a,
            to_angle: b,
        }),
        (_, Some(r), ..) if r <= 0.0 => {
            ctx.diags.push(Diagnostic::new(rules::OUT_OF_RANGE, radius.span, "an arc's radius must be positive".to_string()).help("give the radius as a positive length; the direction comes from `from` and `to`"));
            None
        }
        _ => None,
    }
}
