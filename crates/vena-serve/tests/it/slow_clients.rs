//! A stalled or slow browser never delays the loop: 20 SSE clients, one of which never reads,
//! against a run with none. The measures: how far the paced trial fell behind the wall clock
//! (its wall time minus its own time), and the operator stop's latency from the request to
//! the stop event at a reading client. Bounded in time; the margins are generous (the host
//! is shared), a loop held up by a client would miss them by far.

use std::io::Write;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use crate::harness::{Server, Sse, post, start};

struct Measured {
    lag_s: f64,
    stop_latency: Duration,
    samples_seen: usize,
}

fn trial_with_clients(readers: usize, stalled: usize) -> Measured {
    let server = Server::start(None);
    let id = start(&server, r#"{"rate_hz":1000,"speed_mm_s":1}"#);
    let events = server.url(&format!("/api/runs/{id}/events"));
    let mut watcher = Sse::open(&events);
    let threads: Vec<_> = (0..readers)
        .map(|_| {
            let url = events.clone();
            std::thread::spawn(move || Sse::open(&url).until_end(Duration::from_secs(30)).1)
        })
        .collect();
    // Clients that ask and never read a byte of the answer.
    let stalled: Vec<TcpStream> = (0..stalled)
        .map(|_| {
            let mut s = TcpStream::connect(server.addr).unwrap();
            let head = format!(
                "GET /api/runs/{id}/events HTTP/1.1\r\nHost: {}\r\n\r\n",
                server.addr
            );
            s.write_all(head.as_bytes()).unwrap();
            s
        })
        .collect();
    let until = Instant::now() + Duration::from_millis(1500);
    let mut samples_seen = 0;
    while Instant::now() < until {
        if let Some((k, _)) = watcher.next()
            && k == "sample"
        {
            samples_seen += 1;
        }
    }
    let asked = Instant::now();
    assert_eq!(
        post(&server.url(&format!("/api/runs/{id}/stop")), "", &[]).status,
        200
    );
    let stop_latency = loop {
        let (k, d) = watcher.next().unwrap();
        if k == "event" && d["kind"] == "stop" {
            assert_eq!(d["reason"]["kind"], "operator_stop");
            break asked.elapsed();
        }
        assert!(asked.elapsed() < Duration::from_secs(10), "no stop event");
    };
    let (_, end) = watcher.until_end(Duration::from_secs(20));
    for t in threads {
        assert_eq!(t.join().unwrap()["id"], id);
    }
    drop(stalled);
    let lag_s = end["wall_s"].as_f64().unwrap() - end["trial_s"].as_f64().unwrap();
    Measured {
        lag_s,
        stop_latency,
        samples_seen,
    }
}

#[test]
fn twenty_clients_one_stalled_change_neither_the_cycle_timing_nor_the_stop() {
    let alone = trial_with_clients(0, 0);
    let crowd = trial_with_clients(18, 1);
    eprintln!(
        "no other client: lag {:.3} s, stop {:?}; 20 clients (one stalled): lag {:.3} s, stop {:?}",
        alone.lag_s, alone.stop_latency, crowd.lag_s, crowd.stop_latency
    );
    // 1.5 s of a 1 kHz trial reach a page decimated, at 100 samples/s at most.
    assert!(
        crowd.samples_seen > 50 && crowd.samples_seen <= 160,
        "{}",
        crowd.samples_seen
    );
    assert!(
        crowd.lag_s < alone.lag_s.max(0.0) + 0.25,
        "lag {} vs {}",
        crowd.lag_s,
        alone.lag_s
    );
    assert!(
        crowd.stop_latency < alone.stop_latency + Duration::from_millis(250),
        "stop {:?} vs {:?}",
        crowd.stop_latency,
        alone.stop_latency
    );
}
