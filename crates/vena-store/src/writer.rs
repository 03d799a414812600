//! Recording one trial while it runs: samples and events are buffered and written together in
//! batches no older than [`MAX_BATCH_AGE`], so a process killed in the middle leaves its trial
//! with every sample and every event up to the last batch.

use std::borrow::Cow;
use std::time::{Duration, Instant};

use rusqlite::params;
use serde::{Deserialize, Serialize};

use crate::lease::Lease;
use crate::numbers::{echo, record_json};
use crate::store::{Store, StoreError};
use vena_record::{Event, EventKind, TrialMetrics, TrialOutcome, Verdict};

/// Oldest a buffered sample may get before its batch is written.
pub const MAX_BATCH_AGE: Duration = Duration::from_millis(100);

/// Largest batch.
const MAX_BATCH: usize = 4096;

/// One recorded sample. The fields after `phase` are what a live trial's recorder also has
/// (the wrench's other axes, the feed axis); a cohort's logged attempt has the axis position,
/// an imported trace none of them: `None` is left out of the JSON.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordedSample {
    /// Time, in s.
    pub t_s: f64,
    /// Vertical depth of the tip, in mm, if known.
    pub depth_mm: Option<f64>,
    /// Axial force, in N.
    pub fz_n: f64,
    /// Controller phase, if any: the controller's own `&'static` name, borrowed (recording a
    /// sample allocates nothing); owned text for samples read back or imported.
    pub phase: Option<Cow<'static, str>>,
    /// Force across the needle, x, in N (sensor frame).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fx_n: Option<f64>,
    /// Force across the needle, y, in N (sensor frame).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fy_n: Option<f64>,
    /// Torque about x, in N mm (sensor frame).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tx_nmm: Option<f64>,
    /// Torque about y, in N mm (sensor frame).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ty_nmm: Option<f64>,
    /// Torque about the needle's axis, in N mm (sensor frame).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tz_nmm: Option<f64>,
    /// The feed axis's position, in mm (from its home).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_mm: Option<f64>,
    /// The feed velocity commanded through the supervisor, in mm/s (0 for a stop; negative:
    /// withdraw).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_mm_s: Option<f64>,
}

/// One reading of the trial's confirmation channel (the tip's impedance, a flashback level),
/// as the record keeps it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedReading {
    /// When it was measured, in s.
    pub t_s: f64,
    /// The tip's impedance, in ohm (absent for a flashback level or an over-range reading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impedance_ohm: Option<f64>,
    /// What it says: blood, tissue or unknown.
    pub verdict: Verdict,
}

/// Writes one trial.
#[derive(Debug)]
pub struct TrialWriter<'a> {
    store: &'a Store,
    id: i64,
    next_seq: i64,
    pending: Vec<RecordedSample>,
    /// Buffered events: (t_s, kind, detail as JSON text).
    pending_events: Vec<(f64, EventKind, String)>,
    /// Depths of samples already written, to set with the next batch: (seq, depth_mm).
    pending_depths: Vec<(i64, f64)>,
    /// Buffered readings of the confirmation channel.
    pending_readings: Vec<RecordedReading>,
    oldest: Option<Instant>,
    finished: bool,
    /// The trial's lock, held until it is finished (readers test it: `crate::lease`).
    lease: Option<Lease>,
}

impl<'a> TrialWriter<'a> {
    pub(crate) fn new(store: &'a Store, id: i64, lease: Option<Lease>) -> Self {
        Self {
            store,
            id,
            next_seq: 0,
            pending: Vec::with_capacity(256),
            pending_events: Vec::with_capacity(8),
            pending_depths: Vec::new(),
            pending_readings: Vec::new(),
            oldest: None,
            finished: false,
            lease,
        }
    }

    /// The trial's id.
    pub fn id(&self) -> i64 {
        self.id
    }

    /// Adds a sample; writes the batch when it has become 100 ms old (or large).
    pub fn push(&mut self, sample: RecordedSample) -> Result<(), StoreError> {
        self.oldest.get_or_insert_with(Instant::now);
        self.pending.push(sample);
        if self.pending.len() >= MAX_BATCH
            || self.oldest.is_some_and(|t| t.elapsed() >= MAX_BATCH_AGE)
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the batch if it is due (call it each cycle when no sample comes).
    pub fn tick(&mut self) -> Result<(), StoreError> {
        if self.oldest.is_some_and(|t| t.elapsed() >= MAX_BATCH_AGE) {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes every buffered sample and event now, in one transaction.
    pub fn flush(&mut self) -> Result<(), StoreError> {
        if self.pending.is_empty()
            && self.pending_events.is_empty()
            && self.pending_depths.is_empty()
            && self.pending_readings.is_empty()
        {
            self.oldest = None;
            return Ok(());
        }
        let conn = self.store.conn();
        let e = |err| self.store.error(err);
        conn.execute_batch("BEGIN IMMEDIATE").map_err(e)?;
        let result = (|| {
            let mut stmt = conn.prepare_cached(
                "INSERT INTO samples (trial_id, seq, t_s, depth_mm, fz_n, phase, fx_n, fy_n, tx_nmm, ty_nmm, tz_nmm, axis_mm, command_mm_s)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
            )?;
            // Numbers as a record keeps them (`crate::numbers`): the store holds what is printed.
            let e = |x: Option<f64>| x.map(echo);
            for (i, s) in self.pending.iter().enumerate() {
                stmt.execute(params![
                    self.id,
                    self.next_seq + i as i64,
                    echo(s.t_s),
                    e(s.depth_mm),
                    echo(s.fz_n),
                    s.phase.as_deref(),
                    e(s.fx_n),
                    e(s.fy_n),
                    e(s.tx_nmm),
                    e(s.ty_nmm),
                    e(s.tz_nmm),
                    e(s.axis_mm),
                    e(s.command_mm_s)
                ])?;
            }
            let mut stmt = conn.prepare_cached(
                "INSERT INTO events (trial_id, t_s, kind, detail_json) VALUES (?1, ?2, ?3, ?4)",
            )?;
            for (t_s, kind, detail) in &self.pending_events {
                stmt.execute(params![self.id, echo(*t_s), kind.as_str(), detail])?;
            }
            let mut stmt = conn.prepare_cached(
                "UPDATE samples SET depth_mm = ?3 WHERE trial_id = ?1 AND seq = ?2",
            )?;
            for (seq, depth) in &self.pending_depths {
                stmt.execute(params![self.id, seq, echo(*depth)])?;
            }
            let mut stmt = conn.prepare_cached(
                "INSERT INTO readings (trial_id, t_s, impedance_ohm, verdict) VALUES (?1, ?2, ?3, ?4)",
            )?;
            for r in &self.pending_readings {
                stmt.execute(params![
                    self.id,
                    echo(r.t_s),
                    r.impedance_ohm.map(echo),
                    r.verdict.as_str()
                ])?;
            }
            conn.execute_batch("COMMIT")
        })();
        if let Err(err) = result {
            let _ = conn.execute_batch("ROLLBACK");
            return Err(self.store.error(err));
        }
        self.next_seq += self.pending.len() as i64;
        self.pending.clear();
        self.pending_events.clear();
        self.pending_depths.clear();
        self.pending_readings.clear();
        self.oldest = None;
        Ok(())
    }

    /// The sequence number (0, 1, ...) the next pushed sample gets.
    pub fn next_seq(&self) -> i64 {
        self.next_seq + self.pending.len() as i64
    }

    /// Sets the depth, in mm, of samples pushed without one (the depth before the skin's
    /// contact is known only once the contact is): `(seq, depth_mm)` as numbered by
    /// [`TrialWriter::next_seq`]. Buffered samples take it at once; written ones with the next
    /// batch.
    pub fn set_depths(&mut self, depths: impl IntoIterator<Item = (i64, f64)>) {
        for (seq, depth) in depths {
            match usize::try_from(seq - self.next_seq)
                .ok()
                .and_then(|i| self.pending.get_mut(i))
            {
                Some(s) => s.depth_mm = Some(depth),
                None if (0..self.next_seq).contains(&seq) => {
                    self.oldest.get_or_insert_with(Instant::now);
                    self.pending_depths.push((seq, depth));
                }
                None => {}
            }
        }
    }

    /// Records an event (contact, detection, stop, rest, abort; a phase is not recorded: the
    /// samples carry theirs): it goes into the current batch, with the samples, and is written
    /// when the batch is due.
    pub fn event(&mut self, event: &Event) -> Result<(), StoreError> {
        let Some(kind) = event.kind() else {
            return Ok(());
        };
        self.oldest.get_or_insert_with(Instant::now);
        self.pending_events
            .push((event.t_s(), kind, record_json(event)));
        if self.oldest.is_some_and(|t| t.elapsed() >= MAX_BATCH_AGE) {
            self.flush()?;
        }
        Ok(())
    }

    /// Records a reading of the confirmation channel: it goes into the current batch and is
    /// written when the batch is due.
    pub fn reading(&mut self, reading: RecordedReading) -> Result<(), StoreError> {
        self.oldest.get_or_insert_with(Instant::now);
        self.pending_readings.push(reading);
        if self.oldest.is_some_and(|t| t.elapsed() >= MAX_BATCH_AGE) {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the trial: writes what is buffered, its outcome and metrics, and marks it complete.
    pub fn finish(
        mut self,
        outcome: Option<TrialOutcome>,
        metrics: Option<&TrialMetrics>,
    ) -> Result<(), StoreError> {
        self.flush()?;
        let now = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
        self.store
            .conn()
            .execute(
                "UPDATE trials SET status = 'complete', finished_at = ?2, outcome = ?3, metrics_json = ?4 WHERE id = ?1",
                params![
                    self.id,
                    now,
                    outcome.map(TrialOutcome::as_str),
                    metrics.map(record_json)
                ],
            )
            .map_err(|e| self.store.error(e))?;
        self.finished = true;
        // Complete in the record first, then the lock goes: a reader never sees it free on a
        // trial still marked running.
        if let Some(lease) = self.lease.take() {
            lease.release();
        }
        Ok(())
    }
}

impl Drop for TrialWriter<'_> {
    fn drop(&mut self) {
        // Left without `finish` (an error path): keep what was buffered; the trial then reads
        // as interrupted once this process is gone.
        if !self.finished {
            let _ = self.flush();
        }
    }
}
