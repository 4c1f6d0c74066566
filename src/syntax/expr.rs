//! Expressions: a flat sequence of prefix operators, operands and infix
//! operators in the grammar, given precedence and associativity here by
//! pest's Pratt parser (`^` right, then unary `-`, then `*` `/`, then `+` `-`).

use super::Rule;
use super::ast::*;
use super::build::{P, ident, span};
use pest::pratt_parser::{Assoc, Op, PrattParser};

fn unit_text(p: P) -> UnitText {
    UnitText {
        // `N·m` and `N.m` are `N*m`
        text: p
            .as_str()
            .split_whitespace()
            .collect::<String>()
            .replace(['·', '.'], "*"),
        span: span(&p),
        known: p.as_rule() == Rule::unit,
    }
}

/// Operator precedence, loosest first: `+ -`, `* /`, unary `-`, `^` (right).
static PRATT: std::sync::LazyLock<PrattParser<Rule>> = std::sync::LazyLock::new(|| {
    PrattParser::new()
        .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
        .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
        .op(Op::prefix(Rule::neg))
        .op(Op::infix(Rule::pow, Assoc::Right))
});

pub(super) fn expr(p: P) -> Expr {
    if p.as_rule() != Rule::expr {
        return primary(p);
    }
    PRATT
        .map_primary(primary)
        .map_prefix(|op, rhs| Expr {
            span: span(&op).to(rhs.span),
            kind: ExprKind::Neg(Box::new(rhs)),
        })
        .map_infix(|lhs, op, rhs| {
            let sp = lhs.span.to(rhs.span);
            let (lhs, rhs) = (Box::new(lhs), Box::new(rhs));
            let op = match op.as_rule() {
                Rule::add => BinOp::Add,
                Rule::sub => BinOp::Sub,
                Rule::mul => BinOp::Mul,
                Rule::div => BinOp::Div,
                _ => {
                    return Expr {
                        kind: ExprKind::Pow {
                            base: lhs,
                            exp: rhs,
                        },
                        span: sp,
                    };
                }
            };
            let kind = ExprKind::Bin { op, lhs, rhs };
            Expr { kind, span: sp }
        })
        .parse(p.into_inner())
}

fn primary(p: P) -> Expr {
    let s = span(&p);
    match p.as_rule() {
        Rule::quantity => {
            let mut i = p.into_inner();
            let num = i.next().expect("number");
            let value = num.as_str().parse().unwrap_or(f64::NAN);
            Expr {
                kind: ExprKind::Number {
                    value,
                    unit: i.next().map(unit_text),
                },
                span: s,
            }
        }
        Rule::vector => {
            let mut items = Vec::new();
            let mut unit = None;
            for q in p.into_inner() {
                match q.as_rule() {
                    Rule::expr => items.push(expr(q)),
                    _ => unit = Some(unit_text(q)),
                }
            }
            Expr {
                kind: ExprKind::Vector { items, unit },
                span: s,
            }
        }
        Rule::abs => Expr {
            kind: ExprKind::Abs(Box::new(expr(p.into_inner().next().expect("abs")))),
            span: s,
        },
        Rule::paren => {
            let mut e = expr(p.into_inner().next().expect("paren"));
            e.span = s;
            e
        }
        Rule::path => {
            let mut i = p.into_inner();
            let names: Vec<Ident> = i.next().expect("name").into_inner().map(ident).collect();
            match i.next() {
                Some(args) => {
                    let name = Ident {
                        name: names
                            .iter()
                            .map(|n| n.name.as_str())
                            .collect::<Vec<_>>()
                            .join("."),
                        span: names[0].span.to(names[names.len() - 1].span),
                    };
                    Expr {
                        kind: ExprKind::Call {
                            name,
                            args: args.into_inner().map(expr).collect(),
                        },
                        span: s,
                    }
                }
                None => Expr {
                    kind: ExprKind::Path(names),
                    span: s,
                },
            }
        }
        Rule::string => Expr {
            kind: ExprKind::Text(super::build::string_value(p.as_str())),
            span: s,
        },
        r => unreachable!("expression rule {r:?}"),
    }
}
