//! The node's clock under `--use-sim-time` follows `/clock` over DDS, and runs on by itself
//! when `/clock` stands still, never backwards.

use std::time::{Duration, Instant};

use vena_hal::Clock;
use vena_ros2::msg::{ClockMsg, Time};
use vena_ros2::{DdsNetwork, RosClock, participant, writer};

#[test]
fn the_clock_follows_slash_clock_and_runs_on_when_it_stops() {
    let domain = 57;
    let node = participant(domain, &DdsNetwork::Loopback).unwrap();
    let clock = RosClock::subscribe(&node).unwrap();
    // Nothing on /clock: the wait is bounded and says so.
    let err = clock.wait_for_clock(Duration::from_millis(50)).unwrap_err();
    assert!(err.to_string().contains("/clock"), "{err}");
    let sim = participant(domain, &DdsNetwork::Loopback).unwrap();
    let qos = vena_ros2::sensor_qos();
    let publisher = writer::<ClockMsg>(&sim, "/clock", &qos).unwrap();
    let publish = |t: f64| {
        publisher
            .write(
                ClockMsg {
                    clock: Time::from_secs_f64(t),
                },
                None,
            )
            .unwrap();
    };
    // Discovery: publish 500 s until the clock has it (at most 10 s).
    let start = Instant::now();
    while clock.wait_for_clock(Duration::from_millis(10)).is_err() {
        assert!(start.elapsed() < Duration::from_secs(10), "no discovery");
        publish(500.0);
    }
    assert!((500.0..501.0).contains(&clock.now()));
    // It reads what /clock says, not the host's time.
    publish(500.001);
    let until = |t: f64| {
        let start = Instant::now();
        while clock.now() < t {
            assert!(start.elapsed() < Duration::from_secs(2), "{t} s never came");
            std::thread::sleep(Duration::from_millis(1));
        }
    };
    until(500.001);
    assert!(clock.now() < 501.0, "{}", clock.now());
    // /clock stops: after the stall the clock runs on at the host's rate.
    std::thread::sleep(Duration::from_secs_f64(RosClock::STALL + 0.1));
    let ran_on = clock.now();
    assert!(
        (500.001 + RosClock::STALL + 0.1..510.0).contains(&ran_on),
        "{ran_on}"
    );
    assert!(clock.stalled() >= 1);
    // /clock comes back behind it: the clock does not run backwards.
    publish(500.002);
    std::thread::sleep(Duration::from_millis(20));
    assert!(clock.now() >= ran_on);
    // And follows it again once it is ahead.
    publish(600.0);
    until(600.0);
    assert!(clock.now() < 601.0, "{}", clock.now());
}
