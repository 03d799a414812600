//! The report as one self-contained HTML page (the figures embedded as SVG), Table 2 paper vs
//! vena, and each figure as PNG.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use vena_sim::Profile;
use vena_sim::table2::{Columns, run_table};

use crate::ReportError;
use crate::figures::Figure;
use crate::text::{num, shown};

/// The system's fonts, `sans-serif` mapped to one most systems have (plotters writes
/// "sans-serif").
pub fn fonts() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    let mut fontdb = resvg::usvg::fontdb::Database::new();
    fontdb.load_system_fonts();
    for family in ["DejaVu Sans", "Liberation Sans", "Arial", "Helvetica"] {
        if fontdb
            .faces()
            .any(|f| f.families.iter().any(|(n, _)| n == family))
        {
            fontdb.set_sans_serif_family(family);
            break;
        }
    }
    std::sync::Arc::new(fontdb)
}

/// Renders an SVG to PNG with the system's fonts (text is skipped where none is found).
pub fn to_png(
    svg: &str,
    fontdb: &std::sync::Arc<resvg::usvg::fontdb::Database>,
) -> Result<Vec<u8>, ReportError> {
    let options = resvg::usvg::Options {
        fontdb: fontdb.clone(),
        ..resvg::usvg::Options::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &options)
        .map_err(|e| ReportError::Render(e.to_string()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| ReportError::Render("empty figure".into()))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| ReportError::Render(e.to_string()))
}

/// Table 2's simulation columns, paper vs vena, as an HTML table.
pub fn table2_html(profile: &Profile) -> Result<String, ReportError> {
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

/// The page: where the records come from (`db`, as shown to the reader), Table 2, the cohort's
/// outcomes and the figures.
pub fn page(
    figures: &[Figure],
    table2: &str,
    outcomes: &BTreeMap<String, usize>,
    db: &str,
) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>vena report</title>\n<style>\
         body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}\
         table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}\
         figure{margin:2em 0}figcaption{font-size:0.9em;color:#444}</style></head><body>\n<h1>vena report</h1>\n",
    );
    let _ = writeln!(
        h,
        "<p>Trial records from <code>{}</code>; simulations from the built-in paper-ansys profile.</p>",
        escape(&shown(db))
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
