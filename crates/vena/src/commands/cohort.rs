//! `vena cohort`: closed-loop trials over a cohort of simulated subjects.

use vena_control::StopSignal;
use vena_lab::{Attempt, CohortConfig, CohortReport, run_cohort_with};
use vena_runtime::{CohortAttempt, RecordQueue, Recording, Session, SessionError, SimRun, Source};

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
    // The database is checked before the cohort runs: a bad --db fails at once. Each
    // attempt is recorded as it runs, from the runner's messages, by one writer thread that
    // owns the store (the attempts run in parallel).
    let queue = if args.record.no_record {
        None
    } else {
        let store = vena_store::Store::open(&args.record.db).map_err(super::trials::store_error)?;
        Some(RecordQueue::start(store).map_err(super::closed_loop::recorder_error)?)
    };
    let config = CohortConfig {
        trials,
        seed: args.seed,
        retries: args.retries,
        trial,
    };
    let run_attempt = |a: &Attempt| {
        let cohort = CohortAttempt {
            seed: config.seed,
            subject: a.subject as u64,
            attempt: a.attempt as u64,
            retries: config.retries as u64,
        };
        let sim = SimRun::of_trial(
            &profile.name,
            a.trial.clone(),
            config.trial.clone(),
            a.target,
            Some(cohort),
        );
        let recording = queue.clone().map_or(Recording::None, Recording::Queue);
        match Session::new(Source::Sim(Box::new(sim)), recording, StopSignal::new()).run() {
            Ok(report) => report.into_sim().ok_or(vena_control::RunError::Interrupted),
            Err(SessionError::Run { error, .. }) => Err(error),
            // The queue's writer is gone: its error is the cohort's, below.
            Err(SessionError::Open(_)) => Err(vena_control::RunError::Interrupted),
        }
    };
    let bar = crate::progress::bar(Some(args.trials), "subjects");
    let result = run_cohort_with(&profile, &o, &config, &|| bar.inc(1), &run_attempt);
    bar.finish_and_clear();
    let recorded = queue
        .map(RecordQueue::close)
        .transpose()
        .map_err(super::closed_loop::recorder_error)?;
    let (report, _) = result.map_err(|e| match e {
        vena_lab::CohortError::Setup(m) => anyhow::Error::new(m)
            .context(format!("profile '{}' with the given flags", args.profile)),
        other => bad(other.to_string()),
    })?;
    if args.json {
        return print_json(&report);
    }
    print_report(
        &profile.name,
        config.trial.settings.detector.name(),
        &report,
    )?;
    if config.trial.predictive {
        outln!(
            "feed-forward: {} redirections in first attempts ({} attempts redirected, {} of them succeeded)",
            report.first_attempt_redirections,
            report.first_attempts_redirected,
            report.first_attempt_successes_redirected
        )?;
    }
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
