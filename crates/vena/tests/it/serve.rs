//! `vena serve`: refused off loopback without a token; on SIGTERM a running trial gets the
//! operator stop, is recorded, and the server exits 0.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::{json, stderr, vena};

#[test]
fn off_loopback_without_a_token_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let o = vena(&["serve", "--addr", "0.0.0.0:0", "--db", db.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--token"), "{}", stderr(&o));
    let o = vena(&["serve", "--addr", "127.0.0.1:0", "--token", "short"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = vena(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--sensor",
        "ftp://x",
        "--feed",
        "las:///x",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn sigterm_stops_the_running_trial_records_it_and_exits() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let mut child = Command::new(env!("CARGO_BIN_EXE_vena"))
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--db",
            db.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .strip_prefix("serve: http://")
        .unwrap_or_else(|| panic!("{line:?}"))
        .to_owned();
    let body = r#"{"speed_mm_s":1}"#;
    let mut s = TcpStream::connect(&addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "POST /api/runs HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
    assert!(reply.starts_with("HTTP/1.1 201"), "{reply}");
    std::thread::sleep(Duration::from_millis(500));
    let sent = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "vena serve did not exit");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(0));
    let shown = vena(&[
        "trials",
        "show",
        "1",
        "--db",
        db.to_str().unwrap(),
        "--json",
    ]);
    let t = json(&shown);
    assert_eq!(t["status"], "complete", "{t}");
    assert_eq!(t["metrics"]["stop_reason"], "operator_stop", "{t}");
}
