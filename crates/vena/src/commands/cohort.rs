//! `vena cohort`: closed-loop trials over a cohort of simulated subjects.

use vena_lab::{CohortConfig, CohortReport, run_cohort};
use vena_sim::Profile;

use crate::cli::CohortArgs;
use crate::error::bad;
use crate::output::{num, print_json};

use super::closed_loop::{check_rate_for, closed_loop, nominal_plan};

/// Runs `vena cohort`.
pub fn run(args: &CohortArgs) -> anyhow::Result<()> {
    let (trial, o) = closed_loop(&args.control, args.pitch, args.speed)?;
    let trials = usize::try_from(args.trials)
        .ok()
        .filter(|n| (1..=1_000_000).contains(n))
        .ok_or_else(|| {
            bad(format!(
                "--trials {} is out of range: must be 1..=1000000",
                args.trials
            ))
        })?;
    if args.retries > 5 {
        return Err(bad(format!(
            "--retries {} is out of range: must be 0..=5",
            args.retries
        )));
    }
    let (profile, setup) = super::load_setup(&args.profile, &o)?;
    let plan = nominal_plan(&setup, &trial.rig)?;
    check_rate_for(
        &plan,
        &setup,
        &trial.settings,
        (args.speed, args.control.rate),
        &args.profile,
    )?;
    super::closed_loop::check_response_for(&plan, &setup, &trial)?;
    // The database is checked before the cohort runs: a bad --db fails at once.
    let store = if args.record.no_record {
        None
    } else {
        Some(vena_store::Store::open(&args.record.db).map_err(super::trials::store_error)?)
    };
    let config = CohortConfig {
        trials,
        seed: args.seed,
        retries: args.retries,
        trial,
    };
    let bar = crate::progress::bar(Some(args.trials), "subjects");
    let result = run_cohort(&profile, &o, &config, &|| bar.inc(1));
    bar.finish_and_clear();
    let (report, records) = result.map_err(|e| match e {
        vena_lab::CohortError::Setup(m) => anyhow::Error::new(m)
            .context(format!("profile '{}' with the given flags", args.profile)),
        other => bad(other.to_string()),
    })?;
    let recorded = match store {
        None => None,
        Some(store) => Some(record(args, store, &profile, &setup, &config, &records)?),
    };
    if args.json {
        return print_json(&report);
    }
    print_report(
        &profile.name,
        config.trial.settings.detector.name(),
        &report,
    )?;
    if report.success_by["planned_advance"] > 0 && args.control.detector == "default" {
        outln!(
            "{}",
            super::closed_loop::default_detector_note(config.trial.settings.detector.name())
        )?;
    }
    if let Some(n) = recorded {
        outln!(
            "recorded {n} attempts in {}",
            crate::paths::display(&args.record.db)
        )?;
    }
    Ok(())
}

/// Records every attempt of the cohort as a trial.
fn record(
    args: &CohortArgs,
    store: vena_store::Store,
    profile: &Profile,
    setup: &vena_sim::Setup,
    cohort: &CohortConfig,
    records: &[vena_lab::SubjectRecord],
) -> anyhow::Result<usize> {
    use super::trials::{store_error, trial_outcome};
    let sin_pitch = setup.scenario.pose.pitch.sin();
    let c = &cohort.trial;
    let mut n = 0;
    for subject in records {
        for (k, attempt) in subject.attempts.iter().enumerate() {
            // The subject's pose is drawn with it (re-aimed at its vein): the cohort's seed
            // and the subject's index give it again, so it is not repeated here.
            let meta = vena_store::TrialMeta {
                kind: vena_store::TrialKind::Cohort,
                label: Some(format!(
                    "cohort seed {} subject {} attempt {}",
                    args.seed,
                    subject.index,
                    k + 1
                )),
                profile: Some(profile.name.clone()),
                config: vena_store::TrialConfig {
                    profile: Some(profile.name.clone()),
                    seed: Some(cohort.seed),
                    subject: Some(subject.index as u64),
                    attempt: Some(k as u64 + 1),
                    retries: Some(cohort.retries as u64),
                    detector: Some(c.settings.detector.name().to_owned()),
                    rate_hz: Some(setup.sensor.rate_hz),
                    speed_mm_s: Some(setup.speed * 1e3),
                    response_s: c.response,
                    advance_mm: Some([
                        c.settings.entry_advance.0 * 1e3,
                        c.settings.entry_advance.1 * 1e3,
                    ]),
                    realtime: Some(c.realtime),
                    rig: Some(c.rig.clone()),
                    ..vena_store::TrialConfig::default()
                },
            };
            let mut w = store.begin_trial(&meta).map_err(store_error)?;
            vena_runtime::write_log(&mut w, &attempt.log, sin_pitch).map_err(store_error)?;
            let metrics = vena_runtime::summary::of_sim(attempt);
            w.finish(Some(trial_outcome(attempt.outcome)), Some(&metrics))
                .map_err(store_error)?;
            n += 1;
        }
    }
    Ok(n)
}

fn print_report(profile: &str, detector: &str, r: &CohortReport) -> anyhow::Result<()> {
    outln!("{profile}: {} subjects, detector {detector}", r.trials)?;
    outln!(
        "success {:.1}% (first attempt {:.1}%)",
        num(100.0 * r.success_rate),
        num(100.0 * r.first_attempt_success_rate)
    )?;
    let outcomes: Vec<String> = r.outcomes.iter().map(|(k, v)| format!("{k} {v}")).collect();
    outln!("outcomes: {}", outcomes.join(", "))?;
    outln!(
        "successes: {} by detection, {} from the planned advance, not from a detection ({} \
         after a detection before the wall's rupture, an earlier layer's; {} without one)",
        r.success_by["detection"],
        r.success_by["planned_advance"],
        r.success_after_early_detection,
        r.success_by["planned_advance"] - r.success_after_early_detection
    )?;
    if r.unplanned > 0 {
        outln!(
            "not planned: {} subjects (outside the robot's workspace or ranges; no attempt)",
            r.unplanned
        )?;
    }
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.1}", num(v * 1e3)));
    let d = &r.detection_delay_s;
    outln!(
        "detection after the wall's rupture, ms: mean {} p50 {} p95 {} max {}",
        ms(d.mean),
        ms(d.p50),
        ms(d.p95),
        ms(d.max)
    )?;
    outln!(
        "detection after the sensed peak, ms: mean {}; at rest after the detection, ms: mean {}",
        ms(r.detection_after_peak_s.mean),
        ms(r.response_s.mean)
    )?;
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.3}", num(v)));
    let o = &r.overshoot_mm;
    outln!(
        "overshoot past the intended rest, mm: mean {} p50 {} p95 {} max {}",
        mm(o.mean),
        mm(o.p50),
        mm(o.p95),
        mm(o.max)
    )?;
    outln!(
        "peak force (successes) {} +- {} N; drop {} +- {} %",
        mm(r.peak_force_n.mean),
        mm(r.peak_force_n.sd),
        r.drop_pct
            .mean
            .map_or("-".into(), |v| format!("{:.1}", num(v))),
        r.drop_pct
            .sd
            .map_or("-".into(), |v| format!("{:.1}", num(v)))
    )?;
    Ok(())
}
