//! Latency from a stage fault to the stage watch's stop, over the G-code line: the simulated
//! Grbl controller on a pty (vena-rig-sim's `GrblPeer`, playing the simulated stages) and the
//! driver of vena-hw (`GrblStages`, asking `?` every 10 ms), read by a 1 kHz loop that gives
//! each status to the stage watch (`StageWatch`, allowed 50 ms without a status). The stop the
//! watch latches is where a wired cycle stops the feed (the supervisor's stop goes out in the
//! same cycle; its own latency to the frame is benched in vena-runtime's `stop_latency`).
//!
//! Each event: a fresh controller with one fault scheduled 0.2 s after its start (an alarm, a
//! limit switch, lost status, or z drifting at 1 mm/s), the driver opened and the watch armed
//! on the first status, then the loop until the watch trips. It prints p50 / p99 / max over
//! the events of each fault: `cargo bench -p vena-rig-sim --bench stage_fault_latency`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::time::{Duration, Instant};

use vena_control::{RigConfig, StageStop, StageWatch};
use vena_hal::{Positioner, StageJoints};
use vena_hw::driver::{GrblStages, GrblStagesConfig};
use vena_rig::{SimStages, SimStagesConfig, StageFaults};
use vena_rig_sim::GrblPeer;

const EVENTS: usize = 40;
const FAULT_AT_S: f64 = 0.2;
const MAX_STATUS_AGE_S: f64 = 0.05;

fn event(faults: StageFaults) -> (Duration, StageStop) {
    let rig = RigConfig::paper_robot();
    let park = StageJoints::new(0.01, 0.01, 0.02, 0.0, 0.0);
    let stages = SimStages::new(&rig, park, SimStagesConfig::default()).with_faults(faults);
    let peer = GrblPeer::start(stages, false).unwrap();
    let mut driver =
        GrblStages::open(peer.path(), rig.stage_axes(), GrblStagesConfig::default()).unwrap();
    let mut watch = StageWatch::new(rig.stage_axes(), MAX_STATUS_AGE_S);
    let epoch = Instant::now();
    let fault = peer.started() + Duration::from_secs_f64(FAULT_AT_S);
    assert!(Instant::now() < fault, "the driver took too long to open");
    let mut armed = false;
    // Bounded: 2 s of 1 ms cycles.
    for _ in 0..2000 {
        let now = epoch.elapsed().as_secs_f64();
        let status = driver.status(now).unwrap();
        if !armed {
            if let Some(s) = status {
                watch.arm(now, &s);
                armed = true;
            }
        } else if let Some(stop) = watch.check(now, status.as_ref()) {
            return (Instant::now().saturating_duration_since(fault), stop);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the watch did not trip within 2 s");
}

fn main() {
    let t = Some(FAULT_AT_S);
    let faults = [
        (
            "alarm",
            StageFaults {
                alarm: t.map(|t| (t, 1)),
                ..StageFaults::default()
            },
        ),
        (
            "limit switch",
            StageFaults {
                limit: t.map(|t| (t, 0)),
                ..StageFaults::default()
            },
        ),
        (
            "lost status",
            StageFaults {
                lost_status: t,
                ..StageFaults::default()
            },
        ),
        (
            "z drift 1 mm/s",
            StageFaults {
                drift: t.map(|t| (t, 2, 1e-3)),
                ..StageFaults::default()
            },
        ),
    ];
    println!("| stage fault | stop | p50 ms | p99 ms | max ms |");
    println!("|---|---|---|---|---|");
    for (name, f) in faults {
        let mut latencies = Vec::with_capacity(EVENTS);
        let mut reason = "";
        for _ in 0..EVENTS {
            let (latency, stop) = event(f);
            reason = stop.name();
            latencies.push(latency);
        }
        let max = latencies.iter().max().copied().unwrap_or_default();
        let (p50, p99) = vena_bench::p50_p99(&mut latencies).unwrap();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        println!(
            "| {name} | {reason} | {:.1} | {:.1} | {:.1} |",
            ms(p50),
            ms(p99),
            ms(max)
        );
    }
}
