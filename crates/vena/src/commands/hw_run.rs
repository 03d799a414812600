//! `vena run --sensor netft://… --feed las://…`: the same controller in real time over the real
//! protocols (against the devices or `vena rig-sim`), in steps that `vena ros2` shares.

use vena_control::{StopSignal, TrialSettings};
use vena_runtime::{HwRun, Ran, Session, Source, TrialReport, Wiring, WiringError};

use crate::cli::RunArgs;
use crate::error::bad;
use crate::output::{print_json, write_atomic};
use vena_report::run_svg;

use super::closed_loop::{
    closed_loop, operator_stop_note, recorded, recording, session_error, stop_on_ctrl_c, trace_csv,
};
use super::hw_report::HwRunReport;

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
    let mut w = Wiring::parse(sensor_url, feed_url, args.devices.netft_http.as_deref())
        .map_err(wiring_error)?;
    if let Some(addr) = args.impedance.as_deref() {
        w = w.with_impedance(addr).map_err(wiring_error)?;
    }
    if let Some(stages) = &args.devices.stages {
        w = w.with_stages(stages, args.devices.stages_config());
    } else if args.target_image.is_some() {
        return Err(bad(
            "--target-image on the devices plans a pose for the stages: give --stages DEVICE \
             (their Grbl controller), or the pose would not be executed",
        ));
    }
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
    /// How the devices' confirmation channel is named (`--impedance`), if they have one.
    pub(super) confirmation: Option<&'a str>,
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
    if t.control.confirm.is_some() && t.confirmation.is_none() {
        return Err(bad(
            "--confirm on the devices needs their confirmation channel: --impedance HOST:PORT \
             (the tip's LCR meter; `vena rig-sim --impedance` serves one on 127.0.0.1:5025)",
        ));
    }
    let (config, o) = closed_loop(t.control, t.insertion.pitch, t.insertion.speed)?;
    let (profile, setup) = super::load_setup(&t.insertion.profile, &o)?;
    let base = TrialSettings {
        confirmation: t
            .confirmation
            .map(|_| device_confirmation(t.control.confirm, &setup)),
        ..config.settings
    };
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

/// The devices' confirmation channel as `--confirm` sets it (verdict when not given): the
/// blood decision on the cell constant of the profile's needle, `1 / (4 a)`, as the simulated
/// meter's (`vena_sim::impedance`).
fn device_confirmation(
    confirm: Option<crate::cli::ConfirmArg>,
    setup: &vena_sim::Setup,
) -> vena_control::ConfirmSettings {
    let settings = confirm
        .unwrap_or(crate::cli::ConfirmArg::Verdict)
        .settings();
    let k = vena_sim::impedance::ImpedanceModel::default().cell_constant(&setup.scenario);
    match vena_detect::confirmation::BloodConfirmation::new(k, settings.decision.threshold_s_m()) {
        Ok(decision) => vena_control::ConfirmSettings {
            decision,
            ..settings
        },
        Err(_) => settings,
    }
}

/// Runs the trial of `source` through the session (the devices opened there, the actuator
/// first), recorded unless --no-record, with the front-end's `observe`rs subscribed before it
/// opens; its notes (real-time priority, the stream's rate) on stderr. A device that never
/// answered is named by its flag.
pub(super) fn run_session(
    t: &DeviceTrial,
    source: Source<'_>,
    stop: &StopSignal,
    observe: impl FnOnce(&mut vena_control::Observers),
) -> anyhow::Result<TrialReport> {
    // Evidence is kept: the trial is recorded unless --no-record. A database that cannot be
    // opened stops the command before the sensor streams or the feed moves.
    let recording = recording(t.record, None)?;
    let mut session = Session::new(source, recording, stop.clone());
    observe(session.observers());
    let open = session
        .open()
        .map_err(|e| session_error(e.into(), Some((t.sensor, t.feed))))?;
    // The output folder is made once the devices have opened: a device that cannot be opened
    // leaves nothing behind (the folder was checked before).
    crate::output::output_dir(t.out, crate::cli::RUN_OUT)?;
    let report = open
        .run()
        .map_err(|e| session_error(e, Some((t.sensor, t.feed))))?;
    for line in &report.notes {
        eprintln!("{line}");
    }
    Ok(report)
}

/// Writes the trace and the figure, checks the record, prints the summary.
pub(super) fn finish(
    t: &DeviceTrial,
    p: &Prepared,
    mut result: TrialReport,
    interrupted: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    let trace_path = t.out.join("trace.csv");
    let svg_path = t.out.join("force.svg");
    let Ran::Devices { realtime, .. } = &result.ran else {
        return Err(anyhow::anyhow!("a device trial ran on the simulated rig"));
    };
    let realtime = realtime.clone();
    let log = result.log();
    // The trace is written even when recording failed: it is then the only evidence.
    let title = format!(
        "{}: {} detector over {} and {}: {}",
        p.profile.name,
        p.run.settings.detector.name(),
        t.sensor,
        t.feed,
        result.outcome.as_str()
    );
    let sin_pitch = p.setup.scenario.pose.pitch.sin();
    let written = write_atomic(&trace_path, &trace_csv(log, sin_pitch))
        .and_then(|()| write_atomic(&svg_path, run_svg(&title, log)?.as_bytes()));
    let stop_detail = log.stop_reason;
    operator_stop_note(interrupted);
    let trial_id = recorded(&mut result, t.record, t.json, true)?;
    written?;
    let report = HwRunReport {
        profile: &p.profile.name,
        sensor: t.sensor,
        feed: t.feed,
        detector: p.run.settings.detector.name(),
        rate_hz: p.run.rate_hz,
        trial_id,
        metrics: result.metrics,
        stop_detail,
        realtime: &realtime,
        trace_csv: trace_path.display().to_string(),
        force_svg: svg_path.display().to_string(),
        target_image: p.run.image_site.as_ref(),
    };
    if t.json {
        print_json(&report)?;
    } else {
        report.print_text()?;
    }
    // A final stop that failed is the trial's error (exit 1), after its report and record.
    match &result.final_stop_error {
        Some(e) => Err(anyhow::anyhow!(
            "the runner's final stop to the feed failed ({e}): the feed may not have stopped"
        )),
        None => Ok(()),
    }
}

/// Runs `vena run` on the devices.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    if args.control.predictive {
        return Err(crate::error::bad(
            "--predictive runs on the simulated rig only (its redirections pivot the simulated stages): drop --predictive or --sensor",
        ));
    }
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
        confirmation: args.impedance.as_deref(),
    };
    let mut p = prepare(&t, |rig| {
        vena_runtime::devices::las_margins(rig, &w.feed_config)
    })?;
    // A vein image sets the stages' site and yaw (the profile's plan has checked the depth
    // and pitch first), before anything opens.
    if let Some(image) = &args.target_image {
        let mm = super::target::mm_per_px(args.mm_per_px)?;
        p.run
            .aim_at_image(image, mm)
            .map_err(super::target::image_error)?;
    }
    // Ctrl-C (or SIGTERM) is the operator's stop: the supervisor stops the feed, the trial is
    // recorded, and the command ends once the axis is at rest.
    let stop = StopSignal::new();
    let interrupted = stop_on_ctrl_c(&stop)?;
    // The session opens the actuator first: its serial line is locked for this client, and a
    // device another run holds stops the command ("in use") before anything is recorded or
    // any stream is started (a stream start is a fresh subject on rig-sim). A feed device that
    // is not there is the user's URL (exit 2). The sensor next, before the trial is recorded:
    // a device that cannot be opened leaves no record behind.
    let source = Source::Wire {
        run: p.run.clone(),
        wiring: w.clone(),
        rt_priority: t.rt_priority,
    };
    let report = run_session(&t, source, &stop, |_| {})?;
    finish(&t, &p, report, &interrupted)
}
