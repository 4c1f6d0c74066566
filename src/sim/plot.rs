//! `run --plot`: force and position per axis over time, as one SVG (plotters).
//!
//! Two panels per translational axis of the compliance frame: the measured
//! force with its setpoint, and the tool position (frame axes, relative to
//! the frame's reference), with the phases as alternating bands and the
//! plant's force limit drawn where it fits the panel.

use super::Trace;
use plotters::prelude::*;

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

/// Render the trace as SVG text.
pub(crate) fn svg(trace: &Trace, force_limit: f64) -> Result<String, DrawError> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (1000, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let root = root
            .titled(&format!("task `{}`", trace.task), ("sans-serif", 20))
            .map_err(draw_error)?;
        let panels = root.split_evenly((3, 2));
        let t_end = trace.samples.last().map_or(1.0, |s| s.t).max(1e-3);
        // at most ~2000 points a series: a long run stays a small file
        let stride = trace.samples.len().div_ceil(2000).max(1);
        let points = || trace.samples.iter().step_by(stride);
        let axes = ["x", "y", "z"];
        for (k, area) in panels.iter().enumerate() {
            let axis = k / 2;
            let force = k % 2 == 0;
            let value = |s: &super::Sample| {
                if force {
                    s.wrench[axis]
                } else {
                    s.frame_position[axis] * 1e3
                }
            };
            let (mut lo, mut hi) = trace
                .samples
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), s| {
                    let v = value(s);
                    let w = if force { s.setpoint_wrench[axis] } else { v };
                    (a.min(v).min(w), b.max(v).max(w))
                });
            if !(lo.is_finite() && hi.is_finite()) || hi - lo < 1e-9 {
                lo -= 1.0;
                hi += 1.0;
            }
            let pad = 0.05 * (hi - lo);
            let (lo, hi) = (lo - pad, hi + pad);
            let caption = if force {
                format!("f{} [N]", axes[axis])
            } else {
                format!("{} [mm]", axes[axis])
            };
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(24)
                .y_label_area_size(48)
                .build_cartesian_2d(0.0..t_end, lo..hi)
                .map_err(draw_error)?;
            chart
                .configure_mesh()
                .x_desc("t [s]")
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
            chart
                .draw_series(LineSeries::new(points().map(|s| (s.t, value(s))), &BLUE))
                .map_err(draw_error)?;
            if force {
                chart
                    .draw_series(LineSeries::new(
                        points().map(|s| (s.t, s.setpoint_wrench[axis])),
                        &RED,
                    ))
                    .map_err(draw_error)?;
                for lim in [force_limit, -force_limit] {
                    if lim.is_finite() && lim > lo && lim < hi {
                        chart
                            .draw_series(LineSeries::new([(0.0, lim), (t_end, lim)], &BLACK))
                            .map_err(draw_error)?;
                    }
                }
            }
        }
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}
