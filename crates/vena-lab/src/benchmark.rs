//! The benchmark on labelled traces: every detector on every trace, scored against labels that
//! do not come from any detector (`vena evaluate --traces DIR`).
//!
//! # Method
//!
//! 1. Each detector runs over each trace from its first sample, *re-armed* after every event:
//!    reset and fed on from the next sample, so a trace with several entries can give several
//!    detections (vena's detectors latch; a controller stops at the first event, which is what
//!    the false stops below count). A depth-gated detector gets the sidecar's `vein_depth_mm`
//!    as its planned depth (none without it).
//! 2. Matching, per trace: each true entry at `L`, in time order, takes the first event not yet
//!    taken with `L <= t_event <= L + tolerance`: a **true detection**, its latency `t_event -
//!    L`. An event left over is a **false detection**, an entry left over a **missed entry**.
//! 3. Over the set: precision = true / (true + false), recall = true / (true + missed),
//!    F1 = 2 true / (2 true + false + missed) (undefined when the denominator is 0: no
//!    events for precision, no entry for recall). Latency p50/p95 by nearest rank over the
//!    true detections.
//! 4. Confidence intervals: a percentile bootstrap over traces (Efron & Tibshirani 1993,
//!    ch. 13): `bootstrap` resamples of the traces with replacement (one `ChaCha8Rng` seeded
//!    with `seed`, the same resamples for every detector), the counts summed per resample, the
//!    2.5th and 97.5th percentiles (nearest rank) of each figure over the resamples where it is
//!    defined. Traces, not events, are resampled: the events of one trace are not independent.
//! 5. False stops: traces with an entry whose first event comes before the first entry (a
//!    controller would have stopped short of the vein). Traces without an entry where the
//!    detector fires are counted apart (`fired_no_entry`), as in the open-loop evaluation.

use std::sync::Arc;

use rand::{RngExt as _, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use vena_detect::{
    Baseline, ConfigError, DetectorConfig, DetectorKind, EntryDetector, EntryEvent, ForceSample,
};

use crate::evaluation::DelayStats;
use crate::labelled::{LabelledTrace, TraceMeta};

/// Largest number of bootstrap resamples.
pub const MAX_BOOTSTRAP: usize = 100_000;

/// Builds a fresh detector for one trace.
pub type BuildDetector =
    Arc<dyn Fn(&LabelledTrace) -> Result<Box<dyn EntryDetector>, ConfigError> + Send + Sync>;

/// A detector of the benchmark.
#[derive(Clone)]
pub enum BenchDetector {
    /// One of vena's detectors, given the sidecar's planned depth.
    Vena(DetectorKind),
    /// A published baseline with its defaults.
    Baseline(Baseline),
    /// Anything else (a tuning candidate, a test's oracle): its name and its builder.
    Custom(String, BuildDetector),
}

impl std::fmt::Debug for BenchDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

impl BenchDetector {
    /// Every built-in detector: the paper's rule, vena's default, the three baselines.
    #[must_use]
    pub fn all() -> Vec<Self> {
        DetectorKind::ALL
            .into_iter()
            .map(Self::Vena)
            .chain(Baseline::ALL.into_iter().map(Self::Baseline))
            .collect()
    }

    /// The predictive detector (`vena_predict::PredictiveDetector`) planned on the nominal
    /// subject of `setup` (a profile at the insertion's pitch), as `predictive`: for each
    /// trace, the vein's wall at the sidecar's `vein_depth_mm` (the nominal one's without it;
    /// its centre a nominal radius below) at the sidecar's `speed_mm_s` (the setup's without
    /// it). A trace whose plan misses the vein gets the default rule gated there, as in the
    /// open-loop evaluation ([`crate::evaluation::predictive_detector`]).
    #[must_use]
    pub fn predictive(setup: vena_sim::Setup) -> Self {
        let build = move |trace: &LabelledTrace| {
            let radius = setup.scenario.vessel.outer_radius;
            let wall = trace
                .meta
                .vein_depth_mm
                .map_or(setup.scenario.vessel.centre_depth - radius, |d| d * 1e-3);
            let speed = trace.meta.speed_mm_s.map_or(setup.speed, |v| v * 1e-3);
            let setup = vena_sim::Setup {
                speed,
                ..setup.clone()
            };
            crate::evaluation::predictive_detector(&setup, wall + radius, wall)
        };
        Self::Custom(crate::evaluation::PREDICTIVE.to_owned(), Arc::new(build))
    }

    /// The name in reports.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Self::Vena(k) if *k == DetectorKind::DEFAULT => format!("{} (default)", k.name()),
            Self::Vena(k) => k.name().to_owned(),
            Self::Baseline(b) => b.name().to_owned(),
            Self::Custom(name, _) => name.clone(),
        }
    }

    /// A fresh detector for `trace`.
    ///
    /// # Errors
    /// [`ConfigError`] when the trace's planned depth is not finite.
    pub fn build(&self, trace: &LabelledTrace) -> Result<Box<dyn EntryDetector>, ConfigError> {
        match self {
            Self::Vena(k) => k.build(&DetectorConfig {
                planned_depth_m: trace.meta.vein_depth_mm.map(|d| d * 1e-3),
            }),
            Self::Baseline(b) => b.build(),
            Self::Custom(_, build) => build(trace),
        }
    }
}

/// What to score.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchmarkConfig {
    /// Longest time from a true entry to an event that counts as its detection, in s,
    /// 0..=10 (default: 0.05).
    pub tolerance_s: f64,
    /// Bootstrap resamples, 0..=100000 (default: 1000; 0: no intervals).
    pub bootstrap: usize,
    /// Seed of the bootstrap (default: 1).
    pub seed: u64,
}

impl Default for BenchmarkConfig {
    fn default() -> Self {
        Self {
            tolerance_s: 0.05,
            bootstrap: 1000,
            seed: 1,
        }
    }
}

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchmarkError {
    /// The tolerance is out of range.
    #[error("tolerance = {0} s is out of range: must be finite, 0..=10 s")]
    Tolerance(f64),
    /// Too many bootstrap resamples.
    #[error("bootstrap = {0} is out of range: must be 0..={MAX_BOOTSTRAP}")]
    Bootstrap(usize),
    /// Nothing to score.
    #[error("no trace to score")]
    NoTrace,
    /// No detector.
    #[error("no detector to score")]
    NoDetector,
    /// A detector rejected a trace's configuration.
    #[error("trace {trace}: {source}")]
    Detector {
        /// The trace.
        trace: String,
        /// The cause.
        #[source]
        source: ConfigError,
    },
}

/// A 95% interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    /// 2.5th percentile.
    pub low: f64,
    /// 97.5th percentile.
    pub high: f64,
}

/// One detector on one trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceDetection {
    /// Every event (re-armed after each).
    pub events: Vec<EntryEvent>,
    /// Events matched to an entry.
    pub true_detections: usize,
    /// Events not matched.
    pub false_detections: usize,
    /// Entries not matched.
    pub missed_entries: usize,
    /// Latency of each true detection, in s.
    pub latencies_s: Vec<f64>,
    /// The first event came before the first entry (a stop short of the vein).
    pub false_stop: bool,
}

/// One trace's results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceResult {
    /// The trace's file name.
    pub trace: String,
    /// The sidecar's metadata.
    pub meta: TraceMeta,
    /// The true entries, in s.
    pub entries_s: Vec<f64>,
    /// Time span of the trace, in s.
    pub span_s: [f64; 2],
    /// One per detector, in the benchmark's order.
    pub detectors: Vec<TraceDetection>,
}

/// One detector over the set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DetectorScore {
    /// Name.
    pub name: String,
    /// Events over all traces.
    pub events: usize,
    /// True detections.
    pub true_detections: usize,
    /// False detections.
    pub false_detections: usize,
    /// Missed entries.
    pub missed_entries: usize,
    /// Precision (none without any event).
    pub precision: Option<f64>,
    /// Its bootstrap interval.
    pub precision_ci: Option<Interval>,
    /// Recall (none without any entry).
    pub recall: Option<f64>,
    /// Its bootstrap interval.
    pub recall_ci: Option<Interval>,
    /// F1.
    pub f1: Option<f64>,
    /// Its bootstrap interval.
    pub f1_ci: Option<Interval>,
    /// Latency after the true entry, in s, over the true detections.
    pub latency_s: DelayStats,
    /// Traces with an entry whose first event came before it.
    pub false_stops: usize,
    /// Traces without an entry where the detector fired.
    pub fired_no_entry: usize,
}

/// The benchmark's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Benchmark {
    /// Traces.
    pub traces: usize,
    /// Traces with at least one entry.
    pub traces_with_entry: usize,
    /// True entries.
    pub entries: usize,
    /// The tolerance, in s.
    pub tolerance_s: f64,
    /// Bootstrap resamples.
    pub bootstrap: usize,
    /// Bootstrap seed.
    pub seed: u64,
    /// One per detector.
    pub detectors: Vec<DetectorScore>,
    /// One per trace.
    pub per_trace: Vec<TraceResult>,
}

/// Runs `detector` over `samples`, re-armed (reset) after each event.
pub fn run_rearmed(detector: &mut dyn EntryDetector, samples: &[ForceSample]) -> Vec<EntryEvent> {
    detector.reset();
    let mut events = Vec::new();
    for s in samples {
        if let Some(e) = detector.update(s) {
            events.push(e);
            detector.reset();
        }
    }
    events
}

/// Matches `events` to `entries_s` (both ascending) with `tolerance_s`; see the
/// [module docs](self).
#[must_use]
pub fn match_events(events: &[EntryEvent], entries_s: &[f64], tolerance_s: f64) -> TraceDetection {
    let mut taken = vec![false; events.len()];
    let mut latencies_s = Vec::new();
    for &l in entries_s {
        if let Some(k) = (0..events.len())
            .find(|&k| !taken[k] && events[k].t_s >= l && events[k].t_s <= l + tolerance_s)
        {
            taken[k] = true;
            latencies_s.push(events[k].t_s - l);
        }
    }
    let true_detections = latencies_s.len();
    TraceDetection {
        false_stop: match (events.first(), entries_s.first()) {
            (Some(e), Some(&l)) => e.t_s < l,
            _ => false,
        },
        events: events.to_vec(),
        true_detections,
        false_detections: events.len() - true_detections,
        missed_entries: entries_s.len() - true_detections,
        latencies_s,
    }
}

/// Scores `detectors` on `traces`; see the [module docs](self).
///
/// # Errors
/// [`BenchmarkError`]: a flag out of range, no trace or detector, a detector that rejects a
/// trace's planned depth.
pub fn benchmark(
    traces: &[LabelledTrace],
    detectors: &[BenchDetector],
    config: &BenchmarkConfig,
) -> Result<Benchmark, BenchmarkError> {
    if !(config.tolerance_s.is_finite() && (0.0..=10.0).contains(&config.tolerance_s)) {
        return Err(BenchmarkError::Tolerance(config.tolerance_s));
    }
    if config.bootstrap > MAX_BOOTSTRAP {
        return Err(BenchmarkError::Bootstrap(config.bootstrap));
    }
    if traces.is_empty() {
        return Err(BenchmarkError::NoTrace);
    }
    if detectors.is_empty() {
        return Err(BenchmarkError::NoDetector);
    }
    let per_trace = traces
        .par_iter()
        .map(|trace| {
            let detections = detectors
                .iter()
                .map(|d| {
                    let mut det = d.build(trace).map_err(|source| BenchmarkError::Detector {
                        trace: trace.name.clone(),
                        source,
                    })?;
                    let events = run_rearmed(det.as_mut(), &trace.samples);
                    Ok(match_events(&events, &trace.entries_s, config.tolerance_s))
                })
                .collect::<Result<Vec<_>, BenchmarkError>>()?;
            Ok(TraceResult {
                trace: trace.name.clone(),
                meta: trace.meta.clone(),
                entries_s: trace.entries_s.clone(),
                span_s: [
                    trace.samples[0].t_s,
                    trace.samples[trace.samples.len() - 1].t_s,
                ],
                detectors: detections,
            })
        })
        .collect::<Result<Vec<_>, BenchmarkError>>()?;
    let resamples = resamples(traces.len(), config.bootstrap, config.seed);
    let scores = detectors
        .iter()
        .enumerate()
        .map(|(k, d)| score(d.name(), k, &per_trace, &resamples))
        .collect();
    Ok(Benchmark {
        traces: traces.len(),
        traces_with_entry: traces.iter().filter(|t| !t.entries_s.is_empty()).count(),
        entries: traces.iter().map(|t| t.entries_s.len()).sum(),
        tolerance_s: config.tolerance_s,
        bootstrap: config.bootstrap,
        seed: config.seed,
        detectors: scores,
        per_trace,
    })
}

/// `n` resamples of `0..traces` with replacement.
fn resamples(traces: usize, n: usize, seed: u64) -> Vec<Vec<usize>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| (0..traces).map(|_| rng.random_range(0..traces)).collect())
        .collect()
}

/// Summed counts: true, false, missed.
#[derive(Clone, Copy, Default)]
struct Counts {
    tp: usize,
    fp: usize,
    fn_: usize,
}

#[allow(clippy::cast_precision_loss)] // counts far below 2^52
impl Counts {
    fn add(&mut self, d: &TraceDetection) {
        self.tp += d.true_detections;
        self.fp += d.false_detections;
        self.fn_ += d.missed_entries;
    }
    fn precision(self) -> Option<f64> {
        (self.tp + self.fp > 0).then(|| self.tp as f64 / (self.tp + self.fp) as f64)
    }
    fn recall(self) -> Option<f64> {
        (self.tp + self.fn_ > 0).then(|| self.tp as f64 / (self.tp + self.fn_) as f64)
    }
    fn f1(self) -> Option<f64> {
        let d = 2 * self.tp + self.fp + self.fn_;
        (d > 0).then(|| 2.0 * self.tp as f64 / d as f64)
    }
}

/// The 2.5th and 97.5th nearest-rank percentiles of the defined values.
fn interval(values: impl Iterator<Item = Option<f64>>) -> Option<Interval> {
    let mut v: Vec<f64> = values.flatten().collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss
    )]
    let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    Some(Interval {
        low: rank(0.025),
        high: rank(0.975),
    })
}

fn score(
    name: String,
    k: usize,
    per_trace: &[TraceResult],
    resamples: &[Vec<usize>],
) -> DetectorScore {
    let mut all = Counts::default();
    let mut latencies = Vec::new();
    let (mut false_stops, mut fired_no_entry, mut events) = (0, 0, 0);
    for t in per_trace {
        let d = &t.detectors[k];
        all.add(d);
        latencies.extend_from_slice(&d.latencies_s);
        events += d.events.len();
        false_stops += usize::from(d.false_stop);
        fired_no_entry += usize::from(t.entries_s.is_empty() && !d.events.is_empty());
    }
    let boot: Vec<Counts> = resamples
        .iter()
        .map(|r| {
            let mut c = Counts::default();
            for &i in r {
                c.add(&per_trace[i].detectors[k]);
            }
            c
        })
        .collect();
    DetectorScore {
        name,
        events,
        true_detections: all.tp,
        false_detections: all.fp,
        missed_entries: all.fn_,
        precision: all.precision(),
        precision_ci: interval(boot.iter().map(|c| c.precision())),
        recall: all.recall(),
        recall_ci: interval(boot.iter().map(|c| c.recall())),
        f1: all.f1(),
        f1_ci: interval(boot.iter().map(|c| c.f1())),
        latency_s: DelayStats::of(&latencies),
        false_stops,
        fired_no_entry,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(t_s: f64) -> EntryEvent {
        EntryEvent {
            t_s,
            force_n: 0.1,
            peak_force_n: 0.2,
            peak_t_s: t_s - 0.05,
            drop_pct: 50.0,
        }
    }

    #[test]
    fn matching_takes_each_event_once_within_the_tolerance() {
        // Entries at 1 and 1.02; events at 0.5 (early), 1.01, 1.04, 2 (late).
        let d = match_events(&[ev(0.5), ev(1.01), ev(1.04), ev(2.0)], &[1.0, 1.02], 0.05);
        assert_eq!(
            (d.true_detections, d.false_detections, d.missed_entries),
            (2, 2, 0)
        );
        assert!(d.false_stop);
        assert!((d.latencies_s[0] - 0.01).abs() < 1e-12);
        assert!((d.latencies_s[1] - 0.02).abs() < 1e-12);
        // An event exactly at the tolerance counts; just past it does not.
        assert_eq!(match_events(&[ev(1.05)], &[1.0], 0.05).true_detections, 1);
        assert_eq!(match_events(&[ev(1.0501)], &[1.0], 0.05).true_detections, 0);
        // An event before its entry never counts.
        assert_eq!(match_events(&[ev(0.999)], &[1.0], 0.05).missed_entries, 1);
    }

    #[test]
    fn percentile_interval_by_nearest_rank() {
        let i = interval((1..=40).map(|k| Some(f64::from(k)))).unwrap_or_else(|| panic!());
        assert_eq!((i.low, i.high), (1.0, 39.0));
        assert_eq!(interval([None, None].into_iter()), None);
    }
}
