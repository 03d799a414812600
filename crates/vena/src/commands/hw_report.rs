//! The summary of `vena run` on the devices: what the controller saw, what the devices tell of
//! the ground truth, and how the wire and the loop behaved.

use serde::Serialize;
use vena_control::StopReason;
use vena_store::{LinkMetrics, TrialMetrics};

/// What `vena run --json` prints on the devices: the trial's summary as recorded (its
/// metrics, [`vena_store::TrialMetrics`]) with this run's own keys. Times are in s from the
/// controller's start.
#[derive(Serialize)]
pub(super) struct HwRunReport<'a> {
    pub(super) profile: &'a str,
    pub(super) sensor: &'a str,
    pub(super) feed: &'a str,
    pub(super) detector: &'static str,
    pub(super) rate_hz: f64,
    /// The trial's id in the database (null with --no-record).
    pub(super) trial_id: Option<i64>,
    /// The summary, as the record keeps it (the outcome as the controller, or the devices'
    /// ground truth at rest, judge it; the link's counters).
    #[serde(flatten)]
    pub(super) metrics: TrialMetrics,
    /// The stop reason with its details.
    pub(super) stop_detail: Option<StopReason>,
    /// What the control loop's thread got of real-time priority, and what the host refused.
    pub(super) realtime: &'a vena_rt::Realtime,
    pub(super) trace_csv: String,
    pub(super) force_svg: String,
    /// The vein image the stages' pose was planned from (--target-image), as the record's
    /// configuration has it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) target_image: Option<&'a vena_store::ImageSite>,
}

impl HwRunReport<'_> {
    /// The wire's and the loop's counters (always there on the devices).
    pub(super) fn link(&self) -> Option<&LinkMetrics> {
        self.metrics.link.as_ref()
    }

    /// The summary as text lines.
    pub(super) fn print_text(&self) -> anyhow::Result<()> {
        outln!(
            "{}: {} over {} and {}: {} (stop: {}{})",
            self.profile,
            self.detector,
            self.sensor,
            self.feed,
            self.metrics.outcome.map_or("-", |o| o.as_str()),
            self.metrics.stop_reason.as_deref().unwrap_or("-"),
            super::closed_loop::abort_note(self.metrics.abort.as_deref(), self.metrics.outcome)
        )?;
        if let Some(line) = super::closed_loop::confirmation_line(&self.metrics) {
            outln!("{line}")?;
        }
        if let Some(link) = self.link() {
            outln!(
                "records: {} received, {} lost, {} garbage, {} duplicated, {} reordered; {} cycles, \
             {} late, longest gap {:.2} ms; real-time priority: {}",
                link.records_received,
                link.records_lost,
                link.records_garbage,
                link.records_duplicated,
                link.records_reordered,
                link.cycles,
                link.late_cycles,
                link.max_cycle_gap_ms,
                match (self.realtime.requested, self.realtime.granted()) {
                    (None, _) => "not asked (--no-rt)".to_owned(),
                    (Some(p), true) => format!("SCHED_FIFO {p}, memory locked"),
                    (Some(_), false) => "refused (see above)".to_owned(),
                }
            )?;
        }
        if let Some(site) = self.target_image {
            outln!("{}", super::closed_loop::site_text(site))?;
        }
        if let Some(p) = &self.metrics.positioning {
            outln!("{}", super::closed_loop::positioning_text(p))?;
        }
        if let Some(p) = self.metrics.peak_force_n {
            outln!(
                "peak {p:.3} N; drop {}",
                self.metrics
                    .drop_pct
                    .map_or("-".into(), |d| format!("{d:.1}%"))
            )?;
        }
        if let Some(e) = self.link().and_then(|l| l.final_stop_error.as_ref()) {
            outln!("FINAL STOP FAILED: {e}")?;
        }
        outln!("wrote {} and {}", self.trace_csv, self.force_svg)?;
        Ok(())
    }
}
