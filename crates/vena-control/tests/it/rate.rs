//! The lowest sensor rate the controller can stop on.

use vena_bench::centre_plan;
use vena_control::PlanError;

/// The rabbit ear's nominal vein: 1.2 mm deep, 1.5 mm across, at pitch 10 deg.
fn plan() -> vena_control::Plan {
    centre_plan(1.2e-3, 0.75e-3, 10f64.to_radians(), 1e-3).unwrap()
}

#[test]
fn the_window_is_the_radius_along_the_needle_plus_the_entry_window() {
    let p = plan();
    let w = p.entry_window(0.5e-3);
    let expected = 0.75e-3 / 10f64.to_radians().sin() + 0.5e-3;
    assert!((w - expected).abs() < 1e-9, "{w}");
    // Four samples in 4.82 mm at 10 mm/s: 8.3 Hz.
    let min = p.min_rate_hz(10e-3, 0.5e-3);
    assert!((min - 4.0 * 10e-3 / expected).abs() < 1e-9);
    assert!((8.0..8.5).contains(&min), "{min}");
}

#[test]
fn low_rates_are_refused_with_the_rule_and_the_paper_rate_passes() {
    let p = plan();
    for rate in [1.0, 2.0, 8.0] {
        let err = p.check_rate(10e-3, rate, 0.5e-3).unwrap_err();
        assert!(matches!(err, PlanError::RateTooLow { .. }), "{err:?}");
        let text = err.to_string();
        assert!(
            text.contains(&format!("a sensor rate of {rate} Hz is too low")),
            "{text}"
        );
        assert!(
            text.contains("speed / rate, must be at most a quarter"),
            "{text}"
        );
        assert!(text.contains("at least 8.3 Hz"), "{text}");
    }
    for rate in [8.4, 20.0, 1000.0] {
        p.check_rate(10e-3, rate, 0.5e-3).unwrap();
    }
    // Slower, a lower rate will do.
    p.check_rate(2e-3, 2.0, 0.5e-3).unwrap();
}

#[test]
fn a_feed_too_slow_to_reach_the_entry_in_time_is_refused() {
    let p = plan();
    // 1 mm approach + 6.91 mm to the centre + 0.5 mm, in 15 s: 0.56 mm/s.
    let err = p.check_speed(1e-3, 0.1e-3, 0.5e-3, 30.0).unwrap_err();
    assert!(matches!(err, PlanError::TooSlow { .. }), "{err:?}");
    let text = err.to_string();
    assert!(
        text.contains("a feed speed of 0.1 mm/s is too slow"),
        "{text}"
    );
    assert!(text.contains("at least 0.56 mm/s"), "{text}");
    p.check_speed(1e-3, 0.6e-3, 0.5e-3, 30.0).unwrap();
    p.check_speed(1e-3, 10e-3, 0.5e-3, 30.0).unwrap();
}
