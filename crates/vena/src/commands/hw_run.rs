//! `vena run --sensor netft://… --feed las://…`: the same controller in real time over the real
//! protocols (against the devices or `vena rig-sim`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use vena_control::{
    AxisModel, ClosedLoopConfig, Controller, ControllerConfig, Devices, FeedAxis, ForceSensor,
    OperatorInputs, SafetyLimits, StopReason, plan_for,
};
use vena_hw::driver::{
    LasAxis, LasAxisConfig, Mounting, NetFtSensor, Pacer, fetch_calibration, http_get,
    parse_las_url, parse_netft_url,
};
use vena_hw::netft::Calibration;

use crate::cli::RunArgs;
use crate::error::bad;
use crate::output::{print_json, write_atomic};
use crate::plot::run_svg;

use super::closed_loop::{
    closed_loop_config, overrides, record_events, record_new_samples, trace_csv,
};
use super::hw_report::{HwRunReport, Truth, outcome, parse_truth};
use super::rig_sim::socket_addr;
use super::trials::{store_error, trial_outcome};

struct Hw {
    sensor: NetFtSensor,
    feed: LasAxis,
}

impl Devices for Hw {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        &mut self.sensor
    }
    fn feed(&mut self) -> &mut dyn FeedAxis {
        &mut self.feed
    }
}

/// The devices named on the command line, checked before anything is opened.
struct Wiring<'a> {
    sensor_url: &'a str,
    feed_url: &'a str,
    netft: std::net::SocketAddr,
    http: Option<std::net::SocketAddr>,
    calibration: Calibration,
    mounting: Mounting,
    feed_path: String,
    feed_config: LasAxisConfig,
}

/// Parses --sensor, --feed and --netft-http, and reads or takes the sensor's calibration.
fn wiring(args: &RunArgs) -> anyhow::Result<Wiring<'_>> {
    let sensor_url = args.sensor.as_deref().unwrap_or_default();
    let feed_url = args
        .feed
        .as_deref()
        .ok_or_else(|| bad("--sensor needs --feed"))?;
    let sensor = parse_netft_url(sensor_url).map_err(|e| bad(format!("--sensor {e}")))?;
    let netft = socket_addr("--sensor", &sensor.addr)?;
    let given_calibration = sensor.calibration;
    let (feed_path, feed_config) =
        parse_las_url(feed_url).map_err(|e| bad(format!("--feed {e}")))?;
    if args.control.response_s.is_some() {
        return Err(bad(
            "--response-s slows the simulated axis; with --sensor the response is the real \
             axis's own (leave it out)",
        ));
    }
    let http = match &args.netft_http {
        Some(addr) => Some(socket_addr("--netft-http", addr)?),
        None => None,
    };
    let calibration = match (http, given_calibration) {
        (Some(_), Some(_)) => {
            return Err(bad(
                "--sensor gives the calibration and --netft-http reads it: give one",
            ));
        }
        (Some(addr), None) => fetch_calibration(addr, Duration::from_secs(2))?,
        (None, Some(c)) => c,
        (None, None) => {
            eprintln!(
                "vena: no calibration given (--netft-http, or counts_per_force and \
                 counts_per_torque in the --sensor URL): assuming rig-sim's, 1000000 counts \
                 per N and per N·m"
            );
            vena_hw::device::sim_calibration()
        }
    };
    Ok(Wiring {
        sensor_url,
        feed_url,
        netft,
        http,
        calibration,
        mounting: sensor.mounting,
        feed_path,
        feed_config,
    })
}

/// Waits (at most 2 s) for the stream (a few records, 0.2 s to bias on) and the axis before the
/// watchdog starts; the axis position to start from and the stream's rate as measured, in Hz.
fn warm_up(
    hw: &mut Hw,
    now: &dyn Fn() -> f64,
    interrupted: &AtomicBool,
    w: &Wiring<'_>,
) -> anyhow::Result<(f64, Option<f64>)> {
    let mut fresh = 0;
    let mut start_position = None;
    let mut first: Option<(f64, u64)> = None;
    while now() < 2.0 && (fresh < 3 || now() < 0.2 || start_position.is_none()) {
        if interrupted.load(Ordering::Relaxed) {
            anyhow::bail!("interrupted before the trial started; the feed did not move");
        }
        if hw.sensor.read(now())?.is_some() {
            fresh += 1;
            first.get_or_insert((now(), hw.sensor.counters().received));
        }
        // Read the axis every time: its reply timer must be fresh when the controller starts.
        start_position = match hw.feed.read(now()) {
            Ok(s) if s.fault.is_none() && hw.feed.has_status() => Some(s.position),
            _ => None,
        };
        std::thread::sleep(Duration::from_millis(1));
    }
    if fresh < 3 {
        anyhow::bail!("no records from {} within 2 s", w.sensor_url);
    }
    let rate = first.and_then(|(t, n)| {
        let (dt, dn) = (now() - t, hw.sensor.counters().received.saturating_sub(n));
        (dt > 0.05 && dn >= 2).then(|| dn as f64 / dt)
    });
    let start = start_position
        .ok_or_else(|| anyhow::anyhow!("no status from {} within 2 s", w.feed_url))?;
    Ok((start, rate))
}

/// The controller on the devices: as on the simulated rig, with the margins of a network, a
/// serial line and a scheduler.
fn controller_config(
    setup: &vena_sim::profile::Setup,
    base: &ClosedLoopConfig,
    plan: vena_control::Plan,
    feed: &LasAxisConfig,
) -> ControllerConfig {
    let rate = setup.sensor.rate_hz;
    // Over a network and a scheduler the watchdog allows at least 25 ms.
    let mut safety = SafetyLimits::for_rate(rate, base.watchdog_periods.max(0.025 * rate));
    safety.max_force = base.max_force;
    let axis = AxisModel::default();
    // The stop goes over the serial line and is executed a frame later, and the position the
    // driver reports may be one status reply old.
    safety.stop_latency = axis.stop_latency + 0.003 + feed.reply_timeout.as_secs_f64();
    safety.deceleration = axis.acceleration;
    ControllerConfig {
        plan,
        speed: setup.speed,
        approach: setup.approach,
        // As on the simulated rig: at least three samples' travel past the planned contact.
        contact_margin: (2e-3f64).max(3.0 * setup.speed / rate),
        contact_force: 0.04,
        entry_advance: base.entry_advance,
        entry_window: base.entry_window,
        depth_margin: base.depth_margin,
        hold: ClosedLoopConfig::default().hold,
        withdraw_speed: 10e-3,
        withdraw: true,
        detector: base.detector,
        safety,
        cycle: CYCLE,
    }
}

/// The control cycle's deadline, in s: a cycle starts on each datagram, or this long after the
/// last one without.
const CYCLE: f64 = 1e-3;

/// Runs `vena run` on the devices.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let w = wiring(args)?;
    let (sensor_url, feed_url, http) = (w.sensor_url, w.feed_url, w.http);
    let base = closed_loop_config(&args.control)?;
    let o = overrides(args.pitch, args.speed, args.control.rate)?;
    let (profile, setup) = super::load_setup(&args.profile, &o)?;
    let scenario = &setup.scenario;
    let plan = plan_for(
        scenario,
        scenario.vessel.centre_depth,
        scenario.vessel.outer_radius,
        setup.approach,
    )
    .map_err(|e| bad(format!("the robot cannot make this insertion: {e}")))?;
    let config = controller_config(&setup, &base, plan, &w.feed_config);
    let rate = setup.sensor.rate_hz;
    // Evidence is kept: the trial is recorded unless --no-record. A database that cannot be
    // opened stops the command before the devices are.
    let store = if args.record.no_record {
        None
    } else {
        Some(vena_store::Store::open(&args.record.db).map_err(store_error)?)
    };
    let mut truth: Option<Truth> = None;
    let mut truth_asked = false;
    // Ctrl-C (or SIGTERM) is the operator's stop: the supervisor stops the feed, the trial is
    // recorded, and the command ends once the axis is at rest.
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = Arc::clone(&interrupted);
        ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))?;
    }
    let sensor = NetFtSensor::connect(w.netft, &w.calibration)?.with_mounting(w.mounting);
    let feed = LasAxis::open(&w.feed_path, w.feed_config)?;
    let mut hw = Hw { sensor, feed };
    let clock = Instant::now();
    let now = || clock.elapsed().as_secs_f64();
    let (start_position, stream_rate) = warm_up(&mut hw, &now, &interrupted, &w)?;
    // The stream's rate is set on the sensor; the controller's comes from the profile or --rate.
    if let Some(measured) = stream_rate
        && !(0.5..=2.0).contains(&(measured / rate))
    {
        eprintln!(
            "vena: {sensor_url} streams at about {measured:.0} Hz but the controller is set for \
             {rate:.0} Hz: give --rate {measured:.0} (or set the sensor's rate)"
        );
    }
    let t0 = now();
    let mut controller =
        Controller::new(config, start_position, t0).map_err(|e| bad(e.to_string()))?;
    let mut writer = match &store {
        Some(s) => Some(
            s.begin_trial(&vena_store::TrialMeta {
                kind: vena_store::TrialKind::Run,
                label: Some(format!("{sensor_url} {feed_url}")),
                profile: Some(profile.name.clone()),
                config: serde_json::json!({
                    "profile": profile.name,
                    "sensor": sensor_url,
                    "feed": feed_url,
                    "detector": base.detector.name(),
                    "rate_hz": rate,
                    "pitch_deg": scenario.pose.pitch.to_degrees(),
                    "speed_mm_s": setup.speed * 1e3,
                    "realtime": true,
                }),
            })
            .map_err(store_error)?,
        ),
        None => None,
    };
    let sin_pitch = scenario.pose.pitch.sin();
    let mut recorded = 0usize;
    let mut record_error: Option<vena_store::StoreError> = None;
    let mut inputs = OperatorInputs::default();
    // A cycle starts on each datagram, or 1 ms after the last one without.
    let mut pacer = Pacer::new(Duration::from_secs_f64(CYCLE));
    let mut axis_reply_at_stop = None;
    while now() - t0 < base.timeout {
        let t = now();
        inputs.stop |= interrupted.load(Ordering::Relaxed);
        controller.cycle(t, &mut hw, inputs);
        if controller.log.stop_commanded_t.is_some() && axis_reply_at_stop.is_none() {
            axis_reply_at_stop = Some(hw.feed.last_reply_t());
        }
        if let Some(w) = writer.as_mut()
            && let Err(e) = record_new_samples(w, &controller.log, &mut recorded, sin_pitch, t0)
                .and_then(|()| w.tick())
        {
            // Recording failed: stop the feed at once (operator stop) and say so afterwards.
            record_error.get_or_insert(e);
            inputs.stop = true;
        }
        // At rest, ask the simulated devices (once) what the tip is in.
        if controller.log.rest.is_some()
            && !truth_asked
            && let Some(addr) = http
        {
            truth_asked = true;
            truth = http_get(
                addr,
                vena_hw::device::TRUTH_PATH,
                Duration::from_millis(200),
            )
            .ok()
            .and_then(|text| parse_truth(&text));
        }
        if controller.finished() {
            break;
        }
        // A silent axis cannot report its rest: give up waiting for it after 0.5 s.
        if let (Some(StopReason::AxisFault { no_reply: true }), Some(stop)) =
            (controller.log.abort, controller.log.stop_commanded_t)
            && t - stop > 0.5
        {
            break;
        }
        pacer.wait(&hw.sensor);
    }
    let _ = hw.feed.write(now(), vena_control::AxisCommand::Stop);
    // Times from the controller's start, as on the simulated rig.
    let log = &controller.log.from_origin(t0);
    let peak = log.peak();
    let counters = hw.sensor.counters();
    let trace_path = args.out.join("trace.csv");
    let svg_path = args.out.join("force.svg");
    let trial_end = outcome(log.stop_reason, controller.phase(), truth.as_ref());
    let report = HwRunReport {
        profile: &profile.name,
        sensor: sensor_url,
        feed: feed_url,
        detector: base.detector.name(),
        rate_hz: rate,
        outcome: trial_end.as_str(),
        outcome_from: if truth.is_some() {
            "devices"
        } else {
            "controller"
        },
        medium_at_rest: truth.map(|t| t.medium),
        stop_reason: log.stop_reason.map(|r| r.name()),
        abort: log.abort.map(|r| r.name()),
        stop_detail: log.stop_reason,
        feed_fault: hw.feed.fault_code().names(),
        phase: controller.phase().as_str(),
        contact_t_s: log.contact.map(|c| c.0),
        detection_t_s: log.detection.map(|e| e.t_s),
        stop_t_s: log.stop_commanded_t,
        rest_t_s: log.rest.map(|r| r.0),
        rest_axis_mm: log.rest.map(|r| r.1 * 1e3),
        peak_force_n: peak.map(|p| p.0),
        peak_t_s: peak.map(|p| p.1),
        drop_pct: log.drop_pct(),
        samples: log.samples.len(),
        stream_rate_hz: stream_rate,
        watchdog_s: config.safety.watchdog,
        sensor_gap_at_stop_s: log.stop_commanded_t.and_then(|stop| {
            let last = log.samples.iter().rev().find(|s| s.0 <= stop)?;
            Some(stop - last.0)
        }),
        axis_no_reply_after_s: w.feed_config.no_reply_after,
        axis_gap_at_stop_s: log
            .stop_commanded_t
            .zip(axis_reply_at_stop.flatten())
            .map(|(stop, reply)| stop - (reply - t0)),
        records_received: counters.received,
        records_lost: counters.lost.saturating_sub(counters.recovered),
        records_duplicated: counters.duplicated,
        records_reordered: counters.reordered,
        cycles: pacer.cycles(),
        late_cycles: pacer.late(),
        trace_csv: trace_path.display().to_string(),
        force_svg: svg_path.display().to_string(),
    };
    // The trace is written even when recording failed: it is then the only evidence.
    let title = format!(
        "{}: {} detector over {} and {}: {}",
        report.profile, report.detector, report.sensor, report.feed, report.outcome
    );
    let written = write_atomic(&trace_path, &trace_csv(log, sin_pitch))
        .and_then(|()| write_atomic(&svg_path, run_svg(&title, log)?.as_bytes()));
    if let Some(e) = record_error {
        drop(writer);
        return Err(anyhow::Error::new(e)
            .context("recording the trial failed; the feed was stopped at once (operator stop)"));
    }
    if let Some(mut w) = writer {
        record_events(&mut w, log).map_err(store_error)?;
        w.finish(
            Some(trial_outcome(trial_end)),
            &serde_json::to_value(&report)?,
        )
        .map_err(store_error)?;
    }
    written?;
    if args.json {
        return print_json(&report);
    }
    report.print_text()
}
