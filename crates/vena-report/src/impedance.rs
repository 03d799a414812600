//! The second channel under a trial's force: the tip's impedance over time (log scale), each
//! reading coloured by its verdict (blood red, tissue blue), on the force's time axis. Over-range
//! readings (the tip in air, a lead off) and a flashback detector's levels have no magnitude and
//! are not drawn; their verdicts are in the trial's events.

use plotters::coord::Shift;
use plotters::prelude::*;
use vena_store::{RecordedReading, Verdict};

use crate::ReportError;

/// Height of the impedance panel under a force figure, in px.
pub const PANEL_HEIGHT: u32 = 220;

/// The readings of a controller's log, as the record keeps them.
pub fn of_log(log: &vena_control::ControllerLog) -> Vec<RecordedReading> {
    log.confirmations
        .iter()
        .map(|c| RecordedReading {
            t_s: c.t,
            impedance_ohm: c.value.magnitude_ohm(),
            verdict: c.verdict,
        })
        .collect()
}

/// Whether `readings` have anything to draw (a magnitude).
pub fn drawable(readings: &[RecordedReading]) -> bool {
    readings
        .iter()
        .any(|r| r.impedance_ohm.is_some_and(|z| z > 0.0))
}

/// Draws the panel on `area`, time from 0 to `t_max` (s).
pub fn panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    readings: &[RecordedReading],
    t_max: f64,
) -> Result<(), ReportError> {
    let magnitudes = || {
        readings
            .iter()
            .filter_map(|r| r.impedance_ohm.filter(|z| *z > 0.0))
    };
    let lo = magnitudes().fold(f64::INFINITY, f64::min);
    let hi = magnitudes().fold(0.0f64, f64::max);
    if !lo.is_finite() {
        return Ok(());
    }
    let mut chart = ChartBuilder::on(area)
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_max, (lo * 0.8..hi * 1.25).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("tip impedance (ohm)")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (verdict, name, colour) in [
        (Verdict::Tissue, "impedance: tissue", BLUE),
        (Verdict::Blood, "impedance: blood", RED),
    ] {
        chart
            .draw_series(
                readings
                    .iter()
                    .filter(|r| r.verdict == verdict)
                    .filter_map(|r| r.impedance_ohm.filter(|z| *z > 0.0).map(|z| (r.t_s, z)))
                    .map(|p| Circle::new(p, 2, colour.filled())),
            )?
            .label(name)
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
