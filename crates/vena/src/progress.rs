//! The progress bars of the long commands (cohort, evaluate, sweep, calibrate, fit), one
//! style for all: on stderr when it is a terminal, hidden otherwise. Each says what it counts,
//! the time elapsed, and the time left labelled as an estimate: the elapsed time scaled by the
//! work left at the mean rate so far (not indicatif's recent-rate estimate, which a slow first
//! step or a parallel warm-up throws far off: 88 s said for a cohort that took 18 s), and
//! "estimating" until a twentieth of the work and a second have passed.

use std::io::IsTerminal as _;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

/// A bar of `len` steps counting `unit` ("subjects"), or a counter without `len`.
pub fn bar(len: Option<u64>, unit: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(len, ProgressDrawTarget::stderr());
    let template = match len {
        Some(_) => format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, {{left}}"),
        None => format!("{{spinner}} {{pos}} {unit}, {{elapsed}} elapsed"),
    };
    let style = ProgressStyle::with_template(&template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key("left", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = w.write_str(&left_label(s.elapsed(), s.pos(), s.len()));
        });
    bar.set_style(style);
    // The elapsed time moves between steps that take seconds each.
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

/// The time left after `pos` of `len` steps in `elapsed`, at the mean rate so far; `None`
/// until a twentieth of the work (at least one step) and a second have passed.
pub fn time_left(elapsed: Duration, pos: u64, len: u64) -> Option<Duration> {
    if pos == 0 || pos < len.div_ceil(20) || elapsed < Duration::from_secs(1) || pos > len {
        return None;
    }
    #[allow(clippy::cast_precision_loss)] // counts far below 2^52
    let left = elapsed.as_secs_f64() * (len - pos) as f64 / pos as f64;
    Some(Duration::from_secs_f64(left))
}

/// The label of the time left.
fn left_label(elapsed: Duration, pos: u64, len: Option<u64>) -> String {
    match len.and_then(|len| time_left(elapsed, pos, len)) {
        Some(left) => format!("about {}s left (estimate)", left.as_secs().max(1)),
        None => "time left: estimating".to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::{left_label, time_left};

    #[test]
    fn the_time_left_is_the_mean_rate_so_far_and_labelled() {
        let s = Duration::from_secs;
        // A steady 1 step/s: the estimate is exact.
        assert_eq!(time_left(s(10), 10, 100), Some(s(90)));
        // Too early to say: under a twentieth, or under a second.
        assert_eq!(time_left(s(10), 4, 100), None);
        assert_eq!(time_left(Duration::from_millis(500), 50, 100), None);
        assert_eq!(time_left(s(3), 0, 10), None);
        // Done: nothing left.
        assert_eq!(time_left(s(18), 1000, 1000), Some(s(0)));
        assert_eq!(
            left_label(s(10), 10, Some(100)),
            "about 90s left (estimate)"
        );
        assert_eq!(left_label(s(1), 1, Some(100)), "time left: estimating");
        assert_eq!(left_label(s(5), 3, None), "time left: estimating");
    }
}
