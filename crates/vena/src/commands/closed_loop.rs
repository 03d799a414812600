//! `vena run`: one autonomous venipuncture on the simulated rig, and the controller flags shared
//! with `vena cohort`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use vena_control::{Observers, StopSignal, TrialSettings};
use vena_detect::DetectorKind;
use vena_rig::{ClosedLoopConfig, SimTrial, plan_for, run_trial_observed};
use vena_runtime::Recorder;
use vena_sim::InsertionOverrides;
use vena_store::{Store, TrialKind, TrialMeta};

use crate::cli::{ClosedLoopArgs, RunArgs};
use crate::error::bad;
use crate::output::{echo, exact, num, output_dir, print_json, write_atomic};
use crate::plot::run_svg;
use crate::range;

use super::trials::store_error;

/// The controller flags, validated.
pub fn closed_loop_config(args: &ClosedLoopArgs) -> anyhow::Result<ClosedLoopConfig> {
    let detector =
        DetectorKind::from_name(&args.detector).map_err(|e| bad(format!("--detector: {e}")))?;
    if let Some(r) = args.response_s
        && !(r.is_finite() && (0.0..=2.0).contains(&r))
    {
        return Err(bad(format!(
            "--response-s {} is out of range: must be 0..2 s",
            exact(r)
        )));
    }
    if let Some(a) = args.advance_mm
        && !(a.is_finite() && (0.0..=5.0).contains(&a))
    {
        return Err(bad(format!(
            "--advance-mm {} is out of range: must be 0..5 mm",
            exact(a)
        )));
    }
    if !(args.max_force_n.is_finite() && (0.1..=20.0).contains(&args.max_force_n)) {
        return Err(bad(format!(
            "--max-force-n {} is out of range: must be 0.1..20 N",
            exact(args.max_force_n)
        )));
    }
    Ok(ClosedLoopConfig {
        settings: TrialSettings {
            detector,
            entry_advance: args
                .advance_mm
                .map_or(TrialSettings::default().entry_advance, |a| {
                    (a * 1e-3, a * 1e-3)
                }),
            max_force: args.max_force_n,
            ..TrialSettings::default()
        },
        response: args.response_s,
        ..ClosedLoopConfig::default()
    })
}

/// The insertion overrides of the closed-loop commands, checked: the robot's pitch range, the
/// feed axis's speed, the sensor's rate.
pub fn overrides(
    pitch: Option<f64>,
    speed: Option<f64>,
    rate: Option<f64>,
) -> anyhow::Result<InsertionOverrides> {
    range::check("pitch", pitch, &range::ROBOT_PITCH_DEG)?;
    range::check("speed", speed, &vena_sim::limits::SPEED_MM_S)?;
    super::check_rate(rate)?;
    Ok(InsertionOverrides {
        pitch_deg: pitch,
        speed_mm_s: speed,
        rate_hz: rate,
        ..InsertionOverrides::default()
    })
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

/// The nominal subject's plan of a profile (the one a cohort's rate is checked on).
pub fn nominal_plan(setup: &vena_sim::Setup) -> anyhow::Result<vena_control::Plan> {
    let s = &setup.scenario;
    plan_for(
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
    outcome: &'static str,
    stop_reason: Option<&'static str>,
    /// Why the supervisor tripped, if it did (also after the entry's stop: see the outcome rule
    /// in docs/control.md).
    abort: Option<&'static str>,
    /// The trial's id in the database (null with --no-record).
    trial_id: Option<i64>,
    peak_force_n: Option<f64>,
    peak_t_s: Option<f64>,
    drop_pct: Option<f64>,
    contact_t_s: Option<f64>,
    detection_t_s: Option<f64>,
    stop_t_s: Option<f64>,
    rest_t_s: Option<f64>,
    detection_delay_s: Option<f64>,
    response_s: Option<f64>,
    overshoot_mm: Option<f64>,
    past_rupture_mm: Option<f64>,
    wall_rupture_t_s: Option<f64>,
    trace_csv: String,
    force_svg: String,
}

/// Runs `vena run`.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let config = ClosedLoopConfig {
        realtime: args.realtime,
        ..closed_loop_config(&args.control)?
    };
    let o = overrides(args.pitch, args.speed, args.control.rate)?;
    let (profile, setup) = super::load_setup(&args.profile, &o)?;
    let nominal_radius = setup.scenario.vessel.outer_radius;
    let (scenario, planned_depth) = if args.seed == 0 {
        (setup.scenario.clone(), setup.scenario.vessel.centre_depth)
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        let s = profile.variability.sample(&setup.scenario, &mut rng);
        (s.scenario, s.planned_depth)
    };
    let mut plan = plan_for(&scenario, planned_depth, nominal_radius, setup.approach)
        .map_err(|e| bad(format!("the robot cannot make this insertion: {e}")))?;
    // Issue 15: a vein image sets the stages' site and yaw (the profile's plan above checks
    // the depth and pitch first).
    let image_plan = match &args.target_image {
        Some(image) => {
            let mm = super::target::mm_per_px(args.mm_per_px)?;
            let template = vena_rig::target_for(&scenario, planned_depth, nominal_radius);
            let p = super::target::plan_from_image(image, mm, &template, setup.approach)?;
            plan = p.plan;
            Some(p.record)
        }
        None => None,
    };
    check_rate_for(
        &plan,
        &setup,
        &config.settings,
        (args.speed, args.control.rate),
        &args.profile,
    )?;
    let config_json = serde_json::json!({
        "profile": profile.name,
        "seed": args.seed,
        "detector": config.settings.detector.name(),
        "rate_hz": setup.sensor.rate_hz,
        "pitch_deg": echo(scenario.pose.pitch.to_degrees()),
        "yaw_deg": echo(scenario.pose.yaw.to_degrees()),
        "roll_deg": echo(scenario.pose.roll.to_degrees()),
        "speed_mm_s": setup.speed * 1e3,
        "response_s": config.response,
        "advance_mm": [
            config.settings.entry_advance.0 * 1e3,
            config.settings.entry_advance.1 * 1e3
        ],
        "realtime": args.realtime,
        "target_image": image_plan,
    });
    let trial = SimTrial {
        scenario: Arc::new(scenario),
        sensor: setup.sensor,
        speed: setup.speed,
        approach: setup.approach,
        plan,
        seed: args.seed,
    };
    let scenario = &trial.scenario;
    output_dir(&args.out, crate::cli::RUN_OUT)?;
    let mut observers = Observers::new();
    // Ctrl-C (or SIGTERM) is the operator's stop, as on the devices: the supervisor stops the
    // feed, and the trial is recorded.
    let stop = StopSignal::new();
    let interrupted = stop_on_ctrl_c(&stop)?;
    let recorder = if args.record.no_record {
        None
    } else {
        let store = Store::open(&args.record.db).map_err(store_error)?;
        let meta = TrialMeta {
            kind: TrialKind::Run,
            label: None,
            profile: Some(profile.name.clone()),
            config: config_json,
        };
        Some(Recorder::start(store, meta, &mut observers, stop.clone()).map_err(recorder_error)?)
    };
    let result = run_trial_observed(&trial, &config, &mut observers, &stop)
        .map_err(|e| bad(e.to_string()))?;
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
    write_atomic(
        &trace_path,
        &trace_csv(&result.log, scenario.pose.pitch.sin()),
    )?;
    write_atomic(&svg_path, run_svg(&title, &result.log)?.as_bytes())?;
    let report = RunReport {
        profile: &profile.name,
        seed: args.seed,
        detector: config.settings.detector.name(),
        rate_hz: setup.sensor.rate_hz,
        outcome: result.outcome.as_str(),
        stop_reason: result.stop_reason.map(|r| r.name()),
        abort: result.log.abort.map(|r| r.name()),
        trial_id: recorder.as_ref().map(Recorder::id),
        peak_force_n: result.peak.map(|p| p.force),
        peak_t_s: result.peak.map(|p| p.t),
        drop_pct: result.drop_pct,
        contact_t_s: result.log.contact.map(|c| c.t),
        detection_t_s: result.detection_t,
        stop_t_s: result.log.stop_commanded_t,
        rest_t_s: result.log.rest.map(|r| r.t),
        detection_delay_s: result.detection_delay,
        response_s: result.response,
        overshoot_mm: result.overshoot.map(|o| o * 1e3),
        past_rupture_mm: result.past_rupture.map(|o| o * 1e3),
        wall_rupture_t_s: result.truth.vessel_rupture().map(|r| r.t_s),
        trace_csv: trace_path.display().to_string(),
        force_svg: svg_path.display().to_string(),
    };
    operator_stop_note(&interrupted);
    if let Some(recorder) = recorder {
        let id = recorder.id();
        recorder
            .finish(Some(result.outcome), serde_json::to_value(&report)?)
            .map_err(|e| {
                recorder_error(e).context(
                    "recording the trial failed; the feed was stopped at once (operator stop) \
                     and the needle is at rest",
                )
            })?;
        if !args.json {
            outln!("recorded as trial {id} in {}", args.record.db.display())?;
        }
    }
    if args.json {
        return print_json(&report);
    }
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.1} ms", num(v * 1e3)));
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.2} mm", num(v)));
    outln!("{title}")?;
    outln!(
        "outcome: {} (stop: {}{})",
        report.outcome,
        report.stop_reason.unwrap_or("-"),
        abort_note(report.abort)
    )?;
    if let (Some(p), Some(t)) = (report.peak_force_n, report.peak_t_s) {
        outln!(
            "peak {:.3} N at {:.3} s; drop {}",
            num(p),
            num(t),
            report
                .drop_pct
                .map_or("-".into(), |d| format!("{:.1}%", num(d)))
        )?;
    }
    outln!(
        "detection {} after the wall's rupture; at rest {} after the detection; {} past the intended rest ({} past the rupture)",
        ms(report.detection_delay_s),
        ms(report.response_s),
        mm(report.overshoot_mm),
        mm(report.past_rupture_mm)
    )?;
    outln!("wrote {} and {}", trace_path.display(), svg_path.display())?;
    Ok(())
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

/// `, abort: REASON` whenever the supervisor tripped (also after the entry's stop).
pub fn abort_note(abort: Option<&str>) -> String {
    abort.map_or_else(String::new, |a| format!(", abort: {a}"))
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

/// A recorder's error, as the CLI reports it.
pub fn recorder_error(e: vena_runtime::RecorderError) -> anyhow::Error {
    match e {
        vena_runtime::RecorderError::Store(s) => store_error(s),
        other => anyhow::Error::new(other),
    }
}
