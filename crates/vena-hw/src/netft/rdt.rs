//! RDT requests and records: the bytes on the UDP socket.

use super::status::StatusWord;
use vena_hal::Wrench;

use super::{Calibration, CalibrationError, WrenchScale};

/// UDP port of the sensor's RDT server.
pub const RDT_PORT: u16 = 49152;
/// First field of every request.
pub const RDT_REQUEST_HEADER: u16 = 0x1234;
/// Length of a request, in bytes.
pub const RDT_REQUEST_LEN: usize = 8;
/// Length of one record, in bytes.
pub const RDT_RECORD_LEN: usize = 36;

/// What went wrong decoding an RDT request or datagram.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RdtError {
    /// A request is exactly 8 bytes.
    #[error("RDT request is {len} bytes long, expected {RDT_REQUEST_LEN}")]
    RequestLength {
        /// Length received.
        len: usize,
    },
    /// A request starts with 0x1234.
    #[error("RDT request header is {found:#06x}, expected {RDT_REQUEST_HEADER:#06x}")]
    RequestHeader {
        /// Header received.
        found: u16,
    },
    /// The command code is none of those the sensor documents.
    #[error("unknown RDT command {code:#06x}")]
    UnknownCommand {
        /// Command code received.
        code: u16,
    },
    /// A datagram holds a whole, positive number of 36-byte records.
    #[error("RDT datagram is {len} bytes long, not a positive multiple of {RDT_RECORD_LEN}")]
    DatagramLength {
        /// Length received.
        len: usize,
    },
}

/// The commands of an [`RdtRequest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RdtCommand {
    /// 0x0000: stop streaming.
    StopStreaming,
    /// 0x0002: start real-time streaming (one record per datagram, at the RDT output rate).
    StartRealTime,
    /// 0x0003: start buffered streaming (several records per datagram).
    StartBuffered,
    /// 0x0042: set the software bias (tare) to the current load.
    SetSoftwareBias,
}

impl RdtCommand {
    /// Every command, in code order.
    pub const ALL: [RdtCommand; 4] = [
        RdtCommand::StopStreaming,
        RdtCommand::StartRealTime,
        RdtCommand::StartBuffered,
        RdtCommand::SetSoftwareBias,
    ];

    /// The command code on the wire.
    pub const fn code(self) -> u16 {
        match self {
            RdtCommand::StopStreaming => 0x0000,
            RdtCommand::StartRealTime => 0x0002,
            RdtCommand::StartBuffered => 0x0003,
            RdtCommand::SetSoftwareBias => 0x0042,
        }
    }

    /// The command of a code, if it is one.
    pub const fn from_code(code: u16) -> Option<RdtCommand> {
        match code {
            0x0000 => Some(RdtCommand::StopStreaming),
            0x0002 => Some(RdtCommand::StartRealTime),
            0x0003 => Some(RdtCommand::StartBuffered),
            0x0042 => Some(RdtCommand::SetSoftwareBias),
            _ => None,
        }
    }
}

/// A request from the host to the sensor: `u16 0x1234 | u16 command | u32 sample_count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RdtRequest {
    /// What to do.
    pub command: RdtCommand,
    /// Records to send before stopping; 0 streams until a stop request.
    pub sample_count: u32,
}

impl RdtRequest {
    /// Start real-time streaming until stopped.
    pub const fn start_real_time() -> RdtRequest {
        RdtRequest {
            command: RdtCommand::StartRealTime,
            sample_count: 0,
        }
    }

    /// Stop streaming.
    pub const fn stop() -> RdtRequest {
        RdtRequest {
            command: RdtCommand::StopStreaming,
            sample_count: 0,
        }
    }

    /// Set the software bias.
    pub const fn set_bias() -> RdtRequest {
        RdtRequest {
            command: RdtCommand::SetSoftwareBias,
            sample_count: 0,
        }
    }

    /// The 8 bytes on the wire.
    pub fn encode(&self) -> [u8; RDT_REQUEST_LEN] {
        let mut bytes = [0; RDT_REQUEST_LEN];
        bytes[0..2].copy_from_slice(&RDT_REQUEST_HEADER.to_be_bytes());
        bytes[2..4].copy_from_slice(&self.command.code().to_be_bytes());
        bytes[4..8].copy_from_slice(&self.sample_count.to_be_bytes());
        bytes
    }

    /// Parses a request datagram (as the simulated sensor receives it).
    pub fn decode(bytes: &[u8]) -> Result<RdtRequest, RdtError> {
        let bytes: &[u8; RDT_REQUEST_LEN] = bytes
            .try_into()
            .map_err(|_| RdtError::RequestLength { len: bytes.len() })?;
        let header = u16::from_be_bytes([bytes[0], bytes[1]]);
        if header != RDT_REQUEST_HEADER {
            return Err(RdtError::RequestHeader { found: header });
        }
        let code = u16::from_be_bytes([bytes[2], bytes[3]]);
        let command = RdtCommand::from_code(code).ok_or(RdtError::UnknownCommand { code })?;
        let sample_count = u32::from_be_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
        Ok(RdtRequest {
            command,
            sample_count,
        })
    }
}

/// One sample from the sensor: `u32 rdt_sequence | u32 ft_sequence | u32 status | 6 × i32 counts`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RdtRecord {
    /// Position of this record in the RDT output stream (counts records sent; wraps at 2^32).
    pub rdt_sequence: u32,
    /// Internal sample number of the F/T measurement (counts at the internal rate, not reset by a
    /// new stream request).
    pub ft_sequence: u32,
    /// System status code.
    pub status: StatusWord,
    /// Raw counts, in order Fx, Fy, Fz, Tx, Ty, Tz.
    pub counts: [i32; 6],
}

impl RdtRecord {
    /// The 36 bytes on the wire.
    pub fn encode(&self) -> [u8; RDT_RECORD_LEN] {
        let mut bytes = [0; RDT_RECORD_LEN];
        bytes[0..4].copy_from_slice(&self.rdt_sequence.to_be_bytes());
        bytes[4..8].copy_from_slice(&self.ft_sequence.to_be_bytes());
        bytes[8..12].copy_from_slice(&self.status.0.to_be_bytes());
        for (axis, count) in self.counts.iter().enumerate() {
            let at = 12 + 4 * axis;
            bytes[at..at + 4].copy_from_slice(&count.to_be_bytes());
        }
        bytes
    }

    /// Parses one record.
    pub fn decode(bytes: &[u8; RDT_RECORD_LEN]) -> RdtRecord {
        let word = |at: usize| [bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]];
        let mut counts = [0; 6];
        for (axis, count) in counts.iter_mut().enumerate() {
            *count = i32::from_be_bytes(word(12 + 4 * axis));
        }
        RdtRecord {
            rdt_sequence: u32::from_be_bytes(word(0)),
            ft_sequence: u32::from_be_bytes(word(4)),
            status: StatusWord(u32::from_be_bytes(word(8))),
            counts,
        }
    }

    /// The wrench in SI units under a calibration (fails only if the calibration is invalid).
    pub fn wrench(&self, calibration: &Calibration) -> Result<Wrench, CalibrationError> {
        Ok(calibration.scale()?.wrench(&self.counts))
    }

    /// The wrench in SI units under a validated scale (the per-sample path: no allocation, no
    /// failure).
    pub fn wrench_scaled(&self, scale: &WrenchScale) -> Wrench {
        scale.wrench(&self.counts)
    }
}

/// Parses a datagram of one or more records: its length is checked here, and the records are
/// decoded one by one as the iterator is taken (no allocation, whatever the datagram holds).
pub fn decode_datagram(bytes: &[u8]) -> Result<RdtRecords<'_>, RdtError> {
    if bytes.is_empty() || !bytes.len().is_multiple_of(RDT_RECORD_LEN) {
        return Err(RdtError::DatagramLength { len: bytes.len() });
    }
    Ok(RdtRecords {
        chunks: bytes.chunks_exact(RDT_RECORD_LEN),
    })
}

/// The records of a datagram, in order, from [`decode_datagram`].
#[derive(Debug, Clone)]
pub struct RdtRecords<'a> {
    chunks: std::slice::ChunksExact<'a, u8>,
}

impl RdtRecords<'_> {
    fn decode(chunk: &[u8]) -> Option<RdtRecord> {
        // Every chunk is RDT_RECORD_LEN bytes (`chunks_exact`): this is never None.
        chunk.first_chunk::<RDT_RECORD_LEN>().map(RdtRecord::decode)
    }
}

impl Iterator for RdtRecords<'_> {
    type Item = RdtRecord;

    fn next(&mut self) -> Option<RdtRecord> {
        self.chunks.next().and_then(Self::decode)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.chunks.size_hint()
    }
}

impl DoubleEndedIterator for RdtRecords<'_> {
    fn next_back(&mut self) -> Option<RdtRecord> {
        self.chunks.next_back().and_then(Self::decode)
    }
}

impl ExactSizeIterator for RdtRecords<'_> {}

impl std::iter::FusedIterator for RdtRecords<'_> {}

/// The datagram carrying `records` back to back (as the simulated sensor sends it).
pub fn encode_datagram(records: &[RdtRecord]) -> Vec<u8> {
    records.iter().flat_map(|record| record.encode()).collect()
}
