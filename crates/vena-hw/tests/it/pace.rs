//! The real-time loop's clock: a cycle on each datagram, or after one cycle time without.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use vena_hal::ForceSensor;
use vena_hal::{Clock, MonotonicClock};
use vena_hw::defaults::sim_calibration;
use vena_hw::driver::{NetFtSensor, Wake, wait_for_record};
use vena_hw::netft::{RdtRecord, SequenceTracker, StatusWord, encode_datagram};

#[test]
fn wakes_on_a_datagram_or_at_the_deadline() {
    let device = UdpSocket::bind("127.0.0.1:0").unwrap();
    device
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut sensor =
        NetFtSensor::connect(device.local_addr().unwrap(), &sim_calibration()).unwrap();
    let mut buf = [0_u8; 64];
    let (_, client) = device.recv_from(&mut buf).unwrap(); // the start request
    let cycle = 0.05;
    let mut clock = MonotonicClock::new();
    let mut wait = |sensor: &NetFtSensor| {
        let deadline = clock.now() + cycle;
        wait_for_record(sensor, &mut clock, deadline)
    };

    // Nothing arrives: the deadline, one cycle on.
    let t = Instant::now();
    assert_eq!(wait(&sensor), Wake::Deadline);
    let waited = t.elapsed();
    assert!(waited >= Duration::from_millis(45), "{waited:?}");

    // A datagram ends the wait at once (well before the deadline).
    let record = RdtRecord {
        rdt_sequence: 1,
        ft_sequence: 1,
        status: StatusWord(0),
        counts: [0; 6],
    };
    let t = Instant::now();
    device.send_to(&encode_datagram(&[record]), client).unwrap();
    assert_eq!(wait(&sensor), Wake::Record);
    assert!(t.elapsed() < Duration::from_millis(40), "{:?}", t.elapsed());

    // Unread, it is still there; once read, the next wait runs to the deadline again.
    assert_eq!(wait(&sensor), Wake::Record);
    assert!(sensor.read(0.0).unwrap().is_some());
    assert_eq!(wait(&sensor), Wake::Deadline);
}

/// A sensor mounted with -z along the needle: the driver turns its reading round, so the push
/// it measures as -Fz reaches the controller as axial resistance.
#[test]
fn a_turned_sensor_reads_the_axial_force_positive() {
    use vena_hw::driver::Mounting;
    let device = UdpSocket::bind("127.0.0.1:0").unwrap();
    device
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let calibration = sim_calibration();
    let mut sensor = NetFtSensor::connect(device.local_addr().unwrap(), &calibration)
        .unwrap()
        .with_mounting(Mounting::MinusZ);
    let mut buf = [0_u8; 64];
    let (_, client) = device.recv_from(&mut buf).unwrap();
    let scale = calibration.scale().unwrap();
    let record = RdtRecord {
        rdt_sequence: 1,
        ft_sequence: 1,
        status: StatusWord(0),
        counts: [0, 0, scale.force_counts(-0.5), 0, 0, 0],
    };
    device.send_to(&encode_datagram(&[record]), client).unwrap();
    let mut clock = MonotonicClock::new();
    assert_eq!(wait_for_record(&sensor, &mut clock, 2.0), Wake::Record);
    let reading = sensor.read(0.0).unwrap().unwrap();
    assert!((reading.axial_n() - 0.5).abs() < 1e-6, "{reading:?}");
}

/// A hostile stream: garbage datagrams (not records) and records with forged sequences among
/// the sensor's own. Only what the sequence makes plausible is counted: nothing lost, the
/// garbage counted as garbage, every real record received.
#[test]
fn garbage_datagrams_are_counted_as_garbage_not_loss() {
    let device = UdpSocket::bind("127.0.0.1:0").unwrap();
    device
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut sensor =
        NetFtSensor::connect(device.local_addr().unwrap(), &sim_calibration()).unwrap();
    let mut buf = [0_u8; 64];
    let (_, client) = device.recv_from(&mut buf).unwrap();
    let record = |rdt_sequence| RdtRecord {
        rdt_sequence,
        ft_sequence: rdt_sequence,
        status: StatusWord(0),
        counts: [0; 6],
    };
    let mut forged = 0x9E37_79B9_u32;
    let mut garbage = 0;
    for k in 1..=50_u32 {
        device
            .send_to(&encode_datagram(&[record(k)]), client)
            .unwrap();
        // Bytes that are no datagram of records, and a record from far away in the sequence.
        device.send_to(&[0xA5; 35][..], client).unwrap();
        forged = forged.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
        let far = k.wrapping_add(SequenceTracker::MAX_JUMP + 1 + forged % (1 << 30));
        device
            .send_to(&encode_datagram(&[record(far)]), client)
            .unwrap();
        garbage += 2;
    }
    let deadline = Instant::now() + Duration::from_secs(5);
    while sensor.counters().received + sensor.garbage() < 50 + garbage && Instant::now() < deadline
    {
        let _ = sensor.read(0.0).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let c = sensor.counters();
    assert_eq!(c.received, 50, "{c:?}");
    assert_eq!(c.lost, 0, "{c:?}");
    assert_eq!(sensor.garbage(), garbage, "{c:?}");
}
