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

/// The first line `vena serve` prints, with `env` set; the server is then killed.
fn first_line(args: &[&str], env: Option<(&str, &str)>) -> String {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vena"));
    cmd.args(args)
        .env_remove("VENA_TOKEN")
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    if let Some((k, v)) = env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    child.kill().unwrap();
    child.wait().unwrap();
    line
}

#[test]
fn the_token_comes_from_a_file_or_the_environment_and_its_address_is_printed() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let token = "0123456789abcdef-from-file";
    let file = dir.path().join("token");
    std::fs::write(&file, format!("{token}\n")).unwrap();
    let base = [
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--db",
        db.to_str().unwrap(),
    ];
    let with_file = [&base[..], &["--token-file", file.to_str().unwrap()]].concat();
    let line = first_line(&with_file, None);
    assert!(
        line.starts_with("serve: http://127.0.0.1:")
            && line.trim_end().ends_with(&format!("/?token={token}")),
        "{line}"
    );
    let env_token = "0123456789abcdef-from-env";
    let line = first_line(&base, Some(("VENA_TOKEN", env_token)));
    assert!(
        line.trim_end().ends_with(&format!("/?token={env_token}")),
        "{line}"
    );
    // Off loopback the environment's token is enough.
    let lan = ["serve", "--addr", "0.0.0.0:0", "--db", db.to_str().unwrap()];
    let line = first_line(&lan, Some(("VENA_TOKEN", env_token)));
    assert!(line.contains(&format!("/?token={env_token}")), "{line}");
    // A missing file, a folder, an empty file, a short token: bad input naming it.
    let empty = dir.path().join("empty");
    std::fs::write(&empty, "\n").unwrap();
    for (path, says) in [
        (dir.path().join("missing"), "cannot read it"),
        (dir.path().to_path_buf(), "not a regular file"),
        (empty, "its first line is empty"),
    ] {
        let args = [&base[..], &["--token-file", path.to_str().unwrap()]].concat();
        let o = vena(&args);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("--token-file") && stderr(&o).contains(says),
            "{}",
            stderr(&o)
        );
    }
    let o = Command::new(env!("CARGO_BIN_EXE_vena"))
        .args(base)
        .env("VENA_TOKEN", "short")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("VENA_TOKEN"), "{}", stderr(&o));
}
