//! The report's figures: force curves per condition (like the paper's Figs. 10a and 11-13), an
//! annotated recorded trial (like Fig. 15), imported traces with the default detector's event,
//! and the recorded cohort outcomes.

use std::collections::BTreeMap;

use plotters::prelude::*;
use vena_sim::{
    FeedProfile, InsertionConfig, InsertionOverrides, InsertionSummary, Profile, SensorModel,
    simulate,
};
use vena_store::{Store, TrialFilter, TrialKind, TrialOutcome};

use crate::ReportError;
use crate::plot::{DISPLAY_COLUMNS, decimate, draw_marks, force_svg, frame, legend};
use crate::text::{num, shown};

/// One figure: file stem, caption, SVG text, and the trial it draws, if one.
#[derive(Clone, Debug)]
pub struct Figure {
    /// The file stem (`fig15_trial`: written as `fig15_trial.svg` and `.png`).
    pub stem: &'static str,
    /// The caption, plain text.
    pub caption: String,
    /// The SVG document.
    pub svg: String,
    /// The trial it draws, if one.
    pub trial: Option<i64>,
}

/// The Ansys block's insertion at the reference condition, stages and ruptures marked.
pub fn fig10a(profile: &Profile) -> Result<Figure, ReportError> {
    let setup = profile.setup(&InsertionOverrides::default())?;
    let sc = &setup.scenario;
    let config = InsertionConfig {
        feed: FeedProfile::constant(-setup.approach, sc.vessel_centre_distance(), setup.speed),
        sensor: SensorModel {
            rate_hz: 1000.0,
            ..setup.sensor
        },
        seed: 1,
    };
    let ins = simulate(sc, &config);
    let summary = InsertionSummary::of(sc, &ins);
    Ok(Figure {
        stem: "fig10a_insertion",
        caption: "Fig. 10a, vena: the Ansys block at pitch 30 deg, roll 0, 10 mm/s; the peaks of the skin, the fat and the vessel".into(),
        svg: force_svg("paper-ansys: pitch 30 deg, roll 0 deg, 10 mm/s, 1 kHz", &ins.trace, &summary)?,
        trial: None,
    })
}

/// Noise-free force curves of the Ansys block for each value of one factor (Figs. 11-13).
pub fn conditions(
    profile: &Profile,
    stem: &'static str,
    factor: &str,
    values: &[f64],
) -> Result<Figure, ReportError> {
    let mut curves = Vec::new();
    for &v in values {
        let o = vena_sim::table2::row_overrides(
            match factor {
                "pitch" => vena_sim::table2::Factor::Pitch,
                "speed" => vena_sim::table2::Factor::Speed,
                _ => vena_sim::table2::Factor::Roll,
            },
            v,
        );
        let setup = profile.setup(&o)?;
        let sc = &setup.scenario;
        let config = InsertionConfig {
            feed: FeedProfile::constant(0.0, sc.vessel_centre_distance(), setup.speed),
            sensor: SensorModel::ideal(1000.0),
            seed: 1,
        };
        let ins = simulate(sc, &config);
        // Against the tip's depth, so the conditions compare.
        let pts: Vec<(f64, f64)> = ins
            .trace
            .iter()
            .map(|s| (s.depth * 1e3, s.true_axial))
            .collect();
        let unit = if factor == "speed" { "mm/s" } else { "deg" };
        curves.push((format!("{factor} {} {unit}", num(v)), pts));
    }
    let title =
        format!("paper-ansys: force against depth for each {factor} (Table 2's conditions)");
    let svg = lines_svg(&title, "tip depth (mm)", "axial force (N)", &curves)?;
    let fig = match factor {
        "pitch" => "Fig. 11",
        "speed" => "Fig. 12",
        _ => "Fig. 13",
    };
    Ok(Figure {
        stem,
        caption: format!(
            "{fig}, vena: the force for each {factor}, noise-free, against the tip's depth"
        ),
        svg,
        trial: None,
    })
}

fn lines_svg(
    title: &str,
    x: &str,
    y: &str,
    curves: &[(String, Vec<(f64, f64)>)],
) -> Result<String, ReportError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let x_max = curves
            .iter()
            .flat_map(|c| c.1.iter().map(|p| p.0))
            .fold(0.1f64, f64::max);
        let y_max = curves
            .iter()
            .flat_map(|c| c.1.iter().map(|p| p.1))
            .fold(0.1f64, f64::max)
            * 1.1;
        let mut chart = frame(&root, title, 0.0..x_max, 0.0..y_max, x, y)?;
        for (i, (name, pts)) in curves.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present()?;
    }
    Ok(svg)
}

/// A recorded force over time (one series named `series`), with `marks` (time, force, label),
/// and the confirmation channel's `readings` under it when it has any.
fn recorded_svg(
    title: &str,
    samples: &[vena_store::RecordedSample],
    series: &str,
    marks: &[(f64, f64, String)],
    readings: &[vena_store::RecordedReading],
) -> Result<String, ReportError> {
    let with_impedance = crate::impedance::drawable(readings);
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
        let t_max = samples.last().map_or(1.0, |s| s.t_s).max(1e-3);
        if with_impedance {
            crate::impedance::panel(&below, readings, t_max)?;
        }
        let f_max = samples.iter().map(|s| s.fz_n).fold(0.1f64, f64::max) * 1.25;
        let f_min = samples.iter().map(|s| s.fz_n).fold(0.0f64, f64::min) * 1.2 - 0.01;
        let mut chart = frame(
            &root,
            title,
            0.0..t_max,
            f_min..f_max,
            "time (s)",
            "axial force (N)",
        )?;
        let line: Vec<(f64, f64)> = samples.iter().map(|s| (s.t_s, s.fz_n)).collect();
        chart
            .draw_series(LineSeries::new(
                decimate(&line, DISPLAY_COLUMNS),
                BLUE.stroke_width(2),
            ))?
            .label(series)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        draw_marks(&mut chart, marks, f_max)?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        whole.present()?;
    }
    Ok(svg)
}

/// The newest complete `vena run` trial, annotated (Fig. 15).
pub fn recorded_trial(store: &Store) -> Result<Option<Figure>, ReportError> {
    let Some(row) = store
        .list(&TrialFilter::of_kind(TrialKind::Run))?
        .into_iter()
        .find(|r| r.status == vena_store::TrialStatus::Complete)
    else {
        return Ok(None);
    };
    let mut figure = annotated(store, &row)?;
    figure.caption = format!(
        "Fig. 15, vena: recorded trial {} with the peak (A), the detection (B) and the stop (C)",
        row.id
    );
    Ok(Some(figure))
}

/// Trial `id`'s figure, as the report draws it and the console's trial details show it: an
/// imported trace with the default detector's event, any other trial annotated like Fig. 15
/// (the peak, the detection and the stop).
///
/// # Errors
/// [`ReportError`]: no such trial, or its samples cannot be read or drawn.
pub fn trial_figure(store: &Store, id: i64) -> Result<Figure, ReportError> {
    let row = store.show(id)?.row;
    if row.kind == TrialKind::Import {
        imported(store, &row, "imported")
    } else {
        annotated(store, &row)
    }
}

/// A recorded trial's force over time with its peak (A), detection (B) and stop (C).
fn annotated(store: &Store, row: &vena_store::TrialRow) -> Result<Figure, ReportError> {
    let summary = store.show(row.id)?;
    let samples = store.samples(row.id)?;
    let title = format!(
        "trial {} ({}): {}",
        row.id,
        shown(row.profile.as_deref().unwrap_or("?")),
        row.outcome.map_or("?", TrialOutcome::as_str)
    );
    let force_at = |t: f64| {
        samples
            .iter()
            .min_by(|a, b| (a.t_s - t).abs().total_cmp(&(b.t_s - t).abs()))
            .map_or(0.0, |s| s.fz_n)
    };
    let mut marks: Vec<(f64, f64, String)> = Vec::new();
    if let Some(m) = &summary.metrics
        && let (Some(f), Some(t)) = (m.peak_force_n, m.peak_t_s)
    {
        marks.push((t, f, format!("A peak {f:.3} N at {t:.3} s")));
    }
    for e in &summary.events {
        let label = match e {
            vena_store::Event::Detection { .. } => "B detected",
            vena_store::Event::Rest { .. } => "C stopped",
            _ => continue,
        };
        let t = e.t_s();
        marks.push((t, force_at(t), format!("{label} {t:.3} s")));
    }
    let readings = store.readings(row.id)?;
    let svg = recorded_svg(&title, &samples, "Fz (axial), recorded", &marks, &readings)
        .map_err(|e| e.context(format!("cannot draw trial {}", row.id)))?;
    Ok(Figure {
        stem: "fig15_trial",
        caption: format!(
            "Recorded trial {} with the peak (A), the detection (B) and the stop (C)",
            row.id
        ),
        svg,
        trial: Some(row.id),
    })
}

/// The newest imported traces (at most three), with the default detector's event marked.
pub fn imported_traces(store: &Store) -> Result<Vec<Figure>, ReportError> {
    const STEMS: [&str; 3] = ["imported_1", "imported_2", "imported_3"];
    let rows = store.list(&TrialFilter::of_kind(TrialKind::Import))?;
    rows.iter()
        .zip(STEMS)
        .map(|(row, stem)| imported(store, row, stem))
        .collect()
}

/// An imported trace with the default detector's event marked.
fn imported(
    store: &Store,
    row: &vena_store::TrialRow,
    stem: &'static str,
) -> Result<Figure, ReportError> {
    let samples = store.samples(row.id)?;
    let forces: Vec<vena_detect::ForceSample> = samples
        .iter()
        .map(|s| match s.depth_mm {
            Some(d) => vena_detect::ForceSample::with_depth(s.t_s, s.fz_n, d * 1e-3),
            None => vena_detect::ForceSample::new(s.t_s, s.fz_n),
        })
        .collect();
    let mut detector =
        vena_detect::DetectorKind::DEFAULT.build(&vena_detect::DetectorConfig::default())?;
    let event = vena_detect::run_detector(&mut detector, &forces)
        .into_iter()
        .next();
    let label = shown(row.label.as_deref().unwrap_or_default()).into_owned();
    let marks: Vec<(f64, f64, String)> = event
        .iter()
        .flat_map(|e| {
            [
                (
                    e.peak_t_s,
                    e.peak_force_n,
                    format!("peak {:.3} N", e.peak_force_n),
                ),
                (
                    e.t_s,
                    e.force_n,
                    format!("entry detected {:.3} s ({:.0}% drop)", e.t_s, e.drop_pct),
                ),
            ]
        })
        .collect();
    let title = format!("imported trace {} ({})", row.id, label);
    let svg = recorded_svg(&title, &samples, "force, imported", &marks, &[])
        .map_err(|e| e.context(format!("cannot draw trial {} ({label})", row.id)))?;
    Ok(Figure {
        stem,
        caption: format!(
            "Imported trace {} ({label}), with vena's default detector: {}",
            row.id,
            event.map_or("no entry detected".to_string(), |e| format!(
                "entry at {:.3} s",
                e.t_s
            ))
        ),
        svg,
        trial: Some(row.id),
    })
}

/// Outcomes of the recorded cohort attempts.
pub fn cohort_outcomes(store: &Store) -> Result<BTreeMap<String, usize>, ReportError> {
    let mut m = BTreeMap::new();
    for r in store.list(&TrialFilter::of_kind(TrialKind::Cohort))? {
        *m.entry(
            r.outcome
                .map_or("interrupted", TrialOutcome::as_str)
                .to_string(),
        )
        .or_insert(0) += 1;
    }
    Ok(m)
}

/// The cohort's outcomes as bars, each centred on its labelled tick, its count above it.
pub fn outcome_bars(outcomes: &BTreeMap<String, usize>) -> Result<Figure, ReportError> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let max = outcomes.values().copied().max().unwrap_or(1) as f64 * 1.15;
        // Bar i spans [i + 0.15, i + 0.85]: its centre, i + 0.5, is where its name goes.
        let mut chart = ChartBuilder::on(&root)
            .caption("recorded cohort attempts by outcome", ("sans-serif", 18))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..outcomes.len().max(1) as f64, 0.0..max)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_label_formatter(&|y| format!("{y:.0}"))
            .x_desc("outcome")
            .y_desc("attempts")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        chart.draw_series(outcomes.values().enumerate().map(|(i, &n)| {
            Rectangle::new(
                [(i as f64 + 0.15, 0.0), (i as f64 + 0.85, n as f64)],
                BLUE.mix(0.6).filled(),
            )
        }))?;
        let centred = |v| {
            ("sans-serif", 16)
                .into_font()
                .into_text_style(&root)
                .pos(Pos::new(HPos::Center, v))
        };
        chart.draw_series(outcomes.values().enumerate().map(|(i, &n)| {
            Text::new(
                n.to_string(),
                (i as f64 + 0.5, n as f64 + 0.02 * max),
                centred(VPos::Bottom),
            )
        }))?;
        // The ticks' labels, under the axis at each bar's centre.
        for (i, name) in outcomes.keys().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
            root.draw(&PathElement::new(vec![(x, y), (x, y + 5)], BLACK))?;
            root.draw(&Text::new(
                shown(name).into_owned(),
                (x, y + 8),
                centred(VPos::Top),
            ))?;
        }
        root.present()?;
    }
    Ok(Figure {
        stem: "cohort_outcomes",
        caption: "Outcomes of the recorded cohort attempts".into(),
        svg,
        trial: None,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use std::collections::BTreeMap;

    /// The numbers of attribute `name` in an SVG element's text.
    fn attr(element: &str, name: &str) -> Option<f64> {
        let at = element.find(&format!(" {name}=\""))? + name.len() + 3;
        element[at..].split('"').next()?.parse().ok()
    }

    #[test]
    fn each_outcome_bar_is_centred_on_its_labelled_tick() {
        let outcomes: BTreeMap<String, usize> = [("back_wall", 3), ("miss", 7), ("success", 40)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        let svg = super::outcome_bars(&outcomes).unwrap().svg;
        let bars: Vec<(f64, f64)> = svg
            .split("<rect")
            .skip(1)
            .filter(|e| e.contains("fill=\"#0000FF\""))
            .map(|e| (attr(e, "x").unwrap(), attr(e, "width").unwrap()))
            .collect();
        assert_eq!(bars.len(), 3, "{svg}");
        for (name, (x, width)) in outcomes.keys().zip(&bars) {
            // The tick's label: a text element holding the name, centred at its x.
            let label = svg
                .split("<text")
                .find(|e| {
                    e.split_once('>')
                        .and_then(|(_, rest)| rest.split_once("</text>"))
                        .is_some_and(|(content, _)| content.trim() == name)
                })
                .unwrap_or_else(|| panic!("no tick label {name}: {svg}"));
            let label_x = attr(label, "x").unwrap();
            assert!(label.contains("text-anchor=\"middle\""), "{label}");
            let centre = x + width / 2.0;
            assert!(
                (centre - label_x).abs() <= 2.0,
                "{name}: bar at {centre}, tick at {label_x}"
            );
        }
    }
}
