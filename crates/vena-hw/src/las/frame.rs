//! One frame: header, length, id, command, payload, checksum.
//!
//! Frames are at most [`LAS_MAX_FRAME_LEN`] bytes, so payloads and encoded frames live in
//! fixed-capacity arrays ([`arrayvec::ArrayVec`]): no frame allocates, decoded or encoded.

use arrayvec::ArrayVec;

/// Header of a frame from the host.
pub const LAS_REQUEST_HEADER: [u8; 2] = [0x55, 0xAA];
/// Header of a frame from the actuator.
pub const LAS_REPLY_HEADER: [u8; 2] = [0xAA, 0x55];
/// Longest frame: `L` = 255.
pub const LAS_MAX_FRAME_LEN: usize = 255 + 5;
/// Longest payload: `L` counts the command byte too.
pub const LAS_MAX_PAYLOAD_LEN: usize = 255 - 1;

/// The bytes after a frame's command, before its checksum (at most [`LAS_MAX_PAYLOAD_LEN`]).
pub type LasPayload = ArrayVec<u8, LAS_MAX_PAYLOAD_LEN>;
/// The bytes of one frame on the wire (at most [`LAS_MAX_FRAME_LEN`]).
pub type LasFrameBytes = ArrayVec<u8, LAS_MAX_FRAME_LEN>;

/// Bytes of a frame besides the `L` counted ones: header, `L`, id, checksum.
pub(crate) const OVERHEAD: usize = 5;

/// What is wrong with the bytes of one frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LasFrameError {
    /// Fewer bytes than the smallest frame (6).
    #[error("LAS frame is {len} bytes long, shorter than the 6 of the smallest frame")]
    TooShort {
        /// Length received.
        len: usize,
    },
    /// The header is neither `55 AA` nor `AA 55`.
    #[error("LAS frame header is {found:02X?}, expected 55 AA (request) or AA 55 (reply)")]
    Header {
        /// The first two bytes.
        found: [u8; 2],
    },
    /// `L` is 0: there is no command byte.
    #[error("LAS frame length byte is 0: no command")]
    ZeroLength,
    /// The buffer is not `L + 5` bytes long.
    #[error("LAS frame declares length {declared} ({} bytes in all) but is {len} bytes", *declared as usize + OVERHEAD)]
    Length {
        /// The `L` byte.
        declared: u8,
        /// Length received.
        len: usize,
    },
    /// The checksum byte does not match the sum.
    #[error("LAS frame checksum is {found:#04x}, the bytes sum to {expected:#04x}")]
    Checksum {
        /// Sum of the bytes from `L` through the last data byte.
        expected: u8,
        /// The checksum byte received.
        found: u8,
    },
    /// More than [`LAS_MAX_PAYLOAD_LEN`] payload bytes do not fit the length byte.
    #[error("LAS payload of {len} bytes is longer than the 254 a frame can hold")]
    PayloadTooLong {
        /// Payload length asked for.
        len: usize,
    },
}

/// Who sent a frame, told by its header.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LasFrameKind {
    /// Host to actuator, `55 AA`.
    Request,
    /// Actuator to host, `AA 55`.
    Reply,
}

impl LasFrameKind {
    /// The two header bytes.
    pub const fn header(self) -> [u8; 2] {
        match self {
            LasFrameKind::Request => LAS_REQUEST_HEADER,
            LasFrameKind::Reply => LAS_REPLY_HEADER,
        }
    }
}

/// A frame, framing checked, meaning not interpreted.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct LasFrame {
    /// Request or reply.
    pub kind: LasFrameKind,
    /// Actuator ID (1 by default; 0xFF broadcast).
    pub id: u8,
    /// Command byte.
    pub command: u8,
    /// Bytes after the command, before the checksum: usually the register (2, LE) and data.
    pub payload: LasPayload,
}

/// The 8-bit sum of `bytes` (the frame's checksum over `L` through the last data byte).
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0_u8, |sum, &byte| sum.wrapping_add(byte))
}

impl LasFrame {
    /// A frame with `payload` after its command, refused if the payload is longer than
    /// [`LAS_MAX_PAYLOAD_LEN`].
    pub fn new(
        kind: LasFrameKind,
        id: u8,
        command: u8,
        payload: &[u8],
    ) -> Result<LasFrame, LasFrameError> {
        let payload = LasPayload::try_from(payload)
            .map_err(|_| LasFrameError::PayloadTooLong { len: payload.len() })?;
        Ok(LasFrame {
            kind,
            id,
            command,
            payload,
        })
    }

    /// The bytes on the wire.
    pub fn encode(&self) -> LasFrameBytes {
        let mut bytes = LasFrameBytes::new();
        bytes.extend(self.kind.header());
        // A payload holds at most 254 bytes: `L` fits its byte and the frame its array.
        bytes.extend([self.payload.len() as u8 + 1, self.id, self.command]);
        bytes.extend(self.payload.iter().copied());
        // The checksum skips the header: it starts at the length byte.
        let sum = checksum(&bytes[2..]);
        bytes.push(sum);
        bytes
    }

    /// Parses exactly one frame.
    pub fn decode(bytes: &[u8]) -> Result<LasFrame, LasFrameError> {
        if bytes.len() < OVERHEAD + 1 {
            return Err(LasFrameError::TooShort { len: bytes.len() });
        }
        let header = [bytes[0], bytes[1]];
        let kind = match header {
            LAS_REQUEST_HEADER => LasFrameKind::Request,
            LAS_REPLY_HEADER => LasFrameKind::Reply,
            found => return Err(LasFrameError::Header { found }),
        };
        Self::decode_body(kind, &bytes[2..])
    }

    /// Parses the bytes after a header: `L | id | command | payload | checksum`.
    pub(crate) fn decode_body(kind: LasFrameKind, body: &[u8]) -> Result<LasFrame, LasFrameError> {
        let declared = *body.first().ok_or(LasFrameError::TooShort { len: 2 })?;
        if declared == 0 {
            return Err(LasFrameError::ZeroLength);
        }
        if body.len() != usize::from(declared) + OVERHEAD - 2 {
            return Err(LasFrameError::Length {
                declared,
                len: body.len() + 2,
            });
        }
        let (summed, found) = body.split_at(body.len() - 1);
        let expected = checksum(summed);
        if expected != found[0] {
            return Err(LasFrameError::Checksum {
                expected,
                found: found[0],
            });
        }
        // `L` <= 255, so the payload (`L` - 1 bytes) always fits.
        LasFrame::new(kind, summed[1], summed[2], &summed[3..])
    }
}
