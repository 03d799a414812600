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

/// The server's peak resident memory (`VmHWM`), in MB.
fn peak_mb(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

/// One request on loopback: its status and the length of its body (read and dropped as it
/// comes), within 300 s.
fn request(addr: &str, head: &str, body: &str) -> (u16, usize, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(300))).unwrap();
    write!(
        s,
        "{head} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let (mut n, mut first, mut tail) = (0, Vec::new(), Vec::new());
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(k) => {
                if first.len() < 64 {
                    first.extend_from_slice(&buf[..k.min(64)]);
                }
                tail.extend_from_slice(&buf[..k]);
                let extra = tail.len().saturating_sub(32);
                tail.drain(..extra);
                n += k;
            }
        }
    }
    let status = String::from_utf8_lossy(&first)
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (status, n, tail)
}

/// Issue 26 item 5, the console under load: 4 parallel `export.json` of a 2M-sample trial and
/// 8 parallel `POST /api/runs` with 2048 x 2048 images. The exports are streamed and at most
/// 2 heavy requests run at once (503 past them), so the server's peak memory stays bounded.
/// Heavy (a 2M-sample database, about a minute in a debug build): run it with
/// `cargo test -p vena --test it -- --ignored console_memory --nocapture` (README "Console").
#[test]
#[ignore = "heavy: builds a 2M-sample trial; run with --ignored"]
fn console_memory_stays_bounded_under_parallel_exports_and_starts() {
    const SAMPLES: usize = 2_000_000;
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("big.db");
    let built = Instant::now();
    {
        let store = vena_store::Store::open(&db).unwrap();
        let meta = vena_store::TrialMeta {
            kind: vena_store::TrialKind::Import,
            label: Some("2M samples".into()),
            profile: None,
            config: vena_store::TrialConfig::default(),
        };
        let mut w = store.begin_trial(&meta).unwrap();
        for i in 0..SAMPLES {
            let t = i as f64 * 1e-3;
            w.push(vena_store::RecordedSample {
                t_s: t,
                depth_mm: Some(t * 0.1),
                fz_n: (t * 3.0).sin(),
                phase: Some("insertion".into()),
                fx_n: Some(0.01),
                fy_n: Some(-0.01),
                axis_mm: Some(t),
                ..vena_store::RecordedSample::default()
            })
            .unwrap();
        }
        w.finish(None, None).unwrap();
    }
    let db_mb = std::fs::metadata(&db).unwrap().len() as f64 / 1e6;
    println!(
        "built {SAMPLES} samples in {:.1} s ({db_mb:.0} MB)",
        built.elapsed().as_secs_f64()
    );
    // A 2048 x 2048 near-infrared-like image: a dark vein down a noisy arm.
    let side = vena_vision::image::MAX_SIDE;
    let px: Vec<u8> = (0..side * side)
        .map(|i| {
            let (x, y) = (i % side, i / side);
            let noise = ((x * 7919 + y * 104_729) % 25) as i64;
            let vein = (x as i64 - 1024 - (y as i64 / 16)).abs() < 40;
            (if vein { 90 } else { 180 } + noise) as u8
        })
        .collect();
    let image = dir.path().join("arm.png");
    {
        let file = std::fs::File::create(&image).unwrap();
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), side as u32, side as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().unwrap().write_image_data(&px).unwrap();
    }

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
    let pid = child.id();
    let idle_mb = peak_mb(pid);
    // First the 4 exports alone, then the 8 starts (each loads and analyses its 2048 x 2048
    // image): VmHWM is a peak, so each phase's is read after it.
    let started = Instant::now();
    let exports: Vec<_> = (0..4)
        .map(|_| {
            let addr = addr.clone();
            std::thread::spawn(move || request(&addr, "GET /api/trials/1/export.json", ""))
        })
        .collect();
    let exports: Vec<_> = exports.into_iter().map(|t| t.join().unwrap()).collect();
    let exports_mb = peak_mb(pid);
    println!(
        "4 exports: {:?} in {:.1} s; server peak {exports_mb:.0} MB",
        exports.iter().map(|r| r.0).collect::<Vec<_>>(),
        started.elapsed().as_secs_f64()
    );
    let body = format!(
        r#"{{"target_image":{},"mm_per_px":0.05,"realtime":false}}"#,
        serde_json::Value::from(image.to_str().unwrap())
    );
    let starts: Vec<_> = (0..8)
        .map(|_| {
            let (addr, body) = (addr.clone(), body.clone());
            std::thread::spawn(move || request(&addr, "POST /api/runs", &body))
        })
        .collect();
    let starts: Vec<_> = starts.into_iter().map(|t| t.join().unwrap()).collect();
    let took = started.elapsed().as_secs_f64();
    let peak = peak_mb(pid);
    let _ = child.kill();
    let _ = child.wait();
    let status = |v: &[(u16, usize, Vec<u8>)]| v.iter().map(|r| r.0).collect::<Vec<_>>();
    println!(
        "exports {:?}, starts {:?} in {took:.1} s; server peak (VmHWM) {peak:.0} MB, {idle_mb:.0} MB idle",
        status(&exports),
        status(&starts)
    );
    let served: Vec<_> = exports.iter().filter(|r| r.0 == 200).collect();
    assert!(!served.is_empty(), "{:?}", status(&exports));
    for r in &served {
        // Whole: the object closes after the last sample (chunked: the terminator follows).
        let tail = String::from_utf8_lossy(&r.2);
        assert!(r.1 > SAMPLES * 50, "{} bytes", r.1);
        assert!(tail.contains("]}"), "{tail:?}");
    }
    for phase in [&exports, &starts] {
        let refused = phase.iter().filter(|r| r.0 == 503).count();
        assert!(
            refused >= phase.len() - 2,
            "503 past the limit: {:?}",
            status(phase)
        );
    }
    for r in exports.iter().chain(&starts) {
        assert!([200, 201, 400, 409, 503].contains(&r.0), "{}", r.0);
    }
    // Bounded: the exports hold no trial in memory (4 took 4.8 GB before); the starts are 2
    // image analyses at most (8 took 3.0 GB before; one of a 2048 x 2048 image takes about
    // 370 MB in vena-vision).
    assert!(
        exports_mb < idle_mb + 100.0,
        "exports: peak {exports_mb:.0} MB"
    );
    assert!(peak < idle_mb + 2.0 * 450.0, "starts: peak {peak:.0} MB");
}
