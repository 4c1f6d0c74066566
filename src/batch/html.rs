//! `batch --html`: one self-contained offline page (no scripts, no external
//! files): the summary table; for every group with swept parameters a
//! pass/fail scatter over them (a heat map of the pass rate for a 2-D grid;
//! the pairs of the first three parameters when there are more); and the
//! force and position traces of the worst cases, all as inline SVG.

use super::Param;
use super::report::{BatchReport, CaseRecord};
use super::summary::{Group, groups};
use crate::model::outcome::Outcome;
use crate::sim::plot::{DrawError, draw_error};
use plotters::prelude::*;

const PASS: RGBColor = RGBColor(30, 150, 60);
const FAIL: RGBColor = RGBColor(210, 40, 40);
const OTHER: RGBColor = RGBColor(120, 120, 120);

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn color(c: &CaseRecord) -> RGBColor {
    match c.result.outcome {
        Outcome::Pass => PASS,
        Outcome::Fail | Outcome::Diverged => FAIL,
        _ => OTHER,
    }
}

fn axis_name(p: &Param) -> String {
    if p.unit.is_empty() {
        p.path.clone()
    } else {
        format!("{} [{}]", p.path, p.unit)
    }
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = if hi - lo > 1e-12 {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

/// A deterministic jitter in [−0.3, 0.3] from a case id (for 1-D strips).
fn jitter(id: &str) -> f64 {
    let h = u64::from_str_radix(id.get(..8).unwrap_or("0"), 16).unwrap_or(0);
    (h as f64 / u32::MAX as f64 - 0.5) * 0.6
}

/// The swept value of `path` in a case.
fn value(c: &CaseRecord, path: &str) -> Option<f64> {
    c.params
        .iter()
        .find(|p| p.swept && p.path == path)
        .map(|p| p.number)
}

/// Whether an axis reads better on a log scale: positive values spanning
/// a decade or more and spread evenly in their logarithm (a `log_uniform`
/// sweep): their median is nearer the range's geometric mean than its
/// arithmetic one. A uniform sweep from 0.05 to 0.6 stays linear.
fn log_axis(cases: &[&CaseRecord], path: &str) -> bool {
    let mut values: Vec<f64> = cases.iter().filter_map(|c| value(c, path)).collect();
    values.sort_by(f64::total_cmp);
    let (Some(&lo), Some(&hi)) = (values.first(), values.last()) else {
        return false;
    };
    if lo <= 0.0 || hi / lo < 10.0 {
        return false;
    }
    let median = values[values.len() / 2];
    let (geometric, arithmetic) = ((lo * hi).sqrt(), 0.5 * (lo + hi));
    (median / geometric).ln().abs() < (median / arithmetic).ln().abs()
}

/// Tick labels of a log axis (plotted as log10) in the written unit.
fn log_label(v: &f64) -> String {
    crate::model::text::fmt_num(10f64.powf(*v))
}

fn lin_label(v: &f64) -> String {
    crate::model::text::fmt_num(*v)
}

fn scatter(cases: &[&CaseRecord], x: &Param, y: Option<&Param>) -> Result<String, DrawError> {
    let xlog = log_axis(cases, &x.path);
    let ylog = y.is_some_and(|y| log_axis(cases, &y.path));
    let at = |c: &CaseRecord, p: &Param, log: bool| {
        value(c, &p.path).map(|v| if log { v.log10() } else { v })
    };
    let desc = |p: &Param, log: bool| {
        if log {
            format!("{} (log scale)", axis_name(p))
        } else {
            axis_name(p)
        }
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (520, 400)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let xs = range(cases.iter().filter_map(|c| at(c, x, xlog)));
        let (ys, y_desc) = match y {
            Some(y) => (
                range(cases.iter().filter_map(|c| at(c, y, ylog))),
                desc(y, ylog),
            ),
            None => ((-0.6, 1.6), "fail (0) / pass (1)".to_string()),
        };
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_desc(desc(x, xlog))
            .y_desc(y_desc)
            .x_label_formatter(if xlog { &log_label } else { &lin_label })
            .y_label_formatter(if ylog { &log_label } else { &lin_label })
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(draw_error)?;
        let pts = cases.iter().filter_map(|c| {
            let px = at(c, x, xlog)?;
            let py = match y {
                Some(y) => at(c, y, ylog)?,
                None => {
                    let band = if c.result.outcome == Outcome::Pass {
                        1.0
                    } else {
                        0.0
                    };
                    band + jitter(&c.id) * 0.5
                }
            };
            Some(Circle::new((px, py), 4, color(c).filled()))
        });
        chart.draw_series(pts).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}

/// The pass rate over a 2-D grid: one cell per pair of values.
fn heat_map(cases: &[&CaseRecord], x: &Param, y: &Param) -> Result<String, DrawError> {
    let uniq = |path: &str| {
        let mut v: Vec<f64> = cases.iter().filter_map(|c| value(c, path)).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (xv, yv) = (uniq(&x.path), uniq(&y.path));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (520, 400)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..xv.len() as f64, 0.0..yv.len() as f64)
            .map_err(draw_error)?;
        let xl = |v: &f64| {
            xv.get(v.floor() as usize)
                .filter(|_| (v.fract() - 0.5).abs() < 0.01)
                .map_or(String::new(), |x| format!("{x}"))
        };
        let yl = |v: &f64| {
            yv.get(v.floor() as usize)
                .filter(|_| (v.fract() - 0.5).abs() < 0.01)
                .map_or(String::new(), |y| format!("{y}"))
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(2 * xv.len() + 1)
            .y_labels(2 * yv.len() + 1)
            .x_label_formatter(&xl)
            .y_label_formatter(&yl)
            .x_desc(axis_name(x))
            .y_desc(axis_name(y))
            .draw()
            .map_err(draw_error)?;
        let mut cells = Vec::new();
        for (i, xa) in xv.iter().enumerate() {
            for (j, ya) in yv.iter().enumerate() {
                let here: Vec<&&CaseRecord> = cases
                    .iter()
                    .filter(|c| value(c, &x.path) == Some(*xa) && value(c, &y.path) == Some(*ya))
                    .collect();
                if here.is_empty() {
                    continue;
                }
                let rate = here
                    .iter()
                    .filter(|c| c.result.outcome == Outcome::Pass)
                    .count() as f64
                    / here.len() as f64;
                let mix = |a: u8, b: u8| (a as f64 * (1.0 - rate) + b as f64 * rate) as u8;
                let col = RGBColor(
                    mix(FAIL.0, PASS.0),
                    mix(FAIL.1, PASS.1),
                    mix(FAIL.2, PASS.2),
                );
                cells.push(Rectangle::new(
                    [
                        (i as f64 + 0.03, j as f64 + 0.03),
                        (i as f64 + 0.97, j as f64 + 0.97),
                    ],
                    col.filled(),
                ));
            }
        }
        chart.draw_series(cells).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}

/// The plots of one group's sweep.
fn sweep_plots(cases: &[&CaseRecord]) -> Result<Vec<String>, DrawError> {
    let Some(first) = cases.first() else {
        return Ok(Vec::new());
    };
    let params: Vec<&Param> = first.params.iter().filter(|p| p.swept).collect();
    let distinct = |p: &Param| {
        let mut v: Vec<f64> = cases.iter().filter_map(|c| value(c, &p.path)).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    Ok(match params.as_slice() {
        [] => Vec::new(),
        [x] => vec![scatter(cases, x, None)?],
        [x, y] if distinct(x) * distinct(y) == cases.len() => vec![heat_map(cases, x, y)?],
        _ => {
            let p3 = &params[..params.len().min(3)];
            let mut v = Vec::new();
            for i in 0..p3.len() {
                for j in i + 1..p3.len() {
                    v.push(scatter(cases, p3[i], Some(p3[j]))?);
                }
            }
            v
        }
    })
}

/// The page. `traces` are (case id, SVG) of the worst cases.
pub(crate) fn render(r: &BatchReport, traces: &[(String, String)]) -> Result<String, DrawError> {
    let mut h = String::new();
    let gs = groups(r);
    summary(&mut h, r, &gs);
    sweeps(&mut h, r, &gs)?;
    not_as_expected(&mut h, r);
    worst_traces(&mut h, r, traces);
    h.push_str("</body></html>\n");
    Ok(h)
}

/// The head, the title and the summary table per group.
fn summary(h: &mut String, r: &BatchReport, gs: &[Group]) {
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n");
    h.push_str(&format!(
        "<title>taskframe batch {}</title>\n",
        esc(&r.manifest)
    ));
    h.push_str(
        "<style>body{font-family:sans-serif;margin:2em;color:#222}table{border-collapse:collapse}\
         td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}td:first-child,th:first-child{text-align:left}\
         .bad{background:#fde8e8}.key span{display:inline-block;width:10px;height:10px;margin:0 4px 0 12px}\
         figure{display:inline-block;margin:8px}code{font-size:90%}</style></head><body>\n",
    );
    let n = r.cases.len();
    let ok = r.cases.iter().filter(|c| c.as_expected).count();
    h.push_str(&format!(
        "<h1>taskframe batch <code>{}</code></h1>\n<p>{n} cases, {ok} as expected, {} not; master seed {}{}.</p>\n",
        esc(&r.manifest),
        n - ok,
        r.master_seed,
        r.shard
            .map(|s| format!("; shard {}/{} of {} cases", s.index, s.count, r.plan.len()))
            .unwrap_or_default()
    ));
    h.push_str("<h2>Summary</h2>\n<table><tr><th>group</th><th>cases</th><th>pass</th><th>fail</th><th>error</th><th>pass rate</th><th>95% CI (Wilson)</th><th>as expected</th></tr>\n");
    for g in gs {
        let (rate, lo, hi) = g.pass_rate();
        h.push_str(&format!(
            "<tr{}><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{rate:.1} %</td><td>[{lo:.1}, {hi:.1}] %</td><td>{}/{}</td></tr>\n",
            if g.as_expected < g.cases { " class=\"bad\"" } else { "" },
            esc(&g.name),
            g.cases,
            g.pass,
            g.fail,
            g.other,
            g.as_expected,
            g.cases
        ));
    }
    h.push_str("</table>\n");
}

/// The sweep plots of each group that swept a parameter.
fn sweeps(h: &mut String, r: &BatchReport, gs: &[Group]) -> Result<(), DrawError> {
    let mut swept_any = false;
    for g in gs {
        let cases: Vec<&CaseRecord> = r.cases.iter().filter(|c| c.group == g.name).collect();
        let plots = sweep_plots(&cases)?;
        if plots.is_empty() {
            continue;
        }
        if !swept_any {
            h.push_str("<h2>Sweeps</h2>\n<p class=\"key\">");
            h.push_str(&format!(
                "<span style=\"background:#{:02x}{:02x}{:02x}\"></span>pass<span style=\"background:#{:02x}{:02x}{:02x}\"></span>fail or diverged<span style=\"background:#{:02x}{:02x}{:02x}\"></span>error or case timeout (heat maps: the pass rate of a cell, red 0 % to green 100 %)</p>\n",
                PASS.0, PASS.1, PASS.2, FAIL.0, FAIL.1, FAIL.2, OTHER.0, OTHER.1, OTHER.2
            ));
            swept_any = true;
        }
        h.push_str(&format!(
            "<h3>{}: {} of {} pass</h3>\n",
            esc(&g.name),
            g.pass,
            g.cases
        ));
        for p in plots {
            h.push_str("<figure>");
            h.push_str(&p);
            h.push_str("</figure>\n");
        }
    }
    Ok(())
}

/// The cases whose outcome was not the one expected, with how to replay them.
fn not_as_expected(h: &mut String, r: &BatchReport) {
    let bad: Vec<&CaseRecord> = r.cases.iter().filter(|c| !c.as_expected).collect();
    if !bad.is_empty() {
        h.push_str(
            "<h2>Not as expected</h2>\n<table><tr><th>case</th><th>why</th><th>replay</th></tr>\n",
        );
        for c in bad.iter().take(200) {
            h.push_str(&format!(
                "<tr class=\"bad\"><td>{}</td><td>{}</td><td><code>{}</code></td></tr>\n",
                esc(&c.name()),
                esc(&c.why()),
                esc(&c.run_command)
            ));
        }
        h.push_str("</table>\n");
    }
}

/// The traces of the worst cases.
fn worst_traces(h: &mut String, r: &BatchReport, traces: &[(String, String)]) {
    if !traces.is_empty() {
        h.push_str("<h2>Worst cases</h2>\n");
        for (id, svg) in traces {
            if let Some(c) = r.cases.iter().find(|c| &c.id == id) {
                h.push_str(&format!(
                    "<h3>{}</h3>\n<p>{}<br><code>{}</code></p>\n<figure>{}</figure>\n",
                    esc(&c.name()),
                    esc(&c.why()),
                    esc(&c.run_command),
                    svg
                ));
            }
        }
    }
}

/// The worst cases to show traces of (those that ran to an ending: no
/// errors or case timeouts, which have no trace to show): not as expected
/// first, then divergences, then failures, most failed expectations first;
/// ties by plan order.
pub(crate) fn worst(r: &BatchReport, k: usize) -> Vec<&CaseRecord> {
    let rank = |c: &CaseRecord| match c.result.outcome {
        Outcome::Diverged => 0,
        Outcome::Fail => 1,
        _ => 2,
    };
    let mut v: Vec<(usize, &CaseRecord)> = r
        .cases
        .iter()
        .enumerate()
        .filter(|(_, c)| {
            !c.as_expected || matches!(c.result.outcome, Outcome::Fail | Outcome::Diverged)
        })
        .filter(|(_, c)| !matches!(c.result.outcome, Outcome::Error | Outcome::CaseTimeout))
        .collect();
    v.sort_by_key(|(i, c)| {
        (
            c.as_expected,
            rank(c),
            std::cmp::Reverse(c.result.expectations().iter().filter(|x| !x.passed).count()),
            *i,
        )
    });
    v.into_iter().take(k).map(|(_, c)| c).collect()
}
