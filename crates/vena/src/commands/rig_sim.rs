//! `vena rig-sim`: the simulated rig on the real protocols, until SIGINT or SIGTERM.

use std::io::Write as _;
use std::net::SocketAddr;

use vena_hw::driver::Mounting;
use vena_rig::profile_rig;
use vena_rig_sim::{DeviceConfig, DeviceFaults, RigDevices};

use crate::cli::RigSimArgs;
use crate::error::bad;

/// Resolves `HOST:PORT`.
pub fn socket_addr(flag: &str, text: &str) -> anyhow::Result<SocketAddr> {
    vena_runtime::hw::socket_addr(flag, text).map_err(super::hw_run::wiring_error)
}

fn pct(flag: &str, v: f64) -> anyhow::Result<f64> {
    if v.is_finite() && (0.0..=100.0).contains(&v) {
        Ok(v)
    } else {
        Err(bad(format!(
            "{flag} {} is out of range: must be 0..100",
            crate::output::exact(v)
        )))
    }
}

pub(super) fn after(flag: &str, v: Option<f64>) -> anyhow::Result<Option<f64>> {
    match v {
        Some(s) if !(s.is_finite() && s >= 0.0) => Err(bad(format!(
            "{flag} {} is out of range: must be at least 0 s",
            crate::output::exact(s)
        ))),
        _ => Ok(v),
    }
}

/// The simulated stage controller (Grbl on a pty), parked at the workspace's origin with the
/// needle's hub at half the z travel, with the `--stage-*` faults, counted from the end of its
/// first move (a trial's positioning), so that they fall in the insertion.
fn stage_controller(
    args: &RigSimArgs,
    rig: &vena_control::RigConfig,
) -> anyhow::Result<vena_rig_sim::GrblPeer> {
    let faults = vena_rig::StageFaults {
        alarm: after("--stage-alarm-after-s", args.stage_alarm_after_s)?.map(|t| (t, 1)),
        limit: after("--stage-limit-after-s", args.stage_limit_after_s)?.map(|t| (t, 0)),
        lost_status: after("--stage-silent-after-s", args.stage_silent_after_s)?,
        drift: after("--stage-drift-after-s", args.stage_drift_after_s)?.map(|t| (t, 2, 1e-3)),
    };
    vena_rig_sim::GrblPeer::start_after_first_move(
        sim_stages(args, rig),
        faults,
        args.stage_garbage,
    )
    .map_err(|e| anyhow::anyhow!("the stage controller's pty: {e}"))
}

/// The simulated stages, parked at the workspace's origin with the needle's hub at half the z
/// travel.
pub(super) fn sim_stages(args: &RigSimArgs, rig: &vena_control::RigConfig) -> vena_rig::SimStages {
    let z = rig.stages.z.travel_mm * 0.5e-3;
    vena_rig::SimStages::new(
        rig,
        vena_hal::StageJoints::new(0.0, 0.0, z, 0.0, 0.0),
        vena_rig::SimStagesConfig {
            seed: args.seed,
            ..vena_rig::SimStagesConfig::default()
        },
    )
}

/// Runs `vena rig-sim`.
pub fn run(args: &RigSimArgs) -> anyhow::Result<()> {
    super::check_rate(args.rate)?;
    let rig_config = super::closed_loop::load_rig(args.rig.as_deref())?;
    let (rig, setup) = profile_rig(&args.profile, args.rate, args.seed, rig_config.axis())?;
    let stages = stage_controller(args, &rig_config)?;
    let faults = DeviceFaults {
        loss_pct: pct("--loss", args.loss)?,
        reorder_pct: pct("--reorder", args.reorder)?,
        duplicate_pct: pct("--duplicate", args.duplicate)?,
        stall_after_s: after("--stall-after-s", args.stall_after_s)?,
        status_error_after_s: after("--status-error-after-s", args.status_error_after_s)?,
        saturate_after_s: after("--saturate-after-s", args.saturate_after_s)?,
        feed_silent_after_s: after("--feed-silent-after-s", args.feed_silent_after_s)?,
        feed_fault_after_s: after("--feed-fault-after-s", args.feed_fault_after_s)?,
        impedance_silent_after_s: after(
            "--impedance-silent-after-s",
            args.impedance_silent_after_s,
        )?,
    };
    let mounting = Mounting::from_axis(&args.axial)
        .ok_or_else(|| bad(format!("--axial {}: must be +z or -z", args.axial)))?;
    let config = DeviceConfig {
        netft: socket_addr("--netft", &args.netft)?,
        http: socket_addr("--http", &args.http)?,
        rate_hz: setup.sensor.rate_hz,
        faults,
        seed: args.seed,
        mounting,
        rt_priority: args.rt.priority()?,
        impedance: args
            .impedance
            .as_deref()
            .map(|a| socket_addr("--impedance", a))
            .transpose()?,
        ..DeviceConfig::default()
    };
    let (tx, rx) = std::sync::mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = tx.send(());
    })?;
    let devices = RigDevices::start(rig, &config)?;
    for (thread, rt) in devices.realtime() {
        if let Some(line) = rt.note(thread) {
            eprintln!("{line}");
        }
    }
    outln!("netft: udp://{}", devices.netft_addr())?;
    outln!("http: http://{}", devices.http_addr())?;
    outln!("feed: {}", devices.feed_path())?;
    if let Some(addr) = devices.impedance_addr() {
        outln!("impedance: tcp://{addr}")?;
    }
    outln!("stages: {}", stages.path())?;
    std::io::stdout().flush()?;
    let _ = rx.recv();
    devices.shutdown();
    Ok(())
}
