//! What an insertion amounts to: the paper's Table 2 quantities (peak force, drop, vessel
//! deformation), the entry, and the outcome.

use serde::Serialize;

use crate::insertion::{GroundTruth, Insertion, RuptureTruth};
use crate::plant::Plant;
use crate::scenario::Scenario;

/// Where the tip ended up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SimOutcome {
    /// The tip is in the lumen.
    Lumen,
    /// The far wall was punctured.
    BackWall,
    /// The vessel rolled away from under the tip.
    RolledAway,
    /// The needle's path does not meet the vessel.
    Missed,
    /// The insertion ended before the lumen (in the tissue above or in the wall).
    Short,
}

impl SimOutcome {
    /// The outcome of a ground truth.
    pub fn of(truth: &GroundTruth) -> Self {
        if truth.back_wall_punctured() {
            Self::BackWall
        } else if truth.ended_in_lumen {
            Self::Lumen
        } else if truth.rolled_away.is_some() {
            Self::RolledAway
        } else if !truth.path_hits_vessel {
            Self::Missed
        } else {
            Self::Short
        }
    }
}

/// The entry peak and drop: peak = axial force at the rupture of the vessel's upper wall,
/// drop = (peak - force on lumen entry) / peak (paper Table 2, "percentage of sudden drop").
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EntryMetrics {
    /// Peak force before entry, in N.
    pub peak_force_n: f64,
    /// Drop from the peak on entry, in percent.
    pub drop_pct: f64,
    /// Deflection of the vessel wall at rupture ("vascular deformation"), in mm.
    pub vessel_deformation_mm: f64,
}

impl EntryMetrics {
    /// From ground truth; `None` when the vessel was not entered.
    pub fn of(truth: &GroundTruth) -> Option<Self> {
        let rupture = truth.vessel_rupture()?;
        let after = truth.lumen_entry?.force;
        Some(Self {
            peak_force_n: rupture.force_n,
            drop_pct: 100.0 * (rupture.force_n - after) / rupture.force_n,
            vessel_deformation_mm: rupture.deflection_mm,
        })
    }
}

/// Noise-free entry metrics of `scenario` at `speed` (m/s), inserting to the vessel's centre as
/// the paper's simulations do. Exact event forces, no sampling: what calibration fits.
pub fn entry_metrics(scenario: &Scenario, speed: f64) -> Option<EntryMetrics> {
    let mut plant = Plant::new(scenario);
    let end = scenario
        .vessel_centre_distance()
        .min(scenario.needle.length);
    plant.advance(0.0, 0.0, speed);
    let out = plant.advance(end / speed, end, speed);
    let truth = crate::insertion::ground_truth(scenario, &plant, out.medium);
    EntryMetrics::of(&truth)
}

/// Phases of the sampling clock that [`sampled_entry_metrics`] averages over.
pub const SAMPLING_PHASES: usize = 8;

/// Entry metrics as a sensor sampling at `rate_hz` sees them (noise-free), inserting to the
/// vessel's centre: the peak is the largest sample up to the first one after the wall's
/// rupture, the drop runs from it to the lowest sample after it while the needle still moves.
/// The average over [`SAMPLING_PHASES`] phases of the sampling clock; the deformation is the
/// exact one. `None` when the vessel is not entered.
///
/// This is what the paper's experiments measured (20 Hz, section 3.1); a rupture that loads and
/// drops between two samples shows no peak here.
pub fn sampled_entry_metrics(
    scenario: &Scenario,
    speed: f64,
    rate_hz: f64,
) -> Option<EntryMetrics> {
    let exact = entry_metrics(scenario, speed)?;
    let end = scenario
        .vessel_centre_distance()
        .min(scenario.needle.length);
    let t_end = end / speed;
    let period = 1.0 / rate_hz;
    let (mut peak_sum, mut drop_sum) = (0.0, 0.0);
    for k in 0..SAMPLING_PHASES {
        let mut plant = Plant::new(scenario);
        plant.advance(0.0, 0.0, speed);
        let mut samples: Vec<(f64, f64)> = Vec::new();
        let mut t = period * (k as f64 + 0.5) / SAMPLING_PHASES as f64;
        while t <= t_end {
            samples.push((t, plant.advance(t, t * speed, speed).axial));
            t += period;
        }
        let truth = crate::insertion::ground_truth(scenario, &plant, None);
        let rupture_t = truth.vessel_rupture()?.t_s;
        // The first sample after the rupture still counts: the drop may take longer than the
        // rest of the period.
        let last = samples
            .iter()
            .position(|s| s.0 > rupture_t)
            .unwrap_or(samples.len());
        let window = &samples[..(last + 1).min(samples.len())];
        let (i, peak) = window
            .iter()
            .enumerate()
            .map(|(i, s)| (i, s.1))
            .fold((0, f64::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
        let low = samples[i..]
            .iter()
            .map(|s| s.1)
            .fold(f64::INFINITY, f64::min);
        if !(peak > 0.0) {
            return None;
        }
        peak_sum += peak;
        drop_sum += 100.0 * (peak - low) / peak;
    }
    let n = SAMPLING_PHASES as f64;
    Some(EntryMetrics {
        peak_force_n: peak_sum / n,
        drop_pct: drop_sum / n,
        vessel_deformation_mm: exact.vessel_deformation_mm,
    })
}

/// A summary of one insertion, as `vena simulate` prints it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InsertionSummary {
    /// Entry peak force (noise-free), in N; the trace's maximum when the vessel was not entered.
    pub peak_force_n: f64,
    /// Time of the peak, in s.
    pub peak_time_s: f64,
    /// Drop on entry, in percent (0 when not entered).
    pub drop_pct: f64,
    /// Vessel wall deflection at rupture, in mm.
    pub vessel_deformation_mm: Option<f64>,
    /// Time of lumen entry, in s.
    pub entry_time_s: Option<f64>,
    /// Vertical depth of the tip at lumen entry, in mm.
    pub entry_depth_mm: Option<f64>,
    /// Where the tip ended up.
    pub outcome: SimOutcome,
    /// Lateral displacement of the vessel at the end, in mm.
    pub vessel_shift_mm: f64,
    /// Every rupture.
    pub ruptures: Vec<RuptureTruth>,
    /// Number of samples in the trace.
    pub samples: usize,
}

impl InsertionSummary {
    /// Summarises an insertion of `scenario`.
    pub fn of(scenario: &Scenario, insertion: &Insertion) -> Self {
        let truth = &insertion.truth;
        let metrics = EntryMetrics::of(truth);
        let (peak_force_n, peak_time_s) = match truth.vessel_rupture() {
            Some(r) if metrics.is_some() => (r.force_n, r.t_s),
            _ => insertion
                .trace
                .iter()
                .map(|s| (s.true_axial, s.t))
                .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a }),
        };
        let sin_pitch = scenario.pose.pitch.sin();
        Self {
            peak_force_n,
            peak_time_s,
            drop_pct: metrics.map_or(0.0, |m| m.drop_pct),
            vessel_deformation_mm: truth.vessel_rupture().map(|r| r.deflection_mm),
            entry_time_s: truth.lumen_entry.map(|e| e.t),
            entry_depth_mm: truth.lumen_entry.map(|e| e.feed * sin_pitch * 1e3),
            outcome: SimOutcome::of(truth),
            vessel_shift_mm: truth.vessel_shift * 1e3,
            ruptures: truth.ruptures.clone(),
            samples: insertion.trace.len(),
        }
    }
}
