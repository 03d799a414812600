//! The simulated LCR meter at the needle's tip: SCPI over TCP, the subset of the E4980A's tree
//! that `vena_hw::lcr` documents. Each trigger samples the tip's impedance from vena-sim's
//! model ([`ImpedanceStream`]) in the medium the rig's tip is in then, and the reply follows
//! one measuring time later. One client at a time (a second waits in the backlog until the
//! first leaves).
//!
//! Commands taken, short or long form, any case, several per line after `;`: `*IDN?`, `*RST`,
//! `*CLS`, `:FUNC:IMP ZTR|ZTD` (phase in rad or degrees), `:FREQ 100000` (the model's only
//! frequency; another is refused), `:TRIG:SOUR BUS|INT|EXT|HOLD`, `:TRIG[:IMM]`,
//! `:FETC[:IMP[:FORM]]?`, `:SYST:ERR?`. An unknown header queues SCPI error -113, a refused
//! value -224 or -222, read back with `:SYST:ERR?`.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use vena_hal::FeedAxis;
use vena_hw::lcr::{LineDecoder, MEASURING_FREQUENCY_HZ, Measurement, MeasurementStatus};
use vena_sim::impedance::{ImpedanceModel, ImpedanceStream, SEED_SALT};

use super::Shared;

/// The meter's time to measure, from the trigger to the reply, by default: 5 ms (the order of
/// an E4980A's short aperture at 100 kHz \[assumed\]).
pub const DEFAULT_MEASURING_TIME_S: f64 = 0.005;

/// The meter's state on one connection.
#[derive(Debug)]
struct Meter {
    degrees: bool,
    /// The last measurement: when it is ready, and the reply.
    last: Option<(Instant, Measurement)>,
    errors: VecDeque<&'static str>,
}

pub(super) fn serve(
    shared: &Shared,
    listener: TcpListener,
    model: ImpedanceModel,
    measuring_time: Duration,
    seed: u64,
) {
    if listener.set_nonblocking(true).is_err() {
        return;
    }
    while !shared.stopping() {
        match listener.accept() {
            Ok((stream, _)) => {
                shared.start_session();
                connection(shared, stream, model, measuring_time, seed);
            }
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

fn connection(
    shared: &Shared,
    mut stream: TcpStream,
    model: ImpedanceModel,
    measuring_time: Duration,
    seed: u64,
) {
    if stream.set_nonblocking(false).is_err() {
        return;
    }
    let _ = stream.set_nodelay(true);
    let mut meter = Meter {
        degrees: false,
        last: None,
        errors: VecDeque::new(),
    };
    let mut subject = shared.subjects.load(Ordering::Acquire);
    let mut tip = ImpedanceStream::new(model, shared.lock().scenario(), seed ^ SEED_SALT);
    let mut decoder = LineDecoder::new();
    let mut buf = [0_u8; 1024];
    // Replies waiting for their measurement to end, in order.
    let mut replies: VecDeque<(Instant, String)> = VecDeque::new();
    while !shared.stopping() {
        // A fresh subject: a fresh electrode, its drift from 0.
        let now_subject = shared.subjects.load(Ordering::Acquire);
        if now_subject != subject {
            subject = now_subject;
            tip = ImpedanceStream::new(model, shared.lock().scenario(), seed ^ SEED_SALT);
        }
        while replies.front().is_some_and(|(at, _)| *at <= Instant::now()) {
            let Some((_, reply)) = replies.pop_front() else {
                break;
            };
            if !shared.fault(shared.faults.impedance_silent_after_s)
                && stream.write_all(reply.as_bytes()).is_err()
            {
                return;
            }
        }
        // Wake for the next reply due, or at least every 5 ms (to see the stop).
        let wait = replies.front().map_or(Duration::from_millis(5), |(at, _)| {
            at.saturating_duration_since(Instant::now())
                .clamp(Duration::from_micros(100), Duration::from_millis(5))
        });
        if stream.set_read_timeout(Some(wait)).is_err() {
            return;
        }
        let n = match stream.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => n,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => continue,
            Err(_) => return,
        };
        let mut lines = Vec::new();
        decoder.feed(&buf[..n], |line| {
            lines.push(line.map(<[u8]>::to_vec));
        });
        for line in lines {
            let Ok(line) = line else {
                meter.errors.push_back("-223,\"Too much data\"");
                continue;
            };
            let text = String::from_utf8_lossy(&line);
            for command in text.split(';') {
                let ready = meter
                    .last
                    .map_or_else(Instant::now, |(at, _)| at)
                    .max(Instant::now());
                if let Some(reply) = execute(shared, &mut meter, &mut tip, command, measuring_time)
                {
                    replies.push_back((ready, reply));
                }
            }
        }
    }
}

/// A header's mnemonics in short form, upper case: `:FETCh:IMPedance?` is `FETC:IMP?`.
fn short_form(header: &str) -> String {
    const LONG: [(&str, &str); 10] = [
        ("FUNCTION", "FUNC"),
        ("IMPEDANCE", "IMP"),
        ("FREQUENCY", "FREQ"),
        ("TRIGGER", "TRIG"),
        ("SOURCE", "SOUR"),
        ("IMMEDIATE", "IMM"),
        ("FETCH", "FETC"),
        ("FORMATTED", "FORM"),
        ("SYSTEM", "SYST"),
        ("ERROR", "ERR"),
    ];
    let upper = header.trim().trim_start_matches(':').to_ascii_uppercase();
    let (path, query) = match upper.strip_suffix('?') {
        Some(p) => (p, "?"),
        None => (upper.as_str(), ""),
    };
    let parts: Vec<&str> = path
        .split(':')
        .map(|m| LONG.iter().find(|(l, _)| *l == m).map_or(m, |(_, s)| *s))
        .collect();
    parts.join(":") + query
}

/// Executes one command; its reply line, if it has one.
fn execute(
    shared: &Shared,
    meter: &mut Meter,
    tip: &mut ImpedanceStream,
    command: &str,
    measuring_time: Duration,
) -> Option<String> {
    let command = command.trim();
    if command.is_empty() {
        return None;
    }
    let (header, argument) = command
        .split_once(char::is_whitespace)
        .map_or((command, ""), |(h, a)| (h, a.trim()));
    match (
        short_form(header).as_str(),
        argument.to_ascii_uppercase().as_str(),
    ) {
        ("*IDN?", "") => Some(format!(
            "vena,rig-sim LCR meter (E4980A subset),0,{}\n",
            env!("CARGO_PKG_VERSION")
        )),
        ("*RST" | "*CLS", "") => {
            meter.errors.clear();
            None
        }
        ("FUNC:IMP", "ZTR") => {
            meter.degrees = false;
            None
        }
        ("FUNC:IMP", "ZTD") => {
            meter.degrees = true;
            None
        }
        ("FREQ", f) => {
            if f.parse::<f64>().ok() != Some(MEASURING_FREQUENCY_HZ) {
                meter.errors.push_back("-222,\"Data out of range\"");
            }
            None
        }
        ("TRIG:SOUR", "BUS" | "INT" | "EXT" | "HOLD") => None,
        ("TRIG" | "TRIG:IMM", "") => {
            meter.last = Some((Instant::now() + measuring_time, measure(shared, tip)));
            None
        }
        ("FETC?" | "FETC:IMP?" | "FETC:IMP:FORM?", "") => {
            let m = meter.last.map_or(
                Measurement {
                    magnitude_ohm: 9.9e37,
                    phase_rad: 9.9e37,
                    status: MeasurementStatus::NoData,
                    bin: None,
                },
                |(_, m)| m,
            );
            let m = match (meter.degrees, m.status) {
                (true, MeasurementStatus::Normal) => Measurement {
                    phase_rad: m.phase_rad.to_degrees(),
                    ..m
                },
                _ => m,
            };
            Some(m.encode())
        }
        ("SYST:ERR?", "") => Some(format!(
            "{}\n",
            meter.errors.pop_front().unwrap_or("+0,\"No error\"")
        )),
        ("FUNC:IMP" | "TRIG:SOUR", _) => {
            meter.errors.push_back("-224,\"Illegal parameter value\"");
            None
        }
        _ => {
            meter.errors.push_back("-113,\"Undefined header\"");
            None
        }
    }
}

/// The impedance at the tip now: the rig moved to now, the medium its tip is in.
fn measure(shared: &Shared, tip: &mut ImpedanceStream) -> Measurement {
    let mut rig = shared.lock();
    let t = shared.now();
    // Moves the rig to now (the reply is the axis's state; a silenced axis still moves).
    let _ = FeedAxis::read(&mut *rig, t);
    let medium = rig.medium();
    let ohm = tip.sample(rig.scenario(), t, medium);
    if medium.is_none() {
        // The open circuit: past the range, as a meter reports it.
        return Measurement {
            magnitude_ohm: 9.9e37,
            phase_rad: 9.9e37,
            status: MeasurementStatus::Overload,
            bin: None,
        };
    }
    Measurement {
        magnitude_ohm: ohm,
        // The model is resistive: phase 0.
        phase_rad: 0.0,
        status: MeasurementStatus::Normal,
        bin: None,
    }
}
