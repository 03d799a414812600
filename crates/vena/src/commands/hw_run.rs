//! `vena run --sensor netft://… --feed las://…`: the same controller in real time over the real
//! protocols (against the devices or `vena rig-sim`).

use vena_control::{MonotonicClock, Observers, RunError, StopSignal, run_trial};
use vena_runtime::hw::{Hw, outcome};
use vena_runtime::{HwRun, Recorder, Wiring, WiringError};

use crate::cli::RunArgs;
use crate::error::bad;
use crate::output::{print_json, write_atomic};
use crate::plot::run_svg;

use super::closed_loop::{
    closed_loop_config, operator_stop_note, overrides, recorder_error, stop_on_ctrl_c, trace_csv,
};
use super::hw_report::HwRunReport;
use super::trials::store_error;

/// Parses --sensor, --feed and --netft-http, and reads or takes the sensor's calibration.
fn wiring(args: &RunArgs) -> anyhow::Result<Wiring> {
    let sensor_url = args.devices.sensor.as_deref().unwrap_or_default();
    let feed_url = args
        .devices
        .feed
        .as_deref()
        .ok_or_else(|| bad("--sensor needs --feed"))?;
    if args.control.response_s.is_some() {
        return Err(bad(
            "--response-s slows the simulated axis; with --sensor the response is the real \
             axis's own (leave it out)",
        ));
    }
    let w = Wiring::parse(sensor_url, feed_url, args.devices.netft_http.as_deref())
        .map_err(wiring_error)?;
    if w.assumed_calibration {
        eprintln!(
            "vena: no calibration given (--netft-http, or counts_per_force and \
             counts_per_torque in the --sensor URL): assuming rig-sim's, 1000000 counts \
             per N and per N·m"
        );
    }
    Ok(w)
}

/// A wiring error as the CLI reports it.
pub fn wiring_error(e: WiringError) -> anyhow::Error {
    if e.is_bad_input() {
        bad(e.to_string())
    } else {
        anyhow::Error::new(e)
    }
}

/// Runs `vena run` on the devices.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let w = wiring(args)?;
    let (sensor_url, feed_url) = (w.sensor_url.as_str(), w.feed_url.as_str());
    let base = closed_loop_config(&args.control)?.settings;
    let o = overrides(args.pitch, args.speed, args.control.rate)?;
    let (profile, setup) = super::load_setup(&args.profile, &o)?;
    let scenario = &setup.scenario;
    let run = HwRun::prepare(&profile.name, &setup, base, &w)
        .map_err(|e| bad(format!("the robot cannot make this insertion: {e}")))?;
    super::closed_loop::check_rate_for(
        &run.plan,
        &setup,
        &base,
        (args.speed, args.control.rate),
        &args.profile,
    )?;
    let rate = run.rate_hz;
    let config = run.config;
    // Ctrl-C (or SIGTERM) is the operator's stop: the supervisor stops the feed, the trial is
    // recorded, and the command ends once the axis is at rest.
    let stop = StopSignal::new();
    let interrupted = stop_on_ctrl_c(&stop)?;
    // A bad --out fails before the devices move (checked here, made once the devices open).
    crate::output::check_output_dir(&args.out, crate::cli::RUN_OUT)?;
    // The actuator first: its serial line is locked for this client, and a device another run
    // holds stops the command ("in use") before anything is recorded or any stream is started
    // (a stream start is a fresh subject on rig-sim). Opening it sends nothing. A feed device
    // that is not there is the user's URL (exit 2).
    let feed = w.open_feed().map_err(wiring_error)?;
    // Evidence is kept: the trial is recorded unless --no-record. A database that cannot be
    // opened stops the command before the sensor streams or the feed moves.
    let mut observers = Observers::new();
    let store = if args.record.no_record {
        None
    } else {
        Some(vena_store::Store::open(&args.record.db).map_err(store_error)?)
    };
    // The sensor next, before a trial is recorded: a device that cannot be opened leaves no
    // record behind.
    let sensor = w.connect_sensor().map_err(wiring_error)?;
    crate::output::output_dir(&args.out, crate::cli::RUN_OUT)?;
    let recorder = if let Some(store) = store {
        let meta = run.meta(&w);
        Some(Recorder::start(store, meta, &mut observers, stop.clone()).map_err(recorder_error)?)
    } else {
        None
    };
    let mut hw = Hw {
        rig: vena_hw::driver::DeviceRig { sensor, feed },
        truth_from: w.http,
        truth: None,
    };
    let mut clock = MonotonicClock::new();
    let run =
        run_trial(&mut hw, &mut clock, &config, &mut observers, &stop).map_err(|e| match e {
            RunError::NoRecords(s) => anyhow::anyhow!("no records from {sensor_url} within {s} s"),
            RunError::NoAxisStatus(s) => {
                anyhow::anyhow!("no status from {feed_url} within {s} s")
            }
            e if e.is_bad_input() => bad(e.to_string()),
            e => anyhow::Error::new(e),
        })?;
    // The stream's rate is set on the sensor; the controller's comes from the profile or --rate.
    if let Some(measured) = run.stream_rate_hz
        && !(0.5..=2.0).contains(&(measured / rate))
    {
        eprintln!(
            "vena: {sensor_url} streams at about {measured:.0} Hz but the controller is set for \
             {rate:.0} Hz: give --rate {measured:.0} (or set the sensor's rate)"
        );
    }
    let log = &run.log;
    let peak = log.peak();
    let counters = hw.rig.sensor.counters();
    let truth = hw.truth.as_ref();
    let trace_path = args.out.join("trace.csv");
    let svg_path = args.out.join("force.svg");
    let trial_end = outcome(log, run.phase, truth);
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
        medium_at_rest: truth.map(|t| t.medium.clone()),
        stop_reason: log.stop_reason.map(|r| r.name()),
        abort: log.abort.map(|r| r.name()),
        trial_id: recorder.as_ref().map(Recorder::id),
        stop_detail: log.stop_reason,
        feed_fault: hw.rig.feed.fault_code().names(),
        phase: run.phase.as_str(),
        contact_t_s: log.contact.map(|c| c.t),
        detection_t_s: log.detection.map(|e| e.t_s),
        stop_t_s: log.stop_commanded_t,
        rest_t_s: log.rest.map(|r| r.t),
        rest_axis_mm: log.rest.map(|r| r.position * 1e3),
        peak_force_n: peak.map(|p| p.force),
        peak_t_s: peak.map(|p| p.t),
        drop_pct: log.drop_pct(),
        samples: log.samples.len(),
        stream_rate_hz: run.stream_rate_hz,
        watchdog_s: config.controller.safety.watchdog,
        sensor_gap_at_stop_s: run.sensor_gap_at_stop,
        axis_no_reply_after_s: w.feed_config.no_reply_after,
        axis_gap_at_stop_s: run.axis_gap_at_stop,
        records_received: counters.received,
        records_lost: counters.lost.saturating_sub(counters.recovered),
        records_garbage: hw.rig.sensor.garbage(),
        records_duplicated: counters.duplicated,
        records_reordered: counters.reordered,
        cycles: run.cycles,
        late_cycles: run.late_cycles,
        trace_csv: trace_path.display().to_string(),
        force_svg: svg_path.display().to_string(),
    };
    // The trace is written even when recording failed: it is then the only evidence.
    let title = format!(
        "{}: {} detector over {} and {}: {}",
        report.profile, report.detector, report.sensor, report.feed, report.outcome
    );
    let sin_pitch = scenario.pose.pitch.sin();
    let written = write_atomic(&trace_path, &trace_csv(log, sin_pitch))
        .and_then(|()| write_atomic(&svg_path, run_svg(&title, log)?.as_bytes()));
    operator_stop_note(&interrupted);
    if let Some(recorder) = recorder {
        let id = recorder.id();
        recorder
            .finish(Some(trial_end), serde_json::to_value(&report)?)
            .map_err(|e| {
                recorder_error(e).context(
                    "recording the trial failed; the feed was stopped at once (operator stop)",
                )
            })?;
        if !args.json {
            outln!("recorded as trial {id} in {}", args.record.db.display())?;
        }
    }
    written?;
    if args.json {
        return print_json(&report);
    }
    report.print_text()
}
