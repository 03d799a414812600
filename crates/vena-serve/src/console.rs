//! The console's trials: at most one runs at a time, on its own OS thread, through the one
//! runner ([`vena_rig::run_trial_observed`] over [`vena_control::run_trial`]), recorded into the
//! store by [`vena_runtime::Recorder`] (every sample) and watched through a lossy observer that
//! feeds the [`Hub`] (decimated). Stop raises the trial's [`StopSignal`]: the supervisor's
//! operator stop at the next cycle.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

use vena_control::{MonotonicClock, Observers, StopSignal};
use vena_hw::driver::DeviceRig;
use vena_rig::run_trial_observed;
use vena_runtime::hw::{Hw, outcome};
use vena_runtime::{
    HwRun, Recorder, RecorderError, SimRun, WireCounts, Wiring, WiringError, link_metrics, summary,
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
    table2: Mutex<Vec<(String, Arc<serde_json::Value>)>>,
}

/// A trial planned, its devices not yet opened.
enum Prepared<'w> {
    Sim(SimRun),
    Devices(HwRun, &'w Wiring),
}

/// A trial ready to run: on the simulated rig, or on the devices (opened).
enum Trial {
    Sim(Box<SimRun>),
    Devices(Box<DeviceTrial>),
}

/// A trial on the devices, opened.
struct DeviceTrial {
    run: HwRun,
    hw: Hw,
    /// The axis's no-reply limit, in s (its record keeps it with the wire's counters).
    no_reply_after_s: f64,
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
        let open_store = || Store::open(&self.db).map_err(RecorderError::Store);
        let (trial, meta, store) = match prepared {
            Prepared::Sim(run) => {
                let meta = run.meta(Some("vena serve".into()));
                (Trial::Sim(Box::new(run)), meta, open_store()?)
            }
            // On the devices as `vena run` opens them: the actuator first (a device another
            // run holds stops here), the store, then the sensor; nothing is recorded before.
            Prepared::Devices(run, w) => {
                let feed = w.open_feed()?;
                let store = open_store()?;
                let sensor = w.connect_sensor()?;
                let hw = Hw {
                    rig: DeviceRig { sensor, feed },
                    truth_from: w.http,
                };
                let meta = run.meta(&w.sensor_url, &w.feed_url);
                let no_reply_after_s = w.feed_config.no_reply_after;
                let trial = DeviceTrial {
                    run,
                    hw,
                    no_reply_after_s,
                };
                (Trial::Devices(Box::new(trial)), meta, store)
            }
        };
        let stop = StopSignal::new();
        let mut observers = Observers::new();
        let display = observers.subscribe(OBSERVER_CAPACITY);
        let recorder = Recorder::start(store, meta, &mut observers, stop.clone())?;
        let id = recorder.id();
        let hub = Arc::new(Hub::default());
        let forwarder = {
            let hub = Arc::clone(&hub);
            std::thread::Builder::new()
                .name("vena-serve-live".into())
                .spawn(move || forward(&display, &hub))
                .map_err(StartError::Thread)?
        };
        let thread = {
            let (hub, stop) = (Arc::clone(&hub), stop.clone());
            std::thread::Builder::new()
                .name("vena-serve-trial".into())
                .spawn(move || {
                    let started = std::time::Instant::now();
                    let (metrics, recorded) = run_recorded(trial, observers, recorder, &stop);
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
    ) -> Result<Arc<serde_json::Value>, String> {
        let mut cache = self.table2.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, v)) = cache.iter().find(|(n, _)| n == name) {
            return Ok(Arc::clone(v));
        }
        let profile = vena_sim::Profile::load(name).map_err(|e| e.to_string())?;
        let rows = vena_sim::table2::run_table(&profile, columns).map_err(|e| e.to_string())?;
        let value = Arc::new(serde_json::json!({
            "profile": name,
            "rows": rows
                .iter()
                .map(|(p, v)| serde_json::json!({ "paper": p, "vena": v }))
                .collect::<Vec<_>>(),
        }));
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
fn run_recorded(
    trial: Trial,
    mut observers: Observers,
    recorder: Recorder,
    stop: &StopSignal,
) -> (TrialMetrics, Result<(), String>) {
    let result = match trial {
        Trial::Sim(run) => run_trial_observed(&run.trial, &run.config, &mut observers, stop)
            .map(|r| (r.outcome, summary::of_sim(&r))),
        Trial::Devices(b) => {
            let DeviceTrial {
                run,
                mut hw,
                no_reply_after_s,
            } = *b;
            let mut clock = MonotonicClock::new();
            vena_control::run_trial(&mut hw, &mut clock, &run.config, &mut observers, stop).map(
                |r| {
                    let truth = hw.truth_after_trial();
                    let o = outcome(&r.log, r.phase, truth.as_ref());
                    let wire = WireCounts::of_rig(&hw.rig, no_reply_after_s);
                    let link = link_metrics(&r, wire, run.config.controller.safety.watchdog);
                    (o, summary::of_devices(&r, o, truth.as_ref(), link))
                },
            )
        }
    };
    // The observers' channels close: the recorder and the forwarder see the end even when
    // the trial could not start.
    drop(observers);
    let (metrics, outcome) = match result {
        Ok((o, metrics)) => (metrics, Some(o)),
        Err(e) => (TrialMetrics::failed(e.to_string()), None),
    };
    let finished = recorder
        .finish(outcome, metrics.clone())
        .map_err(|e| e.to_string());
    (metrics, finished)
}
