//! The simulated Net F/T: RDT over UDP and `GET /netftapi2.xml` over HTTP.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vena_hal::{ForceSensor, Wrench};

use super::{DeviceConfig, Shared};
use vena_hw::netft::{
    RdtCommand, RdtRecord, RdtRequest, StatusBit, StatusWord, WrenchScale, encode_datagram,
};
use vena_rig::TRUTH_PATH;

/// A stream in progress.
#[derive(Debug)]
struct Stream {
    to: SocketAddr,
    /// Records left to send (None: until stopped).
    left: Option<u32>,
    /// Records per datagram.
    batch: usize,
    next_due: Instant,
}

pub(super) fn serve_udp(
    shared: &Shared,
    socket: UdpSocket,
    config: &DeviceConfig,
    scale: WrenchScale,
) {
    if socket.set_nonblocking(true).is_err() {
        return;
    }
    let faults = shared.faults;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let period = Duration::from_secs_f64(1.0 / config.rate_hz);
    let mut stream: Option<Stream> = None;
    let mut rdt_sequence: u32 = 0;
    let mut held: Option<RdtRecord> = None;
    let mut batch: Vec<RdtRecord> = Vec::new();
    let mut buf = [0_u8; 64];
    let mut subject = shared.subjects.load(Ordering::Acquire);
    while !shared.stopping() {
        // Requests first.
        while let Ok((n, from)) = socket.recv_from(&mut buf) {
            if let Ok(request) = RdtRequest::decode(&buf[..n]) {
                handle(shared, &mut stream, request, from, config, period);
            }
        }
        // Nothing of the last subject's stream goes to the next one.
        let now_subject = shared.subjects.load(Ordering::Acquire);
        if now_subject != subject {
            subject = now_subject;
            held = None;
            batch.clear();
        }
        let Some(s) = stream.as_mut() else {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        };
        let now = Instant::now();
        if now < s.next_due {
            std::thread::sleep((s.next_due - now).min(Duration::from_millis(1)));
            continue;
        }
        s.next_due += period;
        // Far behind (the machine stalled): do not burst, restart the schedule.
        if now.saturating_duration_since(s.next_due) > 50 * period {
            s.next_due = now + period;
        }
        let reading = {
            let mut rig = shared.lock();
            let t = shared.now();
            rig.read(t).ok().flatten()
        };
        let Some(reading) = reading else {
            continue;
        };
        if shared.fault(faults.stall_after_s) {
            continue;
        }
        rdt_sequence = rdt_sequence.wrapping_add(1);
        let mut status = 0;
        if reading.status.bits != 0 || shared.fault(faults.status_error_after_s) {
            status |= StatusBit::Error.mask();
        }
        if reading.status.saturated || shared.fault(faults.saturate_after_s) {
            status |= StatusBit::Saturation.mask();
        }
        let w = reading.wrench;
        // In the sensor's own frame (the turn is its own inverse).
        let turned = Wrench::from_axes(config.mounting.to_needle(w.axes()), false);
        let record = RdtRecord {
            rdt_sequence,
            ft_sequence: reading.sequence as u32,
            status: StatusWord(status),
            counts: scale.counts(&turned),
        };
        if let Some(left) = s.left.as_mut() {
            *left = left.saturating_sub(1);
        }
        let chance =
            |rng: &mut ChaCha8Rng, pct: f64| pct > 0.0 && rng.random::<f64>() * 100.0 < pct;
        if chance(&mut rng, faults.loss_pct) {
            // Lost on the wire.
        } else if held.is_none() && chance(&mut rng, faults.reorder_pct) {
            held = Some(record);
        } else {
            batch.push(record);
            if chance(&mut rng, faults.duplicate_pct) {
                batch.push(record);
            }
            if let Some(h) = held.take() {
                batch.push(h);
            }
        }
        if batch.len() >= s.batch || s.left == Some(0) {
            if !batch.is_empty() {
                let _ = socket.send_to(&encode_datagram(&batch), s.to);
            }
            batch.clear();
        }
        if s.left == Some(0) {
            stream = None;
        }
    }
}

fn handle(
    shared: &Shared,
    stream: &mut Option<Stream>,
    request: RdtRequest,
    from: SocketAddr,
    config: &DeviceConfig,
    period: Duration,
) {
    let left = (request.sample_count != 0).then_some(request.sample_count);
    match request.command {
        RdtCommand::StartRealTime | RdtCommand::StartBuffered => {
            // A new stream (after a stop, or from a new client) is a fresh subject, the needle
            // withdrawn; a start repeated by the client streaming now is not.
            if stream.as_ref().map(|s| s.to) == Some(from) {
                shared.start_session();
            } else {
                shared.fresh_subject();
            }
            let batch = if request.command == RdtCommand::StartBuffered {
                config.buffered_records.max(1)
            } else {
                1
            };
            *stream = Some(Stream {
                to: from,
                left,
                batch,
                next_due: Instant::now() + period,
            });
        }
        RdtCommand::StopStreaming => *stream = None,
        RdtCommand::SetSoftwareBias => {
            let mut rig = shared.lock();
            let t = shared.now();
            let _ = rig.tare(t);
        }
    }
}

/// `medium=…`, `back_wall=…`, `feed_mm=…` and `at_rest=…` lines: what the tip is in (`air`,
/// `layer N`, `vessel_wall`, `lumen`), whether the far wall was punctured, the feed past the
/// skin. Once the needle has come to rest after its stop, the truth the rig noted then
/// (`at_rest=true`: a client asks after the trial, the needle withdrawn); before, the truth now.
fn truth(shared: &Shared) -> String {
    use vena_model::path::Medium;
    let rig = shared.lock();
    let (medium, truth, feed, at_rest) = match rig.truth_at_rest() {
        Some(r) => (r.medium, r.truth.clone(), r.feed, true),
        None => (rig.medium(), rig.truth(), rig.feed_distance(), false),
    };
    let medium = match medium {
        None => "air".to_string(),
        Some(Medium::Layer(i)) => format!("layer {i}"),
        Some(Medium::VesselWall) => "vessel_wall".into(),
        Some(Medium::Lumen) => "lumen".into(),
    };
    format!(
        "medium={medium}\nback_wall={}\nfeed_mm={:.4}\nat_rest={at_rest}\n",
        truth.back_wall_punctured(),
        feed * 1e3
    )
}

/// Connections answered at once; one more is told 503 and closed at once.
const HTTP_MAX_CONNECTIONS: usize = 16;
/// A client has this long to send its request head and take the reply, in all.
const HTTP_CLIENT_DEADLINE: Duration = Duration::from_secs(2);
/// Longest request head read, in bytes.
const HTTP_HEAD_LIMIT: usize = 16 * 1024;

/// Serves the calibration page (and the simulator's ground truth), each connection on its own
/// thread (at most [`HTTP_MAX_CONNECTIONS`] at once), so a client that connects and sends nothing
/// holds up no one else. A connection past the limit is answered `503 Service Unavailable` and
/// closed at once, so held connections fill no backlog: a new client is served, or told to come
/// back, within the client deadline. Returns once stopping, after the connections in hand are
/// answered.
pub(super) fn serve_http(shared: &Shared, listener: TcpListener, xml: &str) {
    if listener.set_nonblocking(true).is_err() {
        return;
    }
    let live = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        while !shared.stopping() {
            let Ok((conn, _)) = listener.accept() else {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            };
            shared.http_connections.fetch_add(1, Ordering::AcqRel);
            if live.load(Ordering::Acquire) >= HTTP_MAX_CONNECTIONS {
                refuse_busy(conn);
                continue;
            }
            live.fetch_add(1, Ordering::AcqRel);
            let live = &live;
            let answering = std::thread::Builder::new()
                .name("netft-http-conn".into())
                .spawn_scoped(scope, move || {
                    answer_http(shared, conn, xml);
                    live.fetch_sub(1, Ordering::AcqRel);
                });
            if answering.is_err() {
                // No thread for it: the connection was dropped (closed) with the closure.
                live.fetch_sub(1, Ordering::AcqRel);
            }
        }
    });
}

/// Tells a connection past the limit to come back, without waiting on it, and closes it.
fn refuse_busy(mut conn: TcpStream) {
    let _ = conn.set_nonblocking(true);
    let body = "busy: too many connections\n";
    let head = format!(
        "HTTP/1.1 503 Service Unavailable\r\nRetry-After: 1\r\nContent-Type: text/plain\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = conn.write_all(head.as_bytes());
    let _ = conn.write_all(body.as_bytes());
}

/// What a request head asks for.
#[derive(Debug, PartialEq, Eq)]
enum Asked<'a> {
    /// `GET` or `HEAD` (`head`) of a path, its query left out.
    Get { path: &'a str, head: bool },
    /// Another method on a path.
    Other { path: &'a str },
    /// Not an HTTP/1.x request line.
    Malformed,
}

/// Reads the request line of `head`: `METHOD SP origin-form-target SP HTTP/1.x`. The query
/// (`?…`) of the target is ignored, as the device's server does.
fn parse_request_line(head: &[u8]) -> Asked<'_> {
    let Ok(text) = std::str::from_utf8(head) else {
        return Asked::Malformed;
    };
    let line = text.split("\r\n").next().unwrap_or_default();
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Asked::Malformed;
    };
    let token = |s: &str| {
        !s.is_empty()
            && s.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"!#$%&'*+-.^_`|~".contains(&b))
    };
    if !token(method)
        || !target.starts_with('/')
        || target.bytes().any(|b| b.is_ascii_control() || b == b' ')
        || !matches!(version, "HTTP/1.0" | "HTTP/1.1")
    {
        return Asked::Malformed;
    }
    let path = target.split(['?', '#']).next().unwrap_or(target);
    match method {
        "GET" => Asked::Get { path, head: false },
        "HEAD" => Asked::Get { path, head: true },
        _ => Asked::Other { path },
    }
}

/// Reads one request head (within the client deadline, and not past the devices' stop) and
/// answers it; the connection is closed after the reply. A head that is not HTTP/1.x, too long,
/// or cut short is a 400; a method other than GET or HEAD on a page that exists a 405; an
/// unknown page a 404.
fn answer_http(shared: &Shared, mut conn: TcpStream, xml: &str) {
    let deadline = Instant::now() + HTTP_CLIENT_DEADLINE;
    let _ = conn.set_nonblocking(false);
    let _ = conn.set_write_timeout(Some(Duration::from_secs(1)));
    let mut request = Vec::new();
    let mut buf = [0_u8; 1024];
    let mut complete = false;
    while request.len() <= HTTP_HEAD_LIMIT {
        if let Some(end) = request.windows(4).position(|w| w == b"\r\n\r\n") {
            request.truncate(end + 4);
            complete = true;
            break;
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || shared.stopping() {
            return;
        }
        // Short reads, so that a silent client is dropped at the deadline or at the stop.
        let _ = conn.set_read_timeout(Some(left.min(Duration::from_millis(50))));
        match conn.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => request.extend_from_slice(&buf[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(_) => return,
        }
    }
    if request.is_empty() {
        // Connected and closed without a word: nothing to answer.
        return;
    }
    let asked = if complete {
        parse_request_line(&request)
    } else {
        Asked::Malformed
    };
    let page = |path: &str| match path {
        "/netftapi2.xml" => Some(("text/xml", xml.to_string())),
        TRUTH_PATH => Some(("text/plain", truth(shared))),
        _ => None,
    };
    let (status, content_type, body, send_body, allow) = match asked {
        Asked::Get { path, head } => match page(path) {
            Some((ty, body)) => ("200 OK", ty, body, !head, false),
            None => (
                "404 Not Found",
                "text/plain",
                "not found\n".into(),
                !head,
                false,
            ),
        },
        Asked::Other { path } if page(path).is_some() => (
            "405 Method Not Allowed",
            "text/plain",
            "method not allowed: GET or HEAD\n".into(),
            true,
            true,
        ),
        Asked::Other { .. } => (
            "404 Not Found",
            "text/plain",
            "not found\n".into(),
            true,
            false,
        ),
        Asked::Malformed => (
            "400 Bad Request",
            "text/plain",
            "bad request\n".into(),
            true,
            false,
        ),
    };
    let allow = if allow { "Allow: GET, HEAD\r\n" } else { "" };
    let head = format!(
        "HTTP/1.1 {status}\r\n{allow}Content-Type: {content_type}\r\nContent-Length: {}\r\n\
         Connection: close\r\n\r\n",
        body.len()
    );
    let _ = conn.write_all(head.as_bytes());
    if send_body {
        let _ = conn.write_all(body.as_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::{Asked, parse_request_line};

    #[test]
    fn request_lines() {
        let get = |path, head| Asked::Get { path, head };
        assert_eq!(
            parse_request_line(b"GET /netftapi2.xml?x=1 HTTP/1.1\r\n\r\n"),
            get("/netftapi2.xml", false)
        );
        assert_eq!(
            parse_request_line(b"HEAD /vena/truth HTTP/1.0\r\n\r\n"),
            get("/vena/truth", true)
        );
        assert_eq!(
            parse_request_line(b"POST /netftapi2.xml HTTP/1.1\r\n\r\n"),
            Asked::Other {
                path: "/netftapi2.xml"
            }
        );
        for bad in [
            &b"GET\r\n\r\n"[..],
            b"GET /netftapi2.xml\r\n\r\n",
            b"GET /netftapi2.xml HTTP/2\r\n\r\n",
            b"GET  /netftapi2.xml HTTP/1.1\r\n\r\n",
            b"GET netftapi2.xml HTTP/1.1\r\n\r\n",
            b"G(T /netftapi2.xml HTTP/1.1\r\n\r\n",
            b"GET /\xff HTTP/1.1\r\n\r\n",
            b"\x16\x03\x01\x02\x00\r\n\r\n",
        ] {
            assert_eq!(parse_request_line(bad), Asked::Malformed, "{bad:?}");
        }
    }
}
