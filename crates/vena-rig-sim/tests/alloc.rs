//! The drivers' steady-state cycle allocates nothing: after a warm-up, `NetFtSensor::read`,
//! `LasAxis::read` and `LasAxis::write` make no heap allocation, nor do the codecs under them.
//!
//! Its own test binary, because `allocation_counter` replaces the global allocator: a wrapper
//! around `std::alloc::System` that counts each allocation on the thread that makes it. Only
//! the measuring thread counts, so the test harness, other tests and the simulated devices'
//! threads (which allocate as they like) do not. Every wait is bounded.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use allocation_counter::{measure, opt_out};
use vena_hal::{AxisCommand, Clock, FeedAxis, ForceSensor, MonotonicClock};
use vena_hw::defaults::{sim_calibration, sim_las_config};
use vena_hw::driver::{LasAxis, LasAxisConfig, NetFtSensor, wait_for_record};
use vena_hw::las::{LasFrameDecoder, LasReply, LasRequest, LasStatus};
use vena_hw::netft::{RdtRecord, RdtRequest, StatusWord, decode_datagram, encode_datagram};
use vena_rig::profile_rig;
use vena_rig_sim::{DeviceConfig, RigDevices};

/// Cycles run before measuring (the first status, the first move, buffers reaching their size).
const WARM_UP: usize = 200;
/// Cycles measured.
const CYCLES: usize = 1000;

fn record(sequence: u32) -> RdtRecord {
    let k = sequence as i32;
    RdtRecord {
        rdt_sequence: sequence,
        ft_sequence: sequence.wrapping_mul(7),
        status: StatusWord(if sequence.is_multiple_of(97) {
            1 << 17
        } else {
            0
        }),
        counts: [k, -k, 1_000 * k, 3, -4, k % 11],
    }
}

/// The counter is installed and counts this thread only: a measurement of zero means something.
#[test]
fn the_counter_counts() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let info = measure(|| {
        std::hint::black_box(vec![1_u8; 10]);
    });
    assert_eq!(info.count_total, 1);
    // Another thread allocating all along is not counted here.
    let (started, stop) = (AtomicBool::new(false), AtomicBool::new(false));
    std::thread::scope(|s| {
        s.spawn(|| {
            let clock = Instant::now();
            started.store(true, Ordering::Release);
            while !stop.load(Ordering::Acquire) && clock.elapsed() < Duration::from_secs(2) {
                std::hint::black_box(vec![0_u8; 100]);
            }
        });
        let clock = Instant::now();
        while !started.load(Ordering::Acquire) && clock.elapsed() < Duration::from_secs(2) {
            std::thread::yield_now();
        }
        let info = measure(|| std::thread::sleep(Duration::from_millis(20)));
        stop.store(true, Ordering::Release);
        assert_eq!(info.count_total, 0, "{info:?}");
    });
}

/// The codecs on the drivers' path: decoding a datagram's records, cutting reply frames out of
/// the serial stream and reading them, encoding the requests of a cycle.
#[test]
fn codecs_allocate_nothing() {
    let config = sim_las_config();
    let datagram = encode_datagram(&(1..=10).map(record).collect::<Vec<_>>());
    let mut stream = Vec::new();
    for k in 0..8_i16 {
        let status = LasStatus {
            actual_position: 100 * k,
            ..LasStatus::default()
        };
        stream.extend_from_slice(&LasReply::Status { id: 1, status }.encode());
        stream.extend_from_slice(&[0x00, 0xAA, 0x13]); // line noise
        let written = LasReply::Written {
            id: 1,
            register: 0x29,
            status,
        };
        stream.extend_from_slice(&written.encode());
    }
    let mut decoder = LasFrameDecoder::replies();
    let mut cycle = |k: usize| {
        let mut sum = 0_i64;
        for r in decode_datagram(&datagram).unwrap() {
            sum += i64::from(r.counts[2]);
        }
        let mut positions = 0_i64;
        for chunk in stream.chunks(1 + k % 23) {
            decoder.feed(chunk, |event| {
                if let Ok(frame) = event
                    && let Ok(LasReply::Status { status, .. } | LasReply::Written { status, .. }) =
                        LasReply::from_frame(&frame)
                {
                    positions += i64::from(status.actual_position);
                }
            });
        }
        let requests = [
            config.read_status(),
            config.pause(),
            config.set_speed(config.speed_raw(0.01)),
            config.move_to(k as f64 % 16.0).unwrap(),
        ];
        let bytes: usize = requests.iter().map(|r| r.encode().len()).sum();
        let again = LasRequest::decode(&requests[3].encode()).unwrap();
        std::hint::black_box((sum, positions, bytes, again));
    };
    for k in 0..WARM_UP {
        cycle(k);
    }
    let info = measure(|| {
        for k in 0..CYCLES {
            cycle(k);
        }
    });
    eprintln!("codecs, {CYCLES} cycles: {info:?}");
    assert_eq!(info.count_total, 0, "{info:?}");
    // The collecting conveniences do allocate (for tests and tools, not for the drivers).
    let collecting = measure(|| {
        std::hint::black_box(LasFrameDecoder::replies().push(&stream));
        std::hint::black_box(encode_datagram(&[record(1)]));
    });
    assert!(collecting.count_total >= 2, "{collecting:?}");
}

/// `NetFtSensor::read` against a sensor played on a loopback socket: single records, buffered
/// batches, duplicates, late records, gaps and datagrams that are not records.
#[test]
fn netft_reads_allocate_nothing() {
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    fake.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut sensor = NetFtSensor::connect(fake.local_addr().unwrap(), &sim_calibration()).unwrap();
    let mut buf = [0_u8; 64];
    let (n, driver) = fake.recv_from(&mut buf).unwrap();
    assert_eq!(
        RdtRequest::decode(&buf[..n]),
        Ok(RdtRequest::start_real_time())
    );
    // Encoded beforehand: the datagram and whether it brings a fresh record.
    let mut datagrams: Vec<(Vec<u8>, bool)> = Vec::new();
    let mut head = 0_u32;
    for k in 0..WARM_UP + CYCLES {
        let (records, fresh) = match k % 6 {
            0 | 1 => {
                head += 1;
                (vec![record(head)], true)
            }
            2 => {
                let batch = (head + 1..=head + 10).map(record).collect();
                head += 10;
                (batch, true)
            }
            // The newest again (a duplicate), then one a few places back (late).
            3 => (vec![record(head)], false),
            4 => (vec![record(head - 3)], false),
            // Two lost.
            _ => {
                head += 3;
                (vec![record(head)], true)
            }
        };
        datagrams.push((encode_datagram(&records), fresh));
    }
    datagrams[WARM_UP + 10] = (vec![0x12; 7], false); // not records: ignored
    let clock = Instant::now();
    let mut fresh_readings = 0_usize;
    let mut cycle = |sensor: &mut NetFtSensor, (bytes, fresh): &(Vec<u8>, bool)| {
        opt_out(|| {
            fake.send_to(bytes, driver).unwrap();
        });
        assert!(sensor.wait_for_records(Duration::from_secs(1)).unwrap());
        let reading = sensor.read(clock.elapsed().as_secs_f64()).unwrap();
        assert_eq!(reading.is_some(), *fresh);
        fresh_readings += usize::from(reading.is_some());
    };
    for datagram in &datagrams[..WARM_UP] {
        cycle(&mut sensor, datagram);
    }
    let info = measure(|| {
        for datagram in &datagrams[WARM_UP..] {
            cycle(&mut sensor, datagram);
        }
        sensor.tare(clock.elapsed().as_secs_f64()).unwrap();
    });
    eprintln!("NetFtSensor::read, {CYCLES} datagrams: {info:?}");
    assert_eq!(info.count_total, 0, "{info:?}");
    let expected = datagrams.iter().filter(|(_, fresh)| *fresh).count();
    assert_eq!(fresh_readings, expected);
    // Duplicates and late records dropped, losses counted (two a round, and the record the
    // datagram that is not one replaced).
    let rounds = ((WARM_UP + CYCLES) / 6) as u64;
    let counters = sensor.counters();
    assert_eq!(counters.duplicated, 2 * rounds);
    assert_eq!(counters.lost, 2 * rounds + 1);
}

/// The loop of `vena run` on the simulated devices (sensor over UDP, actuator on a pty): paced on
/// the sensor, each cycle reads the sensor and the axis and writes a command that changes every
/// 100 cycles (moves at three speeds, stops). What is measured is allocation, not timing: on a
/// loaded host the devices' threads may not be scheduled for tens of milliseconds, so a cycle
/// waits up to 20 ms for a record (not `vena run`'s 1 ms) and the axis's no-reply watchdog is
/// relaxed; the driver's own tests cover those deadlines.
#[test]
fn device_cycles_allocate_nothing() {
    let (rig, _) = profile_rig(
        "rabbit-ear",
        Some(1000.0),
        1,
        vena_control::AxisModel::default(),
    )
    .unwrap();
    let config = DeviceConfig {
        netft: "127.0.0.1:0".parse().unwrap(),
        http: "127.0.0.1:0".parse().unwrap(),
        rate_hz: 1000.0,
        ..DeviceConfig::default()
    };
    let devices = RigDevices::start(rig, &config).unwrap();
    let mut sensor = NetFtSensor::connect(devices.netft_addr(), &sim_calibration()).unwrap();
    let relaxed = LasAxisConfig {
        no_reply_after: 10.0,
        no_reply_requests: 100_000,
        ..LasAxisConfig::default()
    };
    let mut axis = LasAxis::open(devices.feed_path(), relaxed).unwrap();
    let mut clock = MonotonicClock::new();
    let mut last_reply = None;
    // One cycle: whether the sensor had a fresh record, whether a new status reply came.
    let mut cycle = |k: usize| {
        let deadline = clock.now() + 20e-3;
        wait_for_record(&sensor, &mut clock, deadline);
        let now = clock.now();
        let reading = sensor.read(now).unwrap().is_some();
        let state = axis.read(now).unwrap();
        assert_eq!(state.fault, None);
        let reply = axis.last_reply_t() != last_reply;
        last_reply = axis.last_reply_t();
        let command = match (k / 100) % 5 {
            0 | 3 => AxisCommand::Velocity(0.002),
            1 => AxisCommand::Velocity(0.004),
            2 => AxisCommand::Stop,
            _ => AxisCommand::Velocity(-0.003),
        };
        axis.write(now, command).unwrap();
        (usize::from(reading), usize::from(reply))
    };
    for k in 0..WARM_UP {
        cycle(k);
    }
    let (mut readings, mut replies) = (0, 0);
    let started = Instant::now();
    let info = measure(|| {
        for k in WARM_UP..WARM_UP + CYCLES {
            let (reading, reply) = cycle(k);
            readings += reading;
            replies += reply;
        }
    });
    let took = started.elapsed();
    eprintln!(
        "{CYCLES} device cycles in {took:?} ({readings} sensor readings, {replies} axis status \
         replies): {info:?}"
    );
    assert_eq!(info.count_total, 0, "{info:?}");
    // The loop did real work: fresh records and status replies in most cycles.
    assert!(readings > CYCLES / 2, "{readings} readings");
    assert!(replies > CYCLES / 10, "{replies} status replies");
    devices.shutdown();
}
