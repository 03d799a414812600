//! The controller's lines: `ok`, `error:n`, `ALARM:n`, the banner, `[…]` feedback and the
//! `<…>` status report, parsed into [`GrblReply`] and encoded back.

use arrayvec::ArrayVec;

use crate::lcr::escaped;

/// Why a line from the controller is not one of Grbl's.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GrblError {
    /// A line longer than [`super::MAX_LINE_LEN`] (skipped to its newline).
    #[error("G-code controller line of {len}+ bytes: longer than {max}", max = super::MAX_LINE_LEN)]
    TooLong {
        /// Bytes seen before it was cut.
        len: usize,
    },
    /// A byte outside printable ASCII.
    #[error("G-code controller line {line}: byte {byte:#04x} at {at} is not printable ASCII")]
    NotAscii {
        /// The line, escaped.
        line: String,
        /// The byte.
        byte: u8,
        /// Its offset in the line.
        at: usize,
    },
    /// A line that is none of Grbl's (a device that is not a Grbl controller, or noise).
    #[error(
        "G-code controller line {line} is not a Grbl reply (ok, error:n, ALARM:n, <status>, \
         [message] or the Grbl banner)"
    )]
    Unknown {
        /// The line, escaped.
        line: String,
    },
    /// A status report or a coded reply that does not parse.
    #[error("G-code controller line {line}: {detail}")]
    Malformed {
        /// The line, escaped.
        line: String,
        /// What is wrong.
        detail: String,
    },
}

/// The machine state a status report opens with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GrblState {
    /// `Idle`.
    Idle,
    /// `Run` (grblHAL: `Run:n`, 1 a hold pending, 2 probing).
    Run(Option<u8>),
    /// `Hold:n` (0 complete, 1 decelerating).
    Hold(u8),
    /// `Jog`.
    Jog,
    /// `Home`: homing.
    Home,
    /// `Alarm` (grblHAL: `Alarm:n`, the alarm's code).
    Alarm(Option<u16>),
    /// `Door:n`: the safety door open.
    Door(u8),
    /// `Check`: the G-code check mode (nothing moves).
    Check,
    /// `Sleep`.
    Sleep,
    /// `Tool`: grblHAL's tool change.
    Tool,
}

impl GrblState {
    fn parse(text: &str) -> Option<Self> {
        let (name, sub) = match text.split_once(':') {
            Some((n, s)) => (n, Some(s)),
            None => (text, None),
        };
        let small = |s: Option<&str>| -> Option<Option<u8>> {
            match s {
                None => Some(None),
                Some(s) => digits(s).and_then(|v| u8::try_from(v).ok()).map(Some),
            }
        };
        Some(match name {
            "Idle" if sub.is_none() => GrblState::Idle,
            "Run" => GrblState::Run(small(sub)?),
            "Hold" => GrblState::Hold(small(sub)?.unwrap_or(0)),
            "Jog" if sub.is_none() => GrblState::Jog,
            "Home" if sub.is_none() => GrblState::Home,
            "Alarm" => GrblState::Alarm(match sub {
                None => None,
                Some(s) => Some(digits(s).and_then(|v| u16::try_from(v).ok())?),
            }),
            "Door" => GrblState::Door(small(sub)?.unwrap_or(0)),
            "Check" if sub.is_none() => GrblState::Check,
            "Sleep" if sub.is_none() => GrblState::Sleep,
            "Tool" if sub.is_none() => GrblState::Tool,
            _ => return None,
        })
    }

    fn encode(&self) -> String {
        match *self {
            GrblState::Idle => "Idle".into(),
            GrblState::Run(None) => "Run".into(),
            GrblState::Run(Some(n)) => format!("Run:{n}"),
            GrblState::Hold(n) => format!("Hold:{n}"),
            GrblState::Jog => "Jog".into(),
            GrblState::Home => "Home".into(),
            GrblState::Alarm(None) => "Alarm".into(),
            GrblState::Alarm(Some(n)) => format!("Alarm:{n}"),
            GrblState::Door(n) => format!("Door:{n}"),
            GrblState::Check => "Check".into(),
            GrblState::Sleep => "Sleep".into(),
            GrblState::Tool => "Tool".into(),
        }
    }
}

/// The pins a status report's `Pn:` field names.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PinState {
    /// The limit switches closed, one bit per axis X Y Z A B C (bit 0: X).
    pub limits: u8,
    /// The other pins' letters (probe `P`, door `D`, hold `H`, reset `R`, start `S`, e-stop
    /// `E`, …), one bit each in the order of `CONTROL_PINS`.
    pub control: u16,
}

/// The control pins' letters, after the axes' (grblHAL's order).
const CONTROL_PINS: [char; 9] = ['P', 'O', 'D', 'R', 'H', 'S', 'E', 'T', 'W'];
/// The axes' letters in `MPos:` order and in `Pn:`.
const PIN_AXES: [char; 6] = ['X', 'Y', 'Z', 'A', 'B', 'C'];

impl PinState {
    /// Whether the e-stop pin (`E`) is active.
    pub fn e_stop(&self) -> bool {
        self.control & (1 << 6) != 0
    }

    fn parse(text: &str) -> Option<Self> {
        let mut pins = PinState::default();
        for c in text.chars() {
            if let Some(i) = PIN_AXES.iter().position(|&a| a == c) {
                pins.limits |= 1 << i;
            } else if let Some(i) = CONTROL_PINS.iter().position(|&p| p == c) {
                pins.control |= 1 << i;
            } else {
                return None;
            }
        }
        Some(pins)
    }

    fn encode(&self) -> String {
        let mut s = String::new();
        // grblHAL's order: probe pins first, then the axes, then the other control pins.
        for (i, c) in CONTROL_PINS.iter().enumerate().take(2) {
            if self.control & (1 << i) != 0 {
                s.push(*c);
            }
        }
        for (i, c) in PIN_AXES.iter().enumerate() {
            if self.limits & (1 << i) != 0 {
                s.push(*c);
            }
        }
        for (i, c) in CONTROL_PINS.iter().enumerate().skip(2) {
            if self.control & (1 << i) != 0 {
                s.push(*c);
            }
        }
        s
    }
}

/// One real-time status report, `<State|MPos:x,y,z,…|…>`.
#[derive(Clone, Debug, PartialEq)]
pub struct GrblStatus {
    /// The machine state.
    pub state: GrblState,
    /// The position, one value per axis (mm, or deg for rotary axes), 1 to 6 axes.
    pub position: ArrayVec<f64, 6>,
    /// Whether `position` is the machine position (`MPos:`) or the work position (`WPos:`).
    pub machine: bool,
    /// The limit and control pins (`Pn:`; none when absent).
    pub pins: PinState,
    /// The fields vena does not read (`FS:`, `Bf:`, `Ov:`, `WCO:` …), kept as they were.
    pub other: Vec<String>,
}

/// One line from the controller.
#[derive(Clone, Debug, PartialEq)]
pub enum GrblReply {
    /// `ok`: the line was taken.
    Ok,
    /// `error:n`: the line was refused.
    Error(u16),
    /// `ALARM:n`: the controller stopped and is locked.
    Alarm(u16),
    /// The startup banner: `Grbl 1.1h ['$' for help]` or `GrblHAL 1.1f ['$' or '$HELP' for help]`.
    Banner {
        /// `Grbl` or `GrblHAL`.
        firmware: String,
        /// Its version (`1.1h`).
        version: String,
        /// The rest of the line.
        rest: String,
    },
    /// A status report.
    Status(GrblStatus),
    /// `[MSG:…]`, `[GC:…]` and other bracketed feedback: the text between the brackets.
    Feedback(String),
    /// An empty line (Grbl sends none, but a line ending in `\r\n` read as two is harmless).
    Empty,
}

impl GrblReply {
    /// The line, `\r\n` included, as the controller sends it.
    pub fn encode(&self) -> String {
        let body = match self {
            GrblReply::Ok => "ok".to_owned(),
            GrblReply::Error(n) => format!("error:{n}"),
            GrblReply::Alarm(n) => format!("ALARM:{n}"),
            GrblReply::Banner {
                firmware,
                version,
                rest,
            } => {
                if rest.is_empty() {
                    format!("{firmware} {version}")
                } else {
                    format!("{firmware} {version} {rest}")
                }
            }
            GrblReply::Status(s) => {
                let mut line = format!(
                    "<{}|{}:",
                    s.state.encode(),
                    if s.machine { "MPos" } else { "WPos" }
                );
                let values: Vec<String> = s.position.iter().map(|v| format!("{v:.3}")).collect();
                line += &values.join(",");
                for field in &s.other {
                    line += "|";
                    line += field;
                }
                if s.pins != PinState::default() {
                    line += "|Pn:";
                    line += &s.pins.encode();
                }
                line.push('>');
                line
            }
            GrblReply::Feedback(text) => format!("[{text}]"),
            GrblReply::Empty => String::new(),
        };
        body + "\r\n"
    }

    /// Parses one line (without its `\n`; a trailing `\r` is taken).
    ///
    /// # Errors
    /// [`GrblError`], naming the line.
    pub fn decode(line: &[u8]) -> Result<GrblReply, GrblError> {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if let Some(at) = line.iter().position(|&b| !(0x20..0x7f).contains(&b)) {
            return Err(GrblError::NotAscii {
                line: escaped(line),
                byte: line[at],
                at,
            });
        }
        // Printable ASCII: valid UTF-8.
        let text = std::str::from_utf8(line).unwrap_or_default();
        let malformed = |detail: String| GrblError::Malformed {
            line: escaped(line),
            detail,
        };
        let code = |s: &str, what: &str| {
            digits(s)
                .and_then(|v| u16::try_from(v).ok())
                .ok_or_else(|| malformed(format!("the {what} code {s:?} is not a number 0..65535")))
        };
        if text.is_empty() {
            return Ok(GrblReply::Empty);
        }
        if text == "ok" {
            return Ok(GrblReply::Ok);
        }
        if let Some(n) = text.strip_prefix("error:") {
            return Ok(GrblReply::Error(code(n, "error")?));
        }
        if let Some(n) = text.strip_prefix("ALARM:") {
            return Ok(GrblReply::Alarm(code(n, "alarm")?));
        }
        if let Some(inner) = text.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
            return Ok(GrblReply::Feedback(inner.to_owned()));
        }
        if let Some(inner) = text.strip_prefix('<').and_then(|t| t.strip_suffix('>')) {
            return parse_status(inner)
                .map(GrblReply::Status)
                .map_err(malformed);
        }
        for firmware in ["GrblHAL", "Grbl"] {
            if let Some(after) = text
                .strip_prefix(firmware)
                .and_then(|t| t.strip_prefix(' '))
            {
                let (version, rest) = after.split_once(' ').unwrap_or((after, ""));
                let is_version = version.starts_with(|c: char| c.is_ascii_digit())
                    && version
                        .bytes()
                        .all(|b| b.is_ascii_alphanumeric() || b == b'.');
                if is_version {
                    return Ok(GrblReply::Banner {
                        firmware: firmware.to_owned(),
                        version: version.to_owned(),
                        rest: rest.to_owned(),
                    });
                }
            }
        }
        Err(GrblError::Unknown {
            line: escaped(line),
        })
    }
}

fn parse_status(inner: &str) -> Result<GrblStatus, String> {
    let mut fields = inner.split('|');
    let state_text = fields.next().unwrap_or_default();
    let state = GrblState::parse(state_text)
        .ok_or_else(|| format!("unknown machine state {state_text:?}"))?;
    let mut position = None;
    let mut pins = PinState::default();
    let mut other = Vec::new();
    for field in fields {
        let (key, value) = field
            .split_once(':')
            .ok_or_else(|| format!("the field {field:?} has no ':'"))?;
        match key {
            "MPos" | "WPos" => {
                if position.is_some() {
                    return Err("two positions (MPos/WPos) in one report".into());
                }
                let mut axes = ArrayVec::new();
                for v in value.split(',') {
                    let v = grbl_number(v)
                        .ok_or_else(|| format!("the {key} value {v:?} is not a number"))?;
                    axes.try_push(v)
                        .map_err(|_| format!("{key} has more than 6 axes"))?;
                }
                position = Some((axes, key == "MPos"));
            }
            "Pn" => {
                pins = PinState::parse(value)
                    .ok_or_else(|| format!("unknown pin letters in Pn:{value}"))?;
            }
            _ => other.push(field.to_owned()),
        }
    }
    let (position, machine) = position.ok_or("no MPos: or WPos: field")?;
    Ok(GrblStatus {
        state,
        position,
        machine,
        pins,
        other,
    })
}

/// Grbl's decimal: `[-]digits[.digits]` (as it prints them; `+`, exponents, `inf` and `nan`
/// are not its), finite.
pub(crate) fn grbl_number(s: &str) -> Option<f64> {
    let body = s.strip_prefix('-').unwrap_or(s);
    let (int, frac) = body.split_once('.').unwrap_or((body, ""));
    let all_digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
    if int.is_empty() && frac.is_empty() || !all_digits(int) || !all_digits(frac) {
        return None;
    }
    if body.ends_with('.') && frac.is_empty() && int.is_empty() {
        return None;
    }
    s.parse().ok().filter(|v: &f64| v.is_finite())
}

/// Decimal digits only, as an integer (at most 9 digits).
fn digits(s: &str) -> Option<u32> {
    if s.is_empty() || s.len() > 9 || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    s.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(line: &str) -> GrblStatus {
        match GrblReply::decode(line.as_bytes()) {
            Ok(GrblReply::Status(s)) => s,
            other => panic!("{line}: {other:?}"),
        }
    }

    #[test]
    fn the_lines_of_grbl_and_grblhal_parse() {
        assert_eq!(GrblReply::decode(b"ok\r"), Ok(GrblReply::Ok));
        assert_eq!(GrblReply::decode(b"error:9"), Ok(GrblReply::Error(9)));
        assert_eq!(GrblReply::decode(b"ALARM:1\r"), Ok(GrblReply::Alarm(1)));
        assert_eq!(
            GrblReply::decode(b"[MSG:'$H'|'$X' to unlock]"),
            Ok(GrblReply::Feedback("MSG:'$H'|'$X' to unlock".into()))
        );
        let Ok(GrblReply::Banner {
            firmware, version, ..
        }) = GrblReply::decode(b"Grbl 1.1h ['$' for help]\r")
        else {
            panic!()
        };
        assert_eq!((firmware.as_str(), version.as_str()), ("Grbl", "1.1h"));
        let Ok(GrblReply::Banner { firmware, .. }) =
            GrblReply::decode(b"GrblHAL 1.1f ['$' or '$HELP' for help]")
        else {
            panic!()
        };
        assert_eq!(firmware, "GrblHAL");
        // Grbl 1.1's documented example.
        let s = status("<Idle|MPos:0.000,0.000,0.000|FS:0.0,0>");
        assert_eq!((s.state, s.machine), (GrblState::Idle, true));
        assert_eq!(s.position.as_slice(), [0.0, 0.0, 0.0]);
        assert_eq!(s.other, ["FS:0.0,0"]);
        let s = status("<Hold:1|MPos:1.000,-2.500,3.000,10.000,20.000|Bf:15,128|Pn:PXB>");
        assert_eq!(s.state, GrblState::Hold(1));
        assert_eq!(s.position.len(), 5);
        assert_eq!(s.pins.limits, 0b1_0001);
        assert_eq!(s.pins.control, 1);
        assert_eq!(
            status("<Alarm:9|MPos:0,0,0,0,0>").state,
            GrblState::Alarm(Some(9))
        );
        assert_eq!(status("<Run:1|WPos:0,0,0>").state, GrblState::Run(Some(1)));
    }

    #[test]
    fn lines_that_are_not_grbls_are_refused_with_the_line_named() {
        let e = GrblReply::decode(b"+1.00E-09,+5.0E-03,+0").unwrap_err();
        assert!(matches!(e, GrblError::Unknown { .. }), "{e}");
        assert!(e.to_string().contains("+1.00E-09"), "{e}");
        for (line, part) in [
            ("<Idel|MPos:0,0,0>", "unknown machine state \"Idel\""),
            ("<Idle|FS:0,0>", "no MPos: or WPos:"),
            ("<Idle|MPos:0,x,0>", "\"x\" is not a number"),
            ("<Idle|MPos:0,nan,0>", "\"nan\" is not a number"),
            ("<Idle|MPos:0,0,0,0,0,0,0>", "more than 6 axes"),
            ("<Idle|MPos:0,0,0|Pn:Q>", "unknown pin letters"),
            ("error:x", "error code \"x\""),
            ("ALARM:", "alarm code \"\""),
        ] {
            let e = GrblReply::decode(line.as_bytes()).unwrap_err().to_string();
            assert!(e.contains(part), "{line}: {e}");
        }
        let e = GrblReply::decode(b"ok\x00").unwrap_err().to_string();
        assert!(e.contains("byte 0x00 at 2"), "{e}");
        for bad in ["", "-", ".", "1e3", "+1", "1.2.3", "inf", "1,0"] {
            assert_eq!(grbl_number(bad), None, "{bad}");
        }
        assert_eq!(grbl_number("-.5"), Some(-0.5));
        assert_eq!(grbl_number("7."), Some(7.0));
    }
}
