//! The LCR meter at the needle's tip as a [`ConfirmationSensor`]: SCPI over TCP
//! ([`crate::lcr`]). One measurement is in flight at a time: each read takes the replies that
//! have arrived without waiting, then triggers the next measurement if none is on its way. A
//! reading is dated when its trigger was sent (the meter measures from the trigger on). A reply
//! that is not a measurement is refused with an error naming the line; the replies after it are
//! kept for the next read. No valid reading within the watchdog is a dropout.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use vena_hal::HwError;
use vena_hal::confirmation::{
    ConfirmationError, ConfirmationKind, ConfirmationReading, ConfirmationSensor,
    ConfirmationWatchdog, DEFAULT_CONFIRMATION_WATCHDOG_S,
};

use crate::lcr::{LcrError, LcrRequest, LineDecoder, MEASURING_FREQUENCY_HZ, Measurement};

const DEVICE: &str = "LCR meter";
/// Replies held between reads at most (the meter answers one per trigger, so more is a meter
/// that talks unasked).
const MAX_HELD: usize = 64;

/// How the meter is driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LcrMeterConfig {
    /// The longest silence between valid readings, in s (default
    /// [`DEFAULT_CONFIRMATION_WATCHDOG_S`]).
    pub watchdog_s: f64,
    /// The measuring frequency, in Hz (default [`MEASURING_FREQUENCY_HZ`]).
    pub frequency_hz: f64,
    /// Time to connect and for the meter to answer `*IDN?`, in s (default 1).
    pub connect_timeout_s: f64,
}

impl Default for LcrMeterConfig {
    fn default() -> Self {
        Self {
            watchdog_s: DEFAULT_CONFIRMATION_WATCHDOG_S,
            frequency_hz: MEASURING_FREQUENCY_HZ,
            connect_timeout_s: 1.0,
        }
    }
}

/// What became of the meter's replies so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LcrCounters {
    /// Measurements triggered.
    pub triggered: u64,
    /// Valid readings taken.
    pub readings: u64,
    /// Replies refused (not a measurement, an impossible value, unasked).
    pub refused: u64,
}

/// The meter over TCP.
#[derive(Debug)]
pub struct LcrMeter {
    stream: TcpStream,
    identity: String,
    decoder: LineDecoder,
    held: VecDeque<Result<Measurement, LcrError>>,
    /// When the measurement in flight was triggered, in s.
    in_flight: Option<f64>,
    watchdog: ConfirmationWatchdog,
    counters: LcrCounters,
}

fn io_failed(detail: String) -> impl FnOnce(std::io::Error) -> ConfirmationError {
    move |e| ConfirmationError::Hw(HwError::failed(DEVICE, detail, e))
}

impl LcrMeter {
    /// Connects to the meter at `addr`, sets it up (|Z| and phase in rad, the frequency, the
    /// host's trigger) and waits for its answer to `*IDN?`.
    ///
    /// # Errors
    /// [`ConfirmationError::Hw`]: no connection, or no answer within the connect timeout.
    pub fn connect(addr: SocketAddr, config: LcrMeterConfig) -> Result<Self, ConfirmationError> {
        let timeout = Duration::from_secs_f64(config.connect_timeout_s.clamp(0.001, 60.0));
        let mut stream = TcpStream::connect_timeout(&addr, timeout)
            .map_err(io_failed(format!("connecting to tcp://{addr}")))?;
        let _ = stream.set_nodelay(true);
        let setup = LcrRequest::Configure {
            frequency_hz: config.frequency_hz,
        }
        .encode()
            + &LcrRequest::Identify.encode();
        stream
            .write_all(setup.as_bytes())
            .map_err(io_failed(format!("setting up tcp://{addr}")))?;
        let deadline = Instant::now() + timeout;
        let mut decoder = LineDecoder::new();
        let mut identity = None;
        let mut buf = [0_u8; 512];
        // Bounded: by the deadline, and by a count of reads.
        for _ in 0..1000 {
            let left = deadline.saturating_duration_since(Instant::now());
            if identity.is_some() || left.is_zero() {
                break;
            }
            stream
                .set_read_timeout(Some(left))
                .map_err(io_failed("a read timeout".into()))?;
            match stream.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => decoder.feed(&buf[..n], |line| {
                    if let Ok(line) = line {
                        identity.get_or_insert_with(|| String::from_utf8_lossy(line).into_owned());
                    }
                }),
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(e) => return Err(io_failed(format!("reading tcp://{addr}"))(e)),
            }
        }
        let Some(identity) = identity else {
            return Err(ConfirmationError::Hw(HwError::Timeout {
                device: DEVICE,
                detail: format!(
                    "tcp://{addr} did not answer *IDN? within {:.3} s (another client on it?)",
                    timeout.as_secs_f64()
                ),
            }));
        };
        stream
            .set_nonblocking(true)
            .map_err(io_failed("a non-blocking socket".into()))?;
        Ok(Self {
            stream,
            identity,
            decoder,
            held: VecDeque::new(),
            in_flight: None,
            watchdog: ConfirmationWatchdog::new(config.watchdog_s),
            counters: LcrCounters::default(),
        })
    }

    /// What the meter answered to `*IDN?`.
    pub fn identity(&self) -> &str {
        &self.identity
    }

    /// The counts so far.
    pub fn counters(&self) -> LcrCounters {
        self.counters
    }

    /// Takes the bytes that have arrived, without waiting.
    fn receive(&mut self) -> Result<(), ConfirmationError> {
        let mut buf = [0_u8; 1024];
        // Bounded: a meter that floods the line cannot hold the cycle.
        for _ in 0..16 {
            match self.stream.read(&mut buf) {
                Ok(0) => {
                    return Err(ConfirmationError::Hw(HwError::Device {
                        device: DEVICE,
                        detail: "the meter closed the connection".into(),
                    }));
                }
                Ok(n) => {
                    let held = &mut self.held;
                    let refused = &mut self.counters.refused;
                    self.decoder.feed(&buf[..n], |line| {
                        if held.len() == MAX_HELD {
                            held.pop_front();
                            *refused += 1;
                        }
                        held.push_back(line.and_then(Measurement::decode));
                    });
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(io_failed("reading the meter's replies".into())(e)),
            }
        }
        Ok(())
    }
}

impl ConfirmationSensor for LcrMeter {
    fn kind(&self) -> ConfirmationKind {
        ConfirmationKind::TipImpedance
    }

    fn read(&mut self, now: f64) -> Result<Option<ConfirmationReading>, ConfirmationError> {
        self.receive()?;
        let mut newest: Option<ConfirmationReading> = None;
        while let Some(reply) = self.held.front() {
            // One measurement is in flight at a time: a reading taken, any more is unasked.
            let Some(t) = self.in_flight else {
                if newest.is_some() {
                    // The reading is returned now, the refusal at the next read.
                    break;
                }
                self.held.pop_front();
                self.counters.refused += 1;
                return Err(ConfirmationError::Refused {
                    device: DEVICE,
                    detail: "a reply to no request".into(),
                });
            };
            let value = match reply {
                Err(e) => Err(ConfirmationError::Refused {
                    device: DEVICE,
                    detail: e.to_string(),
                }),
                Ok(m) => m.value(DEVICE),
            };
            self.held.pop_front();
            self.in_flight = None;
            match value {
                Ok(value) => {
                    self.counters.readings += 1;
                    self.watchdog.fed(t);
                    newest = Some(ConfirmationReading {
                        t,
                        sequence: self.counters.readings,
                        value,
                    });
                }
                Err(e) => {
                    self.counters.refused += 1;
                    return Err(e);
                }
            }
        }
        if self.in_flight.is_none() {
            let request = LcrRequest::Measure.encode();
            match self.stream.write(request.as_bytes()) {
                Ok(n) if n == request.len() => {
                    self.in_flight = Some(now);
                    self.counters.triggered += 1;
                }
                Ok(_) | Err(_) => {
                    return Err(ConfirmationError::Hw(HwError::Device {
                        device: DEVICE,
                        detail: "the meter does not take requests (its socket is full)".into(),
                    }));
                }
            }
        }
        if newest.is_none() {
            self.watchdog.check(DEVICE, now)?;
        }
        Ok(newest)
    }
}
