//! The simulated devices of the rig, on the real wire protocols: a Net F/T sensor answering RDT
//! requests over UDP (and its calibration page over HTTP), a LAS actuator on a pseudo-terminal,
//! and, when asked for ([`DeviceConfig::impedance`]), an LCR meter at the needle's tip over SCPI
//! on TCP. One [`SimRig`] behind a mutex is all of them: the sensor thread reads its force
//! sensor, the serial thread drives its feed axis, the meter measures the medium at its tip, so
//! the force and the impedance follow the needle the actuator moves.
//!
//! Each new stream (a start request after a stop, or from a new client) begins a fresh subject:
//! the rig as new ([`SimRig::fresh`]), the needle withdrawn, its clock and the session from 0.
//! Time on the rig is the wall clock since the subject began. Faults are injected from a time
//! on, counted from the session's start (the subject's start-streaming request).
//!
//! The positioning stages have controllers of their own, each playing vena-rig's
//! `SimStages`: a Grbl controller on a pty ([`GrblPeer`]) and a ROS 2
//! `joint_trajectory_controller` ([`StagePeer`]).

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use vena_rig::SimRig;

use vena_hw::defaults::{sim_calibration, sim_las_config};
use vena_hw::las::LasConfig;
use vena_hw::netft::Calibration;

mod grbl;
mod las;
mod lcr;
mod netft;
pub mod ros2;
pub mod ros2_stages;

pub use grbl::GrblPeer;
pub use lcr::DEFAULT_MEASURING_TIME_S;
pub use ros2_stages::{StagePeer, StagePeerConfig};
pub use vena_rig::TRUTH_PATH;

/// Faults to inject. Percentages are of records sent; times in s from the session's start.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DeviceFaults {
    /// Records dropped, in percent.
    pub loss_pct: f64,
    /// Records sent after the next one, in percent.
    pub reorder_pct: f64,
    /// Records sent twice, in percent.
    pub duplicate_pct: f64,
    /// The sensor stops streaming.
    pub stall_after_s: Option<f64>,
    /// The status word reports an error (bit 31).
    pub status_error_after_s: Option<f64>,
    /// The status word reports saturation (bit 17).
    pub saturate_after_s: Option<f64>,
    /// The actuator stops replying (it still obeys).
    pub feed_silent_after_s: Option<f64>,
    /// The actuator reports a fault code.
    pub feed_fault_after_s: Option<f64>,
    /// The LCR meter stops replying (it still reads its requests).
    pub impedance_silent_after_s: Option<f64>,
}

/// The port of the simulated sensor's web server by default: not 8080, `vena serve`'s, so
/// that the README's `vena rig-sim &` then `vena serve --sensor ...` both bind.
pub const DEFAULT_HTTP_PORT: u16 = 8081;

/// Where and how the simulated devices run.
#[derive(Debug, Clone)]
pub struct DeviceConfig {
    /// The sensor's RDT (UDP) address (default 127.0.0.1:49152).
    pub netft: SocketAddr,
    /// The sensor's web server (default [`DEFAULT_HTTP_PORT`] on 127.0.0.1).
    pub http: SocketAddr,
    /// Streaming rate, in Hz (1..=7000).
    pub rate_hz: f64,
    /// Records per datagram in buffered mode.
    pub buffered_records: usize,
    /// The calibration the sensor reports and scales its counts by.
    pub calibration: Calibration,
    /// The actuator's register map and scale.
    pub las: LasConfig,
    /// Faults to inject.
    pub faults: DeviceFaults,
    /// Seed of the fault injection.
    pub seed: u64,
    /// How the simulated sensor is mounted (default: +z along the needle).
    pub mounting: vena_hw::driver::Mounting,
    /// SCHED_FIFO priority of the sensor's stream and the actuator's line threads (default:
    /// `None`, not asked).
    pub rt_priority: Option<u8>,
    /// The LCR meter at the tip, SCPI over TCP, on this address (default: `None`, no meter;
    /// `vena rig-sim --impedance` puts it on 127.0.0.1:5025).
    pub impedance: Option<SocketAddr>,
    /// The tip's impedance model (default: vena-sim's, at 100 kHz).
    pub impedance_model: vena_sim::impedance::ImpedanceModel,
    /// The meter's time from a trigger to its reply, in s (default
    /// [`DEFAULT_MEASURING_TIME_S`]).
    pub measuring_time_s: f64,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        Self {
            netft: SocketAddr::from(([127, 0, 0, 1], vena_hw::netft::RDT_PORT)),
            http: SocketAddr::from(([127, 0, 0, 1], DEFAULT_HTTP_PORT)),
            rate_hz: 1000.0,
            buffered_records: 10,
            calibration: sim_calibration(),
            las: sim_las_config(),
            faults: DeviceFaults::default(),
            seed: 1,
            mounting: vena_hw::driver::Mounting::default(),
            rt_priority: None,
            impedance: None,
            impedance_model: vena_sim::impedance::ImpedanceModel::default(),
            measuring_time_s: DEFAULT_MEASURING_TIME_S,
        }
    }
}

/// What the devices share.
#[derive(Debug)]
struct Shared {
    rig: Mutex<SimRig>,
    start: Instant,
    /// When the current subject began, in ns after `start`.
    subject_at_ns: AtomicU64,
    /// Subjects begun (the actuator forgets its move when it changes).
    subjects: AtomicU64,
    session: Mutex<Option<Instant>>,
    stop: AtomicBool,
    faults: DeviceFaults,
    /// Connections the web server accepted.
    http_connections: AtomicU64,
}

impl Shared {
    /// Seconds on the rig's clock: since the current subject began.
    fn now(&self) -> f64 {
        let since = self.start.elapsed().as_nanos() as u64;
        since.saturating_sub(self.subject_at_ns.load(Ordering::Acquire)) as f64 * 1e-9
    }

    /// Begins a fresh subject: the rig as new, the needle withdrawn, its clock and the session
    /// (the faults' origin) from now.
    fn fresh_subject(&self) {
        let mut rig = self.lock();
        *rig = rig.fresh();
        let now = Instant::now();
        self.subject_at_ns.store(
            now.duration_since(self.start).as_nanos() as u64,
            Ordering::Release,
        );
        *self.session_lock() = Some(now);
        self.subjects.fetch_add(1, Ordering::AcqRel);
    }

    /// Starts the session (the faults' origin) if none is running.
    fn start_session(&self) {
        self.session_lock().get_or_insert_with(Instant::now);
    }

    fn session_lock(&self) -> std::sync::MutexGuard<'_, Option<Instant>> {
        self.session
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Whether a fault set at `at` s into the session is active.
    fn fault(&self, at: Option<f64>) -> bool {
        let Some(at) = at else { return false };
        self.session_lock()
            .is_some_and(|s| s.elapsed().as_secs_f64() >= at)
    }

    fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, SimRig> {
        // A panicking device thread leaves the rig usable: take it anyway.
        self.rig
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// The running devices; dropping it stops them.
#[derive(Debug)]
pub struct RigDevices {
    shared: Arc<Shared>,
    netft: SocketAddr,
    http: SocketAddr,
    feed: String,
    impedance: Option<SocketAddr>,
    threads: Vec<JoinHandle<()>>,
    realtime: Vec<(&'static str, vena_rt::Realtime)>,
}

impl RigDevices {
    /// Starts the sensor (UDP and HTTP) and the actuator (a new pty) on `rig`.
    pub fn start(rig: SimRig, config: &DeviceConfig) -> std::io::Result<RigDevices> {
        if !(config.rate_hz.is_finite() && (1.0..=7000.0).contains(&config.rate_hz)) {
            return Err(std::io::Error::other(format!(
                "rate {} Hz is out of range: must be 1..7000",
                config.rate_hz
            )));
        }
        let scale = config
            .calibration
            .scale()
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        config
            .las
            .validate()
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        let shared = Arc::new(Shared {
            rig: Mutex::new(rig),
            start: Instant::now(),
            subject_at_ns: AtomicU64::new(0),
            subjects: AtomicU64::new(0),
            session: Mutex::new(None),
            stop: AtomicBool::new(false),
            faults: config.faults,
            http_connections: AtomicU64::new(0),
        });
        let context = |what: String| {
            move |e: std::io::Error| std::io::Error::new(e.kind(), format!("{what}: {e}"))
        };
        if !(config.measuring_time_s.is_finite() && (0.0..=1.0).contains(&config.measuring_time_s))
        {
            return Err(std::io::Error::other(format!(
                "measuring time {} s is out of range: must be 0..1",
                config.measuring_time_s
            )));
        }
        let udp = std::net::UdpSocket::bind(config.netft)
            .map_err(context(format!("Net F/T RDT on udp://{}", config.netft)))?;
        let http = std::net::TcpListener::bind(config.http).map_err(context(format!(
            "Net F/T web server on http://{}",
            config.http
        )))?;
        let (master, feed, slave) =
            vena_hw::serial::open_pty().map_err(context("the actuator's pty".into()))?;
        let meter = config
            .impedance
            .map(|addr| {
                std::net::TcpListener::bind(addr)
                    .map_err(context(format!("the LCR meter on tcp://{addr}")))
            })
            .transpose()?;
        let netft_addr = udp.local_addr()?;
        let http_addr = http.local_addr()?;
        let mut threads = Vec::new();
        // The stream's and the line's threads ask for real-time priority first, and say what
        // they got.
        let (rt_tx, rt_rx) = std::sync::mpsc::channel();
        let realtime = |name: &'static str| {
            let (tx, priority) = (rt_tx.clone(), config.rt_priority);
            move || {
                let _ = tx.send((name, vena_rt::make_realtime(priority)));
            }
        };
        let s = Arc::clone(&shared);
        let c = config.clone();
        let rt = realtime("the sensor's stream");
        threads.push(
            std::thread::Builder::new()
                .name("netft-udp".into())
                .spawn(move || {
                    rt();
                    netft::serve_udp(&s, udp, &c, scale);
                })?,
        );
        let s = Arc::clone(&shared);
        let xml = config.calibration.to_netft_xml();
        threads.push(
            std::thread::Builder::new()
                .name("netft-http".into())
                .spawn(move || netft::serve_http(&s, http, &xml))?,
        );
        let s = Arc::clone(&shared);
        let las_config = config.las;
        let rt = realtime("the actuator's line");
        threads.push(
            std::thread::Builder::new()
                .name("las-pty".into())
                .spawn(move || {
                    rt();
                    las::serve(&s, master, slave, las_config);
                })?,
        );
        let impedance = meter.as_ref().map(|m| m.local_addr()).transpose()?;
        if let Some(listener) = meter {
            let s = Arc::clone(&shared);
            let (model, seed) = (config.impedance_model, config.seed);
            let measuring = std::time::Duration::from_secs_f64(config.measuring_time_s);
            threads.push(
                std::thread::Builder::new()
                    .name("lcr-tcp".into())
                    .spawn(move || lcr::serve(&s, listener, model, measuring, seed))?,
            );
        }
        // Each thread answers at once (bounded: a thread that died answers no more).
        let realtime = (0..2)
            .filter_map(|_| rt_rx.recv_timeout(std::time::Duration::from_secs(5)).ok())
            .collect();
        Ok(RigDevices {
            shared,
            netft: netft_addr,
            http: http_addr,
            feed,
            impedance,
            threads,
            realtime,
        })
    }

    /// What the device threads got of real-time priority, by thread.
    pub fn realtime(&self) -> &[(&'static str, vena_rt::Realtime)] {
        &self.realtime
    }

    /// The sensor's RDT address.
    pub fn netft_addr(&self) -> SocketAddr {
        self.netft
    }

    /// The sensor's web server.
    pub fn http_addr(&self) -> SocketAddr {
        self.http
    }

    /// The LCR meter's SCPI address (TCP), if it runs.
    pub fn impedance_addr(&self) -> Option<SocketAddr> {
        self.impedance
    }

    /// Connections the sensor's web server has accepted so far (every one, served or refused).
    pub fn http_connections(&self) -> u64 {
        self.shared.http_connections.load(Ordering::Acquire)
    }

    /// The actuator's serial device (`/dev/pts/N`).
    pub fn feed_path(&self) -> &str {
        &self.feed
    }

    /// Feed of the needle tip past the skin, in m, and what it is in (ground truth, for tests).
    pub fn truth(&self) -> (f64, Option<vena_model::path::Medium>) {
        let rig = self.shared.lock();
        (rig.feed_distance(), rig.medium())
    }

    /// Stops the devices and waits for their threads.
    pub fn shutdown(mut self) {
        self.stop_threads();
    }

    fn stop_threads(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

impl Drop for RigDevices {
    fn drop(&mut self) {
        self.stop_threads();
    }
}
