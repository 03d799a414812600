//! The Net F/T over RDT: start streaming, take the newest record without blocking, track the
//! sequence, report the status word.

use std::collections::VecDeque;
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use vena_hal::SensorStatus;
use vena_hal::Wrench;
use vena_hal::{ForceSensor, HwError, SensorReading};

use crate::netft::{
    Calibration, NetFtXmlError, RDT_RECORD_LEN, RdtRecord, RdtRequest, SequenceClass,
    SequenceCounters, SequenceTracker, StatusBit, WrenchScale, decode_datagram,
};

const DEVICE: &str = "force sensor";
/// Records the host bias averages over.
const RECENT: usize = 16;

/// How long [`fetch_calibration`] waits before asking a busy server again.
const BUSY_RETRY: Duration = Duration::from_millis(100);

/// Largest page [`http_get`] reads, in bytes (the calibration page is a few kB).
pub const HTTP_BODY_LIMIT: u64 = 1 << 20;

/// What went wrong getting a page from the sensor's web server.
#[derive(Debug, thiserror::Error)]
pub enum NetFtHttpError {
    /// The server answered with a status other than 200 (a real sensor answers 404 to the
    /// simulator's `/vena/truth`).
    #[error("GET http://{addr}{path}: HTTP {status}{}", reason_phrase(*status))]
    Status {
        /// The server.
        addr: SocketAddr,
        /// The path asked for.
        path: String,
        /// The status code.
        status: u16,
    },
    /// The server is busy (HTTP 503 or 429): too many clients at once.
    #[error(
        "GET http://{addr}{path}: the sensor's web server is busy (HTTP {status}): too many \
         clients at once; try again in a moment, or give the calibration in the sensor URL \
         (netft://HOST:PORT?counts_per_force=…&counts_per_torque=…)"
    )]
    Busy {
        /// The server.
        addr: SocketAddr,
        /// The path asked for.
        path: String,
        /// The status code (503 or 429).
        status: u16,
    },
    /// No complete answer within the time allowed.
    #[error(
        "GET http://{addr}{path}: no complete answer within {timeout:?}: the sensor's web \
         server is slow, busy or not there; check its address, or give the calibration in the \
         sensor URL (netft://HOST:PORT?counts_per_force=…&counts_per_torque=…)"
    )]
    Timeout {
        /// The server.
        addr: SocketAddr,
        /// The path asked for.
        path: String,
        /// The time allowed, from connecting to the end of the body.
        timeout: Duration,
    },
    /// The body is longer than [`HTTP_BODY_LIMIT`].
    #[error("GET http://{addr}{path}: the page is longer than {limit} bytes")]
    TooLarge {
        /// The server.
        addr: SocketAddr,
        /// The path asked for.
        path: String,
        /// The limit, in bytes.
        limit: u64,
    },
    /// No connection, or an answer that is not HTTP.
    #[error("GET http://{addr}{path}: {detail}")]
    Transport {
        /// The server.
        addr: SocketAddr,
        /// The path asked for.
        path: String,
        /// What the HTTP client said.
        detail: String,
    },
    /// The calibration page came but does not read.
    #[error("GET http://{addr}{path}: {source}")]
    Page {
        /// The server.
        addr: SocketAddr,
        /// The path asked for.
        path: String,
        /// What is wrong with it.
        source: NetFtXmlError,
    },
}

/// `" Not Found"` for 404: the standard reason phrase, if the code has one.
fn reason_phrase(status: u16) -> String {
    ureq::http::StatusCode::from_u16(status)
        .ok()
        .and_then(|code| code.canonical_reason())
        .map(|reason| format!(" {reason}"))
        .unwrap_or_default()
}

/// Fetches and reads the calibration page `GET /netftapi2.xml` from the sensor's web server,
/// within `timeout` in all; a busy server (503, 429) is asked again every 100 ms within it.
pub fn fetch_calibration(
    http: SocketAddr,
    timeout: Duration,
) -> Result<Calibration, NetFtHttpError> {
    const PATH: &str = "/netftapi2.xml";
    // A busy server (503) is asked again, within the same time in all (at most 50 tries).
    let deadline = std::time::Instant::now() + timeout;
    let mut tries = 0;
    let body = loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        tries += 1;
        match http_get(http, PATH, left.max(Duration::from_millis(1))) {
            Err(NetFtHttpError::Busy { .. })
                if tries < 50 && left > BUSY_RETRY + Duration::from_millis(50) =>
            {
                std::thread::sleep(BUSY_RETRY);
            }
            Err(NetFtHttpError::Timeout { addr, path, .. }) => {
                return Err(NetFtHttpError::Timeout {
                    addr,
                    path,
                    timeout,
                });
            }
            other => break other?,
        }
    };
    Calibration::from_netft_xml(&body).map_err(|source| NetFtHttpError::Page {
        addr: http,
        path: PATH.into(),
        source,
    })
}

/// The body of `GET path` (`path` from its leading `/`) from the sensor's web server, over plain
/// HTTP/1.1 with `ureq`: within `timeout` in all (connecting, sending, reading the whole body),
/// at most [`HTTP_BODY_LIMIT`] bytes, invalid UTF-8 replaced. Chunked and `Content-Length`
/// bodies alike; no proxy (the sensor is on the LAN, whatever the environment says), no
/// redirect followed. 503 or 429 is [`NetFtHttpError::Busy`], another status than 200
/// [`NetFtHttpError::Status`].
pub fn http_get(http: SocketAddr, path: &str, timeout: Duration) -> Result<String, NetFtHttpError> {
    let transport = |detail: String| NetFtHttpError::Transport {
        addr: http,
        path: path.into(),
        detail,
    };
    let error = |e: ureq::Error| match e {
        ureq::Error::Timeout(_) => NetFtHttpError::Timeout {
            addr: http,
            path: path.into(),
            timeout,
        },
        ureq::Error::BodyExceedsLimit(limit) => NetFtHttpError::TooLarge {
            addr: http,
            path: path.into(),
            limit,
        },
        ureq::Error::Io(e) if e.kind() == std::io::ErrorKind::TimedOut => NetFtHttpError::Timeout {
            addr: http,
            path: path.into(),
            timeout,
        },
        e => transport(e.to_string()),
    };
    if !path.starts_with('/') {
        return Err(transport(format!(
            "the path {path:?} does not start with /"
        )));
    }
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .timeout_global(Some(timeout))
        .http_status_as_error(false)
        .proxy(None)
        .max_redirects(0)
        .build()
        .into();
    let mut response = agent
        .get(format!("http://{http}{path}"))
        .call()
        .map_err(error)?;
    let status = response.status().as_u16();
    if matches!(status, 429 | 503) {
        return Err(NetFtHttpError::Busy {
            addr: http,
            path: path.into(),
            status,
        });
    }
    if status != 200 {
        return Err(NetFtHttpError::Status {
            addr: http,
            path: path.into(),
            status,
        });
    }
    response
        .body_mut()
        .with_config()
        .limit(HTTP_BODY_LIMIT)
        .lossy_utf8(true)
        .read_to_string()
        .map_err(error)
}

/// How the sensor sits on the needle: which of its axes points along the needle, toward the
/// tip, so that the tissue's resistance reads positive on the controller's axial force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mounting {
    /// The sensor's +z points along the needle (as the simulated rig's): readings as they come.
    #[default]
    PlusZ,
    /// The sensor's -z points along the needle: turned half round its x axis (y and z, forces
    /// and torques, change sign).
    MinusZ,
}

impl Mounting {
    /// The mounting of an axis name: `+z` (or `z`) or `-z`.
    pub fn from_axis(axis: &str) -> Option<Mounting> {
        match axis {
            "+z" | "z" => Some(Mounting::PlusZ),
            "-z" => Some(Mounting::MinusZ),
            _ => None,
        }
    }

    /// A raw wrench (Fx Fy Fz Tx Ty Tz, sensor frame) in the needle's frame.
    pub fn to_needle(self, w: [f64; 6]) -> [f64; 6] {
        match self {
            Mounting::PlusZ => w,
            Mounting::MinusZ => [w[0], -w[1], -w[2], w[3], -w[4], -w[5]],
        }
    }
}

/// The Net F/T as a [`ForceSensor`]: records arrive over UDP; each read takes the newest fresh
/// one (duplicates and late arrivals are dropped, gaps counted). The bias is the software bias
/// of the host: the mean of the last 16 records.
#[derive(Debug)]
pub struct NetFtSensor {
    socket: UdpSocket,
    scale: WrenchScale,
    tracker: SequenceTracker,
    recent: VecDeque<[f64; 6]>,
    bias: [f64; 6],
    taken: u64,
    last_start: f64,
    received_any: bool,
    mounting: Mounting,
    garbage_datagrams: u64,
}

impl NetFtSensor {
    /// Connects to the sensor at `addr` and starts real-time streaming.
    pub fn connect(addr: SocketAddr, calibration: &Calibration) -> Result<NetFtSensor, HwError> {
        let scale = calibration
            .scale()
            .map_err(|e| HwError::failed(DEVICE, "its calibration", e))?;
        // A sensor on loopback (rig-sim) is talked to from loopback only.
        let local: SocketAddr = match (addr.is_ipv4(), addr.ip().is_loopback()) {
            (true, true) => ([127, 0, 0, 1], 0).into(),
            (true, false) => ([0, 0, 0, 0], 0).into(),
            (false, true) => (std::net::Ipv6Addr::LOCALHOST, 0).into(),
            (false, false) => (std::net::Ipv6Addr::UNSPECIFIED, 0).into(),
        };
        let socket = UdpSocket::bind(local)
            .map_err(|e| HwError::failed(DEVICE, format!("binding {local}"), e))?;
        socket
            .connect(addr)
            .map_err(|e| HwError::failed(DEVICE, format!("udp://{addr}"), e))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| HwError::failed(DEVICE, "a non-blocking socket", e))?;
        let sensor = NetFtSensor {
            socket,
            scale,
            tracker: SequenceTracker::new(),
            recent: VecDeque::with_capacity(RECENT),
            bias: [0.0; 6],
            taken: 0,
            last_start: 0.0,
            received_any: false,
            mounting: Mounting::default(),
            garbage_datagrams: 0,
        };
        sensor.send(RdtRequest::start_real_time())?;
        Ok(sensor)
    }

    /// The sensor as mounted: its readings turned into the needle's frame.
    pub fn with_mounting(mut self, mounting: Mounting) -> NetFtSensor {
        self.mounting = mounting;
        self
    }

    /// The sequence counters so far (loss, duplication, reordering).
    pub fn counters(&self) -> SequenceCounters {
        self.tracker.counters()
    }

    /// What came that is not the stream: datagrams that do not decode as records (each counts
    /// one), and records whose sequence is implausible (`SequenceCounters::garbage`).
    pub fn garbage(&self) -> u64 {
        self.garbage_datagrams + self.tracker.counters().garbage
    }

    /// Waits at most `timeout` for a datagram; whether one is there to read.
    pub fn wait_for_records(&self, timeout: Duration) -> Result<bool, HwError> {
        crate::readiness::wait_readable(&self.socket, timeout)
            .map_err(|e| HwError::failed(DEVICE, "waiting for RDT records", e))
    }

    /// Asks the sensor to stop streaming.
    pub fn stop(&self) -> Result<(), HwError> {
        self.send(RdtRequest::stop())
    }

    /// What the supervisor checks of a record that is not the reading's own: its tared axial
    /// force (N), saturation, and status bits other than saturation.
    fn checked(&self, record: &RdtRecord) -> (f64, bool, u32) {
        let raw = self
            .mounting
            .to_needle(record.wrench_scaled(&self.scale).axes());
        (
            raw[2] - self.bias[2],
            record.status.is_saturated(),
            record.status.0 & !StatusBit::Saturation.mask(),
        )
    }

    fn send(&self, request: RdtRequest) -> Result<(), HwError> {
        self.socket
            .send(&request.encode())
            .map(|_| ())
            .map_err(|e| HwError::failed(DEVICE, "sending the RDT request", e))
    }
}

impl Drop for NetFtSensor {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

impl ForceSensor for NetFtSensor {
    fn records_sent(&self) -> Option<u64> {
        Some(self.counters().received)
    }

    fn read(&mut self, now: f64) -> Result<Option<SensorReading>, HwError> {
        let mut buf = [0_u8; RDT_RECORD_LEN * 64];
        let mut newest = None;
        // Every record but the newest, for the supervisor (the reading's batch).
        let mut before: Option<RdtRecord> = None;
        let mut batch = vena_hal::Batch::default();
        loop {
            let n = match self.socket.recv(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(HwError::failed(DEVICE, "receiving RDT records", e));
                }
            };
            // Decoded in place, one record at a time: no allocation per datagram.
            let Ok(records) = decode_datagram(&buf[..n]) else {
                // Not a datagram of records: ignored, and counted as garbage.
                self.garbage_datagrams += 1;
                continue;
            };
            for record in records {
                match self.tracker.observe(record.rdt_sequence) {
                    SequenceClass::First | SequenceClass::Fresh | SequenceClass::Gap { .. } => {
                        if let Some(older) = newest.replace(record) {
                            before = Some(older);
                        }
                    }
                    // A late record is still the sensor's: checked, never the newest.
                    SequenceClass::Reordered { .. } => before = Some(record),
                    SequenceClass::Duplicate | SequenceClass::Garbage => {}
                }
                if let Some(older) = before.take() {
                    let (axial, saturated, bits) = self.checked(&older);
                    batch.add(axial, saturated, bits);
                }
            }
        }
        let Some(record) = newest else {
            // The start request may have been lost: ask again now and then until records come.
            if !self.received_any && now - self.last_start > 0.1 {
                self.last_start = now;
                self.send(RdtRequest::start_real_time())?;
            }
            return Ok(None);
        };
        self.received_any = true;
        let w = record.wrench_scaled(&self.scale);
        let raw = self.mounting.to_needle(w.axes());
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(raw);
        let b = &self.bias;
        let saturated = record.status.is_saturated();
        self.taken += 1;
        Ok(Some(SensorReading {
            t: now,
            sequence: self.taken,
            wrench: Wrench {
                force: [raw[0] - b[0], raw[1] - b[1], raw[2] - b[2]],
                torque: [raw[3] - b[3], raw[4] - b[4], raw[5] - b[5]],
                saturated,
            },
            status: SensorStatus {
                // Saturation is reported on its own; the rest of the word is the error.
                bits: record.status.0 & !StatusBit::Saturation.mask(),
                saturated,
            },
            batch,
        }))
    }

    fn tare(&mut self, _now: f64) -> Result<(), HwError> {
        if self.recent.is_empty() {
            return Err(HwError::Timeout {
                device: DEVICE,
                detail: "no record to bias on".into(),
            });
        }
        let n = self.recent.len() as f64;
        let mut bias = [0.0; 6];
        for r in &self.recent {
            for (b, x) in bias.iter_mut().zip(r) {
                *b += x / n;
            }
        }
        self.bias = bias;
        Ok(())
    }
}
