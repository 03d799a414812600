//! The impedance confirmation replayed on open-loop cohorts: it rejects the force's stops on
//! tissue ruptures and stops in the lumen. The measured figures are in docs/detection.md.

use vena_lab::confirmation::{ConfirmationConfig, evaluate_confirmation};
use vena_sim::{InsertionOverrides, Profile};

fn replay(
    profile: &str,
    rate_hz: f64,
    pitch: Option<f64>,
    speed: Option<f64>,
    trials: usize,
) -> vena_lab::confirmation::ConfirmationReport {
    let profile = Profile::load(profile).unwrap();
    let overrides = InsertionOverrides {
        rate_hz: Some(rate_hz),
        pitch_deg: pitch,
        speed_mm_s: speed,
        ..InsertionOverrides::default()
    };
    let config = ConfirmationConfig {
        trials,
        ..ConfirmationConfig::default()
    };
    evaluate_confirmation(&profile, &overrides, &config).unwrap()
}

#[test]
fn on_the_skin_puncture_trap_the_confirmation_cuts_the_false_stops() {
    // paper-ansys at 10 deg and 5 mm/s, 1 kHz: the force stops on the fat's rupture.
    let r = replay("paper-ansys", 1000.0, Some(10.0), Some(5.0), 200);
    let (force, gated) = (&r.force_alone, &r.force_confirmed);
    assert!(force.false_stop >= 100, "{force:?}");
    assert!(gated.false_stop <= force.false_stop / 20, "{gated:?}");
    assert!(gated.success > force.success, "{gated:?} vs {force:?}");
    assert!(r.rejected_force_events >= force.false_stop);
    // The impedance never reads blood outside the lumen (wall 0.362 S/m, noise 2%).
    assert_eq!(r.impedance_alone.false_stop, 0);
    for o in [force, gated, &r.impedance_alone] {
        let total = o.success
            + o.false_stop
            + o.back_wall
            + o.passed_through
            + o.missed
            + o.fired_no_entry
            + o.silent_no_entry;
        assert_eq!(total, 200, "{o:?}");
    }
}

#[test]
fn on_rabbit_ear_the_confirmed_stop_is_in_the_lumen() {
    let r = replay("rabbit-ear", 20.0, None, None, 200);
    let (force, gated) = (&r.force_alone, &r.force_confirmed);
    // The force fires at the wall's rupture, the tip still in the wall.
    assert!(force.in_lumen * 10 < force.success, "{force:?}");
    assert!(
        gated.in_lumen == gated.success && gated.success > 150,
        "{gated:?}"
    );
    assert_eq!(gated.false_stop + gated.fired_no_entry, 0, "{gated:?}");
    assert_eq!(gated.back_wall, 0, "{gated:?}");
}
