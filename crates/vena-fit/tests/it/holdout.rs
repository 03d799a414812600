//! Held-out rows of Table 2: a fit without a condition predicts it (or says it does not).

use vena_fit::calibrate::{Optimiser, fit};
use vena_fit::holdout::{RowError, cross_validate, fit_without, split};
use vena_sim::Profile;
use vena_sim::table2::{Columns, Factor};

#[test]
fn a_held_out_fit_never_sees_its_rows_and_predicts_them_as_the_table_does() {
    let profile = Profile::load("paper-ansys").unwrap();
    let (kept, held) = split(Columns::Simulation, "pitch=10").unwrap();
    assert!(
        kept.iter()
            .all(|r| !(r.factor == Factor::Pitch && r.value == 10.0))
    );
    let (fitted, errors) = fit_without(
        &profile,
        Columns::Simulation,
        &kept,
        &held,
        Optimiser::default(),
        &|| {},
    )
    .unwrap();
    let full = fit(&profile, Columns::Simulation).unwrap();
    assert_ne!(fitted.values, full.values, "the row changed the fit");
    // The reported error is the held-out profile's reproduction of the row.
    let again = RowError::of(&fitted.profile, Columns::Simulation, &held[0].rows[0]).unwrap();
    assert_eq!(errors, vec![again]);
}

#[test]
fn cross_validation_of_the_simulation_columns() {
    let profile = Profile::load("paper-ansys").unwrap();
    let cv = cross_validate(&profile, Columns::Simulation, Optimiser::default(), &|| {}).unwrap();
    assert_eq!(cv.conditions.len(), 10);
    // Every row is within its tolerance in the fit to all of them (the shipped calibration).
    assert_eq!(cv.in_fit_within, 10);
    // Held out, at least the 8 conditions the model predicted before its pitch physics was
    // revisited (issue 16: pitch 10 and 20 failed).
    assert!(cv.held_out_within >= 8, "{cv:#?}");
    for c in &cv.conditions {
        assert!(c.evaluations > 0 && c.cost.is_finite(), "{c:?}");
    }
}

/// The README's pork-phantom cross-validation, on its smaller instance (issue 21 item 7): the
/// reference condition held out, by the default Nelder-Mead (its row of the README's table)
/// and by CMA-ES (the peak the README quotes). The other five conditions cost about 3.5 min of
/// CPU and are left to `vena calibrate pork-phantom --cross-validate`, as the README says.
#[test]
fn the_readmes_pork_phantom_reference_row_held_out_is_the_fits() {
    use vena_fit::holdout::conditions;
    let signed = |v: f64, unit: &str| format!("{v:+.1}{unit}");
    let profile = Profile::load("pork-phantom").unwrap();
    let columns = Columns::InVitro;
    let reference = conditions(columns)
        .into_iter()
        .find(|c| c.is_reference())
        .unwrap();
    let kept: Vec<_> = vena_sim::table2::paper_rows(columns)
        .into_iter()
        .filter(|r| !reference.rows.contains(r))
        .collect();
    let held = |optimiser| {
        let (_, errors) = fit_without(
            &profile,
            columns,
            &kept,
            std::slice::from_ref(&reference),
            optimiser,
            &|| {},
        )
        .unwrap();
        errors[0]
    };
    let nm = held(Optimiser::NelderMead);
    // In the fit to every row: the shipped profile (it is the fit: calibration.rs).
    let in_fit = RowError::of(&profile, columns, &reference.rows[0]).unwrap();
    let row = format!(
        "| {} | {} | {} | {} | {} | - | - | {} |",
        reference.label(),
        signed(nm.peak_pct, "%"),
        signed(in_fit.peak_pct, "%"),
        signed(nm.drop_pts, " pts"),
        signed(in_fit.drop_pts, " pts"),
        if nm.within { "yes" } else { "no" }
    );
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    assert!(
        readme.lines().any(|l| l == row),
        "README.md's pork-phantom cross-validation should have the row\n{row}"
    );
    let cmaes = held(Optimiser::Cmaes);
    let quoted = format!(
        "reference condition held out: {} peak",
        signed(cmaes.peak_pct, "%")
    );
    assert!(
        readme.contains(&quoted),
        "README.md should quote CMA-ES's {quoted:?}"
    );
    assert_eq!(
        (nm.within, cmaes.within),
        (true, false),
        "the README says Nelder-Mead's reference held out is within, CMA-ES's is not"
    );
}
