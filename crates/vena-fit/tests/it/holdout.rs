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
