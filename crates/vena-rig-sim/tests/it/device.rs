//! The simulated devices against the client drivers, on loopback and a pty (bounded waits).

use std::time::{Duration, Instant};

use vena_hal::{AxisCommand, AxisFault, FeedAxis, ForceSensor};
use vena_hw::driver::{LasAxis, LasAxisConfig, NetFtSensor, fetch_calibration};
use vena_rig::profile_rig;
use vena_rig_sim::{DeviceConfig, DeviceFaults, RigDevices};

fn start(faults: DeviceFaults) -> RigDevices {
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
        faults,
        ..DeviceConfig::default()
    };
    RigDevices::start(rig, &config).unwrap()
}

/// The axis's state from a status reply newer than the last one (bounded: 2 s, 2000 reads).
fn fresh_state(axis: &mut LasAxis, now: impl Fn() -> f64) -> vena_hal::AxisState {
    let before = axis.last_reply_t();
    let deadline = Instant::now() + Duration::from_secs(2);
    for _ in 0..2000 {
        let s = axis.read(now()).unwrap();
        if axis.last_reply_t() != before {
            return s;
        }
        if Instant::now() > deadline {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("no new status reply in 2 s");
}

#[test]
fn sensor_streams_and_axis_moves() {
    let devices = start(DeviceFaults::default());
    let calibration = fetch_calibration(devices.http_addr(), Duration::from_secs(2)).unwrap();
    assert_eq!(calibration, vena_hw::defaults::sim_calibration());
    let mut sensor = NetFtSensor::connect(devices.netft_addr(), &calibration).unwrap();
    let clock = Instant::now();
    let mut readings = 0;
    for _ in 0..2000 {
        if sensor
            .read(clock.elapsed().as_secs_f64())
            .unwrap()
            .is_some()
        {
            readings += 1;
        }
        if readings >= 50 {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(readings >= 50, "only {readings} readings");
    sensor.tare(clock.elapsed().as_secs_f64()).unwrap();
    assert!(sensor.counters().received >= 50);

    // What is checked is the axis's behaviour, not the host's timing: on a loaded host the
    // device's thread may not be scheduled for tens of milliseconds, so the no-reply watchdog
    // is relaxed (`silent_axis_reports_no_reply` tests it) and each state that is asserted on
    // is a fresh one, from a status reply newer than the last.
    let relaxed = LasAxisConfig {
        no_reply_after: 10.0,
        no_reply_requests: 100_000,
        ..LasAxisConfig::default()
    };
    let mut axis = LasAxis::open(devices.feed_path(), relaxed).unwrap();
    let now = || clock.elapsed().as_secs_f64();
    let start = fresh_state(&mut axis, now);
    assert_eq!(start.fault, None);
    // A loop that commands 10 mm/s every cycle: the move's target (100 ms ahead) is renewed,
    // so the axis goes on past one horizon (1 mm). The speed is measured over the positions of
    // the status replies, at their arrival, from 0.5 mm on (past the acceleration).
    let mut track: Vec<(f64, f64)> = Vec::new();
    let mut last_reply = axis.last_reply_t();
    for _ in 0..5000 {
        let t = now();
        let s = axis.read(t).unwrap();
        assert_eq!(s.fault, None);
        if axis.last_reply_t() != last_reply && s.position > start.position + 0.5e-3 {
            track.push((axis.last_reply_t().unwrap(), s.position));
        }
        last_reply = axis.last_reply_t();
        if s.position > start.position + 2e-3 {
            break;
        }
        axis.write(t, AxisCommand::Velocity(0.01)).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let moving = fresh_state(&mut axis, now);
    assert!(moving.position > start.position + 2e-3, "{moving:?}");
    // At the speed asked for (10 mm/s): the driver selected speed mode, where the target speed
    // acts (in positioning mode the actuator moves at its own 25 mm/s).
    let (&(ta, pa), &(tb, pb)) = (track.first().unwrap(), track.last().unwrap());
    let speed = (pb - pa) / (tb - ta);
    assert!(
        speed > 0.008 && speed < 0.012,
        "{speed} m/s over {} replies",
        track.len()
    );
    // Commands stop coming (a dead host): the axis stops by itself within one horizon.
    std::thread::sleep(Duration::from_millis(300));
    let left = fresh_state(&mut axis, now);
    assert!(
        left.position < moving.position + 1.05e-3,
        "{left:?} after {moving:?}"
    );
    std::thread::sleep(Duration::from_millis(20));
    let still = fresh_state(&mut axis, now);
    assert_eq!(
        (still.position, still.velocity),
        (left.position, 0.0),
        "{still:?}"
    );
    axis.write(now(), AxisCommand::Stop).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let a = fresh_state(&mut axis, now);
    std::thread::sleep(Duration::from_millis(20));
    let b = fresh_state(&mut axis, now);
    assert_eq!(a.position, b.position);
    assert_eq!(b.velocity, 0.0);
    devices.shutdown();
}

#[test]
fn silent_axis_reports_no_reply() {
    let devices = start(DeviceFaults {
        feed_silent_after_s: Some(0.0),
        ..DeviceFaults::default()
    });
    // The fault clock starts with the session: the first start-streaming request.
    let calibration = vena_hw::defaults::sim_calibration();
    let _sensor = NetFtSensor::connect(devices.netft_addr(), &calibration).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    let mut axis = LasAxis::open(devices.feed_path(), LasAxisConfig::default()).unwrap();
    let clock = Instant::now();
    // A 1 kHz loop for at most 0.5 s. After the first read (which waits for a first status),
    // reads do not wait for the silent axis: on average far below the 3 ms reply timeout.
    let mut fault = axis.read(clock.elapsed().as_secs_f64()).unwrap().fault;
    let (mut reads, mut reading) = (0_u32, Duration::ZERO);
    for _ in 0..500 {
        if fault.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
        let t = Instant::now();
        fault = axis.read(clock.elapsed().as_secs_f64()).unwrap().fault;
        reading += t.elapsed();
        reads += 1;
    }
    assert_eq!(fault, Some(AxisFault::NoReply));
    assert!(reads >= 5, "{reads} reads");
    let mean = reading / reads;
    assert!(
        mean < Duration::from_micros(1500),
        "a read took {mean:?} on average"
    );
}

#[test]
fn streams_at_7_khz_and_in_buffered_batches() {
    use std::net::UdpSocket;
    use vena_hw::netft::{RdtCommand, RdtRequest, decode_datagram};
    let (rig, _) = profile_rig(
        "rabbit-ear",
        Some(7000.0),
        1,
        vena_control::AxisModel::default(),
    )
    .unwrap();
    let config = DeviceConfig {
        netft: "127.0.0.1:0".parse().unwrap(),
        http: "127.0.0.1:0".parse().unwrap(),
        rate_hz: 7000.0,
        buffered_records: 10,
        ..DeviceConfig::default()
    };
    let devices = RigDevices::start(rig, &config).unwrap();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.connect(devices.netft_addr()).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut buf = [0_u8; 36 * 64];
    // Real time for 0.5 s. The rate is read from the records' F/T sequence (the rig's sample
    // count) against the time they arrived: a loaded host may not schedule the device's thread
    // for a while (it then skips rather than bursts), which thins the records but not their rate.
    socket
        .send(&RdtRequest::start_real_time().encode())
        .unwrap();
    let (clock, mut records, mut datagrams) = (Instant::now(), 0, 0);
    let mut first: Option<(Instant, u32)> = None;
    let mut last: Option<(Instant, u32)> = None;
    while clock.elapsed() < Duration::from_millis(500) {
        if let Ok(n) = socket.recv(&mut buf) {
            let mut decoded = decode_datagram(&buf[..n]).unwrap();
            records += decoded.len();
            datagrams += 1;
            if let Some(r) = decoded.next_back() {
                let at = (Instant::now(), r.ft_sequence);
                first.get_or_insert(at);
                last = Some(at);
            }
        }
    }
    assert!(records >= 100, "{records} records in 0.5 s");
    let ((t0, s0), (t1, s1)) = (first.unwrap(), last.unwrap());
    let rate = f64::from(s1 - s0) / (t1 - t0).as_secs_f64();
    assert!(
        (6300.0..7700.0).contains(&rate),
        "{rate:.0} samples/s over {:?}",
        t1 - t0
    );
    assert_eq!(
        records, datagrams,
        "real-time mode sends one record a datagram"
    );
    // Buffered: 10 records a datagram; a sample count stops the stream.
    socket.send(&RdtRequest::stop().encode()).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    while socket.recv(&mut buf).is_ok() {}
    let buffered = RdtRequest {
        command: RdtCommand::StartBuffered,
        sample_count: 100,
    };
    socket.send(&buffered.encode()).unwrap();
    let mut sizes = Vec::new();
    while let Ok(n) = socket.recv(&mut buf) {
        sizes.push(decode_datagram(&buf[..n]).unwrap().len());
        if sizes.len() > 20 {
            break;
        }
    }
    assert_eq!(sizes, vec![10; 10], "{sizes:?}");
}

/// The simulated sensor's web server answers each connection on its own: clients that connect
/// and send nothing, or half a request, and hold the socket do not hold up the next one.
#[test]
fn web_server_serves_clients_concurrently() {
    use std::io::{Read, Write};
    use std::net::TcpStream;
    let devices = start(DeviceFaults::default());
    let addr = devices.http_addr();
    let silent = TcpStream::connect_timeout(&addr, Duration::from_secs(1)).unwrap();
    let mut half = TcpStream::connect_timeout(&addr, Duration::from_secs(1)).unwrap();
    half.write_all(b"GET /netftapi2.xml HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        .unwrap();
    // Both held open and unanswered: the server has accepted them by now.
    std::thread::sleep(Duration::from_millis(50));
    for _ in 0..3 {
        let clock = Instant::now();
        let calibration = fetch_calibration(addr, Duration::from_millis(500)).unwrap();
        assert_eq!(calibration, vena_hw::defaults::sim_calibration());
        let took = clock.elapsed();
        assert!(took < Duration::from_millis(500), "took {took:?}");
    }
    // The half request, finished, is answered too.
    half.write_all(b"\r\n").unwrap();
    half.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut reply = String::new();
    half.read_to_string(&mut reply).unwrap();
    assert!(reply.starts_with("HTTP/1.1 200 OK\r\n"), "{reply}");
    assert!(reply.contains("<cfgcpf>1000000</cfgcpf>"), "{reply}");
    // The silent one is closed at the server's deadline (2 s), not held for ever.
    let mut silent = silent;
    silent
        .set_read_timeout(Some(Duration::from_secs(4)))
        .unwrap();
    let clock = Instant::now();
    let mut rest = Vec::new();
    assert_eq!(silent.read_to_end(&mut rest).unwrap(), 0);
    assert!(clock.elapsed() < Duration::from_secs(3));
    devices.shutdown();
}

/// One client at a time drives the actuator: a second open of the same serial device fails at
/// once as busy, naming the device, and the first goes on; once the first is closed, the device
/// opens again.
#[test]
fn a_second_client_of_the_actuator_is_told_it_is_in_use() {
    let devices = start(DeviceFaults::default());
    let path = devices.feed_path().to_string();
    let mut first = LasAxis::open(&path, LasAxisConfig::default()).unwrap();
    let err = LasAxis::open(&path, LasAxisConfig::default()).unwrap_err();
    let text = format!("{err}: {}", std::error::Error::source(&err).unwrap());
    assert!(text.contains(&path) && text.contains("in use"), "{text}");
    let cause = std::error::Error::source(&err)
        .and_then(|c| c.downcast_ref::<std::io::Error>())
        .unwrap();
    assert_eq!(cause.kind(), std::io::ErrorKind::ResourceBusy);
    // The first client still talks to the actuator.
    let clock = Instant::now();
    let mut answered = false;
    for _ in 0..200 {
        let now = clock.elapsed().as_secs_f64();
        if first.read(now).is_ok() && first.last_reply_t().is_some() {
            answered = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(answered, "the first client lost the actuator");
    drop(first);
    LasAxis::open(&path, LasAxisConfig::default()).expect("free again once the first is closed");
}

/// One request on its own connection to the simulated web server; the whole reply (at most 2 s).
fn http_raw(addr: std::net::SocketAddr, request: &[u8]) -> String {
    use std::io::{Read, Write};
    let mut conn = std::net::TcpStream::connect_timeout(&addr, Duration::from_secs(1)).unwrap();
    conn.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    conn.write_all(request).unwrap();
    let mut reply = Vec::new();
    let _ = conn.read_to_end(&mut reply);
    String::from_utf8_lossy(&reply).into_owned()
}

/// The web server answers as HTTP asks: the page with a query, HEAD without a body, 400 for
/// what is not an HTTP/1.x request, 405 for another method on a page that exists, 404 else.
#[test]
fn web_server_answers_each_request_with_its_status() {
    let devices = start(DeviceFaults::default());
    let addr = devices.http_addr();
    let get = http_raw(addr, b"GET /netftapi2.xml?x=1 HTTP/1.1\r\nHost: a\r\n\r\n");
    assert!(get.starts_with("HTTP/1.1 200 OK\r\n"), "{get}");
    assert!(get.contains("<cfgcpf>1000000</cfgcpf>"), "{get}");
    let head = http_raw(addr, b"HEAD /netftapi2.xml HTTP/1.1\r\n\r\n");
    assert!(head.starts_with("HTTP/1.1 200 OK\r\n"), "{head}");
    assert!(
        head.ends_with("\r\n\r\n") && !head.contains("cfgcpf"),
        "{head}"
    );
    for bad in [
        &b"GARBAGE\r\n\r\n"[..],
        b"GET /netftapi2.xml\r\n\r\n",
        b"GET /netftapi2.xml HTTP/9.9\r\n\r\n",
        b"\x16\x03\x01\x00\xa5\x01\x00\x00\xa1\x03\x03\r\n\r\n",
    ] {
        let reply = http_raw(addr, bad);
        assert!(
            reply.starts_with("HTTP/1.1 400 Bad Request\r\n"),
            "{bad:?}: {reply}"
        );
    }
    // A head too long to be one.
    let mut long = b"GET /netftapi2.xml HTTP/1.1\r\nX: ".to_vec();
    long.extend(std::iter::repeat_n(b'a', 20_000));
    let reply = http_raw(addr, &long);
    assert!(reply.starts_with("HTTP/1.1 400 Bad Request\r\n"), "{reply}");
    for method in ["POST", "PUT", "DELETE"] {
        let reply = http_raw(
            addr,
            format!("{method} /netftapi2.xml HTTP/1.1\r\n\r\n").as_bytes(),
        );
        assert!(
            reply.starts_with("HTTP/1.1 405 Method Not Allowed\r\n")
                && reply.contains("Allow: GET, HEAD\r\n"),
            "{method}: {reply}"
        );
    }
    let reply = http_raw(addr, b"POST /nothing HTTP/1.1\r\n\r\n");
    assert!(reply.starts_with("HTTP/1.1 404 Not Found\r\n"), "{reply}");
    let reply = http_raw(addr, b"GET /nothing HTTP/1.1\r\n\r\n");
    assert!(reply.starts_with("HTTP/1.1 404 Not Found\r\n"), "{reply}");
    devices.shutdown();
}

/// 130 connections held open and silent: the excess is refused at once (503), and a new client
/// is served within a bounded time (the held ones' 2 s deadline), not after all of them.
#[test]
fn web_server_survives_130_held_connections() {
    use std::io::Read;
    let devices = start(DeviceFaults::default());
    let addr = devices.http_addr();
    // 5 s each: past the listen backlog (128), a SYN the server has not drained yet is sent
    // again after 1 s.
    let connect = || std::net::TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    let held: Vec<std::net::TcpStream> = (0..130).map(|_| connect()).collect();
    // The excess is answered 503 and closed quickly.
    let mut refused = 0;
    let clock = Instant::now();
    for mut conn in held.iter().skip(100).take(10) {
        conn.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
        let mut reply = String::new();
        let _ = conn.read_to_string(&mut reply);
        if reply.starts_with("HTTP/1.1 503 Service Unavailable\r\n") {
            refused += 1;
        }
    }
    assert_eq!(refused, 10, "the excess was not refused");
    assert!(
        clock.elapsed() < Duration::from_secs(2),
        "{:?}",
        clock.elapsed()
    );
    // A new client (retrying while told busy) gets the page within 4 s, at most 40 tries.
    let clock = Instant::now();
    let mut served = false;
    for _ in 0..40 {
        if clock.elapsed() > Duration::from_secs(4) {
            break;
        }
        let reply = http_raw(addr, b"GET /netftapi2.xml HTTP/1.1\r\n\r\n");
        if reply.starts_with("HTTP/1.1 200 OK\r\n") {
            served = true;
            break;
        }
        assert!(reply.starts_with("HTTP/1.1 503"), "{reply}");
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(served, "not served within {:?}", clock.elapsed());
    // The driver's fetch retries while busy: it reads the page within its time too.
    let more: Vec<std::net::TcpStream> = (0..30).map(|_| connect()).collect();
    let calibration = fetch_calibration(addr, Duration::from_secs(4)).unwrap();
    assert_eq!(calibration, vena_hw::defaults::sim_calibration());
    drop((held, more));
    devices.shutdown();
}

/// A host that asks for status and never reads the replies fills the pty's buffer: the
/// actuator drops what does not fit, as a serial line would, and the devices still shut down
/// (a blocking write used to hang the actuator's thread, and the shutdown with it).
#[test]
fn devices_shut_down_when_the_host_stops_reading() {
    use std::io::Write;
    let devices = start(DeviceFaults::default());
    // Opening the axis puts the line in raw mode; then a second handle only writes.
    let axis = LasAxis::open(devices.feed_path(), LasAxisConfig::default()).unwrap();
    let mut line = std::fs::OpenOptions::new()
        .write(true)
        .open(devices.feed_path())
        .unwrap();
    let request = vena_hw::defaults::sim_las_config().read_status().encode();
    // 2000 replies of 20 bytes and more: far past a pty's 4 KiB buffer.
    for _ in 0..2000 {
        line.write_all(&request).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    let (done, finished) = std::sync::mpsc::channel();
    let stopper = std::thread::spawn(move || {
        devices.shutdown();
        let _ = done.send(());
    });
    assert!(
        finished.recv_timeout(Duration::from_secs(5)).is_ok(),
        "the devices did not shut down within 5 s"
    );
    stopper.join().unwrap();
    drop(axis);
}
