//! The summary of `vena run` on the devices: what the controller saw, what the devices tell of
//! the ground truth, and how the wire and the loop behaved.

use serde::Serialize;
use vena_control::StopReason;

/// What `vena run --json` prints on the devices, and records as the trial's summary. Times are
/// in s from the controller's start.
#[derive(Serialize)]
pub(super) struct HwRunReport<'a> {
    pub(super) profile: &'a str,
    pub(super) sensor: &'a str,
    pub(super) feed: &'a str,
    pub(super) detector: &'static str,
    pub(super) rate_hz: f64,
    /// As the controller sees it: the ground truth stays with the devices.
    pub(super) outcome: &'static str,
    /// `devices` (the ground truth at rest, from `vena rig-sim`) or `controller`.
    pub(super) outcome_from: &'static str,
    /// What the tip was in at rest, if the devices tell.
    pub(super) medium_at_rest: Option<String>,
    pub(super) stop_reason: Option<&'static str>,
    /// Why the supervisor tripped, if it did (also after the entry's stop: see the outcome rule
    /// in docs/control.md).
    pub(super) abort: Option<&'static str>,
    /// The trial's id in the database (null with --no-record).
    pub(super) trial_id: Option<i64>,
    /// The stop reason with its details.
    pub(super) stop_detail: Option<StopReason>,
    pub(super) phase: &'static str,
    pub(super) contact_t_s: Option<f64>,
    pub(super) detection_t_s: Option<f64>,
    pub(super) stop_t_s: Option<f64>,
    pub(super) rest_t_s: Option<f64>,
    pub(super) rest_axis_mm: Option<f64>,
    /// The peak the detector saw (or the largest force before the stop), in N.
    pub(super) peak_force_n: Option<f64>,
    /// When that peak was, in s.
    pub(super) peak_t_s: Option<f64>,
    /// Drop from that peak to the lowest force before rest, in percent.
    pub(super) drop_pct: Option<f64>,
    pub(super) samples: usize,
    /// How the wire and the loop behaved: the records, the feed's fault, the cycles, the gaps
    /// at the stop.
    #[serde(flatten)]
    pub(super) link: vena_runtime::LinkMetrics,
    /// What the control loop's thread got of real-time priority, and what the host refused.
    pub(super) realtime: &'a vena_rt::Realtime,
    pub(super) trace_csv: String,
    pub(super) force_svg: String,
}

impl HwRunReport<'_> {
    /// The summary as text lines.
    pub(super) fn print_text(&self) -> anyhow::Result<()> {
        outln!(
            "{}: {} over {} and {}: {} (stop: {}{})",
            self.profile,
            self.detector,
            self.sensor,
            self.feed,
            self.outcome,
            self.stop_reason.unwrap_or("-"),
            super::closed_loop::abort_note(self.abort, self.outcome)
        )?;
        outln!(
            "records: {} received, {} lost, {} garbage, {} duplicated, {} reordered; {} cycles, \
             {} late, longest gap {:.2} ms; real-time priority: {}",
            self.link.records_received,
            self.link.records_lost,
            self.link.records_garbage,
            self.link.records_duplicated,
            self.link.records_reordered,
            self.link.cycles,
            self.link.late_cycles,
            self.link.max_cycle_gap_ms,
            match (self.realtime.requested, self.realtime.granted()) {
                (None, _) => "not asked (--no-rt)".to_owned(),
                (Some(p), true) => format!("SCHED_FIFO {p}, memory locked"),
                (Some(_), false) => "refused (see above)".to_owned(),
            }
        )?;
        if let Some(p) = self.peak_force_n {
            outln!(
                "peak {p:.3} N; drop {}",
                self.drop_pct.map_or("-".into(), |d| format!("{d:.1}%"))
            )?;
        }
        if let Some(e) = &self.link.final_stop_error {
            outln!("FINAL STOP FAILED: {e}")?;
        }
        outln!("wrote {} and {}", self.trace_csv, self.force_svg)?;
        Ok(())
    }
}
