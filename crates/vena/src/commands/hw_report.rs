//! The summary of `vena run` on the devices: what the controller saw, what the devices tell of
//! the ground truth, and how the wire and the loop behaved.

use serde::Serialize;
use vena_control::abort_outcome;
use vena_control::{ControllerLog, Outcome, Phase, StopReason};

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
    /// The actuator's fault code bits, if it reported one (stall, over_temperature, …).
    pub(super) feed_fault: Vec<&'static str>,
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
    /// The sensor's record rate measured before the trial, in Hz.
    pub(super) stream_rate_hz: Option<f64>,
    /// The supervisor's sensor watchdog, in s.
    pub(super) watchdog_s: f64,
    /// From the last fresh sensor sample to the stop command, in s.
    pub(super) sensor_gap_at_stop_s: Option<f64>,
    /// The axis's no-reply limit, in s.
    pub(super) axis_no_reply_after_s: f64,
    /// From the last status reply of the axis to the stop command, in s.
    pub(super) axis_gap_at_stop_s: Option<f64>,
    pub(super) records_received: u64,
    pub(super) records_lost: u64,
    /// Datagrams that do not decode and records whose sequence is implausible (PROTOCOLS.md).
    pub(super) records_garbage: u64,
    pub(super) records_duplicated: u64,
    pub(super) records_reordered: u64,
    pub(super) cycles: u64,
    pub(super) late_cycles: u64,
    pub(super) trace_csv: String,
    pub(super) force_svg: String,
}

/// What `vena rig-sim` says about the tip at rest (`GET /vena/truth`).
#[derive(Debug)]
pub(super) struct Truth {
    pub(super) medium: String,
    back_wall: bool,
}

pub(super) fn parse_truth(text: &str) -> Option<Truth> {
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key)?.strip_prefix('='))
            .map(str::trim)
    };
    Some(Truth {
        medium: field("medium")?.to_string(),
        back_wall: field("back_wall")? == "true",
    })
}

/// The outcome: as `vena run` classifies it on the simulated rig when the devices tell the
/// ground truth at rest, else as the controller can judge it (an entry seen is a success). An
/// abort before the needle was at rest decides it ([`abort_outcome`], as on the simulated rig).
pub(super) fn outcome(log: &ControllerLog, phase: Phase, truth: Option<&Truth>) -> Outcome {
    if let Some(o) = abort_outcome(log) {
        return o;
    }
    let stop = log.stop_reason;
    if stop.is_none() && phase == Phase::Aborted {
        return Outcome::Fault;
    }
    let entered = stop == Some(StopReason::VesselEntered);
    match truth {
        Some(t) if t.back_wall => Outcome::BackWall,
        Some(t) if t.medium == "lumen" => Outcome::Success,
        Some(_) if entered => Outcome::FalseStop,
        Some(_) => Outcome::Miss,
        None if entered => Outcome::Success,
        None => Outcome::Miss,
    }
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
            super::closed_loop::abort_note(self.abort)
        )?;
        outln!(
            "records: {} received, {} lost, {} garbage, {} duplicated, {} reordered; {} cycles, \
             {} late",
            self.records_received,
            self.records_lost,
            self.records_garbage,
            self.records_duplicated,
            self.records_reordered,
            self.cycles,
            self.late_cycles
        )?;
        if let Some(p) = self.peak_force_n {
            outln!(
                "peak {p:.3} N; drop {}",
                self.drop_pct.map_or("-".into(), |d| format!("{d:.1}%"))
            )?;
        }
        outln!("wrote {} and {}", self.trace_csv, self.force_svg)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{Truth, outcome};
    use vena_control::{AxisMark, ControllerLog, Outcome, Phase, StopReason, Transition};

    /// An entry's stop at 1.0 s, at rest at 1.1 s, and an abort at `at` s.
    fn log(at: f64, reason: StopReason) -> ControllerLog {
        ControllerLog {
            stop_reason: Some(StopReason::VesselEntered),
            stop_commanded_t: Some(1.0),
            rest: Some(AxisMark {
                t: 1.1,
                position: 0.01,
            }),
            abort: Some(reason),
            transitions: vec![Transition {
                t: at,
                phase: Phase::Aborted,
            }],
            ..ControllerLog::default()
        }
    }

    /// The rule of the simulated rig (docs/control.md): an abort before rest decides, one after
    /// leaves the outcome to where the needle rests; with the ground truth or without it.
    #[test]
    fn an_abort_decides_only_before_rest() {
        let lumen = Truth {
            medium: "lumen".into(),
            back_wall: false,
        };
        for truth in [None, Some(&lumen)] {
            let before = log(1.05, StopReason::OperatorStop);
            assert_eq!(outcome(&before, Phase::Aborted, truth), Outcome::Fault);
            let before = log(1.05, StopReason::ForceLimit { force_n: 2.0 });
            assert_eq!(outcome(&before, Phase::Aborted, truth), Outcome::Overforce);
            let after = log(1.4, StopReason::SensorTimeout { age_s: 0.2 });
            assert_eq!(outcome(&after, Phase::Aborted, truth), Outcome::Success);
        }
    }
}
