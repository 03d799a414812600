//! Inspire-Robots LAS/LASF micro linear servo actuator: the serial frames (921 600 Bd, 8N1).
//!
//! Every frame is
//!
//! ```text
//! header (2) | length L (1) | id (1) | command (1) | register (2, LE) | data (LE) | checksum (1)
//! ```
//!
//! with header `55 AA` from the host and `AA 55` from the actuator, `L` the number of bytes from
//! the command through the last data byte (so the frame is `L + 5` bytes), and the checksum the
//! 8-bit sum of the bytes from `L` through the last data byte. Commands: 0x30 read status, 0x31
//! read registers, 0x32 write registers. Register values are 16-bit little-endian.
//!
//! [`LasFrame`] is the framing alone; [`LasRequest`] and [`LasReply`] give the frames meaning;
//! [`LasFrameDecoder`] cuts frames out of a byte stream; [`LasConfig`] holds the actuator's ID,
//! scale and register map and builds the requests of the driver ("move to 6.5 mm", "stop").
//! `PROTOCOLS.md` says which parts are confirmed by public sources and which are assumed.

mod config;
mod decoder;
mod frame;
mod message;

pub use config::{LasCommand, LasConfig, LasConfigError, LasControlMode};
pub use decoder::{LasFrameDecoder, LasStreamError};
pub use frame::{
    LAS_MAX_FRAME_LEN, LAS_MAX_PAYLOAD_LEN, LAS_REPLY_HEADER, LAS_REQUEST_HEADER, LasFrame,
    LasFrameBytes, LasFrameError, LasFrameKind, LasPayload, checksum,
};
pub use message::{
    CMD_READ_REGISTERS, CMD_READ_STATUS, CMD_WRITE_REGISTERS, LAS_MAX_VALUES, LasFault,
    LasMessageError, LasReply, LasRequest, LasStatus, LasValues,
};
