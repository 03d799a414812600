//! How the wire and the loop behaved in a trial on the devices: the sensor's records (received,
//! lost, garbage, duplicated, reordered), the feed's fault code, the loop's cycles and late
//! cycles, and the devices' silences at the stop. `vena run --sensor`, `vena ros2` and
//! `vena serve --sensor` report and record the same [`LinkMetrics`] (the record's type).

use vena_control::RunResult;
#[cfg(feature = "devices")]
use vena_hw::driver::DeviceRig;
pub use vena_store::LinkMetrics;

/// What a link counted on its wire in one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct WireCounts {
    /// Sensor records received.
    pub received: u64,
    /// Sensor records lost (not recovered later).
    pub lost: u64,
    /// Datagrams that do not decode and records whose sequence is implausible.
    pub garbage: u64,
    /// Sensor records received twice.
    pub duplicated: u64,
    /// Sensor records received out of order.
    pub reordered: u64,
    /// The actuator's fault code bits, if it reported one (stall, over_temperature, …).
    pub feed_fault: Vec<&'static str>,
    /// The axis's no-reply limit, in s.
    pub axis_no_reply_after_s: f64,
}

#[cfg(feature = "devices")]
impl WireCounts {
    /// The counts of the Net F/T sensor and the LAS actuator of `rig`, whose axis is given up
    /// after `no_reply_after_s` without a reply.
    pub fn of_rig(rig: &DeviceRig, no_reply_after_s: f64) -> WireCounts {
        let c = rig.sensor.counters();
        WireCounts {
            received: c.received,
            lost: c.lost.saturating_sub(c.recovered),
            garbage: rig.sensor.garbage(),
            duplicated: c.duplicated,
            reordered: c.reordered,
            feed_fault: rig.feed.fault_code().names(),
            axis_no_reply_after_s: no_reply_after_s,
        }
    }
}

/// The wire's and the loop's counters of `run`, whose link counted `wire`, under a sensor
/// watchdog of `watchdog_s` (s), as its summary reports and its record keeps them.
pub fn link_metrics(run: &RunResult, wire: WireCounts, watchdog_s: f64) -> LinkMetrics {
    LinkMetrics {
        stream_rate_hz: run.stream_rate_hz,
        watchdog_s,
        sensor_gap_at_stop_s: run.sensor_gap_at_stop,
        axis_no_reply_after_s: wire.axis_no_reply_after_s,
        axis_gap_at_stop_s: run.axis_gap_at_stop,
        records_received: wire.received,
        records_lost: wire.lost,
        records_garbage: wire.garbage,
        records_duplicated: wire.duplicated,
        records_reordered: wire.reordered,
        feed_fault: wire.feed_fault.iter().map(|&f| f.to_owned()).collect(),
        cycles: run.cycles,
        late_cycles: run.late_cycles,
        max_cycle_gap_ms: run.max_cycle_gap * 1e3,
        final_stop_error: run.final_stop_error.clone(),
    }
}
