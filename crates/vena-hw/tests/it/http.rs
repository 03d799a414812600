//! The sensor's web server as the driver sees it: `http_get` and `fetch_calibration` against
//! one-shot servers on 127.0.0.1 that answer with bytes written by hand (bounded waits).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use vena_hw::driver::{HTTP_BODY_LIMIT, NetFtHttpError, fetch_calibration, http_get};
use vena_hw::netft::{Calibration, ForceUnit, NetFtXmlError, TorqueUnit};

/// Accepts one connection on 127.0.0.1 (waiting at most 5 s), reads the request head (at most
/// 2 s), writes `reply`, keeps the connection open for `hold`, and closes it; the request.
fn serve_once(reply: Vec<u8>, hold: Duration) -> (SocketAddr, JoinHandle<String>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    listener.set_nonblocking(true).unwrap();
    let server = std::thread::spawn(move || {
        let deadline = Instant::now() + Duration::from_secs(5);
        let mut conn = loop {
            match listener.accept() {
                Ok((conn, _)) => break conn,
                Err(_) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => panic!("no client within 5 s: {e}"),
            }
        };
        conn.set_nonblocking(false).unwrap();
        conn.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let mut request = Vec::new();
        let mut buf = [0_u8; 1024];
        while !request.windows(4).any(|w| w == b"\r\n\r\n") && request.len() < 16 * 1024 {
            match conn.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => request.extend_from_slice(&buf[..n]),
            }
        }
        // The client may stop reading (a body over the limit): that is not the server's failure.
        let _ = conn.write_all(&reply);
        std::thread::sleep(hold);
        String::from_utf8_lossy(&request).into_owned()
    });
    (addr, server)
}

fn page() -> Calibration {
    Calibration {
        counts_per_force: 1e6,
        counts_per_torque: 1e3,
        force_unit: ForceUnit::Newton,
        torque_unit: TorqueUnit::NewtonMillimetre,
    }
}

#[test]
fn chunked_calibration_page() {
    let xml = page().to_netft_xml();
    let (a, b) = xml.split_at(xml.len() / 3);
    let (b, c) = b.split_at(b.len() / 2);
    let mut reply =
        b"HTTP/1.1 200 OK\r\nContent-Type: text/xml\r\nTransfer-Encoding: chunked\r\n\r\n".to_vec();
    for chunk in [a, b, c] {
        reply.extend_from_slice(format!("{:x}\r\n{chunk}\r\n", chunk.len()).as_bytes());
    }
    reply.extend_from_slice(b"0\r\n\r\n");
    let (addr, server) = serve_once(reply, Duration::ZERO);
    let calibration = fetch_calibration(addr, Duration::from_secs(2)).unwrap();
    assert_eq!(calibration, page());
    let request = server.join().unwrap();
    assert!(
        request.starts_with("GET /netftapi2.xml HTTP/1.1\r\n"),
        "{request}"
    );
}

/// A server that keeps the connection open after a `Content-Length` body: the page is complete
/// when its length is read, not when the server closes.
#[test]
fn content_length_body_without_close() {
    let body = "medium=lumen\nback_wall=false\nfeed_mm=4.0000\n";
    let reply = format!(
        "HTTP/1.1 200 OK\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    let (addr, server) = serve_once(reply.into_bytes(), Duration::from_secs(1));
    let clock = Instant::now();
    let text = http_get(addr, "/vena/truth", Duration::from_secs(3)).unwrap();
    let took = clock.elapsed();
    assert_eq!(text, body);
    assert!(took < Duration::from_millis(500), "took {took:?}");
    server.join().unwrap();
}

#[test]
fn status_other_than_200_names_status_and_path() {
    for (head, status, message) in [
        ("HTTP/1.1 404 Not Found", 404, "HTTP 404 Not Found"),
        (
            "HTTP/1.1 500 Internal Server Error",
            500,
            "HTTP 500 Internal Server Error",
        ),
        ("HTTP/1.1 204 No Content", 204, "HTTP 204 No Content"),
        (
            "HTTP/1.1 302 Found\r\nLocation: /elsewhere",
            302,
            "HTTP 302 Found",
        ),
        ("HTTP/1.1 599 Whatever", 599, "HTTP 599"),
    ] {
        let reply = format!("{head}\r\nContent-Length: 10\r\n\r\nnot found\n");
        let (addr, server) = serve_once(reply.into_bytes(), Duration::ZERO);
        let e = http_get(addr, "/vena/truth", Duration::from_secs(2)).unwrap_err();
        assert!(
            matches!(&e, NetFtHttpError::Status { status: s, path, .. } if *s == status && path == "/vena/truth"),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            format!("GET http://{addr}/vena/truth: {message}")
        );
        server.join().unwrap();
    }
}

#[test]
fn silent_server_times_out() {
    let (addr, server) = serve_once(Vec::new(), Duration::from_millis(1500));
    let clock = Instant::now();
    let e = http_get(addr, "/netftapi2.xml", Duration::from_millis(200)).unwrap_err();
    let took = clock.elapsed();
    assert!(
        matches!(e, NetFtHttpError::Timeout { timeout, .. } if timeout == Duration::from_millis(200)),
        "{e:?}"
    );
    assert!(took < Duration::from_secs(1), "took {took:?}");
    assert!(
        e.to_string().contains("no complete answer within 200ms"),
        "{e}"
    );
    server.join().unwrap();
}

#[test]
fn transport_and_page_errors() {
    // Not HTTP.
    let (addr, server) = serve_once(b"SSH-2.0-OpenSSH_9.6\r\n".to_vec(), Duration::ZERO);
    let e = http_get(addr, "/netftapi2.xml", Duration::from_secs(2)).unwrap_err();
    assert!(matches!(e, NetFtHttpError::Transport { .. }), "{e:?}");
    server.join().unwrap();

    // Nobody listening.
    let closed = {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        listener.local_addr().unwrap()
    };
    let e = http_get(closed, "/netftapi2.xml", Duration::from_secs(2)).unwrap_err();
    assert!(matches!(e, NetFtHttpError::Transport { .. }), "{e:?}");
    assert!(
        e.to_string()
            .starts_with(&format!("GET http://{closed}/netftapi2.xml: ")),
        "{e}"
    );

    // A path must start with `/`.
    let e = http_get(closed, "netftapi2.xml", Duration::from_secs(2)).unwrap_err();
    assert!(matches!(e, NetFtHttpError::Transport { .. }), "{e:?}");

    // Longer than the limit.
    let body = vec![b'x'; HTTP_BODY_LIMIT as usize + 1];
    let mut reply =
        format!("HTTP/1.1 200 OK\r\nContent-Length: {}\r\n\r\n", body.len()).into_bytes();
    reply.extend_from_slice(&body);
    let (addr, server) = serve_once(reply, Duration::ZERO);
    let e = http_get(addr, "/netftapi2.xml", Duration::from_secs(5)).unwrap_err();
    assert!(
        matches!(e, NetFtHttpError::TooLarge { limit, .. } if limit == HTTP_BODY_LIMIT),
        "{e:?}"
    );
    server.join().unwrap();

    // A page that is not the calibration: the error says where it came from and what is wrong.
    let reply = b"HTTP/1.1 200 OK\r\nContent-Length: 14\r\n\r\n<html></html>\n".to_vec();
    let (addr, server) = serve_once(reply, Duration::ZERO);
    let e = fetch_calibration(addr, Duration::from_secs(2)).unwrap_err();
    assert!(
        matches!(
            &e,
            NetFtHttpError::Page {
                source: NetFtXmlError::Missing { element: "cfgcpf" },
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        format!("GET http://{addr}/netftapi2.xml: netftapi2.xml: element <cfgcpf> is missing")
    );
    server.join().unwrap();
}

/// A busy sensor page (503) is named as busy, with what to do, not as a bare status.
#[test]
fn busy_server_is_named_busy() {
    let reply = b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 5\r\n\r\nbusy\n".to_vec();
    let (addr, server) = serve_once(reply, Duration::ZERO);
    let e = http_get(addr, "/netftapi2.xml", Duration::from_secs(2)).unwrap_err();
    assert!(
        matches!(&e, NetFtHttpError::Busy { status: 503, .. }),
        "{e:?}"
    );
    let text = e.to_string();
    assert!(
        text.contains("busy (HTTP 503)") && text.contains("counts_per_force"),
        "{text}"
    );
    server.join().unwrap();
    // Busy for the whole time given: fetch_calibration gives up within it, still busy.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    listener.set_nonblocking(true).unwrap();
    let server = std::thread::spawn(move || {
        let deadline = Instant::now() + Duration::from_millis(1500);
        let mut answered = 0;
        while Instant::now() < deadline && answered < 100 {
            match listener.accept() {
                Ok((mut conn, _)) => {
                    conn.set_nonblocking(false).unwrap();
                    conn.set_read_timeout(Some(Duration::from_millis(500)))
                        .unwrap();
                    let mut buf = [0_u8; 1024];
                    let _ = conn.read(&mut buf);
                    let _ = conn.write_all(
                        b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\n\r\n",
                    );
                    answered += 1;
                }
                Err(_) => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        answered
    });
    let clock = Instant::now();
    let e = fetch_calibration(addr, Duration::from_millis(600)).unwrap_err();
    assert!(
        clock.elapsed() < Duration::from_secs(2),
        "{:?}",
        clock.elapsed()
    );
    assert!(matches!(e, NetFtHttpError::Busy { .. }), "{e:?}");
    let tries = server.join().unwrap();
    assert!((2..=10).contains(&tries), "{tries} tries");
}
