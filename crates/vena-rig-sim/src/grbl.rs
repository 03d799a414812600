//! The simulated stage controller on a pty: a Grbl 1.1 controller playing the five simulated
//! stages of vena-rig ([`SimStages`]) in real time. It answers the soft reset with its banner,
//! `$X` / `$H` and `G90 G21 G1 …` lines with `ok` (or `error:n`), `?` with a status report
//! (`<Idle|MPos:…|FS:…>`, `Run`, `Hold:0`, `Alarm`, `Pn:` for a closed limit switch), `!` with
//! a hold, and pushes `ALARM:n` when an alarm falls. Its faults are the stages'
//! ([`vena_rig::StageFaults`]: alarm, limit switch, lost status, drift beyond accuracy) and
//! one of its own: garbage for every reply.

use std::fs::File;
use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use vena_hal::{Positioner, StageJoints, StageMotion, StageStatus};
use vena_hw::grbl::{AXIS_LETTERS, GrblReply, GrblState, GrblStatus, PinState};
use vena_rig::{SimStages, StageFaults};

/// Longest command line taken, in bytes (Grbl's buffer is 128).
const MAX_LINE: usize = 128;

/// The simulated controller; dropping it stops it.
#[derive(Debug)]
pub struct GrblPeer {
    path: String,
    start: Instant,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl GrblPeer {
    /// Starts the controller of `stages` on a new pty; `garbage`: every reply is noise.
    ///
    /// # Errors
    /// The pty cannot be opened or the thread started.
    pub fn start(stages: SimStages, garbage: bool) -> std::io::Result<GrblPeer> {
        Self::start_with(stages, garbage, None)
    }

    /// [`GrblPeer::start`], the stages' own faults replaced by `faults`, counted from the end
    /// of the first move it is commanded (a trial's positioning), so that they fall in the
    /// insertion that follows (`vena rig-sim --stage-*-after-s`).
    ///
    /// # Errors
    /// The pty cannot be opened or the thread started.
    pub fn start_after_first_move(
        stages: SimStages,
        faults: StageFaults,
        garbage: bool,
    ) -> std::io::Result<GrblPeer> {
        Self::start_with(
            stages.with_faults(StageFaults::default()),
            garbage,
            Some(faults),
        )
    }

    fn start_with(
        stages: SimStages,
        garbage: bool,
        pending: Option<StageFaults>,
    ) -> std::io::Result<GrblPeer> {
        let (master, path, slave) = vena_hw::serial::open_pty()?;
        vena_hw::serial::set_nonblocking(&master)?;
        let stop = Arc::new(AtomicBool::new(false));
        let s = Arc::clone(&stop);
        let start = Instant::now();
        let thread = std::thread::Builder::new()
            .name("grbl-pty".into())
            .spawn(move || {
                let mut peer = Peer {
                    stages,
                    garbage,
                    start,
                    line: Vec::new(),
                    alarm_pushed: false,
                    pending,
                };
                peer.serve(&s, master, slave);
            })?;
        Ok(GrblPeer {
            path,
            start,
            stop,
            thread: Some(thread),
        })
    }

    /// The controller's serial device (`/dev/pts/N`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// When its clock started: the stages' faults count from here.
    pub fn started(&self) -> Instant {
        self.start
    }
}

impl Drop for GrblPeer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Peer {
    stages: SimStages,
    garbage: bool,
    start: Instant,
    line: Vec<u8>,
    alarm_pushed: bool,
    /// Faults to schedule once the first move has settled, counted from then.
    pending: Option<StageFaults>,
}

impl Peer {
    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn serve(&mut self, stop: &AtomicBool, mut master: File, _slave: File) {
        let mut buf = [0_u8; 256];
        while !stop.load(Ordering::Relaxed) {
            let mut out = String::new();
            self.push_alarm(self.now(), &mut out);
            if let Ok(true) = vena_hw::readiness::wait_readable(&master, Duration::from_millis(1))
                && let Ok(n) = master.read(&mut buf)
            {
                for &b in &buf[..n] {
                    self.byte(b, &mut out);
                }
            }
            if !out.is_empty() {
                let bytes = if self.garbage {
                    // Noise in place of each line's text (the line ends kept): no Grbl line.
                    out.bytes()
                        .map(|b| match b {
                            b'\r' | b'\n' => b,
                            _ => b.wrapping_mul(7) | 0x80,
                        })
                        .collect()
                } else {
                    out.into_bytes()
                };
                // A host that does not read loses replies, as on a real line.
                let _ = master.write(&bytes);
            }
        }
    }

    /// `ALARM:n` once, when the alarm falls (before any report that shows it, as Grbl).
    fn push_alarm(&mut self, t: f64, out: &mut String) {
        if !self.alarm_pushed
            && let StageMotion::Alarm(code) = self.stages.report_at(t).motion
        {
            self.alarm_pushed = true;
            *out += &GrblReply::Alarm(code).encode();
        }
    }

    fn byte(&mut self, b: u8, out: &mut String) {
        let t = self.now();
        self.push_alarm(t, out);
        match b {
            b'?' if !self.stages.silent_at(t) => {
                *out += &GrblReply::Status(grbl_status(&self.stages.report_at(t))).encode();
            }
            // Lost status: the request is swallowed.
            b'?' => {}
            b'!' => self.stages.hold_at(t),
            b'~' => {}
            0x18 => {
                self.line.clear();
                *out += "\r\nGrbl 1.1h ['$' for help]\r\n";
                if matches!(self.stages.report_at(t).motion, StageMotion::Alarm(_)) {
                    *out += "[MSG:'$H'|'$X' to unlock]\r\n";
                }
            }
            b'\n' => {
                let line = String::from_utf8_lossy(&self.line).trim().to_owned();
                self.line.clear();
                *out += &self.execute(&line, t).encode();
            }
            b'\r' => {}
            _ if self.line.len() < MAX_LINE => self.line.push(b),
            _ => {}
        }
    }

    fn execute(&mut self, line: &str, t: f64) -> GrblReply {
        let alarm = matches!(self.stages.report_at(t).motion, StageMotion::Alarm(_));
        match line {
            "" => GrblReply::Ok,
            "$X" | "$H" => GrblReply::Ok,
            _ if line.starts_with("G90 G21 G1 ") => {
                if alarm {
                    return GrblReply::Error(9);
                }
                let Some(target) = self.parse_move(line, t) else {
                    return GrblReply::Error(2);
                };
                self.stages.advance_to(t);
                // The move plays from now on; its outcome is the reports'.
                if let Ok(m) = self.stages.move_to(&target)
                    && let Some(faults) = self.pending.take()
                {
                    let settled = t + m.duration_s;
                    self.stages.set_faults(faults.delayed(settled));
                }
                GrblReply::Ok
            }
            _ => GrblReply::Error(20),
        }
    }

    /// The target of a `G1` line, in SI; axes it leaves out stay where they are.
    fn parse_move(&self, line: &str, t: f64) -> Option<StageJoints> {
        let mut target = self.stages.report_at(t).position;
        for word in line.split_whitespace().skip(3) {
            let letter = word.chars().next()?;
            let value: f64 = word
                .get(1..)?
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())?;
            if letter == 'F' {
                continue;
            }
            let i = AXIS_LETTERS.iter().position(|&a| a == letter)?;
            let axis = &self.stages.axes()[i];
            target.axes[i] = if axis.rotary {
                value.to_radians()
            } else {
                value * 1e-3
            };
        }
        Some(target)
    }
}

/// A status of the stages as the controller reports it.
fn grbl_status(s: &StageStatus) -> GrblStatus {
    let state = match s.motion {
        StageMotion::Idle => GrblState::Idle,
        StageMotion::Moving => GrblState::Run(None),
        StageMotion::Hold => GrblState::Hold(0),
        StageMotion::Alarm(_) => GrblState::Alarm(None),
        StageMotion::Homing => GrblState::Home,
    };
    let mut position = arrayvec::ArrayVec::new();
    for (i, v) in s.position.axes.iter().enumerate() {
        position.push(if i >= 3 { v.to_degrees() } else { v * 1e3 });
    }
    GrblStatus {
        state,
        position,
        machine: true,
        pins: PinState {
            limits: s.limit_pins,
            control: 0,
        },
        other: vec!["FS:0,0".into()],
    }
}
