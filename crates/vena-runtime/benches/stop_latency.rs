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
//! vena-detect; this measures the whole path from the datagram to the frame.
//!
//! It prints a table of p50/p99 over 1,000 events for three hosts, one after the other in one
//! run: idle; both cores loaded by a CPU hog the bench starts and stops itself (one spinning
//! thread per core, at normal priority), without real-time priority; and so loaded with the
//! control loop and the robot's threads under `SCHED_FIFO` 50 (`vena_rt::make_realtime`, as
//! `vena run` and `vena rig-sim` ask; the bench's thread that sends the overload too, as the
//! sensor's part). Then criterion times the event under that priority, the hog stopped.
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

/// A CPU hog: one spinning thread per core, at normal priority, until dropped.
struct Hog {
    quit: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Hog {
    fn start() -> Hog {
        let quit = Arc::new(AtomicBool::new(false));
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        let threads = (0..cores)
            .map(|_| {
                let quit = Arc::clone(&quit);
                std::thread::spawn(move || {
                    let mut x = 1_u64;
                    while !quit.load(Ordering::Relaxed) {
                        x = std::hint::black_box(x.wrapping_mul(6_364_136_223_846_793_005));
                    }
                })
            })
            .collect();
        Hog { quit, threads }
    }
}

impl Drop for Hog {
    fn drop(&mut self) {
        self.quit.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

impl Bench {
    /// The bench's robot and loop; their threads under `SCHED_FIFO` at `rt` if given.
    fn start(rt: Option<u8>) -> Bench {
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
        workers.spawn(move || {
            realtime(rt);
            actuator(master, slave, &s, &tx);
        });
        let st = Arc::clone(&stream);
        let quit = workers.quit();
        workers.spawn(move || {
            realtime(rt);
            while !quit.load(Ordering::Relaxed) {
                st.send();
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        let ts = workers.trial_stop();
        workers.spawn_control(move || {
            realtime(rt);
            // A warm-up of 16 records before each trial, as `vena run` warms up (0.2 s): the
            // sensor's tare averages the last 16 records it read, and without one a trial
            // tared on the records its predecessor read last, the overload among them, and
            // the next overload then read below the force limit (19 events of 628 timed out
            // on an idle host; none with it).
            let config = vena_control::RunnerConfig {
                warm_up: Some(vena_control::WarmUp {
                    max_wait: 2.0,
                    min_records: 16,
                    min_time: 0.0,
                }),
                ..device_config(
                    1000.0,
                    &las_margins(&vena_control::RigConfig::paper_robot(), &feed_config),
                )
                .unwrap()
            };
            let mut rig = DeviceRig { sensor, feed };
            run_trials(&mut rig, &config, &ts, Duration::ZERO);
        });
        Bench {
            stream,
            events: StopEvents::new(events, Duration::from_secs(5)),
            _workers: workers,
        }
    }

    /// One event (see [`StopEvents::measure`]): the overload datagram to the stop frame; `None`
    /// when none came within the timeout.
    fn try_event(&mut self) -> Option<Duration> {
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
            .ok()
    }

    fn event(&mut self) -> Duration {
        self.try_event().unwrap()
    }
}

/// Real-time priority for the calling bench thread, if asked; the bench says when refused.
fn realtime(rt: Option<u8>) {
    if let Some(line) = vena_rt::make_realtime(rt).note("a bench thread") {
        eprintln!("{line}");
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

/// `n` events on a bench with threads at `rt`: p50, p99 and the events that timed out, within
/// `budget` of wall time (a loaded host without priority can starve the loop for seconds).
fn percentiles(
    n: usize,
    rt: Option<u8>,
    budget: Duration,
) -> (Option<(Duration, Duration)>, usize, usize) {
    let mut bench = Bench::start(rt);
    // This thread sends the overload: the sensor's part, at the robot's priority.
    let measuring = vena_rt::make_realtime(rt);
    let start = Instant::now();
    let (mut latencies, mut timed_out) = (Vec::new(), 0);
    while latencies.len() + timed_out < n && start.elapsed() < budget {
        match bench.try_event() {
            Some(l) => latencies.push(l),
            None => timed_out += 1,
        }
    }
    if measuring.fifo {
        vena_rt::leave_realtime().unwrap();
    }
    let measured = latencies.len();
    (p50_p99(&mut latencies), measured, timed_out)
}

fn stop_latency(c: &mut Criterion) {
    let ms = |d: Duration| format!("{:.2} ms", d.as_secs_f64() * 1e3);
    println!("| host | real-time priority | events | timed out | p50 | p99 |");
    println!("|---|---|---|---|---|---|");
    let rows: [(&str, bool, Option<u8>); 3] = [
        ("no hog", false, None),
        ("both cores loaded (bench's hog)", true, None),
        (
            "both cores loaded (bench's hog)",
            true,
            Some(vena_rt::DEFAULT_PRIORITY),
        ),
    ];
    for (host, loaded, rt) in rows {
        let hog = loaded.then(Hog::start);
        let (p, measured, timed_out) = percentiles(1000, rt, Duration::from_secs(120));
        drop(hog);
        let (p50, p99) = p.map_or(("-".into(), "-".into()), |(a, b)| (ms(a), ms(b)));
        let priority = rt.map_or("none".into(), |p| format!("SCHED_FIFO {p}"));
        println!("| {host} | {priority} | {measured} | {timed_out} | {p50} | {p99} |");
    }
    // Criterion times the event as `vena run` runs by default: under SCHED_FIFO (on a shared
    // host without it, an event can starve past the timeout).
    let rt = Some(vena_rt::DEFAULT_PRIORITY);
    let mut bench = Bench::start(rt);
    let measuring = vena_rt::make_realtime(rt);
    c.bench_function("rdt overload -> las stop frame (vena run's runner)", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| bench.event()).sum())
    });
    if measuring.fifo {
        vena_rt::leave_realtime().unwrap();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3));
    targets = stop_latency
}
criterion_main!(benches);
