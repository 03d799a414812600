//! An LCR meter measuring the impedance at the needle's tip, over SCPI on a TCP socket: the
//! command subset of the Keysight E4980A (and the meters that copy its tree), as public drivers
//! of it use it (`crates/vena-hw/PROTOCOLS.md`). Pure: the bytes of the requests, a line decoder
//! of the replies that resynchronises on the next newline, and the parser of a measurement.
//!
//! ```text
//! host -> meter   :FUNC:IMP ZTR;:FREQ 100000;:TRIG:SOUR BUS\n    once: |Z|-theta in rad, 100 kHz
//! host -> meter   *IDN?\n                                        the meter answers one line
//! host -> meter   :TRIG:IMM;:FETC:IMP:FORM?\n                    each reading: trigger, fetch
//! meter -> host   +1.33690E+03,-1.20000E-02,+0\n                 |Z| ohm, theta rad, status
//! ```
//!
//! Status (the E4980A's): 0 normal, +1 overload (|Z| past the range: the tip in air, read as
//! [`ConfirmationValue::OverRange`]), +3 signal source overloaded, +4 ALC unable to regulate,
//! -1 no data. A fourth field (the comparator's bin) may follow and is kept.

use vena_hal::confirmation::ConfirmationValue;

/// The SCPI raw-socket port of LAN instruments (the E4980A's, and IVI's convention).
pub const SCPI_PORT: u16 = 5025;
/// Longest reply line taken, in bytes, without its newline.
pub const MAX_LINE_LEN: usize = 256;
/// The measuring frequency vena asks for, in Hz (the model's: `vena_sim::impedance`).
pub const MEASURING_FREQUENCY_HZ: f64 = 100e3;

/// What the host sends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LcrRequest {
    /// `*IDN?`: the meter names itself (one line).
    Identify,
    /// `:FUNC:IMP ZTR;:FREQ <Hz>;:TRIG:SOUR BUS`: |Z| and its phase in rad, at this frequency,
    /// measured on the host's trigger (no reply).
    Configure {
        /// The measuring frequency, in Hz.
        frequency_hz: f64,
    },
    /// `:TRIG:IMM;:FETC:IMP:FORM?`: one measurement, answered with one [`Measurement`] line.
    Measure,
}

impl LcrRequest {
    /// The request's line, newline included.
    pub fn encode(&self) -> String {
        match *self {
            LcrRequest::Identify => "*IDN?\n".into(),
            LcrRequest::Configure { frequency_hz } => {
                format!(":FUNC:IMP ZTR;:FREQ {frequency_hz};:TRIG:SOUR BUS\n")
            }
            LcrRequest::Measure => ":TRIG:IMM;:FETC:IMP:FORM?\n".into(),
        }
    }
}

/// The measurement status the meter reports (its third field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasurementStatus {
    /// 0: a valid measurement.
    Normal,
    /// +1: past the measurement range (an open circuit).
    Overload,
    /// +3: the signal source is overloaded.
    SourceOverload,
    /// +4: the automatic level control cannot regulate.
    AlcUnregulated,
    /// -1: no data in the buffer.
    NoData,
}

impl MeasurementStatus {
    /// The status of a code, if it is one of the meter's.
    pub fn from_code(code: i32) -> Option<Self> {
        Some(match code {
            0 => MeasurementStatus::Normal,
            1 => MeasurementStatus::Overload,
            3 => MeasurementStatus::SourceOverload,
            4 => MeasurementStatus::AlcUnregulated,
            -1 => MeasurementStatus::NoData,
            _ => return None,
        })
    }

    /// Its code on the wire.
    pub fn code(self) -> i32 {
        match self {
            MeasurementStatus::Normal => 0,
            MeasurementStatus::Overload => 1,
            MeasurementStatus::SourceOverload => 3,
            MeasurementStatus::AlcUnregulated => 4,
            MeasurementStatus::NoData => -1,
        }
    }
}

/// One reply to `:FETC:IMP:FORM?` in `ZTR` mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// The primary parameter, |Z|, in ohm.
    pub magnitude_ohm: f64,
    /// The secondary parameter, the phase, in rad.
    pub phase_rad: f64,
    /// The status.
    pub status: MeasurementStatus,
    /// The comparator's bin, when the meter sends one.
    pub bin: Option<i32>,
}

/// Why a reply line is not a measurement.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LcrError {
    /// A line longer than [`MAX_LINE_LEN`] (skipped to its newline).
    #[error("LCR reply line of {len}+ bytes: longer than {MAX_LINE_LEN}")]
    TooLong {
        /// Bytes seen before it was cut.
        len: usize,
    },
    /// A byte outside printable ASCII.
    #[error("LCR reply {line}: byte {byte:#04x} at {at} is not printable ASCII")]
    NotAscii {
        /// The line, escaped.
        line: String,
        /// The byte.
        byte: u8,
        /// Its offset in the line.
        at: usize,
    },
    /// Not 3 or 4 comma-separated fields.
    #[error("LCR reply {line}: {count} fields, expected 3 or 4 (|Z|,theta,status[,bin])")]
    Fields {
        /// The line, escaped.
        line: String,
        /// Fields found.
        count: usize,
    },
    /// A field that is not an SCPI number (NR1, NR2 or NR3; no `INF`, no `NAN`).
    #[error("LCR reply {line}: the {field} {text:?} is not a number")]
    Number {
        /// The line, escaped.
        line: String,
        /// Which field.
        field: &'static str,
        /// Its text.
        text: String,
    },
    /// A status code the meter does not document.
    #[error("LCR reply {line}: unknown status {code} (0 normal, 1 overload, 3, 4, -1)")]
    Status {
        /// The line, escaped.
        line: String,
        /// The code.
        code: i32,
    },
}

impl Measurement {
    /// The reply line, newline included: each number in NR3 with as many digits as make it
    /// read back the same.
    pub fn encode(&self) -> String {
        let mut line = format!(
            "{},{},{:+}",
            nr3(self.magnitude_ohm),
            nr3(self.phase_rad),
            self.status.code()
        );
        if let Some(bin) = self.bin {
            line += &format!(",{bin:+}");
        }
        line.push('\n');
        line
    }

    /// Parses one reply line (without its newline; a trailing `\r` and spaces around fields
    /// are taken).
    ///
    /// # Errors
    /// [`LcrError`], naming the line.
    pub fn decode(line: &[u8]) -> Result<Measurement, LcrError> {
        if let Some(at) = line
            .iter()
            .position(|&b| !(0x20..0x7f).contains(&b) && b != b'\r')
        {
            return Err(LcrError::NotAscii {
                line: escaped(line),
                byte: line[at],
                at,
            });
        }
        // Printable ASCII: valid UTF-8.
        let text = std::str::from_utf8(line).unwrap_or_default();
        let text = text.strip_suffix('\r').unwrap_or(text);
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if !(3..=4).contains(&fields.len()) {
            return Err(LcrError::Fields {
                line: escaped(line),
                count: fields.len(),
            });
        }
        let number = |field: &'static str, s: &str| {
            scpi_number(s).ok_or_else(|| LcrError::Number {
                line: escaped(line),
                field,
                text: s.to_owned(),
            })
        };
        let integer = |field: &'static str, s: &str| {
            scpi_integer(s).ok_or_else(|| LcrError::Number {
                line: escaped(line),
                field,
                text: s.to_owned(),
            })
        };
        let magnitude_ohm = number("|Z|", fields[0])?;
        let phase_rad = number("phase", fields[1])?;
        let code = integer("status", fields[2])?;
        let status = MeasurementStatus::from_code(code).ok_or_else(|| LcrError::Status {
            line: escaped(line),
            code,
        })?;
        let bin = fields.get(3).map(|s| integer("bin", s)).transpose()?;
        Ok(Measurement {
            magnitude_ohm,
            phase_rad,
            status,
            bin,
        })
    }

    /// The reading it stands for: a normal one the impedance (checked: finite, >= 0, phase
    /// within ±π), an overload [`ConfirmationValue::OverRange`].
    ///
    /// # Errors
    /// [`vena_hal::confirmation::ConfirmationError::Refused`] naming `device`: a status that is
    /// no measurement (source overload, ALC, no data), or an impossible value.
    pub fn value(
        &self,
        device: &'static str,
    ) -> Result<ConfirmationValue, vena_hal::confirmation::ConfirmationError> {
        match self.status {
            MeasurementStatus::Normal => ConfirmationValue::TipImpedance {
                magnitude_ohm: self.magnitude_ohm,
                phase_rad: self.phase_rad,
            }
            .checked(device),
            MeasurementStatus::Overload => Ok(ConfirmationValue::OverRange),
            other => Err(vena_hal::confirmation::ConfirmationError::Refused {
                device,
                detail: format!(
                    "the meter's status is {other:?} ({:+}): no measurement",
                    other.code()
                ),
            }),
        }
    }
}

/// `v` in NR3: `+1.3369E+03`, the shortest mantissa that reads back as `v`.
fn nr3(v: f64) -> String {
    let e = format!("{v:+E}");
    match e.split_once('E') {
        Some((mantissa, exponent)) => {
            let exponent: i32 = exponent.parse().unwrap_or(0);
            format!("{mantissa}E{exponent:+03}")
        }
        None => e,
    }
}

/// An SCPI decimal number: `[+-]digits[.digits][E[+-]digits]` (digits on at least one side of
/// the point), parsed. `INF`, `NAN`, hex and empty text are not numbers.
fn scpi_number(s: &str) -> Option<f64> {
    let b = s.as_bytes();
    let mut i = usize::from(matches!(b.first(), Some(b'+' | b'-')));
    let digits = |i: &mut usize| {
        let start = *i;
        while b.get(*i).is_some_and(u8::is_ascii_digit) {
            *i += 1;
        }
        *i - start
    };
    let mut mantissa = digits(&mut i);
    if b.get(i) == Some(&b'.') {
        i += 1;
        mantissa += digits(&mut i);
    }
    if mantissa == 0 {
        return None;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        i += usize::from(matches!(b.get(i), Some(b'+' | b'-')));
        if digits(&mut i) == 0 {
            return None;
        }
    }
    if i != b.len() {
        return None;
    }
    s.parse().ok().filter(|v: &f64| v.is_finite())
}

/// An SCPI integer (NR1): `[+-]digits`, within i32.
fn scpi_integer(s: &str) -> Option<i32> {
    let digits = s.strip_prefix(['+', '-']).unwrap_or(s);
    if digits.is_empty() || !digits.bytes().all(|c| c.is_ascii_digit()) {
        return None;
    }
    s.parse().ok()
}

/// A line for a message: printable ASCII as is, other bytes `\xNN`, cut at 80 bytes.
pub(crate) fn escaped(line: &[u8]) -> String {
    let mut out = String::from("\"");
    for &b in line.iter().take(80) {
        if (0x20..0x7f).contains(&b) && b != b'"' && b != b'\\' {
            out.push(char::from(b));
        } else {
            out += &format!("\\x{b:02x}");
        }
    }
    if line.len() > 80 {
        out += "...";
    }
    out.push('"');
    out
}

/// Splits the meter's byte stream into lines at `\n`, whatever the chunks. A line longer than
/// [`MAX_LINE_LEN`] is reported once ([`LcrError::TooLong`]) and skipped to its newline, so the
/// next line is read whole.
#[derive(Clone, Debug, Default)]
pub struct LineDecoder {
    line: Vec<u8>,
    /// Bytes of an over-long line skipped so far (0: none being skipped).
    skipping: usize,
}

impl LineDecoder {
    /// A decoder at the start of a line.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes a chunk; hands each whole line (without its `\n`), or the error of an over-long
    /// one, to `each`.
    pub fn feed(&mut self, chunk: &[u8], mut each: impl FnMut(Result<&[u8], LcrError>)) {
        for &b in chunk {
            if b == b'\n' {
                if self.skipping > 0 {
                    self.skipping = 0;
                } else {
                    each(Ok(&self.line));
                }
                self.line.clear();
            } else if self.skipping > 0 {
                self.skipping += 1;
            } else if self.line.len() == MAX_LINE_LEN {
                each(Err(LcrError::TooLong {
                    len: MAX_LINE_LEN + 1,
                }));
                self.line.clear();
                self.skipping = MAX_LINE_LEN + 1;
            } else {
                self.line.push(b);
            }
        }
    }

    /// Bytes of an unfinished line held.
    pub fn pending(&self) -> usize {
        self.line.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_of_the_meter_parse_as_its_drivers_read_them() {
        // As a public E4980A driver's tests give them.
        let m = Measurement::decode(b"+1.00000E-09,+5.00000E-03,+0").unwrap();
        assert_eq!((m.magnitude_ohm, m.phase_rad), (1e-9, 5e-3));
        assert_eq!((m.status, m.bin), (MeasurementStatus::Normal, None));
        let o = Measurement::decode(b"+9.99999E+37,+9.99999E+37,+1\r").unwrap();
        assert_eq!(o.status, MeasurementStatus::Overload);
        assert_eq!(o.value("m").unwrap(), ConfirmationValue::OverRange);
        let b = Measurement::decode(b"+1.00000E-09,+5.00000E-03,+0,+3").unwrap();
        assert_eq!(b.bin, Some(3));
        assert_eq!(
            Measurement::decode(b"+1.00000E-09,+5.00000E-03"),
            Err(LcrError::Fields {
                line: "\"+1.00000E-09,+5.00000E-03\"".into(),
                count: 2
            })
        );
        let e = Measurement::decode(b"INF,0,+0").unwrap_err().to_string();
        assert_eq!(e, "LCR reply \"INF,0,+0\": the |Z| \"INF\" is not a number");
        let e = Measurement::decode(b"1,0,+2").unwrap_err().to_string();
        assert!(e.contains("unknown status 2"), "{e}");
        let e = Measurement::decode(b"1,0\x00,+0").unwrap_err().to_string();
        assert!(e.contains("byte 0x00 at 3"), "{e}");
        // Numbers the grammar refuses.
        for bad in [
            "", "+", ".", "1e", "1e+", "0x10", "1.2.3", "nan", "1 2", "--1",
        ] {
            assert_eq!(scpi_number(bad), None, "{bad}");
        }
        assert_eq!(scpi_number("-.5e-1"), Some(-0.05));
        assert_eq!(scpi_number("7."), Some(7.0));
        // Too large for a double: refused, not infinite.
        assert_eq!(scpi_number("1E400"), None);
    }

    #[test]
    fn a_measurement_encodes_as_the_meter_sends_it() {
        let m = Measurement {
            magnitude_ohm: 1336.9,
            phase_rad: -0.012,
            status: MeasurementStatus::Normal,
            bin: None,
        };
        assert_eq!(m.encode(), "+1.3369E+03,-1.2E-02,+0\n");
        assert_eq!(
            LcrRequest::Configure {
                frequency_hz: MEASURING_FREQUENCY_HZ
            }
            .encode(),
            ":FUNC:IMP ZTR;:FREQ 100000;:TRIG:SOUR BUS\n"
        );
        let source = Measurement {
            status: MeasurementStatus::SourceOverload,
            ..m
        };
        let e = source.value("meter").unwrap_err().to_string();
        assert!(e.contains("SourceOverload (+3)"), "{e}");
    }

    #[test]
    fn an_over_long_line_is_reported_once_and_the_next_is_whole() {
        let mut d = LineDecoder::new();
        let mut out = Vec::new();
        let mut long = vec![b'1'; MAX_LINE_LEN + 40];
        long.extend_from_slice(b"\n1,0,+0\n");
        d.feed(&long, |r| out.push(r.map(<[u8]>::to_vec)));
        assert_eq!(
            out,
            vec![
                Err(LcrError::TooLong {
                    len: MAX_LINE_LEN + 1
                }),
                Ok(b"1,0,+0".to_vec())
            ]
        );
        assert_eq!(d.pending(), 0);
    }
}
