//! The confirmation channel over DDS on loopback: a publisher of `std_msgs/msg/Float64` on
//! `/vena/tip_impedance_ohm` and one of `std_msgs/msg/Bool` on `/vena/blood_confirmed`. Readings
//! come through, impossible values are refused and counted, and a publisher that stops is a
//! dropout on the channel's watchdog (bounded waits).

use std::time::{Duration, Instant};

use vena_hal::confirmation::{ConfirmationError, ConfirmationSensor, ConfirmationValue};
use vena_ros2::confirmation::{
    BLOOD_CONFIRMED_TOPIC, DdsBloodLevel, DdsTipImpedance, TIP_IMPEDANCE_TOPIC,
};
use vena_ros2::msg::{Bool, Float64, RosMessage};
use vena_ros2::{DdsNetwork, participant, sensor_qos, writer};

/// The first reading once discovery is done: `publish` every 10 ms until one comes (10 s).
fn first<S: ConfirmationSensor>(
    sensor: &mut S,
    clock: &Instant,
    mut publish: impl FnMut(),
) -> ConfirmationValue {
    loop {
        assert!(clock.elapsed() < Duration::from_secs(10), "no discovery");
        publish();
        std::thread::sleep(Duration::from_millis(10));
        // Before discovery the channel is silent: the watchdog is long here.
        if let Some(r) = sensor.read(clock.elapsed().as_secs_f64()).unwrap() {
            return r.value;
        }
    }
}

/// Takes what is still on its way from the discovery's messages (100 ms).
fn drain<S: ConfirmationSensor>(sensor: &mut S, clock: &Instant) {
    for _ in 0..10 {
        std::thread::sleep(Duration::from_millis(10));
        let _ = sensor.read(clock.elapsed().as_secs_f64()).unwrap();
    }
}

/// Reads until `n` messages more than `before` were received (2 s); the values taken.
fn take<S: ConfirmationSensor>(
    sensor: &mut S,
    clock: &Instant,
    received: impl Fn(&S) -> u64,
    until: u64,
) -> Vec<ConfirmationValue> {
    let mut taken = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(2) && received(sensor) < until {
        std::thread::sleep(Duration::from_millis(2));
        taken.extend(
            sensor
                .read(clock.elapsed().as_secs_f64())
                .unwrap()
                .map(|r| r.value),
        );
    }
    taken
}

fn publisher<M: RosMessage>(
    robot: &rustdds::DomainParticipant,
    topic: &str,
) -> rustdds::no_key::DataWriter<M> {
    writer::<M>(robot, topic, &sensor_qos()).unwrap()
}

#[test]
fn tip_impedance_and_blood_level_over_dds() {
    let domain = 47;
    let node = participant(domain, &DdsNetwork::Loopback).unwrap();
    let robot = participant(domain, &DdsNetwork::Loopback).unwrap();
    let mut impedance = DdsTipImpedance::open(&node, TIP_IMPEDANCE_TOPIC, 20.0).unwrap();
    let mut level = DdsBloodLevel::open(&node, BLOOD_CONFIRMED_TOPIC, 20.0).unwrap();
    let ohm = publisher::<Float64>(&robot, TIP_IMPEDANCE_TOPIC);
    let blood = publisher::<Bool>(&robot, BLOOD_CONFIRMED_TOPIC);
    let clock = Instant::now();
    let v = first(&mut impedance, &clock, || {
        ohm.write(Float64 { data: 2661.0 }, None).unwrap();
    });
    assert_eq!(
        v,
        ConfirmationValue::TipImpedance {
            magnitude_ohm: 2661.0,
            phase_rad: 0.0
        }
    );
    drain(&mut impedance, &clock);
    // Bad ones between good ones (the reader keeps the last 5: one at a time).
    let before = impedance.counters();
    let mut taken = Vec::new();
    for (i, data) in [f64::NAN, -5.0, 1487.0, f64::NEG_INFINITY, f64::INFINITY]
        .into_iter()
        .enumerate()
    {
        ohm.write(Float64 { data }, None).unwrap();
        taken.extend(take(
            &mut impedance,
            &clock,
            |s| s.counters().received,
            before.received + i as u64 + 1,
        ));
    }
    assert_eq!(
        taken,
        vec![
            ConfirmationValue::TipImpedance {
                magnitude_ohm: 1487.0,
                phase_rad: 0.0
            },
            ConfirmationValue::OverRange
        ]
    );
    let c = impedance.counters();
    assert_eq!(c.received - before.received, 5, "{c:?}");
    assert_eq!(c.refused - before.refused, 3, "{c:?}");

    let v = first(&mut level, &clock, || {
        blood.write(Bool { data: false }, None).unwrap();
    });
    assert_eq!(v, ConfirmationValue::Blood(false));
    drain(&mut level, &clock);
    blood.write(Bool { data: true }, None).unwrap();
    let before = level.counters().received;
    let got = take(&mut level, &clock, |s| s.counters().received, before + 1);
    assert_eq!(got.last(), Some(&ConfirmationValue::Blood(true)));
}

#[test]
fn a_publisher_that_stops_is_a_dropout() {
    let domain = 48;
    let node = participant(domain, &DdsNetwork::Loopback).unwrap();
    let robot = participant(domain, &DdsNetwork::Loopback).unwrap();
    let watchdog_s = 0.2;
    let mut impedance = DdsTipImpedance::open(&node, TIP_IMPEDANCE_TOPIC, watchdog_s).unwrap();
    let ohm = publisher::<Float64>(&robot, TIP_IMPEDANCE_TOPIC);
    // Discovery first (10 s), on a clock that starts at the first reading.
    let start = Instant::now();
    let mut last = None;
    while last.is_none() {
        assert!(start.elapsed() < Duration::from_secs(10), "no discovery");
        ohm.write(Float64 { data: 1487.0 }, None).unwrap();
        std::thread::sleep(Duration::from_millis(10));
        // Time 0 until the first reading: the watchdog's count starts there.
        last = impedance.read(0.0).unwrap().map(|r| r.t);
    }
    let clock = Instant::now();
    let mut previous = 0.0;
    // Nothing more is published. Bounded: 2 s, 2000 reads.
    for _ in 0..2000 {
        let t = clock.elapsed().as_secs_f64();
        match impedance.read(t) {
            Ok(_) => previous = t,
            Err(ConfirmationError::Dropout { silent_s, .. }) => {
                assert!(
                    silent_s > watchdog_s && previous <= watchdog_s,
                    "{silent_s}"
                );
                return;
            }
            Err(e) => panic!("{e}"),
        }
        assert!(clock.elapsed() < Duration::from_secs(2));
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("no dropout");
}
