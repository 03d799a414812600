//! The README's phantom detection rates ("Table 2" and "The optimiser") are the evaluation's
//! output (issue 21 item 7: no pasted number): entries found by the default detector and the
//! paper's rule on `pork-phantom` at its own 30 deg, 10 mm/s and 20 Hz, 1000 subjects, seed 1,
//! for the shipped (Nelder-Mead) fit and the profile refitted with CMA-ES.

use vena_detect::DetectorKind;
use vena_fit::calibrate::{Optimiser, fit_rows_with};
use vena_lab::evaluation::{EvaluationConfig, evaluate};
use vena_sim::table2::{Columns, paper_rows};
use vena_sim::{InsertionOverrides, Profile};

/// Percent of the trials whose entry `detector` found (`detected`: within its window after the
/// wall's rupture), one decimal, as the README prints it.
fn found(profile: &Profile, detector: DetectorKind) -> String {
    let config = EvaluationConfig {
        trials: 1000,
        seed: 1,
        detectors: vec![detector],
        ..EvaluationConfig::default()
    };
    let ev = evaluate(profile, &InsertionOverrides::default(), &config).unwrap();
    let d = &ev.detectors[0];
    format!("{:.1}", 100.0 * d.counts.detected as f64 / d.trials as f64)
}

#[test]
fn readme_phantom_detection_rates_are_the_evaluations() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md");
    let readme = std::fs::read_to_string(path).unwrap();
    let shipped = Profile::load("pork-phantom").unwrap();
    let rows = paper_rows(Columns::InVitro);
    let refit = fit_rows_with(&shipped, Columns::InVitro, &rows, Optimiser::Cmaes, &|| {})
        .unwrap()
        .profile;
    for (label, profile) in [("nelder-mead (shipped)", &shipped), ("cma-es", &refit)] {
        let (d, p) = (
            found(profile, DetectorKind::SuddenDrop),
            found(profile, DetectorKind::Paper),
        );
        let row = readme
            .lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("README.md has no row {label:?}"));
        assert!(
            row.trim_end().ends_with(&format!("| {d}% / {p}% |")),
            "README.md's row {label:?} should end with {d}% / {p}%: {row}"
        );
        if label.starts_with("nelder-mead") {
            let prose = format!(
                "the default detector finds {d}% of\nentries and the paper's rule {p}% (1000 subjects)"
            );
            assert!(
                readme.contains(&prose),
                "README.md's Table 2 prose should say {prose:?}"
            );
        }
    }
}
