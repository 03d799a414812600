//! A Grbl / grblHAL motion controller on a serial line as the [`Positioner`] of the five stage
//! axes X Y Z A B ([`crate::grbl`]). Opening it soft-resets the controller and waits for its
//! banner (a device that answers anything else is refused), then unlocks (`$X`) or homes
//! (`$H`) and checks that its status reports hold five machine positions. A move is one
//! `G90 G21 G1` line at the slowest axis's speed; it is done when the controller reports
//! `Idle` with every axis within its accuracy of the target. While a move runs and between
//! moves, status is asked with `?` once per status period; every wait is bounded in time and
//! in reads, and every bad line is an error naming it.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

use vena_hal::{
    HwError, Positioner, STAGE_AXES, StageAxisModel, StageError, StageJoints, StageMotion,
    StageMove, StageStatus,
};

use crate::grbl::{
    GRBL_BAUD, GrblCommand, GrblError, GrblReply, GrblState, GrblStatus, alarm_meaning,
    error_meaning,
};
use crate::lcr::{LcrError, LineDecoder};

const DEVICE: &str = "stage controller";
/// Lines held between reads at most (a controller that floods the line loses the oldest).
const MAX_HELD: usize = 64;

/// How the driver talks to the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrblStagesConfig {
    /// Line speed, in bit/s (default 115200, Grbl's). Ignored by a pseudo-terminal.
    pub baud: u32,
    /// From the soft reset to the banner, and to the answer of `$X`, at most (default 2 s).
    pub connect_timeout: Duration,
    /// From a line to its `ok` / `error:n`, at most (default 0.5 s).
    pub reply_timeout: Duration,
    /// Between status requests (default 10 ms: 100 Hz, which grblHAL serves; Grbl 1.1 on an
    /// AVR asks for 5 to 10 Hz in a GUI, and answers within 5 to 20 ms).
    pub status_period: Duration,
    /// A move that is not settled within this is a timeout (default 30 s).
    pub move_timeout: Duration,
    /// Without a status report for this long, a move fails (default 0.25 s).
    pub lost_status_after: Duration,
    /// Whether opening homes the axes (`$H`) rather than unlocking them (`$X`) (default
    /// false).
    pub home: bool,
}

impl Default for GrblStagesConfig {
    fn default() -> Self {
        Self {
            baud: GRBL_BAUD,
            connect_timeout: Duration::from_secs(2),
            reply_timeout: Duration::from_millis(500),
            status_period: Duration::from_millis(10),
            move_timeout: Duration::from_secs(30),
            lost_status_after: Duration::from_millis(250),
            home: false,
        }
    }
}

/// The controller as a [`Positioner`].
#[derive(Debug)]
pub struct GrblStages {
    port: File,
    path: String,
    axes: [StageAxisModel; 5],
    config: GrblStagesConfig,
    decoder: LineDecoder,
    /// Lines decoded and not yet taken.
    held: VecDeque<Result<GrblReply, GrblError>>,
    banner: String,
    epoch: Instant,
    status_asked: Option<Instant>,
    newest: Option<StageStatus>,
    /// The last `ALARM:n` code, until a move is accepted.
    alarm: Option<u16>,
}

fn io_failed(detail: impl Into<String>) -> impl FnOnce(std::io::Error) -> HwError {
    let detail = detail.into();
    move |e| HwError::failed(DEVICE, detail, e)
}

fn device(detail: impl Into<String>) -> HwError {
    HwError::Device {
        device: DEVICE,
        detail: detail.into(),
    }
}

impl GrblStages {
    /// Opens the controller at `path` for the stage `axes` (the rig's, in SI).
    ///
    /// # Errors
    /// [`HwError`]: the line cannot be opened; no banner within the connect timeout; a line
    /// that is not Grbl's (the device is something else); `$X` / `$H` refused; status
    /// reports without five machine positions.
    pub fn open(
        path: &str,
        axes: [StageAxisModel; 5],
        config: GrblStagesConfig,
    ) -> Result<Self, HwError> {
        let port =
            crate::serial::open_serial(path, config.baud).map_err(io_failed(path.to_owned()))?;
        let mut stages = Self {
            port,
            path: path.to_owned(),
            axes,
            config,
            decoder: LineDecoder::new(),
            held: VecDeque::new(),
            banner: String::new(),
            epoch: Instant::now(),
            status_asked: None,
            newest: None,
            alarm: None,
        };
        stages.send(GrblCommand::SoftReset)?;
        stages.banner = stages.wait_banner()?;
        let (unlock, timeout) = if config.home {
            (GrblCommand::Home, config.move_timeout)
        } else {
            (GrblCommand::Unlock, config.connect_timeout)
        };
        stages.send(unlock)?;
        stages.wait_answer(&unlock, timeout)?;
        stages.alarm = None;
        stages.send(GrblCommand::Status)?;
        stages.status_asked = Some(Instant::now());
        stages
            .wait_status(config.connect_timeout)?
            .ok_or_else(|| HwError::Timeout {
                device: DEVICE,
                detail: format!(
                    "{path}: no status report within {:.3} s of '?'",
                    config.connect_timeout.as_secs_f64()
                ),
            })?;
        Ok(stages)
    }

    /// The banner the controller answered the soft reset with.
    pub fn banner(&self) -> &str {
        &self.banner
    }

    fn now(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    fn send(&mut self, command: GrblCommand) -> Result<(), HwError> {
        self.port
            .write_all(&command.encode())
            .map_err(io_failed(format!("{}: writing {command:?}", self.path)))
    }

    /// Takes the bytes that have arrived, waiting at most `wait` for the first.
    fn receive(&mut self, wait: Duration) -> Result<(), HwError> {
        let mut buf = [0_u8; 512];
        let deadline = Instant::now() + wait;
        // Bounded: a controller that floods the line cannot hold the caller.
        for _ in 0..16 {
            let left = deadline.saturating_duration_since(Instant::now());
            let readable = crate::readiness::wait_readable(&self.port, left)
                .map_err(io_failed("waiting for a reply"))?;
            if !readable {
                return Ok(());
            }
            match self.port.read(&mut buf) {
                Ok(0) => {
                    return Err(device(format!("{}: the line closed", self.path)));
                }
                Ok(n) => {
                    let held = &mut self.held;
                    self.decoder.feed(&buf[..n], |line| {
                        if held.len() == MAX_HELD {
                            held.pop_front();
                        }
                        held.push_back(match line {
                            Ok(line) => GrblReply::decode(line),
                            Err(LcrError::TooLong { len }) => Err(GrblError::TooLong { len }),
                            Err(_) => Err(GrblError::TooLong { len: 0 }),
                        });
                    });
                    if !self.held.is_empty() {
                        return Ok(());
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io_failed("reading")(e)),
            }
        }
        Ok(())
    }

    /// The next held line, with push messages taken in (an alarm remembered, a status kept):
    /// `None` when none is held.
    fn next_line(&mut self, t: f64) -> Result<Option<GrblReply>, HwError> {
        let Some(line) = self.held.pop_front() else {
            return Ok(None);
        };
        let reply = line.map_err(|e| device(format!("{}: {e}", self.path)))?;
        match &reply {
            GrblReply::Alarm(code) => self.alarm = Some(*code),
            GrblReply::Status(s) => self.newest = Some(self.stage_status(s, t)?),
            _ => {}
        }
        Ok(Some(reply))
    }

    fn wait_banner(&mut self) -> Result<String, HwError> {
        let deadline = Instant::now() + self.config.connect_timeout;
        for _ in 0..1000 {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            self.receive(left)?;
            while let Some(line) = self.held.pop_front() {
                match line {
                    Ok(GrblReply::Banner {
                        firmware,
                        version,
                        rest,
                    }) => {
                        return Ok(format!("{firmware} {version} {rest}").trim_end().to_owned());
                    }
                    // What a controller may have had on its way before the reset.
                    Ok(
                        GrblReply::Ok
                        | GrblReply::Error(_)
                        | GrblReply::Alarm(_)
                        | GrblReply::Status(_)
                        | GrblReply::Feedback(_)
                        | GrblReply::Empty,
                    ) => {}
                    Err(e) => {
                        return Err(device(format!(
                            "{}: not a Grbl controller: it answered the soft reset with {e}",
                            self.path
                        )));
                    }
                }
            }
        }
        Err(HwError::Timeout {
            device: DEVICE,
            detail: format!(
                "{}: no Grbl banner within {:.3} s of a soft reset (not a Grbl controller, or \
                 another baud rate?)",
                self.path,
                self.config.connect_timeout.as_secs_f64()
            ),
        })
    }

    /// Waits for the `ok` / `error:n` of `command`.
    fn wait_answer(&mut self, command: &GrblCommand, timeout: Duration) -> Result<(), HwError> {
        let deadline = Instant::now() + timeout;
        let text = String::from_utf8_lossy(&command.encode())
            .trim_end()
            .to_owned();
        for _ in 0..10_000 {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            self.receive(left)?;
            while let Some(reply) = self.next_line(self.now())? {
                match reply {
                    GrblReply::Ok => return Ok(()),
                    GrblReply::Error(code) => {
                        return Err(device(format!(
                            "{}: {text:?} refused with error:{code} ({})",
                            self.path,
                            error_meaning(code)
                        )));
                    }
                    GrblReply::Banner { .. } => {
                        return Err(device(format!(
                            "{}: the controller reset while taking {text:?}",
                            self.path
                        )));
                    }
                    _ => {}
                }
            }
        }
        Err(HwError::Timeout {
            device: DEVICE,
            detail: format!(
                "{}: no ok or error for {text:?} within {:.3} s",
                self.path,
                timeout.as_secs_f64()
            ),
        })
    }

    /// Waits at most `wait` for a new status report.
    fn wait_status(&mut self, wait: Duration) -> Result<Option<StageStatus>, HwError> {
        let deadline = Instant::now() + wait;
        self.newest = None;
        for _ in 0..1000 {
            let left = deadline.saturating_duration_since(Instant::now());
            self.receive(left)?;
            while self.next_line(self.now())?.is_some() {}
            if self.newest.is_some() || left.is_zero() {
                break;
            }
        }
        Ok(self.newest.take())
    }

    /// A status report in SI: five machine positions, or the error saying what it holds.
    fn stage_status(&self, s: &GrblStatus, t: f64) -> Result<StageStatus, HwError> {
        if !s.machine {
            return Err(device(format!(
                "{}: reports work positions (WPos:); set $10=1 for machine positions (MPos:)",
                self.path
            )));
        }
        if s.position.len() != 5 {
            return Err(device(format!(
                "{}: reports {} axes; vena's stages need 5 (X Y Z A B)",
                self.path,
                s.position.len()
            )));
        }
        let axes = std::array::from_fn(|i| {
            let v = s.position[i];
            if self.axes[i].rotary {
                v.to_radians()
            } else {
                v * 1e-3
            }
        });
        let motion = match s.state {
            GrblState::Idle => StageMotion::Idle,
            GrblState::Run(_) | GrblState::Jog => StageMotion::Moving,
            GrblState::Home => StageMotion::Homing,
            GrblState::Alarm(code) => StageMotion::Alarm(code.or(self.alarm).unwrap_or(0)),
            GrblState::Hold(_)
            | GrblState::Door(_)
            | GrblState::Check
            | GrblState::Sleep
            | GrblState::Tool => StageMotion::Hold,
        };
        Ok(StageStatus {
            t,
            position: StageJoints { axes },
            motion,
            limit_pins: s.pins.limits & 0b1_1111,
        })
    }

    /// The feed rate of a move: the slowest axis's top speed, in units/min.
    fn feed_per_min(&self) -> f64 {
        self.axes
            .iter()
            .map(|a| a.to_user(a.max_speed) * 60.0)
            .fold(f64::INFINITY, f64::min)
    }

    fn alarm_error(code: u16) -> StageError {
        StageError::Alarm {
            code,
            detail: alarm_meaning(code).to_owned(),
        }
    }
}

impl Positioner for GrblStages {
    fn move_to(&mut self, target: &StageJoints) -> Result<StageMove, StageError> {
        self.move_to_unless(target, &|| false)
    }

    /// Checks `stop` at every status poll: a raised stop sends a feed hold (`!`) and gives
    /// the move up ([`StageError::Held`]).
    fn move_to_unless(
        &mut self,
        target: &StageJoints,
        stop: &dyn Fn() -> bool,
    ) -> Result<StageMove, StageError> {
        StageAxisModel::check_target(&self.axes, target)?;
        // Lines left from before (a status, a push message) are taken first.
        self.receive(Duration::ZERO)?;
        while self.next_line(self.now())?.is_some() {}
        if let Some(code) = self.alarm {
            return Err(Self::alarm_error(code));
        }
        let user: [f64; 5] = std::array::from_fn(|i| self.axes[i].to_user(target.axes[i]));
        let command = GrblCommand::Move {
            target: user,
            feed_per_min: self.feed_per_min(),
        };
        let start = Instant::now();
        self.send(command)?;
        self.wait_answer(&command, self.config.reply_timeout)?;
        let deadline = start + self.config.move_timeout;
        let mut last_status = Instant::now();
        let mut newest = None;
        let polls = self.config.move_timeout.as_secs_f64()
            / self.config.status_period.as_secs_f64().max(1e-4);
        for _ in 0..(polls.ceil() as u64).saturating_add(100) {
            if Instant::now() >= deadline {
                break;
            }
            if stop() {
                self.send(GrblCommand::FeedHold)?;
                return Err(StageError::Held);
            }
            self.send(GrblCommand::Status)?;
            self.status_asked = Some(Instant::now());
            let Some(status) = self.wait_status(self.config.status_period)? else {
                if last_status.elapsed() > self.config.lost_status_after {
                    return Err(StageError::Hw(HwError::Timeout {
                        device: DEVICE,
                        detail: format!(
                            "{}: no status report for {:.3} s during a move",
                            self.path,
                            last_status.elapsed().as_secs_f64()
                        ),
                    }));
                }
                continue;
            };
            last_status = Instant::now();
            newest = Some(status);
            if let StageMotion::Alarm(code) = status.motion {
                return Err(Self::alarm_error(code));
            }
            if let Some(code) = self.alarm {
                return Err(Self::alarm_error(code));
            }
            if let Some(axis) = status.limit_axis() {
                return Err(StageError::Limit { axis });
            }
            let settled = (0..5)
                .all(|i| (status.position.axes[i] - target.axes[i]).abs() <= self.axes[i].accuracy);
            if status.motion == StageMotion::Idle && settled {
                return Ok(StageMove {
                    reached: status.position,
                    duration_s: start.elapsed().as_secs_f64(),
                });
            }
            // Paced: one request per status period.
            let next = self.status_asked.unwrap_or(start) + self.config.status_period;
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
        let reached = newest.map_or(*target, |s: StageStatus| s.position);
        let (i, e) = (0..5)
            .map(|i| (i, (reached.axes[i] - target.axes[i]).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        let a = &self.axes[i];
        Err(StageError::Timeout {
            axis: STAGE_AXES[i],
            timeout_s: self.config.move_timeout.as_secs_f64(),
            error: a.to_user(e),
            accuracy: a.to_user(a.accuracy),
            unit: a.unit(),
        })
    }

    fn status(&mut self, now: f64) -> Result<Option<StageStatus>, HwError> {
        self.receive(Duration::ZERO)?;
        let mut newest = None;
        while self.next_line(now)?.is_some() {
            newest = self.newest.take().or(newest);
        }
        if let Some(code) = self.alarm
            && let Some(s) = newest.as_mut()
            && !matches!(s.motion, StageMotion::Alarm(_))
        {
            // An ALARM:n pushed after the report: the controller is in alarm now.
            s.motion = StageMotion::Alarm(code);
        }
        let due = self
            .status_asked
            .is_none_or(|t| t.elapsed() >= self.config.status_period);
        if due {
            self.send(GrblCommand::Status)?;
            self.status_asked = Some(Instant::now());
        }
        Ok(newest)
    }

    fn hold(&mut self) -> Result<(), HwError> {
        self.send(GrblCommand::FeedHold)
    }
}

impl Drop for GrblStages {
    /// A host that goes away leaves the stages held, not moving on.
    fn drop(&mut self) {
        let _ = self.port.write_all(&GrblCommand::FeedHold.encode());
    }
}
