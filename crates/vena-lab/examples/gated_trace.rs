//! Traces the false stops of force alone through the gated mode, subject by subject: where the
//! force fired and the advance ended against the vessel's wall and lumen along the path, what the
//! impedance read at rest, what the gate did, and where the resumed insertion ended.
//!
//! ```sh
//! cargo run -p vena-lab --example gated_trace -- [PROFILE] [TRIALS] [SEED] [SHOW]
//! cargo run -p vena-lab --example gated_trace -- rabbit-ear 2000 1 10
//! ```
//!
//! Prints one block per false stop of force alone (the first SHOW in full), then a tally.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::print_stdout,
    clippy::cast_precision_loss
)]

use std::collections::BTreeMap;
use std::sync::Mutex;

use vena_control::{
    ConfirmMode, ConfirmSettings, ManualClock, Observers, Outcome, StopSignal, TrialSettings,
    run_trial,
};
use vena_lab::{Attempt, CohortConfig, run_cohort_with};
use vena_model::path::{Medium, Surface};
use vena_rig::ClosedLoopConfig;
use vena_sim::{InsertionOverrides, Profile};

/// What one subject did, force alone and gated.
struct Traced {
    subject: usize,
    text: String,
    gated: Outcome,
    kind: &'static str,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_owned());
    let profile = Profile::load(&arg(0, "rabbit-ear")).expect("profile");
    let trials: usize = arg(1, "2000").parse().expect("TRIALS");
    let seed: u64 = arg(2, "1").parse().expect("SEED");
    let show: usize = arg(3, "10").parse().expect("SHOW");
    let alone = CohortConfig {
        trials,
        seed,
        ..CohortConfig::default()
    };
    let gated = ClosedLoopConfig {
        settings: TrialSettings {
            confirmation: Some(ConfirmSettings {
                mode: ConfirmMode::Gate,
                ..ConfirmSettings::default()
            }),
            ..TrialSettings::default()
        },
        ..ClosedLoopConfig::default()
    };
    let traced = Mutex::new(Vec::new());
    run_cohort_with(
        &profile,
        &InsertionOverrides::default(),
        &alone,
        &|| {},
        &|a: &Attempt| {
            let plain = vena_rig::run_trial(&a.trial, &alone.trial)?;
            if plain.outcome == Outcome::FalseStop {
                traced.lock().unwrap().push(trace(a, &plain, &gated));
            }
            Ok(plain)
        },
    )
    .unwrap();
    let mut traced = traced.into_inner().unwrap();
    traced.sort_by_key(|t| t.subject);
    for t in traced.iter().take(show) {
        println!("{}", t.text);
    }
    let mut tally: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    for t in &traced {
        *tally.entry((t.kind, t.gated.as_str())).or_default() += 1;
    }
    println!(
        "{} false stops of force alone in {trials} (seed {seed}):",
        traced.len()
    );
    for ((kind, gated), n) in tally {
        println!("  {n:4}  {kind}; gated: {gated}");
    }
}

fn mm(m: f64) -> String {
    format!("{:.3}", m * 1e3)
}

fn trace(a: &Attempt, plain: &vena_rig::TrialResult, gated: &ClosedLoopConfig) -> Traced {
    let trial = &a.trial;
    let mut rig = trial.rig(gated);
    let mut clock = ManualClock::new();
    let run = run_trial(
        &mut rig,
        &mut clock,
        &trial.runner_config(gated),
        &mut Observers::new(),
        &StopSignal::new(),
    )
    .unwrap();
    let result = vena_rig::run_trial(trial, gated).unwrap();
    let log = &run.log;
    let contact = plain.log.contact.map_or(f64::NAN, |c| c.position);
    // Feed past the skin = axis position - the rig's skin position (the plan's approach).
    let skin = trial.approach;
    let path = rig.plant().path();
    let seg = |m: Medium| path.segments.iter().find(|s| s.medium == m);
    let lumen = seg(Medium::Lumen);
    let wall = path
        .segments
        .iter()
        .find(|s| s.entry == Surface::VesselOuter);
    let truth = rig.truth();
    let rupture = plain.truth.vessel_rupture().map(|r| r.feed_mm * 1e-3);
    let det = plain.log.detection_position.map(|p| p - skin);
    let rest = plain.log.rest.map(|r| r.position - skin);
    let window_end = contact - skin + trial.plan.centre_feed + 0.5e-3;
    let mut text = format!(
        "subject {} (attempt {}): force alone {:?}, medium at rest {:?}\n",
        a.subject,
        a.attempt,
        plain.stop_reason.map(|s| s.name()),
        plain.medium_at_rest
    );
    text += &format!(
        "  feed past the skin, mm: contact {}, wall's outer surface {}, its rupture {}, lumen {}..{}, \
         planned centre {}, window end {}\n",
        mm(contact - skin),
        wall.map_or("-".into(), |s| mm(s.start)),
        rupture.map_or("-".into(), mm),
        lumen.map_or("-".into(), |s| mm(s.start)),
        lumen.map_or("-".into(), |s| mm(s.end)),
        mm(contact - skin + trial.plan.centre_feed),
        mm(window_end),
    );
    text += &format!(
        "  force alone: detection at {}, intended rest {}, rest {} (on the path: {:?}); vessel shift {} mm, rolled {}\n",
        det.map_or("-".into(), mm),
        plain.log.intended_rest.map_or("-".into(), |p| mm(p - skin)),
        rest.map_or("-".into(), mm),
        rest.map(|r| path.segments[path.segment_index(r)].medium),
        mm(plain.truth.vessel_shift),
        plain.truth.rolled_away.is_some(),
    );
    let first_rest = rig.truth_at_rest().map(|r| (r.feed, r.medium));
    let geometric = |p: f64| path.segments[path.segment_index(p - skin)].medium;
    text += &format!(
        "  gated: {} rejections at {:?} mm; stop {:?}, final rest {} (on the path: {:?}), outcome {} \
         (the rig's noted rest: {:?}); lumen entered {}, back wall {}\n",
        log.rejections.len(),
        log.rejections
            .iter()
            .map(|r| mm(r.position - skin))
            .collect::<Vec<_>>(),
        log.stop_reason.map(|s| s.name()),
        log.rest.map_or("-".into(), |r| mm(r.position - skin)),
        log.rest.map(|r| geometric(r.position)),
        result.outcome.as_str(),
        first_rest.map(|(f, m)| (mm(f), m)),
        truth.lumen_entry.is_some(),
        truth.back_wall_punctured(),
    );
    // The verdicts after the first rejection, as changes.
    let from = log.rejections.first().map_or(f64::INFINITY, |r| r.t) - 0.05;
    let mut last = None;
    for c in log.confirmations.iter().filter(|c| c.t >= from) {
        if last != Some(c.verdict) {
            text += &format!(
                "    t {:.3} s: {} ({:.0} ohm)\n",
                c.t,
                c.verdict.as_str(),
                c.value.magnitude_ohm().unwrap_or(f64::NAN)
            );
            last = Some(c.verdict);
        }
    }
    let kind = match (lumen, rest, truth.lumen_entry) {
        (_, _, Some(_)) => "the gated tip reached the lumen",
        (Some(l), Some(_), None) if window_end < l.start => {
            "the lumen starts past the window's end"
        }
        (Some(_), Some(_), None) => "the lumen is within the window, not reached",
        (None, _, _) => "no lumen on the path",
        _ => "no rest",
    };
    Traced {
        subject: a.subject,
        text,
        gated: result.outcome,
        kind,
    }
}
