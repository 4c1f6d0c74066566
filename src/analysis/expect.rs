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
    // `during done` resolves, and never matches a sample
    let during_of = |ctx: &mut Ctx, id: &ast::Ident| names.resolve(ctx, id).map(Some);
    for b in blocks {
        for e in &b.items {
            let text = ctx.file.slice(e.span()).to_string();
            let kind = match e {
                ast::Expectation::Reach { phase, within, .. } => {
                    let Some(phase) = names.resolve(ctx, phase) else {
                        continue;
                    };
                    let w = match within {
                        Some(x) => match ctx.ev().scalar(x, Dim::TIME, "within") {
                            Some(v) => Some(v),
                            None => continue,
                        },
                        None => None,
                    };
                    ExpectKind::Reach { phase, within: w }
                }
                ast::Expectation::No { what, scopes, .. } => {
                    let mut during = None;
                    for s in scopes {
                        match s {
                            ast::Scope::During(p) => {
                                if let Some(d) = during_of(ctx, p) {
                                    during = d;
                                }
                            }
                            ast::Scope::In(i) => ctx.diags.push(
                                Diagnostic::new(
                                    rules::UNRESOLVED,
                                    i.span,
                                    "`in ...` does not apply here".to_string(),
                                )
                                .help("write `no contact_loss during PHASE`"),
                            ),
                        }
                    }
                    match what.name.as_str() {
                        "contact_loss" => ExpectKind::NoContactLoss { during },
                        "divergence" => ExpectKind::NoDivergence,
                        other => {
                            ctx.diags.push(
                                Diagnostic::new(
                                    rules::UNRESOLVED,
                                    what.span,
                                    format!("unknown event `{other}`"),
                                )
                                .help("write `no contact_loss [during PHASE]` or `no divergence`"),
                            );
                            continue;
                        }
                    }
                }
                ast::Expectation::Stat {
                    stat,
                    signal: sig,
                    op,
                    value,
                    scopes,
                    ..
                } => {
                    let st = match stat.name.as_str() {
                        "max" => Stat::Max,
                        "min" => Stat::Min,
                        "mean" => Stat::Mean,
                        "final" => Stat::Final,
                        "rms" => Stat::Rms,
                        _ => Stat::SteadyError,
                    };
                    let Some((s, dim)) = signal(sig) else {
                        bad_signal(ctx, sig);
                        continue;
                    };
                    let what = ctx.file.slice(sig.span).to_string();
                    let Some(v) = ctx.ev().scalar(value, dim, &what) else {
                        continue;
                    };
                    let mut during = None;
                    let mut world = false;
                    for sc in scopes {
                        match sc {
                            ast::Scope::During(p) => {
                                if let Some(d) = during_of(ctx, p) {
                                    during = d;
                                }
                            }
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
                    if st == Stat::SteadyError && !matches!(s, Signal::Axis { .. }) {
                        ctx.diags.push(
                            Diagnostic::new(
                                rules::SIGNAL,
                                sig.span,
                                "`steady_error` needs an axis signal with a setpoint".to_string(),
                            )
                            .help("write e.g. `steady_error fz < 0.5 N during write`"),
                        );
                        continue;
                    }
                    ExpectKind::Stat {
                        stat: st,
                        signal: s,
                        cmp: cmp(*op),
                        value: v,
                        during,
                        world,
                    }
                }
            };
            out.push(Expectation { text, kind });
        }
    }
    out
}
