//! Answers written as they are read from the store (the exports, a trial's samples): a
//! blocking thread reads the trial and writes it in chunks of [`CHUNK_BYTES`] into a channel
//! of [`CHUNKS_AHEAD`]; the body sends them. However long the trial, an answer holds about
//! `CHUNK_BYTES * (CHUNKS_AHEAD + 2)` in memory; a client that goes away ends the read.
//!
//! Past the first byte the status is sent: a store error in the middle ends the body early
//! (the client sees a truncated answer, never a complete-looking one).

use std::io::Write;
use std::path::PathBuf;

use axum::body::{Body, Bytes};
use futures_util::stream;
use tokio::sync::mpsc;
use vena_store::{ExportError, Store};

/// The size of one chunk of a streamed answer, in bytes.
pub const CHUNK_BYTES: usize = 64 * 1024;

/// The chunks a streamed answer may have ready before the client takes them.
pub const CHUNKS_AHEAD: usize = 4;

/// The writer the reading thread writes into: full chunks go to the body.
struct Chunks {
    tx: mpsc::Sender<Result<Bytes, std::io::Error>>,
    buf: Vec<u8>,
}

impl Chunks {
    fn send(&mut self) -> std::io::Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        let chunk = Bytes::from(std::mem::replace(
            &mut self.buf,
            Vec::with_capacity(CHUNK_BYTES),
        ));
        self.tx
            .blocking_send(Ok(chunk))
            .map_err(|_| std::io::Error::new(std::io::ErrorKind::BrokenPipe, "the client left"))
    }
}

impl Write for Chunks {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(data);
        if self.buf.len() >= CHUNK_BYTES {
            self.send()?;
        }
        Ok(data.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.send()
    }
}

/// The body `write` writes, on a blocking thread, from the store at `db` (opened read-only).
pub fn streamed(
    db: PathBuf,
    write: impl FnOnce(&Store, &mut dyn Write) -> Result<(), ExportError> + Send + 'static,
) -> Body {
    let (tx, rx) = mpsc::channel(CHUNKS_AHEAD);
    tokio::task::spawn_blocking(move || {
        let mut out = Chunks {
            tx,
            buf: Vec::with_capacity(CHUNK_BYTES),
        };
        let result = Store::open_read_only(&db)
            .map_err(ExportError::from)
            .and_then(|store| write(&store, &mut out))
            .and_then(|()| out.flush().map_err(ExportError::from));
        if let Err(e) = result {
            // The body ends with an error: the connection is closed, the answer incomplete.
            let _ = out
                .tx
                .blocking_send(Err(std::io::Error::other(e.to_string())));
        }
    });
    Body::from_stream(stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|chunk| (chunk, rx))
    }))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_large_answer_comes_in_bounded_chunks_and_whole() {
        use futures_util::StreamExt as _;
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("t.db");
        drop(Store::open(&db).unwrap());
        let body = streamed(db.clone(), |_, out| {
            for i in 0..200_000u32 {
                writeln!(out, "{i}")?;
            }
            Ok(())
        });
        let mut frames = body.into_data_stream();
        let (mut all, mut n) = (Vec::new(), 0);
        while let Some(chunk) = frames.next().await {
            let chunk = chunk.unwrap();
            // One write past a full chunk at most.
            assert!(chunk.len() < CHUNK_BYTES + 16, "{}", chunk.len());
            all.extend_from_slice(&chunk);
            n += 1;
        }
        let expected: String = (0..200_000u32).map(|i| format!("{i}\n")).collect();
        assert_eq!(all, expected.as_bytes());
        assert!(n > 10, "{n} chunks");
        // A store that cannot be opened ends the body with an error, not an empty answer.
        let missing = streamed(dir.path().join("none.db"), |_, _| Ok(()));
        assert!(axum::body::to_bytes(missing, usize::MAX).await.is_err());
    }
}
