//! A trial on the simulated rig as every front-end starts it (`vena run`, `vena serve`): the
//! subject of a seed (the profile's nominal one for seed 0, else one drawn from its
//! variability), planned as the controller believes it, and the configuration its record keeps.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vena_control::PlanError;
use vena_rig::{ClosedLoopConfig, SimTrial, plan_for};
use vena_sim::{Profile, Setup};
use vena_store::{TrialKind, TrialMeta};

/// One prepared trial on the simulated rig.
#[derive(Clone, Debug)]
pub struct SimRun {
    /// The profile's name.
    pub profile: String,
    /// The subject, planned.
    pub trial: SimTrial,
    /// The rig's and controller's settings.
    pub config: ClosedLoopConfig,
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
        let plan = plan_for(&scenario, planned_depth, nominal_radius, setup.approach)?;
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
        })
    }

    /// Refuses a feed too slow to reach the entry within the trial's time
    /// ([`vena_control::Plan::check_speed`], [`PlanError::TooSlow`]) and a sensor rate too low
    /// to stop on it ([`vena_control::Plan::check_rate`], [`PlanError::RateTooLow`]).
    pub fn check(&self) -> Result<(), PlanError> {
        let (t, s) = (&self.trial, &self.config.settings);
        t.plan
            .check_speed(t.approach, t.speed, s.entry_window, s.timeout)?;
        t.plan.check_rate(t.speed, t.sensor.rate_hz, s.entry_window)
    }

    /// The configuration a record keeps, in domain units (`vena run`'s names).
    pub fn config_json(&self) -> serde_json::Value {
        let (t, c) = (&self.trial, &self.config);
        let pose = &t.scenario.pose;
        serde_json::json!({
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
        })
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

/// A configuration value for JSON to 12 significant digits, so that an angle that went through
/// radians (`29.999999999999996`) reads back as the user's `30`.
pub fn echo(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}
