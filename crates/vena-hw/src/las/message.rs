//! What the frames mean: requests of the host and replies of the actuator.

use arrayvec::ArrayVec;

use super::{LasFrame, LasFrameBytes, LasFrameError, LasFrameKind, LasPayload};

/// Command: read the status block (positions, current, force, temperature, fault).
pub const CMD_READ_STATUS: u8 = 0x30;
/// Command: read consecutive registers.
pub const CMD_READ_REGISTERS: u8 = 0x31;
/// Command: write consecutive registers.
pub const CMD_WRITE_REGISTERS: u8 = 0x32;

/// Most register values one frame can carry: (255 - command - register) / 2.
pub const LAS_MAX_VALUES: usize = (255 - 3) / 2;

/// The 16-bit register values of a write or of a register read's reply (at most
/// [`LAS_MAX_VALUES`], in a fixed-capacity array: no allocation).
pub type LasValues = ArrayVec<u16, LAS_MAX_VALUES>;
/// Bytes of the status block after the (reserved) register field.
const STATUS_LEN: usize = 12;

/// What is wrong with the content of a frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LasMessageError {
    /// The framing itself is wrong.
    #[error(transparent)]
    Frame(#[from] LasFrameError),
    /// A request was expected and a reply came, or the other way round.
    #[error("expected a LAS {expected:?} frame, got a {found:?} frame")]
    Kind {
        /// Kind expected.
        expected: LasFrameKind,
        /// Kind found.
        found: LasFrameKind,
    },
    /// The command byte is none of 0x30, 0x31, 0x32.
    #[error("unknown LAS command {command:#04x}")]
    UnknownCommand {
        /// The command byte.
        command: u8,
    },
    /// The payload does not have the length the command needs.
    #[error("LAS command {command:#04x} with a {len}-byte payload: expected {expected}")]
    PayloadLength {
        /// The command byte.
        command: u8,
        /// Payload length received.
        len: usize,
        /// What the command needs, in words.
        expected: &'static str,
    },
    /// A write carries no value, or more than fit in a frame.
    #[error("a LAS register write carries {count} values: 1 to {LAS_MAX_VALUES} fit in a frame")]
    ValueCount {
        /// Values asked for.
        count: usize,
    },
}

/// A request from the host.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
#[expect(
    clippy::large_enum_variant,
    reason = "the values are inline on purpose (254 bytes at most): a request never allocates"
)]
pub enum LasRequest {
    /// 0x30: read the status block. Sent with register 0x0000 (`L` = 3); the form without a
    /// register (`L` = 1) is accepted when decoding.
    ReadStatus {
        /// Actuator ID.
        id: u8,
    },
    /// 0x31: read `count` registers from `register` on (`L` = 4).
    ReadRegisters {
        /// Actuator ID.
        id: u8,
        /// First register.
        register: u16,
        /// Number of 16-bit registers.
        count: u8,
    },
    /// 0x32: write `values` to the registers from `register` on (`L` = 3 + 2 × values).
    WriteRegisters {
        /// Actuator ID.
        id: u8,
        /// First register.
        register: u16,
        /// One 16-bit value per register, sent little-endian.
        values: LasValues,
    },
}

impl LasRequest {
    /// A write of `values` to the registers from `register` on: 1 to [`LAS_MAX_VALUES`] values.
    pub fn write(id: u8, register: u16, values: &[u16]) -> Result<LasRequest, LasMessageError> {
        let count = values.len();
        match LasValues::try_from(values) {
            Ok(values) if !values.is_empty() => Ok(LasRequest::WriteRegisters {
                id,
                register,
                values,
            }),
            _ => Err(LasMessageError::ValueCount { count }),
        }
    }

    /// The actuator addressed.
    pub fn id(&self) -> u8 {
        match self {
            LasRequest::ReadStatus { id }
            | LasRequest::ReadRegisters { id, .. }
            | LasRequest::WriteRegisters { id, .. } => *id,
        }
    }

    /// The frame of this request.
    pub fn to_frame(&self) -> LasFrame {
        let (id, command, payload) = match self {
            LasRequest::ReadStatus { id } => (*id, CMD_READ_STATUS, payload(&[&[0, 0]])),
            LasRequest::ReadRegisters {
                id,
                register,
                count,
            } => (
                *id,
                CMD_READ_REGISTERS,
                payload(&[&register.to_le_bytes(), &[*count]]),
            ),
            LasRequest::WriteRegisters {
                id,
                register,
                values,
            } => (
                *id,
                CMD_WRITE_REGISTERS,
                register_payload(*register, values),
            ),
        };
        LasFrame {
            kind: LasFrameKind::Request,
            id,
            command,
            payload,
        }
    }

    /// The bytes on the wire.
    pub fn encode(&self) -> LasFrameBytes {
        self.to_frame().encode()
    }

    /// Parses the bytes of one request frame (as the simulated actuator receives it).
    pub fn decode(bytes: &[u8]) -> Result<LasRequest, LasMessageError> {
        LasRequest::from_frame(&LasFrame::decode(bytes)?)
    }

    /// Interprets a request frame.
    pub fn from_frame(frame: &LasFrame) -> Result<LasRequest, LasMessageError> {
        expect_kind(frame, LasFrameKind::Request)?;
        let id = frame.id;
        let payload = &frame.payload;
        match frame.command {
            CMD_READ_STATUS => match payload.len() {
                0 | 2 => Ok(LasRequest::ReadStatus { id }),
                len => Err(payload_length(
                    frame.command,
                    len,
                    "0 or 2 (register 0x0000)",
                )),
            },
            CMD_READ_REGISTERS => match payload[..] {
                [low, high, count] => Ok(LasRequest::ReadRegisters {
                    id,
                    register: u16::from_le_bytes([low, high]),
                    count,
                }),
                _ => Err(payload_length(
                    frame.command,
                    payload.len(),
                    "3 (register, count)",
                )),
            },
            CMD_WRITE_REGISTERS => {
                let (register, values) = split_registers(frame.command, payload)?;
                if values.is_empty() {
                    return Err(LasMessageError::ValueCount { count: 0 });
                }
                Ok(LasRequest::WriteRegisters {
                    id,
                    register,
                    values,
                })
            }
            command => Err(LasMessageError::UnknownCommand { command }),
        }
    }

    /// The (register, value) pairs a write stores, in order; none for reads.
    pub fn register_writes(&self) -> impl Iterator<Item = (u16, u16)> + '_ {
        let (register, values): (u16, &[u16]) = match self {
            LasRequest::WriteRegisters {
                register, values, ..
            } => (*register, values),
            _ => (0, &[]),
        };
        // Register addresses wrap rather than overflow: no panic whatever the request holds.
        std::iter::successors(Some(register), |r| Some(r.wrapping_add(1)))
            .zip(values.iter().copied())
    }
}

/// The fault code of the status block; 0 is no fault.
///
/// Bits 0-4 as one public client names them (the same as the bits of the vendor's BLA header;
/// see `PROTOCOLS.md`), as [`bitflags`] flags; bits 5-7 are kept as they come. Any nonzero code
/// stops the feed, and the raw code is kept for the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct LasFault(pub u8);

bitflags::bitflags! {
    impl LasFault: u8 {
        /// Bit 0: stalled (locked rotor).
        const STALL = 1 << 0;
        /// Bit 1: over temperature.
        const OVER_TEMPERATURE = 1 << 1;
        /// Bit 2: over current.
        const OVER_CURRENT = 1 << 2;
        /// Bit 3: motor fault.
        const MOTOR = 1 << 3;
        /// Bit 4: flash (parameter memory) fault.
        const FLASH = 1 << 4;
        // Bits no source names: kept, so that no operation drops them.
        const _ = !0;
    }
}

impl LasFault {
    /// No fault.
    pub const NONE: LasFault = LasFault(0);

    /// The names of the bits set, in bit order, as reports spell them (`over_temperature`;
    /// `bit5`.. for bits no source names).
    pub fn names(self) -> Vec<&'static str> {
        const UNNAMED: [&str; 8] = [
            "bit0", "bit1", "bit2", "bit3", "bit4", "bit5", "bit6", "bit7",
        ];
        // `iter` yields the named flags in declaration (bit) order, then the other bits as one.
        let mut names = Vec::new();
        for flag in self.iter() {
            let name = match flag {
                LasFault::STALL => "stall",
                LasFault::OVER_TEMPERATURE => "over_temperature",
                LasFault::OVER_CURRENT => "over_current",
                LasFault::MOTOR => "motor",
                LasFault::FLASH => "flash",
                rest => {
                    names.extend(
                        (0..8)
                            .filter(|bit| rest.0 & (1 << bit) != 0)
                            .map(|bit| UNNAMED[bit]),
                    );
                    continue;
                }
            };
            names.push(name);
        }
        names
    }

    /// Whether any fault is present.
    pub const fn is_fault(self) -> bool {
        self.0 != 0
    }
}

/// The status block of a 0x30 reply (LAF/LASF layout), 12 bytes little-endian.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct LasStatus {
    /// Target position, in counts.
    pub target_position: i16,
    /// Measured position, in counts.
    pub actual_position: i16,
    /// Motor current, in mA.
    pub current_ma: u16,
    /// Force sensor reading (LASF; in gf according to the client that documents the layout).
    pub force: i16,
    /// Force sensor raw ADC value.
    pub force_raw: u16,
    /// Temperature, in °C.
    pub temperature_c: i8,
    /// Fault code.
    pub fault: LasFault,
}

impl LasStatus {
    /// The 12 bytes of the block.
    pub fn encode(&self) -> [u8; STATUS_LEN] {
        let mut bytes = [0; STATUS_LEN];
        bytes[0..2].copy_from_slice(&self.target_position.to_le_bytes());
        bytes[2..4].copy_from_slice(&self.actual_position.to_le_bytes());
        bytes[4..6].copy_from_slice(&self.current_ma.to_le_bytes());
        bytes[6..8].copy_from_slice(&self.force.to_le_bytes());
        bytes[8..10].copy_from_slice(&self.force_raw.to_le_bytes());
        bytes[10..11].copy_from_slice(&self.temperature_c.to_le_bytes());
        bytes[11] = self.fault.0;
        bytes
    }

    /// Parses the 12 bytes of the block.
    pub fn decode(bytes: &[u8; STATUS_LEN]) -> LasStatus {
        LasStatus {
            target_position: i16::from_le_bytes([bytes[0], bytes[1]]),
            actual_position: i16::from_le_bytes([bytes[2], bytes[3]]),
            current_ma: u16::from_le_bytes([bytes[4], bytes[5]]),
            force: i16::from_le_bytes([bytes[6], bytes[7]]),
            force_raw: u16::from_le_bytes([bytes[8], bytes[9]]),
            temperature_c: i8::from_le_bytes([bytes[10]]),
            fault: LasFault(bytes[11]),
        }
    }
}

/// A reply from the actuator.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
#[expect(
    clippy::large_enum_variant,
    reason = "the values are inline on purpose (252 bytes at most): a reply never allocates"
)]
pub enum LasReply {
    /// To 0x30: the status block (after a reserved register field, sent as 0x0000).
    Status {
        /// Actuator ID.
        id: u8,
        /// The block.
        status: LasStatus,
    },
    /// To 0x31: the values of the registers from `register` on.
    Registers {
        /// Actuator ID.
        id: u8,
        /// First register.
        register: u16,
        /// One value per register.
        values: LasValues,
    },
    /// To 0x32: the status block, after the first register written (as the Arduino and glove
    /// clients read it; see `PROTOCOLS.md`).
    Written {
        /// Actuator ID.
        id: u8,
        /// First register written.
        register: u16,
        /// The status block at the write.
        status: LasStatus,
    },
}

impl LasReply {
    /// The actuator that replied.
    pub fn id(&self) -> u8 {
        match self {
            LasReply::Status { id, .. }
            | LasReply::Registers { id, .. }
            | LasReply::Written { id, .. } => *id,
        }
    }

    /// The frame of this reply.
    pub fn to_frame(&self) -> LasFrame {
        let (id, command, payload) = match self {
            LasReply::Status { id, status } => {
                (*id, CMD_READ_STATUS, payload(&[&[0, 0], &status.encode()]))
            }
            LasReply::Registers {
                id,
                register,
                values,
            } => (*id, CMD_READ_REGISTERS, register_payload(*register, values)),
            LasReply::Written {
                id,
                register,
                status,
            } => (
                *id,
                CMD_WRITE_REGISTERS,
                payload(&[&register.to_le_bytes(), &status.encode()]),
            ),
        };
        LasFrame {
            kind: LasFrameKind::Reply,
            id,
            command,
            payload,
        }
    }

    /// The bytes on the wire (as the simulated actuator sends them).
    pub fn encode(&self) -> LasFrameBytes {
        self.to_frame().encode()
    }

    /// Parses the bytes of one reply frame.
    pub fn decode(bytes: &[u8]) -> Result<LasReply, LasMessageError> {
        LasReply::from_frame(&LasFrame::decode(bytes)?)
    }

    /// Interprets a reply frame.
    pub fn from_frame(frame: &LasFrame) -> Result<LasReply, LasMessageError> {
        expect_kind(frame, LasFrameKind::Reply)?;
        let id = frame.id;
        match frame.command {
            CMD_READ_STATUS => {
                let block = frame
                    .payload
                    .get(2..)
                    .and_then(|block| <&[u8; STATUS_LEN]>::try_from(block).ok())
                    .ok_or_else(|| {
                        payload_length(
                            frame.command,
                            frame.payload.len(),
                            "14 (reserved register, 12-byte status)",
                        )
                    })?;
                Ok(LasReply::Status {
                    id,
                    status: LasStatus::decode(block),
                })
            }
            CMD_READ_REGISTERS => {
                let (register, values) = split_registers(frame.command, &frame.payload)?;
                Ok(LasReply::Registers {
                    id,
                    register,
                    values,
                })
            }
            CMD_WRITE_REGISTERS => {
                let (register, block) = frame
                    .payload
                    .split_first_chunk::<2>()
                    .and_then(|(register, block)| {
                        Some((*register, <&[u8; STATUS_LEN]>::try_from(block).ok()?))
                    })
                    .ok_or_else(|| {
                        payload_length(
                            frame.command,
                            frame.payload.len(),
                            "14 (register, 12-byte status)",
                        )
                    })?;
                Ok(LasReply::Written {
                    id,
                    register: u16::from_le_bytes(register),
                    status: LasStatus::decode(block),
                })
            }
            command => Err(LasMessageError::UnknownCommand { command }),
        }
    }
}

fn expect_kind(frame: &LasFrame, expected: LasFrameKind) -> Result<(), LasMessageError> {
    if frame.kind == expected {
        Ok(())
    } else {
        Err(LasMessageError::Kind {
            expected,
            found: frame.kind,
        })
    }
}

fn payload_length(command: u8, len: usize, expected: &'static str) -> LasMessageError {
    LasMessageError::PayloadLength {
        command,
        len,
        expected,
    }
}

/// The parts one after the other (at most 14 bytes here: they fit).
fn payload(parts: &[&[u8]]) -> LasPayload {
    let mut payload = LasPayload::new();
    for part in parts {
        payload.extend(part.iter().copied());
    }
    payload
}

/// Register (LE) then one LE word per value: at most 2 + 2 × 126 = 254 bytes, a full payload.
fn register_payload(register: u16, values: &LasValues) -> LasPayload {
    let mut payload = LasPayload::new();
    payload.extend(register.to_le_bytes());
    payload.extend(values.iter().flat_map(|value| value.to_le_bytes()));
    payload
}

/// Splits a register payload into the register and its LE words.
fn split_registers(command: u8, payload: &[u8]) -> Result<(u16, LasValues), LasMessageError> {
    match payload {
        [low, high, data @ ..] if data.len().is_multiple_of(2) => {
            let mut values = LasValues::new();
            for word in data.chunks_exact(2) {
                // A payload of at most 254 bytes holds at most 126 words: this never fails.
                values
                    .try_push(u16::from_le_bytes([word[0], word[1]]))
                    .map_err(|_| LasMessageError::ValueCount {
                        count: data.len() / 2,
                    })?;
            }
            Ok((u16::from_le_bytes([*low, *high]), values))
        }
        _ => Err(payload_length(
            command,
            payload.len(),
            "2 (register) plus an even number of data bytes",
        )),
    }
}
