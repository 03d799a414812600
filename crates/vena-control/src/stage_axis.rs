//! The stage axes' dynamics ([`vena_hal::StageAxisModel`], from the rig configuration:
//! [`crate::RigConfig::stage_axes`]), checked here against the built-in rig.

#[cfg(test)]
mod tests {
    use crate::RigConfig;

    #[test]
    fn the_profile_is_continuous_and_ends_at_the_distance_in_the_move_time() {
        for axis in RigConfig::paper_robot().stage_axes() {
            for d in [1e-5, 1e-3, 0.03, -0.02, 0.5, -0.4] {
                let total = axis.move_time(d);
                let (end, v_end) = axis.profile(d, total);
                assert_eq!((end, v_end), (d, 0.0));
                let n = 2000;
                let mut last = 0.0;
                for i in 1..=n {
                    let t = total * f64::from(i) / f64::from(n);
                    let (s, v) = axis.profile(d, t);
                    assert!(v.abs() <= axis.max_speed * (1.0 + 1e-9), "{d} {t}: {v}");
                    // No jump larger than the fastest speed allows over one step.
                    assert!((s - last).abs() <= axis.max_speed * total / f64::from(n) * 1.0001);
                    last = s;
                }
            }
        }
        // x: 20 mm/s, 200 mm/s²: 30 mm takes 0.1 + 0.1 + (30 - 2) / 20 = 1.6 s.
        let x = RigConfig::paper_robot().stage_axes()[0];
        assert!((x.move_time(0.03) - 1.6).abs() < 1e-12);
    }
}
