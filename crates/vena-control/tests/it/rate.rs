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
    // Four samples in 4.819 mm at 10 mm/s: 8.3005 Hz.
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
        // One decimal more than the value given, rounded up: 8.3005 is "8.4" after 8,
        // "8.31" after 8.3 (so that the limit never reads as the value refused).
        assert!(text.contains("at least 8.4 Hz"), "{text}");
    }
    let text = p.check_rate(10e-3, 8.3, 0.5e-3).unwrap_err().to_string();
    assert!(text.contains("so the rate at least 8.31 Hz"), "{text}");
    for rate in [8.31, 8.4, 20.0, 1000.0] {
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
    assert!(text.contains("at least 0.57 mm/s"), "{text}");
    p.check_speed(1e-3, 0.6e-3, 0.5e-3, 30.0).unwrap();
    p.check_speed(1e-3, 10e-3, 0.5e-3, 30.0).unwrap();
}

#[test]
fn a_limit_is_printed_rounded_up_with_a_decimal_more_than_the_value() {
    use vena_control::robot::at_least;
    assert_eq!(at_least(8.300_5, 8.3), "8.31");
    assert_eq!(at_least(8.300_5, 8.0), "8.4");
    assert_eq!(at_least(0.500_2, 0.5), "0.51");
    assert_eq!(at_least(0.56, 0.1), "0.56");
    assert_eq!(at_least(10.0, 9.0), "10.0");
    assert_eq!(at_least(8.300_000_000_01, 2.0), "8.3");
    // Whatever the value, the printed limit is allowed (at least the limit) and is not it.
    for (limit, value) in [
        (8.300_5, 8.3),
        (0.500_2, 0.5),
        (1.234_567_89, 1.234_567),
        (3.0, 2.999_999),
    ] {
        let printed: f64 = at_least(limit, value).parse().unwrap();
        assert!(
            printed >= limit - 1e-9 && printed > value,
            "{limit} {value} {printed}"
        );
    }
}

#[test]
fn a_response_too_slow_to_reach_the_vein_is_refused_with_the_rule() {
    let p = plan();
    let axis = vena_control::AxisModel::default();
    // The paper's robot (0.162 s) and anything up to the rule's limit stop in time.
    for r in [0.0, 0.162, 0.3, 0.5] {
        p.check_response(&axis, r, 10e-3, 2e-3, 1000.0).unwrap();
    }
    // Slower, the supervisor would stop the needle before the vein (no contact at 1.5 s, no
    // detection at 1.0 s in the issue): refused, with the slowest response that works.
    for r in [0.7, 1.0, 1.5, 2.0] {
        let e = p.check_response(&axis, r, 10e-3, 2e-3, 1000.0).unwrap_err();
        assert!(matches!(e, PlanError::ResponseTooSlow { .. }), "{e:?}");
        let text = e.to_string();
        assert!(
            text.contains(&format!("a response of {r} s is too slow")),
            "{text}"
        );
        assert!(text.contains("must be at most 0."), "{text}");
        let PlanError::ResponseTooSlow { max_response_s, .. } = e else {
            unreachable!()
        };
        p.check_response(&axis, max_response_s, 10e-3, 2e-3, 1000.0)
            .unwrap();
    }
    // Slower feed, more time to stop in.
    p.check_response(&axis, 1.0, 2e-3, 2e-3, 1000.0).unwrap();
}
