//! From a sample in the loop to its Server-Sent Event at a client: a 1 kHz publisher offers
//! frames to the runner's telemetry (`Observers::publish`, as the loop does), the console's
//! forwarder decimates them into its hub, the console's SSE code serves them on 127.0.0.1, and
//! a client reads them; each sample carries its publish time, so the latency is the client's
//! clock minus it (one process, one monotonic clock). Prints p50, p99 and the largest.
//!
//! `cargo bench -p vena-serve --bench sse_latency` (10 s; `VENA_LATENCY_S` sets the length).

use std::io::{BufRead, BufReader};
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::Router;
use axum::routing::get;
use vena_control::{AxisCommand, CycleFrame, FrameSample, Message, Observers, Phase, Wrench};
use vena_serve::api::live_sse;
use vena_serve::live::{Hub, LiveEvent, OBSERVER_CAPACITY, forward};

fn frame(t: f64) -> CycleFrame {
    CycleFrame {
        t,
        sample: Some(FrameSample {
            t,
            wrench: Wrench {
                force: [0.01, -0.02, 0.2],
                torque: [0.0; 3],
                saturated: false,
            },
            phase: Phase::Insertion,
        }),
        position: Some(0.004),
        velocity: Some(0.001),
        feed: Some(0.002),
        depth: Some(0.0003),
        command: AxisCommand::Velocity(0.001),
        confirmation: None,
        phase: Phase::Insertion,
    }
}

fn main() {
    let seconds: f64 = std::env::var("VENA_LATENCY_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    let hub = Arc::new(Hub::default());
    let mut observers = Observers::new();
    let display = observers.subscribe(OBSERVER_CAPACITY);
    let forwarder = {
        let hub = Arc::clone(&hub);
        std::thread::spawn(move || forward(&display, &hub))
    };
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1");
    listener.set_nonblocking(true).expect("nonblocking");
    let addr = listener.local_addr().expect("address");
    let served = Arc::clone(&hub);
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(async move {
            let app = Router::new().route(
                "/events",
                get(move || {
                    let hub = Arc::clone(&served);
                    async move { live_sse(hub.subscribe()) }
                }),
            );
            let listener = tokio::net::TcpListener::from_std(listener).expect("listener");
            let _ = axum::serve(listener, app).await;
        });
    });
    let epoch = Instant::now();
    let client = std::thread::spawn(move || {
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_global(Some(Duration::from_secs_f64(seconds + 30.0)))
            .proxy(None)
            .build()
            .into();
        let body = agent
            .get(format!("http://{addr}/events"))
            .call()
            .expect("events")
            .into_body()
            .into_reader();
        let mut latencies = Vec::new();
        for line in BufReader::new(body).lines() {
            let line = line.expect("line");
            let now = epoch.elapsed().as_secs_f64();
            if line == "event: end" {
                break;
            }
            if let Some(data) = line.strip_prefix("data: ") {
                let v: serde_json::Value = serde_json::from_str(data).expect("json");
                if let Some(t) = v["t_s"].as_f64() {
                    latencies.push(now - t);
                }
            }
        }
        latencies
    });
    // Let the client connect and subscribe before the stream starts.
    while hub.clients() == 0 && epoch.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let start = Instant::now();
    let mut k = 0u32;
    while start.elapsed().as_secs_f64() < seconds {
        let t = epoch.elapsed().as_secs_f64();
        observers.publish(Message::Cycle(frame(t)));
        k += 1;
        let next = start + Duration::from_micros(1000) * k;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    observers.publish(Message::End {
        t: epoch.elapsed().as_secs_f64(),
        phase: Phase::Done,
    });
    let _ = forwarder.join();
    hub.send(LiveEvent::end(&vena_serve::live::LiveEnd {
        id: 0,
        metrics: vena_store::TrialMetrics::empty(),
        recorded: false,
        record_error: None,
        wall_s: None,
        trial_s: None,
    }));
    let mut l = client.join().expect("client");
    l.sort_by(f64::total_cmp);
    let q = |p: f64| l[((l.len() - 1) as f64 * p).round() as usize] * 1e3;
    println!(
        "sse_latency: {k} samples published at 1 kHz over {seconds:.0} s, {} reached the client \
         (decimated to 100/s); from the loop's publish to the client's read: p50 {:.3} ms, \
         p99 {:.3} ms, max {:.3} ms; {} dropped by the loop's channel",
        l.len(),
        q(0.5),
        q(0.99),
        q(1.0),
        observers.dropped()
    );
}
