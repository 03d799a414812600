//! The simulated rig: the insertion plant of vena-sim behind a simulated force sensor and a
//! simulated feed axis with command latency, acceleration and stop latency, implementing the
//! hardware traits. Time is whatever the caller says it is (an injectable clock), so a trial is
//! deterministic from its seed and runs faster than real time.
//!
//! The rig keeps its own ground truth at rest: when its axis comes to rest (below
//! [`vena_control::controller::AT_REST`], as the controller judges rest) after a stop that cut
//! a forward command, it notes what the tip is in; a later such rest replaces it (a gated
//! insertion rests at the end of its advance, then again where the resumed insertion stops). The trial's owner reads it after the trial
//! ([`SimRig::truth_at_rest`]; `vena rig-sim` serves it on its web server); nothing in the
//! control loop asks for it.

use std::collections::VecDeque;
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vena_control::AxisModel;
use vena_hal::confirmation::{
    ConfirmationError, ConfirmationKind, ConfirmationReading, ConfirmationSensor, ConfirmationValue,
};
use vena_hal::{
    AxisCommand, AxisFault, AxisState, Devices, FeedAxis, ForceSensor, HwError, SensorReading,
    SensorStatus,
};
use vena_model::path::Medium;
use vena_sim::impedance::{ImpedanceModel, ImpedanceStream, SEED_SALT};
use vena_sim::{GroundTruth, Plant, Scenario, Sensor, SensorModel, ground_truth};

/// Faults to inject, each from a time on (s), for tests and `rig-sim`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RigFaults {
    /// The sensor stops sending samples.
    pub sensor_dropout_after: Option<f64>,
    /// The sensor's status word reports an error.
    pub sensor_status_error_after: Option<f64>,
    /// The sensor saturates.
    pub sensor_saturate_after: Option<f64>,
    /// The axis reports a drive fault.
    pub axis_fault_after: Option<f64>,
    /// The axis stops replying (it still executes commands).
    pub axis_silent_after: Option<f64>,
    /// The impedance meter stops sending readings (a rig with one).
    pub confirmation_dropout_after: Option<f64>,
}

fn after(t: f64, at: Option<f64>) -> bool {
    at.is_some_and(|a| t >= a)
}

/// The simulated rig. It shares its scenario (an `Arc`), so it can move to another thread.
#[derive(Debug)]
pub struct SimRig {
    scenario: Arc<Scenario>,
    plant: Plant<Arc<Scenario>>,
    sensor: Sensor,
    /// The sensor's model and the noise's seed, as given (for [`SimRig::fresh`]).
    sensor_model: SensorModel,
    seed: u64,
    rng: ChaCha8Rng,
    axis: AxisModel,
    faults: RigFaults,
    /// Axis position where the tip touches the skin, in m.
    skin_position: f64,
    t: f64,
    position: f64,
    velocity: f64,
    target_velocity: f64,
    pending: VecDeque<(f64, f64)>,
    period: f64,
    next_sample_t: f64,
    /// Sample instants passed so far (taken or dropped by a fault).
    samples_due: u64,
    /// Sample n is due at exactly n periods ([`SimRig::on_sample_grid`]).
    on_sample_grid: bool,
    sequence: u64,
    latest: Option<SensorReading>,
    medium_at_last_sample: Option<Medium>,
    /// A stop cut a forward command: the next read at rest notes the truth.
    stopped_forward: bool,
    at_rest: Option<RestTruth>,
    /// The impedance meter at the tip, if the rig has one.
    meter: Option<Meter>,
}

/// Readings of the simulated impedance meter, per s: 100 Hz, the rate its watchdog's default
/// (0.1 s) counts ten of.
pub const IMPEDANCE_RATE_HZ: f64 = 100.0;

/// The simulated impedance meter at the tip ([`SimRig::with_impedance`]): a reading every
/// 1 / [`IMPEDANCE_RATE_HZ`] s in the medium of the tip's last force sample.
#[derive(Debug, Clone)]
struct Meter {
    model: ImpedanceModel,
    stream: ImpedanceStream,
    next_t: f64,
    sequence: u64,
    latest: Option<ConfirmationReading>,
}

/// The ground truth when the needle came to rest after its stop.
#[derive(Clone, Debug, PartialEq)]
pub struct RestTruth {
    /// What the tip was in.
    pub medium: Option<Medium>,
    /// The plant's ground truth then.
    pub truth: GroundTruth,
    /// Feed of the tip past the skin then, in m.
    pub feed: f64,
}

impl SimRig {
    /// A rig with the needle `skin_position` (m) of axis travel above the skin, at rest at axis
    /// position 0, the sensor sampling at `sensor.rate_hz`, its noise seeded by `seed`.
    pub fn new(
        scenario: Arc<Scenario>,
        sensor: SensorModel,
        axis: AxisModel,
        skin_position: f64,
        faults: RigFaults,
        seed: u64,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sensor_state = Sensor::new(sensor, scenario.needle.mass, &mut rng);
        Self {
            plant: Plant::new(Arc::clone(&scenario)),
            scenario,
            sensor: sensor_state,
            sensor_model: sensor,
            seed,
            rng,
            axis,
            faults,
            skin_position,
            t: 0.0,
            position: 0.0,
            velocity: 0.0,
            target_velocity: 0.0,
            pending: VecDeque::new(),
            period: 1.0 / sensor.rate_hz,
            next_sample_t: 0.0,
            samples_due: 0,
            on_sample_grid: false,
            sequence: 0,
            latest: None,
            medium_at_last_sample: None,
            stopped_forward: false,
            at_rest: None,
            meter: None,
        }
    }

    /// The rig with an impedance meter at the tip (`model`, its noise seeded apart from the
    /// force's), as `vena rig-sim --impedance` serves it.
    #[must_use]
    pub fn with_impedance(mut self, model: ImpedanceModel) -> Self {
        self.meter = Some(Meter {
            model,
            stream: ImpedanceStream::new(model, &self.scenario, self.seed ^ SEED_SALT),
            next_t: 0.0,
            sequence: 0,
            latest: None,
        });
        self
    }

    /// The same rig as new: the same subject untouched, the needle withdrawn to axis position 0
    /// and at rest, the sensor's noise from its seed again, time from 0.
    pub fn fresh(&self) -> SimRig {
        let rig = SimRig::new(
            Arc::clone(&self.scenario),
            self.sensor_model,
            self.axis,
            self.skin_position,
            self.faults,
            self.seed,
        );
        let rig = match &self.meter {
            Some(m) => rig.with_impedance(m.model),
            None => rig,
        };
        SimRig {
            on_sample_grid: self.on_sample_grid,
            ..rig
        }
    }

    /// The same rig with sample n due at exactly n sensor periods (a product, not a running
    /// sum): for a loop that cycles on the sensor's own grid (above 1 kHz, where the loop's
    /// cycle is the sensor's period), so that every cycle takes exactly one sample and the
    /// record keeps every sample. Without it, sample times are summed period by period (the
    /// 1 kHz loop's grid, unchanged).
    pub fn on_sample_grid(self) -> SimRig {
        SimRig {
            on_sample_grid: true,
            ..self
        }
    }

    /// The plant (its ground-truth events).
    pub fn plant(&self) -> &Plant<Arc<Scenario>> {
        &self.plant
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The ground truth now.
    pub fn truth(&self) -> GroundTruth {
        ground_truth(&self.scenario, &self.plant, self.medium())
    }

    /// The ground truth noted when the needle last came to rest after a stop that cut a
    /// forward command, if it did (see the module's doc).
    pub fn truth_at_rest(&self) -> Option<&RestTruth> {
        self.at_rest.as_ref()
    }

    /// Feed distance of the tip past the skin, in m.
    pub fn feed_distance(&self) -> f64 {
        self.position - self.skin_position
    }

    /// What the tip is in now (`None` above the skin).
    pub fn medium(&self) -> Option<Medium> {
        self.medium_at_last_sample
    }

    /// Moves the simulation to time `now`, taking every sensor sample due on the way.
    fn advance(&mut self, now: f64) {
        while self.next_sample_t <= now {
            let ts = self.next_sample_t;
            self.integrate_axis(ts);
            self.take_sample(ts);
            self.samples_due += 1;
            self.next_sample_t = if self.on_sample_grid {
                self.samples_due as f64 * self.period
            } else {
                ts + self.period
            };
        }
        self.integrate_axis(now);
        let medium = self.medium_at_last_sample;
        let dropout = self.faults.confirmation_dropout_after;
        if let Some(m) = self.meter.as_mut() {
            while m.next_t <= now && !after(m.next_t, dropout) {
                let ohm = m.stream.sample(&self.scenario, m.next_t, medium);
                m.sequence += 1;
                m.latest = Some(ConfirmationReading {
                    t: m.next_t,
                    sequence: m.sequence,
                    value: if medium.is_none() {
                        ConfirmationValue::OverRange
                    } else {
                        ConfirmationValue::TipImpedance {
                            magnitude_ohm: ohm,
                            phase_rad: 0.0,
                        }
                    },
                });
                m.next_t += 1.0 / IMPEDANCE_RATE_HZ;
            }
        }
    }

    fn take_sample(&mut self, t: f64) {
        let out = self.plant.advance(t, self.feed_distance(), self.velocity);
        self.medium_at_last_sample = out.medium;
        let pitch = self.scenario.pose.pitch;
        let mut wrench = self
            .sensor
            .read(t, out.axial, out.lateral, pitch, &mut self.rng);
        if after(t, self.faults.sensor_dropout_after) {
            return;
        }
        let mut status = SensorStatus {
            bits: 0,
            saturated: wrench.saturated,
        };
        if after(t, self.faults.sensor_status_error_after) {
            status.bits = 0x8000_0000;
        }
        if after(t, self.faults.sensor_saturate_after) {
            status.saturated = true;
            wrench.saturated = true;
        }
        self.sequence += 1;
        // A sample the controller did not read is not lost to the supervisor: the new reading
        // carries it in its batch.
        let mut batch = vena_hal::Batch::default();
        if let Some(unread) = &self.latest {
            batch.absorb(unread);
        }
        self.latest = Some(SensorReading {
            t,
            sequence: self.sequence,
            wrench,
            status,
            batch,
        });
    }

    /// Integrates the axis to time `t`: commands take effect after their latency, velocity ramps
    /// at the acceleration (the deceleration when slowing), the stroke's ends stop it.
    fn integrate_axis(&mut self, t: f64) {
        while self.t < t {
            while let Some(&(at, v)) = self.pending.front() {
                if at <= self.t {
                    self.target_velocity = v;
                    self.pending.pop_front();
                } else {
                    break;
                }
            }
            let until = self.pending.front().map_or(t, |&(at, _)| at.min(t));
            let dt = until - self.t;
            let dv = self.target_velocity - self.velocity;
            // Slowing down (or reversing) at the deceleration, speeding up at the acceleration.
            let slowing = self.target_velocity.abs() < self.velocity.abs()
                || self.target_velocity * self.velocity < 0.0;
            let rate = if slowing {
                self.axis.deceleration
            } else {
                self.axis.acceleration
            };
            let ramp = dv.abs() / rate;
            let a = rate * dv.signum();
            if ramp >= dt {
                let v1 = self.velocity + a * dt;
                self.position += 0.5 * (self.velocity + v1) * dt;
                self.velocity = v1;
            } else {
                self.position += 0.5 * (self.velocity + self.target_velocity) * ramp
                    + self.target_velocity * (dt - ramp);
                self.velocity = self.target_velocity;
            }
            if self.position <= 0.0 || self.position >= self.axis.stroke {
                self.position = self.position.clamp(0.0, self.axis.stroke);
                self.velocity = 0.0;
                self.target_velocity = 0.0;
            }
            self.t = until;
        }
    }
}

impl Devices for SimRig {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        self
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        self
    }

    fn confirmation(&mut self) -> Option<&mut dyn ConfirmationSensor> {
        if self.meter.is_some() {
            Some(self)
        } else {
            None
        }
    }

    /// The stages pivot the needle about its skin puncture ([`vena_sim::Plant::redirect`]):
    /// only at rest, the tip inside the tissue above the vessel. The stages' motion takes no
    /// simulated time (a redirection's pivot is a few degrees; DESIGN "Redirection").
    fn pivot(&mut self, now: f64, yaw_delta: f64) -> Result<bool, HwError> {
        self.advance(now);
        if self.velocity.abs() >= vena_control::controller::AT_REST {
            return Ok(false);
        }
        let pivoted = self.plant.redirect(self.feed_distance(), yaw_delta);
        if pivoted {
            // The redirection's stop was not the trial's: the truth at rest is the next one's.
            self.stopped_forward = false;
            self.at_rest = None;
        }
        Ok(pivoted)
    }
}

impl ConfirmationSensor for SimRig {
    fn kind(&self) -> ConfirmationKind {
        ConfirmationKind::TipImpedance
    }

    fn read(&mut self, now: f64) -> Result<Option<ConfirmationReading>, ConfirmationError> {
        self.advance(now);
        Ok(self.meter.as_mut().and_then(|m| m.latest.take()))
    }
}

impl ForceSensor for SimRig {
    fn read(&mut self, now: f64) -> Result<Option<SensorReading>, HwError> {
        self.advance(now);
        Ok(self.latest.take())
    }

    fn tare(&mut self, now: f64) -> Result<(), HwError> {
        self.advance(now);
        if after(now, self.faults.sensor_dropout_after) {
            return Err(HwError::Timeout {
                device: "force sensor",
                detail: "bias command".into(),
            });
        }
        let pitch = self.scenario.pose.pitch;
        self.sensor.tare(now, pitch, 16, &mut self.rng);
        Ok(())
    }
}

impl FeedAxis for SimRig {
    fn read(&mut self, now: f64) -> Result<AxisState, HwError> {
        self.advance(now);
        if after(now, self.faults.axis_silent_after) {
            return Err(HwError::Timeout {
                device: "feed axis",
                detail: "status reply".into(),
            });
        }
        // Each rest after a stop that cut a forward command is noted, the latest kept: a gated
        // insertion rests at the end of its advance, and again after it resumes.
        if self.stopped_forward && self.velocity.abs() < vena_control::controller::AT_REST {
            self.stopped_forward = false;
            self.at_rest = Some(RestTruth {
                medium: self.medium(),
                truth: self.truth(),
                feed: self.feed_distance(),
            });
        }
        Ok(AxisState {
            position: self.position,
            velocity: self.velocity,
            fault: after(now, self.faults.axis_fault_after).then_some(AxisFault::Drive),
        })
    }

    fn write(&mut self, now: f64, command: AxisCommand) -> Result<(), HwError> {
        self.advance(now);
        let (latency, v) = match command {
            AxisCommand::Velocity(v) => (
                self.axis.command_latency,
                v.clamp(-self.axis.max_speed, self.axis.max_speed),
            ),
            AxisCommand::Stop => (self.axis.stop_latency, 0.0),
        };
        // A repeated command changes nothing: do not queue it again (it would re-delay).
        let last = self.pending.back().map_or(self.target_velocity, |p| p.1);
        if command == AxisCommand::Stop && (last > 0.0 || self.velocity > 0.0) {
            self.stopped_forward = true;
        }
        if v != last {
            // A newer command supersedes any still pending that would act after it.
            let at = now + latency;
            while self.pending.back().is_some_and(|p| p.0 >= at) {
                self.pending.pop_back();
            }
            self.pending.push_back((at, v));
        }
        if after(now, self.faults.axis_silent_after) {
            return Err(HwError::Timeout {
                device: "feed axis",
                detail: "command acknowledgement".into(),
            });
        }
        Ok(())
    }
}
