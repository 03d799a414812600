//! A benchmark set from the simulator, in the layout of [`labelled`](crate::labelled): what
//! `vena evaluate --write-traces DIR` writes, so the benchmark reads simulated and recorded
//! traces the same way.
//!
//! Trace `i` of a set is trial `i` of the open-loop evaluation with the same profile,
//! overrides and seed ([`trial_insertion`]): the same subject, noise and samples. Its label is
//! the true entry, the rupture of the vessel's upper wall (none when the vessel was never
//! entered: it rolled away, or the path missed it); its sidecar gives the needle, the profile
//! as the tissue, the rate, the speed and the planned depth of the vein's upper wall (the
//! subject's planned centre depth minus the profile's nominal outer radius, as the evaluation
//! gives it). Each trace also has the column `impedance_ohm`, the bio-impedance at the tip
//! at 100 kHz ([`ImpedanceModel`], the stream `vena_lab::confirmation` replays). The seed of
//! the baselines' training traces is refused.

use std::fmt::Write as _;

use vena_detect::baseline::TRAINING_SEED;
use vena_sim::impedance::ImpedanceModel;
use vena_sim::{InsertionOverrides, Profile};

use crate::confirmation::trial_impedance;
use crate::evaluation::{EvaluationConfig, EvaluationError, MAX_TRIALS, trial_insertion};
use crate::labelled::{LABELS_FILE, LabelledTrace, TraceMeta, labels_csv, trace_csv};

/// Why a set could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SimulatedSetError {
    /// The seed is the training seed.
    #[error(
        "seed {TRAINING_SEED} is the seed of the baselines' training traces: a benchmark set \
         must use another"
    )]
    TrainingSeed,
    /// The number of traces is out of range.
    #[error("traces = {0} is out of range: must be 1..={MAX_TRIALS}")]
    Traces(usize),
    /// The profile or its overrides are invalid.
    #[error(transparent)]
    Setup(#[from] EvaluationError),
}

/// `traces` simulated labelled traces of `profile` with `overrides` and `seed`.
///
/// # Errors
/// [`SimulatedSetError`]: the training seed, a count out of range, an invalid set-up.
pub fn simulated_traces(
    profile: &Profile,
    overrides: &InsertionOverrides,
    traces: usize,
    seed: u64,
) -> Result<Vec<LabelledTrace>, SimulatedSetError> {
    if seed == TRAINING_SEED {
        return Err(SimulatedSetError::TrainingSeed);
    }
    training_or_benchmark(profile, overrides, traces, seed)
}

/// [`simulated_traces`] without the seed's check: for the baselines' training traces.
///
/// # Errors
/// As [`simulated_traces`], but for the seed.
pub fn training_or_benchmark(
    profile: &Profile,
    overrides: &InsertionOverrides,
    traces: usize,
    seed: u64,
) -> Result<Vec<LabelledTrace>, SimulatedSetError> {
    use rayon::prelude::*;
    if !(1..=MAX_TRIALS).contains(&traces) {
        return Err(SimulatedSetError::Traces(traces));
    }
    let setup = profile
        .setup(overrides)
        .map_err(|e| SimulatedSetError::Setup(e.into()))?;
    let config = EvaluationConfig {
        trials: traces,
        seed,
        ..EvaluationConfig::default()
    };
    let width = traces.saturating_sub(1).to_string().len().max(4);
    Ok((0..traces)
        .into_par_iter()
        .map(|i| {
            let trial = trial_insertion(profile, &setup, &config, i);
            let entry = trial.insertion.truth.vessel_rupture().map(|r| r.t_s);
            let wall_depth_m = trial.subject.planned_depth - setup.scenario.vessel.outer_radius;
            let impedance_ohm = trial_impedance(&ImpedanceModel::default(), seed, i, &trial);
            LabelledTrace {
                name: format!("trace_{i:0width$}.csv"),
                samples: trial.samples,
                entries_s: entry.into_iter().collect(),
                meta: TraceMeta {
                    needle_gauge: Some(profile.needle.gauge),
                    tip: Some(format!("bevel {} deg", profile.needle.bevel_deg)),
                    tissue: Some(format!(
                        "{} (vena simulator, seed {seed}, trial {i})",
                        profile.name
                    )),
                    rate_hz: Some(setup.sensor.rate_hz),
                    speed_mm_s: Some(setup.speed * 1e3),
                    vein_depth_mm: Some(wall_depth_m * 1e3),
                },
                impedance_ohm,
            }
        })
        .collect())
}

/// The files of `traces` in the layout: `(file name, contents)`, `labels.csv` last.
///
/// # Panics
/// Never: the metadata always serialises.
#[must_use]
pub fn layout_files(traces: &[LabelledTrace]) -> Vec<(String, String)> {
    let mut files = Vec::with_capacity(2 * traces.len() + 1);
    for t in traces {
        let z = (t.impedance_ohm.len() == t.samples.len()).then_some(t.impedance_ohm.as_slice());
        files.push((t.name.clone(), trace_csv(&t.samples, z)));
        let mut json = serde_json::to_string_pretty(&t.meta).unwrap_or_default();
        let _ = writeln!(json);
        files.push((t.name.replace(".csv", ".json"), json));
    }
    files.push((
        LABELS_FILE.to_owned(),
        labels_csv(
            traces
                .iter()
                .map(|t| (t.name.as_str(), t.entries_s.as_slice())),
        ),
    ));
    files
}
