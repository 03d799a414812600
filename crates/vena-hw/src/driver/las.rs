//! The LAS actuator on a serial line as a [`FeedAxis`]: a velocity command becomes "speed mode
//! (once), set the target speed, move to a target one horizon of travel ahead" (renewed as the
//! axis nears it), a stop becomes "pause". A host that dies mid-move leaves the needle at most
//! one horizon (1 mm at 10 mm/s) further on, not at the end of the stroke.
//!
//! Status is pipelined: each read takes the replies that have arrived (without waiting), then
//! asks for the next status block if none is on its way. In a loop that reads at least every
//! [`LasAxisConfig::fresh_within`] a read never waits for the actuator (not even a silent one),
//! so a stop is written in the cycle that decides it, and the position it reports was asked for
//! one cycle before. A read after a longer pause (and the first) waits, at most the reply
//! timeout, for a fresh status.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

use vena_hal::{AxisCommand, AxisFault, AxisState, FeedAxis, HwError};

use crate::las::{
    LasConfig, LasControlMode, LasFault, LasFrameBytes, LasFrameDecoder, LasReply, LasRequest,
    LasStatus,
};

const DEVICE: &str = "feed axis";
/// Positions kept for the velocity estimate, at most: the window (10 ms) holds about ten in a
/// 1 kHz loop; a faster one estimates over the newest 64. The deque never grows past this, so a
/// read never allocates.
const HISTORY: usize = 64;

/// How the driver talks to the actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LasAxisConfig {
    /// Register map and scale (default: the simulated actuator's, [`crate::defaults::sim_las_config`]).
    pub las: LasConfig,
    /// Line speed, in bit/s (default: 921600, the factory setting of the TTL ("D") models; the
    /// RS-485 ones default to 115200). Ignored by a pseudo-terminal.
    pub baud: u32,
    /// A status request without a reply for this long is counted unanswered and asked again
    /// (default 3 ms); the first read waits this long for the first status.
    pub reply_timeout: Duration,
    /// Without a reply for this long, in s (default 0.05), and to
    /// [`LasAxisConfig::no_reply_requests`] status requests in a row, the axis reports
    /// [`AxisFault::NoReply`].
    pub no_reply_after: f64,
    /// Status requests in a row left unanswered before [`AxisFault::NoReply`] (default 5, so
    /// that a host that was itself not scheduled for a while does not blame the axis).
    pub no_reply_requests: u32,
    /// Window of the velocity estimate from positions, in s (default 0.01).
    pub velocity_window: f64,
    /// How far ahead a move's target is, in time at the commanded speed (default 100 ms: 1 mm
    /// at 10 mm/s). It is renewed when half of it is left; a host late by more than that
    /// pauses the axis at the target. If the host dies mid-move, the actuator stops by itself
    /// within it.
    pub move_horizon: Duration,
    /// A read that comes this long after the one before, with a status asked for longer ago
    /// than this, waits (at most the reply timeout) for a new one (default 10 ms).
    pub fresh_within: Duration,
}

impl Default for LasAxisConfig {
    fn default() -> Self {
        Self {
            las: crate::defaults::sim_las_config(),
            baud: 921_600,
            reply_timeout: Duration::from_millis(3),
            no_reply_after: 0.05,
            no_reply_requests: 5,
            velocity_window: 0.01,
            fresh_within: Duration::from_millis(10),
            move_horizon: Duration::from_millis(100),
        }
    }
}

/// The actuator as a [`FeedAxis`].
#[derive(Debug)]
pub struct LasAxis {
    port: File,
    config: LasAxisConfig,
    decoder: LasFrameDecoder,
    last_sent: Option<AxisCommand>,
    /// Whether speed mode has been selected.
    speed_mode: bool,
    /// Target of the move in progress, in mm.
    target_mm: Option<f64>,
    /// The status request's bytes (the same every cycle).
    status_request: LasFrameBytes,
    last_reply: Option<f64>,
    /// When the status request on its way was sent (the newest, if several are).
    pending: Option<Instant>,
    /// When the status in hand was asked for.
    status_asked: Option<Instant>,
    /// When `read` was last called.
    last_read: Option<Instant>,
    unanswered: u32,
    history: VecDeque<(f64, f64)>,
    state: AxisState,
    fault_code: LasFault,
}

impl LasAxis {
    /// Opens the serial device at `path`.
    pub fn open(path: &str, config: LasAxisConfig) -> Result<LasAxis, HwError> {
        config
            .las
            .validate()
            .map_err(|e| HwError::failed(DEVICE, "its register map", e))?;
        let port = crate::serial::open_serial(path, config.baud)
            .map_err(|e| HwError::failed(DEVICE, path.to_string(), e))?;
        let status_request = config.las.read_status().encode();
        Ok(LasAxis {
            status_request,
            port,
            config,
            decoder: LasFrameDecoder::replies(),
            last_sent: None,
            speed_mode: false,
            target_mm: None,
            last_reply: None,
            pending: None,
            status_asked: None,
            last_read: None,
            unanswered: 0,
            history: VecDeque::with_capacity(HISTORY),
            state: AxisState::default(),
            fault_code: LasFault::NONE,
        })
    }

    fn send(&mut self, request: &LasRequest) -> Result<(), HwError> {
        // Encoded into a fixed array on the stack: a write allocates nothing.
        self.port
            .write_all(&request.encode())
            .map_err(|e| HwError::failed(DEVICE, "writing a frame", e))
    }

    /// The first nonzero fault code the actuator reported (kept after it clears), else none.
    pub fn fault_code(&self) -> LasFault {
        self.fault_code
    }

    /// When the newest status reply arrived (on the caller's clock, as given to `read`).
    pub fn last_reply_t(&self) -> Option<f64> {
        self.last_reply
    }

    /// Whether a status reply has come since the axis was opened.
    pub fn has_status(&self) -> bool {
        self.last_reply.is_some()
    }

    /// Takes the bytes that have arrived, without waiting (or waiting at most `wait` for the
    /// first); the newest status block among them.
    fn take_replies(&mut self, wait: Duration) -> Result<Option<LasStatus>, HwError> {
        let deadline = Instant::now() + wait;
        let mut buf = [0_u8; 256];
        let mut status = None;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let readable = crate::readiness::wait_readable(&self.port, left)
                .map_err(|e| HwError::failed(DEVICE, "waiting for a reply", e))?;
            if !readable {
                if left.is_zero() || status.is_some() {
                    return Ok(status);
                }
                continue;
            }
            let n = match self.port.read(&mut buf) {
                // Readable and empty: the other side closed the line (a pty whose actuator
                // went away). Poll says readable from now on: returning is the only way out.
                Ok(0) => {
                    return Err(HwError::failed(
                        DEVICE,
                        "reading",
                        std::io::Error::new(std::io::ErrorKind::UnexpectedEof, "the line closed"),
                    ));
                }
                Ok(n) => n,
                // Readable, yet nothing to take: the line is non-blocking (`open_serial`).
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    if left.is_zero() {
                        return Ok(status);
                    }
                    continue;
                }
                Err(e) => return Err(HwError::failed(DEVICE, "reading", e)),
            };
            self.decoder.feed(&buf[..n], |event| {
                if let Ok(frame) = event
                    && let Ok(LasReply::Status { status: s, .. }) = LasReply::from_frame(&frame)
                {
                    status = Some(s);
                }
            });
            if status.is_some() && wait > Duration::ZERO {
                return Ok(status);
            }
        }
    }

    /// A status block arrived at `now`: it was measured when it was asked for.
    fn apply(&mut self, now: f64, status: LasStatus) {
        let asked = self.pending.take().unwrap_or_else(Instant::now);
        self.status_asked = Some(asked);
        self.last_reply = Some(now);
        self.unanswered = 0;
        let measured = now - asked.elapsed().as_secs_f64();
        if !self.fault_code.is_fault() {
            self.fault_code = status.fault;
        }
        let position = self.config.las.position_mm(status.actual_position) * 1e-3;
        if self.history.len() == HISTORY {
            self.history.pop_front();
        }
        self.history.push_back((measured, position));
        // Keep the newest sample older than the window: the estimate spans at least it.
        while self.history.len() > 2
            && self
                .history
                .get(1)
                .is_some_and(|&(t, _)| measured - t >= self.config.velocity_window)
        {
            self.history.pop_front();
        }
        let velocity = match self.history.front() {
            Some(&(t0, p0)) if measured - t0 > 1e-4 => (position - p0) / (measured - t0),
            _ => self.state.velocity,
        };
        self.state = AxisState {
            position,
            velocity,
            fault: status.fault.is_fault().then_some(AxisFault::Drive),
        };
    }

    fn request_status(&mut self) -> Result<(), HwError> {
        self.port
            .write_all(&self.status_request)
            .map_err(|e| HwError::failed(DEVICE, "writing a frame", e))?;
        self.pending = Some(Instant::now());
        Ok(())
    }
}

impl FeedAxis for LasAxis {
    fn has_status(&self) -> bool {
        self.last_reply.is_some()
    }

    fn last_status_t(&self) -> Option<f64> {
        self.last_reply
    }

    fn read(&mut self, now: f64) -> Result<AxisState, HwError> {
        if let Some(status) = self.take_replies(Duration::ZERO)? {
            self.apply(now, status);
        }
        match self.pending {
            None => self.request_status()?,
            Some(sent) if sent.elapsed() >= self.config.reply_timeout => {
                self.unanswered = self.unanswered.saturating_add(1);
                self.request_status()?;
            }
            Some(_) => {}
        }
        // Only a caller back from a pause waits (and the first read): a loop reading every cycle
        // never does, even while the axis is silent.
        let paused = self
            .last_read
            .is_none_or(|at| at.elapsed() > self.config.fresh_within);
        let stale = self
            .status_asked
            .is_none_or(|asked| asked.elapsed() > self.config.fresh_within);
        self.last_read = Some(Instant::now());
        if paused
            && stale
            && let Some(status) = self.take_replies(self.config.reply_timeout)?
        {
            self.apply(now, status);
        }
        let since = self.last_reply.map_or(f64::INFINITY, |t| now - t);
        if since > self.config.no_reply_after && self.unanswered >= self.config.no_reply_requests {
            self.state.fault = Some(AxisFault::NoReply);
        }
        Ok(self.state)
    }

    fn write(&mut self, _now: f64, command: AxisCommand) -> Result<(), HwError> {
        let las = self.config.las;
        match command {
            AxisCommand::Velocity(v) if v != 0.0 => {
                // The target is one horizon of travel ahead, renewed when half of it is left:
                // if the host dies, the actuator stops by itself within the horizon.
                let position_mm = self.state.position * 1e3;
                let ahead_mm = v.abs() * 1e3 * self.config.move_horizon.as_secs_f64();
                let target_mm = (position_mm + v.signum() * ahead_mm).clamp(0.0, las.stroke_mm);
                let same = self.last_sent == Some(command);
                if same
                    && self.target_mm.is_some_and(|t| {
                        (t - position_mm).abs() >= ahead_mm / 2.0
                            || (t - target_mm).abs() < 0.5 / las.counts_per_mm
                    })
                {
                    return Ok(());
                }
                // The target speed acts in speed mode only; the mode is kept across moves.
                if !self.speed_mode {
                    self.send(&las.set_control_mode(LasControlMode::Speed))?;
                    self.speed_mode = true;
                }
                if !same {
                    self.send(&las.set_speed(las.speed_raw(v)))?;
                }
                let request = las
                    .move_to(target_mm)
                    .map_err(|e| HwError::failed(DEVICE, "a move", e))?;
                self.send(&request)?;
                self.target_mm = Some(target_mm);
            }
            AxisCommand::Velocity(_) | AxisCommand::Stop => {
                if self.last_sent == Some(command) {
                    return Ok(());
                }
                self.send(&las.pause())?;
                self.target_mm = None;
            }
        }
        self.last_sent = Some(command);
        Ok(())
    }
}

impl Drop for LasAxis {
    /// A driver going away (an error, a panic unwinding) leaves the axis paused.
    fn drop(&mut self) {
        let _ = self.send(&self.config.las.pause());
    }
}
