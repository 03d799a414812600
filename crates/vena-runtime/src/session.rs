//! One trial as every front-end runs it (`vena run` on both rigs, `vena serve`, `vena ros2`,
//! `vena cohort`, Python): a device [`Source`], a [`Recording`] policy and the front-end's
//! observers in, one [`TrialReport`] out. The devices are opened here, the recorder started
//! here, the runner called here, and the outcome, the summary (the record's
//! [`TrialMetrics`]) and the record's end made here; a front-end parses, calls and prints.
//!
//! A session runs in two steps so that a front-end can say the trial's id before it runs
//! (the console): [`Session::open`] opens the devices and starts the recorder,
//! [`OpenSession::run`] runs the trial and finishes its record.

#[cfg(feature = "devices")]
use vena_control::MonotonicClock;
use vena_control::{
    Clock, ControllerLog, Devices, Observers, Outcome, Positioner, PositioningConfig, RunError,
    RunResult, Staged, StopSignal, TrialEvent,
};
use vena_rig::{TrialResult, run_trial_observed};
use vena_store::{Event, Store, TrialMetrics};

#[cfg(feature = "devices")]
use crate::hw::{Hw, Wiring, WiringError};
use crate::hw::{HwRun, Truth, outcome};
use crate::link::{WireCounts, link_metrics};
use crate::recorder::{RecordQueue, Recorder, RecorderError};
use crate::sim::SimRun;
use crate::summary;

/// Devices the runner drives that can say what their link counted and, after the trial, the
/// ground truth at rest (a simulated rig behind the wire can). The wire devices ([`Hw`])
/// implement it here; the ROS 2 node's devices in the front-end that links DDS, so that this
/// crate (and the Python wheel) links no DDS.
pub trait TrialDevices: Devices {
    /// What the link counted in the trial.
    fn wire_counts(&self) -> WireCounts;

    /// The ground truth at rest, asked once the trial is over (default: none; a real device
    /// does not know it).
    fn truth_after_trial(&self) -> Option<Truth> {
        None
    }
}

#[cfg(feature = "devices")]
impl TrialDevices for Hw {
    fn wire_counts(&self) -> WireCounts {
        WireCounts::of_rig(&self.rig, self.no_reply_after_s)
    }

    fn truth_after_trial(&self) -> Option<Truth> {
        Hw::truth_after_trial(self)
    }
}

/// Positioning stages a trial drives, open: the slot every rig's stages take (the Grbl
/// driver of `Wiring`, a ROS 2 arm's controller in the front-end that links DDS).
pub struct OpenStages<'a> {
    /// The stages.
    pub positioner: Box<dyn Positioner + Send + 'a>,
    /// How they are named in the record (their device or topic).
    pub name: String,
    /// Longest time between two of their statuses from the tare to the end of the withdraw,
    /// in s (a few status periods and the link's latency): the stage watch's limit.
    pub max_status_age_s: f64,
}

impl std::fmt::Debug for OpenStages<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OpenStages")
            .field("name", &self.name)
            .field("max_status_age_s", &self.max_status_age_s)
            .finish_non_exhaustive()
    }
}

/// Devices already open, with the clock their trial runs on.
pub struct OpenDevices<'a> {
    /// The plan and the runner's configuration.
    pub run: HwRun,
    /// The devices.
    pub devices: Box<dyn TrialDevices + Send + 'a>,
    /// The clock (the host's, or a ROS 2 `/clock`).
    pub clock: Box<dyn Clock + Send + 'a>,
    /// How the sensor is named in the record (its URL or topic).
    pub sensor: String,
    /// How the feed is named in the record.
    pub feed: String,
    /// The `SCHED_FIFO` priority the loop's thread asks for (`None`: none asked).
    pub rt_priority: Option<u8>,
    /// The positioning stages, if the trial drives them: positioned to the plan's pose before
    /// the tare, watched to the end of the withdraw, parked after.
    pub stages: Option<OpenStages<'a>>,
}

impl std::fmt::Debug for OpenDevices<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OpenDevices")
            .field("run", &self.run)
            .field("sensor", &self.sensor)
            .field("feed", &self.feed)
            .field("stages", &self.stages)
            .finish_non_exhaustive()
    }
}

/// What a trial runs on.
#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "one per session, moved once, never in the loop"
)]
pub enum Source<'a> {
    /// The in-process simulated rig, the trial prepared.
    Sim(Box<SimRun>),
    /// The wire devices named by URL, opened by [`Session::open`] (the actuator first, then
    /// the sensor), on the host's clock.
    #[cfg(feature = "devices")]
    Wire {
        /// The plan and the runner's configuration.
        run: HwRun,
        /// The devices, checked.
        wiring: Wiring,
        /// The `SCHED_FIFO` priority the loop's thread asks for (`None`: none asked).
        rt_priority: Option<u8>,
    },
    /// Devices the front-end opened (ROS 2 topics).
    Devices(OpenDevices<'a>),
}

/// Whether and where the trial is recorded.
#[derive(Debug, Default)]
pub enum Recording {
    /// Not recorded (`--no-record`).
    #[default]
    None,
    /// Into `store`, on a recorder thread of its own, under `label` (none: the source's:
    /// nothing on the simulated rig, the devices' names on the devices).
    Store {
        /// The store, open.
        store: Store,
        /// The trial's label.
        label: Option<String>,
    },
    /// Onto a writer shared by many trials (a cohort's attempts).
    Queue(RecordQueue),
}

/// Why a session could not open: nothing moved, nothing was recorded.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The devices could not be opened.
    #[cfg(feature = "devices")]
    #[error(transparent)]
    Wiring(#[from] WiringError),
    /// The trial's record could not be started.
    #[error(transparent)]
    Recorder(#[from] RecorderError),
}

/// Why a session failed.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// It could not open.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// The trial could not run (it is recorded as failed, unless `record_error` says why not).
    #[error("{error}")]
    Run {
        /// Why.
        #[source]
        error: RunError,
        /// The record's failure, if recording failed too.
        record_error: Option<RecorderError>,
        /// The trial's id in the store, if it has one.
        trial_id: Option<i64>,
    },
}

/// What ran: the simulated rig's result with its ground truth, or the devices'.
#[derive(Debug)]
pub enum Ran {
    /// On the simulated rig.
    Sim(TrialResult),
    /// On the devices.
    Devices {
        /// The runner's result.
        run: RunResult,
        /// The ground truth at rest, when the devices told it.
        truth: Option<Truth>,
        /// What the loop's thread got of real-time priority.
        realtime: vena_rt::Realtime,
    },
}

/// One trial's report, whatever it ran on: what the record keeps and what a front-end prints.
#[derive(Debug)]
pub struct TrialReport {
    /// How it ended.
    pub outcome: Outcome,
    /// The summary, as the record keeps it (the link's counters in `link` on the devices).
    pub metrics: TrialMetrics,
    /// The trial's events, in the record's shape (phases, contact, detection, stop, rest,
    /// abort), in time order.
    pub events: Vec<Event>,
    /// The runner's final stop to the feed failed (the feed may not have stopped).
    pub final_stop_error: Option<String>,
    /// What ran, with the ground truth of a simulated rig.
    pub ran: Ran,
    /// The trial's id in the store (none unrecorded, or on a queue).
    pub trial_id: Option<i64>,
    /// Why the record is not whole, if it is not (the feed was stopped when it failed).
    pub record_error: Option<RecorderError>,
    /// What the operator should know (real-time priority not granted, a stream's rate that
    /// is not the controller's), one line each, for the front-end to print.
    pub notes: Vec<String>,
}

impl TrialReport {
    /// The controller's log.
    pub fn log(&self) -> &ControllerLog {
        match &self.ran {
            Ran::Sim(r) => &r.log,
            Ran::Devices { run, .. } => &run.log,
        }
    }

    /// The simulated rig's result, if the trial ran on it.
    pub fn sim(&self) -> Option<&TrialResult> {
        match &self.ran {
            Ran::Sim(r) => Some(r),
            Ran::Devices { .. } => None,
        }
    }

    /// The simulated rig's result, if the trial ran on it.
    pub fn into_sim(self) -> Option<TrialResult> {
        match self.ran {
            Ran::Sim(r) => Some(r),
            Ran::Devices { .. } => None,
        }
    }
}

/// A trial to run: its source, its recording and its observers.
#[derive(Debug)]
pub struct Session<'a> {
    source: Source<'a>,
    recording: Recording,
    observers: Observers,
    stop: StopSignal,
}

impl<'a> Session<'a> {
    /// A trial on `source`, recorded as `recording`, stopped by the operator through `stop`.
    pub fn new(source: Source<'a>, recording: Recording, stop: StopSignal) -> Session<'a> {
        Session {
            source,
            recording,
            observers: Observers::new(),
            stop,
        }
    }

    /// The runner's observers, for the front-end's own (the console's live stream, the ROS 2
    /// publishers) before the trial opens.
    pub fn observers(&mut self) -> &mut Observers {
        &mut self.observers
    }

    /// Opens the devices (the actuator first: a device another run holds stops here, before
    /// anything is recorded or streamed; then the sensor) and starts the trial's record.
    ///
    /// # Errors
    /// [`OpenError`]; nothing was recorded.
    pub fn open(self) -> Result<OpenSession<'a>, OpenError> {
        let Session {
            source,
            recording,
            mut observers,
            stop,
        } = self;
        let rig = match source {
            Source::Sim(sim) => Rig::Sim(sim),
            #[cfg(feature = "devices")]
            Source::Wire {
                run,
                wiring,
                rt_priority,
            } => {
                let (hw, stages) = wiring.open_with_stages(&run.rig)?;
                Rig::Devices(OpenDevices {
                    run,
                    devices: Box::new(hw),
                    clock: Box::new(MonotonicClock::new()),
                    sensor: wiring.sensor_url,
                    feed: wiring.feed_url,
                    rt_priority,
                    stages,
                })
            }
            Source::Devices(d) => Rig::Devices(d),
        };
        let meta = |label: Option<String>| match &rig {
            Rig::Sim(sim) => sim.meta(label),
            Rig::Devices(d) => {
                let mut meta = d.run.meta(&d.sensor, &d.feed);
                meta.config.stages = d.stages.as_ref().map(|s| s.name.clone());
                if label.is_some() {
                    meta.label = label;
                }
                meta
            }
        };
        let recorder = match recording {
            Recording::None => None,
            Recording::Store { store, label } => Some(Recorder::start(
                store,
                meta(label),
                &mut observers,
                stop.clone(),
            )?),
            Recording::Queue(queue) => {
                let capacity = match &rig {
                    Rig::Sim(_) => None,
                    Rig::Devices(_) => Some(crate::recorder::CAPACITY),
                };
                Some(Recorder::queue(
                    &queue,
                    meta(None),
                    &mut observers,
                    stop.clone(),
                    capacity,
                )?)
            }
        };
        Ok(OpenSession {
            rig,
            recorder,
            observers,
            stop,
        })
    }

    /// Opens and runs the trial ([`Session::open`], [`OpenSession::run`]).
    ///
    /// # Errors
    /// Those of both.
    #[allow(
        clippy::result_large_err,
        reason = "made once per trial, after the loop"
    )]
    pub fn run(self) -> Result<TrialReport, SessionError> {
        self.open()?.run()
    }
}

/// What a session runs on, opened.
#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "one per session, moved once, never in the loop"
)]
enum Rig<'a> {
    Sim(Box<SimRun>),
    Devices(OpenDevices<'a>),
}

/// A trial whose devices are open and whose record is started.
#[derive(Debug)]
pub struct OpenSession<'a> {
    rig: Rig<'a>,
    recorder: Option<Recorder>,
    observers: Observers,
    stop: StopSignal,
}

impl OpenSession<'_> {
    /// The trial's id in the store, if it is recorded there already.
    pub fn trial_id(&self) -> Option<i64> {
        self.recorder.as_ref().and_then(Recorder::id)
    }

    /// Runs the trial, then finishes its record (a trial that could not run is recorded as
    /// failed, with the error).
    ///
    /// # Errors
    /// [`SessionError::Run`]: the trial could not run.
    #[allow(
        clippy::result_large_err,
        reason = "made once per trial, after the loop"
    )]
    pub fn run(self) -> Result<TrialReport, SessionError> {
        let OpenSession {
            rig,
            recorder,
            mut observers,
            stop,
        } = self;
        let trial_id = recorder.as_ref().and_then(Recorder::id);
        let mut notes = Vec::new();
        let result = match rig {
            Rig::Sim(sim) => run_trial_observed(&sim.trial, &sim.config, &mut observers, &stop)
                .map(|r| (summary::of_sim(&r), r.outcome, None, Ran::Sim(r))),
            Rig::Devices(mut d) => run_devices(&mut d, &mut observers, &stop, &mut notes),
        };
        // The observers' channels close: the recorder and the front-end's observers see the
        // end even when the trial could not start.
        drop(observers);
        match result {
            Ok((metrics, outcome, final_stop_error, ran)) => {
                let record_error =
                    recorder.and_then(|r| r.finish(Some(outcome), metrics.clone()).err());
                let events = events(log_of(&ran));
                Ok(TrialReport {
                    outcome,
                    metrics,
                    events,
                    final_stop_error,
                    ran,
                    trial_id,
                    record_error,
                    notes,
                })
            }
            Err(error) => {
                let record_error = recorder.and_then(|r| {
                    r.finish(None, TrialMetrics::failed(error.to_string()))
                        .err()
                });
                Err(SessionError::Run {
                    error,
                    record_error,
                    trial_id,
                })
            }
        }
    }
}

fn log_of(ran: &Ran) -> &ControllerLog {
    match ran {
        Ran::Sim(r) => &r.log,
        Ran::Devices { run, .. } => &run.log,
    }
}

type Finished = (TrialMetrics, Outcome, Option<String>, Ran);

/// Runs the trial on the devices `d`, its thread under real-time priority where the host
/// allows it; the outcome as the devices (or the controller) can judge it.
fn run_devices(
    d: &mut OpenDevices<'_>,
    observers: &mut Observers,
    stop: &StopSignal,
    notes: &mut Vec<String>,
) -> Result<Finished, RunError> {
    let realtime = vena_rt::make_realtime(d.rt_priority);
    notes.extend(realtime.note("the control loop"));
    let run = match d.stages.as_mut() {
        None => vena_control::run_trial(
            d.devices.as_mut(),
            d.clock.as_mut(),
            &d.run.config,
            observers,
            stop,
        ),
        Some(stages) => {
            // Positioned to the plan's pose before the tare, unless the run configured its own.
            let mut config = d.run.config;
            config.positioning.get_or_insert_with(|| {
                PositioningConfig::new(&d.run.rig, &d.run.plan.pose, stages.max_status_age_s)
            });
            let mut staged = Staged {
                devices: d.devices.as_mut(),
                stages: stages.positioner.as_mut(),
            };
            vena_control::run_trial(&mut staged, d.clock.as_mut(), &config, observers, stop)
        }
    };
    // The threads started after the trial do not inherit its priority.
    if realtime.fifo
        && let Err(e) = vena_rt::leave_realtime()
    {
        notes.push(format!(
            "vena: the control loop's thread stays at real-time priority: {e}"
        ));
    }
    let run = run?;
    // The stream's rate is set on the sensor; the controller's comes from the profile or --rate.
    if let Some(measured) = run.stream_rate_hz
        && !(0.5..=2.0).contains(&(measured / d.run.rate_hz))
    {
        notes.push(format!(
            "vena: {} streams at about {measured:.0} Hz but the controller is set for {:.0} Hz: \
             give --rate {measured:.0} (or set the sensor's rate)",
            d.sensor, d.run.rate_hz
        ));
    }
    // The simulator's ground truth, asked for now that the trial is over.
    let truth = d.devices.truth_after_trial();
    let outcome = outcome(&run.log, run.phase, truth.as_ref());
    let link = link_metrics(
        &run,
        d.devices.wire_counts(),
        d.run.config.controller.safety.watchdog,
    );
    let metrics = summary::of_devices(&run, outcome, truth.as_ref(), link);
    let final_stop_error = run.final_stop_error.clone();
    Ok((
        metrics,
        outcome,
        final_stop_error,
        Ran::Devices {
            run,
            truth,
            realtime,
        },
    ))
}

/// The events of a finished log as the record keeps them, in time order: its once-only events
/// as the runner publishes them (no phase changes: the record keeps each sample's phase).
pub fn events(log: &ControllerLog) -> Vec<Event> {
    let abort_t = log.transitions.last().map_or(0.0, |x| x.t);
    let once = [
        log.contact.map(TrialEvent::Contact),
        log.detection
            .zip(log.detection_position)
            .map(|(event, position)| TrialEvent::Detection { event, position }),
        log.stop_commanded_t
            .zip(log.stop_reason)
            .map(|(t, reason)| TrialEvent::Stop { t, reason }),
        log.rest.map(TrialEvent::Rest),
        log.abort
            .map(|reason| TrialEvent::Abort { t: abort_t, reason }),
    ];
    let mut all: Vec<(f64, Event)> = once
        .into_iter()
        .flatten()
        .chain(log.verdict_changes().map(TrialEvent::Verdict))
        .chain(log.rejections.iter().copied().map(TrialEvent::Rejection))
        .map(|e| (event_t(&e), Event::of(&e)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    all.into_iter().map(|(_, e)| e).collect()
}

fn event_t(e: &TrialEvent) -> f64 {
    match *e {
        TrialEvent::Phase { t, .. } | TrialEvent::Stop { t, .. } | TrialEvent::Abort { t, .. } => t,
        TrialEvent::Contact(m) | TrialEvent::Rest(m) => m.t,
        TrialEvent::Detection { event, .. } => event.t_s,
        TrialEvent::Verdict(c) => c.t,
        TrialEvent::Rejection(r) => r.t,
        TrialEvent::Stages(r) => r.t,
    }
}
