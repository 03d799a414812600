//! Figures as SVG: the frame and marks they share, the force of an insertion over time, stages
//! shaded and peaks marked (like the paper's Fig. 10a), and a closed-loop trial's, phases
//! shaded (like Fig. 15).

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use vena_sim::{InsertionSummary, Stage, TraceSample};

use crate::ReportError;
use crate::text::Num;

/// The chart every figure draws on: f64 by f64.
pub type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A titled chart over `x` by `y` on `root`, its axes labelled `x_desc` and `y_desc`.
pub fn frame<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, 'b>, ReportError> {
    let (x_start, x_end, y_start, y_end) = (x.start, x.end, y.start, y.end);
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)?;
    // Tick values as a person reads them: a tick at zero computed as -1e-17 is 0, not -0.0.
    let x_span = (x_end - x_start).abs();
    let y_span = (y_end - y_start).abs();
    let x_label = move |v: &f64| axis_label(*v, x_span);
    let y_label = move |v: &f64| axis_label(*v, y_span);
    chart
        .configure_mesh()
        .x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    Ok(chart)
}

/// Columns a line is decimated to for display: more than the plot's pixels (960 px wide).
pub const DISPLAY_COLUMNS: usize = 1000;

/// A line's points (in order of x) as drawn `columns` wide: in each column of x, its lowest and
/// its highest point, in their order, so every peak and every drop stays as drawn and the figure
/// stays small however long the trace (the store keeps every sample). A line of at most two
/// points per column is kept whole.
pub fn decimate(points: &[(f64, f64)], columns: usize) -> Vec<(f64, f64)> {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return Vec::new();
    };
    let span = last.0 - first.0;
    if points.len() <= 2 * columns || !(span > 0.0) {
        return points.to_vec();
    }
    let column = |x: f64| (((x - first.0) / span * columns as f64) as usize).min(columns - 1);
    let mut out = Vec::with_capacity(2 * columns + 2);
    let mut current = column(first.0);
    let (mut lo, mut hi) = (0usize, 0usize);
    let push = |lo: usize, hi: usize, out: &mut Vec<(f64, f64)>| {
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(points[a]);
        if b != a {
            out.push(points[b]);
        }
    };
    for (i, p) in points.iter().enumerate() {
        let c = column(p.0);
        if c != current {
            push(lo, hi, &mut out);
            current = c;
            lo = i;
            hi = i;
        }
        if p.1 < points[lo].1 {
            lo = i;
        }
        if p.1 > points[hi].1 {
            hi = i;
        }
    }
    push(lo, hi, &mut out);
    out
}

/// A tick label: `v` as [`Num`] reads it, zero when it is within a billionth of the axis' span.
fn axis_label(v: f64, span: f64) -> String {
    if v.abs() <= span * 1e-9 {
        "0".into()
    } else {
        Num(v).to_string()
    }
}

/// Draws the series' legend at `position`.
pub fn legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    position: SeriesLabelPosition,
) -> Result<(), ReportError> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Red dots at (t, force) with their labels stacked above (peak, detection, stop ...).
pub fn draw_marks(
    chart: &mut Chart<'_, '_>,
    marks: &[(f64, f64, String)],
    f_max: f64,
) -> Result<(), ReportError> {
    chart.draw_series(
        marks
            .iter()
            .map(|(t, f, _)| Circle::new((*t, *f), 5, RED.filled())),
    )?;
    chart.draw_series(marks.iter().enumerate().map(|(i, (t, f, label))| {
        let dy = (0.04 + 0.05 * i as f64) * f_max;
        Text::new(label.clone(), (*t, *f + dy), ("sans-serif", 14).into_font())
    }))?;
    Ok(())
}

/// Colour of a stage's shading.
fn stage_colour(stage: Stage) -> Option<RGBColor> {
    match stage {
        Stage::Elastic => Some(RGBColor(255, 196, 120)),
        Stage::Cutting => Some(RGBColor(150, 190, 255)),
        Stage::Lumen => Some(RGBColor(255, 140, 140)),
        Stage::Withdrawal => Some(RGBColor(200, 200, 200)),
        Stage::Approach | Stage::Rest => None,
    }
}

/// Contiguous runs of one stage: (start t, end t, stage).
fn stage_spans(trace: &[TraceSample]) -> Vec<(f64, f64, Stage)> {
    let mut spans: Vec<(f64, f64, Stage)> = Vec::new();
    for s in trace {
        match spans.last_mut() {
            Some(last) if last.2 == s.stage => last.1 = s.t,
            _ => {
                if let Some(last) = spans.last_mut() {
                    last.1 = s.t;
                }
                spans.push((s.t, s.t, s.stage));
            }
        }
    }
    spans
}

/// The force plot of one insertion as an SVG document.
pub fn force_svg(
    title: &str,
    trace: &[TraceSample],
    summary: &InsertionSummary,
) -> Result<String, ReportError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let t_max = trace.last().map_or(1.0, |s| s.t).max(1e-3);
        let f_max = trace
            .iter()
            .flat_map(|s| [s.wrench.force[2], s.true_axial])
            .fold(0.1f64, f64::max)
            * 1.15;
        let f_min = trace
            .iter()
            .flat_map(|s| [s.wrench.force[0], s.wrench.force[1], s.wrench.force[2]])
            .fold(0.0f64, f64::min)
            .min(-0.02 * f_max)
            * 1.15;
        let mut chart = frame(
            &root,
            title,
            0.0..t_max,
            f_min..f_max,
            "time (s)",
            "force (N)",
        )?;
        for (a, b, stage) in stage_spans(trace) {
            if let Some(c) = stage_colour(stage) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, f_min), (b, f_max)],
                    c.mix(0.25).filled(),
                )))?;
            }
        }
        for (i, name, colour) in [
            (0usize, "Fx", GREEN),
            (1, "Fy", MAGENTA),
            (2, "Fz (axial)", BLUE),
        ] {
            let width = if i == 2 { 2 } else { 1 };
            chart
                .draw_series(LineSeries::new(
                    trace.iter().map(|s| (s.t, s.wrench.force[i])),
                    colour.stroke_width(width),
                ))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(width))
                });
        }
        chart
            .draw_series(LineSeries::new(
                trace.iter().map(|s| (s.t, s.true_axial)),
                BLACK.mix(0.5).stroke_width(1),
            ))?
            .label("axial, noise-free")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        let marks: Vec<(f64, f64, String)> = summary
            .ruptures
            .iter()
            .map(|r| {
                (
                    r.t_s,
                    r.force_n,
                    format!("{} {:.3} N", r.surface_name, r.force_n),
                )
            })
            .collect();
        chart.draw_series(
            marks
                .iter()
                .map(|(t, f, _)| Circle::new((*t, *f), 5, RED.filled())),
        )?;
        chart.draw_series(marks.iter().map(|(t, f, label)| {
            Text::new(
                label.clone(),
                (*t, *f + 0.03 * f_max),
                ("sans-serif", 14).into_font(),
            )
        }))?;
        if let Some(t) = summary.entry_time_s {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(t, f_min), (t, f_max)],
                    RED.mix(0.6).stroke_width(1),
                )))?
                .label(format!("lumen entry, drop {:.1}%", summary.drop_pct))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.mix(0.6)));
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        // Stage legend, as text along the top.
        let legend = "shading: elastic (orange), cutting (blue), lumen (red)";
        root.draw(&Text::new(
            legend,
            (600, 62),
            ("sans-serif", 13).into_font(),
        ))?;
        root.present()?;
    }
    Ok(svg)
}

/// Colour of a controller phase's shading.
fn phase_colour(phase: vena_control::Phase) -> Option<RGBColor> {
    use vena_control::Phase;
    match phase {
        Phase::Approach => Some(RGBColor(220, 220, 220)),
        Phase::Insertion => Some(RGBColor(150, 190, 255)),
        Phase::Confirming | Phase::Advance | Phase::Stopping => Some(RGBColor(255, 196, 120)),
        Phase::Hold => Some(RGBColor(255, 140, 140)),
        Phase::Withdraw => Some(RGBColor(200, 200, 200)),
        Phase::Redirect => Some(RGBColor(200, 160, 255)),
        Phase::Positioning | Phase::Tare | Phase::Done | Phase::Aborted => None,
    }
}

/// The force of a closed-loop trial over time, phases shaded, with the peak (A), the detection
/// (B) and the stop (C) marked, like the paper's Fig. 15.
///
/// With a confirmation channel, the tip's impedance is drawn under it, on the same time axis
/// ([`crate::impedance`]).
pub fn run_svg(title: &str, log: &vena_control::ControllerLog) -> Result<String, ReportError> {
    let samples = &log.samples;
    let readings = crate::impedance::of_log(log);
    let with_impedance = crate::impedance::drawable(&readings);
    let height = 540
        + if with_impedance {
            crate::impedance::PANEL_HEIGHT
        } else {
            0
        };
    let mut svg = String::new();
    {
        let whole = SVGBackend::with_string(&mut svg, (960, height)).into_drawing_area();
        whole.fill(&WHITE)?;
        let (root, below) = whole.split_vertically(540);
        let t_max = samples.last().map_or(1.0, |s| s.t).max(1e-3);
        if with_impedance {
            crate::impedance::panel(&below, &readings, t_max)?;
        }
        let f_max = samples.iter().map(|s| s.axial).fold(0.1f64, f64::max) * 1.2;
        let f_min = samples
            .iter()
            .map(|s| s.axial)
            .fold(0.0f64, f64::min)
            .min(-0.02 * f_max)
            * 1.2;
        let mut chart = frame(
            &root,
            title,
            0.0..t_max,
            f_min..f_max,
            "time (s)",
            "axial force (N)",
        )?;
        let mut spans: Vec<(f64, f64, vena_control::Phase)> = Vec::new();
        for s in samples {
            match spans.last_mut() {
                Some(last) if last.2 == s.phase => last.1 = s.t,
                _ => {
                    if let Some(last) = spans.last_mut() {
                        last.1 = s.t;
                    }
                    spans.push((s.t, s.t, s.phase));
                }
            }
        }
        for (a, b, phase) in spans {
            if let Some(c) = phase_colour(phase) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, f_min), (b, f_max)],
                    c.mix(0.25).filled(),
                )))?;
            }
        }
        let line: Vec<(f64, f64)> = samples.iter().map(|s| (s.t, s.axial)).collect();
        chart
            .draw_series(LineSeries::new(
                decimate(&line, DISPLAY_COLUMNS),
                BLUE.stroke_width(2),
            ))?
            .label("Fz (axial), as sampled")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        let force_at = |t: f64| {
            samples
                .iter()
                .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
                .map_or(0.0, |s| s.axial)
        };
        let mut marks: Vec<(f64, f64, String)> = Vec::new();
        if let Some(vena_control::Peak { force: f, t }) = log.peak() {
            marks.push((t, f, format!("A peak {f:.3} N, {t:.3} s")));
        }
        if let Some(t) = log.detection.map(|e| e.t_s) {
            marks.push((t, force_at(t), format!("B detected {t:.3} s")));
        }
        if let Some(t) = log.rest.map(|r| r.t) {
            marks.push((t, force_at(t), format!("C stopped {t:.3} s")));
        }
        draw_marks(&mut chart, &marks, f_max)?;
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        let legend = "shading: approach (grey), insertion (blue), stopping (orange), hold (red)";
        root.draw(&Text::new(
            legend,
            (480, 62),
            ("sans-serif", 13).into_font(),
        ))?;
        whole.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::decimate;

    #[test]
    fn decimation_keeps_each_columns_extremes_in_order() {
        let points: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (f64::from(i) * 1e-3, (f64::from(i) * 0.37).sin()))
            .collect();
        let d = decimate(&points, 1000);
        assert!(d.len() <= 2000, "{}", d.len());
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0), "in order");
        let max = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert_eq!(max(&d), max(&points));
        assert_eq!(min(&d), min(&points));
        // A spike of one sample survives.
        let mut spiky = points.clone();
        spiky[54_321].1 = 9.0;
        assert!(decimate(&spiky, 1000).contains(&spiky[54_321]));
        // Short lines are kept whole.
        assert_eq!(decimate(&points[..1500], 1000), points[..1500].to_vec());
    }
}
