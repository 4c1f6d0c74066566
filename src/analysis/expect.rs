//! The `expect { }` block: what a run must show, resolved (phases by
//! reference, thresholds in SI).

use super::Ctx;
use super::guards::{Names, bad_signal, cmp, signal};
use crate::diagnostic::Diagnostic;
use crate::model::task::*;
use crate::model::units::Dim;
use crate::rules;
use crate::syntax::ast;

pub(super) fn expectations(
    ctx: &mut Ctx,
    blocks: &[ast::ExpectBlock],
    names: &Names,
) -> Vec<Expectation> {
    let mut out = Vec::new();
    for b in blocks {
        for e in &b.items {
            let text = ctx.file.slice(e.span()).to_string();
            let unit;
            let kind = match e {
                ast::Expectation::Reach { phase, within, .. } => {
                    unit = Some(shown(within.as_ref(), Dim::TIME));
                    reach(ctx, phase, within, names)
                }
                ast::Expectation::No { what, scopes, .. } => {
                    // a contact loss is reported by its time
                    unit = Some(shown(None, Dim::TIME));
                    no(ctx, what, scopes, names)
                }
                ast::Expectation::Stat {
                    stat,
                    signal,
                    op,
                    value,
                    scopes,
                    ..
                } => {
                    let (s, v) = (
                        Written {
                            signal,
                            op: *op,
                            value,
                        },
                        scopes.as_slice(),
                    );
                    let dim = super::guards::signal(&ctx.envs, signal).map(|(_, d)| d);
                    unit = dim.map(|d| shown(Some(value), d));
                    statistic(ctx, stat, s, v, names)
                }
            };
            if let Some(kind) = kind {
                let unit = match kind {
                    ExpectKind::NoDivergence => None,
                    _ => unit,
                };
                out.push(Expectation {
                    text,
                    kind,
                    unit,
                    span: e.span(),
                });
            }
        }
    }
    out
}

/// The unit an expectation's value is written in: a number's own unit
/// (`-5.5 mm`, `-(5 mm)`), else the SI unit of the dimension.
fn shown(value: Option<&ast::Expr>, dim: Dim) -> ShownUnit {
    let mut e = value;
    while let Some(ast::Expr {
        kind: ast::ExprKind::Neg(inner),
        ..
    }) = e
    {
        e = Some(inner);
    }
    if let Some(ast::Expr {
        kind: ast::ExprKind::Number { unit: Some(u), .. },
        ..
    }) = e
        && let Ok((si, d)) = crate::model::units::parse_unit(&u.text)
        && d == dim
        && si > 0.0
    {
        return ShownUnit {
            name: u.text.clone(),
            si,
        };
    }
    ShownUnit {
        name: dim.si_unit(),
        si: 1.0,
    }
}

/// `reach PHASE [within T]`
fn reach(
    ctx: &mut Ctx,
    phase: &ast::Ident,
    within: &Option<ast::Expr>,
    names: &Names,
) -> Option<ExpectKind> {
    let phase = names.resolve(ctx, phase)?;
    let within = match within {
        Some(x) => {
            let t = ctx.ev().scalar(x, Dim::TIME, "within")?;
            if t <= 0.0 {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        x.span,
                        "`reach ... within` takes a positive time".to_string(),
                    )
                    .help("write the simulated time by which the phase must be reached, e.g. `reach done within 5 s`"),
                );
                return None;
            }
            Some(t)
        }
        None => None,
    };
    Some(ExpectKind::Reach { phase, within })
}

/// `no contact_loss [during PHASE]`, `no divergence`
fn no(
    ctx: &mut Ctx,
    what: &ast::Ident,
    scopes: &[ast::Scope],
    names: &Names,
) -> Option<ExpectKind> {
    let (during, _) = scope(ctx, scopes, names, false);
    match what.name.as_str() {
        "contact_loss" => Some(ExpectKind::NoContactLoss { during }),
        "divergence" => Some(ExpectKind::NoDivergence),
        other => {
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNRESOLVED,
                    what.span,
                    format!("unknown event `{other}`"),
                )
                .help("write `no contact_loss [during PHASE]` or `no divergence`"),
            );
            None
        }
    }
}

/// `SIGNAL OP VALUE` of a statistic.
struct Written<'a> {
    signal: &'a ast::Expr,
    op: ast::CmpOp,
    value: &'a ast::Expr,
}

/// `STAT SIGNAL OP VALUE [during PHASE] [in world|frame]`
fn statistic(
    ctx: &mut Ctx,
    stat: &ast::Ident,
    w: Written<'_>,
    scopes: &[ast::Scope],
    names: &Names,
) -> Option<ExpectKind> {
    let st = match stat.name.as_str() {
        "max" => Stat::Max,
        "min" => Stat::Min,
        "mean" => Stat::Mean,
        "final" => Stat::Final,
        "rms" => Stat::Rms,
        _ => Stat::SteadyError,
    };
    let Some((s, dim)) = signal(&ctx.envs, w.signal) else {
        bad_signal(ctx, w.signal);
        return None;
    };
    let what = ctx.file.slice(w.signal.span).to_string();
    let v = ctx.ev().scalar(w.value, dim, &what)?;
    let (during, world) = scope(ctx, scopes, names, true);
    if st == Stat::SteadyError && !matches!(s, Signal::Axis { .. }) {
        ctx.diags.push(
            Diagnostic::new(
                rules::SIGNAL,
                w.signal.span,
                "`steady_error` needs an axis signal with a setpoint".to_string(),
            )
            .help("write e.g. `steady_error fz < 0.5 N during write`"),
        );
        return None;
    }
    Some(ExpectKind::Stat {
        stat: st,
        signal: s,
        cmp: cmp(w.op),
        value: v,
        during,
        world,
    })
}

/// `during PHASE` (the last one written wins; `during done` resolves, and
/// never matches a sample) and, where `coordinates` allows it, `in world` /
/// `in frame` (the default).
fn scope(
    ctx: &mut Ctx,
    scopes: &[ast::Scope],
    names: &Names,
    coordinates: bool,
) -> (Option<PhaseRef>, bool) {
    let mut during = None;
    let mut world = false;
    for sc in scopes {
        match sc {
            ast::Scope::During(p) => {
                if let Some(d) = names.resolve(ctx, p) {
                    during = Some(d);
                }
            }
            ast::Scope::In(i) if !coordinates => ctx.diags.push(
                Diagnostic::new(
                    rules::UNRESOLVED,
                    i.span,
                    "`in ...` does not apply here".to_string(),
                )
                .help("write `no contact_loss during PHASE`"),
            ),
            ast::Scope::In(i) => match i.name.as_str() {
                "world" => world = true,
                "frame" => world = false,
                other => ctx.diags.push(
                    Diagnostic::new(
                        rules::UNRESOLVED,
                        i.span,
                        format!("unknown coordinates `{other}`"),
                    )
                    .help("write `in world` or `in frame` (the default)"),
                ),
            },
        }
    }
    (during, world)
}
