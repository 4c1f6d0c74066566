//! `run --plot`: force and position per axis over time, as one SVG (plotters).
//!
//! Two panels per translational axis of the compliance frame: the measured
//! force with its setpoint, and the tool position (frame axes, relative to
//! the frame's reference), with the phases as alternating bands and the
//! plant's force limit drawn where it fits the panel.

use super::Trace;
use crate::model::artifact::{CompiledTask, ExpectKind, Signal};
use crate::model::axis::VarKind;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A drawing that plotters could not make.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawError(pub String);

impl std::fmt::Display for DrawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "drawing: {}", self.0)
    }
}

impl crate::model::outcome::ExitStatus for DrawError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// Turn plotters' error into ours.
pub(crate) fn draw_error(e: impl std::fmt::Display) -> DrawError {
    DrawError(e.to_string())
}

const PHASE_COLORS: [RGBColor; 2] = [RGBColor(240, 240, 250), RGBColor(250, 245, 235)];
const THRESHOLD: RGBColor = RGBColor(0, 140, 60);
const ABORT: RGBColor = RGBColor(200, 0, 0);
const EVENT: RGBColor = RGBColor(120, 60, 160);

/// A scale for a panel's values so its ticks read at any size: SI value ×
/// factor in `unit` (forces N or mN, lengths mm or µm).
fn scale(force: bool, span: f64) -> (f64, &'static str) {
    match (force, span) {
        (true, s) if s < 0.1 => (1e3, "mN"),
        (true, _) => (1.0, "N"),
        (false, s) if s < 1e-4 => (1e6, "µm"),
        (false, _) => (1e3, "mm"),
    }
}

/// A tick label on an axis spanning `span`: as many decimals as the ticks'
/// step needs (about a tenth of the span), so neighbours never read alike
/// (`300.01`, `300.02`, not `300`, `300`), trailing zeros dropped; a value a
/// rounding away from zero reads `0`, not `-2.2e-16`.
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let step = (span.abs() / 10.0).max(1e-300);
    let decimals = (1.0 - step.log10().floor()).clamp(0.0, 15.0) as usize;
    let v = if v.abs() < 1e-9 * span.abs() { 0.0 } else { v };
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// Thresholds of a panel: the expectations' and the aborts' limits on this
/// axis's force or position (SI), with their text.
fn thresholds(task: &CompiledTask, var: VarKind, axis: usize) -> Vec<(f64, String, bool)> {
    let mut out = Vec::new();
    // a limit on this axis's signal (both signs of one on its magnitude)
    let mut add = |signal: &Signal, value: f64, text: &str, abort: bool| {
        if let Signal::Axis {
            var: v,
            axis: a,
            abs,
        } = signal
            && *v == var
            && *a == axis
        {
            out.push((value, text.to_string(), abort));
            if *abs {
                out.push((-value, text.to_string(), abort));
            }
        }
    };
    for e in &task.expectations {
        if let ExpectKind::Stat {
            signal,
            value,
            world: false,
            ..
        } = &e.kind
        {
            add(signal, *value, &e.text, false);
        }
    }
    for a in task.phases.iter().flat_map(|p| &p.aborts) {
        for (signal, _, value) in a.when.comparisons() {
            add(&signal, value, &a.text, true);
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
    out
}

/// Render the trace as SVG text: per translational axis of the compliance
/// frame, the measured force with its setpoint and the tool position, over
/// time; the phases as named bands; the plant's force limit, the
/// expectations' thresholds (green, dashed) and the aborts' (red, dashed)
/// where they fall in a panel; the run's events (and its ending) as marked
/// vertical lines; a legend per panel; ticks in a unit the values read in.
pub(crate) fn svg(trace: &Trace, task: &CompiledTask) -> Result<String, DrawError> {
    let force_limit = task.plant.limits.force();
    let mut out = String::new();
    {
        // below the panels: the frames' axes at each phase entry, and a
        // task with a path gets a top view of it
        let paths = task.phases.iter().any(|p| !p.paths.is_empty());
        let height = if paths { 1700 } else { 1250 };
        let root = SVGBackend::with_string(&mut out, (1100, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let root = root
            .titled(&format!("task `{}`", trace.task), ("sans-serif", 26))
            .map_err(draw_error)?;
        let (upper, lower) = root.split_vertically(960);
        let (strip, lower) = lower.split_vertically(250);
        let panels = upper.split_evenly((3, 2));
        frame_strip(&strip, trace)?;
        if paths {
            top_view(&lower, trace, task)?;
        }
        let t_end = trace.samples.last().map_or(1.0, |s| s.t).max(1e-3);
        // at most ~2000 points a series: a long run stays a small file
        let stride = trace.samples.len().div_ceil(2000).max(1);
        let points = || trace.samples.iter().step_by(stride);
        let axes = ["x", "y", "z"];
        let mut events: Vec<(f64, String)> = trace.events.clone();
        events.push((trace.sim_time, format!("{}", trace.ending)));
        for (k, area) in panels.iter().enumerate() {
            let axis = k / 2;
            let force = k % 2 == 0;
            let si = |s: &super::Sample| {
                if force {
                    s.wrench[axis]
                } else {
                    s.frame_position[axis]
                }
            };
            let (mut lo, mut hi) = trace
                .samples
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), s| {
                    let v = si(s);
                    let w = if force { s.setpoint_wrench[axis] } else { v };
                    (a.min(v).min(w), b.max(v).max(w))
                });
            if !(lo.is_finite() && hi.is_finite()) {
                (lo, hi) = (-1.0, 1.0);
            }
            let (factor, unit) = scale(force, (hi - lo).max(lo.abs()).max(hi.abs()));
            let (mut lo, mut hi) = (lo * factor, hi * factor);
            if hi - lo < 1e-9 {
                lo -= 1.0;
                hi += 1.0;
            }
            let pad = 0.08 * (hi - lo);
            let (lo, hi) = (lo - pad, hi + 2.0 * pad);
            let caption = if force {
                format!("f{} [{unit}] (frame)", axes[axis])
            } else {
                format!("{} [{unit}] (frame, from its reference)", axes[axis])
            };
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .margin_top(52)
                .x_label_area_size(50)
                .y_label_area_size(72)
                .build_cartesian_2d(0.0..t_end, lo..hi)
                .map_err(draw_error)?;
            chart
                .configure_mesh()
                .x_desc("t [s]")
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 16))
                .y_label_formatter(&|v| tick_label(*v, hi - lo))
                .x_label_formatter(&|v| tick_label(*v, t_end))
                .light_line_style(WHITE)
                .draw()
                .map_err(draw_error)?;
            // phase bands
            for (i, (_, t0)) in trace.entries.iter().enumerate() {
                let t1 = trace.entries.get(i + 1).map_or(t_end, |e| e.1);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(*t0, lo), (t1, hi)],
                        PHASE_COLORS[i % 2].filled(),
                    )))
                    .map_err(draw_error)?;
            }
            let mut legend: Vec<(&str, RGBColor, bool)> = Vec::new();
            chart
                .draw_series(LineSeries::new(
                    points().map(|s| (s.t, si(s) * factor)),
                    BLUE.stroke_width(2),
                ))
                .map_err(draw_error)?;
            legend.push((if force { "measured" } else { "position" }, BLUE, false));
            if force {
                chart
                    .draw_series(LineSeries::new(
                        points().map(|s| (s.t, s.setpoint_wrench[axis] * factor)),
                        &RED,
                    ))
                    .map_err(draw_error)?;
                legend.push(("setpoint", RED, false));
                let mut drawn = false;
                for lim in [force_limit, -force_limit] {
                    let l = lim * factor;
                    if l.is_finite() && l > lo && l < hi {
                        chart
                            .draw_series(LineSeries::new([(0.0, l), (t_end, l)], &BLACK))
                            .map_err(draw_error)?;
                        drawn = true;
                    }
                }
                if drawn {
                    legend.push(("plant limit", BLACK, false));
                }
            }
            // the labels inside the plot go where no other label is
            let mut labels = Labels::new(&chart);
            for (phase, t0) in &trace.entries {
                let name = trace.phases.get(*phase).cloned().unwrap_or_default();
                let (x, top) = chart.backend_coord(&(*t0, hi));
                let h = Labels::height(15);
                let spots: Vec<(i32, i32)> =
                    (0..2).map(|r| (x + 4, top + 3 + r * (h + 1))).collect();
                labels.place(name, &spots, 15, RGBColor(100, 100, 100));
            }
            // the expectations' and the aborts' thresholds on this signal
            let var = if force {
                VarKind::Wrench
            } else {
                VarKind::Position
            };
            let (mut exp_drawn, mut abort_drawn) = (false, false);
            for (v, text, abort) in thresholds(task, var, axis) {
                let y = v * factor;
                if !(y > lo && y < hi) {
                    continue;
                }
                let color = if abort { ABORT } else { THRESHOLD };
                let dashes = (0..40).map(|i| {
                    let a = t_end * i as f64 / 40.0;
                    PathElement::new([(a, y), (a + t_end / 80.0, y)], color.stroke_width(2))
                });
                chart.draw_series(dashes).map_err(draw_error)?;
                let first = if abort {
                    &mut abort_drawn
                } else {
                    &mut exp_drawn
                };
                if !*first {
                    legend.push((if abort { "abort" } else { "expectation" }, color, true));
                    *first = true;
                }
                let (_, py) = chart.backend_coord(&(0.0, y));
                let h = Labels::height(14);
                let spots: Vec<(i32, i32)> = [0.55, 0.3, 0.8, 0.08]
                    .iter()
                    .flat_map(|f| {
                        let (px, _) = chart.backend_coord(&(f * t_end, y));
                        [(px, py - h - 1), (px, py + 2)]
                    })
                    .collect();
                labels.place(text, &spots, 14, color);
            }
            // the run's events and its ending, labelled in the top panels
            for (t, what) in &events {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        [(*t, lo), (*t, hi)],
                        EVENT.stroke_width(1),
                    )))
                    .map_err(draw_error)?;
                if k < 2 {
                    let (px, bottom) = chart.backend_coord(&(*t, lo));
                    let (h, w) = (Labels::height(14), Labels::text_width(what, 14));
                    // right of the line, or left of it where the panel ends
                    let x = if px + 3 + w < labels.right {
                        px + 3
                    } else {
                        px - 3 - w
                    };
                    let spots: Vec<(i32, i32)> =
                        (0..4).map(|r| (x, bottom - 4 - h - r * (h + 1))).collect();
                    labels.place(what.clone(), &spots, 14, EVENT);
                }
            }
            labels.draw(area)?;
            // the caption and the legend, in a row above the plot
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            let base = area.get_base_pixel();
            let mut x = xr.start - base.0;
            let y = yr.start - base.1 - 14;
            area.draw(&Text::new(
                caption.as_str(),
                (x, y - 24),
                ("sans-serif", 19)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(draw_error)?;
            for (name, color, dashed) in legend {
                let style = color.stroke_width(2);
                if dashed {
                    for d in [0, 8, 16] {
                        area.draw(&PathElement::new([(x + d, y), (x + d + 5, y)], style))
                            .map_err(draw_error)?;
                    }
                } else {
                    area.draw(&PathElement::new([(x, y), (x + 20, y)], style))
                        .map_err(draw_error)?;
                }
                area.draw(&Text::new(
                    name,
                    (x + 25, y),
                    ("sans-serif", 15)
                        .into_font()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(draw_error)?;
                x += 25 + Labels::text_width(name, 15) + 18;
            }
        }
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}

/// A label placed: its text, top-left corner, font size, colour and box.
struct Placed {
    text: String,
    at: (i32, i32),
    size: u32,
    color: RGBColor,
    bounds: [i32; 4],
}

/// Labels placed inside a plot where no other is: each takes the first of
/// its candidate spots (top-left corners, backend pixels) whose box is
/// inside the plot and clear of every label placed before, or is left out
/// (a phase's name is also in the frame strip; a threshold's in the
/// verdict). Text boxes are estimated from the font size: a glyph is at
/// most 0.62 em wide in the sans-serif fonts browsers pick, and plotters
/// writes a size-`s` font at `s / 1.24` px.
struct Labels {
    placed: Vec<Placed>,
    left: i32,
    top: i32,
    right: i32,
    bottom: i32,
}

impl Labels {
    fn new<DB: DrawingBackend, CT: plotters::coord::CoordTranslate>(
        chart: &ChartContext<'_, DB, CT>,
    ) -> Labels {
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        Labels {
            placed: Vec::new(),
            left: xr.start,
            top: yr.start,
            right: xr.end,
            bottom: yr.end,
        }
    }

    fn px(size: u32) -> f64 {
        size as f64 / 1.24
    }

    fn text_width(text: &str, size: u32) -> i32 {
        (text.chars().count() as f64 * 0.62 * Self::px(size)).ceil() as i32
    }

    fn height(size: u32) -> i32 {
        (1.25 * Self::px(size)).ceil() as i32
    }

    /// Place `text` at the first free spot, if any.
    fn place(&mut self, text: String, spots: &[(i32, i32)], size: u32, color: RGBColor) {
        let (w, h) = (Self::text_width(&text, size), Self::height(size));
        for &(x, y) in spots {
            let b = [x, y, x + w, y + h];
            let inside =
                b[0] >= self.left && b[2] <= self.right && b[1] >= self.top && b[3] <= self.bottom;
            let clear = self.placed.iter().all(|p| {
                let o = p.bounds;
                b[2] <= o[0] || o[2] <= b[0] || b[3] <= o[1] || o[3] <= b[1]
            });
            if inside && clear {
                self.placed.push(Placed {
                    text,
                    at: (x, y),
                    size,
                    color,
                    bounds: b,
                });
                return;
            }
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawError> {
        let base = area.get_base_pixel();
        for p in &self.placed {
            area.draw(&Text::new(
                p.text.as_str(),
                (p.at.0 - base.0, p.at.1 - base.1),
                ("sans-serif", p.size)
                    .into_font()
                    .color(&p.color)
                    .pos(Pos::new(HPos::Left, VPos::Top)),
            ))
            .map_err(draw_error)?;
        }
        Ok(())
    }
}

/// The oblique view the frame glyphs are drawn in (matplotlib's default 3-D
/// view: azimuth −60°, elevation 30°): a world vector's screen right and up.
fn oblique(v: [f64; 3]) -> (f64, f64) {
    let (az, el) = ((-60f64).to_radians(), 30f64.to_radians());
    let right = [-az.sin(), az.cos(), 0.0];
    let up = [-el.sin() * az.cos(), -el.sin() * az.sin(), el.cos()];
    let dot = |a: [f64; 3]| a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
    (dot(right), dot(up))
}

/// Frame axes colours: x red, y green, z blue (the robotics convention).
const AXIS_COLORS: [RGBColor; 3] = [
    RGBColor(210, 30, 30),
    RGBColor(20, 150, 40),
    RGBColor(30, 60, 220),
];

/// A row of glyphs, one per phase visit (the first eight): the compliance
/// frame's axes in world at the phase's entry, drawn over the world's axes
/// (grey), with the axes at its exit dashed where the frame turned by more
/// than a degree. A frame upside down shows here, not in a trace.
fn frame_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    trace: &Trace,
) -> Result<(), DrawError> {
    let area = area
        .titled(
            "compliance frame axes in world at each phase entry (x red, y green, z blue; world grey; at the exit dashed)",
            ("sans-serif", 18),
        )
        .map_err(draw_error)?;
    let visits: Vec<_> = trace.entries.iter().zip(&trace.frames).take(8).collect();
    if visits.is_empty() {
        return Ok(());
    }
    let cells = area.split_evenly((1, visits.len().max(4)));
    for (((phase, t0), v), cell) in visits.into_iter().zip(cells.iter()) {
        let (w, h) = cell.dim_in_pixel();
        let (cx, cy) = (w as i32 / 2, h as i32 / 2 - 16);
        let len = (w.min(h) as f64 * 0.33).max(10.0);
        let at = |d: [f64; 3], k: f64| {
            let (u, y) = oblique(d);
            (cx + (k * len * u) as i32, cy - (k * len * y) as i32)
        };
        let turned = (0..3).any(|j| {
            let c: f64 = (0..3).map(|i| v.entry[j][i] * v.exit[j][i]).sum();
            c < 1f64.to_radians().cos()
        });
        for j in 0..3 {
            let mut e = [0.0; 3];
            e[j] = 1.0;
            cell.draw(&PathElement::new(
                [(cx, cy), at(e, 0.7)],
                RGBColor(170, 170, 170).stroke_width(1),
            ))
            .map_err(draw_error)?;
            cell.draw(&Text::new(
                ["X", "Y", "Z"][j],
                at(e, 0.78),
                ("sans-serif", 15)
                    .into_font()
                    .color(&RGBColor(150, 150, 150)),
            ))
            .map_err(draw_error)?;
        }
        for j in 0..3 {
            let color = AXIS_COLORS[j];
            if turned {
                let tip = at(v.exit[j], 1.0);
                for k in 0..8 {
                    let (a, b) = (k as f64 / 8.0, (k as f64 + 0.5) / 8.0);
                    let p = |s: f64| {
                        (
                            cx + ((tip.0 - cx) as f64 * s) as i32,
                            cy + ((tip.1 - cy) as f64 * s) as i32,
                        )
                    };
                    cell.draw(&PathElement::new(
                        [p(a), p(b)],
                        color.mix(0.6).stroke_width(2),
                    ))
                    .map_err(draw_error)?;
                }
            }
            cell.draw(&PathElement::new(
                [(cx, cy), at(v.entry[j], 1.0)],
                color.stroke_width(3),
            ))
            .map_err(draw_error)?;
            cell.draw(&Text::new(
                ["x", "y", "z"][j],
                at(v.entry[j], 1.12),
                ("sans-serif", 18).into_font().color(&color),
            ))
            .map_err(draw_error)?;
        }
        let name = trace.phases.get(*phase).cloned().unwrap_or_default();
        cell.draw(&Text::new(
            format!("{name} (t = {} s)", crate::model::text::fmt_num(*t0)),
            (cx, cy + (0.65 * len) as i32 + 18),
            ("sans-serif", 17)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw_error)?;
    }
    Ok(())
}

/// The top view (world x, y) of a task with a path: the tool tip's track and
/// each path phase's commanded path, placed where the phase began.
fn top_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    trace: &Trace,
    task: &CompiledTask,
) -> Result<(), DrawError> {
    let mm = |v: f64| v * 1e3;
    let track: Vec<(f64, f64)> = trace
        .samples
        .iter()
        .map(|s| (mm(s.position[0]), mm(s.position[1])))
        .collect();
    // each path phase's reference, from the tip where the phase was entered
    let mut refs: Vec<Vec<(f64, f64)>> = Vec::new();
    for (phase, t0) in &trace.entries {
        let p = &task.phases[*phase];
        let Some(path) = p.paths.first() else {
            continue;
        };
        let f = &task.frames[p.frame.0];
        if !matches!(f.axes_rule, crate::model::artifact::AxesRule::Fixed) {
            continue;
        }
        let Some(entry) = trace.samples.iter().find(|s| s.t >= *t0) else {
            continue;
        };
        let start = super::control::path_point(path, 0.0).0;
        let n = 200;
        let pts = (0..=n)
            .map(|i| {
                let (q, _) = super::control::path_point(path, path.length * i as f64 / n as f64);
                let d = [q[0] - start[0], q[1] - start[1]];
                // frame axes a0, a1 (columns of R) in world
                let (a0, a1) = (f.rotation[path.axes[0]], f.rotation[path.axes[1]]);
                let w = |c: usize| entry.position[c] + a0[c] * d[0] + a1[c] * d[1];
                (mm(w(0)), mm(w(1)))
            })
            .collect();
        refs.push(pts);
    }
    let all = track.iter().chain(refs.iter().flatten());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in all {
        (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Ok(());
    }
    // equal scales on both axes: the path's shape is true
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let half = 0.55 * (x1 - x0).max(y1 - y0).max(1e-3);
    let mut chart = ChartBuilder::on(area)
        .caption("top view: tool tip x, y [mm] (world)", ("sans-serif", 19))
        .margin(10)
        .x_label_area_size(50)
        .y_label_area_size(72)
        .build_cartesian_2d(
            (cx - 2.0 * half)..(cx + 2.0 * half),
            (cy - half)..(cy + half),
        )
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .x_desc("x [mm]")
        .y_desc("y [mm]")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| tick_label(*v, 4.0 * half))
        .y_label_formatter(&|v| tick_label(*v, 2.0 * half))
        .light_line_style(WHITE)
        .draw()
        .map_err(draw_error)?;
    for r in refs {
        chart
            .draw_series(LineSeries::new(r, RED.stroke_width(2)))
            .map_err(draw_error)?
            .label("commanded path")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
    }
    chart
        .draw_series(LineSeries::new(track, BLUE.stroke_width(1)))
        .map_err(draw_error)?
        .label("tool tip")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(draw_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::tick_label;

    #[test]
    fn neighbouring_ticks_never_read_alike() {
        // a door handle's z: 300 mm with µm noise; ticks 0.01 mm apart
        let ticks: Vec<String> = (0..6)
            .map(|i| tick_label(300.0 + 0.01 * i as f64, 0.06))
            .collect();
        assert_eq!(
            ticks,
            ["300", "300.01", "300.02", "300.03", "300.04", "300.05"]
        );
        // every step from 1e-6 to 1e6 over a span of ten steps
        for e in -6..=6 {
            let step = 10f64.powi(e);
            let labels: Vec<String> = (0..10)
                .map(|i| tick_label(1234.0 * step + i as f64 * step, 10.0 * step))
                .collect();
            let mut dedup = labels.clone();
            dedup.dedup();
            assert_eq!(labels, dedup, "step {step}");
        }
        // rounding noise at zero reads 0, and so does -0
        assert_eq!(tick_label(-2.220446049250313e-16, 1.0), "0");
        assert_eq!(tick_label(-0.0001, 1000.0), "0");
        assert_eq!(tick_label(2.5, 10.0), "2.5");
        assert_eq!(tick_label(250.0, 1000.0), "250");
    }
}
