//! One closed-loop trial on the simulated rig: the controller drives the rig until it is done or
//! aborted, and the rig's ground truth says what really happened.

use std::sync::Arc;

use vena_control::{
    AxisModel, ControllerLog, FeedForwardConfig, Margins, Observers, Outcome, Plan, PlanError,
    PositioningConfig, RigConfig, RobotLimits, RunError, RunnerConfig, Staged, StopReason,
    StopSignal, SuccessBy, Target, TrialSettings, abort_outcome,
};
use vena_hal::ManualClock;
use vena_model::path::Medium;
use vena_sim::impedance::ImpedanceModel;
use vena_sim::{GroundTruth, Scenario, SensorModel};

use crate::rig::{RigFaults, SimRig};
use crate::stages::{OnTrialClock, SimStages, SimStagesConfig, StageFaults};

/// Settings of closed-loop trials on the simulated rig.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClosedLoopConfig {
    /// What the trial asks of the controller (the same on the devices).
    pub settings: TrialSettings,
    /// The rig: its limits (the plan's) and its feed axis (the simulated one's) (default: the
    /// paper's robot, [`RigConfig::paper_robot`]).
    pub rig: RigConfig,
    /// Time from the detection to the needle at rest, in s, if set (the paper's robot: 0.162 s);
    /// otherwise what the axis allows.
    pub response: Option<f64>,
    /// Faults to inject.
    pub faults: RigFaults,
    /// Pace the cycles by the wall clock (default: false: as fast as the machine runs). The
    /// trial's times, and so its result, are the same either way.
    pub realtime: bool,
    /// The impedance meter at the tip, used when the settings have a confirmation channel
    /// ([`TrialSettings::confirmation`]; default: [`ImpedanceModel::default`]).
    pub impedance: ImpedanceModel,
    /// The positioning stages, simulated ([`SimStages`], parked at the rig's park, their
    /// rest residuals seeded by the trial's seed), if the trial drives them (default: none:
    /// the needle starts at the planned pose, as before issue 22). Their positioning takes
    /// none of the trial's time ([`OnTrialClock`]): it moves no number of the insertion.
    pub stages: Option<SimStagesConfig>,
    /// Faults of the simulated stages, on their own clock (default: none).
    pub stage_faults: StageFaults,
    /// Feed the model-based predictor forward (`--predictive`: slow near the predicted wall,
    /// gate the detector by its window, redirect a vessel pushed aside), for trials planned with
    /// a wall ([`SimTrial::wall`]) (default: false, the insertion as without it).
    pub predictive: bool,
}

/// One subject on the simulated rig, planned.
#[derive(Clone, Debug)]
pub struct SimTrial {
    /// The subject.
    pub scenario: Arc<Scenario>,
    /// The sensor.
    pub sensor: SensorModel,
    /// Insertion speed, in m/s.
    pub speed: f64,
    /// Axis travel from the start to the skin, in m.
    pub approach: f64,
    /// The insertion as the controller plans it.
    pub plan: Plan,
    /// Seed of the sensor's noise.
    pub seed: u64,
    /// The predictor's plan of the vessel wall ([`wall_plan`]), for the feed-forward
    /// ([`ClosedLoopConfig::predictive`]); none: no feed-forward.
    pub wall: Option<vena_predict::Plan>,
}

impl SimTrial {
    /// The nominal subject of a profile's `setup`, planned on its true vein (depth and radius)
    /// within `limits` (a rig's), the sensor's noise seeded by `seed`.
    pub fn nominal(
        setup: &vena_sim::Setup,
        limits: &RobotLimits,
        seed: u64,
    ) -> Result<SimTrial, PlanError> {
        let sc = &setup.scenario;
        let plan = plan_for(
            limits,
            sc,
            sc.vessel.centre_depth,
            sc.vessel.outer_radius,
            setup.approach,
        )?;
        Ok(SimTrial {
            scenario: Arc::new(sc.clone()),
            sensor: setup.sensor,
            speed: setup.speed,
            approach: setup.approach,
            plan,
            seed,
            wall: wall_plan(setup, sc.vessel.centre_depth),
        })
    }

    /// The simulated rig of this trial (on the sensor's own grid when the loop cycles on it:
    /// [`SimTrial::cycle`]).
    pub fn rig(&self, config: &ClosedLoopConfig) -> SimRig {
        let rig = SimRig::new(
            Arc::clone(&self.scenario),
            self.sensor,
            self.axis(config),
            self.approach,
            config.faults,
            self.seed,
        );
        let rig = if config.settings.confirmation.is_some() {
            rig.with_impedance(config.impedance)
        } else {
            rig
        };
        if self.cycle(config) < config.settings.cycle {
            rig.on_sample_grid()
        } else {
            rig
        }
    }

    /// The loop's cycle on the simulated rig, in s: the settings' (1 ms), or the sensor's
    /// period when the sensor is faster (above 1 kHz), so that every sample is read by the
    /// controller, checked, seen by the detector and recorded (docs/record.md).
    pub fn cycle(&self, config: &ClosedLoopConfig) -> f64 {
        config.settings.cycle.min(1.0 / self.sensor.rate_hz)
    }

    /// The runner's configuration of this trial.
    pub fn runner_config(&self, config: &ClosedLoopConfig) -> RunnerConfig {
        let mut s = config.settings;
        // The decision on a reading uses this subject's probe (its needle's cell constant).
        if let Some(c) = s.confirmation.as_mut()
            && let Ok(d) = vena_detect::confirmation::BloodConfirmation::new(
                config.impedance.cell_constant(&self.scenario),
                c.decision.threshold_s_m(),
            )
        {
            c.decision = d;
        }
        let controller = s.controller_config(
            self.plan,
            self.speed,
            self.approach,
            self.sensor.rate_hz,
            &Margins::simulated(&self.axis(config)),
        );
        let feed_forward = self.wall.filter(|_| config.predictive).map(|wall| {
            // The first redirection moves the tip 0.6 of the planned vessel's radius.
            let radius = (self.plan.centre_feed - self.plan.wall_feed) * wall.sin_pitch;
            FeedForwardConfig::new(wall, 0.6 * radius)
        });
        let controller = vena_control::ControllerConfig {
            cycle: self.cycle(config),
            feed_forward,
            ..controller
        };
        RunnerConfig::simulated(controller, s.timeout)
    }

    fn axis(&self, config: &ClosedLoopConfig) -> AxisModel {
        let axis = config.rig.axis();
        match config.response {
            Some(r) => axis.with_response(r, self.speed),
            None => axis,
        }
    }
}

/// One trial's result.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    /// How it ended.
    pub outcome: Outcome,
    /// Why the feed stopped.
    pub stop_reason: Option<StopReason>,
    /// The peak the detector saw when it fired (without a detection, the largest axial force
    /// before the stop).
    pub peak: Option<vena_control::Peak>,
    /// Drop from that peak to the lowest force before rest, in percent.
    pub drop_pct: Option<f64>,
    /// Time of the detection, in s.
    pub detection_t: Option<f64>,
    /// Detection time minus the wall's true rupture time, in s.
    pub detection_delay: Option<f64>,
    /// Time from the detection (or, without one, the stop command) to rest, in s: the paper's
    /// "response" (0.162 s on its robot).
    pub response: Option<f64>,
    /// Feed past the position the controller meant the needle to rest at, in m: the detection's
    /// position plus the entry advance (the latency error of the stop).
    pub overshoot: Option<f64>,
    /// Feed from the wall's true rupture to rest, in m.
    pub past_rupture: Option<f64>,
    /// What the tip was in at rest.
    pub medium_at_rest: Option<Medium>,
    /// The controller's log.
    pub log: ControllerLog,
    /// The ground truth.
    pub truth: GroundTruth,
    /// The positioning and the park, when the trial drove the stages.
    pub positioning: Option<vena_control::Positioned>,
}

impl TrialResult {
    /// What a success came from ([`SuccessBy::of`]); `None` for any other outcome.
    pub fn success_by(&self) -> Option<SuccessBy> {
        (self.outcome == Outcome::Success)
            .then(|| SuccessBy::of(self.detection_t, self.detection_delay))
    }
}

/// The predictor's plan of the vessel wall for a subject whose vein centre the planner puts at
/// `planned_depth` (m): the profile's nominal subject of `setup` with its vein there
/// ([`vena_predict::Plan::for_planned_vein`]); none when that path would miss the planned vein.
pub fn wall_plan(setup: &vena_sim::Setup, planned_depth: f64) -> Option<vena_predict::Plan> {
    vena_predict::Plan::for_planned_vein(&setup.scenario, planned_depth, setup.speed).ok()
}

/// Plans the insertion of `scenario` as the controller believes it, within `limits` (a rig's):
/// the vein at `planned_depth` (centre, m) with `planned_radius` (m), along the needle's yaw. A
/// planned depth whose wall would lie above 0.05 mm under the skin (an image's estimate of a
/// vein right under thin skin can be that far off) is taken as 0.05 mm under it.
pub fn plan_for(
    limits: &RobotLimits,
    scenario: &Scenario,
    planned_depth: f64,
    planned_radius: f64,
    approach: f64,
) -> Result<Plan, PlanError> {
    limits.plan(
        &target_for(limits, scenario, planned_depth, planned_radius),
        approach,
    )
}

/// The target of a scenario's insertion: the centre of the workspace of `limits`, a vein along
/// the robot's x, the planned depth and radius, the scenario's pitch and yaw to the vein. A
/// vein image (`vena run --target-image`) replaces the site and the vein's direction.
pub fn target_for(
    limits: &RobotLimits,
    scenario: &Scenario,
    planned_depth: f64,
    planned_radius: f64,
) -> Target {
    Target {
        site: [0.5 * limits.workspace[0], 0.5 * limits.workspace[1]],
        vein_depth: planned_depth.max(planned_radius + 0.05e-3),
        vein_radius: planned_radius,
        vein_direction: 0.0,
        pitch: scenario.pose.pitch,
        yaw_to_vein: scenario.pose.yaw,
    }
}

/// Runs one closed-loop trial on the simulated rig, on a manual clock (paced by the wall clock
/// with [`ClosedLoopConfig::realtime`]).
pub fn run_trial(trial: &SimTrial, config: &ClosedLoopConfig) -> Result<TrialResult, RunError> {
    run_trial_observed(trial, config, &mut Observers::new(), &StopSignal::new())
}

/// [`run_trial`] with observers, and a stop that the operator (or a failed recorder) raises.
pub fn run_trial_observed(
    trial: &SimTrial,
    config: &ClosedLoopConfig,
    observers: &mut Observers,
    stop: &StopSignal,
) -> Result<TrialResult, RunError> {
    let mut rig = trial.rig(config);
    let mut clock = if config.realtime {
        ManualClock::paced()
    } else {
        ManualClock::new()
    };
    let mut runner = trial.runner_config(config);
    let run = match config.stages {
        None => vena_control::run_trial(&mut rig, &mut clock, &runner, observers, stop)?,
        Some(stages) => {
            let park = config.rig.park();
            let sim = SimStages::new(
                &config.rig,
                park,
                SimStagesConfig {
                    seed: trial.seed,
                    ..stages
                },
            )
            .with_faults(config.stage_faults);
            let mut stages = OnTrialClock::new(sim);
            // A status period, the cycle and a margin: a few periods without one is lost.
            let max_age = 3.0 * stages.stages().status_period_s() + runner.controller.cycle;
            runner.positioning = Some(PositioningConfig::new(
                &config.rig,
                &trial.plan.pose,
                max_age,
            ));
            let mut staged = Staged {
                devices: &mut rig,
                stages: &mut stages,
            };
            vena_control::run_trial(&mut staged, &mut clock, &runner, observers, stop)?
        }
    };
    let (truth, medium_at_rest) = match rig.truth_at_rest() {
        Some(r) => (r.truth.clone(), r.medium),
        None => (rig.truth(), None),
    };
    let mut result = summarise(run.log, truth, medium_at_rest);
    result.positioning = run.positioning;
    Ok(result)
}

fn summarise(
    log: ControllerLog,
    truth: GroundTruth,
    medium_at_rest: Option<Medium>,
) -> TrialResult {
    let peak = log.peak();
    let drop_pct = log.drop_pct();
    let detection_t = log.detection.map(|e| e.t_s);
    let wall = truth.vessel_rupture();
    let detection_delay = match (detection_t, wall) {
        (Some(t), Some(w)) => Some(t - w.t_s),
        _ => None,
    };
    let response = match (detection_t.or(log.stop_commanded_t), log.rest) {
        (Some(s), Some(r)) => Some(r.t - s),
        _ => None,
    };
    let overshoot = match (log.rest, log.intended_rest) {
        (Some(rest), Some(intended)) => Some(rest.position - intended),
        _ => None,
    };
    let past_rupture = match (log.rest, log.contact, wall) {
        (Some(rest), Some(contact), Some(w)) => {
            Some(rest.position - contact.position - w.feed_mm * 1e-3)
        }
        _ => None,
    };
    let outcome = classify(&log, &truth, medium_at_rest);
    TrialResult {
        outcome,
        stop_reason: log.stop_reason,
        peak,
        drop_pct,
        detection_t,
        detection_delay,
        response,
        overshoot,
        past_rupture,
        medium_at_rest,
        log,
        truth,
        positioning: None,
    }
}

/// The outcome of a trial from what stopped it and where the tip came to rest: an abort before
/// the needle was at rest decides it, a later one does not ([`abort_outcome`], the rule of
/// `docs/control.md`).
pub fn classify(
    log: &ControllerLog,
    truth: &GroundTruth,
    medium_at_rest: Option<Medium>,
) -> Outcome {
    if let Some(o) = abort_outcome(log) {
        return o;
    }
    if truth.back_wall_punctured() {
        Outcome::BackWall
    } else if medium_at_rest == Some(Medium::Lumen) {
        Outcome::Success
    } else if truth.rolled_away.is_some()
        || !truth.path_hits_vessel
        || !truth.path_hits_lumen
        || truth.vessel_rupture().is_none()
    {
        Outcome::Miss
    } else {
        Outcome::FalseStop
    }
}
