//! A G-code motion controller on a serial line, in the Grbl v1.1 / grblHAL protocol, driving
//! five stage axes X Y Z A B (vena's x, y, z, yaw, pitch). Pure: the bytes of the host's
//! commands ([`GrblCommand`]) and the parser of the controller's lines ([`GrblReply`]), each
//! encoding back to what it was decoded from. The driver over them is
//! [`crate::driver::GrblStages`].
//!
//! Followed (public protocol documents, checked against the firmware sources):
//! - Grbl v1.1 "Interface" (`doc/markdown/interface.md` in gnea/grbl): lines end in `\r\n`;
//!   each line the host sends is answered by `ok` or `error:n`; push messages `ALARM:n`,
//!   `[MSG:…]` and other `[…]` feedback; the startup banner `Grbl 1.1h ['$' for help]`;
//!   real-time status reports `<State|MPos:…|…>` with states `Idle`, `Run`, `Hold:n`, `Jog`,
//!   `Alarm`, `Door:n`, `Check`, `Home`, `Sleep`, and the pin field `Pn:` (limits `X` `Y`
//!   `Z`, probe `P`, door `D`, hold `H`, reset `R`, start `S`).
//! - Grbl v1.1 "Commands" (`doc/markdown/commands.md`): the real-time bytes `?` status, `!`
//!   feed hold, `~` cycle start, 0x18 soft reset; `$X` unlock, `$H` home.
//! - grblHAL (`grbl/report.c` in terjeio/grblHAL): up to six axes in `MPos:` and `Pn:`
//!   (`A`, `B`, `C` after `XYZ`), the sub-states `Run:n` and `Alarm:n`, more control pins
//!   (`E` e-stop, `O` probe disconnected, `T`, `W`, `M`), the banner `GrblHAL 1.1f …`, and
//!   `Tool`. grblHAL writes `B` both for the B axis's limit and for block delete; vena never
//!   enables block delete, so `B` is read as the B axis.
//!
//! ```text
//! controller -> host   Grbl 1.1h ['$' for help]                 after power-up or 0x18
//! host -> controller   $X\n                                     unlock (or $H: home)
//! controller -> host   ok
//! host -> controller   G90 G21 G1 X35.000 Y40.000 Z20.000 A10.000 B20.000 F1200\n
//! controller -> host   ok                                       taken (not yet done)
//! host -> controller   ?                                        any time, no newline
//! controller -> host   <Run|MPos:12.000,13.700,20.000,3.400,6.900|FS:1200,0>
//! controller -> host   <Idle|MPos:35.000,40.000,20.000,10.000,20.000|FS:0,0|Pn:Z>
//! ```

mod reply;

pub use reply::{GrblError, GrblReply, GrblState, GrblStatus, PinState};

/// Longest line taken from the controller, in bytes, without its newline (Grbl's own lines
/// are under 128; grblHAL's settings reports run longer).
pub const MAX_LINE_LEN: usize = crate::lcr::MAX_LINE_LEN;
/// The axes' letters, in the order of [`vena_hal::STAGE_AXES`].
pub const AXIS_LETTERS: [char; 5] = ['X', 'Y', 'Z', 'A', 'B'];
/// The baud rate of Grbl's serial line (grblHAL's USB CDC takes any).
pub const GRBL_BAUD: u32 = 115_200;

/// What the host sends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GrblCommand {
    /// `?`: a status report, at once (real-time: no newline, never answered with `ok`).
    Status,
    /// `!`: feed hold (real-time): decelerate to a stop and hold.
    FeedHold,
    /// `~`: cycle start, resuming a hold (real-time).
    CycleStart,
    /// 0x18 (ctrl-X): soft reset (real-time): stops at once; the controller answers with its
    /// banner and, if it was moving, an alarm.
    SoftReset,
    /// `$X`: unlock from an alarm without homing.
    Unlock,
    /// `$H`: the homing cycle.
    Home,
    /// `G90 G21 G1 X… Y… Z… A… B… F…`: a coordinated linear move to absolute machine
    /// coordinates in mm (A, B in deg), at a feed rate in units/min.
    Move {
        /// X Y Z in mm, A B in deg.
        target: [f64; 5],
        /// Feed rate, in units/min.
        feed_per_min: f64,
    },
}

impl GrblCommand {
    /// The bytes to send: one byte for a real-time command, else the line with its `\n`.
    pub fn encode(&self) -> Vec<u8> {
        match *self {
            GrblCommand::Status => vec![b'?'],
            GrblCommand::FeedHold => vec![b'!'],
            GrblCommand::CycleStart => vec![b'~'],
            GrblCommand::SoftReset => vec![0x18],
            GrblCommand::Unlock => b"$X\n".to_vec(),
            GrblCommand::Home => b"$H\n".to_vec(),
            GrblCommand::Move {
                target,
                feed_per_min,
            } => {
                let mut line = String::from("G90 G21 G1");
                for (letter, v) in AXIS_LETTERS.iter().zip(target) {
                    line += &format!(" {letter}{v:.3}");
                }
                line += &format!(" F{feed_per_min:.0}\n");
                line.into_bytes()
            }
        }
    }

    /// Whether the controller answers it with `ok` / `error:n` (a line), not at once.
    pub fn is_line(&self) -> bool {
        matches!(
            self,
            GrblCommand::Unlock | GrblCommand::Home | GrblCommand::Move { .. }
        )
    }
}

/// What an `error:n` code means (Grbl v1.1's list, `doc/csv/error_codes_en_US.csv`; the
/// codes a stage driver meets).
pub fn error_meaning(code: u16) -> &'static str {
    match code {
        1 => "G-code words consist of a letter and a value; letter was not found",
        2 => "missing the expected G-code word value or numeric value format is not valid",
        3 => "Grbl '$' system command was not recognized or supported",
        8 => "Grbl '$' command cannot be used unless Grbl is IDLE",
        9 => "G-code locked out during alarm or jog state",
        15 => "jog target exceeds machine travel",
        20 => "unsupported or invalid g-code command found in block",
        22 => "feed rate has not yet been set or is undefined",
        24 => "two G-code commands that both require the use of the XYZ axis words were detected",
        33 => "the motion command has an invalid target",
        _ => "see the controller's error code list",
    }
}

/// What an `ALARM:n` code means (Grbl v1.1's list, `doc/csv/alarm_codes_en_US.csv`).
pub fn alarm_meaning(code: u16) -> &'static str {
    match code {
        1 => "hard limit triggered: position lost, re-homing is highly recommended",
        2 => "soft limit: the motion target exceeds the machine travel",
        3 => "reset while in motion: position lost, re-homing is highly recommended",
        4 => "probe fail: the probe is not in the expected initial state",
        5 => "probe fail: the probe did not contact the workpiece",
        6 => "homing fail: reset during the homing cycle",
        7 => "homing fail: the safety door was opened during homing",
        8 => "homing fail: the cycle failed to clear the limit switch when pulling off",
        9 => "homing fail: could not find the limit switch within the search distance",
        10 => "homing fail: the second dual axis limit switch failed to trigger",
        _ => "see the controller's alarm code list",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_encode_as_grbl_reads_them() {
        assert_eq!(GrblCommand::Status.encode(), b"?");
        assert_eq!(GrblCommand::SoftReset.encode(), [0x18]);
        assert_eq!(GrblCommand::FeedHold.encode(), b"!");
        assert_eq!(GrblCommand::Unlock.encode(), b"$X\n");
        assert_eq!(GrblCommand::Home.encode(), b"$H\n");
        let m = GrblCommand::Move {
            target: [35.0, 40.0, 20.0, -10.5, 20.0],
            feed_per_min: 1200.0,
        };
        assert_eq!(
            String::from_utf8(m.encode()).unwrap(),
            "G90 G21 G1 X35.000 Y40.000 Z20.000 A-10.500 B20.000 F1200\n"
        );
        assert!(m.is_line() && !GrblCommand::Status.is_line());
        assert!(alarm_meaning(1).starts_with("hard limit"));
        assert!(error_meaning(9).contains("alarm"));
    }
}
