//! `vena report`: a self-contained HTML report with the paper-style figures (embedded as SVG),
//! each figure also written as SVG and PNG files.
//!
//! Figures: force curves per condition (like the paper's Figs. 10a and 11-13), an annotated
//! recorded trial (like Fig. 15), Table 2 paper vs vena, and the recorded cohort outcomes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;

use plotters::prelude::*;
use vena_sim::table2::{Columns, run_table};
use vena_sim::{
    FeedProfile, InsertionConfig, InsertionOverrides, InsertionSummary, Profile, SensorModel,
    simulate,
};
use vena_store::{Store, TrialFilter, TrialKind, TrialOutcome};

use crate::cli::ReportArgs;
use crate::output::{check_output_dir, num, shown, write_folder_atomic};
use crate::plot::{DISPLAY_COLUMNS, decimate, draw_marks, force_svg, frame, legend};

use super::trials::{open_for_reading, store_error};

/// One figure: file stem, caption, SVG text, and the trial it draws, if one.
struct Figure {
    stem: &'static str,
    caption: String,
    svg: String,
    trial: Option<i64>,
}

/// Runs `vena report`.
pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    let store = open_for_reading(&args.db)?;
    check_output_dir(&args.out, crate::cli::REPORT_OUT)?;
    let ansys = Profile::load("paper-ansys")?;
    let mut figures = vec![fig10a(&ansys)?];
    for (stem, factor, values) in [
        ("fig11_pitch", "pitch", [10.0, 20.0, 30.0].as_slice()),
        ("fig12_speed", "speed", [5.0, 10.0, 15.0, 20.0].as_slice()),
        (
            "fig13_roll",
            "roll",
            [0.0, 45.0, 90.0, 135.0, 180.0].as_slice(),
        ),
    ] {
        figures.push(conditions(&ansys, stem, factor, values)?);
    }
    if let Some(f) = recorded_trial(&store)? {
        figures.push(f);
    }
    figures.extend(imported_traces(&store)?);
    let outcomes = cohort_outcomes(&store)?;
    if !outcomes.is_empty() {
        figures.push(outcome_bars(&outcomes)?);
    }
    let table2 = table2_html(&ansys)?;
    let mut fontdb = resvg::usvg::fontdb::Database::new();
    fontdb.load_system_fonts();
    // plotters writes "sans-serif"; map it to a font most systems have.
    for family in ["DejaVu Sans", "Liberation Sans", "Arial", "Helvetica"] {
        if fontdb
            .faces()
            .any(|f| f.families.iter().any(|(n, _)| n == family))
        {
            fontdb.set_sans_serif_family(family);
            break;
        }
    }
    let fontdb = std::sync::Arc::new(fontdb);
    // Everything is drawn first, then written whole or not at all: report.html last.
    let mut files = Vec::with_capacity(2 * figures.len() + 1);
    for f in &figures {
        let png = to_png(&f.svg, &fontdb).with_context(|| match f.trial {
            Some(id) => format!("cannot draw trial {id} ({})", f.stem),
            None => format!("cannot draw figure {}", f.stem),
        })?;
        files.push((format!("{}.svg", f.stem), f.svg.clone().into_bytes()));
        files.push((format!("{}.png", f.stem), png));
    }
    let html = page(&figures, &table2, &outcomes, &args.db);
    files.push(("report.html".to_string(), html.into_bytes()));
    write_folder_atomic(&args.out, crate::cli::REPORT_OUT, &files)?;
    let index = args.out.join("report.html");
    outln!(
        "wrote {} with {} figures (each also as SVG and PNG in {})",
        crate::paths::display(&index),
        figures.len(),
        crate::paths::display(&args.out)
    )?;
    Ok(())
}

/// Renders an SVG to PNG with the system's fonts (text is skipped where none is found).
fn to_png(
    svg: &str,
    fontdb: &std::sync::Arc<resvg::usvg::fontdb::Database>,
) -> anyhow::Result<Vec<u8>> {
    let options = resvg::usvg::Options {
        fontdb: fontdb.clone(),
        ..resvg::usvg::Options::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &options)?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| anyhow::anyhow!("empty figure"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap.encode_png()?)
}

/// The Ansys block's insertion at the reference condition, stages and ruptures marked.
fn fig10a(profile: &Profile) -> anyhow::Result<Figure> {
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
fn conditions(
    profile: &Profile,
    stem: &'static str,
    factor: &str,
    values: &[f64],
) -> anyhow::Result<Figure> {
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
        curves.push((format!("{factor} {} {unit}", crate::output::num(v)), pts));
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
) -> anyhow::Result<String> {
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

/// A recorded force over time (one series named `series`), with `marks` (time, force, label).
fn recorded_svg(
    title: &str,
    samples: &[vena_store::RecordedSample],
    series: &str,
    marks: &[(f64, f64, String)],
) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let t_max = samples.last().map_or(1.0, |s| s.t_s).max(1e-3);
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
        root.present()?;
    }
    Ok(svg)
}

/// The newest complete `vena run` trial, annotated (Fig. 15).
fn recorded_trial(store: &Store) -> anyhow::Result<Option<Figure>> {
    let Some(row) = store
        .list(&TrialFilter::of_kind(TrialKind::Run))
        .map_err(store_error)?
        .into_iter()
        .find(|r| r.status == vena_store::TrialStatus::Complete)
    else {
        return Ok(None);
    };
    let summary = store.show(row.id).map_err(store_error)?;
    let samples = store.samples(row.id).map_err(store_error)?;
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
        && let (Some(f), Some(t)) = (m["peak_force_n"].as_f64(), m["peak_t_s"].as_f64())
    {
        marks.push((t, f, format!("A peak {f:.3} N at {t:.3} s")));
    }
    for (t, kind, _) in &summary.events {
        let label = match kind.as_str() {
            "detection" => "B detected",
            "rest" => "C stopped",
            _ => continue,
        };
        marks.push((*t, force_at(*t), format!("{label} {t:.3} s")));
    }
    let svg = recorded_svg(&title, &samples, "Fz (axial), recorded", &marks)
        .with_context(|| format!("cannot draw trial {}", row.id))?;
    Ok(Some(Figure {
        stem: "fig15_trial",
        caption: format!(
            "Fig. 15, vena: recorded trial {} with the peak (A), the detection (B) and the stop (C)",
            row.id
        ),
        svg,
        trial: Some(row.id),
    }))
}

/// The newest imported traces (at most three), with the default detector's event marked.
fn imported_traces(store: &Store) -> anyhow::Result<Vec<Figure>> {
    const STEMS: [&str; 3] = ["imported_1", "imported_2", "imported_3"];
    let rows = store
        .list(&TrialFilter::of_kind(TrialKind::Import))
        .map_err(store_error)?;
    let mut figures = Vec::new();
    for (row, stem) in rows.iter().zip(STEMS) {
        let samples = store.samples(row.id).map_err(store_error)?;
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
        let svg = recorded_svg(&title, &samples, "force, imported", &marks)
            .with_context(|| format!("cannot draw trial {} ({label})", row.id))?;
        figures.push(Figure {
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
        });
    }
    Ok(figures)
}

/// Outcomes of the recorded cohort attempts.
fn cohort_outcomes(store: &Store) -> anyhow::Result<BTreeMap<String, usize>> {
    let mut m = BTreeMap::new();
    for r in store
        .list(&TrialFilter::of_kind(TrialKind::Cohort))
        .map_err(store_error)?
    {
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
fn outcome_bars(outcomes: &BTreeMap<String, usize>) -> anyhow::Result<Figure> {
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

fn table2_html(profile: &Profile) -> anyhow::Result<String> {
    let mut t = String::from(
        "<table><tr><th>factor</th><th>value</th><th>peak (N) paper</th><th>vena</th><th>drop (%) paper</th><th>vena</th><th>deformation (mm) paper</th><th>vena</th></tr>\n",
    );
    for (p, v) in run_table(profile, Columns::Simulation)? {
        let _ = writeln!(
            t,
            "<tr><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.2}</td><td>{:.2}</td><td>{}</td><td>{:.3}</td></tr>",
            v.factor.as_str(),
            num(v.value),
            num(p.peak_force_n),
            num(v.peak_force_n),
            num(p.drop_pct),
            num(v.drop_pct),
            p.vessel_deformation_mm
                .map_or("-".into(), |d| format!("{:.3}", num(d))),
            num(v.vessel_deformation_mm)
        );
    }
    t.push_str("</table>\n");
    Ok(t)
}

fn page(figures: &[Figure], table2: &str, outcomes: &BTreeMap<String, usize>, db: &Path) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>vena report</title>\n<style>\
         body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}\
         table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}\
         figure{margin:2em 0}figcaption{font-size:0.9em;color:#444}</style></head><body>\n<h1>vena report</h1>\n",
    );
    let _ = writeln!(
        h,
        "<p>Trial records from <code>{}</code>; simulations from the built-in paper-ansys profile.</p>",
        escape(&shown(&db.display().to_string()))
    );
    h.push_str("<h2>Table 2, simulation columns: paper vs vena</h2>\n");
    h.push_str(table2);
    if !outcomes.is_empty() {
        h.push_str("<h2>Cohort outcomes</h2>\n<table><tr><th>outcome</th><th>attempts</th></tr>\n");
        for (k, v) in outcomes {
            let _ = writeln!(h, "<tr><td>{}</td><td>{v}</td></tr>", escape(k));
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Figures</h2>\n");
    for f in figures {
        let _ = writeln!(
            h,
            "<figure>{}<figcaption>{} (<a href=\"{}.svg\">SVG</a>, <a href=\"{}.png\">PNG</a>)</figcaption></figure>",
            f.svg
                .trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"),
            escape(&f.caption),
            f.stem,
            f.stem
        );
    }
    h.push_str("</body></html>\n");
    h
}

/// Text for HTML: `&`, `<`, `>` and `"` escaped (control characters are [`shown`] first).
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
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
