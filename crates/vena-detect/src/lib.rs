//! Streaming detectors of vessel entry from the axial needle force.
//!
//! When the needle tip enters the vein, the cutting force at the tip disappears and the axial force
//! on the needle drops suddenly from its peak (paper section 2.2: the third, "vascular entry", stage;
//! section 4.2: a 64% average drop in vivo, 24-44% in the phantom; the conclusion's rule: "a sudden
//! drop of more than 20%"). A detector here is a small state machine: one [`ForceSample`] in, maybe
//! one [`EntryEvent`] out, O(1) work and no allocation per sample, any timestamp spacing.
//!
//! Detectors:
//!
//! - [`PeakDropDetector`] (`paper`): the paper's humanoid rule, reproduced with its measured
//!   detection delay (about 0.2 s at 20 Hz).
//! - [`SuddenDropDetector`] (`sudden-drop`, the `default`): fires on the first sample whose sudden
//!   fall from the recent maximum exceeds both 20% of the peak and a multiple of the estimated
//!   noise, behind a depth gate from the planned vein depth; one sample of delay.
//!
//! [`DetectorKind`] names them for the command line; [`read_trace`] reads a recorded CSV trace and
//! [`run_detector`] replays one through a detector.
//!
//! ```
//! use vena_detect::{DetectorConfig, DetectorKind, ForceSample, run_detector};
//!
//! let mut detector = DetectorKind::from_name("default")?.build(&DetectorConfig::default())?;
//! // 20 Hz: the force rises at 0.15 N/s, then drops to 0.1 N at 2 s.
//! let trace: Vec<ForceSample> = (0..60)
//!     .map(|k| {
//!         let t = f64::from(k) * 0.05;
//!         ForceSample::new(t, if t < 2.0 { 0.15 * t } else { 0.1 })
//!     })
//!     .collect();
//! let events = run_detector(&mut detector, &trace);
//! assert_eq!(events.len(), 1);
//! assert_eq!(events[0].t_s, 2.0);
//! assert!(events[0].drop_pct > 60.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Latching
//!
//! After firing, a detector latches: it returns `None` for every later sample until
//! [`EntryDetector::reset`]. The controller stops at the first event, and a recorded trace yields at
//! most one event per detector (the back wall's later drop is not reported).
//!
//! # Invalid samples
//!
//! A sample whose time or force is not finite, or whose time is not after the previous accepted
//! sample's, is ignored (no state change, no event): a detector never panics on any input. A
//! non-finite depth is treated as an absent depth.

pub mod baseline;
pub mod confirmation;
pub mod peak_drop;
mod registry;
pub mod sudden_drop;
pub mod trace;
mod window;

pub use baseline::Baseline;
pub use peak_drop::{PeakDropConfig, PeakDropDetector};
pub use registry::{ConfigError, DetectorConfig, DetectorKind, UnknownDetectorError};
pub use sudden_drop::{SuddenDropConfig, SuddenDropDetector};
pub use trace::{TraceError, TraceLimits, TraceRow, read_trace, read_trace_rows, read_trace_with};

/// Resolution of the ATI Nano17 SI-50-0.5 force sensor along z, in N (1/80 N; paper section 3.1).
pub const SENSOR_RESOLUTION_N: f64 = 1.0 / 80.0;

/// One force sample as a detector sees it (SI units inside: s, N, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceSample {
    /// Sample time, in s (any origin; strictly increasing within a trial).
    pub t_s: f64,
    /// Axial resistance force on the needle, in N (positive against the feed; sensor `fz_n`).
    pub force_n: f64,
    /// Insertion depth of the needle, in m, if known; compared only with
    /// [`DetectorConfig::planned_depth_m`], so both must use the same convention.
    pub depth_m: Option<f64>,
}

impl ForceSample {
    /// A sample without depth.
    #[must_use]
    pub const fn new(t_s: f64, force_n: f64) -> Self {
        Self {
            t_s,
            force_n,
            depth_m: None,
        }
    }

    /// A sample with its insertion depth, in m.
    #[must_use]
    pub const fn with_depth(t_s: f64, force_n: f64, depth_m: f64) -> Self {
        Self {
            t_s,
            force_n,
            depth_m: Some(depth_m),
        }
    }

    /// The depth if it is present and finite.
    pub(crate) fn finite_depth_m(&self) -> Option<f64> {
        self.depth_m.filter(|d| d.is_finite())
    }
}

/// A detected vessel entry.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EntryEvent {
    /// Time of the sample on which the detector fired, in s.
    pub t_s: f64,
    /// Force the detector compared on that sample, in N (the input force, or its moving average
    /// when the detector smooths).
    pub force_n: f64,
    /// Peak force the drop was measured from, in N (same signal as `force_n`).
    pub peak_force_n: f64,
    /// Time of the peak, in s.
    pub peak_t_s: f64,
    /// Drop from the peak, in percent of the peak ([`drop_pct`]: 0..100).
    pub drop_pct: f64,
}

impl EntryEvent {
    /// Time from the peak to the detection, in s.
    #[must_use]
    pub fn delay_after_peak_s(&self) -> f64 {
        self.t_s - self.peak_t_s
    }

    pub(crate) fn new(t_s: f64, force_n: f64, peak_force_n: f64, peak_t_s: f64) -> Self {
        Self {
            t_s,
            force_n,
            peak_force_n,
            peak_t_s,
            drop_pct: drop_pct(peak_force_n, force_n),
        }
    }
}

/// The drop, the one definition every output uses (the paper's "percentage of sudden drop",
/// Table 2): `100 (P - F) / P`, in percent, from the peak `P` to a later force `F`, both in N.
/// `F` is taken as at least 0 N: a bias or the withdrawal can read below zero, but the tissue
/// cannot resist less than not at all, so the drop is at most 100 (the whole peak). A force
/// above the peak is no drop (0). A peak that is not positive has no drop (0).
#[must_use]
pub fn drop_pct(peak_n: f64, force_n: f64) -> f64 {
    if !(peak_n > 0.0) || force_n.is_nan() {
        return 0.0;
    }
    // Clamped again after the division: 100 (P - 0) / P can round to 100.00000000000001.
    (100.0 * (peak_n - force_n.clamp(0.0, peak_n)) / peak_n).clamp(0.0, 100.0)
}

/// A streaming detector of vessel entry: one sample in, maybe one event out.
pub trait EntryDetector: Send {
    /// The detector's registry name (see [`DetectorKind`]).
    fn name(&self) -> &'static str;
    /// Feeds one sample; returns the entry event on the sample that detects it.
    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent>;
    /// Forgets everything seen: ready for a new trial.
    fn reset(&mut self);
}

impl<D: EntryDetector + ?Sized> EntryDetector for Box<D> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent> {
        (**self).update(s)
    }
    fn reset(&mut self) {
        (**self).reset();
    }
}

/// Replays a recorded trace through a detector: resets it, feeds every sample in order and
/// collects the events (at most one for the built-in detectors, which latch; see the crate docs).
pub fn run_detector<D: EntryDetector + ?Sized>(
    detector: &mut D,
    samples: &[ForceSample],
) -> Vec<EntryEvent> {
    detector.reset();
    samples.iter().filter_map(|s| detector.update(s)).collect()
}

/// Accepts a sample only if its time and force are finite and its time is after `last_t_s`
/// (`f64::NEG_INFINITY` before the first sample).
pub(crate) fn accepts(s: &ForceSample, last_t_s: f64) -> bool {
    s.t_s.is_finite() && s.force_n.is_finite() && s.t_s > last_t_s
}
