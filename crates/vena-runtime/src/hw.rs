//! A trial on the real devices as every front-end starts it (`vena run --sensor --feed`,
//! `vena serve --sensor --feed`): the devices named by URL and checked before anything opens
//! ([`Wiring`]), the sensor's calibration, the devices and where `vena rig-sim`'s ground truth
//! at rest is read after the trial ([`Hw`]), the plan and the runner's configuration ([`HwRun`]), and the
//! outcome as the controller, or the devices, can judge it ([`outcome`]).

#[cfg(feature = "devices")]
use std::net::{SocketAddr, ToSocketAddrs};
#[cfg(feature = "devices")]
use std::time::Duration;

use std::path::Path;
use vena_control::{
    ControllerLog, Margins, Outcome, Phase, Plan, PlanError, RigConfig, RunnerConfig, StopReason,
    TrialSettings, Verdict, abort_outcome,
};
#[cfg(feature = "devices")]
use vena_control::{Devices, FeedAxis, ForceSensor};
#[cfg(feature = "devices")]
use vena_hal::confirmation::ConfirmationSensor;
#[cfg(feature = "devices")]
use vena_hal::{Clock, HwError};
#[cfg(feature = "devices")]
use vena_hw::driver::{
    DeviceRig, GrblStages, GrblStagesConfig, LasAxis, LasAxisConfig, LcrMeter, LcrMeterConfig,
    Mounting, NetFtHttpError, NetFtSensor, fetch_calibration, http_get, parse_las_url,
    parse_netft_url,
};
#[cfg(feature = "devices")]
use vena_hw::netft::Calibration;

use vena_control::Target;
use vena_rig::{plan_for, target_for};
use vena_sim::Setup;
use vena_store::{ImageSite, TrialConfig, TrialKind, TrialMeta};

use crate::image_plan::{ImagePlanError, plan_from_image};

use crate::sim::echo;

/// Why the devices could not be wired or opened.
#[derive(Debug, thiserror::Error)]
#[cfg(feature = "devices")]
pub enum WiringError {
    /// A flag's value (the message names it): bad input.
    #[error("{0}")]
    Bad(String),
    /// The sensor's calibration page could not be read.
    #[error("reading the sensor's calibration (--netft-http)")]
    Calibration(#[source] NetFtHttpError),
    /// A device could not be opened.
    #[error(transparent)]
    Device(#[from] HwError),
    /// The confirmation meter (`--impedance`) could not be opened.
    #[error("the impedance meter (--impedance {addr})")]
    Impedance {
        /// Its address.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: vena_hal::confirmation::ConfirmationError,
    },
}

#[cfg(feature = "devices")]
impl WiringError {
    /// Whether the user's input is at fault.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, WiringError::Bad(_))
    }
}

/// `HOST:PORT` of `flag`, resolved.
#[cfg(feature = "devices")]
pub fn socket_addr(flag: &str, text: &str) -> Result<SocketAddr, WiringError> {
    text.to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| WiringError::Bad(format!("{flag} {text}: not an address (HOST:PORT)")))
}

/// The devices named on the command line, checked before anything is opened.
#[derive(Clone, Debug)]
#[cfg(feature = "devices")]
pub struct Wiring {
    /// The `--sensor` URL.
    pub sensor_url: String,
    /// The `--feed` URL.
    pub feed_url: String,
    /// The sensor's RDT address.
    pub netft: SocketAddr,
    /// The sensor's web server (`--netft-http`), if given.
    pub http: Option<SocketAddr>,
    /// The sensor's calibration.
    pub calibration: Calibration,
    /// Whether no calibration was given and rig-sim's is assumed (1000000 counts per N and
    /// per N·m).
    pub assumed_calibration: bool,
    /// How the sensor is mounted.
    pub mounting: Mounting,
    /// The actuator's serial device.
    pub feed_path: String,
    /// The actuator's settings.
    pub feed_config: LasAxisConfig,
    /// The tip's impedance meter (`--impedance`), if the rig has one: the confirmation channel
    /// ([`Wiring::with_impedance`]).
    pub impedance: Option<SocketAddr>,
    /// The positioning stages' Grbl controller (`--stages`), if the trial drives them.
    pub stages: Option<GrblWiring>,
}

/// A Grbl / grblHAL stage controller on a serial line (`--stages DEVICE`).
#[derive(Clone, Debug)]
#[cfg(feature = "devices")]
pub struct GrblWiring {
    /// Its serial device.
    pub path: String,
    /// How the driver talks to it.
    pub config: GrblStagesConfig,
}

#[cfg(feature = "devices")]
impl GrblWiring {
    /// Longest time between two status reports from the tare on, in s: four status periods
    /// and 20 ms for the controller's answer (Grbl answers `?` within 5 to 20 ms).
    pub fn max_status_age_s(&self) -> f64 {
        4.0 * self.config.status_period.as_secs_f64() + 0.02
    }
}

#[cfg(feature = "devices")]
impl Wiring {
    /// Parses `--sensor`, `--feed` and `--netft-http`, and reads or takes the sensor's
    /// calibration.
    pub fn parse(
        sensor_url: &str,
        feed_url: &str,
        netft_http: Option<&str>,
    ) -> Result<Wiring, WiringError> {
        let sensor =
            parse_netft_url(sensor_url).map_err(|e| WiringError::Bad(format!("--sensor {e}")))?;
        let netft = socket_addr("--sensor", &sensor.addr)?;
        let (feed_path, feed_config) =
            parse_las_url(feed_url).map_err(|e| WiringError::Bad(format!("--feed {e}")))?;
        let http = netft_http
            .map(|a| socket_addr("--netft-http", a))
            .transpose()?;
        let (calibration, assumed_calibration) = match (http, sensor.calibration) {
            (Some(_), Some(_)) => {
                return Err(WiringError::Bad(
                    "--sensor gives the calibration and --netft-http reads it: give one".into(),
                ));
            }
            (Some(addr), None) => (
                fetch_calibration(addr, Duration::from_secs(2))
                    .map_err(WiringError::Calibration)?,
                false,
            ),
            (None, Some(c)) => (c, false),
            (None, None) => (vena_hw::defaults::sim_calibration(), true),
        };
        Ok(Wiring {
            sensor_url: sensor_url.to_owned(),
            feed_url: feed_url.to_owned(),
            netft,
            http,
            calibration,
            assumed_calibration,
            mounting: sensor.mounting,
            feed_path,
            feed_config,
            impedance: None,
            stages: None,
        })
    }

    /// The wiring with the tip's impedance meter (an LCR meter over SCPI on TCP,
    /// [`LcrMeter`]) at `addr` (`--impedance HOST:PORT`): the second channel, opened after the
    /// sensor ([`Wiring::open`]).
    pub fn with_impedance(self, addr: &str) -> Result<Wiring, WiringError> {
        Ok(Wiring {
            impedance: Some(socket_addr("--impedance", addr)?),
            ..self
        })
    }

    /// Connects to the impedance meter, if the wiring has one, and waits for its `*IDN?`.
    pub fn open_impedance(&self) -> Result<Option<LcrMeter>, WiringError> {
        self.impedance
            .map(|addr| {
                LcrMeter::connect(addr, LcrMeterConfig::default())
                    .map_err(|source| WiringError::Impedance { addr, source })
            })
            .transpose()
    }

    /// Drives the positioning stages of the Grbl controller at `path` too (`--stages`).
    pub fn with_stages(mut self, path: &str, config: GrblStagesConfig) -> Wiring {
        self.stages = Some(GrblWiring {
            path: path.to_owned(),
            config,
        });
        self
    }

    /// Opens the stage controller, if one is wired, for `rig`'s axes (a soft reset, its banner
    /// checked, then `$X` or `$H`: nothing moves). A device that is not there is the user's
    /// flag.
    pub fn open_stages(
        &self,
        rig: &RigConfig,
    ) -> Result<Option<crate::session::OpenStages<'static>>, WiringError> {
        let Some(w) = &self.stages else {
            return Ok(None);
        };
        if !std::path::Path::new(&w.path).exists() {
            return Err(WiringError::Bad(format!(
                "--stages {}: does not exist (expected a Grbl controller's serial device, \
                 e.g. /dev/ttyACM0)",
                w.path
            )));
        }
        let stages = GrblStages::open(&w.path, rig.stage_axes(), w.config)?;
        Ok(Some(crate::session::OpenStages {
            positioner: Box::new(stages),
            name: format!("grbl://{}", w.path),
            max_status_age_s: w.max_status_age_s(),
        }))
    }

    /// [`Wiring::open`] with the stages: the actuator first, the stages next (both hold
    /// what they move), then the sensor, then the impedance meter if any.
    pub fn open_with_stages(
        &self,
        rig: &RigConfig,
    ) -> Result<(Hw, Option<crate::session::OpenStages<'static>>), WiringError> {
        let feed = self.open_feed()?;
        let stages = self.open_stages(rig)?;
        let sensor = self.connect_sensor()?;
        let confirmation = self.open_impedance()?;
        Ok((self.hw(feed, sensor, confirmation), stages))
    }

    fn hw(&self, feed: LasAxis, sensor: NetFtSensor, confirmation: Option<LcrMeter>) -> Hw {
        Hw {
            rig: DeviceRig { sensor, feed },
            confirmation,
            truth_from: self.http,
            no_reply_after_s: self.feed_config.no_reply_after,
        }
    }

    /// Opens the actuator (its serial line is locked for this client; opening sends nothing).
    /// A device that is not there is the user's URL.
    pub fn open_feed(&self) -> Result<LasAxis, WiringError> {
        if !std::path::Path::new(&self.feed_path).exists() {
            return Err(WiringError::Bad(format!(
                "--feed {}: {} does not exist (expected a serial device, e.g. /dev/ttyUSB0)",
                self.feed_url, self.feed_path
            )));
        }
        Ok(LasAxis::open(&self.feed_path, self.feed_config)?)
    }

    /// Connects to the sensor.
    pub fn connect_sensor(&self) -> Result<NetFtSensor, WiringError> {
        Ok(NetFtSensor::connect(self.netft, &self.calibration)?.with_mounting(self.mounting))
    }

    /// The devices, opened: the actuator first (a device another run holds stops here, before
    /// anything is recorded or streamed), then the sensor, then the impedance meter if any
    /// (the stages, if wired, are [`Wiring::open_with_stages`]'s). With it, the one place
    /// they are opened ([`crate::Session::open`]).
    pub fn open(&self) -> Result<Hw, WiringError> {
        let feed = self.open_feed()?;
        let sensor = self.connect_sensor()?;
        let confirmation = self.open_impedance()?;
        Ok(self.hw(feed, sensor, confirmation))
    }
}

/// What `vena rig-sim` says about the tip at rest (`GET /vena/truth`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Truth {
    /// What the tip is in (`lumen`, `wall`, ...).
    pub medium: String,
    /// Whether the far wall was punctured.
    pub back_wall: bool,
}

/// Parses `vena rig-sim`'s truth page (`key=value` lines).
pub fn parse_truth(text: &str) -> Option<Truth> {
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key)?.strip_prefix('='))
            .map(str::trim)
    };
    Some(Truth {
        medium: field("medium")?.to_string(),
        back_wall: field("back_wall")? == "true",
    })
}

/// The devices, and the web server that tells `vena rig-sim`'s ground truth at rest. The loop
/// drives the devices alone ([`Devices`]); the truth is asked for after the trial
/// ([`Hw::truth_after_trial`]), so no HTTP request is made while the needle is in the vein.
#[derive(Debug)]
#[cfg(feature = "devices")]
pub struct Hw {
    /// The devices.
    pub rig: DeviceRig,
    /// The tip's impedance meter, the confirmation channel, if the rig has one.
    pub confirmation: Option<LcrMeter>,
    /// The web server to ask for the truth at rest.
    pub truth_from: Option<SocketAddr>,
    /// The axis's no-reply limit, in s (its record keeps it with the wire's counters).
    pub no_reply_after_s: f64,
}

#[cfg(feature = "devices")]
impl Hw {
    /// The ground truth at rest, asked of the sensor's web server once the trial is over (a
    /// real sensor's does not know, and says nothing: `None`; so does a server that does not
    /// answer within 200 ms).
    pub fn truth_after_trial(&self) -> Option<Truth> {
        let addr = self.truth_from?;
        http_get(addr, vena_rig::TRUTH_PATH, Duration::from_millis(200))
            .ok()
            .and_then(|text| parse_truth(&text))
    }
}

#[cfg(feature = "devices")]
impl Devices for Hw {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        &mut self.rig.sensor
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        &mut self.rig.feed
    }

    fn wait(&mut self, clock: &mut dyn Clock, deadline: f64) {
        self.rig.wait(clock, deadline);
    }

    fn confirmation(&mut self) -> Option<&mut dyn ConfirmationSensor> {
        self.confirmation
            .as_mut()
            .map(|m| m as &mut dyn ConfirmationSensor)
    }
}

/// The outcome: as on the simulated rig when the devices tell the ground truth at rest, else as
/// the controller can judge it. Without a confirmation channel an entry seen is a success; with
/// one ([`ControllerLog::confirmation_channel`]), an entry seen is a success only when the channel reads
/// blood where the needle rests, a false stop when it reads tissue, and `unconfirmed` when it
/// says neither (`vena_control::confirm`). An abort before the needle was at rest decides it
/// ([`abort_outcome`], as on the simulated rig).
pub fn outcome(log: &ControllerLog, phase: Phase, truth: Option<&Truth>) -> Outcome {
    if let Some(o) = abort_outcome(log) {
        return o;
    }
    let stop = log.stop_reason;
    if stop.is_none() && phase == Phase::Aborted {
        return Outcome::Fault;
    }
    let entered = stop == Some(StopReason::VesselEntered);
    match truth {
        Some(t) if t.back_wall => Outcome::BackWall,
        Some(t) if t.medium == "lumen" => Outcome::Success,
        Some(_) if entered => Outcome::FalseStop,
        Some(_) => Outcome::Miss,
        None if entered => match (log.confirmation_channel, log.verdict_at_rest()) {
            (false, _) | (true, Some(Verdict::Blood)) => Outcome::Success,
            (true, Some(Verdict::Tissue)) => Outcome::FalseStop,
            (true, Some(Verdict::Unknown) | None) => Outcome::Unconfirmed,
        },
        None => Outcome::Miss,
    }
}

/// One trial on the devices, planned on the profile's nominal subject.
#[derive(Clone, Debug)]
pub struct HwRun {
    /// The profile's name.
    pub profile: String,
    /// The plan.
    pub plan: Plan,
    /// The runner's configuration (the devices' margins, a warm-up, cycles on the records).
    pub config: RunnerConfig,
    /// The trial's settings.
    pub settings: TrialSettings,
    /// Insertion speed, in m/s.
    pub speed: f64,
    /// The controller's sensor rate, in Hz.
    pub rate_hz: f64,
    /// Pitch, in rad.
    pub pitch: f64,
    /// The rig (recorded with the trial).
    pub rig: RigConfig,
    /// What the plan aimed at (the workspace's centre, the profile's vein and angles; a vein
    /// image's site replaces its site and the vein's direction).
    pub target: Target,
    /// Axis travel from the start to the skin, in m (the profile's).
    pub approach: f64,
    /// The vein image the plan was set from, if one was (`vena run --target-image`).
    pub image_site: Option<ImageSite>,
}

impl HwRun {
    /// Plans the nominal subject of `setup` on `rig` for devices with `margins` (the rig's
    /// margins of its link: the LAS's, [`crate::devices::las_margins`]; a ROS 2 robot's,
    /// [`RigConfig::ros2_margins`]). The plan's speed and rate are not checked here: see
    /// [`HwRun::check`].
    pub fn prepare(
        profile: &str,
        setup: &Setup,
        settings: TrialSettings,
        rig: &RigConfig,
        margins: &Margins,
    ) -> Result<HwRun, PlanError> {
        let s = &setup.scenario;
        let plan = plan_for(
            &rig.limits(),
            s,
            s.vessel.centre_depth,
            s.vessel.outer_radius,
            setup.approach,
        )?;
        let rate_hz = setup.sensor.rate_hz;
        let controller =
            settings.controller_config(plan, setup.speed, setup.approach, rate_hz, margins);
        Ok(HwRun {
            profile: profile.to_owned(),
            plan,
            config: RunnerConfig::devices(controller, settings.timeout),
            settings,
            speed: setup.speed,
            rate_hz,
            pitch: s.pose.pitch,
            rig: rig.clone(),
            target: target_for(
                &rig.limits(),
                s,
                s.vessel.centre_depth,
                s.vessel.outer_radius,
            ),
            approach: setup.approach,
            image_site: None,
        })
    }

    /// Plans the insertion from a vein image at `mm_per_px` instead, as
    /// [`crate::SimRun::aim_at_image`] does: the stages are positioned at its site and yaw.
    ///
    /// # Errors
    /// Those of [`plan_from_image`]; the run is left as it was.
    pub fn aim_at_image(&mut self, image: &Path, mm_per_px: f64) -> Result<(), ImagePlanError> {
        let p = plan_from_image(
            image,
            mm_per_px,
            &self.rig.limits(),
            &self.target,
            self.approach,
        )?;
        self.plan = p.plan;
        self.config.controller.plan = p.plan;
        self.image_site = Some(p.record);
        Ok(())
    }

    /// Refuses a feed too slow to reach the entry in the trial's time and a sensor rate too
    /// low to stop on it, as [`crate::SimRun::check`].
    pub fn check(&self, approach: f64) -> Result<(), PlanError> {
        let s = &self.settings;
        self.plan
            .check_speed(approach, self.speed, s.entry_window, s.timeout)?;
        self.plan
            .check_rate(self.speed, self.rate_hz, s.entry_window)
    }

    /// The record of this trial on the devices named `sensor` and `feed` (their URLs or
    /// topics).
    pub fn meta(&self, sensor: &str, feed: &str) -> TrialMeta {
        TrialMeta {
            kind: TrialKind::Run,
            label: Some(format!("{sensor} {feed}")),
            profile: Some(self.profile.clone()),
            config: TrialConfig {
                profile: Some(self.profile.clone()),
                sensor: Some(sensor.to_owned()),
                feed: Some(feed.to_owned()),
                detector: Some(self.settings.detector.name().to_owned()),
                rate_hz: Some(self.rate_hz),
                pitch_deg: Some(echo(self.pitch.to_degrees())),
                speed_mm_s: Some(self.speed * 1e3),
                realtime: Some(true),
                rig: Some(self.rig.clone()),
                target_image: self.image_site.clone(),
                ..TrialConfig::default()
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Truth, outcome};
    use vena_control::{AxisMark, ControllerLog, Outcome, Phase, StopReason, Transition};

    /// An entry's stop at 1.0 s, at rest at 1.1 s, and an abort at `at` s.
    fn log(at: f64, reason: StopReason) -> ControllerLog {
        ControllerLog {
            stop_reason: Some(StopReason::VesselEntered),
            stop_commanded_t: Some(1.0),
            rest: Some(AxisMark {
                t: 1.1,
                position: 0.01,
            }),
            abort: Some(reason),
            transitions: vec![Transition {
                t: at,
                phase: Phase::Aborted,
            }],
            ..ControllerLog::default()
        }
    }

    /// The rule of the simulated rig (docs/control.md): an abort before rest decides, one after
    /// leaves the outcome to where the needle rests; with the ground truth or without it.
    #[test]
    fn an_abort_decides_only_before_rest() {
        let lumen = Truth {
            medium: "lumen".into(),
            back_wall: false,
        };
        for truth in [None, Some(&lumen)] {
            let before = log(1.05, StopReason::OperatorStop);
            assert_eq!(outcome(&before, Phase::Aborted, truth), Outcome::Fault);
            let before = log(1.05, StopReason::ForceLimit { force_n: 2.0 });
            assert_eq!(outcome(&before, Phase::Aborted, truth), Outcome::Overforce);
            let after = log(1.4, StopReason::SensorTimeout { age_s: 0.2 });
            assert_eq!(outcome(&after, Phase::Aborted, truth), Outcome::Success);
        }
    }

    /// With a confirmation channel and no ground truth: an entry is a success only when the
    /// channel reads blood at rest; tissue is a false stop; nothing is `unconfirmed`. The
    /// ground truth, where the devices tell it, still decides.
    #[test]
    fn the_confirmation_judges_an_entry_without_a_ground_truth() {
        use vena_control::{LoggedConfirmation, Verdict};
        use vena_hal::confirmation::ConfirmationValue;
        let entry = |verdicts: &[(f64, Verdict)]| ControllerLog {
            stop_reason: Some(StopReason::VesselEntered),
            stop_commanded_t: Some(1.0),
            rest: Some(AxisMark {
                t: 1.1,
                position: 0.01,
            }),
            confirmation_channel: true,
            confirmations: verdicts
                .iter()
                .map(|&(t, verdict)| LoggedConfirmation {
                    t,
                    value: ConfirmationValue::Blood(verdict == Verdict::Blood),
                    verdict,
                })
                .collect(),
            ..ControllerLog::default()
        };
        let judge = |log: &ControllerLog| outcome(log, Phase::Done, None);
        // The first reading at or after the rest decides (not the one before it).
        let blood = entry(&[(1.05, Verdict::Tissue), (1.12, Verdict::Blood)]);
        assert_eq!(judge(&blood), Outcome::Success);
        let tissue = entry(&[(1.05, Verdict::Blood), (1.11, Verdict::Tissue)]);
        assert_eq!(judge(&tissue), Outcome::FalseStop);
        assert_eq!(
            judge(&entry(&[(1.2, Verdict::Unknown)])),
            Outcome::Unconfirmed
        );
        assert_eq!(judge(&entry(&[])), Outcome::Unconfirmed);
        // No reading after the rest: the last one before it.
        assert_eq!(judge(&entry(&[(1.0, Verdict::Blood)])), Outcome::Success);
        // Without a channel, as before: an entry seen is a success.
        let mut plain = entry(&[]);
        plain.confirmation_channel = false;
        assert_eq!(judge(&plain), Outcome::Success);
        let wall = Truth {
            medium: "wall".into(),
            back_wall: false,
        };
        assert_eq!(
            outcome(&blood, Phase::Done, Some(&wall)),
            Outcome::FalseStop
        );
    }
}
