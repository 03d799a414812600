//! Latency from the RDT datagram that carries a force the feed must stop on to the stop frame
//! on the serial line, on loopback and a pty, through the loop `vena run` uses: the runner of
//! vena-control ([`run_trial`], paced on the sensor's records) driving the real drivers
//! ([`DeviceRig`]: [`NetFtSensor`], [`LasAxis`]) with the controller and its supervisor,
//! configured as `vena run` configures them on the devices ([`las_margins`]).
//!
//! A device thread streams the sensor at 1 kHz (UDP) and plays the actuator (the pty's
//! controlling side). Each event is one trial: it starts, the feed moves (approach), and at a
//! spread-out phase of the stream an overload datagram arrives (2 N, above the 1.5 N force
//! limit): the supervisor's stop. The detector's own cost (ns per sample) is benchmarked in
//! vena-detect; this measures the whole path from the datagram to the frame. Prints p50/p99
//! over 1,000 events, then lets criterion time the event.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::io::{Read, Write};
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use vena_bench::{FeedEvent, StopEvents, Workers, device_config, p50_p99, run_trials};
use vena_hw::defaults::{sim_calibration, sim_las_config};
use vena_hw::driver::{DeviceRig, LasAxis, LasAxisConfig, NetFtSensor};
use vena_hw::las::{LasCommand, LasFrameDecoder, LasReply, LasRequest, LasStatus};
use vena_hw::netft::{RdtRecord, StatusWord, encode_datagram};
use vena_runtime::devices::las_margins;

/// The overload the supervisor stops on, in N (its limit: 1.5 N).
const OVERLOAD_N: f64 = 2.0;

/// The sensor's stream: the force it sends, in N (an f64's bits), and its sequence.
struct Stream {
    udp: UdpSocket,
    client: std::net::SocketAddr,
    force: AtomicU64,
    sequence: AtomicU64,
}

impl Stream {
    fn send(&self) {
        let n = self.sequence.fetch_add(1, Ordering::Relaxed) as u32 + 1;
        let fz = f64::from_bits(self.force.load(Ordering::Relaxed));
        let scale = sim_calibration().scale().unwrap();
        let record = RdtRecord {
            rdt_sequence: n,
            ft_sequence: n,
            status: StatusWord(0),
            counts: [0, 0, scale.force_counts(fz), 0, 0, 0],
        };
        let _ = self.udp.send_to(&encode_datagram(&[record]), self.client);
    }

    fn set(&self, fz: f64) {
        self.force.store(fz.to_bits(), Ordering::Relaxed);
    }
}

struct Bench {
    stream: Arc<Stream>,
    events: StopEvents,
    /// Last: the threads are joined on drop.
    _workers: Workers,
}

impl Bench {
    fn start() -> Bench {
        let udp = UdpSocket::bind("127.0.0.1:0").unwrap();
        let calibration = sim_calibration();
        let sensor = NetFtSensor::connect(udp.local_addr().unwrap(), &calibration).unwrap();
        let mut buf = [0_u8; 64];
        udp.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let (_, client) = udp.recv_from(&mut buf).unwrap(); // the start request
        let stream = Arc::new(Stream {
            udp,
            client,
            force: AtomicU64::new(0f64.to_bits()),
            sequence: AtomicU64::new(0),
        });
        let (master, name, slave) = vena_hw::serial::open_pty().unwrap();
        let feed_config = LasAxisConfig::default();
        let feed = LasAxis::open(&name, feed_config).unwrap();
        let mut workers = Workers::new();
        let (tx, events) = mpsc::channel();
        let s = workers.quit();
        workers.spawn(move || actuator(master, slave, &s, &tx));
        let st = Arc::clone(&stream);
        workers.spawn_stream(Duration::from_millis(1), move || st.send());
        let ts = workers.trial_stop();
        workers.spawn_control(move || {
            let config = device_config(
                1000.0,
                &las_margins(&vena_control::RigConfig::paper_robot(), &feed_config),
            )
            .unwrap();
            let mut rig = DeviceRig { sensor, feed };
            run_trials(&mut rig, &config, &ts, Duration::ZERO);
        });
        Bench {
            stream,
            events: StopEvents::new(events, Duration::from_secs(5)),
            _workers: workers,
        }
    }

    /// One event (see [`StopEvents::measure`]): the overload datagram to the stop frame.
    fn event(&mut self) -> Duration {
        let stream = &self.stream;
        self.events
            .measure(
                || {
                    stream.set(OVERLOAD_N);
                    let t0 = Instant::now();
                    stream.send();
                    t0
                },
                || stream.set(0.0),
            )
            .unwrap()
    }
}

/// The actuator: replies to status reads, acknowledges writes, timestamps pause frames.
fn actuator(
    mut master: std::fs::File,
    _slave: std::fs::File,
    stop: &AtomicBool,
    events: &mpsc::Sender<FeedEvent>,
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
                        let _ = events.send(FeedEvent::Stopped(at));
                    }
                    LasCommand::MoveTo { .. } => {
                        let _ = events.send(FeedEvent::Moving);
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
    p50_p99(&mut latencies).unwrap()
}

fn stop_latency(c: &mut Criterion) {
    let (p50, p99) = percentiles(1000);
    println!(
        "stop latency: p50 {:.0} us, p99 {:.0} us over 1000 events",
        p50.as_secs_f64() * 1e6,
        p99.as_secs_f64() * 1e6
    );
    let mut bench = Bench::start();
    c.bench_function("rdt overload -> las stop frame (vena run's runner)", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| bench.event()).sum())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3));
    targets = stop_latency
}
criterion_main!(benches);
