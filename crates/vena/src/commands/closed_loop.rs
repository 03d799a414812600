//! `vena run`: one autonomous venipuncture on the simulated rig, and the controller flags shared
//! with `vena cohort`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;
use vena_api::run::{Naming, RunRequest};
use vena_control::RunError;
use vena_control::{StopSignal, TrialSettings};
use vena_rig::{ClosedLoopConfig, plan_for};
use vena_runtime::{OpenError, Recording, Session, SessionError, SimRun, Source, TrialReport};
use vena_sim::InsertionOverrides;
use vena_store::Store;
use vena_store::TrialMetrics;

use crate::cli::{ClosedLoopArgs, RunArgs};
use crate::error::bad;
use crate::output::{num, output_dir, print_json, write_atomic};
use vena_report::run_svg;

use super::trials::store_error;

/// The controller's and the insertion's flags (`pitch` and `speed` are the profile's
/// overrides), as one run request checked once against the rig of `--rig`
/// (`vena_api::run::RunRequest`, the console's too): the controller's configuration and the
/// profile's overrides.
pub fn closed_loop(
    args: &ClosedLoopArgs,
    pitch: Option<f64>,
    speed: Option<f64>,
) -> anyhow::Result<(ClosedLoopConfig, InsertionOverrides)> {
    let rig = load_rig(args.rig.as_deref())?;
    let request = RunRequest {
        pitch_deg: pitch,
        speed_mm_s: speed,
        rate_hz: args.rate,
        detector: Some(args.detector.clone()),
        max_force_n: Some(args.max_force_n),
        advance_mm: args.advance_mm,
        response_s: args.response_s,
        ..RunRequest::default()
    };
    let checked = request.check(&rig, Naming::Flags)?;
    let config = ClosedLoopConfig {
        settings: TrialSettings {
            confirmation: args.confirm.map(crate::cli::ConfirmArg::settings),
            ..checked.settings
        },
        response: checked.response,
        rig,
        predictive: args.predictive,
        ..ClosedLoopConfig::default()
    };
    Ok((config, checked.overrides))
}

/// The rig of `--rig FILE`, checked (bad input naming the file and the key), or the paper's
/// robot.
pub fn load_rig(path: Option<&std::path::Path>) -> anyhow::Result<vena_control::RigConfig> {
    match path {
        Some(p) => vena_control::RigConfig::load(p).map_err(|e| bad(format!("--rig: {e}"))),
        None => Ok(vena_control::RigConfig::paper_robot()),
    }
}

/// Refuses a sensor rate too low for the controller to stop on the entry of `plan` (the rule is
/// `vena_control::Plan::min_rate_hz`'s, in `docs/control.md`), and a feed too slow to reach the
/// entry within the trial's time (`Plan::check_speed`), naming the flag or the profile's key,
/// whichever set it.
pub fn check_rate_for(
    plan: &vena_control::Plan,
    setup: &vena_sim::Setup,
    settings: &TrialSettings,
    (speed_flag, rate_flag): (Option<f64>, Option<f64>),
    profile: &str,
) -> anyhow::Result<()> {
    plan.check_speed(
        setup.approach,
        setup.speed,
        settings.entry_window,
        settings.timeout,
    )
    .map_err(|e| {
        let what = if speed_flag.is_some() {
            "--speed".to_owned()
        } else {
            format!("profile '{profile}': insertion.speed_mm_s")
        };
        bad(format!("{what}: {e}"))
    })?;
    plan.check_rate(setup.speed, setup.sensor.rate_hz, settings.entry_window)
        .map_err(|e| {
            let what = if rate_flag.is_some() {
                "--rate".to_owned()
            } else {
                format!("profile '{profile}': sensor.rate_hz")
            };
            bad(format!("{what}: {e}"))
        })
}

/// Refuses a `--response-s` so slow that the supervisor would stop the needle before it
/// reaches the vein (`vena_control::Plan::check_response`).
pub fn check_response_for(
    plan: &vena_control::Plan,
    setup: &vena_sim::Setup,
    config: &ClosedLoopConfig,
) -> anyhow::Result<()> {
    let Some(r) = config.response else {
        return Ok(());
    };
    plan.check_response(
        &config.rig.axis(),
        r,
        setup.speed,
        config.settings.depth_margin,
        setup.sensor.rate_hz,
    )
    .map_err(|e| bad(format!("--response-s: {e}")))
}

/// The nominal subject's plan of a profile on `rig` (the one a cohort's rate is checked on).
pub fn nominal_plan(
    setup: &vena_sim::Setup,
    rig: &vena_control::RigConfig,
) -> anyhow::Result<vena_control::Plan> {
    let s = &setup.scenario;
    plan_for(
        &rig.limits(),
        s,
        s.vessel.centre_depth,
        s.vessel.outer_radius,
        setup.approach,
    )
    .map_err(|e| bad(format!("the robot cannot make this insertion: {e}")))
}

#[derive(Serialize)]
struct RunReport<'a> {
    profile: &'a str,
    seed: u64,
    detector: &'static str,
    rate_hz: f64,
    /// The trial's id in the database (null with --no-record).
    trial_id: Option<i64>,
    /// The summary, as the record keeps it.
    #[serde(flatten)]
    metrics: TrialMetrics,
    trace_csv: String,
    force_svg: String,
}

/// Runs `vena run`.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let (config, o) = closed_loop(&args.control, args.insertion.pitch, args.insertion.speed)?;
    let config = ClosedLoopConfig {
        realtime: args.realtime,
        // The stages simulated: positioned before the tare, watched, parked (their move takes
        // none of the trial's time: the insertion is the same without them).
        stages: Some(vena_rig::SimStagesConfig::default()),
        ..config
    };
    let (profile, setup) = super::load_setup(&args.insertion.profile, &o)?;
    let mut sim = SimRun::prepare(&profile, &setup, args.seed, config)
        .map_err(|e| bad(format!("the robot cannot make this insertion: {e}")))?;
    // Issue 15: a vein image sets the stages' site and yaw (the profile's plan above checks
    // the depth and pitch first).
    if let Some(image) = &args.target_image {
        let mm = super::target::mm_per_px(args.mm_per_px)?;
        sim.aim_at_image(image, mm)
            .map_err(super::target::image_error)?;
    }
    check_rate_for(
        &sim.trial.plan,
        &setup,
        &sim.config.settings,
        (args.insertion.speed, args.control.rate),
        &args.insertion.profile,
    )?;
    check_response_for(&sim.trial.plan, &setup, &sim.config)?;
    let (trial, config) = (&sim.trial, &sim.config);
    let scenario = &trial.scenario;
    output_dir(&args.out, crate::cli::RUN_OUT)?;
    // Ctrl-C (or SIGTERM) is the operator's stop, as on the devices: the supervisor stops the
    // feed, and the trial is recorded.
    let stop = StopSignal::new();
    let interrupted = stop_on_ctrl_c(&stop)?;
    let recording = recording(&args.record, None)?;
    let session = Session::new(Source::Sim(Box::new(sim.clone())), recording, stop);
    let mut result = session.run().map_err(|e| session_error(e, None))?;
    let trace_path = args.out.join("trace.csv");
    let svg_path = args.out.join("force.svg");
    let title = format!(
        "{}: closed loop, {} detector, {} Hz, pitch {} deg, {} mm/s: {}",
        profile.name,
        config.settings.detector.name(),
        num(setup.sensor.rate_hz),
        num(scenario.pose.pitch.to_degrees()),
        num(setup.speed * 1e3),
        result.outcome.as_str()
    );
    let log = result.log();
    write_atomic(&trace_path, &trace_csv(log, scenario.pose.pitch.sin()))?;
    write_atomic(&svg_path, run_svg(&title, log)?.as_bytes())?;
    operator_stop_note(&interrupted);
    let trial_id = recorded(&mut result, &args.record, args.json, false)?;
    let report = RunReport {
        profile: &profile.name,
        seed: args.seed,
        detector: config.settings.detector.name(),
        rate_hz: setup.sensor.rate_hz,
        trial_id,
        metrics: result.metrics,
        trace_csv: trace_path.display().to_string(),
        force_svg: svg_path.display().to_string(),
    };
    let m = &report.metrics;
    if args.json {
        // The site planned from a vein image, as the record's configuration has it.
        let mut doc = serde_json::to_value(&report)?;
        if let (Some(site), Some(m)) = (&sim.image_site, doc.as_object_mut()) {
            m.insert("target_image".into(), vena_store::echoed(site)?);
        }
        return print_json(&doc);
    }
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.1} ms", num(v * 1e3)));
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.2} mm", num(v)));
    outln!("{title}")?;
    if let Some(site) = &sim.image_site {
        outln!("{}", site_text(site))?;
    }
    if let Some(p) = &m.positioning {
        outln!("{}", positioning_text(p))?;
    }
    outln!(
        "outcome: {}{} (stop: {}{})",
        m.outcome.map_or("-", |o| o.as_str()),
        if m.success_from_planned_advance() {
            ", from the planned advance, not from a detection"
        } else {
            ""
        },
        m.stop_reason.as_deref().unwrap_or("-"),
        abort_note(m.abort.as_deref(), m.outcome)
    )?;
    if m.success_from_planned_advance() && args.control.detector == "default" {
        outln!("{}", default_detector_note(config.settings.detector.name()))?;
    }
    if let Some(line) = confirmation_line(m) {
        outln!("{line}")?;
    }
    if let (Some(p), Some(t)) = (m.peak_force_n, m.peak_t_s) {
        outln!(
            "peak {:.3} N at {:.3} s; drop {}",
            num(p),
            num(t),
            m.drop_pct.map_or("-".into(), |d| format!("{:.1}%", num(d)))
        )?;
    }
    let detection = match (m.detection_t_s, m.detection_delay_s) {
        (None, _) => "no detection".to_string(),
        (Some(_), Some(d)) if d < 0.0 => format!(
            "detection {} before the wall's rupture (early: an earlier layer's)",
            ms(Some(-d))
        ),
        (Some(_), d) => format!("detection {} after the wall's rupture", ms(d)),
    };
    outln!(
        "{detection}; at rest {} after the {}; {} past the intended rest ({} past the rupture)",
        ms(m.response_s),
        if m.detection_t_s.is_some() {
            "detection"
        } else {
            "stop"
        },
        mm(m.overshoot_mm),
        mm(m.past_rupture_mm)
    )?;
    outln!(
        "wrote {} and {}",
        crate::paths::display(&trace_path),
        crate::paths::display(&svg_path)
    )?;
    Ok(())
}

/// The confirmation channel's verdicts in one line, for a trial with one: at rest, at the
/// detection, and the force events it rejected.
pub fn confirmation_line(m: &vena_store::TrialMetrics) -> Option<String> {
    let rejections = m.rejections?;
    let verdict = |v: Option<vena_store::Verdict>| v.map_or("no reading", |v| v.as_str());
    Some(format!(
        "confirmation: {} at rest ({} at the detection); {} force event{} rejected",
        verdict(m.verdict_at_rest),
        verdict(m.verdict_at_detection),
        rejections,
        if rejections == 1 { "" } else { "s" }
    ))
}

/// The controller's samples as CSV: time, depth and feed from contact, axial force, axis, phase.
pub fn trace_csv(log: &vena_control::ControllerLog, sin_pitch: f64) -> Vec<u8> {
    let contact = log.contact.map_or(0.0, |c| c.position);
    let mut out = String::from("t_s,depth_mm,fz_n,feed_mm,axis_mm,phase\n");
    for s in &log.samples {
        let feed = s.position - contact;
        out.push_str(&format!(
            "{:.6},{:.4},{:.4},{:.4},{:.4},{}\n",
            num(s.t),
            num(feed * sin_pitch * 1e3),
            num(s.axial),
            num(feed * 1e3),
            num(s.position * 1e3),
            s.phase.as_str()
        ));
    }
    out.into_bytes()
}

/// The positioning stages' part of a trial, in one line: the pose planned and reached, its
/// time and error, the park, the stage error.
pub fn positioning_text(p: &vena_store::PositioningRecord) -> String {
    let pose = |q: &vena_store::StagePoseRecord| {
        format!(
            "x {:.3} y {:.3} z {:.3} mm, yaw {:.2} pitch {:.2} deg",
            num(q.x_mm),
            num(q.y_mm),
            num(q.z_mm),
            num(q.yaw_deg),
            num(q.pitch_deg)
        )
    };
    let mut text = match (&p.reached, p.positioning_s) {
        (Some(r), Some(s)) => format!("stages: at {} in {:.2} s", pose(r), num(s)),
        _ => format!("stages: did not reach {}", pose(&p.target)),
    };
    if let Some(e) = &p.error {
        let worst = [e.x_mm.abs(), e.y_mm.abs(), e.z_mm.abs()]
            .into_iter()
            .fold(0.0, f64::max);
        let worst_deg = e.yaw_deg.abs().max(e.pitch_deg.abs());
        text += &format!(
            " (within {:.4} mm and {:.3} deg of the plan)",
            num(worst),
            num(worst_deg)
        );
    }
    if let Some(park) = &p.parked {
        text += &format!("; parked at {}", pose(park));
    }
    if let Some(e) = &p.stage_error {
        text += &format!("; {e}");
    }
    text
}

/// The site a vein image gave (`target_image` of the trial's configuration), in one line: its
/// rank, where it is in the image, the stages' position and yaw.
pub fn site_text(site: &vena_store::ImageSite) -> String {
    let n = |x: f64, digits: usize| format!("{:.digits$}", num(x));
    let s = &site.site;
    format!(
        "site: #{} of {} at ({}, {}) mm in the image ({}, {} px), vein at {} deg; stage at ({:.1}, {:.1}) mm, yaw {:.1} deg",
        site.site_rank,
        crate::paths::display(std::path::Path::new(&site.image)),
        n(s.x_mm, 1),
        n(s.y_mm, 1),
        n(s.x_px, 0),
        n(s.y_px, 0),
        n(s.direction_deg, 1),
        num(site.stage_x_mm),
        num(site.stage_y_mm),
        num(site.stage_yaw_deg),
    )
}

/// Said when a success with the default detector came from the planned advance: the default
/// is vena's, met on rabbit-ear, and is not called this profile's detector (issue 26 item 13).
pub fn default_detector_note(name: &str) -> String {
    format!(
        "note: the detector is vena's default, {name}, whose targets are met on rabbit-ear \
         (docs/detection.md); on this profile it did not stop on the wall's rupture, so it is \
         not this profile's detector: a success here is the planned advance's (give --detector \
         to choose one)"
    )
}

/// `, abort: REASON` whenever the supervisor tripped (also after the entry's stop), and which
/// of the two decides: an abort decides the outcome (`fault`, `overforce`) only before the
/// needle is at rest ([`vena_control::abort_outcome`]); otherwise where the needle rests does.
pub fn abort_note(abort: Option<&str>, outcome: Option<vena_store::TrialOutcome>) -> String {
    use vena_store::TrialOutcome::{Fault, Overforce};
    match abort {
        None => String::new(),
        Some(a) if matches!(outcome, Some(Fault | Overforce)) => {
            format!(", abort: {a}, which decides the outcome")
        }
        Some(a) => {
            format!(", abort: {a}, which does not decide the outcome: where the needle rests does")
        }
    }
}

/// Makes Ctrl-C (and SIGTERM) the operator's stop: it raises `stop`, which the supervisor turns
/// into an operator stop at the next cycle. The flag tells whether it was pressed.
pub fn stop_on_ctrl_c(stop: &StopSignal) -> anyhow::Result<Arc<AtomicBool>> {
    let pressed = Arc::new(AtomicBool::new(false));
    let (stop, flag) = (stop.clone(), Arc::clone(&pressed));
    ctrlc::set_handler(move || {
        flag.store(true, Ordering::Relaxed);
        stop.request();
    })?;
    Ok(pressed)
}

/// Says on stderr that the operator stopped the trial, if Ctrl-C or SIGTERM came.
pub fn operator_stop_note(pressed: &AtomicBool) {
    if pressed.load(Ordering::Relaxed) {
        eprintln!(
            "vena: operator stop (Ctrl-C or SIGTERM): the supervisor stopped the feed; the \
             trial is recorded unless --no-record"
        );
    }
}

/// The recording of `--db` (opened here: a bad `--db` fails before anything moves), or none
/// with `--no-record`; labelled `label` (none: the source's).
pub fn recording(
    record: &crate::cli::RecordArgs,
    label: Option<String>,
) -> anyhow::Result<Recording> {
    if record.no_record {
        return Ok(Recording::None);
    }
    let store = Store::open(&record.db).map_err(store_error)?;
    Ok(Recording::Store { store, label })
}

/// The trial's id once its record is finished, saying where it is recorded (unless `json`);
/// a record that failed is the command's error (the feed was stopped when it failed;
/// `devices`: on the devices, where nothing says the needle is at rest).
pub fn recorded(
    report: &mut TrialReport,
    record: &crate::cli::RecordArgs,
    json: bool,
    devices: bool,
) -> anyhow::Result<Option<i64>> {
    if let Some(e) = report.record_error.take() {
        let e = recorder_error(e);
        return Err(e.context(if devices {
            "recording the trial failed; the feed was stopped at once (operator stop)"
        } else {
            "recording the trial failed; the feed was stopped at once (operator stop) and the \
             needle is at rest"
        }));
    }
    if let Some(id) = report.trial_id
        && !json
    {
        outln!(
            "recorded as trial {id} in {}",
            crate::paths::display(&record.db)
        )?;
    }
    Ok(report.trial_id)
}

/// A session's error, as the CLI reports it: the devices' (named by their flags, `names`:
/// the sensor's and the feed's), the recorder's, or the runner's.
pub fn session_error(e: SessionError, names: Option<(&str, &str)>) -> anyhow::Error {
    match e {
        SessionError::Open(OpenError::Wiring(w)) => super::hw_run::wiring_error(w),
        SessionError::Open(OpenError::Recorder(r)) => recorder_error(r),
        SessionError::Run { error, .. } => match (error, names) {
            (RunError::NoRecords(s), Some((sensor, _))) => {
                anyhow::anyhow!("no records from {sensor} within {s} s")
            }
            (RunError::NoAxisStatus(s), Some((_, feed))) => {
                anyhow::anyhow!("no status from {feed} within {s} s")
            }
            (e, None) => bad(e.to_string()),
            (e, Some(_)) if e.is_bad_input() => bad(e.to_string()),
            (e, Some(_)) => anyhow::Error::new(e),
        },
    }
}

/// A recorder's error, as the CLI reports it.
pub fn recorder_error(e: vena_runtime::RecorderError) -> anyhow::Error {
    match e {
        vena_runtime::RecorderError::Store(s) => store_error(s),
        other => anyhow::Error::new(other),
    }
}

#[cfg(test)]
mod tests {
    use super::abort_note;
    use vena_store::TrialOutcome;

    /// Issue 26 item 17: "success" beside "abort: axis_fault" says which one decides.
    #[test]
    fn an_abort_note_says_whether_it_decides_the_outcome() {
        assert_eq!(abort_note(None, Some(TrialOutcome::Success)), "");
        assert_eq!(
            abort_note(Some("axis_fault"), Some(TrialOutcome::Success)),
            ", abort: axis_fault, which does not decide the outcome: where the needle rests does"
        );
        assert_eq!(
            abort_note(Some("axis_fault"), Some(TrialOutcome::Fault)),
            ", abort: axis_fault, which decides the outcome"
        );
    }
}
