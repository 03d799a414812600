//! Stale, out-of-order and non-finite wrench messages, sent over DDS, are rejected and counted;
//! the controller never sees them.

use std::time::{Duration, Instant};

use vena_control::StopSignal;
use vena_hal::ForceSensor;
use vena_ros2::msg::{Header, Time, Vector3, Wrench, WrenchStamped, unix_now};
use vena_ros2::{DdsNetwork, NodeConfig, Ros2Devices, participant, sensor_qos};

fn wrench(stamp: f64, fz: f64) -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp: Time::from_secs_f64(stamp),
            frame_id: "ft_sensor".into(),
        },
        wrench: Wrench {
            force: Vector3::from_array([0.0, 0.0, fz]),
            torque: Vector3::default(),
        },
    }
}

#[test]
fn bad_wrench_messages_over_dds_are_rejected_and_counted() {
    let domain = 45;
    let node = participant(domain, &DdsNetwork::Loopback).unwrap();
    let config = NodeConfig {
        domain,
        max_age: 0.1,
        ..NodeConfig::default()
    };
    let mut devices = Ros2Devices::open(&node, &config, StopSignal::new()).unwrap();
    let robot = participant(domain, &DdsNetwork::Loopback).unwrap();
    let topic = robot
        .create_topic(
            "rt/ft_sensor/wrench".into(),
            "geometry_msgs::msg::dds_::WrenchStamped_".into(),
            &sensor_qos(),
            rustdds::TopicKind::NoKey,
        )
        .unwrap();
    let writer = robot
        .create_publisher(&sensor_qos())
        .unwrap()
        .create_datawriter_no_key_cdr::<WrenchStamped>(&topic, None)
        .unwrap();
    // Discovery: fresh messages until one arrives (at most 10 s).
    let start = Instant::now();
    let first = loop {
        assert!(start.elapsed() < Duration::from_secs(10), "no discovery");
        writer.write(wrench(unix_now(), 1.0), None).unwrap();
        std::thread::sleep(Duration::from_millis(10));
        if let Some(r) = devices.sensor.read(0.0).unwrap() {
            break r;
        }
    };
    assert_eq!(first.wrench.force[2], 1.0);
    let last_fresh = unix_now();
    writer.write(wrench(last_fresh, 2.0), None).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(
        devices.sensor.read(0.0).unwrap().unwrap().wrench.force[2],
        2.0
    );
    let before = devices.sensor.counters();
    // Four bad ones (the reader keeps the last 5), then a good one.
    writer.write(wrench(unix_now() - 1.0, 3.0), None).unwrap();
    writer.write(wrench(unix_now() + 1.0, 3.0), None).unwrap();
    writer.write(wrench(last_fresh - 0.005, 3.0), None).unwrap();
    writer.write(wrench(unix_now(), f64::NAN), None).unwrap();
    let mut taken = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(2)
        && devices.sensor.counters().received < before.received + 4
    {
        std::thread::sleep(Duration::from_millis(5));
        taken.extend(devices.sensor.read(0.0).unwrap());
    }
    assert!(
        taken.is_empty(),
        "a bad message reached the controller: {taken:?}"
    );
    writer.write(wrench(unix_now(), 4.0), None).unwrap();
    let start = Instant::now();
    let good = loop {
        assert!(
            start.elapsed() < Duration::from_secs(2),
            "the good one did not come"
        );
        std::thread::sleep(Duration::from_millis(5));
        if let Some(r) = devices.sensor.read(0.0).unwrap() {
            break r;
        }
    };
    assert_eq!(good.wrench.force[2], 4.0);
    let c = devices.sensor.counters();
    assert_eq!(c.stale - before.stale, 2, "{c:?}");
    assert_eq!(c.out_of_order - before.out_of_order, 1, "{c:?}");
    assert_eq!(c.non_finite - before.non_finite, 1, "{c:?}");
    assert_eq!(c.accepted - before.accepted, 1, "{c:?}");
}
