//! Latency from the RDT datagram that carries a force drop to the stop frame on the serial line,
//! on loopback and a pty: a device thread plays the sensor (UDP) and the actuator (the pty's
//! controlling side), a control thread runs read -> decide -> write through the real drivers
//! ([`NetFtSensor`], [`LasAxis`]) as `vena run` does. The decision is a threshold standing in
//! for the detector (whose cost is benchmarked with vena-detect): this measures the I/O path.
//!
//! The loop is paced as `vena run` paces it ([`Pacer`]: a cycle on each datagram, or after 1 ms
//! without one). Prints p50/p99 over 1,000 events, then lets criterion time the event.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::io::{Read, Write};
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use vena_control::{AxisCommand, FeedAxis, ForceSensor};
use vena_hw::device::{sim_calibration, sim_las_config};
use vena_hw::driver::{LasAxis, LasAxisConfig, NetFtSensor, Pacer};
use vena_hw::las::{LasCommand, LasFrameDecoder, LasReply, LasRequest, LasStatus};
use vena_hw::netft::{RdtRecord, StatusWord, encode_datagram};

/// Newtons the control loop stops below.
const THRESHOLD_N: f64 = 0.5;

enum Event {
    Moving,
    Paused(Instant),
}

struct Bench {
    udp: UdpSocket,
    client: std::net::SocketAddr,
    sequence: u32,
    phase: f64,
    events: mpsc::Receiver<Event>,
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Bench {
    fn start() -> Bench {
        let udp = UdpSocket::bind("127.0.0.1:0").unwrap();
        let calibration = sim_calibration();
        let mut sensor = NetFtSensor::connect(udp.local_addr().unwrap(), &calibration).unwrap();
        let mut buf = [0_u8; 64];
        udp.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let (_, client) = udp.recv_from(&mut buf).unwrap(); // the start request
        let (master, name, slave) = vena_hw::serial::open_pty().unwrap();
        let mut feed = LasAxis::open(&name, LasAxisConfig::default()).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, events) = mpsc::channel();
        let s = Arc::clone(&stop);
        let actuator = std::thread::spawn(move || actuator(master, slave, &s, &tx));
        let s = Arc::clone(&stop);
        let control = std::thread::spawn(move || {
            let clock = Instant::now();
            let mut pacer = Pacer::new(Duration::from_millis(1));
            let mut fz = 0.0;
            while !s.load(Ordering::Relaxed) {
                let now = clock.elapsed().as_secs_f64();
                if let Ok(Some(r)) = sensor.read(now) {
                    fz = r.axial_n();
                }
                let _ = feed.read(now);
                let command = if fz < THRESHOLD_N {
                    AxisCommand::Stop
                } else {
                    AxisCommand::Velocity(0.01)
                };
                let _ = feed.write(now, command);
                pacer.wait(&sensor);
            }
        });
        Bench {
            udp,
            client,
            sequence: 0,
            phase: 0.0,
            events,
            stop,
            threads: vec![actuator, control],
        }
    }

    fn send(&mut self, fz: f64) {
        self.sequence += 1;
        let scale = sim_calibration().scale().unwrap();
        let record = RdtRecord {
            rdt_sequence: self.sequence,
            ft_sequence: self.sequence,
            status: StatusWord(0),
            counts: [0, 0, scale.force_counts(fz), 0, 0, 0],
        };
        self.udp
            .send_to(&encode_datagram(&[record]), self.client)
            .unwrap();
    }

    /// One event: load (the axis starts moving), then, at a spread-out phase of the control
    /// cycle (a golden-ratio sequence over 0..1 ms), the drop; the time to the stop frame.
    fn event(&mut self) -> Duration {
        self.send(1.0);
        loop {
            match self.events.recv_timeout(Duration::from_secs(5)).unwrap() {
                Event::Moving => break,
                Event::Paused(_) => {}
            }
        }
        self.phase = (self.phase + 0.618_034) % 1.0;
        // Sleep, not spin: a spinning bench thread would take a core from the loop under test.
        std::thread::sleep(Duration::from_secs_f64(self.phase * 1e-3));
        let t0 = Instant::now();
        self.send(0.1);
        loop {
            if let Event::Paused(t1) = self.events.recv_timeout(Duration::from_secs(5)).unwrap() {
                return t1.saturating_duration_since(t0);
            }
        }
    }
}

impl Drop for Bench {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// The actuator: replies to status reads, acknowledges writes, timestamps pause frames.
fn actuator(
    mut master: std::fs::File,
    _slave: std::fs::File,
    stop: &AtomicBool,
    events: &mpsc::Sender<Event>,
) {
    let config = sim_las_config();
    let mut decoder = LasFrameDecoder::requests();
    let mut buf = [0_u8; 512];
    while !stop.load(Ordering::Relaxed) {
        if !vena_hw::readiness::wait_readable(&master, Duration::from_millis(1)).unwrap_or(false) {
            continue;
        }
        let Ok(n) = master.read(&mut buf) else {
            continue;
        };
        let at = Instant::now();
        for frame in decoder.push(&buf[..n]).into_iter().flatten() {
            let Ok(request) = LasRequest::from_frame(&frame) else {
                continue;
            };
            for command in config.commands(&request) {
                match command {
                    LasCommand::Pause => {
                        let _ = events.send(Event::Paused(at));
                    }
                    LasCommand::MoveTo { .. } => {
                        let _ = events.send(Event::Moving);
                    }
                    _ => {}
                }
            }
            let reply = match &request {
                LasRequest::WriteRegisters { register, .. } => LasReply::Written {
                    id: config.id,
                    register: *register,
                    status: LasStatus::default(),
                },
                _ => LasReply::Status {
                    id: config.id,
                    status: LasStatus::default(),
                },
            };
            let _ = master.write_all(&reply.encode());
        }
    }
}

fn percentiles(n: usize) -> (Duration, Duration) {
    let mut bench = Bench::start();
    let mut latencies: Vec<Duration> = (0..n).map(|_| bench.event()).collect();
    latencies.sort();
    (latencies[n / 2], latencies[(n * 99).div_ceil(100) - 1])
}

fn stop_latency(c: &mut Criterion) {
    let (p50, p99) = percentiles(1000);
    println!(
        "stop latency: p50 {:.0} us, p99 {:.0} us over 1000 events",
        p50.as_secs_f64() * 1e6,
        p99.as_secs_f64() * 1e6
    );
    let mut bench = Bench::start();
    c.bench_function("rdt drop -> las stop frame (paced as vena run)", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| bench.event()).sum())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3));
    targets = stop_latency
}
criterion_main!(benches);
