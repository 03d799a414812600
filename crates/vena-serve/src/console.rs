//! The console's trials: at most one runs at a time, on its own OS thread, through the one
//! trial session ([`vena_runtime::Session`]: the devices opened there, recorded into the store
//! by its recorder, every sample) and watched through a lossy observer that feeds the [`Hub`]
//! (decimated). Stop raises the trial's [`StopSignal`]: the supervisor's
//! operator stop at the next cycle.

use crate::replies::{Table2Reply, Table2Row};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

use vena_control::StopSignal;
use vena_runtime::{
    HwRun, OpenError, OpenSession, RecorderError, Recording, Session, SessionError, SimRun, Source,
    Wiring, WiringError,
};
use vena_store::{Store, StoreError, TrialMetrics};

use crate::live::{Hub, LiveEnd, LiveEvent, OBSERVER_CAPACITY, forward};
use crate::options::{OptionsError, Profiles, RunOptions};

/// Why a trial could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// Another trial is running (409).
    #[error("trial {0} is running: stop it or wait for its end")]
    Busy(i64),
    /// The run options were refused (400).
    #[error(transparent)]
    Options(#[from] OptionsError),
    /// The store could not be opened or the trial not begun (500).
    #[error(transparent)]
    Recorder(#[from] RecorderError),
    /// The devices could not be opened (503; 400 for the URL's fault).
    #[error(transparent)]
    Devices(#[from] WiringError),
    /// A thread could not be started (500).
    #[error("could not start the trial's thread: {0}")]
    Thread(std::io::Error),
}

/// One trial the console started.
#[derive(Debug)]
pub struct LiveTrial {
    /// Its id in the store.
    pub id: i64,
    /// Its operator stop.
    pub stop: StopSignal,
    /// Its live events.
    pub hub: Arc<Hub>,
    thread: Mutex<Option<JoinHandle<()>>>,
}

impl LiveTrial {
    /// Whether it is still running (not yet recorded to its end).
    pub fn running(&self) -> bool {
        self.thread
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .as_ref()
            .is_some_and(|t| !t.is_finished())
    }

    /// Waits until the trial is over and recorded.
    pub fn wait(&self) {
        let handle = self
            .thread
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        if let Some(h) = handle {
            let _ = h.join();
        }
    }
}

/// The console: its store, its profiles, and the last trial it started.
#[derive(Debug)]
pub struct Console {
    db: PathBuf,
    profiles: Profiles,
    rig: vena_control::RigConfig,
    devices: Option<Wiring>,
    last: Mutex<Option<Arc<LiveTrial>>>,
    table2: Mutex<Vec<(String, Arc<Table2Reply>)>>,
}

/// A trial planned, its devices not yet opened.
#[allow(clippy::large_enum_variant, reason = "one per trial, moved once")]
enum Prepared<'w> {
    Sim(SimRun),
    Devices(HwRun, &'w Wiring),
}

impl Console {
    /// A console recording into the store at `db` (opened, and created if absent, here: an
    /// error is the caller's `--db`), running its trials on `rig` (its devices of `devices`, or
    /// the simulated rig without them).
    pub fn new(
        db: PathBuf,
        profiles: Profiles,
        rig: vena_control::RigConfig,
        devices: Option<Wiring>,
    ) -> Result<Console, StoreError> {
        Store::open(&db)?;
        Ok(Console {
            db,
            profiles,
            rig,
            devices,
            last: Mutex::new(None),
            table2: Mutex::new(Vec::new()),
        })
    }

    /// The store's path.
    pub fn db(&self) -> &std::path::Path {
        &self.db
    }

    /// The devices trials run on (none: the simulated rig).
    pub fn devices(&self) -> Option<&Wiring> {
        self.devices.as_ref()
    }

    /// The profiles offered.
    pub fn profiles(&self) -> &Profiles {
        &self.profiles
    }

    /// The last trial started, running or not.
    pub fn last(&self) -> Option<Arc<LiveTrial>> {
        self.last
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The trial `id`, if it is the last one started.
    pub fn live(&self, id: i64) -> Option<Arc<LiveTrial>> {
        self.last().filter(|t| t.id == id)
    }

    /// Starts a trial (blocking: opens the store, and the devices), unless one is running.
    pub fn start(&self, options: &RunOptions) -> Result<Arc<LiveTrial>, StartError> {
        let prepared = match &self.devices {
            Some(w) => Prepared::Devices(
                crate::options::prepare_devices(options, &self.profiles, &self.rig, w)?,
                w,
            ),
            None => Prepared::Sim(crate::options::prepare(options, &self.profiles, &self.rig)?),
        };
        let mut last = self.last.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(t) = last.as_ref().filter(|t| t.running()) {
            return Err(StartError::Busy(t.id));
        }
        // On the devices as `vena run` opens them (in the session: the actuator first, a
        // device another run holds stops here; then the sensor; nothing is recorded before).
        let (source, label) = match prepared {
            Prepared::Sim(run) => (Source::Sim(Box::new(run)), Some("vena serve".to_owned())),
            Prepared::Devices(run, w) => (
                Source::Wire {
                    run,
                    wiring: w.clone(),
                    rt_priority: None,
                },
                None,
            ),
        };
        let store = Store::open(&self.db).map_err(RecorderError::Store)?;
        let stop = StopSignal::new();
        let mut session = Session::new(source, Recording::Store { store, label }, stop.clone());
        let display = session.observers().subscribe(OBSERVER_CAPACITY);
        let session = session.open().map_err(|e| match e {
            OpenError::Wiring(w) => StartError::Devices(w),
            OpenError::Recorder(r) => StartError::Recorder(r),
        })?;
        let id = session
            .trial_id()
            .ok_or(StartError::Recorder(RecorderError::Gone))?;
        let hub = Arc::new(Hub::default());
        let forwarder = {
            let hub = Arc::clone(&hub);
            std::thread::Builder::new()
                .name("vena-serve-live".into())
                .spawn(move || forward(&display, &hub))
                .map_err(StartError::Thread)?
        };
        let thread = {
            let hub = Arc::clone(&hub);
            std::thread::Builder::new()
                .name("vena-serve-trial".into())
                .spawn(move || {
                    let started = std::time::Instant::now();
                    let (metrics, recorded) = run_recorded(session);
                    let wall_s = started.elapsed().as_secs_f64();
                    let end_t = forwarder.join().ok().flatten();
                    hub.send(LiveEvent::end(&LiveEnd {
                        id,
                        metrics,
                        recorded: recorded.is_ok(),
                        record_error: recorded.err(),
                        // Paced by the wall clock, a trial that took longer than its own
                        // time had cycles run late (the host, or something in the loop).
                        wall_s: Some(wall_s),
                        trial_s: end_t,
                    }));
                })
                .map_err(StartError::Thread)?
        };
        let trial = Arc::new(LiveTrial {
            id,
            stop,
            hub,
            thread: Mutex::new(Some(thread)),
        });
        *last = Some(Arc::clone(&trial));
        Ok(trial)
    }

    /// Table 2 of the profile `name` (a built-in one) against `columns`: `{"profile",
    /// "rows": [{"paper", "vena"}]}`, computed once (blocking: a dozen insertions).
    pub fn table2(
        &self,
        name: &str,
        columns: vena_sim::table2::Columns,
    ) -> Result<Arc<Table2Reply>, String> {
        let mut cache = self.table2.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, v)) = cache.iter().find(|(n, _)| n == name) {
            return Ok(Arc::clone(v));
        }
        let profile = vena_sim::Profile::load(name).map_err(|e| e.to_string())?;
        let rows = vena_sim::table2::run_table(&profile, columns).map_err(|e| e.to_string())?;
        let value = Arc::new(Table2Reply {
            profile: name.to_owned(),
            rows: rows
                .into_iter()
                .map(|(paper, vena)| Table2Row { paper, vena })
                .collect(),
        });
        cache.push((name.to_owned(), Arc::clone(&value)));
        Ok(value)
    }

    /// Raises the operator stop of the running trial, if any, and waits until it is recorded.
    pub fn stop_and_wait(&self) {
        if let Some(t) = self.last() {
            if t.running() {
                t.stop.request();
            }
            t.wait();
        }
    }
}

/// Runs the trial, records its end, and says how it went: the summary (the record's), and
/// whether it was recorded (the error if not).
fn run_recorded(session: OpenSession<'static>) -> (TrialMetrics, Result<(), String>) {
    match session.run() {
        Ok(report) => (
            report.metrics,
            report.record_error.map_or(Ok(()), |e| Err(e.to_string())),
        ),
        Err(SessionError::Run {
            error,
            record_error,
            ..
        }) => (
            TrialMetrics::failed(error.to_string()),
            record_error.map_or(Ok(()), |e| Err(e.to_string())),
        ),
        Err(e) => (TrialMetrics::failed(e.to_string()), Err(e.to_string())),
    }
}
