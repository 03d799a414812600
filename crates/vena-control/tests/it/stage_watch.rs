//! The stage watch over random scenarios: stages that jitter within their accuracy never stop
//! a trial; a fault injected at a random cycle (alarm, limit switch, motion beyond accuracy,
//! lost status) stops it at that cycle with its own reason, and the stop stays latched.

use proptest::prelude::*;
use vena_control::{RigConfig, StageStop, StageWatch};
use vena_hal::{StageJoints, StageMotion, StageStatus};

/// The cycle period of the scenarios, in s, and the status age the watch allows.
const CYCLE: f64 = 0.001;
const MAX_AGE: f64 = 0.03;

#[derive(Clone, Copy, Debug)]
enum Fault {
    None,
    Alarm(u16),
    Limit(usize),
    Motion(usize, f64),
    Lost,
}

fn fault() -> impl Strategy<Value = Fault> {
    prop_oneof![
        Just(Fault::None),
        (0..20_u16).prop_map(Fault::Alarm),
        (0..5_usize).prop_map(Fault::Limit),
        // Beyond accuracy: 1.01 to 100 times it, either way.
        (0..5_usize, 1.01..100.0_f64, any::<bool>())
            .prop_map(|(i, k, neg): (usize, f64, bool)| Fault::Motion(i, if neg { -k } else { k })),
        Just(Fault::Lost),
    ]
}

fn status(t: f64, axes: [f64; 5]) -> StageStatus {
    StageStatus {
        t,
        position: StageJoints { axes },
        motion: StageMotion::Idle,
        limit_pins: 0,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn each_fault_stops_at_its_cycle_with_its_reason(
        fault in fault(),
        at in 1..400_usize,
        jitter in proptest::collection::vec(-0.99..0.99_f64, 5 * 500),
        // Statuses come every 1..10 cycles (within the allowed age).
        every in 1..10_usize,
    ) {
        let axes = RigConfig::paper_robot().stage_axes();
        let home = [0.03, 0.04, 0.02, 0.1, 0.3];
        let mut watch = StageWatch::new(axes, MAX_AGE);
        prop_assert_eq!(watch.check(0.0, None), None); // disarmed
        watch.arm(0.0, &status(0.0, home));
        let mut expected_at = None;
        for cycle in 1..500 {
            let now = cycle as f64 * CYCLE;
            let faulty = cycle >= at;
            let mut s = None;
            if cycle % every == 0 || (faulty && !matches!(fault, Fault::Lost | Fault::None)) {
                let mut p: [f64; 5] =
                    std::array::from_fn(|i| home[i] + jitter[cycle * 5 % 2495 + i] * axes[i].accuracy);
                let mut st = status(now, p);
                if faulty {
                    match fault {
                        Fault::Alarm(code) => st.motion = StageMotion::Alarm(code),
                        Fault::Limit(i) => st.limit_pins = 1 << i,
                        Fault::Motion(i, k) => {
                            p[i] = home[i] + k * axes[i].accuracy;
                            st.position = StageJoints { axes: p };
                        }
                        Fault::Lost | Fault::None => {}
                    }
                }
                if !(faulty && matches!(fault, Fault::Lost)) {
                    s = Some(st);
                }
            }
            if faulty && matches!(fault, Fault::Lost) {
                s = None;
            }
            let got = watch.check(now, s.as_ref());
            if let Some(stop) = got {
                expected_at.get_or_insert((cycle, stop));
            }
        }
        match (fault, expected_at) {
            (Fault::None, got) => prop_assert_eq!(got, None),
            (Fault::Alarm(code), Some((c, stop))) => {
                prop_assert_eq!(c, at);
                prop_assert_eq!(stop, StageStop::Alarm { code });
            }
            (Fault::Limit(i), Some((c, stop))) => {
                prop_assert_eq!(c, at);
                prop_assert_eq!(stop, StageStop::Limit { axis: vena_hal::STAGE_AXES[i] });
            }
            (Fault::Motion(i, _), Some((c, StageStop::Motion { axis, .. }))) => {
                prop_assert_eq!(c, at);
                prop_assert_eq!(axis, vena_hal::STAGE_AXES[i]);
            }
            (Fault::Lost, Some((c, StageStop::LostStatus { age_s, .. }))) => {
                // The first cycle past the allowed age since the last status.
                let last = (at - 1) / every * every;
                prop_assert!(age_s > MAX_AGE);
                // (30 or 31 cycles: the age is a difference of rounded times.)
                let allowed = (MAX_AGE / CYCLE).round() as usize;
                prop_assert!(c == last + allowed || c == last + allowed + 1, "{c} {last}");
            }
            (f, got) => prop_assert!(false, "{f:?}: {got:?}"),
        }
        // Latched: a healthy status does not clear it; disarming does.
        if expected_at.is_some() {
            prop_assert!(watch.check(1.0, Some(&status(1.0, home))).is_some());
            watch.disarm();
            prop_assert_eq!(watch.check(1.0, None), None);
        }
    }
}

#[test]
fn each_stop_says_what_and_by_how_much() {
    let axes = RigConfig::paper_robot().stage_axes();
    let mut watch = StageWatch::new(axes, MAX_AGE);
    watch.arm(0.0, &status(0.0, [0.0; 5]));
    let stop = watch
        .check(0.001, Some(&status(0.001, [0.0, 0.0, 0.00001, 0.0, 0.0])))
        .unwrap();
    assert_eq!(
        stop.to_string(),
        "stage z moved 0.0100 mm since the tare (accuracy 0.0060)"
    );
    assert_eq!(stop.name(), "stage_motion");
    let mut watch = StageWatch::new(axes, MAX_AGE);
    watch.arm(0.0, &status(0.0, [0.0; 5]));
    let nan = watch.check(0.001, Some(&status(0.001, [f64::NAN, 0.0, 0.0, 0.0, 0.0])));
    assert!(matches!(nan, Some(StageStop::Motion { axis: "x", .. })));
    let mut watch = StageWatch::new(axes, MAX_AGE);
    watch.arm(0.0, &status(0.0, [0.0; 5]));
    assert_eq!(watch.check(0.03, None), None);
    let lost = watch.check(0.031, None).unwrap();
    assert!(
        lost.to_string()
            .starts_with("stage status lost: none for 0.031 s"),
        "{lost}"
    );
}
