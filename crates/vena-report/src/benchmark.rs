//! The figure of one labelled trace of `vena evaluate --traces --figures`: the force, the true
//! entries with their tolerance, and every detector's events.

use plotters::prelude::*;
use vena_lab::benchmark::{Benchmark, TraceDetection};
use vena_lab::labelled::LabelledTrace;

use crate::ReportError;
use crate::plot::{DISPLAY_COLUMNS, decimate, frame, legend};

/// Colours of the detectors' events, in order.
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// One trace's figure: the force, the true entries (green lines), each detector's events (a
/// row of dots below the force, one row per detector).
pub fn figure(
    trace: &LabelledTrace,
    detections: &[TraceDetection],
    b: &Benchmark,
) -> Result<String, ReportError> {
    let points: Vec<(f64, f64)> = trace.samples.iter().map(|s| (s.t_s, s.force_n)).collect();
    let (t0, t1) = (points[0].0, points[points.len() - 1].0);
    let t1 = if t1 > t0 { t1 } else { t0 + 1e-3 };
    let f_max = points.iter().map(|p| p.1).fold(0.05f64, f64::max) * 1.8; // room for the legend
    // The events' rows lie in a strip below the force, one row per detector.
    let floor = points.iter().map(|p| p.1).fold(0.0f64, f64::min);
    #[allow(clippy::cast_precision_loss)]
    let row_y = |k: usize| floor - 0.06 * f_max * (k + 1) as f64;
    let f_min = row_y(detections.len());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = frame(
            &root,
            &format!("{}: true entries and detector events", trace.name),
            t0..t1,
            f_min..f_max,
            "time (s)",
            "axial force (N)",
        )?;
        chart
            .draw_series(LineSeries::new(
                decimate(&points, DISPLAY_COLUMNS),
                BLACK.stroke_width(1),
            ))?
            .label("force")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK));
        let green = RGBColor(44, 160, 44);
        for (i, &l) in trace.entries_s.iter().enumerate() {
            let s = chart.draw_series(std::iter::once(PathElement::new(
                [(l, f_min), (l, f_max)],
                green.stroke_width(2),
            )))?;
            if i == 0 {
                s.label(format!("true entry (+{} ms)", b.tolerance_s * 1e3))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], green));
            }
            chart.draw_series(std::iter::once(Rectangle::new(
                [(l, f_min), (l + b.tolerance_s, f_max)],
                green.mix(0.15).filled(),
            )))?;
        }
        for (k, (d, score)) in detections.iter().zip(&b.detectors).enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let y = row_y(k);
            chart
                .draw_series(
                    d.events
                        .iter()
                        .map(|e| Circle::new((e.t_s, y), 5, colour.filled())),
                )?
                .label(format!("{} ({} events)", score.name, d.events.len()))
                .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present()?;
    }
    Ok(svg)
}
