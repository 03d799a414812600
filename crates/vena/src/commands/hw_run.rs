//! `vena run --sensor netft://… --feed las://…`: the same controller in real time over the real
//! protocols (against the devices or `vena rig-sim`), in steps that `vena ros2` shares.

use vena_control::{Devices, MonotonicClock, Observers, RunError, StopSignal, run_trial};
use vena_runtime::hw::{Hw, Truth, outcome};
use vena_runtime::{HwRun, Recorder, WireCounts, Wiring, WiringError, link_metrics, summary};

use crate::cli::RunArgs;
use crate::error::bad;
use crate::output::{print_json, write_atomic};
use vena_report::run_svg;

use super::closed_loop::{
    closed_loop, operator_stop_note, recorder_error, stop_on_ctrl_c, trace_csv,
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

/// The flags every device trial takes, whatever the link (`vena run --sensor`, `vena ros2`).
pub(super) struct DeviceTrial<'a> {
    pub(super) insertion: &'a crate::cli::InsertionArgs,
    pub(super) control: &'a crate::cli::ClosedLoopArgs,
    pub(super) out: &'a std::path::Path,
    pub(super) record: &'a crate::cli::RecordArgs,
    pub(super) json: bool,
    /// How the sensor and the feed are named in the report and the record.
    pub(super) sensor: &'a str,
    pub(super) feed: &'a str,
    /// The SCHED_FIFO priority the loop's thread asks for (`None`: --no-rt).
    pub(super) rt_priority: Option<u8>,
}

/// The trial's settings, resolved and checked before a device opens.
pub(super) struct Prepared {
    profile: vena_sim::Profile,
    setup: vena_sim::Setup,
    pub(super) run: HwRun,
}

/// Resolves the profile and the flags into the runner's configuration, with the `margins` of
/// the rig's link.
pub(super) fn prepare(
    t: &DeviceTrial,
    margins: impl Fn(&vena_control::RigConfig) -> vena_control::Margins,
) -> anyhow::Result<Prepared> {
    if t.control.confirm.is_some() {
        return Err(bad(
            "--confirm: the simulated rig's impedance meter only; the devices' confirmation \
             sensor (vena_hw::driver::LcrMeter) is not wired into `vena run --sensor` yet",
        ));
    }
    let (config, o) = closed_loop(t.control, t.insertion.pitch, t.insertion.speed)?;
    let base = config.settings;
    let (profile, setup) = super::load_setup(&t.insertion.profile, &o)?;
    let margins = margins(&config.rig);
    let run = HwRun::prepare(&profile.name, &setup, base, &config.rig, &margins)
        .map_err(|e| bad(format!("the robot cannot make this insertion: {e}")))?;
    super::closed_loop::check_rate_for(
        &run.plan,
        &setup,
        &base,
        (t.insertion.speed, t.control.rate),
        &t.insertion.profile,
    )?;
    // A bad --out fails before the devices move (checked here, made once the devices open).
    crate::output::check_output_dir(t.out, crate::cli::RUN_OUT)?;
    Ok(Prepared {
        profile,
        setup,
        run,
    })
}

/// The store, unless --no-record: opened before the devices stream or move.
pub(super) fn open_store(t: &DeviceTrial) -> anyhow::Result<Option<vena_store::Store>> {
    if t.record.no_record {
        return Ok(None);
    }
    Ok(Some(
        vena_store::Store::open(&t.record.db).map_err(store_error)?,
    ))
}

/// Makes the output directory and starts the trial's recorder (the devices are open).
pub(super) fn start_recording(
    t: &DeviceTrial,
    p: &Prepared,
    store: Option<vena_store::Store>,
    observers: &mut Observers,
    stop: &StopSignal,
) -> anyhow::Result<Option<Recorder>> {
    crate::output::output_dir(t.out, crate::cli::RUN_OUT)?;
    let Some(store) = store else { return Ok(None) };
    let meta = p.run.meta(t.sensor, t.feed);
    Ok(Some(
        Recorder::start(store, meta, observers, stop.clone()).map_err(recorder_error)?,
    ))
}

/// A trial that ran: the runner's result, and what its thread got of real-time priority.
pub(super) struct LoopRun {
    pub(super) run: vena_control::RunResult,
    pub(super) realtime: vena_rt::Realtime,
}

/// Runs the trial on `devices` in real time on `clock`, this thread under real-time priority
/// for the trial where the host allows it (and what it got); a device that never answered is
/// named by its flag.
pub(super) fn run_on(
    t: &DeviceTrial,
    p: &Prepared,
    devices: &mut dyn Devices,
    clock: &mut dyn vena_hal::Clock,
    observers: &mut Observers,
    stop: &StopSignal,
) -> anyhow::Result<LoopRun> {
    let (sensor, feed) = (t.sensor, t.feed);
    let rt = vena_rt::make_realtime(t.rt_priority);
    if let Some(line) = rt.note("the control loop") {
        eprintln!("{line}");
    }
    let run = run_trial(devices, clock, &p.run.config, observers, stop);
    // The threads started after the trial do not inherit its priority.
    if rt.fifo
        && let Err(e) = vena_rt::leave_realtime()
    {
        eprintln!("vena: the control loop's thread stays at real-time priority: {e}");
    }
    let run = run.map_err(|e| match e {
        RunError::NoRecords(s) => anyhow::anyhow!("no records from {sensor} within {s} s"),
        RunError::NoAxisStatus(s) => anyhow::anyhow!("no status from {feed} within {s} s"),
        e if e.is_bad_input() => bad(e.to_string()),
        e => anyhow::Error::new(e),
    })?;
    // The stream's rate is set on the sensor; the controller's comes from the profile or --rate.
    if let Some(measured) = run.stream_rate_hz
        && !(0.5..=2.0).contains(&(measured / p.run.rate_hz))
    {
        eprintln!(
            "vena: {sensor} streams at about {measured:.0} Hz but the controller is set for \
             {:.0} Hz: give --rate {measured:.0} (or set the sensor's rate)",
            p.run.rate_hz
        );
    }
    Ok(LoopRun { run, realtime: rt })
}

/// Writes the trace and the figure, finishes the record, prints the summary.
pub(super) fn finish(
    t: &DeviceTrial,
    p: &Prepared,
    run: &LoopRun,
    link: WireCounts,
    truth: Option<&Truth>,
    recorder: Option<Recorder>,
    interrupted: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    let (run, realtime) = (&run.run, &run.realtime);
    let log = &run.log;
    let trace_path = t.out.join("trace.csv");
    let svg_path = t.out.join("force.svg");
    let trial_end = outcome(log, run.phase, truth);
    let link = link_metrics(run, link, p.run.config.controller.safety.watchdog);
    let report = HwRunReport {
        profile: &p.profile.name,
        sensor: t.sensor,
        feed: t.feed,
        detector: p.run.settings.detector.name(),
        rate_hz: p.run.rate_hz,
        trial_id: recorder.as_ref().map(Recorder::id),
        metrics: summary::of_devices(run, trial_end, truth, link),
        stop_detail: log.stop_reason,
        realtime,
        trace_csv: trace_path.display().to_string(),
        force_svg: svg_path.display().to_string(),
    };
    // The trace is written even when recording failed: it is then the only evidence.
    let title = format!(
        "{}: {} detector over {} and {}: {}",
        report.profile,
        report.detector,
        report.sensor,
        report.feed,
        trial_end.as_str()
    );
    let sin_pitch = p.setup.scenario.pose.pitch.sin();
    let written = write_atomic(&trace_path, &trace_csv(log, sin_pitch))
        .and_then(|()| write_atomic(&svg_path, run_svg(&title, log)?.as_bytes()));
    operator_stop_note(interrupted);
    if let Some(recorder) = recorder {
        let id = recorder.id();
        recorder
            .finish(Some(trial_end), report.metrics.clone())
            .map_err(|e| {
                recorder_error(e).context(
                    "recording the trial failed; the feed was stopped at once (operator stop)",
                )
            })?;
        if !t.json {
            outln!(
                "recorded as trial {id} in {}",
                crate::paths::display(&t.record.db)
            )?;
        }
    }
    written?;
    if t.json {
        print_json(&report)?;
    } else {
        report.print_text()?;
    }
    // A final stop that failed is the trial's error (exit 1), after its report and record.
    match report.link().and_then(|l| l.final_stop_error.as_ref()) {
        Some(e) => Err(anyhow::anyhow!(
            "the runner's final stop to the feed failed ({e}): the feed may not have stopped"
        )),
        None => Ok(()),
    }
}

/// Runs `vena run` on the devices.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let w = wiring(args)?;
    let t = DeviceTrial {
        insertion: &args.insertion,
        control: &args.control,
        out: &args.out,
        record: &args.record,
        json: args.json,
        sensor: &w.sensor_url,
        feed: &w.feed_url,
        rt_priority: args.rt.priority()?,
    };
    let p = prepare(&t, |rig| {
        vena_runtime::devices::las_margins(rig, &w.feed_config)
    })?;
    // Ctrl-C (or SIGTERM) is the operator's stop: the supervisor stops the feed, the trial is
    // recorded, and the command ends once the axis is at rest.
    let stop = StopSignal::new();
    let interrupted = stop_on_ctrl_c(&stop)?;
    // The actuator first: its serial line is locked for this client, and a device another run
    // holds stops the command ("in use") before anything is recorded or any stream is started
    // (a stream start is a fresh subject on rig-sim). Opening it sends nothing. A feed device
    // that is not there is the user's URL (exit 2).
    let feed = w.open_feed().map_err(wiring_error)?;
    // Evidence is kept: the trial is recorded unless --no-record. A database that cannot be
    // opened stops the command before the sensor streams or the feed moves.
    let mut observers = Observers::new();
    let store = open_store(&t)?;
    // The sensor next, before a trial is recorded: a device that cannot be opened leaves no
    // record behind.
    let sensor = w.connect_sensor().map_err(wiring_error)?;
    let recorder = start_recording(&t, &p, store, &mut observers, &stop)?;
    let mut hw = Hw {
        rig: vena_hw::driver::DeviceRig { sensor, feed },
        truth_from: w.http,
    };
    let run = run_on(
        &t,
        &p,
        &mut hw,
        &mut MonotonicClock::new(),
        &mut observers,
        &stop,
    )?;
    let link = WireCounts::of_rig(&hw.rig, w.feed_config.no_reply_after);
    // The simulator's ground truth, asked for now that the trial is over.
    let truth = hw.truth_after_trial();
    finish(&t, &p, &run, link, truth.as_ref(), recorder, &interrupted)
}
