//! A trial on the simulated rig as every front-end starts it (`vena run`, `vena serve`): the
//! subject of a seed (the profile's nominal one for seed 0, else one drawn from its
//! variability), planned as the controller believes it, and the configuration its record keeps.

use std::path::Path;
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use vena_control::{ControllerLog, Outcome, PlanError, Target};
use vena_rig::{ClosedLoopConfig, SimTrial, TrialResult, plan_for, target_for};
use vena_sim::{Profile, Setup};
use vena_store::{TrialKind, TrialMeta};

use crate::image_plan::{ImagePlanError, plan_from_image};

/// One prepared trial on the simulated rig.
#[derive(Clone, Debug)]
pub struct SimRun {
    /// The profile's name.
    pub profile: String,
    /// The subject, planned.
    pub trial: SimTrial,
    /// The rig's and controller's settings.
    pub config: ClosedLoopConfig,
    /// What the plan aimed at: the workspace's centre, the planned depth and radius, the
    /// profile's pitch and yaw to the vein. A vein image's site replaces its site and the
    /// vein's direction (`vena run --target-image`).
    pub target: Target,
    /// The record of the vein image the plan was set from, if one was
    /// (`vena run --target-image`: the image's path and SHA-256, the scale, the site).
    pub image_site: Option<serde_json::Value>,
}

impl SimRun {
    /// The subject of `seed` from `profile` resolved as `setup` (seed 0: the nominal subject
    /// on its true vein; otherwise one drawn from the profile's variability, planned on the
    /// depth an image would give), planned. The plan's speed and rate are not checked here:
    /// see [`SimRun::check`].
    pub fn prepare(
        profile: &Profile,
        setup: &Setup,
        seed: u64,
        config: ClosedLoopConfig,
    ) -> Result<SimRun, PlanError> {
        let nominal_radius = setup.scenario.vessel.outer_radius;
        let (scenario, planned_depth) = if seed == 0 {
            (setup.scenario.clone(), setup.scenario.vessel.centre_depth)
        } else {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let s = profile.variability.sample(&setup.scenario, &mut rng);
            (s.scenario, s.planned_depth)
        };
        let limits = config.rig.limits();
        let plan = plan_for(
            &limits,
            &scenario,
            planned_depth,
            nominal_radius,
            setup.approach,
        )?;
        let target = target_for(&limits, &scenario, planned_depth, nominal_radius);
        Ok(SimRun {
            profile: profile.name.clone(),
            trial: SimTrial {
                scenario: Arc::new(scenario),
                sensor: setup.sensor,
                speed: setup.speed,
                approach: setup.approach,
                plan,
                seed,
            },
            config,
            target,
            image_site: None,
        })
    }

    /// Plans the insertion from a vein image at `mm_per_px` instead
    /// ([`crate::image_plan::plan_from_image`] on [`SimRun::target`]), and keeps the image's
    /// site for the record. The profile's plan, made first, has checked the depth and pitch.
    ///
    /// # Errors
    /// Those of [`crate::image_plan::plan_from_image`]; the trial is left as it was.
    pub fn aim_at_image(&mut self, image: &Path, mm_per_px: f64) -> Result<(), ImagePlanError> {
        let p = plan_from_image(
            image,
            mm_per_px,
            &self.config.rig.limits(),
            &self.target,
            self.trial.approach,
        )?;
        self.trial.plan = p.plan;
        self.image_site = Some(p.record);
        Ok(())
    }

    /// Refuses a feed too slow to reach the entry within the trial's time
    /// ([`vena_control::Plan::check_speed`], [`PlanError::TooSlow`]), a sensor rate too low
    /// to stop on it ([`vena_control::Plan::check_rate`], [`PlanError::RateTooLow`]) and a
    /// `--response-s` so slow that the supervisor would stop the needle before the vein
    /// ([`vena_control::Plan::check_response`], [`PlanError::ResponseTooSlow`]).
    pub fn check(&self) -> Result<(), PlanError> {
        let (t, s) = (&self.trial, &self.config.settings);
        t.plan
            .check_speed(t.approach, t.speed, s.entry_window, s.timeout)?;
        t.plan
            .check_rate(t.speed, t.sensor.rate_hz, s.entry_window)?;
        match self.config.response {
            Some(r) => t.plan.check_response(
                &self.config.rig.axis(),
                r,
                t.speed,
                s.depth_margin,
                t.sensor.rate_hz,
            ),
            None => Ok(()),
        }
    }

    /// The configuration a record keeps, in domain units (`vena run`'s names).
    pub fn config_json(&self) -> serde_json::Value {
        let (t, c) = (&self.trial, &self.config);
        let pose = &t.scenario.pose;
        let mut config = serde_json::json!({
            "profile": self.profile,
            "seed": t.seed,
            "detector": c.settings.detector.name(),
            "rate_hz": t.sensor.rate_hz,
            "pitch_deg": echo(pose.pitch.to_degrees()),
            "yaw_deg": echo(pose.yaw.to_degrees()),
            "roll_deg": echo(pose.roll.to_degrees()),
            "speed_mm_s": t.speed * 1e3,
            "response_s": c.response,
            "advance_mm": [c.settings.entry_advance.0 * 1e3, c.settings.entry_advance.1 * 1e3],
            "realtime": c.realtime,
            "rig": c.rig,
        });
        if let Some(site) = &self.image_site {
            config["target_image"] = site.clone();
        }
        config
    }

    /// The record of this trial, of kind `run`, labelled `label`.
    pub fn meta(&self, label: Option<String>) -> TrialMeta {
        TrialMeta {
            kind: TrialKind::Run,
            label,
            profile: Some(self.profile.clone()),
            config: self.config_json(),
        }
    }
}

pub use vena_store::echo;

/// A closed-loop trial's measures, as `vena run --json` prints them and `vena serve` records
/// them (times in s from the controller's start).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunMetrics {
    /// How it ended.
    pub outcome: &'static str,
    /// Why the feed stopped.
    pub stop_reason: Option<&'static str>,
    /// Why the supervisor tripped, if it did (also after the entry's stop: see the outcome
    /// rule in docs/control.md).
    pub abort: Option<&'static str>,
    /// The peak the detector saw (or the largest force before the stop), in N.
    pub peak_force_n: Option<f64>,
    /// When that peak was.
    pub peak_t_s: Option<f64>,
    /// Drop from that peak to the lowest force before rest, in percent.
    pub drop_pct: Option<f64>,
    /// Skin contact.
    pub contact_t_s: Option<f64>,
    /// The detection.
    pub detection_t_s: Option<f64>,
    /// The stop command.
    pub stop_t_s: Option<f64>,
    /// The needle at rest.
    pub rest_t_s: Option<f64>,
    /// Detection minus the wall's true rupture (the simulated rig only).
    pub detection_delay_s: Option<f64>,
    /// From the detection (or the stop) to rest (the simulated rig only).
    pub response_s: Option<f64>,
    /// Past the intended rest, in mm (the simulated rig only).
    pub overshoot_mm: Option<f64>,
    /// From the wall's true rupture to rest, in mm (the simulated rig only).
    pub past_rupture_mm: Option<f64>,
    /// The wall's true rupture (the simulated rig only).
    pub wall_rupture_t_s: Option<f64>,
}

impl RunMetrics {
    /// From the controller's log, and on the simulated rig its ground truth's measures.
    pub fn of(log: &ControllerLog, outcome: Outcome, sim: Option<&TrialResult>) -> RunMetrics {
        let peak = log.peak();
        RunMetrics {
            outcome: outcome.as_str(),
            stop_reason: log.stop_reason.map(|s| s.name()),
            abort: log.abort.map(|a| a.name()),
            peak_force_n: peak.map(|p| p.force),
            peak_t_s: peak.map(|p| p.t),
            drop_pct: log.drop_pct(),
            contact_t_s: log.contact.map(|c| c.t),
            detection_t_s: log.detection.map(|e| e.t_s),
            stop_t_s: log.stop_commanded_t,
            rest_t_s: log.rest.map(|x| x.t),
            detection_delay_s: sim.and_then(|r| r.detection_delay),
            response_s: sim.and_then(|r| r.response),
            overshoot_mm: sim.and_then(|r| r.overshoot).map(|o| o * 1e3),
            past_rupture_mm: sim.and_then(|r| r.past_rupture).map(|o| o * 1e3),
            wall_rupture_t_s: sim.and_then(|r| r.truth.vessel_rupture()).map(|w| w.t_s),
        }
    }

    /// The measures of a trial on the simulated rig.
    pub fn of_sim(result: &TrialResult) -> RunMetrics {
        Self::of(&result.log, result.outcome, Some(result))
    }

    /// Whether a success came from the planned advance, not from a detection of the entry: the
    /// detector did not fire (the stop at the end of the entry window left the tip in the
    /// lumen), or, where the ground truth tells, it fired before the wall's rupture (on an
    /// earlier layer's) and the advance to the planned centre carried the tip in.
    pub fn success_from_planned_advance(&self) -> bool {
        self.outcome == Outcome::Success.as_str()
            && (self.detection_t_s.is_none() || self.detection_delay_s.is_some_and(|d| d < 0.0))
    }
}
