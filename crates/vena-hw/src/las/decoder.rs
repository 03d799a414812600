//! Cutting frames out of a serial byte stream.

use std::fmt;

use super::frame::OVERHEAD;
use super::{LAS_MAX_FRAME_LEN, LasFrame, LasFrameError, LasFrameKind, checksum};

/// Something in the stream that is not a frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LasStreamError {
    /// Bytes skipped while looking for a header (line noise, a frame cut short, the other
    /// direction's frames on a shared line).
    #[error("skipped {skipped} bytes of LAS serial noise")]
    Garbage {
        /// Bytes skipped since the last frame or report.
        skipped: usize,
    },
    /// A complete candidate frame whose checksum failed; the decoder looks for the next header
    /// from the byte after this one's header, so a real frame inside it is still found.
    #[error(
        "LAS frame (id {id}, command {command:#04x}) failed its checksum: {found:#04x}, sum {expected:#04x}"
    )]
    Checksum {
        /// ID byte of the candidate.
        id: u8,
        /// Command byte of the candidate.
        command: u8,
        /// Sum of its bytes.
        expected: u8,
        /// Its checksum byte.
        found: u8,
    },
}

/// A streaming decoder of one direction's frames: push chunks of any size, get frames out.
///
/// It keeps at most one candidate frame ([`LAS_MAX_FRAME_LEN`] bytes, in a fixed array),
/// whatever it is fed, and allocates nothing: [`LasFrameDecoder::feed`] hands each frame or error
/// to a closure ([`LasFrameDecoder::push`] collects them into a `Vec`, for tests and tools).
/// After garbage or a bad checksum it resynchronises on the next header; the skipped bytes are
/// reported as [`LasStreamError::Garbage`] (before the next frame or error, or at the end of the
/// chunk), bad checksums as [`LasStreamError::Checksum`].
#[derive(Clone)]
pub struct LasFrameDecoder {
    /// Frames expected: requests (the simulated actuator) or replies (the driver).
    kind: LasFrameKind,
    /// The bytes of the current candidate, `pending[..len]`: empty, or starting with the first
    /// header byte.
    pending: [u8; LAS_MAX_FRAME_LEN],
    /// Bytes held in `pending`.
    len: usize,
    /// Bytes skipped and not yet reported.
    skipped: usize,
}

impl fmt::Debug for LasFrameDecoder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LasFrameDecoder")
            .field("kind", &self.kind)
            .field("pending", &self.held())
            .field("skipped", &self.skipped)
            .finish()
    }
}

impl LasFrameDecoder {
    /// A decoder of `kind` frames.
    pub fn new(kind: LasFrameKind) -> LasFrameDecoder {
        LasFrameDecoder {
            kind,
            pending: [0; LAS_MAX_FRAME_LEN],
            len: 0,
            skipped: 0,
        }
    }

    /// A decoder of the actuator's replies (`AA 55`), for the driver.
    pub fn replies() -> LasFrameDecoder {
        LasFrameDecoder::new(LasFrameKind::Reply)
    }

    /// A decoder of the host's requests (`55 AA`), for the simulated actuator.
    pub fn requests() -> LasFrameDecoder {
        LasFrameDecoder::new(LasFrameKind::Request)
    }

    /// Feeds a chunk; hands the frames completed and the errors met to `each`, in stream order.
    /// Allocates nothing.
    pub fn feed(&mut self, chunk: &[u8], mut each: impl FnMut(Result<LasFrame, LasStreamError>)) {
        for &byte in chunk {
            // `scan` leaves at most `LAS_MAX_FRAME_LEN - 1` bytes: there is room for one more.
            self.pending[self.len] = byte;
            self.len += 1;
            self.scan(&mut each);
        }
        self.report_garbage(&mut each);
    }

    /// Feeds a chunk; returns the frames completed and the errors met, in stream order (a
    /// collecting [`LasFrameDecoder::feed`]).
    pub fn push(&mut self, chunk: &[u8]) -> Vec<Result<LasFrame, LasStreamError>> {
        let mut events = Vec::new();
        self.feed(chunk, |event| events.push(event));
        events
    }

    /// Bytes held for an incomplete candidate frame (at most [`LAS_MAX_FRAME_LEN`] - 1).
    pub fn buffered(&self) -> usize {
        self.len
    }

    /// Drops any incomplete candidate (e.g. after a serial timeout), reporting it as garbage.
    pub fn reset(&mut self) -> Option<LasStreamError> {
        let skipped = self.skipped + self.len;
        self.len = 0;
        self.skipped = 0;
        (skipped > 0).then_some(LasStreamError::Garbage { skipped })
    }

    fn held(&self) -> &[u8] {
        &self.pending[..self.len]
    }

    /// Forgets the first `n` held bytes.
    fn drop_front(&mut self, n: usize) {
        self.pending.copy_within(n..self.len, 0);
        self.len -= n;
    }

    /// Consumes whatever `pending` now holds that can be decided.
    fn scan(&mut self, each: &mut impl FnMut(Result<LasFrame, LasStreamError>)) {
        let [first, second] = self.kind.header();
        loop {
            // Drop everything before a possible header start.
            let start = self
                .held()
                .iter()
                .position(|&b| b == first)
                .unwrap_or(self.len);
            if start > 0 {
                self.skipped += start;
                self.drop_front(start);
            }
            let Some(&next) = self.held().get(1) else {
                return;
            };
            if next != second {
                self.skip_one();
                continue;
            }
            let Some(&declared) = self.held().get(2) else {
                return;
            };
            if declared == 0 {
                // No frame has no command: this header was noise.
                self.skip_one();
                continue;
            }
            let total = usize::from(declared) + OVERHEAD;
            if self.len < total {
                return;
            }
            self.report_garbage(each);
            match LasFrame::decode_body(self.kind, &self.pending[2..total]) {
                Ok(frame) => {
                    each(Ok(frame));
                    self.drop_front(total);
                }
                Err(error) => {
                    let (expected, found) = match error {
                        LasFrameError::Checksum { expected, found } => (expected, found),
                        // Length was checked above, so only the checksum can fail; recompute
                        // rather than trust that.
                        _ => (
                            checksum(&self.pending[2..total - 1]),
                            self.pending[total - 1],
                        ),
                    };
                    each(Err(LasStreamError::Checksum {
                        id: self.pending[3],
                        command: self.pending[4],
                        expected,
                        found,
                    }));
                    // Resynchronise from the byte after this candidate's first header byte.
                    self.drop_front(1);
                }
            }
        }
    }

    fn skip_one(&mut self) {
        self.skipped += 1;
        self.drop_front(1);
    }

    fn report_garbage(&mut self, each: &mut impl FnMut(Result<LasFrame, LasStreamError>)) {
        if self.skipped > 0 {
            each(Err(LasStreamError::Garbage {
                skipped: self.skipped,
            }));
            self.skipped = 0;
        }
    }
}
