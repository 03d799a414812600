//! A console on 127.0.0.1 in its own thread, and the HTTP clients that talk to it: ureq for
//! requests, a line reader for Server-Sent Events, raw TCP for what ureq will not send.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::Value;
use vena_serve::ServeConfig;

/// Held by the tests that must not share the 2 cores with each other: the trials on the
/// devices (real time, with the link's watchdogs) and the vein images' analyses and
/// as-fast-as-possible trials, which on a 2-core host delayed the former into an axis fault.
pub fn cpu_heavy() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A running console; shut down (SIGTERM's path: stop, record, drain) when dropped.
pub struct Server {
    pub addr: SocketAddr,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
    pub dir: tempfile::TempDir,
}

impl Server {
    pub fn start(token: Option<&str>) -> Server {
        Self::start_on(token, None)
    }

    /// A console whose trials run on `devices`.
    pub fn start_on(token: Option<&str>, devices: Option<vena_serve::DeviceFlags>) -> Server {
        let dir = tempfile::tempdir().unwrap();
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        listener.set_nonblocking(true).unwrap();
        let addr = listener.local_addr().unwrap();
        let config = ServeConfig {
            addr,
            db: dir.path().join("trials.db"),
            profile: "rabbit-ear".into(),
            token: token.map(str::to_owned),
            devices,
            rig: vena_control::RigConfig::paper_robot(),
        };
        let (console, security) = vena_serve::server::console(&config).unwrap();
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .unwrap();
            rt.block_on(async move {
                let listener = tokio::net::TcpListener::from_std(listener).unwrap();
                vena_serve::server::serve(listener, console, security, async {
                    let _ = rx.await;
                })
                .await
                .unwrap();
            });
        });
        Server {
            addr,
            shutdown: Some(tx),
            thread: Some(thread),
            dir,
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    /// Shuts down (the running trial gets the operator stop and is recorded) and waits.
    pub fn shut_down(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            t.join().unwrap();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.shut_down();
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .timeout_global(Some(Duration::from_secs(20)))
        .http_status_as_error(false)
        .max_redirects(0)
        .proxy(None)
        .build()
        .into()
}

/// A reply: status and body.
pub struct Reply {
    pub status: u16,
    pub body: String,
    pub headers: Vec<(String, String)>,
}

impl Reply {
    pub fn json(&self) -> Value {
        serde_json::from_str(&self.body).unwrap_or_else(|e| panic!("{e}: {}", self.body))
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

fn reply(mut r: ureq::http::Response<ureq::Body>) -> Reply {
    let status = r.status().as_u16();
    let headers = r
        .headers()
        .iter()
        .map(|(n, v)| (n.to_string(), v.to_str().unwrap_or("").to_owned()))
        .collect();
    let body = r.body_mut().read_to_string().unwrap();
    Reply {
        status,
        body,
        headers,
    }
}

pub fn get(url: &str, headers: &[(&str, &str)]) -> Reply {
    let mut req = agent().get(url);
    for (n, v) in headers {
        req = req.header(*n, *v);
    }
    reply(req.call().unwrap())
}

/// A GET's status and raw body (an image).
pub fn get_bytes(url: &str) -> (u16, Vec<u8>) {
    let mut r = agent().get(url).call().unwrap();
    let status = r.status().as_u16();
    (status, r.body_mut().read_to_vec().unwrap())
}

pub fn post(url: &str, body: &str, headers: &[(&str, &str)]) -> Reply {
    let mut req = agent().post(url).header("Content-Type", "application/json");
    for (n, v) in headers {
        req = req.header(*n, *v);
    }
    reply(req.send(body).unwrap())
}

/// Starts a trial; its id.
pub fn start(server: &Server, options: &str) -> i64 {
    let r = post(&server.url("/api/runs"), options, &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    r.json()["id"].as_i64().unwrap()
}

/// A Server-Sent Events client.
pub struct Sse {
    lines: BufReader<Box<dyn Read + Send>>,
}

impl Sse {
    pub fn open(url: &str) -> Sse {
        let r = agent().get(url).call().unwrap();
        assert_eq!(r.status().as_u16(), 200);
        let ct = r.headers()["content-type"].to_str().unwrap().to_owned();
        assert!(ct.starts_with("text/event-stream"), "{ct}");
        Sse {
            lines: BufReader::new(Box::new(r.into_body().into_reader())),
        }
    }

    /// The next event (kind, data), or None at the stream's end.
    pub fn next(&mut self) -> Option<(String, Value)> {
        let (mut kind, mut data) = (String::new(), String::new());
        loop {
            let mut line = String::new();
            if self.lines.read_line(&mut line).unwrap() == 0 {
                return None;
            }
            let line = line.trim_end_matches(['\r', '\n']);
            if line.is_empty() {
                if !data.is_empty() {
                    return Some((kind, serde_json::from_str(&data).unwrap()));
                }
            } else if let Some(k) = line.strip_prefix("event: ") {
                kind = k.to_owned();
            } else if let Some(d) = line.strip_prefix("data: ") {
                data.push_str(d);
            }
        }
    }

    /// Every event up to the `end` (within `within`), and the end's data.
    pub fn until_end(&mut self, within: Duration) -> (Vec<(String, Value)>, Value) {
        let deadline = Instant::now() + within;
        let mut seen = Vec::new();
        while Instant::now() < deadline {
            match self.next() {
                Some((k, d)) if k == "end" => return (seen, d),
                Some(e) => seen.push(e),
                None => break,
            }
        }
        panic!("no end event within {within:?}; saw {} events", seen.len());
    }
}

/// A raw request (headers as given, Connection: close); the status code.
pub fn raw_status(addr: SocketAddr, request_head: &str) -> u16 {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(request_head.as_bytes()).unwrap();
    let mut text = String::new();
    let _ = s.read_to_string(&mut text);
    text.split(' ').nth(1).unwrap().parse().unwrap()
}
