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

/// What a sweep's points are coloured by: the margin (in its own unit) of
/// the expectation that decides the group's cases most often (the one
/// failed by the most cases; ties to the one with the smallest margin),
/// scaled by the largest |margin| seen.
struct Shade {
    index: usize,
    text: String,
    unit: String,
    scale: f64,
}

/// The margin of the deciding expectation in a case, in its unit.
fn margin(c: &CaseRecord, s: &Shade) -> Option<f64> {
    c.result
        .expectations()
        .get(s.index)
        .filter(|x| x.text == s.text)
        .and_then(|x| x.margin)
        .filter(|m| m.is_finite())
}

fn shade(cases: &[&CaseRecord]) -> Option<Shade> {
    let first = cases.iter().find(|c| !c.result.expectations().is_empty())?;
    let mut best: Option<(usize, f64, Shade)> = None;
    for (i, x) in first.result.expectations().iter().enumerate() {
        let probe = Shade {
            index: i,
            text: x.text.clone(),
            unit: x.unit.clone().unwrap_or_default(),
            scale: 1.0,
        };
        let margins: Vec<f64> = cases.iter().filter_map(|c| margin(c, &probe)).collect();
        if margins.is_empty() {
            continue;
        }
        let failed = margins.iter().filter(|m| **m < 0.0).count();
        let scale = margins
            .iter()
            .fold(0.0f64, |a, m| a.max(m.abs()))
            .max(1e-300);
        let least = margins.iter().fold(f64::MAX, |a, m| a.min(*m)) / scale;
        let better = match &best {
            None => true,
            Some((f, l, _)) => failed > *f || (failed == *f && least < *l),
        };
        if better {
            best = Some((failed, least, Shade { scale, ..probe }));
        }
    }
    best.map(|b| b.2)
}

/// A margin's colour: red outside the limit, green inside, paler nearer zero
/// (never white: a point on the limit still shows).
fn margin_color(m: f64, scale: f64) -> RGBColor {
    let t = (m / scale).clamp(-1.0, 1.0);
    let to = if t < 0.0 { FAIL } else { PASS };
    let k = 0.3 + 0.7 * t.abs();
    let mix = |a: u8| (255.0 * (1.0 - k) + a as f64 * k) as u8;
    RGBColor(mix(to.0), mix(to.1), mix(to.2))
}

/// Tick positions: for a log axis (plotted as log10), 1-2-5 steps per
/// decade (only the decades when there are many), else plotters' own.
fn ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    use plotters::coord::ranged1d::Ranged;
    if !log {
        return plotters::coord::types::RangedCoordf64::from(lo..hi).key_points(8);
    }
    let decades = (lo.floor() as i32)..=(hi.ceil() as i32);
    let with = |m: &[f64]| -> Vec<f64> {
        decades
            .clone()
            .flat_map(|e| m.iter().map(move |k| (k * 10f64.powi(e)).log10()))
            .filter(|v| *v >= lo && *v <= hi)
            .collect()
    };
    [&[1.0, 2.0, 5.0][..], &[1.0, 3.0], &[1.0]]
        .into_iter()
        .map(with)
        .find(|v| v.len() <= 8)
        .unwrap_or_default()
}

/// A linear coordinate with the ticks given (plotters' `WithKeyPoints` has
/// no label formatter to hang ours on).
struct Ticked {
    inner: plotters::coord::types::RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ticked {
    fn new(lo: f64, hi: f64, log: bool) -> Ticked {
        Ticked {
            inner: (lo..hi).into(),
            ticks: ticks(lo, hi, log),
        }
    }
}

impl plotters::coord::ranged1d::Ranged for Ticked {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(v, limit)
    }
    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, _: H) -> Vec<f64> {
        self.ticks.clone()
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

/// A log axis's tick label (plotted as log10) in the written unit.
fn log_label(v: &f64) -> String {
    crate::model::text::fmt_num(10f64.powf(*v))
}

fn scatter(
    cases: &[&CaseRecord],
    x: &Param,
    y: Option<&Param>,
    sh: Option<&Shade>,
) -> Result<String, DrawError> {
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
    // one parameter: the margin over it (or pass/fail without one)
    let strip_y = |c: &CaseRecord| -> Option<f64> {
        match sh {
            Some(s) => margin(c, s),
            None => {
                let band = if c.result.outcome == Outcome::Pass {
                    1.0
                } else {
                    0.0
                };
                Some(band + jitter(&c.id) * 0.5)
            }
        }
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (560, 430)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let xs = range(cases.iter().filter_map(|c| at(c, x, xlog)));
        let (ys, y_desc) = match (y, sh) {
            (Some(y), _) => (
                range(cases.iter().filter_map(|c| at(c, y, ylog))),
                desc(y, ylog),
            ),
            (None, Some(s)) => {
                let r = range(cases.iter().filter_map(|c| margin(c, s)).chain([0.0]));
                let unit = if s.unit.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", s.unit)
                };
                (r, format!("margin{unit}"))
            }
            (None, None) => ((-0.6, 1.6), "fail (0) / pass (1)".to_string()),
        };
        let (xr, yr) = (Ticked::new(xs.0, xs.1, xlog), Ticked::new(ys.0, ys.1, ylog));
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(72)
            .build_cartesian_2d(xr, yr)
            .map_err(draw_error)?;
        let (xspan, yspan) = (xs.1 - xs.0, ys.1 - ys.0);
        let xl = |v: &f64| {
            if xlog {
                log_label(v)
            } else {
                crate::sim::plot::tick_label(*v, xspan)
            }
        };
        let yl = |v: &f64| {
            if ylog {
                log_label(v)
            } else {
                crate::sim::plot::tick_label(*v, yspan)
            }
        };
        chart
            .configure_mesh()
            .x_desc(desc(x, xlog))
            .y_desc(y_desc)
            .x_label_formatter(&xl)
            .y_label_formatter(&yl)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(draw_error)?;
        if y.is_none() && sh.is_some() {
            // the limit: margin 0
            chart
                .draw_series(std::iter::once(PathElement::new(
                    [(xs.0, 0.0), (xs.1, 0.0)],
                    BLACK.mix(0.5).stroke_width(1),
                )))
                .map_err(draw_error)?;
        }
        let fill = |c: &CaseRecord| match (
            sh.and_then(|s| margin(c, s).map(|m| (m, s))),
            c.result.outcome,
        ) {
            (_, Outcome::Error | Outcome::CaseTimeout) => OTHER,
            (Some((m, s)), _) => margin_color(m, s.scale),
            (None, _) => color(c),
        };
        for c in cases {
            let (Some(px), Some(py)) = (
                at(c, x, xlog),
                match y {
                    Some(y) => at(c, y, ylog),
                    None => strip_y(c),
                },
            ) else {
                continue;
            };
            chart
                .draw_series(std::iter::once(Circle::new((px, py), 5, fill(c).filled())))
                .map_err(draw_error)?;
            // a failed case is ringed (its deciding margin may be another's)
            if matches!(c.result.outcome, Outcome::Fail | Outcome::Diverged) {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (px, py),
                        6,
                        BLACK.stroke_width(1),
                    )))
                    .map_err(draw_error)?;
            }
        }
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
        let root = SVGBackend::with_string(&mut out, (560, 430)).into_drawing_area();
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
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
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

/// What a group's sweep plots are coloured by: the key drawn above them.
enum Key {
    /// A heat map: each cell's pass rate.
    Heat,
    /// Scatters coloured by a margin.
    Margin(Shade),
    /// Scatters coloured by the outcome (no expectation measured a margin).
    Outcome,
}

/// The plots of one group's sweep, and what colours them.
fn sweep_plots(cases: &[&CaseRecord]) -> Result<(Vec<String>, Key), DrawError> {
    let Some(first) = cases.first() else {
        return Ok((Vec::new(), Key::Outcome));
    };
    let params: Vec<&Param> = first.params.iter().filter(|p| p.swept).collect();
    let distinct = |p: &Param| {
        let mut v: Vec<f64> = cases.iter().filter_map(|c| value(c, &p.path)).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    if let [x, y] = params.as_slice()
        && distinct(x) * distinct(y) == cases.len()
    {
        return Ok((vec![heat_map(cases, x, y)?], Key::Heat));
    }
    let sh = shade(cases);
    let plots = match params.as_slice() {
        [] => Vec::new(),
        [x] => vec![scatter(cases, x, None, sh.as_ref())?],
        _ => {
            let p3 = &params[..params.len().min(3)];
            let mut v = Vec::new();
            for i in 0..p3.len() {
                for j in i + 1..p3.len() {
                    v.push(scatter(cases, p3[i], Some(p3[j]), sh.as_ref())?);
                }
            }
            v
        }
    };
    Ok((plots, sh.map_or(Key::Outcome, Key::Margin)))
}

/// The page. `traces` are (case id, SVG) of the worst cases; `report` the
/// JSON report's path when one was written (the short replay command).
pub(crate) fn render(
    r: &BatchReport,
    traces: &[(String, String)],
    report: Option<&str>,
) -> Result<String, DrawError> {
    let mut h = String::new();
    let gs = groups(r);
    summary(&mut h, r, &gs);
    sweeps(&mut h, r, &gs)?;
    margins(&mut h, r)?;
    not_as_expected(&mut h, r, report);
    worst_traces(&mut h, r, traces, report);
    h.push_str("</body></html>\n");
    Ok(h)
}

/// The page's style: readable type (17 px), figures that shrink to the
/// screen, tables that scroll inside their box on a phone rather than
/// widening the page.
const STYLE: &str = "body{font-family:sans-serif;font-size:17px;line-height:1.45;margin:1em auto;padding:0 1em;max-width:1150px;color:#222}\
h1{font-size:1.5em;overflow-wrap:anywhere}h2{font-size:1.3em;margin-top:1.6em}h3{font-size:1.1em;overflow-wrap:anywhere}\
.wide{overflow-x:auto;max-width:100%}table{border-collapse:collapse}\
td,th{border:1px solid #ccc;padding:5px 9px;text-align:right}td:first-child,th:first-child{text-align:left}\
.bad{background:#fde8e8}.key span{display:inline-block;width:14px;height:14px;margin:0 5px 0 14px;vertical-align:middle;border-radius:7px}\
.key .ramp{width:120px;border-radius:3px}.key .ring{background:#fff;border:1.5px solid #000}\
figure{display:inline-block;margin:8px 8px 8px 0;max-width:100%}figure svg{max-width:100%;height:auto;display:block}\
code{font-size:0.9em;overflow-wrap:anywhere;background:#f4f4f4;padding:1px 4px}p.lead{font-size:1.1em}";

/// The head, the title and the summary table per group.
fn summary(h: &mut String, r: &BatchReport, gs: &[Group]) {
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    h.push_str(&format!(
        "<title>taskframe batch {}</title>\n<style>{STYLE}</style></head><body>\n",
        esc(&r.manifest)
    ));
    let n = r.cases.len();
    let ok = r.cases.iter().filter(|c| c.as_expected).count();
    h.push_str(&format!(
        "<h1>taskframe batch <code>{}</code></h1>\n<p class=\"lead\">{n} cases: <b>{ok} as expected</b>, {} not. Master seed {}{}.</p>\n",
        esc(&r.manifest),
        n - ok,
        r.master_seed,
        r.shard
            .map(|s| format!("; shard {}/{} of {} cases", s.index, s.count, r.plan.len()))
            .unwrap_or_default()
    ));
    h.push_str("<h2>Summary</h2>\n<div class=\"wide\"><table><tr><th>group</th><th>pass / fail / error</th><th>pass rate (95% CI)</th><th>as expected</th></tr>\n");
    for g in gs {
        let (rate, lo, hi) = g.pass_rate();
        h.push_str(&format!(
            "<tr{}><td>{}</td><td>{} / {} / {}</td><td>{rate:.1} % [{lo:.1}, {hi:.1}]</td><td>{}/{}</td></tr>\n",
            if g.as_expected < g.cases { " class=\"bad\"" } else { "" },
            esc(&g.name),
            g.pass,
            g.fail,
            g.other,
            g.as_expected,
            g.cases
        ));
    }
    h.push_str("</table></div>\n<p>The pass rate's interval is Wilson's score interval.</p>\n");
}

fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The sweep plots of each group that swept a parameter, each with the key
/// to its colours.
fn sweeps(h: &mut String, r: &BatchReport, gs: &[Group]) -> Result<(), DrawError> {
    let mut swept_any = false;
    for g in gs {
        let cases: Vec<&CaseRecord> = r.cases.iter().filter(|c| c.group == g.name).collect();
        let (plots, key) = sweep_plots(&cases)?;
        if plots.is_empty() {
            continue;
        }
        if !swept_any {
            h.push_str("<h2>Sweeps</h2>\n");
            swept_any = true;
        }
        h.push_str(&format!(
            "<h3>{}: {} of {} pass</h3>\n<p class=\"key\">",
            esc(&g.name),
            g.pass,
            g.cases
        ));
        match &key {
            Key::Heat => h.push_str(&format!(
                "each cell: the pass rate of its cases, <span class=\"ramp\" style=\"background:linear-gradient(90deg,{},{})\"></span> 0 % to 100 %",
                hex(FAIL),
                hex(PASS)
            )),
            Key::Margin(s) => {
                let unit = if s.unit.is_empty() {
                    String::new()
                } else {
                    format!(" {}", esc(&s.unit))
                };
                // the ramp is the points' own colours: pale on either side of the limit
                h.push_str(&format!(
                    "colour: the margin of <code>{}</code>, <span class=\"ramp\" style=\"background:linear-gradient(90deg,{},{} 50%,{} 50%,{})\"></span> −{m}{unit} (outside the limit) to +{m}{unit} (inside)<span class=\"ring\"></span>ringed: the case failed<span style=\"background:{}\"></span>error or case timeout",
                    esc(&s.text),
                    hex(margin_color(-1.0, 1.0)),
                    hex(margin_color(-f64::MIN_POSITIVE, 1.0)),
                    hex(margin_color(0.0, 1.0)),
                    hex(margin_color(1.0, 1.0)),
                    hex(OTHER),
                    m = crate::model::text::fmt_num(s.scale),
                ));
            }
            Key::Outcome => h.push_str(&format!(
                "<span style=\"background:{}\"></span>pass<span style=\"background:{}\"></span>fail or diverged<span style=\"background:{}\"></span>error or case timeout",
                hex(PASS),
                hex(FAIL),
                hex(OTHER)
            )),
        }
        h.push_str("</p>\n");
        for p in plots {
            h.push_str("<figure>");
            h.push_str(&p);
            h.push_str("</figure>\n");
        }
    }
    Ok(())
}

/// A histogram of normalised margins (20 bins over their range and 0),
/// the bars below zero in the failing colour.
fn histogram(values: &[f64], title: &str) -> Result<String, DrawError> {
    const BINS: usize = 20;
    let lo = values.iter().copied().fold(0.0f64, f64::min);
    let hi = values.iter().copied().fold(0.0f64, f64::max);
    let (lo, hi) = if hi - lo < 1e-12 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    };
    let w = (hi - lo) / BINS as f64;
    let mut counts = [0usize; BINS];
    for v in values {
        counts[(((v - lo) / w) as usize).min(BINS - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (560, 360)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .caption(title, ("sans-serif", 17))
            .x_label_area_size(52)
            .y_label_area_size(64)
            .build_cartesian_2d(lo..hi, 0.0..top * 1.1)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_labels(6)
            .y_labels(5)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .x_desc("normalised margin (< 0: failed)")
            .y_desc("cases")
            .draw()
            .map_err(draw_error)?;
        chart
            .draw_series(counts.iter().enumerate().map(|(i, n)| {
                let x0 = lo + i as f64 * w;
                let colour = if x0 + w <= 0.0 { FAIL } else { PASS };
                Rectangle::new([(x0, 0.0), (x0 + w, *n as f64)], colour.filled())
            }))
            .map_err(draw_error)?;
    }
    Ok(out)
}

/// The margins: per criterion, a histogram of its normalised margin over
/// the cases that ran ([`crate::model::margin`]); the run's robustness
/// (its smallest margin) the same way; and the least robust cases with the
/// criterion that decided each.
fn margins(h: &mut String, r: &BatchReport) -> Result<(), DrawError> {
    let ran: Vec<(&CaseRecord, &crate::sim::verdict::Verdict)> = r
        .cases
        .iter()
        .filter_map(|c| c.result.verdict.as_ref().map(|v| (c, v)))
        .filter(|(_, v)| !v.margins.is_empty())
        .collect();
    if ran.len() < 2 {
        return Ok(());
    }
    h.push_str("<h2>Margins</h2>\n<p>How far each run was from failing each criterion, normalised by its limit (docs/falsify.md): below 0 it failed.</p>\n");
    let robust: Vec<f64> = ran.iter().filter_map(|(_, v)| v.robustness).collect();
    h.push_str("<figure>");
    h.push_str(&histogram(&robust, "each case's smallest margin")?);
    h.push_str("</figure>\n");
    // each criterion's margins over the cases, in order of first appearance
    let mut by: Vec<(String, Vec<f64>)> = Vec::new();
    for m in ran.iter().flat_map(|(_, v)| &v.margins) {
        let k = m.describe();
        match by.iter_mut().find(|(key, _)| *key == k) {
            Some((_, vals)) => vals.push(m.normalised),
            None => by.push((k, vec![m.normalised])),
        }
    }
    for (k, vals) in by.iter().take(12) {
        if vals.len() < 2 {
            continue;
        }
        h.push_str("<figure>");
        h.push_str(&histogram(vals, k)?);
        h.push_str("</figure>\n");
    }
    let mut least: Vec<&(&CaseRecord, &crate::sim::verdict::Verdict)> = ran.iter().collect();
    least.sort_by(|a, b| {
        let m = |x: &&(&CaseRecord, &crate::sim::verdict::Verdict)| {
            x.1.robustness.unwrap_or(f64::INFINITY)
        };
        m(a).total_cmp(&m(b)).then(a.0.id.cmp(&b.0.id))
    });
    h.push_str("<div class=\"wide\"><table><tr><th>least robust cases</th><th>smallest margin</th><th>criterion</th></tr>\n");
    for (c, v) in least.iter().take(10) {
        h.push_str(&format!(
            "<tr{}><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            if v.robustness.is_some_and(|m| m < 0.0) {
                " class=\"bad\""
            } else {
                ""
            },
            esc(&c.name()),
            v.robustness.map_or("—".into(), crate::model::text::fmt_num),
            v.critical().map_or(String::new(), |m| esc(&m.describe()))
        ));
    }
    h.push_str("</table></div>\n");
    Ok(())
}

/// How to re-run a case: `run --replay REPORT ID` when a JSON report was
/// written, else the full run command.
fn replay(c: &CaseRecord, report: Option<&str>) -> String {
    super::summary::replay_command(c, report)
}

/// The cases whose outcome was not the one expected, with how to replay them.
fn not_as_expected(h: &mut String, r: &BatchReport, report: Option<&str>) {
    let bad: Vec<&CaseRecord> = r.cases.iter().filter(|c| !c.as_expected).collect();
    if !bad.is_empty() {
        h.push_str(
            "<h2>Not as expected</h2>\n<div class=\"wide\"><table><tr><th>case</th><th>why</th><th>replay</th></tr>\n",
        );
        for c in bad.iter().take(200) {
            h.push_str(&format!(
                "<tr class=\"bad\"><td>{}</td><td>{}</td><td><code>{}</code></td></tr>\n",
                esc(&c.name()),
                esc(&c.why()),
                esc(&replay(c, report))
            ));
        }
        h.push_str("</table></div>\n");
        if bad.len() > 200 {
            h.push_str(&format!(
                "<p>… and {} more (see the JSON report).</p>\n",
                bad.len() - 200
            ));
        }
    }
}

/// The traces of the worst cases.
fn worst_traces(
    h: &mut String,
    r: &BatchReport,
    traces: &[(String, String)],
    report: Option<&str>,
) {
    if !traces.is_empty() {
        h.push_str(
            "<h2>Worst cases</h2>\n<p>One case of each distinct way of failing, worst first.</p>\n",
        );
        for (id, svg) in traces {
            if let Some(c) = r.cases.iter().find(|c| &c.id == id) {
                h.push_str(&format!(
                    "<h3>{}</h3>\n<p>{}<br>replay: <code>{}</code></p>\n<figure>{}</figure>\n",
                    esc(&c.name()),
                    esc(&c.why()),
                    esc(&replay(c, report)),
                    svg
                ));
            }
        }
    }
}

/// How a case failed, for telling failures apart: its outcome, whether it
/// was as expected, the expectations it failed and how the run ended (the
/// ending's kind and, for an abort or guard, which one; no numbers).
fn failure_kind(c: &CaseRecord) -> (bool, Outcome, Vec<&str>, String) {
    let failed = c
        .result
        .expectations()
        .iter()
        .filter(|x| !x.passed)
        .map(|x| x.text.as_str())
        .collect();
    let ending = match c.result.ending() {
        Some(crate::model::outcome::Ending::Failed { reason, by }) => {
            // the reason's words without its numbers (a time, a force)
            let words: String = reason
                .split_whitespace()
                .filter(|w| !w.starts_with(|ch: char| ch.is_ascii_digit() || ch == '-'))
                .collect::<Vec<_>>()
                .join(" ");
            format!("{by:?} {words}")
        }
        Some(e) => format!("{:?}", std::mem::discriminant(e)),
        None => String::new(),
    };
    (c.as_expected, c.result.outcome, failed, ending)
}

/// The worst cases to show traces of (those that ran to an ending: no
/// errors or case timeouts, which have no trace to show), one per distinct
/// way of failing ([`failure_kind`]): not as expected first, then
/// divergences, then failures, most failed expectations first; ties by
/// plan order.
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
    let mut seen = Vec::new();
    let mut out = Vec::new();
    for (_, c) in v {
        let kind = failure_kind(c);
        if !seen.contains(&kind) {
            seen.push(kind);
            out.push(c);
            if out.len() == k {
                break;
            }
        }
    }
    out
}
