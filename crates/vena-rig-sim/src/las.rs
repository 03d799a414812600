//! The simulated LAS actuator on a pty: decodes request frames, moves the rig's feed axis,
//! replies.

use std::fs::File;
use std::io::{Read, Write};
use std::sync::atomic::Ordering;
use std::time::Duration;

use vena_hal::{AxisCommand, FeedAxis};

use super::Shared;
use vena_hw::las::{
    LasCommand, LasConfig, LasControlMode, LasFault, LasFrameDecoder, LasReply, LasRequest,
    LasStatus, LasValues,
};

/// How fast a move goes in positioning mode, in m/s: the actuator's own (full) speed, as the
/// target speed acts in speed mode only.
const POSITIONING_SPEED: f64 = 0.025;

/// Where the actuator is going.
#[derive(Debug, Default)]
struct Motion {
    /// The control mode (positioning after power-up).
    speed_mode: bool,
    /// Target speed (used in speed mode), in m/s.
    speed: f64,
    /// Target of the move in progress, in m, and its direction.
    target: Option<(f64, f64)>,
    /// Last target, in counts (for the status block).
    target_counts: i16,
}

pub(super) fn serve(shared: &Shared, mut master: File, _slave: File, config: LasConfig) {
    // Replies never block the actuator: when the host does not read its side, the line's
    // buffer fills and the replies that do not fit are lost, as on a real serial line
    // (a blocking write would hang here, and the devices' shutdown with it).
    if vena_hw::serial::set_nonblocking(&master).is_err() {
        return;
    }
    let mut decoder = LasFrameDecoder::requests();
    let mut motion = Motion {
        speed: 0.01,
        ..Motion::default()
    };
    let mut buf = [0_u8; 512];
    let mut subject = shared.subjects.load(Ordering::Acquire);
    while !shared.stopping() {
        // A fresh subject: the needle is withdrawn and at rest; the last move is forgotten.
        let now_subject = shared.subjects.load(Ordering::Acquire);
        if now_subject != subject {
            subject = now_subject;
            motion.target = None;
            motion.target_counts = 0;
        }
        tick(shared, &mut motion);
        match vena_hw::readiness::wait_readable(&master, Duration::from_millis(1)) {
            Ok(true) => {}
            Ok(false) => continue,
            Err(_) => {
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
        }
        let n = match master.read(&mut buf) {
            Ok(n) => n,
            Err(_) => {
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
        };
        for frame in decoder.push(&buf[..n]) {
            let Ok(frame) = frame else { continue };
            let Ok(request) = LasRequest::from_frame(&frame) else {
                continue;
            };
            if request.id() != config.id && request.id() != 0xFF {
                continue;
            }
            let reply = execute(shared, &config, &mut motion, &request);
            if shared.fault(shared.faults.feed_silent_after_s) {
                continue;
            }
            if let Some(reply) = reply {
                let _ = master.write_all(&reply.encode());
            }
        }
    }
}

/// Stops the axis once it has reached the target of its move.
fn tick(shared: &Shared, motion: &mut Motion) {
    let Some((target, direction)) = motion.target else {
        return;
    };
    let mut rig = shared.lock();
    let t = shared.now();
    let Ok(state) = FeedAxis::read(&mut *rig, t) else {
        return;
    };
    if (state.position - target) * direction >= 0.0 {
        let _ = rig.write(t, AxisCommand::Stop);
        motion.target = None;
    }
}

fn execute(
    shared: &Shared,
    config: &LasConfig,
    motion: &mut Motion,
    request: &LasRequest,
) -> Option<LasReply> {
    let mut rig = shared.lock();
    let t = shared.now();
    for command in config.commands(request) {
        match command {
            LasCommand::SetSpeed { raw } => motion.speed = config.speed_of_raw(raw),
            LasCommand::SetControlMode { code } => {
                motion.speed_mode = LasControlMode::from_code(code) == Some(LasControlMode::Speed);
            }
            LasCommand::MoveTo { counts } => {
                motion.target_counts = counts;
                let target = config.position_mm(counts) * 1e-3;
                let position = FeedAxis::read(&mut *rig, t).map_or(0.0, |s| s.position);
                let direction = (target - position).signum();
                if (target - position).abs() < 0.5 / config.counts_per_mm * 1e-3 {
                    let _ = rig.write(t, AxisCommand::Stop);
                    motion.target = None;
                } else {
                    let speed = if motion.speed_mode {
                        motion.speed
                    } else {
                        POSITIONING_SPEED
                    };
                    let _ = rig.write(t, AxisCommand::Velocity(direction * speed));
                    motion.target = Some((target, direction));
                }
            }
            LasCommand::EmergencyStop | LasCommand::Pause => {
                let _ = rig.write(t, AxisCommand::Stop);
                motion.target = None;
            }
            LasCommand::ReadStatus
            | LasCommand::ReadRegisters { .. }
            | LasCommand::ClearFault
            | LasCommand::WriteOther { .. } => {}
        }
    }
    match request {
        LasRequest::ReadStatus { .. } => Some(LasReply::Status {
            id: config.id,
            status: status_block(shared, config, motion, &mut *rig, t)?,
        }),
        LasRequest::ReadRegisters {
            register, count, ..
        } => Some(LasReply::Registers {
            id: config.id,
            register: *register,
            // More registers than a frame holds get no reply.
            values: LasValues::try_from(&[0; 255][..usize::from(*count)]).ok()?,
        }),
        LasRequest::WriteRegisters { register, .. } => Some(LasReply::Written {
            id: config.id,
            register: *register,
            status: status_block(shared, config, motion, &mut *rig, t)?,
        }),
    }
}

/// The status block now: positions, temperature, fault code (stall, from the fault flag).
fn status_block(
    shared: &Shared,
    config: &LasConfig,
    motion: &Motion,
    rig: &mut dyn FeedAxis,
    t: f64,
) -> Option<LasStatus> {
    let state = rig.read(t).ok()?;
    let counts = (state.position * 1e3 * config.counts_per_mm)
        .round()
        .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
    let fault = if state.fault.is_some() || shared.fault(shared.faults.feed_fault_after_s) {
        LasFault::STALL
    } else {
        LasFault::NONE
    };
    Some(LasStatus {
        target_position: motion.target_counts,
        actual_position: counts,
        temperature_c: 30,
        fault,
        ..LasStatus::default()
    })
}
